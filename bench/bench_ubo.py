"""Benchmark: the light data as uniform arrays against one std140 block (``export --lights ubo``).

Frames per second of each lit variant (gouraud, phong, blinn-phong) with 1, 4 and 16 point
lights, each drawn by two exports of the same variant at MAX_LIGHTS = the light count:

    arrays   phongpack export VARIANT --max-lights N                (uniform arrays)
    ubo      phongpack export VARIANT --max-lights N --lights ubo   (the PPLights block)
    arrays'  the arrays program timed again: the noise of the measurement

every frame Renderer.render_frame as a user's render runs it (uniforms or the block's buffer
set, draw, GL finish, readback) on models/sphere_high.obj at 512x512. It checks first that the
two exports draw the same pixels (they must: only where the shader loads the lights from
differs). The question it answers: does reading the lights from a uniform block change what
llvmpipe's per-lane uniform reads cost (its default uniforms and its blocks are both constant
buffers to gallium; the block's loads may be laid out or cached differently)?

Before the figures, where Mesa prints its NIR (MESA_GLSL=dump; llvmpipe does), the load
intrinsics of each export's compiled program are counted: gallium lowers a program's default
uniforms to constant buffer 0, so both exports read the lights with load_ubo, the block from
buffer 1; the same count says the block changes where the loads read, not how many there are.

The three contenders of one (variant, lights) take turns in rounds (shuffled order,
bench_render.shuffled_rounds), two warm-up frames before each timing left out; printed: the
median fps (and the fastest round's) of each, and ubo / arrays and arrays' / arrays: the median
of per-round ratios by wall time and by the process's CPU time (llvmpipe's threads included),
and the ratio of the fastest rounds. The CPU ratio is the figure to read on a busy machine.

A benchmark, not a test: nothing here asserts on time.

    python bench/bench_ubo.py [--seconds 2] [--rounds 8] [--lights 1 4 16] [--sizes 512]
    python bench/bench_ubo.py --quick     # 128x128, short figures (tests/test_bench_ubo.py)
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "harness"))
sys.path.insert(0, str(ROOT / "bench"))

import phongpack  # noqa: E402
from bench_render import VARIANTS, image_size, lights_for, shuffled_rounds  # noqa: E402
from phongpack.gl.export import ExportSpec, write_export  # noqa: E402
from phongpack.model.camera import bounding_sphere, frame_camera  # noqa: E402
from phongpack.model.frame import resolve_frame  # noqa: E402
from phongpack.model.program import load_program_table  # noqa: E402
from phongpack.model.scene import Scene  # noqa: E402

#: The contenders of each (variant, lights): the arrays export, the UBO export, the arrays again.
ROWS = ("arrays", "ubo", "arrays'")


def exports(scratch: Path, shading: str, count: int) -> dict:
    """Row -> the ProgramSpec of ``shading``'s export at MAX_LIGHTS ``count`` in ``scratch``
    (arrays' is arrays), written there the first time."""
    specs = {}
    for lights in ("arrays", "ubo"):
        folder = scratch / f"{shading}-{count}-{lights}"
        if not folder.is_dir():  # written once: the NIR count and the timings read the same files
            write_export(ExportSpec(shading, max_lights=count, lights=lights), folder)
        specs[lights] = load_program_table(folder / f"{shading}.toml")[0]
    specs["arrays'"] = specs["arrays"]
    return specs


NIR_MARKER = "@@bench_ubo"


def nir_dump(folder: Path) -> int:
    """The hidden --nir-dump mode: compile every export under ``folder`` (one folder per export),
    each after a marker line on stderr, where Mesa prints the NIR under MESA_GLSL=dump."""
    with phongpack.Renderer(backend="egl", max_lights=16) as renderer:
        for table in sorted(folder.glob("*/*.toml")):
            spec = load_program_table(table)[0]
            print(f"{NIR_MARKER} {table.parent.name}", file=sys.stderr, flush=True)
            renderer.programs.get_files(spec.vertex, spec.fragment)
    return 0


def nir_loads(scratch: Path) -> dict[str, dict[str, int]]:
    """Export folder name -> load intrinsic -> how many the NIR Mesa printed for it holds (all its
    stages and passes); empty where this GL prints none."""
    env = dict(os.environ, MESA_GLSL="dump", MESA_SHADER_CACHE_DISABLE="true")
    got = subprocess.run([sys.executable, __file__, "--nir-dump", str(scratch)], capture_output=True, text=True,
                         env=env, timeout=600)
    counts: dict[str, dict[str, int]] = {}
    current = None
    for line in (got.stdout + got.stderr).splitlines():
        if line.startswith(NIR_MARKER):
            current = counts.setdefault(line.split()[1], {})
        elif current is not None:
            for name in re.findall(r"intrinsic (load_ubo|load_uniform|load_const)\b", line):
                current[name] = current.get(name, 0) + 1
    return {k: v for k, v in counts.items() if v}


def ratios(wall: dict, cpu: dict, row: str, ref: str = "arrays") -> tuple[float, float, float]:
    """(wall, cpu, best) ratio of ``row``'s frames per second to ``ref``'s: the medians of the
    per-round ratios, and the ratio of the fastest rounds (above 1: ``row`` is faster)."""
    return (float(np.median(np.array(wall[row]) / np.array(wall[ref]))),
            float(np.median(np.array(cpu[row]) / np.array(cpu[ref]))),
            max(wall[row]) / max(wall[ref]))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="time per figure, split over the rounds")
    parser.add_argument("--rounds", type=int, default=8, help="rounds the contenders take turns in")
    parser.add_argument("--sizes", type=image_size, nargs="+", help="N or WxH; default 512 (--quick: 128)")
    parser.add_argument("--lights", type=int, nargs="+", default=[1, 4, 16], help="light counts (default 1 4 16)")
    parser.add_argument("--model", type=Path, default=ROOT / "models" / "sphere_high.obj")
    parser.add_argument("--quick", action="store_true", help="128x128, short figures (seconds)")
    parser.add_argument("--nir-dump", type=Path, help=argparse.SUPPRESS)  # internal: see nir_dump
    args = parser.parse_args()
    if args.nir_dump:
        return nir_dump(args.nir_dump)
    args.sizes = args.sizes or ([(128, 128)] if args.quick else [(512, 512)])
    if args.quick:
        args.seconds = 0.03 if args.seconds == parser.get_default("seconds") else args.seconds
        args.rounds = 2 if args.rounds == parser.get_default("rounds") else args.rounds
    summary: dict[tuple, tuple[float, float, float]] = {}
    with tempfile.TemporaryDirectory(prefix="bench-ubo-") as scratch, \
            phongpack.Renderer(backend="egl", max_lights=max(args.lights)) as renderer:
        print(f"GL: {renderer.info['GL_RENDERER']}; {os.cpu_count()} CPUs; {args.rounds} interleaved rounds of "
              f"{args.seconds / args.rounds:.3f} s per contender, 2 warm-up frames each left out; fps: median "
              f"(fastest round); ratios to arrays: median per-round wall / median per-round cpu / fastest rounds; "
              f"load average {os.getloadavg()[0]:.1f}", flush=True)
        for shading in VARIANTS:
            for count in args.lights:
                exports(Path(scratch), shading, count)
        loads = nir_loads(Path(scratch))
        if not loads:
            print("NIR: not compared (this GL prints no NIR under MESA_GLSL=dump)")
        for shading in VARIANTS:
            for count in args.lights:
                cells = []
                for lights in ("arrays", "ubo"):
                    found = loads.get(f"{shading}-{count}-{lights}", {})
                    cells.append(f"{lights} " + ", ".join(f"{n} {k}" for k, n in sorted(found.items())))
                if loads:
                    print(f"NIR, {shading:>11} {count:>2} lights: " + "; ".join(cells))
        loaded = phongpack.load_mesh(args.model)
        centre, radius = bounding_sphere(loaded.positions)
        for width, height in args.sizes:
            camera = frame_camera(loaded.positions, width, height)
            print(f"\n{args.model.name} ({len(loaded.faces)} triangles) {width}x{height}")
            print(f"{'variant':>11} {'lights':>6} " + "".join(f"{row + ' fps':>18}" for row in ROWS)
                  + f" {'ubo / arrays':>22} {'noise (arrays again)':>22}  pixels")
            for shading in VARIANTS:
                for count in args.lights:
                    frame = resolve_frame(loaded, Scene(camera=camera, lights=lights_for(centre, radius, count),
                                                        width=width, height=height), count)
                    specs = exports(Path(scratch), shading, count)
                    images = {row: renderer.render_frame(loaded, frame, specs[row]) for row in ("arrays", "ubo")}
                    same = np.array_equal(images["arrays"], images["ubo"])
                    contenders = {row: (lambda s=specs[row]: renderer.render_frame(loaded, frame, s)) for row in ROWS}
                    wall, cpu = shuffled_rounds(contenders, args.seconds, args.rounds,
                                                seed=count * 7919 + width * 31 + VARIANTS.index(shading))
                    ubo, noise = ratios(wall, cpu, "ubo"), ratios(wall, cpu, "arrays'")
                    summary[(shading, count, width, height)] = ubo
                    cells = "".join(f"{np.median(wall[row]):>9.1f} ({max(wall[row]):>6.1f})" for row in ROWS)
                    print(f"{shading:>11} {count:>6} {cells} {'{:.3f} / {:.3f} / {:.3f}'.format(*ubo):>22} "
                          f"{'{:.3f} / {:.3f} / {:.3f}'.format(*noise):>22}  {'equal' if same else 'DIFFER'}",
                          flush=True)
    cpu = [v[1] for v in summary.values()]
    print(f"\nubo / arrays by CPU time over every case: median {np.median(cpu):.3f}, range {min(cpu):.3f}..{max(cpu):.3f}")
    if args.quick:
        print("(--quick: figures too short to judge by; run without --quick)")
    print(f"load average at the end {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
