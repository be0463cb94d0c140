"""What GL computes for the environment oracle's subjects: cube-map samples and GLSL's reflect/refract.

A full-screen triangle into a float32 target; each fragment reads its inputs from float32 RGBA
textures with texelFetch (so GL works on exactly the float32 values given, with no interpolation)
and writes one vec4 per input row.
"""

from __future__ import annotations

import math

import moderngl
import numpy as np

from texprobe import VERTEX  # the full-screen triangle both probes draw

#: glEnable/glDisable name of GL_TEXTURE_CUBE_MAP_SEAMLESS (OpenGL 4.6, section 8.13.1).
GL_TEXTURE_CUBE_MAP_SEAMLESS = 0x884F

CUBE = """#version 330
uniform samplerCube u_cube;
uniform sampler2D u_a;
out vec4 f_color;
void main() {
    vec3 d = texelFetch(u_a, ivec2(gl_FragCoord.xy), 0).xyz;
    f_color = vec4(texture(u_cube, d).rgb, 1.0);
}
"""

OPTICS = """#version 330
uniform sampler2D u_a;
uniform sampler2D u_b;
uniform int u_op;
out vec4 f_color;
void main() {
    vec4 a = texelFetch(u_a, ivec2(gl_FragCoord.xy), 0);
    vec4 b = texelFetch(u_b, ivec2(gl_FragCoord.xy), 0);
    // a.xyz: incident direction; b.xyz: normal; b.w: eta.
    f_color = vec4(u_op == 0 ? reflect(a.xyz, b.xyz) : refract(a.xyz, b.xyz, b.w), 1.0);
}
"""


def _grid(values: np.ndarray, width: int, height: int) -> bytes:
    """(N, 4) values padded to width * height rows of float32 RGBA."""
    grid = np.zeros((height * width, 4), dtype=np.float32)
    grid[:len(values), :values.shape[1]] = values
    return grid.tobytes()


def _draw(renderer, program: moderngl.Program, inputs: list[np.ndarray], setup=None) -> np.ndarray:
    """Run ``program`` once per input row; inputs (N, <=4) each bound to u_a, u_b. Returns (N, 4) float32."""
    n = len(inputs[0])
    width = min(n, 1024)
    height = math.ceil(n / width)
    ctx = renderer.ctx
    made = []
    with ctx:
        # moderngl rebinds the framebuffer it last bound whenever it makes a new one: restore the
        # caller's before releasing ours, or the next framebuffer made rebinds a deleted name
        # (GL_INVALID_OPERATION, left for whoever reads the error flag next).
        previous = ctx.detect_framebuffer()
        try:
            colour = ctx.renderbuffer((width, height), components=4, dtype="f4")
            fbo = ctx.framebuffer(color_attachments=[colour])
            vao = ctx.vertex_array(program, [])
            made.extend([colour, fbo, vao])
            for unit, (name, values) in enumerate(zip(("u_a", "u_b"), inputs), start=1):
                tex = ctx.texture((width, height), 4, _grid(np.asarray(values, np.float32), width, height), dtype="f4")
                tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
                made.append(tex)
                tex.use(unit)
                program[name].value = unit
            if setup is not None:
                made.extend(setup(ctx, program))
            fbo.use()
            fbo.clear(0.0, 0.0, 0.0, 0.0)
            vao.render(moderngl.TRIANGLES, vertices=3)
            out = np.frombuffer(fbo.read(components=4, dtype="f4"), dtype=np.float32)
        finally:
            previous.use()
            for thing in reversed(made):
                thing.release()
        error = ctx.error  # the probe leaves no GL error behind for the session's next user
    if error != "GL_NO_ERROR":
        raise AssertionError(f"the probe raised {error}")
    return out.reshape(-1, 4)[:n]


def gl_cube_sample(renderer, faces: np.ndarray, directions: np.ndarray, seamless: bool | None,
                   dtype: str = "f1") -> np.ndarray:
    """GL's texture(cube, d).rgb with GL_LINEAR, CLAMP_TO_EDGE, no mipmaps.

    faces : (6, S, S, 3) in [0, 1], GL face order (+x, -x, +y, -y, +z, -z), row 0 = t = 0;
    uploaded as RGBA8 unorm (``dtype="f1"``, rounded to k/255) or RGBA32F (``"f4"``).
    directions : (N, 3), rounded to float32 as GL receives them.  Returns (N, 3) float32.
    seamless : GL_TEXTURE_CUBE_MAP_SEAMLESS on or off for the probe (then off again, GL's
    default); None leaves it as the probe finds it (what a user's draw after ours would see).
    """
    size = faces.shape[1]
    rgba = np.concatenate([faces, np.ones(faces.shape[:3] + (1,))], axis=3)
    data = np.round(rgba * 255).astype(np.uint8) if dtype == "f1" else rgba.astype(np.float32)
    program = renderer.cached_program("cubeprobe", VERTEX, CUBE)

    def setup(ctx, prog):
        cube = ctx.texture_cube((size, size), 4, data.tobytes(), dtype=dtype)
        cube.filter = (moderngl.LINEAR, moderngl.LINEAR)
        sampler = ctx.sampler(texture=cube, repeat_x=False, repeat_y=False, repeat_z=False,
                              filter=(moderngl.LINEAR, moderngl.LINEAR))
        sampler.use(0)
        cube.use(0)
        prog["u_cube"].value = 0
        if seamless is None:
            return [sampler, cube]
        (ctx.enable_direct if seamless else ctx.disable_direct)(GL_TEXTURE_CUBE_MAP_SEAMLESS)
        return [_Restore(ctx), sampler, cube]

    return _draw(renderer, program, [np.asarray(directions)], setup)[:, :3]


class _Restore:
    """Turns seamless filtering back off (GL's default) when the probe's objects are released."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx

    def release(self) -> None:
        self.ctx.disable_direct(GL_TEXTURE_CUBE_MAP_SEAMLESS)


def gl_optics(renderer, op: str, incident: np.ndarray, normal: np.ndarray, eta=None) -> np.ndarray:
    """GLSL's reflect(i, n) (``op="reflect"``) or refract(i, n, eta) per row; (N, 3) float32."""
    program = renderer.cached_program("opticsprobe", VERTEX, OPTICS)
    b = np.zeros((len(normal), 4))
    b[:, :3] = normal
    if eta is not None:
        b[:, 3] = eta

    def setup(ctx, prog):
        prog["u_op"].value = 0 if op == "reflect" else 1  # inside the context: it is current there
        return []

    return _draw(renderer, program, [np.asarray(incident), b], setup)[:, :3]
