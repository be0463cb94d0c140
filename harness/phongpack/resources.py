"""Where the pack's own files are: the shader sources and the bundled models.

A wheel carries them inside the package (``phongpack/glsl``, ``phongpack/models``; see
pyproject.toml); a source checkout, editable install included, has them at the top of the
repository (``glsl/``, ``models/``), beside ``harness/``.
"""

from __future__ import annotations

from pathlib import Path

# The bundled shading meshes (analytic normals, no materials).
SHADING_MODELS = ("cube.obj", "quad.obj", "sphere_high.obj", "sphere_low.obj", "torus.obj")
# The bundled assets that look as their files say: a texture, vertex colours, two MTL
# materials, a glTF node hierarchy with maps (models/make_models.py describes each).
APPEARANCE_MODELS = ("checker.obj", "colored.ply", "two_materials.obj", "scene.glb")
# What ``compare`` and ``make demo`` draw by default. models/ also holds files that exercise
# the loader's errors and warnings; those are drawn only when named.
DEMO_MODELS = SHADING_MODELS + APPEARANCE_MODELS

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
    """The bundled models: ``SHADING_MODELS`` and the assets described in models/make_models.py."""
    return _locate("models", "sphere_low.obj")
