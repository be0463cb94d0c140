"""Shards: one deterministic share of a suite, so that several machines run one suite between them.

A shard is written ``I/N`` (shard I of N, 1 <= I <= N). A case (or a pytest test) belongs to
the shard given by its name alone: the first 8 bytes of SHA-256 of the name (UTF-8), read as a
big-endian integer, modulo N, plus one. So the split is the same on every machine, Python
version and run (unlike ``hash()``, which is salted per process), every name is in exactly one
shard of N, and adding or removing a case never moves another one. Shards are not balanced
exactly: with few cases per shard, one may hold several more than another, or none.

This module imports only the standard library: the pytest plugin uses it at collection time.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass
from typing import Callable, Iterable, TypeVar

from ..errors import PhongpackError, opt

T = TypeVar("T")

_SHARD_RE = re.compile(r"\s*(\d+)\s*/\s*(\d+)\s*")
EXPECTED = "expected I/N, shard I of N with whole numbers 1 <= I <= N (e.g. 2/4)"


@dataclass(frozen=True)
class Shard:
    """Shard ``index`` of ``count`` (both from 1)."""

    index: int
    count: int

    def __str__(self) -> str:
        return f"{self.index}/{self.count}"

    def holds(self, name: str) -> bool:
        """Whether the case or test called ``name`` belongs to this shard."""
        return shard_of(name, self.count) == self.index


def parse_shard(text: str, flag: str | None = None) -> Shard:
    """``"2/4"`` -> Shard(2, 4); PhongpackError naming ``flag`` (default: the shard option as the
    caller spells it) and what is expected otherwise."""
    flag = flag or opt("shard")
    match = _SHARD_RE.fullmatch(text) if isinstance(text, str) else None
    if match is None:
        raise PhongpackError(f"{flag}: {EXPECTED}; got {text!r}")
    index, count = int(match.group(1)), int(match.group(2))
    if count < 1:
        raise PhongpackError(f"{flag}: {EXPECTED}; got {text!r} (N must be at least 1)")
    if not 1 <= index <= count:
        raise PhongpackError(f"{flag}: {EXPECTED}; got {text!r} (I must be from 1 to {count})")
    return Shard(index, count)


def shard_of(name: str, count: int) -> int:
    """The shard (1 to ``count``) that ``name`` belongs to: sha256(name)[:8] mod count, plus one."""
    if count < 1:
        raise ValueError(f"count: expected at least 1; got {count}")
    digest = hashlib.sha256(name.encode("utf-8")).digest()
    return int.from_bytes(digest[:8], "big") % count + 1


def select(items: Iterable[T], shard: Shard | None, name: Callable[[T], str]) -> list[T]:
    """The items of ``shard`` (all of them when it is None), in their order; ``name`` gives an item's name."""
    if shard is None:
        return list(items)
    return [item for item in items if shard.holds(name(item))]
