"""docs/shaders.md shows the C example's marked regions once each, inside their fenced blocks
(tests/test_example_c.py checks each block equals its region)."""

from __future__ import annotations

from pathlib import Path

from test_example_c import DOCS, SOURCE, source_regions


def test_each_region_appears_once_and_only_in_its_block():
    docs = DOCS.read_text()
    for name, body in source_regions(SOURCE.read_text()).items():
        fenced = f"<!-- examples/c/phongpack_example.c [docs:{name}] -->\n```c\n{body}```"
        assert docs.count(body) == 1, f"region {name} appears {docs.count(body)} times in {Path(DOCS).name}"
        assert fenced in docs, f"region {name} is not inside its fenced block"
    # No stray half of a code block: fences pair up.
    assert docs.count("```") % 2 == 0
