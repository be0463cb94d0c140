"""``phongpack export``: the two files an app needs, made for that app.

The pack's sources for one variant are assembled as the harness compiles them (includes
resolved, the options asked for turned on, MAX_LIGHTS set, the API's ``#version`` lines), then
made into a copy to read: the conditionals folded (:mod:`phongpack.gl.fold`), the functions no
one calls left out, the comments meant for the pack's maintainers dropped, and the app's names
put in for ours everywhere, comments included. A header names the phongpack version and the
exact command, so :func:`check_export` can tell whether a folder still holds what this version
writes. Beside the two files, ``SHADING.toml`` is the program table: the files, the API and the
app's names for ours.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace
from pathlib import Path

from .. import __version__
from ..choices import APIS
from ..errors import PhongpackError, opt
from ..model.lightblock import BLOCK_NAME, GUARANTEED_BLOCK_BYTES, HEAD_BYTES, block_light_limit, bytes_per_light
from ..model.options import OPTIONS, SETTINGS, Features, Option
from ..model.program import OUR_ATTRIBUTES, OUR_BLOCKS, OUR_UNIFORMS
from ..model.variants import DEFAULT_MAX_LIGHTS, ENVIRONMENT_VARIANTS, VARIANTS, variant_defines
from .fold import fold

#: The export's option names (``--option``): each row's feature, spelled with hyphens.
EXPORT_OPTIONS: dict[str, Option] = {o.feature.replace("_", "-"): o for o in OPTIONS if not o.values}
#: Components of the uniform storage every GL 3.3 / GLES 3.0 implementation must give the vertex
#: and fragment stages (GL: 1024 each; ES: 256 and 224 vec4s), less the rest of the interface.
GUARANTEED_COMPONENTS = {"gl": 1024, "gles": 224 * 4}
#: How an export holds the light data (``--lights``): uniform arrays, or one std140 uniform block.
LIGHT_LAYOUTS = ("arrays", "ubo")
#: A light takes five vec3 array elements (each padded to a vec4); the rest of the interface 128.
_PER_LIGHT, _FIXED = 20, 128
#: With light-types each light takes three more elements (its int type, axis and cone, a vec4 slot each).
_PER_LIGHT_TYPES = 12
#: The first comment line of every file export writes.
HEADER = "phongpack {version} export:"
_IDENT = re.compile(r"\b[A-Za-z_]\w*\b")
#: Comment lines meant for the pack's maintainers, not for the app's developer.
_INTERNAL = re.compile(r"harness|phongpack\.|oracle|\btwins?\b|keep (them |it )?in sync|// (begin|end) \S+\.glsl"
                       r"|^\s*// \w+\.(glsl|vert|frag): |OPTION_DEFINES|DEFAULT_MAX_LIGHTS|overrides this line"
                       r"|^\s*// #define PP_|the compiler drops")


#: GLSL's keywords and reserved words (GLSL 3.30 and GLSL ES 3.00, sections 3.6), and its
#: built-in types: a name the compiler refuses for a variable.
GLSL_RESERVED = frozenset("""
attribute const uniform varying layout centroid flat smooth noperspective patch sample break continue do for
while switch case default if else subroutine in out inout float double int void bool true false invariant precise
discard return mat2 mat3 mat4 dmat2 dmat3 dmat4 mat2x2 mat2x3 mat2x4 mat3x2 mat3x3 mat3x4 mat4x2 mat4x3 mat4x4
dmat2x2 dmat2x3 dmat2x4 dmat3x2 dmat3x3 dmat3x4 dmat4x2 dmat4x3 dmat4x4 vec2 vec3 vec4 ivec2 ivec3 ivec4 bvec2
bvec3 bvec4 dvec2 dvec3 dvec4 uint uvec2 uvec3 uvec4 lowp mediump highp precision sampler1D sampler2D sampler3D
samplerCube sampler1DShadow sampler2DShadow samplerCubeShadow sampler1DArray sampler2DArray sampler1DArrayShadow
sampler2DArrayShadow isampler1D isampler2D isampler3D isamplerCube isampler1DArray isampler2DArray usampler1D
usampler2D usampler3D usamplerCube usampler1DArray usampler2DArray sampler2DRect sampler2DRectShadow
isampler2DRect usampler2DRect samplerBuffer isamplerBuffer usamplerBuffer sampler2DMS isampler2DMS usampler2DMS
sampler2DMSArray isampler2DMSArray usampler2DMSArray struct common partition active asm class union enum typedef
template this packed resource goto inline noinline volatile public static extern external interface long short
half fixed unsigned superp input output hvec2 hvec3 hvec4 fvec2 fvec3 fvec4 sampler3DRect filter image1D image2D
image3D imageCube iimage1D iimage2D iimage3D iimageCube uimage1D uimage2D uimage3D uimageCube image1DArray
image2DArray iimage1DArray iimage2DArray uimage1DArray uimage2DArray image1DShadow image2DShadow image1DArrayShadow
image2DArrayShadow imageBuffer iimageBuffer uimageBuffer sizeof cast namespace using row_major readonly writeonly
coherent restrict buffer shared
""".split())


def light_limit(api: str, lights: str = "arrays", light_types: bool = False) -> int:
    """The most lights an export's light data may hold on every implementation of ``api``: as
    arrays, in the default uniform storage (20 components a light, 32 with ``light_types``); as a
    block (``lights="ubo"``), in GL_MAX_UNIFORM_BLOCK_SIZE's 16384 bytes, which GL 3.3 and ES 3.0
    share."""
    if lights == "ubo":
        return block_light_limit(light_types)
    return (GUARANTEED_COMPONENTS[api] - _FIXED) // (_PER_LIGHT + (_PER_LIGHT_TYPES if light_types else 0))


def _limit_reason(api: str, lights: str, light_types: bool) -> str:
    """Why :func:`light_limit` is what it is, for the refusal of a ``--max-lights`` above it."""
    version = "OpenGL 3.3" if api == "gl" else "OpenGL ES 3.0"
    if lights == "ubo":
        return (f"the {BLOCK_NAME} block takes {HEAD_BYTES} + {bytes_per_light(light_types)} bytes a light"
                f"{' with light-types' if light_types else ''}, and GL_MAX_UNIFORM_BLOCK_SIZE is "
                f"{GUARANTEED_BLOCK_BYTES} bytes on every {version}")
    return (f"the uniform storage every {version} gives the light arrays"
            f"{', with light-types (32 components a light)' if light_types else ''}")


@dataclass(frozen=True)
class ExportSpec:
    """What ``phongpack export`` is asked for (``renames``: (ours, yours) pairs, in order given)."""

    shading: str
    api: str = "gl"
    max_lights: int = DEFAULT_MAX_LIGHTS
    options: tuple[str, ...] = ()
    renames: tuple[tuple[str, str], ...] = ()
    tone_map: str = "none"  # with the output option: its tone map (TONE_MAPS)
    encoding: str = "linear"  # with the output option: its encoding (ENCODINGS)
    lights: str = "arrays"  # LIGHT_LAYOUTS: "ubo" folds PP_LIGHTS_UBO in (the block PPLights)

    def features(self) -> Features:
        """The options as :class:`~phongpack.model.options.Features`, after checking each fits the variant."""
        if self.shading not in VARIANTS:
            raise PhongpackError(f"shading: expected one of {', '.join(VARIANTS)}; got {self.shading!r}")
        if self.api not in APIS:
            raise PhongpackError(f"{opt('api')}: expected one of {', '.join(APIS)}; got {self.api!r}")
        if self.lights not in LIGHT_LAYOUTS:
            raise PhongpackError(f"{opt('lights')}: expected one of {', '.join(LIGHT_LAYOUTS)}; got {self.lights!r}")
        if self.lights == "ubo" and self.shading in ENVIRONMENT_VARIANTS:
            raise PhongpackError(f"{opt('lights', 'ubo')}: {self.shading} shows the environment and reads no lights")
        types = "light-types" in self.options
        limit = light_limit(self.api, self.lights, types)
        if isinstance(self.max_lights, bool) or not isinstance(self.max_lights, int) or not 1 <= self.max_lights <= limit:
            raise PhongpackError(f"{opt('max_lights')}: expected an integer from 1 to {limit} "
                                 f"({_limit_reason(self.api, self.lights, types)}); got {self.max_lights!r}")
        on = {}
        for name in self.options:
            option = EXPORT_OPTIONS.get(name)
            if option is None:
                raise PhongpackError(f"{opt('option')} {name}: expected one of {', '.join(EXPORT_OPTIONS)}")
            if self.shading in ENVIRONMENT_VARIANTS:
                raise PhongpackError(f"{opt('option')} {name}: {self.shading} shows the environment and takes no option")
            if option.variants is not None and self.shading not in option.variants:
                raise PhongpackError(f"{opt('option')} {name}: read only by {', '.join(option.variants)}, not {self.shading}")
            if option.feature in on:
                raise PhongpackError(f"{opt('option')} {name}: given twice")
            on[option.feature] = True
        for feature, value in (("tone_map", self.tone_map), ("encoding", self.encoding)):
            setting = SETTINGS[feature]
            if value not in setting.values:
                raise PhongpackError(f"{opt(feature)}: expected one of {', '.join(setting.values)}; got {value!r}")
            if value != setting.off:
                if self.shading in ENVIRONMENT_VARIANTS:
                    raise PhongpackError(f"{opt(feature, value)}: {self.shading} shows the environment and has no "
                                         "output stage")
                if not on.get(setting.setting_of):
                    raise PhongpackError(f"{opt(feature, value)}: read only with {opt('option', 'output')} (the "
                                         "output stage it configures)")
                on[feature] = value
        for name in self.options:
            option = EXPORT_OPTIONS[name]
            against = [other for other in option.not_with if on.get(other)]
            if against:
                raise PhongpackError(f"{opt('option')} {name}: not with {against[0].replace('_', '-')} (OpenGL 1.x's "
                                     "model has neither an emission map nor a mirror term)")
        return Features(**on)

    def describe(self) -> str:
        """The spec in words, for a header when no command line made it."""
        parts = [self.shading, f"api {self.api}", f"max_lights {self.max_lights}"]
        parts += [f"lights {self.lights}"] if self.lights != "arrays" else []
        parts += [f"option {name}" for name in self.options]
        parts += [f"{k.replace('_', ' ')} {v}" for k, v in (("tone_map", self.tone_map), ("encoding", self.encoding))
                  if v != SETTINGS[k].off]
        parts += [f"rename {o}={y}" for o, y in self.renames]
        return ", ".join(parts)


def _strip_functions(text: str) -> str:
    """``text`` without the functions no kept code calls (with the comment lines just above
    them), repeated until every function left is called or is ``main``."""
    while True:
        lines = text.split("\n")
        functions = []  # (name, first line incl. its comments, last line)
        i = 0
        while i < len(lines):
            m = re.match(r"^[A-Za-z_]\w*\s+([A-Za-z_]\w*)\s*\(", lines[i])
            if m and not lines[i].rstrip().endswith(";"):
                start = i
                while start > 0 and lines[start - 1].lstrip().startswith("//"):
                    start -= 1
                depth, j, opened = 0, i, False
                while j < len(lines):
                    code = lines[j].split("//", 1)[0]
                    depth += code.count("{") - code.count("}")
                    opened = opened or "{" in code
                    if opened and depth == 0:
                        break
                    j += 1
                functions.append((m.group(1), start, j))
                i = j + 1
            else:
                i += 1
        names = {name for name, _, _ in functions}
        called = set()
        for k, line in enumerate(lines):
            owner = next((name for name, a, b in functions if a <= k <= b), None)
            code = line.split("//", 1)[0]
            for word in re.findall(r"\b([A-Za-z_]\w*)\s*\(", code):
                if word in names and word != owner:
                    called.add(word)
        dead = [(a, b) for name, a, b in functions if name not in called and name != "main"]
        if not dead:
            return text
        drop = {k for a, b in dead for k in range(a, b + 1)}
        text = "\n".join(line for k, line in enumerate(lines) if k not in drop)


def _decided(features: Features) -> re.Pattern:
    """The macros a comment no longer describes in an export of ``features``: the options left
    off, and the pack's own switches (what a comment says of an option that is on stays true)."""
    off = [o.define[3:] for o in OPTIONS if o.values or not getattr(features, o.feature)]
    return re.compile(r"\bPP_(?:X|ANY_MAP|SPECULAR_BLINN|OPTICS|LIGHTS_UBO" + "".join("|" + name for name in off) + r")\b")


