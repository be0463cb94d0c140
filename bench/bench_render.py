"""Benchmark: phongpack's GPU renderer against pyrender's OffscreenRenderer, in one run.

Both render the same mesh, camera and point lights at the same resolution through EGL, and
each frame includes the readback to a NumPy array. Prints frames per second for each, the
ratio, the same for two lower-bound programs (see bound_program: what no correct per-fragment
shading can beat on this GL), and the time to the first frame (context creation, shader
compilation, first render). A benchmark, not a test: nothing here asserts on time.

    python bench/bench_render.py [--model models/sphere_high.obj] [--seconds 1.5] [--rounds 5]
    python bench/bench_render.py --scale     # the triangle-count table: 5k, 16k, 100k and 1M triangles
    python bench/bench_render.py --quick [--lights 4 16] [--glsl-dirs A B]   # the shaders against the bounds

``--quick`` times only phongpack's variants and the two bounds (no pyrender, no batch, no first
frame) and prints each one's ratio to bound-ours per round, by wall time and by the process's CPU
time (llvmpipe's threads included), then the medians: on a machine other jobs load, the CPU
ratio moves far less than the wall one. ``--glsl-dirs`` adds the three variants compiled from
each folder given (source layout: a copy of glsl/ with one idea applied), all taking turns.

The meshes of ``--scale`` are generated here and never shipped: icospheres of 5,120, 81,920 and
1,310,720 triangles, and the Stanford bunny (16,301) from PHONGPACK_EXTRA_MODELS, else an
icosphere of 20,480; and the bunny subdivided twice (260,816) when it is there.
"""

from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # pyrender: EGL, no display

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "harness"))

import phongpack  # noqa: E402
from phongpack.model.camera import bounding_sphere, frame_camera  # noqa: E402
from phongpack.model.scene import Light, Scene  # noqa: E402


def lights_for(centre: np.ndarray, radius: float, count: int) -> tuple[Light, ...]:
    """``count`` white lights on a ring in front of the model (seeded, reproducible)."""
    rng = np.random.default_rng(count)
    out = []
    for i in range(count):
        angle = 2 * np.pi * i / count
        offset = np.array([np.cos(angle) * 2.5, 1.5 + rng.uniform(-0.5, 0.5), 2.5 + np.sin(angle)]) * radius
        out.append(Light(position=centre + offset, ambient=np.full(3, 0.02), diffuse=np.full(3, 0.8 / count**0.5),
                         specular=np.full(3, 0.5), attenuation=np.array([1.0, 0.0, 0.0])))
    return tuple(out)


#: The light arrays a lower-bound program reads: what any light model needs (a position and a
#: colour), and every light uniform of phongpack's interface (docs/shaders.md).
BOUNDS = {
    "bound-any": ("u_light_diffuse",),
    "bound-ours": ("u_light_diffuse", "u_light_ambient", "u_light_specular", "u_light_attenuation"),
}


def bound_program(renderer, count: int, colours: tuple[str, ...]):
    """A lower bound for per-fragment shading of ``count`` lights on this GL: phong.vert as
    shipped, and a fragment stage that reads u_light_position and the ``colours`` arrays of each
    light once (constant indices) and takes one dot product: no normalisation, no highlight, no
    attenuation. A correct shading that needs those uniforms does more work per fragment. Not a
    shader to use: a yardstick."""
    from phongpack.gl.shaders import program_sources, variant_defines

    vertex, _ = program_sources(renderer.glsl_dir, "phong", variant_defines("phong", None, renderer.max_lights))
    size = max(count, 1)
    declarations = "\n".join(f"uniform vec3 {name}[{size}];" for name in ("u_light_position", *colours))
    terms = "\n".join(f"    c += ({' + '.join(f'{name}[{k}]' for name in colours)})"
                       f" * dot(n, u_light_position[{k}] - v_world_position);" for k in range(count))
    fragment = f"""#version 330 core
{declarations}
in vec3 v_world_position;
in vec3 v_world_normal;
layout(location = 0) out vec4 o_color;
void main() {{
    vec3 n = v_world_normal;
    vec3 c = vec3(0.0);
{terms}
    o_color = vec4(c, 1.0);
}}
"""
    return renderer.cached_program(f"bench-bound-{count}-{len(colours)}", vertex.text, fragment)


