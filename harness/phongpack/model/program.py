"""What a render draws with: a variant of a shader folder, or a vertex and fragment file of your own.

A :class:`ProgramSpec` names the program without touching GL: either ``shading`` (a variant of
the renderer's shader folder) or ``vertex`` + ``fragment`` (two files compiled as they are, the
files a user ships), plus the user's names for our uniforms and attributes (:class:`Interface`)
and values for uniforms of the user's own. With files, ``shading`` says which equation they
implement, for the oracle; it is None when nobody said and the file names do not tell.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

from ..errors import PhongpackError
from .lightblock import BLOCK_NAME
from .options import LIGHTING_OPTION_NAMES, OPTIONAL_NAMES  # noqa: F401 (re-exported)
from .variants import ENVIRONMENT_VARIANTS, SPECULARS, VARIANTS

#: The uniforms every lit program reads, by their names in the pack's shaders (docs/shaders.md).
PLAIN_UNIFORMS = (
    "u_model", "u_view", "u_projection", "u_normal_matrix", "u_eye",
    "u_material_ambient", "u_material_diffuse", "u_material_specular", "u_material_shininess",
    "u_material_emission", "u_light_count", "u_light_position", "u_light_ambient", "u_light_diffuse",
    "u_light_specular", "u_light_attenuation",
)
#: Ours that only the environment variants read (a lit program never needs them).
ENVIRONMENT_ONLY = ("u_material_ior",)
#: Every uniform the harness sets: the plain ones, the environment variants' own, and each
#: option's (:data:`~phongpack.model.options.OPTIONS`).
OUR_UNIFORMS = (*PLAIN_UNIFORMS, *ENVIRONMENT_ONLY, *(n for n in OPTIONAL_NAMES if not n.startswith("a_")))
#: Our uniform blocks: the lights of an export made with ``--lights ubo`` (model.lightblock). A
#: program table renames one in ``[uniforms]``, as it renames a uniform; a program without it
#: reads the light arrays instead, so none is expected of every program.
OUR_BLOCKS = (BLOCK_NAME,)
#: The vertex attributes the harness feeds: position and normal always, the options' when on.
OUR_ATTRIBUTES = ("a_position", "a_normal", *(n for n in OPTIONAL_NAMES if n.startswith("a_")))
#: What an environment variant reads: the transforms, the eye and the environment.
ENVIRONMENT_UNIFORMS = ("u_model", "u_view", "u_projection", "u_normal_matrix", "u_eye", "u_environment")


def expected_names(shading: str | None) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(uniforms, attributes) of ours that a program drawing ``shading`` reads whatever the
    model: a program without one of them leaves it unset, which is worth a note."""
    if shading in ENVIRONMENT_VARIANTS:
        ior = () if shading == "mirror" else ("u_material_ior",)
        return ENVIRONMENT_UNIFORMS + ior, ("a_position", "a_normal")
    skip = set(OPTIONAL_NAMES) | set(ENVIRONMENT_ONLY)
    return (tuple(u for u in OUR_UNIFORMS if u not in skip),
            tuple(a for a in OUR_ATTRIBUTES if a not in skip))

_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class Interface:
    """The user's names for our uniforms and attributes; a name not mapped keeps ours."""

    uniforms: Mapping[str, str] = field(default_factory=dict)  # ours -> theirs
    attributes: Mapping[str, str] = field(default_factory=dict)  # ours -> theirs

    def uniform(self, ours: str) -> str:
        """The program's name for our uniform ``ours``."""
        return self.uniforms.get(ours, ours)

    def attribute(self, ours: str) -> str:
        """The program's name for our attribute ``ours``."""
        return self.attributes.get(ours, ours)

    def name(self, ours: str) -> str:
        """The program's name for our uniform or attribute ``ours`` (attributes start ``a_``)."""
        return self.attribute(ours) if ours.startswith("a_") else self.uniform(ours)

    def key(self) -> tuple:
        """Hashable form (for caches)."""
        return tuple(sorted(self.uniforms.items())), tuple(sorted(self.attributes.items()))


