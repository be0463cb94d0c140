"""The automatic camera's contract: the points' projected bounding box is centred and fills
FRAME_FILL of the image on its binding axis, near/far bracket every point, degenerate input
gives a finite camera. Checked by projecting with the module's own look_at and perspective."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from phongpack import Scene, load_mesh
from phongpack.model.camera import (FRAME_DIRECTION, FRAME_FILL, MIN_NEAREST_DEPTH, frame_camera, look_at,
                                    perspective, resolve_view)

from conftest import BUNDLED

SIZES = [(64, 64), (160, 90), (90, 160)]
_T = np.linspace(-1.0, 1.0, 41)
_RNG = np.random.default_rng(7)


def _unit_sphere(n: int) -> np.ndarray:
    v = _RNG.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _rotation(seed: int) -> np.ndarray:
    """(3, 3) a random proper rotation."""
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q * np.linalg.det(q)


CUBE = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)], dtype=np.float64)
SHAPES = {
    "rod along x": np.c_[10 * _T, 0.05 * _T, 0.05 * _T[::-1]],
    "tall rod along y": np.c_[0.05 * _T, 10 * _T, 0 * _T],
    "flat plate": np.c_[_RNG.uniform(-2, 2, 300), np.zeros(300), _RNG.uniform(-1, 1, 300)],
    "cube": CUBE,
    "sphere": _unit_sphere(3000),
    "cloud": _RNG.normal(size=(800, 3)) * [3.0, 1.0, 0.2] + [5.0, -2.0, 7.0],
    "rotated cloud": (_RNG.uniform(-1, 1, (800, 3)) * [4.0, 0.3, 1.0]) @ _rotation(3).T,
    "rotated plate": np.c_[_RNG.uniform(-1, 1, (400, 2)), np.zeros(400)] @ _rotation(11).T - 3.0,
    "tiny": _RNG.normal(size=(200, 3)) * [1e-6, 3e-6, 2e-6],
    "huge": _RNG.normal(size=(200, 3)) * [1e6, 3e5, 2e6],
    "far off the origin": _RNG.normal(size=(200, 3)) * [2.0, 1.0, 0.5] + 1e6,
}


def project(camera, points: np.ndarray, width: int, height: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixel x, y and eye depth, each (N,), of (N, 3) points through the camera's real matrices."""
    view = look_at(camera.eye, camera.target, camera.up)
    proj = perspective(camera.fov_y, width / height, camera.near, camera.far)
    hom = np.c_[points, np.ones(len(points))]
    eye_space = hom @ view.T
    clip = eye_space @ proj.T
    ndc = clip[:, :3] / clip[:, 3:]
    return (ndc[:, 0] + 1) / 2 * width, (ndc[:, 1] + 1) / 2 * height, -eye_space[:, 2]


def framing(camera, points: np.ndarray, width: int, height: int) -> tuple[float, float, float]:
    """(x offset, y offset of the projected box's centre from the image's, as fractions of width
    and height; the fill max(extent_x / width, extent_y / height))."""
    px, py, _ = project(camera, points, width, height)
    off_x = ((px.min() + px.max()) / 2 - width / 2) / width
    off_y = ((py.min() + py.max()) / 2 - height / 2) / height
    return off_x, off_y, max((px.max() - px.min()) / width, (py.max() - py.min()) / height)


def assert_framed(camera, points: np.ndarray, width: int, height: int) -> None:
    off_x, off_y, fill = framing(camera, points, width, height)
    assert abs(off_x) < 1e-3 and abs(off_y) < 1e-3, (off_x, off_y)
    assert fill == pytest.approx(FRAME_FILL, rel=0.01)


def assert_bracketed(camera, points: np.ndarray, width: int, height: int) -> None:
    """0 < near < every depth < far, with margin, and NDC z strictly inside (-1, 1)."""
    _, _, depth = project(camera, points, width, height)
    assert 0 < camera.near <= 0.6 * depth.min() and depth.max() * 1.4 <= camera.far
    # depth precision: near is a fair share of the nearest depth, not a token epsilon
    assert camera.near >= 0.4 * depth.min()


