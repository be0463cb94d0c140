"""Golden images: lossless float baselines with metadata, gates, and safe writes.

A baseline ``name`` in a folder is two files:

- ``<name>.npz``: ``image``, (H, W, 4) float32, and ``meta``, a JSON object: the GL renderer and
  version, the program's label and a hash of its shader sources (when known), the tolerances,
  the phongpack version, the date, and ``image_sha256``, a hash of the image;
- ``<name>.png``: an 8-bit preview for code review, carrying the same hash in a text chunk.

:class:`BaselineStore` is the one place that reads, judges and writes them; ``regress`` and the
pytest plugin both go through it. Nothing is written unless the caller asks (its update mode).
Writes go through ``imageio.write_files``: every file of a write (one baseline's pair, or all
the baselines of one ``--update``) is staged in full, then renamed into place, and any failure
or interruption puts the old files back. Should the process die between two renames all the
same (a kill, a power cut), the hashes tell: the preview lands first and the ``.npz`` last, a
new preview beside an old ``.npz`` has another hash and :meth:`BaselineStore.lookup` reports
the pair as corrupt (never a silent mismatch), and a preview without its ``.npz`` counts as no
baseline.
"""

from __future__ import annotations

import datetime
import hashlib
import io
import json
import math
import os
import re
import zipfile
import zlib
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..errors import PhongpackError
from ..imageio import check_folder_writable, check_name_length, to_rgba8, write_files
from .deviation import MAX_DEVIATION
from .metrics import compare

NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,127}$")
#: A renderer key: the folder of one GL renderer's baselines (``[baselines] per_renderer``).
KEY_RE = re.compile(r"^[a-z0-9][a-z0-9-]{0,63}$")
#: Makers whose GL_RENDERER strings name a product without them (the key is prefixed).
_VENDORS = (("geforce", "nvidia"), ("quadro", "nvidia"), ("tesla", "nvidia"), ("radeon", "amd"), ("uhd", "intel"),
            ("iris", "intel"), ("hd graphics", "intel"), ("arc", "intel"))


def renderer_key(gl_renderer: str) -> str:
    """A GL_RENDERER string as a renderer key, without version noise: "llvmpipe (LLVM 15.0.6, 256
    bits)" -> "llvmpipe", anything of SwiftShader's -> "swiftshader", "NVIDIA GeForce RTX
    3080/PCIe/SSE2" -> "nvidia-geforce-rtx-3080", "AMD Radeon RX 6800 (navi21, LLVM 15.0.6, DRM
    3.49)" -> "amd-radeon-rx-6800", "Mesa Intel(R) UHD Graphics 620 (KBL GT2)" ->
    "intel-uhd-graphics-620", "Apple M1" -> "apple-m1"."""
    text = gl_renderer.lower()
    for known in ("swiftshader", "llvmpipe", "softpipe", "lavapipe"):
        if known in text:
            return known
    text = text.replace("(r)", "").replace("(tm)", "")
    if text.startswith("angle ("):  # ANGLE (vendor, the real renderer, API): the renderer inside
        inner = text[7:].rsplit(")", 1)[0].split(",")
        text = inner[1] if len(inner) > 1 else inner[0]
    text = re.sub(r"\([^()]*\)", " ", text).split("/")[0]
    text = re.split(r"\b(?:direct3d\d*|d3d\d+|opengl|vulkan|metal)\b", text)[0]  # ANGLE's backend and its versions
    text = re.sub(r"^\s*mesa\s+", "", text)
    key = re.sub(r"[^a-z0-9]+", "-", text).strip("-")[:64].strip("-") or "unknown"
    for product, vendor in _VENDORS:
        if key.startswith(product.replace(" ", "-")) and not key.startswith(vendor):
            key = f"{vendor}-{key}"
            break
    return key[:64].strip("-")

