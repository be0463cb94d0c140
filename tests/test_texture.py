"""The oracle's texture sampler (phongpack.reference.texture) worked by hand, and its GL twin
(phongpack.gl.textures.upload) drawn and compared with it for every wrap mode."""

from __future__ import annotations

import numpy as np
import pytest

from phongpack.errors import MeshError
from phongpack.gl.textures import upload, white
from phongpack.model.textures import WRAP_MODES, Texture
from phongpack.reference.texture import DECODE_TOL, decode, sample, srgb_to_linear

from texprobe import gl_sample

#: GL versus the oracle on llvmpipe, linear units. Measured (bench/measure_texture_error.py):
#: 1.19e-3, all of it llvmpipe's sRGB decode (an approximation of the EOTF, worst at code 218:
#: 0.699907 for 0.701102); a bilinear blend of texels cannot exceed its texels' worst decode
#: error, and on 7x5 maps at |uv| <= 4 the filter adds under 1e-6. 25% margin.
GL_TOL = DECODE_TOL  # the oracle's allowance for a map's term is this measured bound


def row(codes) -> Texture:
    """A W x 1 texture whose red channel holds ``codes`` (green, blue 0)."""
    pixels = np.zeros((1, len(codes), 4), dtype=np.uint8)
    pixels[0, :, 0] = codes
    pixels[..., 3] = 255
    return Texture(pixels)


def with_wrap(texture: Texture, wrap_s: str, wrap_t: str | None = None) -> Texture:
    return Texture(texture.pixels, wrap_s, wrap_t or wrap_s, texture.source)


def red(texture: Texture, u, v=0.5) -> np.ndarray:
    """Red channel of sample() at the given u (and one v)."""
    u = np.atleast_1d(np.asarray(u, dtype=np.float64))
    return sample(texture, np.stack([u, np.full_like(u, v)], 1))[:, 0]


# --- the sRGB decode --------------------------------------------------------------------------

def test_srgb_to_linear_endpoints_and_knee():
    assert srgb_to_linear(0.0) == 0.0
    assert srgb_to_linear(1.0) == 1.0
    # At the knee the linear segment applies; just above it the power curve does.
    assert srgb_to_linear(0.04045) == 0.04045 / 12.92
    assert srgb_to_linear(0.0405) == ((0.0405 + 0.055) / 1.055) ** 2.4
    assert srgb_to_linear(0.02) == 0.02 / 12.92
    # The two pieces meet at the knee (to the precision of the standard's constants).
    assert abs(((0.04045 + 0.055) / 1.055) ** 2.4 - 0.04045 / 12.92) < 1e-8
    assert srgb_to_linear(0.5) == pytest.approx(0.214041140482232, abs=1e-12)
    out = srgb_to_linear(np.array([[0.0, 1.0], [0.5, 0.04045]]))
    assert out.shape == (2, 2) and out.dtype == np.float64


def test_decode_is_the_eotf_of_each_code_in_gl_row_order():
    rng = np.random.default_rng(3)
    pixels = rng.integers(0, 256, (3, 4, 4), dtype=np.uint8)
    texture = Texture(pixels)
    linear = decode(texture)
    assert linear.shape == (3, 4, 3) and linear.dtype == np.float64
    # GL's row 0 (t = 0) is the image's bottom row.
    np.testing.assert_array_equal(linear[0], srgb_to_linear(pixels[-1, :, :3] / 255.0))
    np.testing.assert_array_equal(linear[2], srgb_to_linear(pixels[0, :, :3] / 255.0))
    assert decode(texture) is linear  # cached per Texture object
    assert not linear.flags.writeable
    other = decode(Texture(pixels))
    assert other is not linear
    np.testing.assert_array_equal(other, linear)


# --- bilinear filtering -----------------------------------------------------------------------

def test_texel_centres_return_the_decoded_texel_exactly():
    rng = np.random.default_rng(4)
    texture = Texture(rng.integers(0, 256, (2, 4, 4), dtype=np.uint8))
    # (i + 1/2) / 4 and (j + 1/2) / 2 are exact in binary: the weights are exactly 0.
    i, j = np.meshgrid(np.arange(4), np.arange(2))
    uv = np.stack([(i.ravel() + 0.5) / 4, (j.ravel() + 0.5) / 2], 1)
    np.testing.assert_array_equal(sample(texture, uv), decode(texture).reshape(-1, 3))
    # v = 0.25 reads GL row 0: the image's bottom row.
    np.testing.assert_array_equal(sample(texture, [[0.125, 0.25]])[0], srgb_to_linear(texture.pixels[1, 0, :3] / 255.0))


