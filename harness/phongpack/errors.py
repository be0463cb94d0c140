"""Errors the harness reports to a user as one line.

Every problem caused by input (a scene value, a file, a size, a path, a shader in ``--glsl-dir``)
raises :class:`PhongpackError` or a subclass; the command line prints ``str(error)`` on one line
and exits with status 2. Anything else is a bug and keeps its traceback.
"""

from __future__ import annotations


class PhongpackError(ValueError):
    """Bad input: the message names the field or file and what was expected."""


class SceneError(PhongpackError):
    """A scene file or scene value failed validation."""


class MeshError(PhongpackError):
    """A model file is missing, unreadable, or not a usable triangle mesh."""


class ShaderError(PhongpackError):
    """Shader sources are missing, or failed to compile or link (the log names file and line)."""


class BackendError(PhongpackError):
    """No OpenGL context could be created with the requested backend(s)."""


class WriteError(PhongpackError):
    """The operating system refused to write an output (full disk, read-only or pseudo file system,
    a path under a regular file, a name too long, permission denied); the message names the path."""

    def __init__(self, path: object, reason: str) -> None:
        super().__init__(f"{path}: cannot write ({reason})")
        self.path = path
        self.reason = reason

    @classmethod
    def from_os(cls, path: object, exc: OSError) -> "WriteError":
        """The error for ``path`` from the OSError that refused it (its strerror is the reason)."""
        return cls(path, exc.strerror or type(exc).__name__)
