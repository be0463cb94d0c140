"""GPU output against cases worked by hand: a quad facing the camera, every variant.

The quad lies in z = 0 with normal +z; the camera looks at it head-on from (0, 0, 2) with a
field of view whose window at z = 0 is [-0.4, 0.4]^2, so the quad covers every pixel and each
pixel's surface point is known exactly (tests/planar.py). Tolerance: 1e-4 on float output.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from phongpack import Light, Material, Scene
from phongpack.model.scene import Camera

from conftest import MODELS


@pytest.fixture
def renderer(api_renderer):
    """Every GPU test of this module runs on desktop GL and on OpenGL ES (conftest's api_renderer)."""
    return api_renderer
from planar import QUAD, quad_image

TOL = 1e-4
VARIANTS = [("gouraud", None), ("gouraud", "phong"), ("phong", None), ("blinn-phong", None)]
FOV = math.degrees(2 * math.atan(0.2))  # window half-width 0.4 at distance 2


def camera(eye=(0.0, 0.0, 2.0)) -> Camera:
    return Camera(eye=np.array(eye, float), target=np.zeros(3), up=np.array([0.0, 1.0, 0.0]), fov_y=FOV, near=0.1, far=10.0)


def as_dict(cam: Camera, material: Material, lights) -> tuple[dict, dict, list[dict]]:
    """The same values as plain dicts for the closed-form evaluator."""
    c = {"eye": cam.eye, "target": cam.target, "up": cam.up, "fov_y": cam.fov_y}
    m = {k: getattr(material, k) for k in ("ambient", "diffuse", "specular", "shininess", "emission")}
    ls = [{k: getattr(li, k) for k in ("position", "ambient", "diffuse", "specular", "attenuation")} for li in lights]
    return c, m, ls


MATERIAL = Material(ambient=np.array([0.1, 0.2, 0.3]), diffuse=np.array([0.6, 0.5, 0.4]),
                    specular=np.array([0.3, 0.3, 0.3]), shininess=8.0, emission=np.array([0.05, 0.0, 0.02]))
LIGHT = Light(position=np.array([0.0, 0.0, 1.0]), ambient=np.array([0.2, 0.2, 0.2]), diffuse=np.array([1.0, 1.0, 1.0]),
              specular=np.array([0.8, 0.8, 0.8]), attenuation=np.array([1.0, 0.5, 0.25]))


@pytest.fixture(scope="module")
def quad():
    return trimesh.load(MODELS / "quad.obj", force="mesh")


def key(shading, specular):
    return shading if specular is None else f"{shading}-{specular}"


@pytest.mark.parametrize("shading,specular", VARIANTS, ids=[key(*v) for v in VARIANTS])
def test_centre_pixel_worked_by_hand(renderer, quad, shading, specular):
    # Centre pixel of a 9x9 image: p = (0, 0, 0), n = l = v = (0, 0, 1), r = 1.
    # Phong: r = 2(n.l)n - l = n, r.v = 1; Blinn: h = n; so spec = 1 and n.l = 1.
    # Attenuation 1 + 0.5*1 + 0.25*1^2 = 1.75.
    # i = m_emi + m_amb*s_amb + (m_diff*s_diff + m_spec*s_spec) / 1.75
    #   R: 0.05 + 0.02 + (0.6 + 0.24) / 1.75 = 0.55
    #   G: 0.00 + 0.04 + (0.5 + 0.24) / 1.75 = 0.462857...
    #   B: 0.02 + 0.06 + (0.4 + 0.24) / 1.75 = 0.445714...
    # Gouraud at the centre interpolates the corner colours instead, so only Phong/Blinn-Phong
    # are held to these numbers; Gouraud is held to the closed form below.
    scene = Scene(camera=camera(), material=MATERIAL, lights=(LIGHT,), width=9, height=9)
    image = renderer.render(quad, scene, shading=shading, specular=specular)
    if not shading.startswith("gouraud"):
        np.testing.assert_allclose(image[4, 4], [0.55, 0.04 + 0.74 / 1.75, 0.08 + 0.64 / 1.75, 1.0], atol=TOL)
    cam, mat, lights = as_dict(scene.camera, MATERIAL, (LIGHT,))
    expected, covered = quad_image(cam, mat, lights, 9, 9, key(shading, specular))
    assert covered.all()
    np.testing.assert_allclose(image, expected, atol=TOL)


def random_lights(count: int, seed: int) -> tuple[Light, ...]:
    rng = np.random.default_rng(seed)
    return tuple(
        Light(position=np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0.2, 2.0)]),
              ambient=rng.uniform(0, 0.1, 3), diffuse=rng.uniform(0, 1, 3), specular=rng.uniform(0, 1, 3),
              attenuation=np.array([rng.uniform(0.5, 1.5), rng.uniform(0, 0.5), rng.uniform(0, 0.5)]))
        for _ in range(count)
    )


