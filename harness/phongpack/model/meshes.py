"""Models as their authors made them: trimesh loads the file; this module keeps what it holds.

``load_mesh`` returns a :class:`LoadedMesh`: every triangle primitive of the file (a glTF
scene's meshes, an OBJ's ``usemtl`` groups) concatenated into one set of vertex arrays, each
primitive remembering its face range, its node transform and its material, so the renderer
draws it primitive by primitive and the oracle knows each triangle's material.

- Normals: the file's own (OBJ ``vn``, PLY ``nx ny nz``, glTF NORMAL, as the format's loader
  read them: :func:`read_model`) with ``normals="file"``, computed (angle-weighted over vertices
  welded by position) only where a primitive has none; a trimesh object passed in is drawn with
  its own ``vertex_normals`` (:func:`_file_normals`); ``"smooth"`` always computes them,
  ``"flat"`` gives each face its own three vertices and the face normal (faceted shading).
- Materials: MTL through trimesh's own parser (Ka Kd Ks Ns Ke, illum, map_Kd, map_Ks,
  map_Ke); glTF metallic-roughness mapped by :func:`pbr_material` (docs/equation.md).
- Vertex colours: linear RGB; glTF's COLOR_0 is linear already, 8-bit colours of other
  formats (PLY, OBJ) are sRGB-encoded and decoded here.

The file is always loaded with ``process=False``: trimesh's processing merges vertices and
recomputes normals, which would silently replace the file's own.
"""

from __future__ import annotations

import io
import os
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from ..choices import NORMALS
from ..errors import MeshError
from .scene import Material
from .textures import Texture
from .options import Features, model_features

#: How vertex normals are chosen (docs/harness.md).

#: Formats whose 8-bit vertex colours are linear by specification (glTF); others are sRGB.
LINEAR_COLOR_SUFFIXES = (".glb", ".gltf")

#: Extensions of material libraries, as opposed to textures, among the files a model names.
_LIBRARY_SUFFIXES = (".mtl",)
#: Files a model names that hold data, not images (a .gltf's buffers, nested documents).
_DATA_SUFFIXES = (".mtl", ".bin", ".gltf", ".glb", ".json")


@dataclass(frozen=True, eq=False)
class Primitive:
    """One draw: a range of the concatenated faces with its material and node transform."""

    name: str
    vertex_start: int
    vertex_stop: int
    face_start: int
    face_stop: int
    material: int  # index into LoadedMesh.materials
    transform: np.ndarray  # (4, 4) float64: the primitive's node -> the model's space
    texcoords: bool = False  # the file gives texture coordinates
    colors: bool = False  # the file gives vertex colours
    normals: str = "file"  # where its normals came from: "file", "computed" or "flat"

    @property
    def face_count(self) -> int:
        """Triangles in this primitive."""
        return self.face_stop - self.face_start


@dataclass(eq=False)
class LoadedMesh:
    """A validated model ready to draw: concatenated vertex arrays and the primitives over them.

    Attributes
    ----------
    positions : (V, 3) float64
        Object-space vertex positions (each primitive in its own node's space).
    normals : (V, 3) float64
        Vertex normals, any length (see the module docstring for where they come from).
    faces : (F, 3) int64
        Vertex indices of each triangle, into the concatenated arrays.
    texcoords : (V, 2) float64
        OpenGL convention (v = 0 at the image bottom); zeros where a primitive has none.
    colors : (V, 3) float64
        Linear RGB vertex colours; ones where a primitive has none.
    """

    positions: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    texcoords: np.ndarray
    colors: np.ndarray
    primitives: tuple[Primitive, ...]
    materials: tuple[Material, ...]
    path: Path | None = None
    warnings: tuple[str, ...] = ()
    normals_mode: str = "file"  # how it was loaded: one of NORMALS
    # The other files the model file read or looked for (its MTL, maps, a glTF's buffers), each
    # with its (mtime_ns, size, inode, device) then, None for one that was not there: what a
    # cache of the file must check besides the file itself.
    files: tuple[tuple[Path, tuple | None], ...] = ()
    _face_primitive: np.ndarray | None = field(default=None, repr=False)
    _variants: dict = field(default_factory=dict, repr=False)  # other normals modes, made once
    # The objects check_arrays last passed (compared by identity): the renderer checks the mesh it
    # is handed at every frame, and the arrays are read-only, so once is enough. Not an init
    # field, so dataclasses.replace gives a new mesh an empty one.
    _checked: tuple = field(default=(), init=False, repr=False, compare=False)
    _features: tuple = field(default=(), init=False, repr=False, compare=False)  # features(i) of every i

    def _parts(self) -> tuple:
        return (self.positions, self.normals, self.faces, self.texcoords, self.colors, self.primitives, self.materials)

    @property
    def material(self) -> Material | None:
        """The file's material when it has exactly one, else None (kept for single-mesh callers)."""
        return self.materials[0] if len(self.materials) == 1 else None

    @property
    def face_primitive(self) -> np.ndarray:
        """(F,) int64: the primitive each triangle belongs to."""
        if self._face_primitive is None:
            counts = [p.face_count for p in self.primitives]
            self._face_primitive = np.repeat(np.arange(len(self.primitives)), counts)
        return self._face_primitive

    def features(self, index: int) -> Features:
        """What primitive ``index``'s program reads: vertex colours where the file gives them,
        each map where its material has one and the primitive has texture coordinates. The
        renderer and the oracle both ask this, so they cannot disagree."""
        return self.primitive_features[index]

    @property
    def primitive_features(self) -> tuple[Features, ...]:
        """:meth:`features` of every primitive, in order (worked out once: the mesh is read-only)."""
        if len(self._features) != len(self.primitives):
            self._features = tuple(model_features(p, self.materials[p.material]) for p in self.primitives)
        return self._features

    def freeze(self) -> "LoadedMesh":
        """Make the arrays read-only: the renderer keeps their GPU copy as long as this object
        lives, so a change must make a new LoadedMesh (``dataclasses.replace``)."""
        for array in (self.positions, self.normals, self.faces, self.texcoords, self.colors):
            array.flags.writeable = False
        return self

    def with_normals(self, mode: str) -> "LoadedMesh":
        """This model with its normals chosen by ``mode`` (see :data:`NORMALS`), made once and kept.

        From the file for a model loaded from one; for one built in memory, "smooth" and "flat"
        are computed from its arrays, and "file" means the normals it was given.
        """
        if mode == self.normals_mode:
            return self
        if mode not in NORMALS:
            raise MeshError(f"normals: expected one of {', '.join(NORMALS)}; got {mode!r}")
        cached = self._variants.get(mode)
        if cached is None:
            if self.path is not None:
                cached = load_mesh(self.path, mode)
            elif mode == "file":
                raise MeshError("normals: 'file' needs the model file; this mesh was built in memory with "
                                f"{self.normals_mode} normals")
            else:
                cached = _renormalled(self, mode)
            self._variants[mode] = cached
        return cached


