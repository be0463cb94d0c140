"""Sharded suites: --shard of regress and check, --phongpack-shard of the plugin, `report merge`,
and the CI example's local script."""

from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from phongpack.cli import main
from phongpack.verify import baselines as bl
from phongpack.verify.shards import Shard, parse_shard, select, shard_of

from conftest import MODELS, ROOT

pytestmark = pytest.mark.slow  # runs pytest and phongpack in subprocesses

# Six tiny cases; by sha256 of their names, shard 1/3 holds the first two, 2/3 the next two, 3/3 the last two.
SPLIT_3 = {"torus-phong": 1, "sphere-gouraud": 1, "torus-blinn": 2, "sphere-wide": 2, "cube-phong": 3, "cube-wide": 3}
SHADING = {"phong": "phong", "gouraud": "gouraud", "blinn": "blinn-phong", "wide": "phong"}


def cases_text(names) -> str:
    """A cases file of ``names`` ('<model>-<kind>'), each 24x16 but the 'wide' ones (32x12)."""
    out = ['[defaults]\nsize = "24x16"\n']
    model = {"torus": "torus.obj", "sphere": "sphere_low.obj", "cube": "cube.obj"}
    for name in names:
        m, kind = name.split("-")
        size = '\nsize = "32x12"' if kind == "wide" else ""
        out.append(f'[[cases]]\nname = "{name}"\nmodel = "{MODELS / model[m]}"\nshading = "{SHADING[kind]}"{size}\n')
    return "\n".join(out)


@pytest.fixture
def suite(tmp_path):
    """A folder with cases.toml (the six cases of SPLIT_3)."""
    (tmp_path / "cases.toml").write_text(cases_text(SPLIT_3))
    return tmp_path


def names_of(report: Path) -> dict[str, bool]:
    """case name -> passed, from a report folder's report.json."""
    doc = json.loads((report / "report.json").read_text())
    return {e["name"]: e["passed"] for e in doc["entries"]}


# --- the split ----------------------------------------------------------------------------------

def test_the_split_is_sha256_of_the_name():
    # The documented formula, computed here on its own: a change of hash (Python's hash() is
    # salted per process) would move every user's cases between CI jobs.
    for name, index in SPLIT_3.items():
        expected = int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], "big") % 3 + 1
        assert shard_of(name, 3) == expected == index
    assert [shard_of("torus-phong", n) for n in (1, 2, 4, 5)] == [1, 1, 1, 1]
    assert [shard_of("cube-wide", n) for n in (1, 2, 4, 5)] == [1, 2, 2, 1]


def test_every_name_in_exactly_one_shard_and_adding_one_moves_no_other():
    names = [f"case-{i}" for i in range(300)]
    for n in (1, 2, 3, 4, 7):
        shards = [select(names, Shard(i, n), str) for i in range(1, n + 1)]
        assert sorted(x for s in shards for x in s) == sorted(names)  # each once: a partition
        assert all(shards), "300 names leave no shard of up to 7 empty"
        # Adding and removing cases: every other case stays in its shard (its order too).
        grown = names[:150] + ["new-a"] + names[150:] + ["new-b"]
        shrunk = names[1:]
        for i in range(1, n + 1):
            assert [x for x in select(grown, Shard(i, n), str) if not x.startswith("new-")] == shards[i - 1]
            assert select(shrunk, Shard(i, n), str) == [x for x in shards[i - 1] if x != "case-0"]
    assert select(names, Shard(1, 1), str) == names == select(names, None, str)


@pytest.mark.parametrize("text", ["0/4", "5/4", "2/0", "x", "1/", "-1/3", "1/2/3", "", "1.5/3", "/3"])
def test_parse_refuses(text):
    with pytest.raises(ValueError, match=r"^shard: expected I/N, shard I of N with whole numbers 1 <= I <= N"):
        parse_shard(text)


def test_parse_accepts():
    assert parse_shard("2/4") == Shard(2, 4) and str(parse_shard(" 1 / 1 ")) == "1/1"


# --- regress and check --shard ------------------------------------------------------------------

