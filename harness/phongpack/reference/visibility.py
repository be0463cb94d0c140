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

from ..choices import VISIBILITY_SOURCES
from ..errors import PhongpackError
from ..model.frame import Frame, world_points
from ..model.meshes import LoadedMesh

SOURCES = VISIBILITY_SOURCES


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


def plane_barycentrics(loaded: LoadedMesh, frame: Frame, pixels: np.ndarray, triangles: np.ndarray,
                       offset: "tuple[float | np.ndarray, float | np.ndarray]" = (0.0, 0.0)) -> np.ndarray:
    """(K, 3) float64 barycentrics of the points where the camera rays through pixels (K,) (flat
    indices), moved by ``offset`` = (dx, dy) pixels right and down (numbers, or (K,) arrays),
    meet the planes of triangles (K,): inside the triangle, or on its plane beyond an edge (the
    interpolation extended linearly). A ray in a triangle's plane (an edge-on triangle) gets the
    barycentrics of a point far along it, never a division by zero."""
    positions = world_positions(loaded, frame)
    corners = loaded.faces[triangles]
    a, b, c = (positions[corners[:, k]] for k in range(3))
    eye, d = pixel_rays(frame, pixels, offset)
    e1, e2 = b - a, c - a
    pvec = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, pvec)
    det = np.where(np.abs(det) < 1e-300, 1e-300, det)
    tvec = eye - a
    u = np.einsum("ij,ij->i", tvec, pvec) / det
    w = np.einsum("ij,ij->i", d, np.cross(tvec, e1)) / det
    return np.stack([1.0 - u - w, u, w], axis=1)


@dataclass(frozen=True)
class Alternatives:
    """Other triangles some pixels may rightly show, one entry each: pixel ``at[j]`` (an index
    into the pixels asked about) may show ``triangle[j]`` at ``barycentric[j]``."""

    at: np.ndarray  # (J,) int64
    triangle: np.ndarray  # (J,) int64
    barycentric: np.ndarray  # (J, 3) float64

    @staticmethod
    def join(parts: "list[Alternatives]") -> "Alternatives":
        """One set holding the entries of all ``parts``."""
        if not parts:
            return Alternatives(np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros((0, 3)))
        return Alternatives(np.concatenate([p.at for p in parts]), np.concatenate([p.triangle for p in parts]),
                            np.concatenate([p.barycentric for p in parts]))


