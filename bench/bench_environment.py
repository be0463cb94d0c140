"""Benchmark: the environment variants on the GPU renderer and in the oracle, in one run.

1. Frames per second of mirror, glass, dispersion and Phong with reflectivity 0.5 next to
   blinn-phong (and phong, reflectivity 0), each with its ratio to blinn-phong, at 512x512 and
   1024x1024, on models/sphere_high.obj and the Stanford bunny (PHONGPACK_EXTRA_MODELS/bunny.ply,
   when there): the default scene (its 3 lights) in the checker environment (256 texels a side).
   Every frame is Renderer.render_frame as a user's render runs it: draw, GL finish, readback.
   The contenders take turns in rounds (shuffled order), two warm-up frames before each timing
   are left out; medians (and the fastest round) are printed, by wall and by the process's CPU
   time (llvmpipe's threads included: on a machine other jobs load, the CPU ratio moves less).
   Beside them, programs that split the cost (see split_programs): "flat" (phong.vert and a
   fragment that writes the normal: rasterising, varyings and readback), "lookups xK" (the
   mirror with K cube lookups a fragment: what one lookup costs), and glass and dispersion
   with the lookup replaced by arithmetic ("no-env": the optics alone); and mirror and dispersion
   with seamless cube filtering off ("seamless off": what seamless filtering costs on this GL).
   Then mirror and dispersion with cube faces of 64, 256 and 1024 texels (memory traffic).
2. The oracle's cube sampler (CubeMap.sample, float64): samples per second for faces of 64, 256
   and 1024 texels, seamless filtering off and on, random directions; with contrast=True as
   shade_details asks for it; and the face selection alone.
3. The oracle's shade_details, pixels per second, per environment variant at 512x512 (GPU
   visibility from the renderer's ID pass, outside the timing), blinn-phong beside it.

A benchmark, not a test: nothing here asserts on time.

    PHONGPACK_EXTRA_MODELS=/path/to/meshes python bench/bench_environment.py [--seconds 1.5] [--rounds 5]
    python bench/bench_environment.py --quick    # 512x512, the sphere, shorter figures
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "harness"))
sys.path.insert(0, str(ROOT / "bench"))

import phongpack  # noqa: E402
from bench_render import image_size, shuffled_rounds  # noqa: E402
from phongpack.model.program import ProgramSpec  # noqa: E402
from phongpack.model.scene import Environment, Material, Scene  # noqa: E402
from phongpack.gl.shaders import program_sources, variant_defines  # noqa: E402
from phongpack.reference.environment import CubeMap, bake, select_face  # noqa: E402
from phongpack.reference.oracle import shade_details  # noqa: E402

#: The environment every figure uses (the scene default's checker, 256 texels a side).
CHECKER = Environment("procedural", "checker")
#: Reflectivity of the "phong refl" contender: half lit, half mirror.
REFLECTIVITY = 0.5
#: The shipped contenders: label -> (shading, whether the scene has reflectivity 0.5).
SHIPPED = {
    "blinn-phong": ("blinn-phong", False),
    "phong": ("phong", False),
    "phong refl 0.5": ("phong", True),
    "mirror": ("mirror", False),
    "glass": ("glass", False),
    "dispersion": ("dispersion", False),
}
#: Cube face sizes of environment_size_table.
ENV_SIZES = (64, 256, 1024)
#: The lookup counts of the "lookups xK" split programs.
LOOKUP_COUNTS = (1, 2, 6)

_LOOKUP = "return texture(u_environment, d).rgb;"
_MIRROR = "return pp_environment(reflect(-v, n));"
#: pp_dispersion as shipped: the reflected ray looked up once for the three channels.
_DISPERSION = """vec3 reflected = pp_mirror(pp_facing_normal(n), v);
    return vec3(pp_glass_with(n, v, ior.r, reflected).r, pp_glass_with(n, v, ior.g, reflected).g,
                pp_glass_with(n, v, ior.b, reflected).b);"""
#: The same colour with each channel looking the reflected ray up again (nine lookups a pixel,
#: as an earlier pp_dispersion did): what sharing it saves.
_DISPERSION_PER_CHANNEL = "return vec3(pp_glass(n, v, ior.r).r, pp_glass(n, v, ior.g).g, pp_glass(n, v, ior.b).b);"


def models() -> list[Path]:
    """sphere_high.obj, and the bunny when PHONGPACK_EXTRA_MODELS holds bunny.ply."""
    out = [ROOT / "models" / "sphere_high.obj"]
    extra = os.environ.get("PHONGPACK_EXTRA_MODELS")
    if extra and (Path(extra) / "bunny.ply").is_file():
        out.append(Path(extra) / "bunny.ply")
    return out


def scenes(width: int, height: int) -> tuple[Scene, Scene]:
    """(plain, reflecting): the default scene (camera and 3 lights framed on the model) in the
    checker environment, and the same with only the material's reflectivity set to 0.5."""
    plain = Scene(environment=CHECKER, width=width, height=height)
    reflecting = replace(plain, material=Material(reflectivity=REFLECTIVITY), material_keys=frozenset({"reflectivity"}))
    return plain, reflecting