@pytest.mark.parametrize("command", ["regress", "check"])
@pytest.mark.parametrize("args", [["--shard", "0/4"], ["--shard", "5/4"], ["--shard", "2/0"], ["--shard", "x"],
                                  ["--shard", "1/"], ["--shard", "-1/3"], ["--shard=-1/3"], ["--shard", "1/2/3"]])
def test_bad_shard_is_one_line_and_writes_nothing(suite, capsys, command, args):
    extra = ["--update"] if command == "regress" else []
    code = main([command, str(suite / "cases.toml"), *args, "--report", str(suite / "report"), *extra])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert re.match(r"phongpack: error: --shard: expected I/N, shard I of N with whole numbers 1 <= I <= N "
                    r"\(e\.g\. 2/4\); got '", err)
    assert sorted(p.name for p in suite.iterdir()) == ["cases.toml"]


def test_shard_of_one_model_is_refused(tmp_path, capsys):
    code = main(["check", str(MODELS / "cube.obj"), "--shard", "1/2", "--report", str(tmp_path / "r")])
    assert code == 2 and not (tmp_path / "r").exists()
    assert capsys.readouterr().err == ("phongpack: error: --shard: applies to check of a cases file (.toml) only; "
                                       "the check of one model runs its variants in one go\n")


def test_regress_shards_update_report_and_merge(suite, capsys):
    cases = str(suite / "cases.toml")
    base = suite / "baselines"
    # --update of one shard writes that shard's baselines only, and says which shard ran.
    assert main(["regress", cases, "--shard", "2/3", "--update"]) == 0
    out = capsys.readouterr().out
    assert f"shard 2/3: 2 of the 6 cases in {cases}" in out
    assert "--update: wrote 2 baseline(s): torus-blinn, sphere-wide" in out
    assert sorted(p.name for p in base.iterdir()) == ["sphere-wide.npz", "sphere-wide.png",
                                                      "torus-blinn.npz", "torus-blinn.png"]
    assert main(["regress", cases, "--update"]) == 0
    # One case fails: its baseline is another image of the same size.
    image, meta = bl.load(base, "cube-phong")
    bl.save(base, "cube-phong", np.clip(image + 0.1, 0, 1).astype(np.float32), meta)
    capsys.readouterr()
    assert main(["regress", cases, "--report", str(suite / "all")]) == 1
    for i in (1, 2, 3):
        code = main(["regress", cases, "--shard", f"{i}/3", "--report", str(suite / f"shard-{i}")])
        assert code == (1 if i == 3 else 0)
        page = (suite / f"shard-{i}" / "index.html").read_text()
        assert f"<li>shard: {i}/3</li>" in page  # the report says which shard it is
        assert json.loads((suite / f"shard-{i}" / "report.json").read_text())["shard"] == f"{i}/3"
        assert names_of(suite / f"shard-{i}") == {n: n != "cube-phong" for n, s in SPLIT_3.items() if s == i}
    capsys.readouterr()
    merged = suite / "merged"
    code = main(["report", "merge", str(merged), *(str(suite / f"shard-{i}") for i in (3, 1, 2))])
    out = capsys.readouterr().out
    assert code == 1  # a case failed
    assert "shard 3/3 (" in out and "): 2 cases, 1 passed, 1 failed" in out
    assert "merged 3 reports: 6 cases, 5 passed, 1 failed" in out
    # The merged rows are the unsharded report's: the same names, verdicts and rows, in its order.
    whole = json.loads((suite / "all" / "report.json").read_text())
    doc = json.loads((merged / "report.json").read_text())
    assert names_of(merged) == names_of(suite / "all") == {n: n != "cube-phong" for n in SPLIT_3}
    assert [e["row"] for e in doc["entries"]] == [e["row"] for e in whole["entries"]]
    assert {e["name"]: e["shard"] for e in doc["entries"]} == {n: f"{s}/3" for n, s in SPLIT_3.items()}
    page = (merged / "index.html").read_text()
    assert '<span id="passed">5</span> passed, <span id="failed">1</span> failed' in page
    assert page.count('<tr class="fail" data-case=') == 1 and page.count('<tr class="pass" data-case=') == 5
    assert re.search(r'<tr data-shard="3/3"><td>3/3</td><td>[^<]*shard-3</td><td class="cases">2</td>'
                     r'<td class="passed">1</td><td class="failed">1</td></tr>', page)
    # Every image the page shows was copied, byte for byte.
    shown = set(re.findall(r'(?:src|data-srgb)="(img/[^"]+)"', page))
    assert shown and shown == {f for e in doc["entries"] for f in e["files"]}
    assert all((merged / f).read_bytes() == (suite / "all" / f).read_bytes() for f in shown)
    # The context lines all shards share stay; those they differ in (programs) go.
    assert doc["context"]["cases file"] == cases and doc["context"]["GL renderer"] == whole["context"]["GL renderer"]
    assert "programs" not in doc["context"] and "shard" not in doc["context"]


