"""Image metrics and pictures for GPU-versus-oracle comparisons.

Errors are taken over the RGB channels of pixels both images cover; coverage itself is
compared separately (a pixel one side covers and the other does not).
"""

from __future__ import annotations

import io
import math
from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class Metrics:
    """Differences between a tested image and a reference, (H, W, 4) each."""

    max_abs: float  # largest |a - b| over channels and covered pixels
    mean_abs: float  # mean |a - b| over channels and covered pixels
    rmse: float  # root mean square of a - b
    psnr: float  # 10 log10(1 / mse), peak 1 (linear colour); inf when identical
    over_tol_fraction: float  # share of commonly covered pixels with some channel off by more than tol
    over_tol_pixels: int  # the same, counted
    coverage_mismatch: int  # pixels covered by exactly one of the two images
    coverage_mismatch_fraction: float  # the same, as a share of the pixels either covers
    tol: float
    pixels: int  # pixels both cover and compared (not excused)
    excused: int = 0  # pixels left out: the equation is discontinuous there within float32 rounding

    def as_dict(self) -> dict[str, float | int]:
        """JSON-ready values (inf is not JSON: PSNR of identical images is 999, of a non-finite error -999)."""
        out = asdict(self)
        if math.isinf(out["psnr"]):  # identical: 999; a non-finite error: -999
            out["psnr"] = math.copysign(999.0, out["psnr"])
        return out


def compare(image: np.ndarray, reference: np.ndarray, tol: float, excuse: np.ndarray | None = None,
            slack: np.ndarray | None = None) -> Metrics:
    """Metrics of ``image`` against ``reference``; both (H, W, 4), alpha = coverage.

    ``excuse`` ((H, W) bool) marks pixels left out of the error statistics (counted apart).
    ``slack`` ((H, W) float) is added to ``tol`` per pixel (a map's decode allowance).
    """
    a_cov = image[..., 3] > 0.5
    b_cov = reference[..., 3] > 0.5
    both = a_cov & b_cov
    excused = 0
    if excuse is not None:
        excused = int(np.count_nonzero(both & excuse))
        both &= ~excuse
    either = a_cov | b_cov
    mismatch = int(np.count_nonzero(a_cov ^ b_cov))
    diff = np.abs(image[..., :3].astype(np.float64) - reference[..., :3].astype(np.float64))[both]
    if diff.size:
        max_abs = float(diff.max())
        if not math.isfinite(max_abs):  # max propagates NaN: a finite image pays no other look
            diff[~np.isfinite(diff)] = np.inf  # a NaN is as wrong as a value can be (it compares false with every gate)
            max_abs = math.inf
        with np.errstate(over="ignore", invalid="ignore"):
            mse = float(np.mean(diff**2))
        mean_abs = float(diff.mean())
        limit = tol if slack is None else tol + slack[both]
        over_pixels = int(np.count_nonzero(diff.max(axis=1) > limit))
    else:
        mse = max_abs = mean_abs = 0.0
        over_pixels = 0
    over = over_pixels / max(int(both.sum()), 1)
    psnr = math.inf if mse == 0 else -math.inf if math.isinf(mse) else 10 * math.log10(1.0 / mse)
    return Metrics(max_abs=max_abs, mean_abs=mean_abs, rmse=math.sqrt(mse), psnr=psnr, over_tol_fraction=over,
                   over_tol_pixels=over_pixels,
                   coverage_mismatch=mismatch, coverage_mismatch_fraction=mismatch / max(int(either.sum()), 1),
                   tol=tol, pixels=int(both.sum()), excused=excused)


