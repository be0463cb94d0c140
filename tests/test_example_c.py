"""examples/c: the C program renders what the harness renders, to the bit, on GL 3.3 core and GLES 3.0.

The program is built once per test session into a temporary folder (never a stale binary), given
a scene file, and its PFM image is compared with ``Renderer.render`` on the same explicit scene
(camera, model matrix, material, lights). docs/shaders.md's C snippets are the program's own
regions (``/* [docs:NAME] */ ... /* [/docs] */``), checked here too.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from phongpack.model.scene import Camera, Light, Material, Scene

from conftest import MODELS, ROOT

pytestmark = pytest.mark.slow  # a C compiler builds and runs the example

sys.path.insert(0, str(ROOT / "examples" / "c"))
import scene_file  # noqa: E402  (examples/c/scene_file.py: the C program's scene format)

EXAMPLE = ROOT / "examples" / "c"
SOURCE = EXAMPLE / "phongpack_example.c"
DOCS = ROOT / "docs" / "shaders.md"
#: Build -> the dist folder its shaders come from.
BUILDS = {"gl": "330", "gles": "300es"}
#: The builds made with -DPP_LIGHTS_UBO -> the API of the export (--lights ubo) they draw.
UBO_BUILDS = {"gl_ubo": "gl", "gles_ubo": "gles"}
VARIANTS = ("gouraud", "phong", "blinn-phong")
#: Light counts drawn; 16 is MAX_LIGHTS of the dist files (every slot in use).
LIGHT_COUNTS = (1, 3, 16)
WIDTH, HEIGHT = 40, 32  # not square: a wrong aspect ratio shows
BACKGROUND = np.array([0.05, 0.1, 0.15])


def _rotation(axis: list[float], degrees: float) -> np.ndarray:
    """(3, 3) rotation about ``axis`` (Rodrigues)."""
    x, y, z = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    a = np.radians(degrees)
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(a) * k + (1.0 - np.cos(a)) * k @ k


#: Object -> world: a rotation about a skew axis after a non-uniform scale, and a shift, so a
#: normal matrix that is not the inverse transpose (or a transposed upload) changes pixels.
MODEL = np.eye(4)
MODEL[:3, :3] = _rotation([1.0, 2.0, 0.5], 35.0) @ np.diag([1.2, 0.7, 1.0])
MODEL[:3, 3] = [0.1, -0.05, 0.2]
CAMERA = Camera(eye=np.array([0.4, 0.9, 2.6]), target=np.array([0.0, 0.05, 0.0]), up=np.array([0.0, 1.0, 0.1]),
                fov_y=40.0, near=0.5, far=10.0)
MATERIAL = Material(ambient=np.array([0.1, 0.08, 0.12]), diffuse=np.array([0.7, 0.5, 0.3]),
                    specular=np.array([0.6, 0.6, 0.5]), shininess=24.0, emission=np.array([0.01, 0.0, 0.02]))


def lights(count: int) -> tuple[Light, ...]:
    """``count`` coloured, attenuated lights around and in front of the model (seeded)."""
    rng = np.random.default_rng(count)
    return tuple(Light(position=rng.uniform(-3.0, 3.0, 3) + [0.0, 0.0, 1.5], ambient=rng.uniform(0.0, 0.05, 3),
                       diffuse=rng.uniform(0.2, 1.0, 3) / np.sqrt(count), specular=rng.uniform(0.0, 1.0, 3),
                       attenuation=np.array([1.0, rng.uniform(0.0, 0.2), rng.uniform(0.0, 0.05)]))
                 for _ in range(count))


def harness_scene(light_set: tuple[Light, ...]) -> Scene:
    """The scene the harness renders: everything explicit, nothing framed automatically."""
    return Scene(camera=CAMERA, material=MATERIAL, lights=light_set, model_matrix=MODEL,
                 width=WIDTH, height=HEIGHT, background=BACKGROUND)


_numbers = scene_file.numbers


def scene_text(model: Path, build: str, variant: str, light_set: tuple[Light, ...],
               extra: str = "") -> str:
    """The same scene as :func:`harness_scene`, in the C program's key = value format."""
    dist = ROOT / "glsl" / "dist" / BUILDS[build]
    return scene_file.scene_text(model, dist / f"{variant}.vert", dist / f"{variant}.frag",
                                 harness_scene(light_set), MATERIAL) + extra


#: Lines scene_text writes before ``extra`` with one light: 12 scene, 5 material, 1 light.
SCENE_LINES = 18


def read_pfm(path: Path) -> np.ndarray:
    """(H, W, 3) float32 of a little-endian colour PFM, row 0 at the top (the file has it last)."""
    data = path.read_bytes()
    magic, size, scale, pixels = data.split(b"\n", 3)
    assert magic == b"PF" and float(scale) < 0  # colour, little-endian
    width, height = map(int, size.split())
    return np.frombuffer(pixels, dtype="<f4").reshape(height, width, 3)[::-1]


