"""``export --lights ubo``: the light data as one std140 block (PPLights). Its layout is written
once (phongpack.model.lightblock) and held to the docs' table and to the GL's own offsets; the
harness fills it, so a UBO export draws the arrays export's pixels, and check passes on it."""

from __future__ import annotations

import re

import numpy as np
import pytest

from phongpack.cli import main
from phongpack.errors import PhongpackError, ShaderError
from phongpack.gl import uniforms as uniforms_module
from phongpack.gl.export import ExportSpec, light_limit, write_export
from phongpack.model.frame import resolve_frame
from phongpack.model.lightblock import (BLOCK_NAME, block_light_limit, light_block_layout, light_block_size,
                                        offset_table, pack_light_block)
from phongpack.model.program import Interface, load_program_table
from phongpack.model.scene import LIGHT_TYPE_CODES, scene_from_dict
from phongpack.model.variants import LIT_VARIANTS, variant_defines

from conftest import MODELS, ROOT


def light_scene(count: int, light_types: bool, width: int = 32, height: int = 24):
    """``count`` coloured, attenuated lights on a ring around the model (seeded); with
    ``light_types`` every third a directional light and every third a spot."""
    rng = np.random.default_rng(count)
    lights = []
    for i in range(count):
        angle = 2 * np.pi * i / count
        light = {"position": [2.5 * np.cos(angle), rng.uniform(-1.0, 2.0), 2.0 + np.sin(angle)],
                 "ambient": list(rng.uniform(0.0, 0.05, 3)), "diffuse": list(rng.uniform(0.2, 1.0, 3) / np.sqrt(count)),
                 "specular": list(rng.uniform(0.0, 1.0, 3)),
                 "attenuation": [1.0, float(rng.uniform(0.0, 0.2)), float(rng.uniform(0.0, 0.05))]}
        if light_types and i % 3 == 1:
            light = {"type": "directional", "direction": [-np.cos(angle), -0.5, -1.0], "diffuse": light["diffuse"]}
        elif light_types and i % 3 == 2:
            light.update(type="spot", direction=[-light["position"][0], -light["position"][1], -light["position"][2]],
                         spot_cutoff=30.0 + i % 20, spot_exponent=float(i % 4))
        lights.append(light)
    return scene_from_dict({"render": {"width": width, "height": height}, "lights": lights})


# ------------------------------------------------------------------ the layout, written once


def test_the_layout_is_std140s():
    # The count at 0 (12 bytes of padding), then each array of vec4-rounded elements; types last.
    layout = {m.name: (m.offset, m.stride, m.length) for m in light_block_layout(4, True)}
    assert layout == {"u_light_count": (0, 0, 1), "u_light_position": (16, 16, 4), "u_light_ambient": (80, 16, 4),
                      "u_light_diffuse": (144, 16, 4), "u_light_specular": (208, 16, 4),
                      "u_light_attenuation": (272, 16, 4), "u_light_type": (336, 16, 4),
                      "u_light_direction": (400, 16, 4), "u_light_spot": (464, 16, 4)}
    assert [m.name for m in light_block_layout(4)] == list(layout)[:6]
    assert (light_block_size(4), light_block_size(4, True), light_block_size(16)) == (336, 528, 1296)
    assert (block_light_limit(), block_light_limit(True)) == (204, 127)
    assert light_block_size(204) <= 16384 < light_block_size(205)
    assert light_block_size(127, True) <= 16384 < light_block_size(128, True)


