"""Scene loading and defaults: TOML and JSON alike, automatic camera and rig, MTL materials."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

from phongpack import Material, Scene, load_mesh, load_scene
from phongpack.model.camera import bounding_sphere, default_lights, look_at, normal_matrix, perspective
from phongpack.errors import SceneError
from phongpack.model.frame import resolve_frame
from phongpack.model.scene import scene_from_dict

from conftest import MODELS

DESIGN_EXAMPLE = """
[camera]
eye = [0.0, 0.5, 3.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y = 45.0
near = 0.01
far = 100.0

[material]
ambient = [0.1, 0.1, 0.1]
diffuse = [0.7, 0.7, 0.7]
specular = [0.5, 0.5, 0.5]
shininess = 32.0
emission = [0.0, 0.0, 0.0]

[[lights]]
position = [2.0, 2.0, 2.0]
ambient = [0.05, 0.05, 0.05]
diffuse = [1.0, 1.0, 1.0]
specular = [1.0, 1.0, 1.0]
attenuation = [1.0, 0.09, 0.032]

[model]
path = "bunny.ply"
matrix = [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]

[render]
width = 512
height = 512
background = [0.0, 0.0, 0.0]
"""


def test_design_example_loads_from_toml_and_json(tmp_path):
    (tmp_path / "s.toml").write_text(DESIGN_EXAMPLE)
    (tmp_path / "s.json").write_text(json.dumps(tomllib.loads(DESIGN_EXAMPLE)))
    a, b = load_scene(tmp_path / "s.toml"), load_scene(tmp_path / "s.json")
    for scene in (a, b):
        assert scene.model_path == tmp_path / "bunny.ply"  # relative to the scene file
        assert scene.width == scene.height == 512
        np.testing.assert_array_equal(scene.lights[0].attenuation, [1.0, 0.09, 0.032])
        assert scene.material.shininess == 32.0 and scene.camera.fov_y == 45.0


def test_missing_scene_file(tmp_path):
    with pytest.raises(SceneError, match="scene file not found"):
        load_scene(tmp_path / "nope.toml")
    with pytest.raises(SceneError, match=r"expected a \.toml or \.json scene file"):
        load_scene(tmp_path / "scene.yaml")


def test_defaults_when_sections_are_omitted():
    scene = scene_from_dict({})
    assert scene.camera is None and scene.lights is None and scene.material is None
    loaded = load_mesh(MODELS / "torus.obj")
    frame = resolve_frame(loaded, scene, 16)
    assert len(frame.lights) == 3
    m = frame.material
    assert m == m and np.allclose(m.diffuse, 0.7) and m.shininess == 32.0  # the grey default
    # Every vertex of the model is in front of the camera and inside the frustum.
    world = loaded.positions
    clip = np.c_[world, np.ones(len(world))] @ (frame.projection @ frame.view).T
    ndc = clip[:, :3] / clip[:, 3:]
    assert (clip[:, 3] > 0).all() and (np.abs(ndc) < 1).all()


def test_partial_light_takes_defaults():
    scene = scene_from_dict({"lights": [{"position": [1, 2, 3]}]})
    (light,) = scene.lights
    np.testing.assert_array_equal(light.attenuation, [1, 0, 0])
    np.testing.assert_array_equal(light.diffuse, [1, 1, 1])


def test_empty_lights_means_emission_only(renderer):
    scene = scene_from_dict({"lights": [], "material": {"emission": [0.25, 0.5, 0.0]}, "render": {"width": 8, "height": 8}})
    image = renderer.render(MODELS / "sphere_high.obj", scene)
    covered = image[..., 3] == 1
    np.testing.assert_allclose(image[covered, :3], np.broadcast_to([0.25, 0.5, 0.0], (covered.sum(), 3)), atol=1e-7)


def test_default_rig_scales_with_the_model(renderer):
    small = renderer.render(MODELS / "sphere_low.obj", Scene(width=16, height=16))
    big_scene = Scene(width=16, height=16, model_matrix=np.diag([50.0, 50.0, 50.0, 1.0]))
    big = renderer.render(MODELS / "sphere_low.obj", big_scene)
    np.testing.assert_allclose(small, big, atol=2e-3)


def test_mtl_material_is_used_when_the_scene_has_none(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl red\nKa 0.2 0 0\nKd 0.8 0.1 0.1\nKs 0.4 0.4 0.4\nNs 64\nKe 0.1 0 0\n")
    obj = (MODELS / "quad.obj").read_text()
    (tmp_path / "q.obj").write_text("mtllib m.mtl\nusemtl red\n" + obj)
    loaded = load_mesh(tmp_path / "q.obj")
    assert loaded.material is not None
    np.testing.assert_array_equal(loaded.material.diffuse, [0.8, 0.1, 0.1])
    np.testing.assert_array_equal(loaded.material.emission, [0.1, 0, 0])
    assert loaded.material.shininess == 64
    frame = resolve_frame(loaded, Scene(), 16)
    assert frame.material is loaded.material
    own = Material(shininess=3.0)
    overridden = resolve_frame(loaded, Scene(material=own), 16).material
    # A Material given in Python replaces every key of the file's material (maps and name stay).
    for key in ("ambient", "diffuse", "specular", "emission"):
        np.testing.assert_array_equal(getattr(overridden, key), getattr(own, key))
    assert overridden.shininess == 3.0
    assert overridden.name == "red"


def test_camera_matrices():
    view = look_at(np.array([0.0, 0.0, 5.0]), np.zeros(3), np.array([0.0, 1.0, 0.0]))
    np.testing.assert_allclose(view @ [0, 0, 0, 1], [0, 0, -5, 1])
    proj = perspective(90.0, 2.0, 1.0, 3.0)
    near_point = proj @ [0, 0, -1, 1]
    far_point = proj @ [0, 0, -3, 1]
    assert near_point[2] / near_point[3] == pytest.approx(-1) and far_point[2] / far_point[3] == pytest.approx(1)
    assert proj[0, 0] == pytest.approx(0.5) and proj[1, 1] == pytest.approx(1.0)
    np.testing.assert_allclose(normal_matrix(np.diag([2.0, 4.0, 1.0, 1.0])), np.diag([0.5, 0.25, 1.0]))


def test_look_at_is_the_cross_product_frame_bit_for_bit():
    # look_at forms its cross products by hand (np.cross costs more than the arithmetic): the
    # matrix must be the one np.cross gives, bit for bit, for any camera.
    rng = np.random.default_rng(7)
    for _ in range(200):
        eye, target, up = rng.normal(size=3) * 10.0, rng.normal(size=3), rng.normal(size=3)
        forward = (target - eye) / np.linalg.norm(target - eye)
        side = np.cross(forward, up)
        side = side / np.linalg.norm(side)
        expected = np.eye(4)
        expected[0, :3], expected[1, :3], expected[2, :3] = side, np.cross(side, forward), -forward
        expected[:3, 3] = -expected[:3, :3] @ eye
        np.testing.assert_array_equal(look_at(eye, target, up), expected)


def test_bounding_sphere_and_default_rig():
    """The rig stays on the bounding sphere (the camera frames the points: test_framing.py)."""
    centre, radius = bounding_sphere(np.array([[-1.0, -1, -1], [1, 1, 1]]))
    assert radius == pytest.approx(3**0.5)
    np.testing.assert_allclose(centre, 0.0)
    lights = default_lights(centre, radius)
    assert len(lights) == 3
    np.testing.assert_allclose(lights[0].position, radius * np.array([2.0, 2.5, 3.5]))


# --- [environment] and the optics keys of [material] ----------------------------------------------

OPTICS_EXAMPLE = """
[material]
ior = [1.45, 1.5, 1.55]
reflectivity = 0.25

[environment]
{environment}
"""


def write_tiny_images(folder) -> None:
    from PIL import Image

    for name in ("px", "nx", "py", "ny", "pz", "nz"):
        Image.fromarray(np.full((2, 2, 3), 9, np.uint8)).save(folder / f"{name}.png")
    Image.fromarray(np.full((2, 4, 3), 9, np.uint8)).save(folder / "hall.png")


@pytest.mark.parametrize("environment, kind, value, size", [
    ('procedural = "sky"\nsize = 64', "procedural", "sky", 64),
    ('procedural = "checker"', "procedural", "checker", None),
    ('cube = ["px.png", "nx.png", "py.png", "ny.png", "pz.png", "nz.png"]\nsize = 2', "cube",
     ("px", "nx", "py", "ny", "pz", "nz"), 2),
    ('equirect = "hall.png"\nsize = 3', "equirect", "hall", 3),
    ('equirect = "hall.png"', "equirect", "hall", None),
], ids=["sky-64", "checker", "cube", "equirect-3", "equirect"])
def test_optics_and_environment_load_from_toml_and_json(tmp_path, environment, kind, value, size):
    from phongpack.model.scene import Environment

    write_tiny_images(tmp_path)
    text = OPTICS_EXAMPLE.format(environment=environment)
    (tmp_path / "s.toml").write_text(text)
    (tmp_path / "s.json").write_text(json.dumps(tomllib.loads(text)))
    a, b = load_scene(tmp_path / "s.toml"), load_scene(tmp_path / "s.json")
    for scene in (a, b):
        np.testing.assert_array_equal(scene.material.ior, [1.45, 1.5, 1.55])
        assert scene.material.reflectivity == 0.25
        env = scene.environment
        assert (env.kind, env.size) == (kind, size)
        if kind == "cube":  # GL's face order, each relative to the scene file
            assert env.value == tuple(tmp_path / f"{name}.png" for name in value)
        elif kind == "equirect":
            assert env.value == tmp_path / f"{value}.png"
        else:
            assert env.value == value
    assert (a.environment.source, b.environment.source) == (tmp_path / "s.toml", tmp_path / "s.json")
    # The file it came from names it in messages but is no part of what it is (one cube map for both).
    assert a.environment == b.environment == Environment(kind, b.environment.value, size)
    assert hash(a.environment) == hash(b.environment)


def test_one_ior_is_every_channels_and_defaults_hold():
    from phongpack.model.scene import DEFAULT_ENVIRONMENT, DEFAULT_IOR
    from phongpack.reference.environment import cube_map

    scene = scene_from_dict({"material": {"ior": 1.33}})
    np.testing.assert_array_equal(scene.material.ior, [1.33, 1.33, 1.33])
    assert scene.material.reflectivity == 0.0
    assert scene_from_dict({"material": {"ior": [2]}}).material.ior.tolist() == [2.0, 2.0, 2.0]
    # No [material] ior: the default's dispersion; no [environment]: the procedural checker at 256.
    np.testing.assert_array_equal(scene_from_dict({"material": {}}).material.ior, DEFAULT_IOR)
    plain = scene_from_dict({})
    assert plain.environment is None
    frame = resolve_frame(load_mesh(MODELS / "quad.obj"), plain, 16)
    assert frame.environment == DEFAULT_ENVIRONMENT
    assert (DEFAULT_ENVIRONMENT.kind, DEFAULT_ENVIRONMENT.value) == ("procedural", "checker")
    assert cube_map(frame.environment).size == 256


def test_a_material_table_of_optics_only_keeps_the_files_other_keys(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl red\nKa 0.2 0 0\nKd 0.8 0.1 0.1\nKs 0.4 0.4 0.4\nNs 64\nKe 0.1 0 0\n")
    (tmp_path / "q.obj").write_text("mtllib m.mtl\nusemtl red\n" + (MODELS / "quad.obj").read_text())
    loaded = load_mesh(tmp_path / "q.obj")
    for table in ('ior = 1.2', 'reflectivity = 0.5', 'ior = [1.1, 1.2, 1.3]\nreflectivity = 1.0'):
        (tmp_path / "s.toml").write_text("[material]\n" + table + "\n")
        (tmp_path / "s.json").write_text(json.dumps({"material": tomllib.loads(table)}))
        for name in ("s.toml", "s.json"):
            scene = load_scene(tmp_path / name)
            (material,) = resolve_frame(loaded, scene, 16).materials
            for key in ("ambient", "diffuse", "specular", "emission"):
                np.testing.assert_array_equal(getattr(material, key), getattr(loaded.material, key), err_msg=key)
            assert material.shininess == 64 and material.name == "red"
            given = tomllib.loads(table)
            ior = given.get("ior", loaded.material.ior)
            np.testing.assert_array_equal(material.ior, np.broadcast_to(ior, 3))
            assert material.reflectivity == given.get("reflectivity", 0.0)


def test_the_documented_scene_file_loads_with_the_defaults_it_states():
    """docs/harness.md's scene file gives every key at its default: it parses, and its optics and
    environment values are the ones a scene without them gets."""
    import re
    from dataclasses import replace

    from phongpack.model.scene import DEFAULT_ENVIRONMENT, DEFAULT_ENVIRONMENT_SIZE, DEFAULT_IOR
    from conftest import ROOT

    docs = (ROOT / "docs" / "harness.md").read_text()
    block = re.search(r"## Scene files\n.*?```toml\n(.*?)```", docs, re.S).group(1)
    scene = scene_from_dict(tomllib.loads(block))
    np.testing.assert_array_equal(scene.material.ior, DEFAULT_IOR)
    assert scene.material.reflectivity == 0.0
    assert scene.environment == replace(DEFAULT_ENVIRONMENT, size=DEFAULT_ENVIRONMENT_SIZE)
    # Every key the parser accepts is in the listing (cube and equirect as commented alternatives).
    from phongpack.model import scene as scene_module

    tables = {"camera": scene_module._CAMERA_KEYS, "material": scene_module._MATERIAL_KEYS,
              "[lights]": scene_module._LIGHT_KEYS, "model": scene_module._MODEL_KEYS,
              "render": scene_module._RENDER_KEYS, "environment": scene_module._ENVIRONMENT_KEYS}
    for table, keys in tables.items():
        section = re.search(rf"(?ms)^\[{re.escape(table)}\].*?(?=^\[|\Z)", block).group(0)
        for key in keys:
            assert re.search(rf"(?m)^#? ?{key} = ", section), f"[{table}] {key}"
