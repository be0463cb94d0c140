"""OpenGL's own fixed-function pipeline (glLight, glMaterial) drawing a frame: the peer of the
``fixed-function`` lighting model.

:func:`render_fixed_function` draws a resolved :class:`~phongpack.model.frame.Frame` the way a
legacy OpenGL 1.x program would: glLightfv / glMaterialfv / glLightModel state, client-side
vertex arrays, GL_SMOOTH shading, in a compatibility-profile context (EGL surfaceless, else
OSMesa). Mesa computes the lighting itself (its fixed-function vertex program), so the picture
is GL's, not ours: the Gouraud variant under ``[lighting] model = "fixed-function"`` must give
the same one (tests/test_fixed_function_parity.py).

GL entry points are taken with ctypes from the context's own loader (eglGetProcAddress or
OSMesaGetProcAddress), not through PyOpenGL: PyOpenGL binds its functions to one platform per
process, chosen by PYOPENGL_PLATFORM at its import, so it could not reach an OSMesa context
from a process where EGL was chosen (pyrender's), and the other way round.

The context is made once per process and never terminated (an EGL display is shared by every
context of the process: eglTerminate would invalidate the renderer's too). Each call makes it
current and hands the calling thread's previous EGL binding back afterwards.
"""

from __future__ import annotations

import ctypes
import functools
from typing import Any, Callable

import numpy as np

from ..errors import BackendError, PhongpackError
from ..model.frame import Frame
from ..model.meshes import LoadedMesh
from ..model.scene import Light, Material
from ..model.textures import Texture
from ..reference.texture import validate

# --- GL enums (GL 1.x-4.x compatibility profile) --------------------------------------------------
GL_NO_ERROR = 0
GL_TRIANGLES = 0x0004
GL_LESS = 0x0201
GL_CW, GL_CCW = 0x0900, 0x0901
GL_CULL_FACE = 0x0B44
GL_LIGHTING = 0x0B50
GL_LIGHT_MODEL_LOCAL_VIEWER, GL_LIGHT_MODEL_TWO_SIDE, GL_LIGHT_MODEL_AMBIENT = 0x0B51, 0x0B52, 0x0B53
GL_COLOR_MATERIAL = 0x0B57
GL_DEPTH_TEST = 0x0B71
GL_NORMALIZE = 0x0BA1
GL_TEXTURE_2D = 0x0DE1
GL_FLOAT, GL_UNSIGNED_INT, GL_UNSIGNED_BYTE = 0x1406, 0x1405, 0x1401
GL_FRONT, GL_BACK, GL_FRONT_AND_BACK = 0x0404, 0x0405, 0x0408
GL_AMBIENT, GL_DIFFUSE, GL_SPECULAR, GL_POSITION = 0x1200, 0x1201, 0x1202, 0x1203
GL_SPOT_DIRECTION, GL_SPOT_EXPONENT, GL_SPOT_CUTOFF = 0x1204, 0x1205, 0x1206
GL_CONSTANT_ATTENUATION, GL_LINEAR_ATTENUATION, GL_QUADRATIC_ATTENUATION = 0x1207, 0x1208, 0x1209
GL_EMISSION, GL_SHININESS, GL_AMBIENT_AND_DIFFUSE = 0x1600, 0x1601, 0x1602
GL_MODELVIEW, GL_PROJECTION = 0x1700, 0x1701
GL_RGBA = 0x1908
GL_SMOOTH = 0x1D01
GL_VERSION = 0x1F02
GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE = 0x2300, 0x2200
GL_LINEAR = 0x2601
GL_TEXTURE_MAG_FILTER, GL_TEXTURE_MIN_FILTER = 0x2800, 0x2801
GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T = 0x2802, 0x2803
GL_REPEAT, GL_CLAMP_TO_EDGE, GL_MIRRORED_REPEAT = 0x2901, 0x812F, 0x8370
GL_LIGHT0 = 0x4000
GL_MAX_LIGHTS = 0x0D31
GL_UNPACK_ALIGNMENT, GL_PACK_ALIGNMENT = 0x0CF5, 0x0D05
GL_LIGHT_MODEL_COLOR_CONTROL = 0x81F8
GL_SINGLE_COLOR, GL_SEPARATE_SPECULAR_COLOR = 0x81F9, 0x81FA
GL_VERTEX_ARRAY, GL_NORMAL_ARRAY, GL_COLOR_ARRAY, GL_TEXTURE_COORD_ARRAY = 0x8074, 0x8075, 0x8076, 0x8078
GL_COMBINE, GL_COMBINE_RGB, GL_COMBINE_ALPHA = 0x8570, 0x8571, 0x8572
GL_MODULATE, GL_REPLACE = 0x2100, 0x1E01
GL_SRC0_RGB, GL_SRC1_RGB, GL_SRC0_ALPHA = 0x8580, 0x8581, 0x8588
GL_OPERAND0_RGB, GL_OPERAND1_RGB, GL_OPERAND0_ALPHA = 0x8590, 0x8591, 0x8598
GL_SRC_COLOR, GL_SRC_ALPHA = 0x0300, 0x0302
GL_PRIMARY_COLOR, GL_CONSTANT = 0x8577, 0x8576
GL_TEXTURE_ENV_COLOR = 0x2201
GL_TEXTURE = 0x1702
GL_CLAMP_VERTEX_COLOR, GL_CLAMP_FRAGMENT_COLOR, GL_CLAMP_READ_COLOR = 0x891A, 0x891B, 0x891C
GL_FALSE = 0
GL_RGBA32F = 0x8814
GL_SRGB8_ALPHA8 = 0x8C43
GL_DEPTH_COMPONENT24 = 0x81A6
GL_FRAMEBUFFER, GL_RENDERBUFFER = 0x8D40, 0x8D41
GL_COLOR_ATTACHMENT0, GL_DEPTH_ATTACHMENT = 0x8CE0, 0x8D00
GL_FRAMEBUFFER_COMPLETE = 0x8CD5
GL_COLOR_BUFFER_BIT, GL_DEPTH_BUFFER_BIT = 0x4000, 0x0100

