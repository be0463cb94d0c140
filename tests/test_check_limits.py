"""Where a size cannot be judged, check says so in one line and exits 2: never FAIL, never a traceback."""

from __future__ import annotations

import moderngl
import pytest

from phongpack.cli import main

from conftest import MODELS


def one_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def test_a_target_the_gl_refuses_is_one_line_before_any_work(capsys, monkeypatch):
    # llvmpipe makes no render target of 2 GiB or more although its size limits allow 16384^2
    # (a 12000^2 RGBA32F target is refused as INCOMPLETE_ATTACHMENT); simulated at a small size.
    import phongpack.reference.visibility as visibility

    def refuse(self, *args, **kwargs):
        raise moderngl.Error("the framebuffer is not complete (INCOMPLETE_ATTACHMENT)")

    monkeypatch.setattr(moderngl.Context, "framebuffer", refuse)
    cast = []
    monkeypatch.setattr(visibility, "cast_rays", lambda *a, **k: cast.append(1))
    code = main(["check", str(MODELS / "sphere_low.obj"), "--size", "40x30"])
    err = one_line(capsys)
    assert code == 2 and "40x30" in err and "render target" in err and "smaller size" in err
    assert cast == []  # refused before the raycast visibility was computed


@pytest.mark.parametrize("report", [False, True])
def test_a_size_larger_than_free_memory_is_one_line_naming_size(capsys, monkeypatch, tmp_path, report):
    import phongpack.verify.check as check

    monkeypatch.setattr(check, "free_memory", lambda: 40 * 30 * check.BYTES_PER_PIXEL[report] - 1)
    extra = ["--report", str(tmp_path / "r")] if report else []
    code = main(["check", str(MODELS / "sphere_low.obj"), "--size", "40x30", *extra])
    err = one_line(capsys)
    assert code == 2 and "--size 40x30" in err and "GiB" in err and "this machine has free" in err
    assert not (tmp_path / "r").exists()
    monkeypatch.setattr(check, "free_memory", lambda: 40 * 30 * check.BYTES_PER_PIXEL[report])
    assert main(["check", str(MODELS / "sphere_low.obj"), "--size", "40x30", *extra]) == 0


def test_a_case_larger_than_free_memory_names_the_case(capsys, monkeypatch, tmp_path):
    import phongpack.verify.check as check

    cases = tmp_path / "cases.toml"
    cases.write_text(f'[defaults]\nsize = "40x30"\n\n[[cases]]\nname = "big"\nmodel = "{MODELS / "torus.obj"}"\n'
                     'shading = "phong"\n')
    monkeypatch.setattr(check, "free_memory", lambda: 1000)
    code = main(["check", str(cases)])
    err = one_line(capsys)
    assert code == 2 and "case 'big'.size 40x30" in err


def test_more_triangles_than_the_id_pass_holds_is_one_line(capsys, monkeypatch):
    # The ID pass stores triangle indices in float32, exact below 2^24; simulated with a lower cap.
    import phongpack.gl.idpass as idpass

    monkeypatch.setattr(idpass, "MAX_ID_TRIANGLES", 10)
    code = main(["check", str(MODELS / "sphere_low.obj"), "--size", "40x30", "--visibility", "gpu"])
    err = one_line(capsys)
    assert code == 2 and "visibility gpu: at most 9 triangles" in err and "--visibility raycast" in err
    assert main(["check", str(MODELS / "sphere_low.obj"), "--size", "40x30", "--visibility", "raycast"]) == 0
