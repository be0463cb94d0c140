"""Notes on a draw: what the program left unset, and what the model or scene has that it did not read.

Notes are not errors: a user's program may leave out what its app never needs. Each says what
was drawn without, that the oracle draws it, and which option turns it on. The texts of the
option notes come from the rows of :data:`~phongpack.model.options.OPTIONS` (its switches).
"""

from __future__ import annotations

from collections.abc import Collection

from ..model.options import SWITCHES, Option
from ..model.program import Interface, expected_names
from ..model.variants import ENVIRONMENT_VARIANTS
from .drawing import Drawing


def _renamed(ours: str, theirs: str) -> str:
    return ours + (f" ({theirs})" if theirs != ours else "")


def unused_notes(members: Collection[str], label: str, interface: Interface | None = None,
                 shading: str | None = None) -> list[str]:
    """Our uniforms and attributes that a program (its active names ``members``, drawing
    ``shading``; None: a lit variant) does not use, so never set. A program without a map or
    vertex colour has that option off, not a name missing (:func:`~phongpack.model.program.expected_names`)."""
    interface = interface or Interface()
    uniforms, attributes = expected_names(shading)
    if interface.uniform("u_viewer") in members:  # the fixed-function model sees from u_viewer
        uniforms = tuple(u for u in uniforms if u != "u_eye")
    unused = [_renamed(ours, interface.uniform(ours)) for ours in uniforms if interface.uniform(ours) not in members]
    unused += [_renamed(ours, interface.attribute(ours)) for ours in attributes
               if interface.attribute(ours) not in members]
    return [f"{label} does not use {', '.join(unused)} (never set)"] if unused else []


def _reads(option: Option, members: Collection[str], interface: Interface) -> bool:
    return interface.name(option.probe) in members


def option_notes(drawing: Drawing) -> list[str]:
    """What the draw's model and scene need (``Drawing.wanted``) that a primitive's program
    lacks, and a scene option on in the files that the scene does not ask for."""
    if drawing.shading in ENVIRONMENT_VARIANTS:  # which read no map, colour or lighting option by design
        return []
    label, interface = drawing.label, drawing.interface
    lacking: dict[str, Option] = {}
    extra: dict[str, Option] = {}
    for members, wanted in zip(drawing.members, drawing.wanted):
        for option in SWITCHES:  # a setting (the tone map) shows in no name a program declares
            if getattr(wanted, option.feature) and not _reads(option, members, interface):
                lacking[option.define] = option
            elif option.scene_off and not getattr(wanted, option.feature) and _reads(option, members, interface):
                extra[option.define] = option
    notes = []
    surface = [o for o in SWITCHES if o.define in lacking and o.source != "scene"]
    if surface:
        notes.append(f"{label} reads no {' and no '.join(o.probe for o in surface)}, but the model has "
                     f"{' and '.join(o.wanted for o in surface)}: drawn without, while the oracle draws them "
                     f"(turn on {', '.join(o.define for o in surface)} in both files)")
    for o in SWITCHES:
        if o.define in lacking and o.source == "scene":
            notes.append(f"{label} reads no {o.probe}, but the scene has {o.wanted}: drawn without, while the "
                         f"oracle draws them (turn on {o.define} in {o.stages}; if the files have it under a "
                         f"name of their own, map {o.probe} to it)")
    compiled = _compiled_notes(drawing)
    notes += compiled
    for o in SWITCHES:
        if o.define in extra and not (compiled and o.feature == "output"):
            notes.append(f"{label} has {o.define} on (it reads {o.probe}), but the scene has {o.scene_off}: drawn "
                         f"with it, while the oracle draws without (set {o.wanted} in the scene, or turn "
                         f"{o.define} off in {o.stages})")
    return notes


def _compiled_notes(drawing: Drawing) -> list[str]:
    """An export's output settings (its program table's) that differ from what the scene's
    [output] asks: the files draw theirs, the oracle the scene's."""
    if not drawing.compiled:
        return []
    wanted = next((w for w in drawing.wanted if w.output), None)
    if wanted is None:  # the export has the stage; the scene none (drawn with exposure 1)
        settings = ", ".join(f"{k} {v}" for k, v in drawing.compiled.items())
        keys = "".join(f", {k} = \"{v}\"" for k, v in drawing.compiled.items() if v not in ("none", "linear"))
        return [f"{drawing.label} was exported with the output stage ({settings}), but the scene has no [output]: "
                f"drawn with it at exposure 1, while the oracle draws without (give the scene an [output] table"
                f"{' with' + keys[1:] if keys else ''}, or export without the output option)"]
    differ = [(k, drawing.compiled[k], getattr(wanted, k)) for k in ("tone_map", "encoding")
              if k in drawing.compiled and drawing.compiled[k] != getattr(wanted, k)]
    if not differ:
        return []
    theirs = ", ".join(f"{k} {have}" for k, have, _ in differ)
    scene = ", ".join(f"{k} = \"{want}\"" for k, _, want in differ)
    again = ", ".join(f"{k} {want}" for k, _, want in differ)
    return [f"{drawing.label} was exported with {theirs}, but the scene's [output] has {scene}: drawn with the "
            f"export's, while the oracle draws the scene's (export again with {again}, or set the scene's [output])"]


def equation_notes(drawing: Drawing) -> list[str]:
    """What the variant's equation itself leaves out of the model or scene, for the oracle too."""
    notes = []
    if drawing.lighting.fixed_function and any(f.emission_map for f in drawing.model_features):
        notes.append(f"{drawing.label} draws the model's emission map not at all under the fixed-function model "
                     "(OpenGL 1.x has none), nor does the oracle")
    if drawing.shading == "gouraud" and any(m.reflectivity > 0.0 for m in drawing.materials):
        notes.append(f"{drawing.label} ignores the material reflectivity (Gouraud has no per-fragment "
                     f"normal to reflect with); phong and blinn-phong mix it in")
    return notes


def drawing_notes(drawing: Drawing) -> list[str]:
    """Every note on a draw: the first program's unused names, then the options and the equation."""
    members = drawing.members[0] if drawing.members else frozenset()
    return (unused_notes(members, drawing.label, drawing.interface, drawing.shading)
            + option_notes(drawing) + equation_notes(drawing))
