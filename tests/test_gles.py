"""OpenGL ES 3 in the harness: the ``300 es`` shaders run as shipped, give the desktop image, and
every wrong pairing of file and API (or an ES context that cannot be made) is one line."""

from __future__ import annotations

import numpy as np
import pytest

import phongpack
from phongpack import Material, Scene
from phongpack.cli import main
from phongpack.errors import BackendError, ShaderError
from phongpack.gl.dist import build
from phongpack.model.program import ProgramSpec
from phongpack.gl.shaders import DEFAULT_MAX_LIGHTS, VARIANTS, program_sources, source_hash, variant_defines

from conftest import APPEARANCE, BUNDLED, GLSL, MODELS
from test_oracle import ring_lights

ES = GLSL / "dist" / "300es"
DESKTOP = GLSL / "dist" / "330"
#: Largest |GL - GLES| measured on a textured model (checker, scene.glb; 32x24 and 48x40, 1-16
#: lights) with sampler2D left at the ES fragment stage's default lowp, which Mesa's llvmpipe
#: honours in its texel fetch: why the 300 es copies declare `precision highp sampler2D;`.
LOWP_SAMPLER_BOUND = 5e-4


def scene(count: int, width: int = 32, height: int = 24) -> Scene:
    return Scene(material=Material(emission=np.array([0.02, 0.01, 0.0]), shininess=24.0),
                 lights=ring_lights(count, seed=count), width=width, height=height)


def one_error_line(capsys) -> str:
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and "Traceback" not in captured.err, captured.err
    return captured.err


# --- the context --------------------------------------------------------------------------------

def test_gles_renderer_is_an_es_context_with_a_clean_error_flag(gles_renderer):
    assert gles_renderer.api == "gles" and gles_renderer.backend == "egl"
    assert gles_renderer.info["GL_VERSION"].startswith("OpenGL ES 3")
    assert gles_renderer.ctx.version_code >= 300
    assert gles_renderer.gl.glsl_version().startswith("OpenGL ES GLSL ES 3")
    # A render, the ID pass and a mirrored texture: no desktop-only call slipped through (moderngl's
    # glClearDepth, glClampColor... are given their ES forms or dropped).
    loaded, frame = gles_renderer.resolve(MODELS / "checker.obj", scene(2))
    image = gles_renderer.render_spec(loaded, frame, ProgramSpec(shading="phong"))
    vis = gles_renderer.id_pass(loaded, frame)
    with gles_renderer.ctx:
        assert gles_renderer.ctx.error == "GL_NO_ERROR"
    assert image.shape == (24, 32, 4) and image[..., 3].sum() > 100
    assert (vis.triangle >= 0).sum() == (image[..., 3] > 0).sum()


def test_the_depth_clear_value_reaches_es(gles_renderer):
    # ES has glClearDepthf only (moderngl calls glClearDepth): a depth clear to 0.25 must reach the
    # depth buffer and hide a triangle at depth 0.5; after a clear to 1.0 it is drawn.
    ctx = gles_renderer.ctx
    with ctx:
        color = ctx.renderbuffer((4, 4), components=4, dtype="f4")
        depth = ctx.depth_renderbuffer((4, 4))
        fbo = ctx.framebuffer(color_attachments=[color], depth_attachment=depth)
        program = ctx.program(
            vertex_shader="#version 300 es\nin vec2 p;\nvoid main() { gl_Position = vec4(p, 0.0, 1.0); }",
            fragment_shader="#version 300 es\nprecision highp float;\nout vec4 c;\nvoid main() { c = vec4(1.0); }")
        quad = ctx.buffer(np.array([-1, -1, 3, -1, -1, 3], dtype="f4").tobytes())
        vao = ctx.vertex_array(program, [(quad, "2f", "p")])
        fbo.use()
        ctx.enable(ctx.DEPTH_TEST)
        ctx.depth_func = "<"
        images = []
        for cleared in (0.25, 1.0):
            fbo.clear(0.0, 0.0, 0.0, 0.0, depth=cleared)
            vao.render()
            images.append(np.frombuffer(fbo.read(components=4, dtype="f4"), dtype="f4"))
        error = ctx.error
        ctx.disable(ctx.DEPTH_TEST)
        for obj in (vao, quad, program, fbo, color, depth):
            obj.release()
    assert error == "GL_NO_ERROR"
    assert images[0].max() == 0.0 and images[1].min() == 1.0


