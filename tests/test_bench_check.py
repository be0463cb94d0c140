"""The check benchmarks run and print their tables: bench/sweep_check.py over a folder of models,
and bench/measure_env_error.py, the footprint allowance's measurement (nothing asserted on time).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import phongpack

from conftest import MODELS

pytestmark = pytest.mark.slow  # runs the bench scripts

ROOT = Path(__file__).resolve().parents[1]


def run(script: str, *args: str, timeout: int = 300) -> str:
    site = str(Path(phongpack.__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [site, os.environ.get("PYTHONPATH")])))
    got = subprocess.run([sys.executable, str(ROOT / "bench" / script), *args], capture_output=True, text=True,
                         timeout=timeout, env=env, cwd=ROOT)
    assert got.returncode == 0, got.stderr
    return got.stdout


def test_sweep_prints_a_row_per_variant_and_no_false_fail(tmp_path):
    for name in ("cube.obj", "torus.obj"):
        shutil.copy(MODELS / name, tmp_path / name)
    (tmp_path / "notes.txt").write_text("not a model: skipped")
    out = run("sweep_check.py", str(tmp_path), "--sizes", "40", "64", "--visibility", "gpu", "raycast")
    rows = re.findall(r"(?m)^(\S+\.obj)\s+(\d+) (gpu|raycast)\s+(\S+)\s+(pass|FAIL)\s+(\S+)\s+(\S+)\s+(\d+)\s+(\S+)$", out)
    assert len(rows) == 2 * 2 * 2 * 6  # files x sizes x sources x variants
    assert {r[4] for r in rows} == {"pass"}
    assert all(float(r[5]) <= float(r[6]) for r in rows)  # the largest judged error is under its gate
    assert "2 files, 48 checks (6 variants x 2 sizes x 2 sources each), 0 FAIL, 0 refused" in out


def test_footprint_measurement_prints_its_tables(tmp_path):
    shutil.copy(MODELS / "sphere_high.obj", tmp_path / "sphere_high.obj")
    out = run("measure_env_error.py", "--folder", str(tmp_path), "--sizes", "96", "--variants", "phong", "mirror")
    table = re.findall(r"(?m)^(gpu|raycast)\s+96\s+([\d.]+)\s+([\d.]+)%", out)
    assert [source for source, _, _ in table] == ["gpu", "raycast"]
    assert all(float(ratio) <= 1.0 for _, ratio, _ in table)  # the shipped constants cover what was measured
    assert "the least C_ORIGIN covering every image but its 2 largest needs" in out


def test_memory_figures_are_the_childs_own(monkeypatch):
    # Linux carries a parent's peak into its children across fork and exec, so ru_maxrss from
    # wait4 would report this process's 600 MB for any child; the child's own VmHWM must not.
    monkeypatch.syspath_prepend(str(ROOT / "bench"))
    import bench_check

    ballast = bytearray(600 * 2**20)
    ballast[::4096] = b"x" * len(ballast[::4096])  # touched, so resident
    peak, seconds, status = bench_check.peak_rss(["--version"])
    assert status == 0
    assert 10 * 2**20 < peak < 400 * 2**20
    peak, _, status = bench_check.peak_rss(["check", str(ROOT / "no-such-model.obj")])
    assert status == 2 and peak > 10 * 2**20
    del ballast