#: What an update writes (``regress --update=MODE``, the plugin's ``--phongpack-update=MODE``;
#: the names: :data:`phongpack.choices.UPDATE_MODES`): ``changed`` (the default) a new baseline for every case that did not pass (failing, missing,
#: unreadable); ``missing`` only where there is none; ``all`` every case's, passing ones too;
#: ``facts`` no image at all: the stored facts (renderer, shader hash, camera, tolerances, date) of
#: the cases that pass, their stored images kept bit for bit, so a note once understood clears.


def update_writes(mode: str | None, outcome: "Outcome") -> str | None:
    """What ``mode`` writes for a case judged ``outcome``: "image" (the new image and its facts),
    "facts" (the stored image with the new facts) or None."""
    if mode == "all" or (mode == "changed" and not outcome.passed) or (mode == "missing" and outcome.state == MISSING):
        return "image"
    if mode == "facts" and outcome.passed and outcome.state == STORED and outcome.baseline is not None:
        return "facts"
    return None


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
    position_deviation: int = 0  # pixels a value may have moved (verify/deviation.py); 0: in place

    KEYS = ("max_abs", "mean_abs", "threshold", "max_over_fraction", "max_coverage_mismatch", "flip",
            "position_deviation")

    def with_overrides(self, values: dict, where: str) -> "Tolerances":
        """A copy with ``values`` (validated: numbers >= 0) replacing fields."""
        data = asdict(self)
        for key, value in values.items():
            if key not in self.KEYS:
                raise PhongpackError(f"{where}.{key}: unknown tolerance; expected one of {', '.join(self.KEYS)}")
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise PhongpackError(f"{where}.{key}: expected a finite number >= 0; got {json.dumps(value)}")
            if key == "position_deviation" and not (float(value).is_integer() and value <= MAX_DEVIATION):
                raise PhongpackError(f"{where}.{key}: expected a whole number of pixels from 0 to {MAX_DEVIATION}; "
                                     f"got {json.dumps(value)}")
            data[key] = int(value) if key in ("max_coverage_mismatch", "position_deviation") else float(value)
        return Tolerances(**data)


STORED, MISSING, CORRUPT = "stored", "missing", "corrupt"  # what a lookup finds
HASH_KEY = "phongpack-image-sha256"  # the preview's text chunk holding the image's hash


@dataclass
class Outcome:
    """A comparison of a new image with its baseline (or why there was none)."""

    passed: bool
    reasons: list[str] = field(default_factory=list)  # which gates failed, or why there was no comparison
    metrics: dict = field(default_factory=dict)
    missing: bool = False  # no baseline on disk
    renderer_changed: str | None = None  # the baseline's GL renderer when it differs from the current one
    notes: list[str] = field(default_factory=list)  # what changed since the baseline (shaders, renderer)
    state: str = STORED  # STORED, MISSING or CORRUPT: what the lookup found
    baseline: np.ndarray | None = None  # (H, W, 4) float32, the stored image when there was one
    gates: "Tolerances | None" = None  # the gates the comparison applied (a cross-renderer one: those)
    # (H, W) what the gates judged per pixel when it is not the plain difference (a position
    # deviation's excess; inf where coverage differs): the pictures show it. None: the difference.
    error: np.ndarray | None = None


@dataclass(frozen=True)
class Lookup:
    """What the folder holds for one name."""

    state: str  # STORED, MISSING or CORRUPT
    path: Path  # the .npz
    image: np.ndarray | None = None  # (H, W, 4) float32 when STORED
    meta: dict = field(default_factory=dict)
    problem: str | None = None  # when CORRUPT: one line naming the file and what is wrong


def flip_available() -> bool:
    """Whether NVIDIA's FLIP (PyPI flip-evaluator) can be imported."""
    try:
        import flip_evaluator  # noqa: F401
    except ImportError:
        return False
    return True


