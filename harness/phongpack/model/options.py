"""The shaders' options, one row each: everything the harness knows of an option is in :data:`OPTIONS`.

An option is a ``#define PP_X 0`` line of glsl/chunks/common.glsl (and so of every drop-in
file) that the harness sets to 1 where a draw needs it. Its row says which names a program
declares only with it on, what turns it on (the model, the frame's material or the scene), in
which variants, and the texts the docs and the renderer's notes print. :class:`Features`, the
option defines, the names a program may lack without a note, the texture units, the notes and
the option tables of docs/shaders.md are all derived from the rows, so that adding an option is
its GLSL, one row here, the oracle's arithmetic and its tests (docs/harness.md, "What a new
option needs").

``python -m phongpack.model.options`` prints the docs' two tables; ``python -m
phongpack.model.options docs/shaders.md`` writes them into it in place.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable

from ..choices import ENCODINGS, TONE_MAPS

#: The texture unit of u_environment (the environment variants and PP_REFLECTION).
ENVIRONMENT_UNIT = 3


@dataclass(frozen=True)
class Option:
    """One shader option.

    ``source`` says what turns it on: ``"model"`` (a primitive of the model file, ``when(prim,
    material)``), ``"material"`` (the frame's resolved material, ``when(material)``) or
    ``"scene"`` (the frame's lights, lighting and output stage, ``when(lights, lighting, output)``).

    Most options are on or off. A row with ``values`` is a setting of the option named by
    ``setting_of``: its define is the index of one of the values (``#define PP_TONE_MAP 2`` for
    "aces"), its Features field the value's name, read only with that option on.
    """

    define: str  # the #define of glsl/chunks/common.glsl
    feature: str  # its Features field
    source: str  # "model", "material" or "scene"
    when: Callable[..., bool]  # whether the draw needs it, from its source's inputs
    names: tuple[str, ...]  # our uniforms and attributes a program declares only with it on; the first shows it is
    reads: str  # docs: what a program reads with it on
    effect: str  # docs: what it changes
    wanted: str  # notes: what the model or scene has that needs it ("a diffuse map")
    turned_on_by: str  # docs: what turns it on
    scene_off: str = ""  # notes: the scene's setting when off, for a file that has it on anyway ("": no note)
    unit: int | None = None  # the texture unit of its sampler
    map: str = ""  # the Material attribute holding its map
    variants: tuple[str, ...] | None = None  # the lit variants that read it (None: all of them)
    not_with: tuple[str, ...] = ()  # Features under which it stays off
    stages: str = "both files"  # notes: where its #define goes ("both files", or "the fragment file")
    values: tuple[str, ...] = ()  # a setting's names, its define's 0, 1, ... (the first: the default)
    setting_of: str = ""  # the feature whose stage this setting configures

    @property
    def off(self) -> "bool | str":
        """The Features value of the option off (a setting: its first value)."""
        return self.values[0] if self.values else False

    def define_value(self, value: "bool | str") -> int:
        """The define's value for a Features value."""
        return self.values.index(value) if self.values else int(value)

    @property
    def probe(self) -> str:
        """The name whose presence in a linked program shows the option is on."""
        return self.names[0]


def _map(name: str) -> Callable[[Any, Any], bool]:
    """A map option's test: the material has the map and the primitive texture coordinates."""
    return lambda prim, material: bool(prim.texcoords) and getattr(material, name) is not None


OPTIONS: tuple[Option, ...] = (
    Option("PP_VERTEX_COLOR", "vertex_color", "model", lambda prim, material: bool(prim.colors),
           ("a_color",), "`a_color` (location 3), C", "multiplies m_amb and m_diff", "vertex colours",
           "the model's vertex colours"),
    Option("PP_DIFFUSE_MAP", "diffuse_map", "model", _map("diffuse_map"), ("u_diffuse_map", "a_texcoord"),
           "`u_diffuse_map` (texture unit 0) at `a_texcoord`, T_d", "multiplies m_amb and m_diff", "a diffuse map",
           "the material's diffuse map, on a primitive with texture coordinates", unit=0, map="diffuse_map"),
    Option("PP_SPECULAR_MAP", "specular_map", "model", _map("specular_map"), ("u_specular_map", "a_texcoord"),
           "`u_specular_map` (texture unit 1) at `a_texcoord`, T_s", "multiplies m_spec", "a specular map",
           "the material's specular map, on a primitive with texture coordinates", unit=1, map="specular_map"),
    Option("PP_EMISSION_MAP", "emission_map", "model", _map("emission_map"), ("u_emission_map", "a_texcoord"),
           "`u_emission_map` (texture unit 2) at `a_texcoord`, T_e", "multiplies m_emi", "an emission map",
           "the material's emission map, on a primitive with texture coordinates; never under PP_FIXED_FUNCTION",
           unit=2, map="emission_map", not_with=("fixed_function",)),
    Option("PP_REFLECTION", "reflection", "material", lambda material: material.reflectivity > 0.0,
           ("u_material_reflectivity", "u_environment"),
           "`u_environment` (texture unit 3) along reflect(−v, n), and `u_material_reflectivity` ρ",
           "mixes: mix(lit, E(r), ρ), written lit (1 − ρ) + E(r) ρ so that ρ = 0 draws the lit colour and ρ = 1 "
           "the `mirror` variant to the bit; `phong.frag` only (`gouraud` has no per-fragment normal)",
           "a material reflectivity above 0",
           "a material reflectivity above 0 (`material.reflectivity`), in `phong` and `blinn-phong`; never under "
           "PP_FIXED_FUNCTION", unit=ENVIRONMENT_UNIT, variants=("phong", "blinn-phong"), not_with=("fixed_function",)),
    Option("PP_LIGHT_TYPES", "light_types", "scene", lambda lights, lighting, output: any(light.kind != "point" for light in lights),
           ("u_light_type", "u_light_direction", "u_light_spot"),
           "`u_light_type`, `u_light_direction`, `u_light_spot`",
           "light i is a point (0), directional (1) or spot (2) light by `u_light_type[i]`: its l_i and falloff are "
           "those of [Light types](equation.md#light-types-point-directional-spot)",
           "directional or spot lights",
           "some light is not a point light (`[[lights]] type = \"directional\"` or `\"spot\"`; a spot with "
           "`spot_cutoff = 180` is a point light), so a scene of point lights draws the plain program"),
    Option("PP_FIXED_FUNCTION", "fixed_function", "scene", lambda lights, lighting, output: lighting.fixed_function,
           ("u_viewer", "u_light_model_ambient"), "`u_light_model_ambient`, `u_viewer`; no longer `u_eye`",
           "OpenGL 1.x's equation, the [fixed-function model](equation.md#two-models-seed-and-fixed-function): "
           "global ambient, per-light ambient attenuated and spotted, the viewer from `u_viewer`, the colour clamped "
           "to [0, 1] (`gouraud`: per vertex); with a map GL's separate specular colour, and no emission map "
           "(`u_emission_map` is not read even with `PP_EMISSION_MAP` on)",
           'lighting.model = "fixed-function"', '`[lighting] model = "fixed-function"`',
           scene_off='lighting.model = "seed"'),
    Option("PP_TWO_SIDED", "two_sided", "scene", lambda lights, lighting, output: lighting.two_sided,
           ("u_back_material_diffuse", "u_back_material_ambient", "u_back_material_specular",
            "u_back_material_shininess", "u_back_material_emission"),
           "`u_back_material_ambient`, `_diffuse`, `_specular`, `_shininess`, `_emission`",
           "[two-sided lighting](equation.md#two-sided-lighting): a back face (`gl_FrontFacing` false) is lit with "
           "−n and the back material; `gouraud` lights each vertex for both sides and passes the back colour on "
           "(`v_back_color`, or `v_back_ambient_diffuse` and `v_back_specular` with a map)",
           "lighting.two_sided = true", "`[lighting] two_sided = true`", scene_off="lighting.two_sided = false"),
    Option("PP_OUTPUT", "output", "scene", lambda lights, lighting, output: not output.identity, ("u_exposure",),
           "`u_exposure` e; `PP_TONE_MAP` and `PP_ENCODING`",
           "the [output stage](equation.md#the-output-stage): the fragment writes encode(tone_map(clamp(e c, 0, "
           "65504))) of its lit colour c; `gouraud`, `phong` and `blinn-phong` (the environment variants write "
           "what they see)", "an output stage ([output])",
           "an `[output]` table that changes something (an exposure other than 1, a tone map, sRGB encoding)",
           scene_off="no [output] stage", variants=("gouraud", "phong", "blinn-phong"), stages="the fragment file"),
    Option("PP_TONE_MAP", "tone_map", "scene",
           lambda lights, lighting, output: "none" if output.identity else output.tone_map, (),
           "nothing more", "with `PP_OUTPUT`, the tone map: 0 none, 1 Reinhard x / (1 + x), 2 ACES (Narkowicz's fit)",
           "a tone map", "`[output] tone_map = \"reinhard\"` (1) or `\"aces\"` (2)",
           variants=("gouraud", "phong", "blinn-phong"), values=TONE_MAPS, setting_of="output"),
    Option("PP_ENCODING", "encoding", "scene",
           lambda lights, lighting, output: "linear" if output.identity else output.encoding, (),
           "nothing more", "with `PP_OUTPUT`, the framebuffer encoding: 0 linear, 1 the sRGB transfer function",
           "sRGB encoding", "`[output] encoding = \"srgb\"` (1)",
           variants=("gouraud", "phong", "blinn-phong"), values=ENCODINGS, setting_of="output"),
)

#: The options' names where a user names them (``phongpack export --option``): the feature with
#: hyphens (a setting has a flag of its own, ``--tone-map``).
EXPORT_OPTION_NAMES: tuple[str, ...] = tuple(o.feature.replace("_", "-") for o in OPTIONS if not o.values)
#: The settings, by feature (tone_map, encoding).
SETTINGS: dict[str, Option] = {o.feature: o for o in OPTIONS if o.values}
#: The option defines, in table order.
OPTION_DEFINES: tuple[str, ...] = tuple(o.define for o in OPTIONS)
#: Sampler uniform -> (texture unit, the Material attribute holding its map), for the map options.
SAMPLERS: dict[str, tuple[int, str]] = {o.probe: (o.unit, o.map) for o in OPTIONS if o.map}
#: Ours that only a program with some option on declares: a program without them simply has
#: the option off, which is worth no note.
OPTIONAL_NAMES: tuple[str, ...] = tuple(dict.fromkeys(n for o in OPTIONS for n in o.names))
#: The on-or-off options (the rows a linked program's names show; a setting shows in none).
SWITCHES: tuple[Option, ...] = tuple(o for o in OPTIONS if not o.values)
#: Ours that only a program with a scene (lighting) option on declares.
LIGHTING_OPTION_NAMES: tuple[str, ...] = tuple(dict.fromkeys(n for o in OPTIONS if o.source == "scene"
                                                             for n in o.names))


def _any_map(self: Any) -> bool:
    """True when any texture is sampled (the program then needs a_texcoord)."""
    return any(getattr(self, o.feature) for o in OPTIONS if o.map)


def _defines(self: Any) -> dict[str, int]:
    """The option defines in table order: 0 or 1 each, a setting its value's index."""
    return {o.define: o.define_value(getattr(self, o.feature)) for o in OPTIONS}


#: Which options a primitive's program is compiled with, one field per row of :data:`OPTIONS`
#: (``Features(diffuse_map=True)``; a setting's field holds its value's name,
#: ``Features(output=True, tone_map="aces")``), in table order; hashable, so programs are cached
#: by it.
Features = dataclasses.make_dataclass(
    "Features", [(o.feature, str if o.values else bool, dataclasses.field(default=o.off)) for o in OPTIONS],
    frozen=True,
    namespace={"any_map": property(_any_map), "defines": _defines,
               "__doc__": "Which options a primitive's program is compiled with (docs/shaders.md): "
                          + "; ".join(f"``{o.feature}``: {o.define}" for o in OPTIONS) + "."})
Features.__module__ = __name__  # make_dataclass's module= is Python 3.12+; pickle finds it here


def model_features(prim: Any, material: Any) -> "Features":
    """The options a primitive of a model file needs by itself (``source == "model"``): its
    vertex colours, its material's maps where it has texture coordinates."""
    return Features(**{o.feature: o.when(prim, material) for o in OPTIONS if o.source == "model"})


def scene_features(lights: Any, lighting: Any, output: Any = None) -> "Features":
    """The options a frame's lights, :class:`~phongpack.model.scene.Lighting` and
    :class:`~phongpack.model.scene.Output` (None: no output stage) need (``source == "scene"``),
    the same for every primitive."""
    if output is None:
        from .scene import DEFAULT_OUTPUT as output
    return Features(**{o.feature: o.when(lights, lighting, output) for o in OPTIONS if o.source == "scene"})


def draw_features(lit: bool, shading: str | None, mesh: "Features", material: Any, lighting: "Features") -> "Features":
    """What a primitive's program reads: the ``model`` options from ``mesh``, the ``material``
    ones from the frame's ``material``, the ``scene`` ones from ``lighting``, each only in the
    variants that read it (``lit``: False for the environment variants, which read none), and
    off under an option of its ``not_with``."""
    if not lit:
        return Features()
    on: dict[str, Any] = {}
    for o in OPTIONS:
        if o.source == "model":
            value = getattr(mesh, o.feature)
        elif o.source == "material":
            value = o.when(material)
        else:
            value = getattr(lighting, o.feature)
        value = value if o.values else bool(value)
        on[o.feature] = value if o.variants is None or shading in o.variants else o.off
    for o in OPTIONS:
        if any(on[other] for other in o.not_with) or (o.setting_of and not on[o.setting_of]):
            on[o.feature] = o.off
    return Features(**on)


def markdown_table(sources: tuple[str, ...]) -> str:
    """The docs' table of the options whose source is in ``sources`` (docs/shaders.md holds
    the two this module prints; a test keeps them equal)."""
    lines = ["| option | reads | what it changes | the harness turns it on for |", "|---|---|---|---|"]
    lines += [f"| `{o.define}` | {o.reads} | {o.effect} | {o.turned_on_by} |" for o in OPTIONS if o.source in sources]
    return "\n".join(lines)


SURFACE_SOURCES = ("model", "material")
LIGHTING_SOURCES = ("scene",)


def rewrite_tables(text: str) -> str:
    """``text`` (docs/shaders.md) with its two option tables replaced by the rows' own: each is
    the table whose header is :func:`markdown_table`'s and whose first row names an option of
    that kind."""
    for sources in (SURFACE_SOURCES, LIGHTING_SOURCES):
        header = markdown_table(sources).split("\n", 2)
        first = next(o.define for o in OPTIONS if o.source in sources)
        start = text.index(f"{header[0]}\n{header[1]}\n| `{first}` |")
        end = text.find("\n\n", start)
        text = text[:start] + markdown_table(sources) + (text[end:] if end >= 0 else "\n")
    return text


if __name__ == "__main__":  # pragma: no cover - what docs/shaders.md holds
    import sys

    if len(sys.argv) > 1:  # python -m phongpack.model.options docs/shaders.md: rewritten in place
        from pathlib import Path

        path = Path(sys.argv[1])
        path.write_text(rewrite_tables(path.read_text()))
    else:
        print(markdown_table(SURFACE_SOURCES), end="\n\n")
        print(markdown_table(LIGHTING_SOURCES))
