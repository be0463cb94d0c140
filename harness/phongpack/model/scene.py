"""Scene files: loading TOML or JSON and validating every field (keys: docs/harness.md).

A scene is camera, material, lights, model and render settings. Any of camera, material and
lights may be left out; the renderer then frames the model, takes the model file's material
(OBJ/MTL) or a grey default, and uses a three-light rig (see :mod:`phongpack.model.camera`).

Every rejected value raises :class:`~phongpack.errors.SceneError` whose message starts with
the field's path, e.g. ``lights[2].attenuation: expected 3 numbers >= 0, not all zero; got [-1, 0, 0]``.
"""

from __future__ import annotations

import difflib
import json
import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..choices import ENCODINGS, NORMALS as NORMAL_SOURCES, TONE_MAPS, UP_AXES
from ..errors import SceneError, opt
from .textures import Texture
from .values import ValueObject

# Largest framebuffer side accepted before the GL limit is known; the renderer checks GL's own.
MAX_SIZE = 16384


@dataclass(frozen=True, eq=False)
class Camera(ValueObject):
    """Pinhole camera: look-at(eye, target, up) and an OpenGL perspective projection."""

    eye: np.ndarray  # (3,) float64, world space
    target: np.ndarray  # (3,) float64
    up: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))  # (3,) float64
    fov_y: float = 45.0  # vertical field of view, degrees
    near: float = 0.01
    far: float = 100.0


@dataclass(frozen=True, eq=False)
class Material(ValueObject):
    """The lecture's m_amb, m_diff, m_spec, m_shi and m_emi."""

    ambient: np.ndarray = field(default_factory=lambda: np.full(3, 0.1))  # (3,) m_amb
    diffuse: np.ndarray = field(default_factory=lambda: np.full(3, 0.7))  # (3,) m_diff
    specular: np.ndarray = field(default_factory=lambda: np.full(3, 0.5))  # (3,) m_spec
    shininess: float = 32.0  # m_shi
    emission: np.ndarray = field(default_factory=lambda: np.zeros(3))  # (3,) m_emi
    # Colour maps from the model file (docs/equation.md, colour material); None: no map.
    diffuse_map: Texture | None = None  # multiplies m_amb and m_diff
    specular_map: Texture | None = None  # multiplies m_spec
    emission_map: Texture | None = None  # multiplies m_emi
    name: str = ""  # the file's name for it, for messages
    # Optics (the environment variants, docs/equation.md): the index of refraction per channel
    # (red, green, blue; glass uses green's) and the share of mirror reflection mixed into the
    # per-fragment lighting.
    ior: np.ndarray = field(default_factory=lambda: DEFAULT_IOR.copy())  # (3,) eta_r, eta_g, eta_b
    reflectivity: float = 0.0  # 0: the lighting alone; 1: the mirror alone


#: The index of refraction a material has when nothing sets it: crown glass in green (1.5), with
#: a dispersion about six times a real glass's so that the colour split is plainly visible.
DEFAULT_IOR = np.array([1.47, 1.50, 1.53])

#: The material keys a scene's [material] table may give (each overrides only itself).
MATERIAL_KEYS = ("ambient", "diffuse", "specular", "shininess", "emission", "ior", "reflectivity")

#: Procedural environments built in (no image files needed).
PROCEDURAL_ENVIRONMENTS = ("checker", "sky")
#: Texels per cube face side of a procedural environment when [environment] size is not given.
DEFAULT_ENVIRONMENT_SIZE = 256
#: The largest cube face side accepted.
MAX_ENVIRONMENT_SIZE = 4096


@dataclass(frozen=True)
class Environment:
    """What surrounds the scene, for the mirror, glass and dispersion variants and reflectivity.

    kind : "procedural" (``value`` is "checker" or "sky"), "cube" (``value`` is six image paths in
    GL's face order +x, -x, +y, -y, +z, -z) or "equirect" (``value`` is one 2:1 image path).
    size : texels per cube face side; None: DEFAULT_ENVIRONMENT_SIZE for procedural, the face
    images' own size for cube, a quarter of the image's width for equirect.
    background : whether the environment is also drawn behind the model, along each pixel's
    camera ray (else the [render] background colour is).
    """

    kind: str = "procedural"
    value: "str | tuple[Path, ...] | Path" = "checker"
    size: int | None = None
    background: bool = False  # drawn behind the model too (alpha stays 0 there)
    # The scene file that gave it, for messages when its images are decoded (no part of its
    # identity: two scenes naming the same files share one built cube map).
    source: Path | None = field(default=None, compare=False)

    @property
    def label(self) -> str:
        """"checker", "cube px.png ..." or "equirect hall.png": what a report names."""
        if self.kind == "procedural":
            return str(self.value)
        if self.kind == "cube":
            return "cube " + ", ".join(Path(p).name for p in self.value)
        return f"equirect {Path(self.value).name}"


#: The environment used where a scene gives none.
DEFAULT_ENVIRONMENT = Environment()


#: The light types of [[lights]] type; their codes in u_light_type are LIGHT_TYPE_CODES.
LIGHT_TYPES = ("point", "directional", "spot")
#: Twin of PP_POINT_LIGHT, PP_DIRECTIONAL_LIGHT and PP_SPOT_LIGHT in glsl/chunks/lighting.glsl.
LIGHT_TYPE_CODES = {"point": 0, "directional": 1, "spot": 2}
#: GL's bound on GL_SPOT_EXPONENT and GL_SHININESS (glLightf and glMaterialf refuse more).
GL_EXPONENT_MAX = 128.0