def require_flip(where: str = "") -> None:
    """Refuse, in one line (``where`` its prefix), a FLIP gate that cannot be evaluated: it is
    never skipped."""
    if not flip_available():
        raise PhongpackError(f"{where}flip: the FLIP gate needs the flip-evaluator package, which is not installed "
                             "here (it is a dependency of phongpack: reinstall phongpack), or remove the flip gate")


def mean_flip(image: np.ndarray, reference: np.ndarray) -> float:
    """Mean FLIP error of two (H, W, 4) linear images, clamped to [0, 1] (LDR)."""
    import flip_evaluator as flip

    ref = np.clip(reference[..., :3], 0, 1).astype(np.float32)
    test = np.clip(image[..., :3], 0, 1).astype(np.float32)
    _, mean, _ = flip.evaluate(ref, test, "LDR", inputsRGB=False, applyMagma=False)
    return float(mean)


def gates_text(tol: Tolerances) -> str:
    """The gates a comparison applies, in one line, as a row shows them: "gates: max_abs 0.002,
    mean_abs 0.0002, 0.1% over 0.001, coverage 0 px" (", within 1 px", ", mean FLIP 0.05" when set)."""
    parts = [f"max_abs {tol.max_abs:g}", f"mean_abs {tol.mean_abs:g}",
             f"{100 * tol.max_over_fraction:g}% over {tol.threshold:g}", f"coverage {tol.max_coverage_mismatch} px"]
    if tol.position_deviation:
        parts.append(f"within {tol.position_deviation} px")
    if tol.flip is not None:
        parts.append(f"mean FLIP {tol.flip:g}")
    return "gates: " + ", ".join(parts)


def judged(metrics: dict) -> dict:
    """The values the gates judged: with a position deviation, the ones within it (``max_abs``,
    ``mean_abs``, ``over_fraction``, ``coverage_mismatch``), else the metrics themselves."""
    if not metrics.get("position_deviation"):
        return metrics
    return {**metrics, **{k: metrics[f"{k}_within_deviation"] for k in ("max_abs", "mean_abs", "over_fraction",
                                                                       "coverage_mismatch")
                          if f"{k}_within_deviation" in metrics}}


