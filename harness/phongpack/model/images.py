"""Opening image files with Pillow, every way it can fail worded once.

The environment's face and equirectangular images are opened twice: their headers when the
scene loads (:func:`phongpack.model.scene.image_size`), their texels when the environment is
built (:mod:`phongpack.reference.environment`). Both go through :func:`opened_image`, so a file
that is not an image, one too large for Pillow, and one whose data cannot be read (truncated,
corrupt) read the same in both messages.
"""

from __future__ import annotations

import warnings
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator


class ImageProblem(Exception):
    """Why Pillow could not open or decode an image: ``kind`` is "not-image", "too-large" or
    "unreadable"; ``detail`` is Pillow's or the system's words (may be empty)."""

    def __init__(self, kind: str, detail: str = "") -> None:
        super().__init__(kind)
        self.kind = kind
        self.detail = detail

    def describe(self, what: str | None = None) -> str:
        """The problem in words, of ``what`` (e.g. "cube face +z"; None: an image)."""
        if self.kind == "not-image":
            return (f"{what} is " if what else "") + "not an image Pillow can read (expected PNG, JPEG or another image format)"
        if self.kind == "too-large":
            return (f"{what} " if what else "") + f"too large for Pillow to read ({self.detail})"
        return f"cannot read {what or 'image'} ({self.detail})"


@contextmanager
def opened_image(path: str | Path) -> Iterator["object"]:
    """A PIL image of ``path``, open for the ``with`` body; ImageProblem when it cannot be
    opened or when the body's decoding fails.

    Pillow's warning for images past about 89 million pixels is silenced: a 16k environment is
    what was asked for, and a warning on stderr would break the one-line error rule; past its
    refusal size it is a "too-large" problem.
    """
    from PIL import Image, UnidentifiedImageError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(path) as picture:
                yield picture
    except Image.DecompressionBombError as exc:
        raise ImageProblem("too-large", str(exc)) from None
    except (UnidentifiedImageError, SyntaxError, ValueError):
        raise ImageProblem("not-image") from None
    except OSError as exc:
        # A file whose header reads but whose data does not (truncated, corrupt) has no errno:
        # Pillow's own words say what went wrong.
        raise ImageProblem("unreadable", exc.strerror or str(exc) or type(exc).__name__) from None
