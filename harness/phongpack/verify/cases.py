"""Cases files: the TOML that lists what ``regress`` and ``check`` render.

A cases file holds ``[[cases]]`` tables (``name``, ``model``, optional ``scene``, ``shading``,
``specular``, ``size`` and tolerance overrides) and an optional ``[defaults]`` table of
tolerances and size. Paths are relative to the cases file. Every error names the file, the case
and the field.
"""

from __future__ import annotations

import difflib
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import PhongpackError
from ..model.variants import VARIANTS
from . import baselines as bl

CASE_KEYS = {"name", "model", "scene", "shading", "specular", "size"} | set(bl.Tolerances.KEYS)
DEFAULT_KEYS = {"size"} | set(bl.Tolerances.KEYS)


@dataclass(frozen=True)
class Case:
    """One regression case."""

    name: str
    model: Path
    scene: Path | None = None
    shading: str = "phong"
    specular: str | None = None
    size: tuple[int, int] | None = None
    tolerances: bl.Tolerances = field(default_factory=bl.Tolerances)


def _unknown(key: str, allowed: set[str], where: str) -> PhongpackError:
    close = difflib.get_close_matches(key, sorted(allowed), n=1)
    hint = f"; did you mean '{close[0]}'?" if close else f"; expected one of {', '.join(sorted(allowed))}"
    return PhongpackError(f"{where}.{key}: unknown key{hint}")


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
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise PhongpackError(f"{path}: cases file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise PhongpackError(f"{path}: cannot read cases file ({getattr(exc, 'strerror', None) or exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise PhongpackError(f"{path}: not valid TOML: {exc}") from None
    for key in data:
        if key not in ("cases", "defaults"):
            raise _unknown(key, {"cases", "defaults"}, str(path))
    defaults = data.get("defaults", {})
    if not isinstance(defaults, dict):
        raise PhongpackError(f"{path}: defaults: expected a table")
    for key in defaults:
        if key not in DEFAULT_KEYS:
            raise _unknown(key, DEFAULT_KEYS, f"{path}: defaults")
    base_tol = bl.Tolerances().with_overrides({k: v for k, v in defaults.items() if k != "size"}, f"{path}: defaults")
    base_size = _size(defaults["size"], f"{path}: defaults.size") if "size" in defaults else None
    raw = data.get("cases")
    if not isinstance(raw, list) or not raw:
        raise PhongpackError(f"{path}: expected at least one [[cases]] table")
    cases, seen = [], {}
    for i, item in enumerate(raw):
        where = f"{path}: cases[{i}]"
        if not isinstance(item, dict):
            raise PhongpackError(f"{where}: expected a table")
        for key in item:
            if key not in CASE_KEYS:
                raise _unknown(key, CASE_KEYS, where)
        name = item.get("name")
        if not isinstance(name, str) or not bl.NAME_RE.match(name):
            raise PhongpackError(f"{where}.name: expected a name of letters, digits, '.', '_' or '-'; got {name!r}")
        where = f"{path}: case {name!r}"
        if name in seen:
            raise PhongpackError(f"{where}: duplicate name (cases[{seen[name]}] and cases[{i}])")
        seen[name] = i
        if not isinstance(item.get("model"), str):
            raise PhongpackError(f"{where}.model: required (a mesh path relative to the cases file)")
        model = path.parent / item["model"]
        if not model.is_file():
            raise PhongpackError(f"{where}.model: {model} not found")
        scene = None
        if "scene" in item:
            if not isinstance(item["scene"], str):
                raise PhongpackError(f"{where}.scene: expected a path string")
            scene = path.parent / item["scene"]
            if not scene.is_file():
                raise PhongpackError(f"{where}.scene: {scene} not found")
        shading = item.get("shading", "phong")
        if shading not in VARIANTS:
            raise PhongpackError(f"{where}.shading: expected one of {', '.join(VARIANTS)}; got {shading!r}")
        specular = item.get("specular")
        if specular not in (None, "phong", "blinn"):
            raise PhongpackError(f"{where}.specular: expected phong or blinn; got {specular!r}")
        size = _size(item["size"], f"{where}.size") if "size" in item else base_size
        tol = base_tol.with_overrides({k: v for k, v in item.items() if k in bl.Tolerances.KEYS}, where)
        cases.append(Case(name=name, model=model, scene=scene, shading=shading, specular=specular, size=size,
                          tolerances=tol))
    return cases
