"""The renderer's mesh cache (phongpack.gl.meshcache): a path or a trimesh object passed to every
render is read or converted once, and again only when it changes; a mesh that dies leaves the
cache; what the cache holds is bounded in bytes."""

from __future__ import annotations

import gc
import os
import shutil
import weakref

import numpy as np
import pytest
import trimesh

import phongpack
from phongpack.errors import MeshError, PhongpackError
from phongpack.gl import gpumesh as gpumesh_module
from phongpack.gl.meshcache import MeshCache, mesh_bytes
from phongpack.model.scene import Scene

from conftest import MODELS, ROOT

SCENE = Scene(width=48, height=40)


@pytest.fixture
def cache(renderer):
    """The shared renderer with an empty mesh cache of its own for the test (put back after)."""
    saved = renderer.meshes
    renderer.meshes = MeshCache()
    yield renderer.meshes
    renderer.meshes = saved


@pytest.fixture
def uploads(monkeypatch):
    """Counts the GPU uploads of meshes (each GpuMesh made)."""
    made = []
    original = gpumesh_module.GpuMesh.__init__
    monkeypatch.setattr(gpumesh_module.GpuMesh, "__init__", lambda self, *a: made.append(1) or original(self, *a))
    return made


def test_a_path_is_read_once_and_draws_what_its_loaded_mesh_draws(renderer, cache, uploads):
    path = MODELS / "torus.obj"
    first = renderer.render(path, SCENE, shading="phong")
    again = renderer.render(str(path), SCENE, shading="phong")
    assert cache.loads == 1 and len(uploads) == 1
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(first, renderer.render(phongpack.load_mesh(path), SCENE, shading="phong"))
    # Another normals mode is another mesh.
    renderer.render(path, Scene(width=48, height=40, normals="flat"), shading="phong")
    assert cache.loads == 2


def test_a_rewritten_file_is_read_again(renderer, cache, tmp_path):
    path = tmp_path / "model.obj"
    shutil.copy(MODELS / "cube.obj", path)
    cube = renderer.render(path, SCENE, shading="phong")
    shutil.copy(MODELS / "torus.obj", path)
    os.utime(path, ns=(path.stat().st_atime_ns, path.stat().st_mtime_ns + 10**9))  # a later time, whatever the clock's grain
    torus = renderer.render(path, SCENE, shading="phong")
    assert cache.loads == 2
    assert len(cache) == 1  # the old version's entry went
    assert not np.array_equal(cube[..., 3], torus[..., 3])
    np.testing.assert_array_equal(torus, renderer.render(MODELS / "torus.obj", SCENE, shading="phong"))


def test_a_path_that_disappears_is_one_line(renderer, cache, tmp_path):
    path = tmp_path / "model.obj"
    shutil.copy(MODELS / "cube.obj", path)
    renderer.render(path, SCENE)
    path.unlink()
    with pytest.raises(MeshError, match="model file not found"):
        renderer.render(path, SCENE)


def test_a_trimesh_is_converted_once_and_again_after_an_edit_in_place(renderer, cache, uploads):
    mesh = trimesh.load(MODELS / "torus.obj", process=False)
    before = renderer.render(mesh, SCENE, shading="blinn-phong")
    np.testing.assert_array_equal(before, renderer.render(mesh, SCENE, shading="blinn-phong"))
    assert cache.loads == 1 and len(uploads) == 1
    mesh.vertices[:, 0] += 0.3  # moved right: trimesh's tracked array changes its hash
    after = renderer.render(mesh, SCENE, shading="blinn-phong")
    assert cache.loads == 2 and len(uploads) == 2 and len(cache) == 1
    fresh = trimesh.Trimesh(np.array(mesh.vertices), np.array(mesh.faces), process=False)
    np.testing.assert_array_equal(after, renderer.render(fresh, SCENE, shading="blinn-phong"))
    assert not np.array_equal(before, after)
    # Vertex colours are the visual's: an edit there is seen too.
    plain = renderer.render(mesh, SCENE, shading="gouraud")
    red = np.tile([255, 0, 0, 255], (len(mesh.vertices), 1))
    mesh.visual.vertex_colors = red
    coloured = renderer.render(mesh, SCENE, shading="gouraud")
    assert cache.loads == 4
    fresh = trimesh.Trimesh(np.array(mesh.vertices), np.array(mesh.faces), vertex_colors=red, process=False)
    np.testing.assert_array_equal(coloured, renderer.render(fresh, SCENE, shading="gouraud"))
    assert not np.array_equal(coloured, plain)


