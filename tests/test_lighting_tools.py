"""The tools with light types and the lighting models: which program draws, what check says,
the notes about a user's own files that lack an option the scene needs, and the pyrender peer."""

from __future__ import annotations

from dataclasses import replace

import math

import numpy as np
import pytest

from phongpack.cli import main
from phongpack.model.frame import lighting_summary, resolve_frame
from phongpack.model.meshes import load_mesh
from phongpack.model.scene import scene_from_dict
from phongpack.model.variants import Features
from phongpack.gl.notes import drawing_notes
from phongpack.model.program import ProgramSpec

from conftest import GLSL, MODELS

MIXED = {
    "lights": [
        {"type": "spot", "position": [0.0, 1.5, 1.5], "direction": [0.0, -1.0, -1.0], "spot_cutoff": 25.0,
         "spot_exponent": 4.0},
        {"type": "directional", "direction": [1.0, -1.0, -1.0], "diffuse": [0.3, 0.3, 0.5]},
        {"position": [-2.0, 1.0, 2.0]},
    ],
    "render": {"width": 48, "height": 48},
}


def write_scene(tmp_path, data: dict, name: str = "scene.toml"):
    """A TOML scene file of ``data`` (tables of scalars and lists, and [[lights]])."""
    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return f'"{v}"'
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)

    lines = []
    for section, body in data.items():
        if section == "lights":
            for light in body:
                lines.append("[[lights]]")
                lines += [f"{k} = {value(v)}" for k, v in light.items()]
            continue
        lines.append(f"[{section}]")
        lines += [f"{k} = {value(v)}" for k, v in body.items() if not isinstance(v, dict)]
        for sub, table in ((k, v) for k, v in body.items() if isinstance(v, dict)):
            lines.append(f"[{section}.{sub}]")
            lines += [f"{k} = {value(v)}" for k, v in table.items()]
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


def test_point_light_scenes_draw_the_plain_program(renderer):
    # Only a light that is not a point light turns PP_LIGHT_TYPES on: point-light scenes keep the
    # program (and the speed) they had; a spot of cut-off 180 is GL's point light.
    point = scene_from_dict({"lights": [{"position": [1.0, 1.0, 2.0]},
                                        {"type": "spot", "position": [0.0, 1.0, 2.0], "direction": [0.0, 0.0, -1.0],
                                         "spot_cutoff": 180.0}], "render": {"width": 16, "height": 16}})
    loaded, frame = renderer.resolve(MODELS / "sphere_low.obj", point)
    _, drawing = renderer.draw_frame(loaded, frame, ProgramSpec(shading="phong"))
    assert drawing.programs[0] is renderer.program("phong", lights=2)
    assert "u_light_type" not in drawing.programs[0]
    loaded, frame = renderer.resolve(MODELS / "sphere_low.obj", scene_from_dict(MIXED))
    _, drawing = renderer.draw_frame(loaded, frame, ProgramSpec(shading="phong"))
    assert drawing.programs[0] is renderer.program("phong", lights=3, features=Features(light_types=True))
    assert "u_light_type" in drawing.programs[0]


def test_lighting_summary_names_what_differs_from_the_default():
    loaded = load_mesh(MODELS / "cube.obj")
    plain = resolve_frame(loaded, scene_from_dict({"lights": [{"position": [1.0, 1.0, 1.0]}]}), 16)
    assert lighting_summary(plain) == "1 light"
    ff = scene_from_dict({**MIXED, "lighting": {"model": "fixed-function", "local_viewer": True, "two_sided": True}})
    assert lighting_summary(resolve_frame(loaded, ff, 16)) == (
        "3 lights (1 point, 1 directional, 1 spot), fixed-function local viewer, two-sided")


