"""bench/bench_lights.py --quick runs and prints every row with figures (nothing asserted on time).

The values it is held to: row a0 (the program of the shaders from before light types) draws the
same pixels as row a (the plain program point-light scenes draw now), and on llvmpipe Mesa
compiles the two to the same instructions; else the rule the benchmark checks would compare two
different programs.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import phongpack

pytestmark = pytest.mark.slow  # runs a bench script

ROOT = Path(__file__).resolve().parents[1]
ROWS = ("a0", "a", "a'", "b", "c", "d", "e", "f", "g", "h")
VARIANTS = ("gouraud", "phong", "blinn-phong")
NUMBER = r"\d+(?:\.\d+)?"
#: A row's figures per variant: fps (fastest round), ratio to a by wall, CPU and fastest round, mean colour.
CELL = rf"\s+({NUMBER})\s+\(({NUMBER})\)\s+({NUMBER})x\s+({NUMBER})x\s+({NUMBER})x\s+({NUMBER})"
RATIO = rf"{NUMBER} / {NUMBER} / {NUMBER}"


def test_quick_run_prints_every_row_with_figures():
    site = str(Path(phongpack.__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [site, os.environ.get("PYTHONPATH")])))
    got = subprocess.run([sys.executable, str(ROOT / "bench" / "bench_lights.py"), "--quick"], capture_output=True,
                         text=True, timeout=180, env=env, cwd=ROOT)
    assert got.returncode == 0, got.stderr
    out = got.stdout
    tables = re.findall(r"(?m)^sphere_high\.obj \(\d+ triangles\) 128x128, \d+ px covered, (\d+) lights", out)
    assert tables == ["4", "16"]
    summary = out[out.index("CPU time ratio to a, median"):]
    for row in ROWS:
        medians = re.findall(rf"(?m)^\s*{re.escape(row)} \S.*? ({NUMBER})x +({NUMBER})x +({NUMBER})x$", summary)
        assert len(medians) == 1, f"row {row}: not in the summary"
        if row == "a":
            assert medians == [("1.000",) * 3]
        lines = re.findall(rf"(?m)^\s*{re.escape(row)} \S.*?{CELL}{CELL}{CELL}\s*$", out)
        assert len(lines) == 2, f"row {row}: {len(lines)} lines with figures"
        for cells in lines:
            fps = [float(cells[k]) for k in (0, 6, 12)]
            assert all(f > 0 for f in fps), f"row {row}: {fps}"
            if row == "a":  # a against itself
                assert [cells[k + j] for k in (0, 6, 12) for j in (2, 3, 4)] == ["1.000"] * 9
    assert re.findall(r"(?m)^  (gouraud|phong|blinn-phong): a0 vs a max \|difference\| (\S+)$", out) == [
        (v, "0") for v in VARIANTS] * 2
    if "llvmpipe" in out.splitlines()[0]:  # Mesa prints its NIR under MESA_GLSL=dump
        nir = re.findall(r"(?m)^  NIR, +(\S+) \(MAX_LIGHTS (\d+)\): vertex (.*), fragment (.*)$", out)
        assert sorted((v, n) for v, n, _, _ in nir) == sorted((v, n) for v in VARIANTS for n in ("4", "16"))
        same = re.compile(r"identical \(\d+ lines\)|the same \d+ lines in another order")
        assert all(same.fullmatch(stage) for _, _, *stages in nir for stage in stages), nir
    assert len(re.findall(rf"a/a0 {RATIO}, a'/a {RATIO}, b/a {RATIO}", out)) == 6
    assert re.search(rf"(?m)^noise \(a' / a.*\): range wall {NUMBER}\.\.{NUMBER}, cpu {NUMBER}\.\.{NUMBER}", out)
    assert re.search(rf"(?m)^rule: .*: (PASS|FAIL) \(worst a / a0: cpu {NUMBER}; fastest round {NUMBER}, median wall {NUMBER}\)$",
                     out)
    assert re.search(rf"(?m)^PP_LIGHT_TYPES on for point lights \(b / a\): worst cpu {NUMBER} \((within|over) 10%\); fastest round {NUMBER}", out)