def _without_decided(text: str, decided: re.Pattern) -> str:
    """A comment's text without what it says of decided options: a parenthesis or a clause
    (between semicolons) that names one goes, and the whole sentence when its first clause does
    (the option is its subject); what remains ends as a sentence does."""
    text = re.sub(r"\s*\([^()]*\)", lambda m: "" if decided.search(m.group(0)) else m.group(0), text)
    sentences = []
    for sentence in re.split(r"(?<=\.)\s+", text):
        parts = sentence.split("; ")
        clauses = [] if decided.search(parts[0]) else [c for c in parts if not decided.search(c)]
        if clauses:
            kept = "; ".join(clauses).strip()
            sentences.append(kept if kept.endswith((".", ":", ")")) else kept.rstrip(",;") + ".")
    return " ".join(sentences)


def _scrub_comments(text: str, decided: re.Pattern) -> str:
    """``text`` without the comments meant for the pack's maintainers, and with what comments say
    of options the fold decided taken out (:func:`_without_decided`; a block that keeps nothing
    goes, the rest is wrapped again); end-of-line comments of either kind go. Runs of blank lines
    merge."""
    import textwrap

    lines = text.split("\n")
    out: list[str] = []
    k = 0
    while k < len(lines):
        line = lines[k]
        if line.lstrip().startswith("//"):
            end = k
            while end + 1 < len(lines) and lines[end + 1].lstrip().startswith("//"):
                end += 1
            block = lines[k:end + 1]
            k = end + 1
            if any(_INTERNAL.search(b) for b in block):
                continue
            if any(decided.search(b) for b in block):
                indent = block[0][:len(block[0]) - len(block[0].lstrip())]
                words = _without_decided(" ".join(b.strip()[2:].strip() for b in block), decided)
                if not words:
                    continue
                block = textwrap.wrap(words, width=100 - len(indent) - 3, break_long_words=False,
                                      break_on_hyphens=False)
                block = [f"{indent}// {b}" for b in block]
            out.extend(block)
            continue
        k += 1
        if "//" in line:
            code, comment = line.split("//", 1)
            if _INTERNAL.search(comment) or decided.search(comment):
                line = code.rstrip()
        if line.strip() == "" and (not out or out[-1].strip() == ""):
            continue
        out.append(line)
    return "\n".join(out).rstrip("\n") + "\n"