VARIANTS = ("gouraud", "phong", "blinn-phong")


def interleaved(contenders: dict, seconds: float, rounds: int) -> dict[str, float]:
    """Median frames per second of each contender over ``rounds`` rounds that take turns, so a
    slow spell of the machine (a shared VM) hits them all alike rather than one of them."""
    samples: dict[str, list[float]] = {name: [] for name in contenders}
    for _ in range(rounds):
        for name, fn in contenders.items():
            samples[name].append(timed(fn, seconds / rounds))
    return {name: float(np.median(values)) for name, values in samples.items()}


def timed(fn, seconds: float, warmup: int = 2) -> float:
    """Frames per second of ``fn`` over at least ``seconds`` (and at least 3 frames)."""
    for _ in range(warmup):
        fn()
    frames, start = 0, time.perf_counter()
    while True:
        fn()
        frames += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds and frames >= 3:
            return frames / elapsed


def first_frame_phongpack(model: Path, size: int) -> float:
    """Seconds from nothing to the first frame in a fresh process (context, compile, render)."""
    code = (f"import time; t=time.perf_counter(); import sys; sys.path.insert(0, {str(ROOT / 'harness')!r}); "
            f"import phongpack; r=phongpack.Renderer(backend='egl'); "
            f"r.render({str(model)!r}, phongpack.Scene(width={size}, height={size})); "
            f"print(time.perf_counter()-t)")
    return float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)


def first_frame_pyrender(model: Path, size: int) -> float:
    """Seconds from nothing to pyrender's first frame in a fresh process."""
    code = (f"import os, time; os.environ['PYOPENGL_PLATFORM']='egl'; t=time.perf_counter(); "
            f"import numpy as np, trimesh, pyrender; m=trimesh.load({str(model)!r}, force='mesh'); "
            f"s=pyrender.Scene(); s.add(pyrender.Mesh.from_trimesh(m, smooth=True)); "
            f"s.add(pyrender.PerspectiveCamera(yfov=0.8), pose=np.array([[1,0,0,0],[0,1,0,0],[0,0,1,3],[0,0,0,1.]])); "
            f"s.add(pyrender.PointLight(intensity=10), pose=np.eye(4)); "
            f"r=pyrender.OffscreenRenderer({size}, {size}); r.render(s); print(time.perf_counter()-t)")
    return float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)


def image_size(text: str) -> tuple[int, int]:
    """``N`` (N x N) or ``WxH``, for --sizes."""
    try:
        width, sep, height = text.lower().partition("x")
        size = (int(width), int(height) if sep else int(width))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected N or WxH (e.g. 512 or 3840x2160); got {text!r}") from None
    if min(size) < 1:
        raise argparse.ArgumentTypeError(f"expected sizes of at least 1 pixel; got {text!r}")
    return size


def batch_figures(model: Path, size: int = 256, views: int = 36) -> None:
    """Frames per second of ``views`` cameras around a model: Renderer.render_many against one
    render call per view, from the file path and from a loaded mesh (medians of 3, interleaved)."""
    from phongpack.model.scene import Camera

    loaded = phongpack.load_mesh(model)
    centre, radius = bounding_sphere(loaded.positions)
    scenes = []
    for k in range(views):
        angle = 2 * np.pi * k / views
        eye = centre + 3.0 * radius * np.array([np.sin(angle), 0.4, np.cos(angle)])
        scenes.append(Scene(camera=Camera(eye=eye, target=centre, up=np.array([0.0, 1.0, 0.0]), near=radius * 0.5,
                                          far=radius * 6.0), width=size, height=size))
    with phongpack.Renderer(backend="egl") as ours:
        contenders = {
            "render_many(path)": lambda: list(ours.render_many(model, scenes)),
            "render(path) per view": lambda: [ours.render(model, s) for s in scenes],
            "render(loaded) per view": lambda: [ours.render(loaded, s) for s in scenes],
        }
        samples: dict[str, list[float]] = {name: [] for name in contenders}
        for name, fn in contenders.items():
            fn()  # warm: programs compiled, framebuffer made
        for _ in range(3):
            for name, fn in contenders.items():
                start = time.perf_counter()
                fn()
                samples[name].append(views / (time.perf_counter() - start))
    print(f"batch: {views} views of {model.name} ({len(loaded.faces)} triangles) at {size}x{size}, phong, frames/s:")
    for name, values in samples.items():
        print(f"  {name:<26} {np.median(values):>8.1f}")


