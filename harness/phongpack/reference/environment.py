"""The oracle's environment maps in float64: mirror and glass optics, and cube maps as GL samples them.

Optics follow GLSL exactly (OpenGL Shading Language 4.60, section 8.5):

    reflect(I, N)      = I - 2 dot(N, I) N
    refract(I, N, eta) : k = 1 - eta^2 (1 - dot(N, I)^2);  k < 0 -> (0, 0, 0)  (total internal
                         reflection), else eta I - (eta dot(N, I) + sqrt(k)) N

and two Fresnel reflectances of an unpolarised ray: Schlick's approximation and the exact
dielectric (Fresnel) formula.

Cube maps follow OpenGL 4.6 core, section 8.13 and table 8.19. The major axis is the direction's
component of largest magnitude; with it, per face,

    face  ma   sc    tc          face  ma   sc    tc
    +x    rx   -rz   -ry         -x    rx   +rz   -ry
    +y    ry   +rx   +rz         -y    ry   +rx   -rz
    +z    rz   +rx   -ry         -z    rz   -rx   -ry

    s = (sc / |ma| + 1) / 2,   t = (tc / |ma| + 1) / 2

Ties (|rx| = |ry|, ...) the spec leaves to the implementation; Mesa's llvmpipe, measured, prefers
z, then y, then x: z wins when |rz| >= |rx| and |rz| >= |ry|, else y when |ry| >= |rx|, else x.
The oracle uses the same rule. (With seamless filtering a tie reads the same colour from either
face; without it the faces' edge texels differ and the rule decides.)

Each face is then filtered bilinearly at texel centres as a 2D texture is
(:mod:`phongpack.reference.texture`): x = s S - 1/2, i0 = floor(x), i1 = i0 + 1, a = frac(x), and
the same for t. Without seamless filtering the indices clamp to the face (GL_CLAMP_TO_EDGE). With
GL_TEXTURE_CUBE_MAP_SEAMLESS (section 8.14.2) an index one past an edge reads the neighbouring
face's texel across that edge, and the index past both edges at a corner reads the average of the
three texels that meet at the corner.

Faces are linear float RGB, (6, S, S, 3) float64 in GL order +x, -x, +y, -y, +z, -z; row j of a
face is t index j. Images loaded from files are sRGB-decoded with the texture sampler's decode;
a face image's top row is t = 0 (cube map faces' t runs down, as skybox images are drawn).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np

from ..errors import EnvMapError
from ..model.textures import Texture
from .texture import decode, sample as sample_texture

if TYPE_CHECKING:  # pragma: no cover
    from ..model.scene import Environment

#: The faces in GL order (GL_TEXTURE_CUBE_MAP_POSITIVE_X + index).
FACES = ("+x", "-x", "+y", "-y", "+z", "-z")

#: Table 8.19 per face: (major axis, its sign, (sc axis, sign), (tc axis, sign)); axes x=0, y=1, z=2.
TABLE = (
    (0, +1, (2, -1), (1, -1)),
    (0, -1, (2, +1), (1, -1)),
    (1, +1, (0, +1), (2, +1)),
    (1, -1, (0, +1), (2, -1)),
    (2, +1, (0, +1), (1, -1)),
    (2, -1, (0, -1), (1, -1)),
)

_MAJOR = np.array([row[0] for row in TABLE])
_SC_AXIS = np.array([row[2][0] for row in TABLE])
_SC_SIGN = np.array([row[2][1] for row in TABLE], dtype=np.float64)
_TC_AXIS = np.array([row[3][0] for row in TABLE])
_TC_SIGN = np.array([row[3][1] for row in TABLE], dtype=np.float64)

#: The procedural environments :func:`bake` knows.
PROCEDURAL = ("checker", "sky")

#: Cells along each side of a face for the "checker" environment, and its two linear colours.
CHECKER_CELLS = 8
CHECKER_COLOURS = ((0.9, 0.9, 0.9), (0.05, 0.05, 0.05))


# --- optics ---------------------------------------------------------------------------------------

def _vectors(name: str, values: np.ndarray) -> np.ndarray:
    """``values`` as (N, 3) float64, or EnvMapError naming ``name``."""
    array = np.asarray(values, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 3:
        raise EnvMapError(f"{name}: expected an (N, 3) array, got shape {array.shape}")
    if not np.isfinite(array).all():
        raise EnvMapError(f"{name}: expected finite values, got NaN or infinity")
    return array


def check_ior(name: str, value: float | np.ndarray) -> np.ndarray:
    """``value`` (a scalar or (N,)) as float64 when every entry is finite and > 0; else EnvMapError
    naming ``name`` (an index of refraction or a ratio of two)."""
    array = np.asarray(value, dtype=np.float64)
    bad = ~(np.isfinite(array) & (array > 0))
    if bad.any():
        first = array[bad].flat[0] if array.ndim else array
        raise EnvMapError(f"{name}: expected an index of refraction > 0 (finite); got {float(first)!r}")
    return array


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of two (N, 3) arrays: (N,)."""
    return np.einsum("ij,ij->i", a, b)