def _strip_declarations(text: str) -> str:
    """``text`` without the global uniform and constant declarations no other line uses (a
    chunk declares every name its options may read)."""
    lines = text.split("\n")
    while True:
        code = [line.split("//", 1)[0] for line in lines]
        unused = []
        for k, line in enumerate(code):
            m = re.match(r"^(?:uniform|const)\s+\w+\s+([A-Za-z_]\w*)\b", line)
            if m and not any(re.search(rf"\b{m.group(1)}\b", other) for j, other in enumerate(code) if j != k):
                unused.append(k)
        if not unused:
            return "\n".join(lines)
        lines = [line for k, line in enumerate(lines) if k not in set(unused)]


def _rename(text: str, renames: dict[str, str]) -> str:
    """Each of our names replaced by the app's, as a whole word, code and comments alike; an
    end-of-line comment keeps its column where the renamed code still fits before it."""
    if not renames:
        return text

    def swap(part: str) -> str:
        return _IDENT.sub(lambda m: renames.get(m.group(0), m.group(0)), part)

    out = []
    for line in text.split("\n"):
        code, sep, comment = line.partition("//")
        if sep and code.strip():
            column = len(code)
            new_code = swap(code).rstrip()
            line = new_code + " " * max(column - len(new_code), 2) + "//" + swap(comment)
        else:
            line = swap(line)
        out.append(line)
    return "\n".join(out)


