"""Writing outputs: 8-bit PNG (clamped, optional sRGB) and float32 .npy images, and any set of
files, always atomically.

An output is checked before any rendering (:func:`check_output`, :func:`check_folder_writable`,
:func:`check_name_length`). Then each file is written in full to a temporary file in its folder
and renamed over its target; :func:`write_files` does this for a set of files as one unit. A
write the system refuses raises :class:`WriteError` naming the path and the reason, and leaves
no half-written file, no temporary file and no folder it made.
"""

from __future__ import annotations

import errno
import io
import os
import secrets
import tempfile
from pathlib import Path
from typing import BinaryIO, Callable, Mapping

import numpy as np

from .errors import PhongpackError, WriteError, opt

EXTENSIONS = (".png", ".npy")


def check_output(path: str | Path, *, overwrite: bool = False, extensions: tuple[str, ...] = EXTENSIONS) -> Path:
    """Validate an output path: known extension, existing folder, no file in the way unless ``overwrite``."""
    path = Path(path)
    if path.suffix.lower() not in extensions:
        raise PhongpackError(f"{path}: unknown output extension {path.suffix or '(none)'!r}; expected {' or '.join(extensions)}")
    check_name_length(path)
    folder = path.parent
    if not folder.is_dir():
        if os.path.lexists(folder) or not os.path.isdir(_existing_ancestor(folder)):
            raise WriteError(path, f"{folder} is not a folder")  # a path under a regular file
        raise PhongpackError(f"{path}: output folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise PhongpackError(f"{path}: output folder {folder} is not writable")
    if path.is_dir():
        raise PhongpackError(f"{path}: is a folder, expected a file name")
    if path.exists() and not overwrite:
        raise PhongpackError(f"{path}: already exists; pass {opt('overwrite')} to replace it")
    check_folder_writable(folder, path)
    return path


def _existing_ancestor(path: Path) -> Path:
    """The nearest of ``path``'s ancestors that exists (as anything)."""
    for parent in Path(path).parents:
        if os.path.lexists(parent):
            return parent
    return Path(".")


def check_name_length(path: Path) -> None:
    """Raise :class:`WriteError` naming ``path`` when a part of it is longer than the file system allows.

    Checked before anything else looks at ``path``: even ``Path.exists`` raises on such a name.
    """
    try:
        limit = os.pathconf(_existing_ancestor(path), "PC_NAME_MAX")
    except (OSError, ValueError):
        limit = 255  # what every common file system allows
    for part in Path(path).parts:
        size = len(os.fsencode(part))
        if size > limit:
            raise WriteError(path, f"{os.strerror(errno.ENAMETOOLONG)}: a name of {size} bytes, the limit is {limit}")


def linear_to_srgb(rgb: np.ndarray) -> np.ndarray:
    """The sRGB transfer function on linear values >= 0 (IEC 61966-2-1; any shape): 12.92 c up to
    0.0031308, 1.055 c^(1/2.4) - 0.055 above (the output stage's encoding too)."""
    return np.where(rgb <= 0.0031308, rgb * 12.92, 1.055 * np.power(np.maximum(rgb, 0.0031308), 1 / 2.4) - 0.055)


#: Rows :func:`to_rgba8` converts at a time: its float64 working copy stays small for any image.
ROWS_AT_A_TIME = 256


def to_rgba8(image: np.ndarray, *, srgb: bool = False) -> np.ndarray:
    """(H, W, 4) float -> (H, W, 4) uint8: clamp to [0, 1], optionally sRGB-encode RGB, round."""
    result = np.empty(image.shape, dtype=np.uint8)
    for top in range(0, image.shape[0], ROWS_AT_A_TIME):
        rows = slice(top, top + ROWS_AT_A_TIME)
        out = np.clip(np.nan_to_num(image[rows].astype(np.float64), nan=0.0), 0.0, 1.0)
        if srgb:
            out[..., :3] = linear_to_srgb(out[..., :3])
        result[rows] = np.rint(out * 255.0)
    return result


def _default_mode() -> int:
    """The permission bits a plain ``open(path, "w")`` would give a new file (0o666 less the umask)."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def _stage(path: Path, data: "bytes | Callable[[BinaryIO], object]", mode: int) -> str:
    """Write ``data`` to a new temporary file beside ``path`` and return its name; nothing is renamed.

    ``data``: the bytes, or a callable that writes them to the file object it is given (a large
    array saved without a copy in memory). The bytes go through ``os.fsync`` so a full disk is
    reported here, before any target is touched (some file systems only report it when the data
    is flushed).
    """
    # The temporary name adds about 14 characters to a prefix of the target's name: cut the prefix
    # so a target name close to the file system's limit does not fail only because of its temp name.
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name[:64]}.", suffix=".tmp", dir=path.parent)
    try:
        if callable(data):
            with os.fdopen(os.dup(fd), "wb") as stream:
                data(stream)
        else:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
        os.fsync(fd)
        os.close(fd)
        fd = -1
        # mkstemp makes the file 0600; give it the mode a plain open() would (or the old file's).
        try:
            mode = path.stat().st_mode & 0o777
        except OSError:
            pass
        os.chmod(tmp, mode)
    except BaseException:
        if fd >= 0:
            os.close(fd)
        _remove(tmp)
        raise
    return tmp


def _remove(path: str | Path) -> None:
    """Delete a file if it is there; errors while cleaning up are not the user's problem."""
    try:
        os.unlink(path)
    except OSError:
        pass


def _keep_old(path: Path) -> tuple[bool, str | None]:
    """(was there a file at ``path``, a hard link to it) before it is replaced, so a failed commit
    can put it back.

    The link is None when the file system has no hard links: that file is then replaced without a
    way back (the rename itself is still atomic) and a failed commit leaves it replaced.
    """
    if not os.path.lexists(path):
        return False, None
    backup = f"{path.parent / ('.' + path.name[:64])}.{os.getpid()}.{secrets.token_hex(4)}.old"
    try:
        os.link(path, backup, follow_symlinks=False)
    except OSError as exc:
        if exc.errno in (errno.EPERM, errno.EOPNOTSUPP, errno.ENOTSUP, errno.EMLINK, errno.EXDEV, errno.ENOSYS):
            return True, None
        raise
    return True, backup


def _make_folders(folder: Path, created: list[Path]) -> None:
    """``mkdir -p folder``, appending each folder it makes (outermost first) to ``created``.

    Raises :class:`WriteError` naming the folder the system refused to make.
    """
    missing = []
    while not os.path.lexists(folder) and folder != folder.parent:
        missing.append(folder)
        folder = folder.parent
    for path in reversed(missing):
        try:
            os.mkdir(path)
        except FileExistsError as exc:
            # Another process made it since the check (two xdist workers writing their first
            # baselines into one new folder): a folder is what was wanted, and it is not ours
            # to remove on a rollback.
            if not os.path.isdir(path):
                raise WriteError.from_os(path, exc) from None
            continue
        except OSError as exc:
            raise WriteError.from_os(path, exc) from None
        created.append(path)


class StagedFiles:
    """A set of files written one at a time and renamed into place together: one unit, as
    :func:`write_files`, for callers that make their files one after another and should not
    hold them all in memory (a report of large images).

    :meth:`add` writes a file in full to a temporary file beside its target at once (the folders
    it needs are made, ``root`` included, unless ``make_folders`` is false), so its bytes can be
    dropped; :meth:`commit` renames every staged file into place. On any failure, and when the
    set is left without a commit (an exception, Ctrl-C; use it as a context manager), nothing is
    left behind: temporary files are deleted, files already renamed are put back as they were
    (or deleted, if new), and the folders it made are removed. An OSError becomes a
    :class:`WriteError` naming the path the system refused and why.
    """

    def __init__(self, root: str | Path, *, make_folders: bool = True) -> None:
        self.root = Path(root)
        self.make_folders = make_folders
        self.mode = _default_mode()
        self.created: list[Path] = []
        self.staged: list[tuple[Path, str]] = []
        self.committed = False

    def __enter__(self) -> "StagedFiles":
        return self

    def __exit__(self, *exc: object) -> None:
        if not self.committed:
            self.abort()

    def add(self, rel: str | Path, data: "bytes | Callable[[BinaryIO], object]") -> Path:
        """Stage ``data`` for ``root / rel`` (or an absolute path); returns the target. ``data``:
        the bytes, or a callable that writes them to the file object it is given."""
        target = self.root / rel
        current = target.parent
        try:
            if self.make_folders:
                _make_folders(target.parent, self.created)
            current = target
            self.staged.append((target, _stage(target, data, self.mode)))
        except BaseException as exc:
            self.abort()
            if isinstance(exc, OSError):
                raise WriteError.from_os(current, exc) from None
            raise
        return target

    def commit(self) -> list[Path]:
        """Rename every staged file into place (all or none); returns the targets in order."""
        backups: list[tuple[bool, str | None]] = []  # (a file was there, a link to it), per staged file
        replaced: list[tuple[Path, tuple[bool, str | None]]] = []
        current = self.root
        try:
            for target, _ in self.staged:
                current = target
                backups.append(_keep_old(target))
            for (target, tmp), backup in zip(self.staged, backups):
                current = target
                os.replace(tmp, target)
                replaced.append((target, backup))
        except BaseException as exc:
            for target, (existed, backup) in reversed(replaced):
                try:
                    if backup is not None:
                        os.replace(backup, target)
                    elif not existed:
                        os.unlink(target)
                except OSError:
                    pass
            for _, backup in backups:
                if backup is not None:
                    _remove(backup)
            self.abort()
            if isinstance(exc, OSError):
                raise WriteError.from_os(current, exc) from None
            raise
        for _, backup in backups:
            if backup is not None:
                _remove(backup)
        self.committed = True
        return [target for target, _ in self.staged]

    def abort(self) -> None:
        """Delete every temporary file and the folders this set made (no target was touched)."""
        for _, tmp in self.staged:
            _remove(tmp)
        self.staged = []
        for folder in reversed(self.created):
            try:
                os.rmdir(folder)
            except OSError:
                pass
        self.created = []


def write_files(root: str | Path, files: Mapping[str | Path, bytes], *, make_folders: bool = True) -> list[Path]:
    """Write every file of ``files`` (paths relative to ``root``, or absolute) as one unit.

    Every file is first written in full to a temporary file beside its target; only when all of
    them are on disk are they renamed into place (:class:`StagedFiles`). The folders they need
    are made (``root`` included) unless ``make_folders`` is false. On any failure nothing is left
    behind: temporary files are deleted, files already renamed are put back as they were (or
    deleted, if new), and the folders this call made are removed, so the tree is as the call
    found it. An OSError becomes a :class:`WriteError` naming the path the system refused and
    why; returns the targets.
    """
    with StagedFiles(root, make_folders=make_folders) as staged:
        for rel, data in files.items():
            staged.add(rel, data)
        return staged.commit()


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path`` and rename it into place.

    The folder must exist. Raises :class:`WriteError` (naming ``path``) when the system refuses,
    and leaves neither a temporary file nor a changed ``path`` behind.
    """
    write_files(Path(), {Path(path): data}, make_folders=False)


def check_folder_writable(folder: str | Path, name: str | Path) -> None:
    """Raise :class:`WriteError` naming ``name`` unless a file can be created in ``folder``.

    ``os.access`` says yes to root everywhere and to pseudo file systems such as /proc and /sys,
    so this creates (and deletes) an empty file there: the only question the system answers truly.
    A full disk still passes (an empty file needs no space); the write itself reports that.
    """
    try:
        fd, tmp = tempfile.mkstemp(prefix=".phongpack-probe.", dir=folder)
    except OSError as exc:
        raise WriteError.from_os(name, exc) from None
    os.close(fd)
    _remove(tmp)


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


def check_output_folder(path: str | Path, flag: str) -> Path:
    """Raise PhongpackError (naming ``flag``, the setting that gave it) unless ``path`` is a folder
    that exists or can be made: not a file, its parent a writable folder. Whether an existing
    folder's contents may be replaced is the caller's rule."""
    path = Path(path)
    check_name_length(path)  # before anything stats it: a name too long makes even exists() raise
    if path.exists() and not path.is_dir():
        raise PhongpackError(f"{flag} {path}: exists and is not a folder")
    parent = path if path.exists() else path.parent
    if not parent.is_dir():
        raise PhongpackError(f"{flag} {path}: parent folder {parent} does not exist or is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise PhongpackError(f"{flag} {path}: folder {parent} is not writable")
    try:
        check_folder_writable(parent, path)  # /proc, /sys, read-only mounts: os.access says yes there
    except WriteError as exc:
        raise WriteError(f"{flag} {path}", exc.reason) from None
    return path
