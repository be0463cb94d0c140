"""A scene resolved against its mesh: the concrete matrices, material and lights of one frame.

Both shading halves read the same :class:`Frame`: the GPU renderer uploads it as uniforms and
the CPU oracle evaluates the equation from it, so they can only differ in the shading itself.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .camera import look_at, normal_matrix, perspective, resolve_view
from ..errors import SceneError, opt
from .meshes import LoadedMesh, suspicious
from .scene import (BACK_MATERIAL_KEYS, DEFAULT_ENVIRONMENT, DEFAULT_LIGHTING, DEFAULT_OUTPUT, GL_EXPONENT_MAX,
                    MATERIAL_KEYS, Camera, Environment, Light, Lighting, Material, Output, Scene)


@dataclass(frozen=True)
class Frame:
    """Everything needed to shade one image of one mesh; float64, row-major matrices."""

    model: np.ndarray  # (4, 4) object -> world
    view: np.ndarray  # (4, 4) world -> eye
    projection: np.ndarray  # (4, 4) eye -> clip
    normal_matrix: np.ndarray  # (3, 3) inverse-transpose of model[:3, :3]
    camera: Camera
    materials: tuple[Material, ...]  # one per LoadedMesh.materials, the scene's keys applied
    lights: tuple[Light, ...]
    width: int
    height: int
    background: np.ndarray  # (3,)
    primitive_models: tuple[np.ndarray, ...] = ()  # (4, 4) per primitive: model @ its node transform
    environment: Environment = DEFAULT_ENVIRONMENT  # what mirror, glass and reflectivity see
    lighting: Lighting = DEFAULT_LIGHTING  # the equation and its model-wide settings
    # One per material: what back faces are lit with under two-sided lighting (None: one-sided).
    back_materials: tuple[Material, ...] | None = None
    output: Output = DEFAULT_OUTPUT  # what the lit programs do to the colour before they write it

    def back_material(self, index: int) -> Material:
        """The material back faces of material ``index`` are lit with (the front one when one-sided)."""
        return self.back_materials[index] if self.back_materials is not None else self.materials[index]

    @property
    def viewer(self) -> np.ndarray:
        """(4,) float64, u_viewer of the fixed-function model: (eye, 1) for a local viewer, else
        (the unit world direction towards the viewer along the view axis, 0): GL's eye-space
        (0, 0, 1) of GL_LIGHT_MODEL_LOCAL_VIEWER false, taken to world space."""
        if self.lighting.local_viewer:
            return np.array([*np.asarray(self.camera.eye, dtype=np.float64), 1.0])
        back = self.view[2, :3]  # the view matrix's third row: eye-space +z in world coordinates
        return np.array([*(back / np.linalg.norm(back)), 0.0])

    @property
    def material(self) -> Material:
        """The first material (the only one of a single-material model)."""
        return self.materials[0]

    def primitive_model(self, index: int) -> np.ndarray:
        """(4, 4) object -> world matrix of primitive ``index``."""
        return self.primitive_models[index] if self.primitive_models else self.model


def lighting_summary(frame: Frame) -> str:
    """"3 lights" ("1 light") for point lights under the seed model, one-sided; else what differs, e.g.
    "3 lights (1 point, 1 directional, 1 spot), fixed-function, two-sided": a tool's header."""
    text = f"{len(frame.lights)} light" + ("" if len(frame.lights) == 1 else "s")
    kinds = [light.kind for light in frame.lights]
    if any(k != "point" for k in kinds):
        text += " (" + ", ".join(f"{kinds.count(k)} {k}" for k in ("point", "directional", "spot") if k in kinds) + ")"
    if frame.lighting.fixed_function:
        text += ", fixed-function" + (" local viewer" if frame.lighting.local_viewer else "")
    if frame.lighting.two_sided:
        text += ", two-sided"
    if not frame.output.identity:
        out = frame.output
        text += ", output " + " ".join(part for part in (f"exposure {out.exposure:g}" if out.exposure != 1.0 else "",
                                                          out.tone_map if out.tone_map != "none" else "",
                                                          out.encoding if out.encoding != "linear" else "") if part)
    return text


#: Object -> model rotation turning a Z-up file Y-up: (x, y, z) -> (x, z, -y).
Z_UP = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])

#: Formats that are Z-up by custom (CAD and 3D printing): ``up = "auto"`` turns them.
Z_UP_SUFFIXES = (".stl",)


def up_matrix(up: str, path: "object | None") -> np.ndarray:
    """(4, 4) rotation applied before the scene's model matrix: Z_UP for ``up = "z"`` (and for
    ``"auto"`` on an STL file), else the identity."""
    suffix = str(getattr(path, "suffix", "") or "").lower()
    if up == "z" or (up == "auto" and suffix in Z_UP_SUFFIXES):
        return Z_UP.copy()
    return np.eye(4)


