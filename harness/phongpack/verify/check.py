"""``phongpack check``: each variant rendered on the GPU and by the oracle, compared pixel by pixel.

A variant passes when the pixels off by more than ``tol`` in some channel are at most
``max_over`` of the commonly covered pixels plus SLACK_PIXELS, the pixels only one side
covers are at most ``max_coverage_mismatch`` of the pixels either covers plus SLACK_PIXELS,
and at most SLACK_PIXELS compared pixels are off by more than ``max_abs`` (default:
:func:`default_max_abs`).

A pixel's error is what is left of |GPU - oracle| after what the GPU may rightly differ by
there: a map's decode and a lookup direction's rounding (the oracle's ``slack``), the change of
the equation's colour within the distance the GPU's shading point may lie from the oracle's
(:mod:`phongpack.reference.footprint`), and with raycast visibility the other triangles the
rasteriser may rightly have given the pixel (across an edge within EDGE_OFFSET_PX of its centre,
a coincident twin). These are worked out only at the pixels whose plain error would otherwise
count against a gate, so they cost little. The image is judged a tile of pixels at a time: a
check holds the GPU image, the visibility and one tile's working arrays (docs/oracle.md gives
the bytes per pixel), plus the oracle image and an error map when its pictures are asked for.
The defaults and the measurements behind them are in docs/oracle.md.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from ..errors import PhongpackError, opt
from ..gl.drawing import Drawing, encodes_srgb
from ..gl.renderer import Renderer
from ..model.frame import Frame
from ..model.meshes import LoadedMesh
from ..model.program import ProgramSpec
from ..model.variants import ENVIRONMENT_VARIANTS, VARIANTS
from ..reference import footprint
from ..reference.oracle import TILE, PixelShader, fill_background
from ..reference.visibility import (Alternatives, Visibility, as_visibilities, coincident_twins, edge_alternatives,
                                    nearby_alternatives, raycast_visibility, twin_alternatives)
from .metrics import Metrics, diff_heatmap, png_bytes, side_by_side

#: Per-channel tolerance on linear colour: 0.3% of mid-grey is 1.5e-3; float32 errors measured
#: up to 5e-4 (shininess 2000), typically under 5e-5 (docs/oracle.md).
DEFAULT_TOL = 1e-3
#: Share of pixels allowed over tol: raycast visibility may pick the neighbouring triangle on a
#: shared edge (measured at most 0.03% of pixels on the bundled and shared meshes).
DEFAULT_MAX_OVER = 1e-3
#: Share of pixels allowed to differ in coverage (raycast: silhouette pixels, measured <= 0.02%).
DEFAULT_MAX_COVERAGE_MISMATCH = 1e-3
#: Pixels allowed on top of the shares: on a small image one stray silhouette or edge pixel of
#: raycast visibility is more than 0.1% (GPU visibility measured zero everywhere).
SLACK_PIXELS = 2
#: Max-abs gate per visibility source, (a, b): a + b * shininess. float32 rounding of the
#: highlight's base is multiplied by the shininess (worst clean error +1.7e-7 per unit from 512
#: to 2000); a covers the worst clean error at low shininess (gpu 1.2e-4, raycast 1.9e-4): about
#: twice bench/measure_check_error.py's worst at every shininess (docs/oracle.md). Raycast is
#: looser: the rasteriser shades points up to its sub-pixel snapping away from the rays'.
DEFAULT_MAX_ABS: dict[str, tuple[float, float]] = {"gpu": (2.5e-4, 2e-7), "raycast": (4e-4, 2e-7)}
#: Raycast: a pixel centre this close (pixels) to an edge of its triangle may be rasterised into
#: the triangle across it (the rasteriser snaps vertices to a sub-pixel grid, 1/256 px on llvmpipe).
EDGE_OFFSET_PX = 1 / 64
#: What raycast visibility admits besides the ray's own triangle (:func:`admissible`).
ADMISSIBLE = ("edges", "twins", "nearby")


#: Bytes a check holds per pixel of the image, from bench/bench_check.py's peak resident memory
#: (docs/oracle.md, "Memory and time"), rounded up: the GPU image, the visibility, the render
#: target and the ID pass's read-back; with ``images`` (a report) also the oracle image and the
#: error map, and the pictures being encoded.
BYTES_PER_PIXEL = {False: 160, True: 280}


def free_memory() -> int | None:
    """Bytes the system can give this process now (MemAvailable), or None where it does not say."""
    try:
        with open("/proc/meminfo") as info:
            for line in info:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def check_memory(width: int, height: int, images: bool, what: str | None = None) -> None:
    """Refuse, in one line naming ``what`` (default: the size option), a check of a
    ``width`` x ``height`` image that would hold more memory than the system has free: the
    kernel would otherwise end the process with no message at all."""
    need = width * height * BYTES_PER_PIXEL[images]
    free = free_memory()
    if free is not None and need > free:
        what = what or opt("size")
        raise PhongpackError(f"{what} {width}x{height}: a check of that size holds about {need / 2**30:.1f} GiB "
                             f"({BYTES_PER_PIXEL[images]} bytes a pixel{' with its images kept' if images else ''}), more than "
                             f"the {free / 2**30:.1f} GiB this machine has free; expected a smaller size")


def default_max_abs(visibility_source: str, shininess: float) -> float:
    """The max-abs gate for ``visibility_source`` ("gpu" or "raycast") at ``shininess``."""
    if visibility_source not in DEFAULT_MAX_ABS:
        raise PhongpackError(f"visibility: expected gpu or raycast; got {visibility_source!r}")
    a, b = DEFAULT_MAX_ABS[visibility_source]
    return a + b * float(shininess)


def compute_visibility(source: str, loaded: LoadedMesh, frame: Frame, renderer: Renderer,
                       split: bool = True) -> Visibility:
    """Visibility from ``source``: "raycast" (CPU, GL-independent) or "gpu" (the renderer's ID
    pass, drawn front faces first then back faces, ``split``, or in one pass, as the image it
    stands for: :meth:`Renderer.splits`)."""
    if source == "raycast":
        return raycast_visibility(loaded, frame)
    if source == "gpu":
        return renderer.id_pass(loaded, frame, split)
    raise PhongpackError(f"visibility: expected gpu or raycast; got {source!r}")


def boundary_pixels(triangle: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels whose left, right, upper or lower neighbour holds another triangle
    (or none) in the (H, W) triangle-index image."""
    boundary = np.zeros(triangle.shape, dtype=bool)
    across = triangle[:, 1:] != triangle[:, :-1]  # between horizontal neighbours
    boundary[:, 1:] |= across
    boundary[:, :-1] |= across
    across = triangle[1:, :] != triangle[:-1, :]  # between vertical neighbours
    boundary[1:, :] |= across
    boundary[:-1, :] |= across
    return boundary