def test_gl_and_gles_take_turns_in_one_process(renderer, gles_renderer):
    model = MODELS / "torus.obj"
    first = renderer.render(model, scene(3))
    # An ES render inside a desktop context's block hands the desktop context back when it ends.
    with renderer.ctx:
        target = renderer.ctx.framebuffer(color_attachments=[renderer.ctx.renderbuffer((2, 2), 4, dtype="f4")])
        target.use()
        target.clear(0.25, 0.5, 0.75, 1.0)
        es = gles_renderer.render(model, scene(3))
        back = np.frombuffer(target.read(components=4, dtype="f4"), dtype="f4").reshape(-1, 4)
        assert renderer.ctx.error == "GL_NO_ERROR"
        target.color_attachments[0].release()
        target.release()
    np.testing.assert_array_equal(back, np.tile([0.25, 0.5, 0.75, 1.0], (4, 1)).astype("f4"))
    np.testing.assert_array_equal(renderer.render(model, scene(3)), first)
    np.testing.assert_array_equal(gles_renderer.render(model, scene(3)), es)
    np.testing.assert_array_equal(es, first)


def test_osmesa_gl_and_gles_take_turns(renderer, gles_renderer, osmesa_renderer):
    # OSMesa shares Mesa's GL dispatch with EGL: each hand-over must re-point it.
    model = MODELS / "torus.obj"
    first = renderer.render(model, scene(2))
    for r in (osmesa_renderer, gles_renderer, osmesa_renderer, renderer, gles_renderer, renderer):
        np.testing.assert_array_equal(r.render(model, scene(2)), first, err_msg=f"{r.backend} {r.api}")


# --- the shipped text ---------------------------------------------------------------------------

def test_the_drop_in_300es_files_are_compiled_as_shipped(gles_renderer):
    from phongpack.gl.shaders import file_sources, open_shader_folder

    folder = open_shader_folder(ES)
    for variant in VARIANTS:
        program = gles_renderer.programs.get(folder, variant, {})
        info = gles_renderer.programs.info[program.glo]
        files = folder.variant_files(variant)
        sources = file_sources(*files, api="gles")
        # What was compiled is the files' text, line for line (the hash covers the exact texts).
        assert info.shader_hash == source_hash([s.text for s in sources]), variant
        for path, src in zip(files, sources):
            assert src.text.splitlines() == path.read_text().splitlines(), path
            assert src.text.startswith("#version 300 es\n")


def test_the_source_layout_on_es_is_the_text_of_the_300es_copies():
    # The source layout compiled for ES opens with the dist generator's own 300 es lines; with the
    # dist copies' defines, the program is their text but for the copies' comment header.
    dist = build(GLSL)
    for variant in VARIANTS:
        defines = variant_defines(variant, None, DEFAULT_MAX_LIGHTS)
        stages = program_sources(GLSL, variant, defines, line_directives=False, api="gles")
        for stage, src in zip(("vert", "frag"), stages):
            shipped = dist[f"300es/{variant}.{stage}"].splitlines()
            opening = ["#version 300 es", "precision highp float;", "precision highp int;", "precision highp sampler2D;",
                       "precision highp samplerCube;"]
            assert shipped[:5] == opening
            body = [line for k, line in enumerate(shipped) if not (5 <= k < 9 and line.startswith("//"))]
            assert src.text.splitlines() == body, (variant, stage)
            assert (ES / f"{variant}.{stage}").read_text() == dist[f"300es/{variant}.{stage}"]
        desktop = program_sources(GLSL, variant, defines, line_directives=False)
        assert desktop[0].text.startswith("#version 330 core\n")


def test_a_compile_error_on_es_names_the_source_file_and_line(tmp_path):
    import shutil

    shutil.copytree(GLSL, tmp_path / "glsl", ignore=shutil.ignore_patterns("dist"))
    frag = tmp_path / "glsl" / "phong.frag"
    lines = frag.read_text().splitlines()
    target = max(k for k, line in enumerate(lines) if "o_color =" in line)  # the one compiled by default
    lines[target] = lines[target].replace("o_color =", "o_colour =")
    frag.write_text("\n".join(lines) + "\n")
    with phongpack.Renderer(backend="egl", api="gles", glsl_dir=tmp_path / "glsl") as r:
        with pytest.raises(ShaderError) as err:
            r.program("phong")
    assert f"{frag.resolve()}:{target + 1}" in str(err.value) and "o_colour" in str(err.value)


