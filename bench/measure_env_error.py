"""Measurement behind the environment variants' allowance in `phongpack check` (docs/oracle.md).

An environment lookup's direction can turn fast across the screen (a mirror sphere's rim sweeps
tenths of a radian per pixel), so the sub-pixel distance between the point the GPU shades and
the oracle's moves the colour. The oracle allows, per pixel,

    SHIFT_PX[source] * rate + ANGLE_RAD[reflect or refract] * S * sum(share * contrast)

(rate: how fast the pixel's colour changes per pixel of screen, from the pixel shaded again
1/16 pixel right and down on its own triangle's plane; S: texels per face side; share: a
lookup's weight in the colour; contrast: the range of the 2 x 2 texels filtered). This script
renders every bundled model (and PHONGPACK_EXTRA_MODELS when set) with mirror, glass,
dispersion and Phong with reflectivity 0.5, in the checker and sky environments, at 64 and 256
pixels (512 without --quick), and prints, per visibility source, the shift each pixel's error
implies (its error beyond check's max-abs gate and the other allowances, over the lookups'
allowance per pixel of shift: the shift check needs to pass it), its largest value against SHIFT_PX, and the share of pixels whose lookup
allowance at SHIFT_PX exceeds the tolerance.

    PHONGPACK_EXTRA_MODELS=/path/to/meshes python bench/measure_env_error.py [--quick]
        [--sizes 768 ...] [--models bunny.ply CesiumMilkTruck.glb ...]
"""

from __future__ import annotations

import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "harness"))

import phongpack  # noqa: E402
from phongpack.model.scene import Environment, Material, Scene  # noqa: E402
from phongpack.model.program import ProgramSpec  # noqa: E402
from phongpack.reference import environment  # noqa: E402
from phongpack.reference.oracle import shade_details, shade_visibility  # noqa: E402
from measure_check_error import meshes  # noqa: E402 (the same model set as the lit gate's)
from phongpack.verify.check import (DEFAULT_TOL, compute_visibility, default_max_abs, edge_neighbours,  # noqa: E402
                                    gated_error)

SOURCES = ("gpu", "raycast")
VARIANTS = ("mirror", "glass", "dispersion", "phong")  # phong with reflectivity 0.5
ENVIRONMENTS = ("checker", "sky")


def options(argv: list[str]) -> tuple[tuple[int, ...], set[str] | None]:
    """(sizes, model file names or None for all) from --quick, --sizes N ... and --models NAME ..."""
    sizes: tuple[int, ...] = (64, 256) if "--quick" in argv else (64, 256, 512)
    models = None
    for flag in ("--sizes", "--models"):
        if flag in argv:
            values = []
            for item in argv[argv.index(flag) + 1:]:
                if item.startswith("--"):
                    break
                values.append(item)
            if flag == "--sizes":
                sizes = tuple(int(v) for v in values)
            else:
                models = set(values)
    return sizes, models


def main() -> None:
    sizes, only = options(sys.argv[1:])
    shipped = dict(environment.SHIFT_PX)
    worst: dict[str, tuple[float, str]] = defaultdict(lambda: (0.0, ""))
    loose = defaultdict(lambda: [0, 0])  # source -> [pixels whose allowance exceeds tol, pixels]
    with phongpack.Renderer(backend="egl") as renderer:
        for path in meshes():
            if only is not None and path.name not in only:
                continue
            try:
                base = phongpack.load_mesh(path)
            except Exception as exc:  # a mesh trimesh cannot load is reported, not fatal
                print(f"skip {path.name}: {exc}")
                continue
            for size in sizes:
                for env in ENVIRONMENTS:
                    scene = Scene(material=Material(reflectivity=0.5), material_keys=frozenset({"reflectivity"}),
                                  environment=Environment("procedural", env), width=size, height=size)
                    loaded, frame = renderer.resolve(base, scene)
                    for source in SOURCES:
                        vis = compute_visibility(source, loaded, frame, renderer)
                        neighbours = edge_neighbours(loaded, frame, vis) if source == "raycast" else []
                        for variant in VARIANTS:
                            gpu = renderer.render_spec(loaded, frame, ProgramSpec(shading=variant))
                            slack = {}
                            for shift in (0.0, 1.0):  # the other allowances alone, then plus one pixel's shift
                                environment.SHIFT_PX = {s: shift for s in SOURCES}
                                try:
                                    slack[shift] = shade_details(loaded, frame, vis, variant).slack
                                finally:
                                    environment.SHIFT_PX = shipped
                            per_px = slack[1.0] - slack[0.0]  # the lookups' allowance per pixel of shift
                            details = shade_details(loaded, frame, vis, variant)
                            alternatives = [shade_visibility(loaded, frame, n, variant) for n in neighbours
                                            if n.covered.any()]
                            excuse = details.jump > DEFAULT_TOL
                            error = gated_error(gpu, details.image, alternatives, excuse, slack[0.0])
                            # What check judges: the error beyond the max-abs gate must be covered.
                            shininess = max(m.shininess for m in frame.materials) if variant == "phong" else 0.0
                            gate = default_max_abs(source, shininess)  # as check_variant: no shininess read
                            moved = (error > gate) & (per_px > 0)
                            implied = np.where(moved, (error - gate) / np.where(per_px > 0, per_px, 1.0), 0.0)
                            unexplained = int(np.count_nonzero((error > DEFAULT_TOL) & (per_px == 0)))
                            # The third largest: check allows SLACK_PIXELS (2) stray pixels.
                            value = float(np.sort(implied.ravel())[-3])
                            where = f"{path.name} {size}px {env} {variant}" + (
                                f" ({unexplained} px over tol with no lookup allowance)" if unexplained else "")
                            if value > worst[source][0]:
                                worst[source] = (value, where)
                            covered = details.image[..., 3] > 0.5
                            loose[source][0] += int(np.count_nonzero(shipped[source] * per_px[covered] > DEFAULT_TOL))
                            loose[source][1] += int(np.count_nonzero(covered))
            print(f"done {path.name}", flush=True)
    print("\nshift implied by the error (px): the 3rd largest per image, the largest over all images")
    print(f"{'source':<8} {'implied':>9} {'SHIFT_PX':>9} {'margin':>7}  lookup allowance > tol   where")
    for source in SOURCES:
        value, where = worst[source]
        over, total = loose[source]
        print(f"{source:<8} {value:>9.2e} {shipped[source]:>9.1e} {shipped[source] / max(value, 1e-12):>6.1f}x"
              f"  {100 * over / max(total, 1):>6.3f}% of px   {where}")


if __name__ == "__main__":
    main()
