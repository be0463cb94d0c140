"""Equality and hashing by value for the model's frozen dataclasses, whose fields hold NumPy arrays.

A dataclass's generated ``__eq__`` compares its fields as a tuple, and a tuple holding arrays
asks ``bool(array == array)``, which raises for arrays of more than one element; its
generated ``__hash__`` hashes the arrays, which are unhashable. :class:`ValueObject` instead
compares arrays with :func:`numpy.array_equal` (shape and values; ``[1, 0, 0]`` equals
``[1.0, 0.0, 0.0]``) and hashes their values as float64, so equal objects hash alike.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np


def values_equal(a: Any, b: Any) -> bool:
    """Whether ``a`` and ``b`` hold the same values: arrays by shape and values, dataclasses
    field by field (those with ``compare=True``), tuples and lists item by item, the rest by ``==``."""
    if a is b:
        return True
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.shape == b.shape
                and bool(np.array_equal(a, b)))
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        return type(a) is type(b) and all(values_equal(getattr(a, f.name), getattr(b, f.name))
                                          for f in dataclasses.fields(a) if f.compare)
    if isinstance(a, (tuple, list)):
        return type(a) is type(b) and len(a) == len(b) and all(values_equal(x, y) for x, y in zip(a, b))
    return bool(a == b)


def value_hash(value: Any) -> int:
    """A hash that :func:`values_equal` values share."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "biuf":
            # float64 so that [1, 0, 0] and [1.0, 0.0, 0.0] agree; + 0.0 makes -0.0 into 0.0.
            return hash((value.shape, (np.asarray(value, dtype=np.float64) + 0.0).tobytes()))
        return hash((value.shape, value.dtype.str, value.tobytes()))
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return hash((type(value).__name__,) + tuple(value_hash(getattr(value, f.name))
                                                    for f in dataclasses.fields(value) if f.compare))
    if isinstance(value, (tuple, list)):
        return hash(tuple(value_hash(v) for v in value))
    return hash(value)


class ValueObject:
    """Base of a frozen dataclass (made with ``eq=False``) that compares and hashes by value."""

    __slots__ = ()

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return values_equal(self, other)

    def __hash__(self) -> int:
        return value_hash(self)
