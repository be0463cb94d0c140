"""The shader pack: drop-in copies, glslangValidator, the documented interface, includes, defines."""

from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
import pytest
import trimesh

from phongpack import Renderer, Scene
from phongpack.gl.dist import build, drift
from phongpack.errors import ShaderError
from phongpack.gl.shaders import (DEFAULT_MAX_LIGHTS, VARIANTS, apply_defines, open_shader_folder, program_sources,
                               resolve_includes, variant_defines)

from conftest import GLSL, MODELS, ROOT, model_options, scene_options

GL_TYPES = {"vec2": 0x8B50, "vec3": 0x8B51, "vec4": 0x8B52, "mat3": 0x8B5B, "mat4": 0x8B5C, "float": 0x1406, "int": 0x1404,
            "sampler2D": 0x8B5E, "samplerCube": 0x8B60}


def test_checked_in_copies_match_sources():
    assert drift(GLSL, GLSL / "dist") == []
    assert sorted(build(GLSL)) == sorted(f"{t}/{v}.{s}" for t in ("330", "300es") for v in VARIANTS for s in ("vert", "frag"))


def test_copies_are_self_contained_with_the_right_header():
    for rel, text in build(GLSL).items():
        assert "#include" not in text and "#line" not in text
        first = text.splitlines()[:3]
        if rel.startswith("300es/"):
            assert first == ["#version 300 es", "precision highp float;", "precision highp int;"]
        else:
            assert first[0] == "#version 330 core"


def test_drift_is_detected(tmp_path):
    shutil.copytree(GLSL, tmp_path / "glsl")
    (tmp_path / "glsl" / "chunks" / "lighting.glsl").write_text(
        (GLSL / "chunks" / "lighting.glsl").read_text().replace("PP_EPS)", "PP_EPS * 2.0)"))
    assert "330/phong.frag" in drift(tmp_path / "glsl", tmp_path / "glsl" / "dist")


