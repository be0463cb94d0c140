"""The GPU renderer: draws a mesh with one of the shader variants into a float32 RGBA target.

One :class:`Renderer` owns one GL context and reuses it for every render: programs are cached
by (shader folder, variant, defines), mesh buffers by mesh, and framebuffers for the last four sizes drawn.
"""

from __future__ import annotations

import ctypes
import functools
import weakref
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence

import moderngl
import numpy as np
import trimesh

from .context import GLContext, create_context
from .meshcache import DEFAULT_MESH_CACHE_BYTES, MeshCache
from ..libprivate import moderngl_released
from ..errors import EnvMapError, PhongpackError, SceneError, ShaderError, opt
from ..model.frame import Frame, resolve_frame
from ..model.camera import normal_matrix
from ..model.meshes import LoadedMesh
from ..model.scene import LIGHT_TYPE_CODES, Material, Scene, load_scene
from ..model.textures import Texture
from ..model.variants import Features
from ..reference.visibility import Visibility
from ..model.program import OUR_UNIFORMS, Interface, ProgramSpec, expected_names
from ..model.variants import ENVIRONMENT_VARIANTS, REFLECTING_VARIANTS, VARIANTS, lighting_features, variant_features
from .shaders import (DEFAULT_MAX_LIGHTS, ProgramCache, default_glsl_dir, open_shader_folder, source_hash,
                      variant_defines)

# Uniform components one light takes: five vec3 arrays, each element padded to a vec4 slot.
COMPONENTS_PER_LIGHT = 20
# Components the rest of the interface takes (3 mat4, 1 mat3, 6 vec3/float/int), rounded up.
COMPONENTS_FIXED = 128


