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
    """One ``light =`` line: position, ambient, diffuse, specular, attenuation; for a spot, the
    ``spot =`` line after it (its unit axis and its cone, as the harness uploads them)."""
    if light.kind not in ("point", "spot"):
        raise ValueError(f"the C example draws point and spot lights; got a {light.kind} light")
    line = (f"light = {numbers(light.position)}  {numbers(light.ambient)}  {numbers(light.diffuse)}  "
            f"{numbers(light.specular)}  {numbers(light.attenuation)}\n")
    if light.kind == "spot":
        line += f"spot = {numbers(light.axis)}  {numbers(light.cone)}\n"
    return line


def write_ppm(path: Path, pixels: np.ndarray) -> Path:
    """A texture's (H, W, 4) uint8 texels (row 0 the top) as the binary PPM the C program reads."""
    height, width = pixels.shape[:2]
    path.write_bytes(f"P6\n{width} {height}\n255\n".encode() + np.ascontiguousarray(pixels[..., :3]).tobytes())
    return path


def scene_text(mesh: Path, vertex: Path, fragment: Path, scene: Scene, material: Material,
               diffuse_map: Path | None = None) -> str:
    """``scene`` (explicit camera and lights; its model matrix; its output stage's exposure) drawn
    with ``vertex`` and ``fragment`` on ``mesh``, in the C program's format; ``diffuse_map``: a
    PPM (:func:`write_ppm`) for u_diffuse_map."""
    cam = scene.camera
    lines = [f"mesh = {mesh}", f"vertex = {vertex}", f"fragment = {fragment}",
             f"size = {scene.width} {scene.height}", f"background = {numbers(scene.background)}",
             f"eye = {numbers(cam.eye)}", f"target = {numbers(cam.target)}", f"up = {numbers(cam.up)}",
             f"fov_y = {float(cam.fov_y)!r}", f"near = {float(cam.near)!r}", f"far = {float(cam.far)!r}",
             f"model = {numbers(scene.model_matrix)}"]
    lines += [f"{key} = {numbers(getattr(material, key))}" for key in ("ambient", "diffuse", "specular", "emission")]
    lines.append(f"shininess = {float(material.shininess)!r}")
    if scene.output.exposure != 1.0:
        lines.append(f"exposure = {float(scene.output.exposure)!r}")
    if diffuse_map is not None:
        lines.append(f"diffuse_map = {diffuse_map}")
    return "\n".join(lines) + "\n" + "".join(light_line(light) for light in scene.lights)
