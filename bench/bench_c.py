"""Benchmark: the C example (examples/c) against the harness's Renderer on the same scene.

Both draw sphere_high with the same camera, material and lights through EGL on the same GL,
and each frame includes the read-back of the float image: the C program times N frames of
glDrawElements + glReadPixels itself (``--frames N``, after one warm-up frame; process start,
context and compile are outside), the harness ``Renderer.render(loaded, scene, shading=...)``
as bench/bench_render.py times it. They take turns for ``--rounds`` rounds and each figure is
the median; the fastest single frame of each side is printed too (on a loaded machine the
steadiest figure of the cost). The harness's Python overhead
is harness time / C time - 1 (the aim: under 10%). Only Gouraud draws the same GL work on both
sides: for phong and blinn-phong the harness draws front faces, then back faces, each with the
other culled (docs/harness.md, "How a frame is drawn"), while the example draws once with no
culling, so there the harness can come out faster.
A benchmark, not a test: nothing here asserts on time. It also checks once per figure that
both drew the same image (bit for bit), so the two timed the same work.

    python bench/bench_c.py [--size 512] [--lights 1 4 16] [--seconds 0.5] [--rounds 5]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "harness"))
sys.path.insert(0, str(ROOT / "bench"))
sys.path.insert(0, str(ROOT / "examples" / "c"))

import phongpack  # noqa: E402
from phongpack.model.camera import bounding_sphere, frame_camera  # noqa: E402
from phongpack.model.scene import Material, Scene  # noqa: E402

from bench_render import lights_for  # noqa: E402
import scene_file  # noqa: E402  (examples/c/scene_file.py)

VARIANTS = ("gouraud", "phong", "blinn-phong")
MODEL = ROOT / "models" / "sphere_high.obj"


def scene_text(scene: Scene, variant: str, material: Material) -> str:
    """``scene`` drawn with the 330 ``variant`` files on MODEL, in the C program's format."""
    dist = ROOT / "glsl" / "dist" / "330"
    return scene_file.scene_text(MODEL, dist / f"{variant}.vert", dist / f"{variant}.frag", scene, material)


def read_pfm(path: Path) -> np.ndarray:
    """(H, W, 3) float32, row 0 at the top, of the program's PFM (bottom row first in the file)."""
    _, size, _, pixels = path.read_bytes().split(b"\n", 3)
    width, height = map(int, size.split())
    return np.frombuffer(pixels, dtype="<f4").reshape(height, width, 3)[::-1]


def c_sample(binary: Path, scene_file: Path, out: Path, seconds: float, guess_fps: float) -> tuple[float, float]:
    """(frames per second, fastest frame in ms) the program reports for about ``seconds`` of frames."""
    frames = max(3, int(seconds * guess_fps))
    done = subprocess.run([str(binary), str(scene_file), str(out), "--frames", str(frames)],
                          capture_output=True, text=True, check=True)
    fields = done.stdout.split()
    return float(fields[fields.index("fps") + 1]), float(fields[fields.index("best_ms") + 1])


def harness_sample(fn, seconds: float, warmup: int = 2) -> tuple[float, float]:
    """(frames per second, fastest frame in ms) of ``fn`` over at least ``seconds`` and 3 frames."""
    for _ in range(warmup):
        fn()
    frames, best, start = 0, float("inf"), time.perf_counter()
    while True:
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
        frames += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds and frames >= 3:
            return frames / elapsed, 1e3 * best


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=512)
    parser.add_argument("--lights", type=int, nargs="+", default=[1, 4, 16])
    parser.add_argument("--seconds", type=float, default=0.5, help="per sample")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        subprocess.run(["make", "-s", "-C", str(ROOT / "examples" / "c"), f"BUILD={folder}"], check=True)
        binary = folder / "phongpack_example_gl"
        loaded = phongpack.load_mesh(MODEL)
        centre, radius = bounding_sphere(loaded.positions)
        material = Material()
        with phongpack.Renderer(backend="egl") as ours:
            load = os.getloadavg()
            print(f"GL: {ours.info['GL_RENDERER']}; {os.cpu_count()} CPUs; load average {load[0]:.2f} {load[1]:.2f} "
                  f"{load[2]:.2f}; {MODEL.name} ({len(loaded.faces)} triangles) at {args.size}x{args.size}; "
                  f"median of {args.rounds} interleaved rounds; draw + read-back")
            print(f"{'lights':>6} {'variant':>12} {'C fps':>8} {'harness fps':>12} {'overhead':>9}   "
                  f"{'C best ms':>9} {'harness best ms':>15} {'overhead':>9}  same image")
            for count in args.lights:
                scene = Scene(camera=frame_camera(loaded.positions, args.size, args.size),
                              lights=lights_for(centre, radius, count), material=material,
                              width=args.size, height=args.size)
                for variant in VARIANTS:
                    scene_file, out = folder / "scene.txt", folder / "out.pfm"
                    scene_file.write_text(scene_text(scene, variant, material))
                    expected = ours.render(loaded, scene, shading=variant)
                    c_samples, h_samples = [], []
                    for _ in range(args.rounds):
                        c_samples.append(c_sample(binary, scene_file, out, args.seconds,
                                                  c_samples[-1][0] if c_samples else 100.0))
                        h_samples.append(harness_sample(lambda: ours.render(loaded, scene, shading=variant),
                                                        args.seconds))
                    same = np.array_equal(read_pfm(out), expected[..., :3])
                    c, h = float(np.median([s[0] for s in c_samples])), float(np.median([s[0] for s in h_samples]))
                    bc, bh = min(s[1] for s in c_samples), min(s[1] for s in h_samples)
                    print(f"{count:>6} {variant:>12} {c:>8.1f} {h:>12.1f} {c / h - 1:>+9.1%}   {bc:>9.2f} {bh:>15.2f} "
                          f"{bh / bc - 1:>+9.1%}  {'yes' if same else 'NO'}")
    return 0


if __name__ == "__main__":
    start = time.perf_counter()
    status = main()
    print(f"({time.perf_counter() - start:.0f} s)")
    sys.exit(status)