def test_an_empty_shard_is_not_an_error(suite, capsys):
    cases = str(suite / "cases.toml")
    n = 8
    empty = next(i for i in range(1, n + 1) if not select(SPLIT_3, Shard(i, n), str))
    assert main(["regress", cases, "--shard", f"{empty}/{n}", "--update"]) == 0
    assert f"shard {empty}/{n} holds no case of the 6 in {cases}; nothing to run" in capsys.readouterr().out
    assert not (suite / "baselines").exists()
    # With --report, an empty report of that shard: a merge of every shard's report finds it.
    assert main(["regress", cases, "--shard", f"{empty}/{n}", "--report", str(suite / "r")]) == 0
    assert names_of(suite / "r") == {} and json.loads((suite / "r" / "report.json").read_text())["shard"] == f"{empty}/{n}"
    assert main(["check", cases, "--shard", f"{empty}/{n}"]) == 0
    assert f"shard {empty}/{n} holds no case of the 6" in capsys.readouterr().out


def test_check_shard_runs_its_cases_only(suite, capsys):
    cases = str(suite / "cases.toml")
    assert main(["check", cases, "--shard", "1/3", "--report", str(suite / "c1")]) == 0
    out = capsys.readouterr().out
    assert f"shard 1/3: 2 of the 6 cases in {cases}" in out and "2 passed, 0 failed" in out
    rows = [line.split()[0] for line in out.splitlines() if re.match(r"\S+\s+(pass|FAIL)\s", line)]
    assert sorted(rows) == ["sphere-gouraud", "torus-phong"]
    assert names_of(suite / "c1") == {"torus-phong": True, "sphere-gouraud": True}
    assert json.loads((suite / "c1" / "report.json").read_text())["shard"] == "1/3"


# --- report merge refusals ----------------------------------------------------------------------

@pytest.fixture
def reports(suite, capsys):
    """Regress reports of shard 1/3 and 2/3 and a check report of shard 3/3, beside the suite."""
    cases = str(suite / "cases.toml")
    assert main(["regress", cases, "--update"]) == 0
    for i in (1, 2):
        assert main(["regress", cases, "--shard", f"{i}/3", "--report", str(suite / f"shard-{i}")]) == 0
    assert main(["check", cases, "--shard", "3/3", "--report", str(suite / "check-3")]) == 0
    capsys.readouterr()
    return suite


def merge_refused(capsys, *args: str) -> str:
    code = main(["report", "merge", *args])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    return err.strip()


