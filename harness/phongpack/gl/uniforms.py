"""The uniforms a draw sets: ours from the frame and each primitive, and the user's own.

Each function gives ``{our name: bytes}`` as GL takes them (float32 or int32, matrices column
major); :func:`write` sets them under the program's names (an :class:`Interface` renames them),
skipping those the program does not declare, since GL drops the uniforms a program never reads.
"""

from __future__ import annotations

from collections.abc import Collection
from typing import Any, Mapping

import moderngl
import numpy as np

from ..errors import PhongpackError, SceneError
from ..model.camera import normal_matrix
from ..model.frame import Frame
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


