"""Context creation: EGL, OSMesa, the auto fallback and the error when nothing works."""

from __future__ import annotations

import numpy as np
import pytest

from phongpack import Renderer, Scene
from phongpack.gl import context as context_mod
from phongpack.cli import main
from phongpack.errors import BackendError

from conftest import MODELS


def test_egl_context(renderer):
    assert renderer.backend == "egl"
    assert renderer.ctx.version_code >= 330
    assert renderer.gl.glsl_version()[0].isdigit()


def test_osmesa_renders_what_egl_renders(renderer, osmesa_renderer):
    assert osmesa_renderer.backend == "osmesa"
    if "llvmpipe" not in renderer.info["GL_RENDERER"]:
        pytest.skip(f"EGL runs {renderer.info['GL_RENDERER']} here, OSMesa llvmpipe: different drivers")
    scene = Scene(width=24, height=20)
    for shading in ("gouraud", "phong", "blinn-phong"):
        a = renderer.render(MODELS / "torus.obj", scene, shading=shading)
        b = osmesa_renderer.render(MODELS / "torus.obj", scene, shading=shading)
        assert a[..., 3].sum() > 50
        # The same llvmpipe behind both: the same image bit for bit (docs/shaders.md, "Where it runs").
        np.testing.assert_array_equal(a, b)


def test_backends_interleave_in_one_process(renderer, osmesa_renderer):
    scene = Scene(width=8, height=8)
    first = renderer.render(MODELS / "sphere_low.obj", scene)
    expected = {v: renderer.render(MODELS / "cube.obj", Scene(width=24, height=16), shading=v)
                for v in ("gouraud", "phong")}
    osmesa_renderer.render(MODELS / "cube.obj", scene)
    np.testing.assert_array_equal(renderer.render(MODELS / "sphere_low.obj", scene), first)
    # OSMesa and EGL share Mesa's GL dispatch: after an OSMesa draw, the EGL renderer's calls
    # must still reach its own context (new buffers, cached programs), not OSMesa's.
    for v, image in expected.items():
        np.testing.assert_array_equal(renderer.render(MODELS / "cube.obj", Scene(width=24, height=16), shading=v),
                                      image)
    osmesa_renderer.render(MODELS / "torus.obj", scene, shading="blinn-phong")
    with phongpack_renderer_egl() as fresh:
        reference = fresh.render(MODELS / "torus.obj", Scene(width=24, height=16), shading="blinn-phong")
    np.testing.assert_array_equal(renderer.render(MODELS / "torus.obj", Scene(width=24, height=16),
                                                  shading="blinn-phong"), reference)


def phongpack_renderer_egl():
    """A second EGL renderer (its own context)."""
    return Renderer(backend="egl")


def test_egl_names_its_libraries_without_ldconfig(monkeypatch):
    # ctypes.util.find_library runs `ldconfig -p` in a subprocess; an EGL context names the
    # libraries by soname instead, and the context is made all the same.
    import ctypes.util

    calls = []
    monkeypatch.setattr(ctypes.util, "find_library", lambda name: calls.append(name))
    gl = context_mod.create_context("egl")
    try:
        assert gl.backend == "egl" and gl.ctx.version_code >= 330
    finally:
        gl.release()
    assert calls == []
    named = context_mod._library("libEGL.so.1", "EGL")
    assert named == "libEGL.so.1"


def test_egl_library_falls_back_to_find_library(monkeypatch):
    import ctypes.util

    monkeypatch.setattr(ctypes.util, "find_library", lambda name: f"found-{name}")
    found = context_mod._library("libphongpack-absent.so.7", "phongpack-absent")
    assert found == "found-phongpack-absent"


def test_auto_falls_back_to_osmesa(monkeypatch, osmesa_renderer):
    def broken():
        raise RuntimeError("no EGL display")

    monkeypatch.setitem(context_mod._FACTORIES, "egl", broken)
    gl = context_mod.create_context("auto")
    try:
        assert gl.backend == "osmesa"
    finally:
        gl.release()


def test_no_backend_lists_every_attempt(monkeypatch):
    def broken():
        raise RuntimeError("no EGL display")

    monkeypatch.setitem(context_mod._FACTORIES, "egl", broken)
    monkeypatch.setenv("PHONGPACK_OSMESA_LIBRARY", "/nonexistent/libOSMesa.so")
    with pytest.raises(BackendError) as info:
        context_mod.create_context("auto")
    message = str(info.value)
    assert message.startswith("no OpenGL 3.3 context could be created; tried egl: no EGL display (install: libegl1")
    assert "; osmesa: libOSMesa not found (/nonexistent/libOSMesa.so" in message
    assert message.endswith("(install: libosmesa6)")


def test_forced_backend_from_environment(monkeypatch, capsys, tmp_path):
    monkeypatch.setenv("PHONGPACK_BACKEND", "osmesa")
    monkeypatch.setenv("PHONGPACK_OSMESA_LIBRARY", "/nonexistent/libOSMesa.so")
    code = main(["render", str(MODELS / "quad.obj"), "-o", str(tmp_path / "o.png")])
    err = capsys.readouterr().err
    assert code == 2 and "tried osmesa: libOSMesa not found" in err and "egl" not in err.split("tried")[1]
    monkeypatch.setenv("PHONGPACK_BACKEND", "vulkan")
    with pytest.raises(BackendError, match="backend: expected auto, egl or osmesa; got 'vulkan'"):
        Renderer()


def test_info_prints_each_backend(capsys, osmesa_renderer):
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    assert "MAX_LIGHTS default: 16" in out
    for name in ("egl", "osmesa"):
        assert f"backend {name}: ok" in out
    assert "backend egl, api gles: ok" in out  # OpenGL ES, probed on EGL
    assert out.count("GLSL version: ") == 3 and out.count("max lights: ") == 3
    assert "renderer: " in out and "version: " in out and "vendor: " in out


def test_info_reports_a_missing_backend(monkeypatch, capsys):
    monkeypatch.setenv("PHONGPACK_OSMESA_LIBRARY", "/nonexistent/libOSMesa.so")
    got = main(["info", "--backend", "osmesa"])
    assert got == 1
    out = capsys.readouterr().out
    assert "backend osmesa: unavailable: osmesa: libOSMesa not found" in out and "libosmesa6" in out
