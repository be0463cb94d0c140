"""Long runs: GL objects and the renderer's caches stay flat while meshes, sizes and programs change.

One renderer of its own (its counts are then its own) draws the same cycle of frames again and
again: meshes it holds, meshes made and dropped every frame (released through the weakref
path), several sizes (more than it keeps framebuffers for), every variant, several light
counts, the surface options (maps, vertex colours, several materials), the drop-in files, and
ID passes. After the first cycles every cycle must end with the same GL objects alive, and
those must be exactly what the renderer's caches hold.
"""

from __future__ import annotations

import gc

import moderngl
import numpy as np
import pytest
import trimesh

from phongpack import Renderer
from phongpack.gl.globjects import gl_objects
from phongpack.gl.textures import _WHITE_ATTR
from phongpack.model.meshes import LoadedMesh, as_loaded
from phongpack.model.scene import Camera, Light, Scene

from conftest import GLSL, MODELS

pytestmark = pytest.mark.slow  # a long run of frames

#: Sizes a cycle draws at: more than Renderer.TARGET_SIZES, so framebuffers are dropped and made.
SIZES = [(16, 16), (24, 16), (32, 24), (48, 32), (20, 40), (40, 20)]
#: (shading, specular, lights) of the cycle's frames: every variant, capacities 1, 2, 4 and 8.
PROGRAMS = [("gouraud", None, 1), ("phong", None, 2), ("blinn-phong", None, 3), ("phong", "blinn", 5),
            ("gouraud", None, 5), ("phong", None, 1)]
HELD = ("checker.obj", "scene.glb", "colored.ply", "sphere_low.obj")
FRAMES_PER_CYCLE = 24
WARM_CYCLES = 2
CYCLES = 10


def lights(count: int) -> tuple[Light, ...]:
    """``count`` white lights on a ring in front of the origin."""
    out = []
    for i in range(count):
        angle = 2 * np.pi * i / count
        out.append(Light(position=np.array([3 * np.cos(angle), 2.0, 3 + np.sin(angle)]),
                         diffuse=np.full(3, 0.7), specular=np.full(3, 0.4)))
    return tuple(out)


def held_gl_objects(r: Renderer) -> dict[str, int]:
    """What the renderer's caches hold, counted the way :func:`phongpack.gl.globjects.gl_objects` counts GL's."""
    gpus = [gpu for _, gpu in r.gpu_meshes.entries.values()]
    white = getattr(r.ctx, _WHITE_ATTR, None)
    has_white = white is not None and not isinstance(white.mglo, moderngl.InvalidObject)
    programs = len(r.programs._programs)
    return {"buffers": 5 * len(gpus), "vertex_arrays": sum(len(g.vaos) for g in gpus),
            "textures": sum(len(g.textures) for g in gpus) + int(has_white),
            "framebuffers": len(r._targets), "renderbuffers": 2 * len(r._targets),
            "programs": programs, "shaders": 2 * programs}


def caches(r: Renderer) -> dict[str, int]:
    """Sizes of the renderer's Python-side caches."""
    return {"meshes": len(r.gpu_meshes), "mesh_cache": len(r.meshes), "graveyard": len(r.gpu_meshes.graveyard), "targets": len(r._targets),
            "programs": len(r.programs._programs),
            "program_info": len(r.programs.info), "sources": len(r.programs._sources)}


def run_cycle(r: Renderer, held: dict[str, LoadedMesh]) -> int:
    """Draw one cycle of frames; returns how many images had covered pixels."""
    covered = 0
    names = list(held)
    for j in range(FRAMES_PER_CYCLE):
        width, height = SIZES[j % len(SIZES)]
        shading, specular, count = PROGRAMS[j % len(PROGRAMS)]
        scene = Scene(width=width, height=height, lights=lights(count))
        if j % 3 == 0:
            # A mesh made for this frame and dropped after it: its buffers go via weakref.finalize.
            mesh = trimesh.creation.icosphere(subdivisions=1 + j % 2, radius=1.0 + 0.1 * j)
        elif j % 3 == 1:
            mesh = MODELS / names[j % len(names)]  # read once, then drawn from the renderer's mesh cache
        else:
            mesh = held[names[j % len(names)]]
        if j == 8:
            image = r.render(held["sphere_low.obj"], scene, vertex=GLSL / "dist/330/phong.vert",
                             fragment=GLSL / "dist/330/phong.frag")
        else:
            image = r.render(mesh, scene, shading=shading, specular=specular)
        covered += bool((image[..., 3] > 0).any())
        if j % 4 == 0:
            loaded, frame = r.resolve(mesh, scene)
            vis = r.id_pass(loaded, frame)
            assert vis.triangle.shape == (height, width)
            del loaded, frame, vis
        del mesh
    return covered


