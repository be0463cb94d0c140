"""``phongpack check``: each variant rendered on the GPU and by the oracle, compared pixel by pixel.

A variant passes when the pixels off by more than ``tol`` in some channel are at most
``max_over`` of the commonly covered pixels plus SLACK_PIXELS, the pixels only one side
covers are at most ``max_coverage_mismatch`` of the pixels either covers plus SLACK_PIXELS,
and at most SLACK_PIXELS compared pixels are off by more than ``max_abs`` (default:
:func:`default_max_abs`). With
raycast visibility a pixel whose centre lies within EDGE_OFFSET_PX of a triangle edge may match
the triangle across that edge instead (:func:`edge_neighbours`). The defaults and the
measurements behind them are in docs/oracle.md.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import PhongpackError, opt
from ..model.frame import Frame
from ..model.meshes import LoadedMesh
from .metrics import Metrics, compare, diff_heatmap, png_bytes, side_by_side
from ..reference.oracle import shade_details, shade_visibility
from ..gl.renderer import Renderer
from ..model.program import ProgramSpec
from ..model.variants import ENVIRONMENT_VARIANTS, VARIANTS
from ..reference.visibility import Visibility, coincident_twins, raycast_visibility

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


def default_max_abs(visibility_source: str, shininess: float) -> float:
    """The max-abs gate for ``visibility_source`` ("gpu" or "raycast") at ``shininess``."""
    if visibility_source not in DEFAULT_MAX_ABS:
        raise PhongpackError(f"visibility: expected gpu or raycast; got {visibility_source!r}")
    a, b = DEFAULT_MAX_ABS[visibility_source]
    return a + b * float(shininess)


def compute_visibility(source: str, loaded: LoadedMesh, frame: Frame, renderer: Renderer) -> Visibility:
    """Visibility from ``source``: "raycast" (CPU, GL-independent) or "gpu" (the renderer's ID pass)."""
    if source == "raycast":
        return raycast_visibility(loaded, frame)
    if source == "gpu":
        return renderer.id_pass(loaded, frame)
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


def edge_neighbours(loaded: LoadedMesh, frame: Frame, vis: Visibility) -> list[Visibility]:
    """Raycast visibilities of the triangles across nearby edges, one per offset direction, and
    of each pixel's coincident twins (:func:`~phongpack.reference.visibility.coincident_twins`).

    Each is a raycast with the pixel centres moved by EDGE_OFFSET_PX left, right, up or down,
    kept only where both rays hit and the moved ray hits another triangle than ``vis``
    (triangle -1 elsewhere): the candidates the rasteriser may rightly have chosen instead.
    Found by rays alone, so raycast visibility stays independent of GL.

    Only pixels at a boundary of ``vis`` are cast: an edge within EDGE_OFFSET_PX of a pixel
    centre puts at least one of its four neighbours' centres (1 px away) on the line's other
    side, in another triangle or none.
    """
    candidates = np.flatnonzero(boundary_pixels(vis.triangle) & vis.covered)
    out = []
    for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        shift = np.eye(4)
        shift[0, 3] = 2.0 * dx * EDGE_OFFSET_PX / frame.width  # NDC units per pixel: 2 / size
        shift[1, 3] = 2.0 * dy * EDGE_OFFSET_PX / frame.height
        moved = raycast_visibility(loaded, replace(frame, projection=shift @ frame.projection), candidates)
        other = vis.covered & moved.covered & (moved.triangle != vis.triangle)
        out.append(Visibility(triangle=np.where(other, moved.triangle, -1), barycentric=moved.barycentric,
                              source="raycast"))
    # Triangles with the very same corners as the pixel's: the rasteriser's rounding picks one.
    return out + coincident_twins(loaded, frame, vis)


def gated_error(gpu: np.ndarray, oracle: np.ndarray, alternatives: list[np.ndarray], excuse: np.ndarray,
                slack: np.ndarray | None = None) -> np.ndarray:
    """(H, W) float64: the max-channel |gpu - oracle| the max-abs gate judges; 0 where not compared.

    ``gpu`` (H, W, 4), ``oracle`` (H, W, 4); ``alternatives`` are (H, W, 4) oracle images of
    other admissible triangles (alpha 0 where there is none): a pixel's error is the smallest
    over the oracle and the alternatives covering it. ``excuse`` (H, W) bool leaves pixels out.
    ``slack`` (H, W) is subtracted first (a map's decode allowance, floored at 0).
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


@dataclass
class VariantResult:
    """One variant's images and metrics."""

    variant: str
    gpu: np.ndarray  # (H, W, 4) float32
    oracle: np.ndarray  # (H, W, 4) float64
    metrics: Metrics
    passed: bool
    max_abs_gate: float = float("inf")  # the max-abs limit
    gated_max_abs: float = 0.0  # largest compared error, the edge's other side allowed (raycast)
    over_max_abs_pixels: int = 0  # compared pixels whose error exceeds max_abs_gate

    def as_dict(self) -> dict:
        """metrics.json entry: the error metrics, each gate's value, plus pass."""
        m = self.metrics.as_dict()
        keys = ("max_abs", "mean_abs", "rmse", "psnr", "over_tol_fraction", "coverage_mismatch")
        out = {k: m[k] for k in keys}
        out.update(over_tol_pixels=m["over_tol_pixels"], excused_pixels=m["excused"], coverage_mismatch_fraction=m["coverage_mismatch_fraction"], tol=m["tol"], pixels=m["pixels"],
                   max_abs_gate=self.max_abs_gate, gated_max_abs=self.gated_max_abs,
                   over_max_abs_pixels=self.over_max_abs_pixels, **{"pass": self.passed})
        return out


def check_variant(renderer: Renderer, loaded: LoadedMesh, frame: Frame, variant: str, specular: str | None,
                  visibility_source: str, tol: float = DEFAULT_TOL, max_over: float = DEFAULT_MAX_OVER,
                  max_coverage_mismatch: float = DEFAULT_MAX_COVERAGE_MISMATCH, vis=None,
                  spec: ProgramSpec | None = None, max_abs: float | None = None,
                  neighbours: list[Visibility] | None = None) -> VariantResult:
    """Render ``variant`` on the GPU and with the oracle and compare them.

    ``spec`` draws the GPU image with another program (a user's files) that implements
    ``variant``'s equation; by default the variant of the renderer's shader folder draws it.
    ``max_abs`` None takes :func:`default_max_abs` of the source and the material's shininess.
    ``vis`` and, for raycast, ``neighbours`` (:func:`edge_neighbours`) may be passed precomputed.
    """
    spec = spec or ProgramSpec(shading=variant, specular=specular)
    gpu = renderer.render_spec(loaded, frame, spec)
    if vis is None:
        vis = compute_visibility(visibility_source, loaded, frame, renderer)
    if max_abs is not None and not 0 < max_abs < float("inf"):
        raise PhongpackError(f"max_abs: expected a positive number; got {max_abs!r}")
    # The environment variants read no shininess: their gate is the one of shininess 0.
    reads_shininess = variant not in ENVIRONMENT_VARIANTS
    shininess = max(m.shininess for m in frame.materials) if reads_shininess else 0.0
    gate = default_max_abs(visibility_source, shininess) if max_abs is None else float(max_abs)
    details = shade_details(loaded, frame, vis, variant, specular)
    oracle, jump, slack = details.image, details.jump, details.slack
    # Where |n.l| is within float32 rounding of 0 and the highlight there is larger than tol,
    # the equation itself jumps (the n.l gate): the GPU may rightly land on either side.
    excuse = jump > tol
    metrics = compare(gpu, oracle, tol, excuse=excuse, slack=slack)
    alternatives = []
    if visibility_source == "raycast":
        # A ray and the rasteriser may split a pixel centre on an edge differently: there the
        # triangle across the edge is admissible too (with split normals its colour differs).
        if neighbours is None:
            neighbours = edge_neighbours(loaded, frame, vis)
        alternatives = [shade_visibility(loaded, frame, n, variant, specular) for n in neighbours if n.covered.any()]
    if alternatives:
        # Over tol means off from every admissible triangle, as for the max-abs gate below.
        over = int(np.count_nonzero(gated_error(gpu, oracle, alternatives, excuse, slack) > tol))
        metrics = replace(metrics, over_tol_pixels=over, over_tol_fraction=over / max(metrics.pixels, 1))
    # The same n.l jump, judged against the max-abs gate when that is the tighter of the two.
    errors = gated_error(gpu, oracle, alternatives, jump > min(tol, gate), slack)
    if max_abs is None and len(frame.materials) > 1 and reads_shininess:
        # Each pixel judged at its own material's shininess: one shiny primitive must not
        # loosen the gate for the others.
        a, b = DEFAULT_MAX_ABS[visibility_source]
        shininess_of = np.array([frame.materials[p.material].shininess for p in loaded.primitives])
        pixel_shininess = shininess_of[loaded.face_primitive[np.maximum(vis.triangle, 0)]]
        over_gate = int(np.count_nonzero(errors > a + b * pixel_shininess))
    else:
        over_gate = int(np.count_nonzero(errors > gate))
    either = metrics.pixels + metrics.coverage_mismatch
    # The max-abs gate has the slack in pixels but no share: a bug on a few dozen pixels of a
    # large image fails it; an isolated pixel (a sliver triangle's extrapolated barycentrics)
    # does not.
    passed = (metrics.over_tol_pixels <= max_over * metrics.pixels + SLACK_PIXELS
              and metrics.coverage_mismatch <= max_coverage_mismatch * either + SLACK_PIXELS
              and over_gate <= SLACK_PIXELS)
    return VariantResult(variant=variant, gpu=gpu, oracle=oracle, metrics=metrics, passed=passed,
                         max_abs_gate=gate, gated_max_abs=float(errors.max()), over_max_abs_pixels=over_gate)


def run_check(renderer: Renderer, loaded: LoadedMesh, frame: Frame, variants: list[str], specular: str | None = None,
              visibility_source: str = "raycast", tol: float = DEFAULT_TOL, max_over: float = DEFAULT_MAX_OVER,
              max_coverage_mismatch: float = DEFAULT_MAX_COVERAGE_MISMATCH,
              spec: ProgramSpec | None = None, max_abs: float | None = None) -> list[VariantResult]:
    """Every variant in ``variants``; visibility (and raycast's edge neighbours) computed once and shared.

    ``spec`` naming files draws the GPU image of the (single) variant from them. ``max_abs``
    None takes :func:`default_max_abs` of the source and the material's shininess.
    """
    if spec is not None and spec.from_files:
        specs = {v: spec for v in variants}
    else:  # each variant of the shader folder, with the caller's interface and uniforms if any
        base = spec or ProgramSpec()
        specs = {v: replace(base, shading=v, specular=specular) for v in variants}
    for variant in variants:
        renderer.program_for(specs[variant], lights=len(frame.lights))  # compile first: a bad shader fails fast
    vis = compute_visibility(visibility_source, loaded, frame, renderer)
    neighbours = edge_neighbours(loaded, frame, vis) if visibility_source == "raycast" else None
    return [check_variant(renderer, loaded, frame, v, specular, visibility_source, tol, max_over,
                          max_coverage_mismatch, vis=vis, spec=specs[v], max_abs=max_abs, neighbours=neighbours)
            for v in variants]


def format_table(results: list[VariantResult]) -> str:
    """One row per variant."""
    head = (f"{'variant':<12} {'max_abs':>9} {'mean_abs':>9} {'rmse':>9} {'psnr':>7} {'over_tol':>9} "
            f"{'coverage':>9} {'excused':>8} {'gated':>9} {'max_abs<':>9} {'over':>5}  result")
    rows = [head]
    for r in results:
        m = r.metrics
        psnr = "inf" if m.psnr == float("inf") else f"{m.psnr:.1f}"
        rows.append(f"{r.variant:<12} {m.max_abs:>9.2e} {m.mean_abs:>9.2e} {m.rmse:>9.2e} {psnr:>7} "
                    f"{100 * m.over_tol_fraction:>8.3f}% {m.coverage_mismatch:>9d} {m.excused:>8d} "
                    f"{r.gated_max_abs:>9.2e} {r.max_abs_gate:>9.2e} {r.over_max_abs_pixels:>5d}  "
                    f"{'pass' if r.passed else 'FAIL'}")
    return "\n".join(rows)


def check_report_dir(path: Path, overwrite: bool) -> Path:
    """Validate the report folder before any work: creatable/writable, and not holding an old report."""
    from ..imageio import check_output_folder

    path = check_output_folder(path, opt("report"))
    if path.exists() and any(path.iterdir()) and not overwrite:
        raise PhongpackError(f"{opt('report')} {path}: folder is not empty; pass {opt('overwrite')} to replace its report")
    return path


def write_report(path: Path, results: list[VariantResult], context: dict) -> None:
    """Write gpu.npy, oracle.npy, diff.png, side_by_side.png per variant and one metrics.json.

    Everything is encoded in memory first and the files land together (see ``imageio.write_files``).
    """
    import io

    from ..imageio import write_files

    files: dict[Path, bytes] = {}
    for r in results:
        folder = Path(r.variant)  # relative to the report folder
        for name, array in (("gpu.npy", r.gpu.astype(np.float32)), ("oracle.npy", r.oracle)):
            buf = io.BytesIO()
            np.save(buf, array)
            files[folder / name] = buf.getvalue()
        files[folder / "diff.png"] = png_bytes(diff_heatmap(r.gpu, r.oracle, r.metrics.tol))
        files[folder / "side_by_side.png"] = png_bytes(side_by_side(r.gpu, r.oracle, r.metrics.tol))
    summary = dict(context, variants={r.variant: r.as_dict() for r in results})
    files[Path("metrics.json")] = (json.dumps(summary, indent=2) + "\n").encode()
    write_files(path, files)


def parse_variants(text: str) -> list[str]:
    """``all`` or a comma-separated list of variant names."""
    if text == "all":
        return list(VARIANTS)
    names = [v.strip() for v in text.split(",") if v.strip()]
    bad = [v for v in names if v not in VARIANTS]
    if bad or not names:
        raise PhongpackError(f"{opt('shading')}: expected all or a comma-separated list of {', '.join(VARIANTS)}; got {text!r}")
    return list(dict.fromkeys(names))