# --- the same image on both APIs ----------------------------------------------------------------

@pytest.mark.parametrize("model", BUNDLED + APPEARANCE, ids=lambda p: p.stem)
def test_gl_and_gles_give_the_same_image(renderer, gles_renderer, model):
    for count in (1, 4, DEFAULT_MAX_LIGHTS):
        for variant in VARIANTS:
            gl = renderer.render(model, scene(count), variant)
            es = gles_renderer.render(model, scene(count), variant)
            assert gl[..., 3].sum() > 50
            np.testing.assert_array_equal(es[..., 3], gl[..., 3])
            np.testing.assert_array_equal(es, gl, err_msg=f"{variant}, {count} lights")


def with_sampler_precision(text: str, precision: str) -> str:
    """``text`` with ``precision <precision> sampler2D;`` after its last precision statement (so it wins)."""
    lines = text.splitlines()
    last = max(k for k, line in enumerate(lines) if line.startswith("precision "))
    return "\n".join(lines[:last + 1] + [f"precision {precision} sampler2D;"] + lines[last + 1:]) + "\n"


def test_sampler_precision_is_what_parts_the_textured_images(tmp_path, renderer, gles_renderer):
    # Why the 300 es copies declare highp samplers: with the ES fragment stage's default lowp the
    # textured image leaves the desktop one; highp (as shipped) gives it exactly.
    options = {"PP_DIFFUSE_MAP": 1}
    loaded, frame = gles_renderer.resolve(MODELS / "checker.obj", scene(4))
    gl = renderer.render_frame(loaded, frame, renderer.programs.get_files(DESKTOP / "phong.vert", DESKTOP / "phong.frag",
                                                                         defines=options))
    images = {}
    for precision in ("highp", "lowp"):
        folder = tmp_path / precision
        folder.mkdir()
        for name in ("phong.vert", "phong.frag"):
            (folder / name).write_text(with_sampler_precision((ES / name).read_text(), precision))
        program = gles_renderer.programs.get_files(folder / "phong.vert", folder / "phong.frag", defines=options)
        images[precision] = gles_renderer.render_frame(loaded, frame, program)
    assert gl[..., 3].sum() > 100
    np.testing.assert_array_equal(images["highp"], gl)
    lowp = np.abs(images["lowp"] - gl).max()
    assert lowp <= LOWP_SAMPLER_BOUND
    if "llvmpipe" in gles_renderer.info["GL_RENDERER"]:
        assert lowp > 0  # measured there; a driver may run lowp samplers at full precision


# --- files for the other API, and an ES context that cannot be made ---------------------------

def test_desktop_files_are_refused_on_es_in_one_line(tmp_path, capsys):
    before = {f.name: f.read_bytes() for f in DESKTOP.iterdir()}
    out = tmp_path / "o.png"
    code = main(["render", str(MODELS / "quad.obj"), "--api", "gles", "--vertex", str(DESKTOP / "phong.vert"),
                 "--fragment", str(DESKTOP / "phong.frag"), "-o", str(out)])
    assert code == 2 and not out.exists()
    err = one_error_line(capsys)
    assert f"{DESKTOP / 'phong.vert'}: #version 330 core is desktop GLSL; --api gles (OpenGL ES) expects #version 300 es" in err
    assert "--api gl)" in err
    code = main(["check", str(MODELS / "quad.obj"), "--api", "gles", "--glsl-dir", str(DESKTOP), "--shading", "phong"])
    assert code == 2
    assert "#version 330 core is desktop GLSL; --api gles" in one_error_line(capsys)
    assert {f.name: f.read_bytes() for f in DESKTOP.iterdir()} == before
    with phongpack.Renderer(backend="egl", api="gles", glsl_dir=DESKTOP) as r:
        with pytest.raises(ShaderError, match=r"#version 330 core is desktop GLSL; api=gles \(OpenGL ES\) expects"):
            r.render(MODELS / "quad.obj", scene(1))


