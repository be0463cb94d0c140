"""Writing images: 8-bit PNG (clamped, optional sRGB) and float32 .npy, always atomically.

An output is checked before any rendering (:func:`check_output`) and written to a temporary
file in the same folder, then renamed over the target, so a failure never leaves half a file.
"""

from __future__ import annotations

import io
import os
import tempfile
from pathlib import Path

import numpy as np

from .errors import PhongpackError

EXTENSIONS = (".png", ".npy")


def check_output(path: str | Path, *, overwrite: bool = False, extensions: tuple[str, ...] = EXTENSIONS) -> Path:
    """Validate an output path: known extension, existing folder, no file in the way unless ``overwrite``."""
    path = Path(path)
    if path.suffix.lower() not in extensions:
        raise PhongpackError(f"{path}: unknown output extension {path.suffix or '(none)'!r}; expected {' or '.join(extensions)}")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise PhongpackError(f"{path}: output folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise PhongpackError(f"{path}: output folder {folder} is not writable")
    if path.is_dir():
        raise PhongpackError(f"{path}: is a folder, expected a file name")
    if path.exists() and not overwrite:
        raise PhongpackError(f"{path}: already exists; pass --overwrite to replace it")
    return path


def linear_to_srgb(rgb: np.ndarray) -> np.ndarray:
    """The sRGB transfer function on linear values in [0, 1]; any shape."""
    return np.where(rgb <= 0.0031308, rgb * 12.92, 1.055 * np.power(np.maximum(rgb, 0.0031308), 1 / 2.4) - 0.055)


def to_rgba8(image: np.ndarray, *, srgb: bool = False) -> np.ndarray:
    """(H, W, 4) float -> (H, W, 4) uint8: clamp to [0, 1], optionally sRGB-encode RGB, round."""
    out = np.clip(np.nan_to_num(image.astype(np.float64), nan=0.0), 0.0, 1.0)
    if srgb:
        out[..., :3] = linear_to_srgb(out[..., :3])
    return np.rint(out * 255.0).astype(np.uint8)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path`` and rename it into place."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent if str(path.parent) else ".")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        # mkstemp makes the file 0600; give it the mode a plain open() would (or the old file's).
        try:
            mode = path.stat().st_mode & 0o777
        except FileNotFoundError:
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o666 & ~umask
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def encode(image: np.ndarray, suffix: str, *, srgb: bool = False) -> bytes:
    """Bytes of ``image`` ((H, W, 4) float32) as ``.png`` (RGBA8) or ``.npy`` (float32)."""
    buf = io.BytesIO()
    if suffix == ".npy":
        np.save(buf, np.ascontiguousarray(image, dtype=np.float32))
    else:
        from PIL import Image

        Image.fromarray(to_rgba8(image, srgb=srgb), mode="RGBA").save(buf, format="PNG")
    return buf.getvalue()


def write_image(path: str | Path, image: np.ndarray, *, srgb: bool = False, overwrite: bool = False) -> Path:
    """Validate ``path`` and write ``image`` ((H, W, 4) float) there atomically."""
    path = check_output(path, overwrite=overwrite)
    atomic_write_bytes(path, encode(image, path.suffix.lower(), srgb=srgb))
    return path