#: GL's fixed number of lights is at least 8; Mesa's is exactly 8.
FIXED_FUNCTION_LIGHTS = 8

_E, _I, _F, _P, _D = ctypes.c_uint, ctypes.c_int, ctypes.c_float, ctypes.c_void_p, ctypes.c_double
#: The GL entry points used: name -> (return type, argument types).
_SIGNATURES: dict[str, tuple[Any, tuple]] = {
    "glGetError": (_E, ()), "glGetString": (ctypes.c_char_p, (_E,)), "glGetIntegerv": (None, (_E, _P)),
    "glGenFramebuffers": (None, (_I, _P)), "glDeleteFramebuffers": (None, (_I, _P)),
    "glBindFramebuffer": (None, (_E, _E)), "glCheckFramebufferStatus": (_E, (_E,)),
    "glFramebufferRenderbuffer": (None, (_E, _E, _E, _E)),
    "glGenRenderbuffers": (None, (_I, _P)), "glDeleteRenderbuffers": (None, (_I, _P)),
    "glBindRenderbuffer": (None, (_E, _E)), "glRenderbufferStorage": (None, (_E, _E, _I, _I)),
    "glViewport": (None, (_I, _I, _I, _I)), "glClearColor": (None, (_F, _F, _F, _F)),
    "glClearDepth": (None, (_D,)), "glClear": (None, (_E,)),
    "glEnable": (None, (_E,)), "glDisable": (None, (_E,)), "glClampColor": (None, (_E, _E)),
    "glShadeModel": (None, (_E,)), "glDepthFunc": (None, (_E,)), "glFrontFace": (None, (_E,)),
    "glMatrixMode": (None, (_E,)), "glLoadMatrixf": (None, (_P,)),
    "glLightfv": (None, (_E, _E, _P)), "glLightf": (None, (_E, _E, _F)),
    "glLightModelfv": (None, (_E, _P)), "glLightModeli": (None, (_E, _I)),
    "glMaterialfv": (None, (_E, _E, _P)), "glMaterialf": (None, (_E, _E, _F)),
    "glColorMaterial": (None, (_E, _E)),
    "glEnableClientState": (None, (_E,)), "glDisableClientState": (None, (_E,)),
    "glVertexPointer": (None, (_I, _E, _I, _P)), "glNormalPointer": (None, (_E, _I, _P)),
    "glColorPointer": (None, (_I, _E, _I, _P)), "glTexCoordPointer": (None, (_I, _E, _I, _P)),
    "glDrawElements": (None, (_E, _I, _E, _P)),
    "glReadPixels": (None, (_I, _I, _I, _I, _E, _E, _P)), "glPixelStorei": (None, (_E, _I)),
    "glGenTextures": (None, (_I, _P)), "glDeleteTextures": (None, (_I, _P)),
    "glBindTexture": (None, (_E, _E)),
    "glTexImage2D": (None, (_E, _I, _I, _I, _I, _I, _E, _E, _P)),
    "glTexParameteri": (None, (_E, _E, _I)), "glTexEnvi": (None, (_E, _E, _I)),
    "glTexEnvfv": (None, (_E, _E, _P)),
}


