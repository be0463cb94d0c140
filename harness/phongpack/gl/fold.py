"""The preprocessor conditionals of a shader text resolved: what a copy with its options fixed reads.

:func:`fold` runs the part of the GLSL preprocessor the pack's sources use over a text whose
includes are resolved and whose option defines have their values (``shaders.apply_defines``):
object-like ``#define NAME value`` macros, ``#undef``, and ``#if``/``#ifdef``/``#ifndef``/
``#elif``/``#else``/``#endif`` with integer expressions of macros, ``defined``, ``!``, ``&&``,
``||``, comparisons and arithmetic. It keeps the lines of the branches taken and drops the
directives and every ``#define`` whose name no kept line uses (the options, once decided); what
the compiler sees of the rest is unchanged, so the folded program computes what the unfolded
one computes. As GLSL requires, a name in a conditional that is no macro is an error.
"""

from __future__ import annotations

import re

from ..errors import ShaderError

_DIRECTIVE = re.compile(r"^\s*#\s*(\w+)\s*(.*?)\s*$")
_WORD = re.compile(r"\b[A-Za-z_]\w*\b")


def _strip_comment(text: str) -> str:
    """A directive's text without a trailing // or /* */ comment."""
    text = re.sub(r"/\*.*?\*/", " ", text)
    return text.split("//", 1)[0].strip()


_TOKEN = re.compile(r"\s*(?:(0[xX][0-9a-fA-F]+|[0-9]+)[uU]?|(&&|\|\||<<|>>|<=|>=|==|!=|[-+*/%<>&^|!~()])|(\S))")
#: Binary operators by precedence, loosest first (C's, which the GLSL preprocessor follows).
_BINARY = [("||",), ("&&",), ("|",), ("^",), ("&",), ("==", "!="), ("<", ">", "<=", ">="), ("<<", ">>"),
           ("+", "-"), ("*", "/", "%")]


def _tokens(text: str, where: str, expression: str) -> list[str]:
    out, pos = [], 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:
            break
        if m.group(3) is not None:
            raise ShaderError(f"{where}: #if {expression}: {m.group(3)!r} is not part of an integer expression")
        out.append(m.group(1) if m.group(1) is not None else m.group(2))
        pos = m.end()
    return out


def _apply(op: str, a: int, b: int, where: str) -> int:
    if op in ("/", "%"):
        if b == 0:
            raise ShaderError(f"{where}: division by zero in #if")
        quotient = abs(a) // abs(b) * (1 if (a < 0) == (b < 0) else -1)  # C truncates towards zero
        return quotient if op == "/" else a - b * quotient
    return {"||": lambda: int(bool(a) or bool(b)), "&&": lambda: int(bool(a) and bool(b)), "|": lambda: a | b,
            "^": lambda: a ^ b, "&": lambda: a & b, "==": lambda: int(a == b), "!=": lambda: int(a != b),
            "<": lambda: int(a < b), ">": lambda: int(a > b), "<=": lambda: int(a <= b), ">=": lambda: int(a >= b),
            "<<": lambda: a << b, ">>": lambda: a >> b, "+": lambda: a + b, "-": lambda: a - b,
            "*": lambda: a * b}[op]()


def evaluate(expression: str, macros: dict[str, str], where: str = "shader") -> int:
    """The integer value of an #if expression under ``macros`` (name -> replacement text), by
    the C preprocessor's rules (precedence, 0/1 truth values, division towards zero)."""
    text = re.sub(r"\bdefined\s*\(\s*(\w+)\s*\)|\bdefined\s+(\w+)",
                  lambda m: "1" if (m.group(1) or m.group(2)) in macros else "0", expression)
    for _ in range(32):  # expand macros until none is left (a macro may name others)
        expanded = _WORD.sub(lambda m: f"({macros[m.group(0)]})" if m.group(0) in macros else m.group(0), text)
        if expanded == text:
            break
        text = expanded
    else:
        raise ShaderError(f"{where}: #if {expression}: macros expand without end")
    unknown = sorted(set(_WORD.findall(text)))
    if unknown:
        raise ShaderError(f"{where}: #if {expression}: {', '.join(unknown)} is no macro (GLSL refuses an undefined name)")
    tokens = _tokens(text, where, expression)
    pos = 0

    def unary() -> int:
        nonlocal pos
        if pos >= len(tokens):
            raise ShaderError(f"{where}: #if {expression}: the expression ends too soon")
        token = tokens[pos]
        pos += 1
        if token in ("!", "~", "-", "+"):
            value = unary()
            return {"!": int(not value), "~": ~value, "-": -value, "+": value}[token]
        if token == "(":
            value = binary(0)
            if pos >= len(tokens) or tokens[pos] != ")":
                raise ShaderError(f"{where}: #if {expression}: a ( without its )")
            pos += 1
            return value
        if token[0].isdigit():
            return int(token, 16) if token[:2] in ("0x", "0X") else int(token, 8) if len(token) > 1 and token[0] == "0" \
                else int(token)
        raise ShaderError(f"{where}: #if {expression}: unexpected {token!r}")

    def binary(level: int) -> int:
        nonlocal pos
        if level == len(_BINARY):
            return unary()
        value = binary(level + 1)
        while pos < len(tokens) and tokens[pos] in _BINARY[level]:
            op = tokens[pos]
            pos += 1
            value = _apply(op, value, binary(level + 1), where)
        return value

    value = binary(0)
    if pos != len(tokens):
        raise ShaderError(f"{where}: #if {expression}: unexpected {tokens[pos]!r}")
    return value


