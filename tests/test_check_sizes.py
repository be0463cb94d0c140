"""check tells the truth at every size.

The pack's own shaders pass `check` on every bundled model (and every model in
PHONGPACK_EXTRA_MODELS), every variant, both visibility sources, at 256 to 4096 pixels a side and
at non-square sizes; and the shader mutants the other tests plant still fail at 256 and at 2048
pixels, on the sphere and on the bunny. Sizes above 512 are in the long tier (marked ``long``):
``make test-long`` (``pytest -m long``) runs them.
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from phongpack import Renderer, Scene, load_scene
from phongpack.model.camera import Camera
from phongpack.model.scene import Material
from phongpack.model.variants import LIT_VARIANTS, VARIANTS
from phongpack.verify.check import run_check

from conftest import APPEARANCE, BUNDLED, GLSL, MODELS, ROOT
from mutants import LIGHT_MUTANTS, MUTANTS, OPTICS_MUTANTS, make_mutant

CHECK_SCENE = ROOT / "tests" / "data" / "check_scene.toml"
# The whole module is slow (out of the inner loop, `pytest -m "not slow"`); the sizes above 512
# are in the long tier besides (out of `make test`, in `make test-long`).
pytestmark = pytest.mark.slow
tier = pytest.mark.long
#: (width, height): the sizes `make test` checks, then the long tier's (non-square among both).
SIZES = [(256, 256), (200, 120),
         pytest.param((512, 512), marks=tier), pytest.param((1024, 1024), marks=tier),
         pytest.param((2048, 2048), marks=tier), pytest.param((4096, 4096), marks=tier),
         pytest.param((1920, 1080), marks=tier), pytest.param((720, 1280), marks=tier)]


def size_id(size) -> str:
    return f"{size[0]}x{size[1]}"


def extra(name: str | None = None) -> list[Path]:
    """The models of PHONGPACK_EXTRA_MODELS (``name``: that one only); empty when it is unset."""
    folder = os.environ.get("PHONGPACK_EXTRA_MODELS")
    if not folder:
        return []
    paths = sorted(p for p in Path(folder).iterdir()
                   if p.suffix.lower() in (".ply", ".stl", ".obj", ".glb", ".gltf", ".off"))
    return [p for p in paths if name is None or p.name == name]


def assert_passes(renderer, path: Path, size: tuple[int, int], source: str) -> None:
    loaded, frame = renderer.resolve(path, Scene(width=size[0], height=size[1]))
    results = run_check(renderer, loaded, frame, list(VARIANTS), visibility_source=source)
    failed = [(r.variant, r.over_max_abs_pixels, f"{r.gated_max_abs:.3g}", r.metrics.over_tol_pixels,
               r.metrics.coverage_mismatch) for r in results if not r.passed]
    assert not failed, (path.name, size, source, failed)
    assert all(r.metrics.pixels > 0.01 * size[0] * size[1] for r in results)  # the model is in view


@pytest.mark.parametrize("source", ["gpu", "raycast"])
@pytest.mark.parametrize("size", SIZES, ids=size_id)
@pytest.mark.parametrize("model", BUNDLED + APPEARANCE, ids=[p.stem for p in BUNDLED + APPEARANCE])
def test_bundled_models_pass_at_every_size(renderer, model, size, source):
    assert_passes(renderer, model, size, source)


@pytest.mark.parametrize("source", ["gpu", "raycast"])
@pytest.mark.parametrize("size", SIZES, ids=size_id)
def test_extra_models_pass_at_every_size(renderer, extra_models, size, source):
    for path in extra_models:
        assert_passes(renderer, path, size, source)


# --- the mutants still fail at 256 and at 2048 ----------------------------------------------------

MUTANT_SIZES = [256, pytest.param(2048, marks=tier)]


def meshes() -> list[Path]:
    """The sphere, and the bunny where PHONGPACK_EXTRA_MODELS holds it."""
    return [MODELS / "sphere_high.obj", *extra("bunny.ply")]


def inside(path: Path, scene: Scene) -> Scene:
    """``scene`` seen from the model's bounding-box centre, looking along -z: every pixel a back
    face (the inside of a closed mesh)."""
    from phongpack import load_mesh

    positions = load_mesh(path).positions
    low, high = positions.min(axis=0), positions.max(axis=0)
    centre = (low + high) / 2.0
    camera = Camera(eye=centre, target=centre - np.array([0.0, 0.0, 1.0]), up=np.array([0.0, 1.0, 0.0]),
                    fov_y=60.0, near=1e-3 * float((high - low).max()), far=10.0 * float((high - low).max()))
    return replace(scene, camera=camera)


def failing(glsl: Path, path: Path, scene: Scene, variants: list[str], source: str = "gpu") -> set[str]:
    with Renderer(backend="egl", glsl_dir=glsl) as r:
        loaded, frame = r.resolve(path, scene)
        return {res.variant for res in run_check(r, loaded, frame, variants, visibility_source=source)
                if not res.passed}


@pytest.mark.parametrize("size", MUTANT_SIZES)
@pytest.mark.parametrize("name", sorted(MUTANTS))
def test_every_mutant_fails_at_this_size(tmp_path, name, size):
    glsl = make_mutant(GLSL, tmp_path / "glsl", name)
    scene = load_scene(CHECK_SCENE).with_size(size, size)
    expected = {"blinn-h-not-normalised": {"gouraud", "blinn-phong"},  # Phong has no half vector
                "emission-where-nv-below-0.01": {"phong", "blinn-phong"}}.get(name, set(LIT_VARIANTS))
    for path in meshes():
        assert failing(glsl, path, scene, list(LIT_VARIANTS)) == expected, (name, path.name, size)


@pytest.mark.parametrize("size", MUTANT_SIZES)
@pytest.mark.parametrize("source", ["gpu", "raycast"])
@pytest.mark.parametrize("name", ["output-scaled-1.003", "output-brightened-0.1pct"])
def test_brightness_mutants_fail_with_either_visibility(tmp_path, name, source, size):
    glsl = make_mutant(GLSL, tmp_path / "glsl", name)
    scene = load_scene(CHECK_SCENE).with_size(size, size)
    for path in meshes():
        assert failing(glsl, path, scene, list(LIT_VARIANTS), source) == set(LIT_VARIANTS), (name, path.name)


#: What each optics mutant must fail (as tests/test_optics.py's MUST_FAIL), and whether it shows
#: only from inside the glass (back faces).
OPTICS_EXPECTED = {
    "eta-not-inverted-on-front-faces": ({"glass", "dispersion"}, False),
    "fresnel-schlick": ({"glass", "dispersion"}, False),
    "back-face-normal-not-flipped": ({"glass", "dispersion"}, True),
    "mirror-reflects-v": ({"mirror", "phong", "glass", "dispersion"}, False),
    "dispersion-red-blue-swapped": ({"dispersion"}, False),
    "fresnel-mix-reversed": ({"glass", "dispersion"}, False),
    "reflectivity-mix-reversed": ({"phong"}, False),
}


@pytest.mark.parametrize("size", MUTANT_SIZES)
@pytest.mark.parametrize("name", sorted(OPTICS_MUTANTS))
def test_every_optics_mutant_fails_at_this_size(tmp_path, name, size):
    from phongpack.model.scene import Environment

    assert set(OPTICS_EXPECTED) == set(OPTICS_MUTANTS)
    glsl = make_mutant(GLSL, tmp_path / "glsl", name)
    expected, from_inside = OPTICS_EXPECTED[name]
    # rho 0.25: at one half the reflectivity mix is symmetric and its reversal invisible.
    scene = Scene(width=size, height=size, environment=Environment("procedural", "checker", 64),
                  material=Material(reflectivity=0.25, ior=np.array([1.45, 1.50, 1.55])))
    for path in meshes():
        seen = inside(path, scene) if from_inside else scene
        assert failing(glsl, path, seen, ["mirror", "glass", "dispersion", "phong"]) == expected, (name, path.name)


@pytest.mark.parametrize("size", MUTANT_SIZES)
@pytest.mark.parametrize("name", sorted(LIGHT_MUTANTS))
def test_every_light_mutant_fails_at_this_size(tmp_path, name, size):
    from test_light_types import MODELS_FOR_CHECK, MUTANT_SCENES, QUAD

    mesh, scene = MUTANT_SCENES[name]
    glsl = make_mutant(GLSL, tmp_path / "glsl", name)
    path = QUAD if mesh == "quad" else MODELS_FOR_CHECK[mesh]
    assert failing(glsl, path, scene().with_size(size, size), list(LIT_VARIANTS)) == set(LIT_VARIANTS), name
