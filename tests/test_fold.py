"""phongpack.gl.fold: the preprocessor conditionals of a shader text resolved, against hand-worked texts."""

from __future__ import annotations

import re

import numpy as np
import pytest

from phongpack.errors import ShaderError
from phongpack.gl.fold import evaluate, fold


def test_expressions_evaluate_as_the_preprocessor_does():
    macros = {"A": "1", "B": "0", "ANY": "(A || B)", "N": "16"}
    assert evaluate("A && !B", macros) == 1
    assert evaluate("ANY && B", macros) == 0
    assert evaluate("N == 16 && N > 4", macros) == 1
    assert evaluate("defined(A) && !defined C", macros) == 1
    assert evaluate("N / 3 == 5", macros) == 1  # integer division
    assert evaluate("A != B", macros) == 1
    with pytest.raises(ShaderError, match=r"C is no macro"):
        evaluate("C", macros)
    with pytest.raises(ShaderError, match="unexpected"):
        evaluate("A(1)", macros)


def test_branches_fold_and_option_macros_go():
    text = "\n".join([
        "#version 330 core",
        "#ifndef PP_X",
        "#define PP_X 1",
        "#endif",
        "#define PP_ANY (PP_X || 0)",
        "#define MAX_LIGHTS 4",
        "uniform vec3 u_light[MAX_LIGHTS];",
        "#if PP_ANY",
        "uniform float u_x;  // with PP_X",
        "#else",
        "uniform float u_plain;",
        "#endif",
        "",
        "",
        "#if !PP_X",
        "float never;",
        "#elif MAX_LIGHTS == 4",
        "float four;",
        "#else",
        "float other;",
        "#endif",
        "void main() {}",
    ])
    assert fold(text) == "\n".join([
        "#version 330 core",
        "#define MAX_LIGHTS 4",
        "uniform vec3 u_light[MAX_LIGHTS];",
        "uniform float u_x;  // with PP_X",
        "",
        "float four;",
        "void main() {}",
    ])


def test_nested_branches_inside_a_dead_one_stay_dead():
    text = "#define A 0\n#if A\n#if 1\nx;\n#else\ny;\n#endif\n#else\nz;\n#endif"
    assert fold(text) == "z;"


@pytest.mark.parametrize("text, message", [
    ("#if 1\nx;", "#if without #endif"),
    ("#endif", "#endif without #if"),
    ("#else", "#else without #if"),
    ("#define F(x) x", "only object-like macros"),
])
def test_malformed_texts_are_refused(text, message):
    with pytest.raises(ShaderError, match=message):
        fold(text)


def _cases():
    """(variant, features) pairs: plain, every surface option, the scene options with and
    without the fixed-function model, and all of them together, where the variant takes them."""
    from phongpack.model.scene import Material
    from phongpack.model.variants import VARIANTS, variant_features

    from conftest import model_options, scene_options

    out = []
    for variant in VARIANTS:
        seen = set()
        for mesh, reflective, lighting in ((False, False, (False, False)), (True, True, (False, False)),
                                           (False, False, (True, False)), (False, False, (True, True)),
                                           (True, True, (True, False)), (True, False, (True, True))):
            features = variant_features(variant, model_options(mesh), Material(reflectivity=0.5 if reflective else 0.0),
                                        scene_options(*lighting))
            if features not in seen:
                seen.add(features)
                out.append((variant, features))
    return out


@pytest.mark.parametrize("variant, features", _cases(), ids=lambda x: x if isinstance(x, str) else
                         "+".join(k for k, v in x.defines().items() if v) or "plain")
def test_folded_programs_draw_the_same_pixels(api_renderer, variant, features):
    # The text the harness compiles, folded, draws the image the unfolded text draws, bit for bit.
    from phongpack.gl.shaders import program_sources, variant_defines
    from phongpack.model.options import OPTION_DEFINES
    from conftest import MODELS, option_scene

    r = api_renderer
    capacity = r.light_capacity(3)
    defines = {**variant_defines(variant, None, capacity), **features.defines()}
    vertex, fragment = program_sources(r.shaders.path, variant, defines, line_directives=False, api=r.api)
    folded = r.cached_program(f"test-fold-{variant}-{sorted(defines.items())}", fold(vertex.text), fold(fragment.text))
    for text in (fold(vertex.text), fold(fragment.text)):
        code = "\n".join(line.split("//", 1)[0] for line in text.split("\n"))
        assert not re.search(r"#\s*(if|ifdef|ifndef|elif|else|endif)\b", code)
        macros = {*OPTION_DEFINES, "PP_ANY_MAP", "PP_SPECULAR_BLINN", "PP_OPTICS"}
        assert not set(re.findall(r"\bPP_\w+", code)) & macros  # every option decided, no macro of theirs left
    loaded, frame = r.resolve(MODELS / "scene.glb", option_scene(variant, features, 48, 40))
    expected = r.render_frame(loaded, frame, r.program(variant, lights=len(frame.lights), features=features))
    np.testing.assert_array_equal(r.render_frame(loaded, frame, folded), expected)


def test_expressions_follow_the_c_preprocessors_rules():
    # Precedence, 0/1 truth values and division towards zero are C's, not Python's.
    for expression, value in (("(1 && 5) == 1", 1), ("3 > 2 > 1", 0), ("!0 + 1", 2), ("-1/2 == 0", 1),
                              ("7 % -3", 1), ("0x10 == 16 && 010 == 8", 1), ("1 << 3 | 1", 9)):
        assert evaluate(expression, {}) == value, expression
    for bad in ("1.5", "(1", "1 +", "2 / 0"):
        with pytest.raises(ShaderError):
            evaluate(bad, {})


def test_a_second_else_and_a_directive_in_a_block_comment():
    with pytest.raises(ShaderError, match="a second #else"):
        fold("#if 1\nx;\n#else\ny;\n#else\nz;\n#endif")
    with pytest.raises(ShaderError, match="#elif after #else"):
        fold("#if 1\nx;\n#else\ny;\n#elif 1\nz;\n#endif")
    # Inside /* */ a line that looks like a directive is the comment's text.
    assert fold("/* a comment\n#if 0\n*/\nx;") == "/* a comment\n#if 0\n*/\nx;"
