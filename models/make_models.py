"""Generate the small assets bundled in models/ (run: python models/make_models.py [OUT_DIR]).

Every file is written from this script alone: same bytes each run (PNG images are stored without
compression, floats are printed or packed at fixed precision), each written atomically (a temporary
file in the same folder, then renamed). tests/test_models.py regenerates them into a temporary
folder and requires the checked-in files to match byte for byte.

Shading meshes: OBJ with analytic vertex normals (``vn``), so the shaders and the oracle see exactly
the normals the geometry implies:

- ``sphere_low.obj``: icosphere, 1 subdivision (80 faces): Gouraud misses highlights here.
- ``sphere_high.obj``: icosphere, 4 subdivisions (5120 faces).
- ``torus.obj``: ring radius 1, tube radius 0.35, 48 x 24 segments (2304 faces).
- ``cube.obj``: side 1 with split normals, 4 vertices per face (12 faces).
- ``quad.obj``: unit square in the z = 0 plane facing +z (2 faces).

Assets with what real models carry (a loader must take the file's data, not recompute it):

- ``tilted_normals.obj``, ``tilted_normals.ply`` (binary little-endian, float32 ``x y z nx ny nz``),
  ``tilted_normals.glb`` (glTF ``POSITION``/``NORMAL`` float32, uint32 indices, no material): the
  same unit icosphere, 2 subdivisions (162 vertices, 320 faces, in the same order in all three),
  whose file normals are the analytic normals rotated by ``TILT_DEGREES`` (25) about the axis
  (1, 1, 0)/sqrt(2): far from any normal computed from the geometry.
- ``checker.obj`` + ``checker.mtl`` + ``checker map.png`` (a space in the name): a torus (ring 1,
  tube 0.35, 24 x 12 segments, seam vertices duplicated: 25 x 13 = 325 vertices, 576 faces) with
  ``vt`` u = 2 i / 24 around the ring (spanning [0, 2], so REPEAT wrapping is exercised) and
  v = j / 12 around the tube ([0, 1]); the MTL has Ka 0.2, Kd 0.9, Ks 0.3 (grey), Ns 40,
  illum 2 and ``map_Kd checker map.png``: a 64 x 64 RGB checker of 8-texel squares, orange
  (230, 140, 40) and blue (40, 70, 200), each square shaded by a ramp (x 0.55 at its first texel
  to x 1 at its last, along x + y) so bilinear filtering differs visibly from nearest.
- ``two_materials.obj`` + ``two_materials.mtl``: two boxes of side 0.8 centred at x = -0.6 (faces
  after ``usemtl red``: Kd 0.8 0.1 0.1, Ks 0.5 0.5 0.5, Ns 20, illum 2) and x = +0.6 (``usemtl
  blue``: Kd 0.1 0.2 0.8, Ks 0 0 0, Ns 0, illum 1, i.e. no highlight); 24 vertices each.
- ``colored.ply`` (ASCII): unit icosphere, 2 subdivisions, analytic ``nx ny nz`` and uchar
  ``red green blue alpha`` = round(255 (p + 1) / 2) of the position p, alpha 255.
- ``scene.glb``: glTF 2.0 binary, node hierarchy (see ``scene_glb``): ``root`` (translation, a
  rotation about y) with children ``box`` (non-uniform scale; mesh ``box_mesh``: baseColorFactor,
  metallic 0, roughness 0.5), ``textured_sphere`` (rotation about x; mesh ``sphere_mesh``: UV
  sphere with TEXCOORD_0 and a 32 x 32 baseColorTexture of four coloured quadrants), its child
  ``emissive_tile`` (mesh ``tile_mesh``: a quad with emissiveFactor and a 8 x 8 emissiveTexture),
  and ``mirrored_colors`` (a ``matrix`` with determinant -1; mesh ``colors_mesh``: icosphere with
  float RGBA linear COLOR_0 and no material). Every triangle primitive has NORMAL.
- ``lines_only.glb``: one mesh whose only primitive is LINES (mode 1), no triangles (error path).
- ``empty_texture.obj`` + ``.mtl``: a quad whose material names ``map_Kd missing.png``, a file
  that does not exist (warning path).
- ``bad_texture.obj`` + ``.mtl`` + ``not_an_image.png``: the material's map_Kd names a file of
  text, not an image (error path).
"""

