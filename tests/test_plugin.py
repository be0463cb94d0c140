"""The pytest plugin, driven through pytester in subprocesses (one GL context each), with xdist."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from phongpack.verify import baselines as bl

from conftest import GLSL, MODELS
from mutants import make_mutant

pytestmark = pytest.mark.slow  # each test runs pytest in a subprocess

USER_TESTS = f'''
import pytest
from phongpack import Scene

@pytest.mark.parametrize("model", ["torus", "sphere_low"])
def test_model(phongpack_renderer, phongpack_baseline, model):
    image = phongpack_renderer.render(r"{MODELS}/" + model + ".obj", Scene(width=32, height=24), shading="blinn-phong")
    phongpack_baseline.check(model, image, max_abs=2e-3)
'''


@pytest.fixture
def user_suite(pytester):
    pytester.makepyfile(test_user=USER_TESTS)
    return pytester


def run(pytester, *args, **env):
    for key, value in env.items():
        pytester._monkeypatch.setenv(key, value)
    return pytester.runpytest_subprocess("-p", "no:cacheprovider", *args)


def test_cycle_through_the_plugin(user_suite):
    p = user_suite
    baselines = p.path / "baselines"
    result = run(p, "--phongpack-baselines", str(baselines))
    result.assert_outcomes(failed=2)
    result.stdout.fnmatch_lines(["*no baseline at*torus.npz; run pytest with --phongpack-update to create it*"])
    assert not baselines.exists()
    result = run(p, "--phongpack-baselines", str(baselines), "--phongpack-update")
    result.assert_outcomes(passed=2)
    # The terminal summary lists every baseline written, with the test that wrote it.
    result.stdout.fnmatch_lines(["*--phongpack-update=changed: wrote 2 baseline(s) in *baselines",
                                 "  torus  (test_user.py::test_model[[]torus[]])",
                                 "  sphere_low  (test_user.py::test_model[[]sphere_low[]])"])
    assert sorted(x.name for x in baselines.iterdir()) == ["sphere_low.npz", "sphere_low.png", "torus.npz", "torus.png"]
    # The same metadata as regress's, facts from the session's phongpack_renderer.
    meta = bl.load(baselines, "torus")[1]
    assert meta["gl_renderer"] and meta["gl_version"] and re.fullmatch(r"[0-9a-f]{16}", meta["shader_hash"])
    assert meta["program"].startswith("blinn-phong") and meta["tolerances"]["max_abs"] == 2e-3
    assert meta["phongpack"] and meta["created"] and meta["test"] == "test_user.py::test_model[torus]"
    run(p, "--phongpack-baselines", str(baselines)).assert_outcomes(passed=2)
    stored = (baselines / "torus.npz").read_bytes()
    glsl = make_mutant(GLSL, p.path / "mutant", "blinn-h-not-normalised")
    result = run(p, "--phongpack-baselines", str(baselines), PHONGPACK_GLSL_DIR=str(glsl))
    result.assert_outcomes(failed=2)
    text = result.stdout.str()
    assert "phongpack baseline 'torus': max_abs" in text and '"max_abs":' in text
    assert f"shader sources changed since the baseline (hash {meta['shader_hash']} -> " in text
    pictures = set(re.findall(r"diff picture: (\S+\.diff\.png)", text))  # the short summary may repeat them
    assert len(pictures) == 2 and all(Path(x).stat().st_size > 0 for x in pictures)
    assert (baselines / "torus.npz").read_bytes() == stored
    # =missing, written before test paths: only the new test's baseline is created; the others still fail.
    p.makepyfile(test_new=USER_TESTS.replace('["torus", "sphere_low"]', '["cube"]'))
    result = run(p, "--phongpack-baselines", str(baselines), "--phongpack-update=missing", "test_user.py", "test_new.py",
                 PHONGPACK_GLSL_DIR=str(glsl))
    result.assert_outcomes(passed=1, failed=2)
    result.stdout.fnmatch_lines(["*--phongpack-update=missing: wrote 1 baseline(s) in *", "  cube  (test_new.py::*)"])
    assert (baselines / "torus.npz").read_bytes() == stored and (baselines / "cube.npz").is_file()
    # A plain --phongpack-update followed by a path is refused, with the form that works.
    result = run(p, "--phongpack-update", "test_user.py")
    assert result.ret == 4
    result.stderr.fnmatch_lines(["*--phongpack-update: expected one of 'changed', 'missing', 'all', 'facts'; got "
                                 "'test_user.py' "
                                 "(before a test path, write --phongpack-update=changed)*"])


DUPLICATE_TESTS = '''
import numpy as np

def test_one(phongpack_baseline):
    phongpack_baseline.check("torus", np.zeros((12, 16, 4), np.float32))  # not from phongpack_renderer

def test_other(phongpack_baseline):
    phongpack_baseline.check("torus", np.zeros((12, 16, 4), np.float32))
'''


def test_duplicate_names_and_a_foreign_file(pytester):
    p = pytester
    p.makepyfile(test_user=DUPLICATE_TESTS)
    baselines = p.path / "baselines"
    baselines.mkdir()
    (baselines / "torus.npz").write_bytes(b"\x80\x04not a baseline")
    # A baseline made on another GL: the failure carries the same note as regress's rows.
    p.makepyfile(test_moved='''
import numpy as np
import pytest

def test_no_report_keeps_no_images(request, phongpack_baseline):
    from phongpack.pytest_plugin import STATE

    with pytest.raises(pytest.fail.Exception, match="no baseline at"):
        phongpack_baseline.check("kept", np.zeros((12, 16, 4), np.float32))
    assert request.config.stash[STATE].entries == []  # without --phongpack-report no image is held


def test_moved(phongpack_renderer, phongpack_baseline):
    image = np.zeros((12, 16, 4), np.float32)
    image[..., 3] = 1  # covered everywhere
    phongpack_baseline.check("moved", image)
''')
    bl.save(baselines, "moved", np.full((12, 16, 4), [0.5, 0.5, 0.5, 1], np.float32), {"gl_renderer": "Other GPU/PCIe"})
    result = run(p, "--phongpack-baselines", str(baselines))
    result.assert_outcomes(passed=1, failed=3)
    text = result.stdout.str()
    assert "phongpack baseline 'moved': max_abs 0.5 > 0.002" in text
    assert "GL renderer changed: baseline from 'Other GPU/PCIe', now '" in text
    assert (f"{baselines / 'torus.npz'}: not a phongpack baseline (not an .npz archive); "
            "run pytest with --phongpack-update to replace it") in text
    # Two checks of one name in one process: the second fails, naming both tests.
    assert ("phongpack baseline 'torus': checked twice in this session, by test_user.py::test_one and "
            "test_user.py::test_other; give each check its own name") in text


def test_xdist_two_workers_one_merged_report(user_suite):
    p = user_suite
    baselines = p.path / "baselines"
    run(p, "--phongpack-baselines", str(baselines), "--phongpack-update", "-n", "2").assert_outcomes(passed=2)
    glsl = make_mutant(GLSL, p.path / "mutant", "output-scaled-1.003")
    report = p.path / "report"
    # A stale PYTEST_XDIST_WORKER_COUNT (this suite's own, under -n) must not reach the report.
    result = run(p, "--phongpack-baselines", str(baselines), "--phongpack-report", str(report), "-n", "2",
                 PHONGPACK_GLSL_DIR=str(glsl), PYTEST_XDIST_WORKER_COUNT="5")
    result.assert_outcomes(failed=2)
    result.stdout.fnmatch_lines([f"phongpack report: {report / 'index.html'}"])
    page = (report / "index.html").read_text()
    assert re.search(r"workers\W+2\b", page)  # the workers that reported, not an environment variable
    assert '<span id="failed">2</span>' in page and page.count('<tr class="fail" data-case=') == 2
    assert not (report / ".parts").exists()
    assert sorted(x.name for x in (report / "img").iterdir()) == sorted(
        f"{m}.{k}.png" for m in ("torus", "sphere_low")
        for k in ("baseline", "new", "baseline.srgb", "new.srgb", "diff", "amplified", "over"))
    # What the workers knew survives their .npz parts: size, the tolerances and threshold applied.
    assert page.count('<span data-fact="size">size: 32x24</span>') == 2
    assert page.count('data-metric="max_abs"><td>max |diff|</td>') == 2 and page.count('<td class="v">0.002</td>') == 2


def test_unwritable_baselines_are_a_usage_error(user_suite):
    p = user_suite
    afile = p.path / "afile"
    afile.write_text("x")
    result = run(p, "--phongpack-baselines", str(afile / "baselines"), "--phongpack-update")
    assert result.ret == 4  # pytest's usage error
    result.stderr.fnmatch_lines([f"*--phongpack-baselines {afile / 'baselines'}: parent folder*does not exist*"])


def test_duplicate_names_across_xdist_workers_fail_the_session(pytester):
    pytester.makepyfile(test_user=DUPLICATE_TESTS.split("def test_other")[0])
    # --dist each: every worker runs the test, so two processes check (and would write) one name.
    result = run(pytester, "--phongpack-baselines", str(pytester.path / "b"), "--phongpack-update", "-n", "2",
                 "--dist", "each")
    result.assert_outcomes(passed=2)
    assert result.ret == 1
    result.stdout.fnmatch_lines(["FAILED: baseline 'torus' checked twice in this session, by test_user.py::test_one "
                                 "(gw?) and test_user.py::test_one (gw?); give each check its own name"])
    # Rendered without the phongpack_renderer fixture: what is known is recorded, no GL facts.
    meta = bl.load(pytester.path / "b", "torus")[1]
    assert "gl_renderer" not in meta and "shader_hash" not in meta and meta["test"] == "test_user.py::test_one"


def test_report_folder_holding_other_files_is_a_usage_error(user_suite):
    p = user_suite
    mine = p.path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    result = run(p, "--phongpack-report", str(mine))
    assert result.ret == 4
    result.stderr.fnmatch_lines([f"*--phongpack-report {mine}: folder is not empty and holds no earlier phongpack "
                                 "report; choose another --phongpack-report folder or empty it*"])
    assert [x.name for x in mine.iterdir()] == ["notes.txt"]


HEAVY = ("numpy", "moderngl", "trimesh", "PIL", "phongpack.verify", "phongpack.gl")


def test_importing_the_plugin_loads_no_heavy_module():
    code = f"import sys, phongpack.pytest_plugin; print([m for m in {HEAVY!r} if m in sys.modules])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_an_unrelated_session_loads_no_heavy_module(pytester):
    pytester.makepyfile(test_plain=f"""
