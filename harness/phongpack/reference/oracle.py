"""The CPU oracle: the lighting equation (docs/equation.md) evaluated in float64 NumPy from the mesh and a visibility.

The float64 twin of glsl/chunks/lighting.glsl and common.glsl: the same equation and the same
numerical policy (EPS, safe normalisation, pow(0, 0) never evaluated, Blinn's vanishing half
vector, the floored attenuation). Gouraud shades the three vertices and interpolates the
colours with the pixel's barycentrics; Phong and Blinn-Phong interpolate position and normal,
renormalise, then shade. Vectorised over pixels; the only Python loop is over lights.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import trimesh

from ..errors import PhongpackError
from ..model.frame import Frame, resolve_frame
from ..model.meshes import LoadedMesh, as_loaded
from ..model.scene import DEFAULT_LIGHTING, Light, Lighting, Material, Scene, load_scene
from ..model.variants import (DEFAULT_MAX_LIGHTS, ENVIRONMENT_VARIANTS, Features, lighting_features, variant_defines,
                              variant_features)
from .output import apply as apply_output, carry
from .visibility import LastOf, Visibility, raycast_visibility, world_positions

if TYPE_CHECKING:  # pragma: no cover
    from ..gl.renderer import Renderer

#: Twin of PP_EPS in glsl/chunks/common.glsl; keep them in sync.
EPS = 1e-6


#: |n.l| below this is within float32 rounding of the n.l gate: the GPU may take either side.
GATE_EPS = 1e-4


#: Pixels shaded per block: a block's working arrays stay in the CPU cache.
BLOCK = 8192


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Column-wise dot product of (3, N) arrays -> (N,)."""
    return np.einsum("ij,ij->j", a, b)


def _normalize_columns(v: np.ndarray) -> np.ndarray:
    """(3, N) columns divided by their length; shorter than EPS become zero (pp_safe_normalize)."""
    length = np.sqrt(_dot(v, v))
    small = length < EPS
    out = v / np.where(small, 1.0, length)
    out[:, small] = 0.0
    return out


def safe_normalize(v: np.ndarray) -> np.ndarray:
    """(N, 3) rows divided by their length; rows shorter than EPS become zero (pp_safe_normalize)."""
    return _normalize_columns(np.asarray(v, dtype=np.float64).T).T


def policy_pow(base: np.ndarray, exponent: float) -> np.ndarray:
    """base^e for base >= 0: e = 0 gives 1, base = 0 gives 0 (pp_pow)."""
    if exponent == 0.0:
        return np.ones_like(base)
    return np.power(base, exponent)  # base >= 0 and exponent > 0: 0^e is exactly 0


def _viewer_columns(p: np.ndarray, eye: np.ndarray, viewer: "np.ndarray | None") -> np.ndarray:
    """(3, N) unit view vectors at points p (3, N) (pp_view): towards ``eye``, or with
    ``viewer`` (4,) of the fixed-function model, towards viewer[:3] when viewer[3] != 0, else
    viewer[:3] itself at every point (GL's infinite viewer)."""
    if viewer is not None and viewer[3] == 0.0:
        return np.repeat(np.asarray(viewer[:3], dtype=np.float64)[:, None], p.shape[1], axis=1)
    target = np.asarray(viewer[:3] if viewer is not None else eye, dtype=np.float64)
    return _normalize_columns(target[:, None] - p)


@dataclass(frozen=True)
class Lit:
    """What pp_shade is evaluated under, the same for every point of a draw: the eye, one
    material, the lights, the highlight model (``blinn``), the lighting model and, for the
    fixed-function model, its u_viewer (4,) (None: a local viewer at ``eye``).

    :meth:`parts` and :meth:`colour` take (3, N) columns, each component one contiguous array,
    and work in blocks of BLOCK points.
    """

    eye: np.ndarray
    material: Material
    lights: tuple[Light, ...]
    blinn: bool
    lighting: Lighting = DEFAULT_LIGHTING
    viewer: "np.ndarray | None" = None

    def parts(self, p: np.ndarray, n_in: np.ndarray, gate_jump: bool = False):
        """The two lit parts of pp_light at points p (3, N) with normals n_in (3, N): ((3, N)
        ambient + diffuse, (3, N) specular, (N,) gate jump or None); emission is left out. The
        colour-material factors multiply these parts (docs/equation.md), so they are kept apart.
        Under the fixed-function model the first part holds the global ambient m_amb*a_global
        too, and neither is clamped yet (:func:`fixed_function_colours` does)."""
        count = p.shape[1]
        if count <= BLOCK:
            return _shade_block(self, p, n_in, gate_jump)
        parts = [_shade_block(self, p[:, i:i + BLOCK], n_in[:, i:i + BLOCK], gate_jump) for i in range(0, count, BLOCK)]
        jump = np.concatenate([j for _, _, j in parts]) if gate_jump else None
        return np.concatenate([a for a, _, _ in parts], axis=1), np.concatenate([b for _, b, _ in parts], axis=1), jump

    def colour(self, p: np.ndarray, n_in: np.ndarray, gate_jump: bool = False):
        """pp_shade at points p (3, N) with normals n_in (3, N): ((3, N) colour, (N,) gate jump or None)."""
        ambient_diffuse, specular, jump = self.parts(p, n_in, gate_jump)
        if self.lighting.fixed_function:
            return fixed_function_colours(ambient_diffuse, specular, self.material.emission, False)[0], jump
        ambient_diffuse += specular
        ambient_diffuse += np.asarray(self.material.emission, dtype=np.float64)[:, None]
        return ambient_diffuse, jump


