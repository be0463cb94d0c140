"""How check judges an image a tile at a time: what it does with values that are not finite, the
pixels only the oracle covers, a verdict that is certain early, and a report cut short."""

from __future__ import annotations

import json

import numpy as np
import pytest

from phongpack import Renderer, Scene, load_scene
from phongpack.cli import main
from phongpack.errors import PhongpackError
from phongpack.reference.oracle import PixelShader
from phongpack.verify import check
from phongpack.verify.check import check_variant, default_max_abs, judge, run_check

from conftest import GLSL, MODELS, ROOT
from mutants import make_mutant

CHECK_SCENE = ROOT / "tests" / "data" / "check_scene.toml"


def test_a_gpu_that_writes_nan_fails(renderer):
    # The numerical policy: no pixel is ever NaN for a scene that passed validation. A NaN is an
    # error of inf, so it counts against every gate (NaN > tol would be False: it passed before).
    loaded, frame = renderer.resolve(MODELS / "sphere_high.obj", Scene(width=64, height=64))
    gpu = renderer.render(loaded, Scene(width=64, height=64), shading="phong")
    vis = renderer.id_pass(loaded, frame)
    columns = np.flatnonzero(vis.covered.any(axis=0))[:2]
    gpu = np.ascontiguousarray(gpu)
    gpu[:, columns, 0] = np.where(vis.covered[:, columns], np.nan, gpu[:, columns, 0])
    shader = PixelShader(loaded, frame, "phong")
    found = judge(gpu, vis, shader, "gpu", 1e-3, 2.5e-4)
    poisoned = int(vis.covered[:, columns].sum())
    assert poisoned > 2 and found.over_max_abs_pixels == poisoned == found.metrics.over_tol_pixels
    assert found.metrics.max_abs == np.inf and found.gated_max_abs == np.inf


def test_an_allowance_that_is_not_finite_allows_nothing(renderer, monkeypatch):
    # A probe on a degenerate plane could give a NaN allowance; it must not rescue the pixel.
    from phongpack.reference import footprint

    loaded, frame = renderer.resolve(MODELS / "sphere_high.obj", Scene(width=64, height=64))
    gpu = renderer.render(loaded, Scene(width=64, height=64), shading="phong") * 1.01
    vis = renderer.id_pass(loaded, frame)
    honest = judge(gpu, vis, PixelShader(loaded, frame, "phong"), "gpu", 1e-3, 2.5e-4)
    monkeypatch.setattr(footprint, "allowance", lambda shader, pixels, *a, **k: np.full(len(pixels), np.nan))
    poisoned = judge(gpu, vis, PixelShader(loaded, frame, "phong"), "gpu", 1e-3, 2.5e-4)
    assert poisoned.over_max_abs_pixels >= honest.over_max_abs_pixels > 100
    assert poisoned.rescued_pixels == 0


@pytest.mark.parametrize("variant", ["phong", "mirror"])
def test_the_oracle_image_shows_the_pixels_only_it_covers(renderer, variant):
    # Where the visibility covers a pixel the GPU left empty (a silhouette pixel raycast and the
    # rasteriser split differently), the oracle's picture still shows the surface there (alpha 1)
    # and the error map marks a coverage mismatch. Made here: two corner pixels given a triangle.
    from phongpack.reference.visibility import Visibility

    loaded, frame = renderer.resolve(MODELS / "torus.obj", Scene(width=160, height=120))
    vis = renderer.id_pass(loaded, frame)
    triangle, barycentric = vis.triangle.copy(), vis.barycentric.copy()
    assert not vis.covered[0, :2].any()
    triangle[0, :2] = triangle[vis.covered][0]
    barycentric[0, :2] = 1.0 / 3.0
    result = check_variant(renderer, loaded, frame, variant, None, "gpu", images=True,
                           vis=Visibility(triangle, barycentric, "gpu"))
    only = (result.oracle[..., 3] > 0.5) & ~(result.gpu[..., 3] > 0.5)
    assert only.sum() == 2 and only[0, :2].all() and result.metrics.coverage_mismatch == 2
    assert np.isinf(result.error[0, :2]).all() and np.isfinite(result.error[~only]).all()
    assert (result.oracle[0, :2, :3] != np.asarray(frame.background)).any(axis=-1).all()


def test_a_certain_fail_stops_working_out_allowances_and_says_so(tmp_path, capsys):
    glsl = make_mutant(GLSL, tmp_path / "glsl", "output-scaled-1.003")
    with Renderer(backend="egl", glsl_dir=glsl) as r:
        loaded, frame = r.resolve(MODELS / "torus.obj", load_scene(CHECK_SCENE).with_size(128, 128))
        gpu = r.render(loaded, load_scene(CHECK_SCENE).with_size(128, 128), shading="phong")
        vis = r.id_pass(loaded, frame)
        shader = PixelShader(loaded, frame, "phong")
        gate = default_max_abs("gpu", 12.0)
        full = judge(gpu, vis, shader, "gpu", 1e-3, gate)
        early = judge(gpu, vis, shader, "gpu", 1e-3, gate, settle_after=check.SLACK_PIXELS)
    assert full.settled and not early.settled and early.refined_pixels < full.refined_pixels
    # The verdict is the same; the counts of the early one are bounds of the full one's.
    assert full.over_max_abs_pixels > check.SLACK_PIXELS and early.over_max_abs_pixels >= full.over_max_abs_pixels
    assert early.metrics.over_tol_pixels >= full.metrics.over_tol_pixels
    code = main(["check", str(MODELS / "torus.obj"), "--scene", str(CHECK_SCENE), "--size", "128x128",
                 "--shading", "phong", "--glsl-dir", str(glsl), "--visibility", "gpu"])
    out = capsys.readouterr().out
    assert code == 1 and "+ FAIL" in out and "+: at least" in out