def admissible(loaded: LoadedMesh, frame: Frame, pixels: np.ndarray, triangles: np.ndarray,
               barycentric: np.ndarray, admit: tuple[str, ...] = ADMISSIBLE) -> Alternatives:
    """The other triangles a rasteriser may rightly have given pixels (K,) whose rays hit
    triangles (K,) at barycentrics (K, 3): across an edge within EDGE_OFFSET_PX of the centre
    ("edges"), the triangles with the very same corners ("twins") and other faces at the hit
    point's depth that contain the centre or pass within EDGE_OFFSET_PX of it ("nearby":
    coplanar overlapping parts, slivers along a crack). Found by rays and geometry alone, so
    raycast visibility stays independent of GL."""
    parts = []
    if "edges" in admit:
        parts.append(edge_alternatives(loaded, frame, pixels, triangles, EDGE_OFFSET_PX))
    if "twins" in admit:
        parts.append(twin_alternatives(loaded, frame, triangles, barycentric))
    if "nearby" in admit:
        parts.append(nearby_alternatives(loaded, frame, pixels, triangles, barycentric, EDGE_OFFSET_PX))
    return Alternatives.join(parts)


def edge_neighbours(loaded: LoadedMesh, frame: Frame, vis: Visibility) -> list[Visibility]:
    """Whole-image raycast visibilities of the triangles across nearby edges, one per entry of
    :func:`admissible` at each boundary pixel of ``vis`` (a pixel whose four neighbours hold
    another triangle: an edge within EDGE_OFFSET_PX of a centre puts a neighbour's centre
    across it), and of each pixel's coincident twins; triangle -1 elsewhere. For callers that
    judge whole images (examples/webgl2); check itself asks :func:`admissible` only at the
    pixels that need it."""
    pixels = np.flatnonzero(boundary_pixels(vis.triangle) & vis.covered)
    flat_triangle, flat_bary = vis.triangle.reshape(-1), vis.barycentric.reshape(-1, 3)
    edges = admissible(loaded, frame, pixels, flat_triangle[pixels], flat_bary[pixels], ("edges",))
    return as_visibilities(edges, pixels, vis) + coincident_twins(loaded, frame, vis)


def gated_error(gpu: np.ndarray, oracle: np.ndarray, alternatives: list[np.ndarray], excuse: np.ndarray,
                slack: np.ndarray | None = None) -> np.ndarray:
    """(H, W) float64: the max-channel |gpu - oracle| of whole images; 0 where not compared.

    ``gpu`` (H, W, 4), ``oracle`` (H, W, 4); ``alternatives`` are (H, W, 4) oracle images of
    other admissible triangles (alpha 0 where there is none): a pixel's error is the smallest
    over the oracle and the alternatives covering it. ``excuse`` (H, W) bool leaves pixels out.
    ``slack`` (H, W) is subtracted first (a map's decode allowance, floored at 0). For callers
    that judge whole images (examples/webgl2); check itself judges a tile at a time.
    """
    h, w = gpu.shape[:2]
    compared = np.flatnonzero((gpu[..., 3] > 0.5) & (oracle[..., 3] > 0.5) & ~excuse)
    flat_gpu = gpu.reshape(-1, 4)
    gpu_rgb = flat_gpu[compared, :3].astype(np.float64)
    err = np.abs(gpu_rgb - oracle.reshape(-1, 4)[compared, :3]).max(axis=-1)
    for alt in alternatives:
        # An alternative covers only the few pixels whose offset rays met another triangle.
        flat_alt = alt.reshape(-1, 4)
        where = np.flatnonzero(flat_alt[compared, 3] > 0.5)
        if len(where):
            alt_err = np.abs(gpu_rgb[where] - flat_alt[compared[where], :3]).max(axis=-1)
            err[where] = np.minimum(err[where], alt_err)
    if slack is not None:
        err = np.maximum(err - slack.reshape(-1)[compared], 0.0)
    out = np.zeros(h * w)
    out[compared] = err
    return out.reshape(h, w)


