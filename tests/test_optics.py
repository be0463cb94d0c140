"""The environment variants' optics end to end: Snell's law, the critical angle, Fresnel at normal
incidence and dispersion's channel order, each worked independently of the harness on a flat slab
(the oracle's lookups and the GPU's image); check on a sphere for every variant; GLSL mutants of
each optical rule that check must catch.

The slab is a large quad in z = 0 with normal +z, built in memory. Seen from z > 0 it is a front
face (the ray enters the glass from air, n1 = 1, n2 = ior); seen from z < 0 a back face (the viewer
is inside the glass, n1 = ior, n2 = 1). In the centre row of an odd-height image every pixel's ray
lies in the plane y = 0, so its incidence angle follows from tests/planar.py's camera rays alone.
Environments are cube faces of exact 8-bit values (0 or 255) written into tmp_path, so every texel
decodes to exactly 0 or 1 and a colour tells which face region a ray met.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image

from phongpack import Material, Renderer, Scene
from phongpack.model.frame import resolve_frame
from phongpack.model.meshes import as_loaded
from phongpack.model.scene import Camera, Environment
from phongpack.model.variants import DEFAULT_MAX_LIGHTS, Features
from phongpack.reference.environment import (
    FACES, CubeMap, cube_map, environment_colour, fresnel_cosines, fresnel_exact, glass_colour, reflect,
    texel_directions,
)
from phongpack.reference.oracle import front_facing, render as oracle_render, world_normals
from phongpack.reference.visibility import raycast_visibility, world_positions
from phongpack.verify.check import run_check

from conftest import GLSL, MODELS
from mutants import OPTICS_MUTANTS, make_mutant
from planar import rays

IOR = 1.5
CRITICAL = math.degrees(math.asin(1.0 / IOR))  # 41.81 degrees
DISPERSIVE = np.array([1.45, 1.50, 1.55])
ENV_VARIANTS = ("mirror", "glass", "dispersion")
UP = np.array([0.0, 1.0, 0.0])


# --- scenes built in memory ---------------------------------------------------------------------

def slab(x=(-3.0, 3.0), y=(-3.0, 3.0)) -> trimesh.Trimesh:
    """A quad in z = 0, counter-clockwise seen from +z (its front), vertex normals +z."""
    vertices = np.array([[x[0], y[0], 0.0], [x[1], y[0], 0.0], [x[1], y[1], 0.0], [x[0], y[1], 0.0]])
    mesh = trimesh.Trimesh(vertices, [[0, 1, 2], [0, 2, 3]], process=False)
    np.testing.assert_allclose(mesh.vertex_normals, np.tile([0.0, 0.0, 1.0], (4, 1)))
    return mesh


def oblique_camera(theta_deg: float, side: float, fov_y: float = 30.0, distance: float = 2.0) -> Camera:
    """A camera on the slab's ``side`` (+1: z > 0, the front; -1: z < 0, inside the glass) looking
    at the origin, its axis at ``theta_deg`` from the normal, the eye at x <= 0 (so the ray's
    tangential component points to +x)."""
    t = math.radians(theta_deg)
    eye = np.array([-distance * math.sin(t), 0.0, side * distance * math.cos(t)])
    return Camera(eye=eye, target=np.zeros(3), up=UP, fov_y=fov_y, near=0.05, far=20.0)


def incidence(camera: Camera, width: int, height: int) -> np.ndarray:
    """(H, W) float64 degrees: each pixel centre's ray against the slab's normal, worked from the
    camera alone (tests/planar.py's rays)."""
    d = rays(camera.eye, camera.target, camera.up, camera.fov_y, width, height)
    return np.degrees(np.arccos(np.abs(d[..., 2])))


def write_cube(folder: Path, faces: np.ndarray) -> Environment:
    """(6, S, S, 3) texels of 0 or 1 as six PNG files (top row t = 0); the [environment] they make."""
    assert set(np.unique(faces)) <= {0.0, 1.0}
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, face in zip(FACES, faces):
        path = folder / f"face{FACES.index(name)}.png"
        Image.fromarray((face * 255).astype(np.uint8)).save(path)
        paths.append(path)
    return Environment("cube", tuple(paths))


def faces_by_direction(size: int, rule) -> np.ndarray:
    """(6, S, S, 3) texels: rule((M, 3) texel-centre directions, |major| = 1) -> (M, 3) colours."""
    j, i = np.meshgrid(np.arange(size), np.arange(size), indexing="ij")
    return np.stack([rule(texel_directions(f, size, i.ravel(), j.ravel())).reshape(size, size, 3)
                     for f in range(6)])


def oracle_fragments(mesh, scene: Scene):
    """The oracle's own fragment inputs at every raycast pixel: (H, W) covered mask, then
    (N, 3) unit normals as interpolated, (N, 3) unit view vectors, (N,) gl_FrontFacing."""
    loaded = as_loaded(mesh)
    frame = resolve_frame(loaded, scene, DEFAULT_MAX_LIGHTS)
    vis = raycast_visibility(loaded, frame)
    idx = np.flatnonzero(vis.covered)
    tri = vis.triangle.reshape(-1)[idx]
    b = vis.barycentric.reshape(-1, 3)[idx]
    corners = loaded.faces[tri]
    p = np.einsum("nk,nkc->nc", b, world_positions(loaded, frame)[corners])
    n = np.einsum("nk,nkc->nc", b, world_normals(loaded, frame)[corners])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    v = frame.camera.eye - p  # the resolved camera: a scene may leave it to the framing
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return vis.covered, n, v, front_facing(loaded, frame, tri)


def angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise angle (radians) between (N, 3) vectors."""
    cos = np.einsum("ij,ij->i", a, b) / np.linalg.norm(a, axis=1) / np.linalg.norm(b, axis=1)
    return np.arccos(np.clip(cos, -1.0, 1.0))


def snell(incident: np.ndarray, normal: np.ndarray, n1: float, n2: float) -> np.ndarray:
    """(N, 3) refracted unit rays built from Snell's law (not GLSL's refract): the tangential part
    of the unit ``incident`` (N, 3) scaled by n1 / n2, then the normal part that makes it unit
    length, on the far side of ``normal`` (N, 3, unit, on the incident side). Rows past the
    critical angle are NaN."""
    cos_i = -np.einsum("ij,ij->i", incident, normal)
    tangential = incident + cos_i[:, None] * normal
    ratio = n1 / n2
    with np.errstate(invalid="ignore"):
        cos_t = np.sqrt(1.0 - ratio ** 2 * np.einsum("ij,ij->i", tangential, tangential))
    return ratio * tangential - cos_t[:, None] * normal


def expected_glass(cube: CubeMap, v: np.ndarray, nf: np.ndarray, n1: float, n2: float) -> np.ndarray:
    """(N, 3) (1 - F) E(t) + F E(r) below the critical angle, worked with fresnel_exact and :func:`snell`."""
    f = fresnel_exact(-v, nf, n1, n2)[:, None]
    r = -v + 2.0 * np.einsum("ij,ij->i", v, nf)[:, None] * nf
    return (1.0 - f) * cube.sample(snell(-v, nf, n1, n2), True) + f * cube.sample(r, True)


def random_cube(size: int = 8, seed: int = 3) -> CubeMap:
    return CubeMap(np.random.default_rng(seed).random((6, size, size, 3)))


# --- 1. Snell's law in the oracle ----------------------------------------------------------------

@pytest.mark.parametrize("theta", [0.0, 20.0, 40.0, 60.0, 80.0])
def test_oracle_refraction_into_the_slab_is_snells_law(theta):
    scene = Scene(camera=oblique_camera(theta, +1.0, fov_y=10.0), width=9, height=9,
                  material=Material(ior=np.full(3, IOR)))
    covered, n, v, front = oracle_fragments(slab(), scene)
    assert covered.all() and front.all()
    centre = 4 * 9 + 4
    # The centre pixel's ray meets the origin: its incidence is the camera's angle.
    assert math.degrees(angle(v, n)[centre]) == pytest.approx(theta, abs=1e-9)
    cube = random_cube()
    colour, lookups = environment_colour("glass", cube, n, v, front, np.full(3, IOR))
    (r, _), (t, _) = lookups
    theta1 = angle(v, n)
    theta2 = angle(t, -n)  # the refracted ray goes on into the glass, away from the viewer's side
    np.testing.assert_allclose(np.sin(theta1), IOR * np.sin(theta2), atol=1e-6)
    assert (theta2 < np.pi / 2).all()  # through the surface, not mirrored back (sin alone cannot tell)
    np.testing.assert_allclose(np.linalg.norm(t, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(t, snell(-v, n, 1.0, IOR), atol=1e-12)
    np.testing.assert_allclose(colour, expected_glass(cube, v, n, 1.0, IOR), atol=1e-12)
    # t lies in the plane of incidence, on the far side of the normal from the incoming ray.
    np.testing.assert_allclose(np.einsum("ij,ij->i", np.cross(-v, n), t), 0.0, atol=1e-12)
    np.testing.assert_allclose(r, reflect(-v, n), atol=0)
    # The colour the oracle renders at the pixel is the one its lookups make.
    image = oracle_render(slab(), Scene(camera=scene.camera, width=9, height=9, material=scene.material,
                                        environment=Environment("procedural", "checker", 16)), "glass")
    shown, _ = environment_colour("glass", cube_map(Environment("procedural", "checker", 16)), n, v, front,
                                  np.full(3, IOR))
    np.testing.assert_allclose(image[..., :3].reshape(-1, 3), shown, atol=1e-15)


@pytest.mark.parametrize("theta", [0.0, 20.0, 35.0, 41.0, 45.0, 60.0, 80.0])
def test_oracle_refraction_out_of_the_slab_and_total_internal_reflection(theta):
    # Viewer inside the glass: the quad's back face, the normal turned to the viewer (-z), eta = ior.
    scene = Scene(camera=oblique_camera(theta, -1.0, fov_y=1.0), width=9, height=9,
                  material=Material(ior=np.full(3, IOR)))
    covered, n, v, front = oracle_fragments(slab(), scene)
    assert covered.all() and not front.any()
    nf = -n
    theta1 = angle(v, nf)
    assert math.degrees(theta1[4 * 9 + 4]) == pytest.approx(theta, abs=1e-9)
    cube = random_cube()
    colour, [(r, _), (t, _)] = environment_colour("glass", cube, n, v, front, np.full(3, IOR))
    np.testing.assert_allclose(r, reflect(-v, nf), atol=0)
    below = np.degrees(theta1) < CRITICAL
    assert below.all() or not below.any()  # 1 degree of view: every pixel on one side at these angles
    if below.all():
        theta2 = angle(t, -nf)  # out of the glass, on into the air beyond
        np.testing.assert_allclose(IOR * np.sin(theta1), np.sin(theta2), atol=1e-6)
        assert (theta2 < np.pi / 2).all()  # through the surface, not mirrored back
        np.testing.assert_allclose(t, snell(-v, nf, IOR, 1.0), atol=1e-12)
        np.testing.assert_allclose(colour, expected_glass(cube, v, nf, IOR, 1.0), atol=1e-12)
        tilted = theta1 > 1e-6
        assert tilted.sum() >= 8 and (theta2[tilted] > theta1[tilted]).all()  # bent away from the normal
    else:
        # Total internal reflection: no refracted ray (the lookup stands in r), the colour E(r) exactly.
        np.testing.assert_array_equal(t, r)
        np.testing.assert_array_equal(colour, cube.sample(r, True))


# --- 2. the critical angle -----------------------------------------------------------------------

#: Red where a direction's z (at |major axis| = 1) is above -0.25, green below: every refracted
#: ray out of the back face (z > 0) lands on red, every reflected one here (z <= -cot 58 deg) on green.
def red_above_green_below(d: np.ndarray) -> np.ndarray:
    return np.where((d[:, 2] > -0.25)[:, None], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])


#: How close (degrees) to the critical angle a pixel may fall on the other side than the float64
#: angle says: float32 view vectors are good to about 1e-5 degrees; no pixel of this view lies
#: within 0.01 degrees of it (the axis is set off by a third of a pixel's step).
CRITICAL_BAND = 0.01


def test_total_internal_reflection_switches_at_the_critical_angle(api_renderer, tmp_path):
    width, height = 95, 31
    # Columns span about 27 to 57 degrees (0.32 degrees a pixel); the axis a third of a step past
    # the critical angle, so that no pixel centre sits on it.
    camera = oblique_camera(CRITICAL + 0.1, -1.0, fov_y=10.0)
    env = write_cube(tmp_path / "env", faces_by_direction(16, red_above_green_below))
    scene = Scene(camera=camera, width=width, height=height, material=Material(ior=np.full(3, IOR)),
                  environment=env)
    gpu = api_renderer.render(slab(), scene, shading="glass")
    oracle = oracle_render(slab(), scene, "glass")
    assert (gpu[..., 3] == 1).all() and (oracle[..., 3] == 1).all()
    theta = incidence(camera, width, height)
    # One pixel's step in incidence: the largest change between horizontal neighbours.
    step = np.abs(np.diff(theta, axis=1)).max()
    assert 0.2 < step < 0.5
    beyond = theta > CRITICAL
    row = height // 2
    assert 20 < beyond[row].sum() < width - 20  # both regimes, well populated
    predicted = int(np.flatnonzero(beyond[row] != beyond[row, 0])[0])
    assert abs(theta[row, predicted] - CRITICAL) < step and abs(theta[row, predicted - 1] - CRITICAL) < step
    for image in (gpu, oracle):
        tir = image[..., 0] == 0.0  # no refracted light at all: pure reflection
        # E(r) = green where it reflects totally; some red (light through the surface) elsewhere.
        np.testing.assert_allclose(image[tir, :3], np.tile([0.0, 1.0, 0.0], (tir.sum(), 1)), atol=1e-6)
        assert (image[~tir, 0] > 0.0).all()
        wrong = tir != beyond
        assert (np.abs(theta[wrong] - CRITICAL) < CRITICAL_BAND).all(), np.abs(theta[wrong] - CRITICAL).max()
        # In the centre row the switch column is the one the angle predicts (within one pixel's step).
        switch = int(np.flatnonzero(tir[row] != tir[row, 0])[0])
        assert abs(switch - predicted) <= 1, (switch, predicted)
        assert (tir[row, switch:] == tir[row, switch]).all()  # one switch, no flicker


# --- 3. Fresnel at normal incidence ---------------------------------------------------------------

def bright_towards(sign: float):
    """White on the cube face the viewer looks out of (+z for sign +1), black everywhere else."""
    def rule(d: np.ndarray) -> np.ndarray:
        return np.where((d[:, 2] * sign == 1.0)[:, None], 1.0, 0.0).repeat(3, axis=1)
    return rule


@pytest.mark.parametrize("side", [+1.0, -1.0], ids=["front", "back"])
def test_fresnel_at_normal_incidence(api_renderer, tmp_path, side):
    # Head-on at the centre pixel of a 9 x 9 image: r points back at the viewer (white), t on
    # through the slab (black): the colour is F = ((n1 - n2) / (n1 + n2))^2 alone, either way through.
    camera = Camera(eye=np.array([0.0, 0.0, 2.0 * side]), target=np.zeros(3), up=UP, fov_y=10.0, near=0.05, far=20.0)
    env = write_cube(tmp_path / "env", faces_by_direction(16, bright_towards(side)))
    for shading, ior in (("glass", np.full(3, IOR)), ("dispersion", DISPERSIVE)):
        scene = Scene(camera=camera, width=9, height=9, material=Material(ior=ior), environment=env)
        expected = ((ior - 1.0) / (ior + 1.0)) ** 2  # 0.04 for 1.5
        gpu = api_renderer.render(slab(), scene, shading=shading)[4, 4, :3]
        oracle = oracle_render(slab(), scene, shading)[4, 4, :3]
        np.testing.assert_allclose(gpu, expected, atol=1e-4)
        np.testing.assert_allclose(oracle, expected, atol=1e-9)
    assert ((IOR - 1.0) / (IOR + 1.0)) ** 2 == pytest.approx(0.04, abs=1e-15)


def test_fresnel_exact_equals_the_shaders_cosine_form():
    # fresnel_exact (n1, n2 and the incoming ray) and fresnel_cosines (pp_fresnel's form, eta = n1 / n2)
    # agree into the glass at every angle and out of it below the critical angle.
    for n1, n2, top in ((1.0, IOR, 89.9), (IOR, 1.0, CRITICAL - 1e-3)):
        theta = np.radians(np.linspace(0.0, top, 500))
        incident = np.stack([np.sin(theta), np.zeros_like(theta), -np.cos(theta)], 1)
        normal = np.tile([0.0, 0.0, 1.0], (500, 1))
        cos_t = np.sqrt(1.0 - (n1 / n2 * np.sin(theta)) ** 2)
        exact = fresnel_exact(incident, normal, n1, n2)
        np.testing.assert_allclose(fresnel_cosines(np.cos(theta), cos_t, np.full(500, n1 / n2)), exact, atol=1e-12)
        assert exact[0] == pytest.approx(0.04, abs=1e-15) and exact[-1] > 0.5


# --- 4. dispersion's channel order ----------------------------------------------------------------

@pytest.mark.parametrize("theta", [10.0, 30.0, 50.0, 70.0, 85.0])
def test_oracle_dispersion_bends_blue_most(theta):
    scene = Scene(camera=oblique_camera(theta, +1.0, fov_y=1.0), width=3, height=3, material=Material(ior=DISPERSIVE))
    _, n, v, front = oracle_fragments(slab(), scene)
    _, lookups = environment_colour("dispersion", random_cube(), n, v, front, DISPERSIVE)
    theta1 = angle(v, n)
    theta2 = [angle(lookups[2 * c + 1][0], -n) for c in range(3)]  # the refracted ray of each channel
    for c in range(3):
        np.testing.assert_allclose(np.sin(theta1), DISPERSIVE[c] * np.sin(theta2[c]), atol=1e-6)
    assert (theta2[2] < theta2[1]).all() and (theta2[1] < theta2[0]).all()
    # Each channel's ray is glass's ray at that channel's index.
    for c in range(3):
        _, [_, (t, _)] = glass_colour(random_cube(), n, v, front, float(DISPERSIVE[c]))
        np.testing.assert_array_equal(lookups[2 * c + 1][0], t)


#: A white band on the -z face, texel columns below EDGE_TEXEL of 16 (s < 1/4: tan(theta2) > 1/2
#: for a ray refracted down through the slab from x < 0), black everywhere else.
EDGE_TEXEL, EDGE_FACE = 4, 16


def white_band(d: np.ndarray) -> np.ndarray:
    s = (-d[:, 0] / np.abs(d[:, 2]) + 1.0) / 2.0
    band = (d[:, 2] == -1.0) & (s < EDGE_TEXEL / EDGE_FACE)
    return np.where(band[:, None], 1.0, 0.0).repeat(3, axis=1)


def test_dispersion_edges_lie_in_the_order_of_the_indices(api_renderer, tmp_path):
    width, height = 95, 5
    # 15 degrees either side of 42 across the row (the vertical field is the horizontal one over 19).
    camera = oblique_camera(42.0, +1.0, fov_y=math.degrees(2 * math.atan(math.tan(math.radians(15)) * height / width)))
    env = write_cube(tmp_path / "env", faces_by_direction(EDGE_FACE, white_band))
    scene = Scene(camera=camera, width=width, height=height, material=Material(ior=DISPERSIVE), environment=env)
    row = height // 2
    gpu = api_renderer.render(slab(), scene, shading="dispersion")[row]
    # Worked from Snell alone: in the centre row the refracted ray stays in the plane y = 0 with
    # tan(theta2) = sin / cos of asin(sin(theta1) / ior); on -z, s = (1 - tan(theta2)) / 2. The
    # bilinear sample is exactly black where both taps are black texels: s S - 1/2 >= EDGE_TEXEL.
    theta1 = np.radians(incidence(camera, width, height)[row])
    predicted, found = [], []
    for c in range(3):
        tan2 = np.tan(np.arcsin(np.sin(theta1) / DISPERSIVE[c]))
        black = (1.0 - tan2) / 2.0 * EDGE_FACE - 0.5 >= EDGE_TEXEL
        assert black[0] and not black[-1]  # the edge lies inside the row
        predicted.append(int(np.flatnonzero(~black)[0]))  # the first column the white band reaches
        dark = gpu[:, c] == 0.0
        found.append(int(np.flatnonzero(~dark)[0]))
        assert (dark[:found[c]]).all() and (gpu[found[c] + 1:, c] > 0).all()  # one edge per channel
    assert predicted[0] < predicted[1] < predicted[2]  # red reaches the band first, blue last
    assert min(np.diff(predicted)) >= 4  # the edges lie several pixels apart: order is no accident
    assert found[0] < found[1] < found[2]
    np.testing.assert_allclose(found, predicted, atol=1)


# --- 5. check on a sphere --------------------------------------------------------------------------

CHECKER = Environment("procedural", "checker", 64)


@pytest.mark.parametrize("size", [48, 96])
@pytest.mark.parametrize("source", ["gpu", "raycast"])
def test_check_passes_every_environment_variant_on_a_sphere(api_renderer, size, source):
    scene = Scene(width=size, height=size, environment=CHECKER, material=Material(reflectivity=0.5))
    loaded, frame = api_renderer.resolve(MODELS / "sphere_high.obj", scene)
    results = run_check(api_renderer, loaded, frame, [*ENV_VARIANTS, "phong", "blinn-phong"], visibility_source=source,
                        images=True)
    for res in results:
        assert res.passed, (res.variant, res.gated_max_abs, res.metrics.over_tol_pixels)
        assert res.metrics.pixels > 0.4 * size * size  # the sphere fills the view
    # The environment variants really differ: a check that passed them all by showing one image would be empty.
    images = {res.variant: res.gpu for res in results}
    assert np.abs(images["mirror"] - images["glass"]).max() > 0.3
    assert np.abs(images["glass"] - images["dispersion"]).max() > 0.05


@pytest.mark.parametrize("shading", ["phong", "blinn-phong"])
def test_reflectivity_0_and_1_are_the_lit_and_mirror_images_bit_for_bit(api_renderer, shading):
    # The PP_REFLECTION program itself (forced on) at rho = 0 draws plain lighting and at rho = 1
    # the mirror variant, to the bit; in between it is neither.
    images = {}
    for rho in (0.0, 0.25, 1.0):
        scene = Scene(width=64, height=64, environment=CHECKER, material=Material(reflectivity=rho))
        loaded, frame = api_renderer.resolve(MODELS / "sphere_high.obj", scene)
        program = api_renderer.program(shading, lights=len(frame.lights), features=Features(reflection=True))
        images[rho] = api_renderer.render_frame(loaded, frame, program)
        if rho == 0.0:
            lit = api_renderer.render_frame(loaded, frame, api_renderer.program(shading, lights=len(frame.lights)))
            np.testing.assert_array_equal(images[rho], lit)
            # The public path picks the plain program at rho 0: the same pixels again.
            np.testing.assert_array_equal(api_renderer.render(MODELS / "sphere_high.obj", scene, shading=shading), lit)
        if rho == 1.0:
            mirror = api_renderer.render_frame(loaded, frame, api_renderer.program("mirror", lights=len(frame.lights)))
            np.testing.assert_array_equal(images[rho], mirror)
    assert np.abs(images[0.25] - images[0.0]).max() > 0.05 and np.abs(images[0.25] - images[1.0]).max() > 0.05


# --- 6. mutants --------------------------------------------------------------------------------------

#: Each optical mutant and the variants check must fail with it (the others stay correct).
MUST_FAIL = {
    "eta-not-inverted-on-front-faces": {"glass", "dispersion"},
    "fresnel-schlick": {"glass", "dispersion"},
    "back-face-normal-not-flipped": {"glass", "dispersion"},
    "mirror-reflects-v": {"mirror", "phong", "glass", "dispersion"},  # glass reflects through pp_mirror
    "dispersion-red-blue-swapped": {"dispersion"},
    "fresnel-mix-reversed": {"glass", "dispersion"},
    "reflectivity-mix-reversed": {"phong"},
}
#: rho 0.25, not 0.5: at one half the reflectivity mix is symmetric and its reversal invisible.
MUTANT_REFLECTIVITY = 0.25


def mutation_scenes() -> list[tuple[object, Scene]]:
    """A sphere seen from outside (front faces only) and the slab seen from inside the glass
    across the critical angle (back faces), both in the checker environment, 64 px."""
    material = Material(reflectivity=MUTANT_REFLECTIVITY, ior=DISPERSIVE)
    sphere = Scene(width=64, height=64, environment=CHECKER, material=material)
    inside = Scene(camera=oblique_camera(CRITICAL + 0.1, -1.0, fov_y=30.0), width=64, height=64, environment=CHECKER,
                   material=material)
    return [(MODELS / "sphere_high.obj", sphere), (slab(), inside)]


def check_all(renderer: Renderer, source: str) -> dict[str, bool]:
    """Per variant: whether check passes it on every mutation scene."""
    passed: dict[str, bool] = {}
    for mesh, scene in mutation_scenes():
        loaded, frame = renderer.resolve(mesh, scene)
        for res in run_check(renderer, loaded, frame, [*ENV_VARIANTS, "phong"], visibility_source=source):
            passed[res.variant] = passed.get(res.variant, True) and res.passed
    return passed


@pytest.mark.parametrize("source", ["gpu", "raycast"])
def test_clean_shaders_pass_the_optics_mutation_scenes(renderer, source):
    assert check_all(renderer, source) == {v: True for v in (*ENV_VARIANTS, "phong")}


@pytest.mark.parametrize("name", sorted(OPTICS_MUTANTS))
def test_every_optics_mutant_fails_the_check(tmp_path, name):
    glsl = make_mutant(GLSL, tmp_path / "glsl", name)
    with Renderer(backend="egl", glsl_dir=glsl) as r:
        passed = check_all(r, "gpu")
    assert {v for v, ok in passed.items() if not ok} == MUST_FAIL[name], passed


def test_back_face_scene_holds_back_faces_past_the_critical_angle():
    # What makes the second mutation scene discriminate: every pixel a back face, and both
    # sides of the critical angle in view.
    scene = mutation_scenes()[1][1]
    covered, n, v, front = oracle_fragments(slab(), scene)
    assert covered.all() and not front.any()
    theta1 = np.degrees(angle(v, -n))
    assert theta1.min() < CRITICAL - 10 and theta1.max() > CRITICAL + 10


# --- 7. a mirroring model matrix, and the allowance's reach ------------------------------------------

MIRRORING = np.diag([-1.0, 1.0, 1.0, 1.0])


@pytest.mark.parametrize("source", ["gpu", "raycast"])
def test_a_mirroring_model_matrix_keeps_the_outside_the_front(renderer, source):
    # det < 0 turns every triangle's winding: the renderer then declares clockwise the front, and
    # the oracle's front_facing must say the same, or glass is entered where GL leaves it.
    # The sphere seen from outside is all front faces, the slab seen from inside all back faces.
    from dataclasses import replace

    for (mesh, scene), outside in zip(mutation_scenes(), (True, False)):
        scene = replace(scene, model_matrix=MIRRORING)
        loaded, frame = renderer.resolve(mesh, scene)
        for res in run_check(renderer, loaded, frame, ["glass", "dispersion"], visibility_source=source):
            assert res.passed, (res.variant, res.gated_max_abs, res.metrics.over_tol_pixels)
        covered, _, _, front = oracle_fragments(mesh, scene)
        assert covered.sum() > 1000 and (front == outside).all()


def test_the_footprint_allowance_stays_at_the_environments_edges():
    # The footprint allowance lets a pixel differ where a sharp environment edge sweeps fast past
    # it; on a sphere at 256 px that is a thin line of pixels, and more than 1e-2 (ten
    # tolerances) almost nowhere. An allowance grown tenfold would cover whole edges and hide
    # real errors there.
    from phongpack.reference import footprint
    from phongpack.reference.oracle import PixelShader

    scene = Scene(width=256, height=256, environment=CHECKER, material=Material(reflectivity=0.5))
    loaded = as_loaded(MODELS / "sphere_high.obj")
    frame = resolve_frame(loaded, scene, DEFAULT_MAX_LIGHTS)
    vis = raycast_visibility(loaded, frame)
    pixels = np.flatnonzero(vis.covered)
    triangles, barycentric = vis.triangle.reshape(-1)[pixels], vis.barycentric.reshape(-1, 3)[pixels]
    shift = footprint.shift_px(loaded, frame, pixels, triangles)
    for variant in ("mirror", "glass", "phong"):
        spread = footprint.allowance(PixelShader(loaded, frame, variant), pixels, triangles, barycentric, shift)
        assert (spread > 1e-4).mean() > 0.005, variant  # the checker's edges are in view
        assert (spread > 1e-2).mean() < 0.005, (variant, (spread > 1e-2).mean())
