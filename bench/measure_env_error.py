"""Measurement behind `phongpack check`'s footprint allowance (docs/oracle.md, "The footprint
allowance"), for the environment variants and the lit ones alike, across image sizes.

The GPU shades each pixel at a point a fraction of a pixel from the oracle's (float32
interpolation; with raycast visibility also the rasteriser's vertex snapping), and check allows
the change of the equation's colour within

    s = EPS32 * (C_ORIGIN * R + C_SHAPE * S * L)      (phongpack.reference.footprint)

of the pixel centre (R: the pixel's distance from the framebuffer origin, x + y; S: its
triangle's window-space sliver factor; L: its longest edge in pixels). This script checks the
pack's own shaders with no footprint allowance (every other allowance kept), and for every pixel
still over the max-abs gate finds, by bisection, the shift s it needs: the least s at which the
colour's change within s covers its error beyond the gate. It prints, per visibility source and
size, the largest ratio of needed to allowed shift (the third largest per image: check allows two
stray pixels) and where; the share of compared pixels whose allowance at the shipped constants
exceeds the tolerance (where a colour bug smaller than the allowance would go unseen); and, over
everything, the least C_ORIGIN and C_SHAPE that would cover what was measured.

Scenes: the automatic camera and rig for gouraud, phong and blinn-phong; the checker and sky
environments for mirror, glass, dispersion, and phong with reflectivity 0.5 (labelled phong+ρ).

    PHONGPACK_EXTRA_MODELS=/path/to/meshes python bench/measure_env_error.py [--quick]
        [--sizes 256 512 ...] [--models bunny.ply ...] [--variants mirror phong ...]
        [--sources gpu raycast] [--folder DIR] [--save records.npz]

``--folder DIR`` measures every model file in DIR instead of the bundled and extra ones (the
trimesh project's test models, for example); ``--save`` writes every pixel's record (needed
shift, R, S * L, size, source) for a fit of one's own.
"""

from __future__ import annotations

import os
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "harness"))
sys.path.insert(0, str(ROOT / "bench"))

import phongpack  # noqa: E402
from arguments import after  # noqa: E402
from phongpack.model.program import ProgramSpec  # noqa: E402
from phongpack.model.scene import Environment, Material, Scene  # noqa: E402
from phongpack.reference import footprint  # noqa: E402
from phongpack.reference.oracle import PixelShader  # noqa: E402
from phongpack.resources import DEMO_MODELS  # noqa: E402
from phongpack.verify.check import DEFAULT_TOL, admissible, compute_visibility, default_max_abs, judge  # noqa: E402

SOURCES = ("gpu", "raycast")
#: (label, variant, environment or None, reflectivity)
SETUPS = (("gouraud", "gouraud", None, 0.0), ("phong", "phong", None, 0.0), ("blinn-phong", "blinn-phong", None, 0.0),
          ("mirror", "mirror", "checker", 0.0), ("glass", "glass", "checker", 0.0),
          ("dispersion", "dispersion", "checker", 0.0), ("mirror/sky", "mirror", "sky", 0.0),
          ("glass/sky", "glass", "sky", 0.0), ("phong+ρ", "phong", "checker", 0.5))
MODEL_SUFFIXES = (".ply", ".stl", ".obj", ".glb", ".gltf", ".off")


def options(argv: list[str]) -> dict:
    """The command line: lists after --sizes, --models, --variants, --sources; --folder, --save."""
    out = {"sizes": (64, 256) if "--quick" in argv else (256, 512, 1024), "models": None, "variants": None,
           "sources": SOURCES, "folder": None, "save": None}
    for flag in ("--sizes", "--models", "--variants", "--sources"):
        values = after(argv, flag)
        if values is not None:
            out[flag[2:]] = tuple(int(v) for v in values) if flag == "--sizes" else tuple(values)
    for flag in ("--folder", "--save"):
        values = after(argv, flag)
        if values:
            out[flag[2:]] = Path(values[0])
    return out


