"""The bundled models: checked-in files equal a fresh generation, and trimesh reads what they carry.

The second half pins what ``trimesh.load(path, process=False)`` gives for each asset (file normals
kept, vertex order, materials, textures, uv, vertex colours, the glTF node graph), since the mesh
loader is written against exactly that.
"""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest
import trimesh
from PIL import Image

from conftest import MODELS

_spec = importlib.util.spec_from_file_location("make_models", MODELS / "make_models.py")
make_models = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(make_models)


def test_checked_in_models_equal_a_fresh_generation(tmp_path):
    make_models.main(tmp_path)
    generated = sorted(p.name for p in tmp_path.iterdir())
    assert generated == sorted(make_models.assets())  # no temporary file left behind
    checked_in = sorted(p.name for p in MODELS.iterdir() if p.name != "make_models.py" and p.name != "__pycache__")
    assert checked_in == generated
    for name in generated:
        assert (MODELS / name).read_bytes() == (tmp_path / name).read_bytes(), f"{name}: rerun models/make_models.py"


def test_generation_is_deterministic_and_small():
    first, second = make_models.assets(), make_models.assets()
    assert first == second
    added = sum(len(data) for name, data in first.items() if name not in make_models.build())
    assert added < 400_000


def test_write_is_atomic_and_leaves_nothing_on_failure(tmp_path, monkeypatch):
    target = tmp_path / "a.bin"
    target.write_bytes(b"old")

    def fail(*args):
        raise OSError("disk full")

    monkeypatch.setattr(make_models.os, "replace", fail)
    with pytest.raises(OSError):
        make_models.write_atomic(target, b"new")
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["a.bin"]


def stored_normals(name: str) -> dict[str, bool]:
    """Per geometry, whether trimesh's loader read vertex normals from the file (read_model)."""
    from phongpack.model.meshes import read_model

    return read_model(MODELS / name, None)[1]


def load_one(name: str) -> trimesh.Trimesh:
    """The file's only triangle mesh: the Trimesh itself, or a Scene's single geometry."""
    loaded = trimesh.load(MODELS / name, process=False)
    if isinstance(loaded, trimesh.Scene):
        assert len(loaded.geometry) == 1
        loaded = next(iter(loaded.geometry.values()))
    assert isinstance(loaded, trimesh.Trimesh)
    return loaded


@pytest.mark.parametrize("name", ["tilted_normals.obj", "tilted_normals.ply", "tilted_normals.glb"])
def test_tilted_file_normals_are_kept_in_order(name):
    pos, nrm, faces = make_models.tilted_normals()
    mesh = load_one(name)
    assert list(stored_normals(name).values()) == [True]  # the file's normals, not recomputed ones
    np.testing.assert_allclose(mesh.vertices, pos, atol=1e-6)
    np.testing.assert_array_equal(mesh.faces, faces)
    np.testing.assert_allclose(mesh.vertex_normals, nrm, atol=1e-6)
    # The file normals are the radial ones turned 25 degrees about (1, 1, 0): up to 25 degrees
    # away from the normals the geometry implies (less near the axis, which they turn about).
    angle = np.degrees(np.arccos(np.clip(np.sum(nrm * pos, axis=1), -1, 1)))
    assert angle.max() == pytest.approx(25, abs=0.5) and np.median(angle) > 15


