"""The shape of the code the house keeps: short functions below the verify layer, a renderer that
only draws, no raise-by-copy (other libraries' private names in one module: test_libprivate.py).

These fail when a change undoes them; what each stands for is in docs/harness.md ("What a new
option needs" and the layers).
"""

from __future__ import annotations

import ast
import re

import pytest

from conftest import ROOT

PACKAGE = ROOT / "harness" / "phongpack"


def functions(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield node.name, node.end_lineno - node.lineno + 1


@pytest.mark.parametrize("layer", ["model", "reference", "gl"])
def test_no_function_below_the_verify_layer_runs_over_80_lines(layer):
    long = [(path.name, name, length) for path in sorted((PACKAGE / layer).glob("*.py"))
            for name, length in functions(path) if length > 80]
    assert long == []


def test_the_renderer_module_stays_under_600_lines():
    assert len((PACKAGE / "gl" / "renderer.py").read_text().splitlines()) < 600


def test_no_error_is_raised_again_by_copying_its_type():
    # type(exc)(message) raises TypeError for an error class whose constructor takes other
    # arguments; errors.in_context keeps the class and its fields.
    hits = [str(path.relative_to(PACKAGE)) for path in PACKAGE.rglob("*.py")
            if re.search(r"raise type\(\w+\)\(", path.read_text())]
    assert hits == []


def test_every_module_is_in_the_layout_table():
    # docs/harness.md's table of the package names each module: a new one without a row fails.
    text = (ROOT / "docs" / "harness.md").read_text()
    listed = set(re.findall(r"`([a-z_]+\.py)`", text))
    modules = {p.name for p in (ROOT / "harness" / "phongpack").rglob("*.py") if p.name not in ("__init__.py", "__main__.py")}
    assert modules - listed == set()
