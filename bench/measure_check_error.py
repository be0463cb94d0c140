"""Measurement behind `phongpack check`'s max-abs gate (docs/oracle.md, "Tolerances").

For every mesh (the bundled models/*.obj, and the real ones in PHONGPACK_EXTRA_MODELS when set),
sizes 64 and 256, the automatic rig (specular 1) and 1, 4 and 16 lights around the mesh, shininess 0 to 2000, every variant and both visibility
sources, the clean shaders are checked with no max-abs limit and the largest gated error (the
value the gate judges) is recorded. Prints, per source and shininess, the largest over everything,
the default gate at that shininess, and the margin; then the gated error of the two mutants the
gate exists for, on tests/data/check_scene.toml. A measurement, not a test.

    PHONGPACK_EXTRA_MODELS=/path/to/meshes python bench/measure_check_error.py [--quick]
"""

from __future__ import annotations

import os
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "harness"))
sys.path.insert(0, str(ROOT / "tests"))

from phongpack.resources import DEMO_MODELS  # noqa: E402
import phongpack  # noqa: E402
from phongpack import Light, Material, Scene, load_scene  # noqa: E402
from phongpack.model.camera import bounding_sphere  # noqa: E402
from phongpack.reference.oracle import shade_details, shade_visibility  # noqa: E402
from phongpack.verify.check import (SLACK_PIXELS, DEFAULT_TOL, CheckGates, check_variant, compute_visibility,  # noqa: E402
                                    default_max_abs, edge_neighbours, gated_error, run_check)
from phongpack.model.variants import LIT_VARIANTS as VARIANTS  # noqa: E402 (the lit gate; environment: measure_env_error.py)

SHININESS = (0.0, 1.0, 8.0, 32.0, 128.0, 512.0, 2000.0)
SIZES = (64, 256)
LIGHTS = (0, 1, 4, 16)  # 0: the automatic three-light rig with a full-strength highlight
SOURCES = ("gpu", "raycast")


def meshes() -> list[Path]:
    """The bundled models, then the extra ones that exist."""
    paths = [ROOT / "models" / name for name in DEMO_MODELS]
    extra = os.environ.get("PHONGPACK_EXTRA_MODELS")
    if extra:
        paths += sorted(p for p in Path(extra).iterdir()
                        if p.suffix.lower() in (".ply", ".stl", ".obj", ".glb", ".gltf", ".off"))
    return paths


def lights_around(centre: np.ndarray, radius: float, count: int) -> tuple[Light, ...]:
    """``count`` lights 1.5 to 3 radii from the centre, some behind, mixed attenuation."""
    rng = np.random.default_rng(count)
    out = []
    for _ in range(count):
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        out.append(Light(position=centre + radius * rng.uniform(1.5, 3.0) * direction,
                         ambient=rng.uniform(0, 0.05, 3), diffuse=rng.uniform(0.3, 1.0, 3) / np.sqrt(count),
                         specular=rng.uniform(0.5, 1.0, 3) / np.sqrt(count),
                         attenuation=np.array([1.0, rng.uniform(0, 0.2) / radius, rng.uniform(0, 0.1) / radius**2])))
    return tuple(out)


def judged_error(renderer, loaded, frame, variant, source, vis, neighbours) -> float:
    """The error the max-abs gate must stay above: the (SLACK_PIXELS + 1)-th largest gated error,
    the other triangles raycast admits allowed but not the footprint allowance (measured apart,
    bench/measure_env_error.py): what the gate alone must hold."""
    r = check_variant(renderer, loaded, frame, variant, None, source, CheckGates(max_abs=1e30), vis=vis)
    details = shade_details(loaded, frame, vis, variant, None)
    alternatives = [shade_visibility(loaded, frame, n, variant, None) for n in neighbours or [] if n.covered.any()]
    shininess = max(m.shininess for m in frame.materials)
    excuse = details.jump > min(DEFAULT_TOL, default_max_abs(source, shininess))  # one material: as check_variant
    errors = np.sort(gated_error(r.gpu, r.oracle, alternatives, excuse, details.slack).ravel())
    return float(errors[-1 - SLACK_PIXELS])