@dataclass(frozen=True, eq=False)
class Light(ValueObject):
    """One light: s_pos, s_amb, s_diff, s_spec and (s_c, s_l, s_q), of a ``type``.

    ``"point"`` shines from ``position`` in every direction; ``"directional"`` travels along
    ``direction`` from infinitely far (GL's position with w = 0 is -direction; no position,
    no attenuation); ``"spot"`` shines from ``position`` within a cone around ``direction``:
    GL's hard cone (``spot_cutoff`` degrees, 180 for no cone, and ``spot_exponent``) or the
    smooth cone of three.js and LearnOpenGL (``spot_inner`` < ``spot_outer`` degrees, a
    smoothstep between them).
    """

    position: np.ndarray | None = None  # (3,) world space; a point or spot light needs one
    ambient: np.ndarray = field(default_factory=lambda: np.full(3, 0.05))
    diffuse: np.ndarray = field(default_factory=lambda: np.ones(3))
    specular: np.ndarray = field(default_factory=lambda: np.ones(3))
    attenuation: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    type: str = "point"
    direction: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -1.0]))  # (3,) the way light travels
    spot_cutoff: float = 180.0  # degrees, GL_SPOT_CUTOFF: 0 to 90, or 180 (no cone)
    spot_exponent: float = 0.0  # GL_SPOT_EXPONENT, 0 to 128
    spot_inner: float | None = None  # degrees: full light inside (smooth cone)
    spot_outer: float | None = None  # degrees: no light outside (smooth cone)

    def __post_init__(self) -> None:
        # A point or spot light made in Python without a position would sit at the origin unseen:
        # refuse it as a scene file's is refused; a directional light has none (zeros, unread).
        if self.position is None:
            if self.type in ("point", "spot"):
                raise SceneError(f"Light: position required for a {self.type} light (3 finite numbers, world space)")
            object.__setattr__(self, "position", np.zeros(3))

    @property
    def kind(self) -> str:
        """The type the shaders draw: a spot whose hard cone is 180 degrees is a point light (GL's
        own rule: GL_SPOT_CUTOFF 180 turns the spot off)."""
        if self.type == "spot" and self.spot_outer is None and self.spot_cutoff == 180.0:
            return "point"
        return self.type

    @property
    def axis(self) -> np.ndarray:
        """(3,) float64: ``direction`` made unit length (what u_light_direction holds); zeros for
        a direction of no length, which only a point light may have (it never reads it)."""
        d = np.asarray(self.direction, dtype=np.float64)
        length = float(np.linalg.norm(d))
        return d / length if length > 0.0 else np.zeros(3)

    @property
    def cone(self) -> np.ndarray:
        """(3,) float64 (cos outer, cos inner, exponent), what u_light_spot holds: for GL's hard
        cone (cos cutoff, cos cutoff, exponent), for the smooth cone (cos outer, cos inner, 0).
        Zeros for a light that is not a spot."""
        if self.kind != "spot":
            return np.zeros(3)
        if self.spot_outer is not None:
            inner = self.spot_inner if self.spot_inner is not None else 0.0
            return np.array([math.cos(math.radians(self.spot_outer)), math.cos(math.radians(inner)), 0.0])
        c = math.cos(math.radians(self.spot_cutoff))
        return np.array([c, c, float(self.spot_exponent)])


#: [lighting] model values: the pack's own equation, or OpenGL 1.x's glLight equation.
LIGHTING_MODELS = ("seed", "fixed-function")
#: GL_LIGHT_MODEL_AMBIENT's default (GL's own).
GL_MODEL_AMBIENT = (0.2, 0.2, 0.2)


@dataclass(frozen=True, eq=False)
class Lighting(ValueObject):
    """The [lighting] table: which equation lights the scene (docs/equation.md).

    model : "seed" (the pack's equation) or "fixed-function" (OpenGL 1.x's).
    ambient : (3,) GL_LIGHT_MODEL_AMBIENT, the global ambient (fixed-function only).
    local_viewer : GL_LIGHT_MODEL_LOCAL_VIEWER: highlights seen from the eye (True) or along the
        view axis from infinitely far (False, GL's default; fixed-function only; the seed model
        always has a local viewer).
    two_sided : GL_LIGHT_MODEL_TWO_SIDE: back faces lit with the flipped normal and the back
        material (both models).
    """

    model: str = "seed"
    ambient: np.ndarray = field(default_factory=lambda: np.array(GL_MODEL_AMBIENT))
    local_viewer: bool = False
    two_sided: bool = False

    @property
    def fixed_function(self) -> bool:
        """True for the fixed-function model."""
        return self.model == "fixed-function"


#: The lighting used where a scene gives no [lighting] table.
DEFAULT_LIGHTING = Lighting()

#: The largest value the output stage passes on: the lit colour times the exposure is clamped
#: to [0, OUTPUT_MAX] first (half float's largest), so the tone maps' products cannot overflow
#: float32; keep equal to PP_OUTPUT_MAX of glsl/chunks/output.glsl (a test holds them).
OUTPUT_MAX = 65504.0
#: float32's smallest normal number: the least exposure u_exposure holds as it is.
FLOAT32_TINY = 1.1754943508222875e-38