#: A pixel's footprint shift (pixels) from (pixels, triangles), for :func:`judge` (a rule of
#: zeros gives no footprint allowance: a measurement of what it must cover).
ShiftRule = Callable[[np.ndarray, np.ndarray], np.ndarray]
#: Pixels whose allowances :func:`judge` works out at a time, between looks at whether the
#: verdict is already certain.
REFINE_CHUNK = 1024


@dataclass
class Judgement:
    """What :func:`judge` found: the metrics and the max-abs gate's verdict, with the pictures'
    arrays when asked for."""

    metrics: Metrics
    gated_max_abs: float  # largest error the max-abs gate judges, after the allowances
    over_max_abs_pixels: int  # pixels the max-abs gate judges whose error exceeds it
    refined_pixels: int  # pixels whose allowances were worked out (their plain error counted against a gate)
    rescued_pixels: int  # of those, pixels under every gate only thanks to the allowances
    largest_rescue: float  # the most the allowances took off a rescued pixel's error
    largest_rescued: float = 0.0  # the largest plain error of a rescued pixel
    settled: bool = True  # False: the max-abs gate failed for certain and the rest went unrefined
    # (the over counts and gated_max_abs are then at least / at most what they would be)
    rounding_pixels: int = 0  # pixels over a gate by their plain error, under it after the slack: a map's texel
    # decode and an environment lookup's direction rounding (Shaded.slack), "the decode and lookup allowance"
    largest_rounding: float = 0.0  # the largest plain error of those pixels
    oracle: np.ndarray | None = None  # (H, W, 4) float64, with ``images``
    error: np.ndarray | None = None  # (H, W) float32 max-channel |GPU - oracle|, inf where coverage differs
    gated: np.ndarray | None = None  # (H, W) float32, with ``images``: the error the gates judge, after
    # the allowances (0 where not compared or excused, inf where coverage differs)
    candidates: dict = field(default_factory=dict)  # with ``keep``: pixel, error (after the allowances)


