"""A scene resolved against its mesh: the concrete matrices, material and lights of one frame.

Both shading halves read the same :class:`Frame`: the GPU renderer uploads it as uniforms and
the CPU oracle evaluates the equation from it, so they can only differ in the shading itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import look_at, normal_matrix, perspective, resolve_view
from ..errors import SceneError, opt
from .meshes import LoadedMesh
from .scene import Camera, Light, Material, Scene


@dataclass(frozen=True)
class Frame:
    """Everything needed to shade one image of one mesh; float64, row-major matrices."""

    model: np.ndarray  # (4, 4) object -> world
    view: np.ndarray  # (4, 4) world -> eye
    projection: np.ndarray  # (4, 4) eye -> clip
    normal_matrix: np.ndarray  # (3, 3) inverse-transpose of model[:3, :3]
    camera: Camera
    material: Material
    lights: tuple[Light, ...]
    width: int
    height: int
    background: np.ndarray  # (3,)


def resolve_frame(loaded: LoadedMesh, scene: Scene, max_lights: int) -> Frame:
    """Fill the scene's automatic parts from the mesh and check the light count.

    Material precedence: the scene's, else the model file's (OBJ/MTL), else the grey default.
    """
    model = scene.model_matrix
    if scene.camera is not None and scene.lights is not None:
        camera, lights = scene.camera, scene.lights  # nothing automatic: skip the bounding sphere
    else:
        camera, lights = resolve_view(scene, loaded.positions @ model[:3, :3].T + model[:3, 3])
    if len(lights) > max_lights:
        raise SceneError(
            f"lights: {len(lights)} lights given but MAX_LIGHTS is {max_lights}; raise it with "
            f"{opt('max_lights', len(lights))}"
        )
    material = scene.material or loaded.material or Material()
    return Frame(
        model=model,
        view=look_at(camera.eye, camera.target, camera.up),
        projection=perspective(camera.fov_y, scene.width / scene.height, camera.near, camera.far),
        normal_matrix=normal_matrix(model),
        camera=camera,
        material=material,
        lights=tuple(lights),
        width=scene.width,
        height=scene.height,
        background=scene.background,
    )
