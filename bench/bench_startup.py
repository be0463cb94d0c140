"""Benchmark: wall time of `phongpack --help`, `phongpack --version` and `phongpack info`, each in
a fresh interpreter (`python -m phongpack`, what a user's shell pays), next to a bare
`python -c pass` (the floor). Prints the median of N runs (default 9).

A benchmark, not a test: nothing here asserts on time.  python bench/bench_startup.py [N]
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

COMMANDS = {
    "python -c pass": ["-c", "pass"],
    "phongpack --help": ["-m", "phongpack", "--help"],
    "phongpack --version": ["-m", "phongpack", "--version"],
    "phongpack info": ["-m", "phongpack", "info"],
}


def seconds(args: list[str], env: dict[str, str]) -> float:
    """Wall time of one ``python ARGS`` (interpreter start-up included)."""
    start = time.perf_counter()
    subprocess.run([sys.executable, *args], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> None:
    runs = int(sys.argv[1]) if len(sys.argv) > 1 else 9
    # This checkout's package wins over an installed one.
    paths = [str(ROOT / "harness"), *filter(None, [os.environ.get("PYTHONPATH")])]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(paths))
    for name, args in COMMANDS.items():
        seconds(args, env)  # warm the file cache
        times = [seconds(args, env) for _ in range(runs)]
        print(f"{name:<20} median {statistics.median(times):.3f} s  (min {min(times):.3f}, max {max(times):.3f}, {runs} runs)")


if __name__ == "__main__":
    main()