def test_midpoints_average_linear_values_not_srgb_codes():
    texture = row([0, 255, 128, 0])
    # u = 0.25 lies halfway between the centres of texels 0 (1/8) and 1 (3/8).
    assert red(texture, 0.25)[0] == 0.5  # not srgb_to_linear(127.5 / 255) = 0.212
    assert red(texture, 0.5)[0] == pytest.approx((1.0 + srgb_to_linear(128 / 255)) / 2, abs=1e-15)
    # A quarter of the way from texel 2 to texel 3.
    assert red(texture, 5 / 8 + 1 / 16)[0] == pytest.approx(0.75 * srgb_to_linear(128 / 255), abs=1e-15)


# Texels 0..3 of a 4x1 map hold distinct codes; L[k] is texel k's linear value. Each row: u, then
# the expected value per mode, worked from x = 4u - 1/2, i0 = floor(x), a = x - i0 and the spec's
# wrap of i0 and i0 + 1 (mirror: 3 - mirror((i mod 8) - 4), mirror(m) = m >= 0 ? m : -1 - m).
CODES = [10, 90, 170, 250]
HAND = [
    # u       repeat                      clamp            mirror
    (-0.25,  ((2, 0.5), (3, 0.5)),       ((0, 1.0),),     ((1, 0.5), (0, 0.5))),   # x = -1.5: i = -2, -1
    (1.25,   ((0, 0.5), (1, 0.5)),       ((3, 1.0),),     ((3, 0.5), (2, 0.5))),   # x = 4.5: i = 4, 5
    (2.5,    ((1, 0.5), (2, 0.5)),       ((3, 1.0),),     ((1, 0.5), (2, 0.5))),   # x = 9.5: i = 9, 10
    (-0.125, ((3, 1.0),),                ((0, 1.0),),     ((0, 1.0),)),            # x = -1: i = -1, a = 0
    (1.0625, ((3, 0.25), (0, 0.75)),     ((3, 1.0),),     ((3, 1.0),)),            # x = 3.75: i = 3, 4
    (-1.75,  ((0, 0.5), (1, 0.5)),       ((0, 1.0),),     ((0, 0.5), (1, 0.5))),   # x = -7.5: i = -8, -7
]


@pytest.mark.parametrize("mode_index, mode", list(enumerate(WRAP_MODES)))
def test_wrap_modes_worked_by_hand(mode_index, mode):
    texture = with_wrap(row(CODES), mode)
    linear = srgb_to_linear(np.array(CODES) / 255.0)
    for case in HAND:
        u, terms = case[0], case[1 + mode_index]
        expected = sum(weight * linear[k] for k, weight in terms)
        assert red(texture, u)[0] == pytest.approx(expected, abs=1e-15), (mode, u)


def test_wrap_s_and_wrap_t_apply_to_their_own_axis():
    rng = np.random.default_rng(5)
    texture = Texture(rng.integers(0, 256, (4, 4, 4), dtype=np.uint8), wrap_s="clamp", wrap_t="repeat")
    d = decode(texture)
    # u = -0.25 clamps to column 0; v = 1.25 repeats to v = 0.25: halfway between GL rows 0 and 1.
    np.testing.assert_allclose(sample(texture, [[-0.25, 1.25]])[0], (d[0, 0] + d[1, 0]) / 2, rtol=0, atol=1e-15)
    swapped = with_wrap(texture, "repeat", "clamp")
    # u = 1.25 repeats to 0.25 (between columns 0 and 1); v = -0.25 clamps to GL row 0.
    np.testing.assert_allclose(sample(swapped, [[1.25, -0.25]])[0], (d[0, 0] + d[0, 1]) / 2, rtol=0, atol=1e-15)


@pytest.mark.parametrize("mode", WRAP_MODES)
def test_far_coordinates_are_finite_and_follow_the_period(mode):
    texture = with_wrap(Texture(np.random.default_rng(6).integers(0, 256, (3, 5, 4), dtype=np.uint8)), mode)
    near = np.array([[0.375, 0.625], [0.0, 0.0], [0.875, 0.125]])  # exact, and exact plus 2^30
    # 2^30 is a whole number of periods of repeat (1) and mirror (2); clamp reads the edge there.
    far = sample(texture, near + 2.0 ** 30)
    huge = sample(texture, [[1e300, -1e300], [-3e38, 1e20], [np.finfo(float).max, -np.finfo(float).max]])
    assert np.isfinite(huge).all()
    d = decode(texture)
    if mode == "clamp":
        np.testing.assert_array_equal(far, np.broadcast_to(d[-1, -1], far.shape))
        np.testing.assert_array_equal(huge[0], d[0, -1])
    else:
        np.testing.assert_array_equal(far, sample(texture, near))
        # 1e300 is an even whole number: u = 0 and v = 0 for both periodic modes.
        np.testing.assert_array_equal(huge[0], sample(texture, [[0.0, 0.0]])[0])