def judge(gpu: np.ndarray, vis: Visibility, shader: PixelShader, source: str, tol: float,
          gate: "float | np.ndarray", *, shift: "ShiftRule | None" = None, admit: tuple[str, ...] = ADMISSIBLE,
          images: bool = False, keep: bool = False, settle_after: int | None = None) -> Judgement:
    """Judge the GPU image ``gpu`` (H, W, 4) against the oracle ``shader`` over visibility ``vis``
    from ``source``, TILE pixels at a time.

    ``gate``: the max-abs gate, or (P,) one per primitive (each pixel judged at its own
    material's, which also decides which pixels the n.l jump leaves out of it). ``shift``: the
    footprint's shift rule (default :func:`phongpack.reference.footprint.shift_px`). ``admit``:
    what raycast visibility admits (:func:`admissible`). ``images``: also return the oracle image
    and the error map; ``keep``: also the pixels whose allowances were worked out and their
    errors. ``settle_after``: once more pixels than this stay over the max-abs gate after their
    allowances (the gate has failed for certain), work out no more allowances: a broken shader
    puts most pixels over, and each costs a dozen shadings. A GPU value that is not finite (NaN,
    inf) is an error of inf.
    """
    loaded, frame = shader.loaded, shader.frame
    h, w = frame.height, frame.width
    if shift is None:
        def shift(pixels: np.ndarray, triangles: np.ndarray) -> np.ndarray:
            return footprint.shift_px(loaded, frame, pixels, triangles)
    gpu_covers = gpu[..., 3] > 0.5
    covers = vis.covered
    mismatch = int(np.count_nonzero(gpu_covers ^ covers))
    either = int(np.count_nonzero(gpu_covers | covers))
    both = np.flatnonzero(gpu_covers & covers)
    flat_triangle, flat_bary = vis.triangle.reshape(-1), vis.barycentric.reshape(-1, 3)
    gate_of_primitive = np.broadcast_to(np.asarray(gate, dtype=np.float64), (len(loaded.primitives),))
    oracle = error = gated_map = None
    if images:
        oracle = np.zeros((h, w, 4))
        oracle[..., :3] = frame.background
        error = np.zeros((h, w), dtype=np.float32)
        error[gpu_covers ^ covers] = np.inf
        gated_map = error.copy()
    if images:
        # The pixels only the oracle covers: its image shows them, the error map marks them.
        only = np.flatnonzero(covers & ~gpu_covers)
        for start in range(0, len(only), TILE):
            tile = only[start:start + TILE]
            oracle.reshape(-1, 4)[tile, :3] = shader.shade(tile, flat_triangle[tile], flat_bary[tile]).colour
            oracle.reshape(-1, 4)[tile, 3] = 1.0
    sums = np.zeros(2)  # sum |d|, sum d^2 over the channels of the compared pixels
    largest = gated_max = largest_rescue = largest_rounding = largest_rescued = 0.0
    pixels = excused = over_tol = over_gate = refined = rescued = certain = rounded = 0
    settled = True
    kept_pixels, kept_errors = [], []
    for start in range(0, len(both), TILE):
        tile = both[start:start + TILE]
        rows, cols = np.divmod(tile, w)
        triangles, barycentric = flat_triangle[tile], flat_bary[tile]
        shaded = shader.shade(tile, triangles, barycentric)
        seen = gpu[rows, cols, :3].astype(np.float64)
        diff = np.abs(seen - shaded.colour)
        diff[~np.isfinite(diff)] = np.inf  # a NaN the GPU wrote is as wrong as a value can be
        err = diff.max(axis=1)
        if images:
            oracle.reshape(-1, 4)[tile, :3] = shaded.colour
            oracle.reshape(-1, 4)[tile, 3] = 1.0
            error.reshape(-1)[tile] = np.minimum(err, 1e30)  # inf in the map means coverage differs

        pixel_gate = gate_of_primitive[loaded.face_primitive[triangles]]
        # Where |n.l| is within float32 rounding of 0 and the highlight there is larger than tol,
        # the equation itself jumps (the n.l gate): the GPU may rightly land on either side.
        in_tol = ~(shaded.jump > tol)
        in_gate = ~(shaded.jump > np.minimum(tol, pixel_gate))
        excused += int(np.count_nonzero(~in_tol))
        compared = diff[in_tol]
        pixels += len(compared)
        if len(compared):
            sums += (compared.sum(), np.square(compared).sum())
            largest = max(largest, float(compared.max()))
        judged = np.maximum(err - shaded.slack, 0.0)
        plain_over = (in_tol & (err > tol)) | (in_gate & (err > pixel_gate))
        by_rounding = plain_over & ~((in_tol & (judged > tol)) | (in_gate & (judged > pixel_gate)))
        if by_rounding.any():
            rounded += int(np.count_nonzero(by_rounding))
            largest_rounding = max(largest_rounding, float(err[by_rounding].max()))
        waiting = np.flatnonzero((in_tol & (judged > tol)) | (in_gate & (judged > pixel_gate)))
        for first in range(0, len(waiting), REFINE_CHUNK):
            if settle_after is not None and certain > settle_after:
                settled = False  # the verdict is FAIL whatever the rest's allowances are
                break
            need = waiting[first:first + REFINE_CHUNK]
            before = judged[need]
            judged[need] = _allowed_error(shader, source, shift, admit, tile[need], triangles[need],
                                          barycentric[need], seen[need], shaded, need)
            refined += len(need)
            now_passes = ~((in_tol[need] & (judged[need] > tol)) | (in_gate[need] & (judged[need] > pixel_gate[need])))
            certain += int(np.count_nonzero(in_gate[need] & (judged[need] > pixel_gate[need])))
            rescued += int(np.count_nonzero(now_passes))
            if now_passes.any():
                largest_rescue = max(largest_rescue, float((before - judged[need])[now_passes].max()))
                largest_rescued = max(largest_rescued, float(err[need][now_passes].max()))
            if keep:
                kept_pixels.append(tile[need])
                kept_errors.append(judged[need])
        if gated_map is not None:
            gated_map.reshape(-1)[tile] = np.where(in_tol, np.minimum(judged, 1e30), 0.0)
        over_tol += int(np.count_nonzero(in_tol & (judged > tol)))
        over_gate += int(np.count_nonzero(in_gate & (judged > pixel_gate)))
        if in_gate.any():
            gated_max = max(gated_max, float(judged[in_gate].max()))
    if images and frame.environment.background:
        fill_background(frame, oracle)
    mse = sums[1] / (3 * pixels) if pixels else 0.0
    with np.errstate(divide="ignore"):  # an infinite error (a NaN the GPU wrote) has a PSNR of -inf
        psnr = float("inf") if mse == 0 else float(10 * np.log10(1.0 / mse))
    metrics = Metrics(max_abs=largest, mean_abs=sums[0] / (3 * pixels) if pixels else 0.0, rmse=float(np.sqrt(mse)),
                      psnr=psnr,
                      over_tol_fraction=over_tol / max(pixels, 1), over_tol_pixels=over_tol,
                      coverage_mismatch=mismatch, coverage_mismatch_fraction=mismatch / max(either, 1), tol=tol,
                      pixels=pixels, excused=excused)
    candidates = {}
    if keep:
        candidates = {"pixel": np.concatenate(kept_pixels) if kept_pixels else np.zeros(0, dtype=np.int64),
                      "error": np.concatenate(kept_errors) if kept_errors else np.zeros(0)}
    return Judgement(metrics=metrics, gated_max_abs=gated_max, over_max_abs_pixels=over_gate, refined_pixels=refined,
                     rescued_pixels=rescued, largest_rescue=largest_rescue, largest_rescued=largest_rescued,
                     settled=settled,
                     rounding_pixels=rounded, largest_rounding=largest_rounding, oracle=oracle, error=error,
                     gated=gated_map, candidates=candidates)


