"""The HTML regression report: files, per-case thresholds, units, and the page in a real browser
(Debian's chromium driven by Playwright): images load, the worst pixel is ringed, the toggles
work, a three-pixel failure can be found, and the counts match the run."""

from __future__ import annotations

import io
import json
import re
import shutil
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from phongpack.cli import main
from phongpack.imageio import to_rgba8
from phongpack.verify import baselines as bl
from phongpack.verify.metrics import DIFF_LOW, DIFF_TOP, heatmap_rgb, over_mask, worst_pixel
from phongpack.verify.regress import format_rows
from phongpack.verify.report import OVER_RGB, Entry, display_scale, percent, write_report

from conftest import GLSL, MODELS
from mutants import make_mutant
from test_regress import CASES

H, W = 32, 40
CHANGED = [(10, 12), (20, 30), (15, 7)]  # (y, x): the three pixels of the small failure
STEP = 5e-3  # what they change by: over the default threshold (1e-3), under a 1e-2 one


def pair() -> tuple[np.ndarray, np.ndarray]:
    """(baseline, new) (H, W, 4) float32: a covered rectangle of random colours on empty
    background, and the same with CHANGED raised by STEP in green."""
    rng = np.random.default_rng(7)
    base = np.zeros((H, W, 4), np.float32)
    base[4:28, 5:35, :3] = rng.uniform(0.1, 0.8, (24, 30, 3))
    base[4:28, 5:35, 3] = 1
    new = base.copy()
    for y, x in CHANGED:
        new[y, x, 1] += STEP
    return base, new


def entry(name: str, base, new, tol: bl.Tolerances = bl.Tolerances()) -> Entry:
    """An Entry as regress builds it."""
    out = bl.evaluate(new, base, tol) if base is not None else bl.Outcome(passed=False, reasons=["no baseline"])
    return Entry(name=name, passed=out.passed, reasons=out.reasons, metrics=out.metrics, baseline=base, image=new,
                 model="torus.obj", program="phong", lights=3, size=(W, H), tolerances=asdict(tol),
                 threshold=tol.threshold)


def expected_worst(base: np.ndarray, new: np.ndarray) -> tuple[int, int]:
    """(x, y) of the largest max-channel |difference| over pixels both cover, computed here."""
    both = (base[..., 3] > 0.5) & (new[..., 3] > 0.5)
    err = np.where(both, np.abs(new[..., :3].astype(np.float64) - base[..., :3]).max(axis=-1), 0.0)
    y, x = np.unravel_index(np.argmax(err), err.shape)
    return int(x), int(y)


def changed_mask() -> np.ndarray:
    mask = np.zeros((H, W), bool)
    for y, x in CHANGED:
        mask[y, x] = True
    return mask


