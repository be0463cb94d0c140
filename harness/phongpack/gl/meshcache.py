"""What users pass to a render, loaded once: model files and trimesh objects, kept as LoadedMesh.

A :class:`~phongpack.model.meshes.LoadedMesh` is drawn at full speed because the renderer uploads
its buffers once and finds them again by the mesh's identity. A path or a ``trimesh.Trimesh``
passed to every call would otherwise be parsed or converted again each frame (and its normals
computed, its textures decoded, its buffers uploaded): :class:`MeshCache` keeps the LoadedMesh
made of each, so the next call with the same input gets the same LoadedMesh, and so the
renderer's buffers.

- A path is known by (the absolute path as given, not resolved: two links in two folders find
  each folder's own MTL and maps; its modification time in ns, size, inode and device; the
  normals mode), and the entry holds the same signature of every other file the model read or
  looked for (its MTL, its maps, a glTF's buffers: ``LoadedMesh.files``), checked at each hit:
  a rewritten model, MTL or map is read again.
- A ``trimesh.Trimesh`` or ``trimesh.Scene`` is known by a weak reference to the object plus
  trimesh's own content hashes (its geometry's and its visual's: trimesh's tracked arrays
  change their hash when edited in place), the normals it is drawn with and its material's image
  by identity (trimesh does not track them; assigning makes a new object) and colours by value,
  a Scene's graph, and the normals mode: an edited mesh is converted again; a mesh that dies
  drops its entry (at once, or as get() returns when it dies inside get()), and the
  LoadedMesh (and its GPU buffers, which the renderer frees when the LoadedMesh dies) go with
  it unless the caller holds them.
- What the cache holds is bounded in bytes (the LoadedMesh's arrays and texels, and the GPU
  buffers and textures made of them: :func:`mesh_bytes`); past the bound the least recently
  used entries are dropped. ``Renderer(mesh_cache_bytes=N)`` sets it (default
  :data:`DEFAULT_MESH_CACHE_BYTES`, 1 GiB).
"""

from __future__ import annotations

import os
import weakref
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from ..errors import PhongpackError, opt
from ..model.meshes import LoadedMesh, as_loaded

#: The default bound on what one renderer's mesh cache holds, in bytes (CPU and GPU together).
DEFAULT_MESH_CACHE_BYTES = 2**30


def mesh_bytes(loaded: LoadedMesh) -> int:
    """Bytes a cached ``loaded`` keeps: its float64 arrays and texels on the CPU, and what the
    renderer uploads of them (float32 vertex attributes, uint32 indices, RGBA8 textures)."""
    arrays = (loaded.positions, loaded.normals, loaded.texcoords, loaded.colors, loaded.faces)
    cpu = sum(int(a.nbytes) for a in arrays)
    gpu = sum(int(a.size) * 4 for a in arrays)
    texels = {id(t.pixels): int(t.pixels.nbytes)
              for m in loaded.materials for t in (m.diffuse_map, m.specular_map, m.emission_map) if t is not None}
    return cpu + gpu + 2 * sum(texels.values())


