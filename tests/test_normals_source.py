"""Which normals "file" mode draws: a model file's stored ones (as its loader read them) or,
where it stored none, normals computed over vertices welded by position; a trimesh object
passed in, its own ``vertex_normals`` whether or not anyone read them before, kept in step with
in-place edits."""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh

from phongpack.model.meshes import _RecordingResolver, as_loaded, computed_normals, load_mesh, read_model
from phongpack.model.scene import Scene

from conftest import MODELS

SCENE = Scene(width=40, height=32)
EXTRA = Path(os.environ["PHONGPACK_EXTRA_MODELS"]) if os.environ.get("PHONGPACK_EXTRA_MODELS") else None
FILES = sorted(p for p in MODELS.iterdir() if p.suffix in (".obj", ".ply", ".glb", ".stl"))
if EXTRA is not None:
    FILES += sorted(p for p in EXTRA.iterdir() if p.suffix.lower() in (".obj", ".ply", ".glb", ".gltf", ".stl"))


def geometries(loaded):
    """name -> (vertices, faces) of a Trimesh or Scene, and its graph's transforms."""
    if isinstance(loaded, trimesh.Trimesh):
        return {"": (loaded.vertices, loaded.faces)}, ()
    graph = tuple((node, loaded.graph[node][1], loaded.graph[node][0].tobytes()) for node in loaded.graph.nodes_geometry)
    return {name: (getattr(g, "vertices", None), getattr(g, "faces", None)) for name, g in loaded.geometry.items()}, graph


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_read_model_gives_what_trimesh_load_gives(path):
    # read_model takes trimesh's loader's own output (to learn which normals it read) and
    # builds the result trimesh.load builds: a change in trimesh that parts the two fails here.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        expected = trimesh.load(str(path), process=False, resolver=_RecordingResolver(str(path)))
        got, stored = read_model(path, _RecordingResolver(str(path)))
    assert type(got) is type(expected)
    (want, want_graph), (have, have_graph) = geometries(expected), geometries(got)
    assert want.keys() == have.keys() and want_graph == have_graph
    for name, (vertices, faces) in want.items():
        assert np.array_equal(have[name][0], vertices) and np.array_equal(have[name][1], faces), name
    assert set(stored) <= set(want) | {"mesh"}


def seam_obj(folder: Path, normals: bool) -> Path:
    """A quad strip folded at 90 degrees whose fold is split into two vertices per position (as a
    texture seam splits an OBJ), with or without vn lines."""
    v = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (1, 0, 0), (1, 1, 0), (1, 1, -1), (1, 0, -1)]
    lines = [f"v {x} {y} {z}" for x, y, z in v]
    if normals:
        lines += ["vn 0 0 1"] * 4 + ["vn 1 0 0"] * 4
        lines += ["f 1//1 2//2 3//3", "f 1//1 3//3 4//4", "f 5//5 7//7 6//6", "f 5//5 8//8 7//7"]
    else:
        lines += ["f 1 2 3", "f 1 3 4", "f 5 7 6", "f 5 8 7"]
    path = folder / f"seam-{'vn' if normals else 'plain'}.obj"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_file_draws_its_stored_normals_else_welded_computed_ones(tmp_path):
    with_vn = load_mesh(seam_obj(tmp_path, True))
    assert [p.normals for p in with_vn.primitives] == ["file"]
    np.testing.assert_allclose(with_vn.normals, [[0, 0, 1]] * 4 + [[1, 0, 0]] * 4)
    plain = load_mesh(seam_obj(tmp_path, False))
    assert [p.normals for p in plain.primitives] == ["computed"]
    np.testing.assert_array_equal(plain.normals, computed_normals(plain.positions, plain.faces))
    # Welded: the two copies of each fold vertex share one normal, between the two faces'.
    fold = plain.normals[[1, 4]]
    np.testing.assert_allclose(fold[0], fold[1])
    assert fold[0][0] > 0.3 and fold[0][2] > 0.3


def test_a_trimesh_draws_its_own_vertex_normals_read_or_not(renderer, tmp_path):
    path = seam_obj(tmp_path, False)
    untouched = trimesh.load(path, process=False)
    read = trimesh.load(path, process=False)
    own = read.vertex_normals.copy()  # reading them once must not change what is drawn
    for mesh in (untouched, read):
        loaded = as_loaded(mesh)
        np.testing.assert_array_equal(loaded.normals, own)
        assert [p.normals for p in loaded.primitives] == ["file"]
    np.testing.assert_array_equal(renderer.render(untouched, SCENE), renderer.render(read, SCENE))
    # trimesh's own are per vertex: the fold's two copies keep their faces' normals.
    assert not np.allclose(own[1], own[4])


def test_an_edit_in_place_updates_the_normals_drawn(renderer):
    mesh = trimesh.creation.icosphere(subdivisions=2)
    before = renderer.render(mesh, SCENE)
    mesh.vertices *= [1.0, 0.3, 1.0]  # squashed: trimesh recomputes its normals
    after = renderer.render(mesh, SCENE)
    loaded = renderer.meshes.get(mesh)
    np.testing.assert_allclose(loaded.normals, mesh.vertex_normals)
    np.testing.assert_allclose(loaded.normals, trimesh.Trimesh(mesh.vertices.copy(), mesh.faces.copy()).vertex_normals)
    assert not np.array_equal(before, after)
    given = np.tile([0.0, 1.0, 0.0], (len(mesh.vertices), 1))
    mesh.vertex_normals = given  # assigned: drawn with them
    np.testing.assert_array_equal(renderer.meshes.get(mesh).normals, given)
    mesh.vertices[0] += 0.01  # an edit drops given normals: trimesh's own again
    assert not np.array_equal(renderer.meshes.get(mesh).normals, given)


def test_an_archive_computes_its_normals(tmp_path):
    import zipfile

    inner = seam_obj(tmp_path, True)
    archive = tmp_path / "seam.zip"
    with zipfile.ZipFile(archive, "w") as z:
        z.write(inner, inner.name)
    loaded = load_mesh(archive)
    # trimesh reads archives itself and does not say what their members stored.
    assert [p.normals for p in loaded.primitives] == ["computed"]
