"""Camera and light geometry: look-at, perspective, normal matrix, automatic framing, default rig.

All matrices are float64, row-major (NumPy convention), and act on column vectors:
``clip = P @ V @ M @ [x, y, z, 1]``. The renderer transposes them for GL.
"""

from __future__ import annotations

import numpy as np

from .scene import Camera, Light, Scene


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray) -> np.ndarray:
    """(4, 4) view matrix taking world space to eye space (camera at origin looking down -z)."""
    forward = target - eye
    forward = forward / np.linalg.norm(forward)
    side = np.cross(forward, up)
    side = side / np.linalg.norm(side)
    true_up = np.cross(side, forward)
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


def frame_camera(centre: np.ndarray, radius: float, aspect: float, fov_y: float = 45.0) -> Camera:
    """A camera that fits the bounding sphere in view whatever the aspect ratio."""
    half = np.radians(fov_y) / 2.0
    half_narrow = min(half, np.arctan(np.tan(half) * aspect))
    distance = radius / np.sin(half_narrow) * 1.05
    eye = centre + FRAME_DIRECTION * distance
    near = max(distance - radius * 1.5, distance * 1e-3)
    far = distance + radius * 1.5
    return Camera(eye=eye, target=centre.copy(), up=np.array([0.0, 1.0, 0.0]), fov_y=fov_y, near=near, far=far)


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
    """The scene's camera and lights, or the automatic ones framed on (N, 3) world points."""
    centre, radius = bounding_sphere(world_points)
    camera = scene.camera or frame_camera(centre, radius, scene.width / scene.height)
    lights = scene.lights if scene.lights is not None else default_lights(centre, radius)
    return camera, lights