@pytest.mark.parametrize("path", sorted((GLSL / "dist").glob("*/*")), ids=lambda p: f"{p.parent.name}/{p.name}")
def test_glslang_validator_accepts_every_copy(path):
    exe = shutil.which("glslangValidator")
    assert exe is not None, "glslangValidator missing: make test installs glslang-tools"
    result = subprocess.run([exe, str(path)], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def parse_interface_table() -> dict[str, tuple[str, int | None, str]]:
    """name -> (kind, location, type) from the table in docs/shaders.md."""
    rows = {}
    for line in (ROOT / "docs" / "shaders.md").read_text().splitlines():
        m = re.match(r"\| `(\w+)` \| (attribute|uniform) \|\s*(\d*)\s*\| `([\w\[\]]+)` \|", line)
        if m:
            rows[m.group(1)] = (m.group(2), int(m.group(3)) if m.group(3) else None, m.group(4))
    return rows


@pytest.mark.parametrize("options", ["off", "on", "fixed-function"])
@pytest.mark.parametrize("variant", list(VARIANTS))
def test_program_interface_matches_docs(renderer, variant, options):
    from phongpack.model.program import ENVIRONMENT_ONLY, LIGHTING_OPTION_NAMES, OPTIONAL_NAMES, expected_names
    from phongpack.model.scene import Material
    from phongpack.model.variants import ENVIRONMENT_VARIANTS, variant_features

    table = parse_interface_table()
    from phongpack.model.program import OUR_ATTRIBUTES, OUR_UNIFORMS

    assert set(table) == set(OUR_UNIFORMS) | set(OUR_ATTRIBUTES)  # one row per name of ours
    on = options == "on"
    # What the harness compiles: every option on where the variant takes it (variant_features):
    # "on" the surface options with light types and two-sided lighting, "fixed-function" every
    # lighting option and no surface option (that model has no reflection).
    ff = options == "fixed-function"
    lighting = scene_options(on or ff, ff)
    features = variant_features(variant, model_options(on), Material(reflectivity=1.0 if on else 0.0), lighting)
    if variant in ENVIRONMENT_VARIANTS:  # the environment variants: their own short list, options or not
        uniforms, attributes = expected_names(variant)
        table = {k: v for k, v in table.items() if k in uniforms + attributes}
    else:
        table = {k: v for k, v in table.items() if k not in ENVIRONMENT_ONLY}
        if ff:  # the plain interface and every lighting option's names; u_viewer replaces u_eye
            table = {k: v for k, v in table.items()
                     if (k not in OPTIONAL_NAMES or k in LIGHTING_OPTION_NAMES) and k != "u_eye"}
        elif not on:  # the plain interface: the table without the options' names
            table = {k: v for k, v in table.items() if k not in OPTIONAL_NAMES}
        else:  # every option on but the fixed-function model, and those the variant does not read
            from phongpack.model.options import OPTIONS

            off = {n for o in OPTIONS if o.feature == "fixed_function" or (o.variants and variant not in o.variants)
                   for n in o.names}
            table = {k: v for k, v in table.items() if k not in off}
    program = renderer.program(variant, features=features)
    active = {}
    for name in program:
        member = program[name]
        kind = type(member).__name__.lower()
        active[name] = (kind, getattr(member, "location", None) if kind == "attribute" else None,
                        member.gl_type, member.array_length)
    assert set(active) == set(table)
    for name, (kind, location, gl_type) in table.items():
        base, _, arr = gl_type.partition("[")
        length = DEFAULT_MAX_LIGHTS if arr == "MAX_LIGHTS]" else 1
        assert active[name] == (kind, location, GL_TYPES[base], length), name


def test_includes_are_resolved_once_with_line_directives():
    src = resolve_includes(GLSL / "gouraud.vert", root=GLSL)
    names = [p.name for p in src.files]
    assert names == ["gouraud.vert", "transform.glsl", "lighting.glsl", "common.glsl", "material.glsl"]
    assert src.text.count("vec3 pp_safe_normalize(") == 1
    assert "#line 10001 1" in src.text and "#line 30001 3" in src.text


def test_include_depth_is_capped(tmp_path):
    (tmp_path / "a.glsl").write_text('#include "a2.glsl"\n')
    (tmp_path / "a2.glsl").write_text("// leaf\n")
    for i in range(12):
        (tmp_path / f"n{i}.glsl").write_text(f'#include "n{i + 1}.glsl"\n')
    (tmp_path / "n12.glsl").write_text("// leaf\n")
    assert "leaf" in resolve_includes(tmp_path / "a.glsl").text
    with pytest.raises(ShaderError, match="nested deeper than 8"):
        resolve_includes(tmp_path / "n0.glsl")


def test_missing_include_names_file_and_line(tmp_path):
    (tmp_path / "x.vert").write_text('#version 330 core\n\n#include "nope.glsl"\n')
    with pytest.raises(ShaderError, match=r"x\.vert:3: #include \"nope\.glsl\" not found"):
        resolve_includes(tmp_path / "x.vert")


def test_defines_override_existing_lines_only():
    text = "#define MAX_LIGHTS 16\n#define MAX_LIGHTS_X 2\nfloat MAX_LIGHTSy;\n"
    out = apply_defines(text, {"MAX_LIGHTS": 32})
    assert out == "#define MAX_LIGHTS 32\n#define MAX_LIGHTS_X 2\nfloat MAX_LIGHTSy;\n"
    with pytest.raises(ShaderError, match="no '#define NOPE"):
        apply_defines(text, {"NOPE": 1})


def test_variant_defines():
    assert variant_defines("gouraud", None, 16) == {"PP_SPECULAR_BLINN": 1, "MAX_LIGHTS": 16}
    phong_highlight = variant_defines("gouraud", "phong", 16)
    assert phong_highlight["PP_SPECULAR_BLINN"] == 0
    assert variant_defines("phong", None, 4)["PP_SPECULAR_BLINN"] == 0
    assert variant_defines("blinn-phong", None, 4)["PP_SPECULAR_BLINN"] == 1
    v, f = program_sources(GLSL, "phong", variant_defines("phong", None, 24))
    assert "#define MAX_LIGHTS 24" in f.text and "#define PP_SPECULAR_BLINN 0" in f.text


def test_programs_are_cached(renderer):
    assert renderer.program("phong") is renderer.program("phong")
    assert renderer.program("phong") is not renderer.program("blinn-phong")
    assert renderer.program("gouraud") is not renderer.program("gouraud", "phong")


def test_compile_error_names_the_included_file_and_line(tmp_path):
    glsl = tmp_path / "glsl"
    shutil.copytree(GLSL, glsl)
    lighting = glsl / "chunks" / "lighting.glsl"
    lines = lighting.read_text().splitlines()
    target = next(i for i, line in enumerate(lines) if "vec3 result = m.emission;" in line)
    lines[target] = lines[target].replace("m.emission", "m_emision")
    lighting.write_text("\n".join(lines) + "\n")
    r = Renderer(backend="egl", glsl_dir=glsl)
    try:
        with pytest.raises(ShaderError) as info:
            r.program("phong")
        assert f"{lighting.resolve()}:{target + 1}" in str(info.value)
        assert "m_emision" in str(info.value)
    finally:
        r.release()


def test_max_lights_raised_beyond_default(renderer):
    from phongpack import Light

    quad = trimesh.load(MODELS / "quad.obj", force="mesh")
    lights = tuple(Light(position=np.array([0.0, 0.0, 1.0 + i]), attenuation=np.array([1.0, 0.0, 0.0])) for i in range(20))
    scene = Scene(lights=lights, width=4, height=4)
    with pytest.raises(Exception, match=r"20 lights given but MAX_LIGHTS is 16; raise it with max_lights=20"):
        renderer.render(quad, scene)
    big = Renderer(backend="egl", max_lights=24)
    try:
        image = big.render(quad, scene, shading="phong")
        one = big.render(quad, Scene(lights=lights[:1], width=4, height=4), shading="phong")
    finally:
        big.release()
    assert np.isfinite(image).all()
    covered = image[..., 3] == 1
    assert covered.sum() >= 4
    assert (image[covered, :3] > one[covered, :3] + 0.01).all()  # the other 19 lights add light


def test_glsl_dir_must_hold_the_programs(tmp_path):
    (tmp_path / "gouraud.vert").write_text("")
    with pytest.raises(ShaderError, match="missing gouraud.frag, phong.vert, phong.frag"):
        open_shader_folder(tmp_path)
