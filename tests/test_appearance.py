"""Models as their authors made them: file normals, materials per primitive, node transforms,
vertex colours, maps, the up axis; each drawn by the GPU and proven against the oracle.

The tilted-normals models carry normals turned 25 degrees away from the sphere's own; the
expected images here are made from normals the test computes itself (not from the loader),
so a loader that recomputed normals, or an oracle that used other normals than the GPU, fails.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from phongpack import Scene
from phongpack.cli import main
from phongpack.model.frame import Z_UP, resolve_frame
from phongpack.model.meshes import LoadedMesh, Primitive, as_loaded, load_mesh, pbr_shininess
from phongpack.model.scene import Material, scene_from_dict
from phongpack.reference.oracle import shade_visibility
from phongpack.verify.check import run_check

from conftest import MODELS


@pytest.fixture
def renderer(api_renderer):
    """Every GPU test of this module runs on desktop GL and on OpenGL ES (conftest's api_renderer)."""
    return api_renderer


VARIANTS = ["gouraud", "phong", "blinn-phong"]
TILTED = ["tilted_normals.obj", "tilted_normals.ply", "tilted_normals.glb"]
SMALL = Scene(width=48, height=48)


def rotation(axis: np.ndarray, degrees: float) -> np.ndarray:
    """(3, 3) rotation about ``axis`` (Rodrigues)."""
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    a = np.radians(degrees)
    return np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * k @ k


def tilted_by_hand(loaded: LoadedMesh) -> LoadedMesh:
    """The same vertices with the normals the generator wrote, computed here from the positions."""
    turn = rotation(np.array([1.0, 1.0, 0.0]), 25.0)
    unit = loaded.positions / np.linalg.norm(loaded.positions, axis=1, keepdims=True)
    return LoadedMesh(positions=loaded.positions, normals=unit @ turn.T, faces=loaded.faces,
                      texcoords=loaded.texcoords, colors=loaded.colors, primitives=loaded.primitives,
                      materials=loaded.materials)


@pytest.mark.parametrize("name", TILTED)
def test_the_file_normals_are_the_ones_drawn_and_shaded(renderer, name):
    loaded = load_mesh(MODELS / name)
    expected = tilted_by_hand(loaded)
    np.testing.assert_allclose(loaded.normals, expected.normals, atol=1e-6)
    computed = load_mesh(MODELS / name, normals="smooth")
    angle = np.degrees(np.arccos(np.clip(np.sum(computed.normals * expected.normals, axis=1), -1, 1)))
    assert np.median(angle) > 15.0  # the file's normals are far from any computed ones
    loaded, frame = renderer.resolve(loaded, SMALL)
    vis = renderer.id_pass(loaded, frame)
    for variant in VARIANTS:
        gpu = renderer.render_frame(loaded, frame, renderer.program(variant))
        by_hand = shade_visibility(expected, frame, vis, variant)
        wrong = shade_visibility(computed, frame, vis, variant)
        covered = by_hand[..., 3] > 0
        assert np.abs(gpu - by_hand)[covered][:, :3].max() < 1e-3, variant
        assert np.abs(gpu - wrong)[covered][:, :3].max() > 0.05, variant


def test_smooth_and_flat_normals(renderer):
    smooth = load_mesh(MODELS / "tilted_normals.obj", normals="smooth")
    unit = smooth.positions / np.linalg.norm(smooth.positions, axis=1, keepdims=True)
    assert np.min(np.sum(smooth.normals * unit, axis=1)) > 0.99  # an icosphere's computed normals
    flat = load_mesh(MODELS / "tilted_normals.obj", normals="flat")
    assert len(flat.positions) == 3 * len(flat.faces)
    corners = flat.positions[flat.faces]
    face_normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    face_normals /= np.linalg.norm(face_normals, axis=1, keepdims=True)
    np.testing.assert_allclose(flat.normals[flat.faces[:, 0]], face_normals, atol=1e-9)
    loaded, frame = renderer.resolve(flat, SMALL)
    for source in ("gpu", "raycast"):
        assert all(r.passed for r in run_check(renderer, loaded, frame, VARIANTS, visibility_source=source))
    # Faceted: within one triangle, Phong's interpolated normal is constant.
    vis = renderer.id_pass(loaded, frame)
    tri = vis.triangle[vis.covered]
    normals = flat.normals[flat.faces[tri, 0]]
    assert len(np.unique(np.round(normals, 9), axis=0)) == len(np.unique(tri))


def test_scene_key_and_flag_choose_the_normals(tmp_path, renderer):
    scene = scene_from_dict({"model": {"normals": "flat"}, "render": {"width": 16, "height": 16}})
    loaded, _ = renderer.resolve(MODELS / "sphere_low.obj", scene)
    assert loaded.normals_mode == "flat" and len(loaded.positions) == 3 * len(loaded.faces)
    out_file, out_flat = tmp_path / "file.npy", tmp_path / "flat.npy"
    assert main(["render", str(MODELS / "sphere_low.obj"), "--size", "16x16", "-o", str(out_file)]) == 0
    assert main(["render", str(MODELS / "sphere_low.obj"), "--size", "16x16", "--normals", "flat",
                 "-o", str(out_flat)]) == 0
    assert np.abs(np.load(out_file) - np.load(out_flat)).max() > 0.01


def test_several_materials_are_drawn_each_with_its_own(renderer):
    loaded = load_mesh(MODELS / "two_materials.obj")
    names = {loaded.materials[p.material].name for p in loaded.primitives}
    assert names == {"red", "blue"}
    blue = next(m for m in loaded.materials if m.name == "blue")
    np.testing.assert_array_equal(blue.specular, [0, 0, 0])  # illum 1: no highlight
    loaded, frame = renderer.resolve(loaded, SMALL)
    for source in ("gpu", "raycast"):
        assert all(r.passed for r in run_check(renderer, loaded, frame, VARIANTS, visibility_source=source))
    image = renderer.render_frame(loaded, frame, renderer.program("phong"))
    vis = renderer.id_pass(loaded, frame)
    primitive = loaded.face_primitive[vis.triangle[vis.covered]]
    colours = image[vis.covered][:, :3]
    for index, prim in enumerate(loaded.primitives):
        mine = colours[primitive == index]
        assert len(mine) > 20
        if loaded.materials[prim.material].name == "red":
            assert np.all(mine[:, 0] > mine[:, 2])
        else:
            assert np.all(mine[:, 2] > mine[:, 0])


def test_one_material_drawn_for_all_would_fail_the_check(renderer):
    loaded, frame = renderer.resolve(MODELS / "two_materials.obj", SMALL)
    vis = renderer.id_pass(loaded, frame)
    gpu = renderer.render_frame(loaded, frame, renderer.program("phong"))
    merged = resolve_frame(loaded, SMALL, 16)
    object.__setattr__(merged, "materials", (merged.materials[0],) * len(merged.materials))
    wrong = shade_visibility(loaded, merged, vis, "phong")
    assert np.abs(gpu - wrong)[vis.covered][:, :3].max() > 0.1


def test_scene_material_overrides_only_the_keys_it_gives(renderer):
    loaded = load_mesh(MODELS / "two_materials.obj")
    scene = scene_from_dict({"material": {"shininess": 5.0}})
    frame = resolve_frame(loaded, scene, 16)
    for file_material, material in zip(loaded.materials, frame.materials):
        assert material.shininess == 5.0
        np.testing.assert_array_equal(material.diffuse, file_material.diffuse)
        np.testing.assert_array_equal(material.specular, file_material.specular)


def test_node_transforms_place_each_primitive(renderer):
    loaded = load_mesh(MODELS / "scene.glb")
    scene = trimesh.load(MODELS / "scene.glb", process=False)
    for prim in loaded.primitives:
        node = prim.name.split("/")[0]
        np.testing.assert_allclose(prim.transform, scene.graph[node][0], atol=1e-12)
    assert any(np.linalg.det(p.transform[:3, :3]) < 0 for p in loaded.primitives)  # the mirrored node
    loaded, frame = renderer.resolve(loaded, Scene(width=64, height=48))
    for source in ("gpu", "raycast"):
        results = run_check(renderer, loaded, frame, VARIANTS, visibility_source=source)
        assert all(r.passed for r in results), [(r.variant, r.metrics) for r in results]
    vis = renderer.id_pass(loaded, frame)
    drawn = set(np.unique(loaded.face_primitive[vis.triangle[vis.covered]]))
    assert drawn == set(range(len(loaded.primitives)))


def test_vertex_colours_are_drawn(renderer):
    loaded = load_mesh(MODELS / "colored.ply")
    raw = trimesh.load(MODELS / "colored.ply", process=False).visual.vertex_colors[:, :3] / 255.0
    np.testing.assert_allclose(loaded.colors, np.where(raw <= 0.04045, raw / 12.92, ((raw + 0.055) / 1.055) ** 2.4))
    loaded, frame = renderer.resolve(loaded, SMALL)
    for source in ("gpu", "raycast"):
        assert all(r.passed for r in run_check(renderer, loaded, frame, VARIANTS, visibility_source=source))
    plain = as_loaded(trimesh.Trimesh(loaded.positions, loaded.faces, vertex_normals=loaded.normals, process=False))
    vis = renderer.id_pass(loaded, frame)
    gpu = renderer.render_frame(loaded, frame, renderer.program("phong", features=loaded.features(0)))
    without = shade_visibility(plain, resolve_frame(plain, SMALL, 16), vis, "phong")
    assert np.abs(gpu - without)[vis.covered][:, :3].max() > 0.1


def test_up_axis_turns_a_z_up_model(tmp_path, renderer):
    tall = trimesh.creation.box(extents=(0.2, 0.2, 2.0))  # tall along z, as CAD and STL files are
    stl = tmp_path / "tall.stl"
    tall.export(stl)
    obj = tmp_path / "tall.obj"
    tall.export(obj)
    auto_stl = resolve_frame(load_mesh(stl), Scene(), 16)
    np.testing.assert_array_equal(auto_stl.model, Z_UP)  # STL: Z-up by custom
    auto_obj = resolve_frame(load_mesh(obj), Scene(), 16)
    np.testing.assert_array_equal(auto_obj.model, np.eye(4))
    turned = resolve_frame(load_mesh(obj), scene_from_dict({"model": {"up": "z"}}), 16)
    np.testing.assert_array_equal(turned.model, Z_UP)
    top = turned.model[:3, :3] @ np.array([0.0, 0.0, 1.0])
    np.testing.assert_array_equal(top, [0.0, 1.0, 0.0])
    # Drawn upright: the turned box covers more rows than columns.
    for up, taller in (("z", True), ("y", False)):
        out = tmp_path / f"{up}.npy"
        assert main(["render", str(obj), "--up", up, "--size", "32x32", "-o", str(out)]) == 0
        alpha = np.load(out)[..., 3] > 0
        rows, cols = np.count_nonzero(alpha.any(axis=1)), np.count_nonzero(alpha.any(axis=0))
        assert (rows > cols) == taller, (up, rows, cols)


def test_a_thousand_primitives(renderer):
    boxes = trimesh.Scene()
    for i in range(1000):
        box = trimesh.creation.box(extents=(0.08, 0.08, 0.08))
        box.visual = trimesh.visual.TextureVisuals(material=trimesh.visual.material.PBRMaterial(
            baseColorFactor=[(i * 37) % 256, (i * 91) % 256, 200, 255], metallicFactor=0.0, roughnessFactor=0.6))
        pose = np.eye(4)
        pose[:3, 3] = [(i % 10) * 0.1, ((i // 10) % 10) * 0.1, (i // 100) * 0.1]
        boxes.add_geometry(box, node_name=f"box{i}", transform=pose)
    loaded = as_loaded(boxes)
    assert len(loaded.primitives) == 1000 and len(loaded.materials) == 1000
    loaded, frame = renderer.resolve(loaded, Scene(width=40, height=40))
    results = run_check(renderer, loaded, frame, ["phong"], visibility_source="gpu")
    assert results[0].passed, results[0].metrics


def test_gltf_roughness_maps_to_shininess():
    assert pbr_shininess(1.0) == 1.0  # 2/1 - 2 = 0, held to the floor
    assert pbr_shininess(0.5) == pytest.approx(2 / 0.0625 - 2)
    assert pbr_shininess(0.0) == 2048.0
    loaded = load_mesh(MODELS / "scene.glb")
    box = next(m for m in loaded.materials if m.name == "box_paint")
    np.testing.assert_allclose(box.diffuse, np.array([204, 76, 26]) / 255)
    np.testing.assert_allclose(box.ambient, box.diffuse)
    np.testing.assert_allclose(box.specular, [0.04, 0.04, 0.04])
    assert box.shininess == pytest.approx(30.0)


def test_shininess_zero_with_a_highlight_is_named(tmp_path, capsys):
    (tmp_path / "m.mtl").write_text("newmtl shiny\nKd 0.5 0.5 0.5\nKs 1 1 1\nNs 0\nillum 2\n")
    (tmp_path / "q.obj").write_text("mtllib m.mtl\nusemtl shiny\n" + (MODELS / "quad.obj").read_text())
    assert main(["render", str(tmp_path / "q.obj"), "--size", "8x8", "-o", str(tmp_path / "q.png")]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "q.obj" in err and "'shiny' has shininess 0" in err and "Ns" in err


@pytest.mark.parametrize("model,message", [
    ("lines_only.glb", "no triangle primitives"),
    ("bad_texture.obj", "not_an_image.png: texture is not an image"),
])
def test_bad_model_files_are_one_line_exit_2(tmp_path, capsys, model, message):
    out = tmp_path / "out.png"
    assert main(["render", str(MODELS / model), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


def test_missing_texture_warns_and_draws_the_plain_colour(tmp_path, capsys, renderer):
    out = tmp_path / "out.npy"
    assert main(["render", str(MODELS / "empty_texture.obj"), "--size", "8x8", "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "texture 'missing.png' not found" in err
    loaded = load_mesh(MODELS / "empty_texture.obj")
    assert loaded.materials[0].diffuse_map is None and loaded.features(0).diffuse_map is False


def test_nan_colours_are_refused(tmp_path):
    mesh = trimesh.creation.icosphere(subdivisions=1)
    colours = np.ones((len(mesh.vertices), 3))
    colours[3] = np.nan
    prim = Primitive(name="mesh", vertex_start=0, vertex_stop=len(mesh.vertices), face_start=0,
                     face_stop=len(mesh.faces), material=0, transform=np.eye(4), colors=True)
    from phongpack.model.meshes import check_arrays
    from phongpack.errors import MeshError

    with pytest.raises(MeshError, match="vertex colours: 1 are NaN"):
        check_arrays(LoadedMesh(positions=np.asarray(mesh.vertices), normals=np.asarray(mesh.vertex_normals),
                                faces=np.asarray(mesh.faces), texcoords=np.zeros((len(mesh.vertices), 2)),
                                colors=colours, primitives=(prim,), materials=(Material(),)))


def test_specular_and_emission_maps_from_the_mtl(tmp_path, renderer):
    import shutil

    shutil.copy(MODELS / "checker map.png", tmp_path / "checker map.png")
    shutil.copy(MODELS / "checker.obj", tmp_path / "checker.obj")
    (tmp_path / "checker.mtl").write_text(
        "newmtl checker\nKa 0.2 0.2 0.2\nKd 0.9 0.9 0.9\nKs 0.6 0.6 0.6\nNs 12\nKe 0.3 0.2 0.1\nillum 2\n"
        "map_Ks checker map.png\nmap_Ke checker map.png\n")
    loaded = load_mesh(tmp_path / "checker.obj")
    material = loaded.materials[0]
    assert material.diffuse_map is None
    assert material.specular_map is not None and material.emission_map is not None
    features = loaded.features(0)
    assert features.specular_map and features.emission_map and not features.diffuse_map
    loaded, frame = renderer.resolve(loaded, SMALL)
    for source in ("gpu", "raycast"):
        results = run_check(renderer, loaded, frame, VARIANTS, visibility_source=source)
        assert all(r.passed for r in results), [(r.variant, r.gated_max_abs) for r in results]
    # The maps change the picture: without them the highlight and the glow are uniform.
    vis = renderer.id_pass(loaded, frame)
    from dataclasses import replace

    bare = (replace(material, specular_map=None, emission_map=None),)
    plain, plain_frame = replace(loaded, materials=bare), replace(frame, materials=bare)
    gpu = renderer.render_frame(loaded, frame, renderer.program("phong", features=features))
    assert np.abs(gpu - shade_visibility(plain, plain_frame, vis, "phong"))[vis.covered][:, :3].max() > 0.05


def test_a_texture_that_cannot_be_read_is_one_line(tmp_path, capsys):
    (tmp_path / "m.mtl").write_text("newmtl paper\nKd 0.8 0.8 0.8\nmap_Kd folder.png\n")
    (tmp_path / "folder.png").mkdir()
    (tmp_path / "q.obj").write_text("mtllib m.mtl\nusemtl paper\nvt 0 0\nvt 1 0\nvt 1 1\n"
                                    "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1/1 2/2 3/3\n")
    assert main(["render", str(tmp_path / "q.obj"), "-o", str(tmp_path / "q.png")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "folder.png: cannot read" in err
    assert not (tmp_path / "q.png").exists()


def test_regress_and_check_a_suite_of_textured_models(tmp_path, capsys):
    cases = tmp_path / "cases.toml"
    cases.write_text(
        "[defaults]\nsize = \"48x40\"\n"
        + "".join(f"[[cases]]\nname = \"{m.split('.')[0]}-{v}\"\nmodel = \"{MODELS / m}\"\nshading = \"{v}\"\n"
                  for m in ("scene.glb", "checker.obj", "colored.ply") for v in ("gouraud", "blinn-phong")))
    assert main(["regress", str(cases), "--update"]) == 0
    assert main(["regress", str(cases)]) == 0
    assert main(["check", str(cases)]) == 0
    out = capsys.readouterr().out
    assert out.count("pass") >= 12


@pytest.mark.parametrize("key", ["map_Kd", "map_Ks", "map_Ke"])
def test_each_map_that_is_not_an_image_is_one_line(tmp_path, capsys, key):
    (tmp_path / "notes.png").write_text("not an image")
    (tmp_path / "m.mtl").write_text(f"newmtl paper\nKd 0.8 0.8 0.8\n{key} notes.png\n")
    (tmp_path / "q.obj").write_text("mtllib m.mtl\nusemtl paper\nvt 0 0\nvt 1 0\nvt 1 1\n"
                                    "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1/1 2/2 3/3\n")
    assert main(["render", str(tmp_path / "q.obj"), "-o", str(tmp_path / "q.png")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "notes.png: texture is not an image" in err


def test_your_files_without_the_map_option_get_a_note_and_fail_the_check(tmp_path, capsys):
    from phongpack.resources import glsl_dir

    dist = glsl_dir() / "dist" / "330"
    args = ["check", str(MODELS / "checker.obj"), "--size", "32x32", "--visibility", "gpu",
            "--vertex", str(dist / "phong.vert"), "--fragment", str(dist / "phong.frag")]
    assert main(args) == 1  # the copy draws no texture; the oracle draws the file's
    out = capsys.readouterr().out
    assert "reads no u_diffuse_map" in out and "PP_DIFFUSE_MAP" in out
    for stage in ("vert", "frag"):  # turn the option on in both files, as docs/shaders.md says
        text = (dist / f"phong.{stage}").read_text()
        text = text.replace("// #define PP_DIFFUSE_MAP 1", "#define PP_DIFFUSE_MAP 1", 1)
        (tmp_path / f"phong.{stage}").write_text(text)
    args[-3], args[-1] = str(tmp_path / "phong.vert"), str(tmp_path / "phong.frag")
    assert main(args) == 0
    assert "reads no" not in capsys.readouterr().out


def test_your_files_without_the_reflection_option_get_a_note_and_fail_the_check(tmp_path, capsys):
    # A scene's reflectivity is not in the model file, so only the resolved frame can tell.
    from phongpack.resources import glsl_dir

    dist = glsl_dir() / "dist" / "330"
    (tmp_path / "shiny.toml").write_text('[environment]\nprocedural = "sky"\nsize = 8\n'
                                         "[material]\nreflectivity = 0.5\n")
    args = ["check", str(MODELS / "sphere_low.obj"), "--size", "32x32", "--visibility", "gpu",
            "--scene", str(tmp_path / "shiny.toml"),
            "--vertex", str(dist / "phong.vert"), "--fragment", str(dist / "phong.frag")]
    assert main(args) == 1  # the copy draws no mirror; the oracle mixes half of one in
    out = capsys.readouterr().out
    assert "reads no u_material_reflectivity" in out and "turn on PP_REFLECTION" in out
    for stage in ("vert", "frag"):  # turn the option on in both files, as docs/shaders.md says
        text = (dist / f"phong.{stage}").read_text()
        text = text.replace("// #define PP_REFLECTION 1", "#define PP_REFLECTION 1", 1)
        (tmp_path / f"phong.{stage}").write_text(text)
    args[-3], args[-1] = str(tmp_path / "phong.vert"), str(tmp_path / "phong.frag")
    assert main(args) == 0
    assert "reads no" not in capsys.readouterr().out
    # gouraud ignores reflectivity (docs/equation.md): its files draw the oracle's colour, no note.
    args[-3], args[-1] = str(dist / "gouraud.vert"), str(dist / "gouraud.frag")
    assert main(args) == 0
    assert "reads no" not in capsys.readouterr().out


def test_no_feature_note_for_the_folder_variants_of_a_mixed_model(capsys):
    assert main(["check", str(MODELS / "scene.glb"), "--size", "24x24", "--visibility", "gpu"]) == 0
    assert "reads no" not in capsys.readouterr().out


def test_a_baseline_names_a_changed_camera(tmp_path, capsys):
    scene = tmp_path / "scene.toml"
    scene.write_text("[camera]\neye = [0.0, 0.5, 3.0]\n")
    cases = tmp_path / "cases.toml"
    cases.write_text(f"[[cases]]\nname = \"torus\"\nmodel = \"{MODELS / 'torus.obj'}\"\nscene = \"scene.toml\"\n"
                     "size = \"32x24\"\n")
    assert main(["regress", str(cases), "--update"]) == 0
    capsys.readouterr()
    scene.write_text("[camera]\neye = [0.3, 0.5, 3.0]\n")
    assert main(["regress", str(cases)]) == 1
    out = capsys.readouterr().out
    assert "camera changed since the baseline" in out and "[0.0, 0.5, 3.0] -> [0.3, 0.5, 3.0]" in out


def test_gltf_with_external_buffers_and_a_texture_beside_the_folder(tmp_path, renderer):
    files = trimesh.creation.box().export(file_type="gltf")  # model.gltf + .bin buffers
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    loaded = load_mesh(tmp_path / "model.gltf")
    assert len(loaded.faces) == 12 and loaded.warnings == ()
    import shutil

    (tmp_path / "obj").mkdir()
    (tmp_path / "tex").mkdir()
    shutil.copy(MODELS / "checker.obj", tmp_path / "obj" / "checker.obj")
    shutil.copy(MODELS / "checker map.png", tmp_path / "tex" / "checker map.png")
    mtl = (MODELS / "checker.mtl").read_text().replace("map_Kd checker map.png", "map_Kd ../tex/checker map.png")
    (tmp_path / "obj" / "checker.mtl").write_text(mtl)
    beside = load_mesh(tmp_path / "obj" / "checker.obj")
    assert beside.materials[0].diffuse_map is not None
    np.testing.assert_array_equal(beside.materials[0].diffuse_map.pixels,
                                  load_mesh(MODELS / "checker.obj").materials[0].diffuse_map.pixels)


def test_duplicated_faces_with_opposite_windings_pass_raycast(renderer):
    # Scans repeat faces with the winding reversed; with flat normals the twins' colours differ
    # and float rounding of their interpolated depths picks one per pixel on the GPU.
    from phongpack.reference.visibility import coincident_twins, raycast_visibility
    from phongpack.verify.check import check_variant

    sphere = trimesh.creation.icosphere(subdivisions=2)
    faces = np.concatenate([sphere.faces, sphere.faces[:, ::-1]])
    doubled = as_loaded(trimesh.Trimesh(sphere.vertices, faces, process=False), normals="flat")
    loaded, frame = renderer.resolve(doubled, Scene(width=96, height=96))
    vis = raycast_visibility(loaded, frame)
    twins = coincident_twins(loaded, frame, vis)
    assert len(twins) == 1 and np.array_equal(twins[0].covered, vis.covered)
    for variant in VARIANTS:
        with_twins = check_variant(renderer, loaded, frame, variant, None, "raycast", vis=vis)
        without = check_variant(renderer, loaded, frame, variant, None, "raycast", vis=vis, admit=("edges",))
        assert with_twins.passed, (variant, with_twins.gated_max_abs)
        assert without.gated_max_abs > 0.1, variant


def test_a_loaded_mesh_is_read_only_and_a_new_one_is_drawn_anew(renderer):
    from dataclasses import replace

    loaded, frame = renderer.resolve(MODELS / "tilted_normals.obj", SMALL)
    with pytest.raises(ValueError):
        loaded.normals[0, 0] = 1.0
    first = renderer.render_frame(loaded, frame, renderer.program("phong"))
    smooth = replace(loaded, normals=load_mesh(MODELS / "tilted_normals.obj", normals="smooth").normals)
    second = renderer.render_frame(smooth, frame, renderer.program("phong"))
    vis = renderer.id_pass(smooth, frame)
    assert np.abs(second - shade_visibility(smooth, frame, vis, "phong"))[vis.covered][:, :3].max() < 1e-3
    assert np.abs(first - second).max() > 0.05


def test_a_mesh_frozen_in_part_is_frozen_whole_and_checked(renderer):
    # A LoadedMesh built by hand with read-only positions but writable faces: the first render
    # freezes every array, so a bad index can never slip past the check made once.
    from dataclasses import replace

    from phongpack.errors import MeshError

    loaded = load_mesh(MODELS / "cube.obj")
    faces = np.array(loaded.faces)  # writable copy
    mesh = replace(loaded, faces=faces)
    assert not mesh.positions.flags.writeable and faces.flags.writeable
    renderer.render(mesh, SMALL, "phong")
    assert not faces.flags.writeable
    with pytest.raises(ValueError):
        faces[0, 0] = 10 ** 6
    bad = replace(loaded, faces=np.where(faces == 0, 10 ** 6, faces))
    with pytest.raises(MeshError, match="faces"):
        renderer.render(bad, SMALL, "phong")


def test_every_new_texture_object_is_uploaded(renderer):
    from dataclasses import replace

    from phongpack.model.textures import Texture

    loaded, frame = renderer.resolve(MODELS / "checker.obj", Scene(width=24, height=24))
    vis = renderer.id_pass(loaded, frame)
    rng = np.random.default_rng(7)
    for _ in range(12):  # fresh Textures, the old ones collected: their ids come back
        texture = Texture(pixels=rng.integers(0, 256, (4, 4, 4), dtype=np.uint8))
        materials = (replace(loaded.materials[0], diffuse_map=texture),)
        model, now = replace(loaded, materials=materials), replace(frame, materials=materials)
        gpu = renderer.render_frame(model, now, renderer.program("phong", features=model.features(0)))
        details = __import__("phongpack.reference.oracle", fromlist=["x"]).shade_details(model, now, vis, "phong")
        err = np.abs(gpu - details.image)[..., :3].max(axis=-1) - details.slack
        assert err[vis.covered].max() < 1e-4


def test_in_memory_models_change_normals_once(renderer):
    sphere = trimesh.creation.icosphere(subdivisions=1)
    loaded = as_loaded(sphere)
    flat = as_loaded(loaded, "flat")
    assert flat is as_loaded(loaded, "flat") and len(flat.positions) == 3 * len(flat.faces)
    smooth = as_loaded(flat, "smooth")
    assert smooth.normals_mode == "smooth"
    from phongpack.errors import MeshError

    with pytest.raises(MeshError, match="'file' needs the model file"):
        as_loaded(flat, "file")


def test_one_shiny_material_does_not_loosen_the_gate_of_the_others(tmp_path, renderer):
    from phongpack.resources import glsl_dir
    from phongpack.verify.check import SLACK_PIXELS, check_variant

    dist = glsl_dir() / "dist" / ("300es" if renderer.api == "gles" else "330")  # the copy this API compiles
    frag = (dist / "phong.frag").read_text()
    assert frag.count("o_color = vec4(result, 1.0);") == 1
    frag = frag.replace("o_color = vec4(result, 1.0);", "o_color = vec4(result + vec3(4e-4), 1.0);")
    (tmp_path / "phong.frag").write_text(frag)
    (tmp_path / "phong.vert").write_text((dist / "phong.vert").read_text())
    from phongpack.model.program import files_spec

    spec = files_spec(tmp_path / "phong.vert", tmp_path / "phong.frag", shading="phong")
    two = trimesh.Scene()
    for i, roughness in enumerate((0.0, 0.9)):  # shininess 2048 and about 3
        box = trimesh.creation.box(extents=(0.5, 0.5, 0.5))
        box.visual = trimesh.visual.TextureVisuals(material=trimesh.visual.material.PBRMaterial(
            baseColorFactor=[200, 120, 80, 255], metallicFactor=0.0, roughnessFactor=roughness))
        pose = np.eye(4)
        pose[0, 3] = 0.7 * i
        two.add_geometry(box, node_name=f"box{i}", transform=pose)
    loaded, frame = renderer.resolve(as_loaded(two), Scene(width=48, height=48))
    assert sorted(m.shininess for m in frame.materials) == [pytest.approx(2 / 0.9**4 - 2), 2048.0]
    result = check_variant(renderer, loaded, frame, "phong", None, "gpu", spec=spec)
    assert result.max_abs_gate == pytest.approx(2.5e-4 + 2e-7 * 2048)  # the loosest, reported
    assert 4e-4 < result.gated_max_abs < result.max_abs_gate  # under the shiny gate everywhere...
    assert not result.passed and result.over_max_abs_pixels > SLACK_PIXELS  # ...over the dull one's


def test_world_is_matrix_then_up_then_node():
    loaded = load_mesh(MODELS / "scene.glb")
    matrix = np.array([[0.0, 0.0, 2.0, 1.0], [0.0, 1.0, 0.0, -2.0], [-1.0, 0.0, 0.0, 0.5], [0, 0, 0, 1]])
    scene = scene_from_dict({"model": {"up": "z", "matrix": matrix.tolist()}})
    frame = resolve_frame(loaded, scene, 16)
    for i, prim in enumerate(loaded.primitives):
        np.testing.assert_allclose(frame.primitive_model(i), matrix @ Z_UP @ prim.transform, atol=1e-12)


def test_gltf_vertex_colours_are_linear_and_metals_have_no_diffuse():
    loaded = load_mesh(MODELS / "scene.glb")
    raw = trimesh.load(MODELS / "scene.glb", process=False).geometry["colors_mesh"].visual.vertex_colors
    index = next(i for i, p in enumerate(loaded.primitives) if p.colors)
    prim = loaded.primitives[index]
    np.testing.assert_allclose(loaded.colors[prim.vertex_start:prim.vertex_stop], raw[:, :3] / 255.0)
    from phongpack.model.meshes import pbr_material

    metal = pbr_material(trimesh.visual.material.PBRMaterial(baseColorFactor=[255, 128, 0, 255], metallicFactor=1.0,
                                                             roughnessFactor=0.5), "m")
    np.testing.assert_allclose(metal.diffuse, 0.0)
    np.testing.assert_allclose(metal.specular, [1.0, 128 / 255, 0.0])
    half = pbr_material(trimesh.visual.material.PBRMaterial(baseColorFactor=[255, 255, 255, 255], metallicFactor=0.5,
                                                            roughnessFactor=0.5), "m")
    np.testing.assert_allclose(half.diffuse, 0.5)
    np.testing.assert_allclose(half.specular, 0.04 * 0.5 + 0.5)


def test_a_shader_off_by_one_percent_on_the_texture_fails(tmp_path, renderer):
    # The decode allowance is measured, not generous: 1% more texture colour must not pass.
    from phongpack.resources import glsl_dir

    dist = glsl_dir() / "dist" / ("300es" if renderer.api == "gles" else "330")  # the copy this API compiles
    for stage in ("vert", "frag"):
        text = (dist / f"phong.{stage}").read_text().replace("// #define PP_DIFFUSE_MAP 1", "#define PP_DIFFUSE_MAP 1", 1)
        if stage == "frag":
            text = text.replace("texture(u_diffuse_map, v_texcoord).rgb)", "1.01 * texture(u_diffuse_map, v_texcoord).rgb)")
        (tmp_path / f"phong.{stage}").write_text(text)
    args = ["check", str(MODELS / "checker.obj"), "--size", "64x64", "--visibility", "gpu", "--api", renderer.api,
            "--vertex", str(tmp_path / "phong.vert"), "--fragment", str(tmp_path / "phong.frag")]
    assert "1.01 * texture" in (tmp_path / "phong.frag").read_text()
    assert main(args) == 1
    # The unedited copy with the map option on passes: the 1% is what fails.
    for stage in ("vert", "frag"):
        text = (dist / f"phong.{stage}").read_text().replace("// #define PP_DIFFUSE_MAP 1", "#define PP_DIFFUSE_MAP 1", 1)
        (tmp_path / f"phong.{stage}").write_text(text)
    assert main(args) == 0


def test_smooth_normals_weld_texture_seams():
    loaded = load_mesh(MODELS / "checker.obj", normals="smooth")
    _, inverse, counts = np.unique(loaded.positions, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    seam = counts[inverse] > 1
    assert seam.sum() > 20  # the torus's u and v seams split vertices for their texture coordinates
    for group in np.unique(inverse[seam]):
        members = np.flatnonzero(inverse == group)
        np.testing.assert_allclose(loaded.normals[members], loaded.normals[members[0]][None].repeat(len(members), 0))


def test_boundary_pixels_see_both_directions():
    from phongpack.verify.check import boundary_pixels

    rows = np.zeros((4, 5), dtype=np.int64)
    rows[2:] = 1  # a horizontal boundary between rows 1 and 2
    np.testing.assert_array_equal(np.flatnonzero(boundary_pixels(rows).any(axis=1)), [1, 2])
    np.testing.assert_array_equal(boundary_pixels(rows).all(axis=1), [False, True, True, False])
    cols = rows.T.copy()
    np.testing.assert_array_equal(boundary_pixels(cols).all(axis=0), [False, True, True, False])


@pytest.mark.parametrize("illum,highlight", [("0", 0.0), ("1", 0.0), ("2", 0.6)])
def test_mtl_illum_0_and_1_mean_no_highlight(tmp_path, illum, highlight):
    (tmp_path / "m.mtl").write_text(f"newmtl m\nKd 0.5 0.5 0.5\nKs 0.6 0.6 0.6\nNs 10\nillum {illum}\n")
    (tmp_path / "q.obj").write_text("mtllib m.mtl\nusemtl m\n" + (MODELS / "quad.obj").read_text())
    np.testing.assert_allclose(load_mesh(tmp_path / "q.obj").materials[0].specular, highlight)


def test_regress_and_check_of_a_cases_file_print_load_warnings(tmp_path, capsys):
    cases = tmp_path / "cases.toml"
    cases.write_text(f"[[cases]]\nname = \"paper\"\nmodel = \"{MODELS / 'empty_texture.obj'}\"\nsize = \"16x16\"\n")
    assert main(["regress", str(cases), "--update"]) == 0
    assert main(["check", str(cases)]) == 0
    err = capsys.readouterr().err
    assert err.count("texture 'missing.png' not found") == 2
    assert "phongpack regress: warning:" in err and "phongpack check: warning:" in err


def test_map_options_zero_scale_nodes_and_wide_images(tmp_path, renderer):
    from PIL import Image

    import shutil

    shutil.copy(MODELS / "checker map.png", tmp_path / "checker map.png")
    shutil.copy(MODELS / "checker.obj", tmp_path / "checker.obj")
    mtl = (MODELS / "checker.mtl").read_text().replace("map_Kd checker map.png", "map_Kd -s 1 1 1 -clamp off checker map.png")
    (tmp_path / "checker.mtl").write_text(mtl)
    with_options = load_mesh(tmp_path / "checker.obj")
    assert with_options.warnings == () and with_options.materials[0].diffuse_map is not None
    # A 16-bit greyscale map keeps its levels (8-bit conversion, not clipping).
    ramp = (np.arange(16, dtype=np.uint16)[None, :].repeat(4, 0) * 4369)  # 0 .. 65535
    Image.fromarray(ramp).save(tmp_path / "checker map.png")
    wide = load_mesh(tmp_path / "checker.obj").materials[0].diffuse_map.pixels
    np.testing.assert_array_equal(wide[0, :, 0], np.rint(np.arange(16) * 17).astype(np.uint8))
    # A glTF node scaled to nothing hides its part; the rest is drawn.
    parts = trimesh.Scene()
    parts.add_geometry(trimesh.creation.box(), node_name="shown")
    parts.add_geometry(trimesh.creation.icosphere(), node_name="hidden", transform=np.diag([0.0, 0.0, 0.0, 1.0]))
    parts.export(tmp_path / "parts.glb")
    loaded = load_mesh(tmp_path / "parts.glb")
    assert len(loaded.primitives) == 1 and len(loaded.faces) == 12
    loaded, frame = renderer.resolve(loaded, SMALL)
    assert all(r.passed for r in run_check(renderer, loaded, frame, ["phong"], visibility_source="gpu"))
