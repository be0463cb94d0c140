"""Comparisons that allow for rasterisation: the position-deviation rule of a baseline gate.

Two GPUs place the same triangles a fraction of a pixel apart, so an edge, a silhouette or a
highlight's peak lands on a neighbouring pixel. Matching a pixel against its own place only
fails every case; matching it against one neighbour lets colour bugs through. The rule here,
in the spirit of dEQP's ``intThresholdPositionDeviationCompare``: a pixel's **excess** is how
far each channel lies outside the range the other image spans over its pixels within ``n``
pixels (a square of side 2n + 1), taken both ways (the new image against the baseline's
neighbourhood, and the baseline against the new image's), the larger; its coverage differs
only where no pixel within ``n`` of the other image has the same coverage. The gates (max_abs,
mean_abs, the share over the threshold) then judge the excess in place of the difference.

Every channel counts the same, the background and alpha (the coverage) included, so that near
a silhouette the range spans surface and background, as the pixels either image could rightly
show there. Measured on the bundled torus at 160x120 with the default scene
(tests/test_deviation.py): every vertex moved 0.4 px to the right leaves 12 pixels over 1e-3 with
``n = 1`` (0.19% of the 6,392 covered; largest 9.7e-3, highlight peaks falling between pixel
centres; mean 7.3e-6), where the plain comparison puts over 20% of them over; a 1% colour change
still puts 604 over (9.4%; mean 2.8e-4), though its largest excess, 8.8e-3, is under a max_abs
loosened to 1e-2: the over share and mean_abs catch it.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

#: The largest position deviation a gate may allow, in pixels.
MAX_DEVIATION = 8


def _span(image: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(H, W, 4) each: the smallest and largest value of each channel of ``image`` (H, W, 4),
    alpha (the coverage) included, over its pixels within ``n`` of each pixel. The background
    counts as any value does: near a silhouette the range spans surface and background, as the
    pixels either image could rightly show there."""
    size = (2 * n + 1, 2 * n + 1, 1)
    return (ndimage.minimum_filter(image, size=size, mode="nearest"),
            ndimage.maximum_filter(image, size=size, mode="nearest"))


def _one_way(seen: np.ndarray, other: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``seen``'s distance (H, W) outside ``other``'s span near each pixel, max over RGB, and
    (H, W) bool where its coverage lies outside the span of ``other``'s."""
    low, high = _span(other, n)
    out = np.maximum(np.maximum(low - seen, seen - high), 0.0)
    return out[..., :3].max(axis=-1), out[..., 3] > 0.5


def position_excess(image: np.ndarray, baseline: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The excess (H, W) float64 of ``image`` against ``baseline`` (both (H, W, 4), alpha the
    coverage) under a deviation of ``n`` pixels, both ways (module docstring); and the (H, W)
    bool pixels whose coverage no pixel within ``n`` of the other image matches."""
    image = np.asarray(image, dtype=np.float64)
    baseline = np.asarray(baseline, dtype=np.float64)
    forth, forth_cover = _one_way(image, baseline, n)
    back, back_cover = _one_way(baseline, image, n)
    return np.maximum(forth, back), forth_cover | back_cover
