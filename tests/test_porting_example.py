"""examples/porting: the legacy glLight program and its phongpack scene draw the same picture.

The flow of ``make porting``: before.py (PyOpenGL, fixed-function), ``phongpack render`` of
after.toml with the Gouraud variant, compare.py (exit 1 above 1e-4). A changed scene must make
compare.py fail, so the comparison cannot pass by comparing nothing.
"""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest

from conftest import MODELS, ROOT

pytestmark = pytest.mark.slow  # a C compiler builds and runs the legacy program

EXAMPLE = ROOT / "examples" / "porting"


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=120)


def _render(scene, out) -> None:
    done = _run("-m", "phongpack", "render", str(MODELS / "torus.obj"), "--scene", str(scene), "--shading", "gouraud",
                "-o", str(out))
    assert done.returncode == 0, done.stderr


@pytest.fixture(scope="module")
def before(tmp_path_factory):
    """before.npy as before.py writes it (run once for the module)."""
    out = tmp_path_factory.mktemp("porting") / "before.npy"
    done = _run(str(EXAMPLE / "before.py"), str(out))
    assert done.returncode == 0, done.stderr
    return out


def test_before_and_after_draw_the_same_picture(tmp_path, before):
    assert before.with_suffix(".png").is_file()
    rgba = np.load(before)
    assert rgba.shape == (256, 256, 4) and rgba.dtype == np.float32
    lit = rgba[rgba[..., 3] > 0, :3]
    assert 0.2 < (rgba[..., 3] > 0).mean() < 0.8 and lit.max() > 0.5  # the torus, lit, not the clear colour

    _render(EXAMPLE / "after.toml", tmp_path / "after.npy")
    done = _run(str(EXAMPLE / "compare.py"), str(before), str(tmp_path / "after.npy"))
    assert done.returncode == 0, done.stdout + done.stderr
    error = float(re.search(r"max abs error (\S+)", done.stdout).group(1))
    assert error <= 1e-4 and "coverage differs at 0 pixels" in done.stdout


def test_a_scene_that_differs_fails_the_comparison(tmp_path, before):
    text = (EXAMPLE / "after.toml").read_text()
    changed = tmp_path / "changed.toml"
    changed.write_text(text.replace("spot_cutoff = 20.0", "spot_cutoff = 21.0"))  # the spot's cone, one degree wider
    assert changed.read_text() != text
    _render(changed, tmp_path / "after.npy")
    done = _run(str(EXAMPLE / "compare.py"), str(before), str(tmp_path / "after.npy"))
    assert done.returncode == 1
    assert float(re.search(r"max abs error (\S+)", done.stdout).group(1)) > 1e-2


def test_before_py_is_short_and_commented_per_call():
    lines = (EXAMPLE / "before.py").read_text().splitlines()
    assert len(lines) <= 80
    calls = [line for line in lines if re.match(r"GL\.gl(Light|Material|LightModel)", line)]
    assert len(calls) >= 15 and all("#" in line for line in calls)


def test_the_python_comparison_in_porting_md_runs(capsys, monkeypatch):
    # docs/porting.md's snippet, run as it stands from the repository root.
    text = (ROOT / "docs" / "porting.md").read_text()
    start = text.index("```python\nimport numpy as np\nfrom phongpack import Renderer")
    code = text[start + len("```python\n"):text.index("```\n", start + 10)]
    monkeypatch.chdir(ROOT)
    exec(compile(code, "docs/porting.md", "exec"), {})
    error, mismatched = capsys.readouterr().out.split()
    assert float(error) <= 1e-4 and int(mismatched) == 0
