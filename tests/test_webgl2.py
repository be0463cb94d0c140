"""examples/webgl2 in headless Chromium (SwiftShader): the plain WebGL2 page and the three.js page
draw the 300 es dist files, and their float pixels are judged against the float64 oracle with
raycast visibility (CPU only, independent of the browser).

The gates are measured (examples/webgl2/judge.py; docs/shaders.md, "WebGL2 and three.js"); the
mutants below show that they catch transposed matrices, a wrong normal matrix, a wrong u_eye, a
wrong aspect and a 1% change of the diffuse term.
"""

from __future__ import annotations

import http.client
import json
import os
import shutil
import stat
import sys
import urllib.parse
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from phongpack import Material, Scene, load_mesh
from phongpack.model.frame import resolve_frame
from phongpack.model.variants import DEFAULT_MAX_LIGHTS

pytestmark = pytest.mark.slow  # Chromium renders each page

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "webgl2"
sys.path.insert(0, str(EXAMPLE))
import drive  # noqa: E402  (examples/webgl2/drive.py)
from export_scene import scene_json, turned, with_lights  # noqa: E402
from judge import MAX_COVERAGE_MISMATCH, MAX_INTERIOR, MAX_MEDIAN, VARIANTS, Case, judge, oracle_case  # noqa: E402

#: Not square, so a swapped aspect ratio shows.
WIDTH, HEIGHT = 96, 80
PAGES = ("index.html", "three.html")


@dataclass(frozen=True)
class Served:
    """A scene JSON's URL on the test server and the oracle's side of it."""

    url: str
    case: Case


@pytest.fixture(scope="module")
def scratch(tmp_path_factory) -> Path:
    """Served as /scratch/: the scene JSONs, and the mutated copies."""
    return tmp_path_factory.mktemp("webgl2")


@pytest.fixture(scope="module")
def site(scratch):
    """The repository root over HTTP on localhost; /scratch/ and /examples/mutant/ from scratch."""
    (scratch / "mutant").mkdir()
    with drive.serve(ROOT, {"/scratch/": scratch, "/examples/mutant/": scratch / "mutant"}) as base:
        yield base


@pytest.fixture(scope="module")
def browser():
    """Headless Chromium on SwiftShader; the only skip: no chromium (CI has it, .ci/system-deps)."""
    if drive.chromium_path() is None:
        pytest.skip("chromium is not installed (.ci/system-deps installs it)")
    with drive.chromium() as context:
        yield context


@pytest.fixture(scope="module")
def three_installed():
    """three.js from examples/webgl2/node_modules (`make webgl-deps`, which `make test` runs)."""
    if not (EXAMPLE / "node_modules" / "three" / "build" / "three.module.js").is_file():
        pytest.fail("examples/webgl2/node_modules/three is missing: run make webgl-deps")


