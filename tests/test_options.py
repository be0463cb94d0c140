"""The surface options (PP_VERTEX_COLOR, PP_DIFFUSE_MAP, PP_SPECULAR_MAP, PP_EMISSION_MAP).

1. Every combination of options, in every variant, stage and target, passes glslangValidator
   (each pair of files linked), and each combination links on GL with exactly the interface its
   options declare.
2. On GL, each option multiplies exactly its terms of the equation (docs/equation.md, "Colour
   material"): a head-on triangle drawn into a 2x2 float target, every pixel compared with the
   value worked in float64 from the equation, and a check that the scene tells the rule from
   every other assignment of the factor to the terms.
3. With every option off the programs are the plain ones: bit-identical images and the same
   active interface as the pack's files before the options existed (tests/data/plain-330).
4. The harness side: drop-in files get the options that are on, a file without the option's
   #define line is refused in one line, renames accept the new names, notes skip them.
"""

from __future__ import annotations

import itertools
from dataclasses import replace
import shutil
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import moderngl
import numpy as np
import pytest

from phongpack import Renderer, Scene
from phongpack.errors import PhongpackError, ShaderError
from phongpack.gl.dist import TARGETS
from phongpack.gl.notes import unused_notes
from phongpack.gl.shaders import apply_defines
from phongpack.model.program import LIGHTING_OPTION_NAMES, OPTIONAL_NAMES, parse_interface
from phongpack.model.variants import LIT_VARIANTS, REFLECTING_VARIANTS, VARIANTS, Features

from conftest import GLSL, MODELS, ROOT, unbind_framebuffer

PLAIN = ROOT / "tests" / "data" / "plain-330"  # glsl/dist/330 as it was before the options
COMBINATIONS = [Features(*flags) for flags in itertools.product([False, True], repeat=4)]
TOL = 5e-5
#: Every combination of the lighting options (PP_LIGHT_TYPES, PP_FIXED_FUNCTION, PP_TWO_SIDED).
LIGHTINGS = [dict(zip(("light_types", "fixed_function", "two_sided"), flags))
             for flags in itertools.product([False, True], repeat=3)]


def label(f: Features) -> str:
    return "+".join(k[3:].lower() for k, v in f.defines().items() if v) or "plain"


def expected_names(f: Features) -> set[str]:
    """The optional names a program with options ``f`` declares (docs/shaders.md)."""
    names = {"a_texcoord"} if f.any_map else set()
    names |= {"a_color"} if f.vertex_color else set()
    names |= {n for n, on in (("u_diffuse_map", f.diffuse_map), ("u_specular_map", f.specular_map),
                              ("u_emission_map", f.emission_map)) if on}
    return names


# --- 1. every combination compiles ---------------------------------------------------------------


@pytest.mark.slow  # runs another program (a subprocess or a -j worker pool)
def test_glslang_validator_accepts_every_combination(tmp_path):
    exe = shutil.which("glslangValidator")
    assert exe is not None, "glslangValidator missing: make test installs glslang-tools"
    pairs = []
    # The lit variants with every combination of the four; phong and blinn-phong also with
    # PP_REFLECTION on (gouraud has no use for it).
    cases = [(t, f, v) for t, f, v in itertools.product(TARGETS, COMBINATIONS, LIT_VARIANTS)]
    cases += [(t, replace(f, reflection=True), v) for t, f, v in itertools.product(TARGETS, COMBINATIONS, REFLECTING_VARIANTS)]
    # Every combination of the three lighting options, with the surface options all off or all on.
    cases += [(t, replace(f, **lighting), v) for t, f, lighting, v in
              itertools.product(TARGETS, (COMBINATIONS[0], COMBINATIONS[-1]), LIGHTINGS[1:], LIT_VARIANTS)]
    for target, features, variant in cases:
        folder = tmp_path / target / label(features)
        folder.mkdir(parents=True, exist_ok=True)
        pair = []
        for stage in ("vert", "frag"):
            source = GLSL / "dist" / target / f"{variant}.{stage}"
            path = folder / f"{variant}.{stage}"
            path.write_text(apply_defines(source.read_text(), features.defines(), origin=str(source)))
            pair.append(path)
        pairs.append(pair)
    assert len(pairs) == 2 * 16 * 3 + 2 * 16 * 2 + 2 * 2 * 7 * 3

    def validate(pair):
        result = subprocess.run([exe, "-l", *map(str, pair)], capture_output=True, text=True)
        return pair, result

    with ThreadPoolExecutor(max_workers=4) as pool:
        failed = [f"{pair[0]}: {r.stdout}{r.stderr}" for pair, r in pool.map(validate, pairs) if r.returncode]
    assert failed == []


