"""`phongpack report approve`: a regress report's candidates become the baselines, nothing else moves."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from phongpack.cli import main
from phongpack.verify import baselines as bl

from conftest import GLSL, MODELS
from mutants import make_mutant

CASES = f"""
[defaults]
size = "40x32"

[[cases]]
name = "torus-phong"
model = "{MODELS / 'torus.obj'}"
shading = "phong"

[[cases]]
name = "sphere-blinn"
model = "{MODELS / 'sphere_low.obj'}"
shading = "blinn-phong"

[[cases]]
name = "cube-gouraud"
model = "{MODELS / 'cube.obj'}"
shading = "gouraud"
"""


@pytest.fixture
def failed_run(tmp_path, capsys, monkeypatch):
    """Baselines of the three cases, then a run with the Blinn half vector left unnormalised
    (sphere-blinn and cube-gouraud, Gouraud's highlight being Blinn's, fail) and a new case with
    none: its report, at out/r."""
    monkeypatch.chdir(tmp_path)
    Path("cases.toml").write_text(CASES)
    assert main(["regress", "cases.toml", "--update"]) == 0
    Path("cases.toml").write_text(CASES + f'\n[[cases]]\nname = "quad-phong"\nmodel = "{MODELS / "quad.obj"}"\n')
    glsl = make_mutant(GLSL, tmp_path / "glsl", "blinn-h-not-normalised")
    os.mkdir("out")
    assert main(["regress", "cases.toml", "--glsl-dir", str(glsl), "--report", "out/r"]) == 1
    capsys.readouterr()
    return tmp_path, glsl


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_approve_writes_the_failed_and_missing_cases_candidates(failed_run, capsys):
    root, glsl = failed_run
    before = _snapshot(root / "baselines")
    doc = json.loads((root / "out" / "r" / "report.json").read_text())
    assert {e["name"] for e in doc["entries"] if "approve" in e} == {"sphere-blinn", "cube-gouraud", "quad-phong"}
    assert main(["report", "approve", "out/r"]) == 0
    out = capsys.readouterr().out
    assert "approved sphere-blinn: baselines/sphere-blinn.npz, baselines/sphere-blinn.png" in out
    assert "approved quad-phong:" in out
    after = _snapshot(root / "baselines")
    assert {k for k in after if after[k] != before.get(k)} == {f"{n}.{e}" for n in ("sphere-blinn", "cube-gouraud",
                                                                                   "quad-phong") for e in ("npz", "png")}
    assert after["torus-phong.npz"] == before["torus-phong.npz"]
    # The approved images are the run's: the same run passes now, with nothing rendered by approve.
    assert main(["regress", "cases.toml", "--glsl-dir", str(glsl)]) == 0
    assert bl.load(root / "baselines", "sphere-blinn")[1]["shader_hash"]


def test_approve_refuses_a_baseline_changed_since_the_run_and_a_tampered_candidate(failed_run, capsys):
    root, glsl = failed_run
    assert main(["regress", "cases.toml", "--glsl-dir", str(glsl), "--update"]) == 0  # someone updated first
    before = _snapshot(root / "baselines")
    capsys.readouterr()
    assert main(["report", "approve", "out/r"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "has changed since the run" in err
    assert _snapshot(root / "baselines") == before
    candidate = root / "out" / "r" / "img" / "sphere-blinn.candidate.npz"
    (root / "baselines" / "sphere-blinn.npz").unlink()
    candidate.write_bytes(candidate.read_bytes()[:-1] + b"x")
    assert main(["report", "approve", "out/r", "sphere-blinn"]) == 2
    assert "does not match the hash the run recorded" in capsys.readouterr().err
    assert not (root / "baselines" / "sphere-blinn.npz").exists()


def test_approve_only_the_named_cases_and_refuse_others(failed_run, capsys):
    root, _ = failed_run
    before = _snapshot(root / "baselines")
    assert main(["report", "approve", "out/r", "quad-phong"]) == 0
    assert "approved quad-phong" in capsys.readouterr().out
    after = _snapshot(root / "baselines")
    assert set(after) - set(before) == {"quad-phong.npz", "quad-phong.png"}
    assert all(after[k] == before[k] for k in before)  # the failed cases named by no one stay as they were
    for name, message in (("torus-phong", "CASE torus-phong: passed in out/r; nothing to approve"),
                          ("nope", "CASE nope: not a case of out/r")):
        assert main(["report", "approve", "out/r", name]) == 2
        assert message in capsys.readouterr().err


def test_approve_from_a_merged_report_of_shards(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("cases.toml").write_text(CASES)
    os.mkdir("out")
    for i in (1, 2):
        main(["regress", "cases.toml", "--shard", f"{i}/2", "--report", f"out/s{i}"])
    assert main(["report", "merge", "out/all", "out/s1", "out/s2"]) == 1
    capsys.readouterr()
    assert main(["report", "approve", "out/all"]) == 0
    assert capsys.readouterr().out.count("approved ") == 3
    assert main(["regress", "cases.toml"]) == 0


def test_the_report_prints_the_approve_command_of_each_failed_case(failed_run):
    root, _ = failed_run
    page = (root / "out" / "r" / "index.html").read_text()
    for name in ("sphere-blinn", "cube-gouraud", "quad-phong"):
        assert f"<code>phongpack report approve REPORT {name}</code> (REPORT: this report's folder)" in page
    assert 'data-approve="torus-phong"' not in page  # a passing case has nothing to accept


def test_approve_refuses_a_report_of_another_cases_file_or_not_regress(failed_run, capsys, tmp_path_factory):
    """Each refused in one line, nothing written: a checkout whose cases file does not hold the
    report's cases (another cases file at that path), one without the run's cases file, a check
    report (against the oracle: no candidates) and the plugin's (none either)."""
    root, _ = failed_run
    before = _snapshot(root / "baselines")
    kept = (root / "cases.toml").read_text()
    (root / "cases.toml").write_text(CASES.replace('"sphere-blinn"', '"sphere-other"'))
    assert main(["report", "approve", "out/r", "sphere-blinn"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a case of cases.toml here, so the report is of another cases file" in err
    (root / "cases.toml").unlink()
    assert main(["report", "approve", "out/r"]) == 2
    assert "the run's cases file cases.toml is not here" in capsys.readouterr().err
    assert _snapshot(root / "baselines") == before
    # With --baselines the folder is the user's word: approved there.
    elsewhere = tmp_path_factory.mktemp("elsewhere") / "b"
    elsewhere.mkdir()
    assert main(["report", "approve", "out/r", "quad-phong", "--baselines", str(elsewhere)]) == 0
    assert sorted(p.name for p in elsewhere.iterdir()) == ["quad-phong.npz", "quad-phong.png"]
    capsys.readouterr()
    (root / "cases.toml").write_text(kept)
    assert main(["check", "cases.toml", "--report", "out/c"]) == 0
    capsys.readouterr()
    assert main(["report", "approve", "out/c"]) == 2
    assert "a check report (its cases against the oracle), which keeps no candidates" in capsys.readouterr().err
    assert _snapshot(root / "baselines") == before


def test_approve_refuses_a_report_that_keeps_no_candidates(tmp_path, capsys):
    """The pytest plugin's report (failed rows, no candidates) is refused, naming what writes baselines there."""
    import numpy as np

    from phongpack.verify.report import Entry, write_report

    image = np.zeros((4, 4, 4), np.float32)
    write_report(tmp_path / "plugin", [Entry(name="t", passed=False, reasons=["max_abs 1 > 0.002"], image=image,
                                             baseline=image)])
    write_report(tmp_path / "mixed", [Entry(name="t", passed=False, reasons=["max_abs 1 > 0.002"], image=image,
                                            baseline=image), Entry(name="u", passed=True, image=image, baseline=image)])
    for folder in ("plugin", "mixed"):  # a passing case beside it changes nothing
        assert main(["report", "approve", str(tmp_path / folder)]) == 2
        err = capsys.readouterr().err
        assert "case 't' failed but keeps no candidate: the report is not a regress run's" in err, err
        assert "its own update mode" in err
    assert main(["report", "approve", str(tmp_path / "mixed"), "t"]) == 2
    assert "CASE t: failed but keeps no candidate" in capsys.readouterr().err
    write_report(tmp_path / "empty", [])
    assert main(["report", "approve", str(tmp_path / "empty")]) == 2
    assert "holds no case (an empty shard's report?); nothing to approve" in capsys.readouterr().err


def test_approve_refuses_a_report_of_other_sources(failed_run, capsys):
    """A report whose shader files are not the ones here (the bug undone since the run, an old CI
    artifact): approving it would store images these files no longer draw."""
    root, glsl = failed_run
    before = _snapshot(root / "baselines")
    doc = json.loads((root / "out" / "r" / "report.json").read_text())
    sources = next(e for e in doc["entries"] if e["name"] == "sphere-blinn")["approve"]["sources"]
    assert any(p.endswith("lighting.glsl") for p in sources)  # the includes too, by their path here
    lighting = glsl / "chunks" / "lighting.glsl"
    lighting.write_text(lighting.read_text().replace("dot(n, hv)", "dot(n, hv / len)"))  # the bug undone
    assert main(["report", "approve", "out/r", "sphere-blinn"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "lighting.glsl differs from the run's, so the report's images are not" in err
    assert _snapshot(root / "baselines") == before
