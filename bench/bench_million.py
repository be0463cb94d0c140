"""A million triangles end to end: render, check (both visibility sources) and compare, each in
a fresh process, with its wall time and peak resident memory.

The mesh is generated here and never shipped: an icosphere of 1,310,720 triangles, written as
binary PLY to a temporary folder. A benchmark, not a test: nothing here asserts.

    python bench/bench_million.py [--size 512] [--subdivisions 8]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(args: list[str]) -> tuple[float, float, int]:
    """(wall seconds, peak RSS in GB, exit status) of ``python -m phongpack ARGS`` in a fresh process."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "harness")}
    start = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "phongpack", *args], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    elapsed = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode() if proc.stderr else ""
    if proc.returncode not in (0, 1):
        print(f"  {' '.join(args[:2])}: exit {proc.returncode}: {err.strip()[-300:]}")
    return elapsed, usage.ru_maxrss / 1024 / 1024, proc.returncode  # ru_maxrss is in KB on Linux


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=512)
    parser.add_argument("--subdivisions", type=int, default=8, help="icosphere subdivisions (8: 1.31M triangles)")
    args = parser.parse_args()
    import trimesh

    with tempfile.TemporaryDirectory() as tmp:
        mesh = trimesh.creation.icosphere(subdivisions=args.subdivisions)
        path = Path(tmp) / f"icosphere{args.subdivisions}.ply"
        path.write_bytes(trimesh.exchange.ply.export_ply(mesh, encoding="binary", vertex_normal=True))
        size = f"{args.size}x{args.size}"
        print(f"mesh: {path.name}, {len(mesh.faces):,} triangles, {len(mesh.vertices):,} vertices; image {size}; "
              f"{os.cpu_count()} CPUs; each command a fresh process (import, load, context, compile included)")
        print(f"{'command':<44} {'wall s':>7} {'peak RSS GB':>12} {'exit':>5}")
        commands = {
            "render --shading phong": ["render", str(path), "--size", size, "--shading", "phong",
                                       "-o", str(Path(tmp) / "r.npy")],
            "render --shading gouraud": ["render", str(path), "--size", size, "--shading", "gouraud",
                                         "-o", str(Path(tmp) / "g.npy")],
            "check --visibility gpu (3 variants)": ["check", str(path), "--size", size, "--visibility", "gpu"],
            "check --visibility raycast (3 variants)": ["check", str(path), "--size", size, "--visibility", "raycast"],
            "compare --diff (3 variants)": ["compare", str(path), "--diff", "--tile", size,
                                            "-o", str(Path(tmp) / "c.png")],
        }
        for label, command in commands.items():
            wall, rss, code = run(command)
            print(f"{label:<44} {wall:>7.2f} {rss:>12.2f} {code:>5}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