def shade(points: np.ndarray, normals: np.ndarray, eye: np.ndarray, material: Material,
          lights: tuple[Light, ...], blinn: bool, *, gate_jump: bool = False,
          lighting: Lighting = DEFAULT_LIGHTING, viewer: "np.ndarray | None" = None):
    """Unclamped linear colour (N, 3) at world points (N, 3) with normals (N, 3) (pp_shade).

    ``normals`` need not be unit length: they are renormalised, and shorter than EPS shade as
    n = 0 (only emission and ambient remain). With ``gate_jump`` also returns (N,): the largest
    colour any light would add or remove where a discontinuity of the equation (the n.l gate of
    the highlight, a spot's hard cut-off) is within float32 rounding, i.e. where the GPU may
    rightly land on its other side. ``lighting``: the model (the fixed-function one is clamped
    to [0, 1]); ``viewer`` (4,): its u_viewer (None: a local viewer at ``eye``).
    """
    lit = Lit(eye, material, tuple(lights), blinn, lighting, viewer)
    colour, jump = lit.colour(np.ascontiguousarray(np.asarray(points, dtype=np.float64).T),
                              np.asarray(normals, dtype=np.float64).T, gate_jump)
    return (colour.T, jump) if gate_jump else colour.T


def fixed_function_colours(ambient_diffuse: np.ndarray, specular: np.ndarray, emission: np.ndarray,
                           mapped: bool) -> tuple[np.ndarray, np.ndarray]:
    """GL's colours from :meth:`Lit.parts` of the fixed-function model, (3, N) each:
    without a map the single colour clamp(m_emi + ambient_diffuse + specular) and zeros; with
    a map the separate specular colour, clamp(m_emi + ambient_diffuse) (the primary colour,
    which the texture modulates) and clamp(specular) (the secondary, added after)."""
    emission = np.asarray(emission, dtype=np.float64)[:, None]
    if mapped:
        return np.clip(ambient_diffuse + emission, 0.0, 1.0), np.clip(specular, 0.0, 1.0)
    return np.clip(ambient_diffuse + specular + emission, 0.0, 1.0), np.zeros_like(specular)