def clean(renderer: phongpack.Renderer, quick: bool) -> None:
    """Largest gated error of the clean shaders, per source and shininess."""
    worst: dict[tuple[str, float], tuple[float, str]] = defaultdict(lambda: (0.0, ""))
    alt_pixels = 0
    for path in meshes():
        try:
            base = phongpack.load_mesh(path)
        except Exception as exc:  # a mesh trimesh cannot load is reported, not fatal
            print(f"skip {path.name}: {exc}")
            continue
        centre, radius = bounding_sphere(base.positions)
        for size in SIZES[:1] if quick else SIZES:
            for count in LIGHTS:
                for shininess in SHININESS:
                    if count == 0:
                        scene = Scene(material=Material(shininess=shininess, specular=np.ones(3)), width=size, height=size)
                    else:
                        scene = Scene(material=Material(shininess=shininess, emission=np.full(3, 0.02)),
                                      lights=lights_around(centre, radius, count), width=size, height=size)
                    loaded, frame = renderer.resolve(base, scene)
                    for source in SOURCES:
                        # gpu: the ID pass drawn as each variant draws (Gouraud in one pass).
                        splits = (True, False) if source == "gpu" else (True,)
                        visibilities = {split: compute_visibility(source, loaded, frame, renderer, split)
                                        for split in splits}
                        vis = visibilities[True]
                        neighbours = edge_neighbours(loaded, frame, vis) if source == "raycast" else None
                        if neighbours:
                            alt_pixels += sum(int(n.covered.sum()) for n in neighbours)
                        for variant in VARIANTS:
                            seen = visibilities[variant != "gouraud" or source != "gpu"]
                            value = judged_error(renderer, loaded, frame, variant, source, seen, neighbours)
                            key = (source, shininess)
                            if value > worst[key][0]:
                                worst[key] = (value, f"{path.name} {size}px {'rig' if count == 0 else f'{count}L'} {variant}")
        print(f"done {path.name}", flush=True)
    print(f"\nclean shaders: {SLACK_PIXELS + 1}rd largest gated |GPU - oracle| per image, the largest over all images"
          f"\n(raycast: {alt_pixels} pixel offsets met another triangle)")
    print(f"{'source':<8} {'m_shi':>6} {'largest':>9} {'gate':>9} {'margin':>7}  where")
    for source in SOURCES:
        for shininess in SHININESS:
            value, where = worst[(source, shininess)]
            gate = default_max_abs(source, shininess)
            print(f"{source:<8} {shininess:>6g} {value:>9.2e} {gate:>9.2e} {gate / max(value, 1e-12):>6.1f}x  {where}")


def mutants() -> None:
    """Gated error of the mutants the max-abs gate is for, on the mutation scene."""
    from mutants import make_mutant

    scene = load_scene(ROOT / "tests" / "data" / "check_scene.toml")
    print("\nmutants on tests/data/check_scene.toml (shininess 12): gated error/gate, pixels over the gate")
    for name in ("output-brightened-0.1pct", "emission-where-nv-below-0.01"):
        glsl = make_mutant(ROOT / "glsl", Path(tempfile.mkdtemp()) / "glsl", name)
        with phongpack.Renderer(backend="egl", glsl_dir=glsl) as r:
            for model in ("sphere_high", "torus"):
                for size in (64, 256):
                    for source in SOURCES:
                        loaded, frame = r.resolve(ROOT / "models" / f"{model}.obj", scene.with_size(size, size))
                        res = run_check(r, loaded, frame, list(VARIANTS), visibility_source=source)
                        cells = " ".join(f"{x.variant}={x.gated_max_abs:.1e}/{x.max_abs_gate:.1e} "
                                         f"{x.over_max_abs_pixels}px{'' if x.passed else ' FAIL'}" for x in res)
                        print(f"  {name[:16]:<16} {model:<11} {size:>3} {source:<7} {cells}")


def main() -> None:
    quick = "--quick" in sys.argv
    with phongpack.Renderer(backend="egl") as renderer:
        clean(renderer, quick)
    mutants()


if __name__ == "__main__":
    main()