def test_a_report_cut_short_leaves_nothing(tmp_path, capsys, monkeypatch):
    # Each variant's files are staged as it is judged; a failure at the third leaves no file and
    # no folder behind.
    real = check.check_variant
    calls = []

    def third_fails(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise PhongpackError("simulated: the third variant cannot be drawn")
        return real(*args, **kwargs)

    monkeypatch.setattr(check, "check_variant", third_fails)
    report = tmp_path / "report"
    code = main(["check", str(MODELS / "sphere_low.obj"), "--size", "32x32", "--report", str(report)])
    assert code == 2 and "simulated" in capsys.readouterr().err
    assert not report.exists() and list(tmp_path.iterdir()) == []


def test_metrics_json_writes_what_json_cannot_hold_as_strings(renderer):
    loaded, frame = renderer.resolve(MODELS / "sphere_low.obj", Scene(width=16, height=16))
    (result,) = run_check(renderer, loaded, frame, ["phong"], visibility_source="gpu")
    entry = result.as_dict()
    from dataclasses import replace

    broken = replace(result, gated_max_abs=float("inf"), metrics=replace(result.metrics, max_abs=float("nan")))
    text = json.dumps(broken.as_dict(), allow_nan=False)  # raises on a bare inf or NaN
    assert '"gated_max_abs": "inf"' in text and '"max_abs": "nan"' in text
    assert json.dumps(entry, allow_nan=False)


def test_the_verdict_in_words_agrees_with_the_numbers():
    # A pass within the slack says so, its numbers the gated ones (not the plain max_abs column).
    from dataclasses import replace

    from phongpack.verify.check import SLACK_PIXELS, CheckGates, VariantResult, verdict_words
    from phongpack.verify.metrics import Metrics

    m = Metrics(max_abs=6.34e-2, mean_abs=1e-6, rmse=1e-5, psnr=90.0, over_tol_fraction=2 / 5000, over_tol_pixels=2,
                coverage_mismatch=0, coverage_mismatch_fraction=0.0, tol=1e-3, pixels=5000, excused=0)
    r = VariantResult(variant="phong", gpu=None, oracle=None, metrics=m, passed=True, max_abs_gate=4e-4,
                      gated_max_abs=6.21e-2, over_max_abs_pixels=SLACK_PIXELS)
    words = verdict_words(r, CheckGates())
    # The max_abs column's 6.34e-2 is said too, as the plain error before the allowances.
    assert words == ("2 pixels over max_abs 0.0004 after the allowances (largest 0.0621; 0.0634 before them), within "
                     "the 2 allowed; 2 pixels over tol 0.001, within the 7 allowed")
    failing = VariantResult(variant="phong", gpu=None, oracle=None, metrics=m, passed=False, max_abs_gate=4e-4,
                            gated_max_abs=6.21e-2, over_max_abs_pixels=3, settled=False)
    assert verdict_words(failing).startswith("at least 3 pixels over max_abs 0.0004 after the allowances (largest "
                                             "0.0621; 0.0634 before them), over the 2 allowed")
    # A pass by an allowance names it, with its pixels' plain error: the row's max_abs above its gate explained.
    decoded = replace(r, over_max_abs_pixels=0, metrics=replace(m, over_tol_pixels=0, max_abs=1.02e-3),
                      gated_max_abs=0.0, rounding_pixels=24689, largest_rounding=1.02e-3)
    assert verdict_words(decoded) == ("every pixel within max_abs 0.0004 and tol 0.001 after the allowances; under the "
                                      "gates 24689 pixels only by the decode and lookup allowance (plain error up to 0.00102)")


def test_check_of_a_model_writes_the_html_report_a_cases_file_does(tmp_path, capsys):
    # check MODEL --report: the variants' arrays and metrics.json as before, and the same HTML
    # report (index.html, report.json, img/) as check CASES --report, one row a variant.
    import json

    from phongpack.cli import main
    from phongpack.verify.report import REPORT_FORMAT

    from conftest import MODELS

    out = tmp_path / "r"
    assert main(["check", str(MODELS / "torus.obj"), "--size", "40x32", "--shading", "phong,blinn-phong",
                 "--report", str(out)]) == 0
    assert f"report: {out / 'index.html'}" in capsys.readouterr().out
    doc = json.loads((out / "report.json").read_text())
    assert doc["format"] == REPORT_FORMAT and doc["reference"] == "oracle" and doc["cases"] == 2
    assert sorted(e["name"] for e in doc["entries"]) == ["blinn-phong", "phong"]
    assert all((out / f).is_file() for e in doc["entries"] for f in e["files"])
    assert (out / "phong" / "gpu.npy").is_file() and (out / "metrics.json").is_file()
    assert "phongpack check report" in (out / "index.html").read_text()
    # The same format: report merge takes it.
    assert main(["report", "merge", str(tmp_path / "m"), str(out)]) == 0