def test_merge_refusals(reports, capsys):
    s = reports
    out = s / "merged"
    plain = s / "plain"
    plain.mkdir()
    (plain / "notes.txt").write_text("mine")
    err = merge_refused(capsys, str(out), str(s / "shard-1"), str(plain))
    assert err == (f"phongpack: error: DIR {plain}: not a phongpack report (no report.json); give report folders "
                   f"that regress, check or the pytest plugin wrote")
    (plain / "report.json").write_text('{"format": "something else"}')
    assert "report.json is not a phongpack report's" in merge_refused(capsys, str(out), str(plain))
    assert "(no such folder)" in merge_refused(capsys, str(out), str(s / "nope"))
    # A report whose image is gone is not whole.
    os.remove(next((s / "shard-2" / "img").glob("*.diff.png")))
    assert re.search(r"DIR .*shard-2: not a phongpack report \(img/.*\.diff\.png, an image of case '.*', is missing\)",
                     merge_refused(capsys, str(out), str(s / "shard-2")))
    # The same case in two reports: one report given twice, or overlapping runs.
    assert (f"DIR {s / 'shard-1'}: case 'sphere-gouraud' is also in {s / 'shard-1'}; a case may be in one report "
            f"only (give each shard's report once)") in merge_refused(capsys, str(out), str(s / "shard-1"), str(s / "shard-1"))
    # Regress's and check's reports compare with different references.
    assert (f"DIR {s / 'check-3'}: a report against the oracle, {s / 'shard-1'} one against the baseline; merge "
            f"the reports of one command") in merge_refused(capsys, str(out), str(s / "shard-1"), str(s / "check-3"))
    assert not out.exists()
    # OUT exists: kept without --overwrite; never one of the DIRs.
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert (f"OUT {out}: already exists; pass --overwrite to replace the report there, or choose another OUT"
            in merge_refused(capsys, str(out), str(s / "shard-1")))
    assert "holds other files and no earlier phongpack report" in merge_refused(
        capsys, str(out), str(s / "shard-1"), "--overwrite")
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    assert "is one of the DIRs" in merge_refused(capsys, str(s / "shard-1"), str(s / "shard-1"), "--overwrite")
    # --overwrite replaces an earlier merged report; a missing shard is a warning, not an error.
    code = main(["report", "merge", str(s / "m"), str(s / "shard-1")])
    assert code == 0
    capsys.readouterr()
    code = main(["report", "merge", str(s / "m"), str(s / "check-3"), "--overwrite"])
    assert code == 0
    captured = capsys.readouterr()
    assert names_of(s / "m") == {"cube-phong": True, "cube-wide": True}
    assert "phongpack report merge: warning: no report of shard(s) 1/3, 2/3: the merged report is not the whole suite" \
        in captured.err


# --- the CI example -----------------------------------------------------------------------------

