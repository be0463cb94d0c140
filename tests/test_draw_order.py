"""Draw order: triangles facing the camera go first, so a closed mesh's back is never shaded,
and the image does not depend on the mesh's winding or on a mirroring model matrix."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from phongpack import Scene, load_mesh
from phongpack.gl.drawing import front_face
from phongpack.gl.uniforms import mat4_bytes as _mat4

from conftest import MODELS

# Position-only program: what the occlusion query counts is the draw order, not the shading.
_VERTEX = """#version 330 core
layout(location = 0) in vec3 a_position;
uniform mat4 u_model;
uniform mat4 u_view;
uniform mat4 u_projection;
void main() { gl_Position = u_projection * (u_view * (u_model * vec4(a_position, 1.0))); }
"""
_FRAGMENT = """#version 330 core
layout(location = 0) out vec4 o_color;
void main() { o_color = vec4(1.0); }
"""


def samples_passed(renderer, loaded, frame, winding: str) -> tuple[int, int]:
    """(fragments that passed the depth test, covered pixels) for one draw with ``winding`` first."""
    ctx = renderer.ctx
    program = renderer.cached_program("test-draw-order", _VERTEX, _FRAGMENT)
    with ctx:
        vbo = ctx.buffer(loaded.positions.astype(np.float32).tobytes())
        ibo = ctx.buffer(loaded.faces.astype(np.uint32).tobytes())
        vao = ctx.vertex_array(program, [(vbo, "3f", "a_position")], ibo, index_element_size=4)
        try:
            program["u_model"].write(_mat4(frame.model))
            program["u_view"].write(_mat4(frame.view))
            program["u_projection"].write(_mat4(frame.projection))
            query = ctx.query(samples=True)
            with query:
                image = renderer.draw(vao, frame.width, frame.height, (0.0, 0.0, 0.0, 0.0), winding)
            samples = query.samples
        finally:
            for obj in (vao, vbo, ibo):
                obj.release()
    return samples, int((image[..., 3] > 0).sum())


def test_front_faces_first_shades_each_pixel_of_a_closed_mesh_once(renderer):
    loaded, frame = renderer.resolve(MODELS / "sphere_high.obj", Scene(width=96, height=96))
    assert front_face(frame.model) == "ccw"  # the bundled meshes wind counter-clockwise outside
    samples, covered = samples_passed(renderer, loaded, frame, front_face(frame.model))
    assert covered > 3000
    # Only pixels where a back face ties or beats a front face at the silhouette pass twice.
    assert covered <= samples <= covered * 1.01
    # Back faces first (the wrong winding): about half the back gets shaded before the front hides it.
    backwards, _ = samples_passed(renderer, loaded, frame, "cw")
    assert backwards > covered * 1.5


def test_mirroring_model_matrix_flips_the_front_face():
    mirror = np.diag([-1.0, 1.0, 1.0, 1.0])
    assert front_face(np.eye(4)) == "ccw"
    assert front_face(mirror) == "cw"
    assert front_face(mirror @ np.diag([1.0, -1.0, 1.0, 1.0])) == "ccw"


@pytest.mark.parametrize("shading", ["gouraud", "phong", "blinn-phong"])
def test_image_does_not_depend_on_winding(renderer, shading):
    loaded = load_mesh(MODELS / "torus.obj")
    reversed_mesh = trimesh.Trimesh(loaded.positions, loaded.faces[:, ::-1].copy(),
                                    vertex_normals=loaded.normals, process=False)
    np.testing.assert_array_equal(reversed_mesh.vertex_normals, loaded.normals)  # same shading input
    scene = Scene(width=64, height=48)
    a = renderer.render(loaded, scene, shading=shading)
    b = renderer.render(reversed_mesh, scene, shading=shading)
    np.testing.assert_array_equal(a[..., 3], b[..., 3])
    np.testing.assert_allclose(a, b, atol=1e-4)  # the analytic tolerance: rounding differs, not shading


@pytest.mark.parametrize("shading", ["gouraud", "phong"])
def test_mirroring_model_matrix_matches_mirrored_vertices(renderer, shading):
    # A torus with a sphere beside it at +x: a mirror image differs from the original.
    torus, ball = load_mesh(MODELS / "torus.obj"), load_mesh(MODELS / "sphere_low.obj")
    positions = np.vstack([torus.positions, ball.positions * 0.3 + [1.2, 0.4, 0.0]])
    normals = np.vstack([torus.normals, ball.normals])
    faces = np.vstack([torus.faces, ball.faces + len(torus.positions)])
    mesh = trimesh.Trimesh(positions, faces, vertex_normals=normals, process=False)
    mirror = np.diag([-1.0, 1.0, 1.0, 1.0])
    flipped = trimesh.Trimesh(positions * [-1.0, 1.0, 1.0], faces[:, ::-1].copy(),
                              vertex_normals=normals * [-1.0, 1.0, 1.0], process=False)
    a = renderer.render(mesh, Scene(width=64, height=48, model_matrix=mirror), shading=shading)
    b = renderer.render(flipped, Scene(width=64, height=48), shading=shading)
    plain = renderer.render(mesh, Scene(width=64, height=48), shading=shading)
    assert (plain[..., 3] != b[..., 3]).sum() > 100  # the mirror shows
    np.testing.assert_array_equal(a[..., 3], b[..., 3])
    np.testing.assert_allclose(a, b, atol=1e-4)  # the analytic tolerance: rounding differs, not shading


def test_fragment_builtins_keep_their_gl_meaning(tmp_path):
    """A user's shader sees gl_FragCoord from the bottom-left and gl_FrontFacing true on the front."""
    import shutil

    from phongpack import Renderer
    from phongpack.model.scene import Camera

    from conftest import GLSL

    glsl = tmp_path / "glsl"
    shutil.copytree(GLSL, glsl, ignore=shutil.ignore_patterns("dist"))
    frag = glsl / "phong.frag"
    text = frag.read_text()
    body = "o_color = vec4(result, 1.0);"
    assert body in text
    frag.write_text(text.replace(body, "o_color = vec4(gl_FragCoord.xy, gl_FrontFacing ? 1.0 : 0.0, 1.0);"))
    quad = load_mesh(MODELS / "quad.obj")  # z = 0, counter-clockwise seen from +z
    r = Renderer(backend="egl", glsl_dir=glsl)
    try:
        images = {}
        for side, z in (("front", 2.0), ("back", -2.0)):
            cam = Camera(eye=np.array([0.0, 0.0, z]), target=np.zeros(3), up=np.array([0.0, 1.0, 0.0]),
                         fov_y=20.0, near=0.1, far=10.0)
            images[side] = r.render(quad, Scene(camera=cam, width=8, height=6), shading="phong")
    finally:
        r.release()
    front, back = images["front"], images["back"]
    np.testing.assert_array_equal(front[..., 1], np.repeat(np.arange(5.5, 0, -1)[:, None], 8, axis=1))
    np.testing.assert_array_equal(front[..., 0], np.repeat(np.arange(0.5, 8)[None, :], 6, axis=0))
    assert (front[..., 2] == 1.0).all() and (back[..., 2] == 0.0).all()


