"""Make the pictures in README.md and docs/ (run: make figures).

docs/img/models.png: every bundled model (rows) in every shading variant (columns), under
the default camera and three-light rig with a warm material, 8-bit linear (clamped).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "harness"))

from phongpack import Material, Renderer, Scene  # noqa: E402
from phongpack.imageio import atomic_write_bytes, to_rgba8  # noqa: E402

VARIANTS = ("gouraud", "phong", "blinn-phong")
MODELS = ("sphere_low", "sphere_high", "torus", "cube")
TILE = 200
LABEL = 22


def models_grid(renderer: Renderer) -> Image.Image:
    """Rows of models, columns of variants, labelled, on a dark background."""
    width, height = LABEL * 5 + TILE * len(VARIANTS), LABEL + TILE * len(MODELS)
    sheet = Image.new("RGB", (width, height), (24, 24, 28))
    draw = ImageDraw.Draw(sheet)
    left = LABEL * 5
    for c, variant in enumerate(VARIANTS):
        draw.text((left + c * TILE + 8, 5), variant, fill=(230, 230, 230))
    # A warm material shows the highlights better than the default grey.
    material = Material(ambient=np.array([0.3, 0.15, 0.1]), diffuse=np.array([0.75, 0.38, 0.22]),
                        specular=np.full(3, 0.6), shininess=40.0)
    scene = Scene(width=TILE, height=TILE, material=material, background=np.array([0.02, 0.02, 0.025]))
    for r, model in enumerate(MODELS):
        draw.text((6, LABEL + r * TILE + TILE // 2 - 6), model, fill=(230, 230, 230))
        for c, variant in enumerate(VARIANTS):
            image = renderer.render(ROOT / "models" / f"{model}.obj", scene, shading=variant)
            tile = Image.fromarray(to_rgba8(image)[..., :3])
            sheet.paste(tile, (left + c * TILE, LABEL + r * TILE))
    return sheet


def main() -> int:
    out = ROOT / "docs" / "img"
    out.mkdir(parents=True, exist_ok=True)
    with Renderer() as renderer:
        sheet = models_grid(renderer)
    import io

    buf = io.BytesIO()
    sheet.save(buf, format="PNG", optimize=True)
    atomic_write_bytes(out / "models.png", buf.getvalue())
    print(out / "models.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
