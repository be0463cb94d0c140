"""OpenGL context creation with no display: EGL first, OSMesa second, one clear error if neither.

``create_context("auto")`` tries each backend in order and, when all fail, raises a
:class:`~phongpack.errors.BackendError` that lists every attempt, its reason and the Debian
packages that fix it. PHONGPACK_BACKEND forces a backend like the ``--backend`` option.

``api="gles"`` makes an OpenGL ES 3 context instead (EGL only, :mod:`phongpack.gl.gles`): the
one that compiles the ``#version 300 es`` shaders as they are.
"""

from __future__ import annotations

import ctypes
import os
from dataclasses import dataclass, field
from typing import Any, Callable

import moderngl

from ..choices import APIS, BACKENDS  # noqa: F401 (re-exported)
from ..errors import BackendError, opt

#: The client APIs: desktop OpenGL 3.3 core, or OpenGL ES 3 (EGL only).
REQUIRED_GL = 330
REQUIRED_GLES = 300
#: What the float32 colour target needs on OpenGL ES (core ES 3 cannot render to RGBA32F).
GLES_FLOAT_TARGET = "GL_EXT_color_buffer_float"

#: What to install when a backend fails (Debian/Ubuntu package names).
PACKAGES = {
    "egl": "libegl1 libgl1-mesa-dri (Mesa's EGL with llvmpipe) or a GPU driver with EGL",
    "osmesa": "libosmesa6",
    "gles": ("libgles2 libegl1 libegl-mesa0 libgl1-mesa-dri (Mesa's OpenGL ES through EGL) "
             "or a GPU driver with EGL and OpenGL ES 3"),
}

GL_SHADING_LANGUAGE_VERSION = 0x8B8C


@dataclass
class GLContext:
    """A moderngl context plus what made it: the backend name and the loader kept alive."""

    ctx: moderngl.Context
    backend: str
    get_proc: Callable[[str], int]
    loader: Any = field(default=None, repr=False)
    api: str = "gl"  # "gl" (desktop OpenGL) or "gles" (OpenGL ES)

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
    ctx = _init_with_loader(loader)
    if ctx.version_code < REQUIRED_GL:
        ctx.release()
        raise RuntimeError(f"OSMesa gave OpenGL {ctx.version_code}, need {REQUIRED_GL}")
    loader.leave()  # creating it made it current: an EGL context of this process gets its GL back
    return GLContext(ctx=ctx, backend="osmesa", get_proc=loader.load_opengl_function, loader=loader)


def _init_with_loader(loader: Any) -> moderngl.Context:
    """A moderngl context on ``loader``'s current context, leaving moderngl's process-wide default
    as it was: init_context installs the new context there, and two contexts (backends, APIs)
    must be able to live in one process."""
    previous = getattr(moderngl, "_store", None)
    saved = previous.default_context if previous is not None else None
    try:
        moderngl.init_context(loader=loader)
        return moderngl.get_context()
    finally:
        if previous is not None:
            previous.default_context = saved


def _create_gles() -> GLContext:
    """An OpenGL ES 3 context (EGL, surfaceless) handed to moderngl through the ctypes loader."""
    from .gles import GLESLoader

    loader = GLESLoader()
    try:
        try:
            ctx = _init_with_loader(loader)
        except BaseException:
            loader.release()
            raise
        # moderngl reads info and extensions once, from whatever context is current then: read
        # them while this one is.
        ctx.info, ctx.extensions
        # moderngl's set-up enables a desktop-only state on ES, and its info asks for desktop-only
        # limits (GL_INVALID_ENUM, harmless): read the error flag now so that the first error a
        # caller reads is its own.
        ctx.error
        if ctx.version_code < REQUIRED_GLES:
            ctx.release()
            raise RuntimeError(f"EGL gave OpenGL ES {ctx.version_code}, need {REQUIRED_GLES}")
        if GLES_FLOAT_TARGET not in ctx.extensions:
            ctx.release()
            raise RuntimeError(f"{ctx.info['GL_RENDERER']} has no {GLES_FLOAT_TARGET}, which the float32 (RGBA32F) "
                               f"render target needs on OpenGL ES")
    finally:
        loader.leave()  # an EGL desktop context current before gets its GL back
    return GLContext(ctx=ctx, backend="egl", get_proc=loader.load_opengl_function, loader=loader, api="gles")


_FACTORIES: dict[str, Callable[[], GLContext]] = {"egl": _create_egl, "osmesa": _create_osmesa}


def resolve_backend(backend: str | None) -> str:
    """The backend to use: egl or osmesa when named; else PHONGPACK_BACKEND; else ``auto``."""
    name = backend if backend not in (None, "auto") else os.environ.get("PHONGPACK_BACKEND") or "auto"
    if name not in ("auto", *BACKENDS):
        raise BackendError(f"{opt('backend')}: expected auto, egl or osmesa; got {name!r}")
    return name


def resolve_api(api: str | None) -> str:
    """The client API: ``gl`` (None too) or ``gles``; BackendError naming the field otherwise."""
    name = api or "gl"
    if name not in APIS:
        raise BackendError(f"{opt('api')}: expected gl or gles; got {name!r}")
    return name


def create_context(backend: str | None = "auto", api: str | None = "gl") -> GLContext:
    """Create a GL 3.3+ context with ``backend`` (auto: egl, then osmesa), or with ``api="gles"``
    an OpenGL ES 3 context through EGL.

    Raises
    ------
    BackendError
        When no backend works; the message names each attempt, why it failed, and what to install.
    """
    name = resolve_backend(backend)
    if resolve_api(api) == "gles":
        return _create_gles_or_fail(name)
    order = BACKENDS if name == "auto" else (name,)
    failures = []
    for candidate in order:
        try:
            return _FACTORIES[candidate]()
        except Exception as exc:  # any failure of a backend is reported, then the next is tried
            reason = " ".join(str(exc).split()) or type(exc).__name__
            failures.append(f"{candidate}: {reason} (install: {PACKAGES[candidate]})")
    raise BackendError("no OpenGL 3.3 context could be created; tried " + "; ".join(failures))


def _create_gles_or_fail(backend: str) -> GLContext:
    """The OpenGL ES context, or one BackendError with the reason and what to install."""
    if backend == "osmesa":
        raise BackendError(f"{opt('api', 'gles')}: OpenGL ES comes through EGL only; {opt('backend', 'osmesa')} "
                           f"makes desktop OpenGL contexts (use {opt('backend', 'egl')} or auto)")
    try:
        return _create_gles()
    except Exception as exc:  # any failure is reported as one line with the packages that fix it
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise BackendError(f"no OpenGL ES 3 context could be created: {reason} (install: {PACKAGES['gles']})") from None


def probe(backend: str, api: str = "gl") -> tuple[GLContext | None, str]:
    """Try one backend (or, with ``api="gles"``, the OpenGL ES context); return (context or
    None, 'ok' or the reason it failed)."""
    try:
        return create_context(backend, api), "ok"
    except BackendError as exc:
        text = str(exc)
        return None, (text.split("tried ", 1)[-1] if api == "gl" else text.split("created: ", 1)[-1])
