"""The Gouraud variant under ``[lighting] model = "fixed-function"`` draws what OpenGL's own
fixed-function pipeline draws (Mesa's glLight / glMaterial, :mod:`phongpack.gl.legacy`).

Every bundled model that loads (and the PHONGPACK_EXTRA_MODELS meshes), under seeded random
scenes: point, directional and spot lights (cut-off 10..60 degrees, exponent 0..20), 1, 3 and 8
of them, random materials (shininess 0..128), a global ambient, the local and the infinite
viewer, one- and two-sided lighting with a back material, and model matrices that turn the
model round (back faces in view) or mirror it (clockwise front faces). Coverage must be
identical and linear RGB within TOL: float32 rounding of two pipelines that evaluate the same
equation in different spaces (world here, eye space in Mesa) and orders. Where a vertex lies
within float32 rounding of a gate (n.l = 0, or a spot's cut-off, which Mesa tests with d > cos
and the pack with d >= cos), the two may rightly differ by the step there: the oracle's
``shade_details(...).jump`` says by how much, per pixel, and is allowed on top of TOL. Where a
diffuse map is sampled, the two pipelines' texture coordinates differ by rounding too (their clip
positions are rounded differently, and perspective-correct interpolation carries that into the
coordinates): up to 4.3e-6 measured on the real models' large textures; the map's change over
UV_SHIFT there (times the primary colour, which GL clamps to 1) is allowed as well, and so is
what the same rounding does to a sliver's interpolation: SLIVER times the triangle's longest
screen edge squared over its screen area (pixels; a colour range of at most 1). Pixels of
a triangle with a vertex normal of (near) zero length are not compared: GL_NORMALIZE divides 0 by
0 there (undefined in GL), where the pack lights the vertex with n = 0 (the bunny has one); nor
pixels of a triangle with a coincident twin (the same corners, often the other winding: the
bunny's scan has them), where depth rounding picks either, each lit as its own side.
"""

from __future__ import annotations

import math
import zlib
from pathlib import Path

import numpy as np
import pytest

from conftest import MODELS
from phongpack.errors import MeshError, PhongpackError
from phongpack.gl.legacy import render_fixed_function
from phongpack.gl.renderer import ProgramSpec
from phongpack.model.camera import bounding_sphere
from phongpack.model.frame import resolve_frame, world_points
from phongpack.model.meshes import as_loaded
from phongpack.model.scene import Light, Lighting, Material, Scene
from phongpack.reference.oracle import shade_details, world_normals
from phongpack.reference.visibility import coincident_twins, world_positions
from phongpack.reference.texture import sample

#: Largest absolute difference of linear RGB accepted beyond the allowances (measured: at most
#: 1.5e-5 beyond them on the bundled and the real models; raw, up to 8.4e-5 on the bundled ones
#: and 3.6e-4 at the milk truck's texture edges).
TOL = 1e-4
SIZE = 96
#: How far (texture coordinate units, per unit of |uv|) the two pipelines' coordinates may part.
UV_SHIFT = 1e-5
#: The interpolation allowance per unit of (longest edge)^2 / area of a triangle on screen: 1e-6
#: makes it 3e-6 for a right triangle of 2 px sides, 6e-4 for the bunny's sliver of area 0.005 px^2.
SLIVER = 1e-6
LIGHT_COUNTS = (1, 3, 8)
#: Model files the loader refuses by design (their errors are tested in test_appearance.py);
#: test_refused_models_are_refused keeps this list honest.
REFUSED = {"bad_texture.obj", "lines_only.glb"}
BUNDLED = sorted(p for p in MODELS.iterdir() if p.suffix in (".obj", ".ply", ".glb") and p.name not in REFUSED)
KEYS = frozenset({"ambient", "diffuse", "specular", "shininess", "emission"})
#: (local_viewer, two_sided, model matrix kind) of each scene drawn per model and light count.
COMBOS = [(False, False, "identity"), (True, False, "turned"), (False, True, "turned"), (True, True, "mirrored")]