class _GL:
    """The entry points of :data:`_SIGNATURES`, loaded through ``get_proc`` (attribute access)."""

    def __init__(self, get_proc: Callable[[str], int]) -> None:
        for name, (restype, argtypes) in _SIGNATURES.items():
            address = get_proc(name)
            if not address:
                raise BackendError(f"fixed-function OpenGL: {name} is not reachable through this GL's loader")
            setattr(self, name, ctypes.CFUNCTYPE(restype, *argtypes)(address))


def _ptr(array: np.ndarray) -> ctypes.c_void_p:
    """The address of a C-contiguous array (kept alive by the caller while GL reads it)."""
    return ctypes.c_void_p(array.ctypes.data)


def _f4(values: Any) -> np.ndarray:
    """(4,) float32 RGBA (alpha 1) or a 4-vector given whole."""
    v = np.asarray(values, dtype=np.float32).ravel()
    return np.ascontiguousarray(np.append(v, 1.0) if v.size == 3 else v, dtype=np.float32)


def _column_major(m: np.ndarray) -> np.ndarray:
    """A row-major (4, 4) matrix as the 16 column-major float32 values glLoadMatrixf reads."""
    return np.ascontiguousarray(np.asarray(m, dtype=np.float64).T, dtype=np.float32)


# --- the compatibility context ---------------------------------------------------------------------

EGL_PLATFORM_SURFACELESS_MESA = 0x31DD
EGL_OPENGL_API = 0x30A2
EGL_DRAW, EGL_READ = 0x3059, 0x305A


class _EglCompat:
    """A desktop-GL compatibility-profile context on Mesa's surfaceless EGL platform (no config,
    no surface: it draws into its own framebuffer objects)."""

    backend = "egl"

    def __init__(self) -> None:
        egl = ctypes.CDLL("libEGL.so.1")
        vp = ctypes.c_void_p
        egl.eglGetProcAddress.restype = vp
        egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
        for name in ("eglGetCurrentDisplay", "eglGetCurrentContext", "eglGetCurrentSurface", "eglCreateContext"):
            getattr(egl, name).restype = vp
        egl.eglGetCurrentSurface.argtypes = [ctypes.c_int]
        egl.eglInitialize.argtypes = [vp, ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_int)]
        egl.eglCreateContext.argtypes = [vp, vp, vp, vp]
        egl.eglMakeCurrent.argtypes = [vp, vp, vp, vp]
        egl.eglMakeCurrent.restype = ctypes.c_uint
        address = egl.eglGetProcAddress(b"eglGetPlatformDisplayEXT")
        if not address:
            raise OSError("EGL has no eglGetPlatformDisplayEXT (EGL_EXT_platform_base)")
        display = ctypes.CFUNCTYPE(vp, ctypes.c_uint, vp, vp)(address)(EGL_PLATFORM_SURFACELESS_MESA, None, None)
        major, minor = ctypes.c_int(), ctypes.c_int()
        if not display or not egl.eglInitialize(display, ctypes.byref(major), ctypes.byref(minor)):
            raise OSError("EGL's surfaceless platform (EGL_MESA_platform_surfaceless) gave no display")
        if not egl.eglBindAPI(EGL_OPENGL_API):
            raise OSError("eglBindAPI(EGL_OPENGL_API) failed")
        # No attributes: EGL's default is a compatibility-profile context (no core profile asked).
        context = egl.eglCreateContext(display, None, None, None)
        if not context:
            raise OSError("eglCreateContext gave no desktop OpenGL context on the surfaceless platform")
        self.egl, self.display, self.context = egl, display, context
        self.get_proc = lambda name: egl.eglGetProcAddress(name.encode()) or 0

    def enter(self) -> tuple:
        """Make this context current; return the thread's previous binding for :meth:`leave`."""
        egl = self.egl
        previous = (egl.eglGetCurrentDisplay(), egl.eglGetCurrentSurface(EGL_DRAW),
                    egl.eglGetCurrentSurface(EGL_READ), egl.eglGetCurrentContext())
        if not egl.eglMakeCurrent(self.display, None, None, self.context):
            raise BackendError("fixed-function OpenGL: eglMakeCurrent failed on the compatibility context")
        return previous

    def leave(self, previous: tuple) -> None:
        """Unbind this context and bind the previous one again (nothing when none was)."""
        self.egl.eglMakeCurrent(self.display, None, None, None)
        display, draw, read, context = previous
        if context:
            self.egl.eglMakeCurrent(display, draw, read, context)


