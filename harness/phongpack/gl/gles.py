"""An OpenGL ES 3 context with no display (EGL's first device, else Mesa's surfaceless platform), for ``moderngl.init_context``.

glcontext's EGL backend binds the desktop OpenGL API only, so the ES context is made here with
ctypes: ``eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA)``, ``eglBindAPI(EGL_OPENGL_ES_API)``
and a 3.0 context with no config (EGL_KHR_no_config_context; Mesa then gives its newest ES,
3.2 on llvmpipe). GL entry points come from libGLESv2 (PHONGPACK_GLES_LIBRARY overrides which
one is loaded), extensions' from ``eglGetProcAddress``.

EGL keeps one current context per thread whatever its API, so entering this context saves
the thread's current EGL context (a desktop one of glcontext, say) and leaving binds it again:
a desktop and an ES renderer can take turns in one process.
"""

from __future__ import annotations

import ctypes
import functools
import os

from .libload import load_first

EGL_PLATFORM_SURFACELESS_MESA = 0x31DD
EGL_PLATFORM_DEVICE_EXT = 0x313F
EGL_OPENGL_ES_API = 0x30A0
EGL_CLIENT_APIS = 0x308D
EGL_EXTENSIONS = 0x3055
EGL_NONE = 0x3038
EGL_CONTEXT_MAJOR_VERSION = 0x3098
EGL_CONTEXT_MINOR_VERSION = 0x30FB
EGL_RENDERABLE_TYPE = 0x3040
EGL_OPENGL_ES3_BIT = 0x40
EGL_DRAW, EGL_READ = 0x3059, 0x305A
EGL_SUCCESS = 0x3000

#: The libGLESv2 names tried in order when PHONGPACK_GLES_LIBRARY is unset.
_CANDIDATES = ("libGLESv2.so.2", "libGLESv2.so")

_V = ctypes.c_void_p

#: Desktop entry points moderngl calls whose ES form takes floats: name -> (ES name, arguments).
_FLOAT_TWINS = {"glClearDepth": ("glClearDepthf", 1), "glDepthRange": ("glDepthRangef", 2)}
#: Desktop-only state moderngl sets that ES has fixed the way the harness wants, so the call is
#: dropped: glClampColor(GL_CLAMP_READ_COLOR, GL_FALSE) before each read-back (ES never clamps a
#: float read) and glPrimitiveRestartIndex at start-up (ES's restart index is fixed). Name ->
#: argument count (GLenum/GLuint each).
_NO_OPS = {"glClampColor": 2, "glPrimitiveRestartIndex": 1}


def find_library() -> ctypes.CDLL:
    """Load libGLESv2 (PHONGPACK_GLES_LIBRARY overrides the search); OSError when none loads."""
    override = os.environ.get("PHONGPACK_GLES_LIBRARY")
    names = [override] if override else list(_CANDIDATES)  # an override is exactly this library
    return load_first(names, "libGLESv2")


@functools.lru_cache(maxsize=1)
def _libegl() -> ctypes.CDLL:
    """libEGL with the entry points used here typed, loaded once; OSError without it."""
    egl = ctypes.CDLL("libEGL.so.1")
    for name in ("eglGetCurrentDisplay", "eglGetCurrentContext", "eglGetCurrentSurface", "eglGetProcAddress",
                 "eglCreateContext"):
        getattr(egl, name).restype = _V
    egl.eglGetCurrentSurface.argtypes = [ctypes.c_int]
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    egl.eglInitialize.argtypes = [_V, _V, _V]
    egl.eglQueryString.restype = ctypes.c_char_p
    egl.eglQueryString.argtypes = [_V, ctypes.c_int]
    egl.eglChooseConfig.argtypes = [_V, _V, ctypes.POINTER(_V), ctypes.c_int, ctypes.POINTER(ctypes.c_int)]
    egl.eglCreateContext.argtypes = [_V] * 4
    egl.eglMakeCurrent.argtypes = [_V] * 4
    egl.eglDestroyContext.argtypes = [_V, _V]
    egl.eglBindAPI.argtypes = [ctypes.c_uint]
    egl.eglQueryAPI.restype = ctypes.c_uint
    egl.eglGetError.restype = ctypes.c_int
    return egl