def _rotation(rng: np.random.Generator) -> np.ndarray:
    """(4, 4) a random rotation (a unit quaternion's)."""
    w, x, y, z = (q := rng.normal(size=4)) / np.linalg.norm(q)
    m = np.eye(4)
    m[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    return m


def _light(rng: np.random.Generator, kind: str, centre: np.ndarray, radius: float) -> Light:
    """A random light of ``kind`` around a model of bounding sphere (centre, radius): points and
    spots 1.5 to 3 radii out, spots aimed so that the cone's edge crosses the model."""
    out = rng.normal(size=3)
    out /= np.linalg.norm(out)
    colours = dict(ambient=rng.uniform(0.0, 0.15, 3), diffuse=rng.uniform(0.0, 1.0, 3),
                   specular=rng.uniform(0.0, 1.0, 3))
    if kind == "directional":
        return Light(type="directional", direction=-out + 0.3 * rng.normal(size=3), **colours)
    position = centre + out * radius * rng.uniform(1.5, 3.0)
    attenuation = np.array([rng.uniform(0.5, 1.5), rng.uniform(0.0, 0.5) / radius, rng.uniform(0.0, 0.5) / radius ** 2])
    if kind == "point":
        return Light(type="point", position=position, attenuation=attenuation, **colours)
    # The axis turned off the centre by about the cut-off, so the cone's edge crosses the model.
    cutoff = float(rng.uniform(10.0, 60.0))
    to_centre = (centre - position) / np.linalg.norm(centre - position)
    side = np.cross(to_centre, rng.normal(size=3))
    side /= np.linalg.norm(side)
    seen = math.asin(min(radius / np.linalg.norm(centre - position), 1.0))  # the model's angular radius
    turn = math.radians(cutoff) + rng.uniform(-0.5, 0.5) * seen
    axis = math.cos(turn) * to_centre + math.sin(turn) * side
    return Light(type="spot", position=position, direction=axis, attenuation=attenuation,
                 spot_cutoff=cutoff, spot_exponent=float(rng.uniform(0.0, 20.0)), **colours)


def _material(rng: np.random.Generator, colour_material: bool, diffuse: "np.ndarray | None" = None) -> Material:
    """A random material; with ``colour_material`` its ambient equals its diffuse (``diffuse``
    when given), as GL_COLOR_MATERIAL(GL_AMBIENT_AND_DIFFUSE) needs for vertex colours."""
    diffuse = rng.uniform(0.0, 1.0, 3) if diffuse is None else diffuse
    return Material(ambient=diffuse if colour_material else rng.uniform(0.0, 0.5, 3), diffuse=diffuse,
                    specular=rng.uniform(0.0, 1.0, 3), shininess=float(rng.uniform(0.0, 128.0)),
                    emission=rng.uniform(0.0, 0.2, 3))


def _scenes(loaded, name: str, count: int) -> list[Scene]:
    """The seeded scenes of one model and light count, one per COMBOS entry."""
    rng = np.random.default_rng(zlib.crc32(f"{name}:{count}".encode()))
    centre, radius = bounding_sphere(world_points(loaded, tuple(p.transform for p in loaded.primitives)))
    colour_material = any(loaded.features(i).vertex_color for i in range(len(loaded.primitives)))
    scenes = []
    for local_viewer, two_sided, matrix in COMBOS:
        kinds = [("point", "directional", "spot")[k % 3] for k in range(count)] if count > 1 else \
            [str(rng.choice(["point", "directional", "spot"]))]
        model = np.eye(4)
        if matrix != "identity":
            model = _rotation(rng)
            if matrix == "mirrored":
                model = model @ np.diag([-1.0, 1.0, 1.0, 1.0])
            # Turn about the model's centre, so the lights placed around it still surround it.
            shift, back = np.eye(4), np.eye(4)
            shift[:3, 3], back[:3, 3] = -centre, centre
            model = back @ model @ shift
        front = _material(rng, colour_material)
        scenes.append(Scene(
            material=front, material_keys=KEYS,
            lights=tuple(_light(rng, kind, centre, radius) for kind in kinds),
            model_matrix=model, width=SIZE, height=SIZE,
            lighting=Lighting(model="fixed-function", ambient=rng.uniform(0.0, 0.3, 3), local_viewer=local_viewer,
                              two_sided=two_sided),
            back_material=(_material(rng, colour_material, front.diffuse if colour_material else None)
                           if two_sided else None),
            back_material_keys=KEYS if two_sided else frozenset()))
    return scenes


def map_allowance(loaded, frame, vis) -> np.ndarray:
    """(H, W) float64: per pixel of a primitive with a diffuse map, the largest change of the map
    (any channel) when its texture coordinate moves by UV_SHIFT * max(1, |uv|) along u or v; the
    primary colour it multiplies is at most 1 (GL clamps it). 0 elsewhere."""
    out = np.zeros(vis.triangle.shape)
    covered = vis.covered
    triangles = vis.triangle[covered]
    uv = np.einsum("nk,nkc->nc", vis.barycentric[covered], loaded.texcoords[loaded.faces[triangles]])
    change = np.zeros(len(triangles))
    for i, prim in enumerate(loaded.primitives):
        here = loaded.face_primitive[triangles] == i
        if not loaded.features(i).diffuse_map or not here.any():
            continue
        texture = frame.materials[prim.material].diffuse_map
        at = uv[here]
        step = UV_SHIFT * np.maximum(1.0, np.abs(at).max(axis=1))[:, None]
        base = sample(texture, at)
        for offset in ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)):
            moved = sample(texture, at + step * np.array(offset))
            change[here] = np.maximum(change[here], np.abs(moved - base).max(axis=1))
    out[covered] = change
    return out