def _half_diagonal(points: np.ndarray) -> float:
    """Half the diagonal of the points' bounding box in the automatic view's axes."""
    in_view_axes = points @ look_at(FRAME_DIRECTION, np.zeros(3), np.array([0.0, 1.0, 0.0]))[:3, :3].T
    return float(np.linalg.norm(np.ptp(in_view_axes, axis=0))) / 2


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@pytest.mark.parametrize("name", SHAPES)
def test_projected_box_is_centred_and_fills(name, size):
    points = SHAPES[name]
    camera = frame_camera(points, *size)
    assert_framed(camera, points, *size)
    assert_bracketed(camera, points, *size)
    np.testing.assert_array_equal(camera.up, [0.0, 1.0, 0.0])
    direction = (camera.eye - camera.target) / np.linalg.norm(camera.eye - camera.target)
    np.testing.assert_allclose(direction, FRAME_DIRECTION, atol=1e-12)


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_bundled_models_through_resolve_view(path, size):
    """resolve_view (what every render uses) frames the world points, model matrix applied."""
    loaded = load_mesh(path)
    model = np.diag([3.0, 0.5, 1.0, 1.0])
    model[:3, 3] = [1.0, -2.0, 0.5]
    world = loaded.positions @ model[:3, :3].T + model[:3, 3]
    camera, lights = resolve_view(Scene(width=size[0], height=size[1], model_matrix=model), world)
    assert_framed(camera, world, *size)
    assert_bracketed(camera, world, *size)
    assert len(lights) == 3


@pytest.mark.parametrize("seed", range(6))
def test_random_clouds_any_aspect(seed):
    rng = np.random.default_rng(100 + seed)
    points = (rng.normal(size=(int(rng.integers(2, 2000)), 3)) * rng.uniform(0.01, 10, 3)) @ _rotation(seed).T
    points += rng.uniform(-50, 50, 3)
    width, height = (int(v) for v in rng.integers(8, 400, 2))
    camera = frame_camera(points, width, height)
    assert_framed(camera, points, width, height)
    assert_bracketed(camera, points, width, height)


def test_elongated_model_fills_more_than_its_bounding_sphere():
    """A rod framed on its points, not its sphere: the binding axis is full, the other is not."""
    rod = SHAPES["rod along x"]
    px, py, _ = project(frame_camera(rod, 160, 90), rod, 160, 90)
    assert (px.max() - px.min()) / 160 == pytest.approx(FRAME_FILL, rel=1e-6)
    assert (py.max() - py.min()) / 90 < 0.3


def test_points_coplanar_facing_the_camera():
    """Every point at the same depth: still centred, filled and bracketed (near < depth < far)."""
    u = np.cross(FRAME_DIRECTION, [0.0, 1.0, 0.0])
    v = np.cross(u, FRAME_DIRECTION)
    plate = _RNG.uniform(-1, 1, (200, 1)) * u + _RNG.uniform(-1, 1, (200, 1)) * v + [0.0, 0.0, 4.0]
    for size in SIZES:
        camera = frame_camera(plate, *size)
        assert_framed(camera, plate, *size)
        assert_bracketed(camera, plate, *size)


def test_plate_seen_edge_on():
    """A plate containing the view direction projects to a segment: centred, the segment fills
    FRAME_FILL along its axis, finite camera."""
    side = np.cross(FRAME_DIRECTION, [0.0, 1.0, 0.0])
    plate = _RNG.uniform(-1, 1, (200, 1)) * side + _RNG.uniform(-1, 1, (200, 1)) * FRAME_DIRECTION
    for size in SIZES:
        camera = frame_camera(plate, *size)
        px, py, _ = project(camera, plate, *size)
        assert (px.max() - px.min()) / size[0] == pytest.approx(FRAME_FILL, rel=0.01)
        assert np.ptp(py) < 1e-6 * size[1] and abs(py.mean() - size[1] / 2) < 1e-6 * size[1]
        assert_bracketed(camera, plate, *size)


