"""`phongpack check` of the pack's own shaders over every model file in a folder: a FAIL here is a
false FAIL, since the shaders are correct.

For each file trimesh loads (with at least one triangle), each size and each visibility source,
every variant is checked with the default scene and gates, and one row is printed per variant:
the file, size, source, variant, pass/FAIL, the largest error the max-abs gate judged and the
gate, and what the allowances allowed: the pixels that pass only thanks to them (the footprint
allowance, and with raycast the admissible other triangles) and the most they took off one
pixel's error. Then a summary: files, checks, and every FAIL.

    python bench/sweep_check.py DIR [--sizes 96 512] [--visibility gpu raycast] [--quiet]

DIR is any folder of models: the trimesh project's test models (its ``models/`` folder, 106 files
that load), the real models of PHONGPACK_EXTRA_MODELS, or the bundled ``models/``. ``--quiet``
prints the FAIL rows and the summary only.
"""

from __future__ import annotations

import sys
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "harness"))
sys.path.insert(0, str(ROOT / "bench"))

import phongpack  # noqa: E402
from arguments import after  # noqa: E402
from phongpack.errors import PhongpackError  # noqa: E402
from phongpack.model.scene import Scene  # noqa: E402
from phongpack.model.variants import VARIANTS  # noqa: E402
from phongpack.verify.check import run_check  # noqa: E402


def options(argv: list[str]) -> tuple[Path, tuple[int, ...], tuple[str, ...], bool]:
    """(folder, sizes, sources, quiet) from the command line."""
    if not argv or argv[0].startswith("--"):
        sys.exit(__doc__)
    sizes = tuple(int(v) for v in after(argv, "--sizes") or (96, 512))
    sources = tuple(after(argv, "--visibility") or ("gpu", "raycast"))
    return Path(argv[0]), sizes, sources, "--quiet" in argv


def main() -> None:
    folder, sizes, sources, quiet = options(sys.argv[1:])
    warnings.simplefilter("ignore")  # trimesh's and numpy's warnings about odd files are not the table
    fails, refused, checks, files = [], [], 0, 0
    start = time.perf_counter()
    print(f"{'file':<34} {'size':>5} {'source':<8} {'variant':<12} {'result':<6} {'gated':>9} {'gate':>9} "
          f"{'allowed px':>10} {'largest':>9}")
    with phongpack.Renderer(backend="egl") as renderer:
        for path in sorted(p for p in folder.iterdir() if p.is_file()):
            try:
                base = phongpack.load_mesh(path)
            except Exception:  # not a mesh trimesh loads (a texture, an archive, a point cloud)
                continue
            if not len(base.faces):
                continue
            files += 1
            for size in sizes:
                for source in sources:
                    try:
                        loaded, frame = renderer.resolve(base, Scene(width=size, height=size))
                        results = run_check(renderer, loaded, frame, list(VARIANTS), visibility_source=source)
                    except PhongpackError as exc:  # what check refuses in one line (exit 2): not a FAIL
                        refused.append(f"{path.name[:34]:<34} {size:>5} {source:<8} refused: {exc}")
                        print(refused[-1])
                        continue
                    for r in results:
                        checks += 1
                        row = (f"{path.name[:34]:<34} {size:>5} {source:<8} {r.variant:<12} "
                               f"{'pass' if r.passed else 'FAIL':<6} {r.gated_max_abs:>9.2e} {r.max_abs_gate:>9.2e} "
                               f"{r.rescued_pixels:>10d} {r.largest_rescue:>9.2e}")
                        if not r.passed:
                            fails.append(row)
                        if not quiet or not r.passed:
                            print(row, flush=True)
    print(f"\n{files} files, {checks} checks ({len(VARIANTS)} variants x {len(sizes)} sizes x {len(sources)} "
          f"sources each), {len(fails)} FAIL, {len(refused)} refused, {time.perf_counter() - start:.0f} s")
    for row in fails + refused:
        print(row)


if __name__ == "__main__":
    main()
