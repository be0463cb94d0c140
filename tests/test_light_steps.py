"""The light sums of glsl/chunks/lighting.glsl: 16 steps at constant indices, then a loop past 16.

Each light k gets a distinct ambient colour s_amb_k = (k + 1, (k + 1)^2, 1) * 1e-3 and the
material is ambient only (m_amb = 1, nothing else), so a pixel is exactly the sum of s_amb_k
over the lights the program adds: its blue channel counts them and the other two say which.
Every array element holds such a light, past u_light_count too (as an application may leave
old lights there; the harness pads with zeros, which would hide a light added past the count).
A step left out, written twice, or reading past the count changes the sum.
"""

from __future__ import annotations

import moderngl
import numpy as np
import pytest

from phongpack import Renderer
from phongpack.model.variants import Features

CAPACITIES = [4, 16, 24]  # below the 16 steps, exactly them, and steps plus the loop past 16


def ambient(k: int) -> np.ndarray:
    return np.array([k + 1, (k + 1) ** 2, 1.0]) * 1e-3


def draw_ambient(renderer: Renderer, program: moderngl.Program, count: int) -> np.ndarray:
    """(3,) float32: the colour of the centre of a triangle that covers a 2x2 target, drawn with
    every light array element k set to ambient(k) and u_light_count = ``count``."""
    ctx = renderer.ctx
    with ctx:
        capacity = program["u_light_ambient"].array_length
        mat4, mat3 = np.eye(4, dtype="f4").tobytes(), np.eye(3, dtype="f4").tobytes()
        values = {"u_model": mat4, "u_view": mat4, "u_projection": mat4, "u_normal_matrix": mat3,
                  "u_eye": np.array([0.0, 0.0, 2.0], "f4").tobytes(), "u_light_count": np.int32(count).tobytes(),
                  "u_material_ambient": np.ones(3, "f4").tobytes()}
        for name in ("diffuse", "specular", "emission"):
            values[f"u_material_{name}"] = np.zeros(3, "f4").tobytes()
        values["u_material_shininess"] = np.float32(8.0).tobytes()
        ks = range(capacity)
        values["u_light_ambient"] = np.array([ambient(k) for k in ks], "f4").tobytes()
        values["u_light_position"] = np.array([[0.1 * k, 0.0, 1.0] for k in ks], "f4").tobytes()
        values["u_light_diffuse"] = np.full((capacity, 3), 0.5, "f4").tobytes()
        values["u_light_specular"] = np.full((capacity, 3), 0.5, "f4").tobytes()
        values["u_light_attenuation"] = np.tile(np.array([1.0, 0.0, 0.0], "f4"), (capacity, 1)).tobytes()
        for name, data in values.items():
            if name in program:
                program[name].write(data)
        corners = np.array([[-1.0, -1.0, 0.0], [3.0, -1.0, 0.0], [-1.0, 3.0, 0.0]], "f4")
        normals = np.tile(np.array([0.0, 0.0, 1.0], "f4"), (3, 1))
        buffers = [ctx.buffer(corners.tobytes()), ctx.buffer(normals.tobytes())]
        vao = ctx.vertex_array(program, [(buffers[0], "3f", "a_position"), (buffers[1], "3f", "a_normal")])
        rb = ctx.renderbuffer((2, 2), components=4, dtype="f4")
        fbo = ctx.framebuffer(color_attachments=[rb])
        try:
            fbo.use()
            fbo.clear(0.0, 0.0, 0.0, 0.0)
            vao.render(moderngl.TRIANGLES)
            rgba = np.frombuffer(fbo.read(components=4, dtype="f4"), dtype=np.float32).reshape(2, 2, 4)
        finally:
            for obj in (vao, fbo, rb, *buffers):
                obj.release()
    assert (rgba[..., 3] == 1.0).all()  # the triangle covers the target
    return rgba.reshape(4, 4)[:, :3].mean(axis=0)


@pytest.fixture(scope="module")
def wide_renderer():
    """A renderer whose programs can hold 24 lights (the default capacity is 16)."""
    r = Renderer(backend="egl", max_lights=max(CAPACITIES))
    yield r
    r.release()


# gouraud (pp_shade per vertex), phong and blinn-phong (pp_shade per fragment), and gouraud with a
# map option, whose vertex stage sums with pp_light (the specular map leaves the ambient alone).
PROGRAMS = [("gouraud", Features()), ("phong", Features()), ("blinn-phong", Features()),
            ("gouraud", Features(specular_map=True))]


@pytest.mark.parametrize("capacity", CAPACITIES)
@pytest.mark.parametrize("shading, features", PROGRAMS, ids=["gouraud", "phong", "blinn-phong", "gouraud-pp_light"])
def test_each_light_below_the_count_is_added_once(wide_renderer, shading, features, capacity):
    program = wide_renderer.program(shading, lights=capacity, features=features)
    assert program["u_light_ambient"].array_length == capacity
    for count in sorted({0, 1, 3, capacity - 1, capacity, min(17, capacity)}):
        expected = sum((ambient(k) for k in range(count)), np.zeros(3))
        got = draw_ambient(wide_renderer, program, count)
        np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-7, err_msg=f"u_light_count = {count}")