def test_an_edit_to_nan_is_refused_as_a_fresh_mesh_is(renderer, cache):
    mesh = trimesh.load(MODELS / "cube.obj", process=False)
    renderer.render(mesh, SCENE)
    mesh.vertices[0, 1] = np.nan
    with pytest.raises(MeshError) as edited:
        renderer.render(mesh, SCENE)
    with pytest.raises(MeshError) as fresh:
        renderer.render(trimesh.Trimesh(np.array(mesh.vertices), np.array(mesh.faces), process=False), SCENE)
    assert str(edited.value) == str(fresh.value)
    assert "\n" not in str(edited.value)


def test_a_mesh_that_dies_leaves_the_cache_and_frees_its_buffers(renderer, cache):
    mesh = trimesh.creation.icosphere(subdivisions=2)
    renderer.render(mesh, SCENE)
    mesh.vertices *= 1.1  # edited: its new contents' entry must go with it too
    renderer.render(mesh, SCENE)
    (entry,) = cache._entries.values()
    loaded = weakref.ref(entry[0])
    gpu = renderer.gpu_meshes.entries[id(entry[0])][1]
    released = []
    original = gpu.release
    gpu.release = lambda: released.append(1) or original()
    del entry, mesh
    gc.collect()
    assert len(cache) == 0 and cache.bytes == 0
    assert loaded() is None
    renderer.render(MODELS / "cube.obj", SCENE)  # the next upload releases the dead mesh's buffers
    assert released == [1]


def test_the_cache_is_bounded_in_bytes():
    small, big = (phongpack.load_mesh(MODELS / name) for name in ("cube.obj", "sphere_high.obj"))
    bound = mesh_bytes(small) + mesh_bytes(big)
    cache = MeshCache(bound)
    meshes = [trimesh.load(MODELS / name, process=False) for name in ("cube.obj", "sphere_high.obj", "torus.obj")]
    for mesh in meshes[:2]:
        cache.get(mesh)
    assert len(cache) == 2 and cache.bytes == bound
    cache.get(meshes[0])  # the cube is now the most recently used
    cache.get(meshes[2])  # the torus pushes out the sphere, the least recently used
    assert cache.bytes <= bound
    cache.get(meshes[0])
    assert cache.loads == 3  # the cube was still there
    cache.get(meshes[1])
    assert cache.loads == 4  # the sphere was read again
    # A mesh larger than the whole bound is converted and returned, not kept.
    tiny = MeshCache(mesh_bytes(small) - 1)
    assert tiny.get(meshes[0]).faces.shape == small.faces.shape and len(tiny) == 0


def test_mesh_bytes_counts_arrays_gpu_copies_and_texels():
    loaded = phongpack.load_mesh(MODELS / "checker.obj")
    arrays = sum(a.nbytes for a in (loaded.positions, loaded.normals, loaded.texcoords, loaded.colors, loaded.faces))
    texels = loaded.materials[0].diffuse_map.pixels.nbytes
    assert mesh_bytes(loaded) == arrays + arrays // 2 + 2 * texels  # float64 and int64 here, 4-byte copies there


@pytest.mark.parametrize("bound", [0, -1, 1.5, True, "1G"])
def test_a_bad_bound_is_one_line(bound):
    with pytest.raises(PhongpackError, match=r"^mesh_cache_bytes: expected a positive integer of bytes; got "):
        phongpack.Renderer(backend="egl", mesh_cache_bytes=bound)


def test_render_many_takes_a_users_files(renderer, cache, uploads):
    vertex, fragment = ROOT / "glsl" / "dist" / "330" / "phong.vert", ROOT / "glsl" / "dist" / "330" / "phong.frag"
    mesh = trimesh.load(MODELS / "torus.obj", process=False)
    scenes = [Scene(width=40, height=40, camera=None), Scene(width=32, height=24)]
    many = list(renderer.render_many(mesh, scenes, vertex=vertex, fragment=fragment))
    assert cache.loads == 1 and len(uploads) == 1
    for scene, image in zip(scenes, many):
        np.testing.assert_array_equal(image, renderer.render(mesh, scene, vertex=vertex, fragment=fragment))
        np.testing.assert_array_equal(image, renderer.render(mesh, scene, shading="phong"))