def world_points(loaded: LoadedMesh, models: "tuple[np.ndarray, ...]") -> np.ndarray:
    """(V, 3) world positions of every vertex, each primitive through its own (4, 4) matrix."""
    out = np.empty_like(loaded.positions)
    for prim, matrix in zip(loaded.primitives, models):
        block = loaded.positions[prim.vertex_start:prim.vertex_stop]
        out[prim.vertex_start:prim.vertex_stop] = block @ matrix[:3, :3].T + matrix[:3, 3]
    return out


def load_warnings(loaded: LoadedMesh, scene: "Scene | Frame") -> list[str]:
    """The model's load warnings (a missing texture) and one per material that the scene's
    keys leave suspicious (:func:`phongpack.model.meshes.suspicious`): what a tool prints.
    ``scene`` may be the resolved Frame, whose materials are the scene's already."""
    where = str(loaded.path) if loaded.path is not None else "mesh"
    materials = scene.materials if isinstance(scene, Frame) else resolve_materials(loaded, scene)
    found = [suspicious(m, where) for m in materials]
    return [*loaded.warnings, *(w for w in dict.fromkeys(found) if w)]


def resolve_materials(loaded: LoadedMesh, scene: Scene) -> tuple[Material, ...]:
    """The file's materials (the grey default where it has none) with the scene's [material]
    keys applied over each: a key the scene gives replaces that key only."""
    materials = loaded.materials or (Material(),)
    if scene.material is None:
        return tuple(materials)
    keys = MATERIAL_KEYS if scene.material_keys is None else tuple(k for k in MATERIAL_KEYS if k in scene.material_keys)
    overrides = {key: getattr(scene.material, key) for key in keys}
    return tuple(replace(m, **overrides) for m in materials)


def resolve_frame(loaded: LoadedMesh, scene: Scene, max_lights: int) -> Frame:
    """Fill the scene's automatic parts from the mesh and check the light count.

    Materials: the model file's, each key the scene's [material] gives applied over them
    (:func:`resolve_materials`). The model matrix is the scene's times the up-axis turn.
    """
    model = scene.model_matrix @ up_matrix(scene.up, loaded.path)
    models = tuple(model @ prim.transform for prim in loaded.primitives)
    if scene.camera is not None and scene.lights is not None:
        camera, lights = scene.camera, scene.lights  # nothing automatic: skip the bounding sphere
    else:
        camera, lights = resolve_view(scene, world_points(loaded, models))
    if len(lights) > max_lights:
        raise SceneError(
            f"lights: {len(lights)} lights given but MAX_LIGHTS is {max_lights}; raise it with "
            f"{opt('max_lights', len(lights))}"
        )
    materials = resolve_materials(loaded, scene)
    back_materials = None
    if scene.lighting.two_sided:
        # back_material_keys None (a Scene made in Python): every key of back_material is its own.
        given = BACK_MATERIAL_KEYS if scene.back_material_keys is None else scene.back_material_keys
        overrides = {k: getattr(scene.back_material, k) for k in BACK_MATERIAL_KEYS
                     if scene.back_material is not None and k in given}
        back_materials = tuple(replace(m, **overrides) for m in materials)
    # The scene's own values were checked when it was built (Scene.__post_init__); the model
    # file's materials are the frame's to check.
    if scene.lighting.fixed_function:
        _check_file_shininess(materials, back_materials)
    return Frame(
        model=model,
        view=look_at(camera.eye, camera.target, camera.up),
        projection=perspective(camera.fov_y, scene.width / scene.height, camera.near, camera.far),
        normal_matrix=normal_matrix(model),
        camera=camera,
        materials=materials,
        lights=tuple(lights),
        width=scene.width,
        height=scene.height,
        background=scene.background,
        primitive_models=models,
        environment=scene.environment or DEFAULT_ENVIRONMENT,
        lighting=scene.lighting,
        back_materials=back_materials,
        output=scene.output,
    )


def _check_file_shininess(materials: tuple[Material, ...], back_materials: "tuple[Material, ...] | None") -> None:
    """GL's glMaterialf takes GL_SHININESS from 0 to 128 only: under the fixed-function model a
    model file's material that is shinier is refused, named, with the key that overrides it (the
    scene's own shininess is :func:`~phongpack.model.scene.check_lighting`'s, which runs first)."""
    for side, group in (("material", materials), ("material.back", back_materials or ())):
        for m in group:
            if m.shininess > GL_EXPONENT_MAX:
                raise SceneError(f"{side}.shininess (material {m.name!r} of the model file): expected a finite number "
                                 f">= 0 and <= {GL_EXPONENT_MAX:g} under lighting.model = \"fixed-function\" "
                                 f"(GL_SHININESS); got {m.shininess:g}; give [{side}] shininess to override it")
