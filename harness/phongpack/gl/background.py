"""The environment drawn behind the model: the sources of the background pass.

A triangle over the whole viewport on the far plane samples the environment along the camera
ray through each pixel centre, d = (P V)^-1 (x_ndc, y_ndc, 1, 1) - e (dehomogenised), the ray
:func:`phongpack.reference.visibility.pixel_rays` casts; alpha stays 0 (no surface). On OpenGL
ES the texts open with the 300 es lines the shaders ship with.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from ..resources import glsl_dir
from .shaders import for_api, resolve_includes

_HERE = Path(__file__).resolve().parent


@lru_cache(maxsize=2)
def sources(api: str = "gl") -> tuple[str, str]:
    """The background pass's vertex and fragment texts for ``api`` ("gl", "gles")."""
    root = glsl_dir()
    return tuple(for_api(resolve_includes(_HERE / name, line_directives=False, root=root), api,
                         line_directives=False).text
                 for name in ("background.vert", "background.frag"))
