"""bench/bench_inputs.py --quick runs and prints both tables with figures (nothing asserted on time)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # runs a bench script

ROOT = Path(__file__).resolve().parents[1]


def test_quick_run_prints_the_input_table_and_the_frame_by_frame_table():
    env = {k: v for k, v in os.environ.items() if k != "PHONGPACK_EXTRA_MODELS"}  # the bundled sphere
    out = subprocess.run([sys.executable, str(ROOT / "bench" / "bench_inputs.py"), "--quick", "--seconds", "0.3",
                          "--rounds", "1", "--frames", "3"], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    rows = [line for line in out.stdout.splitlines() if line.strip().startswith("sphere_high")]
    assert [row.split()[2] for row in rows[:2]] == ["gouraud", "phong"]
    number = r"\d+\.\d+"
    for row in rows[:2]:  # six rates, then five ratios
        assert len(re.findall(rf"\b{number}\b", row)) >= 6 and row.count("x") >= 5, row
    assert "frame by frame" in out.stdout
    for row in rows[2:]:
        assert row.split()[1] in ("gouraud", "phong") and row.split()[2] == "3" and row.count("x") == 2, row
    assert len(rows) == 4
