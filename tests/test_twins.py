"""The GLSL sources and the float64 oracle are twins: these tests hold them together.

Three layers:

1. The policy constants read from the GLSL text (PP_EPS, the MAX_LIGHTS default, each variant's
   PP_SPECULAR_BLINN, the surface options' defaults, in the sources and the dist copies) equal the
   oracle's and the variant table's.
2. Each EPS-guarded branch rendered on the GPU just below and just above EPS (a head-on quad,
   3x3 pixels, centre pixel at p = 0): compared with the oracle and with values worked by hand,
   so moving PP_EPS (or the oracle's EPS alone) fails.
3. A plain scalar float64 transcription of glsl/chunks/lighting.glsl, material.glsl and
   common.glsl, line by line in the shader's names and order, compared with the oracle's
   vectorised shade() under hypothesis, degenerate inputs included.
"""

from __future__ import annotations

import math
import re
from typing import NamedTuple

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from phongpack import Light, Material, Scene, oracle
from phongpack.model.scene import LIGHT_TYPE_CODES, Camera, Lighting
from phongpack.model.variants import DEFAULT_MAX_LIGHTS, ENVIRONMENT_VARIANTS, LIT_VARIANTS, OPTION_DEFINES, VARIANTS
from phongpack.reference.oracle import EPS

from conftest import GLSL, MODELS

DIST = [GLSL / "dist" / "330", GLSL / "dist" / "300es"]
NUMBER = r"([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)"


def read(path) -> str:
    return path.read_text()


def pp_eps_values(text: str) -> list[float]:
    return [float(x) for x in re.findall(r"const\s+float\s+PP_EPS\s*=\s*" + NUMBER + r"\s*;", text)]


def max_lights_defaults(text: str) -> list[int]:
    return [int(x) for x in re.findall(r"#ifndef\s+MAX_LIGHTS\s*\n\s*#define\s+MAX_LIGHTS\s+(\d+)", text)]


def blinn_defines(text: str) -> list[int]:
    return [int(x) for x in re.findall(r"#define\s+PP_SPECULAR_BLINN\s+(\d+)", text)]


def option_defaults(text: str, name: str) -> list[int]:
    return [int(x) for x in re.findall(rf"#ifndef\s+{name}\s*\n\s*#define\s+{name}\s+(\d+)", text)]


#: PP_EPS as the GLSL states it: the line-by-line transcription below uses this, not the oracle's.
GLSL_EPS = pp_eps_values(read(GLSL / "chunks" / "common.glsl"))[0]


# --- 1. constants --------------------------------------------------------------------------


def test_pp_eps_equals_the_oracles_eps():
    values = pp_eps_values(read(GLSL / "chunks" / "common.glsl"))
    assert values == [EPS]
    for folder in DIST:
        for path in sorted(folder.glob("*")):
            text = read(path)
            found = pp_eps_values(text)
            assert found == ([EPS] if "PP_EPS" in text else []), path
            if "pp_shade" in text or "pp_safe_normalize(" in text:
                assert found == [EPS], path


def test_max_lights_default_equals_the_variant_table():
    assert max_lights_defaults(read(GLSL / "chunks" / "lighting.glsl")) == [DEFAULT_MAX_LIGHTS]
    for folder in DIST:
        for name in LIT_VARIANTS:
            stage = "gouraud.vert" if name == "gouraud" else f"{name}.frag"
            assert max_lights_defaults(read(folder / stage)) == [DEFAULT_MAX_LIGHTS], folder / stage
        for name in ENVIRONMENT_VARIANTS:  # no light arrays, so no capacity
            assert max_lights_defaults(read(folder / f"{name}.frag")) == [], folder / name


def test_optics_define_per_variant_file_equals_the_variant_table():
    # environment.frag's own default is mirror; each copy fixes its variant's value.
    assert re.findall(r"(?m)^#define PP_OPTICS (\d+)$", read(GLSL / "environment.frag")) == ["1"]
    for folder in DIST:
        for name, value in ENVIRONMENT_VARIANTS.items():
            assert re.findall(r"(?m)^#define PP_OPTICS (\d+)$", read(folder / f"{name}.frag")) == [str(value)], name
    assert sorted(ENVIRONMENT_VARIANTS.values()) == [1, 2, 3]
    assert all(VARIANTS[name][:2] == ("phong.vert", "environment.frag") for name in ENVIRONMENT_VARIANTS)


