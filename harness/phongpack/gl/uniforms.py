"""The uniforms a draw sets: ours from the frame and each primitive, and the user's own.

Each function gives ``{our name: bytes}`` as GL takes them (float32 or int32, matrices column
major); :func:`write` sets them under the program's names (an :class:`Interface` renames them),
skipping those the program does not declare, since GL drops the uniforms a program never reads.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass
from typing import Any, Mapping

import moderngl
import numpy as np

from ..errors import PhongpackError, SceneError, ShaderError
from ..model.camera import normal_matrix
from ..model.frame import Frame
from ..model.lightblock import BLOCK_NAME, light_block_layout, light_block_size
from ..model.lightblock import MEMBERS as BLOCK_MEMBERS
from ..model.program import OUR_UNIFORMS, Interface
from ..model.scene import LIGHT_TYPE_CODES, Material


def mat4_bytes(m: np.ndarray) -> bytes:
    """A row-major (4, 4) matrix as GL's column-major float32 bytes."""
    return np.ascontiguousarray(m.T, dtype=np.float32).tobytes()


def mat3_bytes(m: np.ndarray) -> bytes:
    """A row-major (3, 3) matrix as GL's column-major float32 bytes."""
    return np.ascontiguousarray(m.T, dtype=np.float32).tobytes()


def _vec(values: Any) -> bytes:
    return np.asarray(values, dtype=np.float32).tobytes()


def frame_values(frame: Frame, capacity: int) -> dict[str, bytes]:
    """The frame's view, projection, eye, lights and exposure, the light arrays padded to ``capacity``
    (the program's MAX_LIGHTS; the caller checks that the lights fit)."""
    count = len(frame.lights)

    def array(attr: str) -> bytes:
        values = np.zeros((capacity, 3), dtype=np.float32)
        if count:
            values[:count] = [getattr(light, attr) for light in frame.lights]
        return values.tobytes()

    types = np.zeros(capacity, dtype=np.int32)
    types[:count] = [LIGHT_TYPE_CODES[light.kind] for light in frame.lights]
    return {
        "u_view": mat4_bytes(frame.view), "u_projection": mat4_bytes(frame.projection),
        "u_eye": _vec(frame.camera.eye), "u_light_count": np.int32(count).tobytes(),
        "u_light_position": array("position"), "u_light_ambient": array("ambient"),
        "u_light_diffuse": array("diffuse"), "u_light_specular": array("specular"),
        "u_light_attenuation": array("attenuation"), "u_light_type": types.tobytes(),
        "u_light_direction": array("axis"), "u_light_spot": array("cone"),
        "u_light_model_ambient": _vec(frame.lighting.ambient), "u_viewer": _vec(frame.viewer),
        "u_exposure": np.float32(frame.output.exposure).tobytes(),
    }


def primitive_values(model: np.ndarray, material: Material, back: Material | None = None) -> dict[str, bytes]:
    """One primitive's model and normal matrices, its material, and the back faces' ``back``
    (the front one where None)."""
    back = back if back is not None else material
    values = {"u_model": mat4_bytes(model), "u_normal_matrix": mat3_bytes(normal_matrix(model)),
              "u_material_ior": _vec(material.ior),
              "u_material_reflectivity": np.float32(material.reflectivity).tobytes()}
    for prefix, m in (("u_material_", material), ("u_back_material_", back)):
        values.update({prefix + "ambient": _vec(m.ambient), prefix + "diffuse": _vec(m.diffuse),
                       prefix + "specular": _vec(m.specular), prefix + "shininess": np.float32(m.shininess).tobytes(),
                       prefix + "emission": _vec(m.emission)})
    return values


def write(program: moderngl.Program, members: Collection[str], interface: Interface,
          values: Mapping[str, bytes]) -> None:
    """Set each of ``values`` (by our names) under the program's name for it, where ``members``
    (the program's active uniform names) has it."""
    for ours, data in values.items():
        name = interface.uniform(ours)
        if name in members:
            program[name].write(data)


