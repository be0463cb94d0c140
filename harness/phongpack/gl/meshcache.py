"""What users pass to a render, loaded once: model files and trimesh objects, kept as LoadedMesh.

A :class:`~phongpack.model.meshes.LoadedMesh` is drawn at full speed because the renderer uploads
its buffers once and finds them again by the mesh's identity. A path or a ``trimesh.Trimesh``
passed to every call would otherwise be parsed or converted again each frame (and its normals
computed, its textures decoded, its buffers uploaded): :class:`MeshCache` keeps the LoadedMesh
made of each, so the next call with the same input gets the same LoadedMesh, and so the
renderer's buffers.

- A path is known by (resolved path, modification time in ns, size in bytes, normals mode): a
  rewritten file is read again.
- A ``trimesh.Trimesh`` or ``trimesh.Scene`` is known by a weak reference to the object plus
  trimesh's own content hashes (its geometry's and its visual's: trimesh's tracked arrays
  change their hash when edited in place) and the normals mode: an edited mesh is converted
  again; a mesh that dies drops its entry, and the LoadedMesh (and its GPU buffers, which the
  renderer frees when the LoadedMesh dies) go with it unless the caller holds them.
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


def _content_key(mesh: "trimesh.Trimesh | trimesh.Scene") -> tuple:
    """trimesh's content hashes of ``mesh``: its geometry's and visual's, for a Scene every
    geometry's and its graph's."""
    if isinstance(mesh, trimesh.Trimesh):
        return (hash(mesh), hash(mesh.visual))
    return (hash(mesh.graph),) + tuple((name, hash(g), hash(getattr(g, "visual", None)))
                                       for name, g in sorted(mesh.geometry.items()))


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

    def __len__(self) -> int:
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
        mode = normals or "file"
        if isinstance(mesh_or_path, (trimesh.Trimesh, trimesh.Scene)):
            key, ref = ("object", id(mesh_or_path), mode, _content_key(mesh_or_path)), weakref.ref(mesh_or_path)
        else:
            path = Path(mesh_or_path)
            try:
                resolved = path.resolve()
                stat = os.stat(resolved)
            except OSError:
                return as_loaded(path, mode)  # the loader says what is wrong with it, in one line
            key, ref = ("path", str(resolved), stat.st_mtime_ns, stat.st_size, mode), None
        entry = self._entries.get(key)
        if entry is not None and (ref is None or entry[2]() is mesh_or_path):
            self._entries.move_to_end(key)
            return entry[0]
        if entry is not None:  # an id reused by a new object: the old one's entry is stale
            self._drop(key)
        loaded = as_loaded(mesh_or_path, mode)
        self.loads += 1
        if ref is not None:
            self._forget_edited(id(mesh_or_path), mode)
            if (id(mesh_or_path), mode) not in self._watched:  # one finalizer, however often it is edited
                # The entries go when the object dies; a weak reference to the cache, so that
                # the callback does not keep it (and its meshes) alive.
                self._watched.add((id(mesh_or_path), mode))
                weakref.finalize(mesh_or_path, MeshCache._dead, weakref.ref(self), key)
        else:
            self._forget_rewritten(key)
        self._keep(key, loaded, ref)
        return loaded

    def clear(self) -> None:
        """Drop every entry."""
        self._entries.clear()
        self.bytes = 0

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

    def _forget_edited(self, ident: int, mode: str) -> None:
        """Drop the entries of an object's earlier contents (it was edited in place)."""
        for key in [k for k in self._entries if k[0] == "object" and k[1] == ident and k[2] == mode]:
            self._drop(key)

    def _forget_rewritten(self, key: tuple) -> None:
        """Drop the entries of a file's earlier versions (it was rewritten)."""
        for old in [k for k in self._entries if k[0] == "path" and k[1] == key[1] and k[4] == key[4]]:
            self._drop(old)

    @staticmethod
    def _dead(cache_ref: "weakref.ref[MeshCache]", key: tuple) -> None:
        cache = cache_ref()
        if cache is not None:
            cache._watched.discard((key[1], key[2]))
            for old in [k for k in cache._entries if k[:3] == key[:3]]:
                cache._drop(old)


__all__ = ["DEFAULT_MESH_CACHE_BYTES", "MeshCache", "check_bound", "mesh_bytes"]