def test_many_samples_in_blocks_match_one_by_one():
    rng = np.random.default_rng(7)
    texture = Texture(rng.integers(0, 256, (6, 9, 4), dtype=np.uint8), "mirror", "repeat")
    uv = rng.uniform(-5, 5, (20_000, 2))
    whole = sample(texture, uv)
    assert whole.shape == (20_000, 3)
    picks = rng.integers(0, len(uv), 20)
    for k in picks:
        np.testing.assert_array_equal(whole[k], sample(texture, uv[k:k + 1])[0])
    assert sample(texture, np.empty((0, 2))).shape == (0, 3)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_uv_is_refused(bad):
    with pytest.raises(ValueError, match="uv: expected finite"):
        sample(row([1, 2]), [[0.5, 0.5], [bad, 0.5]])


def test_malformed_input_is_refused_by_field():
    with pytest.raises(ValueError, match=r"uv: expected an \(N, 2\) array"):
        sample(row([1, 2]), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="wrap_t: expected one of repeat, clamp, mirror; got 'border'"):
        sample(Texture(np.zeros((1, 1, 4), np.uint8), "repeat", "border"), [[0.5, 0.5]])
    with pytest.raises(ValueError, match=r"m.png: pixels: expected an \(H, W, 4\) uint8 array"):
        decode(Texture(np.zeros((2, 2, 3), np.uint8), source="m.png"))


# --- the GL twin ------------------------------------------------------------------------------

def probe_uv(width: int, height: int, rng: np.random.Generator) -> np.ndarray:
    """(N, 2) float32: every texel centre, hand-picked edges and halves, and random uv in [-3, 4]."""
    i, j = np.meshgrid(np.arange(width), np.arange(height))
    centres = np.stack([(i.ravel() + 0.5) / width, (j.ravel() + 0.5) / height], 1)
    special = np.array([0.0, 1.0, -1.0, 2.0, 0.25, -0.25, 1.25, 2.5, 0.5, -0.5, 3.75])
    su, sv = np.meshgrid(special, special)
    edges = np.stack([su.ravel(), sv.ravel()], 1)
    return np.concatenate([centres, edges, rng.uniform(-3, 4, (4096, 2))]).astype(np.float32)


@pytest.mark.parametrize("wrap_s, wrap_t", [(m, m) for m in WRAP_MODES] + [("mirror", "clamp"), ("clamp", "repeat")])
def test_gl_samples_what_the_oracle_samples(api_renderer, wrap_s, wrap_t):
    # On desktop GL and on OpenGL ES: the same upload (sRGB, wrap modes, mirrored too) either way.
    rng = np.random.default_rng(8)
    texture = Texture(rng.integers(0, 256, (5, 7, 4), dtype=np.uint8), wrap_s, wrap_t, "random 7x5")
    uv = probe_uv(7, 5, rng)
    gl = gl_sample(api_renderer, texture, uv).astype(np.float64)
    error = np.abs(gl - sample(texture, uv))
    assert error.max() <= GL_TOL, (error.max(), uv[error.max(1).argmax()])


def test_osmesa_upload_sets_mirrored_repeat_too(osmesa_renderer):
    rng = np.random.default_rng(9)
    texture = Texture(rng.integers(0, 256, (5, 7, 4), dtype=np.uint8), "mirror", "mirror")
    uv = probe_uv(7, 5, rng)
    gl = gl_sample(osmesa_renderer, texture, uv).astype(np.float64)
    assert np.abs(gl - sample(texture, uv)).max() <= GL_TOL


def test_white_is_one_cached_white_texel(renderer):
    ctx = renderer.ctx
    with ctx:
        first = white(ctx)
        assert white(ctx) is first
        assert first.size == (1, 1) and first.components == 4
        assert first.read() == b"\xff\xff\xff\xff"
        first.release()
        again = white(ctx)  # one released by mistake is made again
        assert again is not first and again.read() == b"\xff\xff\xff\xff"


def test_upload_refuses_a_texture_larger_than_gl_allows(renderer):
    limit = int(renderer.ctx.info["GL_MAX_TEXTURE_SIZE"])
    wide = Texture(np.zeros((1, limit + 1, 4), np.uint8), source="huge.png")
    with renderer.ctx, pytest.raises(MeshError, match=rf"huge.png: a {limit + 1}x1 texture is larger .*\({limit}\)"):
        upload(renderer.ctx, wide)
