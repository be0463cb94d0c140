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


@dataclass(frozen=True)
class Case:
    """The oracle's side of one scene: per variant the image and the edge alternatives."""

    frame: Frame
    oracle: dict[str, OracleImage]
    alternatives: dict[str, list[np.ndarray]]  # (H, W, 4) images of the triangles across nearby edges
    band: np.ndarray  # (H, W) bool: the silhouette band (silhouette_band)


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


def oracle_case(loaded: LoadedMesh, frame: Frame) -> Case:
    """The oracle's images of every variant for ``frame``, from raycast visibility."""
    vis = raycast_visibility(loaded, frame)
    neighbours = [n for n in edge_neighbours(loaded, frame, vis) if n.covered.any()]
    corners = world_positions(loaded, frame)[loaded.faces[np.maximum(vis.triangle, 0)]]  # (H, W, 3, 3)
    points = np.einsum("hwk,hwkc->hwc", vis.barycentric, corners)
    return Case(frame=frame,
                oracle={v: shade_details(loaded, frame, vis, v) for v in VARIANTS},
                alternatives={v: [shade_visibility(loaded, frame, n, v) for n in neighbours] for v in VARIANTS},
                band=silhouette_band(points, vis.covered))


def judge(image: np.ndarray, case: Case, variant: str) -> Verdict:
    """``image`` (H, W, 4) float32 (alpha 1 where drawn) against the oracle of ``variant``."""
    details = case.oracle[variant]
    covered = image[..., 3] > 0.5
    expected = details.image[..., 3] > 0.5
    both = covered & expected
    # Pixels where the n.l gate is within float32 rounding may rightly land either side: left out.
    errors = gated_error(image, details.image, case.alternatives[variant], details.jump > 1e-3)
    interior = both & ~case.band
    edge = both & case.band
    return Verdict(coverage_mismatch=int(np.count_nonzero(covered != expected)),
                   interior_max=float(errors[interior].max()) if interior.any() else float("inf"),
                   silhouette_over=int(np.count_nonzero(errors[edge] > MAX_INTERIOR)),
                   max_abs=float(errors[both].max()) if both.any() else float("inf"),
                   median=float(np.median(errors[both])) if both.any() else float("inf"))