def error_map(image: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(H, W) float64: max channel |difference| where both cover; inf where coverage differs."""
    a_cov = image[..., 3] > 0.5
    b_cov = reference[..., 3] > 0.5
    err = np.abs(image[..., :3].astype(np.float64) - reference[..., :3].astype(np.float64)).max(axis=-1)
    err = np.where(a_cov & b_cov, err, 0.0)
    err[a_cov ^ b_cov] = np.inf
    return err


def worst_pixel(image: np.ndarray, reference: np.ndarray) -> tuple[int, int, float] | None:
    """(x, y, |difference|) of the pixel with the largest max-channel |difference| among the
    pixels both images cover (the first in row order on ties; a NaN counts as inf); None when
    no pixel differs. Coverage mismatches are counted apart, never the worst pixel."""
    both = (image[..., 3] > 0.5) & (reference[..., 3] > 0.5)
    err = np.abs(image[..., :3].astype(np.float64) - reference[..., :3].astype(np.float64)).max(axis=-1)
    return worst_in(np.where(both, np.nan_to_num(err, nan=np.inf, posinf=np.inf), 0.0))


def worst_in(error: np.ndarray) -> tuple[int, int, float] | None:
    """(x, y, value) of the largest finite-or-inf value of an (H, W) error map that is not a
    coverage mark (the first in row order on ties), None when every value is 0. In maps from
    :func:`error_map` inf marks coverage; pass those through :func:`worst_pixel` instead."""
    flat = int(np.argmax(error))
    y, x = divmod(flat, error.shape[1])
    return (x, y, float(error[y, x])) if error[y, x] > 0 else None


def over_mask(image: np.ndarray, reference: np.ndarray, threshold: float, error: np.ndarray | None = None) -> np.ndarray:
    """(H, W) bool: pixels both cover with some channel off by more than ``threshold``
    (the pixels :func:`compare` counts in ``over_tol_pixels``); ``error``: the (H, W) map to
    judge instead of :func:`error_map`'s (inf where coverage differs)."""
    err = error_map(image, reference) if error is None else error
    return np.isfinite(err) & (err > threshold)


#: The one scale of every diff picture (check's diff.png and side_by_side.png, compare's tiles,
#: the reports' heatmaps, the plugin's diff picture): max-channel |difference| on a log scale
#: from DIFF_LOW (black) to DIFF_TOP (white), six decades, the same in every picture so that two
#: pictures' colours mean the same error; each picture marks its own threshold on the bar.
DIFF_LOW, DIFF_TOP = 1e-6, 1.0


# The heatmap's colour ramp, black-blue-red-yellow-white, evenly spaced over [0, 1].
RAMP_STOPS = ((0, 0, 0), (40, 40, 160), (200, 30, 30), (250, 200, 40), (255, 255, 255))


def _colormap(t: np.ndarray) -> np.ndarray:
    """(...,) values in [0, 1] -> (..., 3) uint8 on :data:`RAMP_STOPS`."""
    stops = np.array(RAMP_STOPS, dtype=np.float64)
    x = np.clip(t, 0, 1) * (len(stops) - 1)
    i = np.minimum(x.astype(int), len(stops) - 2)
    f = (x - i)[..., None]
    return (stops[i] * (1 - f) + stops[i + 1] * f).astype(np.uint8)


def heatmap_rgb(image: np.ndarray, reference: np.ndarray, low: float = DIFF_LOW, top: float = DIFF_TOP,
                error: np.ndarray | None = None) -> np.ndarray:
    """(H, W, 3) uint8: max-channel |difference| on a log scale from ``low`` to ``top``
    (default the fixed :data:`DIFF_LOW`..:data:`DIFF_TOP`); magenta = coverage mismatch, grey =
    background on both sides (black means no error). ``error``: the (H, W) error to show
    instead of :func:`error_map`'s (check's, after its allowances), inf where coverage differs."""
    err = error_map(image, reference) if error is None else error
    t = (np.log10(np.maximum(err, low)) - math.log10(low)) / max(math.log10(top) - math.log10(low), 1e-12)
    rgb = _colormap(np.where(np.isfinite(t), t, 0))
    rgb[~np.isfinite(err)] = (255, 0, 255)
    neither = (image[..., 3] <= 0.5) & (reference[..., 3] <= 0.5)
    rgb[neither] = (48, 48, 48)
    return rgb


def draw_scale(canvas, x: int, y: int, width: int, low: float, top: float, tol: float) -> None:
    """Draw the heatmap's colour bar (10 px high, labels below, tol marked in green) on a PIL image."""
    from PIL import Image, ImageDraw

    draw = ImageDraw.Draw(canvas)
    ramp = _colormap(np.linspace(0, 1, width))[None].repeat(10, axis=0)
    canvas.paste(Image.fromarray(ramp), (x, y))
    tol_x = x + int((math.log10(tol) - math.log10(low)) / max(math.log10(top) - math.log10(low), 1e-12) * width)
    draw.line([(tol_x, y - 2), (tol_x, y + 11)], fill=(0, 255, 0), width=1)
    draw.text((x, y + 13), f"{low:.0e}", fill=(220, 220, 220))
    draw.text((max(tol_x - 20, x + 50), y + 13), f"tol {tol:.0e}", fill=(0, 255, 0))
    draw.text((x + width - 40, y + 13), f"{top:.0e}", fill=(220, 220, 220))


def diff_heatmap(image: np.ndarray, reference: np.ndarray, tol: float, error: np.ndarray | None = None):
    """A PIL image: :func:`heatmap_rgb` on the fixed scale with a labelled colour bar below it,
    ``tol`` marked. ``error``: the (H, W) error to show, if not :func:`error_map`'s.
    """
    from PIL import Image

    low, top = DIFF_LOW, DIFF_TOP
    rgb = heatmap_rgb(image, reference, low, top, error)
    h, w = rgb.shape[:2]
    canvas = Image.new("RGB", (max(w, 240), h + 34), (20, 20, 20))
    canvas.paste(Image.fromarray(rgb), (0, 0))
    draw_scale(canvas, 10, h + 4, canvas.width - 20, low, top, tol)
    return canvas


def side_by_side(image: np.ndarray, reference: np.ndarray, tol: float, labels=("GPU", "oracle", "|diff|"),
                 error: np.ndarray | None = None):
    """A PIL image: tested image, reference, and the diff heatmap, labelled, 8-bit clamped.
    ``error``: the (H, W) :func:`error_map`, if known."""
    from PIL import Image, ImageDraw

    from ..imageio import to_rgba8

    tiles = [Image.fromarray(to_rgba8(image)[..., :3]), Image.fromarray(to_rgba8(reference)[..., :3]),
             diff_heatmap(image, reference, tol, error=error)]
    label_h = 16
    width = sum(t.width for t in tiles) + 8 * (len(tiles) - 1)
    height = max(t.height for t in tiles) + label_h
    canvas = Image.new("RGB", (width, height), (20, 20, 20))
    draw = ImageDraw.Draw(canvas)
    x = 0
    for tile, label in zip(tiles, labels):
        canvas.paste(tile, (x, label_h))
        draw.text((x + 4, 2), label, fill=(230, 230, 230))
        x += tile.width + 8
    return canvas


def png_bytes(picture) -> bytes:
    """PNG encoding of a PIL image."""
    buf = io.BytesIO()
    picture.save(buf, format="PNG")
    return buf.getvalue()
