"""Benchmark: how many pytest-xdist workers, and how many shards, help a plugin suite on this machine.

Mesa's llvmpipe already spreads each draw over threads (one per core by default), so more
processes than cores mostly share the same cores. This runs one generated suite of ``--tests``
plugin tests (the bundled models rendered with ``phongpack_renderer`` at ``--size`` and checked
with ``phongpack_baseline.check`` against baselines made beforehand, as bench/bench_plugin.py
builds its suite) and prints the wall time of the whole ``python -m pytest`` session:

1. with ``-n 0`` (no xdist), ``-n 1``, ``-n 2`` and ``-n 4``;
2. split with ``--phongpack-shard 1/2`` and ``2/2`` (no xdist): the two shards one after the
   other (the sum of their sessions), and both started at once (the wall time until both end),
   which is what two CI jobs on one machine would see.

Every figure is the median of ``--runs`` sessions, the configurations interleaved round by round
(so a change in the machine's load touches them alike). Each session is a fresh subprocess with
``harness/`` first on PYTHONPATH. A benchmark, not a test: nothing here asserts on time.

    python bench/bench_shards.py [--runs 3] [--tests 40] [--size 320x240 ...]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "harness"))
from phongpack.resources import SHADING_MODELS  # noqa: E402

sys.path.insert(0, str(ROOT / "bench"))
from bench_plugin import PLUGIN_TESTS  # noqa: E402

MODELS = [ROOT / "models" / name for name in SHADING_MODELS]
WORKERS = (0, 1, 2, 4)

# The plugin bench's suite, every test checking its baseline.
SUITE = PLUGIN_TESTS.replace("{check}", "True")


def command(*args: str) -> list[str]:
    return [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *args]


def check(proc: subprocess.CompletedProcess | subprocess.Popen, out: str, args) -> None:
    if proc.returncode != 0:
        raise SystemExit(f"pytest {' '.join(args)} failed:\n{out[-3000:]}")


def session(folder: Path, env: dict, *args: str) -> float:
    """Wall seconds of one pytest session in ``folder``; stops the benchmark if it did not pass."""
    start = time.perf_counter()
    proc = subprocess.run(command(*args), cwd=folder, env=env, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    check(proc, proc.stdout + proc.stderr, args)
    return elapsed


def together(folder: Path, env: dict, *arg_lists: list[str]) -> float:
    """Wall seconds from starting every session at once until the last one ends."""
    start = time.perf_counter()
    procs = [subprocess.Popen(command(*args), cwd=folder, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True) for args in arg_lists]
    outputs = [p.communicate()[0] for p in procs]
    elapsed = time.perf_counter() - start
    for proc, out, args in zip(procs, outputs, arg_lists):
        check(proc, out, args)
    return elapsed


def parse_size(text: str) -> tuple[int, int]:
    w, _, h = text.lower().partition("x")
    return int(w), int(h)


def bench_size(work: Path, env: dict, size: tuple[int, int], count: int, runs: int) -> dict[str, float]:
    """Median wall seconds of each configuration at ``size``."""
    folder = work / f"{size[0]}x{size[1]}"
    folder.mkdir()
    (folder / "test_suite.py").write_text(SUITE.format(models=[str(m) for m in MODELS],
                                                       repeat=count // len(MODELS) + 1, count=count,
                                                       width=size[0], height=size[1]))
    base = ["--phongpack-baselines", str(folder / "baselines")]
    session(folder, env, *base, "--phongpack-update")  # every baseline missing: this makes them
    session(folder, env, *base)  # warm the file cache and Mesa's shader cache
    configs = {f"-n {n}": (lambda n=n: session(folder, env, *base, "-n", str(n))) for n in WORKERS}
    configs["2 shards, one after the other"] = lambda: (session(folder, env, *base, "--phongpack-shard", "1/2")
                                                        + session(folder, env, *base, "--phongpack-shard", "2/2"))
    configs["2 shards at once"] = lambda: together(folder, env, [*base, "--phongpack-shard", "1/2"],
                                                   [*base, "--phongpack-shard", "2/2"])
    times: dict[str, list[float]] = {name: [] for name in configs}
    for _ in range(runs):  # interleaved: one session of each configuration per round
        for name, run in configs.items():
            times[name].append(run())
    return {name: statistics.median(values) for name, values in times.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=3, help="sessions per figure (median)")
    parser.add_argument("--tests", type=int, default=40, help="tests in the suite")
    parser.add_argument("--size", type=parse_size, action="append", metavar="WxH",
                        help="image size of every test (repeatable; default 320x240 and 1024x768)")
    args = parser.parse_args()
    sizes = args.size or [(320, 240), (1024, 768)]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "harness"), os.environ.get("PYTHONPATH", "")])}
    for key in ("PHONGPACK_GLSL_DIR", "PYTEST_XDIST_WORKER_COUNT", "PYTEST_ADDOPTS"):
        env.pop(key, None)
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs; LP_NUM_THREADS="
          f"{os.environ.get('LP_NUM_THREADS', '(unset: one llvmpipe thread per core)')}")
    with tempfile.TemporaryDirectory(prefix="bench-shards-") as tmp:
        for size in sizes:
            figures = bench_size(Path(tmp), env, size, args.tests, args.runs)
            print(f"{args.tests} plugin tests at {size[0]}x{size[1]} (wall s of the whole session, "
                  f"median of {args.runs}, interleaved):")
            for name, seconds in figures.items():
                print(f"  {name:<30} {seconds:6.2f} s")


if __name__ == "__main__":
    main()