def _allowed_error(shader: PixelShader, source: str, shift: ShiftRule, admit: tuple[str, ...], pixels: np.ndarray,
                   triangles: np.ndarray, barycentric: np.ndarray, seen: np.ndarray, shaded, need: np.ndarray
                   ) -> np.ndarray:
    """(K,) the error of pixels (K,) after the footprint allowance and, with raycast, the
    smallest over the admissible triangles (each with its own slack and footprint). ``seen``
    (K, 3): the GPU's colour; ``shaded``: the tile's :class:`~phongpack.reference.oracle.Shaded`,
    of which ``need`` (K,) are these pixels."""
    loaded, frame = shader.loaded, shader.frame

    def beyond(seen: np.ndarray, colour: np.ndarray, slack: np.ndarray, spread: np.ndarray) -> np.ndarray:
        """Max-channel |seen - colour| less the allowances; inf where it is not finite, and an
        allowance that is not finite (a probe on a degenerate plane) allows nothing."""
        err = np.abs(seen - colour).max(axis=1)
        err = np.where(np.isfinite(err), err, np.inf)
        return np.maximum(err - slack - np.where(np.isfinite(spread), spread, 0.0), 0.0)

    colour = shaded.colour[need]
    own = footprint.allowance(shader, pixels, triangles, barycentric, shift(pixels, triangles), colour)
    error = beyond(seen, colour, shaded.slack[need], own)
    if source == "raycast" and admit:
        found = admissible(loaded, frame, pixels, triangles, barycentric, admit)
        if len(found.at):
            at = found.at
            other = shader.shade(pixels[at], found.triangle, found.barycentric)
            spread = footprint.allowance(shader, pixels[at], found.triangle, found.barycentric,
                                         shift(pixels[at], found.triangle), other.colour)
            np.minimum.at(error, at, beyond(seen[at], other.colour, other.slack, spread))
    return error


@dataclass
class CheckGates:
    """What a GPU image may differ from the oracle by (the module docstring; docs/oracle.md)."""

    tol: float = DEFAULT_TOL
    max_over: float = DEFAULT_MAX_OVER
    max_coverage_mismatch: float = DEFAULT_MAX_COVERAGE_MISMATCH
    max_abs: float | None = None  # None: the default of the visibility source and shininess

    def __post_init__(self) -> None:
        if self.max_abs is not None and not 0 < self.max_abs < float("inf"):
            raise PhongpackError(f"max_abs: expected a positive number; got {self.max_abs!r}")

    def as_dict(self) -> dict:
        """The gates as a report row shows them (shares as fractions)."""
        return {"threshold": self.tol, "max_over_fraction": self.max_over,
                "max_coverage_mismatch_fraction": self.max_coverage_mismatch, "max_abs": self.max_abs}


@dataclass
class VariantResult:
    """One variant's metrics and verdict; its images (``gpu``, ``oracle``, ``error``) only when
    they were asked for (``images``)."""

    variant: str
    gpu: np.ndarray | None  # (H, W, 4) float32
    oracle: np.ndarray | None  # (H, W, 4) float64
    metrics: Metrics
    passed: bool
    max_abs_gate: float = float("inf")  # the max-abs limit
    gated_max_abs: float = 0.0  # largest compared error after the allowances
    over_max_abs_pixels: int = 0  # compared pixels whose error exceeds max_abs_gate
    error: np.ndarray | None = None  # (H, W) float32 max-channel |GPU - oracle|, inf where coverage differs
    refined_pixels: int = 0  # pixels whose allowances were worked out
    rescued_pixels: int = 0  # pixels under every gate only thanks to the allowances
    largest_rescue: float = 0.0  # the most the allowances took off such a pixel's error
    largest_rescued: float = 0.0  # the largest plain error of such a pixel
    settled: bool = True  # False: failed for certain before every pixel's allowances were worked out
    drawing: Drawing | None = None  # the record of the GPU draw (its notes, its facts)
    draw_seconds: float = 0.0  # the GPU draw's wall time (compare's page shows it)
    rounding_pixels: int = 0  # pixels under the gates only thanks to the decode and lookup allowance
    largest_rounding: float = 0.0  # the largest plain error of those pixels
    gated: np.ndarray | None = None  # (H, W) float32 error after the allowances (Judgement.gated)

    def as_dict(self) -> dict:
        """metrics.json entry: the error metrics, each gate's value, plus pass."""
        m = self.metrics.as_dict()
        keys = ("max_abs", "mean_abs", "rmse", "psnr", "over_tol_fraction", "coverage_mismatch")
        out = {k: m[k] for k in keys}
        out.update(over_tol_pixels=m["over_tol_pixels"], excused_pixels=m["excused"], coverage_mismatch_fraction=m["coverage_mismatch_fraction"], tol=m["tol"], pixels=m["pixels"],
                   max_abs_gate=self.max_abs_gate, gated_max_abs=self.gated_max_abs,
                   over_max_abs_pixels=self.over_max_abs_pixels, allowed_pixels=self.rescued_pixels,
                   largest_allowance=self.largest_rescue, rounding_allowed_pixels=self.rounding_pixels,
                   largest_rounding_allowed=self.largest_rounding, counts_are_bounds=not self.settled,
                   **{"pass": self.passed})
        # JSON has no inf or NaN (a GPU that wrote NaN): they are written as strings.
        return {k: (str(v) if isinstance(v, float) and not np.isfinite(v) else v) for k, v in out.items()}

    def without_images(self) -> "VariantResult":
        """The same verdict with the images dropped."""
        return replace(self, gpu=None, oracle=None, error=None, gated=None)


