"""The shading variants and the defines that select them: shared by the shaders and the oracle.

A variant is a pair of shader files of the pack's source layout and the highlight model it uses
by default; ``specular`` overrides the highlight (Gouraud is Blinn by default). The oracle reads
the same table, so the two halves cannot disagree about what a variant name means.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from ..errors import ShaderError

if TYPE_CHECKING:  # pragma: no cover
    from .scene import Light, Lighting

#: Capacity of the light arrays when nothing overrides it; keep in sync with glsl/chunks/lighting.glsl.
DEFAULT_MAX_LIGHTS = 16

#: Variant name -> (vertex file, fragment file, whether its default highlight is Blinn's).
VARIANTS: dict[str, tuple[str, str, bool]] = {
    "gouraud": ("gouraud.vert", "gouraud.frag", True),
    "phong": ("phong.vert", "phong.frag", False),
    "blinn-phong": ("phong.vert", "phong.frag", True),
    "mirror": ("phong.vert", "environment.frag", False),
    "glass": ("phong.vert", "environment.frag", False),
    "dispersion": ("phong.vert", "environment.frag", False),
}

#: The variants lit by the light equation, in the order tools list them.
LIT_VARIANTS = ("gouraud", "phong", "blinn-phong")
#: The variants that show the environment instead (no light): their PP_OPTICS value in
#: glsl/environment.frag; keep in sync.
ENVIRONMENT_VARIANTS: dict[str, int] = {"mirror": 1, "glass": 2, "dispersion": 3}
#: The variants that may mix in a mirror reflection (material reflectivity > 0, PP_REFLECTION).
REFLECTING_VARIANTS = ("phong", "blinn-phong")


def variant_defines(shading: str, specular: str | None, max_lights: int) -> dict[str, object]:
    """The define overrides for a variant: PP_SPECULAR_BLINN and MAX_LIGHTS for a lit variant,
    PP_OPTICS for an environment variant (which has no highlight: ``specular`` leaves it as it is,
    so ``check --specular phong`` of every variant stays possible)."""
    if shading not in VARIANTS:
        raise ShaderError(f"shading: expected one of {', '.join(VARIANTS)}; got {shading!r}")
    if shading in ENVIRONMENT_VARIANTS:  # no highlight, so ``specular`` has nothing to choose
        if specular not in (None, "phong", "blinn"):
            raise ShaderError(f"specular: expected phong or blinn; got {specular!r}")
        return {"PP_OPTICS": ENVIRONMENT_VARIANTS[shading]}
    blinn = VARIANTS[shading][2]
    if specular is not None:
        if specular not in ("phong", "blinn"):
            raise ShaderError(f"specular: expected phong or blinn; got {specular!r}")
        blinn = specular == "blinn"
    return {"PP_SPECULAR_BLINN": int(blinn), "MAX_LIGHTS": int(max_lights)}


#: The opt-in surface options of the shaders, each a ``#define NAME 0`` line in
#: glsl/chunks/common.glsl that the harness sets to 1 where a primitive needs it.
OPTION_DEFINES = ("PP_VERTEX_COLOR", "PP_DIFFUSE_MAP", "PP_SPECULAR_MAP", "PP_EMISSION_MAP", "PP_REFLECTION",
                  "PP_LIGHT_TYPES", "PP_FIXED_FUNCTION", "PP_TWO_SIDED")


@dataclass(frozen=True)
class Features:
    """Which per-vertex and texture inputs a primitive's program reads (docs/shaders.md).

    ``vertex_color``: a_color multiplies m_amb and m_diff; ``diffuse_map``: u_diffuse_map
    (unit 0) multiplies m_amb and m_diff; ``specular_map``: u_specular_map (unit 1) multiplies
    m_spec; ``emission_map``: u_emission_map (unit 2) multiplies m_emi. Maps are sampled at
    a_texcoord. ``reflection``: the fragment mixes in u_material_reflectivity of the mirror
    reflection of u_environment (unit 3).

    The lighting options are the scene's, the same for every primitive: ``light_types``:
    u_light_type, u_light_direction and u_light_spot (directional and spot lights);
    ``fixed_function``: OpenGL 1.x's equation (u_light_model_ambient, u_viewer, clamped
    colour); ``two_sided``: back faces lit with the flipped normal and u_back_material_*.
    """

    vertex_color: bool = False
    diffuse_map: bool = False
    specular_map: bool = False
    emission_map: bool = False
    reflection: bool = False
    light_types: bool = False
    fixed_function: bool = False
    two_sided: bool = False

    @property
    def any_map(self) -> bool:
        """True when any texture is sampled (the program then needs a_texcoord)."""
        return self.diffuse_map or self.specular_map or self.emission_map

    def defines(self) -> dict[str, int]:
        """The option defines, 0 or 1 each, in OPTION_DEFINES order."""
        flags = (self.vertex_color, self.diffuse_map, self.specular_map, self.emission_map, self.reflection,
                 self.light_types, self.fixed_function, self.two_sided)
        return {name: int(flag) for name, flag in zip(OPTION_DEFINES, flags)}


def lighting_features(lights: "Iterable[Light]", lighting: "Lighting") -> Features:
    """The lighting options a frame's lights (:class:`~phongpack.model.scene.Light`, any
    sequence) and :class:`~phongpack.model.scene.Lighting` need: light types only where some
    light is not a point light, so point-light scenes draw the plain program."""
    return Features(light_types=any(light.kind != "point" for light in lights),
                    fixed_function=lighting.fixed_function, two_sided=lighting.two_sided)


def variant_features(shading: str | None, mesh_features: Features, reflectivity: float,
                     lighting: Features = Features()) -> Features:
    """What a variant's program reads for one primitive: the mesh's inputs (vertex colours,
    maps) and the scene's lighting options (``lighting``, :func:`lighting_features`) for a lit
    variant, plus the reflection where the variant mixes one in and the material's reflectivity
    is above 0; nothing for an environment variant, which reads only position and normal. The
    fixed-function model has no emission map and no mirror term (GL 1.x has neither). The
    renderer and the oracle both ask this."""
    if shading in ENVIRONMENT_VARIANTS:
        return Features()
    ff = lighting.fixed_function
    return replace(mesh_features, reflection=shading in REFLECTING_VARIANTS and reflectivity > 0.0 and not ff,
                   emission_map=mesh_features.emission_map and not ff, light_types=lighting.light_types,
                   fixed_function=ff, two_sided=lighting.two_sided)
