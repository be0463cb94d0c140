"""The output stage ([output]: exposure, tone map, encoding): the oracle against values worked by
hand, the GLSL against the oracle in every lit variant, check failing planted bugs, its bad input,
and the export that carries it into a user's copy."""

from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np
import pytest

from phongpack import Scene
from phongpack.choices import ENCODINGS, TONE_MAPS
from phongpack.cli import main
from phongpack.errors import SceneError
from phongpack.model.options import Features
from phongpack.model.program import ProgramSpec
from phongpack.model.scene import OUTPUT_MAX, Output, scene_from_dict
from phongpack.model.variants import LIT_VARIANTS, variant_features
from phongpack.reference import output as stage
from phongpack.verify.check import run_check

from conftest import GLSL, MODELS

SETTINGS = [(t, e) for t in TONE_MAPS for e in ENCODINGS]


def test_the_stage_by_hand():
    one = np.array([[1.0, 0.5, 0.0]])
    # Reinhard: x / (1 + x); exposure 2 first.
    np.testing.assert_allclose(stage.apply(one, Output(exposure=2.0, tone_map="reinhard")), [[2 / 3, 0.5, 0.0]],
                               rtol=1e-15)
    # ACES (Narkowicz): at x = 1, (2.51 + 0.03) / (2.43 + 0.59 + 0.14) = 2.54 / 3.16; at 0, 0; above
    # about 7.24 it reaches 1 and is clamped there.
    aces = stage.apply(np.array([[1.0, 0.0, 100.0]]), Output(tone_map="aces"))
    np.testing.assert_allclose(aces, [[2.54 / 3.16, 0.0, 1.0]], rtol=1e-15)
    # sRGB: 12.92 c to the knee, 1.055 c^(1/2.4) - 0.055 above: 0.5 -> 0.735356983...
    srgb = stage.apply(np.array([[0.5, 0.002, 1.0]]), Output(encoding="srgb"))
    np.testing.assert_allclose(srgb, [[1.055 * 0.5 ** (1 / 2.4) - 0.055, 12.92 * 0.002, 1.0]], rtol=1e-12)
    assert abs(srgb[0, 0] - 0.7353569830524495) < 1e-15
    # Clamped to [0, 65504] before the tone map: a negative is 0, a huge value 65504.
    np.testing.assert_array_equal(stage.apply(np.array([[-3.0, 1e30, 2.0]]), Output(exposure=1.0, tone_map="none",
                                                                                      encoding="linear")),
                                  [[0.0, OUTPUT_MAX, 2.0]])
    assert Output().identity and not Output(exposure=1.5).identity and not Output(encoding="srgb").identity


def test_every_step_is_non_decreasing_so_allowances_carry_exactly():
    rng = np.random.default_rng(7)
    colour = np.concatenate([rng.uniform(0, 2, (400, 3)), rng.uniform(0, 0.005, (100, 3))])
    allowance = rng.uniform(0, 0.01, len(colour))
    for tone_map, encoding in SETTINGS:
        out = Output(exposure=1.7, tone_map=tone_map, encoding=encoding)
        xs = np.linspace(0, 20, 200001)[:, None].repeat(3, axis=1)
        assert np.all(np.diff(stage.apply(xs, out)[:, 0]) >= 0), (tone_map, encoding)
        carried = stage.carry(colour, allowance, out)
        # Brute force: the most any channel moves for a lit value anywhere within the allowance.
        steps = np.linspace(-1, 1, 41)
        moved = np.max([np.abs(stage.apply(colour + s * allowance[:, None], out) - stage.apply(colour, out)).max(axis=1)
                        for s in steps], axis=0)
        assert np.all(carried >= moved - 1e-15) and np.all(carried <= moved * 1.0001 + 1e-15), (tone_map, encoding)
    assert not np.any(stage.carry(colour, np.zeros(len(colour)), Output(encoding="srgb")))


