"""`phongpack compare`: grid geometry, tiles equal to `render`, labels, pyrender, turntable, HTML, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from phongpack.cli import main
from phongpack.verify.compare import CAPTION_H, LABEL_H, LABEL_W, TILE_BG
from phongpack.verify.metrics import DIFF_LOW, DIFF_TOP, heatmap_rgb

from phongpack.resources import DEMO_MODELS

from conftest import GLSL, MODELS
from mutants import make_mutant
from phongpack.model.variants import VARIANTS

TWO = [str(MODELS / "sphere_low.obj"), str(MODELS / "torus.obj")]


def grid(tmp_path, *extra, models=TWO, name="g.png"):
    out = tmp_path / name
    code = main(["compare", *models, "--tile", "40x32", "-o", str(out), *extra])
    return code, out


def test_grid_size_and_tiles_equal_render(tmp_path, capsys):
    code, out = grid(tmp_path)
    assert code == 0
    picture = np.asarray(Image.open(out).convert("RGB"))
    assert picture.shape == (LABEL_H + 2 * 32 + CAPTION_H, LABEL_W + len(VARIANTS) * 40, 3)
    for r, model in enumerate(TWO):
        for c, variant in enumerate(VARIANTS):  # every variant by default, lit and environment
            png = tmp_path / f"{r}{c}.png"
            code = main(["render", model, "--shading", variant, "--size", "40x32", "-o", str(png)])
            assert code == 0
            expected = np.asarray(Image.open(png))[..., :3]
            tile = picture[LABEL_H + r * 32:LABEL_H + (r + 1) * 32, LABEL_W + c * 40:LABEL_W + (c + 1) * 40]
            np.testing.assert_array_equal(tile, expected)
    capsys.readouterr()


def test_all_columns_and_labels(tmp_path, capsys):
    code, out = grid(tmp_path, "--oracle", "--diff", "--pyrender")
    assert code == 0
    picture = np.asarray(Image.open(out).convert("RGB")).astype(int)
    n = len(VARIANTS)
    columns = n + n + n + 1
    assert picture.shape[1] == LABEL_W + columns * 40
    # Every column header and row label holds drawn text (pixels unlike the background).
    for c in range(columns):
        header = picture[:LABEL_H, LABEL_W + c * 40 + 2:LABEL_W + (c + 1) * 40]
        assert (np.abs(header - TILE_BG).sum(axis=-1) > 100).any(), c
    for r in range(2):
        label = picture[LABEL_H + r * 32:LABEL_H + (r + 1) * 32, :LABEL_W]
        assert (np.abs(label - TILE_BG).sum(axis=-1) > 100).any(), r
    # The pyrender column is not empty, and the oracle tiles match the GPU tiles within 1/255.
    # The diff tiles show the error check's gates judge, after its allowances: every variant
    # passes check here, so no pixel's colour reaches that of the max-abs gate, 4e-4 (red rises
    # with the error on the ramp).
    patch = np.zeros((1, 1, 4))
    patch[..., 3] = 1.0
    limit = int(heatmap_rgb(patch + [4e-4, 0, 0, 0], patch, DIFF_LOW, DIFF_TOP)[0, 0, 0])
    for r in range(2):
        row = picture[LABEL_H + r * 32:LABEL_H + (r + 1) * 32]
        tile = lambda c: row[:, LABEL_W + c * 40:LABEL_W + (c + 1) * 40]  # noqa: E731
        assert (tile(3 * n).max(axis=-1) > 40).mean() > 0.1
        for v in range(n):
            assert np.abs(tile(v) - tile(n + v)).max() <= 1
            assert tile(2 * n + v)[..., 0].max() < limit, list(VARIANTS)[v]
    assert f"2 models x {3 * n + 1} columns" in capsys.readouterr().out


def test_default_models_and_skipped_files(tmp_path, capsys):
    out = tmp_path / "d.png"
    got = main(["compare", "--tile", "16x16", "-o", str(out)])
    assert got == 0
    assert "skipping" not in capsys.readouterr().err  # the bundled folder's generator script goes unmentioned
    assert np.asarray(Image.open(out)).shape[0] == LABEL_H + len(DEMO_MODELS) * 16 + CAPTION_H
    out2 = tmp_path / "g.png"
    # A shell glob (models/*) brings the script and material files too: they are skipped with a note.
    others = [MODELS / "make_models.py", MODELS / "checker.mtl", MODELS / "checker map.png"]
    demo = [MODELS / name for name in DEMO_MODELS]
    code = main(["compare", *[str(p) for p in [*demo, *others]], "--tile", "16x16", "-o", str(out2)])
    assert code == 0
    err = capsys.readouterr().err
    assert all(f"{p.name}: not a mesh file" in err for p in others)
    assert np.asarray(Image.open(out2)).shape == np.asarray(Image.open(out)).shape


def test_turntable_and_html(tmp_path, capsys):
    code, out = grid(tmp_path, "--turntable", "4", "--html", str(tmp_path / "g.html"), models=TWO[:1])
    assert code == 0
    gif = tmp_path / "g.turntable.gif"
    with Image.open(gif) as anim:
        assert anim.n_frames == 4
        frames = []
        for k in range(4):
            anim.seek(k)
            frames.append(np.asarray(anim.convert("RGB")).astype(int))
    assert np.abs(frames[0] - frames[1]).sum() > 0  # the model turned
    page = (tmp_path / "g.html").read_text()
    assert '<img src="g.png"' in page
    # The grid at its own size in a scrolling box: never shrunk until its labels cannot be read.
    assert '<div class="grid"><img src="g.png"' in page and ".grid{overflow:auto" in page
    assert "img{max-width:100%}" not in page and ".grid img{display:block;max-width:none}" in page
    assert page.count("<tr>") == 1 + len(VARIANTS)  # header + one row per tile
    assert "max_abs" in page and "e-0" in page
    # Each row: its draw's time, then its variant's check time (the page checks every variant).
    import re

    times = re.findall(r"<td>([0-9.]+)</td><td>([0-9.]+|—)</td></tr>", page)
    assert len(times) == len(VARIANTS) and all(check != "—" and float(check) > 0 for _, check in times)


@pytest.mark.parametrize("args,message", [
    (["--shading", "toon"], "--shading: expected all or a comma-separated list"),
    (["--tile", "0x10"], "expected WxH with positive integers"),
    (["--tile", "9000x9000"], "above the limit of 16384; use a smaller --tile"),
    (["--tile", "20000x16"], "--tile: expected at most 16384x16384; got 20000x16"),
    (["--turntable", "1"], "--turntable: expected at least 2 views"),
])
def test_bad_options(tmp_path, capsys, args, message):
    out = tmp_path / "g.png"
    try:
        code = main(["compare", *TWO, "-o", str(out), *args])
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and message in err and err.strip().count("\n") == 0
    assert not out.exists()


def test_bad_models_leave_no_picture(tmp_path, capsys):
    bad = tmp_path / "broken.ply"
    bad.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n")
    for models, message in (([str(tmp_path / "nope.obj")], "nope.obj: model file not found"),
                            ([TWO[0], str(bad)], "broken.ply"),
                            ([str(tmp_path / "README.md")], "no models to draw")):
        (tmp_path / "README.md").write_text("not a mesh")
        out = tmp_path / "g.png"
        code = main(["compare", *models, "-o", str(out)])
        assert code == 2
        err = capsys.readouterr().err
        assert message in err and err.strip().splitlines()[-1].startswith("phongpack: error:")
        assert not out.exists()


@pytest.mark.parametrize("name,message", [("g.xyz", "unknown output extension '.xyz'"),
                                          ("missing/g.png", "does not exist")])
def test_bad_output(tmp_path, capsys, name, message):
    code = main(["compare", *TWO, "-o", str(tmp_path / name)])
    assert code == 2
    assert message in capsys.readouterr().err


def test_other_pillow_formats_and_no_overwrite(tmp_path, capsys):
    code, out = grid(tmp_path, name="g.webp")
    assert code == 0 and Image.open(out).format == "WEBP"
    before = out.read_bytes()
    code = main(["compare", *TWO, "--tile", "8x8", "-o", str(out)])
    assert code == 2
    assert "already exists; pass --overwrite" in capsys.readouterr().err
    assert out.read_bytes() == before


def _diff_page(tmp_path, name, *extra):
    """compare checker.obj (an MTL map: llvmpipe's sRGB decode is off by up to 1.2e-3) with its
    diff column and page; returns (diff tile (H, W, 3) int, page text)."""
    out, page = tmp_path / f"{name}.png", tmp_path / f"{name}.html"
    assert main(["compare", str(MODELS / "checker.obj"), "--shading", "phong", "--diff", "--tile", "128x96",
                 "-o", str(out), "--html", str(page), *extra]) == 0
    picture = np.asarray(Image.open(out).convert("RGB")).astype(int)
    return picture[LABEL_H:LABEL_H + 96, LABEL_W + 128:LABEL_W + 256], page.read_text()


def test_diff_tiles_judge_as_check_does(tmp_path, capsys):
    """A model check passes never looks failed: its diff tile shows the error check's gates judge
    (after the decode and lookup allowance: no pixel near tol's colour), marked pass, and the page
    gives check's verdict in words; a planted bug is marked FAIL, on the tile and the page."""
    patch = np.zeros((1, 1, 4))
    patch[..., 3] = 1.0
    at_tol = int(heatmap_rgb(patch + [1e-3, 0, 0, 0], patch)[0, 0, 0])
    at_gate = int(heatmap_rgb(patch + [4e-4, 0, 0, 0], patch)[0, 0, 0])  # check's max-abs gate here
    tile, page = _diff_page(tmp_path, "good")
    body = tile[20:]  # below the verdict's label
    assert body[..., 0].max() < at_tol
    assert main(["check", str(MODELS / "checker.obj"), "--shading", "phong", "--size", "128x96"]) == 0
    checked = capsys.readouterr().out
    assert 'class="pass">pass<' in page and "decode and lookup allowance" in page and "decode and lookup allowance" in checked
    label = tile[2:18, 2:40]
    assert ((label[..., 1] > 150) & (label[..., 0] < 150)).any()  # green "pass"
    # The plain error (the page's max_abs) is over tol: the allowance is what the tile shows apart.
    plain = float(page.split('class="pass">pass</td><td>')[1].split("<")[0])
    assert plain > 1e-3
    glsl = make_mutant(GLSL, tmp_path / "glsl", "output-scaled-1.003")
    tile, page = _diff_page(tmp_path, "bad", "--glsl-dir", str(glsl))
    assert 'class="fail">FAIL<' in page and "over the" in page
    assert tile[20:][..., 0].max() > at_gate
    label = tile[2:18, 2:40]
    assert ((label[..., 0] > 200) & (label[..., 1] < 120)).any()  # red "FAIL"
    capsys.readouterr()


def test_check_columns_refuse_a_tile_the_memory_cannot_hold(tmp_path, capsys, monkeypatch):
    """The oracle and diff tiles are check's judgement and hold its memory: a tile size the machine
    cannot hold is one line naming --tile, as check's --size is, before anything is drawn."""
    from phongpack.verify import check

    monkeypatch.setattr(check, "free_memory", lambda: 1 << 20)  # 1 MiB free
    out = tmp_path / "g.png"
    assert main(["compare", *TWO, "--diff", "--tile", "64x64", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--tile 64x64: a check of that size holds about" in err and not out.exists()
    assert main(["compare", *TWO, "--tile", "64x64", "-o", str(out)]) == 0  # the GPU tiles alone need no oracle
    capsys.readouterr()
