"""The only place phongpack reads other libraries' private names, each behind one function.

Each is something the library offers no public way to ask, and tests/test_libprivate.py fails
(naming the function) when a new version of the library moves it, so an upgrade breaks a test
and not a user's run. The libraries are imported where a function is called, not here.

- moderngl: the GL loader a context loads its entry points through (``ctx.mglo._context``:
  glcontext's, or phongpack's OSMesa loader), for a GL call moderngl does not wrap; and whether
  an object was released (its ``mglo`` is then a ``moderngl.InvalidObject``).
- argparse: a parser's actions and its subcommands (``parser._actions``,
  ``argparse._SubParsersAction``), to name the flag that sets an option in a message.
"""

from __future__ import annotations

from typing import Any, Iterator


def moderngl_loader(ctx: Any) -> Any | None:
    """The object ``ctx`` (a moderngl.Context) loads GL entry points through (it has
    ``load_opengl_function(name) -> address``), or None."""
    return getattr(getattr(ctx, "mglo", None), "_context", None)


def moderngl_released(obj: Any) -> bool:
    """Whether ``obj`` (a moderngl Context, Texture, Buffer, ...) has been released."""
    import moderngl

    return isinstance(obj.mglo, moderngl.InvalidObject)


def argparse_actions(parser: Any) -> list:
    """Every action of ``parser`` (an argparse.ArgumentParser): its options and positionals."""
    return list(parser._actions)


def argparse_subcommands(parser: Any) -> Iterator[dict]:
    """The ``{name: subparser}`` map of each subcommands action of ``parser``."""
    import argparse

    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            yield action.choices
