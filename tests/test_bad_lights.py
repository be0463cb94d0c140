"""Bad light types, cones and [lighting] keys: one line on stderr naming the field and what was
expected, exit 2, no traceback, nothing written (the pattern of test_bad_input.py)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from phongpack.cli import main
from phongpack.model.scene import load_scene

from conftest import MODELS, ROOT
from test_bad_input import scene_file

QUAD = str(MODELS / "quad.obj")
SPHERE = str(MODELS / "sphere_low.obj")

POS = "position = [0.0, 0.0, 2.0]\n"
DIR = "direction = [0.0, 0.0, -1.0]\n"
SPOT = "[[lights]]\ntype = \"spot\"\n" + POS + DIR
DIRECTIONAL = "[[lights]]\ntype = \"directional\"\n"
FF = "[lighting]\nmodel = \"fixed-function\"\n"
TWO = "[lighting]\ntwo_sided = true\n"

# (name, scene text, the whole message after "<scene>: ")
CASES = [
    ("cutoff-91", SPOT + "spot_cutoff = 91\n",
     "lights[0].spot_cutoff: expected degrees from 0 to 90, or exactly 180 (no cone, as GL_SPOT_CUTOFF); got 91"),
    ("cutoff-negative", SPOT + "spot_cutoff = -1\n",
     "lights[0].spot_cutoff: expected degrees from 0 to 90, or exactly 180 (no cone, as GL_SPOT_CUTOFF); got -1"),
    ("cutoff-179", SPOT + "spot_cutoff = 179.9\n",
     "lights[0].spot_cutoff: expected degrees from 0 to 90, or exactly 180 (no cone, as GL_SPOT_CUTOFF); got 179.9"),
    ("cutoff-string", SPOT + "spot_cutoff = \"wide\"\n",
     "lights[0].spot_cutoff: expected degrees from 0 to 90, or exactly 180 (no cone, as GL_SPOT_CUTOFF); got \"wide\""),
    ("spot-zero-direction", "[[lights]]\ntype = \"spot\"\n" + POS + "direction = [0, 0, 0]\nspot_cutoff = 30\n",
     "lights[0].direction: expected a direction of nonzero length (the way the light travels); got [0, 0, 0]"),
    ("directional-zero-direction", DIRECTIONAL + "direction = [0.0, 0.0, 0.0]\n",
     "lights[0].direction: expected a direction of nonzero length (the way the light travels); got [0.0, 0.0, 0.0]"),
    ("directional-nan-direction", DIRECTIONAL + "direction = [nan, 0, 1]\n",
     "lights[0].direction: expected 3 finite numbers; got [NaN, 0, 1]"),
    ("unknown-type", "[[lights]]\ntype = \"area\"\n" + POS,
     "lights[0].type: expected one of 'point', 'directional', 'spot'; got \"area\""),
    ("point-with-direction", "[[lights]]\n" + POS + DIR,
     "lights[0].direction: not a key of a point light (a point light shines every way from its position); "
     "set lights[0].type to the light's type or remove direction"),
    ("point-with-spot-cutoff", "[[lights]]\n" + POS + "spot_cutoff = 30\n",
     "lights[0].spot_cutoff: not a key of a point light (a point light shines every way from its position); "
     "set lights[0].type to the light's type or remove spot_cutoff"),
    ("directional-with-position", "[[lights]]\n" + POS + DIRECTIONAL + DIR + POS.replace("0.0, 0.0", "1.0, 1.0"),
     "lights[1].position: not a key of a directional light (a directional light has only a direction: no position, "
     "no attenuation); set lights[1].type to the light's type or remove position"),
    ("directional-with-attenuation", DIRECTIONAL + DIR + "attenuation = [1, 0, 0]\n",
     "lights[0].attenuation: not a key of a directional light (a directional light has only a direction: no "
     "position, no attenuation); set lights[0].type to the light's type or remove attenuation"),
    ("exponent-negative", SPOT + "spot_cutoff = 30\nspot_exponent = -1\n",
     "lights[0].spot_exponent: expected a finite number >= 0 and <= 128; got -1"),
    ("exponent-above-128", SPOT + "spot_cutoff = 30\nspot_exponent = 128.5\n",
     "lights[0].spot_exponent: expected a finite number >= 0 and <= 128; got 128.5"),
    ("exponent-without-cutoff", SPOT + "spot_exponent = 2\n",
     "lights[0].spot_cutoff: required with spot_exponent (degrees, 0 to 90, or 180 for no cone)"),
    ("inner-equals-outer", SPOT + "spot_inner = 20\nspot_outer = 20\n",
     "lights[0].spot_inner: expected degrees >= 0 and below spot_outer (20); got 20"),
    ("inner-above-outer", SPOT + "spot_inner = 25\nspot_outer = 20\n",
     "lights[0].spot_inner: expected degrees >= 0 and below spot_outer (20); got 25"),
    ("outer-above-90", SPOT + "spot_inner = 20\nspot_outer = 91\n",
     "lights[0].spot_outer: expected a finite number > 0 and <= 90; got 91"),
    ("only-inner", SPOT + "spot_inner = 20\n",
     "lights[0].spot_outer: required with spot_inner (the smooth cone needs both, degrees)"),
    ("only-outer", SPOT + "spot_outer = 20\n",
     "lights[0].spot_inner: required with spot_outer (the smooth cone needs both, degrees)"),
    ("both-cone-forms", SPOT + "spot_cutoff = 30\nspot_inner = 10\nspot_outer = 20\n",
     "lights[0].spot_inner: a spot has GL's cone (spot_cutoff, spot_exponent) or the smooth cone (spot_inner, "
     "spot_outer), not both; got spot_cutoff and spot_inner and spot_outer"),
    ("spot-without-cone", SPOT,
     "lights[0].spot_cutoff: required for a spot light (degrees, 0 to 90), or give spot_inner and spot_outer"),
    ("directional-without-direction", DIRECTIONAL + "diffuse = [1, 1, 1]\n",
     "lights[0].direction: required for a directional light (3 finite numbers, the way the light travels, not "
     "all zero)"),
    ("spot-without-position", "[[lights]]\ntype = \"spot\"\n" + DIR + "spot_cutoff = 30\n",
     "lights[0].position: required for a spot light (3 finite numbers, world space)"),
    ("fixed-function-smooth-cone", FF + SPOT + "spot_inner = 10\nspot_outer = 20\n",
     "lights[0].spot_inner: not used by lighting.model = \"fixed-function\" (GL's spot is spot_cutoff and "
     "spot_exponent); give spot_cutoff instead, or use the seed model"),
    ("fixed-function-reflectivity", FF + "[material]\nreflectivity = 0.5\n",
     "material.reflectivity: not used by lighting.model = \"fixed-function\" (OpenGL 1.x lighting has no mirror "
     "term); remove it or use the seed model"),
    ("fixed-function-shininess-129", FF + "[material]\nshininess = 129\n",
     "material.shininess: expected a finite number >= 0 and <= 128 under lighting.model = \"fixed-function\" "
     "(GL_SHININESS); got 129"),
    ("fixed-function-back-shininess", FF + "two_sided = true\n[material.back]\nshininess = 200.5\n",
     "material.back.shininess: expected a finite number >= 0 and <= 128 under lighting.model = \"fixed-function\" "
     "(GL_SHININESS); got 200.5"),
    ("seed-ambient", "[lighting]\nambient = [0.1, 0.1, 0.1]\n",
     "lighting.ambient: used only by lighting.model = \"fixed-function\" (the seed model has no global ambient); "
     "set model or remove ambient"),
    ("seed-local-viewer", "[lighting]\nmodel = \"seed\"\nlocal_viewer = true\n",
     "lighting.local_viewer: used only by lighting.model = \"fixed-function\" (the seed model has a local viewer "
     "always); set model or remove local_viewer"),
    ("back-without-two-sided", "[material.back]\ndiffuse = [1, 0, 0]\n",
     "material.back.diffuse: used only with [lighting] two_sided = true (back faces are otherwise lit with the "
     "front material); set two_sided or remove [material.back]"),
    ("back-with-two-sided-false", "[lighting]\ntwo_sided = false\n[material.back]\n",
     "material.back: used only with [lighting] two_sided = true (back faces are otherwise lit with the front "
     "material); set two_sided or remove [material.back]"),
    ("lighting-unknown-key", "[lighting]\ntwosided = true\n", "lighting.twosided: unknown key; did you mean 'two_sided'?"),
    ("back-unknown-key", TWO + "[material.back]\ndifuse = [1, 1, 1]\n",
     "material.back.difuse: unknown key; did you mean 'diffuse'?"),
    ("back-optics-key", TWO + "[material.back]\nreflectivity = 0.5\n",
     "material.back.reflectivity: unknown key; expected one of ambient, diffuse, emission, shininess, specular"),
    ("two-sided-number", "[lighting]\ntwo_sided = 1\n", "lighting.two_sided: expected true or false; got 1"),
    ("two-sided-string", "[lighting]\ntwo_sided = \"yes\"\n", "lighting.two_sided: expected true or false; got \"yes\""),
    ("local-viewer-number", FF + "local_viewer = 0\n", "lighting.local_viewer: expected true or false; got 0"),
    ("unknown-model", "[lighting]\nmodel = \"phong\"\n",
     "lighting.model: expected one of 'seed', 'fixed-function'; got \"phong\""),
    ("negative-model-ambient", FF + "ambient = [-1, 0, 0]\n",
     "lighting.ambient: expected 3 finite numbers >= 0; got [-1, 0, 0]"),
    ("lighting-not-a-table", "lighting = 3\n", "lighting: expected a table; got 3"),
]


COMMANDS = {
    "render": lambda scene, tmp: ["render", QUAD, "--scene", scene, "--size", "8x8", "-o", str(tmp / "o.png")],
    "check": lambda scene, tmp: ["check", SPHERE, "--scene", scene, "--size", "8x8", "--report", str(tmp / "report")],
}


@pytest.mark.parametrize("name,text,message", CASES, ids=[c[0] for c in CASES])
def test_bad_light_or_lighting(tmp_path, capsys, name, text, message):
    scene = scene_file(tmp_path, text)
    code = main(COMMANDS["render"](scene, tmp_path))
    err = capsys.readouterr().err
    assert code == 2
    assert err == f"phongpack: error: {scene}: {message}\n"
    assert list(tmp_path.iterdir()) == [tmp_path / "s.toml"]  # no image, not even a half-written one


@pytest.mark.parametrize("name", ["cutoff-91", "both-cone-forms", "fixed-function-shininess-129",
                                  "back-without-two-sided", "seed-local-viewer"])
def test_check_refuses_the_same_scenes(tmp_path, capsys, name):
    text, message = next((t, m) for n, t, m in CASES if n == name)
    scene = scene_file(tmp_path, text)
    code = main(COMMANDS["check"](scene, tmp_path))
    err = capsys.readouterr().err
    assert code == 2
    assert err == f"phongpack: error: {scene}: {message}\n"
    assert list(tmp_path.iterdir()) == [tmp_path / "s.toml"]  # no report folder


@pytest.mark.slow  # runs another program (a subprocess or a -j worker pool)
def test_real_process_one_line_no_traceback(tmp_path):
    scene = scene_file(tmp_path, SPOT + "spot_inner = 20\nspot_outer = 91\n")
    result = subprocess.run([sys.executable, "-m", "phongpack", "render", QUAD, "--scene", scene, "-o",
                             str(tmp_path / "o.png")], capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 2
    assert result.stderr == (f"phongpack: error: {scene}: lights[0].spot_outer: expected a finite number > 0 and "
                             "<= 90; got 91\n")
    assert list(tmp_path.iterdir()) == [Path(scene)]


def model_with_shininess(tmp_path: Path, ns: float) -> str:
    """two_materials.obj beside a copy of its .mtl whose 'red' material has Ns ``ns``."""
    mtl = (MODELS / "two_materials.mtl").read_text()
    assert "Ns 20" in mtl
    (tmp_path / "two_materials.mtl").write_text(mtl.replace("Ns 20", f"Ns {ns:g}"))
    (tmp_path / "two_materials.obj").write_text((MODELS / "two_materials.obj").read_text())
    return str(tmp_path / "two_materials.obj")


def test_a_model_files_shininess_above_128_is_named_with_the_key_that_overrides_it(tmp_path, capsys):
    model = model_with_shininess(tmp_path, 200)
    scene = scene_file(tmp_path, FF)
    out = tmp_path / "o.png"
    code = main(["render", model, "--scene", scene, "--size", "8x8", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert err == ("phongpack: error: material.shininess (material 'red' of the model file): expected a finite "
                   "number >= 0 and <= 128 under lighting.model = \"fixed-function\" (GL_SHININESS); got 200; "
                   "give [material] shininess to override it\n")
    assert not out.exists()
    # The hint works: the scene's own shininess replaces the file's, and the seed model takes 200.
    for text in (FF + "[material]\nshininess = 50\n", ""):
        code = main(["render", model, "--scene", scene_file(tmp_path, text), "--size", "8x8", "--overwrite",
                     "-o", str(out)])
        assert code == 0 and out.exists()
        capsys.readouterr()


@pytest.mark.parametrize("cutoff,kind,cone", [
    (180, "point", (0.0, 0.0, 0.0)),  # GL's "no cone": drawn as a point light
    (90, "spot", (0.0, 0.0, 3.0)),    # cos 90 = 0: the half-space in front of the spot
    (0, "spot", (1.0, 1.0, 3.0)),     # a cone of zero width (only the axis itself is lit)
])
def test_cutoff_limits_are_accepted(tmp_path, capsys, cutoff, kind, cone):
    scene = scene_file(tmp_path, SPOT + f"spot_cutoff = {cutoff}\nspot_exponent = 3\n")
    light = load_scene(scene).lights[0]
    assert light.kind == kind
    np.testing.assert_allclose(light.cone, cone, atol=1e-15)
    out = tmp_path / "o.png"
    assert main(["render", QUAD, "--scene", scene, "--size", "8x8", "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_gl_limits_are_accepted_under_fixed_function(tmp_path, capsys):
    """128 is GL's own bound for the exponent and the shininess: accepted, not refused."""
    scene = load_scene(scene_file(tmp_path, FF + "two_sided = true\n[material]\nshininess = 128\n"
                                  "[material.back]\nshininess = 128\n" + SPOT + "spot_cutoff = 45\nspot_exponent = 128\n"))
    assert scene.material.shininess == 128 and scene.back_material.shininess == 128
    assert scene.lights[0].cone[2] == 128