def test_surface_options_are_off_by_default_in_every_file():
    # Each option the harness knows (OPTION_DEFINES) is one #ifndef-guarded #define 0 line, and
    # the commented line a user uncomments turns it on.
    files = [GLSL / "chunks" / "common.glsl"] + [path for folder in DIST for path in sorted(folder.glob("*"))]
    assert len(files) == 1 + 2 * 2 * len(VARIANTS)
    for path in files:
        text = read(path)
        for name in OPTION_DEFINES:
            assert option_defaults(text, name) == [0], (path, name)
            assert len(re.findall(rf"(?m)^// #define {name} 1  // \S", text)) == 1, (path, name)
    for name in VARIANTS.values():  # no stage file overrides an option
        for stage in name[:2]:
            assert not any(re.search(rf"#\s*define\s+{o}\b", read(GLSL / stage)) for o in OPTION_DEFINES), stage


def test_specular_model_per_variant_file_equals_the_variant_table():
    # The stage that includes lighting.glsl defines PP_SPECULAR_BLINN before the include; the
    # chunk's own #ifndef default is the second occurrence and must not contradict it.
    for name in LIT_VARIANTS:
        vert, frag, blinn = VARIANTS[name]
        assert (GLSL / vert).is_file() and (GLSL / frag).is_file()
        shading_stage = vert if name == "gouraud" else frag
        if name != "blinn-phong":  # blinn-phong is phong.frag with the define overridden by the harness
            assert blinn_defines(read(GLSL / shading_stage)) == [int(blinn)], shading_stage
        for folder in DIST:
            stage = f"{name}.vert" if name == "gouraud" else f"{name}.frag"
            assert set(blinn_defines(read(folder / stage))) == {int(blinn)}, folder / stage
    assert VARIANTS["blinn-phong"][:2] == VARIANTS["phong"][:2]
    assert VARIANTS["gouraud"][2] is True and VARIANTS["phong"][2] is False and VARIANTS["blinn-phong"][2] is True


# --- 2. the EPS branches on the GPU ----------------------------------------------------------

FOV = math.degrees(2 * math.atan(0.2))  # window half-width 0.4 at distance 2: the centre pixel sees p = 0
CAMERA = Camera(eye=np.array([0.0, 0.0, 2.0]), target=np.zeros(3), up=np.array([0.0, 1.0, 0.0]), fov_y=FOV,
                near=0.1, far=10.0)
# Shininess 0: every highlight that exists is exactly 1, so the hand values are exact.
MAT = Material(ambient=np.array([0.1, 0.2, 0.3]), diffuse=np.array([0.6, 0.5, 0.4]), specular=np.array([0.3, 0.3, 0.3]),
               shininess=0.0, emission=np.array([0.05, 0.0, 0.02]))
S_AMB = np.array([0.2, 0.2, 0.2])
EMI_AMB = MAT.emission + MAT.ambient * S_AMB  # (0.07, 0.04, 0.08): what is left when a light adds nothing
KD = MAT.diffuse * 1.0  # m_diff * s_diff (s_diff = 1)
KS = MAT.specular * 0.8  # m_spec * s_spec (s_spec = 0.8)
TOL = 1e-4
PER_FRAGMENT = ["phong", "blinn-phong"]


@pytest.fixture(scope="module")
def quad():
    return trimesh.load(MODELS / "quad.obj", force="mesh")


def light(position, attenuation=(1.0, 0.0, 0.0), scale=1.0) -> Light:
    return Light(position=np.array(position, float), ambient=S_AMB, diffuse=np.full(3, 1.0 * scale),
                 specular=np.full(3, 0.8 * scale), attenuation=np.array(attenuation, float))


def render_both(renderer, quad, shading, lights, model=np.eye(4)):
    """GPU image and oracle image (raycast: no GL in the reference) of the 3x3 quad scene."""
    scene = Scene(camera=CAMERA, material=MAT, lights=tuple(lights), model_matrix=model, width=3, height=3)
    gpu = renderer.render(quad, scene, shading=shading)
    ref = oracle.render(quad, scene, shading=shading, visibility="raycast")
    assert gpu[..., 3].all() and ref[..., 3].all()  # the quad covers every pixel
    np.testing.assert_allclose(gpu, ref, atol=TOL)
    return gpu, ref


