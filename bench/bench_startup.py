"""Benchmark: start-up of the command line and the time to the first frame.

1. Wall time of `phongpack --help`, `phongpack --version` and `phongpack info`, each in a fresh
   interpreter (`python -m phongpack`, what a user's shell pays), next to a bare `python -c pass`
   (the floor). Median of N runs (default 9).
2. Time to the first frame: a fresh process imports phongpack, makes a Renderer and renders
   models/sphere_high.obj at 512x512 with phong (`r.render(path, Scene(...), shading="phong")`).
   Median of --frames fresh processes (default 7), timed inside the process from its first line
   (interpreter start-up excluded, as bench_render.py's figure) and as wall time (included).
3. The same work split into stages, each timed with time.perf_counter inside one process:
   import (NumPy, trimesh with the SciPy and networkx it imports, phongpack with moderngl),
   context, load, compile, first draw (uniforms, upload, draw, read-back). The table gives each
   stage's median over the --frames processes.

The child processes write bytecode (PYTHONDONTWRITEBYTECODE is dropped for them and a warm-up
run fills __pycache__), as an installed package's imports do; with the flag set and no
__pycache__, phongpack's own modules are compiled at every start. Mesa keeps llvmpipe's
compiled shaders in its disk cache (~/.cache/mesa_shader_cache), so the warm-up run also makes
the first draw a cache hit; --cold-shaders repeats 2 and 3 with MESA_SHADER_CACHE_DISABLE=true,
which shows what llvmpipe's JIT of the program costs on a machine that never drew it.

--overlap times, interleaved with 2, the same first frame with `import trimesh` started in a
thread before `import phongpack` and joined after the Renderer is made: whether the import can
overlap the EGL context (it cannot much: both hold the GIL).

A benchmark, not a test: nothing here asserts on time.
    python bench/bench_startup.py [N] [--frames 7] [--cold-shaders] [--overlap]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "sphere_high.obj"

COMMANDS = {
    "python -c pass": ["-c", "pass"],
    "phongpack --help": ["-m", "phongpack", "--help"],
    "phongpack --version": ["-m", "phongpack", "--version"],
    "phongpack info": ["-m", "phongpack", "info"],
}

# What a user writes; the child prints the seconds from its first line to the frame.
FIRST_FRAME = f"""\
import time; start = time.perf_counter()
import phongpack
r = phongpack.Renderer()
r.render({str(MODEL)!r}, phongpack.Scene(width=512, height=512), shading="phong")
print(time.perf_counter() - start)
"""

# The same frame, with trimesh imported in a thread while phongpack imports and makes the context.
FIRST_FRAME_OVERLAP = FIRST_FRAME.replace(
    "import phongpack\n",
    "import threading; t = threading.Thread(target=__import__, args=('trimesh',)); t.start()\n"
    "import phongpack\n", 1).replace("r = phongpack.Renderer()\n", "r = phongpack.Renderer()\nt.join()\n", 1)

# The same work in stages (render = resolve + programs_for + render_spec, done one by one here).
# The SciPy subpackages (and networkx) that `import trimesh` loads are imported first, so that
# their share shows apart from trimesh's own; the sum is the same import.
STAGES = f"""\
import json, time
T = time.perf_counter
t = [T()]
import numpy; t.append(T())
for name in ("constants", "fft", "linalg", "ndimage", "optimize", "sparse", "spatial", "special"):
    try:
        __import__("scipy." + name)
    except ImportError:  # trimesh runs without SciPy: then the row is 0
        pass
t.append(T())
try:
    import networkx
except ImportError:
    pass