# ---------------------------------------------------------------------------------- colours

def srgb_to_linear(values: np.ndarray) -> np.ndarray:
    """The sRGB transfer function's inverse (IEC 61966-2-1) on values in [0, 1], float64."""
    values = np.asarray(values, dtype=np.float64)
    return np.where(values <= 0.04045, values / 12.92, ((values + 0.055) / 1.055) ** 2.4)


def _vertex_colors(geom: trimesh.Trimesh, linear: bool) -> np.ndarray | None:
    """(V, 3) linear RGB vertex colours of a geometry, or None when it has none."""
    visual = geom.visual
    raw = None
    if getattr(visual, "kind", None) == "vertex":
        raw = np.asarray(visual.vertex_colors)
    elif "color" in getattr(visual, "vertex_attributes", {}):
        raw = np.asarray(visual.vertex_attributes["color"])  # glTF COLOR_0 beside a texture
    if raw is None or raw.ndim != 2 or len(raw) != len(geom.vertices) or raw.shape[1] < 3:
        return None
    rgb = raw[:, :3].astype(np.float64)
    if raw.dtype.kind in "ui":
        rgb = rgb / 255.0
    if not np.all(np.isfinite(rgb)):
        bad = int(np.count_nonzero(~np.all(np.isfinite(rgb), axis=1)))
        raise MeshError(f"vertex colours: {bad} are NaN or Inf; expected finite values in [0, 1]")
    rgb = np.clip(rgb, 0.0, 1.0)
    return rgb if linear else srgb_to_linear(rgb)


# --------------------------------------------------------------------------------- materials

def _texture(image: Any, source: str) -> Texture | None:
    """A Texture from a PIL image trimesh loaded; None for trimesh's placeholder.

    trimesh gives a texture-coordinate mesh with no image file (a PLY with ``s t``) a 2x2 grey
    placeholder made in memory; only an image decoded from a file has a ``format``.
    """
    if image is None:
        return None
    if (getattr(image, "format", None) is None and max(image.size) <= 2
            and len(np.unique(np.asarray(image).reshape(-1, len(image.getbands())), axis=0)) == 1):
        return None  # trimesh's placeholder: a 2x2 single-colour image made in memory
    if image.mode.startswith("I"):  # 16- or 32-bit greyscale: to 8 bits, not clipped by convert
        wide = np.asarray(image, dtype=np.float64)
        top = 65535.0 if image.mode.startswith("I;16") or wide.max() > 255 else 255.0
        grey = np.clip(np.rint(wide / top * 255.0), 0, 255).astype(np.uint8)
        pixels = np.dstack([grey, grey, grey, np.full_like(grey, 255)])
    else:
        pixels = np.asarray(image.convert("RGBA"), dtype=np.uint8)
    return Texture(pixels=np.ascontiguousarray(pixels), source=source)