def split_programs(renderer: phongpack.Renderer) -> dict:
    """Programs that split an environment variant's cost, each phong.vert and a fragment stage
    derived from glsl/environment.frag by one textual substitution (not shaders to use):

    - flat: writes the normal; what every contender pays (raster, varyings, readback).
    - lookups xK: the mirror summing K lookups along K directions 0.002 apart near r (distinct,
      so the compiler cannot merge them; they read mostly the texels the first one reads).
    - lookups x6 spread: six lookups along directions far apart (other texels, often other
      faces): whether texels shared between the lookups (memory) make x6 cheap.
    - lookups x6 same: six lookups along one direction: as cheap as x1 when the compiler
      merges identical lookups.
    - dispersion r per channel: each channel looks the reflected ray up again
      (_DISPERSION_PER_CHANNEL), against the shipped single lookup.
    - glass / dispersion no-env: pp_environment(d) returns 0.5 + 0.5 d, no texture: the optics'
      arithmetic alone (the compiler may then drop the arithmetic of channels never used).
    """
    vertex, _ = program_sources(renderer.glsl_dir, "phong", variant_defines("phong", None, renderer.max_lights))
    _, mirror = program_sources(renderer.glsl_dir, "mirror", variant_defines("mirror", None, 0))
    out = {}
    flat = mirror.text.replace("vec3 result = pp_mirror(pp_facing_normal(n), v);", "vec3 result = 0.5 + 0.5 * n;")
    if flat == mirror.text:
        raise SystemExit("bench_environment: glsl/environment.frag changed; update split_programs")
    out["flat"] = renderer.cached_program("bench-env-flat", vertex.text, flat)
    for k in LOOKUP_COUNTS:
        terms = " + ".join(f"pp_environment(r + vec3({0.002 * i:.3f}))" for i in range(k))
        body = f"vec3 r = reflect(-v, n); return ({terms}) / {k}.0;"
        text = mirror.text.replace(_MIRROR, body)
        if text == mirror.text:
            raise SystemExit("bench_environment: chunks/environment.glsl changed; update split_programs")
        out[f"lookups x{k}"] = renderer.cached_program(f"bench-env-lookups-{k}", vertex.text, text)
    same = mirror.text.replace(_MIRROR, "vec3 r = reflect(-v, n); return (" + " + ".join(["pp_environment(r)"] * 6)
                               + ") / 6.0;")
    out["lookups x6 same"] = renderer.cached_program("bench-env-lookups-same", vertex.text, same)
    terms = " + ".join(f"pp_environment(r + vec3({0.3 * i:.1f}, {-0.2 * i:.1f}, {0.1 * i:.1f}))" for i in range(6))
    spread = mirror.text.replace(_MIRROR, f"vec3 r = reflect(-v, n); return ({terms}) / 6.0;")
    out["lookups x6 spread"] = renderer.cached_program("bench-env-lookups-spread", vertex.text, spread)
    _, dispersion = program_sources(renderer.glsl_dir, "dispersion", variant_defines("dispersion", None, 0))
    per_channel = dispersion.text.replace(_DISPERSION, _DISPERSION_PER_CHANNEL)
    if per_channel == dispersion.text:
        raise SystemExit("bench_environment: chunks/environment.glsl changed; update split_programs")
    out["dispersion r per channel"] = renderer.cached_program("bench-env-dispersion-per-channel", vertex.text,
                                                              per_channel)
    for shading in ("glass", "dispersion"):
        _, fragment = program_sources(renderer.glsl_dir, shading, variant_defines(shading, None, 0))
        text = fragment.text.replace(_LOOKUP, "return 0.5 + 0.5 * d;")
        if text == fragment.text:
            raise SystemExit("bench_environment: chunks/environment.glsl changed; update split_programs")
        out[f"{shading} no-env"] = renderer.cached_program(f"bench-env-noenv-{shading}", vertex.text, text)
    return out


