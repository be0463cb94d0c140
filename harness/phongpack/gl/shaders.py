"""Shader sources: locating the GLSL folder, resolving includes, overriding defines, caching programs.

The sources in ``glsl/`` compile on their own defaults. The harness changes them in two ways
only: ``#include "file"`` lines are replaced by the file (once per file, with ``#line``
directives so the compiler's log names the right file and line), and ``#define NAME value``
lines that already exist are given a new value. Nothing is inserted and no identifier is
rewritten by text substitution.
"""

from __future__ import annotations

import hashlib
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import ShaderError, opt
from ..model.variants import (DEFAULT_MAX_LIGHTS, OPTION_DEFINES, VARIANTS,  # noqa: F401 (re-exported)
                              variant_defines)
from ..resources import glsl_dir as _packaged_glsl_dir

if TYPE_CHECKING:  # pragma: no cover
    import moderngl

#: Files of the pack's source layout (``glsl/``: includes, defines overridden per variant).
REQUIRED_FILES = ("gouraud.vert", "gouraud.frag", "phong.vert", "phong.frag")
#: Variant -> its two files in the drop-in layout (``glsl/dist/330`` or ``300es``: self-contained, compiled as they are).
DROP_IN_FILES = {v: (f"{v}.vert", f"{v}.frag") for v in VARIANTS}

MAX_INCLUDE_DEPTH = 8

_INCLUDE_RE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*$')
_VERSION_RE = re.compile(r"^[ \t]*#[ \t]*version[ \t]+(\d+)(?:[ \t]+(\w+))?", re.MULTILINE)  # one line only
_SHADER_SUFFIXES = (".vert", ".frag", ".glsl")


def default_glsl_dir() -> Path:
    """The shader folder in use: PHONGPACK_GLSL_DIR if set, else the repository's ``glsl/``."""
    env = os.environ.get("PHONGPACK_GLSL_DIR")
    if env:
        return Path(env)
    return _packaged_glsl_dir()


def _has_include(path: Path) -> bool:
    """Whether a shader file has an ``#include`` line (only the source layout uses them)."""
    try:
        return any(_INCLUDE_RE.match(line) for line in path.read_text(encoding="utf-8", errors="replace").splitlines())
    except OSError:
        return False


@dataclass(frozen=True)
class ShaderFolder:
    """A folder of shaders in one of the two layouts the harness reads.

    ``source``: the pack's ``glsl/`` (gouraud.vert/.frag and phong.vert/.frag with ``#include``
    chunks); each variant is its files with ``PP_SPECULAR_BLINN`` and ``MAX_LIGHTS`` set.
    ``drop-in``: the self-contained files of ``glsl/dist/330`` (or ``glsl/dist/300es`` for OpenGL
    ES: gouraud, phong, blinn-phong, each ``.vert`` and ``.frag``); each variant is rendered from
    its own two files, as they are but for the surface options a model turns on (their
    ``#define PP_... 0`` lines set to 1).
    """

    path: Path
    layout: str  # "source" or "drop-in"

    def variant_files(self, shading: str) -> tuple[Path, Path]:
        """The (vertex, fragment) files that draw ``shading``."""
        names = VARIANTS[shading][:2] if self.layout == "source" else DROP_IN_FILES[shading]
        files = (self.path / names[0], self.path / names[1])
        missing = [f.name for f in files if not f.is_file()]
        if missing:
            raise ShaderError(f"{opt('glsl_dir')} {self.path}: no {' or '.join(missing)}, which draws {shading}")
        return files

    def draws(self, shading: str) -> bool:
        """Whether this folder holds the files that draw ``shading`` (a copy made before the
        environment variants holds only the lit ones)."""
        names = VARIANTS[shading][:2] if self.layout == "source" else DROP_IN_FILES[shading]
        return all((self.path / name).is_file() for name in names)

    def shader_files(self) -> list[Path]:
        """Every shader file a user would expect to be tested: the folder's own (and chunks/ of
        the source layout), not sub-folders such as dist/."""
        folders = [self.path] + ([self.path / "chunks"] if self.layout == "source" else [])
        return sorted(p.resolve() for folder in folders if folder.is_dir() for p in folder.iterdir()
                      if p.is_file() and p.suffix in _SHADER_SUFFIXES)