@pytest.mark.parametrize("shading", PER_FRAGMENT)
@pytest.mark.parametrize("factor", [0.5, 2.0], ids=["below", "above"])
def test_light_on_the_surface(renderer, quad, shading, factor):
    # The light sits r = factor * EPS beneath p = 0 (the side away from n = +z).
    # r < EPS: l = n, so n.l = 1, the highlight is 1 (Phong: refl = n, refl.v = 1; Blinn: h = n);
    #   attenuation 1/(1 + 0 + 0) = 1: i = emi + amb + kd + ks.
    # r > EPS: l = -n, n.l = -1: no diffuse, no highlight (the gate): i = emi + amb.
    r = factor * EPS
    gpu, ref = render_both(renderer, quad, shading, [light([0.0, 0.0, -r])])
    expected = EMI_AMB + KD + KS if factor < 1 else EMI_AMB
    np.testing.assert_allclose(gpu[1, 1, :3], expected, atol=TOL)
    np.testing.assert_allclose(ref[1, 1, :3], expected, atol=1e-12)


@pytest.mark.parametrize("shading", PER_FRAGMENT)
@pytest.mark.parametrize("factor", [0.5, 2.0], ids=["below", "above"])
def test_half_vector_vanishing(renderer, quad, shading, factor):
    # The quad turned round (normal -z) and seen from behind: v = +z, n = -z. The light at
    # (d, 0, -1) is behind p = 0, so l = (d, 0, -1)/sqrt(1 + d^2): n.l ~ 1 (lit), and
    # l + v = (d, 0, 1 - 1/sqrt(1 + d^2)) has length d (to d^2/2).
    # Blinn: |l + v| < EPS -> highlight 0: i = emi + amb + kd; above EPS the highlight is
    #   pp_pow(., 0) = 1: i = emi + amb + kd + ks.
    # Phong has no half vector: refl = 2(n.l)n - l, refl.v = 1 (to d^2), pp_pow(1, 0) = 1 both times.
    d = factor * EPS
    turned = np.diag([-1.0, 1.0, -1.0, 1.0])
    gpu, ref = render_both(renderer, quad, shading, [light([d, 0.0, -1.0])], model=turned)
    highlight = 1.0 if shading == "phong" or factor > 1 else 0.0
    expected = EMI_AMB + KD + highlight * KS
    np.testing.assert_allclose(gpu[1, 1, :3], expected, atol=TOL)
    np.testing.assert_allclose(ref[1, 1, :3], expected, atol=1e-9)


@pytest.mark.parametrize("shading", ["gouraud"] + PER_FRAGMENT)
@pytest.mark.parametrize("factor", [0.5, 2.0], ids=["below", "above"])
def test_normal_length(renderer, quad, shading, factor):
    # Model diag(1, 1, s) leaves the quad (z = 0) where it is but the normal matrix diag(1, 1, 1/s)
    # shrinks the normal to length 1/s = factor * EPS.
    # Below EPS: n = 0 everywhere, n.l = 0: no diffuse, no highlight: i = emi + amb, every pixel.
    # Above EPS: n = +z; the centre pixel has l = v = n: i = emi + amb + kd + ks (attenuation 1).
    s = 1.0 / (factor * EPS)
    gpu, ref = render_both(renderer, quad, shading, [light([0.0, 0.0, 1.0])], model=np.diag([1.0, 1.0, s, 1.0]))
    if factor < 1:
        np.testing.assert_allclose(gpu[..., :3], np.broadcast_to(EMI_AMB, (3, 3, 3)), atol=TOL)
    else:
        assert (gpu[..., :3] > EMI_AMB + 0.1).all()  # lit everywhere
        if shading != "gouraud":
            np.testing.assert_allclose(gpu[1, 1, :3], EMI_AMB + KD + KS, atol=TOL)
            np.testing.assert_allclose(ref[1, 1, :3], EMI_AMB + KD + KS, atol=1e-9)