def test_every_hint_names_a_real_key():
    """Each "set X" / "remove X" / "give X" in the messages above names a key the scene has."""
    import re

    from phongpack.model import scene as s

    keys = s._LIGHT_KEYS | s._LIGHTING_KEYS | set(s.MATERIAL_KEYS) | {"[material.back]", "[material]"}
    named = []
    for _, _, message in CASES:
        for verb, key in re.findall(r"\b(set|remove|give) (\S+?)(?:[ ;,)]|$)", message):
            if key == "it":  # "remove it": the field the message starts with
                continue
            key = key.removeprefix("lights[0].").removeprefix("lights[1].")
            named.append(key)
            assert key in keys, (verb, key, message)
    assert {"type", "direction", "model", "ambient", "two_sided", "[material.back]"} <= set(named)


@pytest.mark.parametrize("light,message", [
    (dict(type="area", position=np.ones(3)), "lights[1].type: expected one of 'point', 'directional', 'spot'; got 'area'"),
    (dict(type="directional", direction=np.zeros(3)),
     "lights[1].direction: expected a direction of nonzero length (the way the light travels); got [0.0, 0.0, 0.0]"),
    (dict(type="spot", position=np.ones(3), direction=np.array([0.0, np.nan, 1.0]), spot_cutoff=30.0),
     "lights[1].direction: expected a direction of nonzero length (the way the light travels); got [0.0, nan, 1.0]"),
    (dict(type="spot", position=np.ones(3), spot_inner=10.0),  # else drawn as a point light (cut-off 180)
     "lights[1].spot_outer: required with spot_inner (the smooth cone needs both, degrees)"),
    (dict(type="spot", position=np.ones(3), spot_inner=30.0, spot_outer=20.0),
     "lights[1].spot_inner: expected degrees >= 0 and below spot_outer (20); got 30.0"),
    (dict(type="spot", position=np.ones(3), spot_cutoff=120.0),
     "lights[1].spot_cutoff: expected degrees from 0 to 90, or exactly 180 (no cone, as GL_SPOT_CUTOFF); got 120.0"),
    (dict(type="spot", position=np.ones(3), spot_cutoff=30.0, spot_exponent=-1.0),
     "lights[1].spot_exponent: expected a finite number >= 0 and <= 128; got -1.0"),
], ids=["unknown-type", "zero-direction", "nan-direction", "inner-alone", "inner-above-outer", "cutoff-120",
        "exponent-negative"])