def unseamless(renderer: phongpack.Renderer, draw):
    """``draw()`` with GL_TEXTURE_CUBE_MAP_SEAMLESS turned off after the renderer turns it on
    (its Environments.bind, on every frame): what seamless filtering costs. Not a way to render:
    the oracle assumes seamless filtering."""
    from phongpack.gl.background import GL_TEXTURE_CUBE_MAP_SEAMLESS

    environments = renderer.environments
    bind = environments.bind

    def bind_then_off(*args):
        bind(*args)
        renderer.ctx.disable_direct(GL_TEXTURE_CUBE_MAP_SEAMLESS)

    environments.bind = bind_then_off  # on the instance, for this draw only
    try:
        return draw()
    finally:
        del environments.bind


def gpu_table(renderer: phongpack.Renderer, args) -> None:
    """Part 1: frames per second per model and size (see the module docstring)."""
    print(f"GPU: frames/s, render_frame (draw + finish + readback), default scene (3 lights), checker "
          f"environment; {args.rounds} interleaved rounds of {args.seconds / args.rounds:.2f} s per contender, "
          f"2 warm-up frames each left out; median (fastest round); ratios are medians of per-round ratios")
    splits = split_programs(renderer)
    for path in args.models:
        base = phongpack.load_mesh(path)
        for width, height in args.sizes:
            plain_scene, refl_scene = scenes(width, height)
            loaded, plain = renderer.resolve(base, plain_scene)
            _, reflecting = renderer.resolve(base, refl_scene)
            contenders = {label: (lambda s=shading, f=(reflecting if refl else plain):
                                  renderer.render_frame(loaded, f, ProgramSpec(shading=s)))
                          for label, (shading, refl) in SHIPPED.items()}
            contenders.update({label: (lambda p=program: renderer.render_frame(loaded, plain, p))
                               for label, program in splits.items()})
            for shading in ("mirror", "dispersion"):
                contenders[f"{shading} seamless off"] = lambda s=shading: unseamless(
                    renderer, lambda: renderer.render_frame(loaded, plain, ProgramSpec(shading=s)))
            for fn in contenders.values():
                fn()  # compile, upload the mesh and the cube map, make the framebuffer
            covered = int(np.count_nonzero(contenders["flat"]()[..., 3] > 0))
            wall, cpu = shuffled_rounds(contenders, args.seconds, args.rounds, width * 31 + height + len(base.faces))
            print(f"\n{path.name} ({len(base.faces)} triangles) {width}x{height}, {covered} px covered, "
                  f"{len(plain.lights)} lights; load average {os.getloadavg()[0]:.1f}")
            print(f"{'program':>23} {'fps':>8} {'(fastest)':>10} {'ms/frame':>9} {'cpu ms':>7} {'/ blinn (wall)':>15} "
                  f"{'(cpu)':>7} {'cpu ms over flat':>17}")
            ref_wall, ref_cpu = np.array(wall["blinn-phong"]), np.array(cpu["blinn-phong"])
            ms = {name: 1e3 / float(np.median(values)) for name, values in wall.items()}
            # The split is read off CPU time: what a frame costs this process, which other jobs
            # on the machine move far less than the wall time.
            cms = {name: 1e3 / float(np.median(values)) for name, values in cpu.items()}
            for name in contenders:
                w, c = np.array(wall[name]), np.array(cpu[name])
                print(f"{name:>23} {np.median(w):>8.1f} {f'({w.max():.1f})':>10} {ms[name]:>9.2f} {cms[name]:>7.2f} "
                      f"{np.median(w / ref_wall):>14.2f}x {np.median(c / ref_cpu):>6.2f}x {cms[name] - cms['flat']:>17.2f}")
            over = {name: cms[name] - cms["flat"] for name in cms}
            print(f"  split (cpu ms over flat): lookups x1 {over['lookups x1']:.2f}, each further lookup "
                  f"~{(over['lookups x6'] - over['lookups x1']) / 5.0:.2f} ((x6 - x1) / 5), spread "
                  f"~{(over['lookups x6 spread'] - over['lookups x1']) / 5.0:.2f}, x6 same / x1 "
                  f"{over['lookups x6 same'] / max(over['lookups x1'], 1e-9):.2f}x; glass = optics "
                  f"{over['glass no-env']:.2f} + lookups {cms['glass'] - cms['glass no-env']:.2f}; dispersion = optics "
                  f"{over['dispersion no-env']:.2f} + lookups {cms['dispersion'] - cms['dispersion no-env']:.2f}; "
                  f"dispersion / glass {over['dispersion'] / max(over['glass'], 1e-9):.2f}x; dispersion with r per "
                  f"channel / as shipped {over['dispersion r per channel'] / max(over['dispersion'], 1e-9):.2f}x",
                  flush=True)


