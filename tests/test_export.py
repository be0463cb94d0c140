"""phongpack export: one variant's two files for an app, options folded in, the app's names, and
the same pixels as the pack's own program (every variant, every option combination, both APIs)."""

from __future__ import annotations

import itertools
import re

import numpy as np
import pytest

from phongpack.cli import main
from phongpack.errors import PhongpackError
from phongpack.gl.export import EXPORT_OPTIONS, ExportSpec, check_export, export_texts, light_limit, write_export
from phongpack.model.options import Features
from phongpack.model.program import load_program_table
from phongpack.model.variants import ENVIRONMENT_VARIANTS, VARIANTS

from conftest import MODELS, ROOT, option_scene

RENAMES = (("u_eye", "cameraPosition"), ("a_position", "position"), ("u_model", "modelMatrix"))


def combinations(variant: str) -> list[tuple[str, ...]]:
    """Every set of export options ``variant`` takes (the ones ExportSpec refuses left out)."""
    if variant in ENVIRONMENT_VARIANTS:
        return [()]
    names = [n for n, o in EXPORT_OPTIONS.items() if o.variants is None or variant in o.variants]
    out = []
    for k in range(len(names) + 1):
        for combo in itertools.combinations(names, k):
            try:
                ExportSpec(variant, options=combo).features()
            except PhongpackError:
                continue
            out.append(combo)
    return out


def scene_for(variant: str, features: Features):
    """A small scene that exercises what ``features`` turn on (conftest.option_scene)."""
    return option_scene(variant, features, 24, 20)


def test_every_variant_takes_its_option_combinations():
    counts = {v: len(combinations(v)) for v in VARIANTS}
    # 9 options; gouraud reads no reflection; the fixed-function model takes no emission map or mirror.
    assert counts == {"gouraud": 2 * (64 + 32), "phong": 2 * (128 + 32), "blinn-phong": 2 * (128 + 32), "mirror": 1,
                      "glass": 1, "dispersion": 1}


@pytest.mark.long  # 1,670 programs compiled (37 s on 2 cores): the long tier
@pytest.mark.slow
@pytest.mark.parametrize("variant", list(VARIANTS))
def test_an_export_draws_the_packs_pixels_for_every_option_combination(api_renderer, tmp_path, variant):
    r = api_renderer
    loaded = None
    for combo in combinations(variant):
        # Under the fixed-function model the viewer is u_viewer, and u_eye is not in the export.
        renames = tuple((o, y) for o, y in RENAMES if not (o == "u_eye" and "fixed-function" in combo))
        spec = ExportSpec(variant, r.api, max_lights=4, options=combo, renames=renames)
        features = spec.features()
        folder = tmp_path / ("-".join(combo) or "plain")
        write_export(spec, folder)
        program, api = load_program_table(folder / f"{variant}.toml")
        assert api == r.api and program.shading == variant
        scene = scene_for(variant, features)
        loaded, frame = r.resolve(MODELS / "scene.glb", scene)
        expected = r.render_frame(loaded, frame, r.program(variant, lights=4, features=features))
        np.testing.assert_array_equal(r.render_frame(loaded, frame, program), expected, err_msg=str(combo))


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_an_export_with_every_option_draws_the_packs_pixels(api_renderer, tmp_path, variant):
    # The fast tier's share of the test above: the plain export and the one with the most options.
    r = api_renderer
    for combo in dict.fromkeys((combinations(variant)[0], max(combinations(variant), key=len))):
        renames = tuple((o, y) for o, y in RENAMES if not (o == "u_eye" and "fixed-function" in combo))
        spec = ExportSpec(variant, r.api, max_lights=4, options=combo, renames=renames)
        folder = tmp_path / ("-".join(combo) or "plain")
        write_export(spec, folder)
        program, api = load_program_table(folder / f"{variant}.toml")
        assert api == r.api and dict(program.interface.uniforms) == {o: y for o, y in renames if o.startswith("u_")}
        loaded, frame = r.resolve(MODELS / "scene.glb", scene_for(variant, spec.features()))
        expected = r.render_frame(loaded, frame, r.program(variant, lights=4, features=spec.features()))
        np.testing.assert_array_equal(r.render_frame(loaded, frame, program), expected)