@pytest.mark.parametrize("shading", ["gouraud"] + PER_FRAGMENT)
def test_attenuation_floor(renderer, quad, shading):
    # Attenuation (c, 0, 0): the denominator is c wherever the light is, floored at EPS.
    # Light colours scaled by 1e-6 keep the image near 1. c = EPS/2 -> 1/EPS = 1e6;
    # c = 2 EPS -> 1/(2 EPS) = 5e5. So the lit part (image - emi - amb) halves from below to
    # above, for every variant and pixel (Gouraud interpolates colours that all halve).
    # Centre pixel (per fragment; l = v = n): below i = emi + amb + kd + ks, above half of kd + ks.
    images = {}
    for factor in (0.5, 2.0):
        lit = light([0.0, 0.0, 1.0], attenuation=(factor * EPS, 0.0, 0.0), scale=1e-6)
        images[factor], ref = render_both(renderer, quad, shading, [lit])
        if shading != "gouraud":
            expected = EMI_AMB + (KD + KS) * (1.0 if factor < 1 else 0.5)
            np.testing.assert_allclose(images[factor][1, 1, :3], expected, atol=TOL)
            np.testing.assert_allclose(ref[1, 1, :3], expected, atol=1e-9)
    below, above = (images[f][..., :3] - EMI_AMB for f in (0.5, 2.0))
    assert (below > 0.1).all()
    np.testing.assert_allclose(below, 2.0 * above, atol=2 * TOL)


# --- 3. a line-by-line float64 transcription, against the fast oracle -------------------------
# Names and order follow glsl/chunks/common.glsl, material.glsl and lighting.glsl; PP_EPS is read
# from the GLSL. Uniforms are arguments: eye (u_eye), lights (u_light_*), the material (u_material_*).

PP_EPS = GLSL_EPS


def length(v) -> float:
    return math.sqrt(float(np.dot(v, v)))


def pp_safe_normalize(v):
    ln = length(v)
    return np.zeros(3) if ln < PP_EPS else v / ln


def pp_pow(base: float, e: float) -> float:
    if e == 0.0:
        return 1.0
    return base**e if base > 0.0 else 0.0


def pp_attenuation(k, r: float) -> float:
    return 1.0 / max(k[0] + k[1] * r + k[2] * r * r, PP_EPS)


def pp_specular_phong(n, l, v, shininess: float) -> float:
    refl = 2.0 * np.dot(n, l) * n - l
    return pp_pow(max(float(np.dot(refl, v)), 0.0), shininess)


def pp_specular_blinn(n, l, v, shininess: float) -> float:
    hv = l + v
    ln = length(hv)
    if ln < PP_EPS:
        return 0.0
    return pp_pow(max(float(np.dot(n, hv / ln)), 0.0), shininess)


def pp_specular(n, l, v, shininess: float, blinn: bool) -> float:
    return pp_specular_blinn(n, l, v, shininess) if blinn else pp_specular_phong(n, l, v, shininess)


class PPMaterial(NamedTuple):
    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    shininess: float
    emission: np.ndarray


def pp_material(material: Material) -> PPMaterial:
    return PPMaterial(material.ambient, material.diffuse, material.specular, material.shininess, material.emission)


def pp_color_material(m: PPMaterial, c) -> PPMaterial:
    return m._replace(ambient=m.ambient * c, diffuse=m.diffuse * c)


PP_POINT_LIGHT, PP_DIRECTIONAL_LIGHT, PP_SPOT_LIGHT = 0, 1, 2  # read from lighting.glsl by a test below


def smoothstep(edge0: float, edge1: float, x: float) -> float:
    t = min(max((x - edge0) / (edge1 - edge0), 0.0), 1.0)
    return t * t * (3.0 - 2.0 * t)


def pp_spot(light_i: Light, l) -> float:
    cone = light_i.cone  # u_light_spot[i]
    d = float(np.dot(-l, light_i.axis))
    if d < cone[0]:
        return 0.0
    s = pp_pow(max(d, 0.0), cone[2])
    return s * smoothstep(cone[0], cone[1], d) if d < cone[1] else s