def sliver_allowance(loaded, frame, vis) -> np.ndarray:
    """(H, W) float64: SLIVER * (longest edge)^2 / area of each pixel's triangle on screen (in
    pixels), what float32 rounding of the corners may move the interpolated colour by; 0 off the model."""
    world = world_positions(loaded, frame)
    clip = np.c_[world, np.ones(len(world))] @ (frame.projection @ frame.view).T
    screen = clip[:, :2] / clip[:, 3:4] * (0.5 * np.array([frame.width, frame.height]))
    corners = screen[loaded.faces]  # (F, 3, 2)
    e1, e2, e3 = (corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0], corners[:, 2] - corners[:, 1])
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    longest = np.max([np.sum(e * e, axis=1) for e in (e1, e2, e3)], axis=0)
    out = np.zeros(vis.triangle.shape)
    covered = vis.covered
    out[covered] = SLIVER * longest[vis.triangle[covered]] / np.maximum(area[vis.triangle[covered]], 1e-12)
    return out


def assert_parity(renderer, path: "Path | tuple[str, object]", count: int) -> float:
    """Draw the scenes of ``path`` (or of a (name, LoadedMesh)) both ways; assert equal coverage
    and RGB within TOL (plus the gate jump, the map and sliver allowances); return the max raw error."""
    name, loaded = (path.name, as_loaded(path)) if isinstance(path, Path) else path
    worst = largest = excused = -math.inf
    for scene, combo in zip(_scenes(loaded, name, count), COMBOS):
        frame = resolve_frame(loaded, scene, renderer.max_lights)
        ours = renderer.render_frame(loaded, frame, ProgramSpec(shading="gouraud"))
        gl = render_fixed_function(loaded, frame)
        covered = ours[..., 3] > 0
        assert covered.any(), f"{name} {combo}: nothing drawn"
        assert np.array_equal(ours[..., 3], gl[..., 3]), \
            f"{name} {count} lights {combo}: coverage differs at {int((ours[..., 3] != gl[..., 3]).sum())} pixels"
        diff = np.abs(ours[..., :3] - gl[..., :3]).max(axis=-1)
        vis = renderer.id_pass(loaded, frame)
        degenerate = np.linalg.norm(world_normals(loaded, frame), axis=1) == 0.0  # (V,) safe-normalised to 0
        if degenerate.any():
            covered = covered.copy()
            covered[covered] = ~degenerate[loaded.faces[vis.triangle[covered]]].any(axis=1)
        for twin in coincident_twins(loaded, frame, vis):
            covered = covered & (twin.triangle < 0)
        allowed = (shade_details(loaded, frame, vis, "gouraud").jump + map_allowance(loaded, frame, vis)
                   + sliver_allowance(loaded, frame, vis))
        beyond = float((diff - allowed)[covered].max())
        assert beyond <= TOL, (f"{name} {count} lights {combo}: max abs error {float(diff.max()):.3g}, "
                               f"{beyond:.3g} beyond the allowances > {TOL:g}")
        worst = max(worst, float(diff[covered].max()))
        largest = max(largest, float(allowed[covered].max()))
        excused = max(excused, beyond)
    # pytest -rP shows it
    print(f"fixed-function parity: {name}, {count} lights: max abs error {worst:.3g}, "
          f"beyond the allowances {excused:.3g} (largest allowance {largest:.3g})")
    return worst


