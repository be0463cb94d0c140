"""The GPU half of visibility: an ID pass with the same matrices and depth test as the shaded image.

Each triangle's vertices carry barycentric attributes (1,0,0), (0,1,0), (0,0,1), so GL's
perspective-correct interpolation yields the barycentrics of the pixel centre; a flat attribute
carries the triangle's index. The vertex stage includes the pack's ``chunks/transform.glsl``,
the same code that places every shaded vertex. On OpenGL ES the same texts are compiled as
``#version 300 es`` (highp): the ID pass draws into the shaded image's RGBA32F target, so float
IDs stay exact below 2^24 there too.
"""

from __future__ import annotations

import functools
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import PhongpackError, opt
from ..model.frame import Frame
from ..model.meshes import LoadedMesh
from ..reference.visibility import Visibility
from ..resources import glsl_dir
from .shaders import for_api, resolve_includes

if TYPE_CHECKING:  # pragma: no cover
    from .renderer import Renderer

# float32 holds every integer up to 2^24 exactly: the ID pass's limit on triangle count.
MAX_ID_TRIANGLES = 1 << 24

_HERE = Path(__file__).resolve().parent


@lru_cache(maxsize=2)
def _sources(api: str = "gl") -> tuple[str, str]:
    """The ID pass's vertex and fragment texts for ``api`` ("gl", "gles"), includes resolved from
    the pack's shader folder; for OpenGL ES opened by the 300 es lines the shaders ship with."""
    root = glsl_dir()
    return tuple(for_api(resolve_includes(_HERE / name, line_directives=False, root=root), api,
                         line_directives=False).text
                 for name in ("idpass.vert", "idpass.frag"))


def gpu_visibility(renderer: "Renderer", loaded: LoadedMesh, frame: Frame, split: bool = True) -> Visibility:
    """Visibility from an ID pass on ``renderer``'s context (same matrices, depth test <), drawn
    front faces first then back faces (``split``) or in one pass, as :meth:`Renderer.draw` draws."""
    from .drawing import front_face
    from .uniforms import mat4_bytes as _mat4

    faces = loaded.faces
    if len(faces) >= MAX_ID_TRIANGLES:
        raise PhongpackError(f"visibility gpu: at most {MAX_ID_TRIANGLES - 1} triangles (the ID pass holds triangle "
                             f"numbers as float32); got {len(faces)}; judge it with {opt('visibility', 'raycast')}")
    positions = loaded.positions[faces].reshape(-1, 3).astype(np.float32)
    bary = np.tile(np.eye(3, dtype=np.float32), (len(faces), 1))
    tri = np.repeat(np.arange(len(faces), dtype=np.float32), 3)
    program = renderer.cached_program("id-pass", *_sources(renderer.api))
    ctx = renderer.ctx
    with ctx:
        buffers = [ctx.buffer(positions.tobytes()), ctx.buffer(bary.tobytes()), ctx.buffer(tri.tobytes())]
        vao = ctx.vertex_array(program, [(buffers[0], "3f", "a_position"), (buffers[1], "3f", "a_barycentric"),
                                         (buffers[2], "1f", "a_triangle")])
        try:
            program["u_view"].write(_mat4(frame.view))
            program["u_projection"].write(_mat4(frame.projection))
            # One draw per primitive, each with its own model matrix, as the shaded image draws them.
            items = []
            for i, prim in enumerate(loaded.primitives):
                model = frame.primitive_model(i)
                items.append((vao, 3 * prim.face_start, 3 * prim.face_count, front_face(model),
                              functools.partial(program["u_model"].write, _mat4(model))))
            ids = renderer.draw(items, frame.width, frame.height, (0.0, 0.0, 0.0, 0.0), split=split)
        finally:
            vao.release()
            for buf in buffers:
                buf.release()
    triangle = np.rint(ids[..., 2]).astype(np.int64) - 1
    # Filled in place: a 4096-pixel image's temporaries would add as much again as it holds.
    barycentric = np.empty(ids.shape[:2] + (3,))
    barycentric[..., 0] = ids[..., 0]
    barycentric[..., 1] = ids[..., 1]
    del ids
    np.subtract(1.0, barycentric[..., 0], out=barycentric[..., 2])
    barycentric[..., 2] -= barycentric[..., 1]
    barycentric[triangle < 0] = 0.0
    return Visibility(triangle=triangle, barycentric=barycentric, source="gpu")