class _OSMesaCompat:
    """A compatibility-profile OSMesa context (OSMesaCreateContextExt makes one by default) on a
    tiny buffer; it draws into its own framebuffer objects."""

    backend = "osmesa"

    def __init__(self) -> None:
        from .osmesa import OSMESA_RGBA, find_library

        lib = find_library()
        vp = ctypes.c_void_p
        lib.OSMesaCreateContextExt.restype = vp
        lib.OSMesaCreateContextExt.argtypes = [ctypes.c_uint, ctypes.c_int, ctypes.c_int, ctypes.c_int, vp]
        lib.OSMesaMakeCurrent.restype = ctypes.c_ubyte
        lib.OSMesaMakeCurrent.argtypes = [vp, vp, ctypes.c_uint, ctypes.c_int, ctypes.c_int]
        lib.OSMesaGetProcAddress.restype = vp
        lib.OSMesaGetProcAddress.argtypes = [ctypes.c_char_p]
        handle = lib.OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, None)
        if not handle:
            raise OSError("OSMesaCreateContextExt returned NULL")
        self.lib, self.handle = lib, handle
        self.buffer = (ctypes.c_ubyte * 64)()
        self.get_proc = lambda name: lib.OSMesaGetProcAddress(name.encode()) or 0

    def enter(self) -> object:
        """Make this context current; return the thread's EGL binding for :meth:`leave`."""
        from .osmesa import _EglBinding

        previous = _EglBinding()
        if not self.lib.OSMesaMakeCurrent(self.handle, self.buffer, GL_UNSIGNED_BYTE, 4, 4):
            raise BackendError("fixed-function OpenGL: OSMesaMakeCurrent failed")
        return previous

    def leave(self, previous: Any) -> None:
        """Give the GL dispatch back to the EGL context current before (OSMesa shares it)."""
        previous.restore()


#: The backends of :func:`fixed_function_context`, in the order "auto" tries them.
FIXED_FUNCTION_BACKENDS = {"egl": _EglCompat, "osmesa": _OSMesaCompat}


@functools.lru_cache(maxsize=None)
def fixed_function_context(backend: str = "auto") -> tuple[Any, _GL]:
    """The process's compatibility context of ``backend`` ("egl", "osmesa", or "auto": EGL
    surfaceless, else OSMesa) and its GL entry points, made once.

    Raises BackendError naming each attempt when none gives a compatibility profile.
    """
    if backend not in ("auto", *FIXED_FUNCTION_BACKENDS):
        raise BackendError(f"backend: expected auto, egl or osmesa; got {backend!r}")
    failures = []
    factories = FIXED_FUNCTION_BACKENDS.values() if backend == "auto" else (FIXED_FUNCTION_BACKENDS[backend],)
    for factory in factories:
        try:
            context = factory()
            previous = context.enter()
            try:
                gl = _GL(context.get_proc)
                version = (gl.glGetString(GL_VERSION) or b"").decode()
                lights = np.zeros(1, dtype=np.int32)
                gl.glGetIntegerv(GL_MAX_LIGHTS, _ptr(lights))
            finally:
                context.leave(previous)
            if "Core" in version or int(lights[0]) < FIXED_FUNCTION_LIGHTS:
                raise OSError(f"{version or 'no GL version'} has no fixed-function lighting")
            return context, gl
        except (OSError, BackendError) as exc:
            failures.append(f"{factory.backend}: {' '.join(str(exc).split())}")
    raise BackendError("no OpenGL compatibility-profile context (fixed-function lighting) could be created; tried "
                       + "; ".join(failures) + " (install: libegl1 libgl1-mesa-dri, or libosmesa6)")


# --- drawing -----------------------------------------------------------------------------------------


