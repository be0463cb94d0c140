"""Long run: 1,000 renders in one process with meshes, sizes and programs changing, then 200
oracle checks on changing inputs; resident memory and live GL objects must stay flat.

Renders: icospheres of subdivision 1 to 5 made afresh every few frames (the old ones die and
their buffers go through the renderer's weakref path), trimesh boxes and cylinders made for one
frame, the bundled appearance models loaded from their files every time (maps, vertex colours,
several materials), one model held for the whole run, six sizes (more than the renderer keeps
framebuffers for), every variant with 1 to 16 lights, and an ID pass every fifth frame. Every
``--every`` frames it prints VmRSS (from /proc/self/status), VmRSS after malloc_trim(0), the
renderer's live GL objects (:func:`phongpack.gl.globjects.gl_objects`) and its caches; at the end the growth
from the first report to the last. The oracle phase runs ``check_variant`` (GPU image, visibility, float64 oracle) with
raycast and GPU visibility on changing meshes, sizes and variants and reports RSS likewise.
A measurement, not a test: tests/test_soak.py asserts the counts.

    python bench/soak.py [--frames 1000] [--every 100] [--checks 200]
"""

from __future__ import annotations

import argparse
import ctypes
import gc
import sys
import time
from pathlib import Path

import numpy as np
import trimesh

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "harness"))

from phongpack import Renderer  # noqa: E402
from phongpack.gl.globjects import gl_objects  # noqa: E402
from phongpack.model.meshes import as_loaded  # noqa: E402
from phongpack.model.scene import Light, Scene  # noqa: E402
from phongpack.verify.check import check_variant  # noqa: E402

MODELS = ROOT / "models"
SIZES = [(64, 64), (128, 96), (160, 120), (200, 150), (256, 192), (320, 240)]
VARIANTS = [("gouraud", None), ("phong", None), ("blinn-phong", None), ("phong", "blinn")]
LIGHT_COUNTS = [1, 2, 3, 5, 16]  # program capacities 1, 2, 4, 8, 16
LOADED_EACH_TIME = ["checker.obj", "scene.glb", "colored.ply"]


def rss_mb() -> float:
    """This process's resident set (VmRSS) in MiB."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS in /proc/self/status")


def lights(count: int) -> tuple[Light, ...]:
    """``count`` dimmed white lights on a ring in front of the origin."""
    out = []
    for i in range(count):
        angle = 2 * np.pi * i / count
        out.append(Light(position=np.array([3 * np.cos(angle), 2.0 + 0.1 * i, 3 + np.sin(angle)]),
                         diffuse=np.full(3, 0.8 / count**0.5), specular=np.full(3, 0.4)))
    return tuple(out)


def caches(r: Renderer) -> dict[str, int]:
    """Sizes of the renderer's Python-side caches."""
    return {"meshes": len(r.gpu_meshes), "targets": len(r._targets),
            "programs": len(r.programs._programs)}


def trimmed_rss_mb() -> float:
    """VmRSS after glibc's malloc_trim(0) hands the heap's free pages back: what is still in use.

    Freed blocks stay in the process's heap (and in VmRSS) until then, so the raw figure wanders
    with fragmentation while the trimmed one shows whether anything is kept.
    """
    ctypes.CDLL("libc.so.6").malloc_trim(0)
    return rss_mb()


def report(label: str, r: Renderer | None = None) -> dict:
    """Print one line (RSS, RSS after malloc_trim, GL objects, caches) and return its figures."""
    row = {"rss": rss_mb()}
    row["trimmed"] = trimmed_rss_mb()
    text = f"{label:>12}  rss {row['rss']:6.1f} MiB (trimmed {row['trimmed']:6.1f})"
    if r is not None:
        row["gl"] = gl_objects(r)
        row["caches"] = caches(r)
        text += "  gl " + " ".join(f"{k}={v}" for k, v in row["gl"].items())
        text += "  caches " + " ".join(f"{k}={v}" for k, v in row["caches"].items())
    print(text, flush=True)
    return row


def growth(first: dict, last: dict, what: str) -> None:
    """Print how much RSS (and the GL counts, when measured) changed from ``first`` to ``last``."""
    line = (f"growth over the {what}: rss {last['rss'] - first['rss']:+.1f} MiB, "
            f"trimmed {last['trimmed'] - first['trimmed']:+.1f} MiB")
    if "gl" in first:
        delta = {k: last["gl"][k] - first["gl"][k] for k in first["gl"]}
        line += "  gl " + " ".join(f"{k}={v:+d}" for k, v in delta.items())
    print(line, flush=True)


