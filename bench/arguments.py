"""The few command-line flags the check benchmarks take: ``--flag value value ...`` lists."""

from __future__ import annotations


def after(argv: list[str], flag: str) -> list[str] | None:
    """The values after ``flag`` in ``argv`` up to the next ``--`` flag, or None when it is absent."""
    if flag not in argv:
        return None
    values = []
    for item in argv[argv.index(flag) + 1:]:
        if item.startswith("--"):
            break
        values.append(item)
    return values
