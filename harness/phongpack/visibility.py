"""Visibility: which triangle covers each pixel centre, and where (perspective-correct barycentrics).

Two independent sources, the first half of the lecture's split of rendering:

- :func:`gpu_visibility`: an ID pass on the GPU with the same matrices and depth test as the
  shaded image; each triangle's vertices carry barycentric attributes (1,0,0), (0,1,0), (0,0,1),
  so GL's perspective-correct interpolation yields the barycentrics of the pixel centre.
- :func:`raycast_visibility`: camera rays through the pixel centres cast on the CPU with
  trimesh's ray module over Embree (embreex), wholly independent of GL.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .errors import PhongpackError
from .frame import Frame
from .meshes import LoadedMesh

if TYPE_CHECKING:  # pragma: no cover
    from .renderer import Renderer

SOURCES = ("gpu", "raycast")


@dataclass(frozen=True)
class Visibility:
    """Per pixel centre: the covering triangle and its barycentrics. Row 0 is the top."""

    triangle: np.ndarray  # (H, W) int64, -1 where nothing covers the pixel centre
    barycentric: np.ndarray  # (H, W, 3) float64, weights of the triangle's vertices 0, 1, 2
    source: str

    @property
    def covered(self) -> np.ndarray:
        """(H, W) bool: a surface covers the pixel centre."""
        return self.triangle >= 0


# The ID pass: gl_Position computed exactly as glsl/chunks/transform.glsl does it.
_ID_VERTEX = """#version 330 core
layout(location = 0) in vec3 a_position;
layout(location = 2) in vec3 a_barycentric;
layout(location = 3) in float a_triangle;
uniform mat4 u_model;
uniform mat4 u_view;
uniform mat4 u_projection;
out vec3 v_barycentric;
flat out float v_triangle;
void main() {
    vec4 world = u_model * vec4(a_position, 1.0);
    v_barycentric = a_barycentric;
    v_triangle = a_triangle;
    gl_Position = u_projection * (u_view * world);
}
"""
_ID_FRAGMENT = """#version 330 core
in vec3 v_barycentric;
flat in float v_triangle;
layout(location = 0) out vec4 o_id;
void main() {
    o_id = vec4(v_barycentric.xy, v_triangle + 1.0, 1.0);  // b2 = 1 - b0 - b1; 0 in z = no triangle
}
"""

# float32 holds every integer up to 2^24 exactly: the ID pass's limit on triangle count.
MAX_ID_TRIANGLES = 1 << 24


def gpu_visibility(renderer: "Renderer", loaded: LoadedMesh, frame: Frame) -> Visibility:
    """Visibility from an ID pass on ``renderer``'s context (same matrices, depth test <)."""
    from .renderer import _mat4, front_face

    faces = loaded.faces
    if len(faces) >= MAX_ID_TRIANGLES:
        raise PhongpackError(f"visibility gpu: at most {MAX_ID_TRIANGLES - 1} triangles; got {len(faces)}")
    positions = loaded.positions[faces].reshape(-1, 3).astype(np.float32)
    bary = np.tile(np.eye(3, dtype=np.float32), (len(faces), 1))
    tri = np.repeat(np.arange(len(faces), dtype=np.float32), 3)
    program = renderer.cached_program("id-pass", _ID_VERTEX, _ID_FRAGMENT)
    ctx = renderer.ctx
    with ctx:
        buffers = [ctx.buffer(positions.tobytes()), ctx.buffer(bary.tobytes()), ctx.buffer(tri.tobytes())]
        vao = ctx.vertex_array(program, [(buffers[0], "3f", "a_position"), (buffers[1], "3f", "a_barycentric"),
                                         (buffers[2], "1f", "a_triangle")])
        try:
            program["u_model"].write(_mat4(frame.model))
            program["u_view"].write(_mat4(frame.view))
            program["u_projection"].write(_mat4(frame.projection))
            ids = renderer.draw(vao, frame.width, frame.height, (0.0, 0.0, 0.0, 0.0), front_face(frame.model))
        finally:
            vao.release()
            for buf in buffers:
                buf.release()
    triangle = np.rint(ids[..., 2]).astype(np.int64) - 1
    b0 = ids[..., 0].astype(np.float64)
    b1 = ids[..., 1].astype(np.float64)
    barycentric = np.stack([b0, b1, 1.0 - b0 - b1], axis=-1)
    barycentric[triangle < 0] = 0.0
    return Visibility(triangle=triangle, barycentric=barycentric, source="gpu")


