"""Camera and light geometry: look-at, perspective, normal matrix, automatic framing, default rig.

All matrices are float64, row-major (NumPy convention), and act on column vectors:
``clip = P @ V @ M @ [x, y, z, 1]``. The renderer transposes them for GL.
"""

from __future__ import annotations

import numpy as np

from .scene import Camera, Light, Scene


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(3,) a × b, the products np.cross forms in its order, without its per-call set-up (a
    tenth of a millisecond a frame for the two of look_at)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray) -> np.ndarray:
    """(4, 4) view matrix taking world space to eye space (camera at origin looking down -z)."""
    forward = target - eye
    forward = forward / np.linalg.norm(forward)
    side = _cross(forward, up)
    side = side / np.linalg.norm(side)
    true_up = _cross(side, forward)
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = side, true_up, -forward
    view[:3, 3] = -view[:3, :3] @ eye
    return view


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """(4, 4) standard OpenGL perspective projection (gluPerspective)."""
    f = 1.0 / np.tan(np.radians(fov_y_deg) / 2.0)
    proj = np.zeros((4, 4))
    proj[0, 0] = f / aspect
    proj[1, 1] = f
    proj[2, 2] = (far + near) / (near - far)
    proj[2, 3] = 2.0 * far * near / (near - far)
    proj[3, 2] = -1.0
    return proj


def normal_matrix(model: np.ndarray) -> np.ndarray:
    """(3, 3) inverse-transpose of the model matrix's upper 3x3: object normals to world."""
    return np.linalg.inv(model[:3, :3]).T


