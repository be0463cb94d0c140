"""Benchmark: frames per second of `Renderer.render` by what the caller passes it, next to pyrender.

For each mesh (the Stanford bunny from PHONGPACK_EXTRA_MODELS, else models/sphere_high.obj; and
an icosphere of 1,310,720 triangles, written to a temporary PLY for the path input) and each
variant (gouraud, phong), 512x512, 4 point lights, the contenders take turns in shuffled rounds
(medians of the rounds, by wall time):

- LoadedMesh: ``render(phongpack.load_mesh(path), scene)``, the mesh loaded once by the caller;
- trimesh: ``render(mesh, scene)`` with the same ``trimesh.Trimesh`` object every frame;
- path: ``render(path, scene)`` with the file's path every frame;
- pyrender: ``OffscreenRenderer.render`` of a pyrender scene holding the mesh, added once;
- trimesh uncached, path uncached: the same calls with the renderer's mesh cache emptied before
  each one, which is what every such call cost before the cache (conversion or parsing, normals,
  textures, upload).

Each frame includes the readback to a NumPy array. Prints each input kind's rate and its ratio
to the LoadedMesh's (the renderer's mesh cache makes trimesh and path inputs draw the same
LoadedMesh after the first call) and to pyrender's. A benchmark, not a test: nothing here
asserts on time.

    PHONGPACK_EXTRA_MODELS=/path/to/meshes python bench/bench_inputs.py [--seconds 2] [--rounds 5] [--frames N] [--quick]

``--quick``: the first mesh only, 1 s per figure.

A second table times the three cached inputs frame by frame (:func:`alternated`): one frame each in
turn, so a drift of the machine's speed during the run falls on all three alike; its ratios are
the ones to read for "does a trimesh or a path draw at the LoadedMesh's rate".
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # pyrender: EGL, no display

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "harness"))
sys.path.insert(0, str(ROOT / "bench"))

import phongpack  # noqa: E402
import trimesh  # noqa: E402
from bench_render import lights_for, shuffled_rounds  # noqa: E402
from phongpack.model.camera import bounding_sphere, frame_camera  # noqa: E402
from phongpack.model.scene import Scene  # noqa: E402

KINDS = ("LoadedMesh", "trimesh", "path", "pyrender", "trimesh uncached", "path uncached")


def meshes(folder: Path, quick: bool) -> list[tuple[str, Path]]:
    """(label, model file) of the meshes timed; the icosphere is written into ``folder``."""
    extra = os.environ.get("PHONGPACK_EXTRA_MODELS")
    bunny = Path(extra) / "bunny.ply" if extra else None
    out = [("bunny 16k", bunny) if bunny is not None and bunny.is_file()
           else ("sphere_high", ROOT / "models" / "sphere_high.obj")]
    if not quick:
        path = folder / "icosphere8.ply"
        trimesh.creation.icosphere(subdivisions=8).export(path)
        out.append(("icosphere 1.3M", path))
    return out


def uncached(renderer: phongpack.Renderer, mesh, scene: Scene, variant: str):
    """One render with the mesh cache emptied first: what the call cost before the cache."""
    renderer.meshes.clear()
    return renderer.render(mesh, scene, shading=variant)


def alternated(contenders: dict, frames: int) -> dict[str, list[float]]:
    """Seconds of each frame of each contender, the contenders taking one frame each in turn
    (the order reversed every other turn), ``frames`` each: the machine's drift falls on all of
    them alike, which rounds of seconds each do not always average out."""
    import time

    out: dict[str, list[float]] = {name: [] for name in contenders}
    names = list(contenders)
    for turn in range(frames):
        for name in (names if turn % 2 else names[::-1]):
            start = time.perf_counter()
            contenders[name]()
            out[name].append(time.perf_counter() - start)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=None,
                        help="time per figure, split over the rounds (default 2, 1 with --quick)")
    parser.add_argument("--rounds", type=int, default=5, help="rounds the contenders take turns in")
    parser.add_argument("--quick", action="store_true", help="the first mesh only, 1 s per figure")
    parser.add_argument("--frames", type=int, default=0,
                        help="frames each of the cached inputs' frame-by-frame table (default: about --seconds' worth)")
    args = parser.parse_args()
    seconds = args.seconds if args.seconds is not None else (1.0 if args.quick else 2.0)
    from phongpack.verify import peer

    size, count = 512, 4
    renderer = phongpack.Renderer(backend="egl")
    offscreen = peer.offscreen(size, size)
    print(f"GL: {renderer.info['GL_RENDERER']}; {os.cpu_count()} CPUs; {size}x{size}, {count} point lights; "
          f"{seconds:g} s per figure over {args.rounds} shuffled rounds, median fps; render + readback; "
          f"load average {os.getloadavg()[0]:.1f}")
    print(f"{'mesh':>15} {'triangles':>10} {'variant':>8} " + " ".join(f"{k:>16}" for k in KINDS)
          + "   trimesh/Loaded path/Loaded Loaded/pyrender uncached: trimesh/Loaded path/Loaded")
    per_frame: dict[tuple[str, str], dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for label, path in meshes(Path(tmp), args.quick):
            loaded = phongpack.load_mesh(path)
            mesh = trimesh.load(path, process=False, force="mesh")
            centre, radius = bounding_sphere(loaded.positions)
            scene = Scene(camera=frame_camera(loaded.positions, size, size), lights=lights_for(centre, radius, count),
                          width=size, height=size)
            pr_scene = peer.pyrender_scene(*renderer.resolve(loaded, scene))
            for variant in ("gouraud", "phong"):
                contenders = {
                    "LoadedMesh": lambda v=variant: renderer.render(loaded, scene, shading=v),
                    "trimesh": lambda v=variant: renderer.render(mesh, scene, shading=v),
                    "path": lambda v=variant: renderer.render(path, scene, shading=v),
                    "pyrender": lambda: offscreen.render(pr_scene),
                    "trimesh uncached": lambda v=variant: uncached(renderer, mesh, scene, v),
                    "path uncached": lambda v=variant: uncached(renderer, path, scene, v),
                }
                wall, _ = shuffled_rounds(contenders, seconds, args.rounds, seed=len(loaded.faces) + len(variant))
                fps = {k: float(np.median(v)) for k, v in wall.items()}
                frames = args.frames or max(10, int(seconds * fps["LoadedMesh"]))
                cached = {k: contenders[k] for k in ("LoadedMesh", "trimesh", "path")}
                per_frame[(label, variant)] = {k: float(np.median(v)) for k, v in alternated(cached, frames).items()}
                per_frame[(label, variant)]["frames"] = frames
                print(f"{label:>15} {len(loaded.faces):>10} {variant:>8} " + " ".join(f"{fps[k]:>16.1f}" for k in KINDS)
                      + f"   {fps['trimesh'] / fps['LoadedMesh']:>14.2f}x {fps['path'] / fps['LoadedMesh']:>10.2f}x"
                      f" {fps['LoadedMesh'] / fps['pyrender']:>14.2f}x"
                      f" {fps['trimesh uncached'] / fps['LoadedMesh']:>23.2f}x"
                      f" {fps['path uncached'] / fps['LoadedMesh']:>11.2f}x", flush=True)
    print("\nframe by frame: the cached inputs take one frame each in turn; median ms a frame")
    print(f"{'mesh':>15} {'variant':>8} {'frames':>7} {'LoadedMesh':>11} {'trimesh':>9} {'path':>9}  trimesh/Loaded path/Loaded")
    for (label, variant), ms in per_frame.items():
        print(f"{label:>15} {variant:>8} {int(ms['frames']):>7} {1e3 * ms['LoadedMesh']:>11.2f} {1e3 * ms['trimesh']:>9.2f} "
              f"{1e3 * ms['path']:>9.2f}  {ms['LoadedMesh'] / ms['trimesh']:>13.3f}x {ms['LoadedMesh'] / ms['path']:>10.3f}x")
    print(f"mesh cache: {renderer.meshes.loads} loads, {len(renderer.meshes)} entries, "
          f"{renderer.meshes.bytes / 2**20:.0f} MiB held; load average at the end {os.getloadavg()[0]:.1f}")
    renderer.release()
    return 0


if __name__ == "__main__":
    sys.exit(main())