def test_check_passes_with_every_light_type_and_names_them(renderer, tmp_path, capsys):
    scene = write_scene(tmp_path, {**MIXED, "lighting": {"model": "fixed-function", "two_sided": True}})
    code = main(["check", str(MODELS / "torus.obj"), "--scene", str(scene), "--shading", "gouraud,phong",
                 "--visibility", "gpu"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "3 lights (1 point, 1 directional, 1 spot), fixed-function, two-sided, visibility gpu" in out
    assert [line.split()[-1] for line in out.splitlines() if line.startswith(("gouraud ", "phong "))] == ["pass"] * 2


def test_own_files_without_the_light_types_option_fail_check_with_a_note(renderer, tmp_path, capsys):
    # A drop-in copy as shipped has PP_LIGHT_TYPES off: a scene with a spot and a directional
    # light is drawn as point lights, check fails, and the note names the option to turn on.
    scene = write_scene(tmp_path, MIXED)
    files = ["--vertex", str(GLSL / "dist" / "330" / "phong.vert"), "--fragment", str(GLSL / "dist" / "330" / "phong.frag")]
    code = main(["check", str(MODELS / "torus.obj"), "--scene", str(scene), "--visibility", "gpu", *files])
    out = capsys.readouterr().out
    assert code == 1
    assert ("note: phong.vert + phong.frag reads no u_light_type, but the scene has directional or spot lights: "
            "drawn without, while the oracle draws them (turn on PP_LIGHT_TYPES in both files; if the files have it "
            "under a name of their own, map u_light_type to it)") in out
    # The same files with the option turned on, as docs/shaders.md says (a define after #version).
    for name in ("phong.vert", "phong.frag"):
        text = (GLSL / "dist" / "330" / name).read_text().replace("#version 330 core\n",
                                                                  "#version 330 core\n#define PP_LIGHT_TYPES 1\n", 1)
        (tmp_path / name).write_text(text)
    code = main(["check", str(MODELS / "torus.obj"), "--scene", str(scene), "--visibility", "gpu",
                 "--vertex", str(tmp_path / "phong.vert"), "--fragment", str(tmp_path / "phong.frag")])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "PP_LIGHT_TYPES" not in out


@pytest.mark.parametrize("option,scene_says", [("PP_FIXED_FUNCTION", 'lighting.model = "seed"'),
                                               ("PP_TWO_SIDED", "lighting.two_sided = false")])
def test_own_files_with_a_lighting_option_the_scene_lacks_get_a_note(renderer, tmp_path, capsys, option, scene_says):
    # The other way round: a copy with the option on, a scene without it (the default [lighting]).
    # Seen from inside the sphere every pixel is a back face, so two-sided lighting shows too.
    scene = write_scene(tmp_path, {"camera": {"eye": [0.0, 0.1, 0.0], "target": [0.0, 0.3, 1.0], "near": 0.01},
                                   "lights": [{"position": [0.0, 0.2, 0.1]}], "render": {"width": 24, "height": 24}})
    for name in ("phong.vert", "phong.frag"):
        text = (GLSL / "dist" / "330" / name).read_text().replace("#version 330 core\n",
                                                                  f"#version 330 core\n#define {option} 1\n", 1)
        (tmp_path / name).write_text(text)
    files = ["--vertex", str(tmp_path / "phong.vert"), "--fragment", str(tmp_path / "phong.frag")]
    code = main(["check", str(MODELS / "sphere_low.obj"), "--scene", str(scene), "--visibility", "gpu", *files])
    out = capsys.readouterr().out
    assert code == 1, out
    assert f"note: phong.vert + phong.frag has {option} on" in out and f"but the scene has {scene_says}" in out, out
    # The plain copy, as shipped, passes with no such note.
    plain = ["--vertex", str(GLSL / "dist" / "330" / "phong.vert"), "--fragment", str(GLSL / "dist" / "330" / "phong.frag")]
    code = main(["check", str(MODELS / "sphere_low.obj"), "--scene", str(scene), "--visibility", "gpu", *plain])
    out = capsys.readouterr().out
    assert code == 0 and option not in out, out


def test_fixed_function_notes_the_emission_map_it_does_not_draw(renderer):
    scene = scene_from_dict({"lighting": {"model": "fixed-function"}, "render": {"width": 24, "height": 24}})
    loaded, frame = renderer.resolve(load_mesh(MODELS / "scene.glb"), scene)
    notes = drawing_notes(renderer.draw_frame(loaded, frame, ProgramSpec(shading="phong"))[1])
    assert any("emission map not at all under the fixed-function model" in n for n in notes), notes
    assert not any("PP_EMISSION_MAP" in n for n in notes), notes  # no hint to turn on what the model lacks


def test_pyrender_gets_directional_and_spot_lights_aimed_their_way():
    pyrender = pytest.importorskip("pyrender")
    from phongpack.verify.peer import pyrender_scene

    loaded = load_mesh(MODELS / "cube.obj")
    scene = scene_from_dict({"lights": [
        {"type": "directional", "direction": [0.0, -2.0, 0.0]},
        {"type": "spot", "position": [0.0, 0.0, 3.0], "direction": [1.0, 0.0, -1.0], "spot_inner": 10.0,
         "spot_outer": 30.0}]})
    peer = pyrender_scene(loaded, resolve_frame(loaded, scene, 16))
    directional = [n for n in peer.light_nodes if isinstance(n.light, pyrender.DirectionalLight)]
    spot = [n for n in peer.light_nodes if isinstance(n.light, pyrender.SpotLight)]
    assert len(directional) == 1 and len(spot) == 1
    # pyrender's lights shine down their -z axis.
    np.testing.assert_allclose(-peer.get_pose(directional[0])[:3, 2], [0.0, -1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(-peer.get_pose(spot[0])[:3, 2], np.array([1.0, 0.0, -1.0]) / math.sqrt(2), atol=1e-12)
    np.testing.assert_allclose(peer.get_pose(spot[0])[:3, 3], [0.0, 0.0, 3.0])
    assert spot[0].light.outerConeAngle == pytest.approx(math.radians(30.0))
    assert spot[0].light.innerConeAngle == pytest.approx(math.radians(10.0))


def test_scenes_made_in_python_are_refused_as_scene_files_are():
    from phongpack.errors import SceneError
    from phongpack.model.scene import Light, Lighting, Material, Scene

    ff = Lighting(model="fixed-function")
    smooth = Light(type="spot", position=np.array([0.0, 0.0, 3.0]), spot_inner=5.0, spot_outer=10.0)
    # Refused when the Scene is built (validated once, not at every frame it draws).
    cases = [
        (dict(lights=(smooth,), lighting=ff), 'lights[0].spot_inner: not used by lighting.model = "fixed-function"'),
        (dict(material=Material(reflectivity=0.5), lighting=ff), "material.reflectivity: not used by"),
        (dict(back_material=Material()), "material.back: used only with [lighting] two_sided = true"),
    ]
    for values, message in cases:
        with pytest.raises(SceneError) as err:
            Scene(**values)
        assert str(err.value).startswith(message), err.value
    # The same through dataclasses.replace, which builds a new Scene too.
    with pytest.raises(SceneError, match="^material.reflectivity: not used by"):
        replace(Scene(lighting=ff), material=Material(reflectivity=0.5))


def test_a_point_or_spot_light_made_in_python_needs_a_position():
    from phongpack.errors import SceneError
    from phongpack.model.scene import Light

    for kind in ("point", "spot"):
        with pytest.raises(SceneError, match=f"^Light: position required for a {kind} light"):
            Light(type=kind, direction=np.array([0.0, 0.0, -1.0]), spot_cutoff=30.0)
    # A directional light has none: its unread position is zeros.
    np.testing.assert_array_equal(Light(type="directional").position, np.zeros(3))