def test_lights_made_in_python_are_refused_naming_the_field(light, message):
    """A Scene built in Python is not parsed: building it refuses a light type the shaders do not
    know (no KeyError later), a direction of no length (no NaN axis) and a cone a scene file could
    not give, with the line the file would get; once built, it is not checked again per frame."""
    from phongpack import Light, Scene
    from phongpack.errors import PhongpackError

    lights = (Light(position=np.array([0.0, 0.0, 2.0])), Light(**light))
    with pytest.raises(PhongpackError) as exc:
        Scene(lights=lights, width=8, height=8)
    assert str(exc.value) == message


@pytest.mark.parametrize("lighting,message", [
    (dict(model="fixed function"), "lighting.model: expected one of 'seed', 'fixed-function'; got 'fixed function'"),
    (dict(local_viewer=True), 'lighting.local_viewer: used only by lighting.model = "fixed-function" (the seed '
                              "model has a local viewer always); set model or remove local_viewer"),
], ids=["model-typo", "seed-local-viewer"])
def test_lighting_made_in_python_is_refused_naming_the_field(lighting, message):
    """A Lighting built in Python: a misspelt model would otherwise draw the seed model silently.
    Refused when the Scene holding it is built."""
    from phongpack import Scene
    from phongpack.errors import PhongpackError
    from phongpack.model.scene import Lighting

    with pytest.raises(PhongpackError) as exc:
        Scene(lighting=Lighting(**lighting), width=8, height=8)
    assert str(exc.value) == message


