"""The other libraries' private names phongpack reads (phongpack.libprivate) are still there and
mean what phongpack takes them to mean: a library upgrade that moves one fails here, by name."""

from __future__ import annotations

import argparse
import ast
from pathlib import Path


from phongpack import libprivate


PACKAGE = Path(libprivate.__file__).resolve().parent


def test_moderngl_loader_and_released(renderer):
    loader = libprivate.moderngl_loader(renderer.ctx)
    assert loader is not None and loader.load_opengl_function("glTexParameteri") != 0
    with renderer.ctx:
        buffer = renderer.ctx.buffer(b"1234")
        assert libprivate.moderngl_released(renderer.ctx) is False and libprivate.moderngl_released(buffer) is False
        buffer.release()
    assert libprivate.moderngl_released(buffer) is True


def test_argparse_actions_and_subcommands():
    parser = argparse.ArgumentParser()
    parser.add_argument("--top")
    sub = parser.add_subparsers()
    child = sub.add_parser("run")
    child.add_argument("--size", dest="size")
    assert [a.dest for a in libprivate.argparse_actions(child) if a.option_strings] == ["help", "size"]
    (choices,) = libprivate.argparse_subcommands(parser)
    assert choices == {"run": child}
    assert list(libprivate.argparse_subcommands(child)) == []


def test_no_other_module_reads_those_names():
    names = {"_cache", "mglo", "_context", "_actions", "_SubParsersAction"}
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.name == "libprivate.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and node.attr in names and not (
                    isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")):
                found.append(f"{path.relative_to(PACKAGE)}:{node.lineno}: .{node.attr}")
    assert found == [], found
