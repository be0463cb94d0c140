"""The table of options (phongpack.model.options.OPTIONS) against the GLSL, the docs and the code that derives from it.

Everything the harness knows of an option is a row: these tests hold each row to what the
shaders declare with the option on and off, to the docs' tables, and hold the derived names
(Features, the defines, the optional names, the samplers, the uniforms set) to the rows.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
import trimesh

from phongpack import Material, Scene
from phongpack.gl import uniforms
from phongpack.model.frame import resolve_frame
from phongpack.model.meshes import as_loaded
from phongpack.model.options import (ENVIRONMENT_UNIT, LIGHTING_SOURCES, OPTION_DEFINES, OPTIONAL_NAMES, OPTIONS,
                                     SAMPLERS, SETTINGS, SURFACE_SOURCES, SWITCHES, Features, markdown_table)
from phongpack.model.program import ENVIRONMENT_ONLY, OUR_ATTRIBUTES, OUR_UNIFORMS, PLAIN_UNIFORMS
from phongpack.model.variants import LIT_VARIANTS, variant_features

from conftest import GLSL, ROOT


def test_features_has_one_field_per_row_in_table_order():
    assert [f.name for f in dataclasses.fields(Features)] == [o.feature for o in OPTIONS]
    assert list(Features().defines()) == list(OPTION_DEFINES) == [o.define for o in OPTIONS]
    assert Features(diffuse_map=True).defines()["PP_DIFFUSE_MAP"] == 1
    assert Features(diffuse_map=True).any_map and not Features(vertex_color=True).any_map


def test_common_glsl_defines_exactly_the_rows():
    text = (GLSL / "chunks" / "common.glsl").read_text()
    defined = re.findall(r"(?m)^#define (PP_[A-Z_]+) 0$", text)
    assert defined == list(OPTION_DEFINES)


@pytest.mark.parametrize("option", SWITCHES, ids=lambda o: o.define)
def test_a_row_names_what_its_option_declares(renderer, option):
    # On: every name of the row is an active uniform or attribute of each variant that reads
    # the option; off (the plain program): none of them is.
    for variant in option.variants or LIT_VARIANTS:
        on = set(renderer.program(variant, features=Features(**{option.feature: True})))
        plain = set(renderer.program(variant))
        names = set(option.names) - ({"u_environment"} if variant == "gouraud" else set())
        assert names <= on, (variant, names - on)
        assert not names & plain, (variant, names & plain)


@pytest.mark.parametrize("setting", list(SETTINGS.values()), ids=lambda o: o.define)
def test_each_value_of_a_setting_draws_its_own_picture(renderer, setting):
    # A setting declares no name of its own: each of its values must change what the program
    # draws (with the option it configures on), and its define is the value's index.
    from conftest import MODELS

    loaded, frame = renderer.resolve(MODELS / "torus.obj", Scene(width=24, height=20))
    images = []
    for index, value in enumerate(setting.values):
        features = Features(**{setting.setting_of: True, setting.feature: value})
        assert features.defines()[setting.define] == index
        program = renderer.program("phong", lights=len(frame.lights), features=features)
        images.append(renderer.render_frame(loaded, frame, program)[..., :3])
    for a in range(len(images)):
        for b in range(a):
            assert np.abs(images[a] - images[b]).max() > 1e-2, (setting.values[a], setting.values[b])
    # Off under its option off, whatever the scene asks.
    assert variant_features("phong", Features(), Material(), Features(**{setting.feature: setting.values[-1]})) \
        == Features()


def test_the_docs_tables_are_the_rows():
    text = (ROOT / "docs" / "shaders.md").read_text()
    assert markdown_table(SURFACE_SOURCES) in text
    assert markdown_table(LIGHTING_SOURCES) in text


def test_every_uniform_of_ours_has_a_value_source():
    # A name a row adds is set by the renderer: from the frame, from the primitive, or as a sampler.
    loaded = as_loaded(trimesh.Trimesh([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]]))
    frame = resolve_frame(loaded, Scene(width=8, height=8), 16)
    values = set(uniforms.frame_values(frame, 4)) | set(uniforms.primitive_values(np.eye(4), Material()))
    assert values | set(SAMPLERS) | {"u_environment"} == set(OUR_UNIFORMS)
    assert set(OUR_UNIFORMS) == set(PLAIN_UNIFORMS) | set(ENVIRONMENT_ONLY) | {n for n in OPTIONAL_NAMES
                                                                                if n.startswith("u_")}
    assert set(OUR_ATTRIBUTES) == {"a_position", "a_normal"} | {n for n in OPTIONAL_NAMES if n.startswith("a_")}
    assert sorted(unit for unit, _ in SAMPLERS.values()) == [0, 1, 2] and ENVIRONMENT_UNIT == 3


def test_draw_features_follow_the_rows():
    everything = Features(vertex_color=True, diffuse_map=True, specular_map=True, emission_map=True)
    shiny = Material(reflectivity=0.5)
    # The reflection only in the variants of its row, and only with a reflectivity above 0.
    assert variant_features("phong", everything, shiny).reflection
    assert not variant_features("gouraud", everything, shiny).reflection
    assert not variant_features("phong", everything, Material()).reflection
    # not_with: the fixed-function model turns the emission map and the reflection off.
    ff = variant_features("phong", everything, shiny, Features(fixed_function=True))
    assert ff.fixed_function and not ff.emission_map and not ff.reflection and ff.diffuse_map
    # The environment variants read no option.
    assert variant_features("mirror", everything, shiny, Features(two_sided=True)) == Features()


def test_the_command_lines_choices_are_the_models_constants():
    # The CLI repeats no set of names: each choices= is the constant the code acting on it reads.
    from phongpack import choices
    from phongpack.cli import build_parser
    from phongpack.gl.context import APIS, BACKENDS
    from phongpack.libprivate import argparse_actions, argparse_subcommands
    from phongpack.model.meshes import NORMALS
    from phongpack.model.scene import NORMAL_SOURCES, UP_AXES
    from phongpack.model.variants import SPECULARS, VARIANTS
    from phongpack.reference.visibility import SOURCES

    expected = {"--backend": ("auto", *BACKENDS), "--api": APIS, "--normals": NORMALS, "--up": UP_AXES,
                "--specular": SPECULARS, "--visibility": SOURCES, "--shading": tuple(VARIANTS)}
    assert NORMALS is NORMAL_SOURCES is choices.NORMALS and BACKENDS is choices.BACKENDS
    seen = set()
    for sub in argparse_subcommands(build_parser()):
        for parser in sub.values():
            for action in argparse_actions(parser):
                flag = next((o for o in action.option_strings if o in expected), None)
                if flag is not None and action.choices is not None:
                    assert tuple(action.choices) == tuple(expected[flag]), (flag, action.choices)
                    seen.add(flag)
    assert seen == set(expected)


def test_the_docs_tables_are_rewritten_from_the_rows():
    from phongpack.model.options import rewrite_tables

    text = (ROOT / "docs" / "shaders.md").read_text()
    assert rewrite_tables(text) == text  # the docs hold the rows' tables already
    stale = text.replace("| `PP_TWO_SIDED` |", "| `PP_TWO_SIDED_OLD` |", 1)
    assert stale != text and rewrite_tables(stale) == text