def _header(spec: ExportSpec, command: str | None) -> list[str]:
    return [f"// {HEADER.format(version=__version__)} {command or spec.describe()}",
            "// Made from the phongpack shaders; docs/shaders.md of phongpack describes the interface."]


def export_texts(spec: ExportSpec, command: str | None = None, glsl_dir: Path | None = None) -> dict[str, str]:
    """The vertex and fragment texts of ``spec`` (``{"vert": ..., "frag": ...}``); ``command``:
    the command line that asked for them, for the header (None: the spec in words)."""
    from .shaders import default_glsl_dir, program_sources

    features = spec.features()
    defines = {**variant_defines(spec.shading, None, spec.max_lights), **features.defines()}
    if spec.lights == "ubo":  # set only here: the arrays export is the text it was before the block
        defines["PP_LIGHTS_UBO"] = 1
    sources = program_sources(glsl_dir or default_glsl_dir(), spec.shading, defines, line_directives=False,
                              api=spec.api)
    decided = _decided(features)
    texts = {stage: _scrub_comments(_strip_declarations(_strip_functions(fold(src.text, where=f"{spec.shading}.{stage}"))),
                                    decided)
             for stage, src in zip(("vert", "frag"), sources)}
    renames = dict(spec.renames)
    _check_renames(spec, renames, texts)
    out = {}
    for stage, text in texts.items():
        lines = _rename(text, renames).split("\n")
        out[stage] = "\n".join(lines[:1] + _header(spec, command) + lines[1:])  # right after #version
    return out


