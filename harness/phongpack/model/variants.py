"""The shading variants and the defines that select them: shared by the shaders and the oracle.

A variant is a pair of shader files of the pack's source layout and the highlight model it uses
by default; ``specular`` overrides the highlight (Gouraud is Blinn by default). The oracle reads
the same table, so the two halves cannot disagree about what a variant name means.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING

from ..choices import SPECULARS
from ..errors import ShaderError
from .options import OPTION_DEFINES, Features, draw_features, scene_features  # noqa: F401 (re-exported)

if TYPE_CHECKING:  # pragma: no cover
    from collections.abc import Sequence

    from .meshes import LoadedMesh
    from .scene import Light, Lighting, Material, Output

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
        if specular not in (None, *SPECULARS):
            raise ShaderError(f"specular: expected phong or blinn; got {specular!r}")
        return {"PP_OPTICS": ENVIRONMENT_VARIANTS[shading]}
    blinn = VARIANTS[shading][2]
    if specular is not None:
        if specular not in SPECULARS:
            raise ShaderError(f"specular: expected phong or blinn; got {specular!r}")
        blinn = specular == "blinn"
    return {"PP_SPECULAR_BLINN": int(blinn), "MAX_LIGHTS": int(max_lights)}


def lighting_features(lights: "Iterable[Light]", lighting: "Lighting", output: "Output | None" = None) -> Features:
    """The lighting options a frame's lights (:class:`~phongpack.model.scene.Light`, any
    sequence), :class:`~phongpack.model.scene.Lighting` and
    :class:`~phongpack.model.scene.Output` (None: none) need (the ``scene`` rows of
    :data:`~phongpack.model.options.OPTIONS`): light types only where some light is not a point
    light, the output stage only where it changes something, so point-light scenes draw the
    plain program."""
    return scene_features(lights, lighting, output)


def variant_features(shading: str | None, mesh_features: Features, material: "Material",
                     lighting: Features = Features()) -> Features:
    """What a variant's program reads for one primitive: the mesh's inputs (vertex colours,
    maps; ``LoadedMesh.features``), what the frame's resolved ``material`` needs (a
    reflectivity above 0 mixes the mirror in, in phong and blinn-phong), and the scene's
    lighting options (``lighting``, :func:`lighting_features`); nothing for an environment
    variant, which reads only position and normal. The fixed-function model has no emission map
    and no mirror term (GL 1.x has neither). The renderer, the oracle and the renderer's notes
    all ask this (from the rows of :data:`~phongpack.model.options.OPTIONS`)."""
    return draw_features(shading not in ENVIRONMENT_VARIANTS, shading, mesh_features, material, lighting)


def primitive_variant_features(shading: str | None, loaded: "LoadedMesh", materials: "Sequence[Material]",
                               lighting: Features = Features()) -> tuple[Features, ...]:
    """:func:`variant_features` of every primitive of ``loaded`` under the frame's ``materials``
    and ``lighting``, worked out once per distinct (model features, material) pair: a model of a
    thousand primitives and a handful of materials costs a handful of evaluations a frame."""
    known: dict[tuple, Features] = {}
    out = []
    for features, prim in zip(loaded.primitive_features, loaded.primitives):
        key = (features, prim.material)
        wanted = known.get(key)
        if wanted is None:
            wanted = known[key] = variant_features(shading, features, materials[prim.material], lighting)
        out.append(wanted)
    return tuple(out)