def test_es_files_are_refused_on_desktop_gl_in_one_line(tmp_path, capsys):
    code = main(["render", str(MODELS / "quad.obj"), "--api", "gl", "--vertex", str(ES / "phong.vert"),
                 "--fragment", str(ES / "phong.frag"), "-o", str(tmp_path / "o.png")])
    assert code == 2
    err = one_error_line(capsys)
    assert f"{ES / 'phong.vert'}: #version 300 es is OpenGL ES GLSL; --api gl (desktop OpenGL) expects #version 330 core" in err
    assert "--api gles)" in err


def test_glsl_es_100_files_are_named_es_on_desktop_gl(tmp_path, capsys):
    # "#version 100" is GLSL ES 1.00 (no profile word): refused on desktop GL as ES, not as desktop.
    for name in ("a.vert", "a.frag"):
        (tmp_path / name).write_text("#version 100\nvoid main() {}\n")
    code = main(["render", str(MODELS / "quad.obj"), "--api", "gl", "--vertex", str(tmp_path / "a.vert"),
                 "--fragment", str(tmp_path / "a.frag"), "-o", str(tmp_path / "o.png")])
    assert code == 2
    assert "#version 100 is OpenGL ES GLSL" in one_error_line(capsys)


def test_a_source_layout_opening_with_comments_runs_on_es(tmp_path, renderer, gles_renderer):
    # GLSL wants #version first among the tokens, not on the first line: a folder of the source
    # layout whose files open with a comment draws on ES as on desktop GL.
    import shutil

    folder = tmp_path / "glsl"
    shutil.copytree(GLSL, folder, ignore=shutil.ignore_patterns("dist"))
    for name in ("phong.vert", "phong.frag"):
        path = folder / name
        path.write_text("// my copy, edited\n// second comment\n" + path.read_text())
    with phongpack.Renderer(api="gles", glsl_dir=folder) as es, phongpack.Renderer(glsl_dir=folder) as gl:
        a = es.render(MODELS / "torus.obj", scene(3), "phong")
        b = gl.render(MODELS / "torus.obj", scene(3), "phong")
    assert a[..., 3].sum() > 50
    np.testing.assert_array_equal(a, b)


def test_a_file_without_a_version_line_is_refused_on_es(tmp_path):
    (tmp_path / "a.vert").write_text("void main() { gl_Position = vec4(0.0); }\n")
    (tmp_path / "a.frag").write_text("void main() {}\n")
    from phongpack.gl.shaders import file_sources

    with pytest.raises(ShaderError, match=r"a.vert: no #version line \(GLSL 1.10\) is desktop GLSL; api=gles"):
        file_sources(tmp_path / "a.vert", tmp_path / "a.frag", api="gles")


def test_the_300es_folder_renders_checks_and_regresses_on_es(tmp_path, capsys):
    out = tmp_path / "o.npy"
    assert main(["render", str(MODELS / "torus.obj"), "--api", "gles", "--glsl-dir", str(ES), "--size", "32x24",
                 "--shading", "blinn-phong", "-o", str(out)]) == 0
    assert "on egl (OpenGL ES)" in capsys.readouterr().out
    assert main(["check", str(MODELS / "torus.obj"), "--api", "gles", "--glsl-dir", str(ES), "--size", "32x24",
                 "--visibility", "gpu"]) == 0
    assert capsys.readouterr().out.count(" pass") >= 3
    cases = tmp_path / "cases.toml"
    cases.write_text('[defaults]\nsize = "32x24"\n' + "\n".join(
        f'[[cases]]\nname = "torus-{v}"\nmodel = "{MODELS / "torus.obj"}"\nshading = "{v}"\n' for v in VARIANTS))
    # Baselines written on desktop GL pass on ES (the untextured images are bit-identical).
    assert main(["regress", str(cases), "--update"]) == 0
    capsys.readouterr()
    assert main(["regress", str(cases), "--api", "gles"]) == 0
    assert main(["regress", str(cases), "--api", "gles", "--glsl-dir", str(ES)]) == 0
    assert capsys.readouterr().out.count("pass") >= 6


