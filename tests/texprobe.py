"""What GL's texture() returns at given texture coordinates: a probe for the sampler's GL parity.

A full-screen triangle into a float32 target; each fragment reads its own uv from an RG32F
texture with texelFetch (so the coordinate GL samples at is exactly the float32 value given,
with no interpolation in between) and writes texture(u_map, uv).rgb.
"""

from __future__ import annotations

import math

import moderngl
import numpy as np

from phongpack.gl.textures import upload
from phongpack.model.textures import Texture

VERTEX = """#version 330
void main() {
    vec2 corner = vec2(float((gl_VertexID & 1) << 2), float((gl_VertexID & 2) << 1));
    gl_Position = vec4(corner - 1.0, 0.0, 1.0);
}
"""

FRAGMENT = """#version 330
uniform sampler2D u_map;
uniform sampler2D u_uv;
out vec4 f_color;
void main() {
    vec2 uv = texelFetch(u_uv, ivec2(gl_FragCoord.xy), 0).xy;
    f_color = vec4(texture(u_map, uv).rgb, 1.0);
}
"""


#: The same probe for OpenGL ES: highp samplers, so the uv texels and the map's texels reach the
#: shader at full float precision (the fragment stage's default sampler precision is lowp).
ES_HEADER = "#version 300 es\nprecision highp float;\nprecision highp int;\nprecision highp sampler2D;\n"


def _sources(api: str) -> tuple[str, str]:
    """The probe's (vertex, fragment) texts for the renderer's API."""
    if api != "gles":
        return VERTEX, FRAGMENT
    return tuple(ES_HEADER + text.split("\n", 1)[1] for text in (VERTEX, FRAGMENT))


def gl_sample(renderer, texture: Texture, uv: np.ndarray) -> np.ndarray:
    """GL's texture(map, uv).rgb for ``texture`` uploaded by phongpack.gl.textures.upload.

    uv : (N, 2), rounded to float32 as GL receives it.  Returns (N, 3) float32.
    """
    uv32 = np.asarray(uv, dtype=np.float32)
    n = len(uv32)
    width = min(n, 1024)
    height = math.ceil(n / width)
    grid = np.zeros((height * width, 2), dtype=np.float32)
    grid[:n] = uv32
    program = renderer.cached_program("texprobe", *_sources(renderer.api))
    ctx = renderer.ctx
    with ctx:
        # moderngl rebinds the framebuffer it last bound whenever it makes a new one: give the
        # caller's back before releasing ours, or the next one made rebinds a deleted name
        # (GL_INVALID_OPERATION, left for whoever reads the error flag next).
        previous = ctx.detect_framebuffer()
        before = ctx.error  # reading it clears it: what follows is this probe's alone
        gl_map = upload(ctx, texture)
        coords = ctx.texture((width, height), 2, grid.tobytes(), dtype="f4")
        coords.filter = (moderngl.NEAREST, moderngl.NEAREST)
        colour = ctx.renderbuffer((width, height), components=4, dtype="f4")
        fbo = ctx.framebuffer(color_attachments=[colour])
        vao = ctx.vertex_array(program, [])
        try:
            program["u_map"].value = 0
            program["u_uv"].value = 1
            gl_map.use(0)
            coords.use(1)
            fbo.use()
            fbo.clear(0.0, 0.0, 0.0, 0.0)
            vao.render(moderngl.TRIANGLES, vertices=3)
            out = np.frombuffer(fbo.read(components=4, dtype="f4"), dtype=np.float32)
        finally:
            previous.use()
            for thing in (vao, fbo, colour, coords, gl_map):
                thing.release()
        error = ctx.error
    assert error == "GL_NO_ERROR", f"the texture probe left {error} (before it: {before})"
    return out.reshape(-1, 4)[:n, :3]