def reflect(incident: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """GLSL's reflect(I, N) = I - 2 dot(N, I) N per row.

    incident, normal : (N, 3) float; N should be unit length (GLSL does not normalise it either).
    Returns (N, 3) float64.
    """
    i = _vectors("incident", incident)
    n = _vectors("normal", normal)
    return i - 2.0 * _dot(n, i)[:, None] * n


def refract(incident: np.ndarray, normal: np.ndarray, eta: float | np.ndarray) -> np.ndarray:
    """GLSL's refract(I, N, eta) per row: the transmitted direction, or (0, 0, 0) under total
    internal reflection (k < 0).

    incident, normal : (N, 3) float, unit length (as GLSL expects; I points towards the surface).
    eta : float or (N,) float, n1 / n2 (the ratio of indices, incident side over far side), > 0.
    Returns (N, 3) float64.
    """
    i = _vectors("incident", incident)
    n = _vectors("normal", normal)
    eta = check_ior("eta", eta)
    if eta.ndim > 1 or (eta.ndim == 1 and len(eta) != len(i)):
        raise EnvMapError(f"eta: expected one ratio or one per ray ({len(i)}); got shape {eta.shape}")
    eta = np.broadcast_to(eta, (len(i),))
    cos = _dot(n, i)
    k = 1.0 - eta * eta * (1.0 - cos * cos)
    out = eta[:, None] * i - (eta * cos + np.sqrt(np.maximum(k, 0.0)))[:, None] * n
    out[k < 0.0] = 0.0
    return out


def _cosines(incident: np.ndarray, normal: np.ndarray, n1: float, n2: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(cos_i, cos_t, tir) per row: the cosines of the incidence and transmission angles (N,) and
    whether the ray is totally internally reflected (N,) bool (cos_t is 0 there)."""
    i = _vectors("incident", incident)
    n = _vectors("normal", normal)
    check_ior("n1", n1)
    check_ior("n2", n2)
    cos_i = np.clip(-_dot(n, i), 0.0, 1.0)
    sin2_t = (n1 / n2) ** 2 * (1.0 - cos_i * cos_i)
    tir = sin2_t > 1.0
    cos_t = np.sqrt(np.maximum(1.0 - sin2_t, 0.0))
    return cos_i, cos_t, tir


def fresnel_exact(incident: np.ndarray, normal: np.ndarray, n1: float, n2: float) -> np.ndarray:
    """The exact reflectance of unpolarised light at a dielectric boundary, (Rs + Rp) / 2, with

        Rs = ((n1 cos_i - n2 cos_t) / (n1 cos_i + n2 cos_t))^2
        Rp = ((n1 cos_t - n2 cos_i) / (n1 cos_t + n2 cos_i))^2

    and 1 under total internal reflection.

    incident, normal : (N, 3) float, unit length, I pointing towards the surface (cos_i = -N.I).
    n1, n2 : the indices of refraction on the incident and far sides, finite and > 0.
    Returns (N,) float64 in [0, 1].
    """
    cos_i, cos_t, tir = _cosines(incident, normal, n1, n2)
    with np.errstate(invalid="ignore", divide="ignore"):
        rs = ((n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t)) ** 2
        rp = ((n1 * cos_t - n2 * cos_i) / (n1 * cos_t + n2 * cos_i)) ** 2
    return np.where(tir, 1.0, 0.5 * (rs + rp))


def fresnel_schlick(incident: np.ndarray, normal: np.ndarray, n1: float, n2: float) -> np.ndarray:
    """Schlick's approximation R0 + (1 - R0)(1 - cos)^5, R0 = ((n1 - n2) / (n1 + n2))^2.

    cos is cos_i when n1 <= n2 and cos_t when n1 > n2 (the larger angle, as Schlick's derivation
    needs); 1 under total internal reflection. Shapes as :func:`fresnel_exact`: (N,) float64.
    """
    cos_i, cos_t, tir = _cosines(incident, normal, n1, n2)
    r0 = ((n1 - n2) / (n1 + n2)) ** 2
    cos = cos_i if n1 <= n2 else cos_t
    return np.where(tir, 1.0, r0 + (1.0 - r0) * (1.0 - cos) ** 5)


# --- face selection -------------------------------------------------------------------------------

def select_face(directions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """GL's cube face and face coordinates for each direction (table 8.19, the tie rule above).

    directions : (N, 3) float, finite and non-zero (any length).
    Returns (face, s, t): (N,) intp index into :data:`FACES`, (N,) float64 s and t in [0, 1].
    """
    d = _vectors("directions", directions)
    a = np.abs(d)
    if (a.max(axis=1) == 0.0).any():
        raise EnvMapError("directions: expected non-zero vectors, got (0, 0, 0)")
    axis = np.where((a[:, 2] >= a[:, 0]) & (a[:, 2] >= a[:, 1]), 2, np.where(a[:, 1] >= a[:, 0], 1, 0))
    rows = np.arange(len(d))
    major = d[rows, axis]
    face = 2 * axis + (major < 0.0)
    ma = np.abs(major)
    sc = _SC_SIGN[face] * d[rows, _SC_AXIS[face]]
    tc = _TC_SIGN[face] * d[rows, _TC_AXIS[face]]
    return face.astype(np.intp), 0.5 * (sc / ma + 1.0), 0.5 * (tc / ma + 1.0)


def texel_directions(face: int, size: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """The direction (M, 3) float64 through the centre of texel (i, j) of ``face`` for faces of
    ``size`` texels, |major axis| = 1; i, j (M,) int may lie one past an edge (-1 or size)."""
    sc = 2.0 * (np.asarray(i) + 0.5) / size - 1.0
    tc = 2.0 * (np.asarray(j) + 0.5) / size - 1.0
    major, sign, (sc_axis, sc_sign), (tc_axis, tc_sign) = TABLE[face]
    d = np.zeros((len(sc), 3))
    d[:, major] = sign
    d[:, sc_axis] = sc * sc_sign
    d[:, tc_axis] = tc * tc_sign
    return d


def _seamless_border(faces: np.ndarray) -> np.ndarray:
    """Faces with a one-texel border read across the edges: (6, S+2, S+2, 3) float64.

    padded[f, j + 1, i + 1] is what seamless filtering reads for index (i, j) of face f, i and j
    in [-1, S]: the face's own texel inside, the neighbouring face's texel across an edge (the
    texel whose centre a point just past the edge projects into), the average of the three texels
    at a corner.
    """
    size = faces.shape[1]
    padded = np.zeros((6, size + 2, size + 2, 3))
    padded[:, 1:-1, 1:-1] = faces
    k = np.arange(size)
    edge_i = np.concatenate([np.full(size, -1), np.full(size, size), k, k])
    edge_j = np.concatenate([k, k, np.full(size, -1), np.full(size, size)])
    for f in range(6):
        # A texel centre one past the edge lies at |coordinate| = 1 + 1/S: outside the face, so
        # its own axis is the major one and it projects into the neighbour's edge row (never a tie).
        other, s, t = select_face(texel_directions(f, size, edge_i, edge_j))
        oi = np.minimum((s * size).astype(np.intp), size - 1)
        oj = np.minimum((t * size).astype(np.intp), size - 1)
        padded[f, edge_j + 1, edge_i + 1] = faces[other, oj, oi]
        for ci, cj in ((-1, -1), (size, -1), (-1, size), (size, size)):
            inside_i, inside_j = min(max(ci, 0), size - 1), min(max(cj, 0), size - 1)
            padded[f, cj + 1, ci + 1] = (padded[f, inside_j + 1, inside_i + 1]
                                         + padded[f, inside_j + 1, ci + 1]
                                         + padded[f, cj + 1, inside_i + 1]) / 3.0
    return padded


# --- the cube map ---------------------------------------------------------------------------------

def check_faces(faces: np.ndarray, source: str = "faces") -> np.ndarray:
    """``faces`` as (6, S, S, 3) float64 finite, or EnvMapError naming ``source`` and what was expected."""
    array = np.asarray(faces, dtype=np.float64)
    if array.ndim != 4 or array.shape[0] != 6 or array.shape[3] != 3:
        raise EnvMapError(f"{source}: expected a (6, S, S, 3) array of faces +x, -x, +y, -y, +z, -z; "
                          f"got shape {array.shape}")
    if array.shape[1] != array.shape[2] or array.shape[1] < 1:
        raise EnvMapError(f"{source}: expected square faces (S x S texels, S >= 1); got "
                          f"{array.shape[2]} x {array.shape[1]}")
    if not np.isfinite(array).all():
        raise EnvMapError(f"{source}: expected finite texel values, got NaN or infinity")
    return array


class CubeMap:
    """A cube map of linear RGB faces that samples as GL's texture(samplerCube, d).rgb does with
    GL_LINEAR filtering, no mipmaps, CLAMP_TO_EDGE (or seamless filtering).

    faces : (6, S, S, 3) float64 linear RGB in GL order +x, -x, +y, -y, +z, -z; faces[f, j, i]
    is texel column i (along s), row j (along t).
    """

    def __init__(self, faces: np.ndarray) -> None:
        self.faces = check_faces(faces).copy()
        self.faces.setflags(write=False)
        self.size = self.faces.shape[1]
        # Both variants are a plain bilinear lookup into faces with a one-texel border: clamping
        # repeats the edge texel, seamless filtering reads the neighbour (built once, here).
        self._clamped = np.pad(self.faces, ((0, 0), (1, 1), (1, 1), (0, 0)), mode="edge")
        self._seamless = _seamless_border(self.faces)

    def sample(self, directions: np.ndarray, seamless: bool = False, *, contrast: bool = False):
        """What GL's texture(cube, d).rgb returns for each direction.

        directions : (N, 3) float, finite and non-zero.
        seamless : whether GL_TEXTURE_CUBE_MAP_SEAMLESS is enabled (always so in OpenGL ES 3).
        Returns (N, 3) float64 linear RGB; with ``contrast`` also (N,) float64: the largest range
        of one channel over the 2 x 2 texels filtered, which bounds the change of the sample per
        texel the direction moves (what float32 rounding of the direction can move it by).
        """
        face, s, t = select_face(directions)
        padded = self._seamless if seamless else self._clamped
        x = s * self.size - 0.5
        y = t * self.size - 0.5
        i0 = np.floor(x)
        j0 = np.floor(y)
        a = (x - i0)[:, None]
        b = (y - j0)[:, None]
        # s, t in [0, 1] put i0, j0 in [-1, S - 1]: with the border, +1 indexes padded directly.
        i0 = i0.astype(np.intp) + 1
        j0 = j0.astype(np.intp) + 1
        c00, c01 = padded[face, j0, i0], padded[face, j0, i0 + 1]
        c10, c11 = padded[face, j0 + 1, i0], padded[face, j0 + 1, i0 + 1]
        low = c00 * (1.0 - a) + c01 * a
        high = c10 * (1.0 - a) + c11 * a
        out = low * (1.0 - b) + high * b
        if not contrast:
            return out
        corners = np.stack([c00, c01, c10, c11])
        return out, (corners.max(axis=0) - corners.min(axis=0)).max(axis=1)


# --- environments: procedural, equirectangular, face images -----------------------------------------

def face_directions(size: int) -> np.ndarray:
    """Unit directions through every texel centre: (6, S, S, 3) float64, indexed [face, j, i]."""
    j, i = np.meshgrid(np.arange(size), np.arange(size), indexing="ij")
    out = np.stack([texel_directions(f, size, i.ravel(), j.ravel()) for f in range(6)])
    out /= np.linalg.norm(out, axis=2, keepdims=True)
    return out.reshape(6, size, size, 3)


def _sky(d: np.ndarray) -> np.ndarray:
    """The "sky" environment along unit directions (..., 3): a gradient by height and a sun disc."""
    horizon = np.array([0.85, 0.80, 0.70])
    zenith = np.array([0.15, 0.35, 0.80])
    ground = np.array([0.20, 0.17, 0.14])
    y = d[..., 1:2]
    up = np.sqrt(np.clip(y, 0.0, 1.0))  # a sky brightest at the horizon, smooth in y
    colour = np.where(y >= 0.0, horizon + (zenith - horizon) * up, horizon + (ground - horizon) * np.sqrt(np.clip(-y, 0.0, 1.0)))
    sun = np.array([0.3, 0.6, -0.742])
    sun /= np.linalg.norm(sun)
    disc = (d @ sun) >= np.cos(np.radians(4.0))  # a disc of 4 degrees' radius
    return np.where(disc[..., None], np.array([4.0, 3.8, 3.2]), colour)


def bake(name: str, size: int) -> np.ndarray:
    """A procedural environment baked into cube faces, each texel the environment at its centre.

    name : "checker" (CHECKER_CELLS x CHECKER_CELLS cells per face in CHECKER_COLOURS) or "sky"
    (a gradient by direction y, a sun disc).  size : S texels per face side, >= 1.
    Returns (6, S, S, 3) float64 linear RGB.
    """
    if name not in PROCEDURAL:
        raise EnvMapError(f"environment: expected one of {', '.join(PROCEDURAL)}; got {name!r}")
    if not isinstance(size, (int, np.integer)) or isinstance(size, bool) or size < 1:
        raise EnvMapError(f"size: expected a whole number of texels >= 1; got {size!r}")
    if name == "sky":
        return _sky(face_directions(size))
    cells = np.arange(size) * CHECKER_CELLS // size
    odd = (cells[:, None] + cells[None, :]) % 2
    colours = np.array(CHECKER_COLOURS)
    return np.broadcast_to(colours[odd], (6, size, size, 3)).copy()


def _read_rgba(path: str | Path, what: str, field: str | None = None) -> np.ndarray:
    """An image file as (H, W, 4) uint8 in file row order (top row first), or EnvMapError naming
    the file (after ``field``, the scene field that gave it, when known)."""
    from ..model.images import ImageProblem, opened_image

    path = Path(path)
    where = f"{field}: {path}" if field else str(path)
    if not path.is_file():
        raise EnvMapError(f"{where}: {what} not found" if not path.exists() else f"{where}: {what} is not a file")
    try:
        with opened_image(path) as image:
            return np.asarray(image.convert("RGBA"), dtype=np.uint8)
    except ImageProblem as problem:
        raise EnvMapError(f"{where}: {problem.describe(what)}") from None


def equirect_to_faces(texture: Texture, size: int, where: str | None = None) -> np.ndarray:
    """Cube faces (6, S, S, 3) float64 sampled from an equirectangular (2:1) texture.

    Each texel takes the map's bilinear sample (repeating in longitude, clamped in latitude) at its
    centre's direction d (unit): u = 1/2 + atan2(dx, -dz) / 2 pi (the image's centre column looks
    along -z, +x a quarter to its right), v = 1/2 + asin(dy) / pi (v = 0 the bottom row, straight down).
    ``where``: the scene field that gave the image, for messages.
    """
    h, w = texture.pixels.shape[:2]
    if w != 2 * h:
        name = ": ".join(part for part in (where, texture.source) if part) or "equirect"
        raise EnvMapError(f"{name}: expected an equirectangular image twice as "
                          f"wide as it is high (2:1); got {w} x {h}")
    if not isinstance(size, (int, np.integer)) or isinstance(size, bool) or size < 1:
        raise EnvMapError(f"size: expected a whole number of texels >= 1; got {size!r}")
    d = face_directions(size).reshape(-1, 3)
    u = 0.5 + np.arctan2(d[:, 0], -d[:, 2]) / (2.0 * np.pi)
    v = 0.5 + np.arcsin(np.clip(d[:, 1], -1.0, 1.0)) / np.pi
    wrapped = Texture(texture.pixels, "repeat", "clamp", texture.source)
    return sample_texture(wrapped, np.stack([u, v], 1)).reshape(6, size, size, 3)


def load_equirect(path: str | Path, size: int) -> CubeMap:
    """A cube map of ``size`` texels a side sampled from an equirectangular (2:1) image file."""
    pixels = _read_rgba(path, "equirectangular image")
    return CubeMap(equirect_to_faces(Texture(pixels, "repeat", "clamp", str(path)), size))


def load_faces(paths: Mapping[str, str | Path] | Sequence[str | Path], where: str = "faces") -> CubeMap:
    """A cube map from six face images: a mapping face name (:data:`FACES`) -> path, or six paths
    in GL order. Each is sRGB-decoded; a face image's top row is t = 0.

    ``where`` names the faces in messages: "faces" (the default) or a scene field such as
    "environment.cube", whose face k a message then names as ``environment.cube[k]``."""
    if isinstance(paths, Mapping):
        unknown = [name for name in paths if name not in FACES]
        if unknown:
            raise EnvMapError(f"{where}: unknown face {unknown[0]!r}; expected the faces {', '.join(FACES)}")
        missing = [name for name in FACES if name not in paths]
        if missing:
            raise EnvMapError(f"{where}: missing face {missing[0]}; expected the six faces {', '.join(FACES)}")
        ordered = [paths[name] for name in FACES]
    else:
        ordered = list(paths)
        if len(ordered) != 6:
            raise EnvMapError(f"{where}: expected six face images ({', '.join(FACES)}); got {len(ordered)}")
    field = None if where == "faces" else where
    linear = []
    for k, (name, path) in enumerate(zip(FACES, ordered)):
        # decode() gives GL's 2D row order (bottom row first); a cube face's t runs down the image.
        pixels = _read_rgba(path, f"cube face {name}", field and f"{field}[{k}]")
        linear.append(decode(Texture(pixels, source=str(path)))[::-1])
    sizes = {face.shape[:2] for face in linear}
    if len(sizes) != 1:
        listing = ", ".join(f"{name} {f.shape[1]} x {f.shape[0]}" for name, f in zip(FACES, linear))
        raise EnvMapError(f"{where}: expected six faces of one size; got {listing}")
    h, w = linear[0].shape[:2]
    if h != w:
        raise EnvMapError(f"{where}: expected square face images; got {w} x {h} ({ordered[0]})")
    return CubeMap(np.stack(linear))


# --- a scene's environment ---------------------------------------------------------------------------

_CUBE_MAPS: "dict[tuple, CubeMap]" = {}
#: Environments kept built (a suite renders a few environments many times).
_KEEP = 4


def _stamp(path: Path) -> tuple:
    """What says a file changed: its size, modification and change times and inode (an editor
    that saves by renaming a new file over the old gives a new inode); 0s when it vanished."""
    try:
        st = Path(path).stat()
        return (st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino)
    except OSError:
        return (0, 0, 0, 0)


def cube_map(environment: "Environment") -> CubeMap:
    """The cube map of a scene's ``[environment]`` (:class:`phongpack.model.scene.Environment`),
    built on first use and kept while its files are unchanged. The renderer uploads exactly these
    faces and the oracle samples them, so the two halves see one environment.

    Procedural: :func:`bake` at ``environment.size`` (default 256). Cube: :func:`load_faces`
    (``size``, when given, must equal the images' own). Equirect: :func:`equirect_to_faces` at
    ``size`` (default a quarter of the image's width). An EnvMapError names the scene field
    (``environment.cube[3]: ...``) and, where ``environment.source`` is known, the scene file.
    """
    paths = environment.value if environment.kind == "cube" else (
        (environment.value,) if environment.kind == "equirect" else ())
    from dataclasses import replace

    key = (replace(environment, background=False), tuple(_stamp(p) for p in paths))
    cube = _CUBE_MAPS.get(key)
    if cube is not None:
        return cube
    try:
        cube = _build(environment)
    except EnvMapError as exc:
        if environment.source is None:
            raise
        # Read after the scene loaded: name its file as the scene's own checks do.
        raise EnvMapError(f"{environment.source}: {exc}") from None
    if len(_CUBE_MAPS) >= _KEEP:
        _CUBE_MAPS.pop(next(iter(_CUBE_MAPS)))
    _CUBE_MAPS[key] = cube
    return cube


def _build(environment: "Environment") -> CubeMap:
    """The cube map of ``environment``, built from its files or procedure (see :func:`cube_map`)."""
    from ..model.scene import DEFAULT_ENVIRONMENT_SIZE

    if environment.kind == "procedural":
        cube = CubeMap(bake(str(environment.value), environment.size or DEFAULT_ENVIRONMENT_SIZE))
    elif environment.kind == "cube":
        # The scene's field names each file: the messages say which of the six keys to fix.
        cube = load_faces(list(environment.value), where="environment.cube")
        if environment.size is not None and environment.size != cube.size:
            raise EnvMapError(f"environment.size: expected the cube face images' own size {cube.size} "
                              f"(or no size); got {environment.size}")
    elif environment.kind == "equirect":
        pixels = _read_rgba(environment.value, "equirectangular image", "environment.equirect")
        size = environment.size or max(1, pixels.shape[1] // 4)
        cube = CubeMap(equirect_to_faces(Texture(pixels, "repeat", "clamp", str(environment.value)), size,
                                         "environment.equirect"))
    else:
        raise EnvMapError(f"environment: unknown kind {environment.kind!r}; expected procedural, cube or equirect")
    return cube


# --- the environment variants (the float64 twin of glsl/chunks/environment.glsl) -----------------

def fresnel_cosines(cos_i: np.ndarray, cos_t: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """pp_fresnel: (Rs + Rp) / 2 from the cosines of incidence and transmission (N,) and
    eta = n1 / n2 (N,), each denominator floored at EPS. Returns (N,) float64."""
    from .oracle import EPS

    rs = (eta * cos_i - cos_t) / np.maximum(eta * cos_i + cos_t, EPS)
    rp = (eta * cos_t - cos_i) / np.maximum(eta * cos_t + cos_i, EPS)
    return 0.5 * (rs * rs + rp * rp)


#: One environment lookup of a variant, for the check's allowance: the directions sampled
#: (N, 3) and, per row, the lookup's share of the colour times its texel contrast (N,).
Lookup = tuple[np.ndarray, np.ndarray]


def mirror_colour(cube: CubeMap, n: np.ndarray, v: np.ndarray, seamless: bool = True
                  ) -> tuple[np.ndarray, list[Lookup]]:
    """pp_mirror: E(reflect(-v, n)). n (N, 3) unit normals on the viewer's side, v (N, 3) unit
    view vectors. Returns the (N, 3) float64 colour and its one lookup."""
    r = reflect(-v, n)
    colour, contrast = cube.sample(r, seamless, contrast=True)
    return colour, [(r, contrast)]


def glass_colour(cube: CubeMap, n: np.ndarray, v: np.ndarray, front: np.ndarray, ior: float,
                 seamless: bool = True, reflected: "tuple[np.ndarray, np.ndarray, np.ndarray] | None" = None
                 ) -> tuple[np.ndarray, list[Lookup]]:
    """pp_glass: (1 - F) E(t) + F E(r), or E(r) under total internal reflection.

    n : (N, 3) unit normals as interpolated (turned to the viewer here: -n where not ``front``).
    v : (N, 3) unit view vectors.  front : (N,) bool, the fragment's gl_FrontFacing (a front face
    is entered from air, eta = 1 / ior; a back face is left, eta = ior).  ior : the index, > 0.
    reflected : (r, E(r), contrast) when already looked up (:func:`reflected_ray`): the reflected
    ray holds no index, so dispersion's channels share it, as pp_dispersion does.
    Returns the (N, 3) float64 colour and its two lookups (reflected, refracted).
    """
    ior = float(check_ior("ior", ior))
    nf = np.where(front[:, None], n, -n)
    eta = np.where(front, 1.0 / ior, ior)
    r, out, r_contrast = reflected if reflected is not None else reflected_ray(cube, n, v, front, seamless)
    out = out.copy()
    t = refract(-v, nf, eta)
    tir = ~t.any(axis=1)
    fresnel = np.ones(len(out))
    t_contrast = np.zeros(len(out))
    t_seen = r.copy()  # under total internal reflection nothing is refracted: r stands in
    through = np.flatnonzero(~tir)
    if len(through):
        nt, vt, tt = nf[through], v[through], t[through]
        fresnel[through] = fresnel_cosines(np.maximum(np.einsum("ij,ij->i", nt, vt), 0.0),
                                           np.maximum(-np.einsum("ij,ij->i", nt, tt), 0.0), eta[through])
        refracted, t_contrast[through] = cube.sample(tt, seamless, contrast=True)
        f = fresnel[through][:, None]
        out[through] = refracted * (1.0 - f) + out[through] * f
        t_seen[through] = tt
    return out, [(r, fresnel * r_contrast), (t_seen, (1.0 - fresnel) * t_contrast)]


def reflected_ray(cube: CubeMap, n: np.ndarray, v: np.ndarray, front: np.ndarray, seamless: bool = True
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Glass's reflected ray r = reflect(-v, n_f) (N, 3), E(r) (N, 3) and its texel contrast (N,)."""
    r = reflect(-v, np.where(front[:, None], n, -n))
    colour, contrast = cube.sample(r, seamless, contrast=True)
    return r, colour, contrast


def environment_colour(shading: str, cube: CubeMap, n: np.ndarray, v: np.ndarray, front: np.ndarray,
                       ior: np.ndarray, seamless: bool = True) -> tuple[np.ndarray, list[Lookup]]:
    """What an environment variant (mirror, glass, dispersion) shows: the (N, 3) float64 colour
    and its lookups (a fixed number per variant).

    n, v : (N, 3) the safe-normalised interpolated normal and view vector; front : (N,) bool;
    ior : (3,) the material's index per channel (glass uses green's).
    """
    if shading == "mirror":
        return mirror_colour(cube, np.where(front[:, None], n, -n), v, seamless)
    if shading == "glass":
        return glass_colour(cube, n, v, front, float(ior[1]), seamless)
    if shading == "dispersion":
        reflected = reflected_ray(cube, n, v, front, seamless)  # one lookup for the three channels
        channels = [glass_colour(cube, n, v, front, float(ior[c]), seamless, reflected) for c in range(3)]
        colour = np.stack([channels[c][0][:, c] for c in range(3)], axis=1)
        return colour, [lookup for _, lookups in channels for lookup in lookups]
    raise EnvMapError(f"shading: expected mirror, glass or dispersion; got {shading!r}")


#: How far (radians) the GPU's lookup direction may lie from the oracle's wherever the pixel is,
#: by what computes it: float32 rounding of GLSL's reflect (measured to 1.7e-7, with the normal
#: and view vector's own rounding) and refract (measured to 3.5e-6 by tests/test_environment.py's
#: probe). A refracted ray's rounding shows: on the CesiumMilkTruck at 768 px a region of glass
#: is off by 5e-4 in one channel, 2.3e-6 rad at S = 256, which a shift would explain only at
#: 1.4e-3 px.
ANGLE_RAD = {"reflect": 1e-6, "refract": 5e-6}