@dataclass(frozen=True, eq=False)
class Output(ValueObject):
    """The [output] table: what an app does to the lit colour before it writes it
    (docs/equation.md, "The output stage").

    exposure : the lit colour's factor, > 0 (1: unchanged).
    tone_map : "none", "reinhard" (x / (1 + x)) or "aces" (Narkowicz's fit of the ACES curve).
    encoding : "linear" (written as it is) or "srgb" (the sRGB transfer function, for an app
        writing to an 8-bit framebuffer that is not sRGB).
    """

    exposure: float = 1.0
    tone_map: str = "none"
    encoding: str = "linear"

    @property
    def identity(self) -> bool:
        """True where the stage changes nothing (exposure 1, no tone map, linear): the programs
        are then drawn without it (PP_OUTPUT off)."""
        return self.exposure == 1.0 and self.tone_map == "none" and self.encoding == "linear"


#: The output used where a scene gives no [output] table: none.
DEFAULT_OUTPUT = Output()


@dataclass(frozen=True, eq=False)
class Scene(ValueObject):
    """A validated scene. ``None`` for camera, material or lights means "derive from the model"."""

    camera: Camera | None = None
    material: Material | None = None
    lights: tuple[Light, ...] | None = None
    model_path: Path | None = None
    model_matrix: np.ndarray = field(default_factory=lambda: np.eye(4))  # (4, 4) row-major
    up: str = "auto"  # the model file's up axis: "y", "z", or "auto" (z for STL, else y)
    # "file", "smooth" or "flat" (phongpack.model.meshes); None: a mesh given already loaded
    # keeps its normals, a model file gets its own ("file").
    normals: str | None = None
    # The [material] keys the scene gives; None: all of them (a Material built in Python).
    material_keys: frozenset[str] | None = None
    width: int = 512
    height: int = 512
    background: np.ndarray = field(default_factory=lambda: np.zeros(3))  # (3,) linear RGB
    source: Path | None = None  # the file it came from, if any
    environment: Environment | None = None  # None: DEFAULT_ENVIRONMENT where one is needed
    lighting: Lighting = DEFAULT_LIGHTING
    # [material.back]: the back faces' material under two-sided lighting, over the front one
    # (its keys replace only themselves); None: the back faces take the front material.
    back_material: Material | None = None
    back_material_keys: frozenset[str] | None = None  # None: every key of back_material (as material_keys)
    output: Output = DEFAULT_OUTPUT  # [output]: the stage after lighting

    def __post_init__(self) -> None:
        # Validated once, when built: a Scene made in Python is not parsed from a file, so its
        # lights and lighting get the lines a scene file's would (a file's were parsed already and
        # pass again); rendering it a thousand times checks nothing more.
        # Sizes and the camera as a scene file's are checked; a camera given with lists comes out
        # with (3,) float64 arrays, as parse_camera makes them.
        for side in ("width", "height"):
            object.__setattr__(self, side, _size(getattr(self, side), f"render.{side}"))
        if self.camera is not None:
            object.__setattr__(self, "camera",
                               parse_camera({k: _plain(getattr(self.camera, k)) for k in sorted(_CAMERA_KEYS)}))
        for where, material, keys in (("material", self.material, MATERIAL_KEYS),
                                      ("material.back", self.back_material, BACK_MATERIAL_KEYS)):
            if material is not None:
                parse_material({k: _plain(getattr(material, k)) for k in keys}, where)
        if self.lights is not None:
            check_python_lights(self.lights)
        check_python_lighting(self.lighting)
        if not isinstance(self.output, Output):
            raise SceneError(f"output: expected a phongpack Output; got {type(self.output).__name__}")
        parse_output({k: _plain(getattr(self.output, k)) for k in _OUTPUT_KEYS})
        check_lighting(self.lighting, self.lights, self.material_keys, self.back_material, self.back_material_keys,
                       self.material)

    def with_size(self, width: int, height: int) -> "Scene":
        """A copy rendering at ``width`` x ``height`` (validated like the file's values)."""
        return replace(self, width=_size(width, f"{opt('size')} width"), height=_size(height, f"{opt('size')} height"))


_SECTIONS = {"camera", "material", "lights", "model", "render", "environment", "lighting", "output"}
_OUTPUT_KEYS = ("exposure", "tone_map", "encoding")
_ENVIRONMENT_KEYS = {"cube", "equirect", "procedural", "size", "background"}
_CAMERA_KEYS = {"eye", "target", "up", "fov_y", "near", "far"}
_MATERIAL_KEYS = set(MATERIAL_KEYS)
#: The keys [material.back] may give: the lit terms (the optics are the front's).
BACK_MATERIAL_KEYS = ("ambient", "diffuse", "specular", "shininess", "emission")
_LIGHT_KEYS = {"type", "position", "ambient", "diffuse", "specular", "attenuation", "direction",
               "spot_cutoff", "spot_exponent", "spot_inner", "spot_outer"}
_LIGHTING_KEYS = {"model", "ambient", "local_viewer", "two_sided"}
_SPOT_KEYS = ("spot_cutoff", "spot_exponent", "spot_inner", "spot_outer")
_MODEL_KEYS = {"path", "matrix", "up", "normals"}
#: Values of [model] up and normals.
_RENDER_KEYS = {"width", "height", "background"}


def _show(value: Any) -> str:
    """A value as the user wrote it, for 'got ...' in messages."""
    try:
        return json.dumps(value)
    except (TypeError, ValueError):
        return repr(value)