def pp_light_terms(light_i: Light, p, n, v, m: PPMaterial, blinn: bool):
    kind = LIGHT_TYPE_CODES[light_i.kind]  # u_light_type[i]
    if kind == PP_DIRECTIONAL_LIGHT:
        l = -light_i.axis  # from infinitely far: no attenuation
        attenuation = 1.0
    else:
        to_light = light_i.position - p
        r = length(to_light)
        l = n if r < PP_EPS else to_light / r  # light on the surface: l = n
        attenuation = pp_attenuation(light_i.attenuation, r)
        if kind == PP_SPOT_LIGHT:
            attenuation *= pp_spot(light_i, l)
    ndotl = float(np.dot(n, l))
    f = 1.0 if ndotl > 0.0 else 0.0  # no highlight on a side turned away
    spec = f * pp_specular(n, l, v, m.shininess, blinn)
    ambient = m.ambient * light_i.ambient
    diffuse = max(ndotl, 0.0) * m.diffuse * light_i.diffuse
    highlight = spec * m.specular * light_i.specular
    return ambient, diffuse, highlight, attenuation


def pp_view(p, eye, model: Lighting, viewer):
    if model.fixed_function:
        return pp_safe_normalize(viewer[:3] - p) if viewer[3] != 0.0 else viewer[:3]
    return pp_safe_normalize(eye - p)


def pp_light(p, n_in, eye, m: PPMaterial, lights, blinn: bool, model: Lighting = Lighting(), viewer=None):
    n = pp_safe_normalize(n_in)
    v = pp_view(p, eye, model, viewer)
    ambient_diffuse = m.emission + m.ambient * model.ambient if model.fixed_function else np.zeros(3)
    specular = np.zeros(3)
    for light_i in lights:
        ambient, diffuse, highlight, attenuation = pp_light_terms(light_i, p, n, v, m, blinn)
        if model.fixed_function:
            ambient_diffuse = ambient_diffuse + (ambient + diffuse) * attenuation
        else:
            # The per-light ambient stands outside the attenuation fraction.
            ambient_diffuse = ambient_diffuse + ambient + diffuse * attenuation
        specular = specular + highlight * attenuation
    if model.fixed_function:
        ambient_diffuse, specular = np.clip(ambient_diffuse, 0.0, 1.0), np.clip(specular, 0.0, 1.0)
    return ambient_diffuse, specular


def pp_shade(p, n_in, eye, m: PPMaterial, lights, blinn: bool, model: Lighting = Lighting(), viewer=None):
    n = pp_safe_normalize(n_in)
    v = pp_view(p, eye, model, viewer)
    if model.fixed_function:
        color = m.emission + m.ambient * model.ambient
    else:
        color = m.emission.astype(float).copy()
    for light_i in lights:
        ambient, diffuse, highlight, attenuation = pp_light_terms(light_i, p, n, v, m, blinn)
        if model.fixed_function:
            color = color + (ambient + diffuse + highlight) * attenuation
        else:
            # The per-light ambient stands outside the attenuation fraction.
            color += ambient + (diffuse + highlight) * attenuation
    if model.fixed_function:
        color = np.clip(color, 0.0, 1.0)
    return color


def near_a_branch(p, n_in, eye, lights, blinn: bool, v=None) -> bool:
    """True where float64 rounding could put the two implementations on different sides of a
    discontinuous branch (lengths within rounding of PP_EPS, n.l within rounding of 0, a spot's
    d within rounding of its cut-off). ``v``: the view vector when it is not towards ``eye``."""
    def close(x, threshold, rel):
        return x != threshold and abs(x - threshold) <= rel * abs(threshold)

    if close(length(n_in), PP_EPS, 1e-9) or (v is None and close(length(eye - p), PP_EPS, 1e-9)):
        return True
    n = pp_safe_normalize(n_in)
    v = pp_safe_normalize(eye - p) if v is None else v
    # n.s as the oracle forms it: one matrix product over every light's source, whose rounding
    # depends on how many lights there are (2.8e-17 where np.dot gives exactly 0).
    sources = np.array([lt.position if lt.kind != "directional" else -lt.axis for lt in lights]).reshape(-1, 3)
    n_dot_s = (sources @ n[:, None])[:, 0]
    for light_i, batched in zip(lights, n_dot_s):
        if light_i.kind == "directional":
            l = -light_i.axis
            ndotl = float(np.dot(n, l))
            if (ndotl != 0.0 and abs(ndotl) < 1e-12) or (ndotl > 0.0) != (batched > 0.0):
                return True
            if blinn and abs(length(l + v) - PP_EPS) < 1e-2 * PP_EPS:
                return True
            continue
        to_light = light_i.position - p
        r = length(to_light)
        if close(r, PP_EPS, 1e-9):
            return True
        l = n if r < PP_EPS else to_light / r
        scale = 1.0 + (length(light_i.position) + length(p)) / max(r, PP_EPS)
        ndotl = float(np.dot(n, l))
        if ndotl != 0.0 and abs(ndotl) < 1e-12 * scale:
            return True
        # The oracle expands n.l as (n.s - n.p) / r: exactly 0 here may round to either side there.
        expanded = (float(np.dot(n, light_i.position)) - float(np.dot(n, p))) / max(r, PP_EPS)
        expanded_batched = (float(batched) - float(np.dot(n, p))) / max(r, PP_EPS)
        if r >= PP_EPS and ((ndotl > 0.0) != (expanded > 0.0) or (ndotl > 0.0) != (expanded_batched > 0.0)):
            return True
        # The oracle takes |l + v| as sqrt(l.l + 2 l.v + v.v): about 1e-8 absolute rounding.
        if blinn and abs(length(l + v) - PP_EPS) < 1e-2 * PP_EPS:
            return True
        if light_i.kind == "spot":  # the oracle takes d as (axis.p - axis.s)/r: rounding of 1e-12 x scale
            d = float(np.dot(-l, light_i.axis))
            if any(abs(d - c) < 1e-9 * scale for c in light_i.cone[:2]):
                return True
    return False