def drawable_variants(glsl_dir: "str | os.PathLike[str] | None") -> tuple[list[str], list[str]]:
    """(variants the folder draws, variants it has no files for), each in VARIANTS order: what
    "every variant" means for a folder (``None``: the default folder)."""
    folder = open_shader_folder(glsl_dir if glsl_dir is not None else default_glsl_dir())
    kept = [v for v in VARIANTS if folder.draws(v)]
    return kept, [v for v in VARIANTS if v not in kept]


def unread_warning(glsl_dir: str | os.PathLike[str], read: "set[Path] | list[str]") -> str | None:
    """One line naming the shader files of ``glsl_dir`` that no program read (a bug there would
    pass unseen), or None when every one was read."""
    folder = open_shader_folder(glsl_dir)
    done = {Path(f).resolve() for f in read}
    unread = [str(f.relative_to(folder.path)) for f in folder.shader_files() if f not in done]
    if not unread:
        return None
    return f"warning: {opt('glsl_dir')} {glsl_dir}: no case reads {', '.join(unread)}"


def open_shader_folder(glsl_dir: str | os.PathLike[str]) -> ShaderFolder:
    """Recognise the layout of ``glsl_dir``; ShaderError (one line) when it is neither."""
    path = Path(glsl_dir)
    if not path.is_dir():
        raise ShaderError(f"{opt('glsl_dir')} {path}: not a folder")
    pairs = [v for v, names in DROP_IN_FILES.items() if all((path / n).is_file() for n in names)]
    sources = [n for n in REQUIRED_FILES if (path / n).is_file()]
    includes = any(_has_include(path / n) for n in sources)
    if len(sources) == len(REQUIRED_FILES) and includes:
        return ShaderFolder(path.resolve(), "source")
    if pairs and not includes:
        return ShaderFolder(path.resolve(), "drop-in")
    raise ShaderError(
        f"{opt('glsl_dir')} {path}: neither layout the harness reads: the pack's source layout "
        f"({', '.join(REQUIRED_FILES)} with #include chunks) or the drop-in layout of glsl/dist/330 or glsl/dist/300es "
        f"(self-contained {', '.join(n for names in DROP_IN_FILES.values() for n in names)})"
        + (f"; missing {', '.join(n for n in REQUIRED_FILES if n not in sources)}" if not pairs else ""))


def glsl_version(text: str) -> tuple[int, str]:
    """The (number, profile) of a source's ``#version`` line, e.g. (330, "core"), (300, "es")."""
    match = _VERSION_RE.search(text)
    return (int(match.group(1)), match.group(2) or "") if match else (110, "")


#: What each client API compiles: (the #version a user's file must have, its description).
API_GLSL = {"gl": ("#version 330 core", "desktop OpenGL"), "gles": ("#version 300 es", "OpenGL ES")}


def check_glsl_api(source: "Source", api: str = "gl") -> None:
    """Raise ShaderError (one line naming the file, its #version and the one ``api`` expects)
    when a user's file is not written for ``api``: ``gl`` takes desktop GLSL (330 core and the
    like), ``gles`` takes ES GLSL (300 es and newer). A shipped file is compiled as it is, never
    rewritten to another version, so a file for the other API cannot run."""
    number, profile = glsl_version(source.text)
    is_es = profile == "es" or number == 100  # GLSL ES 1.00 is "#version 100", no profile word
    if is_es == (api == "gles"):
        return
    found = _VERSION_RE.search(source.text)
    has = f"#version {number}{' ' + profile if profile else ''}" if found else "no #version line (GLSL 1.10)"
    kind = "OpenGL ES GLSL" if is_es else "desktop GLSL"
    other = "gl" if api == "gles" else "gles"
    raise ShaderError(
        f"{source.describe(0)}: {has} is {kind}; {opt('api', api)} ({API_GLSL[api][1]}) expects "
        f"{API_GLSL[api][0]} and never rewrites a file's #version (run this file with {opt('api', other)})")


