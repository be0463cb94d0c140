"""bench/bench_lights.py --quick runs and prints every row with figures (nothing asserted on time).

The one value it is held to: row a0 (the program of the shaders from before light types) draws
the same pixels as row a (the plain program point-light scenes draw now), or the rule the
benchmark checks compares two different pictures.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import phongpack

ROOT = Path(__file__).resolve().parents[1]
ROWS = ("a0", "a", "b", "c", "d", "e", "f", "g", "h")
NUMBER = r"\d+(?:\.\d+)?"
#: A row's figures per variant: fps, ratio to a by wall and by CPU time, mean colour.
CELL = rf"\s+({NUMBER})\s+({NUMBER})x\s+({NUMBER})x\s+({NUMBER})"


def test_quick_run_prints_every_row_with_figures():
    site = str(Path(phongpack.__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [site, os.environ.get("PYTHONPATH")])))
    got = subprocess.run([sys.executable, str(ROOT / "bench" / "bench_lights.py"), "--quick"], capture_output=True,
                         text=True, timeout=180, env=env, cwd=ROOT)
    assert got.returncode == 0, got.stderr
    out = got.stdout
    tables = re.findall(r"(?m)^sphere_high\.obj \(\d+ triangles\) 128x128, \d+ px covered, (\d+) lights", out)
    assert tables == ["4", "16"]
    for row in ROWS:
        lines = re.findall(rf"(?m)^\s*{row} \S.*?{CELL}{CELL}{CELL}\s*$", out)
        assert len(lines) == 2, f"row {row}: {len(lines)} lines with figures"
        for cells in lines:
            fps = [float(cells[k]) for k in (0, 4, 8)]
            assert all(f > 0 for f in fps), f"row {row}: {fps}"
            if row == "a":
                assert [cells[k] for k in (1, 2, 5, 6, 9, 10)] == ["1.000"] * 6  # a against itself
    assert re.findall(r"(?m)^  (gouraud|phong|blinn-phong): a0 vs a max \|difference\| (\S+)$", out) == [
        (v, "0") for v in ("gouraud", "phong", "blinn-phong")] * 2
    for which in ("a/a0", "b/a"):
        assert len(re.findall(rf"{re.escape(which)} {NUMBER} \({NUMBER}\)", out)) == 6
    assert re.search(rf"(?m)^rule: .*: (PASS|FAIL) \(worst a / a0: wall {NUMBER}, cpu {NUMBER}\)$", out)
    assert re.search(rf"(?m)^PP_LIGHT_TYPES on for point lights \(b / a\): worst wall {NUMBER}, cpu {NUMBER}", out)
