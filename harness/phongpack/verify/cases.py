"""Cases files: the TOML that lists what ``regress`` and ``check`` render.

A cases file holds ``[[cases]]`` tables (``name``, ``model``, optional ``scene``, ``size``,
tolerance overrides, and the program: ``shading`` and ``specular`` for a variant of the shader
folder, or ``vertex`` and ``fragment`` files of your own, with ``uniforms`` of your own), an
optional ``[defaults]`` table with the same keys but ``name`` and ``model``, and an optional
``[program]`` table (``[program.uniforms]``, ``[program.attributes]``) with your names for our
uniforms and attributes. Paths are relative to the cases file. Every error names the file, the
case and the field.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import PhongpackError, opt, in_context
from ..model.program import ProgramSpec, infer_shading, parse_interface, parse_uniform_values, read_toml
from ..model.variants import VARIANTS
from . import baselines as bl

#: Keys that choose the program (a case's, or the defaults' for every case).
PROGRAM_KEYS = {"shading", "specular", "vertex", "fragment", "uniforms", "program"}
CASE_KEYS = {"name", "model", "scene", "size"} | PROGRAM_KEYS | set(bl.Tolerances.KEYS)
DEFAULT_KEYS = {"size", "scene", "api"} | PROGRAM_KEYS | set(bl.Tolerances.KEYS)
TOP_KEYS = {"cases", "defaults", "program", "baselines"}
BASELINES_KEYS = {"per_renderer", "reference", "cross"}


@dataclass(frozen=True)
class BaselineSettings:
    """The ``[baselines]`` table: one set of baselines per GL renderer (``per_renderer``), the
    renderer key whose set a renderer without one of its own is compared with (``reference``),
    and the gates that comparison uses over each case's own (``cross``: tolerance keys)."""

    per_renderer: bool = False
    reference: str = "llvmpipe"
    cross: dict = field(default_factory=dict)


def load_baseline_settings(path: str | Path) -> BaselineSettings:
    """The cases file's ``[baselines]`` table (every key optional; none: one set, as ever)."""
    path = Path(path)
    table = read_toml(path, "cases file").get("baselines", {})
    where = f"{path}: baselines"
    _keys(table, BASELINES_KEYS, where)
    per = table.get("per_renderer", False)
    if not isinstance(per, bool):
        raise PhongpackError(f"{where}.per_renderer: expected true or false; got {per!r}")
    reference = table.get("reference", "llvmpipe")
    if not isinstance(reference, str) or not bl.KEY_RE.match(reference):
        raise PhongpackError(f"{where}.reference: expected a renderer key (lower-case letters, digits and '-'); "
                             f"got {reference!r}")
    cross = table.get("cross", {})
    if not isinstance(cross, dict):
        raise PhongpackError(f"{where}.cross: expected a table of gates")
    bl.Tolerances().with_overrides(cross, f"{where}.cross")  # validated here; applied over each case's
    if (reference != "llvmpipe" or cross) and not per:
        raise PhongpackError(f"{where}: reference and cross are used only with per_renderer = true")
    return BaselineSettings(per_renderer=per, reference=reference, cross=dict(cross))


@dataclass(frozen=True)
class Case:
    """One case of a cases file: a model, a scene, a size, the program and the tolerances."""

    name: str
    model: Path
    scene: Path | None = None
    program: ProgramSpec = field(default_factory=ProgramSpec)
    size: tuple[int, int] | None = None
    tolerances: bl.Tolerances = field(default_factory=bl.Tolerances)
    api: str | None = None  # the client API its program is for (a program table's, or [defaults] api)

    @property
    def shading(self) -> str | None:
        """The variant drawn, or the equation the case's files implement (None: not said)."""
        return self.program.shading

    @property
    def specular(self) -> str | None:
        """The highlight override of a variant (None: the variant's own)."""
        return self.program.specular


def _unknown(key: str, allowed: set[str], where: str) -> PhongpackError:
    close = difflib.get_close_matches(key, sorted(allowed), n=1)
    hint = f"; did you mean '{close[0]}'?" if close else f"; expected one of {', '.join(sorted(allowed))}"
    return PhongpackError(f"{where}.{key}: unknown key{hint}")


def _keys(table, allowed: set[str], where: str) -> dict:
    """``table``, after checking it is a table whose keys are all ``allowed`` (did-you-mean on a typo)."""
    if not isinstance(table, dict):
        raise PhongpackError(f"{where}: expected a table")
    for key in table:
        if key not in allowed:
            raise _unknown(key, allowed, where)
    return table


