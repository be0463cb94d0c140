"""Programs as the files a user ships: the drop-in layout, vertex/fragment pairs, renamed
interfaces, users' own uniforms, and `check` over a whole cases file."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from phongpack import Material, Scene
from phongpack.cli import main
from phongpack.errors import PhongpackError, ShaderError
from phongpack.gl.drawing import facts
from phongpack.gl.shaders import open_shader_folder
from phongpack.model.program import OUR_ATTRIBUTES, OUR_UNIFORMS, Interface, ProgramSpec
from phongpack.model.variants import LIT_VARIANTS, VARIANTS, variant_features

from conftest import GLSL, MODELS, model_options, scene_options

DIST = GLSL / "dist" / "330"
SMALL = Scene(width=40, height=32)
# A subtle bug in one of the six drop-in files only: Blinn's half vector left unnormalised.
BLINN_BUG = ("dot(n, hv / len)", "dot(n, hv)")


def plant(path: Path, old: str, new: str) -> None:
    """Replace the one occurrence of ``old`` in ``path``."""
    text = path.read_text()
    assert text.count(old) == 1, (path, old)
    path.write_text(text.replace(old, new))


def renamed_copy(target: Path) -> Path:
    """glsl/dist/330 with u_eye and a_normal renamed and a uniform of the user's own (uExposure)."""
    shutil.copytree(DIST, target)
    for f in target.iterdir():
        text = f.read_text().replace("u_eye", "uCameraPos").replace("a_normal", "aNormal")
        if f.suffix == ".frag":
            text = text.replace("layout(location = 0) out vec4 o_color;",
                                "layout(location = 0) out vec4 o_color;\nuniform float uExposure;")
            text = text.replace("o_color = vec4(result, 1.0);", "o_color = vec4(result * uExposure, 1.0);")
            assert "uExposure, 1.0)" in text, f
        f.write_text(text)
    return target


RENAMES = """
[program.uniforms]
u_eye = "uCameraPos"

[program.attributes]
a_normal = "aNormal"
"""


def cases_file(folder: Path, body: str, header: str = "") -> Path:
    path = folder / "cases.toml"
    path.write_text(header + '\n[defaults]\nsize = "40x32"\n' + body)
    return path


def variant_cases(files_dir: str | None = None, uniforms: str = "") -> str:
    """One case per variant on the torus; with ``files_dir``, by files of that folder."""
    out = []
    for v in LIT_VARIANTS:
        program = (f'vertex = "{files_dir}/{v}.vert"\nfragment = "{files_dir}/{v}.frag"\n' if files_dir
                   else f'shading = "{v}"\n')
        out.append(f'[[cases]]\nname = "torus-{v}"\nmodel = "{MODELS / "torus.obj"}"\n{program}{uniforms}')
    return "\n".join(out)


# --- layouts --------------------------------------------------------------------------------------

def test_layouts_are_recognised(tmp_path):
    assert open_shader_folder(GLSL).layout == "source"
    assert open_shader_folder(DIST).layout == "drop-in"
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(ShaderError, match="neither layout"):
        open_shader_folder(tmp_path)


def test_drop_in_files_draw_what_the_sources_draw(renderer):
    """Each variant of the drop-in folder, compiled as it is, gives the source layout's image."""
    from phongpack import Renderer

    with Renderer(backend="egl", glsl_dir=DIST) as dist:
        for v in VARIANTS:
            source = renderer.render(MODELS / "torus.obj", SMALL, shading=v)
            copied = dist.render(MODELS / "torus.obj", SMALL, shading=v)
            assert facts(dist.last)["program"] == f"{v} from {DIST.resolve()}"
            np.testing.assert_array_equal(copied, source)
            by_files = renderer.render(MODELS / "torus.obj", SMALL, vertex=DIST / f"{v}.vert",
                                       fragment=DIST / f"{v}.frag")
            np.testing.assert_array_equal(by_files, source)