def _is_number(value: Any) -> bool:
    """True for int or float, not bool (TOML's true would otherwise pass as 1)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _table(value: Any, where: str, allowed: set[str]) -> dict[str, Any]:
    """Check ``value`` is a table whose keys are all in ``allowed`` (did-you-mean on a typo)."""
    if not isinstance(value, dict):
        raise SceneError(f"{where}: expected a table; got {_show(value)}")
    for key in value:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), sorted(allowed), n=1)
            hint = f"; did you mean '{close[0]}'?" if close else f"; expected one of {', '.join(sorted(allowed))}"
            prefix = f"{where}." if where else ""
            raise SceneError(f"{prefix}{key}: unknown key{hint}")
    return value


def _vector(value: Any, where: str, n: int = 3, *, nonneg: bool = False) -> np.ndarray:
    """``n`` finite numbers (>= 0 with ``nonneg``) as a float64 array of shape (n,)."""
    what = f"expected {n} finite numbers" + (" >= 0" if nonneg else "")
    if not isinstance(value, (list, tuple)) or len(value) != n or not all(_is_number(v) for v in value):
        raise SceneError(f"{where}: {what}; got {_show(value)}")
    array = np.asarray(value, dtype=np.float64)
    if not np.all(np.isfinite(array)) or (nonneg and np.any(array < 0)):
        raise SceneError(f"{where}: {what}; got {_show(value)}")
    return array


def _number(value: Any, where: str, *, low: float | None = None, high: float | None = None,
            low_open: bool = False, high_open: bool = False) -> float:
    """One finite number within the given bounds."""
    bounds = []
    if low is not None:
        bounds.append(f"{'>' if low_open else '>='} {low:g}")
    if high is not None:
        bounds.append(f"{'<' if high_open else '<='} {high:g}")
    what = "expected a finite number" + (" " + " and ".join(bounds) if bounds else "")
    if not _is_number(value) or not math.isfinite(value):
        raise SceneError(f"{where}: {what}; got {_show(value)}")
    if low is not None and (value < low or (low_open and value == low)):
        raise SceneError(f"{where}: {what}; got {_show(value)}")
    if high is not None and (value > high or (high_open and value == high)):
        raise SceneError(f"{where}: {what}; got {_show(value)}")
    return float(value)


def _size(value: Any, where: str) -> int:
    """A framebuffer side: an integer in 1..MAX_SIZE (a NumPy integer counts as one)."""
    if isinstance(value, np.integer):
        value = int(value)
    if not isinstance(value, int) or isinstance(value, bool) or not 1 <= value <= MAX_SIZE:
        raise SceneError(f"{where}: expected an integer from 1 to {MAX_SIZE}; got {_show(value)}")
    return value


def parse_camera(data: Any, where: str = "camera") -> Camera:
    """Validate a ``[camera]`` table."""
    data = _table(data, where, _CAMERA_KEYS)
    defaults = {"eye": [0.0, 0.5, 3.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0]}
    eye = _vector(data.get("eye", defaults["eye"]), f"{where}.eye")
    target = _vector(data.get("target", defaults["target"]), f"{where}.target")
    up = _vector(data.get("up", defaults["up"]), f"{where}.up")
    forward = target - eye
    if np.linalg.norm(forward) < 1e-9:
        raise SceneError(f"{where}.target: expected a point other than camera.eye; got {_show(data.get('target'))}")
    if np.linalg.norm(np.cross(forward, up)) < 1e-9 * np.linalg.norm(forward) * max(np.linalg.norm(up), 1e-300):
        raise SceneError(f"{where}.up: expected a direction not parallel to target - eye; got {_show(data.get('up', defaults['up']))}")
    fov = _number(data.get("fov_y", 45.0), f"{where}.fov_y", low=0, high=180, low_open=True, high_open=True)
    near = _number(data.get("near", 0.01), f"{where}.near", low=0, low_open=True)
    far = _number(data.get("far", 100.0), f"{where}.far", low=near, low_open=True)
    return Camera(eye=eye, target=target, up=up, fov_y=fov, near=near, far=far)


def parse_material(data: Any, where: str = "material") -> Material:
    """Validate a ``[material]`` table; missing keys take the grey default's values."""
    data = _table(data, where, _MATERIAL_KEYS)
    base = Material()
    return Material(
        ambient=_vector(data["ambient"], f"{where}.ambient", nonneg=True) if "ambient" in data else base.ambient,
        diffuse=_vector(data["diffuse"], f"{where}.diffuse", nonneg=True) if "diffuse" in data else base.diffuse,
        specular=_vector(data["specular"], f"{where}.specular", nonneg=True) if "specular" in data else base.specular,
        shininess=_number(data["shininess"], f"{where}.shininess", low=0) if "shininess" in data else base.shininess,
        emission=_vector(data["emission"], f"{where}.emission", nonneg=True) if "emission" in data else base.emission,
        ior=parse_ior(data["ior"], f"{where}.ior") if "ior" in data else base.ior,
        reflectivity=(_number(data["reflectivity"], f"{where}.reflectivity", low=0, high=1)
                      if "reflectivity" in data else base.reflectivity),
    )


def parse_ior(value: Any, where: str = "material.ior") -> np.ndarray:
    """An index of refraction: one number (every channel) or three (red, green, blue), each
    finite and > 0. Returns (3,) float64."""
    what = "expected an index of refraction > 0: one number, or three (red, green, blue)"
    items = value if isinstance(value, list) else [value]
    if len(items) not in (1, 3) or not all(_is_number(v) and math.isfinite(v) and v > 0 for v in items):
        raise SceneError(f"{where}: {what}; got {_show(value)}")
    return np.asarray(items * 3 if len(items) == 1 else items, dtype=np.float64)