def test_checker_torus_texture_and_material():
    mesh = load_one("checker.obj")
    assert isinstance(mesh.visual, trimesh.visual.TextureVisuals)
    material = mesh.visual.material
    assert material.image is not None and material.image.size == (64, 64) and material.image.mode == "RGB"
    assert material.image.info["file_path"] == "checker map.png"
    texels = np.asarray(material.image).astype(int)
    np.testing.assert_array_equal(texels, make_models.checker_image())
    assert np.abs(texels[0, 0] - texels[0, 8]).sum() > 200  # two clearly different colours
    assert len(np.unique(texels[:8, :8].reshape(-1, 3), axis=0)) > 5  # a gradient inside each square
    uv = mesh.visual.uv
    assert uv.shape == (325, 2)
    np.testing.assert_allclose([uv.min(axis=0), uv.max(axis=0)], [[0, 0], [2, 1]])
    np.testing.assert_allclose(material.kwargs["ka"], [0.2] * 3)
    np.testing.assert_allclose(material.kwargs["kd"], [0.9] * 3)
    np.testing.assert_allclose(material.kwargs["ks"], [0.3] * 3)
    assert material.kwargs["ns"] == 40.0 and material.kwargs["illum"] == ["2"]
    assert stored_normals("checker.obj") == {"mesh": True}