@pytest.fixture(scope="session")
def example(tmp_path_factory) -> dict[str, Path]:
    """The four builds of the program, made now from the checked-in source: {"gl": ..., "gles": ...,
    "gl_ubo": ..., "gles_ubo": ...}."""
    if shutil.which("cc") is None:
        pytest.fail("cc not found: the C example needs a C compiler (and libegl-dev, libgl-dev, libgles-dev)")
    build = tmp_path_factory.mktemp("example-c")
    done = subprocess.run(["make", "-s", "-C", str(EXAMPLE), f"BUILD={build}"], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    return {name: build / f"phongpack_example_{name}" for name in (*BUILDS, *UBO_BUILDS)}


@pytest.fixture(scope="session")
def ubo_exports(tmp_path_factory) -> dict[str, Path]:
    """api -> a folder with the three lit variants exported with ``--lights ubo`` (MAX_LIGHTS 16,
    the C struct's N)."""
    from phongpack.gl.export import ExportSpec, write_export

    out = {}
    for api in UBO_BUILDS.values():
        folder = tmp_path_factory.mktemp(f"ubo-{api}")
        for variant in VARIANTS:
            write_export(ExportSpec(variant, api, max_lights=16, lights="ubo"), folder)
        out[api] = folder
    return out


def ubo_scene_text(folder: Path, model: Path, variant: str, light_set: tuple[Light, ...]) -> str:
    """:func:`scene_text`, drawn with the UBO export of ``variant`` in ``folder``."""
    return scene_file.scene_text(model, folder / f"{variant}.vert", folder / f"{variant}.frag",
                                 harness_scene(light_set), MATERIAL)


def run(binary: Path, scene: str, folder: Path, *args: str) -> tuple[subprocess.CompletedProcess, Path]:
    """Write ``scene`` to a file in ``folder`` and run the program on it; (result, output path)."""
    scene_path, out = folder / "scene.txt", folder / "out.pfm"
    scene_path.write_text(scene)
    out.unlink(missing_ok=True)
    done = subprocess.run([str(binary), str(scene_path), str(out), *args], capture_output=True, text=True, timeout=60)
    return done, out


def render(example, build: str, tmp_path: Path, model: Path, variant: str, light_set, extra: str = "") -> np.ndarray:
    """The C program's (H, W, 3) float32 image of the test scene."""
    done, out = run(example[build], scene_text(model, build, variant, light_set, extra), tmp_path)
    assert done.returncode == 0, done.stderr
    return read_pfm(out)


@pytest.mark.parametrize("model", ["cube.obj", "torus.obj"])
@pytest.mark.parametrize("variant", VARIANTS)
def test_the_c_program_renders_the_harness_image_bit_for_bit(example, renderer, tmp_path, model, variant):
    """GL 3.3 core and GLES 3.0 builds with the dist files == the harness, every light count up to
    MAX_LIGHTS. Measured on llvmpipe (Mesa 22.3): identical for both builds, so both assert equality."""
    for count in LIGHT_COUNTS:
        light_set = lights(count)
        expected = renderer.render(MODELS / model, harness_scene(light_set), shading=variant)
        covered = expected[..., 3] > 0
        assert 0.2 < covered.mean() < 0.9  # the model is in the picture, and so is background
        for build in BUILDS:
            image = render(example, build, tmp_path, MODELS / model, variant, light_set)
            assert image.shape == (HEIGHT, WIDTH, 3)
            differ = int(np.count_nonzero(np.any(image != expected[..., :3], axis=-1)))
            assert differ == 0, f"{build} {variant} {count} lights: {differ} pixels differ from the harness"


@pytest.mark.parametrize("model", ["cube.obj", "torus.obj"])
@pytest.mark.parametrize("variant", VARIANTS)
def test_the_ubo_builds_render_the_harness_image_bit_for_bit(example, ubo_exports, renderer, tmp_path, model,
                                                             variant):
    """The -DPP_LIGHTS_UBO builds, their PPLights struct filled and bound at binding point 0,
    drawing the --lights ubo exports == the harness, as the arrays builds are (llvmpipe)."""
    for count in LIGHT_COUNTS:
        light_set = lights(count)
        expected = renderer.render(MODELS / model, harness_scene(light_set), shading=variant)
        assert expected[..., :3].max() > 0.05
        for build, api in UBO_BUILDS.items():
            done, out = run(example[build], ubo_scene_text(ubo_exports[api], MODELS / model, variant, light_set),
                            tmp_path)
            assert done.returncode == 0, done.stderr
            image = read_pfm(out)
            differ = int(np.count_nonzero(np.any(image != expected[..., :3], axis=-1)))
            assert differ == 0, f"{build} {variant} {count} lights: {differ} pixels differ from the harness"


def test_a_ubo_build_refuses_arrays_and_a_block_of_another_size(example, tmp_path):
    from phongpack.gl.export import ExportSpec, write_export

    done, out = run(example["gl_ubo"], scene_text(MODELS / "cube.obj", "gl", "phong", lights(1)), tmp_path)
    frag = ROOT / "glsl" / "dist" / "330" / "phong.frag"
    assert (done.returncode, done.stderr) == (2, f"phongpack_example: {frag}: no uniform block PPLights; this "
                                                 "build takes an export made with phongpack export --lights ubo\n")
    assert not out.exists()
    write_export(ExportSpec("phong", "gles", max_lights=8, lights="ubo"), tmp_path / "e8")
    done, out = run(example["gles_ubo"], ubo_scene_text(tmp_path / "e8", MODELS / "cube.obj", "phong", lights(1)),
                    tmp_path)
    assert (done.returncode, done.stderr) == (2, f"phongpack_example: {tmp_path / 'e8' / 'phong.frag'}: uniform "
                                                 "block PPLights is 656 bytes; expected 1296 (an export made with "
                                                 "--max-lights 16)\n")
    assert not out.exists()


def test_the_gles_build_runs_on_an_es_context_and_the_gl_build_on_core(example, tmp_path):
    """--frames prints the context's GL_VERSION: the GLES build is really ES, the other core."""
    for build, want in (("gles", "OpenGL ES 3"), ("gl", "Core Profile")):
        done, out = run(example[build], scene_text(MODELS / "cube.obj", build, "phong", lights(1)), tmp_path,
                        "--frames", "2")
        assert done.returncode == 0, done.stderr
        assert re.match(r"frames 2 seconds [0-9.]+ ms_per_frame [0-9.]+ fps [0-9.]+ best_ms [0-9.]+ gl ", done.stdout), done.stdout
        assert want in done.stdout
        assert read_pfm(out).shape == (HEIGHT, WIDTH, 3)


@pytest.mark.parametrize("variant", ["gouraud", "phong"])
def test_unused_light_slots_may_hold_anything(example, tmp_path, variant):
    """Slots from u_light_count on are never read: huge values and NaN there give the image that
    zeros give (measured: bit-identical on llvmpipe). Only the lights in use are checked as the
    harness checks them, so a NaN light counted in is refused."""
    used = lights(2)
    spare = lights(3)[2]  # a valid light, uploaded into slot 2
    valid = scene_file.light_line(spare)
    garbage = "".join(f"light = {' '.join(['nan'] * 3 if i % 2 else ['1e30', '-1e30', '7'])}  "
                      f"{' '.join(['nan', '1e30', '-5'] * 4)}\n" for i in range(16 - len(used) - 1))
    zeros = render(example, "gl", tmp_path, MODELS / "torus.obj", variant, used)
    filled = render(example, "gl", tmp_path, MODELS / "torus.obj", variant, used, valid + garbage + "light_count = 2\n")
    assert np.isfinite(zeros).all()
    assert np.array_equal(filled, zeros)
    # The lines past light_count do reach the shader: counted in, the valid one changes the picture.
    counted = render(example, "gl", tmp_path, MODELS / "torus.obj", variant, used, valid + garbage + "light_count = 3\n")
    assert not np.array_equal(counted, zeros)
    done, out = run(example["gl"], scene_text(MODELS / "torus.obj", "gl", variant, used, garbage + "light_count = 3\n"),
                    tmp_path)
    assert done.returncode == 2
    assert done.stderr.endswith(f"line {SCENE_LINES + 2}: light: expected 15 finite numbers (a light in use)\n")
    assert not out.exists()


@pytest.mark.parametrize(("mesh", "scene_extra", "message"), [
    ("missing.obj", "", "mesh: cannot open {dir}/missing.obj"),
    ("no_normals.obj", "", "face corner '1': expected v//vn or v/vt/vn"),
    ("out_of_range.obj", "", "face corner '9//1' names a vertex, texture coordinate or normal that is not there"),
    ("no_faces.obj", "", "no faces"),
    ("good.obj", "colour = 1 1 1\n", "unknown key 'colour'"),
    ("good.obj", "eye = 1 2\n", "eye: expected 3 finite numbers; got '1 2'"),
    ("good.obj", "vertex = {dir}/none.vert\n", "vertex: cannot open {dir}/none.vert"),
    # The key is the whole text before '=': a wrong case, a suffix or extra words name no key.
    ("good.obj", "Size = 128 128\n", f"line {SCENE_LINES + 1}: unknown key 'Size'"),
    ("good.obj", "size2 = 100 100\n", f"line {SCENE_LINES + 1}: unknown key 'size2'"),
    ("good.obj", "# a comment\nmesh foo = x\n", f"line {SCENE_LINES + 2}: unknown key 'mesh foo'"),
    ("good.obj", "= 1 2 3\n", f"line {SCENE_LINES + 1}: unknown key ''"),
    ("good.obj", "eye 1 2 3\n", f"line {SCENE_LINES + 1}: expected key = value; got 'eye 1 2 3'"),
    # Numbers are finite, and every value is in the range the harness takes.
    ("good.obj", "eye = nan 0 1\n", "eye: expected 3 finite numbers; got 'nan 0 1'"),
    ("good.obj", "diffuse = 0.5 inf 0.5\n", "diffuse: expected 3 finite numbers >= 0; got '0.5 inf 0.5'"),
    ("good.obj", "specular = 0.5 -0.1 0.5\n", "specular: expected 3 finite numbers >= 0; got '0.5 -0.1 0.5'"),
    ("good.obj", "shininess = -1\n", "shininess: expected a finite number >= 0; got '-1'"),
    ("good.obj", "near = nan\n", "near: expected a finite number; got 'nan'"),
    ("good.obj", "size = 100000 8\n", "size: expected WIDTH HEIGHT of at most GL_MAX_RENDERBUFFER_SIZE"),
    ("good.obj", "size = 1e20 8\n", "size: expected WIDTH HEIGHT, integers >= 1; got '1e20 8'"),
    ("good.obj", "size = 64.5 8\n", "size: expected WIDTH HEIGHT, integers >= 1; got '64.5 8'"),
    ("good.obj", f"target = {_numbers(CAMERA.eye)}\n", "target: expected a point other than eye"),
    ("good.obj", f"up = {_numbers(2 * (CAMERA.eye - CAMERA.target))}\n",
     "up: expected a direction not parallel to target - eye"),
    ("good.obj", "up = 0 0 0\n", "up: expected a direction not parallel to target - eye"),
    ("good.obj", "near = 2\nfar = 1\n", "near, far: expected 0 < near < far"),
    ("good.obj", "fov_y = 180\n", "fov_y: expected degrees in (0, 180)"),
    ("good.obj", "light_count = 1e20\n", "light_count: expected an integer from 0 to 16; got '1e20'"),
    ("good.obj", "light_count = -2147483649\n", "light_count: expected an integer from 0 to 16"),
    ("good.obj", "model = 1 0 0 0  0 1 0 0  0 0 0 0  0 0 0 1\n", "model: expected an invertible upper 3x3"),
    ("good.obj", "model = 1 0 0 0  0 1 0 0  0 0 1 0  0 0 1 1\n", "model: expected an affine matrix"),
    ("good.obj", "light = 0 0 2  0 0 0  1 -1 1  0 0 0  1 0 0\n",
     f"line {SCENE_LINES + 1}: light: expected ambient, diffuse, specular >= 0 and attenuation >= 0"),
    ("good.obj", "light = 0 0 2  0 0 0  1 1 1  0 0 0  0 0 0\n", "not all zero"),
    ("good.obj", "light = nan 0 2  0 0 0  1 1 1  0 0 0  1 0 0\n", "light: expected 15 finite numbers"),
    # The options' keys: a spot follows its light, once; its axis is unit, its cone GL's.
    ("good.obj", "spot = 0 -1 0  0.9 0.95 2\nspot = 0 -1 0  0.9 0.95 2\n",
     f"line {SCENE_LINES + 2}: spot: expected right after a light line (one spot line each)"),
    ("good.obj", "spot = 0 -2 0  0.9 0.95 2\n", "spot: expected 6 numbers: a unit direction (3)"),
    ("good.obj", "spot = 0 -1 0  0.95 0.9 2\n", "cos outer <= cos inner in [0, 1]"),
    ("good.obj", "spot = 0 -1 0  0.9 0.95 200\n", "an exponent from 0 to 128; got '0 -1 0  0.9 0.95 200'"),
    ("good.obj", "exposure = 0\n", "exposure: expected a finite number > 0 and <= 65504; got '0'"),
    ("good.obj", "diffuse_map = {dir}/none.ppm\n", "diffuse_map: cannot open {dir}/none.ppm"),
    ("good.obj", "diffuse_map = {dir}/good.obj\n", "diffuse_map: {dir}/good.obj: expected a binary PPM (P6)"),
    ("good.obj", "diffuse_map = {dir}/short.ppm\n", "diffuse_map: {dir}/short.ppm: expected 4x4 texels; the file ends early"),
    ("bad_vt.obj", "", "face corner '1/7/1' names a vertex, texture coordinate or normal that is not there"),
])
def test_bad_input_exits_2_with_one_line_and_no_output(example, tmp_path, mesh, scene_extra, message):
    files = {
        "no_normals.obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        "out_of_range.obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 9//1\n",
        "no_faces.obj": "v 0 0 0\nvn 0 0 1\n",
        "good.obj": (MODELS / "quad.obj").read_text(),
        "bad_vt.obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/7/1 2/1/1 3/1/1\n",
    }
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    (tmp_path / "short.ppm").write_bytes(b"P6\n4 4\n255\n" + bytes(10))
    assert scene_text(tmp_path / mesh, "gl", "phong", lights(1)).count("\n") == SCENE_LINES
    for build in BUILDS:
        done, out = run(example[build], scene_text(tmp_path / mesh, build, "phong", lights(1),
                                                   scene_extra.format(dir=tmp_path)), tmp_path)
        assert done.returncode == 2, done.stderr
        lines = done.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith("phongpack_example: "), done.stderr
        assert message.format(dir=tmp_path) in lines[0]
        assert list(tmp_path.glob("out.pfm*")) == []  # no image, no temporary file


@pytest.mark.parametrize("frames", ["4294967297", "2147483648", "-1", "0", "1e3", "", "3x"])
def test_frames_takes_an_integer_from_1_to_int_max(example, tmp_path, frames):
    """--frames is range-checked before it becomes an int: 2^32 + 1 is not 1 frame."""
    done, out = run(example["gl"], scene_text(MODELS / "cube.obj", "gl", "phong", lights(1)), tmp_path,
                    "--frames", frames)
    assert done.returncode == 2, done.stdout + done.stderr
    assert done.stdout == ""
    assert done.stderr == f"phongpack_example: --frames: expected an integer from 1 to 2147483647; got '{frames}'\n"
    assert not out.exists()


def test_the_image_is_written_through_its_own_temporary_file(example, tmp_path):
    """The temporary name is unique (a file called OUT.pfm.tmp is the user's, left alone), the image
    gets the mode a new file gets under the umask (not mkstemp's 0600), and a path longer than any
    fixed buffer is written whole."""
    theirs = tmp_path / "out.pfm.tmp"
    theirs.write_text("mine")
    done, out = run(example["gl"], scene_text(MODELS / "cube.obj", "gl", "phong", lights(1)), tmp_path)
    assert done.returncode == 0, done.stderr
    assert theirs.read_text() == "mine"
    assert sorted(p.name for p in tmp_path.glob("out.pfm*")) == ["out.pfm", "out.pfm.tmp"]
    mask = os.umask(0)
    os.umask(mask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~mask
    assert read_pfm(out).shape == (HEIGHT, WIDTH, 3)

    deep = tmp_path.joinpath(*["d" * 200] * 6)  # about 1,200 characters
    deep.mkdir(parents=True)
    done, out = run(example["gl"], scene_text(MODELS / "cube.obj", "gl", "phong", lights(1)), deep)
    assert done.returncode == 0, done.stderr
    assert len(str(out)) > 1100
    assert read_pfm(out).shape == (HEIGHT, WIDTH, 3)
    assert sorted(p.name for p in deep.iterdir()) == ["out.pfm", "scene.txt"]


def test_an_output_folder_that_is_not_there_exits_2_and_leaves_nothing(example, tmp_path):
    scene = tmp_path / "scene.txt"
    scene.write_text(scene_text(MODELS / "cube.obj", "gl", "phong", lights(1)))
    out = tmp_path / "missing" / "out.pfm"
    done = subprocess.run([str(example["gl"]), str(scene), str(out)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert done.stderr.startswith(f"phongpack_example: output: cannot create a file next to {out} (")
    assert done.stderr.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.txt"]


def test_a_shader_that_does_not_compile_prints_its_log_and_exits_2(example, tmp_path):
    broken = tmp_path / "phong.frag"
    # The last assignment is the one compiled by default (the first sits under PP_REFLECTION).
    broken.write_text("o_color = vec5(".join((ROOT / "glsl" / "dist" / "330" / "phong.frag").read_text()
                                             .rsplit("o_color = vec4(", 1)))
    scene = scene_text(MODELS / "cube.obj", "gl", "phong", lights(1)).replace(
        str(ROOT / "glsl" / "dist" / "330" / "phong.frag"), str(broken))
    done, out = run(example["gl"], scene, tmp_path)
    assert done.returncode == 2
    assert "vec5" in done.stderr  # the driver's log
    assert done.stderr.splitlines()[-1] == f"phongpack_example: {broken}: does not compile (the log above)"
    assert not out.exists()


def test_more_lights_than_the_shader_holds_is_refused(example, tmp_path):
    small = tmp_path / "phong.frag"
    small.write_text((ROOT / "glsl" / "dist" / "330" / "phong.frag").read_text().replace(
        "#define MAX_LIGHTS 16", "#define MAX_LIGHTS 2", 1))
    scene = scene_text(MODELS / "cube.obj", "gl", "phong", lights(3)).replace(
        str(ROOT / "glsl" / "dist" / "330" / "phong.frag"), str(small))
    done, out = run(example["gl"], scene, tmp_path)
    assert done.returncode == 2
    assert done.stderr.strip() == f"phongpack_example: light: 3 light lines given but {small} holds 2 (its MAX_LIGHTS)"
    assert not out.exists()


# ------------------------------------------------------------------ docs/shaders.md's snippets

#: A fenced block in the docs taken from the program: the marker line, then the block.
DOCS_BLOCK = re.compile(r"<!-- examples/c/phongpack_example\.c \[docs:(\w+)\] -->\n```c\n(.*?)```", re.S)
SOURCE_REGION = re.compile(r"/\* \[docs:(\w+)\] \*/\n(.*?)/\* \[/docs\] \*/\n", re.S)


def source_regions(text: str) -> dict[str, str]:
    """Region name -> the source lines between its markers."""
    return {name: body for name, body in SOURCE_REGION.findall(text)}


def docs_blocks(text: str) -> dict[str, str]:
    """Region name -> the fenced block the docs show for it (each name once)."""
    found = DOCS_BLOCK.findall(text)
    names = [name for name, _ in found]
    assert len(names) == len(set(names)), f"a region shown twice: {names}"
    return dict(found)


def test_the_docs_c_snippets_are_the_programs_own_code():
    regions = source_regions(SOURCE.read_text())
    assert {"headers", "scene", "context", "compile", "target", "buffers", "matrices", "uniforms", "options",
            "draw", "lightblock"} <= set(regions)
    blocks = docs_blocks(DOCS.read_text())
    assert sorted(blocks) == sorted(regions)
    for name, body in regions.items():
        assert blocks[name] == body, f"docs/shaders.md's [docs:{name}] block differs from {SOURCE.name}"


def test_an_edited_region_shows_as_drift():
    text = SOURCE.read_text().replace("glEnable(GL_DEPTH_TEST);", "glEnable(GL_DEPTH_TEST); /* edited */", 1)
    regions = source_regions(text)
    blocks = docs_blocks(DOCS.read_text())
    assert [name for name in regions if blocks.get(name) != regions[name]] == ["draw"]


def test_the_readme_scene_runs_from_the_repository_root(example, tmp_path):
    """examples/c/scene.txt and scene-gles.txt (the README's commands), each with its build: the
    same image, lit, framed; the two files differ only in the shader folder (and their comment)."""
    gl_text, es_text = (EXAMPLE / "scene.txt").read_text(), (EXAMPLE / "scene-gles.txt").read_text()
    body = [line for line in gl_text.splitlines() if not line.startswith("#")]
    assert [line.replace("glsl/dist/330/", "glsl/dist/300es/") for line in body] == \
        [line for line in es_text.splitlines() if not line.startswith("#")]
    images = []
    for build, name in (("gl", "scene.txt"), ("gles", "scene-gles.txt")):
        out = tmp_path / f"{build}.pfm"
        done = subprocess.run([str(example[build]), str(EXAMPLE / name), str(out)], cwd=ROOT,
                              capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stderr
        images.append(read_pfm(out))
    assert np.array_equal(images[0], images[1])
    image = images[0]
    assert image.shape == (256, 256, 3)
    background = np.all(image == np.float32([0.02, 0.02, 0.03]), axis=-1)
    assert 0.2 < 1 - background.mean() < 0.8  # the torus covers part of the picture
    assert image[~background].max() > 0.5  # and is lit


def test_a_file_for_the_other_api_is_one_line(example, tmp_path):
    # The GLES build given the 330 files (and the GL build the 300 es ones): one line naming the
    # file and the folder to take, exit 2, no image; not a link error from the driver.
    for build, other in (("gles", "glsl/dist/300es/"), ("gl", "glsl/dist/330/")):
        wrong = "glsl/dist/330/" if build == "gles" else "glsl/dist/300es/"
        scene = (EXAMPLE / "scene.txt").read_text().replace("glsl/dist/330/", wrong)
        (tmp_path / "scene.txt").write_text(scene)
        out = tmp_path / "out.pfm"
        done = subprocess.run([str(example[build]), str(tmp_path / "scene.txt"), str(out)], cwd=ROOT,
                              capture_output=True, text=True, timeout=60)
        assert done.returncode == 2
        assert done.stderr.count("\n") == 1 and "blinn-phong.vert: expected a file opening with" in done.stderr
        assert other.rstrip("/") in done.stderr and not out.exists()


def test_no_egl_exits_1_with_one_line(example, tmp_path):
    """With no EGL driver to load (glvnd pointed at a vendor file that is not there): exit 1, no image."""
    env = {**os.environ, "__EGL_VENDOR_LIBRARY_FILENAMES": str(tmp_path / "no-vendor.json")}
    for build in BUILDS:
        (tmp_path / "scene.txt").write_text(scene_text(MODELS / "cube.obj", build, "phong", lights(1)))
        out = tmp_path / "out.pfm"
        done = subprocess.run([str(example[build]), str(tmp_path / "scene.txt"), str(out)], env=env,
                              capture_output=True, text=True, timeout=60)
        assert done.returncode == 1
        assert done.stderr.splitlines() == [done.stderr.strip()]
        assert done.stderr.startswith("phongpack_example: EGL: no display (eglInitialize failed")
        assert not out.exists()


#: The richer export the C program draws: a diffuse map, spot lights (light types) and the output
#: stage, with ACES and sRGB encoding compiled in.
RICH_OPTIONS = ("diffuse-map", "light-types", "output")
RICH_LIGHTS = (Light(position=np.array([2.0, 2.5, 3.0]), diffuse=np.array([0.9, 0.85, 0.8]),
                     attenuation=np.array([1.0, 0.05, 0.01])),
               Light(type="spot", position=np.array([-0.5, 2.5, 1.5]), direction=np.array([0.2, -1.0, -0.6]),
                     diffuse=np.array([1.5, 1.2, 0.6]), specular=np.array([1.0, 1.0, 0.8]), spot_cutoff=25.0,
                     spot_exponent=6.0, attenuation=np.array([1.0, 0.0, 0.02])),
               Light(type="spot", position=np.array([1.5, 0.5, 2.0]), direction=np.array([-0.6, -0.1, -1.0]),
                     diffuse=np.array([0.3, 0.5, 1.2]), spot_inner=8.0, spot_outer=20.0))


def rich_export(tmp_path: Path, build: str, variant: str) -> Path:
    """``phongpack export VARIANT --option diffuse-map --option light-types --option output
    --tone-map aces --encoding srgb`` for ``build``'s API: its program table."""
    from phongpack.cli import main

    out = tmp_path / f"export-{build}-{variant}"
    args = ["export", variant, "--out", str(out), "--api", build, "--tone-map", "aces", "--encoding", "srgb"]
    assert main(args + [w for o in RICH_OPTIONS for w in ("--option", o)]) == 0
    return out / f"{variant}.toml"


@pytest.mark.parametrize("variant", VARIANTS)
def test_the_c_program_draws_an_export_with_a_map_spots_and_the_output_stage(example, tmp_path, variant):
    """The export's two files, drawn by the C program (its texture upload, spot uniforms and
    exposure) == the harness drawing the export's program table, bit for bit, on both builds;
    and the harness's image passes check against the oracle, so the C image does too."""
    from dataclasses import replace

    from phongpack import Renderer
    from phongpack.model.program import load_program_table
    from phongpack.model.scene import Output
    from phongpack.verify.check import run_check

    scene = replace(harness_scene(RICH_LIGHTS), output=Output(exposure=1.4, tone_map="aces", encoding="srgb"))
    model = MODELS / "checker.obj"  # texture coordinates and a diffuse map (models/map.png)
    for build in BUILDS:
        table = rich_export(tmp_path, build, variant)
        spec, api = load_program_table(table)
        with Renderer(backend="egl", api=api) as r:
            loaded, frame = r.resolve(model, scene)
            assert loaded.materials[0].diffuse_map is not None and loaded.texcoords is not None
            expected, drawing = r.draw_frame(loaded, frame, spec)
            wanted = drawing.wanted[0]
            assert wanted.diffuse_map and wanted.light_types and wanted.output and wanted.tone_map == "aces"
            (result,) = run_check(r, loaded, frame, [variant], spec=spec, visibility_source="gpu")
            assert result.passed, (build, variant, result.gated_max_abs)
        ppm = scene_file.write_ppm(tmp_path / "map.ppm", loaded.materials[0].diffuse_map.pixels)
        text = scene_file.scene_text(model, spec.vertex, spec.fragment, scene, MATERIAL, diffuse_map=ppm)
        assert text.count("spot = ") == 2 and "exposure = 1.4" in text
        done, out = run(example[build], text, tmp_path)
        assert done.returncode == 0, done.stderr
        image = read_pfm(out)
        covered = expected[..., 3] > 0
        assert 0.2 < covered.mean() < 0.95
        differ = int(np.count_nonzero(np.any(image != expected[..., :3], axis=-1)))
        assert differ == 0, f"{build} {variant}: {differ} pixels differ from the harness"
        # The map, the spots and the stage all show: without any one the picture differs.
        for drop in ("exposure = 1.4\n", "diffuse_map = ", "spot = "):
            lines = [line for line in text.splitlines(keepends=True) if not line.startswith(drop)]
            done, out = run(example[build], "".join(lines), tmp_path)
            assert done.returncode == 0, done.stderr
            assert np.abs(read_pfm(out) - image).max() > 1e-2, (build, variant, drop)


def test_the_readme_rich_export_runs_from_the_repository_root(example, tmp_path):
    """examples/c/README.md's three commands for scene-rich.txt, with its build folder moved to a
    temporary one: the export, the map as a PPM, the program; a lit picture, ACES and sRGB keeping
    every value in [0, 1]."""
    from phongpack.cli import main

    readme = (EXAMPLE / "README.md").read_text()
    export = re.search(r"\.venv/bin/phongpack (export blinn-phong .*?)\n\s*\.venv/bin/python", readme, re.S).group(1)
    args = export.replace("\\\n", " ").split()
    assert args[:4] == ["export", "blinn-phong", "--out", "examples/c/build/rich"]
    args[3] = str(tmp_path / "rich")
    assert main(args[1:] if args[0] == "phongpack" else args) == 0
    assert "Image.open('models/checker map.png').convert('RGB').save('examples/c/build/map.ppm')" in readme
    from PIL import Image

    Image.open(MODELS / "checker map.png").convert("RGB").save(tmp_path / "map.ppm")
    text = (EXAMPLE / "scene-rich.txt").read_text().replace("examples/c/build/", f"{tmp_path}/")
    assert "examples/c/build/phongpack_example_gl examples/c/scene-rich.txt" in readme
    scene = tmp_path / "scene-rich.txt"
    scene.write_text(text)
    out = tmp_path / "checker.pfm"
    done = subprocess.run([str(example["gl"]), str(scene), str(out)], cwd=ROOT, capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    image = read_pfm(out)
    assert image.shape == (256, 256, 3) and np.isfinite(image).all()
    surface = np.any(image != np.array([0.02, 0.02, 0.03], dtype=np.float32), axis=-1)
    assert 0.2 < surface.mean() < 0.9 and image.max() <= 1.0 and image[surface].max() > 0.9


@pytest.mark.parametrize("variant", VARIANTS)
def test_the_ubo_builds_draw_the_rich_export_with_its_light_types(example, tmp_path, variant):
    """The rich export (map, spots, output stage) made with --lights ubo: the whole PPLights struct,
    light-type arrays included, uploaded; == the harness drawing that export, bit for bit."""
    from dataclasses import replace

    from phongpack import Renderer
    from phongpack.cli import main
    from phongpack.model.program import load_program_table
    from phongpack.model.scene import Output

    scene = replace(harness_scene(RICH_LIGHTS), output=Output(exposure=1.4, tone_map="aces", encoding="srgb"))
    model = MODELS / "checker.obj"
    for build, api in UBO_BUILDS.items():
        out = tmp_path / f"ubo-{build}-{variant}"
        args = ["export", variant, "--out", str(out), "--api", api, "--tone-map", "aces", "--encoding", "srgb",
                "--lights", "ubo"]
        assert main(args + [w for o in RICH_OPTIONS for w in ("--option", o)]) == 0
        spec, _ = load_program_table(out / f"{variant}.toml")
        with Renderer(backend="egl", api=api) as r:
            loaded, frame = r.resolve(model, scene)
            expected = r.render_frame(loaded, frame, spec)
        ppm = scene_file.write_ppm(tmp_path / "map.ppm", loaded.materials[0].diffuse_map.pixels)
        text = scene_file.scene_text(model, spec.vertex, spec.fragment, scene, MATERIAL, diffuse_map=ppm)
        done, pfm = run(example[build], text, tmp_path)
        assert done.returncode == 0, done.stderr
        image = read_pfm(pfm)
        assert 0.2 < (expected[..., 3] > 0).mean() < 0.95
        differ = int(np.count_nonzero(np.any(image != expected[..., :3], axis=-1)))
        assert differ == 0, f"{build} {variant}: {differ} pixels differ from the harness"
        # The spots show through the block: drawn as point lights (type 0), the picture differs.
        done, pfm = run(example[build], text.replace("spot = ", "# spot = "), tmp_path)
        assert done.returncode == 0, done.stderr
        assert np.abs(read_pfm(pfm) - image).max() > 1e-2, (build, variant)


def test_the_c_struct_is_the_std140_layout(tmp_path):
    """offsetof of each PPLights member, compiled from the program's own region, == the layout
    the harness packs (phongpack.model.lightblock, docs/shaders.md's table) at N = 16."""
    from phongpack.model.lightblock import light_block_layout, light_block_size

    region = source_regions(SOURCE.read_text())["lightblock"]
    struct = region[:region.index("} PPLights;") + len("} PPLights;")]
    fields = {"count": "u_light_count", "position": "u_light_position", "ambient": "u_light_ambient",
              "diffuse": "u_light_diffuse", "specular": "u_light_specular", "attenuation": "u_light_attenuation",
              "type": "u_light_type", "direction": "u_light_direction", "spot": "u_light_spot"}
    prints = "".join(f'    printf("{f} %zu\\n", offsetof(PPLights, {f}));\n' for f in fields)
    (tmp_path / "layout.c").write_text(
        "#include <stddef.h>\n#include <stdio.h>\ntypedef int GLint;\ntypedef float GLfloat;\n"
        f"#define MAX_SCENE_LIGHTS 16\n{struct}\nint main(void) {{\n{prints}"
        '    printf("size %zu\\n", sizeof(PPLights));\n    return 0;\n}\n')
    done = subprocess.run(["cc", "-std=c99", "-Wall", "-Werror", "-o", str(tmp_path / "layout"), str(tmp_path / "layout.c")],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    printed = dict(line.split() for line in subprocess.run([str(tmp_path / "layout")], capture_output=True,
                                                           text=True, check=True).stdout.splitlines())
    want = {m.name: m.offset for m in light_block_layout(16, True)}
    assert {fields[f]: int(v) for f, v in printed.items() if f != "size"} == want
    # The whole struct is the block with light types; the one without ends where `type` begins.
    assert int(printed["size"]) == light_block_size(16, True) == 2064
    assert int(printed["type"]) == light_block_size(16) == 1296


def test_the_ubo_build_refuses_a_light_type_block_of_another_size(example, tmp_path):
    # With light types, 10 lights take the 1296 bytes that 16 take without them: the program asks
    # the GL whether the block holds the type arrays, and refuses the block in one line.
    if "gl_ubo" not in example:
        pytest.fail("the UBO builds are missing from the example's Makefile")
    from phongpack.cli import main

    out = tmp_path / "t10"
    assert main(["export", "phong", "--out", str(out), "--lights", "ubo", "--option", "light-types",
                 "--max-lights", "10"]) == 0
    text = scene_file.scene_text(MODELS / "torus.obj", out / "phong.vert", out / "phong.frag",
                                 harness_scene(lights(2)), MATERIAL)
    done, image = run(example["gl_ubo"], text, tmp_path)
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip().endswith("phong.frag: uniform block PPLights is 1296 bytes; expected 2064 with light "
                                        "types (an export made with --max-lights 16)"), done.stderr
    assert not image.exists()


def test_the_arrays_build_refuses_a_block_and_renamed_names(example, tmp_path):
    # Files it cannot drive would draw the background alone, every uniform call a no-op.
    from phongpack.cli import main

    for args, message in ((["--lights", "ubo"], "its lights are the uniform block PPLights; draw it with the _ubo build"),
                          (["--rename", "u_light_count=uNumLights"],
                           "no uniform u_light_count; this program sets phongpack's own names")):
        out = tmp_path / args[0].strip("-")
        assert main(["export", "phong", "--out", str(out), *args]) == 0
        text = scene_file.scene_text(MODELS / "torus.obj", out / "phong.vert", out / "phong.frag",
                                     harness_scene(lights(2)), MATERIAL)
        done, image = run(example["gl"], text, tmp_path)
        assert done.returncode == 2 and message in done.stderr and done.stderr.count("\n") == 1, done.stderr
        assert not image.exists()