import sys

def test_plain(request):
    assert request.config.pluginmanager.has_plugin("phongpack")
    assert [m for m in {HEAVY!r} if m in sys.modules] == []
""")
    run(pytester).assert_outcomes(passed=1)


def test_a_size_the_gl_refuses_fails_the_test_in_one_line_and_writes_no_baseline(pytester):
    # As llvmpipe refuses a render target of 2 GiB or more, simulated above 1000 pixels.
    pytester.makeconftest('''
import moderngl

_original = moderngl.Context.framebuffer


def _framebuffer(self, color_attachments=(), depth_attachment=None):
    width, height = color_attachments[0].size
    if width * height > 1000:
        raise moderngl.Error("the framebuffer is not complete (INCOMPLETE_ATTACHMENT)")
    return _original(self, color_attachments=color_attachments, depth_attachment=depth_attachment)


moderngl.Context.framebuffer = _framebuffer
''')
    pytester.makepyfile(test_big=f'''
from phongpack import Scene


def test_big(phongpack_renderer, phongpack_baseline):
    image = phongpack_renderer.render("{MODELS / 'torus.obj'}", Scene(width=40, height=30))
    phongpack_baseline.check("big", image)
''')
    baselines = pytester.path / "baselines"
    result = run(pytester, "--phongpack-baselines", str(baselines), "--phongpack-update")
    result.assert_outcomes(failed=1)
    assert re.search(r"SceneError: size 40x30: needs 0\.0 GiB of framebuffer, which this GL .* refused",
                     result.stdout.str())
    assert not baselines.exists() or not any(baselines.iterdir())


def test_update_facts_clears_a_note_and_keeps_the_images(user_suite):
    # A comment-only edit of the shaders: every check passes with a note; =facts refreshes the
    # stored hash (the images kept bit for bit), and the note is gone.
    import shutil
    import zipfile

    p = user_suite
    baselines = p.path / "baselines"
    glsl = p.path / "glsl"
    shutil.copytree(GLSL, glsl, ignore=shutil.ignore_patterns("dist"))
    run(p, "--phongpack-baselines", str(baselines), "--phongpack-update", PHONGPACK_GLSL_DIR=str(glsl)
        ).assert_outcomes(passed=2)
    with zipfile.ZipFile(baselines / "torus.npz") as z:
        image = z.read("image.npy")
    png = (baselines / "torus.png").read_bytes()
    old_hash = bl.load(baselines, "torus")[1]["shader_hash"]
    lighting = glsl / "chunks" / "lighting.glsl"
    lighting.write_text("// mine\n" + lighting.read_text())
    result = run(p, "--phongpack-baselines", str(baselines), "--phongpack-update=facts", "-rA",
                 PHONGPACK_GLSL_DIR=str(glsl))
    result.assert_outcomes(passed=2)
    result.stdout.fnmatch_lines(["*--phongpack-update=facts: refreshed the stored facts of 2 baseline(s) in *"])
    with zipfile.ZipFile(baselines / "torus.npz") as z:
        assert z.read("image.npy") == image
    assert (baselines / "torus.png").read_bytes() == png
    assert bl.load(baselines, "torus")[1]["shader_hash"] not in ("", old_hash)


def test_baselines_per_renderer_through_the_plugin(user_suite):
    p = user_suite
    baselines = p.path / "baselines"
    run(p, "--phongpack-baselines", str(baselines), "--phongpack-per-renderer", "--phongpack-update"
        ).assert_outcomes(passed=2)
    assert sorted(x.name for x in baselines.iterdir()) == ["llvmpipe"]
    stored = {x.name: x.read_bytes() for x in (baselines / "llvmpipe").iterdir()}
    # Another key has no set of its own: compared with llvmpipe's, it passes, and writes nothing.
    run(p, "--phongpack-baselines", str(baselines), "--phongpack-per-renderer", "--phongpack-renderer-key",
        "other-gpu").assert_outcomes(passed=2)
    assert not (baselines / "other-gpu").exists()
    # A real change fails there, saying what it was compared with; the update writes other-gpu's set only.
    glsl = make_mutant(GLSL, p.path / "mutant", "blinn-h-not-normalised")
    result = run(p, "--phongpack-baselines", str(baselines), "--phongpack-per-renderer", "--phongpack-renderer-key",
                 "other-gpu", PHONGPACK_GLSL_DIR=str(glsl))
    result.assert_outcomes(failed=2)
    assert "compared with llvmpipe's baseline under the cross-renderer gates (none for other-gpu yet)" in result.stdout.str()
    run(p, "--phongpack-baselines", str(baselines), "--phongpack-per-renderer", "--phongpack-renderer-key",
        "other-gpu", "--phongpack-update", PHONGPACK_GLSL_DIR=str(glsl)).assert_outcomes(passed=2)
    assert sorted(x.name for x in (baselines / "other-gpu").iterdir()) == sorted(stored)
    assert {x.name: x.read_bytes() for x in (baselines / "llvmpipe").iterdir()} == stored
    result = run(p, "--phongpack-renderer-key", "Bad Key", "--phongpack-per-renderer")
    assert result.ret == 4
    result.stderr.fnmatch_lines(["*--phongpack-renderer-key: expected lower-case letters, digits and '-'*"])


def test_an_error_in_a_test_names_the_plugins_flag(pytester, tmp_path):
    # A program table of the other API, drawn by the session's renderer: the failure names
    # --phongpack-api, the flag a pytest user sets, not the Python argument.
    from phongpack.cli import main

    assert main(["export", "phong", "--out", str(tmp_path / "e"), "--api", "gles"]) == 0
    pytester.makepyfile(test_api=f'''
from phongpack import Scene

def test_draw(phongpack_renderer):
    phongpack_renderer.render(r"{MODELS}/cube.obj", Scene(width=8, height=8), program=r"{tmp_path / 'e' / 'phong.toml'}")
''')
    result = run(pytester)
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*is for the gles API; this renderer is gl (draw it with --phongpack-api gles)*"])


def test_one_session_draws_both_apis(pytester, tmp_path):
    # phongpack_renderers.get(api): a 330 and a 300 es export checked in one pytest session.
    from phongpack.cli import main

    for api in ("gl", "gles"):
        assert main(["export", "phong", "--out", str(tmp_path / api), "--api", api]) == 0
    pytester.makepyfile(test_apis=f'''
import pytest
from phongpack import Scene

@pytest.mark.parametrize("api", ["gl", "gles"])
def test_draw(phongpack_renderers, phongpack_baseline, api):
    r = phongpack_renderers.get(api)
    assert r.api == api
    image = r.render(r"{MODELS}/torus.obj", Scene(width=24, height=20), program=r"{tmp_path}/" + api + "/phong.toml")
    assert image[..., 3].sum() > 50
    phongpack_baseline.check("torus-" + api, image)
''')
    baselines = tmp_path / "baselines"
    run(pytester, "--phongpack-baselines", str(baselines), "--phongpack-update").assert_outcomes(passed=2)
    metas = {api: bl.load(baselines, f"torus-{api}")[1] for api in ("gl", "gles")}
    assert "OpenGL ES" in metas["gles"]["gl_version"] and "OpenGL ES" not in metas["gl"]["gl_version"]
    run(pytester, "--phongpack-baselines", str(baselines)).assert_outcomes(passed=2)


def _suite_in(pytester, folder: str):
    """USER_TESTS in ``folder``/test_user.py under the pytester root (a tests/ folder of a project)."""
    (pytester.path / folder).mkdir(parents=True, exist_ok=True)
    (pytester.path / folder / "test_user.py").write_text(USER_TESTS)
    return pytester.path / folder


def _names(folder: Path) -> list[str]:
    return sorted(x.name for x in folder.iterdir()) if folder.is_dir() else []


def test_baselines_default_to_the_test_files_own_folder(pytester, tmp_path):
    tests = _suite_in(pytester, "tests/render")
    run(pytester, "--phongpack-update").assert_outcomes(passed=2)
    assert _names(tests / "baselines") == ["sphere_low.npz", "sphere_low.png", "torus.npz", "torus.png"]
    assert not (pytester.path / "baselines").exists()
    # Another rootdir (the suite run from elsewhere) finds the same baselines beside the test.
    other = tmp_path / "elsewhere"
    other.mkdir()
    stored = (tests / "baselines" / "torus.npz").read_bytes()
    run(pytester, f"--rootdir={other}", str(tests)).assert_outcomes(passed=2)
    assert not (other / "baselines").exists() and (tests / "baselines" / "torus.npz").read_bytes() == stored


def test_the_ini_option_names_the_folder_relative_to_the_ini_file(pytester):
    tests = _suite_in(pytester, "tests")
    pytester.makeini("[pytest]\nphongpack_baselines = golden\n")
    run(pytester, "--phongpack-update").assert_outcomes(passed=2)
    assert len(_names(pytester.path / "golden")) == 4 and not (tests / "baselines").exists()
    # A value that is no folder is named as the ini option it came from.
    (pytester.path / "afile").write_text("")
    pytester.makeini("[pytest]\nphongpack_baselines = afile\n")
    result = run(pytester, "--phongpack-update")
    result.stderr.fnmatch_lines([f"*ini option phongpack_baselines {pytester.path / 'afile'}: exists and is not a folder*"])
    pytester.makeini("[pytest]\nphongpack_baselines = golden\n")
    # The flag overrides the ini option.
    run(pytester, "--phongpack-baselines", str(pytester.path / "flag"), "--phongpack-update").assert_outcomes(passed=2)
    assert len(_names(pytester.path / "flag")) == 4


def test_baselines_in_the_old_default_folder_are_read_there_with_a_note(pytester):
    tests = _suite_in(pytester, "tests")
    old = pytester.path / "baselines"  # <rootdir>/baselines, the default before baselines moved beside tests
    run(pytester, "--phongpack-baselines", str(old), "--phongpack-update").assert_outcomes(passed=2)
    stored = {n: (old / n).read_bytes() for n in _names(old)}
    result = run(pytester)
    result.assert_outcomes(passed=2)
    result.stdout.fnmatch_lines(["2 baseline(s) read from the old default folder baselines:",
                                 "  sphere_low (tests/test_user.py::test_model[[]sphere_low[]]): read from baselines "
                                 "(the old default folder); baselines now live beside each test: move it with "
                                 "mkdir -p tests/baselines && mv baselines/sphere_low.npz baselines/sphere_low.png "
                                 "tests/baselines/ (or keep the old folder with --phongpack-baselines baselines)"])
    assert not (tests / "baselines").exists()
    # An update rewrites them where they are, and writes a new one beside the test.
    (tests / "test_new.py").write_text(USER_TESTS.replace('"torus", "sphere_low"', '"cube"'))
    run(pytester, "--phongpack-update=all").assert_outcomes(passed=3)
    assert _names(old) == sorted(stored) and _names(tests / "baselines") == ["cube.npz", "cube.png"]
    # The command the note gives moves them; then nothing is read from the old folder.
    result = subprocess.run(f"mkdir -p {tests / 'baselines'} && mv {old}/torus.npz {old}/torus.png "
                            f"{old}/sphere_low.npz {old}/sphere_low.png {tests / 'baselines'}/", shell=True)
    assert result.returncode == 0
    result = run(pytester)
    result.assert_outcomes(passed=3)
    assert "old default folder" not in result.stdout.str()


def test_the_old_folder_serves_only_the_test_file_that_wrote_it(pytester):
    """Two test files in two folders checking one name: the old default folder's baseline is the
    file's that wrote it; the other file's test has none of its own, and its update writes beside
    it, the old baseline untouched and still read by its own test."""
    a, b = _suite_in(pytester, "tests/a"), pytester.path / "tests" / "b"
    old = pytester.path / "baselines"
    run(pytester, "--phongpack-baselines", str(old), "--phongpack-update=changed", "tests/a").assert_outcomes(passed=2)
    stored = {n: (old / n).read_bytes() for n in _names(old)}
    b.mkdir()
    (b / "test_other.py").write_text(USER_TESTS)
    result = run(pytester, "tests/b")
    result.assert_outcomes(failed=2)  # not tests/a's baselines: none of its own
    result.stdout.fnmatch_lines(["*no baseline at*tests/b/baselines/torus.npz*"])
    run(pytester, "--phongpack-update=missing", "tests/b").assert_outcomes(passed=2)
    assert _names(b / "baselines") == ["sphere_low.npz", "sphere_low.png", "torus.npz", "torus.png"]
    assert {n: (old / n).read_bytes() for n in _names(old)} == stored
    result = run(pytester)  # both folders in one session: no name checked twice, each its own baseline
    result.assert_outcomes(passed=4)
    assert "checked twice" not in result.stdout.str() and not (a / "baselines").exists()


def test_the_old_folder_per_renderer(pytester):
    """Per renderer, a key with no set anywhere is compared with the old folder's reference set,
    the note naming that set's files, and its new baseline goes beside the test."""
    tests = _suite_in(pytester, "tests")
    old = pytester.path / "baselines"
    run(pytester, "--phongpack-baselines", str(old), "--phongpack-per-renderer", "--phongpack-update"
        ).assert_outcomes(passed=2)
    assert _names(old) == ["llvmpipe"]
    stored = {n: (old / "llvmpipe" / n).read_bytes() for n in _names(old / "llvmpipe")}
    key = ["--phongpack-per-renderer", "--phongpack-renderer-key", "other-gpu"]
    result = run(pytester, *key)
    result.assert_outcomes(passed=2)
    result.stdout.fnmatch_lines(["  torus (tests/test_user.py::test_model[[]torus[]]): read from baselines/llvmpipe "
                                 "(the old default folder); baselines now live beside each test: move it with "
                                 "mkdir -p tests/baselines/llvmpipe && mv baselines/llvmpipe/torus.npz "
                                 "baselines/llvmpipe/torus.png tests/baselines/llvmpipe/ (or keep the old folder "
                                 "with --phongpack-baselines baselines)"])
    run(pytester, *key, "--phongpack-update=missing").assert_outcomes(passed=2)
    assert _names(tests / "baselines") == ["other-gpu"] and _names(old) == ["llvmpipe"]
    assert {n: (old / "llvmpipe" / n).read_bytes() for n in _names(old / "llvmpipe")} == stored
    result = run(pytester, *key)
    result.assert_outcomes(passed=2)
    assert "old default folder" not in result.stdout.str()  # its own set now, beside the test


