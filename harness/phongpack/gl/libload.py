"""Loading a shared library by the first of several names that opens (the GL loaders' search)."""

from __future__ import annotations

import ctypes


def load_first(names: list[str], label: str) -> ctypes.CDLL:
    """The first of ``names`` that ``ctypes.CDLL`` opens; OSError naming ``label`` and every
    distinct reason when none does."""
    errors = []
    for name in names:
        try:
            return ctypes.CDLL(name)
        except OSError as exc:
            errors.append(str(exc))
    raise OSError(f"{label} not found (" + "; ".join(dict.fromkeys(errors)) + ")")
