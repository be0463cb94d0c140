"""`phongpack regress`: the whole baseline cycle, bad input, -j, FLIP (the HTML report in a browser: test_report.py)."""

from __future__ import annotations

import io
import os
import re
import shutil
import zipfile
from pathlib import Path

import pytest

from phongpack.verify import baselines as bl
from phongpack.cli import main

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
scene = "scene.toml"
max_abs = 0.01
"""


@pytest.fixture
def project(tmp_path):
    (tmp_path / "scene.toml").write_text("[material]\nemission = [0.05, 0.02, 0.0]\n")
    (tmp_path / "cases.toml").write_text(CASES)
    return tmp_path


def regress(project: Path, *args: str) -> int:
    return main(["regress", str(project / "cases.toml"), *args])


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())} if folder.exists() else {}


def test_full_cycle(project, capsys):
    base = project / "baselines"
    # 1. No baseline: every case fails, says how to create it, and nothing is written.
    assert regress(project) == 1
    out = capsys.readouterr().out
    assert out.count("run with --update to create it") == 3 and "0 passed, 3 failed" in out
    assert not base.exists()
    # 2. --update creates them, and says which.
    got = regress(project, "--update")
    assert got == 0
    out = capsys.readouterr().out
    assert "--update: wrote 3 baseline(s): torus-phong, sphere-blinn, cube-gouraud" in out
    assert sorted(p.name for p in base.iterdir()) == sorted(
        f"{n}.{e}" for n in ("torus-phong", "sphere-blinn", "cube-gouraud") for e in ("npz", "png"))
    image, meta = bl.load(base, "torus-phong")
    assert image.shape == (32, 40, 4) and meta["gl_renderer"] and meta["shader_hash"] and meta["phongpack"]
    assert meta["gl_version"] and meta["program"] and meta["created"] and meta["case"]["shading"] == "phong"
    assert meta["tolerances"]["max_abs"] == 2e-3
    cube_meta = bl.load(base, "cube-gouraud")[1]
    assert cube_meta["tolerances"]["max_abs"] == 0.01
    # 3. A rerun passes.
    assert regress(project) == 0
    assert "3 passed, 0 failed" in capsys.readouterr().out
    stored = snapshot(base)
    # 4. A mutated shader fails with a diff picture in the report; baselines stay byte-identical.
    glsl = make_mutant(GLSL, project / "glsl", "blinn-h-not-normalised")
    report = project / "report"
    got = regress(project, "--glsl-dir", str(glsl), "--report", str(report))
    assert got == 1
    out = capsys.readouterr().out
    assert "1 passed, 2 failed" in out and "shader sources changed since the baseline" in out
    assert (report / "img" / "sphere-blinn.diff.png").stat().st_size > 0
    assert snapshot(base) == stored
    # 5. --update writes only the failing cases (Phong has no half vector: it still passes).
    got = regress(project, "--glsl-dir", str(glsl), "--update")
    assert got == 0
    out = capsys.readouterr().out
    assert "--update: wrote 2 baseline(s): sphere-blinn, cube-gouraud" in out
    after = snapshot(base)
    assert after["torus-phong.npz"] == stored["torus-phong.npz"]
    assert after["sphere-blinn.npz"] != stored["sphere-blinn.npz"]
    # 6. The mutated shaders now pass against their accepted baselines.
    got = regress(project, "--glsl-dir", str(glsl))
    assert got == 0


@pytest.mark.slow  # runs another program (a subprocess or a -j worker pool)
def test_jobs_give_the_same_result(project, capsys):
    got = regress(project, "--update")
    assert got == 0
    got = regress(project, "-j", "2")
    assert got == 0
    assert "3 passed, 0 failed" in capsys.readouterr().out


def test_renderer_change_is_reported(project, capsys):
    got = regress(project, "--update")
    assert got == 0
    base = project / "baselines"
    image, meta = bl.load(base, "torus-phong")
    meta["gl_renderer"] = "Some Other GPU/PCIe/SSE2"
    bl.save(base, "torus-phong", image, meta)
    got = regress(project, "--report", str(project / "r"))
    assert got == 0
    out = capsys.readouterr().out
    assert "GL renderer changed: baseline from 'Some Other GPU/PCIe/SSE2'" in out
    assert "GL renderer changed" in (project / "r" / "index.html").read_text()


def test_flip_gate(project, capsys):
    assert bl.flip_available()
    text = (project / "cases.toml").read_text().replace('shading = "phong"\n', 'shading = "phong"\nflip = 0.05\n', 1)
    (project / "cases.toml").write_text(text)
    got = regress(project, "--update")
    assert got == 0
    image, _ = bl.load(project / "baselines", "torus-phong")
    outcome = bl.evaluate(image, image, bl.Tolerances(flip=0.05))
    assert outcome.passed and outcome.metrics["flip"] == 0.0
    darker = image.copy()
    darker[..., :3] *= 0.5
    failed = bl.evaluate(darker, image, bl.Tolerances(max_abs=1, mean_abs=1, max_over_fraction=1, flip=0.05))
    assert not failed.passed and failed.reasons[0].startswith("mean FLIP")


BAD_CASES = [
    ("syntax", "[[cases]\n", "not valid TOML"),
    ("no-cases", "[defaults]\nsize = \"8x8\"\n", "expected at least one [[cases]] table"),
    ("duplicate", '[[cases]]\nname = "a"\nmodel = "m.obj"\n[[cases]]\nname = "a"\nmodel = "m.obj"\n',
     "case 'a': duplicate name (cases[0] and cases[1])"),
    ("missing-model", '[[cases]]\nname = "a"\nmodel = "nope.obj"\n', "case 'a'.model:"),
    ("missing-scene", '[[cases]]\nname = "a"\nmodel = "m.obj"\nscene = "nope.toml"\n', "case 'a'.scene:"),
    ("unknown-key", '[[cases]]\nname = "a"\nmodel = "m.obj"\nshadng = "phong"\n', "unknown key; did you mean 'shading'?"),
    ("bad-name", '[[cases]]\nname = "a/b"\nmodel = "m.obj"\n', "cases[0].name: expected a name"),
    ("bad-tolerance", '[[cases]]\nname = "a"\nmodel = "m.obj"\nmax_abs = -1\n', "case 'a'.max_abs: expected a finite number >= 0"),
    ("bad-size", '[[cases]]\nname = "a"\nmodel = "m.obj"\nsize = "0x4"\n', "case 'a'.size: expected [W, H]"),
    ("bad-variant", '[[cases]]\nname = "a"\nmodel = "m.obj"\nshading = "toon"\n', "case 'a'.shading: expected one of"),
]


@pytest.mark.parametrize("name,text,message", BAD_CASES, ids=[c[0] for c in BAD_CASES])
def test_bad_cases_file(tmp_path, capsys, name, text, message):
    shutil.copy(MODELS / "cube.obj", tmp_path / "m.obj")
    (tmp_path / "cases.toml").write_text(text)
    code = main(["regress", str(tmp_path / "cases.toml"), "--update"])
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "baselines").exists()


def test_missing_cases_file(tmp_path, capsys):
    code = main(["regress", str(tmp_path / "nope.toml")])
    assert code == 2
    assert "cases file not found" in capsys.readouterr().err


def _damage(npz: Path, damage: str) -> None:
    """Replace a good baseline with something broken, or with something that is no baseline."""
    import pickle

    import numpy as np

    if damage == "truncate":
        npz.write_bytes(npz.read_bytes()[:100])
    elif damage == "garbage":
        npz.write_bytes(bytes(range(256)) * 4)
    elif damage == "no-image":
        with zipfile.ZipFile(npz, "w") as z:
            z.writestr("other.npy", b"")
    elif damage == "pickle":
        npz.write_bytes(pickle.dumps({"image": [1, 2, 3]}))
    elif damage == "other-npz":
        with open(npz, "wb") as fh:
            np.savez(fh, weights=np.zeros(3))
    elif damage == "object-array":
        with open(npz, "wb") as fh:
            np.savez(fh, image=np.array([{"a": 1}], dtype=object), meta=np.array("{}"))


DAMAGES = {"truncate": "baseline is corrupt or truncated", "garbage": "not a phongpack baseline (not an .npz archive)",
           "no-image": "not a phongpack baseline (no 'image' and 'meta' arrays", "pickle": "not a phongpack baseline",
           "other-npz": "not a phongpack baseline (no 'image' and 'meta' arrays",
           "object-array": "not a phongpack baseline ('image' is not a plain array)"}


@pytest.mark.parametrize("damage", sorted(DAMAGES))
def test_corrupt_baseline_fails_only_its_case(project, capsys, damage):
    got = regress(project, "--update")
    assert got == 0
    capsys.readouterr()
    npz = project / "baselines" / "sphere-blinn.npz"
    _damage(npz, damage)
    damaged = npz.read_bytes()
    report = project / "report"
    # Without --update: that case's row fails, naming the file; the others run, and so does the report.
    got = regress(project, "--report", str(report))
    assert got == 1
    captured = capsys.readouterr()
    rows = {line.split()[0]: line for line in captured.out.splitlines()[1:4]}
    assert rows["sphere-blinn"].split()[1] == "FAIL" and f"{npz}: {DAMAGES[damage]}" in rows["sphere-blinn"]
    assert rows["sphere-blinn"].endswith("run with --update to replace it")
    assert rows["torus-phong"].split()[1] == "pass" and rows["cube-gouraud"].split()[1] == "pass"
    assert "2 passed, 1 failed" in captured.out and captured.err == ""
    assert "pickle" not in (captured.out + captured.err).lower()  # numpy's own wording never reaches the user
    assert "not a phongpack baseline" in (report / "index.html").read_text() or damage == "truncate"
    assert npz.read_bytes() == damaged  # not overwritten without --update
    # With --update it is replaced, alone.
    got = regress(project, "--update")
    assert got == 0
    assert "--update: wrote 1 baseline(s): sphere-blinn" in capsys.readouterr().out
    replaced = bl.load(project / "baselines", "sphere-blinn")[0]
    assert replaced.shape == (32, 40, 4)


def test_preview_carries_the_image_hash(project):
    from PIL import Image

    code = regress(project, "--update")
    assert code == 0
    image, meta = bl.load(project / "baselines", "torus-phong")
    with Image.open(project / "baselines" / "torus-phong.png") as im:
        assert im.info[bl.HASH_KEY] == meta["image_sha256"] == bl.image_hash(image)


def test_interrupted_update_puts_every_old_baseline_back(project, capsys, monkeypatch):
    """Ctrl-C while --update renames its files: the old baselines come back, whole, and it says so."""
    import os

    from phongpack import imageio

    code = regress(project, "--update")
    assert code == 0
    base = project / "baselines"
    stored = snapshot(base)
    capsys.readouterr()
    real_replace = os.replace
    renamed = []

    def replace(src, dst):
        if Path(dst).name == "cube-gouraud.npz" and Path(src).name.startswith("."):  # the last rename
            raise KeyboardInterrupt
        renamed.append(Path(dst).name)
        real_replace(src, dst)

    monkeypatch.setattr(imageio.os, "replace", replace)
    glsl = make_mutant(GLSL, project / "glsl", "blinn-h-not-normalised")  # sphere-blinn and cube-gouraud fail
    code = regress(project, "--glsl-dir", str(glsl), "--update")
    assert code == 130
    assert capsys.readouterr().err.endswith("interrupted before any baseline was written\n")
    assert renamed[:3] == ["sphere-blinn.png", "sphere-blinn.npz", "cube-gouraud.png"]  # then put back
    monkeypatch.setattr(imageio.os, "replace", real_replace)
    assert snapshot(base) == stored  # no temporary file, no new preview beside an old .npz
    code = regress(project, "--glsl-dir", str(glsl), "--update")
    assert code == 0
    assert "--update: wrote 2 baseline(s): sphere-blinn, cube-gouraud" in capsys.readouterr().out


def test_a_mismatched_pair_is_caught(project, capsys):
    """Should a process die between the two renames all the same, the hashes tell."""
    code = regress(project, "--update")
    assert code == 0
    base = project / "baselines"
    (base / "cube-gouraud.png").write_bytes((base / "sphere-blinn.png").read_bytes())
    capsys.readouterr()
    assert regress(project) == 1
    out = capsys.readouterr().out
    assert f"{base / 'cube-gouraud.png'}: preview does not match cube-gouraud.npz" in out and "1 failed" in out
    code = regress(project, "--update")
    assert code == 0
    assert "--update: wrote 1 baseline(s): cube-gouraud" in capsys.readouterr().out
    assert regress(project) == 0


def test_preview_without_npz_is_missing(project, capsys):
    code = regress(project, "--update")
    assert code == 0
    for name in ("sphere-blinn", "cube-gouraud"):
        (project / "baselines" / f"{name}.npz").unlink()
    capsys.readouterr()
    assert regress(project) == 1
    assert capsys.readouterr().out.count("run with --update to create it") == 2


def test_interrupted_render_writes_nothing(project, capsys, monkeypatch):
    from phongpack.verify import regress as regress_module

    real = regress_module.iter_render

    def iter_render(*args, **kwargs):
        # The first case is drawn, judged and its new baseline staged; Ctrl-C comes during the second.
        drawn = real(*args, **kwargs)
        yield next(drawn)
        raise KeyboardInterrupt

    monkeypatch.setattr(regress_module, "iter_render", iter_render)
    code = regress(project, "--update", "--report", str(project / "report"))
    assert code == 130
    assert capsys.readouterr().err == "interrupted before any baseline was written\n"
    assert not (project / "baselines").exists() and not (project / "report").exists()


def test_unwritable_baselines_under_update(project, capsys, monkeypatch):
    (project / "baselines").mkdir()
    real_access = os.access
    # chmod does not stop root (CI runs as root), so the permission answer is simulated.
    monkeypatch.setattr(os, "access", lambda p, mode: False if Path(p) == project / "baselines" else real_access(p, mode))
    got = regress(project, "--update")
    assert got == 2
    err = capsys.readouterr().err
    assert "is not writable (needed by --update)" in err and err.count("\n") == 1
    assert list((project / "baselines").iterdir()) == []


def test_report_folder_is_not_clobbered(project, capsys):
    folder = project / "mine"
    folder.mkdir()
    (folder / "notes.txt").write_text("keep")
    got = regress(project, "--report", str(folder))
    assert got == 2
    err = capsys.readouterr().err
    assert f"--report {folder}: folder is not empty and holds no earlier phongpack report" in err
    assert "choose another --report folder or empty it" in err and "--overwrite" not in err
    assert (folder / "notes.txt").read_text() == "keep"


def test_report_folder_with_an_earlier_report_is_replaced(project, capsys):
    code = regress(project, "--update")
    assert code == 0
    report = project / "report"
    code = regress(project, "--report", str(report))
    assert code == 0
    first = (report / "index.html").read_text()
    code = regress(project, "--report", str(report))
    assert code == 0
    assert "report: " in capsys.readouterr().out
    assert (report / "index.html").read_text().count("data-case=") == first.count("data-case=") == 3


@pytest.mark.slow  # runs another program (a subprocess or a -j worker pool)
def test_example_cases_file_runs(tmp_path, capsys):
    example = Path(__file__).resolve().parents[1] / "examples" / "regression" / "cases.toml"
    args = ["regress", str(example), "--baselines", str(tmp_path / "b")]
    got = main(args + ["--update", "-j", "2"])
    assert got == 0
    assert main(args) == 0
    assert "5 passed, 0 failed" in capsys.readouterr().out


def test_ctrl_c_that_a_library_swallowed_still_stops_the_update(project, capsys, monkeypatch):
    """trimesh catches BaseException around its imports, so a Ctrl-C can vanish there; the
    command line's SIGINT handler records it and regress writes nothing."""
    from phongpack import errors
    from phongpack.verify import regress as regress_module

    real = regress_module.iter_render

    def iter_render(*args, **kwargs):
        drawn = list(real(*args, **kwargs))
        errors.note_interrupt()  # what the handler does before the library swallows the exception
        yield from drawn

    monkeypatch.setattr(regress_module, "iter_render", iter_render)
    code = regress(project, "--update")
    assert code == 130
    assert capsys.readouterr().err.endswith("interrupted before any baseline was written\n")
    assert not (project / "baselines").exists()
    monkeypatch.setattr(regress_module, "iter_render", real)
    code = regress(project, "--update")
    assert code == 0  # the next command starts with no interrupt on record