def test_normals_and_material_set_on_a_trimesh_are_seen(renderer, cache):
    mesh = trimesh.load(MODELS / "torus.obj", process=False)
    before = renderer.render(mesh, SCENE, shading="phong")
    mesh.vertex_normals = np.tile([0.0, 0.0, 1.0], (len(mesh.vertices), 1))  # trimesh does not track this
    flat_lit = renderer.render(mesh, SCENE, shading="phong")
    assert cache.loads == 2 and not np.array_equal(before, flat_lit)
    np.testing.assert_array_equal(flat_lit, renderer.render(phongpack.model.meshes.as_loaded(mesh), SCENE, shading="phong"))
    textured = trimesh.load(MODELS / "checker.obj", process=False)
    first = renderer.render(textured, SCENE, shading="phong")
    textured.visual.material.image = textured.visual.material.image.rotate(90)  # a new image object
    turned = renderer.render(textured, SCENE, shading="phong")
    assert cache.loads == 4 and not np.array_equal(first, turned)


def test_a_rewritten_map_or_mtl_is_read_again(renderer, cache, tmp_path):
    for name in ("checker.obj", "checker.mtl", "checker map.png"):
        shutil.copy(MODELS / name, tmp_path / name)
    path = tmp_path / "checker.obj"
    first = renderer.render(path, SCENE, shading="phong")
    renderer.render(path, SCENE, shading="phong")
    assert cache.loads == 1
    from PIL import Image

    Image.open(tmp_path / "checker map.png").rotate(90).save(tmp_path / "checker map.png")
    turned = renderer.render(path, SCENE, shading="phong")
    assert cache.loads == 2 and not np.array_equal(first, turned)
    mtl = tmp_path / "checker.mtl"
    mtl.write_text(mtl.read_text().replace("map_Kd", "# map_Kd"))  # the map dropped: plain diffuse
    plain = renderer.render(path, SCENE, shading="phong")
    assert cache.loads == 3 and not np.array_equal(turned, plain)


def test_two_links_in_two_folders_find_their_own_files(renderer, cache, tmp_path):
    for folder, colour in (("a", "1 0 0"), ("b", "0 0 1")):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "m.mtl").write_text(f"newmtl m\nKa 0.1 0.1 0.1\nKd {colour}\nKs 0 0 0\nNs 8\n")
        (tmp_path / folder / "cube.obj").symlink_to(tmp_path / "cube.obj")
    (tmp_path / "cube.obj").write_text("mtllib m.mtl\nusemtl m\n" + (MODELS / "cube.obj").read_text())
    red, blue = (renderer.render(tmp_path / f / "cube.obj", SCENE, shading="phong") for f in ("a", "b"))
    covered = red[..., 3] > 0
    assert red[covered][:, 0].max() > red[covered][:, 2].max()
    assert blue[covered][:, 2].max() > blue[covered][:, 0].max()


def test_render_many_reads_a_mesh_over_the_bound_once(renderer, monkeypatch, uploads):
    monkeypatch.setattr(renderer, "meshes", MeshCache(1000))  # smaller than any mesh: none is kept
    scenes = [Scene(width=w, height=24) for w in (24, 32, 40)]
    images = list(renderer.render_many(MODELS / "torus.obj", scenes))
    assert renderer.meshes.loads == 1 and len(uploads) == 1 and len(renderer.meshes) == 0
    np.testing.assert_array_equal(images[1], renderer.render(MODELS / "torus.obj", scenes[1]))


def test_a_death_inside_get_is_queued_and_applied_as_get_returns(monkeypatch):
    cache = MeshCache()
    mesh = trimesh.creation.icosphere(subdivisions=1)
    cache.get(mesh)
    (key,) = list(cache._entries)
    seen = []
    original = cache._get

    def dying_midway(*args):
        MeshCache._dead(weakref.ref(cache), key)  # the collector running the finalizer inside get
        seen.append(list(cache._entries))  # untouched while get works
        return original(*args)

    monkeypatch.setattr(cache, "_get", dying_midway)
    other = trimesh.creation.box()
    cache.get(other)
    assert seen == [[key]]
    assert key not in cache._entries and len(cache) == 1  # dropped as get returned; the box kept
    # Outside get, a death is dropped at once.
    (box_key,) = list(cache._entries)
    MeshCache._dead(weakref.ref(cache), box_key)
    assert cache._entries == {} and cache.bytes == 0


def test_render_many_refuses_bad_arguments_at_the_call(renderer):
    # As render does: a missing file or half a pair raises before any image is asked for.
    scenes = [SCENE]
    with pytest.raises(PhongpackError, match=r"nope\.vert: cannot read shader source"):
        renderer.render_many(MODELS / "torus.obj", scenes, vertex="nope.vert", fragment=ROOT / "glsl/dist/330/phong.frag")
    with pytest.raises(PhongpackError, match="vertex and fragment files go together; got only vertex"):
        renderer.render_many(MODELS / "torus.obj", scenes, vertex=ROOT / "glsl/dist/330/phong.vert")
    assert len(list(renderer.render_many(MODELS / "torus.obj", scenes * 2))) == 2