def pixel_rays(frame: Frame) -> tuple[np.ndarray, np.ndarray]:
    """World-space origin (3,) and unit directions (H, W, 3) through every pixel centre."""
    w, h = frame.width, frame.height
    x = (np.arange(w) + 0.5) / w * 2.0 - 1.0
    y = 1.0 - (np.arange(h) + 0.5) / h * 2.0
    ndc = np.stack(np.broadcast_arrays(x[None, :], y[:, None], np.ones((h, w))), axis=-1)
    inverse = np.linalg.inv(frame.projection @ frame.view)
    far = np.concatenate([ndc, np.ones((h, w, 1))], axis=-1) @ inverse.T
    far = far[..., :3] / far[..., 3:]
    eye = np.asarray(frame.camera.eye, dtype=np.float64)
    directions = far - eye
    directions /= np.linalg.norm(directions, axis=-1, keepdims=True)
    return eye, directions


def world_positions(loaded: LoadedMesh, frame: Frame) -> np.ndarray:
    """(V, 3) float64 vertex positions in world space."""
    return loaded.positions @ frame.model[:3, :3].T + frame.model[:3, 3]


def raycast_visibility(loaded: LoadedMesh, frame: Frame) -> Visibility:
    """Visibility from CPU rays (trimesh + Embree); hits outside [near, far] count as misses."""
    import trimesh

    if not trimesh.ray.has_embree:
        raise PhongpackError("visibility raycast: needs embreex (pip install embreex)")
    from trimesh.ray.ray_pyembree import RayMeshIntersector

    world = world_positions(loaded, frame)
    mesh = trimesh.Trimesh(world, loaded.faces, process=False, validate=False)
    eye, directions = pixel_rays(frame)
    h, w = frame.height, frame.width
    flat = directions.reshape(-1, 3)
    origins = np.broadcast_to(eye, flat.shape)
    index_tri, index_ray, locations = RayMeshIntersector(mesh).intersects_id(
        origins, flat, multiple_hits=False, return_locations=True)
    # The GPU clips at the near and far planes: depth along the view axis must lie between them.
    forward = frame.view[2, :3] * -1.0
    depth = (locations - eye) @ forward
    keep = (depth >= frame.camera.near) & (depth <= frame.camera.far)
    index_tri, index_ray, locations = index_tri[keep], index_ray[keep], locations[keep]
    triangle = np.full(h * w, -1, dtype=np.int64)
    barycentric = np.zeros((h * w, 3))
    triangle[index_ray] = index_tri
    if len(index_tri):
        corners = world[loaded.faces[index_tri]]
        barycentric[index_ray] = trimesh.triangles.points_to_barycentric(corners, locations)
    return Visibility(triangle=triangle.reshape(h, w), barycentric=barycentric.reshape(h, w, 3), source="raycast")


def visibility(source: str, loaded: LoadedMesh, frame: Frame, renderer: "Renderer | None" = None) -> Visibility:
    """Dispatch on ``source`` (gpu needs a renderer)."""
    if source == "raycast":
        return raycast_visibility(loaded, frame)
    if source == "gpu":
        if renderer is None:
            raise PhongpackError("visibility gpu: needs a Renderer (a GL context)")
        return gpu_visibility(renderer, loaded, frame)
    raise PhongpackError(f"visibility: expected gpu or raycast; got {source!r}")