@pytest.mark.parametrize("count", LIGHT_COUNTS)
@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.name)
def test_gouraud_fixed_function_matches_gl(gl_renderer, path, count, record_property):
    record_property("max_abs_error", assert_parity(gl_renderer, path, count))


def test_extra_models_match_gl(gl_renderer, extra_models):
    for path in extra_models:
        for count in LIGHT_COUNTS:
            assert_parity(gl_renderer, path, count)


def test_vertex_colours_on_back_faces_match_gl(gl_renderer):
    """An open vertex-coloured sheet (the bundled coloured meshes are closed, so their back faces
    never show): two-sided lighting must colour the back material too (GL_FRONT_AND_BACK)."""
    import trimesh

    u, v = np.meshgrid(np.linspace(-1.0, 1.0, 9), np.linspace(-1.0, 1.0, 9))
    vertices = np.c_[u.ravel(), v.ravel(), 0.3 * np.sin(2.0 * u.ravel()) * v.ravel()]
    quads = [(i * 9 + j, i * 9 + j + 1, (i + 1) * 9 + j + 1, (i + 1) * 9 + j) for i in range(8) for j in range(8)]
    faces = np.array([f for a, b, c, d in quads for f in ((a, b, c), (a, c, d))])
    colours = np.c_[(vertices[:, :2] + 1.0) / 2.0, np.full(len(vertices), 0.5), np.ones(len(vertices))]
    sheet = as_loaded(trimesh.Trimesh(vertices, faces, vertex_colors=(colours * 255).astype(np.uint8), process=False))
    assert sheet.features(0).vertex_color
    for count in LIGHT_COUNTS:
        assert_parity(gl_renderer, ("coloured sheet", sheet), count)


@pytest.fixture(scope="module")
def osmesa_available():
    from phongpack.gl.osmesa import find_library

    try:
        find_library()
    except OSError as exc:
        pytest.skip(f"libOSMesa cannot load here: {exc}")


def test_osmesa_draws_what_egl_draws(gl_renderer, osmesa_available):
    """The OSMesa compatibility context (the fallback) gives EGL's picture, and the renderer's
    EGL context still draws after it (OSMesa shares Mesa's GL dispatch with EGL)."""
    loaded = as_loaded(MODELS / "checker.obj")
    frame = resolve_frame(loaded, _scenes(loaded, "checker.obj", 3)[2], gl_renderer.max_lights)
    before = gl_renderer.render_frame(loaded, frame, ProgramSpec(shading="gouraud"))
    egl = render_fixed_function(loaded, frame, backend="egl")
    osmesa = render_fixed_function(loaded, frame, backend="osmesa")
    assert egl[..., 3].any()
    np.testing.assert_array_equal(osmesa, egl)
    np.testing.assert_array_equal(gl_renderer.render_frame(loaded, frame, ProgramSpec(shading="gouraud")), before)


