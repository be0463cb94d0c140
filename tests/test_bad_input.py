"""Every bad input: one line on stderr naming the problem, exit 2, no traceback, no output file."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import numpy as np

from phongpack.cli import main
from phongpack.errors import PhongpackError

from conftest import GLSL, MODELS, ROOT

QUAD = str(MODELS / "quad.obj")


def run(args: list[str], capsys) -> tuple[int, str, str]:
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def scene_file(tmp_path: Path, text: str, name: str = "s.toml") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


LIGHT = 'position = [1.0, 1.0, 1.0]\n'

# (name, scene text or None, extra args, expected message fragment)
SCENE_CASES = [
    ("toml-syntax", "[camera\n", [], "not valid TOML"),
    ("unknown-section", "[lightz]\n", [], "lightz: unknown key; did you mean 'lights'?"),
    ("unknown-key", "[material]\nshinyness = 3.0\n", [], "material.shinyness: unknown key; did you mean 'shininess'?"),
    ("wrong-type", "[material]\ndiffuse = \"red\"\n", [], 'material.diffuse: expected 3 finite numbers >= 0; got "red"'),
    ("wrong-length", "[material]\ndiffuse = [1.0, 0.5]\n", [], "material.diffuse: expected 3 finite numbers >= 0; got [1.0, 0.5]"),
    ("bool-is-not-number", "[material]\nshininess = true\n", [], "material.shininess: expected a finite number >= 0; got true"),
    ("negative-shininess", "[material]\nshininess = -1.0\n", [], "material.shininess: expected a finite number >= 0; got -1.0"),
    ("nan-shininess", "[material]\nshininess = nan\n", [], "material.shininess: expected a finite number >= 0; got NaN"),
    ("inf-shininess", "[material]\nshininess = inf\n", [], "material.shininess: expected a finite number >= 0; got Infinity"),
    ("negative-attenuation", "[[lights]]\n" + LIGHT + "[[lights]]\n" + LIGHT + "[[lights]]\n" + LIGHT + "attenuation = [-1, 0, 0]\n", [],
     "lights[2].attenuation: expected 3 numbers >= 0, not all zero; got [-1, 0, 0]"),
    ("zero-attenuation", "[[lights]]\n" + LIGHT + "attenuation = [0, 0, 0]\n", [],
     "lights[0].attenuation: expected 3 numbers >= 0, not all zero; got [0, 0, 0]"),
    ("light-without-position", "[[lights]]\ndiffuse = [1, 1, 1]\n", [], "lights[0].position: required"),
    ("lights-not-array", "lights = 3\n", [], "lights: expected an array of tables"),
    ("light-unknown-key", "[[lights]]\n" + LIGHT + "colour = [1, 1, 1]\n", [], "lights[0].colour: unknown key"),
    ("width-zero", "[render]\nwidth = 0\n", [], "render.width: expected an integer from 1 to 16384; got 0"),
    ("height-float", "[render]\nheight = 10.5\n", [], "render.height: expected an integer from 1 to 16384; got 10.5"),
    ("width-above-limit", "[render]\nwidth = 20000\n", [], "render.width: expected an integer from 1 to 16384; got 20000"),
    ("fov-out-of-range", "[camera]\nfov_y = 180.0\n", [], "camera.fov_y: expected a finite number > 0 and < 180; got 180.0"),
    ("far-before-near", "[camera]\nnear = 1.0\nfar = 0.5\n", [], "camera.far: expected a finite number > 1; got 0.5"),
    ("eye-equals-target", "[camera]\neye = [0, 0, 0]\n", [], "camera.target: expected a point other than camera.eye"),
    ("up-parallel", "[camera]\nup = [0, 0, 1]\neye = [0, 0, 3]\n", [], "camera.up: expected a direction not parallel"),
    ("singular-matrix", "[model]\nmatrix = [[1,0,0,0],[0,0,0,0],[0,0,1,0],[0,0,0,1]]\n", [], "model.matrix: expected an invertible upper 3x3"),
    ("projective-matrix", "[model]\nmatrix = [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,1,1]]\n", [], "model.matrix: expected an affine matrix"),
    ("too-many-lights", ("[[lights]]\n" + LIGHT) * 17, [],
     "lights: 17 lights given but MAX_LIGHTS is 16; raise it with --max-lights 17"),
]


@pytest.mark.parametrize("name,text,extra,message", SCENE_CASES, ids=[c[0] for c in SCENE_CASES])
def test_bad_scene(tmp_path, capsys, name, text, extra, message):
    out = tmp_path / "out.png"
    code, stdout, err = run(["render", QUAD, "--scene", scene_file(tmp_path, text), "-o", str(out), *extra], capsys)
    assert code == 2
    assert message in err
    assert err.count("\n") == 1 and err.startswith("phongpack: error: ")
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [tmp_path / "s.toml"]  # no half-written output either


def test_bad_json_scene(tmp_path, capsys):
    code, _, err = run(["render", QUAD, "--scene", scene_file(tmp_path, "{\"camera\": ", "s.json"),
                        "-o", str(tmp_path / "o.png")], capsys)
    assert code == 2 and "not valid JSON" in err and err.count("\n") == 1


def test_json_scene_same_keys(tmp_path, capsys):
    path = scene_file(tmp_path, '{"material": {"shinyness": 2}}', "s.json")
    code, _, err = run(["render", QUAD, "--scene", path, "-o", str(tmp_path / "o.png")], capsys)
    assert code == 2 and "material.shinyness: unknown key; did you mean 'shininess'?" in err


def write(tmp_path: Path, name: str, data: str | bytes) -> str:
    path = tmp_path / name
    path.write_bytes(data.encode() if isinstance(data, str) else data)
    return str(path)


MODEL_CASES = [
    ("missing", None, "model file not found"),
    ("unparsable-ply", ("bad.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 9999\nproperty float x\nend_header\n\x00\x01"),
     "trimesh cannot load it as a mesh"),
    ("unknown-format", ("bad.xyz123", "hello"), "trimesh cannot load it as a mesh"),
    ("no-faces", ("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"), "no faces"),
    ("nan-vertex", ("nan.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n"), "1 vertices have NaN or Inf"),
    ("inf-vertex", ("inf.obj", "v inf 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n"), "1 vertices have NaN or Inf"),
]


@pytest.mark.parametrize("name,content,message", MODEL_CASES, ids=[c[0] for c in MODEL_CASES])
def test_bad_model(tmp_path, capsys, name, content, message):
    model = str(tmp_path / "nope.obj") if content is None else write(tmp_path, *content)
    out = tmp_path / "out.png"
    code, _, err = run(["render", model, "-o", str(out)], capsys)
    assert code == 2 and message in err and err.count("\n") == 1
    assert not out.exists()


def test_model_is_a_folder(tmp_path, capsys):
    code, _, err = run(["render", str(tmp_path), "-o", str(tmp_path / "o.png")], capsys)
    assert code == 2 and "model path is not a file" in err


def test_unreadable_model(tmp_path, capsys, monkeypatch):
    path = Path(write(tmp_path, "q.obj", (MODELS / "quad.obj").read_text()))
    real_open = Path.open

    # chmod 0 does not stop root (CI runs as root), so the permission error is simulated.
    def deny(self, *args, **kwargs):
        if self == path:
            raise PermissionError(13, "Permission denied")
        return real_open(self, *args, **kwargs)

    monkeypatch.setattr(Path, "open", deny)
    code, _, err = run(["render", str(path), "-o", str(tmp_path / "o.png")], capsys)
    assert code == 2 and "cannot read model file" in err


@pytest.mark.parametrize("size,message", [
    ("0x16", "expected WxH with positive integers"),
    ("16x-1", "expected WxH with positive integers"),
    ("abc", "expected WxH with positive integers"),
    ("16385x4", "--size width: expected an integer from 1 to 16384; got 16385"),
])
def test_bad_size(tmp_path, capsys, size, message):
    with pytest.raises(SystemExit) if "WxH" in message else _noop():
        code, _, err = run(["render", QUAD, "--size", size, "-o", str(tmp_path / "o.png")], capsys)
        assert code == 2 and message in err
    if "WxH" in message:
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1


class _noop:
    def __enter__(self):
        return self

    def __exit__(self, *a):
        return False


@pytest.mark.parametrize("out,message", [
    ("missing-dir/o.png", "output folder"),
    ("o.jpg", "unknown output extension '.jpg'; expected .png or .npy"),
    ("o", "unknown output extension '(none)'"),
])
def test_bad_output(tmp_path, capsys, out, message):
    code, _, err = run(["render", QUAD, "-o", str(tmp_path / out)], capsys)
    assert code == 2 and message in err
    assert list(tmp_path.iterdir()) == []


def test_existing_output_is_not_overwritten(tmp_path, capsys):
    out = tmp_path / "o.png"
    out.write_bytes(b"mine")
    code, _, err = run(["render", QUAD, "--size", "8x8", "-o", str(out)], capsys)
    assert code == 2 and "already exists; pass --overwrite" in err
    assert out.read_bytes() == b"mine"
    code, _, _ = run(["render", QUAD, "--size", "8x8", "--overwrite", "-o", str(out)], capsys)
    assert code == 0 and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_glsl_dir_without_expected_files(tmp_path, capsys):
    empty = tmp_path / "shaders"
    empty.mkdir()
    code, _, err = run(["render", QUAD, "--glsl-dir", str(empty), "-o", str(tmp_path / "o.png")], capsys)
    assert code == 2 and "missing gouraud.vert, gouraud.frag, phong.vert, phong.frag" in err
    code, _, err = run(["render", QUAD, "--glsl-dir", str(tmp_path / "nope"), "-o", str(tmp_path / "o.png")], capsys)
    assert code == 2 and "not a folder" in err


def test_glsl_dir_shader_that_fails_to_compile(tmp_path, capsys):
    glsl = tmp_path / "glsl"
    shutil.copytree(GLSL, glsl)
    frag = glsl / "phong.frag"
    lines = frag.read_text().splitlines()
    idx = max(i for i, line in enumerate(lines) if "o_color = vec4(" in line)  # the one compiled by default
    lines[idx] = "    o_color = vec4(result, 1.0)  // missing semicolon"
    frag.write_text("\n".join(lines) + "\n")
    out = tmp_path / "o.png"
    code, _, err = run(["render", QUAD, "--glsl-dir", str(glsl), "-o", str(out)], capsys)
    assert code == 2 and err.count("\n") == 1
    # Mesa reports it at the next token, the closing brace after the #endif: within three lines.
    assert any(f"{frag.resolve()}:{n}" in err for n in (idx + 1, idx + 2, idx + 3)), err
    assert not out.exists()


def test_max_lights_out_of_range(tmp_path, capsys):
    code, _, err = run(["render", QUAD, "--max-lights", "0", "-o", str(tmp_path / "o.png")], capsys)
    assert code == 2 and "--max-lights: expected an integer from 1 to" in err


def test_unknown_variant_is_a_usage_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["render", QUAD, "--shading", "toon", "-o", str(tmp_path / "o.png")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'toon'" in err and err.count("\n") == 1


@pytest.mark.slow  # runs another program (a subprocess or a -j worker pool)
def test_real_process_prints_one_line_and_no_traceback(tmp_path):
    bad = tmp_path / "s.toml"
    bad.write_text("[[lights]]\nposition = [0, 0, 1]\nattenuation = [-1, 0, 0]\n")
    result = subprocess.run([sys.executable, "-m", "phongpack", "render", QUAD, "--scene", str(bad), "-o",
                             str(tmp_path / "o.png")], capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 2
    assert result.stderr == ("phongpack: error: " + str(bad) + ": lights[0].attenuation: expected 3 numbers >= 0, "
                             "not all zero; got [-1, 0, 0]\n")
    assert "Traceback" not in result.stderr and not (tmp_path / "o.png").exists()


def test_lower_layers_name_fields_and_the_command_line_spells_flags(capsys):
    """No module below cli.py words a flag: the same error reads as a keyword from Python and
    as the command's own flag from the command line."""
    import re

    from phongpack import Renderer, Scene
    from phongpack.model.scene import Light

    lights = tuple(Light(position=np.array([float(i), 1.0, 2.0])) for i in range(17))
    with Renderer(backend="egl") as r:
        with pytest.raises(PhongpackError, match=r"raise it with max_lights=17$"):
            r.render(QUAD, Scene(lights=lights, width=8, height=8))
    assert flag_words_below_cli() == []


