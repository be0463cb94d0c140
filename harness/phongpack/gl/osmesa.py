"""A ctypes loader for Mesa's off-screen OSMesa library, for ``moderngl.init_context``.

OSMesa renders with Mesa's software rasteriser into a buffer in memory, with no display and
no EGL. Mesa removed it in its newest releases (EGL surfaceless replaces it), so it is the path
for older systems; :func:`find_library` fails with a clear reason where libOSMesa is absent.
"""

from __future__ import annotations

import ctypes
import functools
import ctypes.util
import os

from .libload import load_first

# From GL/osmesa.h.
OSMESA_RGBA = 0x1908
OSMESA_FORMAT = 0x22
OSMESA_DEPTH_BITS = 0x30
OSMESA_STENCIL_BITS = 0x31
OSMESA_ACCUM_BITS = 0x32
OSMESA_PROFILE = 0x33
OSMESA_CORE_PROFILE = 0x34
OSMESA_CONTEXT_MAJOR_VERSION = 0x36
OSMESA_CONTEXT_MINOR_VERSION = 0x37
GL_UNSIGNED_BYTE = 0x1401

_CANDIDATES = ("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so")


def find_library() -> ctypes.CDLL:
    """Load libOSMesa (PHONGPACK_OSMESA_LIBRARY overrides the search); OSError when none loads."""
    override = os.environ.get("PHONGPACK_OSMESA_LIBRARY")
    if override:
        names = [override]  # exactly this library: how a user (or a test) picks one
    else:
        found = ctypes.util.find_library("OSMesa")
        names = list(_CANDIDATES) + ([found] if found else [])
    return load_first(names, "libOSMesa")


EGL_DRAW, EGL_READ = 0x3059, 0x305A


@functools.lru_cache(maxsize=1)
def _libegl() -> "ctypes.CDLL | None":
    """libEGL with the few entry points _EglBinding calls typed, loaded once; None without EGL."""
    try:
        egl = ctypes.CDLL("libEGL.so.1")
    except OSError:
        return None
    for name in ("eglGetCurrentDisplay", "eglGetCurrentContext", "eglGetCurrentSurface"):
        getattr(egl, name).restype = ctypes.c_void_p
    egl.eglGetCurrentSurface.argtypes = [ctypes.c_int]
    egl.eglMakeCurrent.argtypes = [ctypes.c_void_p] * 4
    egl.eglMakeCurrent.restype = ctypes.c_uint
    return egl


class _EglBinding:
    """The calling thread's current EGL context, saved on entering OSMesa and bound again on leaving.

    OSMesa and Mesa's EGL share one GL dispatch: making an OSMesa context current re-points it
    without EGL knowing, and EGL then skips binding a context it believes is still current, so
    the next "EGL" GL call would land in the OSMesa context. Unbinding and binding again makes
    EGL re-point the dispatch.
    """

    def __init__(self) -> None:
        egl = _libegl()
        if egl is None:
            self.context = None
            return
        self.egl = egl
        self.context = egl.eglGetCurrentContext()
        self.display = egl.eglGetCurrentDisplay()
        self.surfaces = (egl.eglGetCurrentSurface(EGL_DRAW), egl.eglGetCurrentSurface(EGL_READ))

    def restore(self) -> None:
        """Bind the saved EGL context again (nothing when none was current)."""
        if not self.context:
            return
        self.egl.eglMakeCurrent(self.display, None, None, None)
        self.egl.eglMakeCurrent(self.display, *self.surfaces, self.context)


class OSMesaLoader:
    """An OSMesa 3.3 core context made current on a tiny buffer; moderngl loads GL through it.

    moderngl calls ``load_opengl_function`` for every GL entry point, ``__enter__``/``__exit__``
    around ``with ctx:`` and ``release`` on ``ctx.release()``. The harness renders into its own
    framebuffer objects, so the 4x4 default buffer is never read.
    """

    def __init__(self, major: int = 3, minor: int = 3) -> None:
        lib = find_library()
        lib.OSMesaCreateContextAttribs.restype = ctypes.c_void_p
        lib.OSMesaCreateContextAttribs.argtypes = [ctypes.POINTER(ctypes.c_int), ctypes.c_void_p]
        lib.OSMesaMakeCurrent.restype = ctypes.c_ubyte
        lib.OSMesaMakeCurrent.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_uint, ctypes.c_int, ctypes.c_int]
        lib.OSMesaGetProcAddress.restype = ctypes.c_void_p
        lib.OSMesaGetProcAddress.argtypes = [ctypes.c_char_p]
        lib.OSMesaDestroyContext.argtypes = [ctypes.c_void_p]
        attribs = (ctypes.c_int * 13)(
            OSMESA_FORMAT, OSMESA_RGBA,
            OSMESA_DEPTH_BITS, 24,
            OSMESA_STENCIL_BITS, 0,
            OSMESA_PROFILE, OSMESA_CORE_PROFILE,
            OSMESA_CONTEXT_MAJOR_VERSION, major,
            OSMESA_CONTEXT_MINOR_VERSION, minor,
            0,
        )
        handle = lib.OSMesaCreateContextAttribs(attribs, None)
        if not handle:
            raise OSError(f"OSMesaCreateContextAttribs returned NULL (no {major}.{minor} core profile)")
        self._lib = lib
        self._handle = handle
        self._size = 4
        self._buffer = (ctypes.c_ubyte * (self._size * self._size * 4))()
        self._egl = _EglBinding()
        self.make_current()

    def make_current(self) -> None:
        """Bind this context to the calling thread."""
        ok = self._lib.OSMesaMakeCurrent(self._handle, self._buffer, GL_UNSIGNED_BYTE, self._size, self._size)
        if not ok:
            raise OSError("OSMesaMakeCurrent failed")

    def load_opengl_function(self, name: str) -> int:
        """Address of GL entry point ``name`` (0 when OSMesa lacks it)."""
        return self._lib.OSMesaGetProcAddress(name.encode("ascii")) or 0

    def __enter__(self) -> None:
        self._egl = _EglBinding()
        self.make_current()

    def __exit__(self, *args: object) -> None:
        self.leave()

    def leave(self) -> None:
        """Give the GL dispatch back to the EGL context that was current before OSMesa's."""
        self._egl.restore()

    def release(self) -> None:
        """Destroy the OSMesa context."""
        if self._handle:
            self._lib.OSMesaDestroyContext(self._handle)
            self._handle = None