def _floats(value: Any, count: int) -> np.ndarray | None:
    """``count`` finite numbers >= 0 from an MTL value trimesh parsed (a number, a list of
    numbers or of strings), a single number repeated; None when absent or malformed."""
    if value is None:
        return None
    items = value if isinstance(value, (list, tuple, np.ndarray)) else [value]
    try:
        numbers = [float(v) for v in items]
    except (TypeError, ValueError):
        return None
    if not numbers:
        return None
    numbers = (numbers * count)[:count] if len(numbers) == 1 else numbers[:count]
    array = np.asarray(numbers, dtype=np.float64)
    if len(array) != count or not np.all(np.isfinite(array)) or np.any(array < 0):
        return None
    return array


def _mtl_map(kwargs: dict[str, Any], key: str, resolver: "_RecordingResolver | None") -> Texture | None:
    """A map trimesh's MTL parser kept as raw words (``map_ks``, ``map_ke``): the image it names."""
    words = kwargs.get(key)
    if not words or resolver is None:
        return None
    name = " ".join(str(w) for w in words) if isinstance(words, (list, tuple)) else str(words)
    data = resolver.fetch(name)
    if data is None:
        return None  # missing: a warning; unreadable: an error, both after the load
    from PIL import Image

    try:
        image = Image.open(io.BytesIO(data))
        image.load()
    except Exception:  # not an image: _check_textures names the file once the load is done
        return None
    return _texture(image, name)


def simple_material(material: Any, where: str, resolver: "_RecordingResolver | None" = None) -> Material:
    """The seed material of an MTL material as trimesh's parser gives it (``SimpleMaterial``).

    Ka, Kd, Ks, Ke and Ns map to m_amb, m_diff, m_spec, m_emi and m_shi; ``illum 0`` and
    ``illum 1`` mean no highlight (m_spec = 0); map_Kd, map_Ks and map_Ke become the maps.
    """
    kwargs = dict(getattr(material, "kwargs", None) or {})
    base = Material()
    ambient = _floats(kwargs.get("ka"), 3)
    diffuse = _floats(kwargs.get("kd"), 3)
    specular = _floats(kwargs.get("ks"), 3)
    emission = _floats(kwargs.get("ke"), 3)
    ns = _floats(kwargs.get("ns"), 1)
    illum = _floats(kwargs.get("illum"), 1)
    name = getattr(material, "name", None) or "material"
    if illum is not None and illum[0] in (0.0, 1.0):
        specular = np.zeros(3)
    result = Material(
        ambient=base.ambient if ambient is None else ambient,
        diffuse=base.diffuse if diffuse is None else diffuse,
        specular=base.specular if specular is None else specular,
        shininess=base.shininess if ns is None else float(ns[0]),
        emission=base.emission if emission is None else emission,
        diffuse_map=_texture(getattr(material, "image", None), f"{where}: {name} map_Kd"),
        specular_map=_mtl_map(kwargs, "map_ks", resolver),
        emission_map=_mtl_map(kwargs, "map_ke", resolver),
        name=str(name),
    )
    if result.emission_map is not None and emission is None:
        # MTL multiplies map_Ke by Ke; a file giving only the map means "glow as painted".
        result = replace(result, emission=np.ones(3))
    return result


#: glTF's metallic-roughness defaults (glTF 2.0, material.pbrMetallicRoughness).
GLTF_DEFAULT_METALLIC = 1.0
GLTF_DEFAULT_ROUGHNESS = 1.0
#: Reflectance of a dielectric at normal incidence (the glTF specification's 0.04).
DIELECTRIC_SPECULAR = 0.04
#: m_shi range the roughness mapping is held to (2/a^4 - 2 is 0 at roughness 1, infinite at 0).
PBR_SHININESS = (1.0, 2048.0)


def pbr_shininess(roughness: float) -> float:
    """Blinn-Phong exponent of a glTF roughness: 2/alpha^2 - 2 with alpha = roughness^2,
    held to PBR_SHININESS (docs/equation.md)."""
    alpha = max(float(roughness), 0.0) ** 2
    low, high = PBR_SHININESS
    if alpha <= 0.0:
        return high
    return float(min(max(2.0 / alpha**2 - 2.0, low), high))


