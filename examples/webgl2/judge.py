"""The browser's image against the float64 oracle: raycast visibility (CPU only), the gates.

The gates were measured on SwiftShader (bench/measure_webgl2_error.py; docs/shaders.md,
"WebGL2 and three.js"): SwiftShader snaps vertices and interpolates attributes more coarsely
than llvmpipe, so a browser image is judged looser than ``phongpack check`` judges llvmpipe.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from phongpack.model.frame import Frame
from phongpack.model.meshes import LoadedMesh
from phongpack.reference.oracle import OracleImage, shade_details, shade_visibility
from phongpack.reference.visibility import raycast_visibility, world_positions
from phongpack.verify.check import edge_neighbours, gated_error

VARIANTS = ("gouraud", "phong", "blinn-phong")

#: Pixels one side covers and the other does not (measured at most 5 at 96x80).
MAX_COVERAGE_MISMATCH = 10
#: Largest max-channel error on an interior pixel, two or more pixels from a silhouette
#: (measured at most 1.35e-2 at 96x80 and shininess 32 or 64: the turned torus).
MAX_INTERIOR = 2.5e-2
#: Silhouette-band pixels allowed over MAX_INTERIOR: measured at most 1 at shininess 32 and 64
#: (4.7e-2, a sphere's rim pixel), and at most 14 at shininess 0, where the highlight is a whole
#: step (m_spec s_spec) that the n.l > 0 gate turns on or off, and SwiftShader's n.l near the
#: terminator differs from float64's by more than float32 rounding.
MAX_SILHOUETTE_OVER = 16
#: Median max-channel error over the commonly covered pixels (measured at most 4.2e-4; the
#: diffuse term 1% too large gives 3.4e-3 or more).
MAX_MEDIAN = 1e-3
#: A neighbour whose world point is this many times the image's median neighbour spacing away
#: lies across a silhouette (a surface behind shows through).
SILHOUETTE_JUMP = 4.0
#: Pixels on either side of a silhouette that count as its band.
SILHOUETTE_REACH = 2
#: With a diffuse map: a pixel whose oracle neighbourhood (3 x 3) spans more than MAX_INTERIOR in
#: some channel sits on an edge of the map's picture (a checker's square), which SwiftShader's
#: coarser texture-coordinate interpolation moves by a fraction of a pixel. Such a pixel is judged
#: by how far it lies outside that span (measured at most 2.35e-2 on the checker at 96x80, ACES
#: and sRGB encoding) for the interior and silhouette gates, the others as before; the median
#: is of the plain errors (5e-4 there), so it still fails a diffuse term 1% too large (2.5e-3).
EDGE_REACH = 1


@dataclass(frozen=True)
class Case:
    """The oracle's side of one scene: per variant the image and the edge alternatives."""

    frame: Frame
    oracle: dict[str, OracleImage]
    alternatives: dict[str, list[np.ndarray]]  # (H, W, 4) images of the triangles across nearby edges
    band: np.ndarray  # (H, W) bool: the silhouette band (silhouette_band)
    texture_edges: dict[str, np.ndarray] | None = None  # with a map, per variant: (H, W) bool, EDGE_REACH


@dataclass(frozen=True)
class Verdict:
    """How far an image is from the oracle, and whether the gates pass."""

    coverage_mismatch: int
    interior_max: float
    silhouette_over: int
    max_abs: float
    median: float

    @property
    def passed(self) -> bool:
        return (self.coverage_mismatch <= MAX_COVERAGE_MISMATCH and self.interior_max <= MAX_INTERIOR
                and self.silhouette_over <= MAX_SILHOUETTE_OVER and self.median <= MAX_MEDIAN)

    def __str__(self) -> str:
        return (f"coverage mismatch {self.coverage_mismatch} (<= {MAX_COVERAGE_MISMATCH}), "
                f"interior max {self.interior_max:.3g} (<= {MAX_INTERIOR:g}), "
                f"silhouette pixels over it {self.silhouette_over} (<= {MAX_SILHOUETTE_OVER}), "
                f"median {self.median:.3g} (<= {MAX_MEDIAN:g}); max anywhere {self.max_abs:.3g}")