@pytest.mark.parametrize("variant", list(LIT_VARIANTS))
def test_each_lighting_combination_links_with_exactly_its_interface(renderer, variant):
    plain = set(renderer.program(variant))
    for lighting in LIGHTINGS:
        program = renderer.program(variant, features=Features(**lighting))
        names = {"u_light_type", "u_light_direction", "u_light_spot"} if lighting["light_types"] else set()
        if lighting["fixed_function"]:  # u_viewer replaces u_eye
            names |= {"u_light_model_ambient", "u_viewer"}
        if lighting["two_sided"]:
            names |= {f"u_back_material_{k}" for k in ("ambient", "diffuse", "specular", "shininess", "emission")}
        expected = (plain - {"u_eye"} if lighting["fixed_function"] else plain) | names
        assert set(program) == expected, lighting


@pytest.mark.parametrize("variant", list(LIT_VARIANTS))
def test_each_combination_links_with_exactly_its_interface(renderer, variant):
    plain = set(renderer.program(variant))
    assert not plain & set(OPTIONAL_NAMES)
    for features in COMBINATIONS:
        program = renderer.program(variant, features=features)
        assert set(program) == plain | expected_names(features), label(features)
        for name, location in (("a_texcoord", 2), ("a_color", 3)):
            if name in program:
                assert program[name].location == location


# --- 2. each option multiplies exactly its terms ------------------------------------------------

# A triangle over the whole 2x2 viewport (identity matrices: world = clip), lit by two lights.
CORNERS = np.array([[-1.0, -1.0, 0.0], [3.0, -1.0, 0.0], [-1.0, 3.0, 0.0]])
NORMAL = np.array([0.0, 0.0, 1.0])
EYE = np.array([0.2, -0.1, 2.5])
MATERIAL = {"ambient": [0.3, 0.25, 0.2], "diffuse": [0.7, 0.6, 0.5], "specular": [0.5, 0.55, 0.6],
            "shininess": 12.0, "emission": [0.05, 0.08, 0.02]}
LIGHTS = [
    {"position": [0.6, 0.4, 1.2], "ambient": [0.05, 0.04, 0.03], "diffuse": [0.9, 0.8, 0.7],
     "specular": [0.7, 0.8, 0.9], "attenuation": [1.0, 0.2, 0.1]},
    {"position": [-0.8, -0.3, 0.9], "ambient": [0.02, 0.03, 0.01], "diffuse": [0.3, 0.4, 0.6],
     "specular": [0.5, 0.4, 0.3], "attenuation": [1.0, 0.0, 0.3]},
]
# Vertex colour: an affine function of position, so its interpolation is exact.
C0, CX, CY = np.array([0.6, 0.5, 0.4]), np.array([0.1, -0.05, 0.02]), np.array([-0.08, 0.1, 0.05])
# 2x2 sRGB texels, rows from the bottom (GL's upload order); pixel (i, j) samples texel (i, j).
TEXELS = {
    "diffuse": [[40, 200, 120], [230, 90, 160], [150, 60, 250], [100, 180, 20]],
    "specular": [[250, 30, 140], [70, 220, 190], [180, 120, 50], [20, 160, 240]],
    "emission": [[90, 255, 10], [200, 40, 110], [30, 140, 220], [240, 70, 180]],
}
UNITS = {"diffuse": 0, "specular": 1, "emission": 2}
#: Which terms each factor multiplies (the rule under test).
RULE = {"C": ("ambient", "diffuse"), "T_d": ("ambient", "diffuse"), "T_s": ("specular",), "T_e": ("emission",)}