@pytest.mark.parametrize("backend", ["egl", "osmesa"])
def test_the_current_context_is_given_back(gl_renderer, backend, request):
    """Called while the renderer's context is current (as inside a plugin test), the draw hands
    the thread's GL back: the renderer's own buffer still reads what was written to it."""
    if backend == "osmesa":
        request.getfixturevalue("osmesa_available")
    loaded = as_loaded(MODELS / "sphere_low.obj")
    frame = resolve_frame(loaded, _scenes(loaded, "sphere_low.obj", 1)[0], gl_renderer.max_lights)
    with gl_renderer.ctx:
        buffer = gl_renderer.ctx.buffer(b"phongpack")
        try:
            assert render_fixed_function(loaded, frame, backend=backend)[..., 3].any()
            assert buffer.read() == b"phongpack"
        finally:
            buffer.release()


def test_refused_models_are_refused():
    for name in REFUSED:
        with pytest.raises(MeshError):
            as_loaded(MODELS / name)


def test_a_lit_scene_is_not_trivially_equal(gl_renderer):
    """The scenes light something: the two images are not equal by both being black or flat."""
    loaded = as_loaded(MODELS / "torus.obj")
    frame = resolve_frame(loaded, _scenes(loaded, "torus.obj", 3)[0], gl_renderer.max_lights)
    gl = render_fixed_function(loaded, frame)
    lit = gl[gl[..., 3] > 0, :3]
    assert lit.max() > 0.3 and lit.std() > 0.05


def _frame(path: Path, **changes):
    """A fixed-function frame of ``path`` with one point light, its scene changed by ``changes``."""
    loaded = as_loaded(path)
    keys = dict(lights=(Light(position=np.array([2.0, 2.0, 3.0])),), width=16, height=16,
                lighting=Lighting(model="fixed-function"))
    keys.update(changes)
    return loaded, resolve_frame(loaded, Scene(**keys), 16)


@pytest.mark.parametrize("changes, message", [
    (dict(lights=tuple(Light(position=np.array([2.0, 2.0, float(k)])) for k in range(9))),
     "lights: 9 lights given; OpenGL's fixed function has 8 (GL_MAX_LIGHTS)"),
    (dict(lighting=Lighting()), 'lighting.model: OpenGL\'s fixed function draws the "fixed-function" model'),
])
def test_what_gl_cannot_draw_is_one_clear_error(changes, message):
    loaded, frame = _frame(MODELS / "sphere_low.obj", **changes)
    with pytest.raises(PhongpackError) as caught:
        render_fixed_function(loaded, frame)
    assert str(caught.value).startswith(message)


def test_vertex_colours_need_ambient_equal_to_diffuse():
    loaded, frame = _frame(MODELS / "colored.ply")  # the file's grey default: ambient 0.1, diffuse 0.7
    with pytest.raises(PhongpackError, match=r"material: vertex colours go to GL_COLOR_MATERIAL"):
        render_fixed_function(loaded, frame)
    same = Material(ambient=np.full(3, 0.6), diffuse=np.full(3, 0.6))
    loaded, frame = _frame(MODELS / "colored.ply", material=same, material_keys=frozenset({"ambient", "diffuse"}))
    assert render_fixed_function(loaded, frame)[..., 3].any()


def test_smooth_spot_cone_is_refused():
    loaded, frame = _frame(MODELS / "sphere_low.obj")
    smooth = Light(type="spot", position=np.array([0.0, 0.0, 3.0]), direction=np.array([0.0, 0.0, -1.0]),
                   spot_inner=10.0, spot_outer=20.0)
    from dataclasses import replace

    with pytest.raises(PhongpackError, match=r"lights\[0\]: a smooth spot cone"):
        render_fixed_function(loaded, replace(frame, lights=(smooth,)))
