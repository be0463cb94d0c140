"""Colour maps on the GPU: the GL twin of :mod:`phongpack.reference.texture`.

:func:`upload` gives a :class:`~phongpack.model.textures.Texture` to GL exactly as the oracle's
sampler assumes it: internal format GL_SRGB8_ALPHA8 (GL decodes texels to linear before it
filters), GL_LINEAR minification and magnification, no mipmaps, GL's first row the image's
bottom row, and the Texture's wrap modes. moderngl's ``repeat_x``/``repeat_y`` only choose
between GL_REPEAT and GL_CLAMP_TO_EDGE, so GL_MIRRORED_REPEAT is set with one glTexParameteri
call through the context's own GL loader (no extra dependency).

Every function here wants the context current (``with ctx:``), as the renderer's do; the caller
owns and releases what :func:`upload` returns.
"""

from __future__ import annotations

import ctypes
from typing import Callable

import moderngl
import numpy as np

from ..errors import MeshError
from ..libprivate import moderngl_released
from ..model.textures import Texture
from ..reference.texture import validate

GL_SRGB8_ALPHA8 = 0x8C43
GL_TEXTURE_2D = 0x0DE1
GL_TEXTURE_WRAP_S = 0x2802
GL_TEXTURE_WRAP_T = 0x2803
GL_MIRRORED_REPEAT = 0x8370

#: Attribute on a moderngl.Context holding its white texture: the cache lives exactly as long as
#: the context (a module-level map would keep every context alive through the texture's .ctx).
_WHITE_ATTR = "_phongpack_white"


def _tex_parameteri(ctx: moderngl.Context) -> Callable[[int, int, int], None]:
    """glTexParameteri of ``ctx``, from the loader moderngl itself loads GL through (EGL or OSMesa).

    moderngl 5 keeps that loader privately (glcontext's, or our OSMesaLoader: libprivate.moderngl_loader);
    taking the entry point from it, not from a library of our choosing, keeps the call in the
    context's own GL dispatch.
    """
    from ..libprivate import moderngl_loader

    loader = moderngl_loader(ctx)
    address = loader.load_opengl_function("glTexParameteri") if hasattr(loader, "load_opengl_function") else 0
    if not address:
        raise RuntimeError("glTexParameteri is not reachable through this moderngl context's loader; "
                           "GL_MIRRORED_REPEAT cannot be set")
    return ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.c_uint, ctypes.c_int)(address)


def _mirror(ctx: moderngl.Context, texture: moderngl.Texture, parameters: list[int]) -> None:
    """Set GL_MIRRORED_REPEAT on ``parameters`` (GL_TEXTURE_WRAP_S/T) of ``texture``.

    Bound on moderngl's own scratch unit, where moderngl binds a texture to change its state,
    so no unit a program samples from is disturbed.
    """
    set_parameter = _tex_parameteri(ctx)
    texture.use(location=ctx.default_texture_unit)
    for parameter in parameters:
        set_parameter(GL_TEXTURE_2D, parameter, GL_MIRRORED_REPEAT)


def upload(ctx: moderngl.Context, texture: Texture) -> moderngl.Texture:
    """The GL texture the oracle's sampler models: GL_SRGB8_ALPHA8, (LINEAR, LINEAR), no mipmaps.

    ``texture.pixels`` (H, W, 4) uint8 (row 0 the image's top row) is uploaded with its rows
    flipped, so texture coordinate t = 0 is the image's bottom row; wrap_s/wrap_t set
    GL_TEXTURE_WRAP_S/T to GL_REPEAT, GL_CLAMP_TO_EDGE or GL_MIRRORED_REPEAT.

    Raises
    ------
    MeshError
        When the texture is larger than this context's GL_MAX_TEXTURE_SIZE (the message names
        its source and both sizes).
    ValueError
        When the pixels are not (H, W, 4) uint8 or a wrap mode is unknown.
    """
    validate(texture)
    width, height = texture.size
    limit = int(ctx.info["GL_MAX_TEXTURE_SIZE"])
    if max(width, height) > limit:
        raise MeshError(f"{texture.source or 'texture'}: a {width}x{height} texture is larger than this "
                        f"OpenGL's GL_MAX_TEXTURE_SIZE ({limit})")
    # GL's first row is t = 0; the image's first row is its top.
    data = np.ascontiguousarray(texture.pixels[::-1])
    gl_texture = ctx.texture((width, height), 4, data, internal_format=GL_SRGB8_ALPHA8)
    gl_texture.filter = (moderngl.LINEAR, moderngl.LINEAR)
    gl_texture.repeat_x = texture.wrap_s == "repeat"
    gl_texture.repeat_y = texture.wrap_t == "repeat"
    mirrored = [parameter for parameter, mode in ((GL_TEXTURE_WRAP_S, texture.wrap_s), (GL_TEXTURE_WRAP_T, texture.wrap_t))
                if mode == "mirror"]
    if mirrored:
        try:
            _mirror(ctx, gl_texture, mirrored)
        except BaseException:
            gl_texture.release()
            raise
    return gl_texture


def white(ctx: moderngl.Context) -> moderngl.Texture:
    """A 1x1 white GL_SRGB8_ALPHA8 texture for a sampler the material has no map for.

    The context owns it: one per context, released with the context (one released by mistake
    is made again on the next call).
    """
    cached = getattr(ctx, _WHITE_ATTR, None)
    if cached is not None and not moderngl_released(cached):
        return cached
    made = upload(ctx, Texture(np.full((1, 1, 4), 255, dtype=np.uint8), source="white"))
    setattr(ctx, _WHITE_ATTR, made)
    return made
