"""``phongpack check``: each variant rendered on the GPU and by the oracle, compared pixel by pixel.

A variant passes when the pixels off by more than ``tol`` in some channel are at most
``max_over`` of the commonly covered pixels plus SLACK_PIXELS, and the pixels only one side
covers are at most ``max_coverage_mismatch`` of the pixels either covers plus SLACK_PIXELS. The defaults and the measurements behind them are in docs/oracle.md.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import PhongpackError
from ..model.frame import Frame
from ..model.meshes import LoadedMesh
from .metrics import Metrics, compare, diff_heatmap, png_bytes, side_by_side
from ..reference.oracle import shade_visibility
from ..gl.renderer import Renderer
from ..model.program import ProgramSpec
from ..model.variants import VARIANTS
from ..reference.visibility import Visibility, raycast_visibility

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


def compute_visibility(source: str, loaded: LoadedMesh, frame: Frame, renderer: Renderer) -> Visibility:
    """Visibility from ``source``: "raycast" (CPU, GL-independent) or "gpu" (the renderer's ID pass)."""
    if source == "raycast":
        return raycast_visibility(loaded, frame)
    if source == "gpu":
        return renderer.id_pass(loaded, frame)
    raise PhongpackError(f"visibility: expected gpu or raycast; got {source!r}")


@dataclass
class VariantResult:
    """One variant's images and metrics."""

    variant: str
    gpu: np.ndarray  # (H, W, 4) float32
    oracle: np.ndarray  # (H, W, 4) float64
    metrics: Metrics
    passed: bool

    def as_dict(self) -> dict:
        """metrics.json entry: the metrics the issue names, plus pass."""
        m = self.metrics.as_dict()
        keys = ("max_abs", "mean_abs", "rmse", "psnr", "over_tol_fraction", "coverage_mismatch")
        out = {k: m[k] for k in keys}
        out.update(over_tol_pixels=m["over_tol_pixels"], excused_pixels=m["excused"], coverage_mismatch_fraction=m["coverage_mismatch_fraction"], tol=m["tol"], pixels=m["pixels"],
                   **{"pass": self.passed})
        return out


def check_variant(renderer: Renderer, loaded: LoadedMesh, frame: Frame, variant: str, specular: str | None,
                  visibility_source: str, tol: float = DEFAULT_TOL, max_over: float = DEFAULT_MAX_OVER,
                  max_coverage_mismatch: float = DEFAULT_MAX_COVERAGE_MISMATCH, vis=None,
                  spec: ProgramSpec | None = None) -> VariantResult:
    """Render ``variant`` on the GPU and with the oracle and compare them.

    ``spec`` draws the GPU image with another program (a user's files) that implements
    ``variant``'s equation; by default the variant of the renderer's shader folder draws it.
    """
    spec = spec or ProgramSpec(shading=variant, specular=specular)
    gpu = renderer.render_spec(loaded, frame, spec)
    if vis is None:
        vis = compute_visibility(visibility_source, loaded, frame, renderer)
    oracle, jump = shade_visibility(loaded, frame, vis, variant, specular, gate_jump=True)
    # Where |n.l| is within float32 rounding of 0 and the highlight there is larger than tol,
    # the equation itself jumps (the n.l gate): the GPU may rightly land on either side.
    metrics = compare(gpu, oracle, tol, excuse=jump > tol)
    either = metrics.pixels + metrics.coverage_mismatch
    passed = (metrics.over_tol_pixels <= max_over * metrics.pixels + SLACK_PIXELS
              and metrics.coverage_mismatch <= max_coverage_mismatch * either + SLACK_PIXELS)
    return VariantResult(variant=variant, gpu=gpu, oracle=oracle, metrics=metrics, passed=passed)


def run_check(renderer: Renderer, loaded: LoadedMesh, frame: Frame, variants: list[str], specular: str | None = None,
              visibility_source: str = "raycast", tol: float = DEFAULT_TOL, max_over: float = DEFAULT_MAX_OVER,
              max_coverage_mismatch: float = DEFAULT_MAX_COVERAGE_MISMATCH,
              spec: ProgramSpec | None = None) -> list[VariantResult]:
    """Every variant in ``variants``; visibility is computed once and shared.

    ``spec`` naming files draws the GPU image of the (single) variant from them.
    """
    specs = {v: spec if spec is not None and spec.from_files else ProgramSpec(shading=v, specular=specular,
             interface=spec.interface if spec else ProgramSpec().interface, uniforms=spec.uniforms if spec else {})
             for v in variants}
    for variant in variants:
        renderer.program_for(specs[variant], lights=len(frame.lights))  # compile first: a bad shader fails fast
    vis = compute_visibility(visibility_source, loaded, frame, renderer)
    return [check_variant(renderer, loaded, frame, v, specular, visibility_source, tol, max_over,
                          max_coverage_mismatch, vis=vis, spec=specs[v]) for v in variants]


def format_table(results: list[VariantResult]) -> str:
    """One row per variant."""
    head = (f"{'variant':<12} {'max_abs':>9} {'mean_abs':>9} {'rmse':>9} {'psnr':>7} {'over_tol':>9} "
            f"{'coverage':>9} {'excused':>8}  result")
    rows = [head]
    for r in results:
        m = r.metrics
        psnr = "inf" if m.psnr == float("inf") else f"{m.psnr:.1f}"
        rows.append(f"{r.variant:<12} {m.max_abs:>9.2e} {m.mean_abs:>9.2e} {m.rmse:>9.2e} {psnr:>7} "
                    f"{100 * m.over_tol_fraction:>8.3f}% {m.coverage_mismatch:>9d} {m.excused:>8d}  {'pass' if r.passed else 'FAIL'}")
    return "\n".join(rows)


def check_report_dir(path: Path, overwrite: bool) -> Path:
    """Validate ``--report DIR`` before any work: creatable/writable, and not holding an old report."""
    import os

    path = Path(path)
    if path.exists() and not path.is_dir():
        raise PhongpackError(f"--report {path}: exists and is not a folder")
    parent = path if path.exists() else path.parent
    if not parent.is_dir():
        raise PhongpackError(f"--report {path}: parent folder {parent} does not exist or is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise PhongpackError(f"--report {path}: folder {parent} is not writable")
    if path.exists() and any(path.iterdir()) and not overwrite:
        raise PhongpackError(f"--report {path}: folder is not empty; pass --overwrite to replace its report")
    return path


def write_report(path: Path, results: list[VariantResult], context: dict) -> None:
    """Write gpu.npy, oracle.npy, diff.png, side_by_side.png per variant and one metrics.json.

    Everything is encoded in memory first and each file lands by an atomic rename.
    """
    import io

    from ..imageio import atomic_write_bytes

    files: dict[Path, bytes] = {}
    for r in results:
        folder = path / r.variant
        for name, array in (("gpu.npy", r.gpu.astype(np.float32)), ("oracle.npy", r.oracle)):
            buf = io.BytesIO()
            np.save(buf, array)
            files[folder / name] = buf.getvalue()
        files[folder / "diff.png"] = png_bytes(diff_heatmap(r.gpu, r.oracle, r.metrics.tol))
        files[folder / "side_by_side.png"] = png_bytes(side_by_side(r.gpu, r.oracle, r.metrics.tol))
    summary = dict(context, variants={r.variant: r.as_dict() for r in results})
    files[path / "metrics.json"] = (json.dumps(summary, indent=2) + "\n").encode()
    path.mkdir(exist_ok=True)
    for r in results:
        (path / r.variant).mkdir(exist_ok=True)
    for target, data in files.items():
        atomic_write_bytes(target, data)


def parse_variants(text: str) -> list[str]:
    """``all`` or a comma-separated list of variant names."""
    if text == "all":
        return list(VARIANTS)
    names = [v.strip() for v in text.split(",") if v.strip()]
    bad = [v for v in names if v not in VARIANTS]
    if bad or not names:
        raise PhongpackError(f"--shading: expected all or a comma-separated list of {', '.join(VARIANTS)}; got {text!r}")
    return list(dict.fromkeys(names))