def parse_interface(data: Any, where: str) -> Interface:
    """``{"uniforms": {ours: theirs}, "attributes": {ours: theirs}}``, validated; ``where`` prefixes errors."""
    if data is None:
        return Interface()
    if not isinstance(data, Mapping):
        raise PhongpackError(f"{where}: expected a table with uniforms and/or attributes")
    tables: dict[str, dict[str, str]] = {}
    for kind, ours in (("uniforms", (*OUR_UNIFORMS, *OUR_BLOCKS)), ("attributes", OUR_ATTRIBUTES)):
        table = data.get(kind, {})
        if not isinstance(table, Mapping):
            raise PhongpackError(f"{where}.{kind}: expected a table of our name = your name")
        for name, theirs in table.items():
            if name not in ours:
                raise PhongpackError(f"{where}.{kind}.{name}: not a phongpack {kind[:-1]}; expected one of "
                                     f"{', '.join(ours)}")
            if not isinstance(theirs, str) or not _IDENTIFIER.match(theirs) or theirs.startswith("gl_"):
                raise PhongpackError(f"{where}.{kind}.{name}: expected a GLSL identifier; got {theirs!r}")
        seen: dict[str, str] = {}
        for name in ours:  # every name the program will be given, renamed or not, must be distinct
            final = table.get(name, name)
            if final in seen:
                raise PhongpackError(f"{where}.{kind}: {seen[final]} and {name} would both be set as {final!r}")
            seen[final] = name
        tables[kind] = dict(table)
    extra = sorted(set(data) - {"uniforms", "attributes"})
    if extra:
        raise PhongpackError(f"{where}.{extra[0]}: unknown key; expected uniforms or attributes")
    return Interface(uniforms=tables["uniforms"], attributes=tables["attributes"])


def parse_uniform_values(data: Any, where: str) -> dict[str, float | int | bool | tuple]:
    """Values for uniforms of the user's own: a number, a boolean, or a flat list of numbers.

    The types and lengths are checked against the linked program when it is known
    (:func:`phongpack.gl.uniforms.check_extra_uniforms`); here only the shape of the file's values.
    """
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise PhongpackError(f"{where}: expected a table of uniform name = value")
    out: dict[str, float | int | bool | tuple] = {}
    for name, value in data.items():
        if not _IDENTIFIER.match(name):
            raise PhongpackError(f"{where}.{name}: not a GLSL identifier")
        if name in OUR_UNIFORMS:
            raise PhongpackError(f"{where}.{name}: set by phongpack from the scene; give your own uniforms only")
        items = value if isinstance(value, list) else [value]
        if not items or not all(isinstance(v, (int, float)) and (isinstance(v, bool) or math.isfinite(v))
                                for v in items):
            raise PhongpackError(f"{where}.{name}: expected a finite number, a boolean or a list of numbers; "
                                 f"got {value!r}")
        out[name] = tuple(items) if isinstance(value, list) else value
    return out


def infer_shading(fragment: Path) -> str | None:
    """The variant a file is named after (``phong.frag`` -> phong), else None."""
    stem = fragment.name.split(".")[0]
    return stem if stem in VARIANTS else None


@dataclass(frozen=True)
class ProgramSpec:
    """A variant of the shader folder (``shading``), or two files of your own (``vertex``, ``fragment``).

    ``specular`` overrides a variant's highlight; files fix their own. ``uniforms`` are values
    for the program's own uniforms, set on every draw.
    """

    shading: str | None = "phong"
    specular: str | None = None
    vertex: Path | None = None
    fragment: Path | None = None
    interface: Interface = field(default_factory=Interface)
    uniforms: Mapping[str, Any] = field(default_factory=dict)
    # What the files fix that no name of theirs shows: an export's output settings ({"tone_map":
    # "aces", "encoding": "srgb"}, from its program table's [export] record); empty otherwise.
    compiled: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if (self.vertex is None) != (self.fragment is None):
            raise PhongpackError("program: vertex and fragment files go together; got only "
                                 f"{'vertex' if self.fragment is None else 'fragment'}")
        if self.vertex is None and self.shading not in VARIANTS:
            raise PhongpackError(f"shading: expected one of {', '.join(VARIANTS)}; got {self.shading!r}")
        if self.shading is not None and self.shading not in VARIANTS:
            raise PhongpackError(f"shading: expected one of {', '.join(VARIANTS)}; got {self.shading!r}")
        if self.specular not in (None, *SPECULARS):
            raise PhongpackError(f"specular: expected phong or blinn; got {self.specular!r}")

    @property
    def from_files(self) -> bool:
        """True when the program is the user's two files."""
        return self.vertex is not None

    @property
    def label(self) -> str:
        """``phong`` or ``lit.vert + lit.frag``: what a report row shows."""
        if self.from_files:
            return f"{self.vertex.name} + {self.fragment.name}"
        return self.shading + (f" ({self.specular} highlight)" if self.specular else "")