def srgb_to_linear(byte: np.ndarray) -> np.ndarray:
    c = np.asarray(byte, float) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def colour_at(p: np.ndarray) -> np.ndarray:
    return C0 + CX * p[0] + CY * p[1]


def sums(p: np.ndarray, m: dict, blinn: bool) -> tuple[np.ndarray, np.ndarray]:
    """The equation's two sums at p in float64: (ambient + attenuated diffuse, attenuated highlight)."""
    n = NORMAL
    v = (EYE - p) / np.linalg.norm(EYE - p)
    ambient_diffuse, specular = np.zeros(3), np.zeros(3)
    for s in LIGHTS:
        to_light = np.array(s["position"]) - p
        r = np.linalg.norm(to_light)
        l = to_light / r
        ndotl = n @ l
        if blinn:
            h = (l + v) / np.linalg.norm(l + v)
            spec = max(n @ h, 0.0) ** m["shininess"]
        else:
            spec = max((2.0 * ndotl * n - l) @ v, 0.0) ** m["shininess"]
        spec *= 1.0 if ndotl > 0 else 0.0
        k = s["attenuation"]
        att = 1.0 / (k[0] + k[1] * r + k[2] * r * r)
        ambient_diffuse += np.multiply(m["ambient"], s["ambient"]) + max(ndotl, 0.0) * np.multiply(
            m["diffuse"], s["diffuse"]) * att
        specular += spec * np.multiply(m["specular"], s["specular"]) * att
    return ambient_diffuse, specular


def apply(m: dict, factor: np.ndarray, terms) -> dict:
    m = dict(m)
    for term in terms:
        m[term] = np.multiply(m[term], factor)
    return m


#: The texels' linear values by the sRGB formula, (4, 3) float64 each.
FORMULA = {k: srgb_to_linear(v) for k, v in TEXELS.items()}


def expected(shading: str, f: Features, texels: dict, rule=RULE) -> np.ndarray:
    """(2, 2, 3) float64, row 0 at the bottom: the image the equation gives, worked by hand from
    the material, lights, vertex colours and the texels' linear values ``texels``."""
    blinn = VARIANTS[shading][2]
    base = {k: np.asarray(v, float) if k != "shininess" else v for k, v in MATERIAL.items()}
    out = np.zeros((2, 2, 3))
    for j, i in itertools.product(range(2), range(2)):
        p = np.array([-0.5 + i, -0.5 + j, 0.0])
        maps = {k: np.asarray(texels[k][2 * j + i], float) for k in TEXELS}
        if shading == "gouraud":  # C at the vertices, the sums interpolated, the maps per fragment
            b = np.array([1.0 - (p[0] + 1) / 4 - (p[1] + 1) / 4, (p[0] + 1) / 4, (p[1] + 1) / 4])
            corner = [sums(c, apply(base, colour_at(c), rule["C"]) if f.vertex_color else base, blinn)
                      for c in CORNERS]
            ambient_diffuse = sum(bk * ad for bk, (ad, _) in zip(b, corner))
            specular = sum(bk * sp for bk, (_, sp) in zip(b, corner))
            emission = base["emission"] * (maps["emission"] if f.emission_map else 1.0)
            out[j, i] = (emission + ambient_diffuse * (maps["diffuse"] if f.diffuse_map else 1.0)
                         + specular * (maps["specular"] if f.specular_map else 1.0))
            continue
        m = base
        for on, factor, key in ((f.vertex_color, colour_at(p), "C"), (f.diffuse_map, maps["diffuse"], "T_d"),
                                (f.specular_map, maps["specular"], "T_s"), (f.emission_map, maps["emission"], "T_e")):
            if on:
                m = apply(m, factor, rule[key])
        ambient_diffuse, specular = sums(p, m, blinn)
        out[j, i] = m["emission"] + ambient_diffuse + specular
    return out