def _size(value, where: str) -> tuple[int, int]:
    """``[W, H]`` or ``"WxH"`` with positive integers."""
    if isinstance(value, str) and "x" in value:
        parts = value.lower().split("x")
        if len(parts) == 2 and all(p.strip().isdigit() for p in parts):
            value = [int(p) for p in parts]
    if (not isinstance(value, list) or len(value) != 2
            or not all(isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= 16384 for v in value)):
        raise PhongpackError(f"{where}: expected [W, H] or \"WxH\" with integers from 1 to 16384; got {value!r}")
    return value[0], value[1]


def load_cases(path: str | Path) -> list[Case]:
    """Parse and validate a cases file; every error names the case and field."""
    path = Path(path)
    data = read_toml(path, "cases file")
    for key in data:
        if key not in TOP_KEYS:
            raise _unknown(key, TOP_KEYS, str(path))
    interface = parse_interface(data.get("program"), f"{path}: program")
    defaults = _keys(data.get("defaults", {}), DEFAULT_KEYS, f"{path}: defaults")
    tol_keys = set(bl.Tolerances.KEYS)
    base_tol = bl.Tolerances().with_overrides({k: v for k, v in defaults.items() if k in tol_keys}, f"{path}: defaults")
    base_size = _size(defaults["size"], f"{path}: defaults.size") if "size" in defaults else None
    base_scene = _file(path, defaults, "scene", f"{path}: defaults") if "scene" in defaults else None
    base_uniforms = parse_uniform_values(defaults.get("uniforms"), f"{path}: defaults.uniforms")
    base_api = defaults.get("api")
    if base_api is not None and base_api not in ("gl", "gles"):
        raise PhongpackError(f"{path}: defaults.api: expected gl or gles; got {base_api!r}")
    raw = data.get("cases")
    if not isinstance(raw, list) or not raw:
        raise PhongpackError(f"{path}: expected at least one [[cases]] table")
    cases, seen = [], {}
    for i, item in enumerate(raw):
        where = f"{path}: cases[{i}]"
        _keys(item, CASE_KEYS, where)
        name = item.get("name")
        if not isinstance(name, str) or not bl.NAME_RE.match(name):
            raise PhongpackError(f"{where}.name: expected a name of letters, digits, '.', '_' or '-'; got {name!r}")
        where = f"{path}: case {name!r}"
        if name in seen:
            raise PhongpackError(f"{where}: duplicate name (cases[{seen[name]}] and cases[{i}])")
        seen[name] = i
        if not isinstance(item.get("model"), str):
            raise PhongpackError(f"{where}.model: required (a mesh path relative to the cases file)")
        model = _file(path, item, "model", where)
        scene = _file(path, item, "scene", where) if "scene" in item else base_scene
        uniforms = {**base_uniforms, **parse_uniform_values(item.get("uniforms"), f"{where}.uniforms")}
        merged = {k: v for k, v in defaults.items() if k != "api"}
        if "program" in item:  # a case's own program replaces the defaults' files, and files the defaults' table
            merged = {k: v for k, v in merged.items() if k not in ("vertex", "fragment", "specular")}
        elif "vertex" in item or "fragment" in item:
            merged.pop("program", None)
        merged |= item
        program, api = _program(path, merged, "vertex" in item or "fragment" in item or "program" in item,
                                interface, uniforms, where)
        if api is not None and base_api is not None and api != base_api:
            raise PhongpackError(f"{where}.program: its table is for api {api!r}, the defaults' api is {base_api!r}")
        size = _size(item["size"], f"{where}.size") if "size" in item else base_size
        tol = base_tol.with_overrides({k: v for k, v in item.items() if k in tol_keys}, where)
        cases.append(Case(name=name, model=model, scene=scene, program=program, size=size, tolerances=tol,
                          api=api or base_api))
    return cases


def _file(cases_file: Path, table: dict, key: str, where: str) -> Path:
    """``table[key]``, a path relative to the cases file that must exist."""
    value = table[key]
    if not isinstance(value, str) or not value:
        raise PhongpackError(f"{where}.{key}: expected a path string (relative to the cases file)")
    target = cases_file.parent / value
    if not target.is_file():
        raise PhongpackError(f"{where}.{key}: {target} not found")
    return target