def _code_words(texts: dict[str, str]) -> set[str]:
    """The names the code of ``texts`` uses (not a member or swizzle after a dot, not a comment's words)."""
    return {w for text in texts.values() for line in text.split("\n")
            for w in re.findall(r"(?<![.\w])[A-Za-z_]\w*", line.split("//", 1)[0])}


def _check_renames(spec: ExportSpec, renames: dict[str, str], texts: dict[str, str]) -> None:
    """Each rename is of one of our names the export holds, to a GLSL identifier it does not use."""
    words = _code_words(texts)
    ours = set(OUR_UNIFORMS) | set(OUR_ATTRIBUTES) | set(OUR_BLOCKS)
    seen: dict[str, str] = {}
    renamed: set[str] = set()
    for name, yours in spec.renames:
        if name in renamed:
            raise PhongpackError(f"{opt('rename')} {name}={yours}: {name} is renamed twice")
        renamed.add(name)
        if name not in ours:
            raise PhongpackError(f"{opt('rename')} {name}={yours}: {name} is not a phongpack uniform or attribute")
        if name not in words:
            bringer = next((o for o in OPTIONS if name in o.names), None)
            # An option that takes it away (the fixed-function model's viewer is u_viewer, not u_eye).
            remover = next((o for o in spec.options if name in _code_words(
                export_texts(replace(spec, options=tuple(x for x in spec.options if x != o), renames=())))), None)
            why = (f"it comes with {opt('option', bringer.feature.replace('_', '-'))}" if bringer is not None
                   else f"it comes with {opt('lights', 'ubo')}" if name in OUR_BLOCKS
                   else f"{opt('option', remover)} leaves it out" if remover is not None
                   else f"{spec.shading} does not read it")
            raise PhongpackError(f"{opt('rename')} {name}={yours}: the export has no {name} ({why})")
        if not re.fullmatch(r"[A-Za-z_]\w*", yours):
            raise PhongpackError(f"{opt('rename')} {name}={yours}: expected a GLSL identifier for {name}")
        if yours in GLSL_RESERVED:
            raise PhongpackError(f"{opt('rename')} {name}={yours}: {yours} is a GLSL keyword or reserved word")
        if yours.startswith("gl_") or "__" in yours:
            raise PhongpackError(f"{opt('rename')} {name}={yours}: GLSL reserves names that begin with gl_ or hold "
                                 "two underscores in a row")
        if yours in words or yours in seen:
            raise PhongpackError(f"{opt('rename')} {name}={yours}: the program already uses {yours}")
        seen[yours] = name


def program_table(spec: ExportSpec, command: str | None = None) -> str:
    """``SHADING.toml``: the files, the API, the equation and the app's names for ours, and in
    ``[export]`` what the export was asked for (what :func:`check_export` makes again)."""
    uniforms = [(o, y) for o, y in spec.renames if o in OUR_UNIFORMS or o in OUR_BLOCKS]
    attributes = [(o, y) for o, y in spec.renames if o in OUR_ATTRIBUTES]
    quoted = ", ".join(f'"{name}"' for name in spec.options)
    renames = ", ".join(f'["{o}", "{y}"]' for o, y in spec.renames)
    lines = [f"# {HEADER.format(version=__version__)} {command or spec.describe()}",
             f'vertex = "{spec.shading}.vert"', f'fragment = "{spec.shading}.frag"',
             f'shading = "{spec.shading}"', f'api = "{spec.api}"', "", "[uniforms]"]
    lines += [f'{o} = "{y}"' for o, y in uniforms] + ["", "[attributes]"] + [f'{o} = "{y}"' for o, y in attributes]
    lines += ["", "[export]", f'version = "{__version__}"', f"max_lights = {spec.max_lights}",
              f"options = [{quoted}]", f'tone_map = "{spec.tone_map}"', f'encoding = "{spec.encoding}"',
              f"renames = [{renames}]"]
    # The arrays, the default, write no line: an arrays export's table is what it was before the block.
    lines += [f'lights = "{spec.lights}"'] if spec.lights != "arrays" else []
    return "\n".join(lines) + "\n"