def _ends_in_comment(line: str, inside: bool) -> bool:
    """Whether a /* */ comment is open at the end of ``line`` (``inside``: open at its start)."""
    k = 0
    while k < len(line):
        if inside:
            end = line.find("*/", k)
            if end < 0:
                return True
            inside, k = False, end + 2
        elif line.startswith("//", k):
            return False
        elif line.startswith("/*", k):
            inside, k = True, k + 2
        else:
            k += 1
    return inside


def fold(text: str, where: str = "shader") -> str:
    """``text`` with its conditionals resolved and the macros that only they read dropped
    (blank lines the removed blocks leave are merged into one)."""
    macros: dict[str, str] = {}
    stack: list[tuple[bool, bool, bool]] = []  # (enclosing active, this branch active, a branch taken)
    seen_else: list[bool] = []  # whether each open #if reached its #else
    in_comment = False  # inside a /* */ comment that began on an earlier line
    opened: list[int] = []  # len(kept) when each open #if began
    active = True
    kept: list[tuple[str, str | None]] = []  # (line, the macro it defines or None)
    for number, line in enumerate(text.split("\n"), start=1):
        starts_in_comment = in_comment
        in_comment = _ends_in_comment(line, in_comment)
        m = None if starts_in_comment else _DIRECTIVE.match(line)
        name, rest = (m.group(1), _strip_comment(m.group(2))) if m else ("", "")
        here = f"{where}:{number}"
        if name in ("if", "ifdef", "ifndef"):
            if name == "if":
                value = active and bool(evaluate(rest, macros, here))
            else:
                value = active and ((rest in macros) == (name == "ifdef"))
            stack.append((active, value, value))
            seen_else.append(False)
            opened.append(len(kept))
            active = value
        elif name == "elif":
            if not stack:
                raise ShaderError(f"{here}: #elif without #if")
            if seen_else[-1]:
                raise ShaderError(f"{here}: #elif after #else")
            outer, _, taken = stack[-1]
            value = outer and not taken and bool(evaluate(rest, macros, here))
            stack[-1] = (outer, value, taken or value)
            active = value
        elif name == "else":
            if not stack:
                raise ShaderError(f"{here}: #else without #if")
            if seen_else[-1]:
                raise ShaderError(f"{here}: a second #else")
            seen_else[-1] = True
            outer, _, taken = stack[-1]
            stack[-1] = (outer, outer and not taken, True)
            active = outer and not taken
        elif name == "endif":
            if not stack:
                raise ShaderError(f"{here}: #endif without #if")
            active = stack.pop()[0]
            seen_else.pop()
            start = opened.pop()
            if active and len(kept) == start:  # the block kept nothing: the comments just above described it
                while kept and kept[-1][1] is None and kept[-1][0].lstrip().startswith("//"):
                    kept.pop()
        elif not active:
            continue
        elif name == "define":
            parts = rest.split(None, 1)
            if not parts or "(" in parts[0]:
                raise ShaderError(f"{here}: #define {rest}: only object-like macros are folded")
            macros[parts[0]] = parts[1] if len(parts) > 1 else ""
            kept.append((line, parts[0]))
        elif name == "undef":
            macros.pop(rest, None)
            kept.append((line, None))
        else:
            kept.append((line, None))
    if stack:
        raise ShaderError(f"{where}: #if without #endif")
    return _drop_unused(kept)


def _drop_unused(kept: list[tuple[str, str | None]]) -> str:
    """The kept lines, without the #define lines of macros no other kept line names (and the
    comment lines just above each, which describe it), and with runs of blank lines merged."""
    lines = list(kept)
    while True:
        used = set()
        for line, defines in lines:
            body = line.split("//", 1)[0]
            words = _WORD.findall(body)
            if defines is not None:
                words = words[words.index(defines) + 1:] if defines in words else []
            used.update(words)
        gone = {k for k, (_, d) in enumerate(lines) if d is not None and d not in used}
        if not gone:
            break
        for k in sorted(gone):  # the comment lines just above a dropped macro describe it: they go too
            j = k - 1
            while j >= 0 and j not in gone and lines[j][1] is None and lines[j][0].lstrip().startswith("//"):
                gone.add(j)
                j -= 1
        lines = [entry for k, entry in enumerate(lines) if k not in gone]
    out: list[str] = []
    for line, _ in lines:
        if line.strip() == "" and out and out[-1].strip() == "":
            continue
        out.append(line)
    return "\n".join(out)