def _program(cases_file: Path, merged: dict, own_files: bool, interface, uniforms: dict,
             where: str) -> tuple[ProgramSpec, str | None]:
    """The case's program from its keys over the defaults' (files when either names them, a
    program table when ``program`` does), and the API a program table says it is for."""
    if "program" in merged:
        from dataclasses import replace

        from ..model.program import load_program_table

        origin = where if own_files else f"{cases_file}: defaults"
        clash = sorted(k for k in ("vertex", "fragment", "specular") if k in merged)
        if clash:
            raise PhongpackError(f"{origin}.program: a program table names the files and their names; "
                                 f"remove {clash[0]}")
        if interface.uniforms or interface.attributes:
            raise PhongpackError(f"{cases_file}: program: the [program] names are in the program table "
                                 f"{merged['program']}; remove the [program] table")
        table = _file(cases_file, merged, "program", origin)
        spec, api = load_program_table(table)
        shading = merged.get("shading", spec.shading)
        if shading is not None and shading not in VARIANTS:
            raise PhongpackError(f"{where}.shading: expected one of {', '.join(VARIANTS)}; got {shading!r}")
        return replace(spec, shading=shading, uniforms=uniforms), api
    return _program_of_keys(cases_file, merged, own_files, interface, uniforms, where), None


def _program_of_keys(cases_file: Path, merged: dict, own_files: bool, interface, uniforms: dict,
                     where: str) -> ProgramSpec:
    """A case's variant, or its two files, from its own keys."""
    shading = merged.get("shading")
    if shading is not None and shading not in VARIANTS:
        raise PhongpackError(f"{where}.shading: expected one of {', '.join(VARIANTS)}; got {shading!r}")
    specular = merged.get("specular")
    if specular not in (None, "phong", "blinn"):
        raise PhongpackError(f"{where}.specular: expected phong or blinn; got {specular!r}")
    if "vertex" in merged or "fragment" in merged:
        origin = where if own_files else f"{cases_file}: defaults"
        for key in ("vertex", "fragment"):
            if key not in merged:
                other = "fragment" if key == "vertex" else "vertex"
                raise PhongpackError(f"{origin}.{key}: required with {other} (a program is two files)")
        vertex = _file(cases_file, merged, "vertex", origin)
        fragment = _file(cases_file, merged, "fragment", origin)
        if specular is not None:
            raise PhongpackError(f"{where}.specular: a program given by files fixes its own highlight; "
                                 f"say which equation it implements with shading")
        return ProgramSpec(shading=shading or infer_shading(fragment), vertex=vertex, fragment=fragment,
                           interface=interface, uniforms=uniforms)
    return ProgramSpec(shading=shading or "phong", specular=specular, interface=interface, uniforms=uniforms)


def cases_api(cases: list[Case], given: str | None, where: str) -> str:
    """The client API a run of ``cases`` takes: ``given`` (the caller's, e.g. --api), else the one
    the cases' program tables or [defaults] api say, else "gl". A case for another API than the
    run's is one error naming it (a run draws on one context)."""
    said = {case.api for case in cases if case.api is not None}
    api = given or (said.pop() if len(said) == 1 else None)
    if api is None and said:
        first = next(c for c in cases if c.api == "gl"), next(c for c in cases if c.api == "gles")
        raise PhongpackError(f"{where}: case {first[0].name!r} is for api 'gl' and case {first[1].name!r} for 'gles'; "
                             f"a run draws on one API: give {opt('api')} and cases of that API")
    api = api or "gl"
    for case in cases:
        if case.api is not None and case.api != api:
            raise PhongpackError(f"{where}: case {case.name!r}: its program is for api {case.api!r}, the run is "
                                 f"{api!r} ({opt('api')})")
    return api


def resolve_case(renderer, case: Case):
    """The case's (LoadedMesh, Frame) on ``renderer``: its scene at its size, its model.

    The renderer keeps each model file loaded, and its GPU buffers with it, for the next case
    that draws it (a suite draws each model in several variants; :mod:`phongpack.gl.meshcache`).
    Errors name the case.
    """
    from ..model.scene import Scene, load_scene

    try:
        scene = load_scene(case.scene) if case.scene else Scene()
        if case.size:
            scene = scene.with_size(*case.size)
        return renderer.resolve(case.model, scene)
    except PhongpackError as exc:
        # The message unspelled (its option markers kept): a worker process of ``jobs`` knows no
        # flag spelling, the process that prints it does.
        raise in_context(exc, f"case {case.name!r}: ") from None
