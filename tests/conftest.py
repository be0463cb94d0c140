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


@pytest.fixture(scope="session")
def renderer() -> phongpack.Renderer:
    """The EGL renderer every GPU test shares (programs and buffers cached across tests)."""
    r = phongpack.Renderer(backend="egl")
    yield r
    r.release()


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
