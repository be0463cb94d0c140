"""bench/bench_ubo.py --quick runs and prints every (variant, lights) row with figures (nothing
asserted on time); the arrays and the UBO export it times draw the same pixels."""

from __future__ import annotations

import re

import pytest

from test_bench_check import run  # a bench script in a fresh interpreter importing this phongpack

pytestmark = pytest.mark.slow  # runs a bench script

VARIANTS = ("gouraud", "phong", "blinn-phong")
NUMBER = r"\d+(?:\.\d+)?"
FPS = rf"\s+({NUMBER}) \(\s*({NUMBER})\)"
RATIO = rf"({NUMBER}) / ({NUMBER}) / ({NUMBER})"


def test_quick_run_prints_every_row_with_figures():
    out = run("bench_ubo.py", "--quick", timeout=180)
    assert re.search(r"(?m)^sphere_high\.obj \(\d+ triangles\) 128x128$", out)
    rows = re.findall(rf"(?m)^\s*(\S+)\s+(\d+){FPS}{FPS}{FPS}\s+{RATIO}\s+{RATIO}\s+(\S+)$", out)
    assert [(r[0], r[1]) for r in rows] == [(v, n) for v in VARIANTS for n in ("1", "4", "16")], out
    for row in rows:
        assert all(float(x) > 0 for x in row[2:8]), row
        assert row[-1] == "equal", row  # the two exports draw the same pixels
    if "llvmpipe" in out.splitlines()[0]:  # Mesa prints its NIR under MESA_GLSL=dump
        nir = re.findall(r"(?m)^NIR, +(\S+) +(\d+) lights: arrays (\d+) load_ubo; ubo (\d+) load_ubo$", out)
        assert [(v, n) for v, n, _, _ in nir] == [(v, n) for v in VARIANTS for n in ("1", "4", "16")], out
        # gallium reads default uniforms from constant buffer 0: the block changes which buffer, not how often.
        assert all(a == b and int(a) > 0 for _, _, a, b in nir), nir
    assert re.search(rf"(?m)^ubo / arrays by CPU time over every case: median {NUMBER}, range {NUMBER}\.\.{NUMBER}$",
                     out)