finite = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)
vec = st.tuples(finite, finite, finite).map(np.array)
huge = st.tuples(finite, finite, finite).map(lambda t: np.array(t) * 1e6)
axis = st.sampled_from([np.array(a, float) for a in ([1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, -1], [-1, 0, 0])])
normals = st.one_of(vec, axis, st.just(np.zeros(3)), vec.map(lambda t: t * 1e-8), huge)
colour = st.tuples(*[st.floats(0.0, 2.0)] * 3).map(np.array)
attenuation = st.one_of(st.just(np.array([1.0, 0.0, 0.0])), st.just(np.array([0.0, 0.0, 1.0])),
                        st.just(np.array([0.0, 1.0, 0.0])), st.just(np.array([1e-9, 0.0, 0.0])),
                        st.tuples(*[st.floats(0.0, 5.0)] * 3).map(np.array).filter(lambda k: k.sum() > 0),
                        st.tuples(*[st.floats(0.0, 5.0)] * 3).map(lambda t: np.array(t) * 1e6 + 1.0))
shininess = st.one_of(st.just(0.0), st.just(1.0), st.floats(0.0, 2000.0), st.sampled_from([0.5, 128.0, 2000.0]))
directions = st.one_of(vec, axis).filter(lambda d: length(d) > 1e-3)
SEED = (Lighting(), None)
#: The lighting models: the seed's, or the fixed-function one with a local or an infinite viewer.
models = st.one_of(st.just(SEED),
                   st.tuples(colour, st.booleans(), directions).map(
                       lambda t: (Lighting(model="fixed-function", ambient=t[0], local_viewer=t[1]), t[2])))


@st.composite
def cases(draw):
    """(p, n_in, eye, material, lights): positions, lights placed generally or degenerately."""
    p = draw(st.one_of(vec, huge, st.just(np.zeros(3))))
    eye = draw(st.one_of(vec, huge, st.just(p.copy())))  # eye == p: v = 0
    n_in = draw(normals)
    lights = []
    for _ in range(draw(st.integers(0, 3))):
        where = draw(st.sampled_from(["free", "on-surface", "opposite-viewer", "huge", "tangent"]))
        if where == "free":
            pos = draw(vec)
        elif where == "on-surface":
            pos = p.copy()
        elif where == "opposite-viewer":  # l = -v exactly in direction: |l + v| ~ rounding
            pos = p - draw(st.floats(0.5, 4.0)) * (eye - p)
        elif where == "huge":
            pos = draw(huge)
        else:  # in the plane through p spanned by axes when n is an axis: n.l = 0 exactly
            pos = p + np.cross(n_in, draw(axis)) * draw(st.floats(0.5, 4.0))
        kind = draw(st.sampled_from(["point", "point", "directional", "spot", "smooth-spot"]))
        terms = dict(ambient=draw(colour), diffuse=draw(colour), specular=draw(colour))
        if kind == "point":
            lights.append(Light(position=pos, attenuation=draw(attenuation), **terms))
        elif kind == "directional":
            lights.append(Light(type="directional", direction=draw(directions), **terms))
        else:  # a spot aimed at p or anywhere, GL's cone (cut-off 180 included) or the smooth one
            aim = draw(st.one_of(directions, st.just(p - pos)).filter(lambda d: length(d) > 1e-3))
            cone = ({"spot_cutoff": draw(st.one_of(st.floats(0.0, 90.0), st.just(180.0))),
                     "spot_exponent": draw(st.one_of(st.just(0.0), st.floats(0.0, 128.0)))} if kind == "spot" else
                    {"spot_inner": (inner := draw(st.floats(0.0, 80.0))), "spot_outer": draw(st.floats(inner + 0.5, 90.0))})
            lights.append(Light(type="spot", position=pos, attenuation=draw(attenuation), direction=aim, **terms, **cone))
    material = Material(ambient=draw(colour), diffuse=draw(colour), specular=draw(colour),
                        shininess=draw(shininess), emission=draw(colour))
    return p, n_in, eye, material, tuple(lights)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(case=cases(), blinn=st.booleans(), model=models)
