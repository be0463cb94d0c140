"""The GPU renderer: draws a mesh with one of the shader variants into a float32 RGBA target.

One :class:`Renderer` owns one GL context and reuses it for every render: programs are cached
by (shader folder, variant, defines), mesh buffers by mesh, and framebuffers for the last four sizes drawn.
"""

from __future__ import annotations

import ctypes
import functools
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

import moderngl
import numpy as np
import trimesh

from ..errors import PhongpackError, SceneError, ShaderError, opt
from ..libprivate import moderngl_released
from ..model.frame import Frame, resolve_frame
from ..model.meshes import LoadedMesh
from ..model.options import SAMPLERS, Features
from ..model.program import OUR_UNIFORMS, Interface, ProgramSpec
from ..model.scene import Material, Scene, load_scene
from ..model.variants import ENVIRONMENT_VARIANTS, VARIANTS, lighting_features, primitive_variant_features
from ..reference.visibility import Visibility
from . import uniforms as uniforms_module
from .background import Environments
from .context import GLContext, create_context
from .drawing import DrawItem, Drawing, front_face
from .gpumesh import GpuMesh, GpuMeshes
from .lightbuffers import LightBuffers
from .meshcache import DEFAULT_MESH_CACHE_BYTES, MeshCache
from .shaders import DEFAULT_MAX_LIGHTS, ProgramCache, default_glsl_dir, open_shader_folder, variant_defines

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


#: glPixelStorei's GL_PACK_INVERT_MESA (GL_MESA_pack_invert): read-backs write rows top-down.
GL_PACK_INVERT_MESA = 0x8758