def export_files(spec: ExportSpec, command: str | None = None) -> dict[str, bytes]:
    """File name -> bytes of everything an export writes (``command``: for the headers)."""
    texts = export_texts(spec, command)
    return {f"{spec.shading}.vert": texts["vert"].encode(), f"{spec.shading}.frag": texts["frag"].encode(),
            f"{spec.shading}.toml": program_table(spec, command).encode()}


def write_export(spec: ExportSpec, out: Path, overwrite: bool = False, command: str | None = None) -> list[Path]:
    """Write the export into ``out`` (made if missing), all files or none; files of an earlier
    export are replaced only with ``overwrite``, and never a file export did not write."""
    from ..imageio import check_output_folder, write_files

    files = export_files(spec, command)  # every refusal of the spec comes before the folder is touched
    out = check_output_folder(out, opt("out"))
    for name in files:
        path = out / name
        if path.exists():
            if not _written_by_export(path):
                raise PhongpackError(f"{opt('out')} {out}: {name} is not a file phongpack export wrote; "
                                     "move it away or choose another folder")
            if not overwrite:
                raise PhongpackError(f"{opt('out')} {out}: already holds an export ({name}); pass "
                                     f"{opt('overwrite')} to replace it")
    write_files(out, files)
    return [out / name for name in files]


def _written_by_export(path: Path) -> bool:
    try:
        with path.open("r", encoding="utf-8", errors="replace") as f:
            head = [f.readline() for _ in range(3)]
    except OSError:
        return False
    return any(HEADER.split("{")[0] in line and "export:" in line for line in head)


def _spec_of(table: Path) -> tuple[ExportSpec, str]:
    """The ExportSpec an export's program table records, and the version that wrote it."""
    import tomllib

    try:
        data = tomllib.loads(table.read_text(encoding="utf-8"))
        record = data["export"]
        spec = ExportSpec(str(data["shading"]), str(data["api"]), int(record["max_lights"]),
                          tuple(str(o) for o in record["options"]),
                          tuple((str(o), str(y)) for o, y in record["renames"]),
                          str(record.get("tone_map", "none")), str(record.get("encoding", "linear")),
                          str(record.get("lights", "arrays")))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, KeyError, TypeError, ValueError) as exc:
        raise PhongpackError(f"{table}: not the program table of an export ({type(exc).__name__}: {exc})") from None
    return spec, str(record.get("version", "?"))


def _body(text: str) -> list[str]:
    """A file's lines but its header line (which names the version and the command)."""
    mark = HEADER.split("{")[0]
    return [line for line in text.split("\n") if not (mark in line and "export:" in line)]


def check_export(folder: Path) -> list[str]:
    """What differs between ``folder``'s export and what this version writes for what its
    program table records (``[export]``): one line per file that differs, naming its first
    differing line and both texts; none when equal (the header lines, which name the version
    and the command, aside)."""
    import itertools

    if folder.is_file():
        raise PhongpackError(f"{opt('check')} {folder}: expected the export's folder, not one of its files")
    tables = [t for t in sorted(folder.glob("*.toml")) if _written_by_export(t)] if folder.is_dir() else []
    if not tables:
        raise PhongpackError(f"{opt('check')} {folder}: no export here (no .toml that phongpack export wrote)")
    differences = []
    for table in tables:
        spec, version = _spec_of(table)
        try:
            files = export_files(spec)
        except PhongpackError as exc:  # a hand-edited record: say where the value came from
            raise PhongpackError(f"{table}: its [export] record asks for what export refuses: {exc}") from None
        for name, data in files.items():
            path = folder / name
            if not path.is_file():
                differences.append(f"{path}: missing")
                continue
            try:
                have_lines = path.read_text(encoding="utf-8").split("\n")
            except (OSError, UnicodeDecodeError) as exc:
                differences.append(f"{path}: cannot be read as the UTF-8 text an export writes ({exc})")
                continue
            want_lines = data.decode().split("\n")
            if _body("\n".join(have_lines)) != _body("\n".join(want_lines)):
                mark = HEADER.split("{")[0]
                line = next(k for k, (a, b) in enumerate(itertools.zip_longest(have_lines, want_lines))
                            if a != b and not (mark in (a or "") and mark in (b or "")))
                have_text = have_lines[line] if line < len(have_lines) else "(end of file)"
                want_text = want_lines[line] if line < len(want_lines) else "(end of file)"
                differences.append(f"{path}:{line + 1}: differs from what phongpack {__version__} writes for the "
                                   f"export its program table records (made by {version}): the file has "
                                   f"{have_text.strip()!r}, the export {want_text.strip()!r}")
    return differences
