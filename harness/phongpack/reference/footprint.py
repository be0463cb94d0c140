"""The footprint allowance: how far the point the GPU shades at a pixel may lie from the point the
oracle shades there, and how much the equation's own colour changes within that distance.

The GPU interpolates every attribute in float32. Its rounding moves the point a fragment is
shaded at by a fraction of a pixel, and by more at some pixels than at others:

- the plane equations are anchored at the framebuffer origin (Mesa's llvmpipe says so in its
  setup code: a0, the attribute's value at (0, 0), is formed by extrapolating from a vertex, and
  then extrapolated back), so a rounding relative to the value there is a shift of about
  float32's unit roundoff times the pixel's distance from the origin: ``R = x + y`` in window
  coordinates, which grows with the image;
- each attribute's gradient is formed from differences of its vertex values and of the
  vertices' window coordinates, which cancel on a thin triangle: the gradient's relative
  rounding is about the unit roundoff times the triangle's sliver factor ``S`` (its longest
  window-space edge squared over twice its window-space area), and it is carried over the
  triangle's extent ``L`` (that edge, in pixels);
- with ``raycast`` visibility the oracle's point is the ray's, exact, and the GPU's carries one
  interpolation's rounding instead of the difference of two (the ID pass's and the image's):
  measured, it needs no more. The rasteriser's snapping of vertices to its sub-pixel grid decides
  which triangle covers a pixel next to an edge (raycast admits the triangle across it) but not,
  on llvmpipe, where the pixel is shaded.

So the GPU's point lies within

    s = EPS32 * (C_ORIGIN * R + C_SHAPE * S * L)     (pixels; at most L and MAX_SHIFT_PX)

of the pixel centre's, on the triangle's plane, and the allowance at a pixel is the largest
change of the oracle's colour between the pixel centre's point and the points s away in eight
directions (at a sub-pixel distance the colour changes monotonically but where the equation
jumps, so that is the largest change within s), plus the largest change when the interpolated normal alone turns as far as its
components' own roundings can turn it (:func:`normal_turn`; :func:`allowance`). That change is
whatever the equation does there: a fast
highlight, a texel edge of a map, a sharp edge of the environment seen in a mirror, the n.l gate
or a spot's cut-off crossed within s. On the pixels where the colour hardly changes (most of
them) the allowance is next to nothing, and a bug that changes the colour by more than the
equation changes within s still shows. The constants come from bench/measure_env_error.py
(docs/oracle.md, "The footprint allowance").
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..model.frame import Frame
from ..model.meshes import LoadedMesh
from .visibility import plane_barycentrics, world_positions

if TYPE_CHECKING:  # pragma: no cover
    from .oracle import PixelShader

#: float32's unit roundoff (half the spacing of floats at 1).
EPS32 = 2.0 ** -24
#: Units of EPS32 per pixel of distance from the framebuffer origin, and per unit of sliver
#: factor times pixel of extent. bench/measure_env_error.py over the bundled and real models at
#: 256 to 4096 px and the trimesh project's test models (106 that load) at 512 px, both sources and
#: every variant: the shift the worst image needs (its third largest, check allows two stray
#: pixels) is at most 0.39 of this rule's (gpu; raycast 0.23): 2.6 times the largest need.
C_ORIGIN = 4.0
C_SHAPE = 16.0
#: The most any pixel's shift may be (pixels): no image measured needs more but for its two
#: stray pixels (the largest third need is 0.07 px), and a sliver's shape term can reach
#: pixels, where its plane would show anything.
MAX_SHIFT_PX = 0.25
#: Directions probed around the pixel centre.
PROBES = 8


def window_shape(loaded: LoadedMesh, frame: Frame, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The window-space shape of triangles (K,): ((K,) sliver factor, longest edge squared over
    twice the area, 1.15 for an equilateral triangle and inf for one seen edge-on; (K,) longest
    edge in pixels). A triangle with a corner in front of the near plane is clipped by the GPU
    into pieces whose shape is not this one: it gets a sliver factor of 0 (the origin term alone)."""
    world = world_positions(loaded, frame)
    corners = world[loaded.faces[np.asarray(triangles)]]  # (K, 3, 3)
    clip = np.concatenate([corners, np.ones(corners.shape[:2] + (1,))], axis=-1) @ (frame.projection @ frame.view).T
    w = clip[..., 3]
    ahead = ((clip[..., 2] >= -w) & (w > 0)).all(axis=1)  # GL clips at z_clip = -w, the near plane
    xy = clip[..., :2] / np.where(w > 0, w, 1.0)[..., None]
    xy = (xy + 1.0) * 0.5 * np.array([frame.width, frame.height], dtype=np.float64)
    edges = xy[:, [1, 2, 0]] - xy  # (K, 3, 2)
    twice_area = np.abs(edges[:, 0, 0] * edges[:, 2, 1] - edges[:, 0, 1] * edges[:, 2, 0])
    longest = np.sqrt((edges ** 2).sum(axis=-1).max(axis=1))
    with np.errstate(divide="ignore", invalid="ignore"):
        sliver = np.where(twice_area > 0, longest ** 2 / np.where(twice_area > 0, twice_area, 1.0), np.inf)
    sliver[~ahead] = 0.0
    longest[~ahead] = 0.0
    return sliver, longest