@example(case=(np.zeros(3), np.zeros(3), np.array([0.0, 0.0, 2.0]), MAT,
               (light([0.0, 0.0, 1.0]),)), blinn=True, model=SEED)  # zero normal
@example(case=(np.zeros(3), np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 2.0]), MAT,
               (light([0.0, 0.0, 0.0]),)), blinn=False, model=SEED)  # light on the surface
@example(case=(np.zeros(3), np.array([0.0, 0.0, -1.0]), np.array([0.0, 0.0, 2.0]), MAT,
               (light([0.0, 0.0, -1.0]),)), blinn=True, model=SEED)  # light opposite the viewer, lit side
@example(case=(np.zeros(3), np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 2.0]), MAT,
               (light([1.0, 0.0, 0.0]),)), blinn=False, model=SEED)  # n.l = 0 exactly, shininess 0: gate closed
@example(case=(np.zeros(3), np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 2.0]), MAT,
               (light([0.0, 0.0, 1.0], attenuation=(0.0, 0.0, 1e-9)),)), blinn=True, model=SEED)  # only s_q, floored
@example(case=(np.zeros(3), np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 2.0]), MAT,
               (Light(type="spot", position=np.array([0.0, -1.0, 1.0]), direction=np.array([0.0, 1.0, -1.0]),
                      spot_cutoff=0.0, spot_exponent=3.0),)), blinn=True, model=SEED)  # on the axis of a 0 degree cone
@example(case=(np.zeros(3), np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 2.0]), MAT,
               (Light(type="directional", direction=np.array([0.0, 0.0, -1.0]), diffuse=np.full(3, 5.0)),)),
         blinn=True, model=(Lighting(model="fixed-function"), np.array([0.0, 0.0, 1.0])))  # clamped at 1
@example(case=(np.array([0.3, 0.2, 0.0]), np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 2.0]),
               Material(ambient=MAT.ambient, diffuse=MAT.diffuse, specular=MAT.specular, shininess=16.0),
               (Light(type="directional", direction=np.array([0.0, 0.0, -1.0])),)),
         blinn=True, model=(Lighting(model="fixed-function"), np.array([0.6, 0.0, 0.8])))  # infinite viewer
@example(case=(np.zeros(3), np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 2.0]), MAT,
               (Light(type="spot", position=np.array([0.0, 0.0, 1.0]), direction=np.array([0.5, 0.0, -1.0]),
                      spot_inner=20.0, spot_outer=30.0),)), blinn=False, model=SEED)  # in the smooth band