def pbr_material(material: Any, where: str) -> Material:
    """The seed material of a glTF metallic-roughness material (trimesh's ``PBRMaterial``).

    With base colour b (baseColorFactor, linear), metallic m and roughness r:
    m_diff = m_amb = b (1 - m), m_spec = 0.04 (1 - m) + b m, m_shi = pbr_shininess(r),
    m_emi = emissiveFactor; baseColorTexture is the diffuse map, emissiveTexture the emission
    map. Metallic-roughness, normal and occlusion textures are not used.
    """
    factor = getattr(material, "baseColorFactor", None)
    base = np.ones(3) if factor is None else np.asarray(factor, dtype=np.float64)[:3]
    if factor is not None and np.asarray(factor).dtype.kind in "ui":
        base = base / 255.0  # trimesh stores the factor as 8-bit RGBA
    metallic = getattr(material, "metallicFactor", None)
    metallic = GLTF_DEFAULT_METALLIC if metallic is None else float(metallic)
    roughness = getattr(material, "roughnessFactor", None)
    roughness = GLTF_DEFAULT_ROUGHNESS if roughness is None else float(roughness)
    emissive = getattr(material, "emissiveFactor", None)
    emission = np.zeros(3) if emissive is None else np.asarray(emissive, dtype=np.float64)[:3]
    name = getattr(material, "name", None) or "material"
    metallic = min(max(metallic, 0.0), 1.0)
    diffuse = base * (1.0 - metallic)
    emission_map = _texture(getattr(material, "emissiveTexture", None), f"{where}: {name} emissiveTexture")
    if emission_map is not None and emissive is None:
        emission = np.ones(3)  # glTF's emissiveFactor defaults to 0, but a texture without it means "as painted"
    return Material(
        ambient=diffuse.copy(),
        diffuse=diffuse,
        specular=DIELECTRIC_SPECULAR * (1.0 - metallic) + base * metallic,
        shininess=pbr_shininess(roughness),
        emission=emission,
        diffuse_map=_texture(getattr(material, "baseColorTexture", None), f"{where}: {name} baseColorTexture"),
        emission_map=emission_map,
        name=str(name),
    )


def suspicious(material: Material, where: str) -> str | None:
    """A warning for a material the seed's policy draws badly, or None.

    m_shi = 0 with a non-zero m_spec makes the highlight 1 wherever n.l > 0: the whole lit side
    turns the specular colour (an MTL ``Ns 0`` with ``Ks 1`` renders white).
    """
    if material.shininess == 0.0 and np.any(material.specular > 0):
        return (f"{where}: material '{material.name or 'material'}' has shininess 0 with specular "
                f"{np.round(material.specular, 3).tolist()}, which lights its whole lit side with the specular "
                f"colour; set its Ns in the material file, or give [material] shininess in a scene file")
    return None


# ---------------------------------------------------------------------------------- normals