def check_fixed_function(loaded: LoadedMesh, frame: Frame) -> None:
    """Refuse, with one PhongpackError naming the field, what OpenGL's fixed function cannot draw
    as the fixed-function model does: not that model, an output stage, more than 8 lights, a smooth
    spot cone, a specular map, and vertex colours where GL_COLOR_MATERIAL cannot stand for them."""
    if not frame.lighting.fixed_function:
        raise PhongpackError(f'lighting.model: OpenGL\'s fixed function draws the "fixed-function" model; '
                             f'the scene has {frame.lighting.model!r}')
    if not frame.output.identity:
        raise PhongpackError("output: OpenGL's fixed function has no output stage (exposure, tone map, "
                             "encoding); remove [output]")
    if len(frame.lights) > FIXED_FUNCTION_LIGHTS:
        raise PhongpackError(f"lights: {len(frame.lights)} lights given; OpenGL's fixed function has "
                             f"{FIXED_FUNCTION_LIGHTS} (GL_MAX_LIGHTS)")
    for i, light in enumerate(frame.lights):
        if light.kind == "spot" and light.spot_outer is not None:
            raise PhongpackError(f"lights[{i}]: a smooth spot cone (spot_inner, spot_outer) has no fixed-function "
                                 f"counterpart; give spot_cutoff and spot_exponent")
    for i, prim in enumerate(loaded.primitives):
        features = loaded.features(i)
        front, back = frame.materials[prim.material], frame.back_material(prim.material)
        where = f"material {front.name!r}" if front.name else "material"
        if features.specular_map:
            raise PhongpackError(f"{where}: a specular map has no fixed-function counterpart (GL modulates "
                                 f"one texture into the primary colour); remove it from the model's material")
        if features.vertex_color:
            # GL_COLOR_MATERIAL(GL_FRONT_AND_BACK, GL_AMBIENT_AND_DIFFUSE) gives ambient and diffuse,
            # front and back, one colour: C * m_diff equals ours (C*m_amb, C*m_diff) only so.
            same = all(np.array_equal(m.ambient, front.diffuse) and np.array_equal(m.diffuse, front.diffuse)
                       for m in (front, back))
            if not same:
                def show(v: np.ndarray) -> list:
                    return np.round(v, 4).tolist()

                got = f"ambient {show(front.ambient)}, diffuse {show(front.diffuse)}"
                if back is not front:
                    got += f", back ambient {show(back.ambient)}, back diffuse {show(back.diffuse)}"
                raise PhongpackError(f"{where}: vertex colours go to GL_COLOR_MATERIAL(GL_AMBIENT_AND_DIFFUSE) only "
                                     f"where ambient equals diffuse (front and back); got {got}")


def _set_light(gl: _GL, index: int, light: Light) -> None:
    """GL_LIGHT<index> from ``light`` (the modelview holds the view matrix, so world values land
    in eye space as GL stores them)."""
    name = GL_LIGHT0 + index
    kind = light.kind
    position = _f4([*(-light.axis), 0.0]) if kind == "directional" else _f4([*light.position, 1.0])
    gl.glLightfv(name, GL_POSITION, _ptr(position))
    for pname, value in ((GL_AMBIENT, light.ambient), (GL_DIFFUSE, light.diffuse), (GL_SPECULAR, light.specular)):
        gl.glLightfv(name, pname, _ptr(_f4(value)))
    c, lin, q = (float(v) for v in light.attenuation)
    gl.glLightf(name, GL_CONSTANT_ATTENUATION, c)
    gl.glLightf(name, GL_LINEAR_ATTENUATION, lin)
    gl.glLightf(name, GL_QUADRATIC_ATTENUATION, q)
    if kind == "spot":
        direction = np.ascontiguousarray(light.axis, dtype=np.float32)
        gl.glLightfv(name, GL_SPOT_DIRECTION, _ptr(direction))
        gl.glLightf(name, GL_SPOT_CUTOFF, float(light.spot_cutoff))
        gl.glLightf(name, GL_SPOT_EXPONENT, float(light.spot_exponent))
    else:  # the context is reused: a spot of an earlier call must not linger
        gl.glLightf(name, GL_SPOT_CUTOFF, 180.0)
        gl.glLightf(name, GL_SPOT_EXPONENT, 0.0)
    gl.glEnable(name)