def parse_environment(data: Any, base_dir: Path | None = None, where: str = "environment") -> Environment:
    """Validate an ``[environment]`` table: exactly one of cube, equirect and procedural, and an
    optional size. Image paths resolve against ``base_dir``; each must be an image whose header
    gives the shape its key needs (six square faces of one size, equal to size when given; a 2:1
    equirect). Texels are decoded when the environment is first used (a file unreadable past its
    header fails then, naming the same field)."""
    data = _table(data, where, _ENVIRONMENT_KEYS)
    given = [key for key in ("cube", "equirect", "procedural") if key in data]
    if len(given) != 1:
        # A table with only size or background gets no default source: name the default's key.
        got = 'none (procedural = "checker" is the default)' if not given else " and ".join(given)
        raise SceneError(f"{where}: expected exactly one of cube, equirect and procedural; got {got}")
    kind = given[0]
    size = None
    background = data.get("background", False)
    if not isinstance(background, bool):
        raise SceneError(f"{where}.background: expected true or false; got {_show(background)}")
    if "size" in data:
        size = data["size"]
        if not isinstance(size, int) or isinstance(size, bool) or not 1 <= size <= MAX_ENVIRONMENT_SIZE:
            raise SceneError(f"{where}.size: expected texels per cube face side, an integer from 1 to "
                             f"{MAX_ENVIRONMENT_SIZE}; got {_show(size)}")

    def image(raw: Any, field_name: str) -> tuple[Path, tuple[int, int]]:
        if not isinstance(raw, str) or not raw:
            raise SceneError(f"{field_name}: expected an image file path string; got {_show(raw)}")
        path = Path(raw)
        path = path if path.is_absolute() or base_dir is None else base_dir / path
        if not path.is_file():
            raise SceneError(f"{field_name}: {path}: {'not a file' if path.exists() else 'image not found'}")
        return path, image_size(path, field_name)

    if kind == "procedural":
        return Environment("procedural", parse_choice(data["procedural"], f"{where}.procedural",
                                                      PROCEDURAL_ENVIRONMENTS), size, background)
    if kind == "equirect":
        path, (w, h) = image(data["equirect"], f"{where}.equirect")
        if w != 2 * h:
            raise SceneError(f"{where}.equirect: {path}: expected an equirectangular image twice as wide as "
                             f"it is high (2:1); got {w} x {h}")
        if size is None and w // 4 > MAX_ENVIRONMENT_SIZE:
            raise SceneError(f"{where}.equirect: {path}: a {w} x {h} image makes faces of {w // 4} texels, "
                             f"above {MAX_ENVIRONMENT_SIZE}; give {where}.size")
        return Environment("equirect", path, size, background)
    faces = data["cube"]
    if not isinstance(faces, list) or len(faces) != 6:
        count = f"{len(faces)} paths" if isinstance(faces, list) else _show(faces)
        raise SceneError(f"{where}.cube: expected six image paths [px, nx, py, ny, pz, nz] (GL's face "
                         f"order +x, -x, +y, -y, +z, -z); got {count}")
    images = [image(raw, f"{where}.cube[{i}]") for i, raw in enumerate(faces)]
    (first, (w, h)) = images[0]
    if w != h:
        raise SceneError(f"{where}.cube[0]: {first}: expected a square face image; got {w} x {h}")
    for i, (path, shape) in enumerate(images[1:], start=1):
        if shape != (w, h):
            raise SceneError(f"{where}.cube[{i}]: {path}: expected {w} x {h} like {where}.cube[0] (six faces of "
                             f"one size); got {shape[0]} x {shape[1]}")
    if w > MAX_ENVIRONMENT_SIZE:
        raise SceneError(f"{where}.cube: faces of {w} x {h} texels; expected at most "
                         f"{MAX_ENVIRONMENT_SIZE} x {MAX_ENVIRONMENT_SIZE}")
    if size is not None and size != w:
        raise SceneError(f"{where}.size: expected the cube face images' own size {w} (or no size); got {size}")
    return Environment("cube", tuple(path for path, _ in images), size, background)


def image_size(path: Path, where: str) -> tuple[int, int]:
    """(width, height) from an image file's header (its texels are not decoded), or SceneError
    naming ``where`` and the file."""
    from .images import ImageProblem, opened_image

    try:
        with opened_image(path) as picture:
            return int(picture.width), int(picture.height)
    except ImageProblem as problem:
        raise SceneError(f"{where}: {path}: {problem.describe()}") from None