def scale_meshes() -> list[tuple[str, "phongpack.LoadedMesh"]]:
    """(label, mesh) of the triangle-count table, smallest first."""
    import trimesh

    from phongpack.model.meshes import as_loaded

    out = [("icosphere 5k", phongpack.load_mesh(ROOT / "models" / "sphere_high.obj"))]
    extra = os.environ.get("PHONGPACK_EXTRA_MODELS")
    bunny = Path(extra) / "bunny.ply" if extra else None
    if bunny is not None and bunny.is_file():
        loaded = phongpack.load_mesh(bunny)
        out.append(("bunny 16k", loaded))
        big = trimesh.Trimesh(loaded.positions, loaded.faces, process=False).subdivide().subdivide()
        out.append(("bunny x16 261k", as_loaded(big)))
    else:
        out.append(("icosphere 20k", as_loaded(trimesh.creation.icosphere(subdivisions=5))))
    out.append(("icosphere 82k", as_loaded(trimesh.creation.icosphere(subdivisions=6))))
    out.append(("icosphere 1.3M", as_loaded(trimesh.creation.icosphere(subdivisions=8))))
    return sorted(out, key=lambda item: len(item[1].faces))


def scale_table(args) -> int:
    """Frames per second per triangle count, size and light count, next to pyrender."""
    from phongpack.verify import peer

    ours = phongpack.Renderer(backend="egl")
    print(f"GL: {ours.info['GL_RENDERER']}; {os.cpu_count()} CPUs; {args.seconds:g} s per figure, median of "
          f"{args.rounds} interleaved rounds; render + readback")
    print(f"{'mesh':>15} {'triangles':>10} {'size':>9} {'lights':>6} {'gouraud':>8} {'phong':>8} {'blinn':>8} "
          f"{'pyrender':>8}  ratios g / p / b")
    for label, loaded in scale_meshes():
        centre, radius = bounding_sphere(loaded.positions)
        for width, height in args.sizes:
            offscreen = peer.offscreen(width, height)
            for count in args.lights:
                scene = Scene(camera=frame_camera(loaded.positions, width, height), lights=lights_for(centre, radius, count),
                              width=width, height=height)
                pr_scene = peer.pyrender_scene(*ours.resolve(loaded, scene))
                contenders = {"pyrender": lambda: offscreen.render(pr_scene),
                              **{v: (lambda v=v: ours.render(loaded, scene, shading=v)) for v in VARIANTS}}
                fps = interleaved(contenders, args.seconds, args.rounds)
                ratios = " / ".join(f"{fps[v] / fps['pyrender']:.2f}x" for v in VARIANTS)
                print(f"{label:>15} {len(loaded.faces):>10} {width:>4}x{height:<4} {count:>6} {fps['gouraud']:>8.1f} "
                      f"{fps['phong']:>8.1f} {fps['blinn-phong']:>8.1f} {fps['pyrender']:>8.1f}  {ratios}", flush=True)
    ours.release()
    return 0