def model_paths(folder: Path | None) -> list[Path]:
    """The models of ``folder``, or the bundled ones and those of PHONGPACK_EXTRA_MODELS."""
    if folder is not None:
        return sorted(p for p in folder.iterdir() if p.suffix.lower() in MODEL_SUFFIXES)
    paths = [ROOT / "models" / name for name in DEMO_MODELS]
    extra = os.environ.get("PHONGPACK_EXTRA_MODELS")
    if extra:
        paths += sorted(p for p in Path(extra).iterdir() if p.suffix.lower() in MODEL_SUFFIXES)
    return paths


def needed_shift(shader: PixelShader, pixels: np.ndarray, triangles: np.ndarray, barycentric: np.ndarray,
                 seen: np.ndarray, gate: float, source: str, steps: int = 12) -> np.ndarray:
    """(K,) the least shift (pixels) whose footprint allowance brings the error of pixels (K,) (the
    GPU's colour ``seen`` (K, 3)) under ``gate``: on the pixel's own triangle or, with raycast, on
    the admissible other triangle that needs the least (inf where none does at 4 px)."""
    found = admissible(shader.loaded, shader.frame, pixels, triangles, barycentric) if source == "raycast" else None
    need = _needed_on(shader, pixels, triangles, barycentric, seen, gate, steps)
    if found is not None and len(found.at):
        other = _needed_on(shader, pixels[found.at], found.triangle, found.barycentric, seen[found.at], gate, steps)
        np.minimum.at(need, found.at, other)
    return need


def _needed_on(shader: PixelShader, pixels: np.ndarray, triangles: np.ndarray, barycentric: np.ndarray,
               seen: np.ndarray, gate: float, steps: int) -> np.ndarray:
    """:func:`needed_shift` on the given triangles: bisection between 2^-26 and 4 px in log2."""
    shaded = shader.shade(pixels, triangles, barycentric)
    colour = shaded.colour
    excess = np.abs(seen - colour).max(axis=1) - shaded.slack - gate
    lo = np.full(len(pixels), -26.0)
    hi = np.full(len(pixels), 2.0)
    covered_at_hi = footprint.allowance(shader, pixels, triangles, barycentric, 2.0 ** hi, colour) >= excess
    for _ in range(steps):
        mid = (lo + hi) / 2.0
        enough = footprint.allowance(shader, pixels, triangles, barycentric, 2.0 ** mid, colour) >= excess
        hi = np.where(enough, mid, hi)
        lo = np.where(enough, lo, mid)
    return np.where(excess <= 0, 0.0, np.where(covered_at_hi, 2.0 ** hi, np.inf))