def evaluate(image: np.ndarray, baseline: np.ndarray, tol: Tolerances) -> Outcome:
    """Gate ``image`` against ``baseline`` (both (H, W, 4)). With ``tol.position_deviation`` N > 0
    the gates judge each pixel's excess outside the other image's range within N pixels
    (:func:`phongpack.verify.deviation.position_excess`) in place of its difference, and the
    metrics say so (``position_deviation``); the FLIP gate, when set, needs flip-evaluator, and a
    run without it stops in one line rather than skip the gate."""
    if image.shape != baseline.shape:
        return Outcome(passed=False, reasons=[f"size {image.shape[1]}x{image.shape[0]} differs from the baseline's "
                                              f"{baseline.shape[1]}x{baseline.shape[0]}"])
    if tol.flip is not None:
        require_flip()
    m = compare(image, baseline, tol.threshold)
    # A value that is not finite (a NaN the shader wrote) fails whatever the gates: it compares
    # false with every limit, and must not pass as "within" one.
    not_finite = 0
    if not math.isfinite(m.max_abs) or not np.isfinite(image[..., 3]).all():  # only then the whole look
        not_finite = int(np.count_nonzero((~np.isfinite(image)).any(axis=-1)))
    metrics = {"max_abs": m.max_abs, "mean_abs": m.mean_abs, "rmse": m.rmse,
               "psnr": math.copysign(999.0, m.psnr) if math.isinf(m.psnr) else m.psnr, "over_fraction": m.over_tol_fraction,
               "coverage_mismatch": m.coverage_mismatch}
    judged = dict(metrics)
    within, error = "", None
    if tol.position_deviation:
        from .deviation import position_excess

        excess, mismatch = position_excess(image, baseline, tol.position_deviation)
        either = ((image[..., 3] > 0.5) | (baseline[..., 3] > 0.5)) & ~mismatch
        values = excess[either]
        judged = {"max_abs": float(values.max()) if values.size else 0.0,
                  "mean_abs": float(values.mean()) if values.size else 0.0,
                  "over_fraction": float(np.count_nonzero(values > tol.threshold)) / max(values.size, 1),
                  "coverage_mismatch": int(np.count_nonzero(mismatch))}
        metrics.update(position_deviation=tol.position_deviation,
                       **{f"{k}_within_deviation": v for k, v in judged.items()})
        error = np.where(mismatch, np.inf, np.nan_to_num(excess, nan=np.inf, posinf=np.inf))
        error[~((image[..., 3] > 0.5) | (baseline[..., 3] > 0.5))] = 0.0
        within = f" within {tol.position_deviation} px"
    reasons = [f"{not_finite} pixel{'s' if not_finite != 1 else ''} not finite (NaN or inf)"] if not_finite else []
    if judged["max_abs"] > tol.max_abs:
        reasons.append(f"max_abs{within} {judged['max_abs']:.3g} > {tol.max_abs:g}")
    if judged["mean_abs"] > tol.mean_abs:
        reasons.append(f"mean_abs{within} {judged['mean_abs']:.3g} > {tol.mean_abs:g}")
    if judged["over_fraction"] > tol.max_over_fraction:
        reasons.append(f"{100 * judged['over_fraction']:.3g}% of pixels over {tol.threshold:g}{within} > "
                       f"{100 * tol.max_over_fraction:g}%")
    if judged["coverage_mismatch"] > tol.max_coverage_mismatch:
        reasons.append(f"coverage differs{within} in {judged['coverage_mismatch']} pixels > {tol.max_coverage_mismatch}")
    if tol.flip is not None:
        metrics["flip"] = mean_flip(image, baseline)
        if metrics["flip"] > tol.flip:
            reasons.append(f"mean FLIP {metrics['flip']:.3g} > {tol.flip:g}")
    return Outcome(passed=not reasons, reasons=reasons, metrics=metrics, gates=tol, error=error)




def file_hash(path: Path) -> str | None:
    """sha256 of a file's bytes; None where there is no file."""
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except FileNotFoundError:
        return None


def image_hash(image: np.ndarray) -> str:
    """sha256 of an (H, W, 4) image as float32, its shape included."""
    data = np.ascontiguousarray(image, dtype=np.float32)
    digest = hashlib.sha256(f"{data.shape}".encode())
    digest.update(data.tobytes())
    return digest.hexdigest()


def baseline_meta(facts: dict, tolerances: Tolerances, **extra) -> dict:
    """The metadata stored with a baseline: ``facts`` (``Renderer.facts()``: gl_renderer,
    gl_version, shader_hash, program, camera; regress's scene_hash; whichever are known), the tolerances, the phongpack
    version, the date, and ``extra`` (what made the image: a case, a test id)."""
    from .. import __version__

    known = {k: facts[k] for k in ("gl_renderer", "gl_version", "shader_hash", "program", "camera", "scene_hash")
             if facts.get(k)}
    return {**known, "tolerances": asdict(tolerances), "phongpack": __version__,
            "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"), **extra}


def _not_ours(path: Path, why: str) -> BaselineError:
    return BaselineError(f"{path}: not a phongpack baseline ({why})")


def _corrupt(path: Path, why: str) -> BaselineError:
    return BaselineError(f"{path}: baseline is corrupt or truncated ({why})")


