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

from ..errors import SceneError, opt
from .textures import Texture

# Largest framebuffer side accepted before the GL limit is known; the renderer checks GL's own.
MAX_SIZE = 16384


@dataclass(frozen=True)
class Camera:
    """Pinhole camera: look-at(eye, target, up) and an OpenGL perspective projection."""

    eye: np.ndarray  # (3,) float64, world space
    target: np.ndarray  # (3,) float64
    up: np.ndarray  # (3,) float64
    fov_y: float = 45.0  # vertical field of view, degrees
    near: float = 0.01
    far: float = 100.0


@dataclass(frozen=True)
class Material:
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


@dataclass(frozen=True)
class Light:
    """A point light: s_pos, s_amb, s_diff, s_spec and (s_c, s_l, s_q)."""

    position: np.ndarray  # (3,) world space
    ambient: np.ndarray = field(default_factory=lambda: np.full(3, 0.05))
    diffuse: np.ndarray = field(default_factory=lambda: np.ones(3))
    specular: np.ndarray = field(default_factory=lambda: np.ones(3))
    attenuation: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))


@dataclass(frozen=True)
class Scene:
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

    def with_size(self, width: int, height: int) -> "Scene":
        """A copy rendering at ``width`` x ``height`` (validated like the file's values)."""
        return replace(self, width=_size(width, f"{opt('size')} width"), height=_size(height, f"{opt('size')} height"))


_SECTIONS = {"camera", "material", "lights", "model", "render", "environment"}
_ENVIRONMENT_KEYS = {"cube", "equirect", "procedural", "size", "background"}
_CAMERA_KEYS = {"eye", "target", "up", "fov_y", "near", "far"}
_MATERIAL_KEYS = set(MATERIAL_KEYS)
_LIGHT_KEYS = {"position", "ambient", "diffuse", "specular", "attenuation"}
_MODEL_KEYS = {"path", "matrix", "up", "normals"}
#: Values of [model] up and normals.
UP_AXES = ("auto", "y", "z")
NORMAL_SOURCES = ("file", "smooth", "flat")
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
    """A framebuffer side: an integer in 1..MAX_SIZE."""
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
    """Validate one ``[[lights]]`` table; ``position`` is required."""
    data = _table(data, where, _LIGHT_KEYS)
    if "position" not in data:
        raise SceneError(f"{where}.position: required (3 finite numbers, world space)")
    base = Light(position=np.zeros(3))
    kwargs: dict[str, np.ndarray] = {"position": _vector(data["position"], f"{where}.position")}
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
    else:
        kwargs["attenuation"] = base.attenuation
    return Light(**kwargs)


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
        kwargs["material"] = parse_material(data["material"])
        kwargs["material_keys"] = frozenset(data["material"])
    if "lights" in data:
        kwargs["lights"] = parse_lights(data["lights"])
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
