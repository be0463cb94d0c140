"""Errors the harness reports to a user as one line.

Every problem caused by input (a scene value, a file, a size, a path, a shader in ``--glsl-dir``)
raises :class:`PhongpackError` or a subclass; the command line prints ``str(error)`` on one line
and exits with status 2. Anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import re
from contextvars import ContextVar
from typing import Mapping


class PhongpackError(ValueError):
    """Bad input: the message names the field or file and what was expected."""

    def __str__(self) -> str:
        return spell(super().__str__())


def in_context(exc: PhongpackError, prefix: str) -> PhongpackError:
    """``exc`` again, of its own class and with its attributes (a WriteError's ``path``), its
    message after ``prefix`` (e.g. ``"case 'torus': "``). The message is kept unspelled (its
    option markers stay) for whoever prints it to spell. Not ``type(exc)(message)``: an error
    class whose constructor takes other arguments (WriteError's path and reason) would raise a
    TypeError there instead."""
    again = BaseException.__new__(type(exc))
    again.__dict__.update(exc.__dict__)
    again.args = (prefix + ValueError.__str__(exc),)
    return again


class SceneError(PhongpackError):
    """A scene file or scene value failed validation."""


class MeshError(PhongpackError):
    """A model file is missing, unreadable, or not a usable triangle mesh."""


class EnvMapError(PhongpackError):
    """An environment map (cube faces, an equirectangular image) or an optics value (an index of
    refraction) is missing, unreadable or malformed."""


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


# --- naming options without wording a command-line flag ------------------------------------------
# Lower layers name an option by its field (``opt("glsl_dir")``); how a user spells it depends on
# who called: the command line sets SPELLING to its flags (``--glsl-dir``), the Python API leaves
# it empty and the field name stands (``glsl_dir``). So no module below cli.py words a flag, and
# every hint names a flag the running command really has.

_OPTION_RE = re.compile(r"\{opt:([A-Za-z_][A-Za-z0-9_]*)(?:=([^{}]*))?\}")

#: Field name -> how the current caller spells it; set by the command line for one command.
SPELLING: ContextVar[Mapping[str, str]] = ContextVar("phongpack_spelling", default={})


def opt(field: str, value: object = None) -> str:
    """A marker for option ``field`` (set to ``value``, if given) inside a message; :func:`spell`
    writes it as the caller spells it: ``--max-lights 20`` on the command line, ``max_lights=20``
    from Python."""
    return "{opt:%s}" % field if value is None else "{opt:%s=%s}" % (field, value)


def spell(text: str) -> str:
    """``text`` with every :func:`opt` marker spelled as the current caller spells it."""
    spelling = SPELLING.get()

    def word(m: re.Match[str]) -> str:
        name, value = m.group(1), m.group(2)
        flag = spelling.get(name)
        if value is None:
            return flag or name
        return f"{flag} {value}" if flag else f"{name}={value}"

    return _OPTION_RE.sub(word, text)


# --- Ctrl-C that a library swallowed --------------------------------------------------------------
# Some libraries wrap their imports in ``except BaseException`` (trimesh does), so a Ctrl-C that
# lands there never reaches us as KeyboardInterrupt. The command line's SIGINT handler records
# it here too; a tool checks it before it writes anything a user keeps.

_INTERRUPTED = [False]


def note_interrupt() -> None:
    """Record a Ctrl-C (the command line's SIGINT handler calls this, then raises KeyboardInterrupt)."""
    _INTERRUPTED[0] = True


def interrupted() -> bool:
    """Whether Ctrl-C was pressed during this command, swallowed or not."""
    return _INTERRUPTED[0]


def clear_interrupt() -> None:
    """Forget an earlier Ctrl-C (a new command starts)."""
    _INTERRUPTED[0] = False
