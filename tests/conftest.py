"""Shared fixtures: one GL context per backend for the whole session, paths, extra models."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings

import phongpack
from phongpack.resources import APPEARANCE_MODELS, SHADING_MODELS

# CI runs the property tests on a fixed sequence of examples (a red CI then means a regression,
# never a lucky draw); locally hypothesis explores new examples on every run.
settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

pytest_plugins = ["pytester"]

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
GLSL = ROOT / "glsl"
BUNDLED = [MODELS / name for name in SHADING_MODELS]
#: The bundled models with textures, vertex colours, several materials and node transforms.
APPEARANCE = [MODELS / name for name in APPEARANCE_MODELS]


#: The client APIs the oracle tests run on (``api_renderer``).
APIS = ("gl", "gles")


@pytest.fixture(scope="session")
def gl_renderer() -> phongpack.Renderer:
    """The EGL desktop-GL renderer every GPU test shares (programs and buffers cached across tests)."""
    r = phongpack.Renderer(backend="egl")
    yield r
    assert_no_gl_error(r)
    r.release()


def assert_no_gl_error(r: phongpack.Renderer) -> None:
    """At the session's end: no GL error left pending on a shared renderer (a test that left one
    would hand it to whatever reads the error flag next, a user's code in the plugin's context)."""
    with r.ctx:
        error = r.ctx.error
    assert error == "GL_NO_ERROR", f"the shared {r.api} renderer ends the session with {error} pending"


def unbind_framebuffer(ctx) -> None:
    """Bind framebuffer 0 before releasing the one a test bound: moderngl rebinds the framebuffer
    it last bound after making a new one, and a released one's name is GL_INVALID_OPERATION."""
    ctx.detect_framebuffer(0).use()


@pytest.fixture(scope="session")
def renderer(gl_renderer) -> phongpack.Renderer:
    """The shared desktop-GL renderer (a module that runs on both APIs overrides this name
    with ``api_renderer``)."""
    return gl_renderer


@pytest.fixture(scope="session")
def gles_renderer() -> phongpack.Renderer:
    """The OpenGL ES 3 renderer (EGL) of the session; never skipped: ES is part of what is proven."""
    r = phongpack.Renderer(backend="egl", api="gles")
    yield r
    assert_no_gl_error(r)
    r.release()


@pytest.fixture(params=APIS)
def api_renderer(request) -> phongpack.Renderer:
    """The session renderer of each client API in turn: a test that takes it runs on desktop GL
    and on OpenGL ES (the same shaders, 330 core and 300 es)."""
    return request.getfixturevalue(f"{request.param}_renderer")


@pytest.fixture(scope="session")
def osmesa_renderer() -> phongpack.Renderer:
    """An OSMesa renderer; skipped only where libOSMesa itself cannot be loaded."""
    from phongpack.gl.osmesa import find_library

    try:
        find_library()
    except OSError as exc:
        pytest.skip(f"libOSMesa cannot load here: {exc}")
    r = phongpack.Renderer(backend="osmesa")
    yield r
    r.release()


@pytest.fixture(scope="session")
def extra_models() -> list[Path]:
    """Real meshes from PHONGPACK_EXTRA_MODELS; the test skips when it is unset."""
    folder = os.environ.get("PHONGPACK_EXTRA_MODELS")
    if not folder:
        pytest.skip("PHONGPACK_EXTRA_MODELS is not set")
    paths = sorted(p for p in Path(folder).iterdir() if p.suffix.lower() in (".ply", ".stl", ".obj", ".glb", ".gltf", ".off"))
    if not paths:
        pytest.fail(f"PHONGPACK_EXTRA_MODELS={folder} holds no meshes")
    return paths


def scene_options(on: bool, fixed_function: bool):
    """Features with every scene (lighting) option of the table on (``on``), the fixed-function
    model only with ``fixed_function`` (it combines with the others, as the harness compiles it)."""
    from phongpack.model.options import OPTIONS, Features

    def value(o):
        if o.feature == "fixed_function":
            return fixed_function
        if o.values:  # a setting: its last value where on (aces, srgb)
            return o.values[-1] if on else o.values[0]
        return on

    return Features(**{o.feature: value(o) for o in OPTIONS if o.source == "scene"})


def model_options(on: bool):
    """Features with every model-sourced (surface) option of the table on (``on``)."""
    from phongpack.model.options import OPTIONS, Features

    return Features(**{o.feature: on for o in OPTIONS if o.source == "model"})


def option_scene(variant: str, features, width: int, height: int):
    """A scene that exercises what ``features`` turn on: the fixed-function model and two-sided
    lighting as they say, a point, a directional and a spot light with light types (two point
    lights without), a reflectivity and the checker environment where a mirror is read, an
    [output] stage of exposure 1.5 and the features' tone map and encoding with the output on."""
    from phongpack.model.scene import scene_from_dict
    from phongpack.model.variants import ENVIRONMENT_VARIANTS

    data = {
        "render": {"width": width, "height": height},
        "lighting": {"model": "fixed-function" if features.fixed_function else "seed", "two_sided": features.two_sided},
        "lights": [{"position": [2.0, 2.0, 3.0]}, {"type": "directional", "direction": [-1.0, -0.5, -1.0]},
                   {"type": "spot", "position": [0.0, 2.0, 2.0], "direction": [0.0, -1.0, -1.0], "spot_cutoff": 40.0}]
        if features.light_types else [{"position": [2.0, 2.0, 3.0]}, {"position": [-2.0, 1.0, 2.0]}],
    }
    if features.output:
        data["output"] = {"exposure": 1.5, "tone_map": features.tone_map, "encoding": features.encoding}
    if features.reflection:
        data["material"] = {"reflectivity": 0.5}
    if features.reflection or variant in ENVIRONMENT_VARIANTS:
        data["environment"] = {"procedural": "checker"}
    return scene_from_dict(data)


#: Fixtures that start another program: a test using one is slow (out of `pytest -m "not slow"`).
SLOW_FIXTURES = {"browser": "Chromium", "pytester": "pytest in a subprocess"}


def pytest_collection_modifyitems(config, items):
    """Mark slow every test that uses a fixture of SLOW_FIXTURES (the modules and tests that
    start other programs otherwise carry the mark themselves)."""
    for item in items:
        if SLOW_FIXTURES.keys() & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)