def _twin_groups(loaded: LoadedMesh, models: tuple[np.ndarray, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Faces grouped by their corners in world space: ((F,) group of each face, (G,) faces per
    group, (F,) the faces ordered by group)."""
    world = world_points(loaded, models)
    faces = loaded.faces
    # Each face's corners as three (x, y, z) records, sorted: equal keys <=> the same corners.
    records = np.ascontiguousarray(world[faces]).view([("x", "f8"), ("y", "f8"), ("z", "f8")]).reshape(len(faces), 3)
    keys = np.sort(records, axis=1).view(np.float64).reshape(len(faces), 9)
    _, group, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    group = group.reshape(-1)
    return group, counts, np.argsort(group, kind="stable")


_twins = LastOf(_twin_groups)


def twin_alternatives(loaded: LoadedMesh, frame: Frame, triangles: np.ndarray, barycentric: np.ndarray,
                      most: int = 3) -> Alternatives:
    """The other triangles with the very same corners as each of triangles (K,) (a scan's
    duplicated faces, often with opposite windings), at most ``most`` per pixel, at the same
    point (``barycentric`` (K, 3) in the pixel's own triangle).

    Twins tie exactly in depth only on paper: the rasteriser interpolates each one's depth from
    its own vertex order, so float rounding decides between them pixel by pixel, and a ray may
    rightly pick either.
    """
    import trimesh

    group, counts, order = _twins(loaded, frame)
    triangles = np.asarray(triangles)
    size = counts[group[triangles]]
    shared = np.flatnonzero(size > 1)
    if not len(shared):
        return Alternatives.join([])
    world = world_positions(loaded, frame)
    faces = loaded.faces
    hit = triangles[shared]
    size = size[shared]
    starts = np.searchsorted(group[order], group[hit])
    points = np.einsum("nk,nkj->nj", np.asarray(barycentric)[shared], world[faces[hit]])
    position = np.empty(len(order), dtype=np.int64)
    position[order] = np.arange(len(order))
    own = position[hit] - starts  # the pixel's triangle's place in its group
    parts = []
    for j in range(min(most, int(size.max()) - 1)):
        # The j-th member of each pixel's group other than its own triangle.
        ok = np.flatnonzero(j < size - 1)
        member = order[starts[ok] + j + (j >= own[ok])]
        parts.append(Alternatives(shared[ok], member,
                                  trimesh.triangles.points_to_barycentric(world[faces[member]], points[ok])))
    return Alternatives.join(parts)


def as_visibilities(found: Alternatives, pixels: np.ndarray, vis: Visibility) -> list[Visibility]:
    """``found`` (alternatives of pixels (K,), flat indices) as whole-image visibilities shaped as
    ``vis``: the k-th of each pixel's alternatives in the k-th image, triangle -1 where a pixel
    has no k-th."""
    rank = np.zeros(len(found.at), dtype=np.int64)
    seen = np.zeros(len(pixels), dtype=np.int64)
    for j, at in enumerate(found.at.tolist()):
        rank[j] = seen[at]
        seen[at] += 1
    out = []
    for k in range(int(seen.max()) if len(pixels) else 0):
        pick = rank == k
        triangle = np.full(vis.triangle.size, -1, dtype=np.int64)
        barycentric = np.zeros((vis.triangle.size, 3))
        triangle[pixels[found.at[pick]]] = found.triangle[pick]
        barycentric[pixels[found.at[pick]]] = found.barycentric[pick]
        out.append(Visibility(triangle=triangle.reshape(vis.triangle.shape),
                              barycentric=barycentric.reshape(vis.barycentric.shape), source=vis.source))
    return out


def coincident_twins(loaded: LoadedMesh, frame: Frame, vis: Visibility, most: int = 3) -> list[Visibility]:
    """:func:`twin_alternatives` of every covered pixel of ``vis``, as whole-image visibilities:
    up to ``most``, one per extra twin (triangle -1 where a pixel has none)."""
    pixels = np.flatnonzero(vis.covered)
    found = twin_alternatives(loaded, frame, vis.triangle.reshape(-1)[pixels],
                              vis.barycentric.reshape(-1, 3)[pixels], most)
    return as_visibilities(found, pixels, vis)


#: Depth-buffer steps (of 2^-24, a 24-bit depth buffer's) within which two surfaces tie: one
#: step of quantisation, float32 rounding of the interpolated depth on top.
DEPTH_TIE_STEPS = 8


def _nearby_index(loaded: LoadedMesh, models: tuple[np.ndarray, ...]):
    """What :func:`nearby_alternatives` searches: per size class of face (the largest distance
    from centroid to corner, in powers of two) a k-d tree of the centroids, the faces, and that
    class's largest such distance; and which faces have an area (a plane)."""
    from scipy.spatial import cKDTree

    world = world_points(loaded, models)
    corners = world[loaded.faces]  # (F, 3, 3)
    solid = np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1) > 0
    centroid = corners.mean(axis=1)
    reach = np.linalg.norm(corners - centroid[:, None], axis=2).max(axis=1)
    size_class = np.floor(np.log2(np.maximum(reach, 1e-300))).astype(np.int64)
    classes = []
    for c in np.unique(size_class):
        members = np.flatnonzero(size_class == c)
        classes.append((cKDTree(centroid[members]), members, float(reach[members].max())))
    return classes, solid


_nearby = LastOf(_nearby_index)


def nearby_alternatives(loaded: LoadedMesh, frame: Frame, pixels: np.ndarray, triangles: np.ndarray,
                        barycentric: np.ndarray, within_px: float) -> Alternatives:
    """Other faces the rasteriser may rightly show at pixels (K,) whose rays hit triangles (K,)
    at barycentrics (K, 3), found near the hit point: faces whose plane the pixel centre's ray
    meets no farther than the depth buffer's resolution behind the hit, at a point inside the
    face or within ``within_px`` pixels of it on the screen.

    That is two things a ray cannot decide. Coplanar, overlapping faces of different parts of a
    model (a CAD assembly, a boolean test) z-fight: the GPU keeps one or the other pixel by pixel
    as the rounding of each one's depth decides. And a face thinner than a pixel whose edge passes
    by the centre, next to the face the ray hit (a crack or T-junction of a scan, a sliver), may be
    rasterised over it; rays moved a fraction of a pixel can step over such a face. The
    resolution at eye depth z is DEPTH_TIE_STEPS * 2^-24 * z^2 (1/near - 1/far), a 24-bit depth
    buffer's steps there. Only faces within their own size of the hit point are looked at: one
    far in front whose edge passes by the centre is what :func:`edge_alternatives` finds."""
    classes, solid = _nearby(loaded, frame)
    world = world_positions(loaded, frame)
    triangles = np.asarray(triangles)
    faces = loaded.faces
    points = np.einsum("nk,nkj->nj", np.asarray(barycentric), world[faces[triangles]])
    eye = np.asarray(frame.camera.eye, dtype=np.float64)
    forward = -frame.view[2, :3]
    depth = (points - eye) @ forward
    near, far = frame.camera.near, frame.camera.far
    tolerance = DEPTH_TIE_STEPS * 2.0 ** -24 * depth ** 2 * (1.0 / near - 1.0 / far)
    # A pixel's footprint in world units at that depth, for the search radius.
    pixel_size = depth * 2.0 / (frame.projection[1, 1] * frame.height)
    at_list, tri_list = [], []
    for tree, members, reach in classes:
        for k, found in enumerate(tree.query_ball_point(points, reach + tolerance + within_px * pixel_size)):
            if found:
                at_list.append(np.full(len(found), k, dtype=np.int64))
                tri_list.append(members[np.asarray(found, dtype=np.int64)])
    if not at_list:
        return Alternatives.join([])
    at, other = np.concatenate(at_list), np.concatenate(tri_list)
    keep = (other != triangles[at]) & solid[other]
    at, other = at[keep], other[keep]
    if not len(at):
        return Alternatives.join([])
    pixel = np.asarray(pixels)[at]
    bary = plane_barycentrics(loaded, frame, pixel, other)
    there = np.einsum("nk,nkj->nj", bary, world[faces[other]])
    seen_depth = (there - eye) @ forward
    # Within within_px of the face: each barycentric at least -within_px times its change per pixel.
    step = np.zeros(len(at))
    for offset in ((1.0, 0.0), (0.0, 1.0)):
        step = np.maximum(step, np.abs(plane_barycentrics(loaded, frame, pixel, other, offset) - bary).max(axis=1))
    keep = ((bary >= -within_px * step[:, None] - 1e-12).all(axis=1)
            & (seen_depth <= depth[at] + tolerance[at]) & (seen_depth >= near))
    return Alternatives(at[keep], other[keep], bary[keep])


#: Rays cast per call into Embree: the working arrays of one call stay a few tens of MB.
RAY_CHUNK = 1 << 19


def cast_rays(loaded: LoadedMesh, frame: Frame, pixels: np.ndarray,
              offset: "tuple[float | np.ndarray, float | np.ndarray]" = (0.0, 0.0)
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The first surface along the camera rays through pixels (K,) (flat indices, row 0 at the
    top), moved by ``offset`` pixels right and down: ((K,) bool hit, (K,) int64 triangle, -1 where
    none, (K, 3) float64 barycentrics). Hits in front of the near plane or past the far plane are
    misses, as the GPU clips them."""
    import trimesh

    if not trimesh.ray.has_embree:
        raise PhongpackError("visibility raycast: needs embreex (pip install embreex)")
    pixels = np.asarray(pixels)
    triangle = np.full(len(pixels), -1, dtype=np.int64)
    barycentric = np.zeros((len(pixels), 3))
    if not len(pixels):
        return triangle >= 0, triangle, barycentric
    world = world_positions(loaded, frame)
    eye, directions = pixel_rays(frame, pixels, offset)
    origins = np.broadcast_to(eye, directions.shape)
    index_tri, index_ray, locations = _intersectors(loaded, frame).intersects_id(
        origins, directions, multiple_hits=False, return_locations=True)
    # The GPU clips at the near and far planes: depth along the view axis must lie between them.
    forward = frame.view[2, :3] * -1.0
    depth = (locations - eye) @ forward
    keep = (depth >= frame.camera.near) & (depth <= frame.camera.far)
    index_tri, index_ray, locations = index_tri[keep], index_ray[keep], locations[keep]
    triangle[index_ray] = index_tri
    if len(index_tri):
        barycentric[index_ray] = trimesh.triangles.points_to_barycentric(world[loaded.faces[index_tri]], locations)
    return triangle >= 0, triangle, barycentric


def edge_alternatives(loaded: LoadedMesh, frame: Frame, pixels: np.ndarray, triangles: np.ndarray,
                      offset_px: float) -> Alternatives:
    """The triangles across edges within ``offset_px`` of the centres of pixels (K,), whose own
    triangles are triangles (K,): the rays through each centre moved ``offset_px`` left, right, up
    and down, kept where they hit another triangle, at the point where the unmoved ray meets that
    triangle's plane (just beyond its edge: what the rasteriser shades if it gives it the pixel)."""
    parts = []
    for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        hit, other, _ = cast_rays(loaded, frame, pixels, (dx * offset_px, dy * offset_px))
        at = np.flatnonzero(hit & (other != triangles))
        if len(at):
            parts.append(Alternatives(at, other[at], plane_barycentrics(loaded, frame, pixels[at], other[at])))
    return Alternatives.join(parts)


def raycast_visibility(loaded: LoadedMesh, frame: Frame, pixels: np.ndarray | None = None) -> Visibility:
    """Visibility from CPU rays (trimesh + Embree); hits outside [near, far] count as misses.

    ``pixels``: (K,) flat pixel indices (row-major, row 0 at the top) to cast; the others are
    left uncovered. None casts every pixel (RAY_CHUNK at a time).
    """
    h, w = frame.height, frame.width
    triangle = np.full(h * w, -1, dtype=np.int64)
    barycentric = np.zeros((h * w, 3))
    pixels = np.arange(h * w) if pixels is None else np.asarray(pixels)
    for start in range(0, len(pixels), RAY_CHUNK):
        chunk = pixels[start:start + RAY_CHUNK]
        _, triangle[chunk], barycentric[chunk] = cast_rays(loaded, frame, chunk)
    return Visibility(triangle=triangle.reshape(h, w), barycentric=barycentric.reshape(h, w, 3), source="raycast")