def check_variant(renderer: Renderer, loaded: LoadedMesh, frame: Frame, variant: str, specular: str | None = None,
                  visibility_source: str = "raycast", gates: CheckGates = CheckGates(), *,
                  vis: Visibility | None = None, spec: ProgramSpec | None = None, images: bool = True,
                  admit: tuple[str, ...] = ADMISSIBLE) -> VariantResult:
    """Render ``variant`` on the GPU and with the oracle and compare them (:func:`judge`) under ``gates``.

    ``spec`` draws the GPU image with another program (a user's files) that implements
    ``variant``'s equation; by default the variant of the renderer's shader folder draws it.
    ``gates.max_abs`` None takes :func:`default_max_abs` of the source and the material's shininess.
    ``vis`` may be passed precomputed (for gpu, from an ID pass drawn as this variant draws:
    :meth:`Renderer.splits`). ``images``: keep the GPU and oracle images and the error map in
    the result (what a report needs). ``admit``: what raycast visibility admits (:func:`admissible`).
    """
    spec = spec or ProgramSpec(shading=variant, specular=specular)
    start = time.perf_counter()
    gpu, drawing = renderer.draw_frame(loaded, frame, spec)
    draw_seconds = time.perf_counter() - start
    if vis is None:
        vis = compute_visibility(visibility_source, loaded, frame, renderer, drawing.split)
    # The environment variants read no shininess: their gate is the one of shininess 0.
    reads_shininess = variant not in ENVIRONMENT_VARIANTS
    shininess = max(m.shininess for m in frame.materials) if reads_shininess else 0.0
    gate = default_max_abs(visibility_source, shininess) if gates.max_abs is None else float(gates.max_abs)
    pixel_gate: "float | np.ndarray" = gate
    if gates.max_abs is None and len(frame.materials) > 1 and reads_shininess:
        # Each pixel judged at its own material's shininess: one shiny primitive must not
        # loosen the gate for the others.
        a, b = DEFAULT_MAX_ABS[visibility_source]
        pixel_gate = np.array([a + b * frame.materials[p.material].shininess for p in loaded.primitives])
    found = judge(gpu, vis, PixelShader(loaded, frame, variant, specular), visibility_source, gates.tol, pixel_gate,
                  admit=admit, images=images, settle_after=SLACK_PIXELS)
    m = found.metrics
    either = m.pixels + m.coverage_mismatch
    # The max-abs gate has the slack in pixels but no share: a bug on a few dozen pixels of a
    # large image fails it; an isolated pixel (a sliver triangle's extrapolated barycentrics)
    # does not.
    passed = (m.over_tol_pixels <= gates.max_over * m.pixels + SLACK_PIXELS
              and m.coverage_mismatch <= gates.max_coverage_mismatch * either + SLACK_PIXELS
              and found.over_max_abs_pixels <= SLACK_PIXELS)
    return VariantResult(variant=variant, gpu=gpu if images else None, oracle=found.oracle, metrics=m, passed=passed,
                         max_abs_gate=gate, gated_max_abs=found.gated_max_abs,
                         over_max_abs_pixels=found.over_max_abs_pixels, error=found.error,
                         refined_pixels=found.refined_pixels, rescued_pixels=found.rescued_pixels,
                         largest_rescue=found.largest_rescue, largest_rescued=found.largest_rescued,
                         settled=found.settled, drawing=drawing, draw_seconds=draw_seconds,
                         rounding_pixels=found.rounding_pixels, largest_rounding=found.largest_rounding,
                         gated=found.gated)


def iter_check(renderer: Renderer, loaded: LoadedMesh, frame: Frame, variants: list[str], specular: str | None = None,
               visibility_source: str = "raycast", gates: CheckGates = CheckGates(), *,
               spec: ProgramSpec | None = None, images: bool = False) -> Iterator[VariantResult]:
    """:func:`run_check` one variant at a time: each result is yielded before the next variant is
    drawn, so a caller that writes its pictures and drops them holds one variant's arrays."""
    if spec is not None and spec.from_files:
        specs = {v: spec for v in variants}
    else:  # each variant of the shader folder, with the caller's interface and uniforms if any
        base = spec or ProgramSpec()
        specs = {v: replace(base, shading=v, specular=specular) for v in variants}
    splits = {}
    from ..model.variants import lighting_features

    lighting = lighting_features(frame.lights, frame.lighting, frame.output)
    check_memory(frame.width, frame.height, images)
    renderer.prepare_target(frame.width, frame.height)  # a size the GL refuses fails first
    for variant in variants:  # compile first: a bad shader fails fast
        programs = renderer.programs_for(specs[variant], loaded, len(frame.lights), frame.materials, lighting)
        splits[variant] = renderer.splits(programs)
    # One visibility for every variant: raycast's, or an ID pass per draw strategy the variants use
    # (one held at a time: the default order draws Gouraud's one pass first, then the others').
    vis, vis_split = None, None
    for variant in variants:
        split = splits[variant] if visibility_source == "gpu" else True
        if vis is None or split != vis_split:
            vis = None  # drop the old one first: two whole-image visibilities at once are not needed
            vis, vis_split = compute_visibility(visibility_source, loaded, frame, renderer, split), split
        yield check_variant(renderer, loaded, frame, variant, specular, visibility_source, gates, vis=vis,
                            spec=specs[variant], images=images)


