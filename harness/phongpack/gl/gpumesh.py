"""A model's GL objects: its vertex and index buffers, its textures and a vertex array per program.

:class:`GpuMeshes` uploads a :class:`~phongpack.model.meshes.LoadedMesh` once and keeps its
objects as long as the LoadedMesh lives: a LoadedMesh's arrays are read-only (changing one makes
a new LoadedMesh), so its identity names its data. When it dies its objects are queued and
released at the next upload, because the death may be noticed inside any GL call (garbage
collection), where no GL may be touched.
"""

from __future__ import annotations

import weakref

import moderngl
import numpy as np

from ..errors import PhongpackError
from ..model.meshes import LoadedMesh
from ..model.program import Interface
from ..model.textures import Texture

#: Our vertex attributes in buffer order, with their formats.
ATTRIBUTES = (("a_position", "3f"), ("a_normal", "3f"), ("a_texcoord", "2f"), ("a_color", "3f"))


class GpuMesh:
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
        names = tuple(interface.attribute(ours) for ours, _ in ATTRIBUTES)
        key = (program.glo, names)
        vao = self.vaos.get(key)
        if vao is None:
            buffers = (self.positions, self.normals, self.texcoords, self.colors)
            content = [(buf, fmt, name) for buf, (_, fmt), name in zip(buffers, ATTRIBUTES, names) if name in program]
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


class GpuMeshes:
    """The GpuMesh of each live LoadedMesh a context drew, by the LoadedMesh's identity."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self.entries: dict[int, tuple[np.ndarray, GpuMesh]] = {}  # id(loaded) -> (its positions, buffers)
        self.graveyard: list[GpuMesh] = []  # buffers of dead meshes, released at the next upload

    def __len__(self) -> int:
        return len(self.entries)

    def get(self, loaded: LoadedMesh) -> GpuMesh:
        """Buffers for ``loaded``, uploaded on first use and reused until it dies."""
        key = id(loaded)
        entry = self.entries.get(key)
        if entry is not None and entry[0] is loaded.positions:
            return entry[1]
        with self.ctx:
            self.bury()
            if entry is not None:  # a dead mesh's id reused before its finalizer ran
                entry[1].release()
            try:
                gpu = GpuMesh(self.ctx, loaded)
            except moderngl.Error as exc:  # GL_OUT_OF_MEMORY, or a size the driver refuses
                megabytes = (loaded.positions.size * 4 * 2 + loaded.texcoords.size * 4 + loaded.colors.size * 4
                             + loaded.faces.size * 4) / 2**20
                raise PhongpackError(f"mesh: {len(loaded.faces):,} triangles and {len(loaded.positions):,} vertices "
                                     f"need {megabytes:.0f} MB of GL buffers, which this GL refused "
                                     f"({' '.join(str(exc).split())[:120]}); use a smaller mesh") from None
        self.entries[key] = (loaded.positions, gpu)
        # A weak reference to self: the callback must not keep this (and the GL context)
        # alive as long as the mesh lives.
        weakref.finalize(loaded, GpuMeshes._forget, weakref.ref(self), key, gpu)
        return gpu

    @staticmethod
    def _forget(meshes_ref: "weakref.ref[GpuMeshes]", key: int, gpu: GpuMesh) -> None:
        """A mesh died (weakref.finalize): queue its buffers for release.

        This may run inside any GL call (garbage collection), so it touches no GL itself:
        making a context current here and releasing it would leave none current.
        """
        self = meshes_ref()
        if self is None:
            return
        entry = self.entries.get(key)
        if entry is not None and entry[1] is gpu:
            del self.entries[key]
            self.graveyard.append(gpu)

    def bury(self) -> None:
        """Release queued buffers of dead meshes; the caller holds the context current."""
        while self.graveyard:
            self.graveyard.pop().release()

    def release(self) -> None:
        """Free every mesh's objects; the caller holds the context current."""
        self.bury()
        for _, gpu in self.entries.values():
            gpu.release()
        self.entries.clear()