@pytest.mark.parametrize("variant", ["gouraud", "phong", "blinn-phong"])
def test_an_export_of_each_output_setting_draws_the_packs_pixels(api_renderer, tmp_path, variant):
    # --option output with each tone map and encoding: the stage compiled in, u_exposure renamed,
    # bit for bit the pack's variant under the scene's [output]; export --check holds them too.
    r = api_renderer
    for tone_map in ("none", "reinhard", "aces"):
        for encoding in ("linear", "srgb"):
            spec = ExportSpec(variant, r.api, max_lights=4, options=("output",), renames=(("u_exposure", "exposure"),),
                              tone_map=tone_map, encoding=encoding)
            folder = tmp_path / f"{tone_map}-{encoding}"
            write_export(spec, folder)
            assert check_export(folder) == []
            text = (folder / f"{variant}.frag").read_text()
            body = "\n".join(text.splitlines()[2:])  # below the header, which names the command
            assert "uniform float exposure;" in body and "u_exposure" not in body
            assert ("2.51 * x" in body) == (tone_map == "aces") and ("pow(c, vec3(1.0 / 2.4))" in body) == (encoding == "srgb")
            program, _ = load_program_table(folder / f"{variant}.toml")
            features = spec.features()
            assert (features.output, features.tone_map, features.encoding) == (True, tone_map, encoding)
            loaded, frame = r.resolve(MODELS / "scene.glb", scene_for(variant, features))
            assert frame.output.tone_map == tone_map and frame.output.encoding == encoding
            expected = r.render_frame(loaded, frame, r.program(variant, lights=4, features=features))
            np.testing.assert_array_equal(r.render_frame(loaded, frame, program), expected,
                                          err_msg=f"{tone_map} {encoding}")


def test_the_output_settings_round_trip_through_the_program_table(tmp_path, capsys):
    folder = tmp_path / "out"
    assert main(["export", "phong", "--out", str(folder), "--option", "output", "--tone-map", "reinhard",
                 "--encoding", "srgb"]) == 0
    header = (folder / "phong.frag").read_text().splitlines()[1]
    assert header.endswith("export: phongpack export phong --api gl --max-lights 16 --option output "
                           "--tone-map reinhard --encoding srgb")
    table = (folder / "phong.toml").read_text()
    assert 'tone_map = "reinhard"' in table and 'encoding = "srgb"' in table
    capsys.readouterr()
    assert main(["export", "--check", str(folder)]) == 0
    # A hand edit to the curve is a difference, named by its line.
    frag = folder / "phong.frag"
    frag.write_text(frag.read_text().replace("return x / (1.0 + x);", "return x / (1.01 + x);"))
    assert main(["export", "--check", str(folder)]) == 1
    assert "x / (1.01 + x)" in capsys.readouterr().out


def test_a_plain_blinn_phong_export_is_short_and_plain():
    texts = export_texts(ExportSpec("blinn-phong", max_lights=4, renames=RENAMES))
    assert len(texts["vert"].splitlines()) <= 70 and len(texts["frag"].splitlines()) <= 160
    for text in texts.values():
        assert text.startswith("#version 330 core\n// phongpack ") and "export: blinn-phong, api gl, max_lights 4" in text
        assert not re.search(r"#\s*(if|ifdef|ifndef|elif|else|endif|include)\b", text)
        assert not re.search(r"harness|oracle|\btwin|keep (them |it )?in sync|PP_SPECULAR_BLINN|PP_DIFFUSE_MAP", text)
        body = "\n".join(text.splitlines()[3:])  # below the header, which names the command
        for ours, yours in RENAMES:  # everywhere, comments included
            assert not re.search(rf"\b{ours}\b", body)
    assert re.search(r"\bposition\b", texts["vert"]) and "cameraPosition" in texts["frag"]


