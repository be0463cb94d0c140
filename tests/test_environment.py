"""The environment oracle (phongpack.reference.environment): optics against Snell and Fresnel worked
by hand and against GLSL on llvmpipe; cube maps against table 8.19 and against GL's samplerCube."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from phongpack.errors import EnvMapError
from phongpack.model.textures import Texture
from phongpack.reference.environment import (
    CHECKER_CELLS, CHECKER_COLOURS, FACES, CubeMap, bake, equirect_to_faces, face_directions,
    fresnel_exact, fresnel_schlick, load_equirect, load_faces, reflect, refract, select_face,
    texel_directions,
)
from phongpack.reference.texture import srgb_to_linear

from conftest import MODELS, ROOT
from cubeprobe import gl_cube_sample, gl_optics

UP = np.array([[0.0, 1.0, 0.0]])


def ray(theta_deg: np.ndarray) -> np.ndarray:
    """Unit rays (N, 3) falling onto the slab y = 0 (normal +y) at ``theta_deg`` from the normal."""
    t = np.radians(np.atleast_1d(theta_deg).astype(np.float64))
    return np.stack([np.sin(t), -np.cos(t), np.zeros_like(t)], 1)


def normals(n: int) -> np.ndarray:
    return np.repeat(UP, n, axis=0)


def unit(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


# --- optics on a flat slab ----------------------------------------------------------------------

@pytest.mark.parametrize("n1, n2", [(1.0, 1.5), (1.5, 1.0), (1.0, 2.42), (1.33, 1.5)])
def test_refraction_angle_is_snells_law(n1, n2):
    theta = np.linspace(0.0, 89.0, 90)
    t = refract(ray(theta), normals(len(theta)), n1 / n2)
    sin_t = np.sin(np.radians(theta)) * n1 / n2
    below = sin_t < 1.0
    # The transmitted ray is unit length, goes on downwards, and n1 sin t1 = n2 sin t2.
    np.testing.assert_allclose(np.linalg.norm(t[below], axis=1), 1.0, atol=1e-12)
    assert (t[below, 1] < 0).all()
    np.testing.assert_allclose(n2 * t[below, 0], n1 * np.sin(np.radians(theta[below])), atol=1e-12)
    np.testing.assert_array_equal(t[~below], 0.0)


def test_total_internal_reflection_begins_at_the_critical_angle():
    n1, n2 = 1.5, 1.0
    critical = np.degrees(np.arcsin(n2 / n1))
    eps = 1e-6
    t = refract(ray(np.array([critical - eps, critical + eps])), normals(2), n1 / n2)
    assert np.linalg.norm(t[0]) == pytest.approx(1.0, abs=1e-12) and abs(t[0, 1]) < 1e-3  # grazing (cos_t ~ 2e-4 here)
    np.testing.assert_array_equal(t[1], 0.0)
    r = fresnel_exact(ray(np.array([critical - 1e-3, critical + eps])), normals(2), n1, n2)
    assert r[0] < 1.0 and r[1] == 1.0
    assert fresnel_schlick(ray(np.array([critical + eps])), normals(1), n1, n2)[0] == 1.0


def test_reflect_mirrors_about_the_normal():
    theta = np.array([0.0, 30.0, 60.0, 85.0])
    r = reflect(ray(theta), normals(4))
    np.testing.assert_allclose(r, ray(theta) * [1.0, -1.0, 1.0], atol=1e-15)


@pytest.mark.parametrize("n1, n2", [(1.0, 1.5), (1.5, 1.0), (1.0, 2.42)])
def test_fresnel_at_normal_incidence_both_formulas(n1, n2):
    expected = ((n1 - n2) / (n1 + n2)) ** 2
    assert fresnel_exact(ray(0.0), UP, n1, n2)[0] == pytest.approx(expected, abs=1e-15)
    assert fresnel_schlick(ray(0.0), UP, n1, n2)[0] == pytest.approx(expected, abs=1e-15)


def test_fresnel_exact_by_hand_at_45_degrees_into_glass():
    # cos_i = 1/sqrt 2, sin_t = sin 45 / 1.5, worked with the s and p formulas separately.
    ci = np.cos(np.pi / 4)
    ct = np.sqrt(1 - (np.sin(np.pi / 4) / 1.5) ** 2)
    rs = ((ci - 1.5 * ct) / (ci + 1.5 * ct)) ** 2
    rp = ((ct - 1.5 * ci) / (ct + 1.5 * ci)) ** 2
    assert fresnel_exact(ray(45.0), UP, 1.0, 1.5)[0] == pytest.approx((rs + rp) / 2, abs=1e-15)
    # Worked on paper: Rs = (0.6158 / 2.0300)^2 = 0.0920, Rp = (0.1788 / 1.9426)^2 = 0.00847.
    assert rs == pytest.approx(0.0920, abs=1e-4) and rp == pytest.approx(0.00847, abs=1e-5)


#: Schlick against the exact reflectance, air to glass (1.5), 0 to 60 degrees: measured max 1.92e-2
#: at 60 degrees (8.2e-3 up to 45, 0 at normal incidence); glass to air up to 35 degrees (the
#: critical angle is 41.8), 1.89e-2. Bound 2e-2.
SCHLICK_BOUND = 2e-2


def test_schlick_within_its_known_bound_up_to_60_degrees():
    theta = np.linspace(0.0, 60.0, 601)
    diff = np.abs(fresnel_schlick(ray(theta), normals(601), 1.0, 1.5)
                  - fresnel_exact(ray(theta), normals(601), 1.0, 1.5))
    assert diff.max() < SCHLICK_BOUND
    assert diff.max() > SCHLICK_BOUND / 2  # the approximation is not the exact formula
    # Going out of glass Schlick uses the transmitted angle; it agrees as well below the critical angle.
    inside = np.linspace(0.0, 35.0, 351)
    out = np.abs(fresnel_schlick(ray(inside), normals(351), 1.5, 1.0)
                 - fresnel_exact(ray(inside), normals(351), 1.5, 1.0))
    assert out.max() < SCHLICK_BOUND


#: GLSL's reflect/refract on llvmpipe against the float64 formulas, on the float32 inputs GL gets.
#: Measured: reflect 1.7e-7; refract 9.7e-7 (eta 1.5), 3.5e-6 (eta 1, the largest: near-grazing
#: rows where sqrt(k) amplifies float32 rounding). Bound 1e-5.
GLSL_TOL = 1e-5


def test_reflect_and_refract_equal_glsl(gl_renderer):
    rng = np.random.default_rng(11)
    i = unit(rng, 1000).astype(np.float32).astype(np.float64)
    n = unit(rng, 1000).astype(np.float32).astype(np.float64)
    assert np.abs(gl_optics(gl_renderer, "reflect", i, n) - reflect(i, n)).max() < GLSL_TOL
    for eta in (1 / 1.5, 1.0, 1.5, 2.42):
        eta32 = float(np.float32(eta))
        ours = refract(i, n, eta32)
        gl = gl_optics(gl_renderer, "refract", i, n, eta32)
        tir = (ours == 0).all(axis=1)
        assert (eta <= 1.0) or tir.any()  # both branches are exercised for eta > 1
        np.testing.assert_array_equal(gl[tir], 0.0)
        assert np.abs(gl - ours).max() < GLSL_TOL


@pytest.mark.parametrize("value", [0.0, -1.5, float("nan"), float("inf")])
def test_bad_ior_is_one_clear_error(value):
    with pytest.raises(EnvMapError, match=r"^eta: expected an index of refraction > 0"):
        refract(ray(10.0), UP, value)
    with pytest.raises(EnvMapError, match=r"^n2: expected an index of refraction > 0"):
        fresnel_exact(ray(10.0), UP, 1.0, value)
    with pytest.raises(EnvMapError, match=r"^n1: expected"):
        fresnel_schlick(ray(10.0), UP, value, 1.0)


def test_refract_takes_one_eta_per_ray():
    rays = ray(np.array([30.0, 30.0]))
    t = refract(rays, normals(2), np.array([1.0, 1 / 1.5]))
    np.testing.assert_allclose(t[0], rays[0], atol=1e-15)  # eta 1 goes straight on
    assert t[1, 0] == pytest.approx(0.5 / 1.5, abs=1e-15)
    with pytest.raises(EnvMapError, match=r"^eta: expected one ratio or one per ray \(2\); got shape \(3,\)"):
        refract(rays, normals(2), np.ones(3))


# --- face selection -----------------------------------------------------------------------------

def test_axis_directions_select_their_face_at_the_centre():
    axes = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float) * 3.0
    face, s, t = select_face(axes)
    np.testing.assert_array_equal(face, np.arange(6))
    np.testing.assert_array_equal(s, 0.5)
    np.testing.assert_array_equal(t, 0.5)


def test_face_coordinates_follow_table_8_19():
    # A direction slightly off each axis: (sc, tc) per face from the table, s, t = (c / |ma| + 1) / 2.
    d = np.array([[2, -0.5, 0.25], [-2, -0.5, 0.25], [0.25, 2, -0.5], [0.25, -2, -0.5],
                  [0.25, -0.5, 2], [0.25, -0.5, -2]])
    sc = [-0.25, 0.25, 0.25, 0.25, 0.25, -0.25]  # -rz, +rz, +rx, +rx, +rx, -rx
    tc = [0.5, 0.5, -0.5, 0.5, 0.5, 0.5]  # -ry, -ry, +rz, -rz, -ry, -ry
    face, s, t = select_face(d)
    np.testing.assert_array_equal(face, np.arange(6))
    np.testing.assert_array_equal(s, (np.array(sc) / 2 + 1) / 2)
    np.testing.assert_array_equal(t, (np.array(tc) / 2 + 1) / 2)


def test_near_edge_directions_and_the_tie_rule():
    e = 1e-9
    near = np.array([[1, 1 - e, 0], [1 - e, 1, 0], [0, 1, 1 - e], [0, 1 - e, 1], [1, 0, -1 + e], [1 - e, 0, -1]])
    np.testing.assert_array_equal(select_face(near)[0], [0, 2, 2, 4, 0, 5])
    # Exact ties (measured on llvmpipe): z before y before x.
    ties = np.array([[1, 1, 0], [-1, 1, 0], [1, -1, 0], [1, 0, 1], [0, -1, -1], [1, 1, 1], [-1, -1, -1]])
    np.testing.assert_array_equal(select_face(ties)[0], [2, 2, 3, 4, 5, 4, 5])


def test_texel_centres_map_back_to_their_texels():
    size = 5
    j, i = np.meshgrid(np.arange(size), np.arange(size), indexing="ij")
    for f in range(6):
        face, s, t = select_face(texel_directions(f, size, i.ravel(), j.ravel()))
        np.testing.assert_array_equal(face, f)
        np.testing.assert_array_equal(np.floor(s * size), i.ravel())
        np.testing.assert_array_equal(np.floor(t * size), j.ravel())


def test_zero_direction_is_refused():
    with pytest.raises(EnvMapError, match=r"^directions: expected non-zero vectors"):
        select_face(np.zeros((1, 3)))


# --- sampling -----------------------------------------------------------------------------------

def random_faces(size: int = 8, seed: int = 5) -> np.ndarray:
    """(6, S, S, 3) texels that are exact 8-bit codes k / 255 (so an RGBA8 upload holds them exactly)."""
    return np.round(np.random.default_rng(seed).random((6, size, size, 3)) * 255) / 255


def test_texel_centres_return_the_texel_in_both_variants():
    faces = random_faces(4)
    cube = CubeMap(faces)
    for f in range(6):
        d = texel_directions(f, 4, np.arange(4).repeat(4), np.tile(np.arange(4), 4))
        for seamless in (False, True):
            np.testing.assert_allclose(cube.sample(d, seamless), faces[f, np.tile(np.arange(4), 4), np.arange(4).repeat(4)],
                                       atol=1e-15)


def test_seamless_edge_and_corner_by_hand():
    # Two-texel faces of one colour each: the edge point between +x and +y blends them half and half;
    # the corner (1, 1, 1) lies on +z (tie rule) and reads +z, one texel of +x and +y each, and the
    # corner texel, the average of the three.
    faces = np.zeros((6, 2, 2, 3))
    for f in range(6):
        faces[f] = f / 5
    cube = CubeMap(faces)
    edge = cube.sample(np.array([[1.0, 1.0, 0.3]]), seamless=True)[0, 0]
    assert edge == pytest.approx((0 + 2 / 5) / 2, abs=1e-15)
    corner = cube.sample(np.array([[1.0, 1.0, 1.0]]), seamless=True)[0, 0]
    tri = (4 + 0 + 2) / 5 / 3
    assert corner == pytest.approx((4 / 5 + 0 + 2 / 5 + tri) / 4, abs=1e-15)
    # Without seamless filtering the edge clamps: +y (the tie's face) alone.
    assert cube.sample(np.array([[1.0, 1.0, 0.3]]), seamless=False)[0, 0] == pytest.approx(2 / 5, abs=1e-15)


#: CubeMap.sample against llvmpipe's samplerCube, 10k random directions and 2k on edges and corners,
#: on 8x8 random faces (texel contrast up to 1). Measured: RGBA8 faces, seamless off 5.08e-3 =
#: 1.30 / 256 (llvmpipe's 8-bit texel weights in its unorm8 filter); seamless on 4.2e-7 (that path
#: filters in float); RGBA32F faces 3.9e-7 off, 4.2e-7 on. Bounds: 6e-3 for the 8-bit path, 2e-6
#: for the float ones.
GPU_TOL = {("f1", False): 6e-3, ("f1", True): 2e-6, ("f4", False): 2e-6, ("f4", True): 2e-6}


@pytest.mark.parametrize("dtype", ["f1", "f4"])
@pytest.mark.parametrize("seamless", [False, True])
def test_cube_map_sample_equals_gl(gl_renderer, seamless, dtype):
    faces = random_faces()
    rng = np.random.default_rng(8)
    d = rng.normal(size=(10000, 3))
    # Add directions on and beside edges and corners: where face choice and seamless filtering matter.
    edges = np.sign(rng.normal(size=(2000, 3))) * [1.0, 1.0, 1.0]
    edges[:1000, 2] = rng.uniform(-1, 1, 1000)
    d = np.concatenate([d, edges]).astype(np.float32).astype(np.float64)
    cube = CubeMap(faces)
    gl = gl_cube_sample(gl_renderer, faces, d, seamless, dtype)
    error = np.abs(gl - cube.sample(d, seamless)).max()
    assert error < GPU_TOL[dtype, seamless]
    # The other variant is far off: the comparison tells seamless from clamped filtering.
    assert np.abs(gl - cube.sample(d, not seamless)).max() > 0.1


# --- environments -------------------------------------------------------------------------------

def test_bake_checker_and_sky():
    checker = bake("checker", 16)
    assert checker.shape == (6, 16, 16, 3)
    np.testing.assert_array_equal(checker[3, 0, 0], CHECKER_COLOURS[0])
    np.testing.assert_array_equal(checker[3, 0, 16 // CHECKER_CELLS], CHECKER_COLOURS[1])
    np.testing.assert_array_equal(checker[3, 1, 1], CHECKER_COLOURS[0])
    sky = bake("sky", 16)
    assert sky.shape == (6, 16, 16, 3)
    # Brighter blue straight up than at the horizon; the ground is dark; the sun is the brightest texel.
    up, down = sky[2, 8, 8], sky[3, 8, 8]
    assert up[2] > up[0] and down.sum() < up.sum()
    assert sky.max() == 4.0
    np.testing.assert_allclose(np.linalg.norm(face_directions(3), axis=3), 1.0, atol=1e-15)


@pytest.mark.parametrize("args, message", [
    (("mirror", 8), r"^environment: expected one of checker, sky; got 'mirror'"),
    (("sky", 0), r"^size: expected a whole number of texels >= 1; got 0"),
])
def test_bake_bad_input(args, message):
    with pytest.raises(EnvMapError, match=message):
        bake(*args)


def test_equirect_to_faces_reads_longitude_and_latitude():
    # A 16 x 8 map whose red encodes the column and green the row: the +y face reads the top row,
    # -y the bottom one, -z the centre column, +x a quarter to its right.
    pixels = np.zeros((8, 16, 4), np.uint8)
    pixels[..., 0] = (np.arange(16) * 16)[None, :]
    pixels[..., 1] = (np.arange(8) * 32)[::-1, None]  # file row 0 is the top
    pixels[..., 3] = 255
    code = lambda c: srgb_to_linear(c / 255.0)
    faces = equirect_to_faces(Texture(pixels), 64)
    # The central texels of +y and -y lie within 1.3 degrees of the poles: latitude clamps to the
    # map's top (file row 0) and bottom rows there.
    np.testing.assert_array_equal(faces[2, 31:33, 31:33, 1], code(7 * 32))
    np.testing.assert_array_equal(faces[3, 31:33, 31:33, 1], code(0))
    centre = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    want_u = np.array([0.5, 0.75])
    cube = CubeMap(faces)
    got = cube.sample(centre)[:, 0]
    want = np.interp(want_u * 16 - 0.5, np.arange(16), code(np.arange(16) * 16.0))
    np.testing.assert_allclose(got, want, atol=2e-3)  # 64-texel faces resampled: near, not exact
    with pytest.raises(EnvMapError, match=r"expected an equirectangular image twice as wide as it is high \(2:1\); got 16 x 16"):
        equirect_to_faces(Texture(np.zeros((16, 16, 4), np.uint8)), 4)


def write_faces(folder, sizes) -> dict[str, str]:
    paths = {}
    for k, (name, (w, h)) in enumerate(zip(FACES, sizes)):
        path = folder / f"face{k}.png"
        Image.fromarray(np.full((h, w, 3), 40 * k, np.uint8)).save(path)
        paths[name] = str(path)
    return paths


def test_load_faces_decodes_srgb_in_gl_order(tmp_path):
    rgb = np.random.default_rng(2).integers(0, 256, (3, 3, 3), dtype=np.uint8)
    paths = write_faces(tmp_path, [(3, 3)] * 6)
    Image.fromarray(rgb).save(paths["-y"])
    cube = load_faces(paths)
    assert cube.faces.shape == (6, 3, 3, 3)
    np.testing.assert_array_equal(cube.faces[3], srgb_to_linear(rgb / 255.0))  # top row is t = 0
    np.testing.assert_array_equal(cube.faces[5], srgb_to_linear(200 / 255.0))
    assert load_faces([paths[name] for name in FACES]).faces.tolist() == cube.faces.tolist()


def test_load_equirect(tmp_path):
    path = tmp_path / "env.png"
    Image.fromarray(np.full((4, 8, 3), 128, np.uint8)).save(path)
    np.testing.assert_allclose(load_equirect(path, 3).faces, srgb_to_linear(128 / 255.0), atol=1e-15)
    Image.fromarray(np.full((4, 4, 3), 128, np.uint8)).save(path)
    with pytest.raises(EnvMapError, match=r"env.png: expected an equirectangular image .* got 4 x 4$"):
        load_equirect(path, 3)


def test_bad_faces_are_one_clear_error(tmp_path):
    paths = write_faces(tmp_path, [(3, 3)] * 5 + [(4, 4)])
    with pytest.raises(EnvMapError, match=r"^faces: expected six faces of one size; got .*-z 4 x 4$"):
        load_faces(paths)
    paths = write_faces(tmp_path, [(4, 3)] * 6)
    with pytest.raises(EnvMapError, match=r"^faces: expected square face images; got 4 x 3"):
        load_faces(paths)
    del paths["+y"]
    with pytest.raises(EnvMapError, match=r"^faces: missing face \+y; expected the six faces"):
        load_faces(paths)
    with pytest.raises(EnvMapError, match=r"^faces: expected six face images .*; got 2$"):
        load_faces(list(paths.values())[:2])
    paths = write_faces(tmp_path, [(3, 3)] * 6)
    (tmp_path / "face1.png").write_text("not an image")
    with pytest.raises(EnvMapError, match=r"face1.png: cube face -x is not an image Pillow can read"):
        load_faces(paths)
    (tmp_path / "face1.png").unlink()
    with pytest.raises(EnvMapError, match=r"face1.png: cube face -x not found$"):
        load_faces(paths)
    with pytest.raises(EnvMapError, match=r"^faces: expected square faces"):
        CubeMap(np.zeros((6, 3, 4, 3)))
    with pytest.raises(EnvMapError, match=r"^faces: expected a \(6, S, S, 3\) array"):
        CubeMap(np.zeros((5, 3, 3, 3)))


# --- the environment behind the model -----------------------------------------------------------

@pytest.mark.parametrize("api", ["gl", "gles"])
def test_background_is_the_environment_along_each_pixel_ray(renderer, gles_renderer, api):
    from phongpack.model.meshes import as_loaded
    from phongpack.model.program import ProgramSpec
    from phongpack.model.scene import Environment, Scene
    from phongpack.reference.oracle import shade_details

    r = renderer if api == "gl" else gles_renderer
    model = as_loaded(MODELS / "torus.obj", None)
    drawn = {}
    for background in (True, False):
        scene = Scene(environment=Environment("procedural", "sky", 32, background=background),
                      background=np.array([0.2, 0.1, 0.3]), width=48, height=40)
        loaded, frame = r.resolve(model, scene)
        for variant in ("phong", "glass", "gouraud"):
            gpu = r.render_spec(loaded, frame, ProgramSpec(shading=variant))
            oracle = shade_details(loaded, frame, r.id_pass(loaded, frame), variant).image
            empty = gpu[..., 3] == 0
            assert 0.3 < empty.mean() < 0.9  # the torus covers part of the image
            np.testing.assert_array_equal(gpu[..., 3], oracle[..., 3])  # the background is no surface
            np.testing.assert_allclose(gpu[empty, :3], oracle[empty, :3], atol=2e-6)
            drawn[background, variant] = gpu
        # Off: the [render] colour, exactly as before; on: the sky, a different colour per row.
        off = drawn.get((False, "phong"))
        if off is not None:
            np.testing.assert_array_equal(off[off[..., 3] == 0, :3], np.float32([0.2, 0.1, 0.3])[None].repeat(
                int((off[..., 3] == 0).sum()), 0))
    on = drawn[True, "phong"]
    assert np.ptp(on[on[..., 3] == 0, 2]) > 0.2
    # The surface pixels are the same with and without the background behind them.
    for variant in ("phong", "glass", "gouraud"):
        covered = drawn[True, variant][..., 3] == 1
        np.testing.assert_array_equal(drawn[True, variant][covered], drawn[False, variant][covered])


def test_background_key_is_validated():
    from phongpack.errors import SceneError
    from phongpack.model.scene import scene_from_dict

    scene = scene_from_dict({"environment": {"procedural": "sky", "background": True}})
    assert scene.environment.background is True
    assert scene_from_dict({"environment": {"procedural": "sky"}}).environment.background is False
    with pytest.raises(SceneError, match=r"^environment\.background: expected true or false; got 1$"):
        scene_from_dict({"environment": {"procedural": "sky", "background": 1}})


def test_a_copy_from_before_the_environment_variants_checks_and_compares_what_it_has(tmp_path, capsys):
    import shutil

    from phongpack.cli import main

    old = tmp_path / "my_shaders"
    old.mkdir()
    for name in ("gouraud", "phong", "blinn-phong"):
        for stage in ("vert", "frag"):
            shutil.copy(ROOT / "glsl" / "dist" / "330" / f"{name}.{stage}", old)
    assert main(["check", str(MODELS / "torus.obj"), "--glsl-dir", str(old), "--size", "24x16"]) == 0
    out = capsys.readouterr().out
    assert f"note: {old} has no files for mirror, glass, dispersion; checking gouraud, phong, blinn-phong" in out
    assert out.count(" pass") == 3
    assert main(["compare", str(MODELS / "torus.obj"), "--glsl-dir", str(old), "--tile", "16x16",
                 "-o", str(tmp_path / "g.png")]) == 0
    captured = capsys.readouterr()
    assert "1 model x 3 columns" in captured.out and "has no files for mirror, glass, dispersion" in captured.err
    # --shading all means the same in both commands: every variant the folder draws.
    assert main(["check", str(MODELS / "torus.obj"), "--glsl-dir", str(old), "--size", "24x16", "--shading", "all"]) == 0
    assert capsys.readouterr().out.count(" pass") == 3
    assert main(["compare", str(MODELS / "torus.obj"), "--glsl-dir", str(old), "--tile", "16x16", "--shading", "all",
                 "-o", str(tmp_path / "all.png")]) == 0
    assert "1 model x 3 columns" in capsys.readouterr().out
    # Named, a variant the copy lacks is refused in one line naming the missing file.
    assert main(["check", str(MODELS / "torus.obj"), "--glsl-dir", str(old), "--shading", "glass"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "glass.vert or glass.frag" in err


def test_background_leaves_the_depth_test_of_the_back_faces_as_it_was(renderer):
    # Two coincident triangles, one facing the camera and one away: an exact depth tie, which
    # the front face wins (Renderer.draw: front faces first, the back ones with the test <).
    # The background pass draws with <=; the back-face pass after it must not inherit that.
    import trimesh

    from phongpack.model.program import ProgramSpec
    from phongpack.model.scene import Camera, Environment, Scene

    corners = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]])
    mesh = trimesh.Trimesh(np.concatenate([corners, corners]), [[0, 1, 2], [3, 5, 4]], process=False)
    # Seen at about 50 degrees: the back face (inside the glass, past the critical angle) shows
    # E(r), the front face E(t) and E(r) mixed, far apart in the checker.
    camera = Camera(eye=np.array([0.0, -2.5, 2.0]), target=np.zeros(3), up=np.array([0.0, 1.0, 0.0]))
    drawn = {}
    for background in (False, True):
        scene = Scene(camera=camera, environment=Environment("procedural", "checker", 16, background=background),
                      width=24, height=24, normals="flat")  # smooth would average +z and -z to 0
        loaded, frame = renderer.resolve(mesh, scene)
        for variant in ("phong", "glass"):
            drawn[background, variant] = renderer.render_spec(loaded, frame, ProgramSpec(shading=variant))
    for variant in ("glass", "phong"):
        covered = drawn[False, variant][..., 3] == 1
        assert covered.mean() > 0.2
        np.testing.assert_array_equal(drawn[True, variant][covered], drawn[False, variant][covered])


def test_render_leaves_seamless_filtering_off_for_the_next_user(gl_renderer):
    # The renderer turns GL_TEXTURE_CUBE_MAP_SEAMLESS on for its draw; the pytest plugin hands
    # this renderer's context to users' code, whose cube maps must sample as GL's default
    # (seamless off) says, not as our last draw left it.
    from phongpack.model.program import ProgramSpec
    from phongpack.model.scene import Environment, Scene

    loaded, frame = gl_renderer.resolve(MODELS / "sphere_low.obj",
                                        Scene(environment=Environment("procedural", "checker", 8), width=16, height=16))
    gl_renderer.render_spec(loaded, frame, ProgramSpec(shading="mirror"))
    faces = random_faces()
    rng = np.random.default_rng(9)
    d = np.sign(rng.normal(size=(500, 3)))  # corners and edges: where seamless filtering shows
    d[:250, 2] = rng.uniform(-1, 1, 250)
    gl = gl_cube_sample(gl_renderer, faces, d.astype(np.float32).astype(np.float64), None, "f4")
    cube = CubeMap(faces)
    assert np.abs(gl - cube.sample(d, False)).max() < GPU_TOL["f4", False]
    assert np.abs(gl - cube.sample(d, True)).max() > 0.1


def test_an_es_without_float_filtering_refuses_the_environment_in_one_line(gles_renderer, tmp_path, capsys, monkeypatch):
    from phongpack.errors import EnvMapError
    from phongpack.model.scene import Scene

    assert gles_renderer.environments.float_cube_filtering  # llvmpipe has OES_texture_float_linear
    monkeypatch.setattr(gles_renderer.environments, "float_cube_filtering", False)
    with pytest.raises(EnvMapError, match=r"^environment: this OpenGL ES has no OES_texture_float_linear.*api=gl$"):
        gles_renderer.render(MODELS / "torus.obj", Scene(width=16, height=16), shading="glass")
    # The lit variants need no cube map and still draw.
    assert gles_renderer.render(MODELS / "torus.obj", Scene(width=16, height=16), shading="phong")[..., 3].any()


def test_gouraud_says_it_ignores_reflectivity(tmp_path, capsys):
    from phongpack.cli import main

    scene = tmp_path / "s.toml"
    scene.write_text("[material]\nreflectivity = 0.5\n")
    args = [str(MODELS / "torus.obj"), "--scene", str(scene), "--size", "24x16"]
    assert main(["render", *args, "--shading", "gouraud", "-o", str(tmp_path / "g.png")]) == 0
    out = capsys.readouterr().out
    assert "note: gouraud from" in out and "ignores the material reflectivity" in out
    assert main(["render", *args, "--shading", "phong", "-o", str(tmp_path / "p.png")]) == 0
    assert "reflectivity" not in capsys.readouterr().out  # phong reads it: nothing to say
    scene.write_text("[material]\nreflectivity = 0.0\n")
    assert main(["render", *args, "--shading", "gouraud", "-o", str(tmp_path / "g0.png")]) == 0
    assert "reflectivity" not in capsys.readouterr().out