def test_check_refuses_an_image_that_is_not_rgba(pytester):
    pytester.makepyfile(test_shape='''
import numpy as np
import pytest

@pytest.mark.parametrize("shape", [(0, 0, 4), (8, 8, 3), (8, 8)])
def test_shape(phongpack_baseline, shape):
    phongpack_baseline.check("x" + str(len(shape)) + str(shape[0]), np.zeros(shape, np.float32))
''')
    result = run(pytester, "--phongpack-baselines", str(pytester.path / "b"), "--phongpack-update",
                 "--phongpack-report", str(pytester.path / "r"))
    result.assert_outcomes(failed=3)
    result.stdout.fnmatch_lines(["*ValueError: check('x30'): image: expected an (H, W, 4) array with H, W >= 1*got "
                                 "shape (0, 0, 4)"])
    assert not (pytester.path / "b").exists() and "INTERNALERROR" not in result.stdout.str()


def test_a_baseline_left_in_the_default_folder_is_pointed_at(pytester):
    """Naming a folder (the ini option, the flag) after baselines were made beside the tests: a
    missing one that the default folder holds is said to be there."""
    tests = _suite_in(pytester, "tests")
    run(pytester, "--phongpack-update").assert_outcomes(passed=2)
    pytester.makeini("[pytest]\nphongpack_baselines = golden\n")
    result = run(pytester)
    result.assert_outcomes(failed=2)
    result.stdout.fnmatch_lines(["*no baseline at*golden/torus.npz*; torus.npz is in tests/baselines, not in the "
                                 "folder this run names (golden): move it there, or name that folder*"])
    assert _names(tests / "baselines") == ["sphere_low.npz", "sphere_low.png", "torus.npz", "torus.png"]