def computed_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(V, 3) angle-weighted vertex normals over vertices welded by exact position.

    A file that splits vertices along texture seams (every OBJ with ``vt``) still gets one
    smooth normal per position, as if the seam were not there.
    """
    unique, inverse = np.unique(positions, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    welded = trimesh.Trimesh(unique, inverse[faces], process=False, validate=False)
    with np.errstate(all="ignore"):
        normals = np.asarray(welded.vertex_normals, dtype=np.float64)
    return normals[inverse]


def _file_normals(geom: trimesh.Trimesh, stored: bool | None) -> np.ndarray | None:
    """The (V, 3) normals "file" mode draws ``geom`` with, or None (then computed).

    ``stored``: whether the file's loader read vertex normals for this geometry (load_mesh
    knows: :func:`read_model`); None for a Trimesh made elsewhere (yours, or an archive's),
    which is drawn with its own ``vertex_normals``: those it was given, else trimesh's
    (computed over each vertex's own faces, and recomputed by trimesh after an in-place edit),
    as pyrender's ``Mesh.from_trimesh`` draws it.
    """
    if stored is False:
        return None
    with np.errstate(all="ignore"):
        normals = np.asarray(geom.vertex_normals, dtype=np.float64)
    if normals.shape != (len(geom.vertices), 3):
        return None
    return normals


#: The formats whose single geometry trimesh.load returns as a bare Trimesh (not a Scene); the
#: rest stay a Scene even with one geometry. read_model follows trimesh.load here, and
#: tests/test_meshes.py holds the two results equal on every bundled model.
_BARE_MESH_TYPES = {"obj", "stl", "ply", "svg", "binvox", "xaml", "dxf", "off", "msh"}


def read_model(path: Path, resolver: Any) -> tuple[Any, dict[str, bool]]:
    """What trimesh reads from a model file (``process=False``): the Trimesh or Scene that
    ``trimesh.load`` returns, and per geometry name whether the loader read vertex normals for
    it (OBJ ``vn``, PLY ``nx ny nz``, glTF NORMAL), from the loader's own output.

    Formats trimesh reads through other paths (archives: zip, tar.gz, bz2) are loaded by
    ``trimesh.load`` itself, which does not say what their members stored: no geometry of theirs
    counts as having stored normals (an empty map), so "file" mode computes them all.
    """
    from trimesh.exchange.load import mesh_loaders

    file_type = trimesh.util.split_extension(str(path)).lower()
    if file_type not in mesh_loaders:
        return trimesh.load(str(path), process=False, resolver=resolver), {}
    with path.open("rb") as file_obj:
        kwargs = {"process": False, **mesh_loaders[file_type](file_obj=file_obj, file_type=file_type,
                                                                 resolver=resolver, metadata={}, process=False)}
    parts = kwargs["geometry"] if isinstance(kwargs.get("geometry"), dict) else None
    loaded = trimesh.load(kwargs)
    if parts is None:  # one mesh's arguments
        stored = {name: "vertex_normals" in kwargs for name in getattr(loaded, "geometry", {"mesh": None})}
    else:
        stored = {name: isinstance(part, dict) and part.get("vertex_normals") is not None
                  for name, part in parts.items()}
    if isinstance(loaded, trimesh.Scene) and len(loaded.geometry) == 1 and file_type in _BARE_MESH_TYPES:
        (name, geom), = loaded.geometry.items()
        stored = {"mesh": stored.get(name, False)}
        loaded = geom
    return loaded, stored


def _with_normals(positions: np.ndarray, faces: np.ndarray, texcoords: np.ndarray | None,
                  colors: np.ndarray | None, mode: str, file_normals: np.ndarray | None):
    """One primitive's arrays with the normals ``mode`` chooses: (positions, faces, texcoords,
    colors, (V, 3) normals, where they came from: "file", "computed" or "flat"). "flat" gives
    each face its own three vertices; "file" falls back to computed normals without ``file_normals``."""
    if mode == "flat":
        face_normals = np.asarray(trimesh.Trimesh(positions, faces, process=False, validate=False).face_normals)
        positions, faces, (texcoords, colors) = _flatten(positions, faces, texcoords, colors)
        return positions, faces, texcoords, colors, np.repeat(face_normals, 3, axis=0), "flat"
    if mode == "file" and file_normals is not None:
        return positions, faces, texcoords, colors, file_normals, "file"
    return positions, faces, texcoords, colors, computed_normals(positions, faces), "computed"


def _flatten(positions: np.ndarray, faces: np.ndarray, *arrays: np.ndarray | None):
    """Every face its own three vertices: ((3F, 3) positions, (F, 3) faces, each array per corner)."""
    corners = faces.reshape(-1)
    flat_faces = np.arange(len(corners), dtype=np.int64).reshape(-1, 3)
    return positions[corners], flat_faces, [None if a is None else a[corners] for a in arrays]


# ---------------------------------------------------------------------------------- loading

#: MTL texture-map options and how many values each takes (the MTL specification, "Options for
#: texture map statements"); trimesh's parser keeps them as part of the file name.
_MAP_OPTIONS = {"-blendu": 1, "-blendv": 1, "-bm": 1, "-boost": 1, "-cc": 1, "-clamp": 1, "-imfchan": 1,
                "-mm": 2, "-o": 3, "-s": 3, "-t": 3, "-texres": 1, "-type": 1}


def strip_map_options(name: str) -> str:
    """The file name of an MTL map statement's value, its options (``-s 2 2 1``, ``-clamp on``)
    left out; they are not applied (docs/models.md). ``-o``, ``-s`` and ``-t`` take one to three
    numbers."""
    words = name.strip().split(" ")
    while words and words[0] in _MAP_OPTIONS:
        count = _MAP_OPTIONS[words.pop(0)]
        taken = 0
        while words and taken < count:
            try:
                float(words[0])
            except ValueError:
                if words[0] not in ("on", "off") and taken:
                    break
            words.pop(0)
            taken += 1
    return " ".join(words)


class _RecordingResolver(trimesh.resolvers.FilePathResolver):
    """trimesh's file resolver, remembering each file a model names and what became of it:
    trimesh's MTL parser swallows a texture that is missing or not an image."""

    def __init__(self, source: str) -> None:
        # A model may name a texture beside its folder (../textures/wood.png): the harness reads
        # the user's own files, so trimesh's refusal of paths outside the folder does not apply.
        super().__init__(source, allow_anywhere=True)
        self.missing: list[str] = []
        self.unreadable: dict[str, str] = {}  # name -> reason (raised after the load: trimesh swallows it)
        self.fetched: dict[str, bytes] = {}
        self.files: dict[Path, tuple | None] = {}  # what the files it tried were (see _note)

    def get(self, name: str) -> bytes:
        name = strip_map_options(name)
        try:
            data = super().get(name)
        except FileNotFoundError:
            self.missing.append(name.strip())
            self._note(name)  # absent now: its appearing later is a change
            raise
        except (PermissionError, IsADirectoryError) as exc:
            self.unreadable[name.strip()] = exc.strerror or str(exc)
            raise
        self.fetched[name.strip()] = data
        self._note(name)
        return data

    def _note(self, name: str) -> None:
        """Record the files trimesh's resolver tries for ``name`` (its candidates, in its order)
        with their stat signatures: the one it read, and the ones before it that were absent."""
        for candidate in (name.strip(), name.strip().lstrip("/"), os.path.split(name)[-1]):
            try:
                path = Path(self.absolute(candidate))
            except ValueError:
                continue
            try:
                stat = os.stat(path)
            except OSError:
                self.files.setdefault(path, None)
                continue
            self.files[path] = (stat.st_mtime_ns, stat.st_size, stat.st_ino, stat.st_dev)
            return

    def fetch(self, name: str) -> bytes | None:
        """Bytes of a file the MTL names (recorded like :meth:`get`), None when missing or
        unreadable."""
        try:
            return self.get(name)
        except OSError:
            return None


def _check_textures(resolver: _RecordingResolver, where: str) -> list[str]:
    """Warnings for missing files a model names; MeshError for one that is not an image."""
    from PIL import Image, UnidentifiedImageError

    for name, reason in resolver.unreadable.items():
        raise MeshError(f"{Path(resolver.parent) / name}: cannot read ({reason})")
    notes = []
    for name in dict.fromkeys(resolver.missing):
        kind = "material library" if name.lower().endswith(_LIBRARY_SUFFIXES) else "texture"
        fallback = "the default grey material" if kind == "material library" else "the material's plain colour"
        notes.append(f"{where}: {kind} '{name}' not found beside the model; drawn with {fallback}")
    for name, data in resolver.fetched.items():
        if name.lower().endswith(_DATA_SUFFIXES):
            continue
        try:
            with Image.open(io.BytesIO(data)) as image:
                image.verify()
        except (UnidentifiedImageError, OSError, SyntaxError, ValueError):
            # Pillow's message names its in-memory stream, not the file: say what it means.
            raise MeshError(f"{Path(resolver.parent) / name}: texture is not an image Pillow can read "
                            f"(expected PNG, JPEG or another image format)") from None
    return notes


def _geometries(loaded: Any) -> list[tuple[str, trimesh.Trimesh, np.ndarray, str]]:
    """(name, geometry, node transform, the geometry's name in the scene) of every triangle
    geometry of a trimesh load, in the scene graph's order; a Trimesh is one primitive with the
    identity transform."""
    if isinstance(loaded, trimesh.Trimesh):
        return [("mesh", loaded, np.eye(4), "mesh")]
    if not isinstance(loaded, trimesh.Scene):
        raise MeshError(f"the file has no faces (triangles); trimesh read a {type(loaded).__name__}")
    out = []
    others = 0
    for node in loaded.graph.nodes_geometry:
        transform, name = loaded.graph[node]
        geom = loaded.geometry.get(name)
        if isinstance(geom, trimesh.Trimesh) and len(geom.faces):
            out.append((str(node if node == name else f"{node}/{name}"), geom,
                        np.asarray(transform, dtype=np.float64), name))
        else:
            others += 1
    if not out:
        what = f"; it has {others} point or line primitives" if others else ""
        raise MeshError(f"no triangle primitives (no faces{what})")
    return out


def _validate(positions: np.ndarray, faces: np.ndarray, name: str) -> None:
    """Reject non-finite vertices and out-of-range indices of one geometry."""
    if not np.all(np.isfinite(positions)):
        bad = int(np.count_nonzero(~np.all(np.isfinite(positions), axis=1)))
        raise MeshError(f"{name}: {bad} vertices have NaN or Inf coordinates")
    if len(faces) and (faces.min() < 0 or faces.max() >= len(positions)):
        raise MeshError(f"{name}: face indices out of range for {len(positions)} vertices")


def from_trimesh(loaded: Any, where: str = "mesh", normals: str = "file", *, linear_colors: bool = False,
                 resolver: _RecordingResolver | None = None, path: Path | None = None,
                 stored: dict[str, bool] | None = None) -> LoadedMesh:
    """A LoadedMesh from what trimesh loaded: a Trimesh or a Scene of primitives.

    ``stored``: per geometry name, whether the file stored its vertex normals (from
    :func:`read_model`); None for trimesh objects made elsewhere (see :func:`_file_normals`).

    Raises
    ------
    MeshError
        No triangles, non-finite vertices, normals, texture coordinates or colours.
    """
    if normals not in NORMALS:
        raise MeshError(f"normals: expected one of {', '.join(NORMALS)}; got {normals!r}")
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("positions", "normals", "faces", "texcoords", "colors")}
    primitives: list[Primitive] = []
    materials: list[Material] = []
    material_index: dict[int, int] = {}
    vertex_count = face_count = 0
    for name, geom, transform, geom_name in _geometries(loaded):
        label = where if name == "mesh" else f"{where}: {name}"
        positions = np.asarray(geom.vertices, dtype=np.float64)
        faces = np.asarray(geom.faces, dtype=np.int64)
        _validate(positions, faces, label)
        if np.linalg.cond(transform[:3, :3]) > 1e12:
            continue  # a node scaled to nothing (how glTF files hide a part): drawn as nothing
        visual = geom.visual
        uv = getattr(visual, "uv", None) if getattr(visual, "kind", None) == "texture" else None
        texcoords = None
        if uv is not None and len(uv) == len(positions):
            texcoords = np.asarray(uv, dtype=np.float64)[:, :2]
            if not np.all(np.isfinite(texcoords)):
                bad = int(np.count_nonzero(~np.all(np.isfinite(texcoords), axis=1)))
                raise MeshError(f"{label}: {bad} texture coordinates are NaN or Inf")
        try:
            colors = _vertex_colors(geom, linear_colors)
        except MeshError as exc:
            raise MeshError(f"{label}: {exc}") from None
        file_normals = (_file_normals(geom, None if stored is None else stored.get(geom_name, False))
                        if normals == "file" else None)
        if file_normals is not None and not np.all(np.isfinite(file_normals)):
            bad = int(np.count_nonzero(~np.all(np.isfinite(file_normals), axis=1)))
            raise MeshError(f"{label}: {bad} vertex normals are NaN or Inf")
        positions, faces, texcoords, colors, vertex_normals, source = _with_normals(
            positions, faces, texcoords, colors, normals, file_normals)
        material = _material_of(geom, label, resolver, material_index, materials)
        primitives.append(Primitive(
            name=name, vertex_start=vertex_count, vertex_stop=vertex_count + len(positions),
            face_start=face_count, face_stop=face_count + len(faces), material=material,
            transform=transform, texcoords=texcoords is not None, colors=colors is not None, normals=source))
        parts["positions"].append(positions)
        parts["normals"].append(vertex_normals)
        parts["faces"].append(faces + vertex_count)
        parts["texcoords"].append(texcoords if texcoords is not None else np.zeros((len(positions), 2)))
        parts["colors"].append(colors if colors is not None else np.ones((len(positions), 3)))
        vertex_count += len(positions)
        face_count += len(faces)
    return LoadedMesh(
        positions=np.concatenate(parts["positions"]), normals=np.concatenate(parts["normals"]),
        faces=np.concatenate(parts["faces"]), texcoords=np.concatenate(parts["texcoords"]),
        colors=np.concatenate(parts["colors"]), primitives=tuple(primitives), materials=tuple(materials),
        path=path, normals_mode=normals).freeze()