def light_capacity_of(program: moderngl.Program, members: Collection[str], interface: Interface,
                      default: int, count: int, label: str) -> int:
    """The length of ``program``'s light arrays (its MAX_LIGHTS; ``default`` when it reads none),
    after checking that ``count`` lights fit."""
    arrays = [interface.uniform(ours) for ours in ("u_light_position", "u_light_diffuse")]
    n = max((program[name].array_length for name in arrays if name in members), default=default)
    if count > n:
        raise SceneError(f"lights: {count} lights given but {label} holds {n} (its MAX_LIGHTS)")
    return n


#: glGetActiveUniformsiv's queries, and glGetUniformIndices's answer for a name not in the program.
GL_UNIFORM_SIZE, GL_UNIFORM_BLOCK_INDEX, GL_UNIFORM_OFFSET, GL_UNIFORM_ARRAY_STRIDE = 0x8A38, 0x8A3A, 0x8A3B, 0x8A3C
GL_INVALID_INDEX = 0xFFFFFFFF


@dataclass(frozen=True)
class LightBlock:
    """A program's light block as its GL laid it out (checked against phongpack's std140 layout):
    its name, index and bytes, MAX_LIGHTS, whether it holds the light-type members, and the
    program's names of its members (for the program's member set)."""

    name: str
    index: int
    size: int
    capacity: int
    light_types: bool
    members: frozenset


def gl_member_layout(get_proc: Callable[[str], int], program: moderngl.Program,
                     names: Sequence[str]) -> dict[str, tuple[int, int, int, int]]:
    """name -> (block index, offset, array stride, array size) of each of ``names`` that is an
    active uniform of ``program``, as its GL reports them (glGetUniformIndices and
    glGetActiveUniformsiv; an array by its ``name[0]``). The caller holds the context current."""
    indices_of = ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.c_int, ctypes.POINTER(ctypes.c_char_p),
                                  ctypes.POINTER(ctypes.c_uint))(get_proc("glGetUniformIndices"))
    query = ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.c_int, ctypes.POINTER(ctypes.c_uint), ctypes.c_uint,
                             ctypes.POINTER(ctypes.c_int))(get_proc("glGetActiveUniformsiv"))
    n = len(names)
    c_names = (ctypes.c_char_p * n)(*(name.encode() for name in names))
    indices = (ctypes.c_uint * n)()
    indices_of(program.glo, n, c_names, indices)
    found = [(name, index) for name, index in zip(names, indices) if index != GL_INVALID_INDEX]
    if not found:
        return {}
    wanted = (ctypes.c_uint * len(found))(*(index for _, index in found))
    columns = []
    for pname in (GL_UNIFORM_BLOCK_INDEX, GL_UNIFORM_OFFSET, GL_UNIFORM_ARRAY_STRIDE, GL_UNIFORM_SIZE):
        out = (ctypes.c_int * len(found))()
        query(program.glo, len(found), wanted, pname, out)
        columns.append(list(out))
    return {name: tuple(col[k] for col in columns) for k, (name, _) in enumerate(found)}


def light_block_of(get_proc: Callable[[str], int], program: moderngl.Program, interface: Interface,
                   label: str) -> LightBlock | None:
    """``program``'s light block (``interface``'s name for PPLights), or None when it reads the
    light arrays. Raises ShaderError naming the member when the GL's offsets are not the std140
    layout phongpack packs (model.lightblock; a block of the app's own, members in another order)."""
    name = interface.uniform(BLOCK_NAME)
    if name not in program or not isinstance(program[name], moderngl.UniformBlock):
        return None
    block = program[name]
    ours = [m[0] for m in BLOCK_MEMBERS]
    theirs = {o: interface.uniform(o) for o in ours}
    gl = gl_member_layout(get_proc, program, [theirs[o] + ("[0]" if o != "u_light_count" else "") for o in ours])
    gl = {o: gl.get(theirs[o] + ("[0]" if o != "u_light_count" else "")) for o in ours}
    position = gl["u_light_position"]
    if position is None or position[0] != block.index:
        raise ShaderError(f"{label}: uniform block {name} has no {theirs['u_light_position']} array; expected "
                          "phongpack's light block (docs/shaders.md)")
    capacity, types = position[3], gl["u_light_type"] is not None
    for member in light_block_layout(capacity, types):
        have = gl[member.name]
        what = f"{label}: uniform block {name}: {theirs[member.name]}"
        if have is None or have[0] != block.index:
            raise ShaderError(f"{what}: not in the block; expected {member.declaration} (docs/shaders.md)")
        if (have[1], have[2] if member.stride else 0) != (member.offset, member.stride):
            raise ShaderError(f"{what}: the GL puts it at byte {have[1]} (array stride {have[2]}); phongpack's "
                              f"std140 layout at byte {member.offset} (stride {member.stride}): expected "
                              "layout(std140) and the members in docs/shaders.md's order")
    if block.size != light_block_size(capacity, types):
        raise ShaderError(f"{label}: uniform block {name}: {block.size} bytes; phongpack's layout of "
                          f"{capacity} lights takes {light_block_size(capacity, types)} (a member of the app's own?)")
    return LightBlock(name=name, index=block.index, size=block.size, capacity=capacity, light_types=types,
                      members=frozenset(theirs[m.name] for m in light_block_layout(capacity, types)))