def files_spec(vertex: str | Path, fragment: str | Path, *, shading: str | None = None,
               interface: Interface | None = None, uniforms: Mapping[str, Any] | None = None) -> ProgramSpec:
    """A spec for two files; ``shading`` defaults to the variant the fragment file is named after."""
    vertex, fragment = Path(vertex), Path(fragment)
    return ProgramSpec(shading=shading or infer_shading(fragment), vertex=vertex, fragment=fragment,
                       interface=interface or Interface(), uniforms=dict(uniforms or {}))


def read_toml(path: Path, what: str) -> dict:
    """The TOML document at ``path`` (a ``what``: "cases file", "program table"), or one
    PhongpackError naming the file: not found, unreadable, or not valid TOML."""
    import tomllib

    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise PhongpackError(f"{path}: {what} not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise PhongpackError(f"{path}: cannot read {what} ({getattr(exc, 'strerror', None) or exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise PhongpackError(f"{path}: not valid TOML: {exc}") from None


#: The keys of a program table (``phongpack export`` writes one beside the two files).
PROGRAM_TABLE_KEYS = {"vertex", "fragment", "shading", "api", "uniforms", "attributes", "export"}


def load_program_table(path: str | Path) -> tuple[ProgramSpec, str]:
    """A program table (TOML: ``vertex``, ``fragment``, ``shading``, ``api``, ``[uniforms]``,
    ``[attributes]``; the files relative to the table's folder): its ProgramSpec and its API.

    Raises PhongpackError naming the table and the key for a missing file, an unknown key, and
    an ``api`` that the files' ``#version`` line contradicts.
    """
    path = Path(path)
    data = read_toml(path, "program table")
    extra = sorted(set(data) - PROGRAM_TABLE_KEYS)
    if extra:
        raise PhongpackError(f"{path}: {extra[0]}: unknown key; expected {', '.join(sorted(PROGRAM_TABLE_KEYS))}")
    api = data.get("api", "gl")
    if api not in ("gl", "gles"):
        raise PhongpackError(f"{path}: api: expected gl or gles; got {api!r}")
    files = []
    for key in ("vertex", "fragment"):
        name = data.get(key)
        if not isinstance(name, str):
            raise PhongpackError(f"{path}: {key}: expected the file's name")
        file = path.parent / name
        if not file.is_file():
            raise PhongpackError(f"{path}: {key}: {file} not found")
        first = next((line.strip() for line in file.read_bytes().decode("utf-8", errors="replace").splitlines()
                      if line.strip() and not line.strip().startswith("//")), "")
        written = "gles" if first.startswith("#version 300 es") else "gl" if first.startswith("#version 330") else None
        if written is not None and written != api:
            raise PhongpackError(f"{path}: api: {api!r}, but {file.name} opens with {first!r} (the other API's)")
        files.append(file)
    interface = parse_interface({k: data[k] for k in ("uniforms", "attributes") if k in data}, f"{path}")
    shading = data.get("shading")
    if shading is not None and (not isinstance(shading, str) or shading not in VARIANTS):
        raise PhongpackError(f"{path}: shading: expected one of {', '.join(VARIANTS)}; got {shading!r}")
    record = data.get("export")
    compiled: dict[str, str] = {}
    if isinstance(record, Mapping) and "output" in (record.get("options") or ()):
        compiled = {k: str(record.get(k, default)) for k, default in (("tone_map", "none"), ("encoding", "linear"))}
    spec = files_spec(files[0], files[1], shading=shading, interface=interface)
    return replace(spec, compiled=compiled), api