@pytest.fixture
def soak_renderer() -> Renderer:
    """A renderer of the test's own: no other test's objects in its counts."""
    r = Renderer(backend="egl")
    yield r
    r.release()


def test_gl_objects_and_caches_stay_flat(soak_renderer: Renderer) -> None:
    r = soak_renderer
    assert gl_objects(r) == dict.fromkeys(held_gl_objects(r), 0)
    held = {name: as_loaded(MODELS / name) for name in HELD}
    for _ in range(WARM_CYCLES):
        assert run_cycle(r, held) == FRAMES_PER_CYCLE
    gc.collect()
    warm = gl_objects(r)
    warm_caches = caches(r)
    # Warm: every cached program made, the held meshes uploaded, a framebuffer per kept size.
    assert warm["programs"] >= 10 and warm["textures"] >= 2 and warm["framebuffers"] == Renderer.TARGET_SIZES
    for cycle in range(CYCLES):
        assert run_cycle(r, held) == FRAMES_PER_CYCLE
        gc.collect()
        counts = gl_objects(r)
        assert counts == warm, f"cycle {cycle}: GL objects {counts}, after warming up {warm}"
        # Nothing alive in GL that the renderer's caches do not account for (an ID pass's
        # buffers, a dropped mesh's arrays or textures, an evicted framebuffer).
        assert counts == held_gl_objects(r)
        assert caches(r) == warm_caches
    # Bounded: only the held meshes and the mesh cache's (the paths') keep buffers; the
    # framebuffers of the last few sizes only.
    cached = {id(entry[0]) for entry in r.meshes._entries.values()}
    assert len(cached) == len(HELD)
    assert set(r.gpu_meshes.entries) == {id(m) for m in held.values()} | cached
    assert len(r._targets) == Renderer.TARGET_SIZES
    assert r.gpu_meshes.graveyard == []


def test_framebuffers_kept_for_the_last_sizes(soak_renderer: Renderer) -> None:
    r = soak_renderer
    sphere = as_loaded(MODELS / "sphere_low.obj")
    sizes = [(8 + i, 8 + 2 * i) for i in range(12)]
    for width, height in sizes:
        r.render(sphere, Scene(width=width, height=height))
    counts = gl_objects(r)
    assert (counts["framebuffers"], counts["renderbuffers"]) == (Renderer.TARGET_SIZES, 2 * Renderer.TARGET_SIZES)
    # The most recently drawn sizes, least recent first.
    assert list(r._targets) == sizes[-Renderer.TARGET_SIZES:]
    # Drawing a kept size again makes it the most recent: the next new size drops another.
    r.render(sphere, Scene(width=sizes[-4][0], height=sizes[-4][1]))
    r.render(sphere, Scene(width=5, height=7))
    assert list(r._targets) == [sizes[-2], sizes[-1], sizes[-4], (5, 7)]
    image = r.render(sphere, Scene(width=sizes[0][0], height=sizes[0][1]))
    assert image.shape == (sizes[0][1], sizes[0][0], 4) and (image[..., 3] == 1).any()


def test_each_image_is_the_callers_own(soak_renderer: Renderer) -> None:
    # The read-back is a new array each frame (handed back as a flipped view, not copied): a
    # later render must never write into an image already returned.
    r = soak_renderer
    sphere = as_loaded(MODELS / "sphere_low.obj")
    first = r.render(sphere, Scene(width=24, height=16), shading="phong")
    kept = first.copy()
    second = r.render(sphere, Scene(width=24, height=16, background=np.array([0.5, 0.25, 0.0])), shading="phong")
    assert not np.shares_memory(first, second)
    np.testing.assert_array_equal(first, kept)
    assert first[..., 3].sum() > 20 and second[0, 0, 0] == np.float32(0.5)
    # Row 0 is the top: a small sphere above the camera's axis covers top rows only.
    camera = Camera(eye=np.array([0.0, 0.0, 4.0]), target=np.zeros(3), up=np.array([0.0, 1.0, 0.0]))
    up = r.render(sphere, Scene(width=24, height=16, camera=camera, model_matrix=np.array(
        [[0.3, 0, 0, 0], [0, 0.3, 0, 0.8], [0, 0, 0.3, 0], [0, 0, 0, 1.0]])), shading="phong")
    rows = np.nonzero(up[..., 3].any(axis=1))[0]
    assert len(rows) > 0 and rows.max() < 8
