"""phongpack: drop-in GLSL lighting shaders and a headless harness that proves them.

The public API::

    import phongpack
    r = phongpack.Renderer(backend="auto")
    image = r.render("models/sphere_low.obj", phongpack.load_scene("scene.toml"), shading="phong")
    # image: (H, W, 4) float32, unclamped linear RGB, alpha = coverage, row 0 at the top

The package is layered; each layer imports only those below it:

- ``phongpack.model``: scene files, meshes and materials, the camera, the resolved frame;
- ``phongpack.reference``: visibility by ray casting and the float64 oracle (no GL);
- ``phongpack.gl``: contexts (EGL, OSMesa), shader sources and programs, the renderer, the ID pass;
- ``phongpack.verify``: metrics and pictures, check, baselines, regress, compare, reports;
- ``phongpack.cli`` and ``phongpack.pytest_plugin`` on top.

The names below are imported on first use, so ``import phongpack`` (and the command line's
``--help``) loads neither NumPy nor OpenGL.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: Public name -> the module that defines it.
_EXPORTS = {
    "Camera": "model.scene", "Light": "model.scene", "Material": "model.scene", "Scene": "model.scene",
    "Environment": "model.scene",
    "load_scene": "model.scene", "LoadedMesh": "model.meshes", "load_mesh": "model.meshes",
    "Renderer": "gl.renderer", "PhongpackError": "errors",
}
_MODULES = {"oracle": "reference.oracle"}

__all__ = sorted([*_EXPORTS, *_MODULES, "__version__"])

if TYPE_CHECKING:  # pragma: no cover
    from .errors import PhongpackError
    from .gl.renderer import Renderer
    from .model.meshes import LoadedMesh, load_mesh
    from .model.scene import Camera, Environment, Light, Material, Scene, load_scene
    from .reference import oracle


def __getattr__(name: str) -> Any:
    """PEP 562: import a public name's module the first time the name is asked for."""
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    elif name in _MODULES:
        value = importlib.import_module(f".{_MODULES[name]}", __name__)
    else:
        raise AttributeError(f"module 'phongpack' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The public names (``dir(phongpack)``, tab completion), loaded or not."""
    return list(__all__)
