"""Benchmark and measurements of the oracle; the figures behind docs/oracle.md.

1. Shading throughput in pixel*lights per second (float64, 512x512) for 1, 4 and 16 lights.
2. The time of one full `phongpack check` (three variants, raycast visibility, 512x512) of a
   16k-triangle model: the Stanford bunny from PHONGPACK_EXTRA_MODELS, else a generated
   icosphere of 20,480 triangles.
3. The texture sampler's throughput in samples per second: 1M random uv in [-2, 3] on a random
   1024x1024 sRGB map, per wrap mode, and the one-off decode of the map to linear.
4. The float32 (GPU) versus float64 (oracle) error budget: the largest |difference| per variant
   as the shininess grows, over the bundled meshes (and the shared ones when
   PHONGPACK_EXTRA_MODELS is set), GPU visibility, 256x256.

A benchmark, not a test: nothing here asserts on time.  python bench/bench_oracle.py
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "harness"))

from phongpack.model.program import ProgramSpec  # noqa: E402
from phongpack.resources import DEMO_MODELS  # noqa: E402
import phongpack  # noqa: E402
from phongpack import Light, Material, Scene, oracle  # noqa: E402
from phongpack.model.camera import bounding_sphere  # noqa: E402
from phongpack.cli import main as cli_main  # noqa: E402
from phongpack.verify.metrics import compare  # noqa: E402
from phongpack.gl.idpass import gpu_visibility  # noqa: E402
from phongpack.reference.visibility import raycast_visibility  # noqa: E402
from phongpack.model.textures import WRAP_MODES, Texture  # noqa: E402
from phongpack.reference.texture import decode, sample  # noqa: E402

VARIANTS = ("gouraud", "phong", "blinn-phong")


def best_of(fn, repeats: int = 3) -> float:
    """Smallest wall time of ``repeats`` calls (seconds)."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def throughput(renderer: phongpack.Renderer) -> None:
    """Pixel*lights per second of the oracle's shading, 512x512."""
    loaded = phongpack.load_mesh(ROOT / "models" / "sphere_high.obj")
    centre, radius = bounding_sphere(loaded.positions)
    print("oracle shading throughput, 512x512, sphere_high (5,120 triangles), float64:")
    print(f"{'lights':>6} {'variant':>12} {'shaded px':>10} {'shade s':>8} {'Mpx*lights/s':>13} {'raycast s':>10} {'gpu-vis s':>10}")
    for count in (1, 4, 16):
        rng = np.random.default_rng(count)
        lights = tuple(Light(position=centre + radius * rng.uniform(-3, 3, 3), attenuation=np.array([1.0, 0.1, 0.01]))
                       for _ in range(count))
        scene = Scene(lights=lights, width=512, height=512)
        loaded, frame = renderer.resolve(loaded, scene)
        ray_t = best_of(lambda: raycast_visibility(loaded, frame))
        gpu_t = best_of(lambda: gpu_visibility(renderer, loaded, frame))
        vis = raycast_visibility(loaded, frame)
        shaded = int(vis.covered.sum())
        for variant in VARIANTS:
            t = best_of(lambda: oracle.shade_visibility(loaded, frame, vis, variant))
            print(f"{count:>6} {variant:>12} {shaded:>10} {t:>8.3f} {shaded * count / t / 1e6:>13.1f} {ray_t:>10.3f} {gpu_t:>10.3f}")


def sampler_throughput() -> None:
    """Samples per second of the oracle's texture sampler, 1M uv on a 1024x1024 map."""
    rng = np.random.default_rng(0)
    pixels = rng.integers(0, 256, (1024, 1024, 4), dtype=np.uint8)
    uv = rng.uniform(-2.0, 3.0, (1 << 20, 2))
    print("oracle texture sampler, 1,048,576 random uv in [-2, 3], random 1024x1024 sRGB map, float64:")
    print(f"{'wrap':>7} {'decode s':>9} {'sample s':>9} {'Msamples/s':>11}")
    for mode in WRAP_MODES:
        # A fresh Texture per timing: the decode is cached per object, and is timed on its own.
        decode_t = best_of(lambda: decode(Texture(pixels, mode, mode)), repeats=5)
        texture = Texture(pixels, mode, mode)
        decode(texture)
        sample_t = best_of(lambda: sample(texture, uv), repeats=5)
        print(f"{mode:>7} {decode_t:>9.3f} {sample_t:>9.3f} {len(uv) / sample_t / 1e6:>11.1f}")


def timed_cli(args: list[str]) -> tuple[float, int]:
    """(wall seconds, exit status) of one in-process `phongpack` command, its output discarded."""
    devnull = open(os.devnull, "w")
    stdout, sys.stdout = sys.stdout, devnull
    try:
        start = time.perf_counter()
        code = cli_main(args)
        return time.perf_counter() - start, code
    finally:
        sys.stdout = stdout
        devnull.close()


