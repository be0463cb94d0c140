"""Benchmark: frames per second of examples/webgl2's plain WebGL2 page in headless Chromium.

Chromium's WebGL2 on SwiftShader (software, like llvmpipe), sphere_high (5,120 triangles) at
512x512 with 1, 4 and 16 lights: each frame clears, draws and reads the RGBA32F target back with
gl.readPixels (which waits for the GPU), timed in the page with performance.now(). Prints the
median frames per second of ``--frames`` frames after ``--warmup`` frames, per variant. A
benchmark, not a test: nothing here asserts on time.

    python bench/bench_webgl2.py [--model models/sphere_high.obj] [--size 512x512] [--frames 30]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "harness"))
sys.path.insert(0, str(ROOT / "examples" / "webgl2"))

import drive  # noqa: E402
from export_scene import scene_json, with_lights  # noqa: E402
from phongpack import Scene, load_mesh  # noqa: E402
from phongpack.model.frame import Frame, resolve_frame  # noqa: E402
from phongpack.model.meshes import LoadedMesh  # noqa: E402
from phongpack.model.variants import DEFAULT_MAX_LIGHTS  # noqa: E402

VARIANTS = ("gouraud", "phong", "blinn-phong")
LIGHTS = (1, 4, 16)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, default=ROOT / "models" / "sphere_high.obj")
    parser.add_argument("--size", default="512x512")
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--warmup", type=int, default=10)
    args = parser.parse_args()
    width, height = (int(v) for v in args.size.lower().split("x"))
    loaded = load_mesh(args.model)
    frame = resolve_frame(loaded, Scene(width=width, height=height), DEFAULT_MAX_LIGHTS)
    with tempfile.TemporaryDirectory(prefix="phongpack-bench-webgl2-") as tmp:
        print_table(args, loaded, frame, width, height, Path(tmp))


def print_table(args: argparse.Namespace, loaded: LoadedMesh, frame: Frame, width: int, height: int,
                scratch: Path) -> None:
    """Write the scene JSONs into ``scratch``, serve it as /scratch/ and print the table."""
    for count in LIGHTS:
        (scratch / f"scene-{count}.json").write_text(json.dumps(scene_json(loaded, with_lights(frame, count))))
    print(f"{args.model.name} ({len(loaded.faces)} triangles) at {width}x{height}, "
          f"median of {args.frames} frames (draw + readPixels), frames per second")
    print(f"{'lights':>6} " + " ".join(f"{v:>12}" for v in VARIANTS))
    renderer = None
    with drive.serve(ROOT, {"/scratch/": scratch}) as base, drive.chromium() as browser:
        for count in LIGHTS:
            row = []
            for variant in VARIANTS:
                url = f"{base}/examples/webgl2/index.html?scene=/scratch/scene-{count}.json&variant={variant}"
                page = drive.open_page(browser, url)
                try:
                    renderer = page.evaluate("() => window.result.renderer")
                    ms = page.evaluate(f"() => window.bench({args.warmup + args.frames})")[args.warmup:]
                finally:
                    page.close()
                row.append(1000.0 / statistics.median(ms))
            print(f"{count:>6} " + " ".join(f"{fps:>12.1f}" for fps in row), flush=True)
    print(f"WebGL renderer: {renderer}")


if __name__ == "__main__":
    main()