def bounding_sphere(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre (3,) and radius of a sphere around (N, 3) points: bounding-box centre, farthest point."""
    centre = (points.min(axis=0) + points.max(axis=0)) / 2.0
    radius = float(np.max(np.linalg.norm(points - centre, axis=1)))
    return centre, max(radius, 1e-9)


#: Direction from the model's centre to the automatic camera (a little above, in front).
FRAME_DIRECTION = np.array([0.45, 0.4, 1.0]) / np.linalg.norm([0.45, 0.4, 1.0])

#: Share of the image the automatic camera's projected bounding box fills on its binding axis.
FRAME_FILL = 0.8

#: Closest the automatic camera comes to the model's nearest point, times its half-diagonal: a
#: model the camera cannot fill FRAME_FILL with from further away (a rod seen end-on, a point)
#: is framed from here instead, so depth precision and the near plane stay sane.
MIN_NEAREST_DEPTH = 0.05

_UP = np.array([0.0, 1.0, 0.0])
#: Rows: the automatic view's side, up and back axes (the view matrix's rotation, the same for any
#: eye on the FRAME_DIRECTION ray; taken from look_at itself so the two agree to the last bit).
_FRAME_ROTATION = look_at(FRAME_DIRECTION, np.zeros(3), _UP)[:3, :3]


def _centre_axis(lateral: np.ndarray, inv_depth: np.ndarray, lo: float, hi: float, guess: float) -> float:
    """The eye coordinate e that centres one image axis: max + min of (lateral - e) * inv_depth = 0.

    lateral and inv_depth are (N,) float64 (points' coordinate on the axis, 1 / their depth).
    f(e) = max + min is piecewise linear and strictly decreasing, with f(lo) >= 0 >= f(hi); each
    step solves the two active pieces exactly (Newton on a piecewise-linear function lands in a
    few steps) and falls back to bisection when that step leaves the bracket.
    """
    scaled = lateral * inv_depth
    g = np.empty_like(scaled)  # reused: allocation is a good share of a pass at 1M points
    e = min(max(guess, lo), hi)
    for _ in range(60):
        np.multiply(inv_depth, -e, out=g)
        g += scaled
        i, j = int(np.argmax(g)), int(np.argmin(g))
        f = g[i] + g[j]
        if f == 0.0 or abs(f) <= 1e-13 * (g[i] - g[j]):
            return e
        if f > 0.0:
            lo = e
        else:
            hi = e
        step = (scaled[i] + scaled[j]) / (inv_depth[i] + inv_depth[j])
        nxt = step if lo < step < hi else 0.5 * (lo + hi)
        if nxt == e:  # the bracket has shrunk to one float
            return e
        e = nxt
    return e


def frame_camera(points: np.ndarray, width: int, height: int, fov_y: float = 45.0) -> Camera:
    """The automatic camera for (N, 3) float64 world points drawn at width x height pixels.

    It looks along -FRAME_DIRECTION with up +y and vertical field of view fov_y. Projected with
    this module's look_at and perspective, the points' bounding box in pixels (min/max of their
    projected x and y) is centred in the image, and max(extent_x / width, extent_y / height) is
    FRAME_FILL, whatever the model's proportions. Exception: a model that could only fill that
    much from closer than MIN_NEAREST_DEPTH half-diagonals (a point, a rod seen end-on) is framed
    from that depth, centred, and fills less. near / far are 0.5 / 1.5 times the nearest /
    farthest point's depth, so no point is clipped.

    How: in view coordinates (X side, Y up, Z back) a point sits inside the frustum of half-slope
    t on the x axis when |X - ex| <= t (ez - Z): two half-spaces linear in the eye (ex, ez). The
    tightest eye with every point inside, touching both planes, is closed form (max of X + t Z,
    min of X - t Z); the axis that needs the farther eye binds, and the other axis, whose points
    then lie strictly inside, is re-centred at that distance (:func:`_centre_axis`). Vectorised:
    a few passes over the points.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
        raise ValueError(f"points: expected an (N, 3) array with N >= 1; got shape {pts.shape}")
    if width <= 0 or height <= 0:
        raise ValueError(f"width, height: expected positive sizes; got {width}x{height}")
    # (N,) side, up and back coordinates (depth = ez - Z), the contiguous rows of one (3, N)
    # product: reductions over an (N, 3) array's axis 0 are an order of magnitude slower.
    x, y, z = _FRAME_ROTATION @ pts.T
    lo = np.array([x.min(), y.min(), z.min()])
    hi = np.array([x.max(), y.max(), z.max()])
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):  # min/max carry any NaN or inf through
        raise ValueError("points: expected finite coordinates; got NaN or infinity")
    # Size scale for the nearest-depth floor: the half-diagonal, floored at what float64 still
    # resolves at these coordinates (a single point has none, and 1e6-scale offsets lose bits).
    half_diagonal = float(np.linalg.norm(hi - lo)) / 2.0
    scale = max(half_diagonal, 1e-9 * max(1.0, float(np.max(np.abs(np.concatenate([lo, hi]))))))
    slope_y = FRAME_FILL * np.tan(np.radians(fov_y) / 2.0)  # NDC y = +-FRAME_FILL at |Y / depth| = slope_y
    slope_x = slope_y * width / height

    work = np.empty_like(z)  # one scratch vector for the four half-space sums

    def tight_eye(lateral: np.ndarray, slope: float) -> tuple[float, float]:
        top = float(np.add(lateral, np.multiply(z, slope, out=work), out=work).max())
        bottom = float(np.subtract(lateral, np.multiply(z, slope, out=work), out=work).min())
        return (top + bottom) / 2.0, (top - bottom) / (2.0 * slope)

    ex, ez_x = tight_eye(x, slope_x)
    ey, ez_y = tight_eye(y, slope_y)
    ez = max(ez_x, ez_y, float(hi[2]) + MIN_NEAREST_DEPTH * scale)
    inv_depth = 1.0 / (ez - z)
    ex = _centre_axis(x, inv_depth, float(lo[0]), float(hi[0]), ex)
    ey = _centre_axis(y, inv_depth, float(lo[1]), float(hi[1]), ey)
    nearest, farthest = ez - float(hi[2]), ez - float(lo[2])
    eye = _FRAME_ROTATION.T @ np.array([ex, ey, ez])
    # Target on the view axis, mid-depth: only its direction from the eye matters to look_at.
    target = eye - FRAME_DIRECTION * ((nearest + farthest) / 2.0)
    return Camera(eye=eye, target=target, up=_UP.copy(), fov_y=fov_y, near=0.5 * nearest, far=1.5 * farthest)


def default_lights(centre: np.ndarray, radius: float) -> tuple[Light, ...]:
    """The three-light rig (key, fill, rim) placed and attenuated relative to the bounding sphere,
    so a model looks the same at any scale."""
    attenuation = np.array([1.0, 0.02 / radius, 0.005 / radius**2])

    def light(offset: list[float], amb: float, diff: float, spec: float) -> Light:
        return Light(
            position=centre + radius * np.asarray(offset, dtype=np.float64),
            ambient=np.full(3, amb), diffuse=np.full(3, diff), specular=np.full(3, spec),
            attenuation=attenuation.copy(),
        )

    return (
        light([2.0, 2.5, 3.5], 0.05, 0.8, 0.9),  # key: front right, above
        light([-3.0, 1.0, 2.0], 0.03, 0.3, 0.1),  # fill: front left
        light([0.0, 2.0, -4.0], 0.02, 0.4, 0.5),  # rim: behind
    )


def resolve_view(scene: Scene, world_points: np.ndarray) -> tuple[Camera, tuple[Light, ...]]:
    """The scene's camera and lights, or the automatic ones for (N, 3) world points: the camera
    framed on the points themselves (:func:`frame_camera`), the lights on their bounding sphere."""
    camera = scene.camera or frame_camera(world_points, scene.width, scene.height)
    if scene.lights is not None:
        return camera, scene.lights
    return camera, default_lights(*bounding_sphere(world_points))