def version_header(api: str) -> list[str]:
    """The lines the dist generator opens a self-contained copy with for ``api``: ``#version 330
    core`` for ``gl``; for ``gles`` the ``#version 300 es`` and precision lines of glsl/dist/300es."""
    from .dist import TARGETS  # imported here: dist builds on this module

    version, preamble = TARGETS["300es" if api == "gles" else "330"]
    return [version, *preamble]


def for_api(source: "Source", api: str, *, line_directives: bool = True) -> "Source":
    """``source`` (of the pack's source layout or an internal pass) with its ``#version`` line
    (the first, or the first after comments) replaced by :func:`version_header` of ``api``;
    unchanged for ``gl``.

    With ``line_directives`` a ``#line 2 0`` follows the header, so compiler logs keep naming
    the source's own line numbers.
    """
    if api != "gles":
        return source
    lines = source.text.split("\n")
    # The #version line may follow comments (GLSL wants it first among the tokens only).
    at = next((k for k, line in enumerate(lines) if _VERSION_RE.match(line)), None)
    if at is None:
        raise ShaderError(f"{source.describe(0)}: expected a #version line (replaced for OpenGL ES); found none")
    header = version_header(api) + ([f"#line {at + 2} 0"] if line_directives else [])
    return Source(text="\n".join(lines[:at] + header + lines[at + 1:]), files=list(source.files))


@dataclass
class Source:
    """One stage's resolved source text and the files behind its source-string numbers."""

    text: str
    files: list[Path] = field(default_factory=list)  # files[k] is source string k in the log

    def describe(self, index: int) -> str:
        """Name of source string ``index`` for compiler messages."""
        return str(self.files[index]) if 0 <= index < len(self.files) else f"<string {index}>"


# Each included file k gets lines k*LINE_STRIDE + 1, ... through #line: Mesa's log ignores the
# source-string number of a #line directive, so the file index travels in the line number too.
LINE_STRIDE = 10000


def resolve_includes(path: Path, *, line_directives: bool = True, root: Path | None = None) -> Source:
    """Read ``path`` and replace each ``#include "f"`` by f's text, each file at most once.

    ``f`` is looked up beside the including file, then in ``root`` (the shader folder). With
    ``line_directives`` the text of file k (k = 0 for ``path``) is numbered from
    ``k * LINE_STRIDE + 1`` in source string k, so :func:`map_log` can name file and line.
    """
    root = root or path.parent
    files: list[Path] = []
    text = _expand(path, root, files, depth=0, line_directives=line_directives)
    return Source(text=text, files=files)


