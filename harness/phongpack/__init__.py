"""phongpack: drop-in GLSL lighting shaders and a headless harness that proves them.

The public API::

    import phongpack
    r = phongpack.Renderer(backend="auto")
    image = r.render("models/sphere_low.obj", phongpack.load_scene("scene.toml"), shading="phong")
    # image: (H, W, 4) float32, unclamped linear RGB, alpha = coverage, row 0 at the top
"""

from __future__ import annotations

from . import oracle
from .errors import PhongpackError
from .meshes import LoadedMesh, load_mesh
from .renderer import Renderer
from .scene import Camera, Light, Material, Scene, load_scene

__version__ = "0.1.0"

__all__ = [
    "Camera", "Light", "LoadedMesh", "Material", "PhongpackError", "Renderer", "Scene", "oracle",
    "__version__", "load_mesh", "load_scene",
]