def check_bound(value: Any) -> int:
    """``value`` as a cache bound: a positive integer of bytes, else one line naming the option."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value <= 0:
        raise PhongpackError(f"{opt('mesh_cache_bytes')}: expected a positive integer of bytes; got {value!r}")
    return int(value)


def _material_key(material: Any) -> tuple:
    """A trimesh material by identity, its image by identity, its colour and factor values by
    value. Not trimesh's own material hash: that hashes the image's bytes on every call (a
    4096-texel map is 64 MB a frame)."""
    if material is None:
        return ()
    values = []
    for name in ("ambient", "diffuse", "specular", "glossiness", "baseColorFactor", "emissiveFactor",
                 "metallicFactor", "roughnessFactor", "alphaMode", "alphaCutoff", "doubleSided"):
        value = getattr(material, name, None)
        values.append(np.asarray(value).tobytes() if isinstance(value, (np.ndarray, list, tuple)) else value)
    images = tuple(id(getattr(material, name, None)) for name in ("image", "baseColorTexture", "emissiveTexture",
                                                                   "metallicRoughnessTexture", "normalTexture"))
    return (id(material), type(material).__name__, images, tuple(values))


def _geometry_key(mesh: "trimesh.Trimesh", mode: str) -> tuple:
    """What a Trimesh's LoadedMesh depends on: trimesh's content hash of its geometry (its tracked
    arrays change it on an edit), in "file" mode the normals it is drawn with (its
    ``vertex_normals``, by identity: trimesh keeps one array until an edit or an assignment
    replaces it), its visual (trimesh's hash: the colours or texture coordinates) and its
    material (:func:`_material_key`)."""
    normals = id(mesh.vertex_normals) if mode == "file" else None
    visual = getattr(mesh, "visual", None)
    return (hash(mesh), normals, id(visual), hash(visual), _material_key(getattr(visual, "material", None)))


def _content_key(mesh: "trimesh.Trimesh | trimesh.Scene", mode: str) -> tuple:
    """:func:`_geometry_key` of ``mesh``; for a Scene, its graph's hash (the node transforms) and
    each geometry's."""
    if isinstance(mesh, trimesh.Trimesh):
        return _geometry_key(mesh, mode)
    return (hash(mesh.graph),) + tuple((name, _geometry_key(g, mode) if isinstance(g, trimesh.Trimesh) else hash(g))
                                       for name, g in sorted(mesh.geometry.items()))


def _signature(path: "str | Path") -> tuple | None:
    """(mtime_ns, size, inode, device) of a file, None where there is none: a file replaced by
    another (os.replace) of the same size and time is still another inode."""
    try:
        stat = os.stat(path)
    except OSError:
        return None
    return (stat.st_mtime_ns, stat.st_size, stat.st_ino, stat.st_dev)


class MeshCache:
    """LoadedMesh of each path and trimesh object a renderer was given (see the module docstring).

    Parameters
    ----------
    max_bytes : int
        The bound on :func:`mesh_bytes` summed over the entries; a mesh larger than it alone is
        converted and returned but not kept.
    """

    def __init__(self, max_bytes: int = DEFAULT_MESH_CACHE_BYTES) -> None:
        self.max_bytes = check_bound(max_bytes)
        self._entries: OrderedDict[tuple, tuple[LoadedMesh, int, Any]] = OrderedDict()
        self.bytes = 0  # mesh_bytes summed over the entries
        self.loads = 0  # conversions and file reads done (not served from the cache)
        self._watched: set[tuple[int, str]] = set()  # (id, normals mode) of objects with a finalizer
        self._deaths: list[tuple[int, str]] = []  # (id, normals mode) of objects that died, not yet dropped
        self._busy = False  # inside get(): a death is queued, not applied

    def __len__(self) -> int:
        self._apply_deaths()
        return len(self._entries)

    def get(self, mesh_or_path: "LoadedMesh | trimesh.Trimesh | trimesh.Scene | str | Path",
            normals: str | None = None) -> LoadedMesh:
        """The LoadedMesh of ``mesh_or_path`` with ``normals`` (None: the file's own, "file"),
        from the cache when the same input was given before and has not changed.

        A LoadedMesh passed in is returned as :func:`~phongpack.model.meshes.as_loaded` returns it
        (it is its own cache entry). Errors are those of ``as_loaded``.
        """
        if isinstance(mesh_or_path, LoadedMesh):
            return as_loaded(mesh_or_path, normals)
        self._busy = True
        try:
            return self._get(mesh_or_path, normals or "file")
        finally:
            self._busy = False
            self._apply_deaths()

    def _get(self, mesh_or_path: "trimesh.Trimesh | trimesh.Scene | str | Path", mode: str) -> LoadedMesh:
        """:meth:`get` for a path or a trimesh object, with deaths queued."""
        if isinstance(mesh_or_path, (trimesh.Trimesh, trimesh.Scene)):
            key, ref = ("object", id(mesh_or_path), mode, _content_key(mesh_or_path, mode)), weakref.ref(mesh_or_path)
        else:
            # The path as given, made absolute but not resolved: two links in two folders to one
            # OBJ find each folder's own MTL and maps.
            absolute = os.path.abspath(mesh_or_path)
            signature = _signature(absolute)
            if signature is None:
                return as_loaded(Path(mesh_or_path), mode)  # the loader says what is wrong with it, in one line
            # (kind, which input, normals mode) first, then its version: see _drop_versions.
            key, ref = ("path", absolute, mode, signature), None
        entry = self._entries.get(key)
        if entry is not None and (ref is None or entry[2]() is mesh_or_path) and self._files_unchanged(entry[0]):
            self._entries.move_to_end(key)
            return entry[0]
        if entry is not None:  # an id reused by a new object, or a file it read changed: stale
            self._drop(key)
        loaded = as_loaded(mesh_or_path, mode)
        self.loads += 1
        self._drop_versions(key[:3])  # the input's earlier contents: an edited object, a rewritten file
        if ref is not None:
            if (id(mesh_or_path), mode) not in self._watched:  # one finalizer, however often it is edited
                # The entries go when the object dies; a weak reference to the cache, so that
                # the callback does not keep it (and its meshes) alive.
                self._watched.add((id(mesh_or_path), mode))
                weakref.finalize(mesh_or_path, MeshCache._dead, weakref.ref(self), key)
        self._keep(key, loaded, ref)
        return loaded

    def clear(self) -> None:
        """Drop every entry."""
        self._entries.clear()
        self.bytes = 0

    @staticmethod
    def _files_unchanged(loaded: LoadedMesh) -> bool:
        """Whether every other file the model read or looked for (its MTL, maps, a glTF's
        buffers: ``LoadedMesh.files``) is as it was when it was read (one stat each)."""
        return all(_signature(path) == signature for path, signature in loaded.files)

    def _apply_deaths(self) -> None:
        """Drop the entries of objects that died since the last call. The finalizer only queues
        them: it may run inside any allocation, while this cache loops over its entries."""
        while self._deaths:
            ident, mode = self._deaths.pop()
            self._watched.discard((ident, mode))
            self._drop_versions(("object", ident, mode))

    def _keep(self, key: tuple, loaded: LoadedMesh, ref: Any) -> None:
        size = mesh_bytes(loaded)
        if size > self.max_bytes:
            return
        self._entries[key] = (loaded, size, ref)
        self.bytes += size
        while self.bytes > self.max_bytes:
            self._drop(next(iter(self._entries)))

    def _drop(self, key: tuple) -> None:
        entry = self._entries.pop(key, None)
        if entry is not None:
            self.bytes -= entry[1]

    def _drop_versions(self, which: tuple) -> None:
        """Drop every entry of one input: ``which`` is a key's first three items, (kind, the
        object's id or the file's path, normals mode); the rest of a key is the version."""
        for key in [k for k in list(self._entries) if k[:3] == which]:
            self._drop(key)

    @staticmethod
    def _dead(cache_ref: "weakref.ref[MeshCache]", key: tuple) -> None:
        """An object died: drop its entries now, or, when the garbage collector runs this in the
        middle of :meth:`get` (which loops over the entries), queue them for :meth:`get` to drop
        as it returns."""
        cache = cache_ref()
        if cache is not None:
            cache._deaths.append((key[1], key[2]))  # a list append is safe wherever this runs
            if not cache._busy:
                cache._apply_deaths()


__all__ = ["DEFAULT_MESH_CACHE_BYTES", "MeshCache", "check_bound", "mesh_bytes"]
