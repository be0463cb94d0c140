"""Golden images: lossless float baselines with metadata, gates, and safe writes.

A baseline is ``<name>.npz`` (compressed: ``image`` (H, W, 4) float32 and ``meta``, a JSON
string with the GL renderer and version, the phongpack version, a hash of the shader sources
and the tolerances) plus ``<name>.png``, an 8-bit preview. Both are written atomically, and
only when asked (``--update`` / ``--phongpack-update``).
"""

from __future__ import annotations

import json
import math
import os
import re
import zipfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..errors import PhongpackError
from ..imageio import check_folder_writable, check_name_length, encode, write_files
from .metrics import compare

NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,127}$")


class BaselineError(PhongpackError):
    """A baseline file exists but cannot be read (corrupt or truncated)."""


@dataclass(frozen=True)
class Tolerances:
    """Gates of one comparison; a case fails when any gate is exceeded."""

    max_abs: float = 2e-3  # largest |difference| in any channel of a pixel both cover
    mean_abs: float = 2e-4  # mean |difference| over channels of pixels both cover
    threshold: float = 1e-3  # a pixel is "over" when a channel differs by more than this
    max_over_fraction: float = 1e-3  # share of pixels allowed over the threshold
    max_coverage_mismatch: int = 0  # pixels covered by only one of the two images
    flip: float | None = None  # mean FLIP (NVIDIA, perceptual) allowed; None: gate off

    KEYS = ("max_abs", "mean_abs", "threshold", "max_over_fraction", "max_coverage_mismatch", "flip")

    def with_overrides(self, values: dict, where: str) -> "Tolerances":
        """A copy with ``values`` (validated: numbers >= 0) replacing fields."""
        data = asdict(self)
        for key, value in values.items():
            if key not in self.KEYS:
                raise PhongpackError(f"{where}.{key}: unknown tolerance; expected one of {', '.join(self.KEYS)}")
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise PhongpackError(f"{where}.{key}: expected a finite number >= 0; got {json.dumps(value)}")
            data[key] = int(value) if key == "max_coverage_mismatch" else float(value)
        return Tolerances(**data)


@dataclass
class Outcome:
    """A comparison of a new image with its baseline."""

    passed: bool
    reasons: list[str] = field(default_factory=list)  # which gates failed, or why there was no comparison
    metrics: dict = field(default_factory=dict)
    missing: bool = False  # no baseline on disk
    renderer_changed: str | None = None  # the baseline's GL renderer when it differs from the current one


def flip_available() -> bool:
    """Whether NVIDIA's FLIP (PyPI flip-evaluator) can be imported."""
    try:
        import flip_evaluator  # noqa: F401
    except ImportError:
        return False
    return True


def mean_flip(image: np.ndarray, reference: np.ndarray) -> float:
    """Mean FLIP error of two (H, W, 4) linear images, clamped to [0, 1] (LDR)."""
    import flip_evaluator as flip

    ref = np.clip(reference[..., :3], 0, 1).astype(np.float32)
    test = np.clip(image[..., :3], 0, 1).astype(np.float32)
    _, mean, _ = flip.evaluate(ref, test, "LDR", inputsRGB=False, applyMagma=False)
    return float(mean)


def evaluate(image: np.ndarray, baseline: np.ndarray, tol: Tolerances) -> Outcome:
    """Gate ``image`` against ``baseline`` (both (H, W, 4))."""
    if image.shape != baseline.shape:
        return Outcome(passed=False, reasons=[f"size {image.shape[1]}x{image.shape[0]} differs from the baseline's "
                                              f"{baseline.shape[1]}x{baseline.shape[0]}"])
    m = compare(image, baseline, tol.threshold)
    metrics = {"max_abs": m.max_abs, "mean_abs": m.mean_abs, "rmse": m.rmse,
               "psnr": 999.0 if math.isinf(m.psnr) else m.psnr, "over_fraction": m.over_tol_fraction,
               "coverage_mismatch": m.coverage_mismatch}
    reasons = []
    if m.max_abs > tol.max_abs:
        reasons.append(f"max_abs {m.max_abs:.3g} > {tol.max_abs:g}")
    if m.mean_abs > tol.mean_abs:
        reasons.append(f"mean_abs {m.mean_abs:.3g} > {tol.mean_abs:g}")
    if m.over_tol_fraction > tol.max_over_fraction:
        reasons.append(f"{100 * m.over_tol_fraction:.3g}% of pixels over {tol.threshold:g} > {100 * tol.max_over_fraction:g}%")
    if m.coverage_mismatch > tol.max_coverage_mismatch:
        reasons.append(f"coverage differs in {m.coverage_mismatch} pixels > {tol.max_coverage_mismatch}")
    if tol.flip is not None and flip_available():
        metrics["flip"] = mean_flip(image, baseline)
        if metrics["flip"] > tol.flip:
            reasons.append(f"mean FLIP {metrics['flip']:.3g} > {tol.flip:g}")
    return Outcome(passed=not reasons, reasons=reasons, metrics=metrics)


def paths(folder: Path, name: str) -> tuple[Path, Path]:
    """The (.npz, .png) files of baseline ``name``."""
    return folder / f"{name}.npz", folder / f"{name}.png"


def load(folder: Path, name: str) -> tuple[np.ndarray, dict] | None:
    """(image, metadata) of baseline ``name``, None when absent; BaselineError when unreadable."""
    npz, _ = paths(folder, name)
    if not npz.exists():
        return None
    try:
        with np.load(npz, allow_pickle=False) as data:
            image = np.asarray(data["image"], dtype=np.float32)
            meta = json.loads(str(data["meta"]))
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        reason = " ".join(str(exc).split())[:120] or type(exc).__name__
        raise BaselineError(f"{npz}: baseline is corrupt or truncated ({reason}); "
                            f"fix or delete it, or replace it with --update") from None
    if image.ndim != 3 or image.shape[2] != 4:
        raise BaselineError(f"{npz}: baseline image has shape {image.shape}, expected (H, W, 4)")
    return image, meta


def baseline_files(name: str, image: np.ndarray, meta: dict) -> dict[str, bytes]:
    """The files of baseline ``name`` (image: (H, W, 4) float32), by name: the .npz and its PNG preview."""
    import io

    buf = io.BytesIO()
    np.savez_compressed(buf, image=np.asarray(image, dtype=np.float32), meta=np.array(json.dumps(meta, sort_keys=True)))
    return {f"{name}.npz": buf.getvalue(), f"{name}.png": encode(image, ".png")}


def save(folder: Path, name: str, image: np.ndarray, meta: dict) -> tuple[Path, Path]:
    """Write baseline ``name`` (npz and PNG preview together, all or nothing; ``folder`` made if needed)."""
    write_files(folder, baseline_files(name, image, meta))
    return paths(folder, name)


def check_writable(folder: Path) -> None:
    """Raise PhongpackError unless ``folder`` (or, if absent, its parent) can be written."""
    check_name_length(folder)  # before anything stats it: a name too long makes even exists() raise
    target = folder if folder.exists() else folder.parent
    if folder.exists() and not folder.is_dir():
        raise PhongpackError(f"baselines {folder}: exists and is not a folder")
    if not target.is_dir():
        raise PhongpackError(f"baselines {folder}: parent folder {target} does not exist or is not a folder")
    if not os.access(target, os.W_OK | os.X_OK):
        raise PhongpackError(f"baselines {folder}: folder {target} is not writable (needed by --update)")
    check_folder_writable(target, folder)  # /proc, /sys, read-only mounts: os.access says yes there