def _set_material(gl: _GL, face: int, m: Material) -> None:
    """glMaterial of ``face`` from ``m`` (RGBA with alpha 1: the lit colour's alpha is diffuse's)."""
    for pname, value in ((GL_AMBIENT, m.ambient), (GL_DIFFUSE, m.diffuse), (GL_SPECULAR, m.specular),
                         (GL_EMISSION, m.emission)):
        gl.glMaterialfv(face, pname, _ptr(_f4(value)))
    gl.glMaterialf(face, GL_SHININESS, float(m.shininess))


_WRAP = {"repeat": GL_REPEAT, "clamp": GL_CLAMP_TO_EDGE, "mirror": GL_MIRRORED_REPEAT}


def _upload_texture(gl: _GL, texture: Texture) -> int:
    """A GL_SRGB8_ALPHA8 texture of ``texture`` filtered as the renderer's (GL_LINEAR both ways, no
    mipmaps, the Texture's wraps, t = 0 the image's bottom row); bound to GL_TEXTURE_2D."""
    validate(texture)
    width, height = texture.size
    data = np.ascontiguousarray(texture.pixels[::-1])
    name = np.zeros(1, dtype=np.uint32)
    gl.glGenTextures(1, _ptr(name))
    gl.glBindTexture(GL_TEXTURE_2D, int(name[0]))
    gl.glPixelStorei(GL_UNPACK_ALIGNMENT, 1)
    gl.glTexImage2D(GL_TEXTURE_2D, 0, GL_SRGB8_ALPHA8, width, height, 0, GL_RGBA, GL_UNSIGNED_BYTE, _ptr(data))
    gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR)
    gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR)
    gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, _WRAP.get(texture.wrap_s, GL_REPEAT))
    gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, _WRAP.get(texture.wrap_t, GL_REPEAT))
    return int(name[0])


def _texture_env(gl: _GL) -> None:
    """GL_MODULATE of the primary colour by the texture for RGB; alpha the constant 1 (the
    interpolated primary alpha comes out a rounding below 1), so the read-back alpha is coverage
    as the renderer's is (a map's alpha is not drawn)."""
    gl.glTexEnvfv(GL_TEXTURE_ENV, GL_TEXTURE_ENV_COLOR, _ptr(_f4([0.0, 0.0, 0.0, 1.0])))
    for pname, value in ((GL_TEXTURE_ENV_MODE, GL_COMBINE), (GL_COMBINE_RGB, GL_MODULATE),
                         (GL_SRC0_RGB, GL_TEXTURE), (GL_OPERAND0_RGB, GL_SRC_COLOR),
                         (GL_SRC1_RGB, GL_PRIMARY_COLOR), (GL_OPERAND1_RGB, GL_SRC_COLOR),
                         (GL_COMBINE_ALPHA, GL_REPLACE), (GL_SRC0_ALPHA, GL_CONSTANT),
                         (GL_OPERAND0_ALPHA, GL_SRC_ALPHA)):
        gl.glTexEnvi(GL_TEXTURE_ENV, pname, value)


def _check_error(gl: _GL, what: str) -> None:
    """Raise when GL flagged an error (a bug here, not the user's input)."""
    error = gl.glGetError()
    if error != GL_NO_ERROR:
        raise RuntimeError(f"fixed-function OpenGL: GL error 0x{error:04X} after {what}")