def run_check(renderer: Renderer, loaded: LoadedMesh, frame: Frame, variants: list[str], specular: str | None = None,
              visibility_source: str = "raycast", gates: CheckGates = CheckGates(), *,
              spec: ProgramSpec | None = None, images: bool = False) -> list[VariantResult]:
    """Every variant in ``variants`` under ``gates``; the visibility computed once and shared
    (for gpu, once per draw strategy).

    ``spec`` naming files draws the GPU image of the (single) variant from them. ``images``:
    keep every variant's images in its result (memory grows with the variants; a report is
    better written from :func:`iter_check`).
    """
    return list(iter_check(renderer, loaded, frame, variants, specular, visibility_source, gates, spec=spec,
                           images=images))


def came_near(r: VariantResult) -> bool:
    """Whether a variant's verdict needs words: some pixel over a gate, a coverage difference, or
    a pixel under the gates only thanks to an allowance (then its plain error, the ``max_abs``
    column, may exceed the gate of a variant that passes)."""
    m = r.metrics
    return bool(r.over_max_abs_pixels or m.over_tol_pixels or m.coverage_mismatch or r.rounding_pixels
                or r.rescued_pixels)


def verdict_words(r: VariantResult, gates: "CheckGates | None" = None) -> str:
    """How a variant passed or failed, in words: which gates a pixel or the shares came near or
    went past, what the slack allowed ("2 pixels over max_abs 0.000405 after the allowances,
    within the 2 allowed"), and which allowances kept pixels under the gates ("1745 pixels only by
    the decode and lookup allowance, plain error up to 0.00102"). Its numbers are the gated ones (after
    the allowances), which the table's ``gated`` column prints; ``max_abs`` there is the plain
    largest error."""
    gates = gates or CheckGates()
    m = r.metrics
    least = "" if r.settled else "at least "
    parts = []
    if r.over_max_abs_pixels:
        within = r.over_max_abs_pixels <= SLACK_PIXELS
        # The plain largest error (the max_abs column) beside the gated one, when they read differently.
        plain = f"; {m.max_abs:.3g} before them" if f"{m.max_abs:.3g}" != f"{r.gated_max_abs:.3g}" else ""
        parts.append(f"{least}{r.over_max_abs_pixels} pixel{'s' if r.over_max_abs_pixels != 1 else ''} over max_abs "
                     f"{r.max_abs_gate:.3g} after the allowances (largest {r.gated_max_abs:.3g}{plain}), "
                     + (f"within the {SLACK_PIXELS} allowed" if within else f"over the {SLACK_PIXELS} allowed"))
    if m.over_tol_pixels:
        allowed = int(gates.max_over * m.pixels) + SLACK_PIXELS
        parts.append(f"{least}{m.over_tol_pixels} pixel{'s' if m.over_tol_pixels != 1 else ''} over tol {m.tol:g}, "
                     + (f"within the {allowed} allowed" if m.over_tol_pixels <= allowed else f"over the {allowed} allowed"))
    if m.coverage_mismatch:
        either = m.pixels + m.coverage_mismatch
        allowed = int(gates.max_coverage_mismatch * either) + SLACK_PIXELS
        parts.append(f"coverage differs in {m.coverage_mismatch} pixel{'s' if m.coverage_mismatch != 1 else ''}, "
                     + (f"within the {allowed} allowed" if m.coverage_mismatch <= allowed else f"over the {allowed} allowed"))
    allowances = []  # said of a variant that passed: of one that failed they would only blur the reasons
    if r.rounding_pixels and r.passed:
        allowances.append(f"{r.rounding_pixels} pixel{'s' if r.rounding_pixels != 1 else ''} only by the decode and "
                          f"lookup allowance (plain error up to {r.largest_rounding:.3g})")
    if r.rescued_pixels and r.passed:
        allowances.append(f"{r.rescued_pixels} pixel{'s' if r.rescued_pixels != 1 else ''} only by the footprint "
                          f"and edge allowances (plain error up to {r.largest_rescued:.3g})")
    if not (r.over_max_abs_pixels or m.over_tol_pixels):
        parts.insert(0, f"every pixel within max_abs {r.max_abs_gate:.3g} and tol {m.tol:g}"
                        + (" after the allowances" if allowances else ""))
    if allowances:
        parts.append("under the gates " + " and ".join(allowances))
    return "; ".join(parts)


def format_table(results: list[VariantResult], gates: "CheckGates | None" = None) -> str:
    """One row per variant, then the verdict in words (:func:`verdict_words`) of each that came near a gate."""
    head = (f"{'variant':<12} {'max_abs':>9} {'mean_abs':>9} {'rmse':>9} {'psnr':>7} {'over_tol':>9} "
            f"{'coverage':>9} {'excused':>8} {'gated':>9} {'max_abs<':>9} {'over':>5}  result")
    rows = [head]
    for r in results:
        m = r.metrics
        psnr = "inf" if m.psnr == float("inf") else f"{m.psnr:.1f}"
        rows.append(f"{r.variant:<12} {m.max_abs:>9.2e} {m.mean_abs:>9.2e} {m.rmse:>9.2e} {psnr:>7} "
                    f"{100 * m.over_tol_fraction:>8.3f}% {m.coverage_mismatch:>9d} {m.excused:>8d} "
                    f"{r.gated_max_abs:>9.2e} {r.max_abs_gate:>9.2e} {r.over_max_abs_pixels:>5d}"
                    f"{' ' if r.settled else '+'} {'pass' if r.passed else 'FAIL'}")
    # How each variant that came near a gate passed or failed, in words (the row's last column
    # stays its result, for the scripts that read it).
    for r in results:
        if came_near(r):
            rows.append(f"  {r.variant}: {verdict_words(r, gates)}")
    if not all(r.settled for r in results):
        rows.append("+: at least (over_tol and over) and at most (gated): the verdict was certain once more pixels "
                    "than the slack stayed over max_abs<, so the rest's allowances were not worked out")
    return "\n".join(rows)