def _read_npz(npz: Path) -> tuple[np.ndarray, dict]:
    """(image, meta) of one .npz, read without numpy's pickle paths; BaselineError when it is
    damaged or is not a phongpack baseline at all (a pickle, another archive, random bytes)."""
    try:
        data = npz.read_bytes()
    except OSError as exc:
        raise BaselineError(f"{npz}: cannot be read ({exc.strerror or type(exc).__name__})") from None
    if not data:
        raise _corrupt(npz, "empty file")
    if not data.startswith(b"PK"):  # every zip, so every .npz, starts so
        raise _not_ours(npz, "not an .npz archive")
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            names = set(archive.namelist())
            if not {"image.npy", "meta.npy"} <= names:
                raise _not_ours(npz, "no 'image' and 'meta' arrays in it")
            members = {k: archive.read(f"{k}.npy") for k in ("image", "meta")}
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError) as exc:
        raise _corrupt(npz, " ".join(str(exc).split())[:120] or type(exc).__name__) from None
    arrays = {}
    for key, raw in members.items():
        try:
            # allow_pickle=False: an object array is refused here, and its error text not shown.
            arrays[key] = np.lib.format.read_array(io.BytesIO(raw), allow_pickle=False)
        except (ValueError, EOFError, OSError):
            raise _not_ours(npz, f"'{key}' is not a plain array") from None
    image, meta = arrays["image"], arrays["meta"]
    if image.dtype.kind != "f" or image.ndim != 3 or image.shape[2] != 4:
        raise _not_ours(npz, f"'image' is {image.dtype} {image.shape}, expected (H, W, 4) floats")
    try:
        meta = json.loads(str(meta)) if meta.dtype.kind == "U" and meta.ndim == 0 else None
    except json.JSONDecodeError:
        meta = None
    if not isinstance(meta, dict):
        raise _not_ours(npz, "'meta' is not a JSON object")
    return image.astype(np.float32, copy=False), meta


