"""The output stage in float64: what the lit programs do to the colour last (docs/equation.md,
"The output stage"); the twin of glsl/chunks/output.glsl.

    c_out = encode(tone_map(clamp(e c, 0, OUTPUT_MAX)))      per channel

tone_map: none; Reinhard x / (1 + x); ACES, Krzysztof Narkowicz's fit (2016)
x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14) clamped to [0, 1]. encode: linear, or the sRGB
transfer function (IEC 61966-2-1): 12.92 c up to 0.0031308, 1.055 c^(1/2.4) - 0.055 above.
Every step is non-decreasing in c, which is what lets an allowance in the lit colour be carried
through exactly (:func:`carry`).
"""

from __future__ import annotations

import numpy as np

from ..imageio import linear_to_srgb
from ..model.scene import OUTPUT_MAX, Output

#: The sRGB transfer function's knee and the ACES fit's constants (glsl/chunks/output.glsl's).
SRGB_KNEE = 0.0031308
ACES = (2.51, 0.03, 2.43, 0.59, 0.14)


def tone_map(x: np.ndarray, name: str) -> np.ndarray:
    """The tone map ``name`` of x >= 0 (any shape), float64."""
    if name == "reinhard":
        return x / (1.0 + x)
    if name == "aces":
        a, b, c, d, e = ACES
        return np.clip(x * (a * x + b) / (x * (c * x + d) + e), 0.0, 1.0)
    return x


def encode(c: np.ndarray, name: str) -> np.ndarray:
    """The framebuffer encoding ``name`` of c >= 0 (any shape), float64."""
    if name == "srgb":  # the one the PNG writer's --srgb applies (knee SRGB_KNEE)
        return linear_to_srgb(c)
    return c


def apply(colour: np.ndarray, output: Output) -> np.ndarray:
    """The colour written for the lit colour ``colour`` (any shape, channels last), float64. A NaN
    stays NaN (the GPU's is undefined; the numerical policy keeps every lit colour finite)."""
    x = np.clip(np.asarray(colour, dtype=np.float64) * output.exposure, 0.0, OUTPUT_MAX)
    return encode(tone_map(x, output.tone_map), output.encoding)


def carry(colour: np.ndarray, allowance: np.ndarray, output: Output) -> np.ndarray:
    """(K,) the allowance ``allowance`` (K,) of the lit colours ``colour`` (K, 3) after the stage:
    for each pixel, the most any channel's output moves when its lit value moves by up to the
    allowance either way. Exact, since the stage is non-decreasing: the larger of f(c + a) - f(c)
    and f(c) - f(c - a)."""
    a = np.asarray(allowance, dtype=np.float64)[:, None]
    if not np.any(a):
        return np.zeros(len(colour))
    mid = apply(colour, output)
    up = apply(colour + a, output) - mid
    down = mid - apply(colour - a, output)
    return np.maximum(up, down).max(axis=1)