@dataclass(frozen=True)
class RendererOptions:
    """How to make a :class:`Renderer`: the settings every rendering tool takes."""

    backend: str | None = None  # "auto", "egl", "osmesa"; None: PHONGPACK_BACKEND or auto
    glsl_dir: Path | None = None  # None: PHONGPACK_GLSL_DIR or the pack's glsl/
    max_lights: int = DEFAULT_MAX_LIGHTS
    api: str | None = None  # "gl" (desktop OpenGL 3.3 core) or "gles" (OpenGL ES 3); None: gl, or the cases'

    def create(self) -> "Renderer":
        """A new Renderer (one GL context) with these settings."""
        return Renderer(backend=self.backend, glsl_dir=self.glsl_dir, max_lights=self.max_lights, api=self.api or "gl")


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
        self.light_buffers = LightBuffers(self.ctx, self.gl.get_proc, self.programs)  # --lights ubo programs
        self.gpu_meshes = GpuMeshes(self.ctx)
        self._targets: dict[tuple[int, int], moderngl.Framebuffer] = {}
        self._largest = (0, 0)  # the largest render target made (what a refusal says worked)
        # The record of the last frame drawn (no image, no mesh): what the pytest plugin's
        # baselines record of the renderer that drew the image they are given.
        self.last: Drawing | None = None
        # Programs that light in the vertex stage (the gouraud variants): drawn in one pass.
        self._vertex_lit: set[int] = set()
        self.environments = Environments(self.ctx, self.api, self.programs)
        # glPixelStorei, where GL_MESA_pack_invert lets a read-back write rows top-down (None: not here).
        self._pixel_store = None
        address = self.gl.get_proc("glPixelStorei") if "GL_MESA_pack_invert" in self.ctx.extensions else 0
        if address:
            self._pixel_store = ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.c_int)(address)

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

    def files_read(self) -> set[Path]:
        """Every shader file a program of this renderer was compiled from (includes too)."""
        return {f for info in self.programs.info.values() for f in info.files}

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
                raise self._refused(width, height, exc) from None
            if width * height > self._largest[0] * self._largest[1]:
                self._largest = (width, height)
        self._targets[(width, height)] = fbo  # (re)inserted last: the dict runs least recent first
        return fbo

    def _refused(self, width: int, height: int, exc: Exception) -> SceneError:
        """The one line for a render target the GL would not make: its size and bytes, and the
        largest this renderer made (GL's size limits pass, as resolve checks them, yet a driver
        may refuse a target by its bytes: llvmpipe makes none of 2 GiB or more, 2^27 pixels)."""
        gib = width * height * 20 / 2**30  # float32 RGBA and a 32-bit depth texel a pixel
        made = f"; {self._largest[0]}x{self._largest[1]} worked here" if self._largest[0] else ""
        bound = ""
        if "llvmpipe" in self.info["GL_RENDERER"]:
            side = int((2**27 - 1) ** 0.5)
            bound = f" (llvmpipe makes no render target of 2 GiB or more: at most {side}x{side} square)"
        return SceneError(f"{opt('size')} {width}x{height}: needs {gib:.1f} GiB of framebuffer, which this GL "
                          f"({self.info['GL_RENDERER']}) refused ({' '.join(str(exc).split())}){made}{bound}; "
                          "expected a smaller size")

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
               uniforms: Mapping[str, Any] | None = None, program: "str | Path | None" = None) -> np.ndarray:
        """Render and read back the image.

        ``mesh_or_path``: a LoadedMesh, a ``trimesh.Trimesh`` or ``Scene``, or a model file; the
        last two are converted or read once and kept (``mesh_cache_bytes``), so passing the same
        one again draws at a LoadedMesh's speed. ``shading`` (and ``specular``) pick a variant of
        the shader folder; ``vertex`` and ``fragment`` instead name two files compiled as they
        are (the files you ship). ``interface`` maps our uniform and attribute names to the
        program's, and ``uniforms`` sets uniforms of the program's own (checked against its
        active uniforms). ``program``: a program table (``phongpack export`` writes one) naming
        the two files, their API and the names, instead of ``vertex``, ``fragment`` and ``interface``.

        Returns
        -------
        (H, W, 4) float32
            Unclamped linear RGB; alpha 1 where a surface covers the pixel centre, 0 on the
            background; row 0 is the top of the image.
        """
        spec = self._spec(shading, specular, vertex, fragment, interface, uniforms, program)
        loaded, frame = self.resolve(mesh_or_path, scene)
        return self.render_spec(loaded, frame, spec)

    def render_many(self, mesh_or_path: "LoadedMesh | trimesh.Trimesh | str | Path | None",
                    scenes: "Sequence[Scene | str | Path]", shading: str = "phong",
                    specular: str | None = None, *, vertex: "str | Path | None" = None,
                    fragment: "str | Path | None" = None, interface: Interface | None = None,
                    uniforms: Mapping[str, Any] | None = None,
                    program: "str | Path | None" = None) -> Iterator[np.ndarray]:
        """Render one model under many scenes (cameras, lights, sizes), reusing what they share.

        Takes what :meth:`render` takes. The model is loaded and uploaded once, each (light
        count, options) program compiled once, each size's framebuffer made once; a scene's
        automatic camera and lights are framed on the model as :meth:`render` frames them.
        Yields one (H, W, 4) float32 image per scene, in order, as :meth:`render` returns it
        (the same pixels). Bad arguments and a program that does not build raise at the call, as
        :meth:`render`'s do; a scene's own errors as its image is asked for.
        """
        spec = self._spec(shading, specular, vertex, fragment, interface, uniforms, program)  # bad arguments raise here
        if spec.from_files:
            self.program_for(spec)  # a missing or broken file too, before the first image is asked for
        return self._render_each(mesh_or_path, scenes, spec)

    def _render_each(self, mesh_or_path: "LoadedMesh | trimesh.Trimesh | str | Path | None",
                     scenes: "Sequence[Scene | str | Path]", spec: ProgramSpec) -> Iterator[np.ndarray]:
        """:meth:`render_many`'s images, one scene at a time."""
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

    def _spec(self, shading: str, specular: str | None, vertex: "str | Path | None", fragment: "str | Path | None",
              interface: Interface | None, uniforms: Mapping[str, Any] | None,
              program: "str | Path | None" = None) -> ProgramSpec:
        """The ProgramSpec of render's arguments: a program table, two files when either is
        given, else a variant."""
        if program is not None:
            from ..model.program import load_program_table

            if vertex is not None or fragment is not None or interface is not None:
                raise PhongpackError("program: a program table names the files and the names; not with vertex, "
                                     "fragment or interface")
            spec, api = load_program_table(program)
            if api != self.api:
                raise PhongpackError(f"program: {program} is for the {api} API; this renderer is {self.api} "
                                     f"(draw it with {opt('api', api)})")
            return replace(spec, uniforms=dict(uniforms or {}))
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
        return self._variant_programs(spec, lights, primitive_variant_features(spec.shading, loaded, materials,
                                                                               lighting))

    def _variant_programs(self, spec: ProgramSpec, lights: int,
                          wanted: "Sequence[Features]") -> list[moderngl.Program]:
        """The variant's program for each primitive's options ``wanted``, each set compiled once."""
        cache: dict[Features, moderngl.Program] = {}
        out = []
        for features in wanted:
            if features not in cache:
                cache[features] = self.program(spec.shading, spec.specular, lights=lights, features=features)
            out.append(cache[features])
        return out

    def render_spec(self, loaded: LoadedMesh, frame: Frame, spec: ProgramSpec) -> np.ndarray:
        """Draw an already resolved frame with the program ``spec`` names."""
        return self.draw_frame(loaded, frame, spec)[0]

    def render_frame(self, loaded: LoadedMesh, frame: Frame,
                     program: "moderngl.Program | ProgramSpec | Sequence[moderngl.Program]",
                     interface: Interface | None = None, uniforms: Mapping[str, Any] | None = None) -> np.ndarray:
        """The image of :meth:`draw_frame` (see :meth:`render` for its layout)."""
        return self.draw_frame(loaded, frame, program, interface, uniforms)[0]

    def draw_frame(self, loaded: LoadedMesh, frame: Frame,
                   program: "moderngl.Program | ProgramSpec | Sequence[moderngl.Program]",
                   interface: Interface | None = None,
                   uniforms: Mapping[str, Any] | None = None) -> tuple[np.ndarray, Drawing]:
        """Draw an already resolved frame, primitive by primitive, and read it back: the image
        (see :meth:`render` for its layout) and the :class:`~phongpack.gl.drawing.Drawing` that
        records what drew it (its notes: :func:`phongpack.gl.notes.drawing_notes`; a baseline's
        facts: :func:`phongpack.gl.drawing.facts`).

        ``program``: one program for every primitive, one per primitive, or a ProgramSpec
        (then each primitive gets the variant with the options it needs, :meth:`programs_for`;
        the spec's interface and uniforms apply unless given here).
        """
        lighting = lighting_features(frame.lights, frame.lighting, frame.output)
        shading = program.shading if isinstance(program, ProgramSpec) else None
        # What each primitive needs, worked out once a frame: it picks the variant's programs and
        # goes into the record.
        wanted = primitive_variant_features(shading, loaded, frame.materials, lighting)
        if isinstance(program, ProgramSpec):
            interface = interface or program.interface
            uniforms = program.uniforms if uniforms is None else uniforms
            programs = (self._variant_programs(program, len(frame.lights), wanted) if not program.from_files
                        else [self.program_for(program, lights=len(frame.lights))] * len(loaded.primitives))
        elif isinstance(program, moderngl.Program):
            programs = [program] * len(loaded.primitives)
        else:
            programs = list(program)
        interface = interface or Interface()
        extras = {prog.glo: uniforms_module.check_extra_uniforms(prog, uniforms or {}, interface)
                  for prog in dict.fromkeys(programs)}
        gpu = self.gpu_meshes.get(loaded)
        split = self.splits(programs)
        background = self.environments.background_program() if frame.environment.background else None
        with self.ctx:
            for prog in dict.fromkeys(programs):
                self._set_frame_uniforms(prog, frame, interface, extras[prog.glo])
            items: list[DrawItem] = []
            for i, (prim, prog) in enumerate(zip(loaded.primitives, programs)):
                model = frame.primitive_model(i)
                prepare = functools.partial(self._prepare_primitive, prog, gpu, model, frame.materials[prim.material],
                                            interface, frame.back_material(prim.material))
                items.append((gpu.vao(self.ctx, prog, interface), 3 * prim.face_start, 3 * prim.face_count,
                              front_face(model), prepare))
            environment = interface.uniform("u_environment")
            seeing = [prog for prog in dict.fromkeys(programs) if environment in self._members(prog)]
            if seeing:
                self.environments.bind(frame, seeing, environment)
            if background is not None:
                items.append(self.environments.background_item(frame, background))
            clear = (*(float(c) for c in frame.background), 0.0)
            # The front-then-back split saves fragment shading and costs a second vertex stage:
            # worth it only where the fragments do the lighting (bench/bench_render.py).
            image = self.draw(items, frame.width, frame.height, clear, split=split)
            if seeing or background is not None:
                self.environments.unbind()
        self.last = Drawing(
            programs=tuple(programs), infos=tuple(self.programs.info.get(p.glo) for p in programs),
            members=tuple(self._members(p) for p in programs), shading=shading, interface=interface,
            wanted=wanted,
            model_features=loaded.primitive_features, materials=tuple(frame.materials), lighting=lighting,
            camera=frame.camera, split=split, gl_renderer=self.info["GL_RENDERER"], gl_version=self.info["GL_VERSION"],
            compiled=dict(program.compiled) if isinstance(program, ProgramSpec) else {})
        return image, self.last

    def _members(self, program: moderngl.Program) -> frozenset:
        """The names of ``program``'s active uniforms and attributes (kept when it was linked)."""
        info = self.programs.info.get(program.glo)
        return info.members if info is not None and info.members else frozenset(program)

    def _prepare_primitive(self, program: moderngl.Program, gpu: GpuMesh, model: np.ndarray,
                           material: Material, interface: Interface, back: Material | None = None) -> None:
        """Set one primitive's uniforms (:func:`~phongpack.gl.uniforms.primitive_values`) and bind
        its maps to their texture units; a sampler with no map gets a white texel."""
        members = self._members(program)
        self.light_buffers.bind(program)
        uniforms_module.write(program, members, interface, uniforms_module.primitive_values(model, material, back))
        for ours, (unit, attr) in SAMPLERS.items():
            name = interface.uniform(ours)
            if name in members:
                program[name].value = unit
                gpu.texture(self.ctx, getattr(material, attr)).use(location=unit)

    def _set_frame_uniforms(self, program: moderngl.Program, frame: Frame, interface: Interface,
                            extra: Mapping[str, bytes]) -> None:
        """Upload the frame's view, projection, eye and lights (arrays padded to the program's
        MAX_LIGHTS, or its light block's buffer), each under the program's name for it, then the program's own uniforms: the
        given values (``extra``), else their initial ones (never the value an earlier draw left
        behind, which would make results depend on order)."""
        info = self.programs.info.get(program.glo)
        label = info.label if info else "this program"
        block = self.light_buffers.block(program, interface, label)
        members = self._members(program)
        if block is None:
            capacity = uniforms_module.light_capacity_of(program, members, interface, self.max_lights,
                                                         len(frame.lights), label)
            uniforms_module.write(program, members, interface, uniforms_module.frame_values(frame, capacity))
        else:
            if len(frame.lights) > block.capacity:
                raise SceneError(f"lights: {len(frame.lights)} lights given but {label} holds {block.capacity} "
                                 f"(its MAX_LIGHTS)")
            values = uniforms_module.frame_values(frame, block.capacity)
            uniforms_module.write(program, members, interface,
                                  {k: v for k, v in values.items() if k not in uniforms_module.BLOCK_UNIFORMS})
            self.light_buffers.upload(program, block, frame.lights)
        ours = {interface.uniform(name) for name in OUR_UNIFORMS}
        for name, data in (info.initial.items() if info else ()):
            if name not in ours and name not in extra:
                program[name].write(data)
        for name, data in extra.items():
            program[name].write(data)

    def release(self) -> None:
        """Free every GL object and the context (idempotent)."""
        if moderngl_released(self.ctx):
            return
        with self.ctx:  # never nested: glcontext's exit leaves no context current
            self.light_buffers.release()
            self.gpu_meshes.release()
            for fbo in self._targets.values():
                for rb in (*fbo.color_attachments, fbo.depth_attachment):
                    rb.release()
                fbo.release()
            self._targets.clear()
            self.environments.release()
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