def parse_light(data: Any, where: str) -> Light:
    """Validate one ``[[lights]]`` table: ``type`` (default "point") decides which keys it needs
    and which it may not have (a key another type uses is named, never ignored)."""
    data = _table(data, where, _LIGHT_KEYS)
    kind = parse_choice(data.get("type", "point"), f"{where}.type", LIGHT_TYPES)
    allowed = {"point": {"position", "attenuation"}, "directional": {"direction"},
               "spot": {"position", "attenuation", "direction", *_SPOT_KEYS}}[kind]
    for key in ("position", "attenuation", "direction", *_SPOT_KEYS):
        if key in data and key not in allowed:
            what = {"point": "a point light shines every way from its position",
                    "directional": "a directional light has only a direction: no position, no attenuation",
                    "spot": ""}[kind]
            raise SceneError(f"{where}.{key}: not a key of a {kind} light ({what}); "
                             f"set {where}.type to the light's type or remove {key}")
    base = Light(position=np.zeros(3))
    kwargs: dict[str, Any] = {"type": kind}
    if kind in ("point", "spot"):
        if "position" not in data:
            raise SceneError(f"{where}.position: required for a {kind} light (3 finite numbers, world space)")
        kwargs["position"] = _vector(data["position"], f"{where}.position")
    if kind in ("directional", "spot"):
        if "direction" not in data:
            raise SceneError(f"{where}.direction: required for a {kind} light (3 finite numbers, the way the "
                             "light travels, not all zero)")
        direction = _vector(data["direction"], f"{where}.direction")
        length = float(np.linalg.norm(direction))
        if not length > 1e-12 or not math.isfinite(length):
            raise SceneError(f"{where}.direction: expected a direction of nonzero length (the way the light "
                             f"travels); got {_show(data['direction'])}")
        kwargs["direction"] = direction
    for key in ("ambient", "diffuse", "specular"):
        kwargs[key] = _vector(data[key], f"{where}.{key}", nonneg=True) if key in data else getattr(base, key)
    if "attenuation" in data:
        raw = data["attenuation"]
        message = f"{where}.attenuation: expected 3 numbers >= 0, not all zero; got {_show(raw)}"
        try:
            att = _vector(raw, f"{where}.attenuation", nonneg=True)
        except SceneError:
            raise SceneError(message) from None
        if not np.any(att > 0):
            raise SceneError(message)
        kwargs["attenuation"] = att
    if kind == "spot":
        kwargs.update(parse_cone(data, where))
    return Light(**kwargs)


def parse_cone(data: dict[str, Any], where: str) -> dict[str, Any]:
    """A spot's cone: GL's spot_cutoff (0 to 90 degrees, or 180 for none) with an optional
    spot_exponent (0 to 128), or the smooth cone spot_inner < spot_outer (degrees, outer at
    most 90); one of the two forms, never both."""
    hard = [k for k in ("spot_cutoff", "spot_exponent") if k in data]
    smooth = [k for k in ("spot_inner", "spot_outer") if k in data]
    if hard and smooth:
        raise SceneError(f"{where}.{smooth[0]}: a spot has GL's cone (spot_cutoff, spot_exponent) or the smooth "
                         f"cone (spot_inner, spot_outer), not both; got {' and '.join(hard + smooth)}")
    if not hard and not smooth:
        raise SceneError(f"{where}.spot_cutoff: required for a spot light (degrees, 0 to 90), or give "
                         "spot_inner and spot_outer")
    if smooth:
        if len(smooth) != 2:
            missing = "spot_outer" if "spot_inner" in data else "spot_inner"
            raise SceneError(f"{where}.{missing}: required with {smooth[0]} (the smooth cone needs both, degrees)")
        outer = _number(data["spot_outer"], f"{where}.spot_outer", low=0, high=90, low_open=True)
        inner = data["spot_inner"]
        if not (_is_number(inner) and math.isfinite(inner) and 0 <= inner < outer):
            raise SceneError(f"{where}.spot_inner: expected degrees >= 0 and below spot_outer ({outer:g}); "
                             f"got {_show(inner)}")
        inner = float(inner)
        return {"spot_inner": inner, "spot_outer": outer}
    if "spot_cutoff" not in data:
        raise SceneError(f"{where}.spot_cutoff: required with spot_exponent (degrees, 0 to 90, or 180 for no cone)")
    cutoff = data["spot_cutoff"]
    if not (_is_number(cutoff) and math.isfinite(cutoff) and (0 <= cutoff <= 90 or cutoff == 180)):
        raise SceneError(f"{where}.spot_cutoff: expected degrees from 0 to 90, or exactly 180 (no cone, as "
                         f"GL_SPOT_CUTOFF); got {_show(cutoff)}")
    exponent = (_number(data["spot_exponent"], f"{where}.spot_exponent", low=0, high=GL_EXPONENT_MAX)
                if "spot_exponent" in data else 0.0)
    return {"spot_cutoff": float(cutoff), "spot_exponent": exponent}


def parse_lighting(data: Any, where: str = "lighting") -> Lighting:
    """Validate a ``[lighting]`` table. ``ambient`` and ``local_viewer`` belong to the
    fixed-function model: given with the seed model they are refused, named."""
    data = _table(data, where, _LIGHTING_KEYS)
    model = parse_choice(data.get("model", "seed"), f"{where}.model", LIGHTING_MODELS)
    if model == "seed":
        for key in ("ambient", "local_viewer"):
            if key in data:
                raise SceneError(f"{where}.{key}: used only by {where}.model = \"fixed-function\" (the seed model "
                                 f"has {'no global ambient' if key == 'ambient' else 'a local viewer always'}); "
                                 f"set model or remove {key}")
    flags = {}
    for key in ("local_viewer", "two_sided"):
        if key in data:
            if not isinstance(data[key], bool):
                raise SceneError(f"{where}.{key}: expected true or false; got {_show(data[key])}")
            flags[key] = data[key]
    ambient = (_vector(data["ambient"], f"{where}.ambient", nonneg=True) if "ambient" in data
               else np.array(GL_MODEL_AMBIENT))
    return Lighting(model=model, ambient=ambient, **flags)