def frame_mesh(j: int, state: dict):
    """The mesh of frame ``j`` of the 100-frame period: five blocks of 20 frames, one kind each."""
    block = j // 20
    if block == 0:
        if j % 4 == 0:
            # A new icosphere replaces the old one, which dies with its GPU buffers.
            state["sphere"] = trimesh.creation.icosphere(subdivisions=1 + (j // 4) % 5,
                                                         radius=0.8 + 0.05 * (j % 9))
        return state["sphere"]
    if block in (1, 2, 3):
        return as_loaded(MODELS / LOADED_EACH_TIME[block - 1])  # loaded afresh (not the mesh cache): its textures die with it
    if j % 4 == 0:
        return state["held"]
    if j % 4 == 1:
        return MODELS / "two_materials.obj"
    return (trimesh.creation.box(extents=(1.0, 0.5 + 0.01 * j, 0.8)) if j % 4 == 2 else
            trimesh.creation.cylinder(radius=0.5, height=1.0, sections=8 + j % 24))


def render_phase(r: Renderer, frames: int, every: int) -> None:
    """``frames`` renders with everything changing; a report every ``every`` frames.

    The frames repeat with a period of 100: each 20-frame block draws one kind of mesh with all
    4 variants x 5 light counts, so every program the run needs is compiled in its first 100
    frames and the programs cache is full from then on (it is bounded by what is drawn).
    """
    state = {"held": as_loaded(MODELS / "sphere_high.obj"), "sphere": None}
    rows = []
    start = time.perf_counter()
    for i in range(frames):
        j = i % 100
        mesh = frame_mesh(j, state)
        width, height = SIZES[i % len(SIZES)]
        shading, specular = VARIANTS[j % len(VARIANTS)]
        scene = Scene(width=width, height=height, lights=lights(LIGHT_COUNTS[(j // 4) % len(LIGHT_COUNTS)]))
        if j in (89, 99):  # the drop-in files as they ship, next to the source variants
            name = "phong" if j == 89 else "blinn-phong"
            r.render(mesh, scene, vertex=ROOT / f"glsl/dist/330/{name}.vert",
                     fragment=ROOT / f"glsl/dist/330/{name}.frag")
        else:
            r.render(mesh, scene, shading=shading, specular=specular)
        if i % 5 == 0:
            loaded, frame = r.resolve(mesh, scene)
            r.id_pass(loaded, frame)
            del loaded, frame
        del mesh
        if (i + 1) % every == 0:
            rows.append(report(f"frame {i + 1}", r))
    print(f"{frames} renders in {time.perf_counter() - start:.1f} s", flush=True)
    growth(rows[0], rows[-1], f"frames {every} to {frames}")


def oracle_phase(r: Renderer, checks: int, every: int) -> None:
    """``checks`` calls of check_variant (GPU image, visibility, the float64 oracle)."""
    rows = []
    start = time.perf_counter()
    for k in range(checks):
        if k % 3 == 0:
            mesh = trimesh.creation.icosphere(subdivisions=1 + k % 3, radius=1.0 + 0.02 * (k % 10))
        elif k % 3 == 1:
            mesh = MODELS / ["checker.obj", "colored.ply", "scene.glb", "torus.obj"][(k // 3) % 4]
        else:
            mesh = MODELS / "sphere_low.obj"
        width, height = [(96, 72), (128, 96), (160, 120)][k % 3]
        shading = ["gouraud", "phong", "blinn-phong"][(k // 2) % 3]
        scene = Scene(width=width, height=height, lights=lights(1 + k % 4))
        loaded, frame = r.resolve(mesh, scene)
        result = check_variant(r, loaded, frame, shading, None, "raycast" if k % 2 else "gpu")
        if not result.passed:
            print(f"check {k}: {shading} on {mesh} did not pass", flush=True)
        del mesh, loaded, frame, result
        if (k + 1) % every == 0:
            rows.append(report(f"check {k + 1}"))
    print(f"{checks} checks in {time.perf_counter() - start:.1f} s", flush=True)
    growth(rows[0], rows[-1], f"checks {every} to {checks}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=1000)
    parser.add_argument("--every", type=int, default=100)
    parser.add_argument("--checks", type=int, default=200)
    parser.add_argument("--check-every", type=int, default=20)
    args = parser.parse_args()
    r = Renderer(backend="egl")
    print(f"{r.info['GL_RENDERER']}, {r.info['GL_VERSION']}; rss at start {rss_mb():.1f} MiB", flush=True)
    render_phase(r, args.frames, args.every)
    oracle_phase(r, args.checks, args.check_every)
    gc.collect()
    print("at the end, after gc.collect():")
    report("end", r)
    r.release()


if __name__ == "__main__":
    main()