def light_limit(info: dict[str, Any]) -> int:
    """Largest MAX_LIGHTS the uniform limits of both stages allow (an estimate; linking decides)."""
    components = min(int(info.get("GL_MAX_VERTEX_UNIFORM_COMPONENTS", 1024)),
                     int(info.get("GL_MAX_FRAGMENT_UNIFORM_COMPONENTS", 1024)))
    return max((components - COMPONENTS_FIXED) // COMPONENTS_PER_LIGHT, 0)


def size_limit(info: dict[str, Any]) -> int:
    """Largest framebuffer side this context renders: renderbuffer size and viewport bounds."""
    viewport = info.get("GL_MAX_VIEWPORT_DIMS", (16384, 16384))
    return int(min(int(info.get("GL_MAX_RENDERBUFFER_SIZE", 16384)), *viewport))


def _mat4(m: np.ndarray) -> bytes:
    """A row-major (4, 4) matrix as GL's column-major float32 bytes."""
    return np.ascontiguousarray(m.T, dtype=np.float32).tobytes()


def front_face(model: np.ndarray) -> str:
    """GL's front-face winding of a mesh drawn with ``model``: counter-clockwise triangles (seen
    from outside) stay counter-clockwise on screen unless the model matrix mirrors them
    (negative determinant)."""
    return "cw" if np.linalg.det(model[:3, :3]) < 0 else "ccw"


#: One draw of :meth:`Renderer.draw`: vertex array, first index, index count (-1: all),
#: front-face winding, and a callable run before the draw (sets its uniforms), or None.
DrawItem = tuple[moderngl.VertexArray, int, int, str, "Callable[[], None] | None"]


def _mat3(m: np.ndarray) -> bytes:
    """A row-major (3, 3) matrix as GL's column-major float32 bytes."""
    return np.ascontiguousarray(m.T, dtype=np.float32).tobytes()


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


class _GpuMesh:
    """Vertex and index buffers of one model, its textures, and a vertex array per program."""

    def __init__(self, ctx: moderngl.Context, loaded: LoadedMesh) -> None:
        self.positions = ctx.buffer(loaded.positions.astype(np.float32).tobytes())
        self.normals = ctx.buffer(loaded.normals.astype(np.float32).tobytes())
        self.texcoords = ctx.buffer(loaded.texcoords.astype(np.float32).tobytes())
        self.colors = ctx.buffer(loaded.colors.astype(np.float32).tobytes())
        self.indices = ctx.buffer(loaded.faces.astype(np.uint32).tobytes())
        self.vaos: dict[tuple, moderngl.VertexArray] = {}
        # By the model's Texture itself (held, so its id cannot be reused by another one).
        self.textures: dict[Texture, moderngl.Texture] = {}

    def vao(self, ctx: moderngl.Context, program: moderngl.Program,
            interface: Interface | None = None) -> moderngl.VertexArray:
        """The vertex array binding this mesh to ``program``'s active attributes (by the
        program's names for a_position, a_normal, a_texcoord and a_color)."""
        interface = interface or Interface()
        names = tuple(interface.attribute(n) for n in ("a_position", "a_normal", "a_texcoord", "a_color"))
        key = (program.glo, names)
        vao = self.vaos.get(key)
        if vao is None:
            buffers = ((self.positions, "3f"), (self.normals, "3f"), (self.texcoords, "2f"), (self.colors, "3f"))
            content = [(buf, fmt, name) for (buf, fmt), name in zip(buffers, names) if name in program]
            vao = ctx.vertex_array(program, content, self.indices, index_element_size=4)
            self.vaos[key] = vao
        return vao

    def texture(self, ctx: moderngl.Context, texture: Texture | None) -> moderngl.Texture:
        """The GL texture of one of the model's maps (uploaded once), or a white texel for None."""
        from .textures import upload, white

        if texture is None:
            return white(ctx)
        gl_texture = self.textures.get(texture)
        if gl_texture is None:
            gl_texture = self.textures[texture] = upload(ctx, texture)
        return gl_texture

    def release(self) -> None:
        """Free the GL objects."""
        for vao in self.vaos.values():
            vao.release()
        for texture in self.textures.values():
            texture.release()
        for buf in (self.positions, self.normals, self.texcoords, self.colors, self.indices):
            buf.release()


#: Sampler uniform -> (texture unit, the Material attribute holding its map).
SAMPLERS = {"u_diffuse_map": (0, "diffuse_map"), "u_specular_map": (1, "specular_map"),
            "u_emission_map": (2, "emission_map")}
#: glEnable name of GL_TEXTURE_CUBE_MAP_SEAMLESS (OpenGL 3.2 core and later).
GL_TEXTURE_CUBE_MAP_SEAMLESS = 0x884F
#: The texture unit of u_environment, the scene's environment cube map.
ENVIRONMENT_UNIT = 3
#: glPixelStorei's GL_PACK_INVERT_MESA (GL_MESA_pack_invert): read-backs write rows top-down.
GL_PACK_INVERT_MESA = 0x8758


@dataclass(frozen=True)
class RendererOptions:
    """How to make a :class:`Renderer`: the settings every rendering tool takes."""

    backend: str | None = None  # "auto", "egl", "osmesa"; None: PHONGPACK_BACKEND or auto
    glsl_dir: Path | None = None  # None: PHONGPACK_GLSL_DIR or the pack's glsl/
    max_lights: int = DEFAULT_MAX_LIGHTS
    api: str = "gl"  # "gl" (desktop OpenGL 3.3 core) or "gles" (OpenGL ES 3)

    def create(self) -> "Renderer":
        """A new Renderer (one GL context) with these settings."""
        return Renderer(backend=self.backend, glsl_dir=self.glsl_dir, max_lights=self.max_lights, api=self.api)


class Renderer:
    """Renders meshes with the phongpack shaders on one reusable GL context.

    Parameters
    ----------
    backend : {"auto", "egl", "osmesa"}
        Context backend; auto tries EGL, then OSMesa. PHONGPACK_BACKEND applies when None.
    glsl_dir : path, optional
        Shader folder: the pack's source layout (``glsl/``) or the drop-in layout of
        ``glsl/dist/330`` (``glsl/dist/300es`` with ``api="gles"``); default PHONGPACK_GLSL_DIR
        or the pack's ``glsl/``. Programs named by files (``vertex=``, ``fragment=``) need no folder.
    max_lights : int
        Capacity of the light arrays (the MAX_LIGHTS define), 1 to the context's limit.
    api : {"gl", "gles"}
        ``gl``: a desktop OpenGL 3.3 core context, which compiles ``#version 330 core`` files.
        ``gles``: an OpenGL ES 3 context through EGL, which compiles ``#version 300 es`` files
        as they are (glsl/dist/300es); the source layout is compiled with the ``300 es`` and
        precision lines of those copies. A user's file written for the other API is refused.
    mesh_cache_bytes : int
        The bound, in bytes, on what the renderer keeps of the model files and trimesh objects it
        was given (their LoadedMesh and its GPU buffers; :mod:`phongpack.gl.meshcache`), so that
        the next call with the same input draws at a LoadedMesh's speed. Default 1 GiB.
    """

    def __init__(self, backend: str | None = "auto", glsl_dir: str | Path | None = None,
                 max_lights: int = DEFAULT_MAX_LIGHTS, api: str = "gl",
                 mesh_cache_bytes: int = DEFAULT_MESH_CACHE_BYTES) -> None:
        self.meshes = MeshCache(mesh_cache_bytes)  # first: a bad bound is refused before a context is made
        self.shaders = open_shader_folder(glsl_dir if glsl_dir is not None else default_glsl_dir())
        self.glsl_dir = self.shaders.path
        self.gl: GLContext = create_context(backend, api)
        self.ctx = self.gl.ctx
        self.info = dict(self.ctx.info)
        limit = light_limit(self.info)
        if not isinstance(max_lights, int) or isinstance(max_lights, bool) or not 1 <= max_lights <= limit:
            self.gl.release()
            raise PhongpackError(f"{opt('max_lights')}: expected an integer from 1 to {limit} (this GL's uniform limit); got {max_lights!r}")
        self.max_lights = max_lights
        self.max_size = size_limit(self.info)
        self.programs = ProgramCache(self.ctx, self.api)
        self._meshes: dict[int, tuple[np.ndarray, _GpuMesh]] = {}
        self._graveyard: list[_GpuMesh] = []  # buffers of dead meshes, released at the next upload
        self._targets: dict[tuple[int, int], moderngl.Framebuffer] = {}
        self.last_program: moderngl.Program | None = None  # what render_frame drew with last
        self.last_programs: list[moderngl.Program] = []  # ... per primitive
        self.last_camera = None  # the camera of that frame (a baseline records it)
        self.last_materials: tuple[Material, ...] = ()  # ... and its resolved materials (scene keys applied)
        self.last_lighting: Features = Features()  # ... and its lighting options (variants.lighting_features)
        # Programs that light in the vertex stage (the gouraud variants): drawn in one pass.
        self._vertex_lit: set[int] = set()
        self._environments: list[tuple[object, moderngl.TextureCube]] = []  # (CubeMap, its GL texture)
        self._background_vao: moderngl.VertexArray | None = None
        # glPixelStorei, where GL_MESA_pack_invert lets a read-back write rows top-down (None: not here).
        self._pixel_store = None
        address = self.gl.get_proc("glPixelStorei") if "GL_MESA_pack_invert" in self.ctx.extensions else 0
        if address:
            self._pixel_store = ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.c_int)(address)
        # Whether float cube maps filter linearly: always on desktop GL; ES needs an extension.
        self.float_cube_filtering = self.api == "gl" or "GL_OES_texture_float_linear" in self.ctx.extensions

    @property
    def backend(self) -> str:
        """Name of the backend that made the context."""
        return self.gl.backend

    @property
    def api(self) -> str:
        """The context's client API: "gl" (desktop OpenGL) or "gles" (OpenGL ES)."""
        return self.gl.api

    def light_capacity(self, count: int) -> int:
        """MAX_LIGHTS of the program that draws ``count`` lights: the next power of two, at most
        ``max_lights``. A light loop as long as the scene's runs up to a third faster on llvmpipe
        than one of the full capacity, and the buckets keep the number of programs small."""
        capacity = 1
        while capacity < count:
            capacity *= 2
        return min(capacity, self.max_lights)

    def program(self, shading: str, specular: str | None = None, lights: int | None = None,
                features: Features = Features()) -> moderngl.Program:
        """The cached program of a variant (compiled on first use).

        ``lights``: the number of lights it will draw (see :meth:`light_capacity`); None gives
        the full capacity ``max_lights``, the program of the drop-in files. ``features``: the
        surface options it is compiled with (PP_VERTEX_COLOR ...); drop-in files get only the
        options that are on, and a file without the option's ``#define`` line is refused.
        """
        capacity = self.max_lights if lights is None else self.light_capacity(lights)
        defines = {**variant_defines(shading, specular, capacity), **features.defines()}
        if shading in ENVIRONMENT_VARIANTS:
            specular = None  # nothing to choose: the environment variants draw no highlight
        if self.shaders.layout == "drop-in" and specular is not None and specular != ("blinn" if VARIANTS[shading][2] else "phong"):
            raise ShaderError(f"specular: {self.shaders.path} holds drop-in files, compiled as they are; "
                              f"its {shading} files fix their highlight, so {specular} cannot be chosen")
        program = self.programs.get(self.shaders, shading, defines)
        if shading == "gouraud":
            self._vertex_lit.add(program.glo)  # gouraud: its cost is its vertex stage
        return program

    def program_for(self, spec: ProgramSpec, lights: int | None = None) -> moderngl.Program:
        """The program a :class:`~phongpack.model.program.ProgramSpec` names: its two files as they
        are, or a variant of this renderer's shader folder (see :meth:`program`)."""
        if spec.from_files:
            return self.programs.get_files(spec.vertex, spec.fragment)
        return self.program(spec.shading, spec.specular, lights=lights)

    def program_notes(self, program: moderngl.Program, interface: Interface | None = None,
                      loaded: LoadedMesh | None = None, shading: str | None = None) -> list[str]:
        """Our uniforms and attributes that ``program`` (drawing ``shading``; None: a lit variant)
        does not use (never set), and with ``loaded`` what the model has that the program does
        not read: notes, not errors."""
        interface = interface or Interface()
        # A program without a map or vertex colour has that option off, not a name missing.
        uniforms, attributes = expected_names(shading)
        if interface.uniform("u_viewer") in program:  # the fixed-function model sees from u_viewer
            uniforms = tuple(u for u in uniforms if u != "u_eye")
        unused = [f"{ours}" + (f" ({interface.uniform(ours)})" if interface.uniform(ours) != ours else "")
                  for ours in uniforms if interface.uniform(ours) not in program]
        unused += [f"{ours}" + (f" ({interface.attribute(ours)})" if interface.attribute(ours) != ours else "")
                   for ours in attributes if interface.attribute(ours) not in program]
        info = self.programs.info.get(program.glo)
        label = info.label if info else "program"
        notes = [f"{label} does not use {', '.join(unused)} (never set)"] if unused else []
        if loaded is not None:
            # The programs the last frame drew each primitive with, when it drew this model.
            drawn = self.last_programs if len(self.last_programs) == len(loaded.primitives) else []
            if shading not in ENVIRONMENT_VARIANTS:  # which read no map or colour by design
                # The frame's materials carry the scene's reflectivity; the file's do not.
                materials = self.last_materials if drawn else ()
                reflecting = shading in REFLECTING_VARIANTS  # gouraud ignores reflectivity
                lighting = self.last_lighting if drawn else Features()
                notes += self.feature_notes(drawn or [program] * len(loaded.primitives), loaded, interface, label,
                                            materials if reflecting else (), lighting.fixed_function)
                if lighting.fixed_function and any(loaded.features(i).emission_map for i in range(len(loaded.primitives))):
                    notes.append(f"{label} draws the model's emission map not at all under the fixed-function model "
                                 "(OpenGL 1.x has none), nor does the oracle")
                for ours, on, what, option in (
                        ("u_light_type", lighting.light_types, "directional or spot lights", "PP_LIGHT_TYPES"),
                        ("u_viewer", lighting.fixed_function, 'lighting.model = "fixed-function"', "PP_FIXED_FUNCTION"),
                        ("u_back_material_diffuse", lighting.two_sided, "lighting.two_sided = true", "PP_TWO_SIDED")):
                    if on and interface.uniform(ours) not in program:
                        notes.append(f"{label} reads no {ours}, but the scene has {what}: drawn without, while the "
                                     f"oracle draws them (turn on {option} in both files)")
                # The other way round: an option on in the files that the scene does not ask for
                # (point lights read through u_light_type draw the same, so only these two).
                for ours, on, what, option in (
                        ("u_viewer", lighting.fixed_function, 'lighting.model = "seed"', "PP_FIXED_FUNCTION"),
                        ("u_back_material_diffuse", lighting.two_sided, "lighting.two_sided = false", "PP_TWO_SIDED")):
                    if drawn and not on and interface.uniform(ours) in program:
                        notes.append(f"{label} has {option} on (it reads {ours}), but the scene has {what}: drawn "
                                     f"with it, while the oracle draws without (set the scene key, or turn {option} "
                                     "off in both files)")
                if shading == "gouraud" and any(m.reflectivity > 0.0 for m in materials):
                    notes.append(f"{label} ignores the material reflectivity (Gouraud has no per-fragment "
                                 f"normal to reflect with); phong and blinn-phong mix it in")
        return notes

    @staticmethod
    def feature_notes(programs: Sequence[moderngl.Program], loaded: LoadedMesh, interface: Interface,
                      label: str, materials: "Sequence[Material]" = (), fixed_function: bool = False) -> list[str]:
        """What the model has that the program drawing a primitive does not read (a map, vertex
        colours, and with ``materials``, the frame's resolved ones, a reflectivity above 0): drawn
        without it, while the oracle draws the model as its file and scene say. Under the
        ``fixed_function`` model an emission map is drawn by neither (GL 1.x has none)."""
        needs = {"a_color": "vertex colours", "u_diffuse_map": "a diffuse map",
                 "u_specular_map": "a specular map", "u_emission_map": "an emission map",
                 "u_material_reflectivity": "a material reflectivity above 0"}
        option = {"a_color": "PP_VERTEX_COLOR", "u_diffuse_map": "PP_DIFFUSE_MAP",
                  "u_specular_map": "PP_SPECULAR_MAP", "u_emission_map": "PP_EMISSION_MAP",
                  "u_material_reflectivity": "PP_REFLECTION"}
        lacking: set[str] = set()
        for i, program in enumerate(programs):
            f = loaded.features(i)
            for ours, on in (("a_color", f.vertex_color), ("u_diffuse_map", f.diffuse_map),
                             ("u_specular_map", f.specular_map),
                             ("u_emission_map", f.emission_map and not fixed_function)):
                name = interface.attribute(ours) if ours.startswith("a_") else interface.uniform(ours)
                if on and name not in program:
                    lacking.add(ours)
            # PP_REFLECTION off drops the sampler and ρ: the oracle still mixes the mirror in.
            name = interface.uniform("u_material_reflectivity")
            if materials and materials[loaded.primitives[i].material].reflectivity > 0.0 and name not in program:
                lacking.add("u_material_reflectivity")
        missing = [ours for ours in needs if ours in lacking]
        if not missing:
            return []
        return [f"{label} reads no {' and no '.join(ours for ours in missing)}, but the model has "
                f"{' and '.join(needs[ours] for ours in missing)}: drawn without, while the oracle draws them "
                f"(turn on {', '.join(option[ours] for ours in missing)} in both files)"]

    def files_read(self) -> set[Path]:
        """Every shader file a program of this renderer was compiled from (includes too)."""
        return {f for info in self.programs.info.values() for f in info.files}

    def _gpu_mesh(self, loaded: LoadedMesh) -> _GpuMesh:
        """Buffers for ``loaded``, uploaded once and reused until it dies. A LoadedMesh's arrays
        are read-only (changing one means a new LoadedMesh), so its identity names its data."""
        key = id(loaded)
        entry = self._meshes.get(key)
        if entry is not None and entry[0] is loaded.positions:
            return entry[1]
        with self.ctx:
            self._bury()
            if entry is not None:
                entry[1].release()
            try:
                gpu = _GpuMesh(self.ctx, loaded)
            except moderngl.Error as exc:  # GL_OUT_OF_MEMORY, or a size the driver refuses
                megabytes = (loaded.positions.size * 4 * 2 + loaded.texcoords.size * 4 + loaded.colors.size * 4
                             + loaded.faces.size * 4) / 2**20
                raise PhongpackError(f"mesh: {len(loaded.faces):,} triangles and {len(loaded.positions):,} vertices "
                                     f"need {megabytes:.0f} MB of GL buffers, which this GL refused "
                                     f"({' '.join(str(exc).split())[:120]}); use a smaller mesh") from None
        self._meshes[key] = (loaded.positions, gpu)
        # A weak reference to self: the callback must not keep the renderer (and its GL
        # context) alive as long as the mesh lives.
        weakref.finalize(loaded, Renderer._forget, weakref.ref(self), key, gpu)
        return gpu

    @staticmethod
    def _forget(renderer_ref: "weakref.ref[Renderer]", key: int, gpu: _GpuMesh) -> None:
        """A mesh died (weakref.finalize): queue its buffers for release.

        This may run inside any GL call (garbage collection), so it touches no GL itself:
        making a context current here and releasing it would leave none current.
        """
        self = renderer_ref()
        if self is None:
            return
        entry = self._meshes.get(key)
        if entry is not None and entry[1] is gpu:
            del self._meshes[key]
            self._graveyard.append(gpu)

    def _bury(self) -> None:
        """Release queued buffers of dead meshes; the caller holds the context current."""
        while self._graveyard:
            self._graveyard.pop().release()

    def _target(self, width: int, height: int) -> moderngl.Framebuffer:
        """A float32 RGBA + depth framebuffer of the given size, kept for the TARGET_SIZES most
        recently drawn sizes (see :meth:`_drop_targets`)."""
        fbo = self._targets.pop((width, height), None)
        if fbo is None:
            self._drop_targets(self.TARGET_SIZES - 1)
            color = self.ctx.renderbuffer((width, height), components=4, dtype="f4")
            depth = self.ctx.depth_renderbuffer((width, height))
            try:
                fbo = self.ctx.framebuffer(color_attachments=[color], depth_attachment=depth)
            except moderngl.Error as exc:
                color.release()
                depth.release()
                # GL's size limits pass (resolve checks them), yet a driver may refuse a target
                # by its bytes: llvmpipe makes none of 2 GiB or more (2^27 RGBA32F pixels).
                mib = width * height * 16 / 2**20
                raise SceneError(f"{opt('size')} {width}x{height}: needs a {mib:.0f} MiB float32 "
                                 f"render target, which this GL ({self.info['GL_RENDERER']}) cannot make ({exc}); "
                                 f"expected a smaller size" + (" (llvmpipe: under 2 GiB, 2^27 pixels)"
                                                               if "llvmpipe" in self.info["GL_RENDERER"] else "")
                                 ) from None
        self._targets[(width, height)] = fbo  # (re)inserted last: the dict runs least recent first
        return fbo

    def draw(self, vao: "moderngl.VertexArray | list[DrawItem]", width: int, height: int,
             clear: tuple[float, ...], winding: str = "ccw", split: bool = True) -> np.ndarray:
        """Draw every triangle of ``vao`` (or each of a list of :data:`DrawItem`) into the
        float32 target (depth test <) and read it back.

        The caller holds the context current (``with renderer.ctx``). Both the shaded image and
        the visibility ID pass draw through here, so they share one rasterisation set-up.

        Front and back faces are all drawn, in two passes: the triangles facing the camera
        (``winding``, see :func:`front_face`) first, the others second; each pass draws every
        item in order. ``split=False`` draws each item once with no face culled: for a program
        whose cost is in its vertex stage (Gouraud), which the split would run twice. The depth test then rejects the back of a closed mesh before its
        fragments are shaded, which takes about a third off the shading time on a CPU
        rasteriser (llvmpipe). The image is the one a single draw gives, except that a front
        face wins an exact depth tie with a back face. gl_FrontFacing, gl_FragCoord and
        derivatives mean what they mean in a plain draw.

        Returns
        -------
        (H, W, 4) float32, C-ordered, row 0 at the top, an array only the caller holds
        (:meth:`_read_top_down`).
        """
        items: list[DrawItem] = [(vao, 0, -1, winding, None)] if isinstance(vao, moderngl.VertexArray) else vao
        fbo = self._target(width, height)
        fbo.use()
        ctx = self.ctx
        ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.depth_func = "<"
        fbo.clear(*clear, depth=1.0)
        if not split:
            ctx.disable(moderngl.CULL_FACE)
        for culled in (("back", "front") if split else ("none",)):
            if split:
                ctx.cull_face = culled
            for item_vao, first, count, item_winding, prepare in items:
                ctx.front_face = item_winding
                ctx.depth_func = "<"  # a prepare may change it for its own item only (the background's <=)
                if prepare is not None:
                    prepare()
                item_vao.render(moderngl.TRIANGLES, vertices=count, first=first)
        # Back to GL's defaults: the pytest plugin hands this renderer, context included, to users' code.
        ctx.depth_func = "<"
        ctx.disable(moderngl.CULL_FACE)
        ctx.front_face = "ccw"
        ctx.cull_face = "back"
        return self._read_top_down(fbo, width, height)

    def _read_top_down(self, fbo: moderngl.Framebuffer, width: int, height: int) -> np.ndarray:
        """(H, W, 4) float32 C-ordered, row 0 at the top: ``fbo`` read into a new array.

        GL's rows run bottom-up. Where the GL has GL_MESA_pack_invert (Mesa's desktop GL,
        llvmpipe included) it writes them top-down itself, as it reads; elsewhere the rows are
        flipped by a copy, which costs about as much again as the read-back (0.3 ms of 0.67 at
        512x512 on llvmpipe). The pixels are the same either way.
        """
        image = np.empty((height, width, 4), dtype=np.float32)
        if self._pixel_store is None:
            fbo.read_into(image, components=4, dtype="f4")
            return np.ascontiguousarray(image[::-1])
        self._pixel_store(GL_PACK_INVERT_MESA, 1)
        try:
            fbo.read_into(image, components=4, dtype="f4")
        finally:
            self._pixel_store(GL_PACK_INVERT_MESA, 0)  # GL's default: users' reads in this context stay as theirs
        return image

    def facts(self, program: "moderngl.Program | Sequence[moderngl.Program] | None" = None) -> dict:
        """What made an image, for a baseline's metadata: GL renderer and version, and the
        program's label and source hash (``program`` defaults to the one drawn last), and the
        camera of the last frame drawn. For the several programs of a model's primitives, the
        hash covers all of them."""
        program = program or self.last_program
        programs = list(dict.fromkeys(program)) if isinstance(program, (list, tuple)) else [program]
        infos = [self.programs.info.get(p.glo) for p in programs if p is not None]
        infos = [i for i in infos if i is not None]
        if len(infos) > 1:
            digest = source_hash([i.shader_hash for i in infos])
        else:
            digest = infos[0].shader_hash if infos else ""
        facts: dict = {"gl_renderer": self.info["GL_RENDERER"], "gl_version": self.info["GL_VERSION"],
                       "shader_hash": digest, "program": infos[0].label if infos else ""}
        if self.last_camera is not None:
            cam = self.last_camera
            facts["camera"] = {"eye": [float(v) for v in cam.eye], "target": [float(v) for v in cam.target],
                               "up": [float(v) for v in cam.up], "fov_y": float(cam.fov_y)}
        return facts

    def id_pass(self, loaded: LoadedMesh, frame: Frame, split: bool = True) -> "Visibility":
        """Which triangle covers each pixel centre, from the GPU (see :mod:`phongpack.gl.idpass`).

        ``split``: draw as :meth:`draw` does for programs that are lit per fragment (front faces,
        then back faces) or, False, in one pass as for Gouraud programs; where faces tie exactly
        in depth the two strategies may keep different ones, so the ID pass must draw as the
        image it stands for was drawn (:meth:`splits` says how).
        """
        from .idpass import gpu_visibility

        return gpu_visibility(self, loaded, frame, split)

    def prepare_target(self, width: int, height: int) -> None:
        """Make (and keep, as :meth:`draw` does) the render target of this size now, so that a size
        the GL refuses fails before any other work (a check's raycast visibility, say)."""
        with self.ctx:
            self._target(width, height)

    def splits(self, programs: "Sequence[moderngl.Program]") -> bool:
        """Whether :meth:`render_frame` draws these programs (one per primitive) front faces
        first, then back faces: unless every one is lit per vertex (Gouraud), whose cost is its
        vertex stage, which the split would run twice."""
        return not all(prog.glo in self._vertex_lit for prog in programs)

    def cached_program(self, key: str, vertex: str, fragment: str) -> moderngl.Program:
        """An internal program from literal sources (the ID pass), compiled once, released with the rest."""
        return self.programs.get_literal(key, vertex, fragment)

    def resolve(self, mesh_or_path: "LoadedMesh | trimesh.Trimesh | str | Path | None",
                scene: "Scene | str | Path | None" = None) -> tuple[LoadedMesh, Frame]:
        """Load the mesh and scene as needed and resolve the frame (camera, lights, material)."""
        if scene is None:
            scene = Scene()
        elif not isinstance(scene, Scene):
            scene = load_scene(scene)
        if mesh_or_path is None:
            if scene.model_path is None:
                raise SceneError("model: no model given and the scene has no model.path")
            mesh_or_path = scene.model_path
        loaded = self.meshes.get(mesh_or_path, scene.normals)
        for side, value in (("width", scene.width), ("height", scene.height)):
            if value > self.max_size:
                raise SceneError(f"render.{side}: expected at most {self.max_size} (this GL's limit); got {value}")
        return loaded, resolve_frame(loaded, scene, self.max_lights)

    def render(self, mesh_or_path: "LoadedMesh | trimesh.Trimesh | str | Path | None",
               scene: "Scene | str | Path | None" = None, shading: str = "phong",
               specular: str | None = None, *, vertex: "str | Path | None" = None,
               fragment: "str | Path | None" = None, interface: Interface | None = None,
               uniforms: Mapping[str, Any] | None = None) -> np.ndarray:
        """Render and read back the image.

        ``mesh_or_path``: a LoadedMesh, a ``trimesh.Trimesh`` or ``Scene``, or a model file; the
        last two are converted or read once and kept (``mesh_cache_bytes``), so passing the same
        one again draws at a LoadedMesh's speed. ``shading`` (and ``specular``) pick a variant of
        the shader folder; ``vertex`` and ``fragment`` instead name two files compiled as they
        are (the files you ship). ``interface`` maps our uniform and attribute names to the
        program's, and ``uniforms`` sets uniforms of the program's own (checked against its
        active uniforms).

        Returns
        -------
        (H, W, 4) float32
            Unclamped linear RGB; alpha 1 where a surface covers the pixel centre, 0 on the
            background; row 0 is the top of the image.
        """
        spec = self._spec(shading, specular, vertex, fragment, interface, uniforms)
        loaded, frame = self.resolve(mesh_or_path, scene)
        return self.render_spec(loaded, frame, spec)

    def render_many(self, mesh_or_path: "LoadedMesh | trimesh.Trimesh | str | Path | None",
                    scenes: "Sequence[Scene | str | Path]", shading: str = "phong",
                    specular: str | None = None, *, vertex: "str | Path | None" = None,
                    fragment: "str | Path | None" = None, interface: Interface | None = None,
                    uniforms: Mapping[str, Any] | None = None) -> Iterator[np.ndarray]:
        """Render one model under many scenes (cameras, lights, sizes), reusing what they share.

        Takes what :meth:`render` takes. The model is loaded and uploaded once, each (light
        count, options) program compiled once, each size's framebuffer made once; a scene's
        automatic camera and lights are framed on the model as :meth:`render` frames them.
        Yields one (H, W, 4) float32 image per scene, in order, as :meth:`render` returns it
        (the same pixels).
        """
        spec = self._spec(shading, specular, vertex, fragment, interface, uniforms)
        # Held here for the whole run, by normals mode (and model, when the scenes name it): a
        # mesh larger than the mesh cache's bound is not kept there, and must not be read again
        # for every scene.
        held: dict[tuple, LoadedMesh] = {}
        for scene in scenes:
            if not isinstance(scene, Scene):
                scene = load_scene(scene)
            which = (scene.normals, scene.model_path if mesh_or_path is None else None)
            loaded, frame = self.resolve(held.get(which, mesh_or_path), scene)
            held.setdefault(which, loaded)
            yield self.render_spec(loaded, frame, spec)

    @staticmethod
    def _spec(shading: str, specular: str | None, vertex: "str | Path | None", fragment: "str | Path | None",
              interface: Interface | None, uniforms: Mapping[str, Any] | None) -> ProgramSpec:
        """The ProgramSpec of render's arguments: two files when either is given, else a variant."""
        if vertex is not None or fragment is not None:
            return ProgramSpec(shading=None, vertex=None if vertex is None else Path(vertex),
                               fragment=None if fragment is None else Path(fragment),
                               interface=interface or Interface(), uniforms=dict(uniforms or {}))
        return ProgramSpec(shading=shading, specular=specular, interface=interface or Interface(),
                           uniforms=dict(uniforms or {}))

    def programs_for(self, spec: ProgramSpec, loaded: LoadedMesh, lights: int,
                     materials: "Sequence[Material] | None" = None,
                     lighting: Features = Features()) -> list[moderngl.Program]:
        """One program per primitive: ``spec``'s two files for all, or the variant of the shader
        folder with the options each primitive needs (:func:`~phongpack.model.variants.variant_features`
        of ``LoadedMesh.features``, the frame's ``materials`` (None: the model's own) and its
        lighting options, :func:`~phongpack.model.variants.lighting_features`)."""
        if spec.from_files:
            program = self.program_for(spec, lights=lights)
            return [program] * len(loaded.primitives)
        materials = materials if materials is not None else (loaded.materials or (Material(),))
        cache: dict[Features, moderngl.Program] = {}
        out = []
        for i, prim in enumerate(loaded.primitives):
            features = variant_features(spec.shading, loaded.features(i), materials[prim.material].reflectivity,
                                        lighting)
            if features not in cache:
                cache[features] = self.program(spec.shading, spec.specular, lights=lights, features=features)
            out.append(cache[features])
        return out

    def render_spec(self, loaded: LoadedMesh, frame: Frame, spec: ProgramSpec) -> np.ndarray:
        """Draw an already resolved frame with the program ``spec`` names."""
        return self.render_frame(loaded, frame, spec, interface=spec.interface, uniforms=spec.uniforms)

    def render_frame(self, loaded: LoadedMesh, frame: Frame,
                     program: "moderngl.Program | ProgramSpec | Sequence[moderngl.Program]",
                     interface: Interface | None = None, uniforms: Mapping[str, Any] | None = None) -> np.ndarray:
        """Draw an already resolved frame, primitive by primitive, and read it back (see
        :meth:`render` for the layout).

        ``program``: one program for every primitive, one per primitive, or a ProgramSpec
        (then each primitive gets the variant with the options it needs, :meth:`programs_for`).
        """
        lighting = lighting_features(frame.lights, frame.lighting)
        if isinstance(program, ProgramSpec):
            interface = interface or program.interface
            programs = self.programs_for(program, loaded, len(frame.lights), frame.materials, lighting)
        elif isinstance(program, moderngl.Program):
            programs = [program] * len(loaded.primitives)
        else:
            programs = list(program)
        interface = interface or Interface()
        extras = {}
        for prog in dict.fromkeys(programs):
            extras[prog.glo] = check_extra_uniforms(prog, uniforms or {}, interface)
        gpu = self._gpu_mesh(loaded)
        self.last_program = programs[0]
        self.last_programs = programs
        self.last_camera = frame.camera
        self.last_materials = tuple(frame.materials)
        self.last_lighting = lighting
        ours = {interface.uniform(name) for name in OUR_UNIFORMS}
        background = self._background_program() if frame.environment.background else None
        with self.ctx:
            for prog in dict.fromkeys(programs):
                self._set_frame_uniforms(prog, frame, interface)
                info = self.programs.info.get(prog.glo)
                # The program's own uniforms: the given values, else its initial ones (never the
                # value an earlier draw left behind, which would make results depend on order).
                extra = extras[prog.glo]
                for name, data in (info.initial.items() if info else ()):
                    if name not in ours and name not in extra:
                        prog[name].write(data)
                for name, data in extra.items():
                    prog[name].write(data)
            items: list[DrawItem] = []
            for i, (prim, prog) in enumerate(zip(loaded.primitives, programs)):
                model = frame.primitive_model(i)
                prepare = functools.partial(self._prepare_primitive, prog, gpu, model,
                                            frame.materials[prim.material], interface,
                                            frame.back_material(prim.material))
                items.append((gpu.vao(self.ctx, prog, interface), 3 * prim.face_start, 3 * prim.face_count,
                              front_face(model), prepare))
            environment = interface.uniform("u_environment")
            seeing = [prog for prog in dict.fromkeys(programs) if environment in self._members(prog)]
            if seeing:
                self._bind_environment(frame, seeing, environment)
            if background is not None:
                items.append(self._background_item(frame, background))
            clear = (*(float(c) for c in frame.background), 0.0)
            # The front-then-back split saves fragment shading and costs a second vertex stage:
            # worth it only where the fragments do the lighting (bench/bench_render.py).
            image = self.draw(items, frame.width, frame.height, clear, split=self.splits(programs))
            if self.api == "gl" and (seeing or background is not None):
                # Back to GL's default (off), as draw() leaves its state: the pytest plugin hands
                # this context to users' code, whose own cube maps would otherwise filter seamlessly.
                self.ctx.disable_direct(GL_TEXTURE_CUBE_MAP_SEAMLESS)
            return image

    def environment_texture(self, cube) -> moderngl.TextureCube:
        """The GL cube map of a :class:`~phongpack.reference.environment.CubeMap` (uploaded once; the
        last few are kept): its faces as float32 RGBA, GL_LINEAR, no mipmaps, clamped to the edge.
        Float texels keep the oracle's faces to float32 rounding. OpenGL ES filters them only with
        OES_texture_float_linear; without it the environment is refused (half floats would round
        the texels by 2^-11, which the oracle does not model)."""
        if not self.float_cube_filtering:
            raise EnvMapError("environment: this OpenGL ES has no OES_texture_float_linear, so it cannot filter the "
                              f"float cube map the oracle models; use {opt('api', 'gl')}")
        for known, texture in self._environments:
            if known is cube:
                return texture
        limit = int(self.info.get("GL_MAX_CUBE_MAP_TEXTURE_SIZE", 2048))
        if cube.size > limit:
            raise EnvMapError(f"environment: {cube.size} x {cube.size} cube faces are larger than this "
                              f"OpenGL's GL_MAX_CUBE_MAP_TEXTURE_SIZE ({limit}); give a smaller [environment] size")
        # RGBA: OpenGL ES has no filterable three-channel float format to ask for by size.
        data = np.ones((6, cube.size, cube.size, 4), dtype=np.float32)
        data[..., :3] = cube.faces
        texture = self.ctx.texture_cube((cube.size, cube.size), 4, data.tobytes(), dtype="f4")
        texture.filter = (moderngl.LINEAR, moderngl.LINEAR)
        texture.repeat_x = texture.repeat_y = False  # GL_CLAMP_TO_EDGE (seamless filtering reads across)
        self._environments.append((cube, texture))
        if len(self._environments) > 2:
            self._environments.pop(0)[1].release()
        return texture

    def _bind_environment(self, frame: Frame, programs: list[moderngl.Program], name: str) -> None:
        """Bind the frame's environment to ENVIRONMENT_UNIT for ``programs`` (whose sampler is
        ``name``) and turn seamless cube-map filtering on: OpenGL ES always filters seamlessly,
        and desktop GL does once GL_TEXTURE_CUBE_MAP_SEAMLESS is enabled (the oracle assumes it)."""
        from ..reference.environment import cube_map

        self.environment_texture(cube_map(frame.environment)).use(location=ENVIRONMENT_UNIT)
        for prog in programs:
            prog[name].value = ENVIRONMENT_UNIT
        if self.api == "gl":
            self.ctx.enable_direct(GL_TEXTURE_CUBE_MAP_SEAMLESS)

    def _background_program(self) -> moderngl.Program:
        """The background pass's program (compiled once; call it outside ``with ctx``: compiling
        enters the context itself, and glcontext's exit leaves no context current)."""
        from .background import sources

        return self.cached_program(f"background-{self.api}", *sources(self.api))

    def _background_item(self, frame: Frame, program: moderngl.Program) -> DrawItem:
        """The draw of the environment behind the model: a viewport-filling triangle on the far
        plane, drawn after the model with the depth test <= so it lands only where nothing did."""
        vao = self._background_vao
        if vao is None or vao.program is not program:
            vao = self._background_vao = self.ctx.vertex_array(program, [])

        def prepare() -> None:
            self._bind_environment(frame, [program], "u_environment")
            program["u_inverse_view_projection"].write(_mat4(np.linalg.inv(frame.projection @ frame.view)))
            program["u_eye"].write(np.asarray(frame.camera.eye, dtype=np.float32).tobytes())
            self.ctx.depth_func = "<="  # this item only: draw() sets "<" before each item

        return (vao, 0, 3, "ccw", prepare)

    def _members(self, program: moderngl.Program) -> frozenset:
        """The names of ``program``'s active uniforms and attributes (kept when it was linked)."""
        info = self.programs.info.get(program.glo)
        return info.members if info is not None and info.members else frozenset(program)

    def _prepare_primitive(self, program: moderngl.Program, gpu: _GpuMesh, model: np.ndarray,
                           material: Material, interface: Interface, back: Material | None = None) -> None:
        """Set one primitive's uniforms (its model and normal matrices, its material and the
        back faces' ``back``, the front one where None) and bind its maps to their texture
        units; a sampler with no map gets a white texel."""
        back = back if back is not None else material
        values = {
            "u_model": _mat4(model),
            "u_normal_matrix": _mat3(normal_matrix(model)),
            "u_material_ambient": np.asarray(material.ambient, dtype=np.float32).tobytes(),
            "u_material_diffuse": np.asarray(material.diffuse, dtype=np.float32).tobytes(),
            "u_material_specular": np.asarray(material.specular, dtype=np.float32).tobytes(),
            "u_material_shininess": np.float32(material.shininess).tobytes(),
            "u_material_emission": np.asarray(material.emission, dtype=np.float32).tobytes(),
            "u_material_ior": np.asarray(material.ior, dtype=np.float32).tobytes(),
            "u_material_reflectivity": np.float32(material.reflectivity).tobytes(),
            "u_back_material_ambient": np.asarray(back.ambient, dtype=np.float32).tobytes(),
            "u_back_material_diffuse": np.asarray(back.diffuse, dtype=np.float32).tobytes(),
            "u_back_material_specular": np.asarray(back.specular, dtype=np.float32).tobytes(),
            "u_back_material_shininess": np.float32(back.shininess).tobytes(),
            "u_back_material_emission": np.asarray(back.emission, dtype=np.float32).tobytes(),
        }
        members = self._members(program)
        for ours, data in values.items():
            name = interface.uniform(ours)
            if name in members:
                program[name].write(data)
        for ours, (unit, attr) in SAMPLERS.items():
            name = interface.uniform(ours)
            if name in members:
                program[name].value = unit
                gpu.texture(self.ctx, getattr(material, attr)).use(location=unit)

    def _set_frame_uniforms(self, program: moderngl.Program, frame: Frame, interface: Interface) -> None:
        """Upload the frame's view, projection, eye and lights (arrays padded to MAX_LIGHTS),
        each under the program's name for it."""
        count = len(frame.lights)
        # Arrays are as long as this program's MAX_LIGHTS (the uniform's array length).
        arrays = [interface.uniform(ours) for ours in ("u_light_position", "u_light_diffuse")]
        members = self._members(program)
        n = max((program[name].array_length for name in arrays if name in members), default=self.max_lights)
        if count > n:
            info = self.programs.info.get(program.glo)
            raise SceneError(f"lights: {count} lights given but {info.label if info else 'this program'} "
                             f"holds {n} (its MAX_LIGHTS)")

        def array(attr: str) -> bytes:
            values = np.zeros((n, 3), dtype=np.float32)
            if count:
                values[:count] = [getattr(light, attr) for light in frame.lights]
            return values.tobytes()

        types = np.zeros(n, dtype=np.int32)
        types[:count] = [LIGHT_TYPE_CODES[light.kind] for light in frame.lights]

        values: dict[str, bytes] = {
            "u_view": _mat4(frame.view),
            "u_projection": _mat4(frame.projection),
            "u_eye": np.asarray(frame.camera.eye, dtype=np.float32).tobytes(),
            "u_light_count": np.int32(count).tobytes(),
            "u_light_position": array("position"),
            "u_light_ambient": array("ambient"),
            "u_light_diffuse": array("diffuse"),
            "u_light_specular": array("specular"),
            "u_light_attenuation": array("attenuation"),
            "u_light_type": types.tobytes(),
            "u_light_direction": array("axis"),
            "u_light_spot": array("cone"),
            "u_light_model_ambient": np.asarray(frame.lighting.ambient, dtype=np.float32).tobytes(),
            "u_viewer": np.asarray(frame.viewer, dtype=np.float32).tobytes(),
        }
        for ours, data in values.items():
            # GL drops uniforms a program never reads (an edited shader may); skip only those.
            name = interface.uniform(ours)
            if name in members:
                program[name].write(data)

    def release(self) -> None:
        """Free every GL object and the context (idempotent)."""
        if moderngl_released(self.ctx):
            return
        with self.ctx:  # never nested: glcontext's exit leaves no context current
            self._bury()
            for _, gpu in self._meshes.values():
                gpu.release()
            self._meshes.clear()
            for fbo in self._targets.values():
                for rb in (*fbo.color_attachments, fbo.depth_attachment):
                    rb.release()
                fbo.release()
            self._targets.clear()
            for _, texture in self._environments:
                texture.release()
            self._environments.clear()
            if self._background_vao is not None:
                self._background_vao.release()
                self._background_vao = None
            self.programs.clear()
        self.gl.release()

    def __enter__(self) -> "Renderer":
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()

    #: Sizes whose framebuffer stays cached; each costs 20 bytes a pixel (float32 RGBA and
    #: depth), so a run through many sizes must not keep them all.
    TARGET_SIZES = 4

    def _drop_targets(self, keep: int) -> None:
        """Release the least recently drawn sizes' framebuffers (and read-back buffers) until
        ``keep`` remain; the caller holds the context current."""
        while len(self._targets) > keep:
            size = next(iter(self._targets))
            fbo = self._targets.pop(size)
            for rb in (*fbo.color_attachments, fbo.depth_attachment):
                rb.release()
            fbo.release()

    def gl_objects(self) -> dict[str, int]:
        """Live GL objects of this renderer's context, by kind, as GL itself reports them.

        Keys: buffers, vertex_arrays, textures, framebuffers, renderbuffers, programs, shaders
        (moderngl keeps a program's shaders attached, so they live as long as it does). Buffers
        of dead meshes queued for release are released first: the counts are what is in use.
        Objects anyone made on this context count, not only the renderer's. Makes the context
        current itself (call it outside ``with renderer.ctx``); costs about a microsecond per
        name ever issued, so it is a diagnostic, not something to call per frame.

        moderngl keeps no registry of live objects (its ``ctx.objects`` only queues collected
        ones for ``ctx.gc()``), so each kind's names are asked with glIs*: from 1 past a fresh
        name (glGen* / glCreateProgram, then deleted again), which lies above every live name in
        an allocator that counts up as Mesa's does, and on until 1024 names in a row are free,
        which covers an allocator that reuses the lowest free names.
        """
        import ctypes

        is_fn = ctypes.CFUNCTYPE(ctypes.c_ubyte, ctypes.c_uint)
        names_fn = ctypes.CFUNCTYPE(None, ctypes.c_int, ctypes.POINTER(ctypes.c_uint))

        def gl(name: str, kind: Any) -> Any:
            address = self.gl.get_proc(name)
            if not address:
                raise RuntimeError(f"{name} is not reachable through this context's GL loader")
            return kind(address)

        def fresh_name(stem: str) -> int:
            """A name glGen<stem> issues now (deleted again at once)."""
            name = ctypes.c_uint(0)
            gl(f"glGen{stem}", names_fn)(1, ctypes.byref(name))
            gl(f"glDelete{stem}", names_fn)(1, ctypes.byref(name))
            return name.value

        def count(probes: Sequence[Callable[[int], int]], frontier: int, gap: int = 1024) -> list[int]:
            """How many names from 1 each probe says are live."""
            counts = [0] * len(probes)
            name, free = 1, 0
            while name <= frontier or free < gap:
                hits = [bool(probe(name)) for probe in probes]
                for i, hit in enumerate(hits):
                    counts[i] += hit
                free = 0 if any(hits) else free + 1
                name += 1
            return counts

        out: dict[str, int] = {}
        with self.ctx:
            self._bury()
            for kind, stem, probe in (("buffers", "Buffers", "glIsBuffer"),
                                      ("vertex_arrays", "VertexArrays", "glIsVertexArray"),
                                      ("textures", "Textures", "glIsTexture"),
                                      ("framebuffers", "Framebuffers", "glIsFramebuffer"),
                                      ("renderbuffers", "Renderbuffers", "glIsRenderbuffer")):
                out[kind] = count([gl(probe, is_fn)], fresh_name(stem))[0]
            # Programs and shaders share one namespace.
            program = gl("glCreateProgram", ctypes.CFUNCTYPE(ctypes.c_uint))()
            gl("glDeleteProgram", ctypes.CFUNCTYPE(None, ctypes.c_uint))(program)
            out["programs"], out["shaders"] = count([gl("glIsProgram", is_fn), gl("glIsShader", is_fn)], program)
        return out
