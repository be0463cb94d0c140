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
    assert code == 2 and "--size 40x30: needs 0.0 GiB of framebuffer, which this GL" in err and "smaller size" in err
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


@pytest.fixture
def refuse_above(monkeypatch):
    """The GL refuses render targets of more than 1000 pixels (as llvmpipe refuses 2 GiB ones)."""
    original = moderngl.Context.framebuffer

    def framebuffer(self, color_attachments=(), depth_attachment=None):
        width, height = color_attachments[0].size
        if width * height > 1000:
            raise moderngl.Error("the framebuffer is not complete (INCOMPLETE_ATTACHMENT)")
        return original(self, color_attachments=color_attachments, depth_attachment=depth_attachment)

    monkeypatch.setattr(moderngl.Context, "framebuffer", framebuffer)


def test_render_and_compare_refuse_the_size_in_one_line_and_write_nothing(capsys, tmp_path, refuse_above):
    out = tmp_path / "out.png"
    code = main(["render", str(MODELS / "torus.obj"), "--size", "40x30", "-o", str(out)])
    err = one_line(capsys)
    assert code == 2 and "--size 40x30: needs" in err and "GiB of framebuffer, which this GL" in err
    assert not out.exists()
    code = main(["compare", str(MODELS / "torus.obj"), "--shading", "phong", "--tile", "40x30", "-o", str(out)])
    err = one_line(capsys)
    assert code == 2 and "40x30" in err and "refused" in err and not out.exists()


def test_a_refusal_names_the_largest_size_that_worked(tmp_path, refuse_above):
    from phongpack import Renderer, Scene
    from phongpack.errors import SceneError

    with Renderer(backend="egl") as r:
        r.render(MODELS / "torus.obj", Scene(width=25, height=20))
        with pytest.raises(SceneError, match=r"^size 40x30: needs 0\.0 GiB of framebuffer, which this GL \(.*\) "
                                             r"refused \(the framebuffer is not complete \(INCOMPLETE_ATTACHMENT\)\); "
                                             r"25x20 worked here"):
            r.render(MODELS / "torus.obj", Scene(width=40, height=30))


def test_regress_refuses_the_size_with_no_baseline_or_report_written(capsys, tmp_path, refuse_above):
    cases = tmp_path / "cases.toml"
    cases.write_text(f'[[cases]]\nname = "small"\nmodel = "{MODELS / "torus.obj"}"\nsize = "20x20"\n\n'
                     f'[[cases]]\nname = "big"\nmodel = "{MODELS / "torus.obj"}"\nsize = "40x30"\n')
    code = main(["regress", str(cases), "--update", "--baselines", str(tmp_path / "bl")])
    err = one_line(capsys)
    assert code == 2 and "case 'big': size 40x30: needs" in err
    assert not (tmp_path / "bl").exists()
    code = main(["regress", str(cases), "--baselines", str(tmp_path / "bl"), "--report", str(tmp_path / "r")])
    capsys.readouterr()
    assert code == 2 and not (tmp_path / "r").exists()