def test_a_bug_in_one_drop_in_file_fails_regress_and_check(tmp_path, capsys):
    """The reported escape: a bug in the user's blinn-phong.frag must not pass."""
    shaders = tmp_path / "shaders"
    shutil.copytree(DIST, shaders)
    cases = cases_file(tmp_path, variant_cases())
    args = ["--glsl-dir", str(shaders)]
    code = main(["regress", str(cases), "--update", *args])
    assert code == 0
    code = main(["check", str(cases), *args])
    assert code == 0
    capsys.readouterr()
    plant(shaders / "blinn-phong.frag", *BLINN_BUG)
    code = main(["regress", str(cases), *args])
    assert code == 1
    rows = {line.split()[0]: line.split()[1] for line in capsys.readouterr().out.splitlines()[1:4]}
    assert rows == {"torus-gouraud": "pass", "torus-phong": "pass", "torus-blinn-phong": "FAIL"}
    for visibility in ("gpu", "raycast"):
        code = main(["check", str(cases), "--visibility", visibility, *args])
        assert code == 1
        out = capsys.readouterr().out
        assert "torus-blinn-phong  FAIL" in out and "2 passed, 1 failed" in out


def test_files_no_case_reads_are_named_in_one_warning(tmp_path, capsys):
    shaders = tmp_path / "shaders"
    shutil.copytree(DIST, shaders)
    body = f'[[cases]]\nname = "p"\nmodel = "{MODELS / "sphere_low.obj"}"\nshading = "phong"\n'
    cases = cases_file(tmp_path, body)
    for command in ("regress", "check"):
        main([command, str(cases), "--glsl-dir", str(shaders), "--update"][:5 if command == "regress" else 4])
        err = capsys.readouterr().err
        warnings = [line for line in err.splitlines() if "warning" in line]
        assert len(warnings) == 1, err
        assert warnings[0].endswith("no case reads blinn-phong.frag, blinn-phong.vert, dispersion.frag, dispersion.vert, "
                                    "glass.frag, glass.vert, gouraud.frag, gouraud.vert, mirror.frag, mirror.vert")
        assert f"--glsl-dir {shaders}" in warnings[0]


def test_a_folder_of_neither_layout_is_one_line(tmp_path, capsys):
    folder = tmp_path / "shaders"
    folder.mkdir()
    (folder / "phong.vert").write_text("#version 330 core\nvoid main() {}\n")
    cases = cases_file(tmp_path, variant_cases())
    for argv in (["regress", str(cases)], ["check", str(cases)],
                 ["render", str(MODELS / "quad.obj"), "-o", str(tmp_path / "o.png")]):
        code = main([*argv, "--glsl-dir", str(folder)])
        assert code == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "neither layout" in err and "Traceback" not in err
    assert not (tmp_path / "o.png").exists() and not (tmp_path / "baselines").exists()