def smoothstep(edge0: float, edge1: float, x: np.ndarray) -> np.ndarray:
    """GLSL's smoothstep for edge0 < edge1: t^2 (3 - 2t), t = clamp((x - edge0)/(edge1 - edge0), 0, 1)."""
    t = np.clip((x - edge0) / (edge1 - edge0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def spot_factor(light: Light, d: np.ndarray) -> np.ndarray:
    """(N,) pp_spot for d = -l.axis (N,): 0 below cos outer, d^exponent inside, times a
    smoothstep between cos outer and cos inner (GL's hard cone: inner = outer = cut-off, so
    d exactly at the cut-off is lit)."""
    cos_outer, cos_inner, exponent = (float(c) for c in light.cone)
    out = policy_pow(np.maximum(d, 0.0), exponent)
    between = d < cos_inner
    if between.any():
        out = np.where(between, out * smoothstep(cos_outer, cos_inner, d) if cos_inner > cos_outer else out, out)
    out[d < cos_outer] = 0.0
    return out


@dataclass
class _Block:
    """One block's geometry (N points): unit normals n and view vectors v (3, N), their dot
    products, and per light the dot products with its source point (L, N)."""

    p: np.ndarray
    n: np.ndarray
    nn: np.ndarray
    vv: np.ndarray
    nv: np.ndarray
    np_: np.ndarray
    vp: np.ndarray
    n_dot_s: np.ndarray
    v_dot_s: np.ndarray


@dataclass
class _Incidence:
    """One light at a block's points (N,): n.l, l.v, the attenuation, where the light lies on
    the surface (l = n there), and 1/r (1 where on the surface or directional)."""

    ndotl: np.ndarray
    ldotv: np.ndarray
    attenuation: np.ndarray
    on_surface: np.ndarray
    inv_r: "np.ndarray | float"


def _incidence(light: Light, i: int, g: _Block) -> _Incidence:
    """n.l and l.v of light ``i`` expanded so that only d = s_pos - p is a (3, N) array:
    n.l = (n.s_pos - n.p)/r, l.v = (v.s_pos - v.p)/r; a directional light has l = -axis."""
    count = g.p.shape[1]
    if light.kind == "directional":
        return _Incidence(g.n_dot_s[i].copy(), g.v_dot_s[i].copy(), np.ones(count), np.zeros(count, dtype=bool), 1.0)
    d = light.position[:, None] - g.p
    r2 = _dot(d, d)
    r = np.sqrt(r2)
    on_surface = r < EPS
    inv_r = 1.0 / np.where(on_surface, 1.0, r)
    ndotl = (g.n_dot_s[i] - g.np_) * inv_r
    ldotv = (g.v_dot_s[i] - g.vp) * inv_r
    if on_surface.any():  # light on the surface: l = n
        ndotl[on_surface] = g.nn[on_surface]
        ldotv[on_surface] = g.nv[on_surface]
    sc, sl, sq = light.attenuation
    return _Incidence(ndotl, ldotv, 1.0 / np.maximum(sc + sl * r + sq * r2, EPS), on_surface, inv_r)


def _highlight(blinn: bool, shininess: float, inc: _Incidence, g: _Block) -> np.ndarray:
    """(N,) the highlight factor before attenuation and the n.l gate: Phong's
    r.v = 2(n.l)(n.v) - l.v, or Blinn's n.h = (n.l + n.v)/|l + v| with
    |l + v|^2 = l.l + 2 l.v + v.v (0 where the half vector vanishes)."""
    if not blinn:
        return policy_pow(np.maximum(2.0 * inc.ndotl * g.nv - inc.ldotv, 0.0), shininess)
    ll = np.where(inc.on_surface, g.nn, 1.0) if inc.on_surface.any() else 1.0
    length = np.sqrt(np.maximum(ll + 2.0 * inc.ldotv + g.vv, 0.0))
    vanishes = length < EPS  # light exactly opposite the viewer
    spec = policy_pow(np.maximum((inc.ndotl + g.nv) / np.where(vanishes, 1.0, length), 0.0), shininess)
    spec[vanishes] = 0.0
    return spec


def _spot(lit: Lit, light: Light, inc: _Incidence, g: _Block, spec: np.ndarray, jump: "np.ndarray | None") -> np.ndarray:
    """(N,) a spot's factor at the block's points (d = -l.axis = (axis.p - axis.s_pos)/r); with
    ``jump``, GL's hard cone marks the points within float32 rounding of the cut-off, where the
    light is on or off, by the most it adds there."""
    axis = light.axis
    cos_l_axis = (axis @ g.p - float(axis @ light.position)) * inc.inv_r
    if inc.on_surface.any():
        cos_l_axis[inc.on_surface] = -(axis @ g.n)[inc.on_surface]
    cos_outer, cos_inner, exponent = (float(c) for c in light.cone)
    if jump is not None and cos_outer == cos_inner:
        m = lit.material
        edge = np.flatnonzero(np.abs(cos_l_axis - cos_outer) < GATE_EPS)
        size = inc.attenuation[edge] * float(policy_pow(np.array([max(cos_outer, 0.0)]), exponent)[0]) * (
            np.maximum(inc.ndotl[edge], 0.0) * float(np.max(m.diffuse * light.diffuse))
            + spec[edge] * (inc.ndotl[edge] > 0.0) * float(np.max(m.specular * light.specular))
            + (float(np.max(m.ambient * light.ambient)) if lit.lighting.fixed_function else 0.0))
        jump[edge] = np.maximum(jump[edge], size)
    return spot_factor(light, cos_l_axis)


def _shade_block(lit: Lit, p: np.ndarray, n_in: np.ndarray, gate_jump: bool):
    """One block of :meth:`Lit.parts`: the float64 twin of pp_shade.

    Per light only d = s_pos - p is a (3, N) array (:func:`_incidence`); the per-light ambient,
    diffuse and highlight factors are collected as rows and coloured by one matrix product each.
    """
    material, lights = lit.material, lit.lights
    ff = lit.lighting.fixed_function
    n = _normalize_columns(n_in)
    v = _viewer_columns(p, lit.eye, lit.viewer if ff else None)
    count = p.shape[1]
    jump = np.zeros(count) if gate_jump else None
    ka = np.array([material.ambient * light.ambient for light in lights]).reshape(-1, 3)  # (L, 3)
    # The per-light ambient of the seed model is outside the fraction: one constant per image.
    global_ambient = np.asarray(material.ambient * lit.lighting.ambient, dtype=np.float64) if ff else ka.sum(axis=0)
    if not lights:
        return np.repeat(global_ambient[:, None], count, axis=1), np.zeros((3, count)), jump
    # Per light the point its rays come from: the position, or -axis for a directional light
    # (whose l is that vector itself: no p subtracted, r = 1).
    sources = np.array([light.position if light.kind != "directional" else -light.axis for light in lights])
    g = _Block(p, n, _dot(n, n), _dot(v, v), _dot(n, v), _dot(n, p), _dot(v, p), sources @ n, sources @ v)
    diffuse_rows, spec_rows, ambient_rows = (np.empty((len(lights), count)) for _ in range(3))
    for i, light in enumerate(lights):
        inc = _incidence(light, i, g)
        spec = _highlight(lit.blinn, float(material.shininess), inc, g)
        attenuation = inc.attenuation
        if light.kind == "spot":
            attenuation = attenuation * _spot(lit, light, inc, g, spec, jump)
        spec *= attenuation
        if jump is not None:
            near_gate = np.flatnonzero(np.abs(inc.ndotl) < GATE_EPS)
            jump[near_gate] = np.maximum(jump[near_gate],
                                         spec[near_gate] * float(np.max(material.specular * light.specular)))
        spec *= inc.ndotl > 0.0  # f_i: no highlight on a side turned away from the light
        diffuse_rows[i] = np.maximum(inc.ndotl, 0.0) * attenuation
        spec_rows[i] = spec
        if ff:
            ambient_rows[i] = attenuation  # GL attenuates and spots the per-light ambient too
    kd = np.array([material.diffuse * light.diffuse for light in lights])  # (L, 3)
    ks = np.array([material.specular * light.specular for light in lights])
    ambient_diffuse = kd.T @ diffuse_rows
    if ff:
        ambient_diffuse += ka.T @ ambient_rows
    ambient_diffuse += global_ambient[:, None]
    return ambient_diffuse, ks.T @ spec_rows, jump


def _unit_world_normals(loaded: LoadedMesh, models: tuple[np.ndarray, ...]) -> np.ndarray:
    from ..model.camera import normal_matrix

    out = np.empty_like(loaded.normals)
    for prim, model in zip(loaded.primitives, models):
        block = slice(prim.vertex_start, prim.vertex_stop)
        out[block] = safe_normalize(loaded.normals[block] @ normal_matrix(model).T)
    out.flags.writeable = False  # shared by every caller of world_normals
    return out


_world_normals = LastOf(_unit_world_normals)


def world_normals(loaded: LoadedMesh, frame: Frame) -> np.ndarray:
    """(V, 3) unit world vertex normals (safe-normalised), as the vertex shaders compute them:
    each primitive's through its own normal matrix (read-only; the last mesh and matrices asked
    for are kept)."""
    return _world_normals(loaded, frame)


def _groups(loaded: LoadedMesh, frame: Frame, shading: str) -> tuple[np.ndarray, list[tuple[int, Features]]]:
    """Primitives grouped by what shades them: ((P,) group of each primitive, per group its
    material index and features). Each group is one material and one set of options."""
    keys: dict[tuple[int, Features], int] = {}
    lighting = lighting_features(frame.lights, frame.lighting, frame.output)
    of_primitive = np.empty(len(loaded.primitives), dtype=np.int64)
    for i, prim in enumerate(loaded.primitives):
        features = variant_features(shading, loaded.features(i), frame.materials[prim.material], lighting)
        of_primitive[i] = keys.setdefault((prim.material, features), len(keys))
    return of_primitive, list(keys)


def front_facing(loaded: LoadedMesh, frame: Frame, triangles: np.ndarray) -> np.ndarray:
    """(N,) bool: GL's gl_FrontFacing for each triangle index (N,): its corners counter-clockwise
    as seen from the eye, or clockwise where the primitive's model matrix mirrors (the renderer
    then declares clockwise the front, so the file's outside stays the front)."""
    positions = world_positions(loaded, frame)
    corners = loaded.faces[triangles]
    a, b, c = (positions[corners[:, k]] for k in range(3))
    g = np.cross(b - a, c - a)
    towards = np.einsum("ij,ij->i", g, np.asarray(frame.camera.eye, dtype=np.float64) - a) > 0.0
    mirrored = np.array([np.linalg.det(frame.primitive_model(i)[:3, :3]) < 0.0 for i in range(len(loaded.primitives))])
    return towards != mirrored[loaded.face_primitive[triangles]]


def _vertex_ranges(loaded: LoadedMesh, group_of_primitive: np.ndarray, group: int) -> np.ndarray:
    """(K,) indices of the vertices of every primitive in ``group``."""
    ranges = [np.arange(p.vertex_start, p.vertex_stop) for i, p in enumerate(loaded.primitives)
              if group_of_primitive[i] == group]
    return np.concatenate(ranges) if ranges else np.zeros(0, dtype=np.int64)


@dataclass(frozen=True)
class Shaded:
    """The oracle at K pixels (:meth:`PixelShader.shade`).

    colour : (K, 3) float64, unclamped linear RGB.
    jump : (K,) float64, how much a discontinuity of the equation within float32 rounding (the
        n.l gate, a spot's hard cut-off) could add or remove there (see :func:`shade`).
    slack : (K,) float64, what the GPU may rightly differ by wherever the pixel is shaded: a
        map's texel decode (``texture.DECODE_TOL`` times the terms the maps multiply) and an
        environment lookup's direction rounding (``environment.ANGLE_RAD``); 0 elsewhere. How
        far the shaded point itself may lie from the pixel centre's is the business of
        :mod:`phongpack.reference.footprint`.
    """

    colour: np.ndarray
    jump: np.ndarray
    slack: np.ndarray


class PixelShader:
    """The oracle of one variant on one mesh and frame, for any set of pixels.

    ``shade(pixels, triangles, barycentric)`` evaluates the equation at the points the
    barycentrics name on those triangles: the visibility's own pixels, the triangle across an edge
    or a coincident twin (alternatives a ray may rightly have missed), or points moved a fraction
    of a pixel (the footprint allowance). What does not depend on the pixels is worked out once,
    when it is made: world positions and normals, the material groups, Gouraud's vertex colours
    (per side under two-sided lighting) and the cube map. Memory per call grows with the pixels
    asked for, not with the image.
    """

    def __init__(self, loaded: LoadedMesh, frame: Frame, shading: str, specular: str | None = None) -> None:
        defines = variant_defines(shading, specular, DEFAULT_MAX_LIGHTS)
        self.loaded, self.frame, self.shading = loaded, frame, shading
        self.blinn = bool(defines.get("PP_SPECULAR_BLINN", 0))
        self.eye = np.asarray(frame.camera.eye, dtype=np.float64)
        self.positions = world_positions(loaded, frame)
        self.normals = world_normals(loaded, frame)
        self.group_of_primitive, self.groups = _groups(loaded, frame, shading)
        lighting = self.lighting = frame.lighting
        self.ff = lighting.fixed_function
        self.viewer = frame.viewer if self.ff else None
        self.two_sided = lighting.two_sided and shading not in ENVIRONMENT_VARIANTS
        self.sides = (False, True) if self.two_sided else (False,)
        self.any_color = any(f.vertex_color for _, f in self.groups)
        self.any_map = any(f.any_map for _, f in self.groups)
        # The output stage, where the groups' programs draw it (the lit variants, a scene's
        # [output] that changes something): the same for every group, as a scene option.
        self.output = frame.output if any(f.output for _, f in self.groups) else None
        self.cube = None
        if shading in ENVIRONMENT_VARIANTS or any(f.reflection for _, f in self.groups):
            from .environment import cube_map

            self.cube = cube_map(frame.environment)
        self.gouraud: dict[bool, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        if shading == "gouraud":
            # The equation at the vertices (vertex colours applied there, and GL's clamp under
            # the fixed-function model), interpolated per pixel later: per side under two-sided
            # lighting, where a back face takes the colours lit with -n and the back material.
            for back in self.sides:
                vertex_ad = np.empty((3, len(self.positions)))
                vertex_spec = np.empty((3, len(self.positions)))
                vertex_jump = np.zeros(len(self.positions))
                for g, (material_index, features) in enumerate(self.groups):
                    verts = _vertex_ranges(loaded, self.group_of_primitive, g)
                    material = frame.back_material(material_index) if back else frame.materials[material_index]
                    normal = np.ascontiguousarray(self.normals[verts].T)
                    ad, spec, j = self._lit_parts(np.ascontiguousarray(self.positions[verts].T),
                                                  -normal if back else normal, material, features,
                                                  loaded.colors[verts].T if features.vertex_color else None)
                    vertex_ad[:, verts], vertex_spec[:, verts], vertex_jump[verts] = ad, spec, j
                self.gouraud[back] = (vertex_ad, vertex_spec, vertex_jump[None])

    def _lit_parts(self, p: np.ndarray, n: np.ndarray, material: Material, features: Features,
                   colours: "np.ndarray | None"):
        """The two lit parts and the gate jump at (3, K) points p with normals n: :meth:`Lit.parts`,
        the vertex colours ``colours`` (3, K) multiplied in, and under the fixed-function model
        folded into GL's clamped colours (emission included)."""
        ad, spec, j = Lit(self.eye, material, self.frame.lights, self.blinn, self.lighting, self.viewer).parts(
            p, n, gate_jump=True)
        if features.vertex_color:
            ad *= colours
        if self.ff:
            ad, spec = fixed_function_colours(ad, spec, material.emission, features.any_map)
        return ad, spec, j

    def shade(self, pixels: np.ndarray, triangles: np.ndarray, barycentric: np.ndarray,
              turn: "tuple[np.ndarray, np.ndarray] | None" = None) -> Shaded:
        """The oracle at pixels (K,) (flat indices, row 0 at the top; they place the environment's
        view rays) on triangles (K,) at barycentrics (K, 3).

        Each pixel is shaded with the material of its triangle's primitive; vertex colours and
        maps multiply the terms docs/equation.md names (colour material), maps sampled by
        :func:`phongpack.reference.texture.sample` at the perspective-correct texture coordinates.
        ``turn`` = (axes (K, 3), angles (K,)): the per-fragment variants' interpolated normal is
        turned by that angle (radians) about that unit axis, perpendicular to it, first (what the
        footprint allowance probes; Gouraud interpolates no normal and ignores it).
        """
        loaded, frame = self.loaded, self.frame
        triangles = np.asarray(triangles)
        count = len(triangles)
        faces = loaded.faces[triangles]
        corners = [np.ascontiguousarray(faces[:, k]) for k in range(3)]
        weights = np.ascontiguousarray(np.asarray(barycentric, dtype=np.float64).T)  # (3, K): one row per corner

        def interpolate(columns: np.ndarray) -> np.ndarray:
            """(C, V) per-vertex rows -> (C, K) at the pixels: sum over k of b_k * value[corner k].
            One 1-D gather per row and corner: several times faster than gathering columns."""
            out = np.empty((columns.shape[0], count))
            for j, row in enumerate(columns):
                out[j] = row[corners[0]] * weights[0] + row[corners[1]] * weights[1] + row[corners[2]] * weights[2]
            return out

        pixel_group = self.group_of_primitive[loaded.face_primitive[triangles]]
        texcoords = interpolate(np.ascontiguousarray(loaded.texcoords.T)) if self.any_map else None
        colour = np.empty((3, count))
        jump = np.zeros(count)
        slack = np.zeros(count)
        shading = self.shading
        facing = front_facing(loaded, frame, triangles) if self.two_sided else None
        if shading == "gouraud":
            interpolated = {back: tuple(interpolate(part) for part in parts) for back, parts in self.gouraud.items()}
            interpolated = {back: (ad, spec, j[0]) for back, (ad, spec, j) in interpolated.items()}
        else:
            p_all = interpolate(np.ascontiguousarray(self.positions.T))
            n_all = interpolate(np.ascontiguousarray(self.normals.T))
            if turn is not None:  # Rodrigues' rotation about an axis perpendicular to n
                axes, angles = np.asarray(turn[0], dtype=np.float64).T, np.asarray(turn[1], dtype=np.float64)
                n_all = n_all * np.cos(angles) + np.cross(axes.T, n_all.T).T * np.sin(angles)
            c_all = interpolate(np.ascontiguousarray(loaded.colors.T)) if self.any_color else None
        seen = None  # (n, v, front) at every pixel: what the environment is seen along
        if self.cube is not None:
            seen = (_normalize_columns(n_all).T, _normalize_columns(self.eye[:, None] - p_all).T,
                    facing if facing is not None else front_facing(loaded, frame, triangles))
        for g, (material_index, features) in enumerate(self.groups):
            idx = np.flatnonzero(pixel_group == g)
            if not len(idx):
                continue
            material = frame.materials[material_index]
            if shading in ENVIRONMENT_VARIANTS:
                from .environment import environment_colour

                n, v, front = (part[idx] for part in seen)
                shown, found = environment_colour(shading, self.cube, n, v, front, material.ior)
                colour[:, idx] = shown.T
                slack[idx] += _direction_slack(found, self.cube.size, "reflect" if shading == "mirror" else "refract")
                continue
            for back in self.sides:
                part = idx if facing is None else idx[facing[idx] != back]
                if len(part):
                    jump[part], slack[part], colour[:, part] = _lit_pixels(
                        part, frame.back_material(material_index) if back else material, features, back,
                        interpolated[back] if shading == "gouraud" else None,
                        None if shading == "gouraud" else (p_all, n_all, c_all), self._lit_parts, texcoords, self.ff)
            if features.reflection:
                from .environment import mirror_colour

                n, v, front = (part[idx] for part in seen)
                rho = float(material.reflectivity)
                mirrored, found = mirror_colour(self.cube, np.where(front[:, None], n, -n), v)
                colour[:, idx] = colour[:, idx] * (1.0 - rho) + mirrored.T * rho
                slack[idx] += _direction_slack([(d, w * rho) for d, w in found], self.cube.size, "reflect")
        return self._written(colour.T, jump, slack)

    def _written(self, colour: np.ndarray, jump: np.ndarray, slack: np.ndarray) -> Shaded:
        """What the program writes for lit colours (K, 3) with their allowances (K,): the output
        stage applied last, as the programs apply it, and the allowances carried through it."""
        if self.output is None:
            return Shaded(colour=colour, jump=jump, slack=slack)
        jump, slack = (carry(colour, part, self.output) for part in (jump, slack))
        return Shaded(colour=apply_output(colour, self.output), jump=jump, slack=slack)


def _direction_slack(found: list, size: int, rays: str) -> np.ndarray:
    """(K,) what the GPU's own rounding of the lookup directions may move the colour by, wherever
    the pixel is: ANGLE_RAD of ``rays`` ("reflect" or "refract") times ``size`` texels a radian
    (at most) times each lookup's share and texel contrast (``found``: (directions, share *
    contrast) per lookup)."""
    from .environment import ANGLE_RAD

    return ANGLE_RAD[rays] * size * sum(weight for _, weight in found)


@dataclass(frozen=True)
class OracleImage:
    """The oracle's image of a visibility and what the GPU may rightly differ by, per pixel.

    image : (H, W, 4) float64, the layout of ``Renderer.render``.
    jump : (H, W) float64, the highlight the n.l gate may add or remove within float32 rounding.
    slack : (H, W) float64, :attr:`Shaded.slack` per pixel (0 where nothing covers it).
    """

    image: np.ndarray
    jump: np.ndarray
    slack: np.ndarray


#: Pixels :func:`shade_details` (and check) shade per call of :meth:`PixelShader.shade`: the
#: working arrays of one call stay a few tens of MB, whatever the image size.
TILE = 1 << 17


def shade_visibility(loaded: LoadedMesh, frame: Frame, vis: Visibility, shading: str,
                     specular: str | None = None, *, gate_jump: bool = False):
    """The oracle image for an already computed visibility (see :func:`shade_details`).

    Returns
    -------
    (H, W, 4) float64
        The layout of ``Renderer.render``: linear RGB, alpha = coverage, row 0 at the top.
    (H, W) float64, only with ``gate_jump``
        Per pixel, how much the highlight could differ where the n.l gate is within float32
        rounding (see :func:`shade`); 0 elsewhere.
    """
    details = shade_details(loaded, frame, vis, shading, specular)
    return (details.image, details.jump) if gate_jump else details.image


def _lit_pixels(idx: np.ndarray, material: Material, features: Features, back: bool,
                interpolated: "tuple[np.ndarray, np.ndarray, np.ndarray] | None",
                at_pixels: "tuple[np.ndarray, np.ndarray, np.ndarray | None] | None", lit_parts,
                texcoords: "np.ndarray | None", ff: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The lit colour (3, K) of pixels ``idx`` (K,) of one material and set of options, with
    their gate jump (K,) and map slack (K,). Gouraud passes the ``interpolated`` parts
    (ambient + diffuse, specular, jump; (3, N), (3, N), (N,) over all pixels); the per-fragment
    variants pass ``at_pixels`` (positions, normals, vertex colours; (3, N) each) and are lit here
    (``back``: with -n, the back face of two-sided lighting). Under the fixed-function model the
    parts are GL's clamped colours already, emission included."""
    if interpolated is not None:
        ad, spec, jump = (interpolated[0][:, idx], interpolated[1][:, idx], interpolated[2][idx])
    else:
        p_all, n_all, c_all = at_pixels
        normal = n_all[:, idx]
        ad, spec, jump = lit_parts(p_all[:, idx], -normal if back else normal, material, features,
                                   c_all[:, idx] if features.vertex_color else None)
    emission = np.repeat((np.zeros(3) if ff else np.asarray(material.emission, dtype=np.float64))[:, None],
                         len(idx), axis=1)
    slack = np.zeros(len(idx))
    if features.any_map:
        from .texture import DECODE_TOL, sample

        uv = texcoords[:, idx].T
        mapped = np.zeros((3, len(idx)))  # the terms a map multiplies, before it does
        if features.diffuse_map:
            mapped += np.abs(ad)
            ad = ad * sample(material.diffuse_map, uv).T
        if features.specular_map:
            mapped += np.abs(spec)
            spec = spec * sample(material.specular_map, uv).T
        if features.emission_map:
            mapped += emission
            emission *= sample(material.emission_map, uv).T
        slack = DECODE_TOL * mapped.max(axis=0)
    return jump, slack, emission + ad + spec


def shade_details(loaded: LoadedMesh, frame: Frame, vis: Visibility, shading: str,
                  specular: str | None = None, shader: "PixelShader | None" = None) -> OracleImage:
    """The oracle image for an already computed visibility: :meth:`PixelShader.shade` at every
    covered pixel (TILE at a time), and with ``[environment] background = true`` the environment
    along the camera ray of every other pixel. ``shader``: one already made for these arguments.
    """
    shader = shader or PixelShader(loaded, frame, shading, specular)
    image = np.zeros((frame.height, frame.width, 4))
    image[..., :3] = frame.background
    jump_image = np.zeros((frame.height, frame.width))
    slack_image = np.zeros((frame.height, frame.width))
    flat, flat_jump, flat_slack = image.reshape(-1, 4), jump_image.reshape(-1), slack_image.reshape(-1)
    pixels = np.flatnonzero(vis.covered)  # 1-D indices: cheaper to gather and scatter than a 2-D mask
    triangles = vis.triangle.reshape(-1)
    barycentric = vis.barycentric.reshape(-1, 3)
    for start in range(0, len(pixels), TILE):
        tile = pixels[start:start + TILE]
        shaded = shader.shade(tile, triangles[tile], barycentric[tile])
        flat[tile, :3] = shaded.colour
        flat[tile, 3] = 1.0
        flat_jump[tile] = shaded.jump
        flat_slack[tile] = shaded.slack
    if frame.environment.background:
        fill_background(frame, image)
    return OracleImage(image, jump_image, slack_image)


def fill_background(frame: Frame, image: np.ndarray) -> None:
    """With ``[environment] background = true``: the environment along the camera ray of each
    pixel of ``image`` ((H, W, 4), changed in place) whose alpha is 0 (no surface covers it)."""
    from .environment import cube_map
    from .visibility import pixel_rays

    flat = image.reshape(-1, 4)
    empty = np.flatnonzero(flat[:, 3] < 0.5)
    cube = cube_map(frame.environment)
    for start in range(0, len(empty), TILE):
        tile = empty[start:start + TILE]
        flat[tile, :3] = cube.sample(pixel_rays(frame, tile)[1], True)


def render(mesh: "LoadedMesh | trimesh.Trimesh | str | Path", scene: "Scene | str | Path | None" = None,
           shading: str = "phong", specular: str | None = None, visibility: str = "raycast",
           renderer: "Renderer | None" = None, max_lights: int = DEFAULT_MAX_LIGHTS) -> np.ndarray:
    """The oracle's image, the same layout as ``Renderer.render``: (H, W, 4) float64.

    ``visibility="raycast"`` needs no GL at all; ``"gpu"`` takes the ID pass of ``renderer``.
    """
    if scene is None:
        scene = Scene()
    elif not isinstance(scene, Scene):
        scene = load_scene(scene)
    loaded = as_loaded(mesh, scene.normals)
    frame = resolve_frame(loaded, scene, renderer.max_lights if renderer is not None else max_lights)
    if visibility == "raycast":
        vis = raycast_visibility(loaded, frame)
    elif visibility == "gpu":
        if renderer is None:
            raise PhongpackError("visibility gpu: needs a Renderer (a GL context)")
        vis = renderer.id_pass(loaded, frame, split=shading != "gouraud")  # as the image is drawn
    else:
        raise PhongpackError(f"visibility: expected gpu or raycast; got {visibility!r}")
    return shade_visibility(loaded, frame, vis, shading, specular)