def png(path: Path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGBA"))


# --- helpers and files, no browser ---------------------------------------------------------------

def test_worst_pixel_and_over_mask():
    base, new = pair()
    assert worst_pixel(base, base) is None
    x, y, err = worst_pixel(new, base)
    assert (y, x) in CHANGED and (x, y) == expected_worst(base, new) and err == pytest.approx(STEP, rel=1e-4)
    # A pixel covered by one image only is counted apart (coverage), never the "worst".
    new[0, 0] = (1, 1, 1, 1)
    assert worst_pixel(new, base)[:2] == (x, y)
    nan = new.copy()
    nan[30 - 4, 20, 2] = np.nan  # covered by both: a NaN is the worst there is
    assert worst_pixel(nan, base) == (20, 26, np.inf)
    assert np.array_equal(over_mask(new, base, 1e-3), changed_mask())
    assert not over_mask(new, base, 1e-2).any()


def test_display_scale_and_percent():
    assert display_scale(32, 40) == 10 and display_scale(1000, 10) == 1 and display_scale(384, 2) == 1
    assert min(display_scale(h, w) * max(h, w) for h, w in [(1, 1), (7, 5), (32, 40), (383, 200)]) >= 384
    assert percent(0.338) == "33.8%" and percent(3 / 720) == "0.417%" and percent(1e-3) == "0.1%"


def test_files_and_each_cases_own_threshold(tmp_path):
    base, new = pair()
    loose = bl.Tolerances(threshold=1e-2, max_abs=1e-2, max_over_fraction=1)
    entries = [entry("tiny", base, new), entry("loose", base, new, loose), entry("nobase", None, new)]
    assert [e.passed for e in entries] == [False, True, False]
    write_report(tmp_path, entries)
    img = tmp_path / "img"
    assert sorted(p.name for p in img.iterdir()) == sorted(
        [f"{n}.{k}.png" for n in ("tiny", "loose") for k in ("baseline", "new", "baseline.srgb", "new.srgb", "diff", "amplified")]
        + ["tiny.over.png", "nobase.new.png", "nobase.new.srgb.png"])
    over = png(img / "tiny.over.png")
    assert np.array_equal(over[..., 3] > 0, changed_mask())
    assert (over[changed_mask()][:, :3] == OVER_RGB).all()
    # Every heatmap is on the one fixed scale (whatever the case's threshold), one pixel per image pixel.
    for name in ("tiny", "loose"):
        diff = png(img / f"{name}.diff.png")[..., :3]
        assert diff.shape == (H, W, 3)
        assert np.array_equal(diff, heatmap_rgb(new, base, DIFF_LOW, DIFF_TOP))
    assert np.array_equal(png(img / "tiny.diff.png"), png(img / "loose.diff.png"))
    assert np.array_equal(png(img / "tiny.new.srgb.png"), to_rgba8(new, srgb=True))
    assert np.array_equal(png(img / "tiny.new.png"), to_rgba8(new))


def test_shares_are_percent_everywhere(tmp_path):
    base, _ = pair()
    new = base.copy()
    new[4:28, 5:15, 0] += 0.1  # 240 of the 720 covered pixels: a third
    e = entry("third", base, new)
    share = e.metrics["over_fraction"]
    assert share == pytest.approx(1 / 3)
    rows = format_rows([e], [bl.Outcome(passed=e.passed, reasons=e.reasons, metrics=e.metrics)])
    assert "33.3%" in rows and f"{share:.3g}" not in rows
    page = (write_report(tmp_path, [e])).read_text()
    over_row = re.search(r'<tr class="bad" data-metric="over_fraction">.*?</tr>', page).group(0)
    assert "33.3% (240 px)" in over_row and ">0.1%<" in over_row
    assert f"{share:.3g}" not in page


def test_a_row_prints_what_its_gates_judged_and_names_them(tmp_path):
    """A case compared within a position deviation passes on the values within it: the row and
    the report show those (the plain difference of a shifted edge, far over max_abs, only as
    "in place"), and a passing row names the gates it passed."""
    base = np.zeros((H, W, 4), np.float32)
    base[..., 3] = 1
    base[:, 20:, :3] = 0.8  # a vertical edge
    new = np.roll(base, 1, axis=1)  # moved one pixel right, as another rasteriser may put it
    new[:, 0] = base[:, 0]
    tol = bl.Tolerances(position_deviation=1)
    e = entry("shifted", base, new, tol)
    assert e.passed and e.metrics["max_abs"] == pytest.approx(0.8)
    e.error = bl.evaluate(new, base, tol).error  # as regress builds it: the pictures show what was judged
    rows = format_rows([e], [bl.Outcome(passed=True, reasons=[], metrics=e.metrics, gates=tol)])
    row = rows.splitlines()[1].split()
    assert row[:5] == ["shifted", "pass", "0.00e+00", "0.00e+00", "0%"]
    assert "gates: max_abs 0.002, mean_abs 0.0002, 0.1% over 0.001, coverage 0 px, within 1 px" in rows
    page = write_report(tmp_path, [e]).read_text()
    gated = re.search(r'<tr class="(\w*)" data-metric="max_abs"><td>([^<]*)</td><td class="v">([^<]*)<', page)
    assert gated.groups() == ("", "max |diff| within 1 px", "0")
    plain = re.search(r'data-metric="plain_max_abs"><td>([^<]*)</td><td class="v">([^<]*)<', page)
    assert plain.groups() == ("max |diff|, in place", "0.8")
    assert "gates: max_abs 0.002" in page and 'class="bad"' not in page
    # The pictures agree with the row: no pixel over the threshold, no worst pixel to ring, a
    # black heatmap (the excess within 1 px is 0), while the plain difference is 0.8 at the edge.
    assert not (tmp_path / "img" / "shifted.over.png").exists() and 'class="marker"' not in page
    assert (png(tmp_path / "img" / "shifted.diff.png")[..., :3] == 0).all()


# --- in a browser --------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium") or "/usr/bin/chromium"
    assert Path(chromium).is_file() is True, "make test installs Debian's chromium"
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium, args=[
            "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
            "--no-first-run", "--force-color-profile=srgb"])  # screenshots compare pixel values: no colour management
        try:
            yield b
        finally:
            b.close()