t.append(T())
import trimesh; t.append(T())
import phongpack, moderngl
from phongpack.model.program import ProgramSpec
Renderer = phongpack.Renderer; t.append(T())
r = Renderer(); t.append(T())
loaded = phongpack.load_mesh({str(MODEL)!r}); t.append(T())
spec = ProgramSpec(shading="phong")
loaded, frame = r.resolve(loaded, phongpack.Scene(width=512, height=512))
r.programs_for(spec, loaded, len(frame.lights)); t.append(T())
r.render_spec(loaded, frame, spec); t.append(T())
print(json.dumps([b - a for a, b in zip(t, t[1:])]))
"""
STAGE_NAMES = ("import numpy", "import scipy (trimesh's)", "import networkx (trimesh's)", "import trimesh (the rest)",
               "import phongpack + moderngl", "context (EGL)", "load (trimesh OBJ)", "compile (phong program)",
               "first draw + read-back")


def seconds(args: list[str], env: dict[str, str]) -> float:
    """Wall time of one ``python ARGS`` (interpreter start-up included)."""
    start = time.perf_counter()
    subprocess.run([sys.executable, *args], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def child(code: str, env: dict[str, str]) -> tuple[float, str]:
    """Run ``python -c CODE``: (wall seconds, its stdout)."""
    start = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
    return time.perf_counter() - start, out


def first_frame(env: dict[str, str], runs: int, title: str) -> None:
    """Print the median time to the first frame and the stage table over ``runs`` processes."""
    child(FIRST_FRAME, env)  # warm-up: file cache, __pycache__, Mesa's shader cache
    inside, wall = [], []
    for _ in range(runs):
        w, out = child(FIRST_FRAME, env)
        inside.append(float(out))
        wall.append(w)
    print(f"\ntime to first frame ({title}; 512x512 phong, {MODEL.name}; median of {runs} fresh processes)")
    print(f"  inside the process: {statistics.median(inside):.3f} s  (min {min(inside):.3f}, max {max(inside):.3f})")
    print(f"  wall, interpreter start-up included: {statistics.median(wall):.3f} s")
    stages = [json.loads(child(STAGES, env)[1]) for _ in range(runs)]
    medians = [statistics.median(s[i] for s in stages) for i in range(len(STAGE_NAMES))]
    total = statistics.median(sum(s) for s in stages)
    print(f"  {'stage':<30} {'median ms':>10} {'share':>7}")
    for name, value in zip(STAGE_NAMES, medians):
        print(f"  {name:<30} {value * 1e3:>10.1f} {value / total:>6.0%}")
    print(f"  {'total (median of the sums)':<30} {total * 1e3:>10.1f}")


def overlap(env: dict[str, str], runs: int) -> None:
    """Print the median first frame with and without the threaded trimesh import, taking turns."""
    assert FIRST_FRAME_OVERLAP.count("t.join()") == 1 and FIRST_FRAME_OVERLAP.count("t.start()") == 1
    child(FIRST_FRAME, env)
    child(FIRST_FRAME_OVERLAP, env)
    plain, threaded = [], []
    for _ in range(runs):
        plain.append(float(child(FIRST_FRAME, env)[1]))
        threaded.append(float(child(FIRST_FRAME_OVERLAP, env)[1]))
    print(f"\nfirst frame, {runs} fresh processes each, taking turns (load average {os.getloadavg()[0]:.1f}):")
    print(f"  as written:                      median {statistics.median(plain):.3f} s  (min {min(plain):.3f})")
    print(f"  trimesh imported in a thread:    median {statistics.median(threaded):.3f} s  (min {min(threaded):.3f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="?", type=int, default=9, help="runs per command-line figure")
    parser.add_argument("--frames", type=int, default=7, help="fresh processes per first-frame figure")
    parser.add_argument("--cold-shaders", action="store_true",
                        help="also measure with Mesa's shader disk cache off (llvmpipe compiles the program)")
    parser.add_argument("--overlap", action="store_true",
                        help="also time the first frame with trimesh imported in a thread, taking turns")
    args = parser.parse_args()
    # This checkout's package wins over an installed one.
    paths = [str(ROOT / "harness"), *filter(None, [os.environ.get("PYTHONPATH")])]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(paths))
    for name, argv in COMMANDS.items():
        seconds(argv, env)  # warm the file cache
        times = [seconds(argv, env) for _ in range(args.runs)]
        print(f"{name:<20} median {statistics.median(times):.3f} s  (min {min(times):.3f}, max {max(times):.3f}, {args.runs} runs)")
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # as an installed package: imports from bytecode
    first_frame(env, args.frames, "bytecode cached, Mesa shader cache warm")
    if args.cold_shaders:
        first_frame(dict(env, MESA_SHADER_CACHE_DISABLE="true"), args.frames, "Mesa shader cache off")
    if args.overlap:
        overlap(env, max(args.frames, 11))


if __name__ == "__main__":
    main()
