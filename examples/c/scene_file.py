"""A phongpack Scene in the C example's ``key = value`` scene format (examples/c/README.md).

The C example's test and bench/bench_c.py write their scenes with it, so the harness and the C
program draw from the same numbers: each float64 is written as its repr, which reads back exactly.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from phongpack.model.scene import Light, Material, Scene


def numbers(values) -> str:
    """Numbers as the scene file takes them: the repr of each float64 (round-trips exactly)."""
    return " ".join(repr(float(v)) for v in np.ravel(values))


def light_line(light: Light) -> str:
    """One ``light =`` line: position, ambient, diffuse, specular, attenuation."""
    return (f"light = {numbers(light.position)}  {numbers(light.ambient)}  {numbers(light.diffuse)}  "
            f"{numbers(light.specular)}  {numbers(light.attenuation)}\n")


def scene_text(mesh: Path, vertex: Path, fragment: Path, scene: Scene, material: Material) -> str:
    """``scene`` (explicit camera and lights; its model matrix) drawn with ``vertex`` and
    ``fragment`` on ``mesh``, in the C program's format."""
    cam = scene.camera
    lines = [f"mesh = {mesh}", f"vertex = {vertex}", f"fragment = {fragment}",
             f"size = {scene.width} {scene.height}", f"background = {numbers(scene.background)}",
             f"eye = {numbers(cam.eye)}", f"target = {numbers(cam.target)}", f"up = {numbers(cam.up)}",
             f"fov_y = {float(cam.fov_y)!r}", f"near = {float(cam.near)!r}", f"far = {float(cam.far)!r}",
             f"model = {numbers(scene.model_matrix)}"]
    lines += [f"{key} = {numbers(getattr(material, key))}" for key in ("ambient", "diffuse", "specular", "emission")]
    lines.append(f"shininess = {float(material.shininess)!r}")
    return "\n".join(lines) + "\n" + "".join(light_line(light) for light in scene.lights)