WINDOW = 1280  # px: the report fits a window this wide (a laptop's), with no sideways scrolling


def open_report(browser, index: Path, width: int = WINDOW):
    page = browser.new_page(viewport={"width": width, "height": 900})
    page.goto(index.as_uri())
    images = page.eval_on_selector_all("img", "els => els.map(e => [e.complete, e.naturalWidth, e.src])")
    assert images and all(done and width > 0 for done, width, _ in images), images
    return page


def assert_fits(page, width: int = WINDOW) -> None:
    """Nothing on the page reaches past the window's right edge: the page does not scroll sideways,
    and every visible picture and cell lies within it."""
    assert page.evaluate("() => document.documentElement.scrollWidth") <= width
    # A picture wider than the window scrolls inside its cell: what shows of it ends with the cell.
    right = page.eval_on_selector_all(
        "tr[data-case] > td, tr[data-case] img:not(.new):not(.over)",
        "els => els.filter(e => e.offsetParent !== null).map(e => Math.min(e.getBoundingClientRect().right, "
        "e.closest('td').getBoundingClientRect().right))")
    assert right and max(right) <= width, max(right)


def samples(page, locator, k: int) -> np.ndarray:
    """(H, W, 3) uint8: the on-screen colour at each image pixel's centre, from a screenshot of
    the page (the picture may sit at a fractional position)."""
    locator.scroll_into_view_if_needed()
    box = locator.bounding_box()
    assert (box["width"], box["height"]) == (W * k, H * k)
    x0, y0 = int(box["x"]), int(box["y"])
    clip = {"x": x0, "y": y0, "width": W * k + 2, "height": H * k + 2}
    shot = np.asarray(Image.open(io.BytesIO(page.screenshot(clip=clip))).convert("RGB"))
    centres = [shot[np.floor(box["y"] - y0 + (np.arange(H) + fy) * k).astype(int)]
               [:, np.floor(box["x"] - x0 + (np.arange(W) + fx) * k).astype(int)]
               for fy, fx in ((0.5, 0.5), (0.2, 0.2), (0.8, 0.8), (0.2, 0.8))]
    # Scaled up without smoothing: every screen pixel of an image pixel's square has its colour.
    assert all(np.array_equal(centres[0], c) for c in centres[1:])
    return centres[0]