def test_gouraud_is_drawn_in_one_pass_and_the_fragment_variants_split(renderer, monkeypatch):
    # Gouraud's cost is its vertex stage, which the front-then-back split would run twice.
    calls = []
    draw = renderer.draw
    monkeypatch.setattr(renderer, "draw", lambda *a, **k: calls.append(k.get("split", True)) or draw(*a, **k))
    scene = Scene(width=32, height=32)
    for shading in ("gouraud", "phong", "blinn-phong"):
        renderer.render(MODELS / "torus.obj", scene, shading=shading)
    renderer.render(MODELS / "scene.glb", scene, shading="gouraud")  # several programs, all Gouraud
    assert calls == [False, True, True, False]


@pytest.mark.parametrize("model", ["torus.obj", "sphere_high.obj", "cube.obj", "scene.glb"])
def test_one_pass_and_two_passes_draw_the_same_image(renderer, model):
    from phongpack.model.program import ProgramSpec

    loaded, frame = renderer.resolve(MODELS / model, Scene(width=64, height=48))
    images = {}
    draw = renderer.draw
    for split in (True, False):
        renderer.draw = lambda *a, split_=split, **k: draw(*a, **{**k, "split": split_})
        try:
            images[split] = renderer.render_frame(loaded, frame, ProgramSpec(shading="gouraud"))
        finally:
            del renderer.draw
    np.testing.assert_array_equal(images[True], images[False])