def make_textures(ctx: moderngl.Context) -> dict[str, moderngl.Texture]:
    """The three 2x2 GL_SRGB8_ALPHA8 textures, nearest filtering; the caller releases them."""
    out = {}
    for key, texels in TEXELS.items():
        data = np.array([[*t, 255] for t in texels], dtype=np.uint8)
        out[key] = ctx.texture((2, 2), 4, data.tobytes(), internal_format=0x8C43)  # GL_SRGB8_ALPHA8
        out[key].filter = (moderngl.NEAREST, moderngl.NEAREST)
    return out


@pytest.fixture(scope="module")
def decoded(renderer) -> dict[str, np.ndarray]:
    """The texels as this GL's sRGB decode returns them, (4, 3) float32 each. llvmpipe
    approximates the sRGB curve (up to 1.2e-3 off at byte 218), so the equation is worked from
    what the shader is given; that decode itself is held to the formula within 1.5e-3."""
    ctx = renderer.ctx
    with ctx:
        program = ctx.program(
            vertex_shader="#version 330 core\nin vec2 p;\nvoid main() { gl_Position = vec4(p, 0.0, 1.0); }",
            fragment_shader="#version 330 core\nuniform sampler2D t;\nout vec4 o;\n"
                            "void main() { o = texelFetch(t, ivec2(gl_FragCoord.xy), 0); }")
        vbo = ctx.buffer(np.array([-1, -1, 3, -1, -1, 3], "f4").tobytes())
        vao = ctx.vertex_array(program, [(vbo, "2f", "p")])
        rb = ctx.renderbuffer((2, 2), components=4, dtype="f4")
        fbo = ctx.framebuffer(color_attachments=[rb])
        textures = make_textures(ctx)
        out = {}
        try:
            for key, tex in textures.items():
                tex.use(location=0)
                program["t"].value = 0
                fbo.use()
                vao.render(moderngl.TRIANGLES)
                rgba = np.frombuffer(fbo.read(components=4, dtype="f4"), dtype=np.float32).reshape(4, 4)
                out[key] = rgba[:, :3].copy()
        finally:
            unbind_framebuffer(ctx)
            for obj in (vao, vbo, fbo, rb, program, *textures.values()):
                obj.release()
    for key in TEXELS:
        np.testing.assert_allclose(out[key], FORMULA[key], atol=1.5e-3, rtol=0)
    return out


def draw(renderer: Renderer, program: moderngl.Program) -> np.ndarray:
    """(2, 2, 4) float32, row 0 at the bottom: the triangle drawn with ``program``."""
    ctx = renderer.ctx
    with ctx:
        mat4, mat3 = np.eye(4, dtype="f4").tobytes(), np.eye(3, dtype="f4").tobytes()
        values = {"u_model": mat4, "u_view": mat4, "u_projection": mat4, "u_normal_matrix": mat3,
                  "u_eye": EYE, "u_light_count": np.int32(len(LIGHTS)).tobytes()}
        values.update({f"u_material_{k}": v for k, v in MATERIAL.items()})
        for key in LIGHTS[0]:
            array = np.zeros((program["u_light_position"].array_length, 3))
            array[:len(LIGHTS)] = [s[key] for s in LIGHTS]
            values[f"u_light_{key}"] = array
        for name, value in values.items():
            if name in program:
                program[name].write(value if isinstance(value, bytes) else np.asarray(value, "f4").tobytes())
        texcoords = (CORNERS[:, :2] + 1.0) / 2.0
        colours = np.array([colour_at(c) for c in CORNERS])
        data = {"a_position": CORNERS, "a_normal": np.tile(NORMAL, (3, 1)), "a_texcoord": texcoords, "a_color": colours}
        buffers = {n: ctx.buffer(np.asarray(a, "f4").tobytes()) for n, a in data.items() if n in program}
        textures = make_textures(ctx)
        for key, unit in UNITS.items():
            if f"u_{key}_map" in program:
                textures[key].use(location=unit)
                program[f"u_{key}_map"].value = unit
        vao = ctx.vertex_array(program, [(buf, f"{len(data[n][0])}f", n) for n, buf in buffers.items()])
        rb = ctx.renderbuffer((2, 2), components=4, dtype="f4")
        fbo = ctx.framebuffer(color_attachments=[rb])
        try:
            fbo.use()
            fbo.clear(0.0, 0.0, 0.0, 0.0)
            vao.render(moderngl.TRIANGLES)
            return np.frombuffer(fbo.read(components=4, dtype="f4"), dtype=np.float32).reshape(2, 2, 4).copy()
        finally:
            unbind_framebuffer(ctx)
            for obj in (vao, fbo, rb, *buffers.values(), *textures.values()):
                obj.release()