def _expand(path: Path, root: Path, files: list[Path], depth: int, line_directives: bool) -> str:
    """Recursive worker of resolve_includes; ``files`` collects every file in order of first use."""
    if depth > MAX_INCLUDE_DEPTH:
        raise ShaderError(f"{path}: includes nested deeper than {MAX_INCLUDE_DEPTH}")
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise ShaderError(f"{path}: cannot read shader source ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise ShaderError(f"{path}: shader source is not UTF-8 text") from None
    index = len(files)
    files.append(path.resolve())
    out: list[str] = []
    if line_directives and index > 0:
        out.append(f"#line {index * LINE_STRIDE + 1} {index}")
    for number, line in enumerate(lines, start=1):
        match = _INCLUDE_RE.match(line)
        if not match:
            out.append(line)
            continue
        name = match.group(1)
        candidates = [path.parent / name, root / name]
        target = next((c for c in candidates if c.is_file()), None)
        if target is None:
            raise ShaderError(f"{path}:{number}: #include \"{name}\" not found beside it or in {root}")
        if target.resolve() in files:
            # moderngl expands '#include "..."' anywhere, comments too: never echo the directive.
            out.append(f"// (included above: {name})")
            continue
        out.append(f"// begin {name}")
        out.append(_expand(target, root, files, depth + 1, line_directives))
        if line_directives:
            # A #line directive numbers the line after it (GLSL 3.30+ and ES 3.00).
            out.append(f"#line {index * LINE_STRIDE + number + 1} {index}")
        else:
            out.append(f"// end {name}")
    return "\n".join(out)


def apply_defines(text: str, defines: dict[str, object], *, origin: str = "shader") -> str:
    """Give existing ``#define NAME value`` lines new values; raise if a NAME has no such line."""
    for name, value in defines.items():
        pattern = re.compile(rf"^(\s*#\s*define\s+{re.escape(name)})(?:[ \t]+[^\n]*)?$", re.MULTILINE)
        text, count = pattern.subn(lambda m, v=value: f"{m.group(1)} {v}", text)
        if count == 0:
            raise ShaderError(f"{origin}: no '#define {name} ...' line to override")
    return text


def exported_defines(table: Path) -> set[str]:
    """The defines an export resolved into its files, from the program table ``table`` beside
    them (its ``[export]`` record: the options and their settings, written into the code with
    their #define lines gone): empty when there is no such table. A drop-in folder holding an
    export is drawn by variant with those options as the files have them."""
    if not table.is_file():
        return set()
    import tomllib

    from ..model.options import OPTIONS, SETTINGS

    try:
        record = tomllib.loads(table.read_text()).get("export", {})
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return set()  # not a table of ours: the files say for themselves
    if not isinstance(record, dict):
        return set()
    names = set(record.get("options", []) if isinstance(record.get("options"), list) else [])
    baked = {o.define for o in OPTIONS if not o.values and o.feature.replace("_", "-") in names}
    baked |= {o.define for o in SETTINGS.values() if o.setting_of.replace("_", "-") in names}
    return baked


def _has_define(text: str, name: str) -> bool:
    """Whether ``text`` has a ``#define NAME`` line (not a commented one)."""
    return re.search(rf"(?m)^\s*#\s*define\s+{re.escape(name)}\b", text) is not None


def program_sources(
    glsl_dir: Path, shading: str, defines: dict[str, object], *, line_directives: bool = True, api: str = "gl"
) -> tuple[Source, Source]:
    """Resolved (vertex, fragment) sources of a variant with ``defines`` applied to both stages;
    for ``api="gles"`` opened by the ``#version 300 es`` and precision lines of the glsl/dist/300es
    copies (:func:`for_api`), the text those copies hold.

    A surface option (OPTION_DEFINES) that is on must have its ``#define`` line in both stages,
    which must agree on what passes between them; one that is off is set where its line is and
    needs none (a folder from before the options still draws the plain programs).
    """
    vert_name, frag_name, _ = VARIANTS[shading]
    stages = []
    for name in (vert_name, frag_name):
        src = resolve_includes(glsl_dir / name, line_directives=line_directives, root=glsl_dir)
        lacking = [k for k, v in defines.items() if k in OPTION_DEFINES and v and not _has_define(src.text, k)]
        if lacking:
            raise ShaderError(f"{glsl_dir / name}: no '#define {lacking[0]} ...' line (or in its includes) to set "
                              f"to {defines[lacking[0]]}; the pack's chunks/common.glsl has one")
        # A define only one stage declares (MAX_LIGHTS lives in lighting.glsl) is skipped there.
        present = {k: v for k, v in defines.items() if _has_define(src.text, k)}
        src.text = apply_defines(src.text, present, origin=str(glsl_dir / name))
        stages.append(for_api(src, api, line_directives=line_directives))
    missing = [k for k in defines if k not in OPTION_DEFINES and not any(_has_define(s.text, k) for s in stages)]
    if missing:
        raise ShaderError(f"{glsl_dir}: no '#define {missing[0]} ...' line in {vert_name} or {frag_name}")
    return stages[0], stages[1]


def file_sources(vertex: Path, fragment: Path, defines: dict[str, object] | None = None,
                 api: str = "gl") -> tuple[Source, Source]:
    """The two files of a user's program, compiled as they are: only ``#include`` lines (if any)
    are resolved, beside each file, and ``defines`` (surface options turned on; none by default)
    are given to existing ``#define`` lines, which each file must have. Each file's ``#version``
    must be one ``api`` compiles (:func:`check_glsl_api`)."""
    stages = (resolve_includes(vertex), resolve_includes(fragment))
    for stage in stages:
        check_glsl_api(stage, api)
        for name, value in (defines or {}).items():
            if not _has_define(stage.text, name):
                raise ShaderError(f"{stage.describe(0)}: no '#define {name} ...' line to set to {value} (the "
                                  f"surface option this model needs; the pack's glsl/dist copies have one)")
            stage.text = apply_defines(stage.text, {name: value}, origin=stage.describe(0))
    return stages


# Compiler log locations: Mesa "0:12(5):", NVIDIA "0(12) :", glslang/ANGLE "ERROR: 0:12:".
_LOG_PATTERNS = (
    re.compile(r"(?m)^(?P<pre>\s*(?:ERROR|WARNING):\s*)?(?P<s>\d+):(?P<l>\d+)(?P<post>\(\d+\)|:)"),
    re.compile(r"(?m)^(?P<pre>\s*)(?P<s>\d+)\((?P<l>\d+)\)(?P<post>\s*:)"),
)


def map_log(log: str, source: Source) -> str:
    """Rewrite a compiler log's ``string:line`` locations as ``file:line``."""

    def location(m: re.Match[str]) -> str:
        line = int(m.group("l"))
        index = int(m.group("s")) or line // LINE_STRIDE
        return f"{m.group('pre') or ''}{source.describe(index)}:{line % LINE_STRIDE}{m.group('post')}"

    for pattern in _LOG_PATTERNS:
        log = pattern.sub(location, log)
    return log


def _mapped_error(message: str, vertex: Source, fragment: Source) -> str:
    """moderngl's error text with each stage's section mapped through that stage's file table."""
    parts = re.split(r"(?m)^(vertex_shader|fragment_shader)\n=+\n", message)
    out = [parts[0]]
    for stage, body in zip(parts[1::2], parts[2::2]):
        src = vertex if stage == "vertex_shader" else fragment
        out.append(map_log(body, src))
    lines = [line.strip() for line in "\n".join(out).splitlines() if line.strip()]
    lines = [line for line in lines if line != "GLSL Compiler failed"]
    return "; ".join(lines)


def compile_program(ctx: "moderngl.Context", vertex: Source, fragment: Source) -> "moderngl.Program":
    """Compile and link a program; on failure raise ShaderError with the log mapped to files."""
    import moderngl

    try:
        return ctx.program(vertex_shader=vertex.text, fragment_shader=fragment.text)
    except moderngl.Error as exc:
        detail = _mapped_error(str(exc), vertex, fragment)
        raise ShaderError(
            f"shader program {vertex.describe(0)} + {fragment.describe(0)} failed to build: {detail}"
        ) from None


def _stamps(files) -> tuple:
    """(path, mtime_ns, size) of each file, None for one that cannot be read now."""
    out = []
    for f in files:
        try:
            st = os.stat(f)
            out.append((str(f), st.st_mtime_ns, st.st_size))
        except OSError:
            out.append((str(f), None, None))
    return tuple(out)


def source_hash(texts: list[str]) -> str:
    """SHA-256 (first 16 hex digits) of the resolved shader sources of a program."""
    digest = hashlib.sha256()
    for text in texts:
        digest.update(text.encode())
        digest.update(b"\0")
    return digest.hexdigest()[:16]


@dataclass(frozen=True)
class ProgramInfo:
    """What a linked program was built from: for baselines' metadata and the unread-file warning."""

    label: str  # e.g. "phong from /path/glsl" or "lit.vert + lit.frag"
    shader_hash: str  # source_hash of the exact texts compiled
    files: tuple[Path, ...]  # every file read, includes too
    initial: dict = field(default_factory=dict)  # uniform name -> its bytes right after linking
    # Every active uniform and attribute name: moderngl's Program has no __contains__, so
    # `name in program` walks its members (hundreds of steps a frame); this set answers at once.
    members: frozenset = frozenset()


class ProgramCache:
    """Linked programs of one GL context, keyed by what they were built from (files, defines)."""

    def __init__(self, ctx: "moderngl.Context", api: str = "gl") -> None:
        self.ctx = ctx
        self.api = api  # "gl" or "gles": the #version the programs are compiled for
        self._programs: dict[tuple, "moderngl.Program"] = {}
        self.info: dict[int, ProgramInfo] = {}  # by program.glo
        # What produced the sources of a build: (file, mtime_ns, size) of every file read, and the
        # sources; a program is rebuilt when a file changed, and nothing is re-read per frame.
        self._sources: dict[tuple, tuple[tuple, tuple[Source, Source]]] = {}

    def _current_sources(self, build: tuple, make) -> tuple[Source, Source]:
        """The sources of ``build``, re-made by ``make()`` only when one of their files changed."""
        known = self._sources.get(build)
        if known is not None and known[0] == _stamps(f for s in known[1] for f in s.files):
            return known[1]
        sources = make()
        self._sources[build] = (_stamps(f for s in sources for f in s.files), sources)
        return sources

    def get(self, folder: ShaderFolder, shading: str, defines: dict[str, object]) -> "moderngl.Program":
        """The program of ``shading`` from a shader folder, compiled on first use.

        Source layout: the variant's files with ``defines`` set. Drop-in layout: the variant's own
        two files as they are (the files fix their own MAX_LIGHTS and highlight), except that the
        surface options of ``defines`` that are on (OPTION_DEFINES set to 1) are set in both files.
        """
        if folder.layout == "drop-in":
            baked = exported_defines(folder.path / f"{shading}.toml")
            options = {k: v for k, v in defines.items() if k in OPTION_DEFINES and v and k not in baked}
            return self.get_files(*folder.variant_files(shading), label=f"{shading} from {folder.path}",
                                  defines=options)
        build = (str(folder.path), shading, tuple(sorted(defines.items())))
        sources = self._current_sources(build, lambda: program_sources(folder.path, shading, defines, api=self.api))
        key = (*build, source_hash([s.text for s in sources]))  # an edited file is another program
        program = self._programs.get(key)
        if program is None:
            program = self._link(key, *sources, f"{shading} from {folder.path}")
        return program

    def get_files(self, vertex: Path, fragment: Path, label: str | None = None,
                  defines: dict[str, object] | None = None) -> "moderngl.Program":
        """The program of two files as they are (but for ``defines``, see :func:`file_sources`);
        recompiled when either file's text changes."""
        defines = dict(defines or {})
        build = ("files", str(Path(vertex).resolve()), str(Path(fragment).resolve()), tuple(sorted(defines.items())))
        sources = self._current_sources(build, lambda: file_sources(Path(vertex), Path(fragment), defines, self.api))
        key = (*build, source_hash([s.text for s in sources]))
        program = self._programs.get(key)
        if program is None:
            label = label or f"{Path(vertex).name} + {Path(fragment).name}"
            program = self._link(key, *sources, label)
        return program

    def _link(self, key: tuple, vertex: Source, fragment: Source, label: str) -> "moderngl.Program":
        """Compile, link, cache and describe a program."""
        import moderngl

        with self.ctx:  # make this context current: another backend's may be
            program = compile_program(self.ctx, vertex, fragment)
            # A uniform keeps its last value across draws: the initial values let a draw that
            # does not set one start from the program's own default, not the previous case's.
            initial = {name: program[name].read() for name in program if isinstance(program[name], moderngl.Uniform)}
        self._programs[key] = program
        self.info[program.glo] = ProgramInfo(label=label, shader_hash=source_hash([vertex.text, fragment.text]),
                                             files=tuple(dict.fromkeys([*vertex.files, *fragment.files])),
                                             initial=initial, members=frozenset(program))
        return program

    def get_literal(self, key: str, vertex: str, fragment: str) -> "moderngl.Program":
        """A program from literal source texts (internal passes), cached under ``key``."""
        program = self._programs.get(("literal", key))
        if program is None:
            with self.ctx:
                program = compile_program(self.ctx, Source(vertex, [Path(f"<{key}.vert>")]),
                                          Source(fragment, [Path(f"<{key}.frag>")]))
            self._programs[("literal", key)] = program
            self.info[program.glo] = ProgramInfo(label=f"<{key}>", shader_hash=source_hash([vertex, fragment]),
                                                 files=(), members=frozenset(program))
        return program

    def clear(self) -> None:
        """Release every cached program; the caller holds the context current (``with ctx``)."""
        for program in self._programs.values():
            program.release()
        self._programs.clear()
        self.info.clear()
        self._sources.clear()
