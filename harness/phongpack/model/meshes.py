"""Mesh loading with trimesh, and the material an OBJ's MTL file gives.

``load_mesh`` returns a :class:`LoadedMesh`: a triangle mesh whose vertex normals are
trimesh's ``vertex_normals`` (the file's own where it carries them) and, for OBJ files with an
MTL library, the first material's Ka, Kd, Ks, Ns and Ke.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from ..errors import MeshError
from .scene import Material


@dataclass
class LoadedMesh:
    """A validated triangle mesh ready to draw."""

    mesh: trimesh.Trimesh
    material: Material | None = None  # from the file (OBJ/MTL), else None
    path: Path | None = None

    @property
    def positions(self) -> np.ndarray:
        """(V, 3) float64 object-space vertex positions."""
        return np.asarray(self.mesh.vertices, dtype=np.float64)

    @property
    def normals(self) -> np.ndarray:
        """(V, 3) float64 vertex normals as trimesh gives them."""
        return np.asarray(self.mesh.vertex_normals, dtype=np.float64)

    @property
    def faces(self) -> np.ndarray:
        """(F, 3) int64 vertex indices of each triangle."""
        return np.asarray(self.mesh.faces, dtype=np.int64)


def validate_mesh(mesh: trimesh.Trimesh, name: str) -> trimesh.Trimesh:
    """Reject meshes with no triangles or with non-finite vertices; ``name`` labels the error."""
    if not isinstance(mesh, trimesh.Trimesh):
        raise MeshError(f"{name}: expected a triangle mesh; got {type(mesh).__name__}")
    if len(mesh.faces) == 0:
        raise MeshError(f"{name}: the mesh has no faces (triangles)")
    vertices = np.asarray(mesh.vertices)
    if not np.all(np.isfinite(vertices)):
        bad = int(np.count_nonzero(~np.all(np.isfinite(vertices), axis=1)))
        raise MeshError(f"{name}: {bad} vertices have NaN or Inf coordinates")
    faces = np.asarray(mesh.faces)
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise MeshError(f"{name}: face indices out of range for {len(vertices)} vertices")
    return mesh


def _mtl_material(obj_path: Path) -> Material | None:
    """The first material used by an OBJ, read from its ``mtllib`` (Ka Kd Ks Ns Ke), or None."""
    libs: list[str] = []
    used: str | None = None
    try:
        with obj_path.open(encoding="utf-8", errors="replace") as fh:
            for line in fh:
                if line.startswith("mtllib "):
                    libs.append(line[7:].strip())
                elif line.startswith("usemtl ") and used is None:
                    used = line[7:].strip()
    except OSError:
        return None
    for lib in libs:
        path = obj_path.parent / lib
        if not path.is_file():
            continue
        materials: dict[str, dict[str, list[float]]] = {}
        current: dict[str, list[float]] | None = None
        for raw in path.read_text(encoding="utf-8", errors="replace").splitlines():
            parts = raw.split()
            if not parts:
                continue
            if parts[0] == "newmtl":
                current = materials.setdefault(" ".join(parts[1:]), {})
            elif current is not None and parts[0] in ("Ka", "Kd", "Ks", "Ke", "Ns"):
                try:
                    current[parts[0]] = [float(v) for v in parts[1:]]
                except ValueError:
                    continue
        chosen = materials.get(used) if used in materials else next(iter(materials.values()), None)
        if not chosen:
            continue
        base = Material()

        def colour(key: str, default: np.ndarray) -> np.ndarray:
            vals = chosen.get(key)
            if not vals:
                return default
            vals = (vals * 3)[:3] if len(vals) == 1 else vals[:3]
            arr = np.asarray(vals, dtype=np.float64)
            return arr if np.all(np.isfinite(arr)) and np.all(arr >= 0) else default

        ns = chosen.get("Ns", [base.shininess])[0]
        return Material(
            ambient=colour("Ka", base.ambient),
            diffuse=colour("Kd", base.diffuse),
            specular=colour("Ks", base.specular),
            shininess=float(ns) if np.isfinite(ns) and ns >= 0 else base.shininess,
            emission=colour("Ke", base.emission),
        )
    return None


def load_mesh(path: str | Path) -> LoadedMesh:
    """Load ``path`` with ``trimesh.load(path, force="mesh")`` and validate it.

    Raises
    ------
    MeshError
        Missing or unreadable file, a format trimesh cannot parse, no faces, non-finite vertices.
    """
    path = Path(path)
    if not path.exists():
        raise MeshError(f"{path}: model file not found")
    if not path.is_file():
        raise MeshError(f"{path}: model path is not a file")
    try:
        with path.open("rb"):
            pass
    except OSError as exc:
        raise MeshError(f"{path}: cannot read model file ({exc.strerror or exc})") from None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            # trimesh's processing silently drops non-finite vertices and their faces, so the
            # raw file is checked first; the processed load is what the design prescribes.
            raw = trimesh.load(str(path), force="mesh", process=False)
            if isinstance(raw, trimesh.Trimesh):
                validate_mesh(raw, str(path))
            mesh = trimesh.load(str(path), force="mesh")
    except MeshError:
        raise
    except Exception as exc:  # trimesh raises many types for unparsable files; all mean "bad file"
        reason = " ".join(str(exc).split())[:200] or type(exc).__name__
        raise MeshError(f"{path}: trimesh cannot load it as a mesh ({reason})") from None
    validate_mesh(mesh, str(path))
    material = _mtl_material(path) if path.suffix.lower() == ".obj" else None
    return LoadedMesh(mesh=mesh, material=material, path=path)


def as_loaded(mesh_or_path: "LoadedMesh | trimesh.Trimesh | str | Path") -> LoadedMesh:
    """Accept a path, a trimesh.Trimesh or a LoadedMesh and return a validated LoadedMesh."""
    if isinstance(mesh_or_path, LoadedMesh):
        return mesh_or_path
    if isinstance(mesh_or_path, trimesh.Trimesh):
        return LoadedMesh(mesh=validate_mesh(mesh_or_path, "mesh"))
    return load_mesh(mesh_or_path)