def test_a_three_pixel_failure_is_findable(browser, tmp_path):
    base, new = pair()
    loose = bl.Tolerances(threshold=1e-2, max_abs=1e-2, max_over_fraction=1)
    entries = [entry("tiny", base, new), entry("loose", base, new, loose), entry("same", base, base.copy()),
               entry("nobase", None, new)]
    page = open_report(browser, write_report(tmp_path, entries))
    try:
        assert_fits(page)
        assert page.inner_text("#passed") == "2" and page.inner_text("#failed") == "2"
        rows = page.eval_on_selector_all("tr[data-case]", "els => els.map(e => [e.dataset.case, e.className])")
        assert rows == [["nobase", "fail"], ["tiny", "fail"], ["loose", "pass"], ["same", "pass"]]
        tiny = page.locator("tr[data-case='tiny']")
        assert tiny.locator("[data-fact]").all_inner_texts() == ["model: torus.obj", "program: phong", "lights: 3",
                                                                  "size: 40x32"]
        # The ring: at the worst pixel on all three pictures, in its data and on screen.
        wx, wy = expected_worst(base, new)
        k = display_scale(H, W)
        pics = {"baseline": "img.old", "new": "img.main", "diff": "img.diff"}
        for kind, img_sel in pics.items():
            pic = tiny.locator(f".pic[data-kind='{kind}']")
            marker = pic.locator(".marker")
            assert (int(marker.get_attribute("data-x")), int(marker.get_attribute("data-y"))) == (wx, wy)
            box, mbox = pic.locator(img_sel).bounding_box(), marker.bounding_box()
            natural = pic.locator(img_sel).evaluate("e => e.naturalWidth")
            scale = box["width"] / natural
            assert scale == k and box["width"] >= 384
            cx, cy = mbox["x"] + mbox["width"] / 2 - box["x"], mbox["y"] + mbox["height"] / 2 - box["y"]
            assert (int(cx // scale), int(cy // scale)) == (wx, wy)
        assert page.locator("tr[data-case='same'] .marker").count() == 0  # identical: nothing to ring
        assert page.locator("tr[data-case='loose'] img.over").count() == 0  # under its own threshold
        # Pixel sampling below is of the pictures themselves: the rings are hidden for it.
        page.add_style_tag(content=".marker{display:none}")
        # Over-threshold overlay: hidden, then exactly the three pixels, on every picture.
        overlays = tiny.locator("img.over")
        assert overlays.count() == 3 and not any(overlays.nth(i).is_visible() for i in range(3))
        before = {kind: samples(page, tiny.locator(f".pic[data-kind='{kind}']"), k) for kind in pics}
        assert not any((s == OVER_RGB).all(axis=-1).any() for s in before.values())
        page.check("#toggle-over")
        assert all(overlays.nth(i).is_visible() for i in range(3))
        for kind in pics:
            shown = samples(page, tiny.locator(f".pic[data-kind='{kind}']"), k)
            assert np.array_equal((shown == OVER_RGB).all(axis=-1), changed_mask()), kind
        page.uncheck("#toggle-over")
        assert not overlays.nth(0).is_visible()
        # sRGB preview: sources switch, and the pixels on screen are the sRGB encoding.
        covered = new[..., 3] > 0.5
        img = tiny.locator(".pic[data-kind='new'] img.main")
        assert img.get_attribute("src").endswith("tiny.new.png")
        linear = before["new"]
        assert np.abs(linear[covered].astype(int) - to_rgba8(new)[..., :3][covered]).max() <= 1
        page.check("#toggle-srgb")
        page.wait_for_function("() => [...document.images].every(e => e.complete && e.naturalWidth > 0)")
        assert img.get_attribute("src").endswith("tiny.new.srgb.png") and "srgb" in page.eval_on_selector(
            "body", "b => b.className")
        assert page.locator("img[src$='.srgb.png']").count() == 3 * 3 + 1  # 3 cases: the swap's two and the new; nobase: the new
        srgb = samples(page, tiny.locator(".pic[data-kind='new']"), k)
        assert np.abs(srgb[covered].astype(int) - to_rgba8(new, srgb=True)[..., :3][covered]).max() <= 1
        assert np.abs(srgb[covered].astype(int) - linear[covered]).mean() > 20
        page.uncheck("#toggle-srgb")
        assert img.get_attribute("src").endswith("tiny.new.png")
    finally:
        page.close()


@pytest.fixture
def project(tmp_path):
    (tmp_path / "scene.toml").write_text("[material]\nemission = [0.05, 0.02, 0.0]\n")
    (tmp_path / "cases.toml").write_text(CASES)
    return tmp_path


def test_regress_report_in_a_browser(project, capsys, browser, renderer):
    from phongpack.model.scene import Scene

    cases = ["regress", str(project / "cases.toml")]
    assert main(cases + ["--update"]) == 0
    glsl = make_mutant(GLSL, project / "glsl", "blinn-h-not-normalised")
    report = project / "report"
    capsys.readouterr()
    code = main(cases + ["--glsl-dir", str(glsl), "--report", str(report)])
    assert code == 1
    out = capsys.readouterr().out
    passed, failed = map(int, re.search(r"(\d+) passed, (\d+) failed", out).groups())
    table = [line for line in out.splitlines() if re.match(r"\S+\s+(pass|FAIL)\s", line)]
    page = open_report(browser, report / "index.html")
    try:
        assert_fits(page)
        assert (page.inner_text("#passed"), page.inner_text("#failed")) == (str(passed), str(failed)) == ("1", "2")
        rows = page.eval_on_selector_all("tr[data-case]", "els => els.map(e => [e.dataset.case, e.className])")
        assert len(rows) == len(table) == 3
        assert [c for _, c in rows] == ["fail", "fail", "pass"]  # failures first
        lights = len(renderer.resolve(MODELS / "torus.obj", Scene().with_size(40, 32))[1].lights)
        facts = page.locator("tr[data-case='torus-phong'] [data-fact]").all_inner_texts()
        assert facts == ["model: torus.obj", "program: phong", f"lights: {lights}", "size: 40x32"]
        limit = page.locator("tr[data-case='cube-gouraud'] tr[data-metric='max_abs'] td").all_inner_texts()
        assert limit[2] == "0.01"  # the case's own tolerance, from the cases file
        # The ring of a failed case carries the largest difference, the max_abs the run measured.
        sphere = page.locator("tr[data-case='sphere-blinn']")
        err = float(sphere.locator(".pic[data-kind='diff'] .marker").get_attribute("data-err"))
        shown = sphere.locator("tr[data-metric='max_abs'] td").all_inner_texts()[1]
        assert f"{err:.3g}" == shown and err > 2e-3
        swap = sphere.locator(".swap")
        assert swap.locator("img.old").is_visible() and not swap.locator("img.new").is_visible()
        swap.click()
        assert swap.locator("img.new").is_visible() and not swap.locator("img.old").is_visible()
    finally:
        page.close()


def test_regress_report_names_program_files(tmp_path, capsys):
    dist = GLSL / "dist" / "330"
    (tmp_path / "cases.toml").write_text(f'''[[cases]]
name = "files"
model = "{MODELS / 'cube.obj'}"
vertex = "{dist / 'phong.vert'}"
fragment = "{dist / 'phong.frag'}"
size = [24, 16]
threshold = 5e-3
''')
    cases = ["regress", str(tmp_path / "cases.toml")]
    assert main(cases + ["--update"]) == 0
    code = main(cases + ["--report", str(tmp_path / "r")])
    assert code == 0
    page = (tmp_path / "r" / "index.html").read_text()
    assert '<span data-fact="program">program: phong.vert + phong.frag</span>' in page
    assert '<span data-fact="size">size: 24x16</span>' in page and '<span data-fact="model">model: cube.obj</span>' in page
    assert '<tr data-metric="threshold"><td>threshold (a pixel is over above it)</td><td class="v"></td><td class="v">0.005</td>' in page


def test_every_diff_picture_has_one_fixed_scale():
    """check's diff.png and side_by_side.png (diff_heatmap), compare's tiles and the reports'
    heatmaps (heatmap_rgb) colour one error alike, whatever the image's largest error or the
    threshold marked: a picture's colours can be read against another's."""
    from phongpack.verify.metrics import diff_heatmap

    base, new = pair()
    for tol in (1e-3, 1e-2):
        top = np.asarray(diff_heatmap(new, base, tol))[:H, :W]
        assert np.array_equal(top, heatmap_rgb(new, base))
    covered = np.argwhere((new[..., 3] > 0.5) & (base[..., 3] > 0.5))
    y, x = covered[0]
    worse = new.copy()
    worse[y, x, :3] += 0.5  # one pixel's larger error must not rescale the others'
    a, b = heatmap_rgb(new, base), heatmap_rgb(worse, base)
    others = np.ones((H, W), bool)
    others[y, x] = False
    assert np.array_equal(a[others], b[others]) and not np.array_equal(a[y, x], b[y, x])
    # Black is no error; 1e-6 and below are black, 1 and above white.
    patch = np.zeros((1, 1, 4))
    patch[..., 3] = 1
    assert tuple(heatmap_rgb(patch + [DIFF_LOW, 0, 0, 0], patch)[0, 0]) == (0, 0, 0)
    assert tuple(heatmap_rgb(patch + [DIFF_TOP, 0, 0, 0], patch)[0, 0]) == (255, 255, 255)


def test_an_encoded_case_is_not_encoded_again_by_the_preview(tmp_path, capsys, renderer):
    """A case whose program encodes sRGB (the scene's [output] encoding = "srgb") shows its images
    as written under the sRGB preview too (encoding them again would show them washed out); a
    linear case beside it keeps its sRGB twins."""
    (tmp_path / "srgb.toml").write_text('[output]\nencoding = "srgb"\n')
    (tmp_path / "cases.toml").write_text(f'''[defaults]
size = "40x32"

[[cases]]
name = "encoded"
model = "{MODELS / 'torus.obj'}"
shading = "phong"
scene = "srgb.toml"

[[cases]]
name = "linear"
model = "{MODELS / 'torus.obj'}"
shading = "phong"
''')
    cases = ["regress", str(tmp_path / "cases.toml")]
    assert main(cases + ["--update=missing"]) == 0
    report = tmp_path / "report"
    (tmp_path / "baselines" / "encoded.npz").unlink()  # a missing case: its row shows the new image
    assert main(cases + ["--report", str(report)]) == 1
    capsys.readouterr()
    names = {p.name for p in (report / "img").iterdir()}
    assert "encoded.new.png" in names and "encoded.new.srgb.png" not in names
    assert {"linear.new.srgb.png", "linear.baseline.srgb.png"} <= names
    page = (report / "index.html").read_text()
    assert 'src="img/encoded.new.png" data-linear="img/encoded.new.png" data-srgb="img/encoded.new.png"' in page
    assert 'data-srgb="img/linear.new.srgb.png"' in page
    assert "the program's output stage encodes sRGB" in page
    doc = json.loads((report / "report.json").read_text())
    assert {e["name"]: e["encoded"] for e in doc["entries"]} == {"encoded": True, "linear": False}


def test_the_page_fits_1280_with_long_names_and_wide_pictures(browser, tmp_path):
    """A name of 128 letters wraps; a picture wider than the window scrolls in its own box; a
    passing case shows its verdict, gates and metrics, its pictures behind a page-wide switch."""
    rng = np.random.default_rng(3)
    wide = np.zeros((40, 1600, 4), np.float32)
    wide[..., :3] = rng.uniform(0.1, 0.8, (40, 1600, 3))
    wide[..., 3] = 1
    changed = wide.copy()
    changed[10:20, 100:200, 0] += 0.1
    base, new = pair()
    entries = [entry("x" * 128, wide, changed), entry("same", base, base.copy())]
    page = open_report(browser, write_report(tmp_path, entries))
    try:
        assert_fits(page)
        long_row = page.locator("tr[data-case='" + "x" * 128 + "']")
        box = long_row.locator(".pic[data-kind='new']").bounding_box()
        assert box["width"] == 1600  # shown at its own size, scrolled, not shrunk
        cell = long_row.locator("td.picture").nth(1)
        assert cell.evaluate("e => e.scrollWidth > e.clientWidth && getComputedStyle(e).overflowX === 'auto'")
        same = page.locator("tr[data-case='same']")
        assert not same.locator(".pic[data-kind='new']").is_visible()
        assert "gates: max_abs 0.002" in same.inner_text() and same.locator("table.m").is_visible()
        page.check("#toggle-passing")
        assert same.locator(".pic[data-kind='new']").is_visible()
        assert_fits(page)
    finally:
        page.close()


def test_compare_page_at_1280(browser, tmp_path, capsys):
    """compare --html in a 1280 px window: the grid at its own size (labels readable), scrolled in
    its box; the page itself, table included, does not scroll sideways."""
    out, page_path = tmp_path / "g.png", tmp_path / "g.html"
    assert main(["compare", str(MODELS / "torus.obj"), str(MODELS / "sphere_low.obj"), "--diff", "--tile",
                 "200x150", "-o", str(out), "--html", str(page_path)]) == 0
    capsys.readouterr()
    page = browser.new_page(viewport={"width": WINDOW, "height": 900})
    try:
        page.goto(page_path.as_uri())
        grid = page.locator(".grid img")
        natural = grid.evaluate("e => [e.naturalWidth, e.getBoundingClientRect().width]")
        assert natural[0] > WINDOW and natural[1] == natural[0]  # not shrunk
        assert page.locator(".grid").evaluate("e => e.scrollWidth > e.clientWidth")
        assert page.evaluate("() => document.documentElement.scrollWidth") <= WINDOW
    finally:
        page.close()
