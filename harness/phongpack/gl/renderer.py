"""The GPU renderer: draws a mesh with one of the shader variants into a float32 RGBA target.

One :class:`Renderer` owns one GL context and reuses it for every render: programs are cached
by (shader folder, variant, defines), mesh buffers by mesh, and framebuffers by size.
"""

from __future__ import annotations

import weakref
from pathlib import Path
from typing import Any

import moderngl
import numpy as np
import trimesh

from .context import GLContext, create_context
from ..errors import PhongpackError, SceneError
from ..model.frame import Frame, resolve_frame
from ..model.meshes import LoadedMesh, as_loaded
from ..model.scene import Scene, load_scene
from ..reference.visibility import Visibility
from .shaders import DEFAULT_MAX_LIGHTS, ProgramCache, check_glsl_dir, default_glsl_dir, variant_defines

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


def _mat3(m: np.ndarray) -> bytes:
    """A row-major (3, 3) matrix as GL's column-major float32 bytes."""
    return np.ascontiguousarray(m.T, dtype=np.float32).tobytes()


class _GpuMesh:
    """Vertex and index buffers of one mesh, plus a vertex array per program."""

    def __init__(self, ctx: moderngl.Context, loaded: LoadedMesh) -> None:
        self.positions = ctx.buffer(loaded.positions.astype(np.float32).tobytes())
        self.normals = ctx.buffer(loaded.normals.astype(np.float32).tobytes())
        self.indices = ctx.buffer(loaded.faces.astype(np.uint32).tobytes())
        self.vaos: dict[int, moderngl.VertexArray] = {}

    def vao(self, ctx: moderngl.Context, program: moderngl.Program) -> moderngl.VertexArray:
        """The vertex array binding this mesh to ``program``'s active attributes."""
        vao = self.vaos.get(program.glo)
        if vao is None:
            content = [(buf, "3f", name) for buf, name in ((self.positions, "a_position"), (self.normals, "a_normal"))
                       if name in program]
            vao = ctx.vertex_array(program, content, self.indices, index_element_size=4)
            self.vaos[program.glo] = vao
        return vao

    def release(self) -> None:
        """Free the GL objects."""
        for vao in self.vaos.values():
            vao.release()
        for buf in (self.positions, self.normals, self.indices):
            buf.release()