def test_an_es_export_opens_with_its_version_and_precision():
    text = export_texts(ExportSpec("phong", "gles", max_lights=2, options=("diffuse-map",)))["frag"]
    lines = text.splitlines()
    assert lines[0] == "#version 300 es" and lines[1].startswith("// phongpack ")
    assert "precision highp float;" in lines[:8] and "uniform sampler2D u_diffuse_map;" in text


def test_check_says_same_or_names_the_line_that_differs(tmp_path, capsys):
    folder = tmp_path / "bp"
    assert main(["export", "blinn-phong", "--out", str(folder), "--option", "two-sided", "--rename",
                 "u_eye=cameraPosition"]) == 0
    capsys.readouterr()
    command = "phongpack export blinn-phong --api gl --max-lights 16 --option two-sided --rename u_eye=cameraPosition"
    for name in ("blinn-phong.vert", "blinn-phong.frag"):  # the exact command, after #version
        assert (folder / name).read_text().splitlines()[1].endswith(f"export: {command}")
    assert (folder / "blinn-phong.toml").read_text().splitlines()[0].endswith(f"export: {command}")
    assert check_export(folder) == []
    assert main(["export", "--check", str(folder)]) == 0
    assert "what phongpack" in capsys.readouterr().out
    frag = folder / "blinn-phong.frag"
    frag.write_text(frag.read_text().replace("max(ndotl, 0.0)", "max(ndotl, 0.01)", 1))
    assert main(["export", "--check", str(folder)]) == 1
    out = capsys.readouterr().out
    assert re.search(r"blinn-phong\.frag:\d+: differs .* the file has '.*max\(ndotl, 0\.01\).*', the export "
                     r"'.*max\(ndotl, 0\.0\).*'", out) and "blinn-phong.vert" not in out, out
    assert main(["export", "--check", str(frag)]) == 2
    assert "expected the export's folder, not one of its files" in capsys.readouterr().err