def test_unused_baselines_are_listed_on_request(pytester):
    """--phongpack-unused: a baseline of a checked folder that no check named (a renamed test's) is
    listed, with xdist too; a run that left tests out lists none, saying why."""
    tests = _suite_in(pytester, "tests")
    run(pytester, "--phongpack-update").assert_outcomes(passed=2)
    bl.save(tests / "baselines", "old-name", np.zeros((4, 4, 4), np.float32), {"test": "tests/test_user.py::gone"})
    for extra in ([], ["-n", "2"]):
        result = run(pytester, "--phongpack-unused", *extra)
        result.assert_outcomes(passed=2)
        result.stdout.fnmatch_lines(["--phongpack-unused: baselines no check of this session named*",
                                     "  tests/baselines: old-name"])
    for extra in ([], ["-n", "2"]):  # the workers deselect: the controller hears of it
        result = run(pytester, "--phongpack-unused", "-k", "torus", *extra)
        result.stdout.fnmatch_lines(["--phongpack-unused: not listed: this run left tests out (1 deselected)*"])
    # One file of a folder whose other files may keep baselines there: that folder is not listed.
    (tests / "test_more.py").write_text("def test_nothing():\n    pass\n")
    result = run(pytester, "--phongpack-unused", "tests/test_user.py")
    result.stdout.fnmatch_lines(["--phongpack-unused: no unused baseline listed",
                                 "  tests/baselines: not listed: tests/test_more.py was not collected, and may use it"])
    (tests / "test_more.py").unlink()
    (tests / "baselines" / "old-name.npz").unlink()
    (tests / "baselines" / "old-name.png").unlink()
    run(pytester, "--phongpack-unused").stdout.fnmatch_lines(
        ["--phongpack-unused: every baseline of the folders checked was named by a check"])
