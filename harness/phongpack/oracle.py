"""The CPU oracle: design section 1 evaluated in float64 NumPy from the mesh and a visibility.

The float64 twin of glsl/chunks/lighting.glsl and common.glsl: the same equation and the same
numerical policy (EPS, safe normalisation, pow(0, 0) never evaluated, Blinn's vanishing half
vector, the floored attenuation). Gouraud shades the three vertices and interpolates the
colours with the pixel's barycentrics; Phong and Blinn-Phong interpolate position and normal,
renormalise, then shade. Vectorised over pixels; the only Python loop is over lights.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import trimesh

from .frame import Frame
from .meshes import LoadedMesh, as_loaded
from .scene import Light, Material, Scene, load_scene
from .shaders import DEFAULT_MAX_LIGHTS, variant_defines
from .visibility import Visibility, visibility as compute_visibility, world_positions

if TYPE_CHECKING:  # pragma: no cover
    from .renderer import Renderer

#: Twin of PP_EPS in glsl/chunks/common.glsl; keep them in sync.
EPS = 1e-6


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of (N, 3) arrays -> (N,)."""
    return np.einsum("ij,ij->i", a, b)


def safe_normalize(v: np.ndarray) -> np.ndarray:
    """(N, 3) rows divided by their length; rows shorter than EPS become zero (pp_safe_normalize)."""
    length = np.sqrt(_dot(v, v))
    small = length < EPS
    return np.where(small[:, None], 0.0, v / np.where(small, 1.0, length)[:, None])


def policy_pow(base: np.ndarray, exponent: float) -> np.ndarray:
    """base^e for base >= 0: e = 0 gives 1, base = 0 gives 0 (pp_pow)."""
    if exponent == 0.0:
        return np.ones_like(base)
    out = np.zeros_like(base)
    positive = base > 0.0
    out[positive] = base[positive] ** exponent
    return out


def shade(points: np.ndarray, normals: np.ndarray, eye: np.ndarray, material: Material,
          lights: tuple[Light, ...], blinn: bool) -> np.ndarray:
    """Unclamped linear colour (N, 3) at world points (N, 3) with normals (N, 3) (pp_shade).

    ``normals`` need not be unit length: they are renormalised, and shorter than EPS shade as
    n = 0 (only emission and ambient remain).
    """
    p = np.asarray(points, dtype=np.float64)
    n = safe_normalize(np.asarray(normals, dtype=np.float64))
    v = safe_normalize(np.asarray(eye, dtype=np.float64) - p)
    colour = np.empty_like(p)
    colour[:] = material.emission
    shininess = float(material.shininess)
    for light in lights:
        to_light = light.position - p
        r = np.sqrt(_dot(to_light, to_light))
        on_surface = r < EPS
        l = np.where(on_surface[:, None], n, to_light / np.where(on_surface, 1.0, r)[:, None])
        ndotl = _dot(n, l)
        if blinn:
            half = l + v
            length = np.sqrt(_dot(half, half))
            vanishes = length < EPS
            base = np.maximum(_dot(n, half) / np.where(vanishes, 1.0, length), 0.0)
            spec = np.where(vanishes, 0.0, policy_pow(base, shininess))
        else:
            reflected = 2.0 * ndotl[:, None] * n - l
            spec = policy_pow(np.maximum(_dot(reflected, v), 0.0), shininess)
        spec = np.where(ndotl > 0.0, spec, 0.0)  # f_i: no highlight on a side turned away
        sc, sl, sq = light.attenuation
        attenuation = 1.0 / np.maximum(sc + sl * r + sq * r * r, EPS)
        diffuse = np.maximum(ndotl, 0.0) * attenuation
        spec = spec * attenuation
        colour += material.ambient * light.ambient  # outside the fraction: not attenuated
        colour += diffuse[:, None] * (material.diffuse * light.diffuse)
        colour += spec[:, None] * (material.specular * light.specular)
    return colour


def world_normals(loaded: LoadedMesh, frame: Frame) -> np.ndarray:
    """(V, 3) unit world vertex normals (safe-normalised), as the vertex shaders compute them."""
    return safe_normalize(loaded.normals @ frame.normal_matrix.T)


def shade_visibility(loaded: LoadedMesh, frame: Frame, vis: Visibility, shading: str,
                     specular: str | None = None) -> np.ndarray:
    """The oracle image for an already computed visibility.

    Returns
    -------
    (H, W, 4) float64
        The layout of ``Renderer.render``: linear RGB, alpha = coverage, row 0 at the top.
    """
    blinn = bool(variant_defines(shading, specular, DEFAULT_MAX_LIGHTS)["PP_SPECULAR_BLINN"])
    eye = np.asarray(frame.camera.eye, dtype=np.float64)
    image = np.zeros((frame.height, frame.width, 4))
    image[..., :3] = frame.background
    covered = vis.covered
    if not covered.any():
        return image
    corners = loaded.faces[vis.triangle[covered]]  # (N, 3) vertex indices
    weights = vis.barycentric[covered]  # (N, 3)
    positions = world_positions(loaded, frame)
    normals = world_normals(loaded, frame)
    if shading == "gouraud":
        vertex_colour = shade(positions, normals, eye, frame.material, frame.lights, blinn)
        colour = np.einsum("nk,nkc->nc", weights, vertex_colour[corners])
    else:
        p = np.einsum("nk,nkc->nc", weights, positions[corners])
        n = np.einsum("nk,nkc->nc", weights, normals[corners])
        colour = shade(p, n, eye, frame.material, frame.lights, blinn)
    image[covered, :3] = colour
    image[covered, 3] = 1.0
    return image


def render(mesh: "LoadedMesh | trimesh.Trimesh | str | Path", scene: "Scene | str | Path | None" = None,
           shading: str = "phong", specular: str | None = None, visibility: str = "raycast",
           renderer: "Renderer | None" = None, max_lights: int = DEFAULT_MAX_LIGHTS) -> np.ndarray:
    """The oracle's image, the same layout as ``Renderer.render``: (H, W, 4) float64.

    ``visibility="raycast"`` needs no GL at all; ``"gpu"`` takes the ID pass of ``renderer``.
    """
    from .frame import resolve_frame

    loaded = as_loaded(mesh)
    if scene is None:
        scene = Scene()
    elif not isinstance(scene, Scene):
        scene = load_scene(scene)
    frame = resolve_frame(loaded, scene, renderer.max_lights if renderer is not None else max_lights)
    vis = compute_visibility(visibility, loaded, frame, renderer)
    return shade_visibility(loaded, frame, vis, shading, specular)