def flag_words_below_cli() -> list[str]:
    """file:line of every string literal (docstrings aside) below cli.py that words a flag."""
    import io
    import re
    import tokenize

    root = Path(__file__).resolve().parents[1] / "harness" / "phongpack"
    # cli.py is the command line; the plugin's flags are pytest's; dist.py parses its own arguments.
    own = {"cli.py", "pytest_plugin.py", "dist.py"}
    found = []
    for path in sorted(root.rglob("*.py")):
        if path.name in own:
            continue
        for tok in tokenize.generate_tokens(io.StringIO(path.read_text()).readline):
            text = tok.string
            if tok.type == tokenize.STRING and not text.lstrip("rbfRBF").startswith(('"""', "'''")) \
                    and re.search(r"(^|[\s'\"(])--[a-z]", text):
                found.append(f"{path.relative_to(root)}:{tok.start[0]}: {text[:60]}")
    return found


# Layers, lowest first: a module may import its own layer and those before it, never after.
LAYERS = [{"errors", "resources", "imageio", "libprivate", "choices"}, {"model"}, {"reference"}, {"gl"}, {"verify"}, {"cli", "pytest_plugin"}]


def test_layers_import_downward_only():
    import ast

    root = Path(__file__).resolve().parents[1] / "harness" / "phongpack"
    rank = {name: i for i, layer in enumerate(LAYERS) for name in layer}
    wrong = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).with_suffix("").parts
        if rel[-1] in ("__init__", "__main__") and len(rel) == 1:
            continue
        here = rank[rel[0]]
        tree = ast.parse(path.read_text())
        # Names imported for type hints only (under `if TYPE_CHECKING:`) are no dependency at run time.
        typing_only = {id(n) for block in ast.walk(tree) if isinstance(block, ast.If)
                       and getattr(block.test, "id", None) == "TYPE_CHECKING" for n in ast.walk(block)}
        for node in ast.walk(tree):
            if id(node) in typing_only:
                continue
            if isinstance(node, ast.ImportFrom) and node.level:  # relative: within phongpack
                # Resolve the relative import to phongpack's top-level name.
                base = list(rel[:-1])[: len(rel) - node.level]
                target = (base + (node.module.split(".") if node.module else []))[:1]
                if not target:
                    names = [a.name for a in node.names]
                    target = names[:1]
                if target and target[0] in rank and rank[target[0]] > here:
                    wrong.append(f"{'/'.join(rel)} imports {target[0]}")
    assert wrong == []


