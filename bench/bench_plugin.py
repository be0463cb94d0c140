"""Benchmark: what the pytest plugin costs.

1. Its overhead on an unrelated pytest session (one trivial test): wall time of
   ``python -m pytest`` with the plugin and with ``-p no:phongpack``, interleaved, median of
   ``--runs`` each.
2. The time per plugin test at 160x120 and 1024x768: a generated test file of N tests renders
   the bundled models (loaded once, at import) with ``phongpack_renderer`` and checks each
   image with ``phongpack_baseline.check`` against a baseline made beforehand. A conftest times
   each test's whole protocol (setup, call, teardown, reporting); ms/test is the median over
   the tests of ``--runs`` sessions, each session's first test (GL context, shader compilation)
   left out. "render only" is the same file without the check: the difference is what a check
   adds.

Every session is a fresh subprocess with ``harness/`` first on PYTHONPATH (``--harness`` picks
another tree, e.g. an older checkout, to compare). A benchmark, not a test: nothing here
asserts on time.

    python bench/bench_plugin.py [--runs 5] [--tests 25] [--harness DIR]
"""

from __future__ import annotations

import argparse
import json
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

MODELS = [ROOT / "models" / name for name in SHADING_MODELS]
SIZES = ((160, 120), (1024, 768))

UNRELATED = "def test_unrelated():\n    assert 1 + 1 == 2\n"

PLUGIN_TESTS = '''
import pytest
from phongpack import Scene, load_mesh

MESHES = {{p: load_mesh(p) for p in {models!r}}}
CASES = [(f"{{i}}-{{p.rsplit('/', 1)[-1][:-4]}}", p) for i, p in enumerate(list(MESHES) * {repeat})][:{count}]


@pytest.mark.parametrize("name,path", CASES, ids=[c[0] for c in CASES])
def test_model(phongpack_renderer, phongpack_baseline, name, path):
    image = phongpack_renderer.render(MESHES[path], Scene(width={width}, height={height}), shading="blinn-phong")
    if {check}:
        phongpack_baseline.check(name, image)
'''


def session(folder: Path, env: dict, *args: str) -> float:
    """Wall seconds of one pytest session in ``folder``; raises if it did not pass."""
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *args],
                          cwd=folder, env=env, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"pytest {' '.join(args)} failed in {folder}:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
    return elapsed


def overhead(work: Path, env: dict, runs: int) -> tuple[float, float]:
    """Median seconds of an unrelated session with and without the plugin, interleaved."""
    (work / "test_unrelated.py").write_text(UNRELATED)
    session(work, env, "test_unrelated.py")  # warm the file cache
    with_plugin, without = [], []
    for _ in range(runs):
        with_plugin.append(session(work, env, "test_unrelated.py"))
        without.append(session(work, env, "-p", "no:phongpack", "test_unrelated.py"))
    return statistics.median(with_plugin), statistics.median(without)


TIMING_CONFTEST = '''
import json
import time

import pytest

TIMES = []


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    start = time.perf_counter()  # setup, call, teardown and reporting of one test
    yield
    TIMES.append(time.perf_counter() - start)


def pytest_sessionfinish(session):
    with open("times.json", "w") as fh:
        json.dump(TIMES, fh)
'''


def per_test(work: Path, env: dict, size: tuple[int, int], check: bool, count: int, runs: int) -> float:
    """Median ms per test of ``count`` tests at ``size``; the first test of each session (GL
    context, shader compilation, first mesh upload) is left out."""
    folder = work / f"{size[0]}x{size[1]}-{'check' if check else 'render'}"
    folder.mkdir()
    (folder / "conftest.py").write_text(TIMING_CONFTEST)
    (folder / "test_models.py").write_text(PLUGIN_TESTS.format(
        models=[str(m) for m in MODELS], repeat=count // len(MODELS) + 1, count=count,
        width=size[0], height=size[1], check=check))
    baselines = str(folder / "baselines")
    session(folder, env, "--phongpack-baselines", baselines, "--phongpack-update")  # all missing: creates them
    figures = []
    for _ in range(runs):
        session(folder, env, "--phongpack-baselines", baselines)
        figures.extend(json.loads((folder / "times.json").read_text())[1:])
    return 1000 * statistics.median(figures)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=5, help="sessions per figure (median)")
    parser.add_argument("--tests", type=int, default=25, help="N, tests per timed session")
    parser.add_argument("--harness", type=Path, default=ROOT / "harness", help="the phongpack package's parent folder")
    args = parser.parse_args()
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(args.harness.resolve()), os.environ.get("PYTHONPATH", "")])}
    env.pop("PHONGPACK_GLSL_DIR", None)
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs (figures are wall time)")
    with tempfile.TemporaryDirectory(prefix="bench-plugin-") as tmp:
        work = Path(tmp)
        on, off = overhead(work, env, args.runs)
        print(f"unrelated session: {1000 * on:.0f} ms with the plugin, {1000 * off:.0f} ms with -p no:phongpack; "
              f"overhead {1000 * (on - off):+.0f} ms (median of {args.runs}, interleaved)")
        for size in SIZES:
            render = per_test(work, env, size, False, args.tests, args.runs)
            checked = per_test(work, env, size, True, args.tests, args.runs)
            print(f"{size[0]}x{size[1]}: {checked:.1f} ms per plugin test (render + check), render only {render:.1f} ms, "
                  f"so the check adds {checked - render:.1f} ms (N={args.tests}, median of {args.runs})")


if __name__ == "__main__":
    main()