def parse_output(data: Any, where: str = "output") -> Output:
    """Validate the ``[output]`` table: exposure a finite number > 0 and <= OUTPUT_MAX, tone_map
    and encoding one of their names."""
    data = _table(data, where, set(_OUTPUT_KEYS))
    exposure = (_number(data["exposure"], f"{where}.exposure", low=0.0, low_open=True, high=OUTPUT_MAX)
                if "exposure" in data else 1.0)
    if exposure < FLOAT32_TINY:  # u_exposure is a float: below its smallest normal it would be 0 or denormal
        raise SceneError(f"{where}.exposure: expected a finite number > 0 and <= {OUTPUT_MAX:g}, at least "
                         f"{FLOAT32_TINY:.4g} (a float's smallest normal); got {exposure:g}")
    return Output(exposure=float(exposure),
                  tone_map=parse_choice(data.get("tone_map", "none"), f"{where}.tone_map", TONE_MAPS),
                  encoding=parse_choice(data.get("encoding", "linear"), f"{where}.encoding", ENCODINGS))


def check_lighting(lighting: Lighting, lights: "tuple[Light, ...] | None", material_keys: "frozenset[str] | None",
                   back: Material | None, back_keys: "frozenset[str] | None", material: Material | None = None) -> None:
    """Refuse keys the lighting model would not use, naming them: under the fixed-function
    model the smooth cone, the reflectivity (GL 1.x has neither) and a shininess above GL's
    128 (``material``'s or ``back``'s own key; a model file's is the frame's to check), a
    [material.back] without two-sided lighting under either. Keys None (a Scene made in Python):
    every key of ``material`` and ``back`` is the scene's own, and a reflectivity counts where
    it is above 0. Called at load and again when a frame is resolved."""
    if back is not None and not lighting.two_sided:
        first = sorted(back_keys)[0] if back_keys else ""
        raise SceneError(f"material.back{'.' + first if first else ''}: used only with [lighting] two_sided = true "
                         "(back faces are otherwise lit with the front material); set two_sided or remove [material.back]")
    if not lighting.fixed_function:
        return
    for i, light in enumerate(lights or ()):
        if light.spot_outer is not None:
            raise SceneError(f"lights[{i}].spot_inner: not used by lighting.model = \"fixed-function\" (GL's spot "
                             "is spot_cutoff and spot_exponent); give spot_cutoff instead, or use the seed model")
    reflecting = ("reflectivity" in material_keys if material_keys is not None
                  else material is not None and material.reflectivity > 0.0)
    if reflecting:
        raise SceneError("material.reflectivity: not used by lighting.model = \"fixed-function\" (OpenGL 1.x "
                         "lighting has no mirror term); remove it or use the seed model")
    for side, given, keys in (("material", material, material_keys), ("material.back", back, back_keys)):
        if given is not None and (keys is None or "shininess" in keys) and given.shininess > GL_EXPONENT_MAX:
            raise SceneError(f"{side}.shininess: expected a finite number >= 0 and <= {GL_EXPONENT_MAX:g} under "
                             f"lighting.model = \"fixed-function\" (GL_SHININESS); got {given.shininess:g}")


def check_python_lights(lights: "tuple[Light, ...] | list[Light]") -> None:
    """Lights made in Python are not parsed from a file: a type the shaders do not know, or a
    direction of no length (a unit axis of NaN), is refused here, named as the file's key."""
    for i, light in enumerate(lights):
        if light.type not in LIGHT_TYPES:
            raise SceneError(f"lights[{i}].type: expected one of {', '.join(repr(t) for t in LIGHT_TYPES)}; "
                             f"got {light.type!r}")
        length = float(np.linalg.norm(np.asarray(light.direction, dtype=np.float64)))
        if light.kind != "point" and not (length > 1e-12 and np.isfinite(length)):
            raise SceneError(f"lights[{i}].direction: expected a direction of nonzero length (the way the light "
                             f"travels); got {np.asarray(light.direction).tolist()}")
        if light.type == "spot":
            # The cone as a scene file would give it: the smooth form where either of its keys is
            # set (spot_outer alone has inner 0, as Light.cone reads it; spot_inner alone is
            # refused, not drawn as a point light), else GL's.
            if light.spot_outer is not None:
                cone = {"spot_inner": 0.0 if light.spot_inner is None else light.spot_inner,
                        "spot_outer": light.spot_outer}
            elif light.spot_inner is not None:
                cone = {"spot_inner": light.spot_inner}
            else:
                cone = {"spot_cutoff": light.spot_cutoff, "spot_exponent": light.spot_exponent}
            parse_cone({k: float(v) if isinstance(v, np.floating) else v for k, v in cone.items()}, f"lights[{i}]")
        # The colours, position and attenuation by the [[lights]] rules (3 finite numbers, >= 0;
        # an attenuation not all zero): the keys its type has in a scene file.
        table = {"type": light.type, **{k: _plain(getattr(light, k)) for k in ("ambient", "diffuse", "specular")}}
        if light.type != "directional":
            table.update(position=_plain(light.position), attenuation=_plain(light.attenuation))
        if light.type != "point":
            table["direction"] = _plain(light.direction)
        if light.type == "spot":
            table.update({k: _plain(v) for k, v in cone.items()})
        parse_light(table, f"lights[{i}]")


def check_python_lighting(lighting: Lighting) -> None:
    """A Lighting made in Python is not parsed either: a model name the shaders do not know
    (a typo would silently draw the seed model) and local_viewer under the seed model (which
    always has a local viewer) are refused as [lighting] refuses them."""
    if lighting.model not in LIGHTING_MODELS:
        raise SceneError(f"lighting.model: expected one of {', '.join(repr(m) for m in LIGHTING_MODELS)}; "
                         f"got {lighting.model!r}")
    if lighting.local_viewer and not lighting.fixed_function:
        raise SceneError('lighting.local_viewer: used only by lighting.model = "fixed-function" (the seed model '
                         "has a local viewer always); set model or remove local_viewer")