def test_the_packing_puts_each_value_at_its_offset():
    scene = light_scene(3, True)
    lights = scene.lights
    data = pack_light_block(lights, 4, True)
    assert len(data) == light_block_size(4, True)
    words, ints = np.frombuffer(data, "<f4"), np.frombuffer(data, "<i4")
    assert ints[0] == 3 and not ints[1:4].any()  # the count, then std140's padding
    attrs = {"u_light_position": "position", "u_light_ambient": "ambient", "u_light_diffuse": "diffuse",
             "u_light_specular": "specular", "u_light_attenuation": "attenuation", "u_light_direction": "axis",
             "u_light_spot": "cone"}
    for member in light_block_layout(4, True):
        if member.stride == 0:
            continue
        elements = (words if member.glsl_type == "vec3" else ints)[member.offset // 4:][:16].reshape(4, 4)
        assert not elements[:, 3].any() and not elements[3].any()  # padding, and the slot past the count
        for i, light in enumerate(lights):
            if member.name == "u_light_type":
                assert elements[i, 0] == LIGHT_TYPE_CODES[light.kind] and not elements[i, 1:].any()
            else:
                np.testing.assert_array_equal(elements[i, :3], np.float32(getattr(light, attrs[member.name])))
    assert sorted({LIGHT_TYPE_CODES[light.kind] for light in lights}) == [0, 1, 2]
    # Without light types the block is the same bytes, cut before u_light_type.
    assert pack_light_block(lights, 4) == data[:light_block_size(4)]
    with pytest.raises(ValueError, match="3 lights do not fit a block of MAX_LIGHTS 2"):
        pack_light_block(lights, 2)


def test_the_docs_offset_table_is_the_packing_codes():
    docs = (ROOT / "docs" / "shaders.md").read_text()
    assert offset_table() in docs
    # The table's formulas at N = 4 are the layout's numbers.
    for line in offset_table().splitlines()[2:]:
        name = re.search(r"`\w+ (\w+)", line).group(1)
        offset = line.split("|")[2].strip()
        member = next(m for m in light_block_layout(4, True) if m.name == name)
        assert eval(offset.replace(" N", " * 4")) == member.offset, line  # "16 + 64 N" -> 16 + 64 * 4


def test_the_docs_show_the_pages_packing_as_it_is():
    # The C struct's region is held to the docs by tests/test_example_c.py; the page's here.
    source = (ROOT / "examples" / "webgl2" / "webgl2.js").read_text()
    body = re.search(r"// \[docs:lightblock\]\n(.*?)// \[/docs\]\n", source, re.S).group(1)
    docs = (ROOT / "docs" / "shaders.md").read_text()
    assert f"<!-- examples/webgl2/webgl2.js [docs:lightblock] -->\n```js\n{body}```" in docs
    assert docs.count(body) == 1 and "const at = 4 + 4 * (k * maxLights + i);" in body


@pytest.mark.parametrize("variant", LIT_VARIANTS)
@pytest.mark.parametrize("light_types", [False, True])
def test_the_gls_own_offsets_are_the_layouts(api_renderer, tmp_path, variant, light_types):
    # glGetActiveUniformsiv's GL_UNIFORM_OFFSET and GL_UNIFORM_ARRAY_STRIDE of each member, read
    # directly (light_block_of checks the same before a draw).
    r = api_renderer
    options = ("light-types",) if light_types else ()
    spec = ExportSpec(variant, r.api, max_lights=5, options=options, renames=(("u_light_diffuse", "lightColor"),),
                      lights="ubo")
    write_export(spec, tmp_path)
    program = r.programs.get_files(tmp_path / f"{variant}.vert", tmp_path / f"{variant}.frag")
    layout = light_block_layout(5, light_types)
    names = [("lightColor" if m.name == "u_light_diffuse" else m.name) + ("[0]" if m.stride else "") for m in layout]
    with r.ctx:
        gl = uniforms_module.gl_member_layout(r.gl.get_proc, program, names)
    block = program[BLOCK_NAME]
    assert block.size == light_block_size(5, light_types)
    assert [gl[n] for n in names] == [(block.index, m.offset, m.stride, m.length) for m in layout], gl


def test_a_block_in_another_order_is_refused_by_name(renderer, tmp_path):
    write_export(ExportSpec("phong", max_lights=4, lights="ubo"), tmp_path)
    frag = tmp_path / "phong.frag"
    text = frag.read_text()
    a = re.search(r"\n( +vec3 u_light_position\[MAX_LIGHTS\];[^\n]*)", text).group(1)
    b = re.search(r"\n( +vec3 u_light_ambient\[MAX_LIGHTS\];[^\n]*)", text).group(1)
    frag.write_text(text.replace(a, "@").replace(b, a).replace("@", b))
    scene = light_scene(2, False)
    with pytest.raises(ShaderError, match=r"uniform block PPLights: u_light_position: the GL puts it at byte 80 "
                                          r"\(array stride 16\); phongpack's std140 layout at byte 16"):
        renderer.render(MODELS / "torus.obj", scene, program=tmp_path / "phong.toml")


# ------------------------------------------------------------------ the export draws the arrays' pixels


def _pair(r, tmp_path, variant: str, n: int, light_types: bool, renames=()):
    """The arrays and the UBO export of ``variant`` at MAX_LIGHTS ``n``: their program specs."""
    options = ("light-types",) if light_types else ()
    out = []
    for lights in ("arrays", "ubo"):
        folder = tmp_path / f"{variant}-{n}-{int(light_types)}-{lights}"
        names = tuple((o, y) for o, y in renames if lights == "ubo" or o != BLOCK_NAME)  # no block in the arrays
        write_export(ExportSpec(variant, r.api, max_lights=n, options=options, renames=names, lights=lights), folder)
        spec, api = load_program_table(folder / f"{variant}.toml")
        assert api == r.api
        out.append(spec)
    return out


def _draw_both(r, tmp_path, variant, n, count, light_types, renames=()):
    arrays, ubo = _pair(r, tmp_path, variant, n, light_types, renames)
    loaded, _ = r.resolve(MODELS / "torus.obj", light_scene(1, False))
    frame = resolve_frame(loaded, light_scene(count, light_types), max(n, count))
    a, b = r.render_spec(loaded, frame, arrays), r.render_spec(loaded, frame, ubo)
    return a, b


@pytest.mark.parametrize("variant", LIT_VARIANTS)
def test_a_ubo_export_draws_the_arrays_exports_pixels(api_renderer, tmp_path, variant):
    # The fast tier's share: 4 lights with light types, renamed block and members; 3 lights in a
    # block of 16 (the slots past the count are read by no one, and zero).
    r = api_renderer
    renames = ((BLOCK_NAME, "Lights"), ("u_light_position", "lightPos"), ("u_light_count", "lightCount"))
    a, b = _draw_both(r, tmp_path, variant, 4, 4, True, renames)
    assert 0.2 < (a[..., 3] > 0).mean() and a[..., :3].max() > 0.1  # lit, not only emission
    np.testing.assert_array_equal(b, a)
    # The block's members count as read (no "does not use" note), under the app's names.
    assert r.last.members[0] >= {"Lights", "lightPos", "lightCount", "u_light_type", "u_light_spot"}
    a, b = _draw_both(r, tmp_path, variant, 16, 3, False)
    np.testing.assert_array_equal(b, a)


@pytest.mark.slow
@pytest.mark.parametrize("light_types", [False, True])
@pytest.mark.parametrize("variant", LIT_VARIANTS)
def test_a_ubo_export_draws_the_arrays_pixels_at_every_light_count(api_renderer, tmp_path, variant, light_types):
    # 1, 4, 16 and the arrays' own limit (44 on GL, 38 on ES; 28 and 24 with light types), every slot in use.
    r = api_renderer
    for n in (1, 4, 16, light_limit(r.api, light_types=light_types)):
        a, b = _draw_both(r, tmp_path, variant, n, n, light_types)
        assert a[..., :3].max() > 0.05, n
        np.testing.assert_array_equal(b, a, err_msg=f"{variant} {n} lights, light types {light_types}")


@pytest.mark.slow
@pytest.mark.parametrize("light_types", [False, True])
@pytest.mark.parametrize("variant", LIT_VARIANTS)
def test_a_ubo_export_at_its_limit_draws_the_packs_pixels(api_renderer, tmp_path, variant, light_types):
    # 204 lights (127 with light types): past what arrays may hold on every GL, so the pack's own
    # program at that MAX_LIGHTS (llvmpipe's uniform storage holds it) is the reference.
    r = api_renderer
    n = block_light_limit(light_types)
    options = ("light-types",) if light_types else ()
    spec = ExportSpec(variant, r.api, max_lights=n, options=options, lights="ubo")
    write_export(spec, tmp_path)
    ubo, _ = load_program_table(tmp_path / f"{variant}.toml")
    pack = r.programs.get(r.shaders, variant, {**variant_defines(variant, None, n), **spec.features().defines()})
    loaded, _ = r.resolve(MODELS / "torus.obj", light_scene(1, False))
    frame = resolve_frame(loaded, light_scene(n, light_types), n)
    expected = r.render_frame(loaded, frame, pack)
    assert expected[..., :3].max() > 0.05
    np.testing.assert_array_equal(r.render_spec(loaded, frame, ubo), expected)


def test_check_passes_on_a_ubo_export_and_its_table_round_trips(tmp_path, capsys):
    folder = tmp_path / "e"
    assert main(["export", "blinn-phong", "--lights", "ubo", "--max-lights", "8", "--option", "light-types",
                 "--rename", "PPLights=SceneLights", "--out", str(folder)]) == 0
    table = (folder / "blinn-phong.toml").read_text()
    assert 'lights = "ubo"' in table and 'PPLights = "SceneLights"' in table
    command = "phongpack export blinn-phong --api gl --max-lights 8 --lights ubo --option light-types"
    assert table.splitlines()[0].endswith(command + " --rename PPLights=SceneLights")
    frag = (folder / "blinn-phong.frag").read_text()
    assert "layout(std140) uniform SceneLights {" in frag and "PP_LIGHTS_UBO" not in frag
    assert not re.search(r"^uniform \w+ u_light_", frag, re.M)  # every light member is in the block
    assert main(["export", "--check", str(folder)]) == 0
    (folder / "cases.toml").write_text('[defaults]\nsize = "40x32"\nprogram = "blinn-phong.toml"\n\n'
                                       f'[[cases]]\nname = "torus"\nmodel = "{MODELS / "torus.obj"}"\n')
    capsys.readouterr()
    assert main(["check", str(MODELS / "torus.obj"), "--program", str(folder / "blinn-phong.toml"),
                 "--size", "40x32"]) == 0
    assert main(["check", str(folder / "cases.toml")]) == 0
    out = capsys.readouterr().out
    assert "pass" in out and "does not use" not in out, out
    # The arrays export writes no lights line: the tables of earlier exports stay as they were.
    assert main(["export", "phong", "--out", str(tmp_path / "a")]) == 0
    assert not re.search(r"(?m)^lights", (tmp_path / "a" / "phong.toml").read_text())


@pytest.mark.parametrize("args, message", [
    (["phong", "--lights", "ubo", "--max-lights", "0"], "--max-lights: expected an integer from 1 to 204 (the "
     "PPLights block takes 16 + 80 bytes a light, and GL_MAX_UNIFORM_BLOCK_SIZE is 16384 bytes on every OpenGL 3.3)"),
    (["phong", "--lights", "ubo", "--max-lights", "205"], "expected an integer from 1 to 204"),
    (["gouraud", "--lights", "ubo", "--api", "gles", "--max-lights", "128", "--option", "light-types"],
     "--max-lights: expected an integer from 1 to 127 (the PPLights block takes 16 + 128 bytes a light with "
     "light-types, and GL_MAX_UNIFORM_BLOCK_SIZE is 16384 bytes on every OpenGL ES 3.0); got 128"),
    (["phong", "--max-lights", "45"], "expected an integer from 1 to 44 (the uniform storage every OpenGL 3.3"),
    (["glass", "--lights", "ubo"], "--lights ubo: glass shows the environment and reads no lights"),
    (["phong", "--rename", "PPLights=Lights"], "the export has no PPLights (it comes with --lights ubo)"),
    (["phong", "--lights", "ubo", "--rename", "PPLights=u_eye"], "the program already uses u_eye"),
])
def test_bad_lights_input_is_one_line_and_writes_nothing(tmp_path, capsys, args, message):
    out = tmp_path / "out"
    assert main(["export", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not out.exists()


def test_an_unknown_layout_is_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit:
        main(["export", "phong", "--lights", "blocks", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert exit.value.code == 2 and err.count("\n") == 1 and "--lights: invalid choice: 'blocks'" in err, err
    assert not (tmp_path / "out").exists()
    with pytest.raises(PhongpackError, match=r"lights: expected one of arrays, ubo; got 'blocks'"):
        ExportSpec("phong", lights="blocks").features()


def test_a_scene_with_more_lights_than_the_block_is_refused(renderer, tmp_path):
    from phongpack.errors import SceneError

    write_export(ExportSpec("phong", max_lights=2, lights="ubo"), tmp_path)
    with pytest.raises(SceneError, match=r"lights: 3 lights given but phong.vert \+ phong.frag holds 2"):
        renderer.render(MODELS / "torus.obj", light_scene(3, False), program=tmp_path / "phong.toml")


def test_the_arrays_programs_have_no_block(renderer):
    # The pack's own programs read the arrays: PP_LIGHTS_UBO is 0 unless an export sets it.
    program = renderer.program("phong")
    with renderer.ctx:
        assert uniforms_module.light_block_of(renderer.gl.get_proc, program, Interface(), "phong") is None
    assert "u_light_position" in set(program) and BLOCK_NAME not in set(program)


@pytest.mark.parametrize("variant", LIT_VARIANTS)
def test_a_ubo_export_with_every_option_draws_the_arrays_pixels(api_renderer, tmp_path, variant):
    # The block beside every other option the variant takes (maps, two-sided, fixed-function ...).
    from conftest import option_scene
    from test_export import combinations

    r = api_renderer
    combo = max(combinations(variant), key=len)
    images = []
    for lights in ("arrays", "ubo"):
        spec = ExportSpec(variant, r.api, max_lights=4, options=combo, lights=lights)
        write_export(spec, tmp_path / lights)
        program, _ = load_program_table(tmp_path / lights / f"{variant}.toml")
        loaded, frame = r.resolve(MODELS / "scene.glb", option_scene(variant, spec.features(), 24, 20))
        images.append(r.render_frame(loaded, frame, program))
    assert "light-types" in combo and images[0][..., :3].max() > 0.05
    np.testing.assert_array_equal(images[1], images[0], err_msg=str(combo))
