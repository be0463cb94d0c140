"""How far the WebGL2 and three.js pages (headless Chromium, SwiftShader) are from the oracle.

    python bench/measure_webgl2_error.py [--size 96x80]

Per model, light count, shininess, variant and page, the fields of examples/webgl2/judge.py's
Verdict: the pixels only one side covers, the largest error on interior pixels (two pixels or
more from a silhouette), the silhouette-band pixels over the interior gate, the largest error
anywhere and the median (errors as ``phongpack check`` takes them: the edge's other triangle
allowed). tests/test_webgl2.py's gates and docs/shaders.md ("WebGL2 and three.js") come from
this table.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "harness"))
sys.path.insert(0, str(ROOT / "examples" / "webgl2"))

import drive  # noqa: E402
from export_scene import scene_json, turned, with_lights  # noqa: E402
from judge import VARIANTS, judge, oracle_case  # noqa: E402
from phongpack import Material, Scene, load_mesh  # noqa: E402
from phongpack.model.frame import resolve_frame  # noqa: E402
from phongpack.model.variants import DEFAULT_MAX_LIGHTS  # noqa: E402

#: (model, turned): the bundled meshes, and the torus under export_scene.turned().
MODELS = (("torus.obj", False), ("torus.obj", True), ("sphere_low.obj", False), ("sphere_high.obj", False),
          ("cube.obj", False))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="96x80")
    args = parser.parse_args()
    width, height = (int(v) for v in args.size.split("x"))
    with tempfile.TemporaryDirectory(prefix="phongpack-webgl2-") as tmp:
        print_table(width, height, Path(tmp))


def print_table(width: int, height: int, scratch: Path) -> None:
    """Write each case's scene JSON into ``scratch``, serve it as /scratch/ and print a row per page."""
    print(f"{'model':<16} {'L':>2} {'shi':>4} {'variant':<12} {'page':<11} {'cov':>4} {'interior':>9} "
          f"{'sil>gate':>8} {'max':>9} {'median':>9}")
    with drive.serve(ROOT, {"/scratch/": scratch}) as base, drive.chromium() as browser:
        for model, turn in MODELS:
            loaded = load_mesh(ROOT / "models" / model)
            label = f"{Path(model).stem}{'-turned' if turn else ''}"
            for lights in (1, 3, 16):
                for shininess in (0.0, 32.0, 64.0):
                    scene = Scene(width=width, height=height, material=Material(shininess=shininess),
                                  model_matrix=turned() if turn else np.eye(4))
                    frame = with_lights(resolve_frame(loaded, scene, DEFAULT_MAX_LIGHTS), lights)
                    name = f"{label}-{lights}-{shininess:g}.json"
                    (scratch / name).write_text(json.dumps(scene_json(loaded, frame)))
                    case = oracle_case(loaded, frame)
                    for variant in VARIANTS:
                        for page in ("index.html", "three.html"):
                            out = drive.render_page(browser, f"{base}/examples/webgl2/{page}", f"/scratch/{name}",
                                                    variant)
                            v = judge(out.image, case, variant)
                            print(f"{label:<16} {lights:>2} {shininess:>4.0f} {variant:<12} {page:<11} "
                                  f"{v.coverage_mismatch:>4} {v.interior_max:>9.2e} {v.silhouette_over:>8} "
                                  f"{v.max_abs:>9.2e} {v.median:>9.2e}", flush=True)


if __name__ == "__main__":
    main()