def test_settings_are_named_as_the_user_gave_them(project, capsys, monkeypatch, tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("x")
    code = regress(project, "--baselines", str(afile))
    assert code == 2
    assert capsys.readouterr().err == f"phongpack: error: --baselines {afile}: exists and is not a folder\n"
    code = regress(project, "--report", "/proc/phongpack-report")
    assert code == 2
    assert capsys.readouterr().err.startswith("phongpack: error: --report /proc/phongpack-report: cannot write (")
    monkeypatch.setenv("PHONGPACK_GLSL_DIR", str(tmp_path / "nowhere"))
    code = regress(project)
    assert code == 2
    assert f"PHONGPACK_GLSL_DIR {tmp_path / 'nowhere'}: not a folder" in capsys.readouterr().err
    monkeypatch.delenv("PHONGPACK_GLSL_DIR")
    monkeypatch.setenv("PHONGPACK_BACKEND", "vulkan")
    code = regress(project)
    assert code == 2
    assert "PHONGPACK_BACKEND: expected auto, egl or osmesa; got 'vulkan'" in capsys.readouterr().err


@pytest.mark.parametrize("scene_text", [
    '[[lights]]\ntype = "directional"\ndirection = [-1.0, -1.0, -1.0]\n',
    '[lighting]\nmodel = "fixed-function"\n',
    '[lighting]\ntwo_sided = true\n[material.back]\ndiffuse = [0.9, 0.1, 0.1]\n',
    '[material]\nreflectivity = 0.4\n',
])
def test_a_case_draws_what_render_draws_with_its_scenes_options(renderer, tmp_path, scene_text):
    # A case's program has the options its scene turns on (light types, the fixed-function
    # model, two-sided lighting, a reflection), as render's does: the same pixels.
    from phongpack.verify.cases import load_cases
    from phongpack.verify.regress import render_case

    (tmp_path / "scene.toml").write_text(scene_text)
    (tmp_path / "cases.toml").write_text(f'[[cases]]\nname = "a"\nmodel = "{MODELS / "torus.obj"}"\n'
                                         f'shading = "phong"\nscene = "scene.toml"\nsize = "40x32"\n')
    (case,) = load_cases(tmp_path / "cases.toml")
    image, facts = render_case(renderer, case)
    from phongpack.model.scene import load_scene

    expected = renderer.render(MODELS / "torus.obj", load_scene(tmp_path / "scene.toml").with_size(40, 32),
                               shading="phong")
    assert image.shape == (32, 40, 4)
    assert (image == expected).all()
    assert facts["notes"] == []


def _glsl_copy(project: Path) -> Path:
    """A copy of glsl/ for the cases to draw (``--glsl-dir``), so a test can edit its sources."""
    glsl = project / "glsl"
    shutil.copytree(GLSL, glsl, ignore=shutil.ignore_patterns("dist"))
    return glsl


def test_update_modes_write_what_they_say(project, capsys):
    glsl = _glsl_copy(project)
    base = project / "baselines"
    args = ("--glsl-dir", str(glsl))
    assert regress(project, *args, "--update") == 0
    stored = snapshot(base)
    # A comment-only edit: every row notes the changed sources, and the images still pass.
    lighting = glsl / "chunks" / "lighting.glsl"
    lighting.write_text("// a comment of mine\n" + lighting.read_text())
    capsys.readouterr()
    assert regress(project, *args) == 0
    assert capsys.readouterr().out.count("shader sources changed since the baseline") == 3
    # =facts: the stored facts refreshed, every image kept bit for bit; the note is gone.
    hashes = {name: bl.load(base, name)[1]["shader_hash"] for name in ("torus-phong", "sphere-blinn", "cube-gouraud")}
    assert regress(project, *args, "--update=facts") == 0
    out = capsys.readouterr().out
    assert "--update=facts: refreshed the stored facts of 3 baseline(s): torus-phong, sphere-blinn, cube-gouraud" in out
    for name in ("torus-phong", "sphere-blinn", "cube-gouraud"):
        assert (base / f"{name}.png").read_bytes() == stored[f"{name}.png"]
        with zipfile.ZipFile(base / f"{name}.npz") as new, zipfile.ZipFile(io.BytesIO(stored[f"{name}.npz"])) as old:
            assert new.read("image.npy") == old.read("image.npy")
        assert bl.load(base, name)[1]["shader_hash"] not in ("", hashes[name])
    assert regress(project, *args) == 0
    assert "shader sources changed" not in capsys.readouterr().out
    # A real change: =missing writes nothing here (every case has one) and the failures stay.
    shutil.rmtree(glsl)
    make_mutant(GLSL, glsl, "attenuation-r-not-r2")
    (base / "cube-gouraud.npz").unlink()
    (base / "cube-gouraud.png").unlink()
    kept = snapshot(base)
    assert regress(project, *args, "--update=missing") == 1
    out = capsys.readouterr().out
    assert "--update=missing: wrote 1 baseline(s): cube-gouraud" in out
    assert {k: v for k, v in snapshot(base).items() if not k.startswith("cube")} == kept
    # =facts leaves the failing cases alone (and fails); =all rewrites every case, passing ones too.
    assert regress(project, *args, "--update=facts") == 1
    assert "--update=facts: refreshed the stored facts of 1 baseline(s): cube-gouraud" in capsys.readouterr().out
    assert regress(project, *args, "--update=all") == 0
    assert "--update=all: wrote 3 baseline(s)" in capsys.readouterr().out
    assert regress(project, *args) == 0


def test_a_bad_update_mode_is_one_line(project, capsys):
    with pytest.raises(SystemExit) as info:
        main(["regress", "--update", str(project / "cases.toml")])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "expected one of changed, missing, all, facts" in err
    assert "write --update=MODE, or put a bare --update after CASES" in err


def test_unused_baselines_are_named_and_pruned_alone(project, capsys):
    base = project / "baselines"
    assert regress(project, "--update") == 0
    (project / "cases.toml").write_text(CASES.replace('name = "sphere-blinn"', 'name = "sphere-blinn-2"'))
    (base / "notes.png").write_bytes(b"not a baseline of ours")
    (base / "old.npz").write_bytes(b"PK broken")
    capsys.readouterr()
    assert regress(project, "--update") == 0
    out = capsys.readouterr().out
    assert f"unused baselines in {base} (no case names them): sphere-blinn; --prune removes them" in out
    before = snapshot(base)
    assert regress(project, "--prune") == 0
    out, err = capsys.readouterr()
    assert "--prune: removed sphere-blinn (sphere-blinn.npz, sphere-blinn.png)" in out
    assert "left alone" in err and "old.npz" in err
    after = snapshot(base)
    assert set(before) - set(after) == {"sphere-blinn.npz", "sphere-blinn.png"}
    assert all(after[k] == before[k] for k in after)  # the rest byte-identical, the user's files included
    assert regress(project, "--prune") == 0
    assert f"--prune: no unused baseline in {base}" in capsys.readouterr().out


def test_renderer_keys_drop_version_noise():
    for text, key in (("llvmpipe (LLVM 15.0.6, 256 bits)", "llvmpipe"),
                      ("ANGLE (Google, Vulkan 1.3.0 (SwiftShader Device (Subzero) (0x0000C0DE)), SwiftShader driver)",
                       "swiftshader"),
                      ("NVIDIA GeForce RTX 3080/PCIe/SSE2", "nvidia-geforce-rtx-3080"),
                      ("GeForce GTX 1060/PCIe/SSE2", "nvidia-geforce-gtx-1060"),
                      ("ANGLE (NVIDIA, NVIDIA GeForce RTX 3080 Direct3D11 vs_5_0 ps_5_0, D3D11)", "nvidia-geforce-rtx-3080"),
                      ("AMD Radeon RX 6800 (navi21, LLVM 15.0.6, DRM 3.49, 6.1.0)", "amd-radeon-rx-6800"),
                      ("Mesa Intel(R) UHD Graphics 620 (KBL GT2)", "intel-uhd-graphics-620"),
                      ("Apple M1", "apple-m1")):
        assert bl.renderer_key(text) == key, text
        assert bl.KEY_RE.match(key)


PER_RENDERER = "[baselines]\nper_renderer = true\n[baselines.cross]\nmax_abs = 0.05\nposition_deviation = 1\n"


def test_baselines_per_renderer(project, capsys):
    (project / "cases.toml").write_text(PER_RENDERER + CASES)
    base = project / "baselines"
    # This machine's set: llvmpipe's, in its own folder.
    assert regress(project, "--update") == 0
    assert "--update: wrote 3 baseline(s)" in capsys.readouterr().out
    assert sorted(p.name for p in base.iterdir()) == ["llvmpipe"]
    reference = snapshot(base / "llvmpipe")
    # Another key (another GPU, or a group of machines): no set of its own, so each case is
    # compared with llvmpipe's baseline under the cross gates, and the row says so.
    assert regress(project, "--renderer-key", "other-gpu") == 0
    out = capsys.readouterr().out
    assert out.count("compared with llvmpipe's baseline under the cross-renderer gates (none for other-gpu yet)") == 3
    assert "3 passed" in out and not (base / "other-gpu").exists()
    # A real change fails against the reference; --update writes that key's set only.
    glsl = make_mutant(GLSL, project / "mutant", "attenuation-r-not-r2")
    assert regress(project, "--renderer-key", "other-gpu", "--glsl-dir", str(glsl)) == 1
    capsys.readouterr()
    assert regress(project, "--renderer-key", "other-gpu", "--glsl-dir", str(glsl), "--update") == 0
    assert f"--update: wrote 3 baseline(s) in {base / 'other-gpu'}: " in capsys.readouterr().out
    assert snapshot(base / "llvmpipe") == reference  # the others' sets byte-identical
    assert sorted(p.name for p in (base / "other-gpu").iterdir())
    assert regress(project, "--renderer-key", "other-gpu", "--glsl-dir", str(glsl)) == 0
    assert "compared with llvmpipe" not in capsys.readouterr().out  # its own set now
    # And llvmpipe's own set still judges this machine's mutant as the change it is.
    assert regress(project, "--glsl-dir", str(glsl)) == 1


@pytest.mark.parametrize("text, flag, message", [
    (CASES, ["--renderer-key", "x"], "--renderer-key: ", ),
    (PER_RENDERER + CASES, ["--renderer-key", "Bad Key"], "--renderer-key: expected lower-case letters, digits and '-'"),
    ("[baselines]\nper_renderer = 1\n" + CASES, [], "baselines.per_renderer: expected true or false; got 1"),
    ("[baselines]\nreference = \"swiftshader\"\n" + CASES, [], "baselines: reference and cross are used only with "
                                                                "per_renderer = true"),
    ("[baselines]\nper_renderer = true\n[baselines.cross]\nmax_ab = 1\n" + CASES, [], "baselines.cross.max_ab: unknown "
                                                                                       "tolerance"),
    ("[baselines]\nper_renderr = true\n" + CASES, [], "baselines.per_renderr: unknown key; did you mean 'per_renderer'?"),
])
def test_per_renderer_bad_input_is_one_line(project, capsys, text, flag, message):
    (project / "cases.toml").write_text(text)
    assert regress(project, *flag) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not (project / "baselines").exists()


def test_prune_with_a_shard_is_refused(project, capsys):
    assert regress(project, "--update") == 0
    before = snapshot(project / "baselines")
    capsys.readouterr()
    assert regress(project, "--prune", "--shard", "1/2") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("phongpack: error: --prune: not with --shard:")
    assert snapshot(project / "baselines") == before


def test_a_shader_that_writes_nan_fails(project, capsys):
    """NaN compares false with every limit: it must fail (one reason saying so), not pass as within
    the gates, and the report's JSON stays JSON (no bare NaN or Infinity)."""
    import json

    assert regress(project, "--update") == 0
    glsl = make_mutant(GLSL, project / "glsl", "output-scaled-1.003")
    frag = project / "glsl" / "phong.frag"
    frag.write_text(frag.read_text().replace("vec4(1.003 * result, 1.0)", "vec4(result * sqrt(-1.0 - result.x), 1.0)"))
    capsys.readouterr()
    assert regress(project, "--glsl-dir", str(glsl), "--report", str(project / "r")) == 1
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.startswith("torus-phong"))
    assert "FAIL" in row and "not finite (NaN or inf)" in row and "inf" in row.split()[2]
    doc = json.loads((project / "r" / "report.json").read_text(),
                     parse_constant=lambda c: pytest.fail(f"report.json holds {c}"))
    entry = next(e for e in doc["entries"] if e["name"] == "torus-phong")
    assert entry["passed"] is False and entry["metrics"]["max_abs"] == "inf"


def test_a_scene_change_is_noted(project, capsys):
    """A baseline records a hash of its resolved scene (less the camera, noted apart): a change of
    the scene's material says so on the row, the others' rows say nothing of it."""
    assert regress(project, "--update") == 0
    assert re.fullmatch(r"[0-9a-f]{16}", bl.load(project / "baselines", "cube-gouraud")[1]["scene_hash"])
    (project / "scene.toml").write_text("[material]\nemission = [0.05, 0.02, 0.01]\n")
    capsys.readouterr()
    regress(project)
    rows = {line.split()[0]: line for line in capsys.readouterr().out.splitlines()[1:4]}
    assert "the scene changed since the baseline: its lights, materials" in rows["cube-gouraud"]
    assert "scene changed" not in rows["torus-phong"] and "scene changed" not in rows["sphere-blinn"]
    # A camera of its own changes the camera, noted as such, not the scene's hash.
    (project / "scene.toml").write_text("[material]\nemission = [0.05, 0.02, 0.0]\n[camera]\neye = [3, 2, 4]\n")
    regress(project)
    row = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("cube-gouraud"))
    assert "camera changed since the baseline" in row and "scene changed" not in row