SINGLE = [Features(vertex_color=True), Features(diffuse_map=True), Features(specular_map=True),
          Features(emission_map=True)]


@pytest.mark.parametrize("features", [Features(), *SINGLE, Features(True, True, True, True)], ids=label)
@pytest.mark.parametrize("shading", list(LIT_VARIANTS))
def test_each_option_multiplies_exactly_its_terms(renderer, decoded, shading, features):
    image = draw(renderer, renderer.program(shading, features=features))
    assert (image[..., 3] == 1.0).all()
    np.testing.assert_allclose(image[..., :3], expected(shading, features, decoded), atol=TOL, rtol=0)


@pytest.mark.parametrize("features", SINGLE, ids=label)
def test_the_scene_tells_each_rule_from_every_other(features):
    # The factor of the option on, assigned to any other set of terms, changes some pixel by far
    # more than TOL: so the comparison above pins the rule down, not just "some effect".
    key = {"vertex_color": "C", "diffuse_map": "T_d", "specular_map": "T_s", "emission_map": "T_e"}[
        next(k for k, v in vars(features).items() if v)]
    right = expected("phong", features, FORMULA)
    terms = ("ambient", "diffuse", "specular", "emission")
    for size in range(len(terms) + 1):
        for subset in itertools.combinations(terms, size):
            if set(subset) != set(RULE[key]):
                wrong = expected("phong", features, FORMULA, {**RULE, key: subset})
                assert np.abs(wrong - right).max() > 20 * TOL, (key, subset)


# --- 3. every option off: the plain programs ----------------------------------------------------


@pytest.mark.parametrize("shading", list(LIT_VARIANTS))
def test_options_off_render_bit_identical_to_the_plain_programs(renderer, shading):
    scene = Scene(width=24, height=24)
    for model in ("torus.obj", "sphere_low.obj"):
        old = renderer.render(MODELS / model, scene, vertex=PLAIN / f"{shading}.vert",
                              fragment=PLAIN / f"{shading}.frag")
        drop_in = renderer.render(MODELS / model, scene, vertex=GLSL / "dist" / "330" / f"{shading}.vert",
                                  fragment=GLSL / "dist" / "330" / f"{shading}.frag")
        source = renderer.render(MODELS / model, scene, shading=shading)
        assert (old[..., 3] == 1).sum() > 100
        assert np.array_equal(drop_in, old) and np.array_equal(source, old), model
    # The same active interface too: names, kinds, types, array lengths, locations.
    def interface(program):
        return {n: (type(program[n]).__name__, program[n].gl_type, program[n].array_length,
                    getattr(program[n], "location", None) if isinstance(program[n], moderngl.Attribute) else None)
                for n in program}

    plain = renderer.programs.get_files(PLAIN / f"{shading}.vert", PLAIN / f"{shading}.frag")
    new = renderer.programs.get_files(GLSL / "dist" / "330" / f"{shading}.vert",
                                      GLSL / "dist" / "330" / f"{shading}.frag")
    assert interface(new) == interface(plain)
    assert interface(renderer.program(shading)) == interface(plain)