def _preview_hash(png: Path) -> str | None:
    """The image hash a preview carries, None when it has none or cannot be read."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(png) as im:
            value = im.info.get(HASH_KEY)  # a text chunk before the pixel data: no decode needed
    except (OSError, UnidentifiedImageError, ValueError):
        return None
    return value if isinstance(value, str) else None


def _preview_bytes(image: np.ndarray, digest: str) -> bytes:
    """The 8-bit RGBA preview PNG of ``image`` ((H, W, 4) float), carrying its hash."""
    from PIL import Image
    from PIL.PngImagePlugin import PngInfo

    info = PngInfo()
    info.add_text(HASH_KEY, digest)
    buf = io.BytesIO()
    Image.fromarray(to_rgba8(image), mode="RGBA").save(buf, format="PNG", pnginfo=info)
    return buf.getvalue()


class BaselineStore:
    """The baselines in one folder: look up, judge a new image against, and record.

    ``update_hint`` is how the caller's user asks for baselines to be written (e.g. "run with
    --update"); it ends the reasons of a missing or corrupt baseline.
    """

    def __init__(self, folder: str | Path, update_hint: str) -> None:
        self.folder = Path(folder)
        self.update_hint = update_hint

    def paths(self, name: str) -> tuple[Path, Path]:
        """The (.npz, .png) files of baseline ``name``."""
        return self.folder / f"{name}.npz", self.folder / f"{name}.png"

    def lookup(self, name: str) -> Lookup:
        """What the folder holds for ``name``: STORED (image, meta), MISSING, or CORRUPT (why).

        A preview (.png) without its .npz is MISSING; a pair whose hashes differ (an
        interrupted write, a half-resolved merge) is CORRUPT.
        """
        npz, png = self.paths(name)
        if not npz.exists():
            return Lookup(MISSING, npz)
        try:
            image, meta = _read_npz(npz)
        except BaselineError as exc:
            return Lookup(CORRUPT, npz, problem=str(exc))
        # Baselines written before the hash was kept carry none: nothing to compare then.
        if meta.get("image_sha256") and png.exists() and _preview_hash(png) != meta["image_sha256"]:
            return Lookup(CORRUPT, npz, problem=f"{png}: preview does not match {npz.name} "
                                                f"(left by an interrupted write?)")
        return Lookup(STORED, npz, image=image, meta=meta)

    def judge(self, name: str, image: np.ndarray, tolerances: Tolerances, facts: dict) -> Outcome:
        """Compare ``image`` ((H, W, 4) float) with baseline ``name`` under ``tolerances``.

        ``facts`` (``Renderer.facts()``; may be empty when unknown) give the notes: shader
        sources or GL renderer changed since the baseline.
        """
        found = self.lookup(name)
        if found.state == MISSING:
            return Outcome(passed=False, missing=True, state=MISSING,
                           reasons=[f"no baseline at {found.path}; {self.update_hint} to create it"])
        if found.state == CORRUPT:
            return Outcome(passed=False, state=CORRUPT, reasons=[f"{found.problem}; {self.update_hint} to replace it"])
        outcome = evaluate(np.asarray(image, dtype=np.float32), found.image, tolerances)
        outcome.baseline = found.image
        old, new = found.meta.get("gl_renderer"), facts.get("gl_renderer")
        if old and new and old != new:
            outcome.renderer_changed = old
            outcome.notes.append(f"GL renderer changed: baseline from {old!r}, now {new!r}")
        old, new = found.meta.get("shader_hash"), facts.get("shader_hash")
        if old and new and old != new:
            outcome.notes.append(f"shader sources changed since the baseline (hash {old} -> {new})")
        old, new = found.meta.get("scene_hash"), facts.get("scene_hash")
        if old and new and old != new:
            outcome.notes.append(f"the scene changed since the baseline: its lights, materials, lighting, output or "
                                 f"background (hash {old} -> {new})")
        old, new = found.meta.get("camera"), facts.get("camera")
        if old and new and not all(np.allclose(old.get(k, []), new.get(k, []), rtol=1e-6, atol=1e-9)
                                   for k in ("eye", "target", "up", "fov_y")):
            outcome.notes.append(f"camera changed since the baseline (the scene's, or the automatic framing): eye "
                                 f"{np.round(old['eye'], 4).tolist()} -> {np.round(new['eye'], 4).tolist()}")
        return outcome

    def stored_names(self) -> tuple[list[str], list[Path]]:
        """The baselines the folder holds, by name (sorted), and the files that look like one but
        cannot be told apart from a user's (an unreadable .npz, a .png that carries no baseline's
        hash): a ``<name>.npz`` that is a phongpack baseline, or a preview ``<name>.png`` that
        carries a baseline's hash (the half of a pair). Nothing else in the folder is one."""
        names, unsure = set(), []
        if not self.folder.is_dir():
            return [], []
        for path in sorted(self.folder.iterdir()):
            if not path.is_file() or path.suffix not in (".npz", ".png") or not NAME_RE.match(path.stem):
                continue
            if path.suffix == ".npz":
                try:
                    _read_npz(path)
                except BaselineError:
                    unsure.append(path)
                    continue
                names.add(path.stem)
            elif _preview_hash(path) is not None:
                names.add(path.stem)
        return sorted(names), unsure

    def remove(self, name: str) -> list[Path]:
        """Delete baseline ``name``'s files (those there are); the paths removed."""
        removed = []
        for path in self.paths(name):
            if path.exists():
                path.unlink()
                removed.append(path)
        return removed

    def record(self, name: str, image: np.ndarray, meta: dict) -> tuple[Path, Path]:
        """Write baseline ``name``: ``image`` ((H, W, 4) float) and ``meta`` (see :func:`baseline_meta`).

        Both files are encoded in memory first; the preview lands first and the .npz last (see
        the module docstring for what an interruption leaves). Creates the folder if needed.
        """
        write_files(self.folder, self.files(name, image, meta))
        return self.paths(name)

    def files(self, name: str, image: np.ndarray, meta: dict) -> dict[str, bytes]:
        """The two files of baseline ``name``, encoded in memory, by name: the preview first, the
        .npz last (the order ``imageio.write_files`` renames them in), both carrying the image's hash."""
        image = np.asarray(image, dtype=np.float32)
        digest = image_hash(image)
        buf = io.BytesIO()
        np.savez_compressed(buf, image=image, meta=np.array(json.dumps({**meta, "image_sha256": digest}, sort_keys=True)))
        return {f"{name}.png": _preview_bytes(image, digest), f"{name}.npz": buf.getvalue()}


