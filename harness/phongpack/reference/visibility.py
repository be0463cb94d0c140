"""Visibility: which triangle covers each pixel centre, and where (perspective-correct barycentrics).

Two independent sources, the first half of the lecture's split of rendering:

- the GPU's ID pass (:mod:`phongpack.gl.idpass`), with the same matrices and depth test as the
  shaded image, returning the same :class:`Visibility`;
- :func:`raycast_visibility`: camera rays through the pixel centres cast on the CPU with
  trimesh's ray module over Embree (embreex), wholly independent of GL.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from ..errors import PhongpackError
from ..model.frame import Frame, world_points
from ..model.meshes import LoadedMesh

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


def pixel_rays(frame: Frame, pixels: np.ndarray | None = None,
               offset: tuple[float, float] = (0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """World-space origin (3,) and unit directions (H, W, 3) through every pixel centre, or
    (K, 3) through the pixels of the flat indices ``pixels``; ``offset`` (dx, dy) moves the
    points that many pixels right and down from the centres."""
    w, h = frame.width, frame.height
    dx, dy = offset
    if pixels is None:
        x = (np.arange(w) + 0.5 + dx) / w * 2.0 - 1.0
        y = 1.0 - (np.arange(h) + 0.5 + dy) / h * 2.0
        x, y = np.broadcast_arrays(x[None, :], y[:, None])
    else:
        rows, cols = np.divmod(np.asarray(pixels), w)
        x = (cols + 0.5 + dx) / w * 2.0 - 1.0
        y = 1.0 - (rows + 0.5 + dy) / h * 2.0
    ndc = np.stack([x, y, np.ones(x.shape), np.ones(x.shape)], axis=-1)
    inverse = np.linalg.inv(frame.projection @ frame.view)
    far = ndc @ inverse.T
    far = far[..., :3] / far[..., 3:]
    eye = np.asarray(frame.camera.eye, dtype=np.float64)
    directions = far - eye
    directions /= np.linalg.norm(directions, axis=-1, keepdims=True)
    return eye, directions


class LastOf:
    """The value of the last (LoadedMesh, primitive matrices) asked for, kept while that mesh
    lives: a check computes world positions and casts rays against them many times per frame
    (the visibility, its edge neighbours, each variant's alternatives), and a million-triangle
    mesh costs seconds each time. The mesh's arrays are read-only, so its identity names them."""

    def __init__(self, make) -> None:
        self.make = make
        self.key: tuple | None = None
        self.ref = None
        self.value = None

    def __call__(self, loaded: LoadedMesh, frame: Frame):
        models = tuple(frame.primitive_model(i) for i in range(len(loaded.primitives)))
        key = (id(loaded), b"".join(np.ascontiguousarray(m).tobytes() for m in models))
        if self.key != key or self.ref is None or self.ref() is not loaded:
            self.value = None  # drop the old one first: two million-triangle copies at once are not needed
            self.value = self.make(loaded, models)
            self.key, self.ref = key, weakref.ref(loaded)
        return self.value


def _world(loaded: LoadedMesh, models: tuple[np.ndarray, ...]) -> np.ndarray:
    world = world_points(loaded, models)
    world.flags.writeable = False  # shared by every caller of world_positions
    return world


def _intersector(loaded: LoadedMesh, models: tuple[np.ndarray, ...]):
    from trimesh.ray.ray_pyembree import RayMeshIntersector
    import trimesh

    mesh = trimesh.Trimesh(world_points(loaded, models), loaded.faces, process=False, validate=False)
    return RayMeshIntersector(mesh)


_world_positions = LastOf(_world)
_intersectors = LastOf(_intersector)


def world_positions(loaded: LoadedMesh, frame: Frame) -> np.ndarray:
    """(V, 3) float64 vertex positions in world space, each primitive through its own matrix
    (read-only; the last mesh and matrices asked for are kept)."""
    return _world_positions(loaded, frame)


def coincident_twins(loaded: LoadedMesh, frame: Frame, vis: Visibility, most: int = 3) -> list[Visibility]:
    """Visibilities of the other triangles with the very same corners as each pixel's triangle
    (a scan's duplicated faces, often with opposite windings): up to ``most``, one per extra twin.

    Twins tie exactly in depth only on paper: the rasteriser interpolates each one's depth from
    its own vertex order, so float rounding decides between them pixel by pixel, and a ray may
    rightly pick either. Where a pixel's triangle has no twin the triangle is -1.
    """
    import trimesh

    faces = loaded.faces
    world = world_positions(loaded, frame)
    # Each face's corners as three (x, y, z) records, sorted: equal keys <=> the same corners.
    records = np.ascontiguousarray(world[faces]).view([("x", "f8"), ("y", "f8"), ("z", "f8")]).reshape(len(faces), 3)
    keys = np.sort(records, axis=1).view(np.float64).reshape(len(faces), 9)
    _, group, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    group = group.reshape(-1)
    pixels = np.flatnonzero(vis.covered)
    hit = vis.triangle.reshape(-1)[pixels]
    shared = counts[group[hit]] > 1
    if not shared.any():
        return []
    pixels, hit = pixels[shared], hit[shared]
    order = np.argsort(group, kind="stable")
    starts = np.searchsorted(group[order], group[hit])
    bary = vis.barycentric.reshape(-1, 3)[pixels]
    points = np.einsum("nk,nkj->nj", bary, world[faces[hit]])
    position = np.empty(len(order), dtype=np.int64)
    position[order] = np.arange(len(order))
    own = position[hit] - starts  # the pixel's triangle's place in its group
    size = counts[group[hit]]
    out = []
    for j in range(min(most, int(counts.max()) - 1)):
        # The j-th member of each pixel's group other than its own triangle.
        ok = j < size - 1
        member = order[np.minimum(starts + j + (j >= own), len(order) - 1)]
        triangle = np.full(vis.triangle.size, -1, dtype=np.int64)
        barycentric = np.zeros((vis.triangle.size, 3))
        triangle[pixels[ok]] = member[ok]
        barycentric[pixels[ok]] = trimesh.triangles.points_to_barycentric(world[faces[member[ok]]], points[ok])
        out.append(Visibility(triangle=triangle.reshape(vis.triangle.shape),
                              barycentric=barycentric.reshape(vis.barycentric.shape), source=vis.source))
    return out


def raycast_visibility(loaded: LoadedMesh, frame: Frame, pixels: np.ndarray | None = None) -> Visibility:
    """Visibility from CPU rays (trimesh + Embree); hits outside [near, far] count as misses.

    ``pixels``: (K,) flat pixel indices (row-major, row 0 at the top) to cast; the others are
    left uncovered. None casts every pixel.
    """
    import trimesh

    if not trimesh.ray.has_embree:
        raise PhongpackError("visibility raycast: needs embreex (pip install embreex)")
    world = world_positions(loaded, frame)
    eye, directions = pixel_rays(frame, pixels)
    h, w = frame.height, frame.width
    flat = directions.reshape(-1, 3)
    origins = np.broadcast_to(eye, flat.shape)
    index_tri, index_ray, locations = _intersectors(loaded, frame).intersects_id(
        origins, flat, multiple_hits=False, return_locations=True)
    if pixels is not None:
        index_ray = np.asarray(pixels)[index_ray]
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