#: Ours that the light block holds (a block program's frame values leave them to the block).
BLOCK_UNIFORMS = frozenset(m[0] for m in BLOCK_MEMBERS)


#: GL type enum -> GLSL type name, for messages about users' uniforms.
GLSL_TYPES = {
    0x1406: "float", 0x8B50: "vec2", 0x8B51: "vec3", 0x8B52: "vec4",
    0x1404: "int", 0x8B53: "ivec2", 0x8B54: "ivec3", 0x8B55: "ivec4",
    0x1405: "uint", 0x8DC6: "uvec2", 0x8DC7: "uvec3", 0x8DC8: "uvec4",
    0x8B56: "bool", 0x8B57: "bvec2", 0x8B58: "bvec3", 0x8B59: "bvec4",
    0x8B5A: "mat2", 0x8B5B: "mat3", 0x8B5C: "mat4",
}


def _declared(uniform: Any) -> str:
    """A uniform's declaration as GLSL writes it, e.g. ``vec3 u_tint`` or ``vec2 u_arr[3]``."""
    kind = GLSL_TYPES.get(uniform.gl_type, f"type 0x{uniform.gl_type:04X}")
    return f"{kind} {uniform.name}" + (f"[{uniform.array_length}]" if uniform.array_length > 1 else "")


def check_extra_uniforms(program: moderngl.Program, values: Mapping[str, Any],
                         interface: Interface | None = None) -> dict[str, bytes]:
    """The bytes of each user uniform, after checking it against the program's active uniforms.

    Raises PhongpackError naming ``uniforms.<name>`` and what the program declares when the
    program has no such active uniform, or the value's type or length differs.
    """
    interface = interface or Interface()
    ours = {interface.uniform(name) for name in OUR_UNIFORMS}
    out: dict[str, bytes] = {}
    for name, value in values.items():
        if name in ours:
            raise PhongpackError(f"uniforms.{name}: set by phongpack from the scene; give your own uniforms only")
        if name not in program or not isinstance(program[name], moderngl.Uniform):
            own = sorted(n for n in program if isinstance(program[n], moderngl.Uniform) and n not in ours)
            declared = (f"its own active uniforms are {', '.join(_declared(program[n]) for n in own)}" if own
                        else "it has no active uniform besides phongpack's")
            raise PhongpackError(f"uniforms.{name}: the program has no active uniform {name} ({declared})")
        uniform = program[name]
        kind = GLSL_TYPES.get(uniform.gl_type)
        items = list(value) if isinstance(value, (list, tuple)) else [value]
        want = uniform.dimension * uniform.array_length
        if kind is None:
            raise PhongpackError(f"uniforms.{name}: the program declares {_declared(uniform)}, which the harness "
                                 f"cannot set from a number list")
        integral = kind.startswith(("int", "ivec", "uint", "uvec", "bool", "bvec"))
        if len(items) != want or (integral and not all(float(v).is_integer() for v in items)):
            what = ("integer" if integral else "number") + ("s" if want > 1 else "")
            got = list(value) if isinstance(value, tuple) else value
            raise PhongpackError(f"uniforms.{name}: the program declares {_declared(uniform)}, which takes {want} "
                                 f"{what}; got {got!r}")
        dtype = {"f": np.float32, "i": np.int32, "I": np.uint32, "u": np.uint32}.get(uniform.fmt[-1], np.float32)
        out[name] = np.asarray(items, dtype=dtype).tobytes()
    return out