@pytest.mark.parametrize("count", [1, 4, 16])
@pytest.mark.parametrize("shading,specular", VARIANTS, ids=[key(*v) for v in VARIANTS])
def test_quad_every_pixel_many_lights(renderer, quad, shading, specular, count):
    lights = random_lights(count, seed=count)
    scene = Scene(camera=camera(), material=MATERIAL, lights=lights, width=16, height=14)
    image = renderer.render(quad, scene, shading=shading, specular=specular)
    expected, covered = quad_image(*as_dict(scene.camera, MATERIAL, lights), 16, 14, key(shading, specular))
    assert covered.all()
    np.testing.assert_allclose(image, expected, atol=TOL)


@pytest.mark.parametrize("shading,specular", VARIANTS, ids=[key(*v) for v in VARIANTS])
def test_shininess_zero_gives_full_highlight(renderer, quad, shading, specular):
    # m_shi = 0: spec = 1 wherever n.l > 0 (never pow(0, 0)). With the light in front of the
    # whole quad, every pixel gets the full m_spec*s_spec term.
    mat = Material(ambient=MATERIAL.ambient, diffuse=MATERIAL.diffuse, specular=MATERIAL.specular,
                   shininess=0.0, emission=MATERIAL.emission)
    scene = Scene(camera=camera(), material=mat, lights=(LIGHT,), width=9, height=9)
    image = renderer.render(quad, scene, shading=shading, specular=specular)
    if not shading.startswith("gouraud"):
        np.testing.assert_allclose(image[4, 4, :3], [0.55, 0.04 + 0.74 / 1.75, 0.08 + 0.64 / 1.75], atol=TOL)
    expected, _ = quad_image(*as_dict(scene.camera, mat, (LIGHT,)), 9, 9, key(shading, specular))
    np.testing.assert_allclose(image, expected, atol=TOL)


@pytest.mark.parametrize("shading,specular", VARIANTS, ids=[key(*v) for v in VARIANTS])
def test_light_lying_on_the_surface(renderer, quad, shading, specular):
    # The light sits at p = (0, 0, 0) of the centre pixel: r < 1e-6 there, so l = n, n.l = 1,
    # spec = 1 and the attenuation is 1/s_c. Everywhere else l lies in the plane: n.l = 0, so
    # only emission and ambient remain. Nothing may be NaN.
    light = Light(position=np.zeros(3), ambient=LIGHT.ambient, diffuse=LIGHT.diffuse,
                  specular=LIGHT.specular, attenuation=np.array([2.0, 1.0, 1.0]))
    scene = Scene(camera=camera(), material=MATERIAL, lights=(light,), width=9, height=9)
    image = renderer.render(quad, scene, shading=shading, specular=specular)
    assert np.isfinite(image).all()
    ambient_only = MATERIAL.emission + MATERIAL.ambient * light.ambient
    rest = np.ones((9, 9), bool)
    if shading.startswith("gouraud"):
        # Gouraud lights only the corners, where n.l = 0: the whole image is ambient + emission.
        np.testing.assert_allclose(image[..., :3], np.broadcast_to(ambient_only, (9, 9, 3)), atol=TOL)
        return
    centre = ambient_only + (MATERIAL.diffuse * light.diffuse + MATERIAL.specular * light.specular) / 2.0
    np.testing.assert_allclose(image[4, 4, :3], centre, atol=TOL)
    rest[4, 4] = False
    np.testing.assert_allclose(image[rest][:, :3], np.broadcast_to(ambient_only, (80, 3)), atol=TOL)