def test_seam_torus_is_the_torus_with_duplicated_seams():
    pos, nrm, uv, faces = make_models.seam_torus()
    ref_pos, ref_nrm, _ = make_models.torus(n_ring=24, n_tube=12)
    assert {tuple(np.round(p, 9)) for p in pos} == {tuple(np.round(p, 9)) for p in ref_pos}
    # Counter-clockwise seen from outside: each face's normal agrees with its vertices' normals.
    tri = pos[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert (np.sum(cross * nrm[faces].mean(axis=1), axis=1) > 0).all()


def test_two_materials_split_into_two_geometries():
    scene = trimesh.load(MODELS / "two_materials.obj", process=False)
    assert isinstance(scene, trimesh.Scene)
    assert sorted(scene.geometry) == ["blue", "red"]
    red, blue = scene.geometry["red"], scene.geometry["blue"]
    assert red.vertices[:, 0].max() < 0 < blue.vertices[:, 0].min()
    assert len(red.faces) == len(blue.faces) == 12
    assert red.visual.material.kwargs == {"kd": [0.8, 0.1, 0.1], "ks": [0.5, 0.5, 0.5], "ns": 20.0, "illum": ["2"]}
    assert blue.visual.material.kwargs == {"kd": [0.1, 0.2, 0.8], "ks": [0.0, 0.0, 0.0], "ns": 0.0, "illum": ["1"]}
    for node in ("red", "blue"):
        transform, geometry = scene.graph[node]
        assert geometry == node
        np.testing.assert_array_equal(transform, np.eye(4))


def test_colored_ply_vertex_colours_and_normals():
    pos, faces = make_models.icosphere(2)
    mesh = load_one("colored.ply")
    np.testing.assert_array_equal(mesh.faces, faces)
    np.testing.assert_allclose(mesh.vertex_normals, pos, atol=1e-6)
    assert mesh.visual.kind == "vertex"
    np.testing.assert_array_equal(mesh.visual.vertex_colors, make_models.colored_rgba(pos))
    assert np.ptp(mesh.visual.vertex_colors[:, :3].astype(int), axis=0).min() > 200  # varies over the sphere


def trs(translation=(0, 0, 0), axis=(1, 0, 0), degrees=0.0, scale=(1, 1, 1)) -> np.ndarray:
    """(4, 4) T R S, as glTF composes a node's translation, rotation and scale."""
    m = np.eye(4)
    m[:3, :3] = trimesh.transformations.rotation_matrix(math.radians(degrees), axis)[:3, :3] @ np.diag(scale)
    m[:3, 3] = translation
    return m


def test_scene_glb_graph_materials_and_attributes():
    scene = trimesh.load(MODELS / "scene.glb", process=False)
    assert isinstance(scene, trimesh.Scene)
    root = trs((0, 0.5, 0), (0, 1, 0), 30)
    sphere = root @ trs((1.5, 0, 0), (1, 0, 0), -20)
    expected = {
        "box": ("box_mesh", root @ trs((-1.5, 0, 0), scale=(1.5, 0.5, 1))),
        "textured_sphere": ("sphere_mesh", sphere),
        "emissive_tile": ("tile_mesh", sphere @ trs((0, 0, 1.2), scale=(0.8, 0.8, 0.8))),
        "mirrored_colors": ("colors_mesh", root @ make_models.MIRROR_MATRIX),
    }
    assert sorted(scene.graph.nodes_geometry) == sorted(expected)
    for node, (geometry, world) in expected.items():
        got, name = scene.graph[node]
        assert name == geometry
        np.testing.assert_allclose(got, world, atol=1e-6)
    assert np.linalg.det(scene.graph["mirrored_colors"][0][:3, :3]) == pytest.approx(-1)

    box, sph, tile, colors = (scene.geometry[n] for n in ("box_mesh", "sphere_mesh", "tile_mesh", "colors_mesh"))
    assert stored_normals("scene.glb") == dict.fromkeys(("box_mesh", "sphere_mesh", "tile_mesh", "colors_mesh"), True)
    np.testing.assert_allclose(box.vertex_normals, make_models.cube()[1], atol=1e-6)
    paint = box.visual.material
    assert isinstance(paint, trimesh.visual.material.PBRMaterial) and paint.name == "box_paint"
    np.testing.assert_array_equal(paint.baseColorFactor, [204, 76, 26, 255])  # trimesh rounds factors to uint8
    assert (paint.metallicFactor, paint.roughnessFactor, paint.baseColorTexture) == (0.0, 0.5, None)

    s_pos, s_uv, s_faces = make_models.uv_sphere()
    np.testing.assert_array_equal(sph.faces, s_faces)
    np.testing.assert_allclose(sph.vertex_normals, s_pos, atol=1e-6)
    np.testing.assert_allclose(sph.visual.uv, np.column_stack([s_uv[:, 0], 1 - s_uv[:, 1]]), atol=1e-6)  # v flipped
    texture = sph.visual.material.baseColorTexture
    np.testing.assert_array_equal(np.asarray(texture), make_models.quadrant_image())
    assert sph.visual.material.baseColorFactor is None

    glow = tile.visual.material
    np.testing.assert_allclose(glow.emissiveFactor, [1.0, 0.5, 0.2])
    np.testing.assert_array_equal(np.asarray(glow.emissiveTexture), make_models.emissive_image())
    np.testing.assert_allclose(tile.visual.uv, make_models.quad_uv()[2], atol=1e-6)

    c_pos, _ = make_models.icosphere(1)
    assert colors.visual.kind == "vertex"
    expected_rgb = np.round(255 * (np.clip(c_pos, -1, 1) + 1) / 2)
    np.testing.assert_allclose(colors.visual.vertex_colors[:, :3], expected_rgb, atol=1)
    assert (colors.visual.vertex_colors[:, 3] == 255).all()


def test_uv_sphere_faces_point_outwards():
    pos, _, faces = make_models.uv_sphere()
    tri = pos[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert (np.sum(cross * tri.mean(axis=1), axis=1) > 1e-9).all()  # also: no degenerate pole triangle


def test_lines_only_glb_has_no_triangles():
    scene = trimesh.load(MODELS / "lines_only.glb", process=False)
    assert [type(g).__name__ for g in scene.geometry.values()] == ["Path3D"]


@pytest.mark.parametrize(("name", "image"), [("empty_texture.obj", "missing.png"), ("bad_texture.obj", "not_an_image.png")])
def test_unusable_textures_load_without_an_image(name, image):
    assert f"map_Kd {image}" in (MODELS / name).with_suffix(".mtl").read_text()
    if image == "missing.png":
        assert not (MODELS / image).exists()
    else:
        with pytest.raises(Image.UnidentifiedImageError):
            Image.open(MODELS / image)
    mesh = load_one(name)
    # trimesh only logs at debug level: the image is silently absent and map_Kd is not kept.
    assert mesh.visual.material.image is None
    assert "map_kd" not in mesh.visual.material.kwargs
    np.testing.assert_allclose(mesh.visual.uv, [[0, 0], [1, 0], [1, 1], [0, 1]])