def test_the_glsl_states_the_oracles_constants():
    text = (GLSL / "chunks" / "output.glsl").read_text()
    assert float(re.search(r"const float PP_OUTPUT_MAX = ([0-9.]+);", text).group(1)) == OUTPUT_MAX
    a, b, c, d, e = stage.ACES
    assert f"(x * ({a} * x + {b})) / (x * ({c} * x + {d}) + {e})" in text
    assert f"greaterThan(c, vec3({stage.SRGB_KNEE}))" in text and "mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055" in text
    common = (GLSL / "chunks" / "common.glsl").read_text()
    for define in ("PP_OUTPUT", "PP_TONE_MAP", "PP_ENCODING"):
        assert re.search(rf"#ifndef {define}\n#define {define} 0\n", common), define
    # The defines' values are the table's: 0 none, 1 reinhard, 2 aces; 0 linear, 1 srgb.
    assert "#if PP_TONE_MAP == 1\n    return x / (1.0 + x);" in text and "#elif PP_TONE_MAP == 2" in text
    assert TONE_MAPS == ("none", "reinhard", "aces") and ENCODINGS == ("linear", "srgb")


def test_the_stage_is_on_only_where_it_changes_something_and_only_in_the_lit_variants():
    from phongpack.model.scene import Material
    from phongpack.model.variants import lighting_features

    plain = lighting_features((), scene_from_dict({}).lighting, Output())
    assert not plain.output and plain.tone_map == "none"
    asked = lighting_features((), scene_from_dict({}).lighting, Output(exposure=2.0, tone_map="aces", encoding="srgb"))
    assert asked.output and asked.tone_map == "aces" and asked.encoding == "srgb"
    for variant in LIT_VARIANTS:
        assert variant_features(variant, Features(), Material(), asked) == Features(output=True, tone_map="aces",
                                                                                    encoding="srgb")
    for variant in ("mirror", "glass", "dispersion"):
        assert variant_features(variant, Features(), Material(), asked) == Features()
    # An [output] table at its defaults is no stage.
    assert scene_from_dict({"output": {"exposure": 1.0, "tone_map": "none"}}).output.identity


@pytest.mark.parametrize("tone_map, encoding", SETTINGS)
def test_check_passes_every_lit_variant_under_each_setting(api_renderer, tone_map, encoding):
    # Exposure 1.6 puts the highlights above 1, where the tone maps bend; two-sided light types
    # and a textured, vertex-coloured model put every path's colour through the stage.
    data = {"output": {"exposure": 1.6, "tone_map": tone_map, "encoding": encoding}, "render": {"width": 40, "height": 32}}
    for model in ("torus.obj", "checker.obj", "colored.ply"):
        loaded, frame = api_renderer.resolve(MODELS / model, scene_from_dict(data))
        results = run_check(api_renderer, loaded, frame, list(LIT_VARIANTS), visibility_source="gpu")
        assert [r.passed for r in results] == [True] * 3, (model, [(r.variant, r.gated_max_abs) for r in results])
        assert all(r.drawing.wanted[0].output for r in results)


def test_the_stage_changes_the_image_as_the_oracle_says(renderer):
    # Not only the same as the oracle: different from the plain image by what the stage does.
    loaded, plain_frame = renderer.resolve(MODELS / "torus.obj", Scene(width=40, height=32))
    plain = renderer.render_frame(loaded, plain_frame, ProgramSpec(shading="phong"))
    for tone_map, encoding in SETTINGS[1:]:
        frame = replace(plain_frame, output=Output(exposure=1.6, tone_map=tone_map, encoding=encoding))
        image = renderer.render_frame(loaded, frame, ProgramSpec(shading="phong"))
        lit = plain[..., 3] > 0
        expected = stage.apply(plain[lit, :3].astype(np.float64), frame.output)
        assert np.abs(image[lit, :3] - expected).max() < 2e-5, (tone_map, encoding)
        assert np.abs(image[lit, :3] - plain[lit, :3]).max() > 0.05, (tone_map, encoding)