def check_report_dir(path: Path, overwrite: bool) -> Path:
    """Validate the report folder before any work: creatable/writable, and not holding an old report."""
    from ..imageio import check_output_folder

    path = check_output_folder(path, opt("report"))
    if path.exists() and any(path.iterdir()) and not overwrite:
        raise PhongpackError(f"{opt('report')} {path}: folder is not empty; pass {opt('overwrite')} to replace its report")
    return path


class CheckReport:
    """``check --report DIR`` written variant by variant: :meth:`add` stages a variant's
    gpu.npy, oracle.npy, diff.png and side_by_side.png (so its images can be dropped),
    :meth:`finish` stages metrics.json and lands every file together
    (:class:`~phongpack.imageio.StagedFiles`: all or nothing; left unfinished, nothing is left
    behind). Use it as a context manager."""

    def __init__(self, path: Path, model: str = "") -> None:
        from ..imageio import StagedFiles
        from .report import ReportWriter

        self.staged = StagedFiles(path)
        self.variants: dict[str, dict] = {}
        self.model = model
        # The HTML report a cases file's check writes (index.html, report.json, img/), one row a variant.
        self.page = ReportWriter(path, staged=self.staged)

    def __enter__(self) -> "CheckReport":
        return self

    def __exit__(self, *exc: object) -> None:
        if not self.staged.committed:
            self.staged.abort()

    def add(self, r: VariantResult) -> None:
        """Stage one variant's files (``r`` must hold its images)."""
        folder = Path(r.variant)  # relative to the report folder
        gpu, oracle = r.gpu, r.oracle
        self.staged.add(folder / "gpu.npy", lambda f: np.save(f, np.ascontiguousarray(gpu, dtype=np.float32)))
        self.staged.add(folder / "oracle.npy", lambda f: np.save(f, oracle))
        # The error the gates judge, after the allowances: a variant that passes shows no pixel over tol.
        shown = r.gated if r.gated is not None else r.error
        self.staged.add(folder / "diff.png", png_bytes(diff_heatmap(gpu, oracle, r.metrics.tol, error=shown)))
        self.staged.add(folder / "side_by_side.png", png_bytes(side_by_side(
            gpu, oracle, r.metrics.tol, labels=("GPU", "oracle", "|diff| after the allowances"), error=shown)))
        self.variants[r.variant] = r.as_dict()
        from .report import Entry

        words = verdict_words(r)
        m = r.metrics
        self.page.add(Entry(name=r.variant, passed=r.passed, reasons=[] if r.passed else [words],
                            notes=[words] if r.passed and came_near(r) else [],
                            metrics={"max_abs": m.max_abs, "mean_abs": m.mean_abs, "rmse": m.rmse,
                                     "psnr": 999.0 if m.psnr == float("inf") else m.psnr,
                                     "over_fraction": m.over_tol_fraction, "coverage_mismatch": m.coverage_mismatch,
                                     "excused": m.excused, "gated_max_abs": r.gated_max_abs,
                                     "over_max_abs_pixels": r.over_max_abs_pixels},
                            baseline=oracle, image=gpu, error=r.gated, model=self.model, program=r.variant,
                            encoded=r.drawing is not None and encodes_srgb(ProgramSpec(shading=r.variant), r.drawing),
                            size=(gpu.shape[1], gpu.shape[0]), tolerances={"max_abs": r.max_abs_gate},
                            threshold=m.tol))

    def finish(self, context: dict) -> None:
        """Stage metrics.json and the HTML report (index.html, report.json) and land every file."""
        summary = dict(context, variants=self.variants)
        self.staged.add("metrics.json", (json.dumps(summary, indent=2) + "\n").encode())
        self.page.finish(title="phongpack check report", context={k: v for k, v in context.items() if v is not None},
                         reference="oracle")  # lands every staged file, metrics.json and the variants' too


def write_report(path: Path, results: list[VariantResult], context: dict) -> None:
    """Write gpu.npy, oracle.npy, diff.png, side_by_side.png per variant and one metrics.json
    (``results`` must hold their images); the files land together (:class:`CheckReport`)."""
    with CheckReport(path) as report:
        for r in results:
            report.add(r)
        report.finish(context)


def parse_variants(text: str) -> list[str]:
    """``all`` or a comma-separated list of variant names."""
    if text == "all":
        return list(VARIANTS)
    names = [v.strip() for v in text.split(",") if v.strip()]
    bad = [v for v in names if v not in VARIANTS]
    if bad or not names:
        raise PhongpackError(f"{opt('shading')}: expected all or a comma-separated list of {', '.join(VARIANTS)}; got {text!r}")
    return list(dict.fromkeys(names))
