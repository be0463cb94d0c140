"""Baseline tests of shaders with the phongpack pytest plugin.

    .venv/bin/python -m pytest examples/regression --phongpack-baselines examples/regression/baselines
    PHONGPACK_GLSL_DIR=my_glsl .venv/bin/python -m pytest examples/regression ...   # your shaders
Add --phongpack-update to accept new baselines, --phongpack-report DIR for an HTML report,
-n 2 (pytest-xdist) to spread the tests over two processes.
"""

from pathlib import Path

import pytest

from phongpack import load_scene

HERE = Path(__file__).resolve().parent
MODELS = HERE.parents[1] / "models"


@pytest.mark.parametrize("shading", ["gouraud", "phong", "blinn-phong"])
def test_torus(phongpack_renderer, phongpack_baseline, shading):
    scene = load_scene(HERE / "scene.toml").with_size(96, 72)
    image = phongpack_renderer.render(MODELS / "torus.obj", scene, shading=shading)
    phongpack_baseline.check(f"pytest-torus-{shading}", image)
