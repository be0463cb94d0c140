"""Property test: no pixel is ever NaN or Inf for a scene that passed validation."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from phongpack import LoadedMesh
from phongpack.model.meshes import as_loaded
from phongpack.model.scene import scene_from_dict

from conftest import MODELS

SPHERE = trimesh.load(MODELS / "sphere_low.obj", force="mesh")

colour = st.lists(st.floats(0, 4, allow_nan=False), min_size=3, max_size=3)
position = st.one_of(
    st.lists(st.floats(-3, 3, allow_nan=False), min_size=3, max_size=3),
    st.sampled_from(SPHERE.vertices.tolist()),  # exactly on a vertex: r = 0 for Gouraud
    st.just([0.0, 0.0, 0.0]),
)
attenuation = st.lists(st.floats(0, 5, allow_nan=False), min_size=3, max_size=3).filter(lambda a: any(x > 0 for x in a))
light = st.fixed_dictionaries({"position": position}, optional={
    "ambient": colour, "diffuse": colour, "specular": colour, "attenuation": attenuation})
material = st.fixed_dictionaries({}, optional={
    "ambient": colour, "diffuse": colour, "specular": colour, "emission": colour,
    "shininess": st.one_of(st.just(0.0), st.floats(0, 2000, allow_nan=False)),
})
scene_dicts = st.fixed_dictionaries({
    "lights": st.lists(light, min_size=0, max_size=16),
    "material": material,
    "render": st.just({"width": 12, "height": 10}),
})


def degenerate_normals() -> LoadedMesh:
    """A quad whose left vertices face +z and right vertices -z (the middle interpolates to
    nothing), plus a triangle with zero-length normals."""
    v = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0], [-0.5, -0.5, 0.1], [0.5, -0.5, 0.1], [0, 0.5, 0.1]], float)
    f = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6]])
    mesh = trimesh.Trimesh(v, f, process=False)
    mesh.vertex_normals = np.array([[0, 0, 1], [0, 0, -1], [0, 0, -1], [0, 0, 1], [0, 0, 0], [0, 0, 0], [0, 0, 0]], float)
    return as_loaded(mesh)


DEGENERATE = degenerate_normals()


@pytest.mark.parametrize("shading", ["gouraud", "phong", "blinn-phong"])
@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=scene_dicts, use_degenerate=st.booleans())
def test_no_nan_or_inf(renderer, shading, data, use_degenerate):
    scene = scene_from_dict(data)
    mesh = DEGENERATE if use_degenerate else SPHERE
    image = renderer.render(mesh, scene, shading=shading)
    assert np.isfinite(image).all()
    assert image[..., 3].sum() > 0


def test_degenerate_normals_keep_only_emission_and_ambient(renderer):
    # Where the interpolated normal vanishes (policy: n = 0) the light adds nothing but ambient.
    scene = scene_from_dict({
        "camera": {"eye": [0, 0, 3], "target": [0, 0, 0], "fov_y": 60},
        "material": {"ambient": [0.2, 0.2, 0.2], "emission": [0.1, 0.0, 0.0], "diffuse": [1, 1, 1], "specular": [1, 1, 1]},
        "lights": [{"position": [0, 0, 2], "ambient": [0.5, 0.5, 0.5]}],
        "render": {"width": 9, "height": 9},
    })
    image = renderer.render(DEGENERATE, scene, shading="phong")
    assert np.isfinite(image).all()
    # Inside the zero-normal triangle every pixel is exactly m_emi + m_amb*s_amb.
    np.testing.assert_allclose(image[4, 4, :3], [0.2, 0.1, 0.1], atol=1e-6)