class RendererSets:
    """The baseline sets a run reads: the folder itself, or with ``per_renderer`` the set of this
    run's renderer key (given, or the GL_RENDERER slug of the first image's facts) and the
    ``reference`` key's set, which a name without a baseline of its own is compared with under
    the ``cross`` gates (tolerance keys over the check's own). ``regress`` (a cases file's
    ``[baselines]``) and the pytest plugin (``--phongpack-per-renderer``) both use it."""

    def __init__(self, folder: Path, per_renderer: bool, reference: str, cross: dict, key: str | None,
                 update_hint: str) -> None:
        self.folder, self.per_renderer, self.reference_key, self.cross = Path(folder), per_renderer, reference, cross
        self.key, self.update_hint = key, update_hint
        self.own: BaselineStore | None = None if per_renderer else BaselineStore(folder, update_hint)
        self.reference: BaselineStore | None = None

    def resolve(self, facts: dict) -> BaselineStore:
        """This run's own set, from the first image's facts (its GL renderer)."""
        if self.own is None:
            self.key = self.key or renderer_key(facts.get("gl_renderer") or "unknown")
            self.own = BaselineStore(self.folder / self.key, self.update_hint)
            if self.key != self.reference_key:
                self.reference = BaselineStore(self.folder / self.reference_key, self.update_hint)
        return self.own

    def judge(self, name: str, image: np.ndarray, tolerances: "Tolerances", facts: dict,
              cross: dict | None = None) -> "Outcome":
        """``name``'s outcome: against its own set's baseline, or (none there) the reference
        set's under the cross gates (``cross``, else the sets' own), the notes saying so (its
        state stays MISSING: an update writes this key's own)."""
        own = self.resolve(facts)
        outcome = own.judge(name, image, tolerances, facts)
        if outcome.state != MISSING or self.reference is None:
            return outcome
        gates = self.cross if cross is None else cross
        other = self.reference.judge(name, image, tolerances.with_overrides(gates, "baselines.cross"), facts)
        if other.state == MISSING:
            return outcome
        other.notes.insert(0, f"compared with {self.reference_key}'s baseline under the cross-renderer gates "
                              f"(none for {self.key} yet)")
        other.state = MISSING
        return other


def load(folder: Path, name: str) -> tuple[np.ndarray, dict] | None:
    """(image, metadata) of baseline ``name``, None when absent; BaselineError when unreadable."""
    found = BaselineStore(folder, update_hint="").lookup(name)
    if found.state == CORRUPT:
        raise BaselineError(found.problem)
    return None if found.state == MISSING else (found.image, found.meta)


def save(folder: Path, name: str, image: np.ndarray, meta: dict) -> tuple[Path, Path]:
    """Write baseline ``name``; see :meth:`BaselineStore.record`."""
    return BaselineStore(folder, update_hint="").record(name, image, meta)


def check_writable(folder: Path, what: str, needed_by: str) -> None:
    """Raise PhongpackError unless ``folder`` (or, if absent, its parent) can be written.

    ``what`` names the folder's setting and ``needed_by`` the one that writes, in the message.
    """
    folder = Path(folder)
    check_name_length(folder)  # before anything stats it: a name too long makes even exists() raise
    target = folder if folder.exists() else folder.parent
    if folder.exists() and not folder.is_dir():
        raise PhongpackError(f"{what} {folder}: exists and is not a folder")
    if not target.is_dir():
        raise PhongpackError(f"{what} {folder}: parent folder {target} does not exist or is not a folder")
    if not os.access(target, os.W_OK | os.X_OK):
        raise PhongpackError(f"{what} {folder}: folder {target} is not writable (needed by {needed_by})")
    check_folder_writable(target, folder)  # /proc, /sys, read-only mounts: os.access says yes there