def environment_size_table(renderer: phongpack.Renderer, args) -> None:
    """Frames per second of mirror and dispersion per cube face size (the default scene, the
    first of --sizes): what the texels' memory traffic costs, as the faces outgrow the caches."""
    width, height = args.sizes[0]
    print(f"\nGPU by cube face size (checker, S texels a side; default 256), {width}x{height}, same timing; "
          "fps median (cpu ms/frame)")
    print(f"{'model':>16} {'variant':>11} " + " ".join(f"{f'S={size}':>16}" for size in ENV_SIZES))
    for path in args.models:
        base = phongpack.load_mesh(path)
        contenders = {}
        for size in ENV_SIZES:
            scene = replace(scenes(width, height)[0], environment=replace(CHECKER, size=size))
            loaded, frame = renderer.resolve(base, scene)
            for shading in ("mirror", "dispersion"):
                contenders[shading, size] = lambda l=loaded, f=frame, s=shading: renderer.render_frame(
                    l, f, ProgramSpec(shading=s))
        for fn in contenders.values():
            fn()  # bake and upload each environment
        wall, cpu = shuffled_rounds(contenders, args.seconds, args.rounds, len(base.faces))
        for shading in ("mirror", "dispersion"):
            cells = [f"{np.median(wall[shading, size]):.1f} ({1e3 / np.median(cpu[shading, size]):.1f})"
                     for size in ENV_SIZES]
            print(f"{path.name:>16} {shading:>11} " + " ".join(f"{cell:>16}" for cell in cells), flush=True)


