"""The wheel: built offline from a copy of the project, installed on its own, it renders with the
shaders and models it carries (no checkout, no PHONGPACK_GLSL_DIR)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from phongpack.resources import DEMO_MODELS

from conftest import GLSL, MODELS, ROOT

pytestmark = pytest.mark.slow  # pip builds and installs the wheel


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """A site folder holding only the phongpack wheel (dependencies come from this venv)."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "build")
    for name in ("harness", "glsl", "models"):
        shutil.copytree(ROOT / name, src / name, ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    env = {**os.environ, "PIP_NO_INDEX": "1", "PIP_DISABLE_PIP_VERSION_CHECK": "1"}
    pip = [sys.executable, "-m", "pip", "-q"]
    subprocess.run([*pip, "wheel", "--no-build-isolation", "--no-deps", "-w", str(tmp / "w"), str(src)],
                   check=True, env=env, cwd=tmp, capture_output=True)
    (wheel,) = (tmp / "w").glob("phongpack-*.whl")
    site = tmp / "site"
    subprocess.run([*pip, "install", "--no-deps", "--target", str(site), str(wheel)],
                   check=True, env=env, cwd=tmp, capture_output=True)
    return site


def run_installed(site: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PHONGPACK_GLSL_DIR"}
    env["PYTHONPATH"] = str(site)
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True)


def test_wheel_carries_the_shaders_and_models(installed):
    package = installed / "phongpack"
    for folder, kind in ((GLSL, "glsl"), (MODELS, "models")):
        shipped = sorted(p.relative_to(folder) for p in folder.rglob("*")
                         if p.is_file() and p.suffix in (".vert", ".frag", ".glsl", ".obj", ".mtl", ".ply", ".glb", ".png"))
        assert shipped
        for rel in shipped:
            assert (package / kind / rel).read_bytes() == (folder / rel).read_bytes(), rel


def test_installed_package_finds_its_own_files(installed, tmp_path):
    code = ("import phongpack, phongpack.resources as r, phongpack.gl.shaders as s; "
            "print(phongpack.__file__); print(r.glsl_dir()); print(r.models_dir()); print(s.default_glsl_dir())")
    result = run_installed(installed, tmp_path, "-c", code)
    assert result.returncode == 0, result.stderr
    module, glsl, models, default = result.stdout.split()
    package = (installed / "phongpack").resolve()
    assert Path(module).resolve() == package / "__init__.py"
    assert Path(glsl) == package / "glsl" and Path(default) == package / "glsl"
    assert Path(models) == package / "models"


def test_installed_package_renders_and_compares(installed, tmp_path):
    model = installed / "phongpack" / "models" / "sphere_low.obj"
    render = run_installed(installed, tmp_path, "-m", "phongpack", "render", str(model), "--shading", "phong",
                           "--size", "32x24", "-o", str(tmp_path / "r.png"))
    assert render.returncode == 0, render.stderr
    assert (tmp_path / "r.png").stat().st_size > 100
    compare = run_installed(installed, tmp_path, "-m", "phongpack", "compare", "--tile", "16x16",
                            "-o", str(tmp_path / "c.png"))
    assert compare.returncode == 0, compare.stderr
    assert f"{len(DEMO_MODELS)} models x 6 columns" in compare.stdout  # textures and materials packaged too
