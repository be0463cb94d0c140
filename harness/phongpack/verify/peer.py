"""pyrender, the peer renderer: the same camera, lights and material mapped onto a pyrender scene.

pyrender's light model differs from ours: it is physically based (metallic-roughness BRDF),
point lights fall off as 1/r^2 with an intensity in candela, and it shades at most four point
lights (pyrender.constants.MAX_N_LIGHTS). The mapping below matches what it can: positions
and colours exactly, brightness at the model's centre, roughness from shininess.
"""

from __future__ import annotations

import math
import os

import numpy as np

from ..model.frame import Frame
from ..model.meshes import LoadedMesh

CAPTION = ("pyrender: physically based shading, inverse-square falloff, at most 4 point lights; "
           "the light model differs from phongpack's by design")

_OFFSCREEN = None


def _pyrender():
    """Import pyrender on EGL (it reads PYOPENGL_PLATFORM at import)."""
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    import pyrender

    return pyrender


def offscreen(width: int, height: int):
    """The process's one pyrender OffscreenRenderer, resized to ``width`` x ``height``.

    It is never deleted: pyrender's delete() calls eglTerminate on the EGL display it shares
    with phongpack's own contexts, which would invalidate them.
    """
    global _OFFSCREEN
    pyrender = _pyrender()
    if _OFFSCREEN is None:
        _OFFSCREEN = pyrender.OffscreenRenderer(width, height)
    elif (_OFFSCREEN.viewport_width, _OFFSCREEN.viewport_height) != (width, height):
        _OFFSCREEN.viewport_width, _OFFSCREEN.viewport_height = width, height
    return _OFFSCREEN


def _pyrender_material(pyrender, m, ambient_ratio: list[float]):
    """pyrender's metallic-roughness material nearest to one of ours (diffuse map included)."""
    from PIL import Image

    roughness = math.sqrt(2.0 / (m.shininess + 2.0))  # Blinn-Phong exponent to GGX roughness
    texture = None
    if m.diffuse_map is not None:
        texture = pyrender.Texture(source=Image.fromarray(m.diffuse_map.pixels), source_channels="RGBA")
    ambient_ratio.append(float(np.mean(m.ambient) / max(np.mean(m.diffuse), 1e-6)))
    return pyrender.MetallicRoughnessMaterial(
        baseColorFactor=[*np.clip(m.diffuse, 0, 1), 1.0], metallicFactor=0.0, roughnessFactor=roughness,
        emissiveFactor=np.clip(m.emission, 0, 1), baseColorTexture=texture)


def pyrender_scene(loaded: LoadedMesh, frame: Frame):
    """A pyrender.Scene with the frame's camera, each primitive with its material and node
    transform, and the lights (point, directional and spot). Vertex colours and the diffuse map go across; specular and
    emission maps have no pyrender counterpart here."""
    import trimesh

    from ..model.camera import bounding_sphere
    from ..reference.visibility import world_positions

    pyrender = _pyrender()
    centre, _ = bounding_sphere(world_positions(loaded, frame))
    ratios: list[float] = []
    materials = [_pyrender_material(pyrender, m, ratios) for m in frame.materials]
    # Ambient: pyrender multiplies ambient_light by the base colour; ours is m_amb * sum(s_amb).
    amb = sum((light.ambient for light in frame.lights), np.zeros(3))
    ratio = float(np.mean(ratios)) if ratios else 0.0
    scene = pyrender.Scene(bg_color=[*frame.background, 0.0], ambient_light=np.clip(amb * ratio, 0, None))
    for i, prim in enumerate(loaded.primitives):
        verts = slice(prim.vertex_start, prim.vertex_stop)
        faces = loaded.faces[prim.face_start:prim.face_stop] - prim.vertex_start
        mesh = trimesh.Trimesh(loaded.positions[verts], faces, vertex_normals=loaded.normals[verts], process=False)
        features = loaded.features(i)
        if features.diffuse_map:
            mesh.visual = trimesh.visual.TextureVisuals(uv=loaded.texcoords[verts])
        peer_mesh = pyrender.Mesh.from_trimesh(mesh, material=materials[prim.material], smooth=True)
        if features.vertex_color:
            # pyrender reads vertex colours only without a material; set its COLOR_0 (linear) directly.
            rgba = np.concatenate([loaded.colors[verts], np.ones((len(mesh.vertices), 1))], axis=1)
            peer_mesh.primitives[0].color_0 = rgba.astype(np.float32)
        scene.add(peer_mesh, pose=frame.primitive_model(i))
    cam = frame.camera
    scene.add(pyrender.PerspectiveCamera(yfov=math.radians(cam.fov_y), znear=cam.near, zfar=cam.far,
                                         aspectRatio=frame.width / frame.height), pose=np.linalg.inv(frame.view))
    for light in frame.lights:
        brightness = float(np.max(light.diffuse))
        colour = light.diffuse / brightness if brightness > 0 else np.ones(3)
        pose = _light_pose(light)
        if light.kind == "directional":  # irradiance pi * I (lux) == s_diff, nothing attenuated
            scene.add(pyrender.DirectionalLight(color=colour, intensity=brightness * math.pi), pose=pose)
            continue
        r = float(np.linalg.norm(light.position - centre))
        sc, sl, sq = light.attenuation
        # Same irradiance at the model's centre: pi * I / r^2 == s_diff / (s_c + s_l r + s_q r^2).
        intensity = brightness * r * r / max(sc + sl * r + sq * r * r, 1e-6) * math.pi
        if light.kind == "spot":
            # pyrender's cone is the smooth one; GL's hard cut-off becomes a smooth edge from 0.95 of it
            # (it has no spot exponent).
            cos_outer, cos_inner, _ = light.cone
            outer = math.acos(min(max(cos_outer, -1.0), 1.0))
            inner = math.acos(min(max(cos_inner, -1.0), 1.0))
            outer = min(max(outer, 1e-3), math.pi / 2)
            inner = min(inner if inner < outer else 0.95 * outer, outer - 1e-4)
            scene.add(pyrender.SpotLight(color=colour, intensity=intensity, innerConeAngle=max(inner, 0.0),
                                         outerConeAngle=outer), pose=pose)
        else:
            scene.add(pyrender.PointLight(color=colour, intensity=intensity), pose=pose)
    return scene


def _light_pose(light) -> np.ndarray:
    """(4, 4) pyrender pose of a light: at its position, its -z axis along the way it travels
    (pyrender's directional and spot lights shine down their -z)."""
    pose = np.eye(4)
    pose[:3, 3] = light.position
    if light.kind != "point":
        forward = light.axis
        helper = np.array([0.0, 1.0, 0.0]) if abs(forward[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
        x = np.cross(helper, -forward)
        x /= np.linalg.norm(x)
        pose[:3, 0], pose[:3, 1], pose[:3, 2] = x, np.cross(-forward, x), -forward
    return pose


def render(loaded: LoadedMesh, frame: Frame, *, linear: bool = True) -> np.ndarray:
    """pyrender's image of the frame: (H, W, 3) uint8.

    pyrender's shader ends with pow(colour, 1/2.2); with ``linear`` that is undone, so the tile
    sits beside phongpack's linear (clamped) tiles like for like.
    """
    colour, _ = offscreen(frame.width, frame.height).render(pyrender_scene(loaded, frame))
    colour = colour[..., :3]
    if linear:
        colour = np.rint(255.0 * (colour / 255.0) ** 2.2).astype(np.uint8)
    return np.ascontiguousarray(colour)