def test_memory_exhaustion_is_one_line_naming_what_to_lower(tmp_path, capsys, monkeypatch):
    import phongpack.verify.check as check

    def exhausted(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr(check, "PixelShader", exhausted)
    code = main(["check", str(MODELS / "sphere_low.obj"), "--size", "16x16"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "out of memory" in err and "--size" in err


def test_a_mesh_the_gl_cannot_hold_is_one_line(tmp_path, capsys, monkeypatch):
    import moderngl

    def refuse(*args, **kwargs):
        raise moderngl.Error("GL_OUT_OF_MEMORY")

    monkeypatch.setattr(moderngl.Context, "buffer", refuse)
    code = main(["render", str(MODELS / "sphere_low.obj"), "--size", "8x8", "-o", str(tmp_path / "o.png")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "80 triangles and 42 vertices need" in err and "GL_OUT_OF_MEMORY" in err
    assert not (tmp_path / "o.png").exists()


# --- [environment] and the optics keys of [material] ----------------------------------------------

SPHERE = str(MODELS / "sphere_low.obj")
FACES6 = '["px.png", "nx.png", "py.png", "ny.png", "pz.png", "nz.png"]'


def env_files(folder: Path) -> None:
    """Six 4 x 4 faces, an 8 x 8 one, a 4 x 2 one, a 2:1 equirect, a text file and a PNG whose
    header reads but whose data is cut off (what an environment's bad files look like)."""
    from PIL import Image

    for k, name in enumerate(("px", "nx", "py", "ny", "pz", "nz")):
        Image.fromarray(np.full((4, 4, 3), 40 * k, np.uint8)).save(folder / f"{name}.png")
    Image.fromarray(np.zeros((8, 8, 3), np.uint8)).save(folder / "big.png")
    Image.fromarray(np.zeros((2, 4, 3), np.uint8)).save(folder / "wide.png")
    Image.fromarray(np.zeros((4, 8, 3), np.uint8)).save(folder / "equirect.png")
    (folder / "notes.png").write_text("not an image\n")
    # The signature and IHDR (33 bytes) and IDAT's chunk header (8): Pillow opens it, decoding fails.
    (folder / "cut.png").write_bytes((folder / "pz.png").read_bytes()[:45])
    (folder / "face4100.png").write_bytes(png_header(4100, 4100))
    (folder / "equirect16k.png").write_bytes(png_header(16392, 8196))  # past Pillow's warning size
    (folder / "equirect20k.png").write_bytes(png_header(20000, 10000))  # past Pillow's refusal size


def png_header(width: int, height: int) -> bytes:
    """A PNG's signature, IHDR and an empty IDAT: what Pillow reads to open it (no texels)."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)) + chunk(b"IDAT", b"")


def faces(**swap: str) -> str:
    """The cube key with face ``name`` replaced by ``swap[name]``."""
    names = ["px", "nx", "py", "ny", "pz", "nz"]
    return "[" + ", ".join(f'"{swap.get(n, n + ".png")}"' for n in names) + "]"


# (name, scene text, expected message after "<scene>: "); {dir} is the scene's folder.
ENV_CASES = [
    ("ior-zero", "[material]\nior = 0\n",
     "material.ior: expected an index of refraction > 0: one number, or three (red, green, blue); got 0"),
    ("ior-negative-channel", "[material]\nior = [1.5, -1.0, 1.5]\n", "material.ior: expected an index of refraction > 0"),
    ("ior-two-numbers", "[material]\nior = [1.2, 1.3]\n",
     "material.ior: expected an index of refraction > 0: one number, or three (red, green, blue); got [1.2, 1.3]"),
    ("ior-bool", "[material]\nior = true\n", "material.ior: expected an index of refraction > 0"),
    ("reflectivity-negative", "[material]\nreflectivity = -0.1\n",
     "material.reflectivity: expected a finite number >= 0 and <= 1; got -0.1"),
    ("reflectivity-above-one", "[material]\nreflectivity = 1.5\n",
     "material.reflectivity: expected a finite number >= 0 and <= 1; got 1.5"),
    ("two-sources", '[environment]\nprocedural = "sky"\nequirect = "equirect.png"\n',
     "environment: expected exactly one of cube, equirect and procedural; got equirect and procedural"),
    ("no-source", "[environment]\nsize = 8\n",
     'environment: expected exactly one of cube, equirect and procedural; got none (procedural = "checker" is '
     'the default)\n'),
    ("background-only", "[environment]\nbackground = true\n",
     'environment: expected exactly one of cube, equirect and procedural; got none (procedural = "checker" is '
     'the default)\n'),
    ("unknown-procedural", '[environment]\nprocedural = "mirror"\n',
     "environment.procedural: expected one of 'checker', 'sky'; got \"mirror\""),
    *[(f"size-{label}", f'[environment]\nprocedural = "sky"\nsize = {value}\n',
       f"environment.size: expected texels per cube face side, an integer from 1 to 4096; got {shown}")
      for label, value, shown in (("zero", "0", "0"), ("5000", "5000", "5000"), ("fraction", "1.5", "1.5"),
                                  ("bool", "true", "true"))],
    ("cube-five-paths", '[environment]\ncube = ["px.png", "nx.png", "py.png", "ny.png", "pz.png"]\n',
     "environment.cube: expected six image paths [px, nx, py, ny, pz, nz] (GL's face order +x, -x, +y, -y, "
     "+z, -z); got 5 paths"),
    ("cube-not-a-list", '[environment]\ncube = "px.png"\n', 'environment.cube: expected six image paths'),
    ("face-not-a-string", "[environment]\ncube = " + faces(py="").replace('""', "3") + "\n",
     "environment.cube[2]: expected an image file path string; got 3"),
    ("face-missing", "[environment]\ncube = " + faces(ny="gone.png") + "\n",
     "environment.cube[3]: {dir}/gone.png: image not found"),
    ("face-is-a-folder", "[environment]\ncube = " + faces(nz=".") + "\n", "environment.cube[5]: {dir}: not a file"),
    ("faces-differ-in-size", "[environment]\ncube = " + faces(ny="big.png") + "\n",
     "environment.cube[3]: {dir}/big.png: expected 4 x 4 like environment.cube[0] (six faces of one size); got 8 x 8"),
    ("faces-not-square", "[environment]\ncube = " + faces(**{n: "wide.png" for n in ("px", "nx", "py", "ny", "pz", "nz")}) + "\n",
     "environment.cube[0]: {dir}/wide.png: expected a square face image; got 4 x 2"),
    ("face-is-text", "[environment]\ncube = " + faces(pz="notes.png") + "\n",
     "environment.cube[4]: {dir}/notes.png: not an image Pillow can read (expected PNG, JPEG or another image format)"),
    ("face-is-the-bundled-non-image", "[environment]\ncube = " + faces(px=str(MODELS / "not_an_image.png")) + "\n",
     f"environment.cube[0]: {MODELS / 'not_an_image.png'}: not an image Pillow can read"),
    ("equirect-not-2-to-1", '[environment]\nequirect = "px.png"\n',
     "environment.equirect: {dir}/px.png: expected an equirectangular image twice as wide as it is high (2:1); got 4 x 4"),
    ("equirect-is-text", '[environment]\nequirect = "notes.png"\n',
     "environment.equirect: {dir}/notes.png: not an image Pillow can read"),
    ("faces-too-large", "[environment]\ncube = " + faces(**{n: "face4100.png" for n in ("px", "nx", "py", "ny", "pz", "nz")}) + "\n",
     "environment.cube: faces of 4100 x 4100 texels; expected at most 4096 x 4096"),
    ("equirect-faces-too-large", '[environment]\nequirect = "equirect16k.png"\n',
     "environment.equirect: {dir}/equirect16k.png: a 16392 x 8196 image makes faces of 4098 texels, above 4096; "
     "give environment.size"),
    ("equirect-past-pillows-limit", '[environment]\nequirect = "equirect20k.png"\nsize = 4\n',
     "environment.equirect: {dir}/equirect20k.png: too large for Pillow to read (Image size (200000000 pixels) exceeds limit"),
    ("cube-size-disagrees", f"[environment]\ncube = {FACES6}\nsize = 8\n",
     "environment.size: expected the cube face images' own size 4 (or no size); got 8"),
    ("unknown-environment-key", '[environment]\nprocedural = "sky"\nsizes = 8\n',
     "environment.sizes: unknown key; did you mean 'size'?"),
    # Read past the header only when the environment is used: the same one line, naming the field.
    ("face-cut-short", "[environment]\ncube = " + faces(pz="cut.png") + "\n",
     "environment.cube[4]: {dir}/cut.png: cannot read cube face +z (image file is truncated"),
]

# Each command that reads a scene, with a mirror (the variant that samples the environment).
ENV_COMMANDS = {
    "render": lambda scene, out: ["render", SPHERE, "--scene", scene, "--shading", "mirror", "--size", "8x8", "-o", str(out / "o.png")],
    "check": lambda scene, out: ["check", SPHERE, "--scene", scene, "--shading", "mirror", "--size", "8x8",
                                 "--report", str(out / "report")],
    "compare": lambda scene, out: ["compare", SPHERE, "--scene", scene, "--shading", "mirror", "--tile", "8x8",
                                   "-o", str(out / "grid.png"), "--html", str(out / "grid.html")],
}


@pytest.mark.parametrize("command", sorted(ENV_COMMANDS))
@pytest.mark.parametrize("name,text,message", ENV_CASES, ids=[c[0] for c in ENV_CASES])
def test_bad_environment_or_optics(tmp_path, capsys, command, name, text, message):
    env_files(tmp_path)
    scene = scene_file(tmp_path, text)
    before = sorted(tmp_path.iterdir())
    code, _, err = run(ENV_COMMANDS[command](scene, tmp_path), capsys)
    assert code == 2
    assert err.startswith(f"phongpack: error: {scene}: {message.format(dir=tmp_path)}"), err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert sorted(tmp_path.iterdir()) == before  # no image, report folder or page left behind


def test_nan_ior_in_a_json_scene(tmp_path, capsys):
    # JSON has no NaN, but Python's reader (like many writers) takes the bare literal.
    scene = scene_file(tmp_path, '{"material": {"ior": [1.5, NaN, 1.5]}}', "s.json")
    code, _, err = run(["render", SPHERE, "--scene", scene, "--shading", "glass", "-o", str(tmp_path / "o.png")], capsys)
    assert code == 2 and err.count("\n") == 1
    assert f"{scene}: material.ior: expected an index of refraction > 0: one number, or three (red, green, blue); " \
           "got [1.5, NaN, 1.5]" in err
    assert not (tmp_path / "o.png").exists()


@pytest.mark.slow  # runs another program (a subprocess or a -j worker pool)
def test_a_big_equirect_is_read_without_pillows_warning(tmp_path):
    """Pillow warns on stderr past 89 million pixels; a 16k equirect is what the user asked for, so
    the one line stays one line (here the file's texels are cut off: the decode fails)."""
    env_files(tmp_path)
    scene = scene_file(tmp_path, '[environment]\nequirect = "equirect16k.png"\nsize = 4\n')
    result = subprocess.run([sys.executable, "-m", "phongpack", "render", SPHERE, "--scene", scene, "--shading", "mirror",
                             "--size", "8x8", "-o", str(tmp_path / "o.png")], capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 2
    assert result.stderr == (f"phongpack: error: {scene}: environment.equirect: {tmp_path}/equirect16k.png: cannot read "
                             "equirectangular image (image file is truncated)\n")
    assert not (tmp_path / "o.png").exists()


def test_a_bad_face_fails_even_where_the_variant_reads_no_environment(tmp_path, capsys):
    """The scene is checked when it loads: phong without reflectivity samples no environment, yet
    a face that is not an image is still the one line (not an image rendered as if it were fine)."""
    env_files(tmp_path)
    scene = scene_file(tmp_path, "[environment]\ncube = " + faces(nx="notes.png") + "\n")
    code, _, err = run(["render", SPHERE, "--scene", scene, "--size", "8x8", "-o", str(tmp_path / "o.png")], capsys)
    assert code == 2 and err.count("\n") == 1
    assert f"environment.cube[1]: {tmp_path}/notes.png: not an image" in err
    assert not (tmp_path / "o.png").exists()


def test_a_face_broken_after_the_scene_loaded_still_names_the_field(tmp_path):
    """A Python caller may load the scene, then the file changes: the decode names the field too."""
    from phongpack import Renderer, load_scene

    env_files(tmp_path)
    scene = load_scene(scene_file(tmp_path, f"[environment]\ncube = {FACES6}\n"))
    (tmp_path / "py.png").write_text("overwritten\n")
    with Renderer(backend="egl") as r, pytest.raises(PhongpackError) as exc:
        r.render(SPHERE, scene.with_size(8, 8), shading="mirror")
    assert str(exc.value) == (f"{tmp_path / 's.toml'}: environment.cube[2]: {tmp_path / 'py.png'}: cube face +y is "
                              "not an image Pillow can read (expected PNG, JPEG or another image format)")


def test_an_error_put_in_context_keeps_its_class_and_fields():
    from phongpack.errors import SceneError, WriteError, in_context, opt

    written = in_context(WriteError("/out/a.png", "No space left on device"), "case 'torus': ")
    assert type(written) is WriteError and written.path == "/out/a.png" and written.reason == "No space left on device"
    assert str(written) == "case 'torus': /out/a.png: cannot write (No space left on device)"
    scene = in_context(SceneError(f"{opt('size')}: expected WxH"), "case 'torus': ")
    assert type(scene) is SceneError and str(scene) == "case 'torus': size: expected WxH"
    assert opt("size") in ValueError.__str__(scene)  # unspelled: the command line spells it as its flag


def test_a_case_that_cannot_be_drawn_names_the_case(renderer, tmp_path):
    from phongpack.errors import MeshError
    from phongpack.verify.cases import load_cases, resolve_case

    cases = tmp_path / "cases.toml"
    cases.write_text('[[cases]]\nname = "gone"\nmodel = "gone.obj"\n')
    (tmp_path / "gone.obj").write_text((MODELS / "cube.obj").read_text())
    (case,) = load_cases(cases)
    (tmp_path / "gone.obj").unlink()  # after the cases file was read: the draw finds it gone
    with pytest.raises(MeshError, match=r"^case 'gone': .*gone\.obj: model file not found$"):
        resolve_case(renderer, case)