@pytest.mark.parametrize("shading,specular", VARIANTS, ids=[key(*v) for v in VARIANTS])
def test_light_exactly_opposite_the_viewer(renderer, quad, shading, specular):
    # Camera behind the quad at (0, 0, -2), light in front at (0, 0, 1). At the centre pixel
    # v = -l exactly: Blinn's l + v vanishes, so spec = 0 (policy), and Phong's r.v = -1 gives
    # spec = 0 too; n.l = 1 still lights the diffuse term. One-sided shading: the normal is
    # not flipped towards the viewer.
    scene = Scene(camera=camera(eye=(0.0, 0.0, -2.0)), material=MATERIAL, lights=(LIGHT,), width=9, height=9)
    image = renderer.render(quad, scene, shading=shading, specular=specular)
    assert np.isfinite(image).all()
    if not shading.startswith("gouraud"):
        centre = MATERIAL.emission + MATERIAL.ambient * LIGHT.ambient + MATERIAL.diffuse * LIGHT.diffuse / 1.75
        np.testing.assert_allclose(image[4, 4, :3], centre, atol=TOL)
    expected, covered = quad_image(*as_dict(scene.camera, MATERIAL, (LIGHT,)), 9, 9, key(shading, specular))
    assert covered.all()
    np.testing.assert_allclose(image, expected, atol=TOL)


def rot_x(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    m = np.eye(4)
    m[1:3, 1:3] = [[c, -s], [s, c]]
    return m


@pytest.mark.parametrize("shading,specular", VARIANTS, ids=[key(*v) for v in VARIANTS])
def test_non_uniform_scale_uses_the_normal_matrix(renderer, quad, shading, specular):
    # Tilt the quad 40 degrees about x, then stretch y by 3 and x by 1.5. The world normal is
    # inverse-transpose(M) n, not M n: the two differ by tens of degrees here, so a renderer
    # that skipped the normal matrix would miss the closed form by far more than 1e-4.
    model = np.diag([1.5, 3.0, 1.0, 1.0]) @ rot_x(40.0)
    lights = random_lights(3, seed=7)
    scene = Scene(camera=camera(), material=MATERIAL, lights=lights, model_matrix=model, width=12, height=12)
    image = renderer.render(quad, scene, shading=shading, specular=specular)
    expected, covered = quad_image(*as_dict(scene.camera, MATERIAL, lights), 12, 12, key(shading, specular), model=model)
    assert covered.all()
    np.testing.assert_allclose(image, expected, atol=TOL)
    wrong_n = model[:3, :3] @ [0, 0, 1.0]
    right_n = np.linalg.inv(model[:3, :3]).T @ [0, 0, 1.0]
    cos = wrong_n @ right_n / np.linalg.norm(wrong_n) / np.linalg.norm(right_n)
    assert cos < 0.9  # the case really separates the two


def test_background_and_alpha(renderer, quad):
    # Far away the quad covers the middle only: background pixels keep the clear colour, alpha 0.
    scene = Scene(camera=camera(eye=(0.0, 0.0, 6.0)), material=MATERIAL, lights=(LIGHT,), width=15, height=15,
                  background=np.array([0.25, 0.5, 0.75]))
    image = renderer.render(quad, scene, shading="phong")
    expected, covered = quad_image(*as_dict(scene.camera, MATERIAL, (LIGHT,)), 15, 15, "phong",
                                   background=(0.25, 0.5, 0.75))
    assert 0 < covered.sum() < covered.size
    np.testing.assert_array_equal(image[..., 3], covered.astype(np.float32))
    np.testing.assert_allclose(image[~covered], expected[~covered], atol=0)
    np.testing.assert_allclose(image[covered], expected[covered], atol=TOL)


def test_quad_file_matches_planar_constants():
    mesh = trimesh.load(MODELS / "quad.obj", force="mesh")
    np.testing.assert_allclose(np.sort(mesh.vertices, axis=0), np.sort(QUAD, axis=0))
    np.testing.assert_allclose(mesh.vertex_normals, np.tile([0, 0, 1.0], (4, 1)))