def test_line_by_line_reference_equals_the_oracle(case, blinn, model):
    p, n_in, eye, material, lights = case
    lighting, towards = model
    # u_viewer: the eye (local viewer) or a unit direction (GL's infinite viewer).
    viewer = None if towards is None else (np.array([*eye, 1.0]) if lighting.local_viewer
                                           else np.array([*(towards / length(towards)), 0.0]))
    v = None if viewer is None or viewer[3] != 0.0 else viewer[:3]
    assume(not near_a_branch(p, n_in, eye, lights, blinn, v))
    if lighting.fixed_function:  # dimmer, so that the clamp at 1 hides few differences
        material = Material(ambient=material.ambient / 4, diffuse=material.diffuse / 4, specular=material.specular / 4,
                            shininess=material.shininess, emission=material.emission / 8)
    m = pp_material(material)
    expected = pp_shade(p, n_in, eye, m, lights, blinn, lighting, viewer)
    got = oracle.shade(p[None], n_in[None], eye, material, lights, blinn, lighting=lighting, viewer=viewer)[0]
    # The oracle expands n.l = (n.s - n.p)/r: with coordinates of 1e6 that cancels about 1e-10.
    np.testing.assert_allclose(got, expected, rtol=1e-6, atol=1e-9 * (1.0 + np.abs(expected).max()))
    # pp_light's split (what the maps multiply) sums to the same colour; under the fixed-function
    # model it is GL's two clamped colours, emission in the first.
    ambient_diffuse, specular = pp_light(p, n_in, eye, m, lights, blinn, lighting, viewer)
    split = ambient_diffuse + specular + (0.0 if lighting.fixed_function else m.emission)
    if lighting.fixed_function:  # clamped apart: equal to the single clamped colour only below 1
        expected = np.where(split <= 1.0, expected, split)
    np.testing.assert_allclose(split, expected, rtol=1e-12, atol=1e-12 * (1.0 + np.abs(expected).max()))


def test_reference_reads_the_glsl_eps():
    assert PP_EPS == EPS
    # One exact value from the transcription: light on the surface, l = n = v, attenuation 1.
    out = pp_shade(np.zeros(3), np.array([0.0, 0.0, 2.0]), np.array([0.0, 0.0, 1.0]), pp_material(MAT),
                   (light([0.0, 0.0, 0.5 * EPS]),), blinn=True)
    np.testing.assert_allclose(out, EMI_AMB + KD + KS, atol=1e-12)
    # Colour material: c multiplies the ambient and diffuse terms only.
    c = np.array([0.5, 0.25, 2.0])
    out = pp_shade(np.zeros(3), np.array([0.0, 0.0, 2.0]), np.array([0.0, 0.0, 1.0]),
                   pp_color_material(pp_material(MAT), c), (light([0.0, 0.0, 0.5 * EPS]),), blinn=True)
    np.testing.assert_allclose(out, MAT.emission + (MAT.ambient * S_AMB + KD) * c + KS, atol=1e-12)


def test_light_type_codes_equal_the_glsl_constants():
    text = read(GLSL / "chunks" / "lighting.glsl")
    found = {name: int(v) for name, v in re.findall(r"const\s+int\s+(PP_\w+_LIGHT)\s*=\s*(\d+)\s*;", text)}
    assert found == {"PP_POINT_LIGHT": LIGHT_TYPE_CODES["point"], "PP_DIRECTIONAL_LIGHT": LIGHT_TYPE_CODES["directional"],
                     "PP_SPOT_LIGHT": LIGHT_TYPE_CODES["spot"]}
    assert (PP_POINT_LIGHT, PP_DIRECTIONAL_LIGHT, PP_SPOT_LIGHT) == tuple(found[k] for k in
                                                                         ("PP_POINT_LIGHT", "PP_DIRECTIONAL_LIGHT", "PP_SPOT_LIGHT"))
    for folder in DIST:  # the drop-in copies carry the same values
        for path in folder.glob("*"):
            copy = dict(re.findall(r"const\s+int\s+(PP_\w+_LIGHT)\s*=\s*(\d+)\s*;", read(path)))
            assert {k: int(v) for k, v in copy.items()} in ({}, found), path


def test_near_a_branch_sees_the_oracles_batched_rounding():
    # n.l exactly 0 by np.dot, 2.8e-17 in the oracle's product over both lights' sources: with
    # shininess 0 the two sides of the gate differ by the whole highlight (pow(0, 0) = 1), so the
    # property test must leave such a case out (found by it under load: one light on the surface).
    n = np.array([0.0, 1.25, 1.0])
    lights = (light([0.0, 0.0, 0.0]), light([0.0, 1.0, -1.25]))
    assert near_a_branch(np.zeros(3), n, np.zeros(3), lights, False)
    assert not near_a_branch(np.zeros(3), n, np.array([0.0, 0.0, 2.0]), (light([0.0, 2.0, 1.0]),), False)