def test_a_missing_gles_library_is_one_line_that_names_the_packages(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("PHONGPACK_GLES_LIBRARY", str(tmp_path / "libGLESv2.so.2"))
    out = tmp_path / "o.png"
    assert main(["render", str(MODELS / "quad.obj"), "--api", "gles", "-o", str(out)]) == 2
    err = one_error_line(capsys)
    assert "no OpenGL ES 3 context could be created: libGLESv2 not found" in err
    assert "libgles2" in err and "libegl-mesa0" in err and not out.exists()
    with pytest.raises(BackendError, match="libGLESv2 not found"):
        phongpack.Renderer(api="gles")
    assert main(["info", "--api", "gles"]) == 1
    assert "backend egl, api gles: unavailable: libGLESv2 not found" in capsys.readouterr().out
    # Desktop GL does not need it.
    assert main(["render", str(MODELS / "quad.obj"), "--size", "8x8", "-o", str(out)]) == 0


def test_an_es_context_without_float_targets_is_refused_in_one_line(monkeypatch, renderer):
    from phongpack.gl import context

    monkeypatch.setattr(context, "GLES_FLOAT_TARGET", "GL_EXT_not_there")
    with pytest.raises(BackendError, match=r"^no OpenGL ES 3 context could be created: .+ has no "
                                           r"GL_EXT_not_there, which the float32 \(RGBA32F\) render target needs"):
        phongpack.Renderer(api="gles")
    # The refused context is gone and the desktop one still draws.
    assert renderer.render(MODELS / "quad.obj", scene(1))[..., 3].sum() > 50


def test_bad_api_values_are_one_line(tmp_path, capsys):
    with pytest.raises(BackendError, match=r"^api: expected gl or gles; got 'vulkan'$"):
        phongpack.Renderer(api="vulkan")
    with pytest.raises(SystemExit) as exc:
        main(["render", str(MODELS / "quad.obj"), "--api", "vulkan", "-o", str(tmp_path / "o.png")])
    assert exc.value.code == 2
    assert "argument --api: invalid choice: 'vulkan'" in one_error_line(capsys)
    assert main(["render", str(MODELS / "quad.obj"), "--api", "gles", "--backend", "osmesa",
                 "-o", str(tmp_path / "o.png")]) == 2
    err = one_error_line(capsys)
    assert "--api gles: OpenGL ES comes through EGL only; --backend osmesa makes desktop OpenGL contexts" in err


def test_info_lists_both_apis(capsys):
    assert main(["info", "--backend", "egl"]) == 0
    out = capsys.readouterr().out
    assert "backend egl: ok" in out and "backend egl, api gles: ok" in out
    assert "GLSL version: OpenGL ES GLSL ES 3" in out and "version: OpenGL ES 3" in out
    assert "shaders: #version 300 es (glsl/dist/300es)" in out and "shaders: #version 330 core (glsl/dist/330)" in out
    assert main(["info", "--backend", "osmesa", "--api", "gles"]) == 2


def test_the_plugin_renders_on_es_with_its_option(pytester):
    pytester.makepyfile(test_user='''
def test_api(phongpack_renderer):
    assert phongpack_renderer.api == "gles"
    assert phongpack_renderer.info["GL_VERSION"].startswith("OpenGL ES 3")
''')
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider", "--phongpack-api", "gles")
    result.assert_outcomes(passed=1)


@pytest.mark.slow  # runs another program (a subprocess or a -j worker pool)
def test_regress_workers_get_the_api_and_their_errors_name_its_flag(tmp_path, capsys):
    cases = tmp_path / "cases.toml"
    cases.write_text('[defaults]\nsize = "16x12"\n' + "\n".join(
        f'[[cases]]\nname = "{m}"\nmodel = "{MODELS / m}.obj"\nshading = "phong"\n' for m in ("torus", "cube")))
    # Two worker processes, each with its own context: an ES one, which refuses the 330 copies.
    assert main(["regress", str(cases), "-j", "2", "--api", "gles", "--glsl-dir", str(DESKTOP)]) == 2
    err = one_error_line(capsys)
    assert "#version 330 core is desktop GLSL; --api gles (OpenGL ES) expects #version 300 es" in err
    assert "(run this file with --api gl)" in err and not (tmp_path / "baselines").exists()