def test_the_fixed_function_model_and_two_sided_lighting_go_through_the_stage(renderer):
    data = {"output": {"exposure": 2.0, "tone_map": "reinhard", "encoding": "srgb"},
            "lighting": {"model": "fixed-function", "two_sided": True}, "render": {"width": 40, "height": 32},
            "lights": [{"position": [2.0, 2.0, 3.0]}, {"type": "spot", "position": [0.0, 2.0, 2.0],
                                                       "direction": [0.0, -1.0, -1.0], "spot_cutoff": 40.0}]}
    loaded, frame = renderer.resolve(MODELS / "scene.glb", scene_from_dict(data))
    results = run_check(renderer, loaded, frame, list(LIT_VARIANTS), visibility_source="gpu")
    assert [r.passed for r in results] == [True] * 3


@pytest.mark.slow
@pytest.mark.parametrize("name", ["exposure-0.3pct", "reinhard-denominator-0.3pct", "aces-constant-0.3pct",
                                  "srgb-exponent-2.2", "srgb-knee-at-0.031308"])
def test_every_output_mutant_fails_the_check(tmp_path, name):
    from phongpack import Renderer

    from mutants import OUTPUT_MUTANTS, make_mutant

    assert name in OUTPUT_MUTANTS
    tone_map = {"reinhard-denominator-0.3pct": "reinhard", "aces-constant-0.3pct": "aces"}.get(name, "none")
    encoding = "srgb" if name.startswith("srgb") else "linear"
    # The knee only matters in the dark: a dim scene puts many pixels below 0.031308.
    exposure = 0.05 if name == "srgb-knee-at-0.031308" else 1.5
    glsl = make_mutant(GLSL, tmp_path / "glsl", name)
    scene = scene_from_dict({"output": {"exposure": exposure, "tone_map": tone_map, "encoding": encoding},
                             "render": {"width": 64, "height": 48}})
    with Renderer(backend="egl", glsl_dir=glsl) as r:
        loaded, frame = r.resolve(MODELS / "torus.obj", scene)
        results = run_check(r, loaded, frame, list(LIT_VARIANTS), visibility_source="gpu")
    assert [res.passed for res in results] == [False, False, False], name
    # And the same scene passes the pack's own shaders: the bug, not the scene, fails it.
    with Renderer(backend="egl") as r:
        loaded, frame = r.resolve(MODELS / "torus.obj", scene)
        assert all(res.passed for res in run_check(r, loaded, frame, list(LIT_VARIANTS), visibility_source="gpu"))


def test_an_extreme_exposure_writes_no_nan_or_inf(renderer):
    for tone_map, encoding in SETTINGS:
        scene = scene_from_dict({"output": {"exposure": OUTPUT_MAX, "tone_map": tone_map, "encoding": encoding},
                                 "material": {"emission": [1e30, 0.0, 1.0]}, "render": {"width": 24, "height": 20}})
        image = renderer.render(MODELS / "torus.obj", scene, shading="blinn-phong")
        assert np.all(np.isfinite(image)), (tone_map, encoding)
        lit = image[..., 3] > 0
        assert image[lit, 0].max() <= stage.apply(np.array([[OUTPUT_MAX] * 3]), scene.output)[0, 0] * (1 + 1e-6)


