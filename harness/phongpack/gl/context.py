"""OpenGL context creation with no display: EGL first, OSMesa second, one clear error if neither.

``create_context("auto")`` tries each backend in order and, when all fail, raises a
:class:`~phongpack.errors.BackendError` that lists every attempt, its reason and the Debian
packages that fix it. PHONGPACK_BACKEND forces a backend like the ``--backend`` option.
"""

from __future__ import annotations

import ctypes
import os
from dataclasses import dataclass, field
from typing import Any, Callable

import moderngl

from ..errors import BackendError, opt

BACKENDS = ("egl", "osmesa")
REQUIRED_GL = 330

#: What to install when a backend fails (Debian/Ubuntu package names).
PACKAGES = {
    "egl": "libegl1 libgl1-mesa-dri (Mesa's EGL with llvmpipe) or a GPU driver with EGL",
    "osmesa": "libosmesa6",
}

GL_SHADING_LANGUAGE_VERSION = 0x8B8C


@dataclass
class GLContext:
    """A moderngl context plus what made it: the backend name and the loader kept alive."""

    ctx: moderngl.Context
    backend: str
    get_proc: Callable[[str], int]
    loader: Any = field(default=None, repr=False)

    def glsl_version(self) -> str:
        """GL_SHADING_LANGUAGE_VERSION of this context, read through the backend's loader."""
        address = self.get_proc("glGetString")
        if not address:
            return "unknown"
        get_string = ctypes.CFUNCTYPE(ctypes.c_char_p, ctypes.c_uint)(address)
        with self.ctx:
            value = get_string(GL_SHADING_LANGUAGE_VERSION)
        return value.decode() if value else "unknown"

    def release(self) -> None:
        """Release the context (and, for OSMesa, the loader's context)."""
        self.ctx.release()


def _library(soname: str, name: str) -> str | None:
    """The name to load a GL library by: ``soname`` when the dynamic loader opens it, else what
    ``ctypes.util.find_library(name)`` finds (None when it finds nothing).

    glcontext looks both libraries up with find_library, which on Linux runs ``ldconfig -p`` in
    a subprocess (2-8 ms each, two per context, over a tenth of its creation). Where the
    library loads by its soname, find_library returns that same soname, so naming it here loads
    the same library; GLCONTEXT_LINUX_LIBGL and GLCONTEXT_LINUX_LIBEGL still override both.
    """
    try:
        ctypes.CDLL(soname)
    except OSError:
        from ctypes.util import find_library

        return find_library(name)
    return soname


def _create_egl() -> GLContext:
    """A standalone EGL context (a GPU driver, or Mesa's llvmpipe with no display)."""
    ctx = moderngl.create_standalone_context(backend="egl", require=REQUIRED_GL,
                                             libgl=_library("libGL.so.1", "GL"), libegl=_library("libEGL.so.1", "EGL"))
    egl = ctypes.CDLL("libEGL.so.1")
    egl.eglGetProcAddress.restype = ctypes.c_void_p
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    return GLContext(ctx=ctx, backend="egl", get_proc=lambda name: egl.eglGetProcAddress(name.encode()) or 0)


def _create_osmesa() -> GLContext:
    """An OSMesa 3.3 core context handed to moderngl through the ctypes loader."""
    from .osmesa import OSMesaLoader

    loader = OSMesaLoader()
    previous = getattr(moderngl, "_store", None)
    saved = previous.default_context if previous is not None else None
    moderngl.init_context(loader=loader)
    ctx = moderngl.get_context()
    if previous is not None:
        # init_context installs the new context as moderngl's process-wide default; put back
        # whatever was there so two backends can live in one process.
        previous.default_context = saved
    if ctx.version_code < REQUIRED_GL:
        ctx.release()
        raise RuntimeError(f"OSMesa gave OpenGL {ctx.version_code}, need {REQUIRED_GL}")
    loader.leave()  # creating it made it current: an EGL context of this process gets its GL back
    return GLContext(ctx=ctx, backend="osmesa", get_proc=loader.load_opengl_function, loader=loader)


_FACTORIES: dict[str, Callable[[], GLContext]] = {"egl": _create_egl, "osmesa": _create_osmesa}


def resolve_backend(backend: str | None) -> str:
    """The backend to use: egl or osmesa when named; else PHONGPACK_BACKEND; else ``auto``."""
    name = backend if backend not in (None, "auto") else os.environ.get("PHONGPACK_BACKEND") or "auto"
    if name not in ("auto", *BACKENDS):
        raise BackendError(f"{opt('backend')}: expected auto, egl or osmesa; got {name!r}")
    return name


def create_context(backend: str | None = "auto") -> GLContext:
    """Create a GL 3.3+ context with ``backend`` (auto: egl, then osmesa).

    Raises
    ------
    BackendError
        When no backend works; the message names each attempt, why it failed, and what to install.
    """
    name = resolve_backend(backend)
    order = BACKENDS if name == "auto" else (name,)
    failures = []
    for candidate in order:
        try:
            return _FACTORIES[candidate]()
        except Exception as exc:  # any failure of a backend is reported, then the next is tried
            reason = " ".join(str(exc).split()) or type(exc).__name__
            failures.append(f"{candidate}: {reason} (install: {PACKAGES[candidate]})")
    raise BackendError("no OpenGL 3.3 context could be created; tried " + "; ".join(failures))


def probe(backend: str) -> tuple[GLContext | None, str]:
    """Try one backend; return (context or None, 'ok' or the reason it failed)."""
    try:
        return create_context(backend), "ok"
    except BackendError as exc:
        return None, str(exc).split("tried ", 1)[-1]