def main() -> None:
    opts = options(sys.argv[1:])
    worst: dict[tuple[str, int], tuple[float, str]] = defaultdict(lambda: (0.0, ""))
    loose = defaultdict(lambda: [0, 0])  # (source, size) -> [pixels whose allowance > tol, compared pixels]
    records, labels = [], []
    zero = lambda pixels, triangles: np.zeros(len(pixels))  # noqa: E731 - no footprint allowance
    with phongpack.Renderer(backend="egl") as renderer:
        for path in model_paths(opts["folder"]):
            if opts["models"] is not None and path.name not in opts["models"]:
                continue
            try:
                base = phongpack.load_mesh(path)
            except Exception as exc:  # a mesh trimesh cannot load is reported, not fatal
                print(f"skip {path.name}: {' '.join(str(exc).split())[:100]}")
                continue
            if not len(base.faces):
                continue
            for size in opts["sizes"]:
                for label, variant, env, rho in SETUPS:
                    if opts["variants"] is not None and label not in opts["variants"] and variant not in opts["variants"]:
                        continue
                    scene = Scene(width=size, height=size)
                    if env is not None:
                        scene = Scene(material=Material(reflectivity=rho), material_keys=frozenset({"reflectivity"}),
                                      environment=Environment("procedural", env), width=size, height=size)
                    loaded, frame = renderer.resolve(base, scene)
                    gpu, drawing = renderer.draw_frame(loaded, frame, ProgramSpec(shading=variant))
                    split = drawing.split
                    shader = PixelShader(loaded, frame, variant)
                    for source in opts["sources"]:
                        vis = compute_visibility(source, loaded, frame, renderer, split)
                        shininess = max(m.shininess for m in frame.materials) if variant not in ("mirror", "glass", "dispersion") else 0.0
                        gate = default_max_abs(source, shininess)
                        bare = judge(gpu, vis, shader, source, DEFAULT_TOL, gate, shift=zero, keep=True)
                        over = bare.candidates["error"] > gate
                        pixels = bare.candidates["pixel"][over]
                        triangles = vis.triangle.reshape(-1)[pixels]
                        barycentric = vis.barycentric.reshape(-1, 3)[pixels]
                        rows, cols = np.divmod(pixels, size)
                        seen = gpu[rows, cols, :3].astype(np.float64)
                        need = needed_shift(shader, pixels, triangles, barycentric, seen, gate, source)
                        origin = (cols + 0.5) + (size - rows - 0.5)
                        sliver, longest = footprint.window_shape(loaded, frame, triangles)
                        shape = np.where(np.isfinite(sliver), sliver * longest, np.inf)
                        allowed = footprint.shift_px(loaded, frame, pixels, triangles)
                        ratio = np.sort(need / np.maximum(allowed, 1e-300))[::-1]
                        value = float(ratio[2]) if len(ratio) > 2 else 0.0
                        where = f"{path.name} {label} ({len(pixels)} px need a shift)"
                        if value > worst[(source, size)][0] or not worst[(source, size)][1]:
                            worst[(source, size)] = (value, where)
                        labels.append(f"{path.name} {size} {source} {label}")
                        records.append(np.stack([need, origin, shape, np.full(len(need), size),
                                                 np.full(len(need), SOURCES.index(source)),
                                                 np.full(len(need), len(records))], axis=1))
                        # How loose the shipped allowance is: its value over tol, on every compared pixel.
                        covered = np.flatnonzero(vis.covered & (gpu[..., 3] > 0.5))
                        sample = covered[:: max(1, len(covered) // 20000)]  # a sample: the allowance costs 8 shadings
                        tri = vis.triangle.reshape(-1)[sample]
                        spread = footprint.allowance(shader, sample, tri, vis.barycentric.reshape(-1, 3)[sample],
                                                     footprint.shift_px(loaded, frame, sample, tri))
                        loose[(source, size)][0] += int(np.count_nonzero(spread > DEFAULT_TOL)) * len(covered) // max(len(sample), 1)
                        loose[(source, size)][1] += len(covered)
            print(f"done {path.name}", flush=True)
    print(f"\nneeded / allowed shift: the 3rd largest per image, the largest over the images "
          f"(C_ORIGIN {footprint.C_ORIGIN:g}, C_SHAPE {footprint.C_SHAPE:g})")
    print(f"{'source':<8} {'size':>5} {'needed/allowed':>14}  {'allowance > tol':>15}   where")
    for (source, size), (value, where) in sorted(worst.items()):
        over, total = loose[(source, size)]
        print(f"{source:<8} {size:>5} {value:>14.3f}  {100 * over / max(total, 1):>14.3f}%   {where}")
    if records:
        data = np.concatenate(records)
        if opts["save"] is not None:
            np.savez_compressed(opts["save"], records=data, labels=np.array(labels),
                                columns=np.array(["need", "origin", "shape", "size", "source", "image"]))
        print("\nthe least C_ORIGIN covering every image but its 2 largest needs, for each C_SHAPE:")
        for s, source in enumerate(SOURCES):
            rows = data[data[:, 4] == s]
            if len(rows):
                frontier = ", ".join(f"{c_shape:g}: {least_origin(rows, c_shape):.3g}"
                                     for c_shape in (0, 0.25, 0.5, 1, 2, 4, 8, 16, 32))
                print(f"  {source:<8} C_SHAPE: C_ORIGIN  {frontier}")


def least_origin(rows: np.ndarray, c_shape: float) -> float:
    """The least C_ORIGIN at which EPS32 (C_ORIGIN R + c_shape S L) covers every record
    of ``rows`` (columns of :func:`main`'s records) but the 2 largest needs of each image."""
    need, origin, shape, image = rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 5]
    with np.errstate(invalid="ignore"):
        least = (need - footprint.EPS32 * c_shape * shape) / (footprint.EPS32 * origin)
    least = np.where(np.isnan(least), -np.inf, least)  # an infinite sliver term covers anything
    out = 0.0
    for i in np.unique(image):
        values = np.sort(least[image == i])
        if len(values) > 2:
            out = max(out, float(values[-3]))
    return out


if __name__ == "__main__":
    main()