def _material_of(geom: trimesh.Trimesh, label: str, resolver: _RecordingResolver | None,
                 index: dict[int, int], materials: list[Material]) -> int:
    """Index of the geometry's material in ``materials`` (added once per trimesh material)."""
    source = getattr(geom.visual, "material", None) if getattr(geom.visual, "kind", None) != "vertex" else None
    if source is None:
        source_key = 0  # no material: the grey default, shared
        if source_key not in index:
            index[source_key] = len(materials)
            materials.append(Material())
        return index[source_key]
    key = id(source)
    if key not in index:
        if isinstance(source, trimesh.visual.material.PBRMaterial):
            material = pbr_material(source, label)
        else:
            material = simple_material(source, label, resolver)
        index[key] = len(materials)
        materials.append(material)
    return index[key]


def load_mesh(path: str | Path, normals: str = "file") -> LoadedMesh:
    """Load a model file with trimesh (``process=False``) and keep what it holds.

    Parameters
    ----------
    path : path
        Any format trimesh reads (OBJ with MTL, PLY, STL, glTF/GLB, ...).
    normals : {"file", "smooth", "flat"}
        The file's own normals (computed where a primitive has none), always computed, or
        faceted.

    Raises
    ------
    MeshError
        Missing or unreadable file, a format trimesh cannot parse, no triangle primitives,
        non-finite data, a texture that is not an image.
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
    resolver = _RecordingResolver(str(path))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            loaded, stored = read_model(path, resolver)
    except MeshError:
        raise
    except Exception as exc:  # trimesh raises many types for unparsable files; all mean "bad file"
        reason = " ".join(str(exc).split())[:200] or type(exc).__name__
        if len(reason) < 40:  # a bare key or index says little without the exception's kind
            reason = f"{type(exc).__name__}: {reason}"
        what = "a valid glTF 2.0 file" if path.suffix.lower() in LINEAR_COLOR_SUFFIXES else "a mesh"
        raise MeshError(f"{path}: trimesh cannot load it as {what} ({reason})") from None
    try:
        result = from_trimesh(loaded, str(path), normals, linear_colors=path.suffix.lower() in LINEAR_COLOR_SUFFIXES,
                              resolver=resolver, path=path, stored=stored)
    except MeshError as exc:
        message = str(exc)
        raise MeshError(message if message.startswith(str(path)) else f"{path}: {message}") from None
    # After from_trimesh: it fetches the maps trimesh's parser leaves as words (map_Ks, map_Ke).
    result.warnings = tuple(_check_textures(resolver, str(path)))
    result.files = tuple(resolver.files.items())
    return result


def _renormalled(loaded: LoadedMesh, mode: str) -> LoadedMesh:
    """An in-memory model with computed ("smooth") or faceted ("flat") normals, primitive by primitive."""
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("positions", "normals", "faces", "texcoords", "colors")}
    primitives = []
    vertex_count = face_count = 0
    for prim in loaded.primitives:
        verts = slice(prim.vertex_start, prim.vertex_stop)
        positions = loaded.positions[verts]
        faces = loaded.faces[prim.face_start:prim.face_stop] - prim.vertex_start
        positions, faces, texcoords, colors, normals, source = _with_normals(
            positions, faces, loaded.texcoords[verts], loaded.colors[verts], mode, None)
        primitives.append(replace(prim, vertex_start=vertex_count, vertex_stop=vertex_count + len(positions),
                                  face_start=face_count, face_stop=face_count + len(faces), normals=source))
        for key, value in (("positions", positions), ("normals", normals), ("faces", faces + vertex_count),
                           ("texcoords", texcoords), ("colors", colors)):
            parts[key].append(value)
        vertex_count += len(positions)
        face_count += len(faces)
    return LoadedMesh(**{k: np.concatenate(v) for k, v in parts.items()}, primitives=tuple(primitives),
                      materials=loaded.materials, path=None, warnings=loaded.warnings, normals_mode=mode).freeze()


def check_arrays(loaded: LoadedMesh, name: str = "mesh") -> LoadedMesh:
    """Check a LoadedMesh built by hand: array shapes agree and every value is finite.

    Raises
    ------
    MeshError
        Naming the array and how many rows are wrong.
    """
    parts = loaded._parts()
    if len(loaded._checked) == len(parts) and all(a is b for a, b in zip(loaded._checked, parts)) \
            and not any(array.flags.writeable for array in parts[:5]):
        return loaded
    count = len(loaded.positions)
    for field_name, array, width in (("positions", loaded.positions, 3), ("normals", loaded.normals, 3),
                                     ("texcoords", loaded.texcoords, 2), ("colors", loaded.colors, 3)):
        array = np.asarray(array)
        if array.shape != (count, width):
            raise MeshError(f"{name}: {field_name}: expected shape ({count}, {width}); got {array.shape}")
        if not np.all(np.isfinite(array)):
            bad = int(np.count_nonzero(~np.all(np.isfinite(array), axis=1)))
            what = {"colors": "vertex colours", "texcoords": "texture coordinates",
                    "normals": "vertex normals", "positions": "vertices"}[field_name]
            raise MeshError(f"{name}: {what}: {bad} are NaN or Inf; expected finite values")
    faces = np.asarray(loaded.faces)
    if faces.ndim != 2 or faces.shape[1] != 3 or (len(faces) and (faces.min() < 0 or faces.max() >= count)):
        raise MeshError(f"{name}: faces: expected (F, 3) indices below {count}")
    if not loaded.primitives or loaded.primitives[-1].face_stop != len(faces):
        raise MeshError(f"{name}: primitives: expected face ranges covering all {len(faces)} faces")
    face_at = vertex_at = 0
    for i, prim in enumerate(loaded.primitives):
        if (prim.face_start != face_at or prim.vertex_start != vertex_at or prim.face_stop < prim.face_start
                or prim.vertex_stop < prim.vertex_start or prim.vertex_stop > count):
            raise MeshError(f"{name}: primitives[{i}]: expected consecutive face and vertex ranges")
        if not 0 <= prim.material < len(loaded.materials):
            raise MeshError(f"{name}: primitives[{i}].material: expected an index below {len(loaded.materials)}; "
                            f"got {prim.material}")
        block = faces[prim.face_start:prim.face_stop]
        if len(block) and (block.min() < prim.vertex_start or block.max() >= prim.vertex_stop):
            raise MeshError(f"{name}: primitives[{i}]: faces index vertices outside its vertex range")
        face_at, vertex_at = prim.face_stop, prim.vertex_stop
    loaded.freeze()  # every array, also where the caller froze only some
    loaded._checked = parts
    return loaded


def validate_mesh(mesh: trimesh.Trimesh, name: str) -> trimesh.Trimesh:
    """Reject meshes with no triangles or with non-finite vertices; ``name`` labels the error."""
    if not isinstance(mesh, trimesh.Trimesh):
        raise MeshError(f"{name}: expected a triangle mesh; got {type(mesh).__name__}")
    if len(mesh.faces) == 0:
        raise MeshError(f"{name}: the mesh has no faces (triangles)")
    _validate(np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64), name)
    return mesh


def as_loaded(mesh_or_path: "LoadedMesh | trimesh.Trimesh | trimesh.Scene | str | Path",
              normals: str | None = None) -> LoadedMesh:
    """Accept a path, a trimesh.Trimesh or Scene, or a LoadedMesh and return a validated LoadedMesh.

    ``normals`` None keeps a LoadedMesh's normals and reads a file's own ("file"); a mode a
    LoadedMesh was not loaded with reloads its file with that mode.
    """
    if isinstance(mesh_or_path, LoadedMesh):
        loaded = check_arrays(mesh_or_path)
        return loaded.with_normals(normals) if normals is not None else loaded
    normals = normals or "file"
    if isinstance(mesh_or_path, trimesh.Trimesh):
        return from_trimesh(validate_mesh(mesh_or_path, "mesh"), "mesh", normals)
    if isinstance(mesh_or_path, trimesh.Scene):
        return from_trimesh(mesh_or_path, "scene", normals)
    return load_mesh(mesh_or_path, normals)
