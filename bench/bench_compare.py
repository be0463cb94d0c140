"""Benchmark: one `phongpack compare` of the 5 bundled models x 3 variants at 256x256 tiles,
plain and with the oracle, diff and pyrender columns. Prints seconds per run (best of 3).

A benchmark, not a test: nothing here asserts on time.  python bench/bench_compare.py
"""

from __future__ import annotations

import contextlib
import io
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "harness"))

from phongpack.resources import SHADING_MODELS  # noqa: E402
from phongpack.cli import main as cli_main  # noqa: E402

CASES = {
    "3 variants": [],
    "+ oracle": ["--oracle"],
    "+ oracle + diff": ["--oracle", "--diff"],
    "+ pyrender": ["--pyrender"],
    "+ oracle + diff + pyrender": ["--oracle", "--diff", "--pyrender"],
}


def run(extra: list[str], out: Path) -> float:
    """Seconds of one compare (context creation and compilation included)."""
    models = [str(p) for p in [ROOT / "models" / name for name in SHADING_MODELS]]
    sink = io.StringIO()
    start = time.perf_counter()
    with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
        code = cli_main(["compare", *models, "--tile", "256x256", "-o", str(out), "--overwrite", *extra])
    elapsed = time.perf_counter() - start
    if code != 0:
        raise SystemExit(f"compare failed: {sink.getvalue()}")
    return elapsed


def main() -> int:
    out = Path(tempfile.mkdtemp()) / "grid.png"
    run([], out)  # warm the caches of the file system and the shader compiler
    print("phongpack compare, 5 bundled models x 3 variants, 256x256 tiles (best of 3):")
    print(f"{'columns':<28} {'tiles':>5} {'seconds':>8}")
    for name, extra in CASES.items():
        tiles = 5 * (3 + 3 * ("--oracle" in extra) + 3 * ("--diff" in extra) + ("--pyrender" in extra))
        best = min(run(extra, out) for _ in range(3))
        print(f"{name:<28} {tiles:>5} {best:>8.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