# --- 4. the harness side ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def dist_renderer():
    r = Renderer(backend="egl", glsl_dir=GLSL / "dist" / "330")
    yield r
    r.release()


@pytest.mark.parametrize("shading", list(LIT_VARIANTS))
def test_drop_in_files_get_the_options_that_are_on(decoded, dist_renderer, shading):
    features = Features(True, True, True, True)
    program = dist_renderer.program(shading, features=features)
    surface = set(OPTIONAL_NAMES) - {"u_environment", "u_material_reflectivity"} - set(LIGHTING_OPTION_NAMES)
    assert set(program) == set(dist_renderer.program(shading)) | surface
    assert dist_renderer.program(shading, features=features) is program  # cached by its options
    np.testing.assert_allclose(draw(dist_renderer, program)[..., :3], expected(shading, features, decoded),
                               atol=TOL, rtol=0)
    # Drop-in files keep their own MAX_LIGHTS: only the options' lines were touched.
    assert program["u_light_position"].array_length == 16


def test_a_drop_in_file_without_the_options_define_is_refused(tmp_path):
    shutil.copytree(PLAIN, tmp_path / "old")  # a copy made before the options existed
    r = Renderer(backend="egl", glsl_dir=tmp_path / "old")
    try:
        assert set(r.program("phong")) >= {"a_position", "u_eye"}  # fine with every option off
        with pytest.raises(ShaderError) as info:
            r.program("phong", features=Features(diffuse_map=True))
    finally:
        r.release()
    message = str(info.value)
    assert "\n" not in message
    assert f"{(tmp_path / 'old' / 'phong.vert').resolve()}: no '#define PP_DIFFUSE_MAP ...' line" in message


def test_renames_accept_the_new_names_and_notes_skip_them(renderer):
    interface = parse_interface({"uniforms": {"u_diffuse_map": "uAlbedo"}, "attributes": {"a_texcoord": "aUV"}},
                                "program")
    assert interface.uniform("u_diffuse_map") == "uAlbedo" and interface.attribute("a_texcoord") == "aUV"
    with pytest.raises(PhongpackError, match=r"program\.uniforms: u_diffuse_map and u_specular_map would both"):
        parse_interface({"uniforms": {"u_diffuse_map": "u_specular_map"}}, "program")
    # A plain program has every option off: nothing to note. A program that drops u_eye is noted.
    assert unused_notes(renderer.program("phong"), "phong") == []
    assert unused_notes(renderer.program("phong", features=Features(diffuse_map=True)), "phong") == []
    notes = unused_notes(renderer.program("phong"), "phong", parse_interface({"uniforms": {"u_eye": "uE"}}, "p"))
    assert len(notes) == 1 and "u_eye (uE)" in notes[0] and "u_diffuse_map" not in notes[0]


def test_a_source_folder_without_the_options_draws_plain_and_refuses_an_option(renderer, tmp_path):
    # A source-layout folder from before the options: each file #includes the old self-contained text.
    (tmp_path / "chunks").mkdir()
    for name in ("gouraud.vert", "gouraud.frag", "phong.vert", "phong.frag"):
        lines = (PLAIN / name).read_text().splitlines()
        (tmp_path / "chunks" / f"{name}.glsl").write_text("\n".join(lines[1:]) + "\n")
        (tmp_path / name).write_text(f'{lines[0]}\n#include "chunks/{name}.glsl"\n')
    r = Renderer(backend="egl", glsl_dir=tmp_path)
    try:
        assert r.shaders.layout == "source"
        scene = Scene(width=16, height=16)
        for shading in LIT_VARIANTS:
            image = r.render(MODELS / "torus.obj", scene, shading=shading)
            assert np.array_equal(image, renderer.render(MODELS / "torus.obj", scene, shading=shading)), shading
        with pytest.raises(ShaderError) as info:
            r.program("phong", features=Features(vertex_color=True))
    finally:
        r.release()
    message = str(info.value)
    assert "\n" not in message and f"{tmp_path.resolve() / 'phong.vert'}: no '#define PP_VERTEX_COLOR ...' line" in message
