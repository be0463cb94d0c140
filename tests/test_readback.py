"""The image render returns is C-ordered with row 0 at the top, the same pixels whichever way the
rows were put in order, and the context's pixel-store state is GL's default again afterwards."""

from __future__ import annotations

import numpy as np
import pytest

import phongpack

from conftest import MODELS

SCENE = phongpack.Scene(width=40, height=24)


@pytest.mark.parametrize("shading", ["gouraud", "phong", "glass"])
def test_c_ordered_and_the_same_pixels_both_ways(gl_renderer, shading):
    image = gl_renderer.render(MODELS / "torus.obj", SCENE, shading=shading)
    assert image.flags["C_CONTIGUOUS"] and image.flags["OWNDATA"] and image.shape == (24, 40, 4)
    store = gl_renderer._pixel_store
    assert store is not None  # Mesa's desktop GL: the rows come top-down from GL itself
    try:
        gl_renderer._pixel_store = None  # the flip by copy, as on a GL without GL_MESA_pack_invert
        copied = gl_renderer.render(MODELS / "torus.obj", SCENE, shading=shading)
    finally:
        gl_renderer._pixel_store = store
    np.testing.assert_array_equal(image, copied)


def test_opengl_es_flips_by_copy_and_is_c_ordered(gles_renderer):
    assert gles_renderer._pixel_store is None  # no GL_MESA_pack_invert in Mesa's ES
    image = gles_renderer.render(MODELS / "torus.obj", SCENE, shading="phong")
    assert image.flags["C_CONTIGUOUS"] and image.flags["OWNDATA"]
    assert not np.array_equal(image, image[::-1])


def test_row_0_is_the_top_and_users_reads_stay_bottom_up(gl_renderer):
    r = gl_renderer
    assert r._pixel_store is not None  # Mesa's desktop GL has GL_MESA_pack_invert
    image = r.render(MODELS / "torus.obj", SCENE, shading="phong")
    assert not np.array_equal(image, image[::-1])  # not symmetric top to bottom: the test can tell
    with r.ctx:
        raw = np.frombuffer(r._target(40, 24).read(components=4, dtype="f4"), dtype=np.float32).reshape(24, 40, 4)
    # moderngl's own read (a user's, in the plugin's context) still gets GL's rows, bottom-up:
    # the pack state was put back; and the image is those rows top-down.
    np.testing.assert_array_equal(raw[::-1], image)