def textured_throughput(renderer: phongpack.Renderer) -> None:
    """Pixel*lights per second of the oracle with and without a diffuse map (models/checker.obj)."""
    from dataclasses import replace

    textured = phongpack.load_mesh(ROOT / "models" / "checker.obj")
    plain = replace(textured, materials=tuple(replace(m, diffuse_map=None) for m in textured.materials))
    print("oracle with a texture, 512x512, checker.obj (576 triangles, a 64x64 map_Kd), 4 lights, float64:")
    print(f"{'variant':>12} {'shaded px':>10} {'plain s':>8} {'textured s':>10} {'plain Mpx*L/s':>14} "
          f"{'textured Mpx*L/s':>17} {'ratio':>6}")
    rng = np.random.default_rng(4)
    centre, radius = bounding_sphere(textured.positions)
    lights = tuple(Light(position=centre + radius * rng.uniform(-3, 3, 3), attenuation=np.array([1.0, 0.1, 0.01]))
                   for _ in range(4))
    scene = Scene(lights=lights, width=512, height=512)
    loaded, frame = renderer.resolve(textured, scene)
    vis = raycast_visibility(loaded, frame)
    shaded = int(vis.covered.sum())
    for variant in VARIANTS:
        t_plain = best_of(lambda: oracle.shade_visibility(plain, frame, vis, variant))
        t_tex = best_of(lambda: oracle.shade_visibility(loaded, frame, vis, variant))
        print(f"{variant:>12} {shaded:>10} {t_plain:>8.3f} {t_tex:>10.3f} {shaded * 4 / t_plain / 1e6:>14.1f} "
              f"{shaded * 4 / t_tex / 1e6:>17.1f} {t_tex / t_plain:>6.2f}")


def textured_check() -> None:
    """Wall time of one `phongpack check` of a textured, several-material model at 1024x1024."""
    extra = os.environ.get("PHONGPACK_EXTRA_MODELS")
    truck = Path(extra) / "CesiumMilkTruck.glb" if extra else None
    model = truck if truck is not None and truck.is_file() else ROOT / "models" / "scene.glb"
    elapsed, code = timed_cli(["check", str(model), "--size", "1024x1024"])
    loaded = phongpack.load_mesh(model)
    print(f"textured check: {model.name} ({len(loaded.faces)} triangles, {len(loaded.primitives)} primitives), "
          f"3 variants, raycast, 1024x1024: {elapsed:.2f} s (exit {code}), including context creation, "
          "shader compilation and texture upload")


def full_check() -> None:
    """Wall time of one `phongpack check` of a 16k-triangle model."""
    extra = os.environ.get("PHONGPACK_EXTRA_MODELS")
    model = Path(extra) / "bunny.ply" if extra and (Path(extra) / "bunny.ply").is_file() else None
    if model is None:
        import tempfile

        import trimesh

        model = Path(tempfile.mkdtemp()) / "icosphere5.obj"
        trimesh.creation.icosphere(subdivisions=5).export(model)
    faces = len(phongpack.load_mesh(model).faces)
    elapsed, code = timed_cli(["check", str(model), "--size", "512x512"])
    print(f"full check: {model.name} ({faces} triangles), 3 variants, raycast, 512x512: {elapsed:.2f} s (exit {code}), "
          "including context creation and shader compilation")


def error_budget(renderer: phongpack.Renderer) -> None:
    """Largest GPU-versus-oracle difference per variant and shininess."""
    paths = [ROOT / "models" / name for name in DEMO_MODELS]
    extra = os.environ.get("PHONGPACK_EXTRA_MODELS")
    if extra:
        paths += sorted(p for p in Path(extra).iterdir() if p.suffix.lower() in (".ply", ".stl", ".obj", ".glb"))
    print(f"float32 GPU vs float64 oracle: largest |difference| over {len(paths)} meshes "
          "(GPU visibility, 256x256, default rig, specular 1):")
    print("(pixels where the n.l gate is within float32 rounding and the highlight jumps by more than 1e-3 are")
    print(" left out, as `check` does; 'excused' counts them over all meshes and variants; on textured pixels")
    print(" the error beyond the map's sRGB-decode allowance, as `check` judges it)")
    print(f"{'shininess':>9} " + " ".join(f"{v:>12}" for v in VARIANTS) + f" {'excused':>8} {'compared':>9}")
    for shininess in (0.0, 1.0, 8.0, 32.0, 128.0, 512.0, 2000.0):
        worst = dict.fromkeys(VARIANTS, 0.0)
        excused = compared = 0
        scene = Scene(width=256, height=256, material=Material(specular=np.ones(3), shininess=shininess))
        for path in paths:
            loaded, frame = renderer.resolve(path, scene)
            vis = gpu_visibility(renderer, loaded, frame)
            for variant in VARIANTS:
                gpu = renderer.render_frame(loaded, frame, ProgramSpec(shading=variant))
                details = oracle.shade_details(loaded, frame, vis, variant)
                # Textured pixels: the error beyond the map's decode allowance, as check judges it.
                gpu = np.where(details.image[..., 3:] > 0, details.image + np.sign(gpu - details.image) * np.maximum(
                    np.abs(gpu - details.image) - details.slack[..., None], 0.0), gpu)
                m = compare(gpu, details.image, 1e-3, excuse=details.jump > 1e-3)
                worst[variant] = max(worst[variant], m.max_abs)
                excused += m.excused
                compared += m.pixels
        print(f"{shininess:>9g} " + " ".join(f"{worst[v]:>12.2e}" for v in VARIANTS) + f" {excused:>8d} {compared:>9d}")


def main() -> int:
    with phongpack.Renderer(backend="egl") as renderer:
        print(f"GL: {renderer.info['GL_RENDERER']}; {os.cpu_count()} CPUs")
        throughput(renderer)
        sampler_throughput()
        textured_throughput(renderer)
        error_budget(renderer)
    full_check()
    textured_check()
    return 0


if __name__ == "__main__":
    sys.exit(main())