def _plain(value: Any) -> Any:
    """A value of an object made in Python as a scene file would give it (lists and floats), for
    the parsers to judge: an array as a list, a NumPy number as a Python one."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def parse_lights(data: Any, where: str = "lights") -> tuple[Light, ...]:
    """Validate the ``[[lights]]`` array (an empty array means emission only)."""
    if not isinstance(data, list):
        raise SceneError(f"{where}: expected an array of tables ([[lights]]); got {_show(data)}")
    return tuple(parse_light(item, f"{where}[{i}]") for i, item in enumerate(data))


def parse_choice(value: Any, where: str, choices: tuple[str, ...]) -> str:
    """One of ``choices`` (a string)."""
    if not isinstance(value, str) or value not in choices:
        raise SceneError(f"{where}: expected one of {', '.join(repr(c) for c in choices)}; got {_show(value)}")
    return value


def parse_matrix(data: Any, where: str = "model.matrix") -> np.ndarray:
    """A row-major affine 4x4 model matrix with an invertible upper 3x3."""
    what = "expected 4 rows of 4 finite numbers"
    if not isinstance(data, list) or len(data) != 4 or not all(
        isinstance(row, list) and len(row) == 4 and all(_is_number(v) for v in row) for row in data
    ):
        raise SceneError(f"{where}: {what}; got {_show(data)}")
    matrix = np.asarray(data, dtype=np.float64)
    if not np.all(np.isfinite(matrix)):
        raise SceneError(f"{where}: {what}; got {_show(data)}")
    if not np.allclose(matrix[3], [0.0, 0.0, 0.0, 1.0]):
        raise SceneError(f"{where}: expected an affine matrix with last row [0, 0, 0, 1]; got {_show(data[3])}")
    if np.linalg.cond(matrix[:3, :3]) > 1e12:
        raise SceneError(f"{where}: expected an invertible upper 3x3 (normals need its inverse); got {_show(data)}")
    return matrix


def scene_from_dict(data: Any, base_dir: Path | None = None, source: Path | None = None) -> Scene:
    """Validate a parsed scene document; relative model paths resolve against ``base_dir``."""
    data = _table(data, "", _SECTIONS)
    kwargs: dict[str, Any] = {"source": source}
    if "camera" in data:
        kwargs["camera"] = parse_camera(data["camera"])
    if "material" in data:
        table = data["material"]
        if isinstance(table, dict) and "back" in table:
            table = dict(table)
            back = _table(table.pop("back"), "material.back", set(BACK_MATERIAL_KEYS))
            kwargs["back_material"] = parse_material(back, "material.back")
            kwargs["back_material_keys"] = frozenset(back)
        kwargs["material"] = parse_material(table)
        kwargs["material_keys"] = frozenset(table)
    if "lights" in data:
        kwargs["lights"] = parse_lights(data["lights"])
    if "lighting" in data:
        kwargs["lighting"] = parse_lighting(data["lighting"])
    if "output" in data:
        kwargs["output"] = parse_output(data["output"])
    check_lighting(kwargs.get("lighting", DEFAULT_LIGHTING), kwargs.get("lights"),
                   kwargs.get("material_keys", frozenset()), kwargs.get("back_material"),
                   kwargs.get("back_material_keys", frozenset()), kwargs.get("material"))
    if "model" in data:
        model = _table(data["model"], "model", _MODEL_KEYS)
        if "path" in model:
            if not isinstance(model["path"], str) or not model["path"]:
                raise SceneError(f"model.path: expected a file path string; got {_show(model['path'])}")
            path = Path(model["path"])
            kwargs["model_path"] = path if path.is_absolute() or base_dir is None else base_dir / path
        if "matrix" in model:
            kwargs["model_matrix"] = parse_matrix(model["matrix"])
        for key, choices in (("up", UP_AXES), ("normals", NORMAL_SOURCES)):
            if key in model:
                kwargs[key] = parse_choice(model[key], f"model.{key}", choices)
    if "environment" in data:
        kwargs["environment"] = replace(parse_environment(data["environment"], base_dir), source=source)
    if "render" in data:
        render = _table(data["render"], "render", _RENDER_KEYS)
        if "width" in render:
            kwargs["width"] = _size(render["width"], "render.width")
        if "height" in render:
            kwargs["height"] = _size(render["height"], "render.height")
        if "background" in render:
            kwargs["background"] = _vector(render["background"], "render.background")
    return Scene(**kwargs)


def load_scene(path: str | Path) -> Scene:
    """Load and validate a ``.toml`` or ``.json`` scene file.

    Raises
    ------
    SceneError
        The file is missing, unreadable, not valid TOML/JSON, or a field is invalid.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".json"):
        raise SceneError(f"{path}: expected a .toml or .json scene file")
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SceneError(f"{path}: scene file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: cannot read scene file ({getattr(exc, 'strerror', None) or exc})") from None
    try:
        data = tomllib.loads(text) if suffix == ".toml" else json.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        kind = "TOML" if suffix == ".toml" else "JSON"
        raise SceneError(f"{path}: not valid {kind}: {exc}") from None
    try:
        return scene_from_dict(data, base_dir=path.parent, source=path)
    except SceneError as exc:
        raise SceneError(f"{path}: {exc}") from None