def test_es_files_are_refused_in_one_line_never_rewritten(tmp_path, capsys):
    es = GLSL / "dist" / "300es"
    before = {f.name: f.read_bytes() for f in es.iterdir()}
    assert main(["render", str(MODELS / "quad.obj"), "--vertex", str(es / "phong.vert"), "--fragment",
                 str(es / "phong.frag"), "-o", str(tmp_path / "o.png")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "#version 300 es" in err and "OpenGL ES" in err
    assert {f.name: f.read_bytes() for f in es.iterdir()} == before


# --- programs by files in a cases file -----------------------------------------------------------

def test_cases_name_programs_by_files_relative_to_the_cases_file(tmp_path, capsys):
    shutil.copytree(DIST, tmp_path / "app" / "glsl")
    cases = cases_file(tmp_path, variant_cases("app/glsl"))
    code = main(["regress", str(cases), "--update"])
    assert code == 0
    capsys.readouterr()
    code = main(["regress", str(cases)])
    assert code == 0
    code = main(["check", str(cases), "--visibility", "gpu"])
    assert code == 0
    out = capsys.readouterr().out
    assert out.count(" pass ") == 6 and out.count("3 passed, 0 failed") == 2
    plant(tmp_path / "app" / "glsl" / "gouraud.frag", "vec4(result, 1.0)", "vec4(result * 1.01, 1.0)")
    code = main(["regress", str(cases)])
    assert code == 1
    code = main(["check", str(cases), "--visibility", "gpu"])
    assert code == 1
    out = capsys.readouterr().out
    assert out.count("torus-gouraud      FAIL") == 2 and out.count("2 passed, 1 failed") == 2


@pytest.mark.parametrize("body, message", [
    ('vertex = "nope.vert"\nfragment = "nope.frag"', r"case 'c'\.vertex: .*nope\.vert not found"),
    (f'vertex = "{DIST}/phong.vert"', r"case 'c'\.fragment: required with vertex"),
    (f'vertex = "{DIST}/phong.vert"\nfragment = "{DIST}/phong.frag"\nspecular = "blinn"',
     r"case 'c'\.specular: a program given by files fixes its own highlight"),
    ('uniforms = { u_eye = [0, 0, 1] }', r"case 'c'\.uniforms\.u_eye: set by phongpack from the scene"),
    ('uniforms = { uTime = "soon" }', r"case 'c'\.uniforms\.uTime: expected a finite number"),
])
def test_bad_program_keys_are_one_line(tmp_path, capsys, body, message):
    cases = cases_file(tmp_path, f'[[cases]]\nname = "c"\nmodel = "{MODELS / "quad.obj"}"\n{body}\n')
    code = main(["regress", str(cases)])
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    import re

    assert re.search(message, err), err


@pytest.mark.parametrize("table, message", [
    ('[program.uniforms]\nu_eyes = "uCam"\n', r"program\.uniforms\.u_eyes: not a phongpack uniform; expected one of u_model"),
    ('[program.uniforms]\nu_eye = "1cam"\n', r"program\.uniforms\.u_eye: expected a GLSL identifier"),
    ('[program.attributes]\na_normal = "n"\na_position = "n"\n', r"program\.attributes: a_position and a_normal would both be set as 'n'"),
    ('[program.uniforms]\nu_model = "u_view"\n', r"program\.uniforms: u_model and u_view would both be set as 'u_view'"),
    ('[program.shaders]\nx = "y"\n', r"program\.shaders: unknown key"),
])
def test_bad_interface_tables_are_one_line(tmp_path, capsys, table, message):
    import re

    cases = cases_file(tmp_path, f'[[cases]]\nname = "c"\nmodel = "{MODELS / "quad.obj"}"\n', header=table)
    code = main(["check", str(cases)])
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and re.search(message, err), err


# --- renamed interface and the user's own uniforms ------------------------------------------------

def test_renamed_interface_and_own_uniform_render_the_same_picture(tmp_path, capsys):
    shaders = renamed_copy(tmp_path / "shaders")
    cases = cases_file(tmp_path, variant_cases("shaders", "uniforms = { uExposure = 1.0 }\n"), header=RENAMES)
    code = main(["check", str(cases), "--visibility", "gpu"])
    assert code == 0
    out = capsys.readouterr().out
    assert "3 passed, 0 failed" in out and "note:" not in out
    # A uniform of the user's own really reaches the program: exposure 0.5 halves every pixel.
    from phongpack import Renderer

    interface = Interface(uniforms={"u_eye": "uCameraPos"}, attributes={"a_normal": "aNormal"})
    with Renderer(backend="egl") as r:
        for v in VARIANTS:
            files = dict(vertex=shaders / f"{v}.vert", fragment=shaders / f"{v}.frag", interface=interface)
            one = r.render(MODELS / "torus.obj", SMALL, **files, uniforms={"uExposure": 1.0})
            half = r.render(MODELS / "torus.obj", SMALL, **files, uniforms={"uExposure": 0.5})
            ours = r.render(MODELS / "torus.obj", SMALL, shading=v)
            np.testing.assert_array_equal(one, ours)
            np.testing.assert_array_equal(half[..., :3], 0.5 * one[..., :3])


def test_without_the_rename_the_unused_uniform_is_a_note_and_the_picture_differs(tmp_path, capsys):
    renamed_copy(tmp_path / "shaders")
    cases = cases_file(tmp_path, variant_cases("shaders", "uniforms = { uExposure = 1.0 }\n"),
                       header='[program.attributes]\na_normal = "aNormal"\n')
    code = main(["check", str(cases), "--visibility", "gpu"])
    assert code == 1
    out = capsys.readouterr().out
    notes = [line for line in out.splitlines() if line.startswith("note:")]
    # Said once per program (three programs), naming our uniform it does not use.
    assert len(notes) == 3 and all(line.endswith("does not use u_eye (never set)") for line in notes)
    assert "0 passed, 3 failed" in out


@pytest.mark.parametrize("uniforms, message", [
    ("{ uExposure = [1.0, 2.0] }", r"case 'torus-phong': uniforms\.uExposure: the program declares float uExposure, "
                                   r"which takes 1 number; got \[1\.0, 2\.0\]"),
    ("{ uExposur = 1.0 }", r"case 'torus-phong': uniforms\.uExposur: the program has no active uniform uExposur "
                           r"\(its own active uniforms are float uExposure\)"),
])
def test_own_uniforms_are_checked_against_the_program(tmp_path, capsys, uniforms, message):
    import re

    renamed_copy(tmp_path / "shaders")
    body = (f'[[cases]]\nname = "torus-phong"\nmodel = "{MODELS / "torus.obj"}"\n'
            f'vertex = "shaders/phong.vert"\nfragment = "shaders/phong.frag"\nuniforms = {uniforms}\n')
    cases = cases_file(tmp_path, body, header=RENAMES)
    for command in ("regress", "check"):
        code = main([command, str(cases)])
        assert code == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and re.search(message, err), err


def test_render_and_check_take_files_renames_and_uniforms_as_flags(tmp_path, capsys):
    shaders = renamed_copy(tmp_path / "shaders")
    out = tmp_path / "o.npy"
    flags = ["--vertex", str(shaders / "phong.vert"), "--fragment", str(shaders / "phong.frag"),
             "--rename", "u_eye=uCameraPos", "--rename", "a_normal=aNormal", "--uniform", "uExposure=0.5"]
    code = main(["render", str(MODELS / "torus.obj"), "--size", "40x32", *flags, "-o", str(out)])
    assert code == 0
    from phongpack import Renderer

    with Renderer(backend="egl") as r:
        ours = r.render(MODELS / "torus.obj", SMALL, shading="phong")
    np.testing.assert_array_equal(np.load(out)[..., :3], 0.5 * ours[..., :3])
    capsys.readouterr()
    flags[-1] = "uExposure=1"
    code = main(["check", str(MODELS / "torus.obj"), "--size", "40x32", "--visibility", "gpu", *flags])
    assert code == 0
    assert "phong " in capsys.readouterr().out
    code = main(["check", str(MODELS / "torus.obj"), "--vertex", str(shaders / "phong.vert")])
    assert code == 2
    assert "--fragment: required with --vertex" in capsys.readouterr().err


def test_a_cases_file_refuses_one_models_flags(tmp_path, capsys):
    cases = cases_file(tmp_path, variant_cases())
    code = main(["check", str(cases), "--size", "8x8"])
    assert code == 2
    assert "--size: does not apply to check of a cases file" in capsys.readouterr().err


def test_check_of_a_cases_file_writes_regress_style_report(tmp_path, capsys):
    cases = cases_file(tmp_path, variant_cases())
    report = tmp_path / "report"
    code = main(["check", str(cases), "--report", str(report)])
    assert code == 0
    out = capsys.readouterr().out
    assert out.splitlines()[1].split() == ["case", "result", "max_abs", "mean_abs", "over", "why"]
    page = (report / "index.html").read_text()
    assert '<span id="passed">3</span>' in page and page.count("data-case=") == 3
    assert "<th>oracle (hover: new)</th>" in page and "phongpack check report" in page
    written = {p.name for p in (report / "img").iterdir()}
    assert {f"torus-{v}.{k}.png" for v in LIT_VARIANTS for k in ("baseline", "new", "diff")} <= written


# --- the interface constants are the shaders' own --------------------------------------------------

def test_interface_constants_are_the_programs_active_names(renderer):
    from phongpack.model.program import OPTIONAL_NAMES

    plain, full = set(), set()
    # Every option on where the variant takes it, as the harness compiles it: the surface options
    # with light types and two-sided lighting, and the fixed-function model (no reflection there).
    # Every option of the table: the model's, the material's (a reflectivity of 1 turns each of
    # them on) and the scene's, with and without the fixed-function model.
    from phongpack.model.options import OPTIONS

    shiny = Material(reflectivity=1.0)
    assert all(o.when(shiny) for o in OPTIONS if o.source == "material")
    lightings = (scene_options(True, False), scene_options(True, True))
    for v in VARIANTS:
        plain |= set(renderer.program(v))
        for lighting in lightings:
            full |= set(renderer.program(v, features=variant_features(v, model_options(True), shiny, lighting)))
    assert full == set(OUR_UNIFORMS) | set(OUR_ATTRIBUTES)
    # u_environment is no option's alone: the environment variants read it plainly.
    assert plain == full - (set(OPTIONAL_NAMES) - {"u_environment"})


def test_program_spec_validation():
    with pytest.raises(PhongpackError, match="vertex and fragment files go together"):
        ProgramSpec(vertex=Path("a.vert"))
    with pytest.raises(PhongpackError, match="shading: expected one of"):
        ProgramSpec(shading="toon")
    assert ProgramSpec(shading="gouraud", specular="phong").label == "gouraud (phong highlight)"


def test_check_of_a_cases_file_catches_a_bug_on_a_handful_of_pixels(tmp_path, capsys):
    """Emission returned where n.v < 0.01: a few silhouette pixels, caught by the max-abs gate."""
    from mutants import make_mutant

    glsl = make_mutant(GLSL, tmp_path / "glsl", "emission-where-nv-below-0.01")
    body = (f'[[cases]]\nname = "sphere"\nmodel = "{MODELS / "sphere_high.obj"}"\nscene = "{Path(__file__).parent}'
            f'/data/check_scene.toml"\nshading = "phong"\nsize = "256x256"\n')
    cases = cases_file(tmp_path, body)
    for visibility in ("gpu", "raycast"):
        code = main(["check", str(cases), "--visibility", visibility])
        assert code == 0
        capsys.readouterr()
        code = main(["check", str(cases), "--visibility", visibility, "--glsl-dir", str(glsl)])
        assert code == 1
        out = capsys.readouterr().out
        row = next(line for line in out.splitlines() if line.startswith("sphere "))
        assert "FAIL" in row and "pixels over max_abs" in row and "after the allowances" in row and "over the 2 allowed" in row, out
    # The gate is the command's: a looser --max-abs lets the same bug through.
    code = main(["check", str(cases), "--visibility", "gpu", "--max-abs", "0.5", "--glsl-dir", str(glsl)])
    assert code == 0


def test_the_plugin_renderer_takes_files_renames_and_uniforms(pytester, tmp_path):
    """A user's pytest test renders their own files through the plugin's renderer."""
    shaders = renamed_copy(tmp_path / "shaders")
    pytester.makepyfile(test_user=f"""
import numpy as np
from phongpack import Scene
from phongpack.model.program import Interface

FILES = dict(vertex=r"{shaders}/phong.vert", fragment=r"{shaders}/phong.frag",
             interface=Interface(uniforms={{"u_eye": "uCameraPos"}}, attributes={{"a_normal": "aNormal"}}))

def test_mine(phongpack_renderer, phongpack_baseline):
    ours = phongpack_renderer.render(r"{MODELS}/torus.obj", Scene(width=32, height=24), shading="phong")
    image = phongpack_renderer.render(r"{MODELS}/torus.obj", Scene(width=32, height=24), **FILES,
                                      uniforms={{"uExposure": 1.0}})
    assert np.array_equal(image, ours)
    phongpack_baseline.check("mine", image)
""")
    baselines = pytester.path / "baselines"
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider", "--phongpack-baselines", str(baselines),
                                           "--phongpack-update")
    result.assert_outcomes(passed=1)
    import json

    with np.load(baselines / "mine.npz") as data:
        meta = json.loads(str(data["meta"]))
    assert meta["program"] == "phong.vert + phong.frag"


def test_a_uniform_a_case_does_not_set_starts_from_the_programs_own_value(tmp_path, capsys):
    """Uniforms keep their last value across draws: a case without uExposure must not inherit the
    previous case's (its own initial value, 0 here, draws black), in whatever order cases run."""
    renamed_copy(tmp_path / "shaders")
    files = 'vertex = "shaders/phong.vert"\nfragment = "shaders/phong.frag"\n'
    lit = f'[[cases]]\nname = "lit"\nmodel = "{MODELS / "torus.obj"}"\n{files}uniforms = {{ uExposure = 3.0 }}\n'
    unset = f'[[cases]]\nname = "unset"\nmodel = "{MODELS / "torus.obj"}"\n{files}'
    images = {}
    for order in ((lit, unset), (unset, lit)):
        cases = cases_file(tmp_path, "".join(order), header=RENAMES)
        base = tmp_path / f"b{len(images)}"
        code = main(["regress", str(cases), "--update", "--baselines", str(base)])
        assert code == 0
        with np.load(base / "unset.npz") as data:
            images[len(images)] = data["image"]
    np.testing.assert_array_equal(images[0], images[1])
    assert images[0][..., :3].max() == 0.0 and images[0][..., 3].max() == 1.0  # covered, and black


def test_an_edited_source_file_is_recompiled_in_one_renderer(tmp_path):
    """The plugin's session renderer lives across edits: a changed file is another program."""
    from phongpack import Renderer

    glsl = tmp_path / "glsl"
    shutil.copytree(GLSL, glsl, ignore=shutil.ignore_patterns("dist"))
    with Renderer(backend="egl", glsl_dir=glsl) as r:
        before = r.render(MODELS / "torus.obj", SMALL, shading="phong")
        plant(glsl / "phong.frag", "o_color = vec4(result, 1.0);", "o_color = vec4(0.5 * result, 1.0);")
        after = r.render(MODELS / "torus.obj", SMALL, shading="phong")
        np.testing.assert_array_equal(after[..., :3], 0.5 * before[..., :3])
        copy = tmp_path / "phong.frag"
        copy.write_text((DIST / "phong.frag").read_text())
        one = r.render(MODELS / "torus.obj", SMALL, vertex=DIST / "phong.vert", fragment=copy)
        plant(copy, "o_color = vec4(result, 1.0);", "o_color = vec4(0.5 * result, 1.0);")
        two = r.render(MODELS / "torus.obj", SMALL, vertex=DIST / "phong.vert", fragment=copy)
        np.testing.assert_array_equal(two[..., :3], 0.5 * one[..., :3])


def test_an_export_with_options_resolved_runs_by_variant_from_its_folder(tmp_path, capsys):
    """An export with --option output has the stage written into its code, its #define line gone:
    read as a drop-in folder by variant (--glsl-dir), its program tables' [export] records say so,
    so a scene with [output] draws it as it is, under the cases file's names (the by-variant
    cases file of docs/regression.md)."""
    from phongpack.gl.shaders import exported_defines

    shaders = tmp_path / "shaders"
    for v in ("gouraud", "phong"):
        assert main(["export", v, "--out", str(shaders), "--option", "output", "--rename", "u_eye=uCameraPos",
                     "--rename", "u_light_count=uNumLights", "--rename", "u_exposure=uExposure"]) == 0
    assert "#define PP_OUTPUT" not in (shaders / "phong.frag").read_text()
    assert exported_defines(shaders / "phong.toml") == {"PP_OUTPUT", "PP_TONE_MAP", "PP_ENCODING"}
    assert exported_defines(shaders / "none.toml") == set()
    (tmp_path / "scene.toml").write_text("[output]\nexposure = 1.25\n")
    cases = tmp_path / "by-variant.toml"
    cases.write_text(f'''[defaults]
size = "64x48"
scene = "scene.toml"

[program.uniforms]
u_eye = "uCameraPos"
u_light_count = "uNumLights"
u_exposure = "uExposure"

[[cases]]
name = "torus-phong"
model = "{MODELS / 'torus.obj'}"
shading = "phong"

[[cases]]
name = "torus-gouraud"
model = "{MODELS / 'torus.obj'}"
shading = "gouraud"
''')
    capsys.readouterr()
    assert main(["check", str(cases), "--glsl-dir", str(shaders)]) == 0
    out = capsys.readouterr().out
    assert "2 passed, 0 failed" in out
    # The stage is really drawn: at exposure 1 the same files fail (the oracle draws the scene's 1.25).
    (tmp_path / "scene.toml").write_text("[output]\nexposure = 1.0\n")
    (shaders / "phong.frag").write_text((shaders / "phong.frag").read_text().replace("c * uExposure", "c * 1.25"))
    assert main(["check", str(cases), "--glsl-dir", str(shaders)]) == 1
    capsys.readouterr()
