"""The oracle's texture sampler: what GL's ``texture()`` returns for the harness's colour maps.

The GL twin (:mod:`phongpack.gl.textures`) uploads a :class:`~phongpack.model.textures.Texture`
as GL_SRGB8_ALPHA8 with GL_LINEAR minification and magnification and no mipmaps. For such a
texture GL decodes each texel from sRGB to linear *before* it filters (OpenGL 4.6, section
8.24), then blends the four texels around the sample point bilinearly (section 8.14.2):

    x = u * W - 1/2,   i0 = wrap(floor(x)),   i1 = wrap(floor(x) + 1),   a = frac(x)
    y = v * H - 1/2,   j0 = wrap(floor(y)),   j1 = wrap(floor(y) + 1),   b = frac(y)
    colour = (1-a)(1-b) T[j0,i0] + a(1-b) T[j0,i1] + (1-a)b T[j1,i0] + a b T[j1,i1]

with the wrap of each integer texel index as the spec's table 8.20 gives it:

    repeat  GL_REPEAT            i mod W
    clamp   GL_CLAMP_TO_EDGE     clamp(i, 0, W - 1)
    mirror  GL_MIRRORED_REPEAT   (W - 1) - mirror((i mod 2W) - W),  mirror(m) = m if m >= 0 else -(1 + m)

Row j of the decoded texture is GL's row j: j = 0 is t = 0, the image file's bottom row.
Everything is float64; alpha is not sampled (the shaders use the map's RGB only).
"""

from __future__ import annotations

import weakref
from functools import lru_cache

import numpy as np

from ..model.textures import WRAP_MODES, Texture

#: Samples handled per pass. Each temporary is then 64 KB, small enough for the allocator to reuse
#: it from pass to pass and for the cache to hold a pass's working set (measured faster than 2^15
#: or 2^16 samples a pass, which page-fault on fresh memory every pass).
BLOCK = 1 << 13

#: What a GL driver's sRGB texel decode may differ from the exact one by, in linear units: Mesa's
#: llvmpipe decodes through its own table, off by up to 1.19e-3 (code 218), measured by
#: bench/measure_texture_error.py; filtering adds under 1e-6. 1.5e-3 is that plus a quarter. The
#: oracle allows a pixel this much of each term a map multiplies (docs/oracle.md).
DECODE_TOL = 1.5e-3


def srgb_to_linear(values: np.ndarray) -> np.ndarray:
    """The exact sRGB EOTF, any shape, float64: x/12.92 up to 0.04045, ((x + 0.055)/1.055)^2.4 above.

    ``values`` are encoded sRGB in [0, 1] (uint8 texels divided by 255).
    """
    x = np.asarray(values, dtype=np.float64)
    return np.where(x <= 0.04045, x / 12.92, np.power((np.maximum(x, 0.04045) + 0.055) / 1.055, 2.4))


#: The 256 linear values of the 8-bit sRGB codes; exact, so decoding is one gather.
_LUT = srgb_to_linear(np.arange(256) / 255.0)
_LUT.setflags(write=False)

#: Decoded texels per Texture object (Texture hashes by identity); an entry dies with its Texture.
_DECODED: "weakref.WeakKeyDictionary[Texture, np.ndarray]" = weakref.WeakKeyDictionary()

#: One texel's linear RGB as a single 24-byte item: the sampler gathers whole texels at once
#: (one memory access per texel instead of one per channel, about twice as fast on big maps).
_TEXEL = np.dtype((np.void, 24))


def validate(texture: Texture) -> None:
    """ValueError naming the field when ``texture`` is not (H, W, 4) uint8 with known wrap modes."""
    pixels = texture.pixels
    if not isinstance(pixels, np.ndarray) or pixels.dtype != np.uint8 or pixels.ndim != 3 \
            or pixels.shape[2] != 4 or pixels.shape[0] < 1 or pixels.shape[1] < 1:
        shape = getattr(pixels, "shape", None)
        dtype = getattr(pixels, "dtype", type(pixels).__name__)
        raise ValueError(f"{texture.source or 'texture'}: pixels: expected an (H, W, 4) uint8 array, "
                         f"got shape {shape} of {dtype}")
    for field in ("wrap_s", "wrap_t"):
        mode = getattr(texture, field)
        if mode not in WRAP_MODES:
            raise ValueError(f"{texture.source or 'texture'}: {field}: expected one of {', '.join(WRAP_MODES)}; got {mode!r}")


def decode(texture: Texture) -> np.ndarray:
    """The texture's linear RGB in GL row order: (H, W, 3) float64, row 0 = t = 0 (the image's bottom row).

    Cached per Texture object and read-only; the cache assumes ``texture.pixels`` is not changed
    in place afterwards (make a new Texture instead).
    """
    linear = _DECODED.get(texture)
    if linear is None:
        validate(texture)
        # GL's first row is the image's bottom row: flip, then one exact table look-up per code.
        linear = np.ascontiguousarray(_LUT[texture.pixels[::-1, :, :3]])
        linear.setflags(write=False)
        _DECODED[texture] = linear
    return linear