@pytest.mark.parametrize("args, message", [
    (["phong", "--option", "shiny"], "--option shiny: expected one of vertex-color, diffuse-map"),
    (["gouraud", "--option", "reflection"], "--option reflection: read only by phong, blinn-phong, not gouraud"),
    (["mirror", "--option", "two-sided"], "--option two-sided: mirror shows the environment and takes no option"),
    (["phong", "--option", "emission-map", "--option", "fixed-function"], "--option emission-map: not with fixed-function"),
    (["phong", "--rename", "u_diffuse_map=albedo"], "the export has no u_diffuse_map (it comes with --option diffuse-map)"),
    (["phong", "--rename", "u_foo=bar"], "--rename u_foo=bar: u_foo is not a phongpack uniform or attribute"),
    (["phong", "--rename", "u_eye=u_model"], "--rename u_eye=u_model: the program already uses u_model"),
    (["phong", "--rename", "u_eye=2x"], "expected a GLSL identifier"),
    (["phong", "--rename", "u_eye=gl_Eye"], "GLSL reserves names that begin with gl_"),
    (["phong", "--rename", "u_eye=a__b"], "two underscores in a row"),
    (["phong", "--rename", "u_eye=x", "--rename", "u_eye=y"], "--rename u_eye=y: u_eye is renamed twice"),
    (["phong", "--rename", "u_eye"], "--rename u_eye: expected OURS=YOURS"),
    (["phong", "--max-lights", "0"], "--max-lights: expected an integer from 1 to 44"),
    (["phong", "--api", "gles", "--max-lights", "39"], "--max-lights: expected an integer from 1 to 38"),
    (["phong", "--option", "light-types", "--max-lights", "29"],
     "--max-lights: expected an integer from 1 to 28 (the uniform storage every OpenGL 3.3 gives the light arrays, "
     "with light-types (32 components a light))"),
    (["phong", "--tone-map", "aces"], "--tone-map aces: read only with --option output (the output stage it configures)"),
    (["phong", "--encoding", "srgb"], "--encoding srgb: read only with --option output"),
    (["mirror", "--option", "output"], "--option output: mirror shows the environment and takes no option"),
    (["mirror", "--tone-map", "aces"], "--tone-map aces: mirror shows the environment and has no output stage"),
    (["phong", "--option", "output", "--option", "output"], "--option output: given twice"),
    (["phong", "--option", "fixed-function", "--rename", "u_eye=cameraPosition"],
     "--rename u_eye=cameraPosition: the export has no u_eye (--option fixed-function leaves it out)"),
])
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, args, message):
    out = tmp_path / "out"
    assert main(["export", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not out.exists()


def test_an_export_replaces_only_an_export_and_only_when_asked(tmp_path, capsys):
    folder = tmp_path / "e"
    assert main(["export", "phong", "--out", str(folder)]) == 0
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    assert main(["export", "phong", "--out", str(folder), "--option", "two-sided"]) == 2
    assert "already holds an export (phong.vert); pass --overwrite" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before
    assert main(["export", "phong", "--out", str(folder), "--option", "two-sided", "--overwrite"]) == 0
    assert "--option two-sided" in (folder / "phong.toml").read_text()
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "phong.frag").write_text("my own shader\n")
    assert main(["export", "phong", "--out", str(mine), "--overwrite"]) == 2
    assert "phong.frag is not a file phongpack export wrote" in capsys.readouterr().err
    assert sorted(p.name for p in mine.iterdir()) == ["phong.frag"]
    assert (mine / "phong.frag").read_text() == "my own shader\n"


def test_the_light_limits_are_the_apis_guaranteed_minimums():
    # GL 3.3: 1024 uniform components a stage; ES 3.0: 224 fragment vec4s. 20 a light (32 with
    # light types: an int, an axis and a cone more, a vec4 slot each), 128 the rest.
    assert (light_limit("gl"), light_limit("gles")) == (44, 38)
    assert (light_limit("gl", light_types=True), light_limit("gles", light_types=True)) == (28, 24)


@pytest.fixture
def es_export(tmp_path):
    """A GLES export with renames and light types, and a cases file naming its program table."""
    assert main(["export", "blinn-phong", "--out", str(tmp_path / "e"), "--api", "gles", "--option", "light-types",
                 "--rename", "u_eye=cameraPosition", "--rename", "a_position=position"]) == 0
    (tmp_path / "scene.toml").write_text('[[lights]]\ntype = "spot"\nposition = [0.0, 2.0, 2.0]\n'
                                         'direction = [0.0, -1.0, -1.0]\nspot_cutoff = 40.0\n')
    (tmp_path / "cases.toml").write_text(f'[defaults]\nsize = "40x32"\nprogram = "e/blinn-phong.toml"\n\n'
                                         f'[[cases]]\nname = "torus"\nmodel = "{MODELS / "torus.obj"}"\n'
                                         f'scene = "scene.toml"\n')
    return tmp_path


def test_a_program_table_is_all_render_check_regress_and_the_renderer_need(es_export, gles_renderer, capsys):
    table = es_export / "e" / "blinn-phong.toml"
    png = es_export / "a.png"
    assert main(["render", str(MODELS / "torus.obj"), "--program", str(table), "--size", "40x32", "-o", str(png)]) == 0
    assert main(["check", str(MODELS / "torus.obj"), "--program", str(table), "--size", "40x32"]) == 0
    cases = str(es_export / "cases.toml")
    assert main(["check", cases]) == 0  # on OpenGL ES: the table says so, no --api
    assert main(["regress", cases, "--update"]) == 0 and main(["regress", cases]) == 0
    out = capsys.readouterr().out
    assert "(OpenGL ES)" in out and "blinn-phong.vert + blinn-phong.frag" in out
    from phongpack.model.scene import Scene

    image = gles_renderer.render(MODELS / "torus.obj", Scene(width=40, height=32), program=table)
    np.testing.assert_array_equal(image, gles_renderer.render(MODELS / "torus.obj", Scene(width=40, height=32),
                                                              shading="blinn-phong"))


@pytest.mark.parametrize("args, message", [
    (["--api", "gl"], "--api gl: the program table .* is for gles"),
    (["--vertex", "x.vert", "--fragment", "x.frag"], "--vertex: not with --program"),
    (["--rename", "u_eye=e"], "--rename: not with --program"),
])
def test_a_program_table_refuses_what_contradicts_it(es_export, capsys, args, message):
    table = es_export / "e" / "blinn-phong.toml"
    assert main(["render", str(MODELS / "torus.obj"), "--program", str(table), *args, "-o",
                 str(es_export / "x.png")]) == 2
    assert re.search(message, capsys.readouterr().err)
    assert not (es_export / "x.png").exists()


def test_a_bad_program_table_is_one_line(es_export, renderer, capsys):
    from phongpack.model.scene import Scene

    table = es_export / "e" / "blinn-phong.toml"
    with pytest.raises(PhongpackError, match=r"is for the gles API; this renderer is gl"):
        renderer.render(MODELS / "torus.obj", Scene(width=8, height=8), program=table)
    text = table.read_text()
    table.write_text(text.replace('api = "gles"', 'api = "gl"'))
    with pytest.raises(PhongpackError, match=r"api: 'gl', but blinn-phong.vert opens with '#version 300 es'"):
        renderer.render(MODELS / "torus.obj", Scene(width=8, height=8), program=table)
    table.write_text(text.replace('vertex = "blinn-phong.vert"', 'vertex = "gone.vert"'))
    with pytest.raises(PhongpackError, match=r"vertex: .*gone\.vert not found"):
        renderer.render(MODELS / "torus.obj", Scene(width=8, height=8), program=table)
    table.write_text(text)
    cases = es_export / "cases.toml"
    cases.write_text(cases.read_text().replace('[defaults]\n', '[defaults]\napi = "gl"\n'))
    assert main(["regress", str(cases)]) == 2
    assert "its table is for api 'gles', the defaults' api is 'gl'" in capsys.readouterr().err


def test_reserved_words_a_broken_table_and_unreadable_files_are_one_line(tmp_path, capsys):
    assert main(["export", "phong", "--out", str(tmp_path / "k"), "--rename", "u_eye=output"]) == 2
    assert "output is a GLSL keyword or reserved word" in capsys.readouterr().err
    assert main(["export", "phong", "--out", str(tmp_path / "e")]) == 0
    table = tmp_path / "e" / "phong.toml"
    text = table.read_text()
    table.write_text(text.replace('shading = "phong"', 'shading = ["phong"]'))
    assert main(["render", str(MODELS / "torus.obj"), "--program", str(table), "-o", str(tmp_path / "x.png")]) == 2
    assert "shading: expected one of" in capsys.readouterr().err
    table.write_text(text)
    (tmp_path / "e" / "phong.vert").write_bytes(b"#version 330 core\n\xff\xfe\n")
    capsys.readouterr()
    assert main(["export", "--check", str(tmp_path / "e")]) == 1
    assert "cannot be read as the UTF-8 text an export writes" in capsys.readouterr().out


def test_a_cases_own_program_replaces_the_defaults(es_export, capsys):
    # A case's files replace the defaults' program table, and a case's table the defaults' files.
    cases = es_export / "cases.toml"
    glsl = MODELS.parent / "glsl" / "dist" / "300es"
    cases.write_text(cases.read_text() + f'\n[[cases]]\nname = "files"\nmodel = "{MODELS / "torus.obj"}"\n'
                     f'vertex = "{glsl / "phong.vert"}"\nfragment = "{glsl / "phong.frag"}"\n')
    from phongpack.verify.cases import load_cases

    by_name = {c.name: c for c in load_cases(cases)}
    assert by_name["torus"].program.vertex.name == "blinn-phong.vert" and by_name["torus"].api == "gles"
    assert by_name["files"].program.vertex == glsl / "phong.vert" and by_name["files"].api is None


def test_check_of_a_program_table_judges_the_equation_shading_names(tmp_path, capsys):
    # The table says phong; --shading blinn-phong asks whether the files draw Blinn-Phong: they do not.
    assert main(["export", "phong", "--out", str(tmp_path / "e")]) == 0
    table = str(tmp_path / "e" / "phong.toml")
    assert main(["check", str(MODELS / "torus.obj"), "--program", table, "--size", "48x40"]) == 0
    assert main(["check", str(MODELS / "torus.obj"), "--program", table, "--size", "48x40",
                 "--shading", "blinn-phong"]) == 1
    assert "blinn-phong" in capsys.readouterr().out


def test_the_docs_export_commands_run_as_written(tmp_path, capsys, api_renderer):
    # docs/shaders.md, "Make your own copy": each command of its first sh block runs as written
    # (the folder moved), and each export draws the pack's pixels for its options in its API
    # (the UBO one: the pack's own program reads arrays, the same pixels).
    text = (ROOT / "docs" / "shaders.md").read_text()
    section = text[text.index("## Make your own copy"):]
    block = section[section.index("```sh\n") + 6:section.index("```", section.index("```sh\n") + 6)]
    code = "\n".join(line for line in block.splitlines() if not line.startswith("#"))
    commands = [c.replace("\\\n", " ").split() for c in re.split(r"\n(?=phongpack )", code.strip())
                if c.startswith("phongpack ")]
    assert len(commands) == 4
    apis = []
    for k, words in enumerate(commands):
        assert words[:2] == ["phongpack", "export"] and "--out" in words
        words[words.index("--out") + 1] = str(tmp_path / f"app{k}")
        assert main(words[1:]) == 0, words
        (table,) = (tmp_path / f"app{k}").glob("*.toml")
        program, api = load_program_table(table)
        apis.append(api)
        if api != api_renderer.api:
            continue
        spec_words = words[2:]
        variant = spec_words[0]
        options = tuple(spec_words[i + 1] for i, w in enumerate(spec_words) if w == "--option")
        setting = {w: spec_words[i + 1] for i, w in enumerate(spec_words) if w in ("--tone-map", "--encoding")}
        lights = int(spec_words[spec_words.index("--max-lights") + 1]) if "--max-lights" in spec_words else 16
        block = spec_words[spec_words.index("--lights") + 1] if "--lights" in spec_words else "arrays"
        spec = ExportSpec(variant, api, lights, options, tone_map=setting.get("--tone-map", "none"),
                          encoding=setting.get("--encoding", "linear"), lights=block)
        model = "checker.obj" if "diffuse-map" in options else "torus.obj"
        loaded, frame = api_renderer.resolve(MODELS / model, scene_for(variant, spec.features()))
        expected = api_renderer.render_frame(loaded, frame, api_renderer.program(variant, lights=lights,
                                                                                  features=spec.features()))
        np.testing.assert_array_equal(api_renderer.render_frame(loaded, frame, program), expected, err_msg=str(words))
    assert apis == ["gl", "gles", "gles", "gl"]
    three = load_program_table(tmp_path / "app2" / "blinn-phong.toml")[0]
    assert dict(three.interface.attributes) == {"a_position": "position", "a_normal": "normal"}


def test_check_of_a_hand_edited_record_names_the_table(tmp_path, capsys):
    folder = tmp_path / "e"
    assert main(["export", "phong", "--out", str(folder)]) == 0
    table = folder / "phong.toml"
    table.write_text(table.read_text().replace('tone_map = "none"', 'tone_map = "filmic"'))
    capsys.readouterr()
    assert main(["export", "--check", str(folder)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{table}: its [export] record asks for what export refuses: " in err
    assert "expected one of none, reinhard, aces; got 'filmic'" in err