def quick_table(args) -> int:
    """Ratios of the variants (and of --glsl-dirs' programs, drawn by render_frame: the
    front-then-back split for all three) to bound-ours, per round: each contender renders for
    --seconds / --rounds, in a shuffled order each round."""
    from phongpack.gl.shaders import program_sources, variant_defines

    loaded = phongpack.load_mesh(args.model)
    centre, radius = bounding_sphere(loaded.positions)
    ours = phongpack.Renderer(backend="egl")
    print(f"model: {args.model.name} ({len(loaded.faces)} faces); GL: {ours.info['GL_RENDERER']}; {os.cpu_count()} CPUs; "
          f"{args.rounds} rounds of {args.seconds / args.rounds:.2f} s per contender; load average {os.getloadavg()[0]:.1f}")
    print(f"{'size':>9} {'lights':>6} {'program':>36} {'fps':>8} {'/ bound-ours (wall)':>20} {'(cpu)':>7}")
    for width, height in args.sizes:
        for count in args.lights:
            scene = Scene(camera=frame_camera(loaded.positions, width, height), lights=lights_for(centre, radius, count),
                          width=width, height=height)
            resolved, frame = ours.resolve(loaded, scene)
            contenders = {v: (lambda v=v: ours.render(loaded, scene, shading=v)) for v in VARIANTS}
            for folder in args.glsl_dirs:
                for shading in VARIANTS:
                    defines = variant_defines(shading, None, ours.light_capacity(count))
                    vertex, fragment = program_sources(folder, "gouraud" if shading == "gouraud" else "phong", defines)
                    program = ours.cached_program(f"bench-{folder}-{shading}-{count}", vertex.text, fragment.text)
                    contenders[f"{folder}:{shading}"] = lambda p=program: ours.render_frame(resolved, frame, p)
            for name, colours in BOUNDS.items():
                program = bound_program(ours, count, colours)
                contenders[name] = lambda p=program: ours.render_frame(resolved, frame, p)
            wall, cpu = shuffled_rounds(contenders, args.seconds, args.rounds, count * 7919 + width * 31 + height)
            bound_wall, bound_cpu = np.array(wall["bound-ours"]), np.array(cpu["bound-ours"])
            for name in contenders:
                print(f"{width:>4}x{height:<4} {count:>6} {name:>36} {np.median(wall[name]):>8.1f} "
                      f"{np.median(np.array(wall[name]) / bound_wall):>20.3f} {np.median(np.array(cpu[name]) / bound_cpu):>7.3f}",
                      flush=True)
    print(f"load average at the end {os.getloadavg()[0]:.1f}")
    ours.release()
    return 0


def timed_both(fn, seconds: float, warmup: int = 2) -> tuple[float, float]:
    """(frames per wall second, frames per CPU second of this process) of ``fn`` over at least
    ``seconds`` and 3 frames. CPU time counts llvmpipe's rasteriser threads, not other jobs."""
    for _ in range(warmup):
        fn()
    frames, start, cpu_start = 0, time.perf_counter(), time.process_time()
    while True:
        fn()
        frames += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds and frames >= 3:
            return frames / elapsed, frames / max(time.process_time() - cpu_start, 1e-9)


