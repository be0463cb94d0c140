"""The light data as one std140 uniform block (``PPLights``): its layout and its packing.

``phongpack export --lights ubo`` writes the light arrays of glsl/chunks/lighting.glsl as the
members of one ``layout(std140) uniform PPLights`` block (PP_LIGHTS_UBO). std140 fixes every
offset, so an app fills the block from a C struct or a Float32Array without asking the GL; this
module is that layout, written once: docs/shaders.md's offset table is tested against
:func:`light_block_layout`, the harness fills a program's block with :func:`pack_light_block`,
and the GL's own offsets are checked against it before a draw (phongpack.gl.uniforms).

std140, for the members here: an ``int`` aligns to 4 bytes; an array's elements are each
rounded up to a vec4 (16 bytes), ``int`` and ``vec3`` alike, and the array starts on a multiple
of 16. So the count takes bytes 0-3 (4-15 are padding) and each per-light array 16 bytes a light.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from .scene import Light

#: The block's name in the shaders (renameable, as a uniform is: ``--rename PPLights=Lights``).
BLOCK_NAME = "PPLights"
#: The binding point the block is read from: the app calls glUniformBlockBinding(program,
#: index, 0) and glBindBufferBase(GL_UNIFORM_BUFFER, 0, buffer); GLSL 3.30 and ES 3.00 have no
#: ``layout(binding = ...)``.
BLOCK_BINDING = 0
#: GL_MAX_UNIFORM_BLOCK_SIZE every OpenGL 3.3 and OpenGL ES 3.0 (and WebGL2) gives, in bytes.
GUARANTEED_BLOCK_BYTES = 16384
#: Bytes of one std140 array element (a vec3 or an int, each rounded up to a vec4).
ELEMENT_BYTES = 16
#: The block's members in order: (our name, GLSL type, per light, the Light attribute it holds).
#: The light-type members come last, so a buffer packed with them also serves a program without.
MEMBERS: tuple[tuple[str, str, bool, str], ...] = (
    ("u_light_count", "int", False, ""),
    ("u_light_position", "vec3", True, "position"),
    ("u_light_ambient", "vec3", True, "ambient"),
    ("u_light_diffuse", "vec3", True, "diffuse"),
    ("u_light_specular", "vec3", True, "specular"),
    ("u_light_attenuation", "vec3", True, "attenuation"),
    ("u_light_type", "int", True, "kind"),
    ("u_light_direction", "vec3", True, "axis"),
    ("u_light_spot", "vec3", True, "cone"),
)
#: The members PP_LIGHT_TYPES adds.
TYPE_MEMBERS = ("u_light_type", "u_light_direction", "u_light_spot")
#: Bytes before the first array: the count, padded to the arrays' 16-byte alignment.
HEAD_BYTES = 16


@dataclass(frozen=True)
class BlockMember:
    """One member of the block: its std140 ``offset`` in bytes, ``stride`` between array
    elements (0 for the count) and ``length`` (elements; 1 for the count)."""

    name: str
    glsl_type: str
    offset: int
    stride: int
    length: int

    @property
    def declaration(self) -> str:
        """The member as the block declares it, e.g. ``vec3 u_light_position[MAX_LIGHTS]``."""
        return f"{self.glsl_type} {self.name}" + ("[MAX_LIGHTS]" if self.stride else "")


def bytes_per_light(light_types: bool) -> int:
    """Bytes one light adds to the block: 16 for each of its 5 arrays (8 with light types)."""
    return ELEMENT_BYTES * sum(1 for name, _, per_light, _ in MEMBERS
                               if per_light and (light_types or name not in TYPE_MEMBERS))


def light_block_layout(max_lights: int, light_types: bool = False) -> tuple[BlockMember, ...]:
    """The block's members at MAX_LIGHTS = ``max_lights``, with PP_LIGHT_TYPES's or without."""
    out, offset = [], 0
    for name, glsl_type, per_light, _ in MEMBERS:
        if name in TYPE_MEMBERS and not light_types:
            continue
        if per_light:
            offset = -(-offset // ELEMENT_BYTES) * ELEMENT_BYTES  # an array starts on a vec4 boundary
            out.append(BlockMember(name, glsl_type, offset, ELEMENT_BYTES, max_lights))
            offset += ELEMENT_BYTES * max_lights
        else:
            out.append(BlockMember(name, glsl_type, offset, 0, 1))
            offset += 4
    return tuple(out)


def light_block_size(max_lights: int, light_types: bool = False) -> int:
    """The block's bytes (GL_UNIFORM_BLOCK_DATA_SIZE): 16 + 80 a light (128 with light types)."""
    return HEAD_BYTES + bytes_per_light(light_types) * max_lights


def block_light_limit(light_types: bool = False) -> int:
    """The largest MAX_LIGHTS whose block fits GUARANTEED_BLOCK_BYTES: 204, or 127 with light types."""
    return (GUARANTEED_BLOCK_BYTES - HEAD_BYTES) // bytes_per_light(light_types)


def pack_light_block(lights: "Sequence[Light]", max_lights: int, light_types: bool = False) -> bytes:
    """The block's bytes for ``lights`` (float32 and int32, little-endian as the GL reads them on
    every platform this runs on): the count, then each array's first ``len(lights)`` elements;
    the rest, std140's padding included, zero. The caller checks that the lights fit."""
    from .scene import LIGHT_TYPE_CODES

    if len(lights) > max_lights:
        raise ValueError(f"{len(lights)} lights do not fit a block of MAX_LIGHTS {max_lights}")
    data = np.zeros(light_block_size(max_lights, light_types) // 4, dtype="<f4")
    ints = data.view("<i4")  # the same bytes, for the int members
    attrs = {name: attr for name, _, _, attr in MEMBERS}
    for member in light_block_layout(max_lights, light_types):
        start = member.offset // 4
        if member.name == "u_light_count":
            ints[start] = len(lights)
            continue
        words = data[start:start + member.length * 4].reshape(member.length, 4)  # (MAX_LIGHTS, 4)
        for i, light in enumerate(lights):
            value = getattr(light, attrs[member.name])
            if member.glsl_type == "int":
                words[i].view("<i4")[0] = LIGHT_TYPE_CODES[value]
            else:
                words[i, :3] = np.asarray(value, dtype=np.float64)
    return data.tobytes()


def offset_table(max_lights: int | str = "N", light_types: bool = True) -> str:
    """docs/shaders.md's offset table of the block (``max_lights``: a number, or "N" for the
    formulas in terms of MAX_LIGHTS). A test holds the docs' table to this text."""
    rows = ["| member | std140 offset (bytes) | array stride | bytes |", "|---|---|---|---|"]
    for name, glsl_type, per_light, _ in MEMBERS:
        if name in TYPE_MEMBERS and not light_types:
            continue
        member = next(m for m in light_block_layout(1, True) if m.name == name)
        if not per_light:
            rows.append(f"| `{glsl_type} {name}` | {member.offset} | - | 4 (+12 padding) |")
            continue
        k = (member.offset - HEAD_BYTES) // ELEMENT_BYTES  # arrays before this one
        if isinstance(max_lights, int):
            offset, size = str(HEAD_BYTES + k * ELEMENT_BYTES * max_lights), str(ELEMENT_BYTES * max_lights)
        else:
            offset = f"16 + {16 * k} {max_lights}" if k else "16"
            size = f"16 {max_lights}"
        suffix = " (light types)" if name in TYPE_MEMBERS else ""
        rows.append(f"| `{glsl_type} {name}[MAX_LIGHTS]`{suffix} | {offset} | 16 | {size} |")
    return "\n".join(rows)