def test_one_pass_runs_the_vertex_stage_once(renderer):
    loaded, frame = renderer.resolve(MODELS / "sphere_high.obj", Scene(width=48, height=48))
    ctx = renderer.ctx
    program = renderer.cached_program("test-draw-order", _VERTEX, _FRAGMENT)
    counts = {}
    with ctx:
        vbo = ctx.buffer(loaded.positions.astype(np.float32).tobytes())
        ibo = ctx.buffer(loaded.faces.astype(np.uint32).tobytes())
        vao = ctx.vertex_array(program, [(vbo, "3f", "a_position")], ibo, index_element_size=4)
        try:
            for name, data in (("u_model", frame.model), ("u_view", frame.view), ("u_projection", frame.projection)):
                program[name].write(_mat4(data))
            for split in (True, False):
                query = ctx.query(primitives=True)
                with query:
                    renderer.draw(vao, frame.width, frame.height, (0.0, 0.0, 0.0, 0.0), "ccw", split=split)
                counts[split] = query.primitives
        finally:
            for obj in (vao, vbo, ibo):
                obj.release()
    assert counts == {True: 2 * len(loaded.faces), False: len(loaded.faces)}


def test_render_many_gives_what_render_gives_and_uploads_once(renderer, monkeypatch):
    from phongpack.model.scene import Camera

    scenes = [Scene(width=w, height=h) for w, h in ((32, 24), (24, 32), (32, 24))]
    scenes.append(Scene(camera=Camera(eye=np.array([0.0, 2.0, 3.0]), target=np.zeros(3), up=np.array([0.0, 1.0, 0.0])),
                        width=20, height=20))
    uploads = []
    from phongpack.gl import gpumesh as module
    from phongpack.gl.meshcache import MeshCache

    monkeypatch.setattr(renderer, "meshes", MeshCache())  # an earlier test's entry for the file would hide the upload

    original = module.GpuMesh.__init__
    monkeypatch.setattr(module.GpuMesh, "__init__", lambda self, *a: uploads.append(1) or original(self, *a))
    many = list(renderer.render_many(MODELS / "checker.obj", scenes, shading="blinn-phong"))
    assert len(uploads) == 1
    assert [m.shape for m in many] == [(24, 32, 4), (32, 24, 4), (24, 32, 4), (20, 20, 4)]
    for scene, image in zip(scenes, many):
        np.testing.assert_array_equal(image, renderer.render(MODELS / "checker.obj", scene, shading="blinn-phong"))


def _tied_and_crossing_quads():
    """Two coincident quads, the back-facing one first in index order (they tie in depth, so
    front-then-back and one-pass draws keep different ones), and two quads crossing each other."""
    def quad(z: float, x0: float, flip: bool = False, tilt: float = 0.0):
        v = np.array([[x0, -1, z], [x0 + 2, -1, z - tilt], [x0 + 2, 1, z - tilt], [x0, 1, z]], dtype=float)
        f = np.array([[0, 1, 2], [0, 2, 3]])
        return v, (f[:, ::-1] if flip else f)

    verts, faces, count = [], [], 0
    for v, f in (quad(0.0, -2.2, flip=True), quad(0.0, -2.2), quad(0.3, 0.2, tilt=0.6), quad(0.0, 0.2, tilt=-0.6)):
        verts.append(v)
        faces.append(f + count)
        count += len(v)
    return trimesh.Trimesh(np.concatenate(verts), np.concatenate(faces), process=False)


@pytest.mark.parametrize("shading", ["gouraud", "phong", "blinn-phong", "mirror", "glass", "dispersion"])
def test_the_id_pass_names_the_triangle_the_colour_pass_drew(renderer, shading):
    # Where faces tie in depth the draw strategy decides which is kept (gouraud draws in one
    # pass, the rest front faces first): check's GPU visibility draws as the variant draws, so
    # coincident and crossing faces pass, and the other strategy's ID pass would fail them.
    from phongpack.model.meshes import as_loaded
    from phongpack.verify.check import check_variant

    loaded, frame = renderer.resolve(as_loaded(_tied_and_crossing_quads(), normals="flat"), Scene(width=160, height=96))
    result = check_variant(renderer, loaded, frame, shading, None, "gpu", images=False)
    assert result.passed and result.gated_max_abs < 1e-5, (result.gated_max_abs, result.over_max_abs_pixels)
    other = renderer.id_pass(loaded, frame, split=shading == "gouraud")
    wrong = check_variant(renderer, loaded, frame, shading, None, "gpu", images=False, vis=other)
    if shading != "mirror":  # a mirror shows both coincident faces alike: its normal turns to the viewer
        assert not wrong.passed and wrong.over_max_abs_pixels > 100
