"""The pytest plugin, driven through pytester in subprocesses (one GL context each), with xdist."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from conftest import GLSL, MODELS
from mutants import make_mutant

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
    run(p, "--phongpack-baselines", str(baselines), "--phongpack-update").assert_outcomes(passed=2)
    assert sorted(x.name for x in baselines.iterdir()) == ["sphere_low.npz", "sphere_low.png", "torus.npz", "torus.png"]
    run(p, "--phongpack-baselines", str(baselines)).assert_outcomes(passed=2)
    stored = (baselines / "torus.npz").read_bytes()
    glsl = make_mutant(GLSL, p.path / "mutant", "blinn-h-not-normalised")
    result = run(p, "--phongpack-baselines", str(baselines), PHONGPACK_GLSL_DIR=str(glsl))
    result.assert_outcomes(failed=2)
    text = result.stdout.str()
    assert "phongpack baseline 'torus': max_abs" in text and '"max_abs":' in text
    pictures = set(re.findall(r"diff picture: (\S+\.diff\.png)", text))  # the short summary may repeat them
    assert len(pictures) == 2 and all(Path(x).stat().st_size > 0 for x in pictures)
    assert (baselines / "torus.npz").read_bytes() == stored


def test_xdist_two_workers_one_merged_report(user_suite):
    p = user_suite
    baselines = p.path / "baselines"
    run(p, "--phongpack-baselines", str(baselines), "--phongpack-update", "-n", "2").assert_outcomes(passed=2)
    glsl = make_mutant(GLSL, p.path / "mutant", "output-scaled-1.003")
    report = p.path / "report"
    result = run(p, "--phongpack-baselines", str(baselines), "--phongpack-report", str(report), "-n", "2",
                 PHONGPACK_GLSL_DIR=str(glsl))
    result.assert_outcomes(failed=2)
    assert "2 workers" in result.stdout.str() or "gw1" in result.stdout.str()
    page = (report / "index.html").read_text()
    assert '<span id="failed">2</span>' in page and page.count('<tr class="fail" data-case=') == 2
    assert not (report / ".parts").exists()
    assert sorted(x.name for x in (report / "img").iterdir()) == sorted(
        f"{m}.{k}.png" for m in ("torus", "sphere_low")
        for k in ("baseline", "new", "baseline.srgb", "new.srgb", "diff", "over"))
    # What the workers knew survives their .npz parts: size, the tolerances and threshold applied.
    assert page.count('<span data-fact="size">size: 32x24</span>') == 2
    assert page.count('data-metric="max_abs"><td>max |diff|</td>') == 2 and page.count('<td class="v">0.002</td>') == 2


def test_unwritable_baselines_are_a_usage_error(user_suite):
    p = user_suite
    afile = p.path / "afile"
    afile.write_text("x")
    result = run(p, "--phongpack-baselines", str(afile / "baselines"), "--phongpack-update")
    assert result.ret == 4  # pytest's usage error
    result.stderr.fnmatch_lines(["*baselines*does not exist*"])