def test_a_point_light_made_in_python_with_no_direction_draws_as_a_point_light(gl_renderer):
    """direction = 0 is refused on a directional or spot light; a point light never reads it, and
    u_light_direction gets zeros for it, not NaN (with a warning) from normalising nothing."""
    import warnings

    from phongpack import Light, Scene, oracle

    common = dict(position=np.array([0.5, 0.5, 2.0]))
    spot = Light(type="spot", position=np.array([0.0, 0.0, 3.0]), direction=np.array([0.0, 0.0, -1.0]), spot_cutoff=30.0)
    lights = [(Light(direction=np.zeros(3), **common), spot), (Light(**common), spot)]
    images = []
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert Light(direction=np.zeros(3), **common).axis.tolist() == [0.0, 0.0, 0.0]
        for pair in lights:  # the spot turns PP_LIGHT_TYPES on: u_light_direction is uploaded
            images.append(gl_renderer.render(SPHERE, Scene(lights=pair, width=16, height=16)))
        oracle.render(SPHERE, Scene(lights=lights[0], width=16, height=16))
    assert images[0][..., 3].sum() > 50
    np.testing.assert_array_equal(images[0], images[1])


@pytest.mark.parametrize("values,message", [
    (dict(material="shininess"), "material.shininess: expected a finite number >= 0; got -5.0"),
    (dict(material="diffuse"), "material.diffuse: expected 3 finite numbers >= 0; got [NaN, 0.0, 0.0]"),
    (dict(back="emission"), "material.back.emission: expected 3 finite numbers >= 0; got [-1.0, 0.0, 0.0]"),
    (dict(camera="target"), "camera.target: expected a point other than camera.eye; got [0.0, 0.0, 3.0]"),
    (dict(camera="near"), "camera.near: expected a finite number > 0; got 0.0"),
], ids=["shininess", "nan-diffuse", "back-emission", "eye-is-target", "near-zero"])
def test_materials_and_cameras_made_in_python_are_refused_when_the_scene_is_built(values, message):
    """They would otherwise draw garbage or NaN (a negative shininess, a NaN colour, eye ==
    target): the scene file's lines, at Scene(...)."""
    from phongpack import Camera, Material, Scene
    from phongpack.errors import SceneError
    from phongpack.model.scene import Lighting

    bad = {"shininess": Material(shininess=-5.0), "diffuse": Material(diffuse=np.array([np.nan, 0.0, 0.0])),
           "emission": Material(emission=np.array([-1.0, 0.0, 0.0])),
           "target": Camera(eye=np.array([0.0, 0.0, 3.0]), target=np.array([0.0, 0.0, 3.0]), up=np.array([0.0, 1.0, 0.0])),
           "near": Camera(eye=np.array([0.0, 0.0, 3.0]), target=np.zeros(3), up=np.array([0.0, 1.0, 0.0]), near=0.0)}
    kwargs = {}
    for field, name in values.items():
        if field == "back":
            kwargs.update(back_material=bad[name], lighting=Lighting(two_sided=True))
        else:
            kwargs[field] = bad[name]
    with pytest.raises(SceneError) as exc:
        Scene(**kwargs)
    assert str(exc.value) == message


@pytest.mark.parametrize("light,message", [
    (dict(position=np.array([0.0, 0.0, 2.0]), diffuse=np.array([-1.0, 0.0, 0.0])),
     "lights[0].diffuse: expected 3 finite numbers >= 0; got [-1.0, 0.0, 0.0]"),
    (dict(position=np.array([0.0, 0.0, 2.0]), attenuation=np.zeros(3)),
     "lights[0].attenuation: expected 3 numbers >= 0, not all zero; got [0.0, 0.0, 0.0]"),
    (dict(position=np.array([np.inf, 0.0, 2.0])), "lights[0].position: expected 3 finite numbers; got [Infinity, 0.0, 2.0]"),
], ids=["negative-diffuse", "zero-attenuation", "infinite-position"])
def test_light_values_made_in_python_are_refused_when_the_scene_is_built(light, message):
    from phongpack import Light, Scene
    from phongpack.errors import SceneError

    with pytest.raises(SceneError) as exc:
        Scene(lights=(Light(**light),))
    assert str(exc.value) == message
