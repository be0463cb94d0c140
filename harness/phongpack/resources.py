"""Where the pack's own files are: the shader sources and the bundled models.

A wheel carries them inside the package (``phongpack/glsl``, ``phongpack/models``; see
pyproject.toml); a source checkout, editable install included, has them at the top of the
repository (``glsl/``, ``models/``), beside ``harness/``.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
_CHECKOUT = _PACKAGE.parents[1]


def _locate(name: str, marker: str) -> Path:
    """The packaged folder ``name`` if it holds ``marker``, else the checkout's."""
    packaged = _PACKAGE / name
    return packaged if (packaged / marker).is_file() else _CHECKOUT / name


def glsl_dir() -> Path:
    """The shipped shader sources (holding gouraud.vert ... and chunks/)."""
    return _locate("glsl", "phong.frag")


def models_dir() -> Path:
    """The bundled meshes (sphere_low.obj, sphere_high.obj, torus.obj, cube.obj, quad.obj)."""
    return _locate("models", "sphere_low.obj")