def shuffled_rounds(contenders: dict, seconds: float, rounds: int, seed: int
                    ) -> tuple[dict[str, list[float]], dict[str, list[float]]]:
    """(wall, CPU) frames per second of each contender, one figure per round: ``rounds`` rounds
    of ``seconds / rounds`` each, in an order shuffled each round (seeded by ``seed``), so that
    no contender always runs right after another and a slow spell of the machine hits them all."""
    wall: dict[str, list[float]] = {name: [] for name in contenders}
    cpu: dict[str, list[float]] = {name: [] for name in contenders}
    order = list(contenders)
    shuffle = random.Random(seed)
    for _ in range(rounds):
        shuffle.shuffle(order)
        for name in order:
            fps, cpu_fps = timed_both(contenders[name], seconds / rounds)
            wall[name].append(fps)
            cpu[name].append(cpu_fps)
    return wall, cpu


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, default=ROOT / "models" / "sphere_high.obj")
    parser.add_argument("--seconds", type=float, default=1.5, help="time per figure, split over the rounds")
    parser.add_argument("--rounds", type=int, default=5, help="rounds the contenders take turns in")
    parser.add_argument("--sizes", type=image_size, nargs="+", help="N (square) or WxH; default 512 1024 (--quick: 512)")
    parser.add_argument("--lights", type=int, nargs="+", help="default 1 4 16 (--quick: 4 16)")
    parser.add_argument("--scale", action="store_true", help="the triangle-count table (shorter figures)")
    parser.add_argument("--quick", action="store_true",
                        help="only the variants and the bounds, as ratios to bound-ours (wall and CPU time)")
    parser.add_argument("--glsl-dirs", type=Path, nargs="+", default=[],
                        help="with --quick: also the variants from these shader folders (source layout)")
    args = parser.parse_args()
    if args.glsl_dirs and not args.quick:
        parser.error("--glsl-dirs needs --quick")
    args.sizes = args.sizes or ([(512, 512)] if args.quick else [(512, 512), (1024, 1024)])
    args.lights = args.lights or ([4, 16] if args.quick else [1, 4, 16])
    if args.quick:
        if args.seconds == parser.get_default("seconds"):
            args.seconds = 4.0
        if args.rounds == parser.get_default("rounds"):
            args.rounds = 12
        return quick_table(args)
    if args.scale:
        if args.seconds == parser.get_default("seconds"):
            args.seconds = 0.6
        if args.rounds == parser.get_default("rounds"):
            args.rounds = 3
        return scale_table(args)

    from phongpack.verify import peer

    loaded = phongpack.load_mesh(args.model)
    centre, radius = bounding_sphere(loaded.positions)
    ours = phongpack.Renderer(backend="egl")
    print(f"model: {args.model.name} ({len(loaded.faces)} faces); GL: {ours.info['GL_RENDERER']}; "
          f"{os.cpu_count()} CPUs; {args.seconds:g} s per figure, median of {args.rounds} interleaved rounds")
    print(f"{'size':>9} {'lights':>6} {'variant':>12} {'phongpack fps':>14} {'pyrender fps':>13} {'ratio':>7}")
    ratios = []
    bounds = []
    for width, height in args.sizes:
        # phongpack.verify.peer keeps one pyrender renderer: its delete() terminates the shared EGL display.
        offscreen = peer.offscreen(width, height)
        for count in args.lights:
            scene = Scene(camera=frame_camera(loaded.positions, width, height), lights=lights_for(centre, radius, count),
                          width=width, height=height)
            pr_scene = peer.pyrender_scene(*ours.resolve(loaded, scene))  # same camera, lights, material
            resolved, frame = ours.resolve(loaded, scene)
            bounds_here = {name: bound_program(ours, count, colours) for name, colours in BOUNDS.items()}
            contenders = {
                "pyrender": lambda: offscreen.render(pr_scene),
                **{v: (lambda v=v: ours.render(loaded, scene, shading=v)) for v in VARIANTS},
                **{name: (lambda p=p: ours.render_frame(resolved, frame, p)) for name, p in bounds_here.items()},
            }
            fps = interleaved(contenders, args.seconds, args.rounds)
            peer_fps = fps["pyrender"]
            for variant in VARIANTS:
                ratios.append(fps[variant] / peer_fps)
                print(f"{width:>4}x{height:<4} {count:>6} {variant:>12} {fps[variant]:>14.1f} {peer_fps:>13.1f} "
                      f"{fps[variant] / peer_fps:>6.2f}x")
            bounds.extend((width, height, count, name, fps[name], peer_fps) for name in BOUNDS)
    ours.release()
    print("lower bounds for per-fragment shading on this GL (one dot product per light, see bound_program): "
          "bound-any reads each light's position and one colour, bound-ours every light uniform phongpack has")
    for width, height, count, name, bound_fps, peer_fps in bounds:
        print(f"{width:>4}x{height:<4} {count:>6} {name:>12} {bound_fps:>14.1f} {peer_fps:>13.1f} {bound_fps / peer_fps:>6.2f}x")
    print(f"ratio phongpack/pyrender: min {min(ratios):.2f}x, geometric mean {np.exp(np.mean(np.log(ratios))):.2f}x")
    from pyrender.constants import MAX_N_LIGHTS

    print(f"note: pyrender shades at most {MAX_N_LIGHTS} point lights (pyrender.constants.MAX_N_LIGHTS) and drops "
          f"the rest, so its figures for more lights shade only {MAX_N_LIGHTS}; phongpack shades all of them.")
    batch_figures(args.model)
    a, b = first_frame_phongpack(args.model, 512), first_frame_pyrender(args.model, 512)
    print(f"time to first frame (fresh process, 512x512, import + context + compile + render): "
          f"phongpack {a:.3f} s, pyrender {b:.3f} s, ratio {b / a:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
