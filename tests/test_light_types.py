"""Directional and spot lights, the fixed-function model and two-sided lighting: cases worked by
hand in float64 (the oracle, and the GPU where a pixel's point is known exactly), then the GPU
against the oracle for every lit variant, both models and each mix of light types.

The hand cases shade points of the plane z = 0 with normal n = +z (the bundled quad: the camera
at (0, 0, +-2) looking at the origin sees the pixel centre of a 9 x 9 image at p = (0, 0, 0)).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from phongpack import Light, Material, Scene, load_mesh, oracle
from phongpack.model.frame import resolve_frame
from phongpack.model.scene import Camera, Lighting, scene_from_dict
from phongpack.verify.check import run_check

from conftest import APPEARANCE, MODELS

QUAD = MODELS / "quad.obj"
FOV = math.degrees(2 * math.atan(0.2))  # the window at distance 2 is [-0.4, 0.4]^2: the quad fills it
UP = np.array([0.0, 0.0, 1.0])
EYE = np.array([0.0, 0.0, 2.0])
FF = Lighting(model="fixed-function", ambient=np.zeros(3))
BLACK = np.zeros(3)
WHITE = np.ones(3)
LIT = ["gouraud", "phong", "blinn-phong"]


@pytest.fixture
def renderer(api_renderer):
    """Every GPU test of this module runs on desktop GL and on OpenGL ES (conftest's api_renderer)."""
    return api_renderer


def v3(*xs: float) -> np.ndarray:
    return np.array(xs, dtype=np.float64)


def on_plane(*xs: float) -> np.ndarray:
    """(N, 3) points (x, 0, 0) of the plane z = 0."""
    return np.array([[x, 0.0, 0.0] for x in xs])


def normals(count: int) -> np.ndarray:
    return np.repeat(UP[None], count, axis=0)


def camera(eye=(0.0, 0.0, 2.0)) -> Camera:
    return Camera(eye=np.array(eye, float), target=np.zeros(3), up=np.array([0.0, 1.0, 0.0]), fov_y=FOV, near=0.1,
                  far=10.0)


# A material whose only term is the diffuse, and one with every term.
DIFFUSE_ONLY = Material(ambient=BLACK, diffuse=v3(0.6, 0.5, 0.4), specular=BLACK, shininess=8.0, emission=BLACK)
MATERIAL = Material(ambient=v3(0.1, 0.2, 0.3), diffuse=v3(0.6, 0.5, 0.4), specular=v3(0.3, 0.3, 0.3), shininess=8.0,
                    emission=v3(0.05, 0.0, 0.02))


def spot(cutoff: float | None = None, exponent: float = 0.0, inner: float | None = None, outer: float | None = None,
         **kw) -> Light:
    """A white spot at (0, 0, 1) pointing straight down at the plane (axis (0, 0, -1))."""
    base = dict(type="spot", position=v3(0, 0, 1), direction=v3(0, 0, -1), ambient=BLACK, diffuse=WHITE,
                specular=BLACK)
    base.update(kw)
    if outer is not None:
        return Light(spot_inner=inner, spot_outer=outer, **base)
    return Light(spot_cutoff=cutoff, spot_exponent=exponent, **base)


# --- directional ----------------------------------------------------------------------------------

def test_directional_diffuse_is_cos_angle_times_the_colours_and_never_attenuated():
    # direction (0, -3, -4) travels down and towards -y; unit (0, -0.6, -0.8), so l = (0, 0.6, 0.8)
    # and n.l = 0.8 = cos of the angle between the light and the normal.
    # diffuse = 0.8 * m_diff * s_diff = 0.8 * (0.6, 0.5, 0.4) * (1, 0.5, 0.25) = (0.48, 0.2, 0.08).
    # The attenuation (0, 0, 1) would be 1/r^2 for a point light: a directional light ignores it,
    # so every point, near or far, gets the same colour.
    light = Light(type="directional", direction=v3(0, -3, -4), ambient=BLACK, diffuse=v3(1, 0.5, 0.25),
                  specular=BLACK, attenuation=v3(0, 0, 1))
    points = np.array([[0.0, 0.0, 0.0], [5.0, 0.0, 0.0], [0.0, -30.0, 0.0], [0.25, 0.25, 0.0]])
    out = oracle.shade(points, normals(4), EYE, DIFFUSE_ONLY, (light,), blinn=True)
    np.testing.assert_allclose(out, np.tile([0.48, 0.2, 0.08], (4, 1)), rtol=0, atol=1e-15)
    # From behind (n.l = -0.8) it adds nothing.
    back = oracle.shade(points[:1], -normals(1), EYE, DIFFUSE_ONLY, (light,), blinn=True)
    np.testing.assert_array_equal(back, [[0.0, 0.0, 0.0]])


@pytest.mark.parametrize("shading", LIT)
def test_directional_light_on_the_gpu_is_one_colour_over_the_quad(renderer, shading):
    # The same light and material, plus the material's ambient 0.1 * s_amb 0.5 = 0.05 per channel:
    # each pixel is (0.53, 0.25, 0.13), whatever the variant (n.l is 0.8 at every vertex and pixel).
    light = Light(type="directional", direction=v3(0, -3, -4), ambient=np.full(3, 0.5), diffuse=v3(1, 0.5, 0.25),
                  specular=BLACK)
    material = Material(ambient=np.full(3, 0.1), diffuse=v3(0.6, 0.5, 0.4), specular=BLACK, shininess=8.0,
                        emission=BLACK)
    image = renderer.render(QUAD, Scene(camera=camera(), material=material, lights=(light,), width=9, height=9),
                            shading=shading)
    np.testing.assert_allclose(image[..., :3], np.broadcast_to([0.53, 0.25, 0.13], (9, 9, 3)), atol=1e-6)


# --- spot: GL's cut-off and exponent ---------------------------------------------------------------

def test_gl_spot_inside_at_and_outside_the_cutoff():
    # Spot at (0, 0, 1) pointing down, cut-off 45 degrees, exponent 2, no attenuation (1, 0, 0).
    # At p = (x, 0, 0): r = sqrt(1 + x^2), l = (-x, 0, 1)/r, so d = -l.axis = 1/r = n.l.
    #   inside, x = 0.5: r^2 = 1.25, d = n.l = 0.894427191 (26.6 degrees off the axis);
    #     colour = n.l * d^2 * m_diff = 0.894427191 * 0.8 * m_diff = 0.715541753 * (0.6, 0.5, 0.4).
    #   on the axis, x = 0: d = n.l = 1: colour = m_diff.
    #   outside, x = 1.5: 56.3 degrees off the axis > 45: 0.
    light = spot(cutoff=45.0, exponent=2.0)
    out = oracle.shade(on_plane(0.5, 0.0, 1.5), normals(3), EYE, DIFFUSE_ONLY, (light,), blinn=True)
    np.testing.assert_allclose(out[0], 1.6 / math.sqrt(5.0) * DIFFUSE_ONLY.diffuse, rtol=1e-14)
    np.testing.assert_allclose(out[1], DIFFUSE_ONLY.diffuse, rtol=1e-14)
    np.testing.assert_array_equal(out[2], [0.0, 0.0, 0.0])
    # Exactly at the cut-off the spot is lit (d >= cos cutoff), with d^exponent: cos(45)^2 = 0.5.
    cos45 = math.cos(math.radians(45.0))
    np.testing.assert_allclose(oracle.spot_factor(light, np.array([cos45, np.nextafter(cos45, 0.0)])),
                               [0.5, 0.0], rtol=1e-15, atol=0)


def test_gl_spot_with_cutoff_zero_lights_only_its_axis():
    # cos 0 = 1 exactly and the point under the spot has d = 1 exactly: at the cut-off, so lit
    # (Mesa's own fixed function, with d > cos cutoff, would leave it dark). A point a hair off the
    # axis (x = 1e-4: d = 1 - 5e-9) is outside.
    light = spot(cutoff=0.0, exponent=3.0)
    out = oracle.shade(on_plane(0.0, 1e-4), normals(2), EYE, DIFFUSE_ONLY, (light,), blinn=True)
    np.testing.assert_array_equal(out, [DIFFUSE_ONLY.diffuse, BLACK])


def test_gl_spot_exponent_is_applied():
    # Cut-off 90 (the half-space below the spot), x = 1: d = n.l = 1/sqrt(2).
    # exponent 0: d^0 = 1, colour = n.l m_diff = 0.707106781 m_diff; exponent 4: d^4 = 0.25,
    # colour = 0.25 * 0.707106781 m_diff = 0.176776695 m_diff.
    flat, sharp = (oracle.shade(on_plane(1.0), normals(1), EYE, DIFFUSE_ONLY, (spot(cutoff=90.0, exponent=e),),
                                blinn=True)[0] for e in (0.0, 4.0))
    np.testing.assert_allclose(flat, DIFFUSE_ONLY.diffuse / math.sqrt(2.0), rtol=1e-14)
    np.testing.assert_allclose(sharp, 0.25 * DIFFUSE_ONLY.diffuse / math.sqrt(2.0), rtol=1e-14)


@pytest.mark.parametrize("shading", ["phong", "blinn-phong"])
def test_gl_spot_cutoff_zero_on_the_gpu_lights_the_centre_pixel_only(renderer, shading):
    # The centre pixel of a 9 x 9 view is p = (0, 0, 0), on the axis: lit, m_diff (0.6, 0.5, 0.4);
    # the next pixel centre is 0.089 away, 5.1 degrees off the axis: dark (0, 0, 0).
    scene = Scene(camera=camera(), material=DIFFUSE_ONLY, lights=(spot(cutoff=0.0, exponent=3.0),), width=9, height=9)
    image = renderer.render(QUAD, scene, shading=shading)[..., :3]
    np.testing.assert_allclose(image[4, 4], DIFFUSE_ONLY.diffuse, atol=1e-6)
    dark = np.ones((9, 9), bool)
    dark[4, 4] = False
    np.testing.assert_array_equal(image[dark], np.zeros((80, 3)))


def test_spot_cutoff_180_is_a_point_light(renderer):
    # GL_SPOT_CUTOFF 180 means no cone: whatever the direction and exponent, the same colours as a
    # point light at the position, in the oracle and on the GPU (the same program, bit for bit).
    common = dict(position=v3(0.4, 0.9, 1.5), ambient=np.full(3, 0.1), diffuse=v3(0.9, 0.8, 0.7),
                  specular=np.full(3, 0.6), attenuation=v3(1.0, 0.2, 0.1))
    as_spot = Light(type="spot", direction=v3(1, 0, 0), spot_cutoff=180.0, spot_exponent=5.0, **common)
    point = Light(**common)
    assert as_spot.kind == "point"
    rng = np.random.default_rng(7)
    p, n = rng.uniform(-1, 1, (50, 3)), rng.normal(size=(50, 3))
    for blinn in (True, False):
        np.testing.assert_array_equal(oracle.shade(p, n, EYE, MATERIAL, (as_spot,), blinn),
                                      oracle.shade(p, n, EYE, MATERIAL, (point,), blinn))
    images = [renderer.render(MODELS / "sphere_low.obj", Scene(material=MATERIAL, lights=(light,), width=24, height=24))
              for light in (as_spot, point)]
    assert images[0][..., 3].sum() > 100  # the sphere is in view
    np.testing.assert_array_equal(images[0], images[1])


# --- spot: the smooth cone --------------------------------------------------------------------------

def test_smooth_spot_at_the_midpoint_angle():
    # inner 10, outer 20 degrees; the point 15 degrees off the axis: x = tan 15, d = n.l = cos 15.
    #   cos 10 = 0.984807753, cos 15 = 0.965925826, cos 20 = 0.939692621
    #   t = (cos 15 - cos 20)/(cos 10 - cos 20) = 0.026233205/0.045115132 = 0.581472429
    #   smoothstep = t^2 (3 - 2t) = 0.338110 * 1.837055 = 0.621127055
    #   colour = n.l * smoothstep * m_diff = 0.965925826 * 0.621127055 = 0.599962663 * m_diff
    # Inside the inner cone (5 degrees) the factor is 1 (no exponent): colour = cos 5 * m_diff;
    # outside the outer one (25 degrees) 0; halfway between the cosines t = 1/2: smoothstep 1/2.
    light = spot(inner=10.0, outer=20.0)
    xs = [math.tan(math.radians(a)) for a in (15.0, 5.0, 25.0)]
    out = oracle.shade(on_plane(*xs), normals(3), EYE, DIFFUSE_ONLY, (light,), blinn=True)
    np.testing.assert_allclose(out[0], 0.599962663 * DIFFUSE_ONLY.diffuse, rtol=1e-8)
    np.testing.assert_allclose(out[1], math.cos(math.radians(5.0)) * DIFFUSE_ONLY.diffuse, rtol=1e-14)
    np.testing.assert_array_equal(out[2], BLACK)
    c10, c20 = math.cos(math.radians(10.0)), math.cos(math.radians(20.0))
    np.testing.assert_allclose(oracle.spot_factor(light, np.array([(c10 + c20) / 2, c10, c20])), [0.5, 1.0, 0.0],
                               rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("shading", ["phong", "blinn-phong"])
def test_smooth_spot_on_the_gpu(renderer, shading):
    # The spot straight above the centre pixel's point at height 1, inner 0, outer 30 degrees. The
    # pixel (row 4, column 6) has its centre at x = 2 * 0.8/9 = 0.177778: 10.08 degrees off,
    # d = n.l = 1/sqrt(1 + 0.177778^2) = 0.984563; cos 30 = 0.866025;
    # t = (0.984563 - 0.866025)/(1 - 0.866025) = 0.118537/0.133975 = 0.884773,
    # smoothstep = t^2 (3 - 2t) = 0.782823 * 1.230454 = 0.963228;
    # colour = 0.984563 * 0.963228 = 0.948358 * m_diff. The centre (on the axis): m_diff.
    scene = Scene(camera=camera(), material=DIFFUSE_ONLY, lights=(spot(inner=0.0, outer=30.0),), width=9, height=9)
    image = renderer.render(QUAD, scene, shading=shading)[..., :3]
    x = 2 * 0.8 / 9
    d = 1 / math.sqrt(1 + x * x)
    t = (d - math.cos(math.radians(30))) / (1 - math.cos(math.radians(30)))
    assert abs(d * t * t * (3 - 2 * t) - 0.948358) < 1e-6
    np.testing.assert_allclose(image[4, 6], 0.948358 * DIFFUSE_ONLY.diffuse, atol=2e-6)
    np.testing.assert_allclose(image[4, 4], DIFFUSE_ONLY.diffuse, atol=1e-6)


# --- the fixed-function model ----------------------------------------------------------------------

def test_fixed_function_global_ambient():
    # No lights: clamp(m_emi + m_amb * a_global) = (0.05, 0, 0.02) + (0.1, 0.2, 0.3) * 0.2
    # = (0.07, 0.04, 0.08). The seed model has no global ambient: emission only.
    p = on_plane(0.0)
    ff = oracle.shade(p, normals(1), EYE, MATERIAL, (), True, lighting=Lighting(model="fixed-function"))
    seed = oracle.shade(p, normals(1), EYE, MATERIAL, (), True)
    np.testing.assert_allclose(ff, [[0.07, 0.04, 0.08]], rtol=1e-14)
    np.testing.assert_allclose(seed, [MATERIAL.emission], rtol=1e-14)


def test_fixed_function_attenuates_and_spots_the_per_light_ambient():
    # Point light at (0, 0, 1), attenuation (2, 0, 0): 1/2 at p = 0; s_amb 0.4 and no diffuse or
    # specular light. m_amb * s_amb = (0.04, 0.08, 0.12).
    #   fixed-function: 0.5 * (0.04, 0.08, 0.12) = (0.02, 0.04, 0.06) (a_global 0 here)
    #   seed:           (0.04, 0.08, 0.12), outside the attenuation
    # A GL spot pointing away (outside its cone): fixed-function 0, seed still (0.04, 0.08, 0.12).
    material = replace_material(MATERIAL, emission=BLACK)
    point = Light(position=v3(0, 0, 1), ambient=np.full(3, 0.4), diffuse=BLACK, specular=BLACK, attenuation=v3(2, 0, 0))
    away = spot(cutoff=30.0, ambient=np.full(3, 0.4), diffuse=BLACK, direction=v3(0, 0, 1))
    p, n = on_plane(0.0), normals(1)
    np.testing.assert_allclose(oracle.shade(p, n, EYE, material, (point,), True, lighting=FF), [[0.02, 0.04, 0.06]],
                               rtol=1e-14)
    np.testing.assert_allclose(oracle.shade(p, n, EYE, material, (point,), True), [[0.04, 0.08, 0.12]], rtol=1e-14)
    np.testing.assert_array_equal(oracle.shade(p, n, EYE, material, (away,), True, lighting=FF), [[0.0, 0.0, 0.0]])
    np.testing.assert_allclose(oracle.shade(p, n, EYE, material, (away,), True), [[0.04, 0.08, 0.12]], rtol=1e-14)


def replace_material(m: Material, **kw) -> Material:
    from dataclasses import replace

    return replace(m, **kw)


def test_fixed_function_clamps_at_one_per_channel():
    # Directional light straight down (n.l = 1), s_diff = 3: diffuse 3 * (0.6, 0.5, 0.4)
    # = (1.8, 1.5, 1.2), plus ambient (0.1, 0.2, 0.3) * 0.2 = (0.02, 0.04, 0.06): above 1 in every
    # channel, clamped to 1. With s_diff = (3, 1, 0.5): (1.82, 0.54, 0.26): only red clamps.
    # The seed model is not clamped: (1.8, 1.5, 1.2) + m_amb * s_amb 0.
    material = replace_material(MATERIAL, emission=BLACK, specular=BLACK)
    p, n = on_plane(0.0), normals(1)
    lighting = Lighting(model="fixed-function")
    for s_diff, expected in (((3.0, 3.0, 3.0), (1.0, 1.0, 1.0)), ((3.0, 1.0, 0.5), (1.0, 0.54, 0.26))):
        light = Light(type="directional", direction=v3(0, 0, -1), ambient=BLACK, diffuse=v3(*s_diff), specular=BLACK)
        np.testing.assert_allclose(oracle.shade(p, n, EYE, material, (light,), True, lighting=lighting), [expected],
                                   rtol=1e-14)
    bright = Light(type="directional", direction=v3(0, 0, -1), ambient=BLACK, diffuse=np.full(3, 3.0), specular=BLACK)
    np.testing.assert_allclose(oracle.shade(p, n, EYE, material, (bright,), True), [[1.8, 1.5, 1.2]], rtol=1e-14)


@pytest.mark.parametrize("blinn", [True, False], ids=["blinn", "phong"])
def test_fixed_function_infinite_viewer_versus_local_viewer(blinn):
    # Directional light straight down: l = (0, 0, 1) = n; the point p = (0.5, 0, 0); eye (0, 0, 2).
    # Infinite viewer: v = (0, 0, 1) at every point: h = n (Blinn) and r = n (Phong), spec = 1.
    # Local viewer: v = (-0.5, 0, 2)/sqrt(4.25) = (-0.242535625, 0, 0.970142500).
    #   Blinn: l + v = (-0.242535625, 0, 1.970142500), |l + v|^2 = 3.940285000,
    #          n.h = 1.970142500/1.985015113 = 0.992507557, ^16 = 0.886627409
    #   Phong: r = n, r.v = 0.970142500, ^16 = 0.615699060
    # colour = clamp(m_spec * s_spec * spec) with m_spec 0.3, s_spec 1 (no diffuse, no ambient).
    material = Material(ambient=BLACK, diffuse=BLACK, specular=np.full(3, 0.3), shininess=16.0, emission=BLACK)
    light = Light(type="directional", direction=v3(0, 0, -1), ambient=BLACK, diffuse=BLACK, specular=WHITE)
    p, n = on_plane(0.5), normals(1)
    infinite = oracle.shade(p, n, EYE, material, (light,), blinn, lighting=FF, viewer=v3(0, 0, 1, 0))
    local = oracle.shade(p, n, EYE, material, (light,), blinn, lighting=replace_lighting(FF, local_viewer=True),
                         viewer=v3(*EYE, 1))
    np.testing.assert_allclose(infinite, [[0.3, 0.3, 0.3]], rtol=1e-14)
    np.testing.assert_allclose(local, [np.full(3, 0.3 * (0.886627409 if blinn else 0.615699060))], rtol=1e-8)


def replace_lighting(lighting: Lighting, **kw) -> Lighting:
    from dataclasses import replace

    return replace(lighting, **kw)


def test_frame_viewer_is_the_view_axis_or_the_eye():
    # Eye (0.3, -0.2, 2) looking at the origin: the infinite viewer is the unit vector from the
    # target to the eye, (0.3, -0.2, 2)/sqrt(4.13), with w = 0; a local viewer is (eye, 1).
    loaded = load_mesh(QUAD)
    cam = camera((0.3, -0.2, 2.0))
    infinite = resolve_frame(loaded, Scene(camera=cam, lighting=Lighting(model="fixed-function")), 16).viewer
    local = resolve_frame(loaded, Scene(camera=cam, lighting=Lighting(model="fixed-function", local_viewer=True)),
                          16).viewer
    np.testing.assert_allclose(infinite, [0.3 / math.sqrt(4.13), -0.2 / math.sqrt(4.13), 2 / math.sqrt(4.13), 0.0],
                               rtol=1e-14)
    np.testing.assert_array_equal(local, [0.3, -0.2, 2.0, 1.0])


@pytest.mark.parametrize("shading", ["phong", "blinn-phong"])
def test_fixed_function_on_the_gpu_centre_pixel(renderer, shading):
    # Point light at (0, 0, 1) over p = 0 (r = 1, l = n = v = (0, 0, 1), spec = 1), attenuation
    # (2, 0, 0): 1/2; s_amb 0.4, s_diff 1, s_spec 0.8; MATERIAL; fixed-function with a_global 0.5:
    #   m_emi + m_amb a_global = (0.05, 0, 0.02) + (0.05, 0.1, 0.15)             = (0.10, 0.10, 0.17)
    #   0.5 (m_amb s_amb + m_diff + m_spec s_spec) = 0.5 ((0.04, 0.08, 0.12) + (0.6, 0.5, 0.4) + 0.24)
    #                                              = (0.44, 0.41, 0.38)
    #   colour = (0.54, 0.51, 0.55)
    # seed: m_emi + m_amb s_amb + 0.5 (m_diff + m_spec s_spec)
    #   = (0.05, 0, 0.02) + (0.04, 0.08, 0.12) + (0.42, 0.37, 0.32) = (0.51, 0.45, 0.46)
    light = Light(position=v3(0, 0, 1), ambient=np.full(3, 0.4), diffuse=WHITE, specular=np.full(3, 0.8),
                  attenuation=v3(2, 0, 0))
    base = dict(camera=camera(), material=MATERIAL, lights=(light,), width=9, height=9)
    ff = renderer.render(QUAD, Scene(**base, lighting=Lighting(model="fixed-function", ambient=np.full(3, 0.5))),
                         shading=shading)
    seed = renderer.render(QUAD, Scene(**base), shading=shading)
    np.testing.assert_allclose(ff[4, 4, :3], [0.54, 0.51, 0.55], atol=1e-6)
    np.testing.assert_allclose(seed[4, 4, :3], [0.51, 0.45, 0.46], atol=1e-6)


@pytest.mark.parametrize("shading", LIT)
def test_fixed_function_clamps_on_the_gpu(renderer, shading):
    # A directional light straight down with s_diff (3, 1, 0.5) over the whole quad: n.l = 1 at
    # every vertex and pixel, so every variant gives clamp((1.8, 0.5, 0.2) + (0.02, 0.04, 0.06))
    # = (1, 0.54, 0.26) (a_global 0.2, no emission, no highlight); seed (1.8, 0.5, 0.2).
    material = replace_material(MATERIAL, emission=BLACK, specular=BLACK)
    light = Light(type="directional", direction=v3(0, 0, -1), ambient=BLACK, diffuse=v3(3, 1, 0.5), specular=BLACK)
    base = dict(camera=camera(), material=material, lights=(light,), width=9, height=9)
    ff = renderer.render(QUAD, Scene(**base, lighting=Lighting(model="fixed-function")), shading=shading)
    seed = renderer.render(QUAD, Scene(**base), shading=shading)
    np.testing.assert_allclose(ff[..., :3], np.broadcast_to([1.0, 0.54, 0.26], (9, 9, 3)), atol=1e-6)
    np.testing.assert_allclose(seed[..., :3], np.broadcast_to([1.8, 0.5, 0.2], (9, 9, 3)), atol=1e-6)


# --- two-sided lighting ----------------------------------------------------------------------------

BACK = Material(ambient=np.full(3, 0.3), diffuse=v3(0.2, 0.7, 0.1), specular=np.full(3, 0.5), shininess=5.0,
                emission=v3(0.0, 0.0, 0.1))
# The light on the viewer's side of the quad seen from behind: (0, 0, -1), r = 1 from p = 0.
BEHIND = Light(position=v3(0, 0, -1), ambient=np.full(3, 0.1), diffuse=WHITE, specular=np.full(3, 0.4))
ALL_BACK_KEYS = frozenset({"ambient", "diffuse", "specular", "shininess", "emission"})


def from_behind(two_sided: bool, back: Material | None = None, keys: frozenset[str] = frozenset()) -> Scene:
    return Scene(camera=camera((0.0, 0.0, -2.0)), material=MATERIAL, lights=(BEHIND,), width=9, height=9,
                 lighting=Lighting(two_sided=two_sided), back_material=back, back_material_keys=keys)


# The centre pixel seen from behind, p = 0, v = l = (0, 0, -1), r = 1, attenuation 1:
#   two-sided, lit with -n = (0, 0, -1) and BACK: n.l = 1, h = r = -n: spec = 1;
#     m_emi + m_amb s_amb + m_diff + m_spec s_spec = (0, 0, 0.1) + 0.03 + (0.2, 0.7, 0.1) + 0.2
#     = (0.43, 0.93, 0.43)
#   one-sided, lit with n = (0, 0, 1) and MATERIAL: n.l = -1: no diffuse, no highlight:
#     m_emi + m_amb s_amb = (0.05, 0, 0.02) + (0.01, 0.02, 0.03) = (0.06, 0.02, 0.05)
TWO_SIDED_CENTRE = (0.43, 0.93, 0.43)
ONE_SIDED_CENTRE = (0.06, 0.02, 0.05)


@pytest.mark.parametrize("shading", ["phong", "blinn-phong"])
def test_two_sided_back_face_is_lit_with_the_flipped_normal_and_the_back_material(renderer, shading):
    loaded = load_mesh(QUAD)
    cases = ((from_behind(True, BACK, ALL_BACK_KEYS), TWO_SIDED_CENTRE), (from_behind(False), ONE_SIDED_CENTRE))
    for scene, expected in cases:
        np.testing.assert_allclose(oracle.render(loaded, scene, shading)[4, 4, :3], expected, atol=1e-6)
        np.testing.assert_allclose(renderer.render(loaded, scene, shading=shading)[4, 4, :3], expected, atol=1e-6)


def test_two_sided_back_material_keys_replace_only_themselves():
    # [material.back] gives diffuse only: the back faces take BACK's diffuse and MATERIAL's other keys.
    # Centre: MATERIAL's emission (0.05, 0, 0.02) + m_amb s_amb (0.01, 0.02, 0.03)
    #   + (0.2, 0.7, 0.1) + m_spec 0.3 * s_spec 0.4 (spec 1) = (0.38, 0.84, 0.27)
    scene = from_behind(True, BACK, frozenset({"diffuse"}))
    loaded = load_mesh(QUAD)
    frame = resolve_frame(loaded, scene, 16)
    assert frame.back_material(0).diffuse.tolist() == [0.2, 0.7, 0.1]
    assert frame.back_material(0).specular.tolist() == MATERIAL.specular.tolist()
    np.testing.assert_allclose(oracle.render(loaded, scene, "phong")[4, 4, :3], [0.38, 0.84, 0.27], atol=1e-6)
    # Without [material.back] the back faces take the front material, still with -n:
    # (0.05, 0, 0.02) + (0.01, 0.02, 0.03) + (0.6, 0.5, 0.4) + 0.12 = (0.78, 0.64, 0.57).
    np.testing.assert_allclose(oracle.render(loaded, from_behind(True), "phong")[4, 4, :3], [0.78, 0.64, 0.57],
                               atol=1e-6)


@pytest.mark.parametrize("shading", LIT)
def test_two_sided_front_faces_are_unchanged(renderer, shading):
    # Seen from the front the back material never shows: the image equals the one-sided one.
    front = dict(camera=camera(), material=MATERIAL, lights=(Light(position=v3(0.2, 0.1, 1.0)),), width=9, height=9)
    one = renderer.render(QUAD, Scene(**front), shading=shading)
    two = renderer.render(QUAD, Scene(**front, lighting=Lighting(two_sided=True), back_material=BACK,
                                      back_material_keys=ALL_BACK_KEYS), shading=shading)
    assert one[..., 3].all()
    np.testing.assert_allclose(two, one, atol=1e-6)
    loaded = load_mesh(QUAD)
    np.testing.assert_allclose(oracle.render(loaded, Scene(**front, lighting=Lighting(two_sided=True), back_material=BACK,
                                                           back_material_keys=ALL_BACK_KEYS), shading),
                               oracle.render(loaded, Scene(**front), shading), atol=1e-12)


# --- the GPU against the oracle ----------------------------------------------------------------------

LIGHT_MIXES = {
    "directional": """
[[lights]]
type = "directional"
direction = [-1.0, -0.8, -1.2]
ambient = [0.1, 0.1, 0.1]
diffuse = [1.2, 1.0, 0.8]
specular = [1.0, 1.0, 1.0]
[[lights]]
type = "directional"
direction = [0.6, 0.3, 1.0]
diffuse = [0.3, 0.4, 0.9]
""",
    "spot-gl": """
[[lights]]
type = "spot"
position = [0.6, 1.5, 2.0]
direction = [-0.3, -0.7, -1.0]
spot_cutoff = 18.0
spot_exponent = 6.0
ambient = [0.2, 0.1, 0.1]
diffuse = [1.5, 1.4, 1.2]
attenuation = [1.0, 0.1, 0.05]
[[lights]]
type = "spot"
position = [-2.0, 0.0, 1.0]
direction = [2.0, 0.0, -1.0]
spot_cutoff = 30.0
diffuse = [0.4, 0.6, 1.0]
""",
    "spot-smooth": """
[[lights]]
type = "spot"
position = [0.6, 1.5, 2.0]
direction = [-0.3, -0.7, -1.0]
spot_inner = 8.0
spot_outer = 22.0
ambient = [0.1, 0.1, 0.1]
diffuse = [1.5, 1.4, 1.2]
""",
    "mixed": """
[[lights]]
position = [2.0, 2.0, 2.0]
diffuse = [0.9, 0.9, 0.9]
attenuation = [1.0, 0.0, 0.1]
[[lights]]
type = "directional"
direction = [0.5, -1.0, -0.3]
diffuse = [0.6, 0.5, 0.3]
specular = [0.5, 0.5, 0.5]
[[lights]]
type = "spot"
position = [0.0, 0.0, 2.5]
direction = [0.0, 0.0, -1.0]
spot_cutoff = 25.0
spot_exponent = 2.0
diffuse = [2.0, 0.2, 0.2]
[[lights]]
type = "spot"
position = [-1.5, 1.5, 1.5]
direction = [1.0, -1.0, -1.0]
spot_inner = 5.0
spot_outer = 15.0
diffuse = [0.2, 0.2, 2.0]
""",
}
# Bright enough that fixed-function clamps on part of the image (the "mixed" spots, the first
# directional light's highlight).
MATERIAL_TOML = """
[material]
ambient = [0.2, 0.2, 0.2]
diffuse = [0.7, 0.6, 0.5]
specular = [0.6, 0.6, 0.6]
shininess = 20.0
emission = [0.03, 0.02, 0.01]
[render]
width = 40
height = 40
"""
MODELS_FOR_CHECK = {"sphere": MODELS / "sphere_low.obj", "torus": MODELS / "torus.obj"}


def check_scene(mix: str, model: str, extra: str = "") -> Scene:
    import tomllib

    lighting = '[lighting]\nmodel = "fixed-function"\n' if model == "fixed-function" else ""
    text = lighting + extra + MATERIAL_TOML + LIGHT_MIXES[mix]
    if model == "fixed-function":
        text = text.replace("spot_inner = 8.0\nspot_outer = 22.0", "spot_cutoff = 22.0") \
            .replace("spot_inner = 5.0\nspot_outer = 15.0", "spot_cutoff = 15.0\nspot_exponent = 1.0")
    return scene_from_dict(tomllib.loads(text))


@pytest.mark.parametrize("mesh", sorted(MODELS_FOR_CHECK))
@pytest.mark.parametrize("mix", sorted(LIGHT_MIXES))
@pytest.mark.parametrize("model", ["seed", "fixed-function"])
def test_gpu_matches_oracle_for_every_light_mix(renderer, mesh, mix, model):
    scene = check_scene(mix, model)
    loaded, frame = renderer.resolve(MODELS_FOR_CHECK[mesh], scene)
    kinds = {light.kind for light in frame.lights}
    assert kinds - {"point"}  # the program draws light types
    if model == "fixed-function" and mix.startswith("spot-smooth"):
        assert kinds == {"spot"} and all(light.spot_outer is None for light in frame.lights)
    for result in run_check(renderer, loaded, frame, LIT, visibility_source="gpu"):
        assert result.passed, (mesh, mix, model, result.variant, result.metrics)
        assert result.metrics.pixels > 300


def two_sided_scene(model: str) -> Scene:
    """The quad seen obliquely from behind, a spot and a directional light on that side: every
    pixel is a back face, lit with -n and [material.back]."""
    import tomllib

    text = (('[lighting]\nmodel = "fixed-function"\ntwo_sided = true\n' if model == "fixed-function"
             else "[lighting]\ntwo_sided = true\n")
            + "[camera]\neye = [0.6, 0.4, -1.6]\nfov_y = 50.0\n"
            + "[material.back]\ndiffuse = [0.1, 0.8, 0.3]\nshininess = 30.0\n" + MATERIAL_TOML
            + "[[lights]]\ntype = \"spot\"\nposition = [0.2, 0.2, -1.0]\ndirection = [0.0, 0.0, 1.0]\n"
              "spot_cutoff = 35.0\nspot_exponent = 4.0\ndiffuse = [1.5, 1.5, 1.5]\n"
            + "[[lights]]\ntype = \"directional\"\ndirection = [-0.3, 0.2, 1.0]\ndiffuse = [0.3, 0.3, 0.3]\n")
    return scene_from_dict(tomllib.loads(text))


@pytest.mark.parametrize("model", ["seed", "fixed-function"])
def test_gpu_matches_oracle_two_sided_from_behind(renderer, model):
    loaded, frame = renderer.resolve(QUAD, two_sided_scene(model))
    facing = oracle.front_facing(loaded, frame, np.arange(len(loaded.faces)))
    assert not facing.any()
    for result in run_check(renderer, loaded, frame, LIT, visibility_source="gpu"):
        assert result.passed, (model, result.variant, result.metrics)
        assert result.metrics.pixels > 300


@pytest.mark.parametrize("model", ["seed", "fixed-function"])
@pytest.mark.parametrize("mesh", APPEARANCE, ids=lambda p: p.stem)
def test_gpu_matches_oracle_with_maps_and_vertex_colours(renderer, mesh, model):
    # The maps (fixed-function: GL's separate specular colour, the primary and the secondary
    # clamped apart), vertex colours, several materials and node transforms, under the mix of
    # every light type. The [material] keys stay out: each file's own materials are drawn.
    import tomllib

    text = ('[lighting]\nmodel = "fixed-function"\n' if model == "fixed-function" else "") \
        + "[render]\nwidth = 40\nheight = 40\n" + LIGHT_MIXES["mixed"]
    if model == "fixed-function":
        text = text.replace("spot_inner = 5.0\nspot_outer = 15.0", "spot_cutoff = 15.0\nspot_exponent = 1.0")
    loaded, frame = renderer.resolve(mesh, scene_from_dict(tomllib.loads(text)))
    for result in run_check(renderer, loaded, frame, LIT, visibility_source="gpu"):
        assert result.passed, (mesh.name, model, result.variant, result.metrics)
        assert result.metrics.pixels > 100


# Eyes inside closed models, so that every pixel is a back face: the checker torus's tube (a
# diffuse map) and the vertex-coloured sphere's centre.
INSIDE = {"checker.obj": ([1.0, 0.0, 0.0], [1.0, 1.0, 0.3]), "colored.ply": ([0.0, 0.1, 0.0], [0.0, 0.3, 1.0])}


@pytest.mark.parametrize("mesh", sorted(INSIDE))
@pytest.mark.parametrize("model", ["seed", "fixed-function"])
def test_gpu_matches_oracle_two_sided_from_inside(renderer, model, mesh):
    # Every pixel a back face of a mapped or vertex-coloured primitive, lit with -n and
    # [material.back] (gouraud with a map: the back pair of sums, which the map multiplies;
    # fixed-function: GL's separate specular colour of the back side; the vertex colour multiplies
    # the back material too), a spot and a point light inside with the eye. The one-sided image
    # must differ, or the back faces were not drawn.
    import tomllib

    eye, target = INSIDE[mesh]
    text = (('[lighting]\nmodel = "fixed-function"\n' if model == "fixed-function" else "[lighting]\n")
            + f"two_sided = true\n[camera]\neye = {eye}\ntarget = {target}\nnear = 0.01\n"
              "fov_y = 70.0\n[render]\nwidth = 40\nheight = 40\n"
              "[material.back]\ndiffuse = [0.1, 0.9, 0.3]\nemission = [0.05, 0.0, 0.1]\nshininess = 12.0\n"
              f"[[lights]]\ntype = \"spot\"\nposition = {eye}\ndirection = [0.0, 1.0, 0.2]\n"
              "spot_cutoff = 40.0\nspot_exponent = 3.0\ndiffuse = [1.5, 1.2, 1.0]\nspecular = [2.0, 2.0, 2.0]\n"
              f"[[lights]]\nposition = {[eye[0], 0.2, 0.1]}\ndiffuse = [0.7, 0.7, 0.9]\n")
    loaded, frame = renderer.resolve(MODELS / mesh, scene_from_dict(tomllib.loads(text)))
    assert loaded.features(0).diffuse_map or loaded.features(0).vertex_color
    vis = renderer.id_pass(loaded, frame)
    assert vis.covered.all() and not oracle.front_facing(loaded, frame, vis.triangle[vis.covered]).any()
    results = run_check(renderer, loaded, frame, LIT, visibility_source="gpu", images=True)
    for result in results:
        assert result.passed, (model, result.variant, result.metrics)
    one_sided = scene_from_dict(tomllib.loads(text.replace("two_sided = true", "two_sided = false")
                                              .split("[material.back]")[0] + "[[lights]]" + text.split("[[lights]]", 1)[1]))
    flat = renderer.render(loaded, one_sided, shading="gouraud")
    assert np.abs(results[0].gpu[..., :3] - flat[..., :3]).max() > 0.1


@pytest.mark.parametrize("model", ["seed", "fixed-function"])
def test_gpu_matches_oracle_with_a_map_emission_and_a_saturated_highlight(renderer, model):
    # The checker's diffuse map with an emission (fixed-function: in the primary colour, which the
    # map modulates, never added again) and a highlight above 1 (clamped apart as the secondary).
    import tomllib

    text = ('[lighting]\nmodel = "fixed-function"\n' if model == "fixed-function" else "") \
        + "[render]\nwidth = 40\nheight = 40\n[material]\nemission = [0.2, 0.1, 0.05]\nspecular = [1.0, 1.0, 1.0]\n" \
          "shininess = 4.0\n[[lights]]\ntype = \"directional\"\ndirection = [-0.2, -0.3, -1.0]\ndiffuse = [0.8, 0.8, 0.8]\n" \
          "specular = [2.5, 2.5, 2.5]\n"
    loaded, frame = renderer.resolve(MODELS / "checker.obj", scene_from_dict(tomllib.loads(text)))
    results = run_check(renderer, loaded, frame, LIT, visibility_source="gpu", images=True)
    for result in results:
        assert result.passed, (model, result.variant, result.metrics)
        assert result.metrics.pixels > 300
    if model == "seed":  # unclamped, the highlight saturates: the fixed-function clamp has work to do
        assert max(float(np.max(r.gpu[..., :3])) for r in results) > 1.5


# Each mutant of tests/mutants.py's LIGHT_MUTANTS and the scene whose check it must fail:
# (mesh, scene); every one of them passes unmutated (the tests above).
MUTANT_SCENES = {
    "directional-light-reversed": ("sphere", lambda: check_scene("directional", "seed")),
    "spot-exponent-ignored": ("sphere", lambda: check_scene("spot-gl", "seed")),
    "spot-smoothstep-dropped": ("sphere", lambda: check_scene("spot-smooth", "seed")),
    "fixed-function-ambient-not-attenuated": ("sphere", lambda: check_scene("spot-gl", "fixed-function")),
    "fixed-function-unclamped": ("sphere", lambda: check_scene("mixed", "fixed-function")),
    "fixed-function-viewer-w-ignored": ("sphere", lambda: check_scene("directional", "fixed-function")),
    "two-sided-back-material-ignored": ("quad", lambda: two_sided_scene("seed")),
}


@pytest.mark.parametrize("name", sorted(MUTANT_SCENES))
def test_every_light_mutant_fails_the_check(tmp_path, name):
    from phongpack import Renderer

    from conftest import GLSL
    from mutants import LIGHT_MUTANTS, make_mutant

    assert set(MUTANT_SCENES) == set(LIGHT_MUTANTS)
    mesh, scene = MUTANT_SCENES[name]
    glsl = make_mutant(GLSL, tmp_path / "glsl", name)
    with Renderer(backend="egl", glsl_dir=glsl) as r:
        loaded, frame = r.resolve(QUAD if mesh == "quad" else MODELS_FOR_CHECK[mesh], scene())
        results = run_check(r, loaded, frame, LIT, visibility_source="gpu")
    # Every variant draws the broken line (gouraud per vertex, the others per fragment).
    assert [res.passed for res in results] == [False, False, False], name


def test_check_command_passes_a_fixed_function_scene_of_every_light_type(tmp_path, capsys):
    from phongpack.cli import main

    scene = tmp_path / "s.toml"
    scene.write_text('[lighting]\nmodel = "fixed-function"\nlocal_viewer = true\nambient = [0.3, 0.3, 0.3]\n'
                     + MATERIAL_TOML + LIGHT_MIXES["mixed"].replace("spot_inner = 5.0\nspot_outer = 15.0",
                                                                  "spot_cutoff = 15.0"))
    code = main(["check", str(MODELS / "torus.obj"), "--scene", str(scene), "--size", "32x32",
                 "--shading", "gouraud,phong,blinn-phong"])
    out = capsys.readouterr().out
    assert code == 0, out
    rows = [line.split() for line in out.splitlines()[2:]]
    assert [(row[0], row[-1]) for row in rows] == [("gouraud", "pass"), ("phong", "pass"), ("blinn-phong", "pass")]


def test_a_back_material_made_in_python_gives_every_key():
    # Scene(back_material=...) without back_material_keys (a Scene made in Python, not parsed):
    # every key of the back material is its own, as material_keys None is for [material]. The
    # centre from behind is then TWO_SIDED_CENTRE, the same as with every key named.
    scene = Scene(camera=camera((0.0, 0.0, -2.0)), material=MATERIAL, lights=(BEHIND,), width=9, height=9,
                  lighting=Lighting(two_sided=True), back_material=BACK)
    loaded = load_mesh(QUAD)
    back = resolve_frame(loaded, scene, 16).back_material(0)
    assert [back.diffuse.tolist(), back.shininess, back.emission.tolist()] == [[0.2, 0.7, 0.1], 5.0, [0.0, 0.0, 0.1]]
    np.testing.assert_allclose(oracle.render(loaded, scene, "phong")[4, 4, :3], TWO_SIDED_CENTRE, atol=1e-6)
