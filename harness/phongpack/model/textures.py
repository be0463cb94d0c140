"""Colour maps as a model file gives them: sRGB-encoded 8-bit texels and GL wrap modes.

The texel layout follows the image file (row 0 is the image's top row, as Pillow reads it);
texture coordinates follow OpenGL's convention (v = 0 at the bottom of the image), which is
what trimesh returns for OBJ and glTF alike. The GL upload and the oracle's sampler both start
from this one array, so they cannot disagree about the data.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: GL wrap modes the harness knows, by their names in docs/oracle.md.
WRAP_MODES = ("repeat", "clamp", "mirror")


@dataclass(frozen=True, eq=False)
class Texture:
    """One colour map.

    pixels : (H, W, 4) uint8
        sRGB-encoded RGBA; row 0 is the top row of the image file.
    wrap_s, wrap_t : {"repeat", "clamp", "mirror"}
        GL_REPEAT, GL_CLAMP_TO_EDGE, GL_MIRRORED_REPEAT along u and v.
    source : str
        Where it came from (a file path or "<file>: baseColorTexture"), for messages.
    """

    pixels: np.ndarray
    wrap_s: str = "repeat"
    wrap_t: str = "repeat"
    source: str = ""

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) in texels."""
        return int(self.pixels.shape[1]), int(self.pixels.shape[0])