def median_fastest(fn, repeats: int) -> tuple[float, float]:
    """(median, smallest) wall seconds of ``repeats`` calls of ``fn``."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times)), min(times)


def sampler_table(args) -> None:
    """Part 2: CubeMap.sample throughput per face size and seamless filtering."""
    rng = np.random.default_rng(0)
    directions = rng.normal(size=(args.directions, 3))
    print(f"\noracle cube sampler, {args.directions:,} random directions, baked checker faces, float64; "
          f"median (fastest) of {args.repeats} calls, Msamples/s")
    print(f"{'S':>5} {'build s':>8} {'select_face':>16} {'seamless':>9} {'sample':>16} {'sample+contrast':>16}")
    for size in args.cube_sizes:
        faces = bake("checker", size)
        build, _ = median_fastest(lambda: CubeMap(faces), 1)  # the borders, once per environment
        cube = CubeMap(faces)
        select_t, select_best = median_fastest(lambda: select_face(directions), args.repeats)
        for seamless in (False, True):
            plain_t, plain_best = median_fastest(lambda: cube.sample(directions, seamless), args.repeats)
            contrast_t, contrast_best = median_fastest(lambda: cube.sample(directions, seamless, contrast=True),
                                                       args.repeats)
            rate = lambda t: len(directions) / t / 1e6  # noqa: E731
            print(f"{size:>5} {build:>8.3f} {f'{rate(select_t):.1f} ({rate(select_best):.1f})':>16} {str(seamless):>9} "
                  f"{f'{rate(plain_t):.1f} ({rate(plain_best):.1f})':>16} "
                  f"{f'{rate(contrast_t):.1f} ({rate(contrast_best):.1f})':>16}")


def sampling_share(fn) -> tuple[float, int]:
    """(share of ``fn()``'s wall time spent in CubeMap.sample, directions it sampled), from one
    run with the method wrapped (not one of the timed runs)."""
    spent, rows = [0.0], [0]
    original = CubeMap.sample

    def counted(self, directions, *args, **kwargs):
        start = time.perf_counter()
        try:
            return original(self, directions, *args, **kwargs)
        finally:
            spent[0] += time.perf_counter() - start
            rows[0] += len(directions)

    CubeMap.sample = counted
    try:
        start = time.perf_counter()
        fn()
        total = time.perf_counter() - start
    finally:
        CubeMap.sample = original
    return spent[0] / total, rows[0]


def oracle_table(renderer: phongpack.Renderer, args) -> None:
    """Part 3: shade_details pixels per second per variant (visibility from the ID pass, untimed)."""
    width, height = args.oracle_size
    print(f"\noracle shade_details, {width}x{height}, GPU visibility (ID pass, not timed), checker environment; "
          f"{args.repeats} interleaved rounds, median (fastest); samples/px: CubeMap.sample rows per pixel, "
          f"in sample: its share of the time (one more run, instrumented)")
    print(f"{'model':>16} {'variant':>15} {'pixels':>7} {'samples/px':>10} {'in sample':>9} {'s':>16} {'Mpx/s':>7} {'/ blinn s':>9}")
    for path in args.models:
        base = phongpack.load_mesh(path)
        plain_scene, refl_scene = scenes(width, height)
        jobs = {}
        for label, (shading, refl) in SHIPPED.items():
            if label == "phong":
                continue  # the same work as blinn-phong in the oracle
            loaded, frame = renderer.resolve(base, refl_scene if refl else plain_scene)
            vis = renderer.id_pass(loaded, frame)
            jobs[label] = (lambda l=loaded, f=frame, v=vis, s=shading: shade_details(l, f, v, s), int(vis.covered.sum()))
        for fn, _ in jobs.values():
            fn()  # the cube map is baked on first use: not part of a shading's cost
        times: dict[str, list[float]] = {label: [] for label in jobs}
        for _ in range(args.repeats):
            for label, (fn, _) in jobs.items():
                start = time.perf_counter()
                fn()
                times[label].append(time.perf_counter() - start)
        ref = float(np.median(times["blinn-phong"]))
        for label, (fn, pixels) in jobs.items():
            t = float(np.median(times[label]))
            share, rows = sampling_share(fn)
            print(f"{path.name:>16} {label:>15} {pixels:>7} {rows / pixels:>10.2f} {100 * share:>8.0f}% "
                  f"{f'{t:.3f} ({min(times[label]):.3f})':>16} {pixels / t / 1e6:>7.2f} {t / ref:>8.2f}x")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.5, help="GPU: time per figure, split over the rounds")
    parser.add_argument("--rounds", type=int, default=5, help="GPU: rounds the contenders take turns in")
    parser.add_argument("--sizes", type=image_size, nargs="+", help="GPU: N or WxH; default 512 1024 (--quick: 512)")
    parser.add_argument("--quick", action="store_true",
                        help="a fast run: 512x512, the sphere only, shorter figures, smaller sampler runs")
    parser.add_argument("--only", choices=("gpu", "sampler", "oracle"), nargs="+",
                        help="run only these parts (default: all three)")
    args = parser.parse_args()
    parts = set(args.only or ("gpu", "sampler", "oracle"))
    args.sizes = args.sizes or ([(512, 512)] if args.quick else [(512, 512), (1024, 1024)])
    args.models = models()[:1] if args.quick else models()
    if args.quick:
        if args.seconds == parser.get_default("seconds"):
            args.seconds = 0.3
        if args.rounds == parser.get_default("rounds"):
            args.rounds = 3
    args.cube_sizes = (64, 256) if args.quick else (64, 256, 1024)
    args.directions = 100_000 if args.quick else 1_000_000
    args.repeats = 2 if args.quick else 5
    args.oracle_size = (256, 256) if args.quick else (512, 512)
    with phongpack.Renderer(backend="egl") as renderer:
        print(f"GL: {renderer.info['GL_RENDERER']}; {os.cpu_count()} CPUs; load average {os.getloadavg()[0]:.1f}")
        if "gpu" in parts:
            gpu_table(renderer, args)
            environment_size_table(renderer, args)
        if "sampler" in parts:
            sampler_table(args)
        if "oracle" in parts:
            oracle_table(renderer, args)
    print(f"\nload average at the end {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
