"""examples/regression: the app's export cannot drift from what phongpack export writes, and its cases run."""

from __future__ import annotations

import importlib.util
import shutil

from phongpack.cli import main
from phongpack.model.program import load_program_table
from phongpack.verify.cases import load_cases

from conftest import ROOT

EXAMPLE = ROOT / "examples" / "regression"


def _make_shaders():
    """examples/regression/make_shaders.py as a module (it is a script, not a package)."""
    spec = importlib.util.spec_from_file_location("make_shaders", EXAMPLE / "make_shaders.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_checked_in_copy_is_what_make_shaders_makes(tmp_path, capsys):
    make_shaders = _make_shaders()
    assert make_shaders.main([str(tmp_path / "shaders")]) == 0
    made = sorted(p.name for p in (tmp_path / "shaders").iterdir())
    assert made == sorted(p.name for p in (EXAMPLE / "shaders").iterdir()) == sorted(make_shaders.FILES)
    for name in made:
        assert (tmp_path / "shaders" / name).read_text() == (EXAMPLE / "shaders" / name).read_text(), name
    # export --check says the same of the checked-in folder: what this version writes.
    capsys.readouterr()
    assert main(["export", "--check", str(EXAMPLE / "shaders")]) == 0


def test_a_hand_edit_of_the_copy_shows_as_drift(tmp_path, capsys):
    shutil.copytree(EXAMPLE / "shaders", tmp_path / "shaders")
    frag = tmp_path / "shaders" / "blinn-phong.frag"
    text = frag.read_text()
    assert text.count("dot(n, hv / len)") == 1
    frag.write_text(text.replace("dot(n, hv / len)", "dot(n, hv)"))
    capsys.readouterr()
    assert main(["export", "--check", str(tmp_path / "shaders")]) == 1
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1 and out[0].startswith(f"{frag}:") and "dot(n, hv)" in out[0]


def test_the_copy_has_my_names_and_my_exposure_in_every_file():
    make_shaders = _make_shaders()
    for path in sorted((EXAMPLE / "shaders").iterdir()):
        text = path.read_text()
        if path.suffix == ".toml":  # the program table: our names = mine
            table, api = load_program_table(path)
            assert dict(table.interface.uniforms) == make_shaders.RENAMES and api == "gl", path.name
            continue
        code = "\n".join(line.split("//", 1)[0] for line in text.splitlines())
        assert "u_eye" not in code and "u_light_count" not in code and "u_exposure" not in code, path.name
        if path.suffix == ".frag":
            assert text.count("uniform float uExposure;") == 1 and "c * uExposure" in text, path.name
            assert "#if" not in code, path.name  # resolved: no option left to set by hand


def test_the_cases_file_draws_every_variant_from_the_copy():
    cases = load_cases(EXAMPLE / "cases.toml")
    assert {c.shading for c in cases} == {"gouraud", "phong", "blinn-phong"}
    for case in cases:
        assert case.program.from_files and case.program.fragment.parent.resolve() == (EXAMPLE / "shaders")
        # The names come from the export's program table: the cases file writes none.
        assert dict(case.program.interface.uniforms) == {"u_eye": "uCameraPos", "u_light_count": "uNumLights",
                                                         "u_exposure": "uExposure"}
        assert dict(case.program.uniforms) == {}
    text = (EXAMPLE / "cases.toml").read_text()
    assert "[program" not in text and "uCameraPos" not in text


def test_exposure_applied_twice_fails_check(tmp_path, capsys):
    # The bug a copy with its own exposure could hide: the oracle knows the output stage, so
    # check fails a copy that multiplies the exposure in twice (regress alone would not).
    cases = tmp_path / "regression"
    shutil.copytree(EXAMPLE, cases, ignore=shutil.ignore_patterns("baselines", "__pycache__"))
    text = (cases / "cases.toml").read_text()
    (cases / "cases.toml").write_text(text.replace('"../../models/', f'"{ROOT / "models"}/'))
    frag = cases / "shaders" / "phong.frag"
    body = frag.read_text()
    assert body.count("clamp(c * uExposure,") == 1
    frag.write_text(body.replace("clamp(c * uExposure,", "clamp(c * uExposure * uExposure,"))
    capsys.readouterr()
    assert main(["check", str(cases / "cases.toml")]) == 1
    rows = {line.split()[0]: line.split()[1] for line in capsys.readouterr().out.splitlines()
            if line.startswith(("torus-", "sphere-", "cube-"))}
    assert rows == {"torus-phong": "FAIL", "torus-blinn-phong": "pass", "sphere-high-blinn-phong": "pass",
                    "sphere-low-gouraud": "pass", "cube-phong": "FAIL"}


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
