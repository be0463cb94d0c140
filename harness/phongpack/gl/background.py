"""The scene's environment on the GPU: its cube map, and the background pass drawn behind the model.

A triangle over the whole viewport on the far plane samples the environment along the camera
ray through each pixel centre, d = (P V)^-1 (x_ndc, y_ndc, 1, 1) - e (dehomogenised), the ray
:func:`phongpack.reference.visibility.pixel_rays` casts; alpha stays 0 (no surface). On OpenGL
ES the texts open with the 300 es lines the shaders ship with.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

import moderngl
import numpy as np

from ..errors import EnvMapError, opt
from ..resources import glsl_dir
from .shaders import for_api, resolve_includes
from .uniforms import mat4_bytes

if TYPE_CHECKING:  # pragma: no cover
    from ..model.frame import Frame
    from .drawing import DrawItem
    from .shaders import ProgramCache

_HERE = Path(__file__).resolve().parent
#: glEnable name of GL_TEXTURE_CUBE_MAP_SEAMLESS (OpenGL 3.2 core and later).
GL_TEXTURE_CUBE_MAP_SEAMLESS = 0x884F
#: The texture unit of u_environment, the scene's environment cube map.
ENVIRONMENT_UNIT = 3


@lru_cache(maxsize=2)
def sources(api: str = "gl") -> tuple[str, str]:
    """The background pass's vertex and fragment texts for ``api`` ("gl", "gles")."""
    root = glsl_dir()
    return tuple(for_api(resolve_includes(_HERE / name, line_directives=False, root=root), api,
                         line_directives=False).text
                 for name in ("background.vert", "background.frag"))


class Environments:
    """A context's environment cube maps (the last two uploaded are kept) and its background pass."""

    def __init__(self, ctx: moderngl.Context, api: str, programs: "ProgramCache") -> None:
        self.ctx = ctx
        self.api = api
        self.programs = programs
        self.info = dict(ctx.info)
        self._textures: list[tuple[object, moderngl.TextureCube]] = []  # (CubeMap, its GL texture)
        self._vao: moderngl.VertexArray | None = None
        # Whether float cube maps filter linearly: always on desktop GL; ES needs an extension.
        self.float_cube_filtering = api == "gl" or "GL_OES_texture_float_linear" in ctx.extensions

    def texture(self, cube) -> moderngl.TextureCube:
        """The GL cube map of a :class:`~phongpack.reference.environment.CubeMap` (uploaded once; the
        last few are kept): its faces as float32 RGBA, GL_LINEAR, no mipmaps, clamped to the edge.
        Float texels keep the oracle's faces to float32 rounding. OpenGL ES filters them only with
        OES_texture_float_linear; without it the environment is refused (half floats would round
        the texels by 2^-11, which the oracle does not model)."""
        if not self.float_cube_filtering:
            raise EnvMapError("environment: this OpenGL ES has no OES_texture_float_linear, so it cannot filter the "
                              f"float cube map the oracle models; use {opt('api', 'gl')}")
        for known, texture in self._textures:
            if known is cube:
                return texture
        limit = int(self.info.get("GL_MAX_CUBE_MAP_TEXTURE_SIZE", 2048))
        if cube.size > limit:
            raise EnvMapError(f"environment: {cube.size} x {cube.size} cube faces are larger than this "
                              f"OpenGL's GL_MAX_CUBE_MAP_TEXTURE_SIZE ({limit}); give a smaller [environment] size")
        # RGBA: OpenGL ES has no filterable three-channel float format to ask for by size.
        data = np.ones((6, cube.size, cube.size, 4), dtype=np.float32)
        data[..., :3] = cube.faces
        texture = self.ctx.texture_cube((cube.size, cube.size), 4, data.tobytes(), dtype="f4")
        texture.filter = (moderngl.LINEAR, moderngl.LINEAR)
        texture.repeat_x = texture.repeat_y = False  # GL_CLAMP_TO_EDGE (seamless filtering reads across)
        self._textures.append((cube, texture))
        if len(self._textures) > 2:
            self._textures.pop(0)[1].release()
        return texture

    def bind(self, frame: "Frame", programs: "list[moderngl.Program]", name: str) -> None:
        """Bind the frame's environment to ENVIRONMENT_UNIT for ``programs`` (whose sampler is
        ``name``) and turn seamless cube-map filtering on: OpenGL ES always filters seamlessly,
        and desktop GL does once GL_TEXTURE_CUBE_MAP_SEAMLESS is enabled (the oracle assumes it)."""
        from ..reference.environment import cube_map

        self.texture(cube_map(frame.environment)).use(location=ENVIRONMENT_UNIT)
        for prog in programs:
            prog[name].value = ENVIRONMENT_UNIT
        if self.api == "gl":
            self.ctx.enable_direct(GL_TEXTURE_CUBE_MAP_SEAMLESS)

    def unbind(self) -> None:
        """Seamless filtering back to GL's default (off) on desktop GL: the pytest plugin hands
        this context to users' code, whose own cube maps would otherwise filter seamlessly."""
        if self.api == "gl":
            self.ctx.disable_direct(GL_TEXTURE_CUBE_MAP_SEAMLESS)

    def background_program(self) -> moderngl.Program:
        """The background pass's program (compiled once; call it outside ``with ctx``: compiling
        enters the context itself, and glcontext's exit leaves no context current)."""
        return self.programs.get_literal(f"background-{self.api}", *sources(self.api))

    def background_item(self, frame: "Frame", program: moderngl.Program) -> "DrawItem":
        """The draw of the environment behind the model: a viewport-filling triangle on the far
        plane, drawn after the model with the depth test <= so it lands only where nothing did."""
        vao = self._vao
        if vao is None or vao.program is not program:
            vao = self._vao = self.ctx.vertex_array(program, [])

        def prepare() -> None:
            self.bind(frame, [program], "u_environment")
            program["u_inverse_view_projection"].write(mat4_bytes(np.linalg.inv(frame.projection @ frame.view)))
            program["u_eye"].write(np.asarray(frame.camera.eye, dtype=np.float32).tobytes())
            self.ctx.depth_func = "<="  # this item only: draw() sets "<" before each item

        return (vao, 0, 3, "ccw", prepare)

    def release(self) -> None:
        """Free the cube maps and the background's vertex array; the caller holds the context current."""
        for _, texture in self._textures:
            texture.release()
        self._textures.clear()
        if self._vao is not None:
            self._vao.release()
            self._vao = None