def silhouette_band(points: np.ndarray, covered: np.ndarray, reach: int = SILHOUETTE_REACH) -> np.ndarray:
    """(H, W) bool: covered pixels within ``reach`` pixels of the background or of a jump in the
    (H, W, 3) world ``points`` (the surface point at each pixel centre; ``covered`` (H, W) bool)."""
    cuts = []
    gaps = []
    for axis in (0, 1):
        n = covered.shape[axis]
        both = np.take(covered, range(1, n), axis=axis) & np.take(covered, range(n - 1), axis=axis)
        gap = np.linalg.norm(np.diff(points, axis=axis), axis=-1)
        cuts.append((axis, both, gap))
        gaps.append(gap[both])
    spacing = float(np.median(np.concatenate(gaps))) if sum(g.size for g in gaps) else 0.0
    band = ~covered
    for axis, both, gap in cuts:
        cut = ~both | (gap > SILHOUETTE_JUMP * spacing)  # between pixel k and k + 1 on this axis
        lead = [slice(None), slice(None)]
        lag = [slice(None), slice(None)]
        lead[axis], lag[axis] = slice(1, None), slice(None, -1)
        band[tuple(lead)] |= cut
        band[tuple(lag)] |= cut
    for _ in range(reach):
        grown = band.copy()
        grown[1:] |= band[:-1]
        grown[:-1] |= band[1:]
        grown[:, 1:] |= band[:, :-1]
        grown[:, :-1] |= band[:, 1:]
        band = grown
    return band & covered


def neighbourhood_span(image: np.ndarray, reach: int = EDGE_REACH) -> tuple[np.ndarray, np.ndarray]:
    """(H, W, 3) each: the smallest and largest value of each channel of ``image`` (H, W, 4) over
    the covered pixels within ``reach`` of each pixel (the square around it)."""
    covered = image[..., 3:4] > 0.5
    lo = np.where(covered, image[..., :3], np.inf)
    hi = np.where(covered, image[..., :3], -np.inf)
    low, high = lo.copy(), hi.copy()
    h, w = image.shape[:2]
    for dy in range(-reach, reach + 1):
        for dx in range(-reach, reach + 1):
            ys, yd = slice(max(dy, 0), h + min(dy, 0)), slice(max(-dy, 0), h + min(-dy, 0))
            xs, xd = slice(max(dx, 0), w + min(dx, 0)), slice(max(-dx, 0), w + min(-dx, 0))
            low[yd, xd] = np.minimum(low[yd, xd], lo[ys, xs])
            high[yd, xd] = np.maximum(high[yd, xd], hi[ys, xs])
    return low, high


def oracle_case(loaded: LoadedMesh, frame: Frame) -> Case:
    """The oracle's images of every variant for ``frame``, from raycast visibility."""
    vis = raycast_visibility(loaded, frame)
    neighbours = [n for n in edge_neighbours(loaded, frame, vis) if n.covered.any()]
    corners = world_positions(loaded, frame)[loaded.faces[np.maximum(vis.triangle, 0)]]  # (H, W, 3, 3)
    points = np.einsum("hwk,hwkc->hwc", vis.barycentric, corners)
    oracle = {v: shade_details(loaded, frame, vis, v) for v in VARIANTS}
    textured = any(frame.materials[p.material].diffuse_map is not None and p.texcoords for p in loaded.primitives)
    edges = None
    if textured:  # per variant: where the oracle's own picture jumps within a pixel's reach
        edges = {}
        for v, details in oracle.items():
            low, high = neighbourhood_span(details.image)
            edges[v] = (high - low).max(axis=-1) > MAX_INTERIOR
    return Case(frame=frame, oracle=oracle,
                alternatives={v: [shade_visibility(loaded, frame, n, v) for n in neighbours] for v in VARIANTS},
                band=silhouette_band(points, vis.covered), texture_edges=edges)


def judge(image: np.ndarray, case: Case, variant: str) -> Verdict:
    """``image`` (H, W, 4) float32 (alpha 1 where drawn) against the oracle of ``variant``."""
    details = case.oracle[variant]
    covered = image[..., 3] > 0.5
    expected = details.image[..., 3] > 0.5
    both = covered & expected
    # Pixels where the n.l gate is within float32 rounding may rightly land either side: left out.
    errors = gated_error(image, details.image, case.alternatives[variant], details.jump > 1e-3)
    median_errors = errors  # the median is of the plain errors: the edge rule must not lower it
    if case.texture_edges is not None:  # on a map's edges: how far outside the neighbourhood's span
        low, high = neighbourhood_span(details.image)
        excess = np.maximum(np.maximum(low - image[..., :3], image[..., :3] - high), 0.0).max(axis=-1)
        errors = np.where(case.texture_edges[variant], np.minimum(errors, excess), errors)
    interior = both & ~case.band
    edge = both & case.band
    return Verdict(coverage_mismatch=int(np.count_nonzero(covered != expected)),
                   interior_max=float(errors[interior].max()) if interior.any() else float("inf"),
                   silhouette_over=int(np.count_nonzero(errors[edge] > MAX_INTERIOR)),
                   max_abs=float(errors[both].max()) if both.any() else float("inf"),
                   median=float(np.median(median_errors[both])) if both.any() else float("inf"))