def test_run_shards_script_merges_every_case_once(suite, capsys):
    cases = suite / "cases.toml"
    assert main(["regress", str(cases), "--update"]) == 0
    out = suite / "out"
    env = {**os.environ, "PHONGPACK": f"{sys.executable} -m phongpack",
           "PYTHONPATH": os.pathsep.join([str(ROOT / "harness"), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run(["bash", str(ROOT / "examples" / "ci" / "run_shards.sh"), str(cases), str(out)],
                          env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ["merged", "shard-1", "shard-2", "shard-3", "shard-4"]
    doc = json.loads((out / "merged" / "report.json").read_text())
    assert sorted(e["name"] for e in doc["entries"]) == sorted(SPLIT_3)  # every case, once
    assert {e["name"]: e["shard"] for e in doc["entries"]} == {n: f"{shard_of(n, 4)}/4" for n in SPLIT_3}
    assert "merged 4 reports: 6 cases, 6 passed, 0 failed" in proc.stdout


def test_ci_workflow_runs_four_shards_and_merges():
    text = (ROOT / "examples" / "ci" / "regress-shards.yml").read_text()
    assert "shard: [1, 2, 3, 4]" in text
    assert "--shard ${{ matrix.shard }}/4" in text and "--report" in text
    assert "phongpack report merge" in text and "actions/upload-artifact" in text and "actions/download-artifact" in text


# --- the plugin ---------------------------------------------------------------------------------

PLUGIN_TESTS = '''
import numpy as np
import pytest

@pytest.mark.parametrize("i", range(12))
def test_x(i, phongpack_baseline):
    phongpack_baseline.check(f"b{i}", np.full((6, 8, 4), i / 12, np.float32))
'''


def ran(result) -> set[str]:
    return set(re.findall(r"(test_sel\.py::test_x\[\d+\]) PASSED", result.stdout.str()))


def test_plugin_shard_selection(pytester):
    pytester.makepyfile(test_sel=PLUGIN_TESTS)
    every = {f"test_sel.py::test_x[{i}]" for i in range(12)}
    seen = []
    for i in (1, 2, 3):
        result = pytester.runpytest_inprocess("-p", "no:cacheprovider", "-v", "--phongpack-shard", f"{i}/3",
                                              "--phongpack-baselines", str(pytester.path / "b"), "--phongpack-update")
        assert result.ret == 0
        got = ran(result)
        assert got == {n for n in every if shard_of(n, 3) == i}
        result.stdout.fnmatch_lines([f"--phongpack-shard {i}/3: {len(got)} of the 12 tests collected",
                                     f"*{len(got)} passed, {12 - len(got)} deselected*"])
        seen.append(got)
    assert set().union(*seen) == every and sum(map(len, seen)) == 12
    # Only the shard's baselines were written: b<i> of its tests.
    assert sorted(p.stem for p in (pytester.path / "b").glob("*.npz")) == sorted(f"b{i}" for i in range(12))
    n = 40
    empty = next(i for i in range(1, n + 1) if not any(shard_of(x, n) == i for x in every))
    result = pytester.runpytest_inprocess("-p", "no:cacheprovider", "--phongpack-shard", f"{empty}/{n}",
                                          "--phongpack-baselines", str(pytester.path / "b"))
    assert result.ret == 0  # pytest alone would say 5: no tests ran
    result.stdout.fnmatch_lines([f"--phongpack-shard {empty}/{n}: shard {empty}/{n} holds no test of the 12 collected"])


@pytest.mark.parametrize("value", ["0/4", "5/4", "2/0", "x", "1/", "=-1/3", "1/2/3"])
def test_plugin_bad_shard_is_a_usage_error(pytester, value):
    pytester.makepyfile(test_sel=PLUGIN_TESTS)
    args = [f"--phongpack-shard{value}"] if value.startswith("=") else ["--phongpack-shard", value]
    result = pytester.runpytest_inprocess("-p", "no:cacheprovider", *args)
    assert result.ret == 4
    result.stderr.fnmatch_lines(["*argument --phongpack-shard: expected I/N, shard I of N with whole numbers "
                                 "1 <= I <= N (e.g. 2/4); got *"])
    assert "Traceback" not in result.stderr.str() and not (pytester.path / "baselines").exists()


def test_plugin_shard_under_xdist_with_a_report(pytester):
    pytester.makepyfile(test_sel=PLUGIN_TESTS)
    report = pytester.path / "report"
    base = pytester.path / "b"
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider", "-n", "2", "--phongpack-shard", "2/3",
                                           "--phongpack-baselines", str(base), "--phongpack-update",
                                           "--phongpack-report", str(report))
    want = sorted(f"b{i}" for i in range(12) if shard_of(f"test_sel.py::test_x[{i}]", 3) == 2)
    assert result.ret == 0, result.stdout.str()[-3000:]
    result.assert_outcomes(passed=len(want))
    # What ran is what the workers checked and wrote: the baselines and the report's rows.
    assert sorted(p.stem for p in base.glob("*.npz")) == want
    doc = json.loads((report / "report.json").read_text())
    assert doc["shard"] == "2/3" and "<li>shard: 2/3</li>" in (report / "index.html").read_text()
    assert sorted(e["name"] for e in doc["entries"]) == want
    result.stdout.fnmatch_lines([f"--phongpack-shard 2/3: {len(want)} of the 12 tests collected"])


def test_merge_refuses_a_report_of_another_version(tmp_path, capsys):
    """Rows are HTML of one layout and approve records of one content: a report.json of another
    version is refused in one line, nothing written."""
    import json

    import numpy as np

    from phongpack.verify.report import REPORT_VERSION, Entry, write_report

    image = np.zeros((4, 4, 4), np.float32)
    write_report(tmp_path / "a", [Entry(name="x", passed=True, image=image, baseline=image)])
    doc = json.loads((tmp_path / "a" / "report.json").read_text())
    assert doc["version"] == REPORT_VERSION == 2
    doc["version"] = 1
    (tmp_path / "a" / "report.json").write_text(json.dumps(doc))
    assert main(["report", "merge", str(tmp_path / "m"), str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "report.json version 1; this phongpack reads version 2: write it again" in err
    assert not (tmp_path / "m").exists()