class GLESLoader:
    """An OpenGL ES 3 context on an EGL display with no window system; moderngl loads GL through it.

    moderngl calls ``load_opengl_function`` for every GL entry point, ``__enter__``/``__exit__``
    around ``with ctx:`` and ``release`` on ``ctx.release()``. There is no surface: the harness
    draws into its own framebuffer objects. Creating it leaves the context current (moderngl
    initialises on it next); :meth:`leave` hands the thread back to the context current before.
    """

    def __init__(self, major: int = 3, minor: int = 0) -> None:
        self._gles = find_library()
        self._shims: list = []
        try:
            egl = _libegl()
        except OSError as exc:
            raise OSError(f"libEGL not found ({exc})") from None
        self._egl = egl
        display = self._display_for(egl)
        apis = (egl.eglQueryString(display, EGL_CLIENT_APIS) or b"").decode()
        if "OpenGL_ES" not in apis.split():
            raise OSError(f"this EGL offers no OpenGL ES (client APIs: {apis.strip() or 'none'})")
        # The display is never terminated: EGL keeps one per platform and device, and the
        # desktop context of this process may be on the same one.
        self._display = display
        self._handle = self._create(display, major, minor)
        self._saved: tuple = ()
        try:
            self.__enter__()
        except BaseException:
            egl.eglDestroyContext(display, self._handle)
            raise

    @staticmethod
    def _display_for(egl: ctypes.CDLL) -> int:
        """An initialised EGL display with no window system: EGL's first device (what moderngl's
        desktop EGL context takes, so both APIs run on the same GPU), else Mesa's surfaceless
        platform (which NVIDIA's EGL lacks, Mesa's has)."""
        address = egl.eglGetProcAddress(b"eglGetPlatformDisplayEXT")
        if not address:
            raise OSError("libEGL has no eglGetPlatformDisplayEXT (EGL_EXT_platform_base)")
        get_display = ctypes.CFUNCTYPE(_V, ctypes.c_uint, _V, _V)(address)
        query = egl.eglGetProcAddress(b"eglQueryDevicesEXT")
        if query:
            devices, count = (_V * 1)(), ctypes.c_int(0)
            if ctypes.CFUNCTYPE(ctypes.c_uint, ctypes.c_int, _V, ctypes.POINTER(ctypes.c_int))(query)(
                    1, devices, ctypes.byref(count)) and count.value:
                display = get_display(EGL_PLATFORM_DEVICE_EXT, devices[0], None)
                if display and egl.eglInitialize(display, None, None):
                    return display
        display = get_display(EGL_PLATFORM_SURFACELESS_MESA, None, None)
        if not display or not egl.eglInitialize(display, None, None):
            raise OSError(f"EGL gave no display: no device (EGL_EXT_device_enumeration) and no surfaceless "
                          f"platform (EGL_MESA_platform_surfaceless) (EGL error 0x{egl.eglGetError():04X})")
        return display

    def _create(self, display: int, major: int, minor: int) -> int:
        """An ES ``major.minor`` context: with no config where EGL allows it, else an ES3 one."""
        egl = self._egl
        config = _V(None)
        extensions = (egl.eglQueryString(display, EGL_EXTENSIONS) or b"").split()
        if b"EGL_KHR_no_config_context" not in extensions and b"EGL_MESA_configless_context" not in extensions:
            count = ctypes.c_int(0)
            wanted = (ctypes.c_int * 3)(EGL_RENDERABLE_TYPE, EGL_OPENGL_ES3_BIT, EGL_NONE)
            if not egl.eglChooseConfig(display, wanted, ctypes.byref(config), 1, ctypes.byref(count)) or not count.value:
                raise OSError("EGL has no config that renders OpenGL ES 3")
        attributes = (ctypes.c_int * 5)(EGL_CONTEXT_MAJOR_VERSION, major, EGL_CONTEXT_MINOR_VERSION, minor, EGL_NONE)
        previous = egl.eglQueryAPI()
        egl.eglBindAPI(EGL_OPENGL_ES_API)
        try:
            handle = egl.eglCreateContext(display, config, None, attributes)
        finally:
            egl.eglBindAPI(previous)  # the thread's API is glcontext's business too: put it back
        if not handle:
            raise OSError(f"eglCreateContext gave no OpenGL ES {major}.{minor} context "
                          f"(EGL error 0x{egl.eglGetError():04X})")
        return handle

    def load_opengl_function(self, name: str) -> int:
        """Address of GL entry point ``name``: libGLESv2's export, an ES stand-in for a desktop
        call with a float twin, else eglGetProcAddress (0: none)."""
        try:
            return ctypes.cast(getattr(self._gles, name), _V).value or 0
        except AttributeError:
            pass
        if name in _FLOAT_TWINS:
            return self._float_twin(name)
        if name in _NO_OPS:
            # Without this the name resolves to a dispatch stub that raises GL_INVALID_OPERATION.
            shim = ctypes.CFUNCTYPE(None, *[ctypes.c_uint] * _NO_OPS[name])(lambda *args: None)
            self._shims.append(shim)
            return ctypes.cast(shim, _V).value or 0
        return self._egl.eglGetProcAddress(name.encode("ascii")) or 0

    def _float_twin(self, name: str) -> int:
        """A C function for desktop ``name`` (GLdouble arguments) that calls its ES twin.

        moderngl clears depth with glClearDepth, which ES lacks (it has glClearDepthf): the
        desktop name would resolve to a dispatch stub that does nothing but raise
        GL_INVALID_OPERATION, and the depth clear value would never be set.
        """
        twin_name, arity = _FLOAT_TWINS[name]
        twin = ctypes.CFUNCTYPE(None, *[ctypes.c_float] * arity)(ctypes.cast(getattr(self._gles, twin_name), _V).value)
        shim = ctypes.CFUNCTYPE(None, *[ctypes.c_double] * arity)(lambda *values: twin(*values))
        self._shims.append((twin, shim))  # the loader keeps both alive as long as GL may call them
        return ctypes.cast(shim, _V).value or 0

    def __enter__(self) -> None:
        egl = self._egl
        self._saved = (egl.eglGetCurrentDisplay(), egl.eglGetCurrentSurface(EGL_DRAW),
                       egl.eglGetCurrentSurface(EGL_READ), egl.eglGetCurrentContext())
        if not egl.eglMakeCurrent(self._display, None, None, self._handle):
            raise OSError(f"eglMakeCurrent failed for the OpenGL ES context (EGL error 0x{egl.eglGetError():04X})")

    def __exit__(self, *args: object) -> None:
        self.leave()

    def leave(self) -> None:
        """Bind the context that was current before entering again (or none, when none was)."""
        display, draw, read, context = self._saved or (None, None, None, None)
        self._saved = ()
        if context and context != self._handle:
            self._egl.eglMakeCurrent(display, draw, read, context)
        elif not context:
            self._egl.eglMakeCurrent(self._display, None, None, None)

    def release(self) -> None:
        """Destroy the ES context (EGL frees it once no thread has it current)."""
        if self._handle:
            if self._egl.eglGetCurrentContext() == self._handle:
                self._egl.eglMakeCurrent(self._display, None, None, None)
            self._egl.eglDestroyContext(self._display, self._handle)
            self._handle = None