def shift_px(loaded: LoadedMesh, frame: Frame, pixels: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(K,) how far (pixels) the point the GPU shades at pixels (K,) (flat indices, row 0 at the
    top) on triangles (K,) may lie from the oracle's (module text), with either visibility."""
    rows, cols = np.divmod(np.asarray(pixels), frame.width)
    origin = (cols + 0.5) + (frame.height - rows - 0.5)  # window x + y: GL's origin is the bottom left
    sliver, longest = window_shape(loaded, frame, triangles)
    with np.errstate(invalid="ignore"):
        shape = np.where(np.isfinite(sliver), sliver * longest, np.inf)
    shift = EPS32 * (C_ORIGIN * origin + C_SHAPE * shape)
    # Beyond the triangle's own extent the plane shows nothing the triangle could, and beyond
    # MAX_SHIFT_PX nothing was measured to need it.
    return np.minimum(np.minimum(shift, np.maximum(longest, EPS32 * C_ORIGIN * origin)), MAX_SHIFT_PX)


def normal_turn(shader: "PixelShader", pixels: np.ndarray, triangles: np.ndarray, barycentric: np.ndarray,
                shift: np.ndarray) -> np.ndarray:
    """(K,) how far (radians, at most pi) the GPU's interpolated normal may turn at these pixels.

    Each component of the normal is interpolated with its own rounding, of about ``shift``
    pixels' worth of that component's change, so the error is a vector of length up to
    shift x |the unnormalised normal's gradient| (per pixel, over components and screen
    directions), and its direction turns by that over the normal's length. On most pixels that
    is next to nothing; where the interpolated normal nearly vanishes (vertex normals of zero
    length in the file, or opposite ones) it is large, and the normal's direction there is
    float32's noise."""
    loaded, frame = shader.loaded, shader.frame
    corners = shader.normals[loaded.faces[triangles]]  # (K, 3 corners, 3)
    centre = plane_barycentrics(loaded, frame, pixels, triangles)
    normal = np.einsum("nk,nkj->nj", barycentric, corners)
    grad = np.zeros(len(pixels))
    for offset in ((1.0, 0.0), (0.0, 1.0)):
        step = plane_barycentrics(loaded, frame, pixels, triangles, offset) - centre
        grad += np.square(np.einsum("nk,nkj->nj", step, corners)).sum(axis=1)
    length = np.linalg.norm(normal, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        turn = np.where(length > 0, shift * np.sqrt(grad) / length, np.pi)
    return np.minimum(np.nan_to_num(turn, nan=np.pi), np.pi)


def allowance(shader: "PixelShader", pixels: np.ndarray, triangles: np.ndarray, barycentric: np.ndarray,
              shift: np.ndarray, colour: np.ndarray | None = None) -> np.ndarray:
    """(K,) what the GPU's sub-pixel error may change the colour of pixels (K,) by: the largest
    max-channel change of the oracle's colour from the point at barycentrics (K, 3) on triangles
    (K,) to the points ``shift`` (K,) pixels away on the same planes, in PROBES directions; plus,
    for the variants that interpolate the normal, the largest change when the normal alone turns
    by :func:`normal_turn` (four probes about two axes perpendicular to it). ``colour`` (K, 3):
    the oracle's colour at the points, if known.
    """
    loaded, frame = shader.loaded, shader.frame
    pixels = np.asarray(pixels)
    if not len(pixels):
        return np.zeros(0)
    if colour is None:
        colour = shader.shade(pixels, triangles, barycentric).colour
    # The probes are moved from the given point (the ID pass's or the ray's), not from the exact
    # centre: the difference of the planes' barycentrics is what a move on the screen does.
    centre = plane_barycentrics(loaded, frame, pixels, triangles)
    moved_by = np.zeros(len(pixels))
    for k in range(PROBES):
        angle = 2.0 * np.pi * k / PROBES
        moved = plane_barycentrics(loaded, frame, pixels, triangles, (shift * np.cos(angle), shift * np.sin(angle)))
        probe = shader.shade(pixels, triangles, barycentric + (moved - centre)).colour
        moved_by = np.maximum(moved_by, np.abs(probe - colour).max(axis=1))
    if shader.shading == "gouraud":
        return moved_by
    angle = normal_turn(shader, pixels, triangles, barycentric, shift)
    turned = np.flatnonzero(angle > 1e-9)  # below that no colour moves by a measurable amount
    turned_by = np.zeros(len(pixels))
    if len(turned):
        normal = np.einsum("nk,nkj->nj", barycentric[turned], shader.normals[loaded.faces[triangles[turned]]])
        other = np.where(np.abs(normal[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
        first = np.cross(normal, other)
        first /= np.maximum(np.linalg.norm(first, axis=1, keepdims=True), 1e-300)
        second = np.cross(normal, first)
        second /= np.maximum(np.linalg.norm(second, axis=1, keepdims=True), 1e-300)
        for axis in (first, second):
            for sign in (1.0, -1.0):
                probe = shader.shade(pixels[turned], triangles[turned], barycentric[turned],
                                     turn=(axis, sign * angle[turned])).colour
                turned_by[turned] = np.maximum(turned_by[turned], np.abs(probe - colour[turned]).max(axis=1))
    return moved_by + turned_by
