"""The model's objects compare and hash by value: ``==`` gives True or False and never raises,
equal objects hash alike (so they can be dict keys and set members)."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest

from phongpack.model.scene import Camera, Environment, Light, Lighting, Material, Scene, load_scene
from phongpack.model.textures import Texture

from conftest import ROOT


def camera(**kw):
    values = dict(eye=np.array([0.0, 1.0, 3.0]), target=np.zeros(3), up=np.array([0.0, 1.0, 0.0]))
    return Camera(**{**values, **kw})


# (one object, an equal one built apart, an unequal one): every class, arrays among the fields.
CASES = {
    "Camera": (camera(), camera(eye=np.array([0, 1, 3])), camera(fov_y=30.0)),
    "Material": (Material(), Material(), Material(diffuse=np.array([0.7, 0.7, 0.71]))),
    "Light": (Light(position=np.array([1.0, 2.0, 3.0])), Light(position=np.array([1, 2, 3])),
              Light(position=np.array([1.0, 2.0, 3.0]), attenuation=np.array([1.0, 0.1, 0.0]))),
    "Lighting": (Lighting(), Lighting(ambient=np.array([0.2, 0.2, 0.2])), Lighting(ambient=np.array([0.2, 0.2, 0.3]))),
    "Environment": (Environment(), Environment(), Environment(value="sky")),
    "Scene": (Scene(lights=(Light(position=np.zeros(3)),), camera=camera()),
              Scene(lights=(Light(position=np.array([0.0, -0.0, 0.0])),), camera=camera()),
              Scene(lights=(Light(position=np.zeros(3)), Light(position=np.ones(3))), camera=camera())),
}


@pytest.mark.parametrize("name", CASES)
def test_equal_by_value_and_hashed_alike(name):
    one, same, other = CASES[name]
    assert one is not same
    assert (one == same) is True and (one != same) is False
    assert (one == other) is False and (one != other) is True
    assert hash(one) == hash(same)
    assert len({one, same, other}) == 2
    assert (one == "not a model object") is False
    assert replace(one) == one


def test_a_scene_file_equals_itself_loaded_twice():
    path = ROOT / "tests" / "data" / "check_scene.toml"
    assert load_scene(path) == load_scene(path)
    assert load_scene(path) != load_scene(path).with_size(65, 64)


def test_maps_compare_by_their_texels():
    texels = np.zeros((2, 2, 4), dtype=np.uint8)
    with_map = Material(diffuse_map=Texture(texels))
    assert with_map == Material(diffuse_map=Texture(texels.copy()))
    assert with_map != Material(diffuse_map=Texture(texels + 1))
    assert with_map != Material(diffuse_map=Texture(texels, wrap_s="clamp"))
    assert with_map != Material()


def test_a_scene_checks_its_size_and_makes_a_list_camera_arrays_when_built():
    from phongpack.errors import SceneError
    from phongpack.model.scene import Camera, Scene

    for bad, message in ((dict(width=-5), "render.width: expected an integer from 1 to 16384; got -5"),
                         (dict(width=0), "render.width: expected an integer"),
                         (dict(height=64.5), "render.height: expected an integer from 1 to 16384; got 64.5"),
                         (dict(height=True), "render.height: expected an integer")):
        with pytest.raises(SceneError, match=f"^{re.escape(message)}"):
            Scene(**bad)
    scene = Scene(camera=Camera(eye=[0.0, 0.0, 3.0], target=[0, 0, 0]))  # up defaults to +y
    assert all(isinstance(getattr(scene.camera, k), np.ndarray) for k in ("eye", "target", "up"))
    np.testing.assert_array_equal(scene.camera.up, [0.0, 1.0, 0.0])
    assert scene == Scene(camera=Camera(eye=np.array([0.0, 0, 3]), target=np.zeros(3), up=np.array([0.0, 1, 0])))