@pytest.mark.parametrize("points", [
    np.array([[1.0, 2.0, 3.0]]),
    np.zeros((5, 3)),
    np.full((3, 3), 1e6),
    np.full((1, 3), -1e-6),
    np.outer(_T, FRAME_DIRECTION),  # a rod seen exactly end-on: a single pixel from anywhere
], ids=["one point", "repeated origin", "point at 1e6", "point at -1e-6", "rod end-on"])
def test_degenerate_input_gives_a_finite_centred_camera(points):
    for size in SIZES:
        camera = frame_camera(points, *size)
        for value in (*camera.eye, *camera.target, camera.near, camera.far):
            assert math.isfinite(value)
        px, py, depth = project(camera, points, *size)
        assert np.all(np.isfinite(px)) and np.all(np.isfinite(py))
        assert abs((px.min() + px.max()) / 2 / size[0] - 0.5) < 1e-3
        assert abs((py.min() + py.max()) / 2 / size[1] - 0.5) < 1e-3
        assert 0 < camera.near < depth.min() and depth.max() < camera.far


def test_rod_nearly_end_on_backs_off_to_the_nearest_depth_floor():
    """A rod too close to the view axis for any camera in front of it to fill FRAME_FILL is framed
    from MIN_NEAREST_DEPTH half-diagonals, centred, filling less."""
    side = np.cross(FRAME_DIRECTION, [0.0, 1.0, 0.0])
    side /= np.linalg.norm(side)
    rod = np.outer(_T, FRAME_DIRECTION + 0.05 * side)
    camera = frame_camera(rod, 64, 64)
    off_x, off_y, fill = framing(camera, rod, 64, 64)
    _, _, depth = project(camera, rod, 64, 64)
    assert depth.min() == pytest.approx(MIN_NEAREST_DEPTH * _half_diagonal(rod), rel=1e-6)
    assert abs(off_x) < 1e-3 and abs(off_y) < 1e-3 and 0 < fill < FRAME_FILL


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), count=st.integers(2, 300), width=st.integers(1, 2000),
       height=st.integers(1, 2000), log_scales=st.tuples(*[st.floats(-3, 3)] * 3), log_offset=st.floats(-2, 4),
       flat_axis=st.sampled_from([None, 0, 1, 2]))
def test_any_cloud_is_framed_or_at_the_depth_floor(seed, count, width, height, log_scales, log_offset, flat_axis):
    """Random clouds, proportions up to 1e6:1, any size: always centred and bracketed, and the fill
    is FRAME_FILL unless the camera sits at the nearest-depth floor (a thin model near end-on),
    where it is less."""
    rng = np.random.default_rng(seed)
    points = rng.normal(size=(count, 3)) * 10.0 ** np.array(log_scales)
    if flat_axis is not None:
        points[:, flat_axis] = 0.0
    points = points @ _rotation(seed).T + rng.normal(size=3) * 10.0**log_offset
    camera = frame_camera(points, width, height)
    off_x, off_y, fill = framing(camera, points, width, height)
    _, _, depth = project(camera, points, width, height)
    assert abs(off_x) < 1e-6 and abs(off_y) < 1e-6
    assert 0.4 * depth.min() <= camera.near <= 0.6 * depth.min() and depth.max() * 1.4 <= camera.far
    if depth.min() > MIN_NEAREST_DEPTH * _half_diagonal(points) * (1 + 1e-6):
        assert fill == pytest.approx(FRAME_FILL, rel=1e-6)
    else:
        assert fill <= FRAME_FILL * (1 + 1e-6)


def test_bad_points_are_refused():
    with pytest.raises(ValueError, match="points"):
        frame_camera(np.zeros((0, 3)), 8, 8)
    with pytest.raises(ValueError, match="points"):
        frame_camera(np.zeros((4, 2)), 8, 8)
    with pytest.raises(ValueError, match="points: expected finite"):
        frame_camera(np.array([[0.0, 0.0, 0.0], [1.0, np.nan, 0.0]]), 8, 8)


def test_million_points_framed_exactly():
    """The vectorised path at scale (1M points, a rotated slab) meets the same contract."""
    rng = np.random.default_rng(1)
    points = (rng.normal(size=(1_000_000, 3)) * [5.0, 1.0, 0.3]) @ _rotation(5).T
    camera = frame_camera(points, 160, 90)
    assert_framed(camera, points, 160, 90)
    assert_bracketed(camera, points, 160, 90)
