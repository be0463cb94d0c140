"""A resolved frame written back as a scene file: what an app sets to draw the harness's image.

:func:`scene_toml` writes the camera, the lights, the lighting and the render size a frame
resolved (the automatic camera and lights included), the model matrix with the up axis taken
in (``up = "y"``, so it is not turned twice), and the material where the model has one (each
primitive's, as comments, where it has several). Loaded with ``load_scene`` and drawn on the same
model, it gives the same image; numbers are written as Python's shortest exact repr.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

import numpy as np

from .frame import Frame
from .scene import DEFAULT_IOR, Light, Material


def _num(value: float) -> str:
    return repr(float(value))


def _vec(values: Iterable[float]) -> str:
    return "[" + ", ".join(_num(v) for v in values) + "]"


def _material_lines(m: Material, prefix: str = "") -> list[str]:
    lines = [f"{prefix}ambient = {_vec(m.ambient)}", f"{prefix}diffuse = {_vec(m.diffuse)}",
             f"{prefix}specular = {_vec(m.specular)}", f"{prefix}shininess = {_num(m.shininess)}",
             f"{prefix}emission = {_vec(m.emission)}"]
    if float(m.reflectivity) > 0.0:
        lines.append(f"{prefix}reflectivity = {_num(m.reflectivity)}")
    if not np.array_equal(np.asarray(m.ior, dtype=np.float64), DEFAULT_IOR):
        lines.append(f"{prefix}ior = {_vec(m.ior)}")
    return lines


def _light_lines(light: Light) -> list[str]:
    lines = ["", "[[lights]]", f'type = "{light.type}"']
    if light.type != "directional":
        lines.append(f"position = {_vec(light.position)}")
    if light.type != "point":
        lines.append(f"direction = {_vec(light.direction)}")
    lines += [f"ambient = {_vec(light.ambient)}", f"diffuse = {_vec(light.diffuse)}",
              f"specular = {_vec(light.specular)}"]
    if light.type != "directional":
        lines.append(f"attenuation = {_vec(light.attenuation)}")
    if light.type == "spot":
        if light.spot_outer is not None:
            lines += [f"spot_inner = {_num(light.spot_inner)}", f"spot_outer = {_num(light.spot_outer)}"]
        else:
            lines += [f"spot_cutoff = {_num(light.spot_cutoff)}", f"spot_exponent = {_num(light.spot_exponent)}"]
    return lines


def _environment_lines(frame: Frame) -> list[str]:
    env = frame.environment
    lines = ["", "[environment]"]
    if env.kind == "procedural":
        lines.append(f'procedural = "{env.value}"')
    elif env.kind == "cube":
        lines.append("cube = [" + ", ".join(f'"{Path(p).resolve()}"' for p in env.value) + "]")
    else:
        lines.append(f'equirect = "{Path(env.value).resolve()}"')
    if env.size is not None:
        lines.append(f"size = {env.size}")
    lines.append(f"background = {str(bool(env.background)).lower()}")
    return lines


def scene_toml(frame: Frame, model_name: str = "", normals: str = "file") -> str:
    """The scene file of ``frame`` (see the module docstring); ``model_name`` for its comment,
    ``normals`` the mode the model was loaded with."""
    cam = frame.camera
    lines = [f"# The scene phongpack resolved{' for ' + model_name if model_name else ''}: load it with the same "
             "model to draw the same image.", "", "[render]", f"width = {frame.width}", f"height = {frame.height}",
             f"background = {_vec(frame.background)}", "", "[camera]", f"eye = {_vec(cam.eye)}",
             f"target = {_vec(cam.target)}", f"up = {_vec(cam.up)}", f"fov_y = {_num(cam.fov_y)}",
             f"near = {_num(cam.near)}", f"far = {_num(cam.far)}", "", "[model]", 'up = "y"', f'normals = "{normals}"',
             "matrix = [" + ", ".join(_vec(row) for row in np.asarray(frame.model, dtype=np.float64)) + "]",
             "", "[lighting]", f'model = "{frame.lighting.model}"', f"two_sided = {str(frame.lighting.two_sided).lower()}"]
    if frame.lighting.fixed_function:
        lines += [f"ambient = {_vec(frame.lighting.ambient)}",
                  f"local_viewer = {str(frame.lighting.local_viewer).lower()}"]
    out = frame.output
    lines += ["", "[output]", f"exposure = {_num(out.exposure)}", f'tone_map = "{out.tone_map}"',
              f'encoding = "{out.encoding}"']
    lines += _environment_lines(frame)
    if len(frame.materials) == 1:
        lines += ["", "[material]", *_material_lines(frame.materials[0])]
        if frame.back_materials is not None:
            lines += ["", "[material.back]", *_material_lines(frame.back_materials[0])[:5]]
    else:
        lines += ["", f"# The model's {len(frame.materials)} materials, as drawn (a scene's [material] would set "
                  "them all):"]
        for i, m in enumerate(frame.materials):
            lines += [f"# material {i}{' (' + m.name + ')' if m.name else ''}:",
                      *("#   " + line for line in _material_lines(m))]
    for light in frame.lights:
        lines += _light_lines(light)
    return "\n".join(lines) + "\n"
