"""Command-line start-up: `--help` and `--version` work in a fresh interpreter and load nothing heavy.

The parser is built from the standard library and pure-Python phongpack modules only; NumPy,
OpenGL, trimesh, Pillow and the gl/verify layers are imported inside the commands that use them.
(bench/bench_startup.py measures the time; no test asserts on it.)
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import phongpack

pytestmark = pytest.mark.slow  # times fresh Python processes

HEAVY = ["numpy", "moderngl", "trimesh", "PIL", "phongpack.gl", "phongpack.verify", "phongpack.reference"]


def python(*args: str) -> subprocess.CompletedProcess:
    """``python ARGS`` in a fresh interpreter that imports the same phongpack as this one."""
    site = str(Path(phongpack.__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [site, os.environ.get("PYTHONPATH")])))
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=60, env=env)


@pytest.mark.parametrize("flag,expected", [("--help", "usage: phongpack"), ("--version", f"phongpack {phongpack.__version__}\n")])
def test_help_and_version(flag, expected):
    got = python("-m", "phongpack", flag)
    assert got.returncode == 0, got.stderr
    assert got.stdout.startswith(expected) and got.stderr == ""


def test_subcommand_help_lists_its_flags():
    got = python("-m", "phongpack", "regress", "--help")
    assert got.returncode == 0, got.stderr
    assert all(flag in got.stdout for flag in ("--update", "--report", "--baselines"))


# Run in a fresh interpreter: this one has long imported everything.
PROBE = f"""
import json, sys
import phongpack.cli
phongpack.cli.build_parser()
heavy = sorted(m for m in sys.modules if any(m == h or m.startswith(h + ".") for h in {HEAVY!r}))
print(json.dumps({{"cli": "phongpack.cli" in sys.modules, "heavy": heavy}}))
"""


def test_parser_imports_nothing_heavy():
    got = python("-c", PROBE)
    assert got.returncode == 0, got.stderr
    assert json.loads(got.stdout) == {"cli": True, "heavy": []}


def test_a_reader_that_leaves_early_gets_no_traceback():
    """`phongpack info | head -1`: the pipe closes under phongpack; it stops quietly (status 141, a
    shell's for SIGPIPE), nothing on stderr."""
    exe = Path(sys.executable).parent / "phongpack"
    proc = subprocess.run(f"'{exe}' info | head -1; echo \"status ${{PIPESTATUS[0]}}\"", shell=True,
                          executable="/bin/bash", capture_output=True, text=True, timeout=120)
    assert proc.stdout.splitlines()[0].startswith("phongpack ") and proc.stdout.splitlines()[-1] == "status 141"
    assert proc.stderr == ""
