"""What a draw is made of (:data:`DrawItem`) and what it leaves behind (:class:`Drawing`).

A :class:`Drawing` is the record :meth:`Renderer.draw_frame
<phongpack.gl.renderer.Renderer.draw_frame>` returns: the image and everything that decided it
(programs, their options, the frame's materials and lighting, the names the program goes by).
The notes (:mod:`phongpack.gl.notes`) and the facts a baseline stores (:func:`facts`) are
functions of it, so they describe the draw they are given, not whichever came last.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping

import moderngl
import numpy as np

from ..model.scene import Camera
from ..model.options import Features
from ..model.program import Interface
from ..model.scene import Material
from .shaders import ProgramInfo, source_hash

#: One draw of :meth:`Renderer.draw <phongpack.gl.renderer.Renderer.draw>`: vertex array, first
#: index, index count (-1: all), front-face winding, and a callable run before the draw (sets its
#: uniforms), or None.
DrawItem = tuple[moderngl.VertexArray, int, int, str, Callable[[], None] | None]


def front_face(model: np.ndarray) -> str:
    """GL's front-face winding of a mesh drawn with ``model``: counter-clockwise triangles (seen
    from outside) stay counter-clockwise on screen unless the model matrix mirrors them
    (negative determinant)."""
    return "cw" if np.linalg.det(model[:3, :3]) < 0 else "ccw"


@dataclass(frozen=True, eq=False)
class Drawing:
    """One frame as drawn (the image aside: :meth:`Renderer.draw_frame` returns the two together).

    ``programs``: the program of each primitive of the model, in order; ``infos`` what each was
    built from (None for a program the renderer did not build). It holds neither the image nor
    the mesh, so a renderer may keep its last one without keeping them alive. ``shading``: the equation the program implements
    (the spec's; None when a bare program was drawn or nobody said). ``materials`` and
    ``lighting``: the frame's resolved materials and lighting options. ``split``: whether front
    faces were drawn before back faces (an ID pass standing for this image must draw the same).
    """

    programs: tuple[moderngl.Program, ...]
    infos: tuple[ProgramInfo | None, ...]
    members: tuple[frozenset, ...]  # each program's active uniform and attribute names
    shading: str | None
    interface: Interface
    wanted: tuple[Features, ...]  # what each primitive's model and scene need (variant_features)
    model_features: tuple[Features, ...]  # what each primitive of the model file has (LoadedMesh.features)
    materials: tuple[Material, ...]
    lighting: Features
    camera: Camera
    split: bool
    gl_renderer: str
    gl_version: str
    compiled: Mapping[str, str] = field(default_factory=dict)  # ProgramSpec.compiled: an export's output settings

    @property
    def label(self) -> str:
        """The first program's label ("phong from /path/glsl", "lit.vert + lit.frag")."""
        info = self.infos[0] if self.infos else None
        return info.label if info else "program"


def encodes_srgb(spec, drawing: Drawing) -> bool:
    """Whether the image ``drawing`` made with ``spec`` (a ProgramSpec) is sRGB-encoded already:
    an export's recorded encoding, or for the pack's variants the output stage the scene turned
    on (the environment variants have none); files of unknown making are taken as linear."""
    if spec.from_files:
        return spec.compiled.get("encoding") == "srgb"
    return any(w.output and w.encoding == "srgb" for w in drawing.wanted)


def facts(drawing: Drawing) -> dict:
    """What made an image, for a baseline's metadata: GL renderer and version, the program's
    label and source hash (for the several programs of a model's primitives the hash covers all
    of them), and the camera."""
    by_program = {p.glo: i for p, i in zip(drawing.programs, drawing.infos)}  # each program once, in order
    infos = [i for i in by_program.values() if i is not None]
    digest = source_hash([i.shader_hash for i in infos]) if len(infos) > 1 else (infos[0].shader_hash if infos else "")
    cam = drawing.camera
    return {"gl_renderer": drawing.gl_renderer, "gl_version": drawing.gl_version, "shader_hash": digest,
            "program": infos[0].label if infos else "",
            "camera": {"eye": [float(v) for v in cam.eye], "target": [float(v) for v in cam.target],
                       "up": [float(v) for v in cam.up], "fov_y": float(cam.fov_y)}}
