"""Baseline tests of my shaders (shaders/, my app's export) with the phongpack pytest plugin.

From the repository root (the repository's own pytest runs tests/ only, so name this file):

    .venv/bin/python -m pytest examples/regression/test_my_shaders.py --phongpack-update
    .venv/bin/python -m pytest examples/regression/test_my_shaders.py --phongpack-report out/pytest-report -n 2

The plugin keeps the baselines beside this file, in examples/regression/baselines/.

--phongpack-update accepts new baselines, --phongpack-report DIR writes an HTML report, -n 2
(pytest-xdist) spreads the tests over two processes. docs/regression.md describes each.
"""

from dataclasses import replace
from pathlib import Path

import pytest

from phongpack import load_scene
from phongpack.model.scene import Output

HERE = Path(__file__).resolve().parent
MODELS = HERE.parents[1] / "models"
SHADERS = HERE / "shaders"  # each VARIANT.toml: the files, their API and my names, from the export


@pytest.mark.parametrize("model", ["torus", "sphere_high"])
@pytest.mark.parametrize("variant", ["gouraud", "phong", "blinn-phong"])
def test_my_shaders(phongpack_renderer, phongpack_baseline, model, variant):
    scene = load_scene(HERE / "scene.toml").with_size(96, 72)
    image = phongpack_renderer.render(MODELS / f"{model}.obj", scene, program=SHADERS / f"{variant}.toml")
    phongpack_baseline.check(f"pytest-{model}-{variant}", image)


def test_exposure_scales_the_image(phongpack_renderer):
    """My exposure does what I mean: exposure 2 doubles every channel of the lit pixels."""
    scene = load_scene(HERE / "scene.toml").with_size(48, 36)
    program = SHADERS / "phong.toml"
    one = phongpack_renderer.render(MODELS / "torus.obj", replace(scene, output=Output(exposure=1.0)), program=program)
    two = phongpack_renderer.render(MODELS / "torus.obj", replace(scene, output=Output(exposure=2.0)), program=program)
    lit = one[..., 3] > 0
    assert lit.sum() > 100
    assert abs(two[lit, :3] - 2.0 * one[lit, :3]).max() < 1e-5
