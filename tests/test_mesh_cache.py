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
from phongpack.gl import renderer as renderer_module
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
    """Counts the GPU uploads of meshes (each _GpuMesh made)."""
    made = []
    original = renderer_module._GpuMesh.__init__
    monkeypatch.setattr(renderer_module._GpuMesh, "__init__", lambda self, *a: made.append(1) or original(self, *a))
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
    gpu = renderer._meshes[id(entry[0])][1]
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