class Renderer:
    """Renders meshes with the phongpack shaders on one reusable GL context.

    Parameters
    ----------
    backend : {"auto", "egl", "osmesa"}
        Context backend; auto tries EGL, then OSMesa. PHONGPACK_BACKEND applies when None.
    glsl_dir : path, optional
        Folder holding the shader sources; default PHONGPACK_GLSL_DIR or the pack's ``glsl/``.
    max_lights : int
        Capacity of the light arrays (the MAX_LIGHTS define), 1 to the context's limit.
    """

    def __init__(self, backend: str | None = "auto", glsl_dir: str | Path | None = None,
                 max_lights: int = DEFAULT_MAX_LIGHTS) -> None:
        self.glsl_dir = check_glsl_dir(glsl_dir if glsl_dir is not None else default_glsl_dir())
        self.gl: GLContext = create_context(backend)
        self.ctx = self.gl.ctx
        self.info = dict(self.ctx.info)
        limit = light_limit(self.info)
        if not isinstance(max_lights, int) or isinstance(max_lights, bool) or not 1 <= max_lights <= limit:
            self.gl.release()
            raise PhongpackError(f"max_lights: expected an integer from 1 to {limit} (this GL's uniform limit); got {max_lights!r}")
        self.max_lights = max_lights
        self.max_size = size_limit(self.info)
        self.programs = ProgramCache(self.ctx)
        self._meshes: dict[int, tuple[int, _GpuMesh]] = {}
        self._graveyard: list[_GpuMesh] = []  # buffers of dead meshes, released at the next upload
        self._targets: dict[tuple[int, int], moderngl.Framebuffer] = {}
        self._staging: dict[tuple[int, int], np.ndarray] = {}  # read-back buffers, one per size
        self.last_program: moderngl.Program | None = None  # what render_frame drew with last

    @property
    def backend(self) -> str:
        """Name of the backend that made the context."""
        return self.gl.backend

    def light_capacity(self, count: int) -> int:
        """MAX_LIGHTS of the program that draws ``count`` lights: the next power of two, at most
        ``max_lights``. A light loop as long as the scene's runs up to a third faster on llvmpipe
        than one of the full capacity, and the buckets keep the number of programs small."""
        capacity = 1
        while capacity < count:
            capacity *= 2
        return min(capacity, self.max_lights)

    def program(self, shading: str, specular: str | None = None, lights: int | None = None) -> moderngl.Program:
        """The cached program of a variant (compiled on first use).

        ``lights``: the number of lights it will draw (see :meth:`light_capacity`); None gives
        the full capacity ``max_lights``, the program of the drop-in files.
        """
        capacity = self.max_lights if lights is None else self.light_capacity(lights)
        return self.programs.get(self.glsl_dir, shading, variant_defines(shading, specular, capacity))

    def _gpu_mesh(self, loaded: LoadedMesh) -> _GpuMesh:
        """Buffers for ``loaded.mesh``, uploaded once and reused until the mesh changes or dies."""
        mesh = loaded.mesh
        key = id(mesh)
        fingerprint = hash(mesh)  # trimesh caches this until the arrays are modified
        entry = self._meshes.get(key)
        if entry is not None and entry[0] == fingerprint:
            return entry[1]
        with self.ctx:
            self._bury()
            if entry is not None:
                entry[1].release()
            gpu = _GpuMesh(self.ctx, loaded)
        self._meshes[key] = (fingerprint, gpu)
        # A weak reference to self: the callback must not keep the renderer (and its GL
        # context) alive as long as the mesh lives.
        weakref.finalize(mesh, Renderer._forget, weakref.ref(self), key, gpu)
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
        """A float32 RGBA + depth framebuffer of the given size, created once per size."""
        fbo = self._targets.get((width, height))
        if fbo is None:
            color = self.ctx.renderbuffer((width, height), components=4, dtype="f4")
            depth = self.ctx.depth_renderbuffer((width, height))
            fbo = self.ctx.framebuffer(color_attachments=[color], depth_attachment=depth)
            self._targets[(width, height)] = fbo
        return fbo

    def draw(self, vao: moderngl.VertexArray, width: int, height: int, clear: tuple[float, ...],
             winding: str = "ccw") -> np.ndarray:
        """Draw every triangle of ``vao`` into the float32 target (depth test <) and read it back.

        The caller holds the context current (``with renderer.ctx``). Both the shaded image and
        the visibility ID pass draw through here, so they share one rasterisation set-up.

        Front and back faces are all drawn, in two draws: the triangles facing the camera
        (``winding``, see :func:`front_face`) first, the others second. The depth test then
        rejects the back of a closed mesh before its fragments are shaded, which takes about a
        third off the shading time on a CPU rasteriser (llvmpipe). The image is the one a single
        draw gives, except that a front face wins an exact depth tie with a back face.
        gl_FrontFacing, gl_FragCoord and derivatives mean what they mean in a plain draw.

        Returns
        -------
        (H, W, 4) float32, row 0 at the top.
        """
        fbo = self._target(width, height)
        fbo.use()
        ctx = self.ctx
        ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.depth_func = "<"
        ctx.front_face = winding
        fbo.clear(*clear, depth=1.0)
        for culled in ("back", "front"):
            ctx.cull_face = culled
            vao.render(moderngl.TRIANGLES)
        # Back to GL's defaults: the pytest plugin hands this renderer, context included, to users' code.
        ctx.disable(moderngl.CULL_FACE)
        ctx.front_face = "ccw"
        ctx.cull_face = "back"
        # Read into a buffer kept per size (its pages stay mapped), then one copy turns GL's
        # bottom-up rows into the top-down image the caller owns.
        staging = self._staging.get((width, height))
        if staging is None:
            staging = self._staging[(width, height)] = np.empty((height, width, 4), dtype=np.float32)
        fbo.read_into(staging, components=4, dtype="f4")
        return staging[::-1].copy()

    def facts(self, program: moderngl.Program | None = None) -> dict[str, str]:
        """What made an image, for a baseline's metadata: GL renderer and version, and the
        program's label and source hash (``program`` defaults to the one drawn last)."""
        program = program or self.last_program
        info = self.programs.info.get(program.glo) if program is not None else None
        return {"gl_renderer": self.info["GL_RENDERER"], "gl_version": self.info["GL_VERSION"],
                "shader_hash": info.shader_hash if info else "", "program": info.label if info else ""}

    def id_pass(self, loaded: LoadedMesh, frame: Frame) -> "Visibility":
        """Which triangle covers each pixel centre, from the GPU (see :mod:`phongpack.gl.idpass`)."""
        from .idpass import gpu_visibility

        return gpu_visibility(self, loaded, frame)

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
        loaded = as_loaded(mesh_or_path)
        for side, value in (("width", scene.width), ("height", scene.height)):
            if value > self.max_size:
                raise SceneError(f"render.{side}: expected at most {self.max_size} (this GL's limit); got {value}")
        return loaded, resolve_frame(loaded, scene, self.max_lights)

    def render(self, mesh_or_path: "LoadedMesh | trimesh.Trimesh | str | Path | None",
               scene: "Scene | str | Path | None" = None, shading: str = "phong",
               specular: str | None = None) -> np.ndarray:
        """Render and read back the image.

        Returns
        -------
        (H, W, 4) float32
            Unclamped linear RGB; alpha 1 where a surface covers the pixel centre, 0 on the
            background; row 0 is the top of the image.
        """
        loaded, frame = self.resolve(mesh_or_path, scene)
        return self.render_frame(loaded, frame, self.program(shading, specular, lights=len(frame.lights)))

    def render_frame(self, loaded: LoadedMesh, frame: Frame, program: moderngl.Program) -> np.ndarray:
        """Draw an already resolved frame with ``program``; see :meth:`render` for the layout."""
        gpu = self._gpu_mesh(loaded)
        self.last_program = program
        with self.ctx:
            self._set_uniforms(program, frame)
            clear = (*(float(c) for c in frame.background), 0.0)
            return self.draw(gpu.vao(self.ctx, program), frame.width, frame.height, clear, front_face(frame.model))

    def _set_uniforms(self, program: moderngl.Program, frame: Frame) -> None:
        """Upload the frame's matrices, material and lights (arrays padded to MAX_LIGHTS)."""
        count = len(frame.lights)
        # Arrays are as long as this program's MAX_LIGHTS (the uniform's array length).
        n = max((program[name].array_length for name in ("u_light_position", "u_light_diffuse") if name in program),
                default=self.max_lights)
        if count > n:
            raise SceneError(f"lights: {count} lights given but this program holds {n} (MAX_LIGHTS)")

        def array(attr: str) -> bytes:
            values = np.zeros((n, 3), dtype=np.float32)
            if count:
                values[:count] = [getattr(light, attr) for light in frame.lights]
            return values.tobytes()

        m = frame.material
        values: dict[str, bytes] = {
            "u_model": _mat4(frame.model),
            "u_view": _mat4(frame.view),
            "u_projection": _mat4(frame.projection),
            "u_normal_matrix": _mat3(frame.normal_matrix),
            "u_eye": np.asarray(frame.camera.eye, dtype=np.float32).tobytes(),
            "u_material_ambient": np.asarray(m.ambient, dtype=np.float32).tobytes(),
            "u_material_diffuse": np.asarray(m.diffuse, dtype=np.float32).tobytes(),
            "u_material_specular": np.asarray(m.specular, dtype=np.float32).tobytes(),
            "u_material_shininess": np.float32(m.shininess).tobytes(),
            "u_material_emission": np.asarray(m.emission, dtype=np.float32).tobytes(),
            "u_light_count": np.int32(count).tobytes(),
            "u_light_position": array("position"),
            "u_light_ambient": array("ambient"),
            "u_light_diffuse": array("diffuse"),
            "u_light_specular": array("specular"),
            "u_light_attenuation": array("attenuation"),
        }
        for name, data in values.items():
            # GL drops uniforms a program never reads (an edited shader may); skip only those.
            if name in program:
                program[name].write(data)

    def release(self) -> None:
        """Free every GL object and the context (idempotent)."""
        if isinstance(self.ctx.mglo, moderngl.InvalidObject):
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
            self._staging.clear()
            self.programs.clear()
        self.gl.release()

    def __enter__(self) -> "Renderer":
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()
