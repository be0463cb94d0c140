"""`phongpack render` of every bundled model in every variant, and the output formats."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from phongpack import load_scene
from phongpack.cli import main
from phongpack.imageio import linear_to_srgb, to_rgba8

from conftest import BUNDLED, MODELS

VARIANTS = ["gouraud", "phong", "blinn-phong"]


def test_bundled_models_exist():
    assert [p.name for p in BUNDLED] == ["cube.obj", "quad.obj", "sphere_high.obj", "sphere_low.obj", "torus.obj"]


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("model", BUNDLED, ids=lambda p: p.stem)
def test_render_every_bundled_model(renderer, tmp_path, capsys, model, variant):
    npy = tmp_path / "o.npy"
    png = tmp_path / "o.png"
    code = main(["render", str(model), "--shading", variant, "--size", "40x30", "-o", str(npy)])
    assert code == 0
    code = main(["render", str(model), "--shading", variant, "--size", "40x30", "-o", str(png)])
    assert code == 0
    image = np.load(npy)
    assert image.shape == (30, 40, 4) and image.dtype == np.float32
    expected = renderer.render(model, load_scene_default(40, 30), shading=variant)
    np.testing.assert_array_equal(image, expected)
    covered = image[..., 3] == 1
    assert 0.05 < covered.mean() < 0.95  # auto-framing puts the model in view, with a margin
    assert set(np.unique(image[..., 3])) <= {0.0, 1.0}
    assert (image[covered, :3].max(axis=-1) > 0).mean() > 0.9  # the default rig lights it
    rgba = np.asarray(Image.open(png))
    assert rgba.shape == (30, 40, 4) and rgba.dtype == np.uint8
    np.testing.assert_array_equal(rgba, to_rgba8(image))
    assert f"{variant} on egl" in capsys.readouterr().out


def load_scene_default(width, height):
    from phongpack import Scene

    return Scene(width=width, height=height)


def test_srgb_png(tmp_path):
    npy, png = tmp_path / "o.npy", tmp_path / "o.png"
    args = ["render", str(MODELS / "sphere_low.obj"), "--size", "16x16"]
    code = main(args + ["-o", str(npy)]) == 0 and main(args + ["--srgb", "-o", str(png)])
    assert code == 0
    image = np.load(npy)
    rgba = np.asarray(Image.open(png)).astype(float) / 255
    expected = linear_to_srgb(np.clip(image[..., :3], 0, 1))
    np.testing.assert_allclose(rgba[..., :3], expected, atol=0.5 / 255 + 1e-9)
    np.testing.assert_allclose(rgba[..., 3], image[..., 3])


def test_srgb_transfer_function():
    np.testing.assert_allclose(linear_to_srgb(np.array([0.0, 0.0031308, 0.5, 1.0])),
                               [0.0, 0.04045, 0.7353569830524495, 1.0], atol=1e-5)


def test_scene_file_with_model_path(tmp_path, renderer):
    scene_path = tmp_path / "s.toml"
    scene_path.write_text(
        f'[model]\npath = "{MODELS / "torus.obj"}"\n[render]\nwidth = 20\nheight = 10\nbackground = [0.5, 0.5, 0.5]\n')
    image = renderer.render(None, load_scene(scene_path))
    assert image.shape == (10, 20, 4)
    assert np.all(image[image[..., 3] == 0, :3] == 0.5)


def test_size_overrides_scene(tmp_path):
    scene = tmp_path / "s.json"
    scene.write_text('{"render": {"width": 64, "height": 64}}')
    out = tmp_path / "o.npy"
    code = main(["render", str(MODELS / "cube.obj"), "--scene", str(scene), "--size", "12x7", "-o", str(out)])
    assert code == 0
    assert np.load(out).shape == (7, 12, 4)


def test_glsl_dir_edits_change_the_output(tmp_path, renderer):
    import shutil

    from conftest import GLSL

    glsl = tmp_path / "glsl"
    shutil.copytree(GLSL, glsl)
    frag = glsl / "phong.frag"
    text = frag.read_text()
    assert text.count("o_color = vec4(result, 1.0);") == 1
    frag.write_text(text.replace("o_color = vec4(result, 1.0);", "o_color = vec4(0.5 * result, 1.0);"))
    out = tmp_path / "o.npy"
    code = main(["render", str(MODELS / "sphere_high.obj"), "--size", "16x16", "--glsl-dir", str(glsl), "-o", str(out)])
    assert code == 0
    edited = np.load(out)
    reference = renderer.render(MODELS / "sphere_high.obj", load_scene_default(16, 16))
    np.testing.assert_allclose(edited[..., :3], 0.5 * reference[..., :3], atol=1e-6)


@pytest.mark.parametrize("model, scene", [
    ("torus.obj", None), ("scene.glb", None), ("two_materials.obj", None),
    ("torus.obj", '[lighting]\nmodel = "fixed-function"\ntwo_sided = true\n[material.back]\ndiffuse = [0.9, 0.1, 0.1]\n'
                  '[[lights]]\ntype = "spot"\nposition = [0.0, 2.0, 2.0]\ndirection = [0.0, -1.0, -1.0]\n'
                  'spot_cutoff = 40.0\n[[lights]]\ntype = "directional"\ndirection = [-1.0, -1.0, -1.0]\n'),
    ("stl", None),
    ("torus.obj", '[material]\nior = 1.3\n'),
    ("torus.obj", '[environment]\nprocedural = "sky"\nbackground = true\n[material]\nreflectivity = 0.4\n'),
    ("sphere_low.obj", '[model]\nnormals = "flat"\n'),
    ("torus.obj", '[output]\nexposure = 0.7\ntone_map = "aces"\nencoding = "srgb"\n'),
])
def test_print_scene_writes_a_scene_that_draws_the_same_image(tmp_path, capsys, model, scene):
    # What an app needs to reproduce a harness image: the automatic camera and lights, the model
    # matrix with the up axis in it, the materials; printed as a scene file.
    import trimesh

    if model == "stl":  # a Z-up format: the automatic up turn must not be applied twice
        path = tmp_path / "box.stl"
        trimesh.creation.box(extents=(1.0, 2.0, 3.0)).export(path)
    else:
        path = MODELS / model
    shading = "glass" if scene and "ior" in scene else "phong"
    args = ["render", str(path), "--size", "40x32", "--shading", shading]
    if scene is not None:
        (tmp_path / "s.toml").write_text(scene)
        args += ["--scene", str(tmp_path / "s.toml")]
    assert main([*args, "-o", str(tmp_path / "a.npy"), "--print-scene"]) == 0
    (tmp_path / "resolved.toml").write_text(capsys.readouterr().out)
    assert main(["render", str(path), "--scene", str(tmp_path / "resolved.toml"), "--shading", shading,
                 "-o", str(tmp_path / "b.npy")]) == 0
    np.testing.assert_array_equal(np.load(tmp_path / "a.npy"), np.load(tmp_path / "b.npy"))
