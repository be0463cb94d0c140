"""The position-deviation gate (verify/deviation.py): a sub-pixel shift of every vertex passes,
a 1% colour change still fails, as measured on the bundled torus at 160x120."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from phongpack import Scene
from phongpack.cli import main
from phongpack.errors import PhongpackError
from phongpack.model.program import ProgramSpec
from phongpack.verify import baselines as bl
from phongpack.verify.deviation import position_excess

from conftest import MODELS


def _shifted(renderer, dx_px: float, dy_px: float = 0.0):
    """(plain, shifted): the torus at 160x120, and the same with every vertex moved by (dx, dy)
    pixels (a translation of clip space after the projection)."""
    loaded, frame = renderer.resolve(MODELS / "torus.obj", Scene(width=160, height=120))
    move = np.eye(4)
    move[0, 3], move[1, 3] = 2 * dx_px / frame.width, 2 * dy_px / frame.height  # NDC is 2 wide: 2/W a pixel
    spec = ProgramSpec(shading="phong")
    plain = renderer.render_frame(loaded, frame, spec)
    shifted = renderer.render_frame(loaded, replace(frame, projection=move @ frame.projection), spec)
    return plain, shifted


def test_by_hand():
    a = np.zeros((3, 4, 4))
    a[..., 3] = 1.0
    a[:, :2, 0] = 1.0  # a vertical edge between columns 1 and 2
    b = np.roll(a, 1, axis=1)
    b[:, 0] = a[:, 0]  # the edge moved one pixel right
    excess, mismatch = position_excess(b, a, 1)
    assert not mismatch.any() and excess.max() == 0.0  # within one pixel of a pixel of the same value
    excess, _ = position_excess(b, a, 0)
    assert excess.max() == 1.0  # in place, the moved column differs by the whole step
    c = a.copy()
    c[1, 1, 0] = 1.2  # brighter than anything near it: its excess is what lies outside the range
    excess, _ = position_excess(c, a, 1)
    assert excess[1, 1] == pytest.approx(0.2)
    d = a.copy()
    d[0, 0, 3] = 0.0  # a hole no neighbour of the other image has
    _, mismatch = position_excess(d, a, 1)
    assert mismatch[0, 0] and mismatch.sum() == 1


def test_a_sub_pixel_shift_passes_and_a_1pct_change_still_fails(renderer):
    plain, shifted = _shifted(renderer, 0.4)
    # max_abs and the over share loosened, as for another GPU; mean_abs and the threshold as they are.
    loose = bl.Tolerances(max_abs=1e-2, max_over_fraction=5e-3)
    strict_in_place = bl.evaluate(shifted, plain, loose)
    assert not strict_in_place.passed  # in place, the shift fails every gate it can
    assert strict_in_place.metrics["over_fraction"] > 0.2
    deviated = replace(loose, position_deviation=1)
    shifted_out = bl.evaluate(shifted, plain, deviated)
    m = shifted_out.metrics
    covered = int(np.count_nonzero(plain[..., 3] > 0))
    over = round(m["over_fraction_within_deviation"] * covered)
    assert shifted_out.passed, shifted_out.reasons
    assert over < 20 and m["max_abs_within_deviation"] < 1e-2, m  # measured: 12 pixels, 9.7e-3
    brighter = plain.copy()
    brighter[..., :3] *= 1.01
    changed = bl.evaluate(brighter, plain, deviated)
    assert not changed.passed
    assert changed.metrics["over_fraction_within_deviation"] * covered > 300  # measured: 604 (and mean 2.8e-4)
    assert any("within 1 px" in r for r in changed.reasons)


def test_the_gate_is_a_cases_key_from_0_to_8(tmp_path, capsys):
    cases = tmp_path / "cases.toml"
    for value, ok in (("1", True), ("8", True), ("9", False), ("1.5", False), ("-1", False)):
        cases.write_text(f'[[cases]]\nname = "t"\nmodel = "{MODELS / "cube.obj"}"\nsize = "16x16"\n'
                         f"position_deviation = {value}\n")
        code = main(["regress", str(cases)])
        err = capsys.readouterr().err
        if ok:
            assert code == 1 and err == ""  # no baseline yet: fails, but the key is taken
        else:
            assert code == 2 and "position_deviation: expected" in err, err


def test_a_flip_gate_without_flip_stops_in_one_line(monkeypatch):
    monkeypatch.setattr(bl, "flip_available", lambda: False)
    image = np.zeros((4, 4, 4), dtype=np.float32)
    with pytest.raises(PhongpackError, match="the FLIP gate needs the flip-evaluator package"):
        bl.evaluate(image, image, bl.Tolerances(flip=0.1))