#: Where each mode's reduced coordinate lies (see _reduce): (lowest, highest) in units of the period.
_RANGE = {"repeat": (0, 1), "mirror": (0, 2), "clamp": (-1, 2)}


def _wrap(index: np.ndarray, size: int, mode: str) -> np.ndarray:
    """Integer texel indices (any shape, int64) wrapped into [0, size) as GL's table 8.20 does."""
    if mode == "repeat":
        return np.mod(index, size)  # numpy's integer mod takes the divisor's sign: never negative
    if mode == "clamp":
        return np.clip(index, 0, size - 1)
    m = np.mod(index, 2 * size) - size
    return (size - 1) - np.where(m >= 0, m, -(1 + m))


@lru_cache(maxsize=64)
def _wrap_table(size: int, mode: str) -> tuple[int, np.ndarray]:
    """(lowest index, wrapped index of each) for every integer index a reduced coordinate can give.

    The sampler then wraps by one small gather instead of integer mods (which cost more than the
    whole rest of an axis).
    """
    low, high = _RANGE[mode]
    first = low * size - 1  # floor(low * size - 1/2)
    last = high * size  # floor(high * size - 1/2) + 1
    table = _wrap(np.arange(first, last + 1), size, mode).astype(np.intp)
    table.setflags(write=False)
    return first, table


def _reduce(coord: np.ndarray, mode: str) -> np.ndarray:
    """The coordinate moved into _RANGE[mode]; it samples the same texels with the same weights.

    repeat has a period of 1 and mirror one of 2, and c - P*floor(c/P) is exact in binary floating
    point (a tiny negative c rounds to P itself, which is as good as 0). Every clamp sample with
    c <= 0 (or >= 1) reads the edge texel alone, so clamping c to [-1, 2] changes nothing either.
    After this c * size cannot overflow however large the coordinate, and texel indices stay small.
    """
    if mode == "repeat":
        return coord - np.floor(coord)
    if mode == "mirror":
        return coord - 2.0 * np.floor(coord * 0.5)
    return np.clip(coord, -1.0, 2.0)


def _axis(coord: np.ndarray, size: int, mode: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i0, i1, a) along one axis for ``coord`` (n,) float64: the wrapped texel indices (n,) intp
    either side of the sample and the weight (n,) float64 of i1."""
    x = _reduce(coord, mode) * size - 0.5
    base = np.floor(x)
    weight = x - base
    first, table = _wrap_table(size, mode)
    offset = base.astype(np.intp) - first
    return table[offset], table[offset + 1], weight


def sample(texture: Texture, uv: np.ndarray) -> np.ndarray:
    """What GL's ``texture(map, uv).rgb`` returns for ``texture`` uploaded by the GL twin, in float64.

    Parameters
    ----------
    texture : Texture
    uv : (N, 2) float
        Texture coordinates (u along the width, v = 0 at the image's bottom); any finite values,
        outside [0, 1] included: the texture's wrap modes decide what they read.

    Returns
    -------
    (N, 3) float64 linear RGB.

    Raises
    ------
    ValueError
        When ``uv`` is not (N, 2) or holds a NaN or infinity (GL's result is undefined there),
        or the texture is malformed.
    """
    uv = np.asarray(uv, dtype=np.float64)
    if uv.ndim != 2 or uv.shape[1] != 2:
        raise ValueError(f"uv: expected an (N, 2) array, got shape {uv.shape}")
    if not np.isfinite(uv).all():
        raise ValueError("uv: expected finite texture coordinates, got NaN or infinity")
    linear = decode(texture)
    h, w = linear.shape[:2]
    texels = linear.reshape(h * w, 3).view(_TEXEL).reshape(h * w)
    out = np.empty((len(uv), 3), dtype=np.float64)
    for start in range(0, len(uv), BLOCK):
        block = uv[start:start + BLOCK]
        n = len(block)
        i0, i1, a = _axis(block[:, 0], w, texture.wrap_s)
        j0, j1, b = _axis(block[:, 1], h, texture.wrap_t)
        # Flat texel index of row j, column i: j * W + i. Lerp along u in each row, then along v.
        j0 *= w
        j1 *= w
        a = a[:, None]
        b = b[:, None]
        low = texels[j0 + i0].view(np.float64).reshape(n, 3)
        low += (texels[j0 + i1].view(np.float64).reshape(n, 3) - low) * a
        high = texels[j1 + i0].view(np.float64).reshape(n, 3)
        high += (texels[j1 + i1].view(np.float64).reshape(n, 3) - high) * a
        high -= low
        high *= b
        low += high
        out[start:start + n] = low
    return out