def render_fixed_function(loaded: LoadedMesh, frame: Frame, backend: str = "auto") -> np.ndarray:
    """Draw ``frame`` with OpenGL's fixed-function lighting (Mesa's own glLight pipeline), in the
    compatibility context of ``backend`` (:func:`fixed_function_context`).

    The state a legacy program sets: glLight per light (positions and spot directions given while
    the modelview holds the view matrix, so world values come out right), glLightModel ambient,
    local viewer and two-side, glMaterial front and back per primitive, GL_NORMALIZE, GL_SMOOTH,
    depth test GL_LESS, no culling, counter-clockwise front faces (clockwise for a primitive
    whose model matrix mirrors), vertex colours through GL_COLOR_MATERIAL, a diffuse map through
    GL_MODULATE with GL_SEPARATE_SPECULAR_COLOR. Vertex colours are clamped as GL clamps them;
    the float32 target and its read-back are not.

    Returns
    -------
    (H, W, 4) float32
        Linear RGB, alpha 1 where a surface covers the pixel centre and 0 on the background, row
        0 at the top: the layout of :meth:`phongpack.gl.renderer.Renderer.render`.

    Raises
    ------
    PhongpackError
        What :func:`check_fixed_function` refuses.
    BackendError
        When no compatibility-profile context can be made.
    """
    check_fixed_function(loaded, frame)
    context, gl = fixed_function_context(backend)
    width, height = frame.width, frame.height
    arrays = {"positions": np.ascontiguousarray(loaded.positions, dtype=np.float32),
              "normals": np.ascontiguousarray(loaded.normals, dtype=np.float32),
              "texcoords": np.ascontiguousarray(loaded.texcoords, dtype=np.float32),
              "faces": np.ascontiguousarray(loaded.faces, dtype=np.uint32)}
    previous = context.enter()
    fbo, rbs, textures = np.zeros(1, dtype=np.uint32), np.zeros(2, dtype=np.uint32), []
    try:
        gl.glGetError()  # whatever an earlier user left flagged is not ours
        _make_target(gl, fbo, rbs, width, height)
        bg = [float(c) for c in frame.background]
        gl.glClearColor(bg[0], bg[1], bg[2], 0.0)
        gl.glClearDepth(1.0)
        gl.glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT)
        _set_lighting(gl, frame)
        gl.glEnableClientState(GL_VERTEX_ARRAY)
        gl.glEnableClientState(GL_NORMAL_ARRAY)
        gl.glVertexPointer(3, GL_FLOAT, 0, _ptr(arrays["positions"]))
        gl.glNormalPointer(GL_FLOAT, 0, _ptr(arrays["normals"]))
        for i in range(len(loaded.primitives)):
            _draw_primitive(gl, loaded, frame, i, arrays, textures)
        for state in (GL_VERTEX_ARRAY, GL_NORMAL_ARRAY, GL_COLOR_ARRAY, GL_TEXTURE_COORD_ARRAY):
            gl.glDisableClientState(state)
        gl.glDisable(GL_TEXTURE_2D)
        gl.glDisable(GL_COLOR_MATERIAL)
        image = np.empty((height, width, 4), dtype=np.float32)
        gl.glPixelStorei(GL_PACK_ALIGNMENT, 1)
        gl.glReadPixels(0, 0, width, height, GL_RGBA, GL_FLOAT, _ptr(image))
        _check_error(gl, "reading the image back")
    finally:
        gl.glBindFramebuffer(GL_FRAMEBUFFER, 0)
        if textures:
            names = np.asarray(textures, dtype=np.uint32)
            gl.glDeleteTextures(len(names), _ptr(names))
        gl.glDeleteRenderbuffers(2, _ptr(rbs))
        gl.glDeleteFramebuffers(1, _ptr(fbo))
        context.leave(previous)
    # GL's alpha is the lit colour's (the diffuse alpha 1, interpolated: a rounding below 1 in
    # places); what the renderer's alpha says is coverage.
    image[..., 3] = image[..., 3] > 0.0
    return np.ascontiguousarray(image[::-1])


def _make_target(gl: _GL, fbo: np.ndarray, rbs: np.ndarray, width: int, height: int) -> None:
    """A float32 RGBA + 24-bit depth framebuffer in ``fbo`` (1,) with renderbuffers ``rbs`` (2,),
    bound, with the viewport over it and colour clamping off."""
    gl.glGenFramebuffers(1, _ptr(fbo))
    gl.glGenRenderbuffers(2, _ptr(rbs))
    gl.glBindFramebuffer(GL_FRAMEBUFFER, int(fbo[0]))
    for rb, fmt, attachment in ((rbs[0], GL_RGBA32F, GL_COLOR_ATTACHMENT0),
                                (rbs[1], GL_DEPTH_COMPONENT24, GL_DEPTH_ATTACHMENT)):
        gl.glBindRenderbuffer(GL_RENDERBUFFER, int(rb))
        gl.glRenderbufferStorage(GL_RENDERBUFFER, fmt, width, height)
        gl.glFramebufferRenderbuffer(GL_FRAMEBUFFER, attachment, GL_RENDERBUFFER, int(rb))
    if gl.glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE:
        raise BackendError(f"fixed-function OpenGL: a {width}x{height} RGBA32F framebuffer is not complete here")
    gl.glViewport(0, 0, width, height)
    # Unclamped float colour out of the fragment stage and the read-back; vertex colours
    # keep GL's default clamp (GL_CLAMP_VERTEX_COLOR true), part of the equation.
    gl.glClampColor(GL_CLAMP_FRAGMENT_COLOR, GL_FALSE)
    gl.glClampColor(GL_CLAMP_READ_COLOR, GL_FALSE)