@pytest.mark.parametrize("text, message", [
    ("exposure = -1.0", "output.exposure: expected a finite number > 0 and <= 65504; got -1.0"),
    ("exposure = 0", "output.exposure: expected a finite number > 0 and <= 65504; got 0"),
    ("exposure = nan", "output.exposure: expected a finite number > 0 and <= 65504; got NaN"),
    ("exposure = 1e9", "output.exposure: expected a finite number > 0 and <= 65504; got 1000000000.0"),
    ('exposure = "2"', 'output.exposure: expected a finite number > 0 and <= 65504; got "2"'),
    ('tone_map = "filmic"', "output.tone_map: expected one of 'none', 'reinhard', 'aces'; got \"filmic\""),
    ('encoding = "gamma22"', "output.encoding: expected one of 'linear', 'srgb'; got \"gamma22\""),
    ("exposur = 2.0", "output.exposur: unknown key"),
    ("exposure = 1e-300", "output.exposure: expected a finite number > 0 and <= 65504, at least 1.175e-38 (a float's "
                          "smallest normal); got 1e-300"),
])
def test_bad_output_values_are_one_line(tmp_path, capsys, text, message):
    scene = tmp_path / "s.toml"
    scene.write_text(f"[output]\n{text}\n")
    out = tmp_path / "o.png"
    assert main(["render", str(MODELS / "cube.obj"), "--scene", str(scene), "--size", "8x8", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not out.exists()


def test_an_output_made_in_python_is_checked_as_the_file_is():
    with pytest.raises(SceneError, match=r"output.tone_map: expected one of 'none', 'reinhard', 'aces'; got \"Aces\""):
        Scene(output=Output(tone_map="Aces"))
    with pytest.raises(SceneError, match="output.exposure: expected a finite number > 0"):
        Scene(output=Output(exposure=math.inf))
    with pytest.raises(SceneError, match="output: expected a phongpack Output; got dict"):
        Scene(output={"exposure": 2.0})


def test_encoding_twice_and_a_peer_without_the_stage_are_refused(tmp_path, capsys):
    scene = tmp_path / "s.toml"
    scene.write_text('[output]\nencoding = "srgb"\n')
    out = tmp_path / "o.png"
    assert main(["render", str(MODELS / "cube.obj"), "--scene", str(scene), "--srgb", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--srgb: the program encodes sRGB already (its output stage: the scene's" in err
    assert not out.exists()
    # An environment variant has no stage: encoded once, by --srgb.
    assert main(["render", str(MODELS / "cube.obj"), "--scene", str(scene), "--srgb", "--shading", "mirror",
                 "-o", str(out)]) == 0 and out.exists()
    out.unlink()
    # An export with --encoding srgb under a scene without [output]: the program table says so.
    export = tmp_path / "e"
    assert main(["export", "phong", "--out", str(export), "--option", "output", "--encoding", "srgb"]) == 0
    capsys.readouterr()
    assert main(["render", str(MODELS / "cube.obj"), "--program", str(export / "phong.toml"), "--srgb",
                 "-o", str(out)]) == 2
    assert "--srgb: the program encodes sRGB already (its output stage: the export's --encoding srgb)" in \
        capsys.readouterr().err and not out.exists()
    grid = tmp_path / "grid.png"
    assert main(["compare", str(MODELS / "cube.obj"), "--scene", str(scene), "--pyrender", "-o", str(grid)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--pyrender: pyrender has no output stage" in err and not grid.exists()


def test_the_files_without_the_stage_get_a_note_and_the_oracle_still_applies_it(renderer, tmp_path):
    # Drop-in files compiled as they are: the plain dist copy under a scene with [output] is drawn
    # without the stage, and the note names the option to turn on.
    from phongpack.gl.notes import drawing_notes
    from phongpack.model.program import files_spec

    dist = GLSL / "dist" / ("300es" if renderer.api == "gles" else "330")
    spec = files_spec(dist / "phong.vert", dist / "phong.frag", shading="phong")
    loaded, frame = renderer.resolve(MODELS / "torus.obj", scene_from_dict({"output": {"exposure": 2.0},
                                                                             "render": {"width": 16, "height": 16}}))
    _, drawing = renderer.draw_frame(loaded, frame, spec)
    assert any("reads no u_exposure, but the scene has an output stage ([output])" in n and "PP_OUTPUT" in n
               for n in drawing_notes(drawing))


def test_an_exports_compiled_tone_map_is_named_when_the_scene_asks_another(tmp_path, capsys):
    # The tone map and encoding are compiled into an export, so no name shows them: its program
    # table records them, and a scene asking another gets a note naming the flag to export with.
    out = tmp_path / "e"
    assert main(["export", "phong", "--out", str(out), "--option", "output", "--tone-map", "aces"]) == 0
    for tone_map, note in (("aces", False), ("reinhard", True)):
        scene = tmp_path / f"{tone_map}.toml"
        scene.write_text(f'[output]\nexposure = 1.2\ntone_map = "{tone_map}"\n')
        capsys.readouterr()
        code = main(["check", str(MODELS / "torus.obj"), "--program", str(out / "phong.toml"), "--scene", str(scene),
                     "--size", "48x40"])
        text = capsys.readouterr().out
        assert code == (1 if note else 0), text
        assert ("was exported with tone_map aces, but the scene's [output] has tone_map = \"reinhard\"" in text
                and "export again with tone_map reinhard" in text) == note, text