@pytest.fixture(scope="module")
def case(scratch):
    """case(model, lights, shininess=64, turn=False, background=(0, 0, 0)): its scene JSON and
    oracle images, made once per module; ``turn`` puts the model under :func:`turned`."""
    made: dict = {}

    def get(model: str, lights: int, shininess: float = 64.0, turn: bool = False,
            background: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Served:
        key = (model, lights, shininess, turn, background)
        if key not in made:
            made[key] = make_case(scratch, model, lights, shininess, turn, background)
        return made[key]

    return get


def make_case(scratch: Path, model: str, lights: int, shininess: float, turn: bool,
              background: tuple[float, float, float]) -> Served:
    """The scene JSON (written into ``scratch``) and the oracle's side for ``model``."""
    loaded = load_mesh(ROOT / "models" / model)
    scene = Scene(width=WIDTH, height=HEIGHT, material=Material(shininess=shininess),
                  model_matrix=turned() if turn else np.eye(4), background=np.array(background))
    frame = with_lights(resolve_frame(loaded, scene, DEFAULT_MAX_LIGHTS), lights)
    bg = "" if not any(background) else "-bg" + "_".join(f"{v:g}" for v in background)
    name = f"{Path(model).stem}-{lights}-{shininess:g}{'-turned' if turn else ''}{bg}.json"
    (scratch / name).write_text(json.dumps(scene_json(loaded, frame)))
    return Served(url=f"/scratch/{name}", case=oracle_case(loaded, frame))


# --- the pages against the oracle -----------------------------------------------------------------

@pytest.mark.parametrize("lights", [1, 16])
@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("page", PAGES)
def test_page_matches_oracle(browser, site, case, three_installed, page, variant, lights):
    c = case("torus.obj", lights)
    out = drive.render_page(browser, f"{site}/examples/webgl2/{page}", c.url, variant)
    assert out.float is True and out.image.dtype == np.float32, "SwiftShader offers EXT_color_buffer_float"
    assert out.image.shape == (HEIGHT, WIDTH, 4)
    verdict = judge(out.image, c.case, variant)
    assert verdict.passed, f"{page} {variant} {lights} lights: {verdict}"
    # The image is not empty: the torus covers a good part of it, with alpha exactly 1 there.
    covered = out.image[..., 3] > 0.5
    assert 0.2 * WIDTH * HEIGHT < covered.sum() < 0.8 * WIDTH * HEIGHT
    assert set(np.unique(out.image[..., 3])) == {0.0, 1.0}


@pytest.fixture(scope="module")
def ubo_glsl(scratch) -> str:
    """/scratch/ubo-glsl/: the lit variants exported with --lights ubo for the page (300 es, MAX_LIGHTS 16)."""
    from phongpack.gl.export import ExportSpec, write_export

    for variant in VARIANTS:
        write_export(ExportSpec(variant, "gles", max_lights=DEFAULT_MAX_LIGHTS, lights="ubo"), scratch / "ubo-glsl")
    return "/scratch/ubo-glsl/"


@pytest.mark.parametrize("lights", [1, 16])
@pytest.mark.parametrize("variant", VARIANTS)
def test_the_ubo_page_matches_the_oracle_and_the_arrays_page(browser, site, case, ubo_glsl, variant, lights):
    """webgl2.js with a --lights ubo export: its lights packed into a Float32Array (std140) and
    bound at binding point 0. Within the gates, as the arrays page is; and the very bits the
    arrays page draws (SwiftShader: the same arithmetic, only the loads differ)."""
    c = case("torus.obj", lights)
    out = drive.render_page(browser, f"{site}/examples/webgl2/index.html", c.url, variant, glsl=ubo_glsl)
    assert out.info["lightBlock"] is True and out.float is True
    verdict = judge(out.image, c.case, variant)
    assert verdict.passed, f"ubo {variant} {lights} lights: {verdict}"
    arrays = drive.render_page(browser, f"{site}/examples/webgl2/index.html", c.url, variant)
    assert arrays.info["lightBlock"] is False
    assert np.array_equal(out.image.view(np.uint32), arrays.image.view(np.uint32)), \
        f"{variant}: {np.count_nonzero(out.image != arrays.image)} values differ from the arrays page"


def test_the_page_packs_the_docs_layout(browser, site, scratch, case, ubo_glsl):
    """packLightBlock's bytes == phongpack.model.lightblock.pack_light_block's (the docs' table)."""
    from phongpack.model.lightblock import pack_light_block

    c = case("torus.obj", 3)
    lights = json.loads((scratch / Path(c.url).name).read_text())["lights"]
    assert len(lights) == len(c.case.frame.lights) == 3
    page = drive.open_page(browser, f"{site}/examples/webgl2/index.html?" + urllib.parse.urlencode(
        {"scene": c.url, "variant": "phong", "glsl": ubo_glsl}))
    try:
        packed = page.evaluate("""async (lights) => {
            const { packLightBlock } = await import("./webgl2.js");
            return Array.from(new Uint8Array(packLightBlock(lights, 16).buffer));
        }""", lights)
    finally:
        page.close()
    assert bytes(packed) == pack_light_block(c.case.frame.lights, 16)


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("page", PAGES)
def test_model_matrix(browser, site, case, three_installed, page, variant):
    """A turned, unevenly scaled, shifted model: u_model and the inverse-transpose normal matrix."""
    c = case("torus.obj", 3, turn=True)
    out = drive.render_page(browser, f"{site}/examples/webgl2/{page}", c.url, variant)
    verdict = judge(out.image, c.case, variant)
    assert verdict.passed, f"{page} {variant} turned: {verdict}"


@pytest.mark.parametrize("model, shininess", [("sphere_low.obj", 32.0), ("sphere_high.obj", 0.0)])
def test_other_models_and_shininess(browser, site, case, model, shininess):
    """A coarse mesh (big triangles, long interpolation) at the default shininess 32, and a fine
    one at shininess 0 (the highlight a whole step at the terminator), 3 lights."""
    c = case(model, 3, shininess=shininess)
    for variant in VARIANTS:
        out = drive.render_page(browser, f"{site}/examples/webgl2/index.html", c.url, variant)
        verdict = judge(out.image, c.case, variant)
        assert verdict.passed, f"{model} shininess {shininess:g} {variant}: {verdict}"


#: Not black, so a page that clears to (0, 0, 0, 0) instead of (background, 0) shows.
BACKGROUND = (0.2, 0.4, 0.6)


@pytest.mark.parametrize("variant", VARIANTS)
def test_background_and_the_pages_agree(browser, site, case, three_installed, variant):
    """Where nothing is drawn both pages leave (background, 0), the scene's background as float32
    (three premultiplies its clear colour by alpha unless told not to), and the two pages' float
    images are the same bits: the same shader text, the same float32 uniforms, the same clear."""
    c = case("torus.obj", 3, background=BACKGROUND)
    images = {page: drive.render_page(browser, f"{site}/examples/webgl2/{page}", c.url, variant).image
              for page in PAGES}
    clear = np.array([*BACKGROUND, 0.0], dtype=np.float32)
    for page, image in images.items():
        uncovered = image[..., 3] == 0.0
        # The oracle's uncovered pixels, give or take the coverage gate: a real share of the image.
        assert np.count_nonzero(uncovered != (c.case.oracle[variant].image[..., 3] < 0.5)) <= MAX_COVERAGE_MISMATCH
        assert 0.2 * WIDTH * HEIGHT < uncovered.sum() < 0.8 * WIDTH * HEIGHT, page
        np.testing.assert_array_equal(image[uncovered], np.broadcast_to(clear, (uncovered.sum(), 4)), err_msg=page)
        verdict = judge(image, c.case, variant)
        assert verdict.passed, f"{page} {variant} background {BACKGROUND}: {verdict}"
    index, three = images["index.html"], images["three.html"]
    assert np.array_equal(index.view(np.uint32), three.view(np.uint32)), \
        f"{variant}: {np.count_nonzero(index != three)} values differ between the pages"


def test_matrices_are_the_harness_ones(browser, site, case, three_installed):
    """The page's look-at and perspective, and three's camera, equal phongpack.model.camera's."""
    c = case("torus.obj", 1)
    # Column-major: the row-major NumPy matrices read column by column.
    view, projection = c.case.frame.view.T.reshape(-1), c.case.frame.projection.T.reshape(-1)
    infos = {page: drive.render_page(browser, f"{site}/examples/webgl2/{page}", c.url, "phong").info for page in PAGES}
    for page, info in infos.items():
        np.testing.assert_allclose(info["view"], view, rtol=0, atol=1e-12, err_msg=page)
        np.testing.assert_allclose(info["projection"], projection, rtol=0, atol=1e-12, err_msg=page)
    # three.html also compares three's matrices with scene.js's own, in the page.
    three = infos["three.html"]
    assert max(three["viewDelta"], three["projectionDelta"], three["normalMatrixDelta"]) < 1e-12


@pytest.mark.parametrize("page", PAGES)
def test_rgba8_target(browser, site, case, three_installed, page):
    """Without a float target the page falls back to RGBA8: the oracle clamped and rounded."""
    c = case("torus.obj", 1)
    out = drive.render_page(browser, f"{site}/examples/webgl2/{page}", c.url, "phong", target="rgba8")
    assert out.float is False and out.image.dtype == np.uint8
    expected = c.case.oracle["phong"].image
    drawn = out.image[..., 3] == 255
    assert np.count_nonzero(drawn != (expected[..., 3] > 0.5)) <= MAX_COVERAGE_MISMATCH
    err = np.abs(out.image[..., :3] / 255.0 - np.clip(expected[..., :3], 0.0, 1.0)).max(axis=-1)
    both = drawn & (expected[..., 3] > 0.5)
    # Half a step of rounding on top of the float gates.
    assert np.median(err[both]) <= MAX_MEDIAN + 0.5 / 255
    assert err[both & ~c.case.band].max() <= MAX_INTERIOR + 0.5 / 255


def test_dist_files_start_with_the_version_line():
    """three-page.js strips the first line only: it must be the #version line of every file."""
    for f in sorted((ROOT / "glsl" / "dist" / "300es").iterdir()):
        assert f.read_text().splitlines()[0] == "#version 300 es", f


def test_a_shader_error_is_reported(browser, site, scratch, case):
    """A file that does not compile: the page publishes the compiler's log, not a black image."""
    bad = scratch / "bad-glsl"
    bad.mkdir(exist_ok=True)
    shutil.copy(ROOT / "glsl/dist/300es/phong.vert", bad / "phong.vert")
    (bad / "phong.frag").write_text("#version 300 es\nprecision highp float;\nvoid main() { o_color = 1; }\n")
    with pytest.raises(drive.PageError, match=r"phong\.frag: .*o_color"):
        drive.render_page(browser, f"{site}/examples/webgl2/index.html", case("torus.obj", 1).url, "phong",
                          glsl="/scratch/bad-glsl/")


# --- drive.py: the test server and the pages ------------------------------------------------------

def _get(base: str, path: str) -> tuple[int, bytes]:
    """GET ``path`` sent as it is (no client-side normalisation): the status and the body."""
    conn = http.client.HTTPConnection(urllib.parse.urlsplit(base).netloc, timeout=10)
    try:
        conn.request("GET", path)
        response = conn.getresponse()
        return response.status, response.read()
    finally:
        conn.close()


def test_server_serves_nothing_outside_its_folders(tmp_path):
    """Absolute paths after a prefix, ``..`` (plain or %-encoded) and symlinks out of a folder: 404."""
    secret = tmp_path / "secret.txt"
    secret.write_text("secret")
    root, extra = tmp_path / "root", tmp_path / "extra"
    root.mkdir()
    extra.mkdir()
    (root / "a.txt").write_text("root file")
    (extra / "b.txt").write_text("extra file")
    (root / "link.txt").symlink_to(secret)
    (extra / "link.txt").symlink_to(secret)
    with drive.serve(root, {"/scratch/": extra}) as base:
        # The control: what is inside is served.
        assert _get(base, "/a.txt") == (200, b"root file")
        assert _get(base, "/scratch/b.txt") == (200, b"extra file")
        for path in (f"/scratch/{secret}", f"/scratch///{secret}", f"/scratch/%2F{secret}",
                     "/scratch/../secret.txt", "/scratch/%2e%2e/secret.txt", "/scratch/..%2fsecret.txt",
                     "/scratch/link.txt", "/link.txt", "/../secret.txt", f"/{secret}"):
            status, body = _get(base, path)
            assert (status, b"secret" in body) == (404, False), path
        # A ``..`` that stays inside its folder is no escape.
        assert _get(base, "/scratch/sub/../b.txt") == (200, b"extra file")


def test_open_page_closes_the_page_on_a_timeout_or_a_failed_load(browser, site, scratch):
    """A page that never publishes a result (a timeout) and a URL that does not load: no page left open."""
    from playwright.sync_api import Error as PlaywrightError
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    (scratch / "silent.html").write_text("<!doctype html><title>no result</title>\n")
    before = len(browser.pages)
    with pytest.raises(PlaywrightTimeout):
        drive.open_page(browser, f"{site}/scratch/silent.html", timeout_ms=200)
    assert len(browser.pages) == before
    with drive.serve(scratch) as gone:
        pass  # the server is shut down: its port refuses connections
    with pytest.raises(PlaywrightError):
        drive.open_page(browser, f"{gone}/silent.html")
    assert len(browser.pages) == before


# --- the gates catch a broken page ----------------------------------------------------------------

#: Edits of webgl2.js: (variant drawn, old, new), each a bug a hand-written WebGL2 app could have.
#: u_eye is tried on gouraud, whose vertex stage reads it.
PAGE_MUTANTS = {
    "none": ("phong", None, None),
    "view uploaded transposed": ("phong", 'u("u_view"), false', 'u("u_view"), true'),
    "u_eye set to the target": ("gouraud", 'u("u_eye"), new Float32Array(scene.camera.eye)',
                                'u("u_eye"), new Float32Array(scene.camera.target)'),
    "aspect height / width": ("blinn-phong", "cameraMatrices(scene)",
                              "cameraMatrices({ ...scene, width: scene.height, height: scene.width })"),
    "model uploaded transposed": ("phong", 'u("u_model"), false', 'u("u_model"), true'),
    "normal matrix transposed": ("phong", 'u("u_normal_matrix"), false', 'u("u_normal_matrix"), true'),
    "normal matrix = the model's 3x3": ("gouraud", "new Float32Array(normalMatrix(scene.model))",
                                        "new Float32Array([0, 1, 2, 4, 5, 6, 8, 9, 10].map((i) => scene.model[i]))"),
}
#: Edits of the dist files' text: the diffuse term 1% too large.
SHADER_MUTANTS = {
    "diffuse x 1.01": ("diffuse = max(ndotl, 0.0) * m.diffuse", "diffuse = 1.01 * max(ndotl, 0.0) * m.diffuse"),
}


def _mutant_page(scratch: Path, old: str | None, new: str | None) -> None:
    """examples/mutant/: a copy of the plain page, ``old`` replaced by ``new`` in webgl2.js."""
    folder = scratch / "mutant"
    for name in ("index.html", "scene.js", "webgl2.js"):
        shutil.copy(EXAMPLE / name, folder / name)
    if old is not None:
        text = (folder / "webgl2.js").read_text()
        assert text.count(old) == 1, f"mutant no longer applies: {old!r}"
        (folder / "webgl2.js").write_text(text.replace(old, new))


@pytest.mark.parametrize("mutant", PAGE_MUTANTS)
def test_page_mutant_fails(browser, site, scratch, case, mutant):
    c = case("torus.obj", 1, turn=True)
    variant, old, new = PAGE_MUTANTS[mutant]
    _mutant_page(scratch, old, new)
    out = drive.render_page(browser, f"{site}/examples/mutant/index.html", c.url, variant)
    verdict = judge(out.image, c.case, variant)
    # "none" is the control: the copy itself is served and judged as the page is.
    assert verdict.passed is (mutant == "none"), f"{mutant}: {verdict}"


@pytest.mark.parametrize("page, variant", [("index.html", v) for v in VARIANTS] + [("three.html", "phong")])
@pytest.mark.parametrize("mutant", SHADER_MUTANTS)
def test_shader_mutant_fails(browser, site, scratch, case, three_installed, mutant, variant, page):
    c = case("torus.obj", 16)
    old, new = SHADER_MUTANTS[mutant]
    folder = scratch / f"glsl-{mutant.replace(' ', '_')}"
    folder.mkdir(exist_ok=True)
    for f in (ROOT / "glsl" / "dist" / "300es").iterdir():
        text = f.read_text()
        (folder / f.name).write_text(text.replace(old, new))
    lit = "gouraud.vert" if variant == "gouraud" else f"{variant}.frag"
    assert new in (folder / lit).read_text(), "mutant no longer applies"
    out = drive.render_page(browser, f"{site}/examples/webgl2/{page}", c.url, variant, glsl=f"/scratch/{folder.name}/")
    verdict = judge(out.image, c.case, variant)
    assert verdict.passed is False, f"{mutant}: {verdict}"


# --- export_scene.py: bad input --------------------------------------------------------------------

def _export(capsys, *args: str) -> tuple[int, str]:
    """export_scene.main(args): its exit status and what it printed to stderr."""
    from export_scene import main

    status = main(list(args))
    return status, capsys.readouterr().err


def test_export_scene_writes_the_page_json(tmp_path, capsys):
    out = tmp_path / "scene.json"
    status, err = _export(capsys, str(ROOT / "models" / "sphere_low.obj"), "-o", str(out), "--size", "64x48",
                          "--lights", "2")
    assert status == 0, err
    data = json.loads(out.read_text())
    assert (data["width"], data["height"], len(data["lights"])) == (64, 48, 2)
    assert len(data["positions"]) == len(data["normals"]) and len(data["indices"]) % 3 == 0
    assert data["model"] == [1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0]
    assert [p.name for p in tmp_path.iterdir()] == ["scene.json"]  # no temporary file left


@pytest.mark.parametrize("model, args, message", [
    ("sphere_low.obj", ["--size", "96"], "--size: expected WxH, e.g. 96x96; got '96'"),
    ("sphere_low.obj", ["--lights", "17"], "--lights: expected 0 to 16; got 17"),
    ("two_materials.obj", [], "mesh: expected one primitive for the WebGL2 page; got 2"),
    ("no_such.obj", [], "no_such.obj"),
])
def test_export_scene_bad_input(tmp_path, capsys, model, args, message):
    status, err = _export(capsys, str(ROOT / "models" / model), "-o", str(tmp_path / "scene.json"), *args)
    assert status == 2 and message in err and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("umask", [0o022, 0o002])
def test_export_scene_file_mode(tmp_path, capsys, umask):
    """A new scene.json gets 0o666 less the umask, as open() would give it (not mkstemp's 0600);
    a replaced one keeps its own mode."""
    out = tmp_path / "scene.json"
    old = os.umask(umask)
    try:
        status, err = _export(capsys, str(ROOT / "models" / "sphere_low.obj"), "-o", str(out))
    finally:
        os.umask(old)
    assert status == 0, err
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~umask
    out.chmod(0o640)
    status, err = _export(capsys, str(ROOT / "models" / "sphere_low.obj"), "-o", str(out), "--overwrite")
    assert status == 0, err
    assert stat.S_IMODE(out.stat().st_mode) == 0o640


def test_export_scene_keeps_an_existing_file(tmp_path, capsys):
    out = tmp_path / "scene.json"
    out.write_text("mine")
    status, err = _export(capsys, str(ROOT / "models" / "sphere_low.obj"), "-o", str(out))
    assert status == 2 and "pass --overwrite" in err
    assert out.read_text() == "mine"


# --- an export with a diffuse map, spot lights and the output stage ----------------------------

#: The export's options, and the renames of the three.js page (docs/shaders.md, "Make your own
#: copy": three's names for the transforms, the camera and the attributes, and uv).
RICH_OPTIONS = ("diffuse-map", "light-types", "output")
THREE_NAMES = (("u_model", "modelMatrix"), ("u_view", "viewMatrix"), ("u_projection", "projectionMatrix"),
               ("u_eye", "cameraPosition"), ("a_position", "position"), ("a_normal", "normal"), ("a_texcoord", "uv"))


@pytest.fixture(scope="module")
def rich(scratch):
    """The rich scene's JSON and oracle (the checker model's map, a point light and two spots,
    exposure 1.4 through ACES and sRGB), and per (page, variant) the URL of its export's table."""
    from phongpack import load_scene
    from phongpack.cli import main
    from export_scene import program_json

    from export_scene import main as export_scene

    # The README's commands: the scene JSON from examples/webgl2/rich.toml, the tables' JSON by --program.
    assert export_scene([str(ROOT / "models" / "checker.obj"), "--scene", str(EXAMPLE / "rich.toml"),
                         "-o", str(scratch / "rich.json"), "--size", f"{WIDTH}x{HEIGHT}"]) == 0
    data = json.loads((scratch / "rich.json").read_text())
    assert data["diffuse_map"]["width"] > 0 and [light["type"] for light in data["lights"]] == [0, 2, 2]
    assert data["output"] == {"exposure": 1.4, "tone_map": "aces", "encoding": "srgb"}
    loaded = load_mesh(ROOT / "models" / "checker.obj")
    frame = resolve_frame(loaded, load_scene(EXAMPLE / "rich.toml").with_size(WIDTH, HEIGHT), DEFAULT_MAX_LIGHTS)
    tables = {}
    for page in PAGES:
        for variant in VARIANTS:
            folder = scratch / f"export-{page.split('.')[0]}-{variant}"
            names = THREE_NAMES if page == "three.html" else ()
            args = ["export", variant, "--out", str(folder), "--api", "gles", "--tone-map", "aces", "--encoding", "srgb"]
            args += [w for o in RICH_OPTIONS for w in ("--option", o)]
            args += [w for o, y in names for w in ("--rename", f"{o}={y}")]
            assert main(args) == 0
            assert export_scene(["--program", str(folder / f"{variant}.toml"), "-o", str(folder / "program.json")]) == 0
            table = json.loads((folder / "program.json").read_text())
            assert table == program_json(folder / f"{variant}.toml", ".")  # the files beside it, relative
            assert table["uniforms"] == {o: y for o, y in names if o.startswith("u_")}
            tables[page, variant] = f"/scratch/{folder.name}/program.json"
    return Served(url="/scratch/rich.json", case=oracle_case(loaded, frame)), tables


@pytest.mark.parametrize("variant", VARIANTS)
def test_an_export_with_a_map_spots_and_the_output_stage_matches_the_oracle(browser, site, rich, three_installed,
                                                                            variant):
    # Each page draws its export (the three.js one under three's names) within the SwiftShader
    # gates of the oracle, and the two pages draw the same floats.
    served, tables = rich
    images = {}
    for page in PAGES:
        out = drive.render_page(browser, f"{site}/examples/webgl2/{page}", served.url, variant,
                                program=tables[page, variant])
        assert out.float is True and out.image.shape == (HEIGHT, WIDTH, 4)
        verdict = judge(out.image, served.case, variant)
        assert verdict.passed, f"{page} {variant}: {verdict}"
        covered = out.image[..., 3] > 0.5
        assert 0.2 * WIDTH * HEIGHT < covered.sum() < 0.9 * WIDTH * HEIGHT
        # ACES and sRGB: every surface value in [0, 1]; the map's orange and blue squares both show.
        surface = out.image[covered, :3]
        assert surface.max() <= 1.0 and surface.min() >= 0.0
        assert (surface[:, 0] > surface[:, 2] + 0.2).sum() > 100 and (surface[:, 2] > surface[:, 0] + 0.2).sum() > 100
        images[page] = out.image
    np.testing.assert_array_equal(images["index.html"], images["three.html"])


def test_the_rich_gates_still_fail_a_diffuse_term_1pct_too_large(browser, site, rich, scratch):
    # The map-edge rule loosens only the pixels on the map's edges: the median gate still fails a
    # diffuse colour 1% too large (the page's scene, not the shader, changed).
    served, tables = rich
    data = json.loads((scratch / "rich.json").read_text())
    data["material"]["diffuse"] = [d * 1.01 for d in data["material"]["diffuse"]]
    (scratch / "rich-1pct.json").write_text(json.dumps(data))
    out = drive.render_page(browser, f"{site}/examples/webgl2/index.html", "/scratch/rich-1pct.json", "phong",
                            program=tables["index.html", "phong"])
    verdict = judge(out.image, served.case, "phong")
    assert not verdict.passed and verdict.median > MAX_MEDIAN, str(verdict)


#: Edits of webgl2.js's packLightBlock: a packing a hand-written std140 block could get wrong.
UBO_MUTANTS = {
    "none": (None, None),
    "vec3 elements packed tight (stride 12)": ("4 + 4 * (k * maxLights + i)", "4 + 3 * (k * maxLights + i)"),
    "the count at byte 4": ("ints[0] = lights.length", "ints[1] = lights.length"),
    "no padding after the count": ("4 + 4 * (k * maxLights + i)", "1 + 4 * (k * maxLights + i)"),
}


@pytest.mark.parametrize("mutant", UBO_MUTANTS)
def test_ubo_packing_mutant_fails(browser, site, scratch, case, ubo_glsl, mutant):
    c = case("torus.obj", 3, turn=True)
    _mutant_page(scratch, *UBO_MUTANTS[mutant])
    out = drive.render_page(browser, f"{site}/examples/mutant/index.html", c.url, "phong", glsl=ubo_glsl)
    assert out.info["lightBlock"] is True
    verdict = judge(out.image, c.case, "phong")
    assert verdict.passed is (mutant == "none"), f"{mutant}: {verdict}"


@pytest.mark.parametrize("variant", VARIANTS)
def test_a_ubo_export_with_a_map_spots_and_the_output_stage_draws_the_arrays_bits(browser, site, rich, scratch,
                                                                                  variant):
    # The rich export again with --lights ubo, its block and a member renamed: packLightBlock packs
    # the light-type arrays too (16 + 128 N bytes), and the page draws the arrays export's floats.
    from phongpack.cli import main
    from export_scene import main as export_scene

    served, tables = rich
    folder = scratch / f"export-ubo-{variant}"
    args = ["export", variant, "--out", str(folder), "--api", "gles", "--tone-map", "aces", "--encoding", "srgb",
            "--lights", "ubo", "--rename", "PPLights=SceneLights", "--rename", "u_light_position=lightPos"]
    assert main(args + [w for o in RICH_OPTIONS for w in ("--option", o)]) == 0
    assert export_scene(["--program", str(folder / f"{variant}.toml"), "-o", str(folder / "program.json")]) == 0
    out = drive.render_page(browser, f"{site}/examples/webgl2/index.html", served.url, variant,
                            program=f"/scratch/{folder.name}/program.json")
    assert out.info["lightBlock"] is True
    verdict = judge(out.image, served.case, variant)
    assert verdict.passed, f"ubo {variant}: {verdict}"
    arrays = drive.render_page(browser, f"{site}/examples/webgl2/index.html", served.url, variant,
                               program=tables["index.html", variant])
    assert arrays.info["lightBlock"] is False
    np.testing.assert_array_equal(out.image, arrays.image)


@pytest.mark.parametrize("max_lights", [5, 10])
def test_a_light_type_block_of_any_size_is_packed_as_the_gl_lays_it_out(browser, site, rich, scratch, max_lights):
    # 16 + 128 N bytes with light types is also 16 + 80 M without them (N = 5: M = 8): the page
    # asks the GL whether the block holds the type arrays, so it packs the rich scene's spots
    # right, and draws what the arrays export draws.
    from phongpack.cli import main

    served, tables = rich
    folder = scratch / f"ubo-typed-{max_lights}"
    assert main(["export", "phong", "--out", str(folder), "--api", "gles", "--lights", "ubo", "--max-lights",
                 str(max_lights), "--tone-map", "aces", "--encoding", "srgb", "--option", "diffuse-map",
                 "--option", "light-types", "--option", "output"]) == 0
    from export_scene import main as export_scene

    assert export_scene(["--program", str(folder / "phong.toml"), "-o", str(folder / "program.json")]) == 0
    block = drive.render_page(browser, f"{site}/examples/webgl2/index.html", served.url, "phong",
                              program=f"/scratch/{folder.name}/program.json")
    arrays = drive.render_page(browser, f"{site}/examples/webgl2/index.html", served.url, "phong",
                               program=tables["index.html", "phong"])
    np.testing.assert_array_equal(block.image, arrays.image)