from __future__ import annotations

import json
import math
import os
import struct
import sys
import tempfile
import zlib
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
TILT_DEGREES = 25.0
TILT_AXIS = (1.0, 1.0, 0.0)  # normalised where used


def icosphere(subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit icosphere: (V, 3) positions and (F, 3) faces, counter-clockwise seen from outside."""
    t = (1.0 + 5.0**0.5) / 2.0
    verts = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
             (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
             (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
             (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    points = [np.array(v, dtype=np.float64) / np.linalg.norm(v) for v in verts]
    for _ in range(subdivisions):
        cache: dict[tuple[int, int], int] = {}

        def midpoint(a: int, b: int) -> int:
            key = (min(a, b), max(a, b))
            if key not in cache:
                m = points[a] + points[b]
                points.append(m / np.linalg.norm(m))
                cache[key] = len(points) - 1
            return cache[key]

        new_faces = []
        for a, b, c in faces:
            ab, bc, ca = midpoint(a, b), midpoint(b, c), midpoint(c, a)
            new_faces += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new_faces
    return np.array(points), np.array(faces, dtype=np.int64)


def torus(ring: float = 1.0, tube: float = 0.35, n_ring: int = 48, n_tube: int = 24):
    """Torus around the y axis: positions, analytic normals, faces."""
    u = np.linspace(0, 2 * np.pi, n_ring, endpoint=False)
    v = np.linspace(0, 2 * np.pi, n_tube, endpoint=False)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    centre = np.stack([ring * np.cos(uu), np.zeros_like(uu), ring * np.sin(uu)], axis=-1)
    normal = np.stack([np.cos(vv) * np.cos(uu), np.sin(vv), np.cos(vv) * np.sin(uu)], axis=-1)
    pos = (centre + tube * normal).reshape(-1, 3)
    faces = []
    for i in range(n_ring):
        for j in range(n_tube):
            a = i * n_tube + j
            b = ((i + 1) % n_ring) * n_tube + j
            c = ((i + 1) % n_ring) * n_tube + (j + 1) % n_tube
            d = i * n_tube + (j + 1) % n_tube
            faces += [(a, d, c), (a, c, b)]
    return pos, normal.reshape(-1, 3), np.array(faces, dtype=np.int64)


def cube():
    """Unit cube centred at the origin with one normal per face (24 vertices)."""
    pos, nrm, faces = [], [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            n = np.zeros(3)
            n[axis] = sign
            u = np.zeros(3)
            u[(axis + 1) % 3] = 1.0
            w = np.cross(n, u)
            base = len(pos)
            for du, dw in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                pos.append(0.5 * n + 0.5 * du * u + 0.5 * dw * w)
                nrm.append(n)
            faces += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return np.array(pos), np.array(nrm), np.array(faces, dtype=np.int64)


def quad():
    """Unit square [-0.5, 0.5]^2 at z = 0, normal +z."""
    pos = np.array([[-0.5, -0.5, 0.0], [0.5, -0.5, 0.0], [0.5, 0.5, 0.0], [-0.5, 0.5, 0.0]])
    return pos, np.tile([0.0, 0.0, 1.0], (4, 1)), np.array([(0, 1, 2), (0, 2, 3)], dtype=np.int64)


def obj_text(pos: np.ndarray, nrm: np.ndarray, faces: np.ndarray, comment: str) -> str:
    """OBJ text of (V, 3) positions, (V, 3) normals and 1-based ``f v//vn`` faces from (F, 3)."""
    lines = [f"# {comment}", "# generated by models/make_models.py; do not edit"]
    lines += [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in pos]
    lines += [f"vn {x:.9g} {y:.9g} {z:.9g}" for x, y, z in nrm]
    lines += [f"f {a + 1}//{a + 1} {b + 1}//{b + 1} {c + 1}//{c + 1}" for a, b, c in faces]
    return "\n".join(lines) + "\n"


def write_obj(path: Path, pos: np.ndarray, nrm: np.ndarray, faces: np.ndarray, comment: str) -> None:
    """Write positions, normals and 1-based ``f v//vn`` faces (atomically)."""
    write_atomic(path, obj_text(pos, nrm, faces, comment).encode("ascii"))


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path``, then rename it over ``path``."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def rotation(axis: tuple[float, float, float], degrees: float) -> np.ndarray:
    """(3, 3) float64 rotation by ``degrees`` about ``axis`` (Rodrigues' formula)."""
    k = np.asarray(axis, dtype=np.float64)
    k = k / np.linalg.norm(k)
    a = math.radians(degrees)
    cross = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(a) * cross + (1 - math.cos(a)) * cross @ cross


def tilted_normals() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Icosphere (2 subdivisions): (V, 3) positions, (V, 3) tilted unit normals, (F, 3) faces."""
    pos, faces = icosphere(2)
    return pos, pos @ rotation(TILT_AXIS, TILT_DEGREES).T, faces


def seam_torus(n_ring: int = 24, n_tube: int = 12):
    """``torus()`` with its seams duplicated so each vertex has one texture coordinate.

    Returns (V, 3) positions, (V, 3) normals, (V, 2) uv with u = 2 i / n_ring in [0, 2] and
    v = j / n_tube in [0, 1], and (F, 3) faces; V = (n_ring + 1) (n_tube + 1).
    """
    pos, nrm, _ = torus(n_ring=n_ring, n_tube=n_tube)
    ring = np.arange(n_ring + 1) % n_ring
    tube = np.arange(n_tube + 1) % n_tube
    grid = lambda a: a.reshape(n_ring, n_tube, 3)[ring][:, tube].reshape(-1, 3)  # noqa: E731
    i, j = np.meshgrid(np.arange(n_ring + 1), np.arange(n_tube + 1), indexing="ij")
    uv = np.stack([2.0 * i / n_ring, j / n_tube], axis=-1).reshape(-1, 2)
    faces = []
    for i in range(n_ring):
        for j in range(n_tube):
            # The same winding as torus(): counter-clockwise seen from outside.
            a, b = i * (n_tube + 1) + j, (i + 1) * (n_tube + 1) + j
            c, d = b + 1, a + 1
            faces += [(a, d, c), (a, c, b)]
    return grid(pos), grid(nrm), uv, np.array(faces, dtype=np.int64)


def uv_sphere(n_lat: int = 12, n_lon: int = 24):
    """Unit latitude-longitude sphere, seam duplicated, pole triangles only (no degenerate ones).

    Returns (V, 3) positions (= normals), (V, 2) glTF uv (u = lon / 2 pi, v = 0 at the +y pole,
    the image's top row) and (F, 3) counter-clockwise faces; V = (n_lat + 1) (n_lon + 1).
    """
    i, j = np.meshgrid(np.arange(n_lat + 1), np.arange(n_lon + 1), indexing="ij")
    theta, phi = np.pi * i / n_lat, 2 * np.pi * j / n_lon
    pos = np.stack([np.sin(theta) * np.cos(phi), np.cos(theta), -np.sin(theta) * np.sin(phi)], axis=-1)
    uv = np.stack([j / n_lon, i / n_lat], axis=-1)
    faces = []
    for a_i in range(n_lat):
        for a_j in range(n_lon):
            a = a_i * (n_lon + 1) + a_j
            b, c, d = a + n_lon + 1, a + n_lon + 2, a + 1
            if a_i > 0:
                faces.append((a, b, d))
            if a_i < n_lat - 1:
                faces.append((d, b, c))
    return pos.reshape(-1, 3), uv.reshape(-1, 2), np.array(faces, dtype=np.int64)


# ----------------------------------------------------------------------------------------- PNG

def png_bytes(pixels: np.ndarray) -> bytes:
    """A PNG of (H, W, 3) or (H, W, 4) uint8 pixels, its zlib stream stored (no compression).

    Stored deflate blocks make the bytes independent of the zlib build (compressed output is not).
    """
    h, w, channels = pixels.shape
    raw = b"".join(b"\x00" + row.tobytes() for row in np.ascontiguousarray(pixels, dtype=np.uint8))
    stream = bytearray(b"\x78\x01")
    for start in range(0, len(raw), 0xFFFF):
        block = raw[start:start + 0xFFFF]
        stream += bytes([start + 0xFFFF >= len(raw)]) + struct.pack("<HH", len(block), len(block) ^ 0xFFFF) + block
    stream += struct.pack(">I", zlib.adler32(raw))

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

    header = struct.pack(">IIBBBBB", w, h, 8, {3: 2, 4: 6}[channels], 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", bytes(stream)) + chunk(b"IEND", b"")


def checker_image(size: int = 64, square: int = 8) -> np.ndarray:
    """(size, size, 3) uint8: orange / blue squares, each shaded x 0.55 .. x 1 along x + y."""
    y, x = np.mgrid[0:size, 0:size]
    odd = ((x // square + y // square) % 2).astype(bool)
    colour = np.where(odd[..., None], [40, 70, 200], [230, 140, 40]).astype(np.float64)
    ramp = 0.55 + 0.45 * ((x % square) + (y % square)) / (2 * (square - 1))
    return np.round(colour * ramp[..., None]).astype(np.uint8)


def quadrant_image(size: int = 32) -> np.ndarray:
    """(size, size, 3) uint8: top-left red, top-right green, bottom-left blue, bottom-right white."""
    half = size // 2
    image = np.empty((size, size, 3), dtype=np.uint8)
    image[:half, :half] = (220, 40, 40)
    image[:half, half:] = (40, 200, 60)
    image[half:, :half] = (40, 60, 220)
    image[half:, half:] = (235, 235, 235)
    return image


def emissive_image(size: int = 8) -> np.ndarray:
    """(size, size, 3) uint8: black at the left edge to white at the right, a bright top row."""
    ramp = np.round(np.linspace(0, 255, size)).astype(np.uint8)
    image = np.repeat(np.repeat(ramp[None, :, None], size, axis=0), 3, axis=2)
    image[0] = 255
    return image


# ----------------------------------------------------------------------------------------- OBJ / PLY

def textured_obj(pos: np.ndarray, nrm: np.ndarray, uv: np.ndarray | None, mtllib: str,
                 groups: list[tuple[str, np.ndarray]], comment: str) -> str:
    """OBJ text: (V, 3) ``v``, optional (V, 2) ``vt``, (V, 3) ``vn``, all under one index per vertex.

    ``groups`` is a list of (material name, (F_k, 3) faces), each written after ``usemtl name``.
    """
    lines = [f"# {comment}", "# generated by models/make_models.py; do not edit", f"mtllib {mtllib}"]
    lines += [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in pos]
    if uv is not None:
        lines += [f"vt {u:.9g} {v:.9g}" for u, v in uv]
    lines += [f"vn {x:.9g} {y:.9g} {z:.9g}" for x, y, z in nrm]
    mid = "/{}/" if uv is not None else "//"
    for material, group in groups:
        lines.append(f"usemtl {material}")
        for face in group:
            lines.append("f " + " ".join(f"{k + 1}{mid.format(k + 1)}{k + 1}" for k in face))
    return "\n".join(lines) + "\n"


def ply_binary(pos: np.ndarray, nrm: np.ndarray, faces: np.ndarray, comment: str) -> bytes:
    """Binary little-endian PLY: float32 ``x y z nx ny nz`` and ``uchar int`` face lists."""
    header = ["ply", "format binary_little_endian 1.0", f"comment {comment}",
              "comment generated by models/make_models.py; do not edit", f"element vertex {len(pos)}"]
    header += [f"property float {n}" for n in ("x", "y", "z", "nx", "ny", "nz")]
    header += [f"element face {len(faces)}", "property list uchar int vertex_indices", "end_header"]
    vertex = np.hstack([pos, nrm]).astype("<f4")
    face = np.zeros(len(faces), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    face["n"], face["i"] = 3, faces
    return ("\n".join(header) + "\n").encode("ascii") + vertex.tobytes() + face.tobytes()


def ply_ascii_colored(pos: np.ndarray, nrm: np.ndarray, rgba: np.ndarray, faces: np.ndarray, comment: str) -> bytes:
    """ASCII PLY: ``x y z nx ny nz`` floats, uchar ``red green blue alpha``, int face lists."""
    header = ["ply", "format ascii 1.0", f"comment {comment}",
              "comment generated by models/make_models.py; do not edit", f"element vertex {len(pos)}"]
    header += [f"property float {n}" for n in ("x", "y", "z", "nx", "ny", "nz")]
    header += [f"property uchar {n}" for n in ("red", "green", "blue", "alpha")]
    header += [f"element face {len(faces)}", "property list uchar int vertex_indices", "end_header"]
    rows = [" ".join([*(f"{v:.9g}" for v in (*p, *n)), *(str(int(c)) for c in col)])
            for p, n, col in zip(pos, nrm, rgba)]
    rows += [f"3 {a} {b} {c}" for a, b, c in faces]
    return ("\n".join(header + rows) + "\n").encode("ascii")


def mtl_text(materials: list[tuple[str, list[str]]], comment: str) -> str:
    """MTL text: each (name, property lines) becomes a ``newmtl`` block."""
    lines = [f"# {comment}", "# generated by models/make_models.py; do not edit"]
    for name, props in materials:
        lines += ["", f"newmtl {name}", *props]
    return "\n".join(lines) + "\n"


def colored_rgba(pos: np.ndarray) -> np.ndarray:
    """(V, 4) uint8 colour of each position: round(255 (p + 1) / 2), alpha 255."""
    rgb = np.round(255 * (np.clip(pos, -1, 1) + 1) / 2).astype(np.uint8)
    return np.hstack([rgb, np.full((len(pos), 1), 255, dtype=np.uint8)])


def quad_uv() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """quad() with OBJ uv (v up): (4, 3) positions, (4, 3) normals, (4, 2) uv, (2, 3) faces."""
    pos, nrm, faces = quad()
    return pos, nrm, pos[:, :2] + 0.5, faces


# ----------------------------------------------------------------------------------------- glTF

GL_FLOAT, GL_UNSIGNED_INT = 5126, 5125
GL_ARRAY_BUFFER, GL_ELEMENT_ARRAY_BUFFER = 34962, 34963
GL_LINEAR, GL_REPEAT = 9729, 10497


class Glb:
    """Collects buffer views, accessors and images into one binary buffer; ``bytes`` packs a GLB."""

    def __init__(self) -> None:
        self.bin = bytearray()
        self.views: list[dict] = []
        self.accessors: list[dict] = []
        self.images: list[dict] = []

    def view(self, data: bytes, target: int | None = None) -> int:
        """Append ``data`` (4-byte aligned) as a buffer view; its index."""
        self.bin += b"\x00" * (-len(self.bin) % 4)
        view = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data)}
        if target is not None:
            view["target"] = target
        self.bin += data
        self.views.append(view)
        return len(self.views) - 1

    def floats(self, array: np.ndarray, bounds: bool = False) -> int:
        """Accessor of (N, k) float32 values (k = 2, 3, 4); ``bounds`` adds min/max (POSITION)."""
        array = np.ascontiguousarray(array, dtype="<f4")
        accessor = {"bufferView": self.view(array.tobytes(), GL_ARRAY_BUFFER), "componentType": GL_FLOAT,
                    "count": len(array), "type": f"VEC{array.shape[1]}"}
        if bounds:
            accessor["min"] = [float(v) for v in array.min(axis=0)]
            accessor["max"] = [float(v) for v in array.max(axis=0)]
        self.accessors.append(accessor)
        return len(self.accessors) - 1

    def indices(self, faces: np.ndarray) -> int:
        """Accessor of (F, 3) faces as uint32 SCALARs."""
        flat = np.ascontiguousarray(faces, dtype="<u4").reshape(-1)
        self.accessors.append({"bufferView": self.view(flat.tobytes(), GL_ELEMENT_ARRAY_BUFFER),
                               "componentType": GL_UNSIGNED_INT, "count": len(flat), "type": "SCALAR"})
        return len(self.accessors) - 1

    def image(self, png: bytes, name: str) -> int:
        """An embedded PNG image; its index."""
        self.images.append({"bufferView": self.view(png), "mimeType": "image/png", "name": name})
        return len(self.images) - 1

    def primitive(self, pos, nrm, faces, **extra) -> dict:
        """A TRIANGLES primitive with POSITION, NORMAL and indices; ``extra`` attributes by name."""
        attributes = {"POSITION": self.floats(pos, bounds=True), "NORMAL": self.floats(nrm)}
        for name, values in extra.items():
            attributes[name] = self.floats(values)
        return {"attributes": attributes, "indices": self.indices(faces), "mode": 4}

    def pack(self, gltf: dict) -> bytes:
        """The GLB: 12-byte header, JSON chunk (space padded), BIN chunk (zero padded)."""
        gltf = {"asset": {"version": "2.0", "generator": "phongpack models/make_models.py"}, **gltf,
                "accessors": self.accessors, "bufferViews": self.views}
        if self.images:
            gltf["images"] = self.images
        gltf["buffers"] = [{"byteLength": len(self.bin) + (-len(self.bin) % 4)}]
        text = json.dumps(gltf, separators=(",", ":")).encode("ascii")
        text += b" " * (-len(text) % 4)
        binary = bytes(self.bin) + b"\x00" * (-len(self.bin) % 4)
        total = 12 + 8 + len(text) + 8 + len(binary)
        return (struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<I4s", len(text), b"JSON") + text
                + struct.pack("<I4s", len(binary), b"BIN\x00") + binary)


def quaternion(axis: tuple[float, float, float], degrees: float) -> list[float]:
    """glTF rotation [x, y, z, w] of ``degrees`` about ``axis``."""
    k = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    half = math.radians(degrees) / 2
    return [float(v) for v in (*(k * math.sin(half)), math.cos(half))]


def tilted_normals_glb() -> bytes:
    """The tilted-normal icosphere as one glTF primitive (no material)."""
    pos, nrm, faces = tilted_normals()
    glb = Glb()
    mesh = {"name": "tilted_sphere", "primitives": [glb.primitive(pos, nrm, faces)]}
    return glb.pack({"scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"name": "tilted_sphere", "mesh": 0}],
                     "meshes": [mesh]})


MIRROR_MATRIX = np.array([[-1.0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, -1.5], [0, 0, 0, 1]])


def scene_glb() -> bytes:
    """Node hierarchy, four meshes, three PBR materials, two textures (see the module docstring).

    Nodes (index: name, local transform, mesh):
    0: root, translation (0, 0.5, 0), rotation 30 deg about +y, children 1, 2, 4;
    1: box, translation (-1.5, 0, 0), scale (1.5, 0.5, 1), mesh box_mesh;
    2: textured_sphere, translation (1.5, 0, 0), rotation -20 deg about +x, child 3, mesh sphere_mesh;
    3: emissive_tile, translation (0, 0, 1.2), scale 0.8, mesh tile_mesh;
    4: mirrored_colors, matrix ``MIRROR_MATRIX`` (x -> -x, then z - 1.5; determinant -1), mesh colors_mesh.
    """
    glb = Glb()
    box_p, box_n, box_f = cube()
    sph_p, sph_uv, sph_f = uv_sphere()
    tile_p, tile_n, tile_f = quad()
    tile_uv = np.stack([tile_p[:, 0] + 0.5, 0.5 - tile_p[:, 1]], axis=-1)  # glTF: v = 0 at the image's top
    col_p, col_f = icosphere(1)
    col_rgba = np.hstack([(np.clip(col_p, -1, 1) + 1) / 2, np.ones((len(col_p), 1))])
    meshes = [
        {"name": "box_mesh", "primitives": [{**glb.primitive(box_p, box_n, box_f), "material": 0}]},
        {"name": "sphere_mesh", "primitives": [{**glb.primitive(sph_p, sph_p, sph_f, TEXCOORD_0=sph_uv), "material": 1}]},
        {"name": "tile_mesh", "primitives": [{**glb.primitive(tile_p, tile_n, tile_f, TEXCOORD_0=tile_uv), "material": 2}]},
        {"name": "colors_mesh", "primitives": [glb.primitive(col_p, col_p, col_f, COLOR_0=col_rgba)]},
    ]
    base_image = glb.image(png_bytes(quadrant_image()), "quadrants")
    glow_image = glb.image(png_bytes(emissive_image()), "glow")
    materials = [
        {"name": "box_paint", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.3, 0.1, 1.0],
                                                       "metallicFactor": 0.0, "roughnessFactor": 0.5}},
        {"name": "sphere_texture", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "texCoord": 0},
                                                            "metallicFactor": 0.0, "roughnessFactor": 0.5}},
        {"name": "glow", "pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.2, 0.2, 1.0],
                                                  "metallicFactor": 0.0, "roughnessFactor": 0.8},
         "emissiveFactor": [1.0, 0.5, 0.2], "emissiveTexture": {"index": 1, "texCoord": 0}},
    ]
    nodes = [
        {"name": "root", "translation": [0.0, 0.5, 0.0], "rotation": quaternion((0, 1, 0), 30), "children": [1, 2, 4]},
        {"name": "box", "translation": [-1.5, 0.0, 0.0], "scale": [1.5, 0.5, 1.0], "mesh": 0},
        {"name": "textured_sphere", "translation": [1.5, 0.0, 0.0], "rotation": quaternion((1, 0, 0), -20),
         "children": [3], "mesh": 1},
        {"name": "emissive_tile", "translation": [0.0, 0.0, 1.2], "scale": [0.8, 0.8, 0.8], "mesh": 2},
        # glTF matrices are column-major.
        {"name": "mirrored_colors", "matrix": [float(v) for v in MIRROR_MATRIX.T.reshape(-1)], "mesh": 3},
    ]
    sampler = {"magFilter": GL_LINEAR, "minFilter": GL_LINEAR, "wrapS": GL_REPEAT, "wrapT": GL_REPEAT}
    return glb.pack({"scene": 0, "scenes": [{"name": "scene", "nodes": [0]}], "nodes": nodes, "meshes": meshes,
                     "materials": materials, "samplers": [sampler],
                     "textures": [{"source": base_image, "sampler": 0}, {"source": glow_image, "sampler": 0}]})


def lines_only_glb() -> bytes:
    """One mesh whose only primitive is LINES (mode 1): two segments, no triangles."""
    glb = Glb()
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float64)
    mesh = {"name": "lines", "primitives": [{"attributes": {"POSITION": glb.floats(pos, bounds=True)}, "mode": 1}]}
    return glb.pack({"scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"name": "lines", "mesh": 0}],
                     "meshes": [mesh]})


# ----------------------------------------------------------------------------------------- all files

def build() -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, str]]:
    """Name -> (positions, normals, faces, description) of every bundled shading mesh."""
    low_p, low_f = icosphere(1)
    high_p, high_f = icosphere(4)
    meshes = {
        "sphere_low.obj": (low_p, low_p, low_f, "unit icosphere, 1 subdivision"),
        "sphere_high.obj": (high_p, high_p, high_f, "unit icosphere, 4 subdivisions"),
        "torus.obj": (*torus(), "torus: ring 1, tube 0.35, 48 x 24"),
        "cube.obj": (*cube(), "unit cube, split normals"),
        "quad.obj": (*quad(), "unit quad at z = 0 facing +z"),
    }
    return meshes


def assets() -> dict[str, bytes]:
    """File name -> exact bytes of every file this script writes into models/."""
    files = {name: obj_text(*mesh).encode("ascii") for name, mesh in build().items()}

    tilt = f"unit icosphere, 2 subdivisions; normals rotated {TILT_DEGREES:g} deg about (1, 1, 0)"
    pos, nrm, faces = tilted_normals()
    files["tilted_normals.obj"] = obj_text(pos, nrm, faces, tilt).encode("ascii")
    files["tilted_normals.ply"] = ply_binary(pos, nrm, faces, tilt)
    files["tilted_normals.glb"] = tilted_normals_glb()

    t_pos, t_nrm, t_uv, t_faces = seam_torus()
    files["checker.obj"] = textured_obj(t_pos, t_nrm, t_uv, "checker.mtl", [("checker", t_faces)],
                                        "torus: ring 1, tube 0.35, 24 x 12, seams duplicated; u in [0, 2]").encode("ascii")
    files["checker.mtl"] = mtl_text([("checker", ["Ka 0.2 0.2 0.2", "Kd 0.9 0.9 0.9", "Ks 0.3 0.3 0.3", "Ns 40",
                                                  "illum 2", "map_Kd checker map.png"])],
                                    "grey Phong material with a checker texture").encode("ascii")
    files["checker map.png"] = png_bytes(checker_image())

    c_pos, c_nrm, c_faces = cube()
    boxes = [(0.8 * c_pos + [-0.6, 0, 0]), (0.8 * c_pos + [0.6, 0, 0])]
    files["two_materials.obj"] = textured_obj(
        np.vstack(boxes), np.vstack([c_nrm, c_nrm]), None, "two_materials.mtl",
        [("red", c_faces), ("blue", c_faces + len(c_pos))], "two boxes of side 0.8 at x = -0.6 (red), +0.6 (blue)"
    ).encode("ascii")
    files["two_materials.mtl"] = mtl_text(
        [("red", ["Kd 0.8 0.1 0.1", "Ks 0.5 0.5 0.5", "Ns 20", "illum 2"]),
         ("blue", ["Kd 0.1 0.2 0.8", "Ks 0 0 0", "Ns 0", "illum 1"])],
        "red with a highlight (illum 2), blue without (illum 1)").encode("ascii")

    s_pos, s_faces = icosphere(2)
    files["colored.ply"] = ply_ascii_colored(s_pos, s_pos, colored_rgba(s_pos), s_faces,
                                             "unit icosphere, 2 subdivisions; colour = (p + 1) / 2")

    files["scene.glb"] = scene_glb()
    files["lines_only.glb"] = lines_only_glb()

    q_pos, q_nrm, q_uv, q_faces = quad_uv()
    for stem, image, what in (("empty_texture", "missing.png", "names a texture that does not exist"),
                              ("bad_texture", "not_an_image.png", "names a texture that is text, not an image")):
        files[f"{stem}.obj"] = textured_obj(q_pos, q_nrm, q_uv, f"{stem}.mtl", [("paper", q_faces)],
                                            f"unit quad at z = 0 facing +z; its material {what}").encode("ascii")
        files[f"{stem}.mtl"] = mtl_text([("paper", ["Kd 0.8 0.8 0.8", "illum 1", f"map_Kd {image}"])],
                                        f"a material that {what}").encode("ascii")
    files["not_an_image.png"] = b"This file is text, not a PNG image: a loader must refuse it as a texture.\n"
    return files


def main(out_dir: Path = HERE) -> None:
    """Write every file into ``out_dir`` (each atomically)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, data in assets().items():
        write_atomic(out_dir / name, data)
        print(f"{out_dir / name}: {len(data)} bytes")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
