"""Measurement behind the textured-case tolerance: GL's texture() versus the oracle's sampler.

For random sRGB textures of several sizes, each wrap mode and uv drawn from several ranges
(around [0, 1], far outside it, near +-1e3 where float32 keeps few bits below the texel), GL's
texture(u_map, uv).rgb (tests/texprobe.py: an upload by phongpack.gl.textures, a float32
target) is compared with phongpack.reference.texture.sample at the same float32 uv. Prints the
largest |difference| in linear units, split in two:

  total    GL versus the oracle (what a textured check has to allow for);
  filter   GL versus the oracle's bilinear filter run on GL's own sRGB decode (GL's decode of the
           256 codes is read back first), i.e. what is left once the driver's sRGB approximation
           is taken out: coordinate and weight arithmetic.
  uv32     the oracle at float64 uv versus the oracle at the same uv rounded to float32: the floor
           of what a float32 texture coordinate costs before GL's own arithmetic (a real render's
           interpolated uv differs by at least this much between GL and a float64 oracle).

A measurement, not a test.   python bench/measure_texture_error.py [--quick]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "harness"))
sys.path.insert(0, str(ROOT / "tests"))

import phongpack  # noqa: E402
from phongpack.model.textures import WRAP_MODES, Texture  # noqa: E402
from phongpack.reference import texture as reference  # noqa: E402
from texprobe import gl_sample  # noqa: E402

SIZES = ((7, 5), (512, 512), (2048, 2048), (1000, 3))
RANGES = {"[-3, 4]": (-3.0, 4.0), "[0, 1]": (0.0, 1.0), "1e3 + [0, 1]": (1000.0, 1001.0), "-1e3 + [0, 1]": (-1000.0, -999.0)}


def gl_decode(renderer: phongpack.Renderer) -> np.ndarray:
    """(256,) float64: GL's linear value of each sRGB code, read at texel centres of a 256x1 map."""
    pixels = np.full((1, 256, 4), 255, dtype=np.uint8)
    pixels[0, :, :3] = np.arange(256)[:, None]
    uv = np.stack([(np.arange(256) + 0.5) / 256, np.full(256, 0.5)], 1)
    return gl_sample(renderer, Texture(pixels, "clamp", "clamp"), uv)[:, 0].astype(np.float64)


def sample_with(lut: np.ndarray, texture: Texture, uv: np.ndarray) -> np.ndarray:
    """The oracle's sampler with ``lut`` (256,) as the sRGB decode (a fresh Texture, so no cache is shared)."""
    saved = reference._LUT
    reference._LUT = lut
    try:
        return reference.sample(Texture(texture.pixels, texture.wrap_s, texture.wrap_t), uv)
    finally:
        reference._LUT = saved


def main(argv: list[str]) -> int:
    quick = "--quick" in argv
    count = 1 << 16 if quick else 1 << 20
    rng = np.random.default_rng(2026)
    with phongpack.Renderer(backend="egl") as renderer:
        print(f"GL: {renderer.info['GL_RENDERER']}; {count} random uv per row, random uint8 texels")
        lut = gl_decode(renderer)
        decode_error = np.abs(lut - reference._LUT)
        worst = int(decode_error.argmax())
        print(f"GL's sRGB decode vs the exact EOTF: max |error| {decode_error.max():.4e} at code {worst} "
              f"({lut[worst]:.6f} vs {reference._LUT[worst]:.6f}); at code 1: {lut[1]:.4e} vs {reference._LUT[1]:.4e}")
        print(f"{'size':>10} {'wrap':>7} {'uv range':>14} {'total':>10} {'filter':>10} {'uv32':>10}")
        overall = dict.fromkeys(("total", "filter", "uv32"), 0.0)
        for width, height in SIZES:
            pixels = rng.integers(0, 256, (height, width, 4), dtype=np.uint8)
            for mode in WRAP_MODES:
                texture = Texture(pixels, mode, mode)
                for label, (low, high) in RANGES.items():
                    uv64 = rng.uniform(low, high, (count, 2))
                    uv = uv64.astype(np.float32)
                    gl = gl_sample(renderer, texture, uv).astype(np.float64)
                    oracle = reference.sample(texture, uv)
                    row = {"total": float(np.abs(gl - oracle).max()),
                           "filter": float(np.abs(gl - sample_with(lut, texture, uv)).max()),
                           "uv32": float(np.abs(reference.sample(texture, uv64) - oracle).max())}
                    for key, value in row.items():
                        overall[key] = max(overall[key], value)
                    print(f"{f'{width}x{height}':>10} {mode:>7} {label:>14} "
                          + " ".join(f"{row[key]:>10.3e}" for key in overall))
        print("largest: " + ", ".join(f"{key} {value:.4e}" for key, value in overall.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
