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
