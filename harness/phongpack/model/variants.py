"""The shading variants and the defines that select them: shared by the shaders and the oracle.

A variant is a pair of shader files of the pack's source layout and the highlight model it uses
by default; ``specular`` overrides the highlight (Gouraud is Blinn by default). The oracle reads
the same table, so the two halves cannot disagree about what a variant name means.
"""

from __future__ import annotations

from ..errors import ShaderError

#: Capacity of the light arrays when nothing overrides it; keep in sync with glsl/chunks/lighting.glsl.
DEFAULT_MAX_LIGHTS = 16

#: Variant name -> (vertex file, fragment file, whether its default highlight is Blinn's).
VARIANTS: dict[str, tuple[str, str, bool]] = {
    "gouraud": ("gouraud.vert", "gouraud.frag", True),
    "phong": ("phong.vert", "phong.frag", False),
    "blinn-phong": ("phong.vert", "phong.frag", True),
}


def variant_defines(shading: str, specular: str | None, max_lights: int) -> dict[str, object]:
    """The define overrides for a variant: PP_SPECULAR_BLINN and MAX_LIGHTS."""
    if shading not in VARIANTS:
        raise ShaderError(f"shading: expected one of {', '.join(VARIANTS)}; got {shading!r}")
    blinn = VARIANTS[shading][2]
    if specular is not None:
        if specular not in ("phong", "blinn"):
            raise ShaderError(f"specular: expected phong or blinn; got {specular!r}")
        blinn = specular == "blinn"
    return {"PP_SPECULAR_BLINN": int(blinn), "MAX_LIGHTS": int(max_lights)}