def _set_lighting(gl: _GL, frame: Frame) -> None:
    """The frame's depth test, shading and light state: matrices, glLight per light (set while
    the modelview holds the view matrix), the rest disabled, glLightModel."""
    gl.glEnable(GL_DEPTH_TEST)
    gl.glDepthFunc(GL_LESS)
    gl.glDisable(GL_CULL_FACE)
    gl.glShadeModel(GL_SMOOTH)
    gl.glEnable(GL_NORMALIZE)
    gl.glEnable(GL_LIGHTING)
    gl.glMatrixMode(GL_PROJECTION)
    gl.glLoadMatrixf(_ptr(_column_major(frame.projection)))
    gl.glMatrixMode(GL_MODELVIEW)
    gl.glLoadMatrixf(_ptr(_column_major(frame.view)))
    for i in range(FIXED_FUNCTION_LIGHTS):
        if i < len(frame.lights):
            _set_light(gl, i, frame.lights[i])
        else:
            gl.glDisable(GL_LIGHT0 + i)
    lighting = frame.lighting
    gl.glLightModelfv(GL_LIGHT_MODEL_AMBIENT, _ptr(_f4(lighting.ambient)))
    gl.glLightModeli(GL_LIGHT_MODEL_LOCAL_VIEWER, int(bool(lighting.local_viewer)))
    gl.glLightModeli(GL_LIGHT_MODEL_TWO_SIDE, int(bool(lighting.two_sided)))
    _check_error(gl, "the light state")


def _draw_primitive(gl: _GL, loaded: LoadedMesh, frame: Frame, i: int, arrays: dict[str, np.ndarray],
                    textures: list[int]) -> None:
    """Primitive ``i``: its modelview and winding, glMaterial front and back, its vertex colours
    through GL_COLOR_MATERIAL and its diffuse map through GL_MODULATE (the texture's name is
    appended to ``textures``, for the caller to delete), then glDrawElements."""
    prim = loaded.primitives[i]
    features = loaded.features(i)
    front = frame.materials[prim.material]
    gl.glMatrixMode(GL_MODELVIEW)
    gl.glLoadMatrixf(_ptr(_column_major(frame.view @ frame.primitive_model(i))))
    gl.glFrontFace(GL_CW if np.linalg.det(frame.primitive_model(i)[:3, :3]) < 0 else GL_CCW)
    gl.glDisable(GL_COLOR_MATERIAL)
    if frame.lighting.two_sided:
        _set_material(gl, GL_FRONT, front)
        _set_material(gl, GL_BACK, frame.back_material(prim.material))
    else:
        _set_material(gl, GL_FRONT_AND_BACK, front)
    colors = None
    if features.vertex_color:
        colors = np.ascontiguousarray(loaded.colors * front.diffuse, dtype=np.float32)
        gl.glColorMaterial(GL_FRONT_AND_BACK, GL_AMBIENT_AND_DIFFUSE)
        gl.glEnable(GL_COLOR_MATERIAL)
        gl.glEnableClientState(GL_COLOR_ARRAY)
        gl.glColorPointer(3, GL_FLOAT, 0, _ptr(colors))
    else:
        gl.glDisableClientState(GL_COLOR_ARRAY)
    # GL's separate specular colour where a texture is on, else one colour clamped once
    # (an emission map is no GL texture: the fixed-function model ignores it).
    gl.glLightModeli(GL_LIGHT_MODEL_COLOR_CONTROL, GL_SEPARATE_SPECULAR_COLOR if features.diffuse_map else GL_SINGLE_COLOR)
    if features.diffuse_map:
        textures.append(_upload_texture(gl, front.diffuse_map))
        _texture_env(gl)
        gl.glEnable(GL_TEXTURE_2D)
        gl.glEnableClientState(GL_TEXTURE_COORD_ARRAY)
        gl.glTexCoordPointer(2, GL_FLOAT, 0, _ptr(arrays["texcoords"]))
    else:
        gl.glDisable(GL_TEXTURE_2D)
        gl.glDisableClientState(GL_TEXTURE_COORD_ARRAY)
    block = arrays["faces"][prim.face_start:prim.face_stop]
    gl.glDrawElements(GL_TRIANGLES, 3 * prim.face_count, GL_UNSIGNED_INT, _ptr(block))
    _check_error(gl, f"drawing primitive {i}")
    del colors  # GL has read the client arrays once glDrawElements returned
