"""examples/regression: the renamed drop-in copy cannot drift from glsl/dist/330, and its cases run."""

from __future__ import annotations

import importlib.util
import shutil

from phongpack.cli import main
from phongpack.verify.cases import load_cases

from conftest import GLSL, ROOT

EXAMPLE = ROOT / "examples" / "regression"


def _make_shaders():
    """examples/regression/make_shaders.py as a module (it is a script, not a package)."""
    spec = importlib.util.spec_from_file_location("make_shaders", EXAMPLE / "make_shaders.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_checked_in_copy_is_what_make_shaders_makes(tmp_path):
    make_shaders = _make_shaders()
    assert make_shaders.main([str(tmp_path / "shaders")]) == 0
    made = sorted(p.name for p in (tmp_path / "shaders").iterdir())
    assert made == sorted(p.name for p in (EXAMPLE / "shaders").iterdir()) == sorted(make_shaders.FILES)
    for name in made:
        assert (tmp_path / "shaders" / name).read_text() == (EXAMPLE / "shaders" / name).read_text(), name


def test_a_change_in_the_pack_shows_as_drift(tmp_path):
    make_shaders = _make_shaders()
    shutil.copytree(GLSL / "dist" / "330", tmp_path / "330")
    frag = tmp_path / "330" / "blinn-phong.frag"
    frag.write_text(frag.read_text().replace("dot(n, hv / len)", "dot(n, hv)"))
    made = make_shaders.make(tmp_path / "330")
    changed = [n for n, text in made.items() if text != (EXAMPLE / "shaders" / n).read_text()]
    assert changed == ["blinn-phong.frag"]


def test_the_copy_renames_and_adds_exposure_in_every_file():
    for path in sorted((EXAMPLE / "shaders").iterdir()):
        text = path.read_text()
        assert "u_eye" not in text and "u_light_count" not in text, path.name
        if path.suffix == ".frag":
            assert text.count("uniform float uExposure;") == 1 and "vec4(uExposure * " in text, path.name


def test_the_cases_file_draws_every_variant_from_the_copy():
    cases = load_cases(EXAMPLE / "cases.toml")
    assert {c.shading for c in cases} == {"gouraud", "phong", "blinn-phong"}
    for case in cases:
        assert case.program.from_files and case.program.fragment.parent.resolve() == (EXAMPLE / "shaders")
        assert dict(case.program.interface.uniforms) == {"u_eye": "uCameraPos", "u_light_count": "uNumLights"}
        assert dict(case.program.uniforms) == {"uExposure": 1.0}


def test_the_example_passes_check_and_regress(tmp_path, capsys):
    cases = tmp_path / "regression"
    shutil.copytree(EXAMPLE, cases, ignore=shutil.ignore_patterns("baselines", "__pycache__"))
    text = (cases / "cases.toml").read_text()
    (cases / "cases.toml").write_text(text.replace('"../../models/', f'"{ROOT / "models"}/'))
    assert main(["check", str(cases / "cases.toml"), "--visibility", "gpu"]) == 0
    assert main(["regress", str(cases / "cases.toml"), "--update"]) == 0
    assert main(["regress", str(cases / "cases.toml")]) == 0
    out = capsys.readouterr().out
    assert "5 passed, 0 failed" in out and "note:" not in out
