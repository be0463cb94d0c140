"""The ``phongpack`` command line: ``render``, ``check``, ``compare``, ``regress``, ``report merge``,
``info`` and ``dist``.

Every bad input ends with one line on stderr (``phongpack: error: ...``), exit status 2, no
traceback and no output file. Outputs are validated before anything is rendered.
"""

from __future__ import annotations

import argparse
import re
import sys
from contextlib import nullcontext
from pathlib import Path
from typing import NoReturn, Sequence

from . import __version__
from .choices import (APIS, BACKENDS, ENCODINGS, NORMALS, SPECULARS, TONE_MAPS, UP_AXES, UPDATE_MODES,
                      VISIBILITY_SOURCES)
from .errors import PhongpackError, spell
from .model.options import EXPORT_OPTION_NAMES
from .model.variants import DEFAULT_MAX_LIGHTS, VARIANTS  # pure Python: --help loads no GL or NumPy

EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage block) and exit status 2."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        # A value that starts with '-' and a digit ("--shard -1/3") is a value, as from Python 3.13
        # on: its flag then names what is wrong with it, not "expected one argument".
        self._negative_number_matcher = re.compile(r"^-\.?\d")

    def error(self, message: str) -> NoReturn:
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)


def parse_size(text: str) -> tuple[int, int]:
    """``WxH`` -> (W, H), both positive integers."""
    match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not match or int(match.group(1)) <= 0 or int(match.group(2)) <= 0:
        raise argparse.ArgumentTypeError(f"expected WxH with positive integers, e.g. 512x512; got {text!r}")
    return int(match.group(1)), int(match.group(2))


def _positive(text: str) -> float:
    """A finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number; got {text!r}")
    return value


def _fraction(text: str) -> float:
    """A number from 0 to 1."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0 <= value <= 1:
        raise argparse.ArgumentTypeError(f"expected a number from 0 to 1; got {text!r}")
    return value


def _common(parser: argparse.ArgumentParser) -> None:
    """Options every rendering command shares."""
    parser.add_argument("--scene", type=Path, help="scene file (.toml or .json)")
    parser.add_argument("--specular", choices=SPECULARS, help="override the variant's highlight model")
    parser.add_argument("--size", type=parse_size, metavar="WxH", help="image size, overrides [render]")
    parser.add_argument("--backend", choices=("auto", *BACKENDS), default=None,
                        help="GL context backend (default: PHONGPACK_BACKEND or auto)")
    _api_option(parser)
    parser.add_argument("--glsl-dir", type=Path, default=None,
                        help="load shader sources from this folder (default: PHONGPACK_GLSL_DIR or the pack's glsl/)")
    parser.add_argument("--max-lights", type=int, default=DEFAULT_MAX_LIGHTS, metavar="N",
                        help=f"MAX_LIGHTS define, the light arrays' capacity (default {DEFAULT_MAX_LIGHTS})")
    _model_options(parser)


def _api_option(parser: argparse.ArgumentParser) -> None:
    """--api: desktop OpenGL (330 core shaders) or OpenGL ES 3 (300 es shaders)."""
    parser.add_argument("--api", choices=APIS, default=None,
                        help="client API: gl, desktop OpenGL 3.3 core, compiles #version 330 core files (default, or "
                             "what a program table or cases file says); "
                             "gles, OpenGL ES 3 through EGL, compiles #version 300 es files (glsl/dist/300es) as they are")


def _model_options(parser: argparse.ArgumentParser) -> None:
    """How a model file is read: its normals and its up axis (override [model] normals and up)."""
    parser.add_argument("--normals", choices=NORMALS, default=None,
                        help="the file's own vertex normals (computed where it has none; default), always "
                             "computed smooth ones, or flat (faceted) shading")
    parser.add_argument("--up", choices=UP_AXES, default=None,
                        help="the model's up axis: z turns a Z-up file upright; auto (default) is z for STL, else y")


def apply_model_options(scene, args: argparse.Namespace):
    """The scene with --normals and --up applied over its [model] keys."""
    from dataclasses import replace

    if getattr(args, "normals", None):
        scene = replace(scene, normals=args.normals)
    if getattr(args, "up", None):
        scene = replace(scene, up=args.up)
    return scene


def print_warnings(command: str, loaded, scene) -> None:
    """The model's load warnings (a missing texture, a suspicious material), one line each."""
    from .model.frame import load_warnings

    for warning in load_warnings(loaded, scene):
        print(f"phongpack {command}: warning: {warning}", file=sys.stderr)


def _assignment(text: str) -> tuple[str, str]:
    """``NAME=VALUE`` -> (NAME, VALUE)."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE; got {text!r}")
    return name.strip(), value.strip()


def _program_options(parser: argparse.ArgumentParser) -> None:
    """Options that name a program by its files and set its interface."""
    parser.add_argument("--vertex", type=Path, metavar="F", help="your vertex shader file (with --fragment), "
                        "compiled as it is, instead of a variant of --glsl-dir")
    parser.add_argument("--fragment", type=Path, metavar="F", help="your fragment shader file (with --vertex)")
    parser.add_argument("--program", type=Path, metavar="TABLE",
                        help="a program table (what phongpack export writes): the two files, their API and your "
                             "names for ours, instead of --vertex, --fragment and --rename")
    parser.add_argument("--rename", type=_assignment, action="append", default=[], metavar="OURS=YOURS",
                        help="your name for one of our uniforms or attributes, e.g. u_eye=uCameraPos (repeatable)")
    parser.add_argument("--uniform", type=_assignment, action="append", default=[], metavar="NAME=VALUE",
                        help="value of a uniform of your own, e.g. u_time=0.5 or u_tint=1,0.9,0.8 (repeatable)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = _Parser(prog="phongpack", description="GLSL lighting shaders and a headless harness that proves them.")
    parser.add_argument("--version", action="version", version=f"phongpack {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    render = sub.add_parser("render", help="render a model to .png or .npy")
    render.add_argument("model", type=Path, metavar="MODEL", help="mesh file (anything trimesh loads)")
    _common(render)
    render.add_argument("--shading", choices=tuple(VARIANTS), default="phong")
    _program_options(render)
    render.add_argument("--srgb", action="store_true", help="sRGB-encode the 8-bit PNG")
    render.add_argument("-o", "--output", type=Path, required=True, metavar="OUT", help=".png (RGBA8) or .npy (float32)")
    render.add_argument("--overwrite", action="store_true", help="replace OUT if it exists")
    render.add_argument("--print-scene", action="store_true",
                        help="print the scene as resolved (camera, lights, lighting, material, model matrix) as a "
                             "scene file that draws the same image")
    render.set_defaults(func=cmd_render)

    check = sub.add_parser("check", help="render every variant (or every case of a cases file) on the GPU and with "
                           "the oracle, compare")
    check.add_argument("model", type=Path, metavar="MODEL|CASES",
                       help="mesh file (anything trimesh loads), or a cases file (.toml) as regress reads")
    _common(check)
    check.add_argument("--shading", default=None, help="all (default), or a comma-separated list of variants; "
                       "with --vertex/--fragment, the one variant the files implement")
    _program_options(check)
    check.add_argument("--visibility", choices=VISIBILITY_SOURCES, default="raycast",
                       help="who decides which triangle covers each pixel for the oracle (default raycast)")
    check.add_argument("--tol", type=_positive, default=None, metavar="T",
                       help="per-channel tolerance on linear colour (default 1e-3)")
    check.add_argument("--max-over", type=_fraction, default=None, metavar="F",
                       help="share of pixels allowed over --tol (default 0.001)")
    check.add_argument("--max-coverage-mismatch", type=_fraction, default=None, metavar="F",
                       help="share of pixels allowed to differ in coverage (default 0.001)")
    check.add_argument("--max-abs", type=_positive, default=None, metavar="A",
                       help="largest error allowed on all but 2 compared pixels "
                            "(default: per --visibility, growing with the shininess; docs/oracle.md)")
    check.add_argument("--report", type=Path, metavar="DIR", help="write images, diffs and metrics.json here")
    check.add_argument("--overwrite", action="store_true", help="replace an existing report in DIR")
    check.add_argument("--shard", metavar="I/N", help="of a cases file, only the cases of shard I of N "
                       "(by a hash of each case's name)")
    check.set_defaults(func=cmd_check)

    compare = sub.add_parser("compare", help="models x shading variants in one labelled picture")
    compare.add_argument("models", type=Path, nargs="*", metavar="MODEL", help="meshes (default: the bundled models)")
    compare.add_argument("--scene", type=Path, help="scene file (.toml or .json)")
    compare.add_argument("--shading", default=None, help="comma-separated variants (default: all six: gouraud, phong, blinn-phong, mirror, glass, dispersion)")
    compare.add_argument("--specular", choices=SPECULARS, help="override the variants' highlight model")
    compare.add_argument("--oracle", action="store_true", help="add the oracle's image of each variant")
    compare.add_argument("--diff", action="store_true", help="add the |GPU - oracle| heatmap of each variant")
    compare.add_argument("--pyrender", action="store_true", help="add pyrender's render of the same scene")
    compare.add_argument("--tile", type=parse_size, metavar="WxH", help="tile size (default 256x256)")
    compare.add_argument("--turntable", type=int, metavar="N", help="also write N views around each model (GIF)")
    compare.add_argument("--srgb", action="store_true", help="sRGB-encode the tiles")
    compare.add_argument("--backend", choices=("auto", *BACKENDS), default=None)
    _api_option(compare)
    compare.add_argument("--glsl-dir", type=Path, default=None)
    compare.add_argument("--max-lights", type=int, default=DEFAULT_MAX_LIGHTS, metavar="N")
    _model_options(compare)
    compare.add_argument("-o", "--output", type=Path, required=True, metavar="OUT", help="picture (.png, .jpg, .webp, ...)")
    compare.add_argument("--html", type=Path, metavar="OUT.html", help="also write a page with the grid and metrics")
    compare.add_argument("--overwrite", action="store_true", help="replace existing outputs")
    compare.set_defaults(func=cmd_compare)

    regress = sub.add_parser("regress", help="render the cases of a cases file and compare with baselines")
    regress.add_argument("cases", type=Path, metavar="CASES", help="cases file (TOML)")
    regress.add_argument("--baselines", type=Path, metavar="DIR", help="baseline folder (default: CASES' folder/baselines)")
    regress.add_argument("--update", nargs="?", const="changed", default=None, type=_update_mode,
                         metavar="changed|missing|all|facts",
                         help="write baselines: bare or =changed, for the cases that failed or had none; =missing, only "
                              "where none is; =all, every case's; =facts, only the stored facts of the cases that pass "
                              "(their images kept)")
    regress.add_argument("--report", type=Path, metavar="DIR", help="write an HTML report here")
    regress.add_argument("--renderer-key", metavar="KEY", default=None,
                         help="with [baselines] per_renderer = true: the set of baselines to read and write (default: "
                              "a slug of GL_RENDERER, e.g. llvmpipe or nvidia-geforce-rtx-3080)")
    regress.add_argument("--prune", action="store_true",
                         help="remove the baselines in the folder that no case of CASES names (listed in any case)")
    regress.add_argument("--glsl-dir", type=Path, default=None, help="shader sources to test")
    regress.add_argument("--backend", choices=("auto", *BACKENDS), default=None)
    _api_option(regress)
    regress.add_argument("--max-lights", type=int, default=DEFAULT_MAX_LIGHTS, metavar="N")
    regress.add_argument("-j", "--jobs", type=int, default=1, metavar="N", help="render with N processes")
    regress.add_argument("--shard", metavar="I/N", help="only the cases of shard I of N (by a hash of each case's name)")
    regress.set_defaults(func=cmd_regress)

    report = sub.add_parser("report", help="work with HTML reports: merge the reports of several shards, approve a run's candidates")
    report_sub = report.add_subparsers(dest="report_command", required=True, parser_class=_Parser)
    merge = report_sub.add_parser("merge", help="merge the --report folders of several shards into one report")
    merge.add_argument("out", type=Path, metavar="OUT", help="the merged report's folder (must not exist)")
    merge.add_argument("dirs", type=Path, nargs="+", metavar="DIR", help="report folders of regress or check")
    merge.add_argument("--overwrite", action="store_true", help="replace an earlier report in OUT")
    merge.set_defaults(func=cmd_report_merge)

    approve = report_sub.add_parser("approve", help="write a regress report's candidates (its failed or missing "
                                                    "cases', or the CASEs named) as the new baselines")
    approve.add_argument("report", type=Path, metavar="REPORT", help="a regress --report folder (or a merged one)")
    approve.add_argument("cases", nargs="*", metavar="CASE", help="only these cases (default: every failed or missing one)")
    approve.add_argument("--baselines", type=Path, metavar="DIR",
                         help="write into DIR instead of the folder the run recorded")
    approve.set_defaults(func=cmd_report_approve)

    info = sub.add_parser("info", help="show each backend's and API's status and GL limits")
    info.add_argument("--backend", choices=("auto", *BACKENDS), default=None, help="probe only this backend")
    info.add_argument("--api", choices=APIS, default=None,
                      help="probe only this client API (default: both, gl on each backend and gles on EGL)")
    info.set_defaults(func=cmd_info)

    export = sub.add_parser("export", help="write the two shader files of one variant for an app: its options, "
                                           "its names, folded into plain GLSL (or --check an earlier export)")
    export.add_argument("shading", nargs="?", choices=tuple(VARIANTS), help="the variant to export")
    export.add_argument("--out", type=Path, help="folder for SHADING.vert, SHADING.frag and SHADING.toml")
    export.add_argument("--api", choices=APIS, default="gl",
                        help="gl: #version 330 core (default); gles: #version 300 es, for OpenGL ES 3 and WebGL2")
    export.add_argument("--max-lights", type=int, default=DEFAULT_MAX_LIGHTS, metavar="N",
                        help=f"capacity of the light arrays (default {DEFAULT_MAX_LIGHTS})")
    export.add_argument("--lights", choices=("arrays", "ubo"), default="arrays",
                        help="arrays: the light data as uniform arrays (default); ubo: as one std140 uniform block, "
                             "PPLights, at binding point 0 (docs/shaders.md)")
    export.add_argument("--option", action="append", default=[], metavar="NAME",
                        help="turn an option on (repeat): " + ", ".join(EXPORT_OPTION_NAMES))
    export.add_argument("--rename", action="append", default=[], metavar="OURS=YOURS",
                        help="your name for one of our uniforms or attributes (repeat)")
    export.add_argument("--tone-map", choices=TONE_MAPS, default="none",
                        help="with --option output: the tone map compiled in (default none)")
    export.add_argument("--encoding", choices=ENCODINGS, default="linear",
                        help="with --option output: linear (default) or srgb, for a framebuffer that is not sRGB")
    export.add_argument("--overwrite", action="store_true", help="replace the files of an earlier export")
    export.add_argument("--check", type=Path, metavar="DIR",
                        help="say whether DIR's export is what this version writes for what its program table records")
    export.set_defaults(func=cmd_export)

    dist = sub.add_parser("dist", help="regenerate (or --check) the self-contained shaders in glsl/dist")
    dist.add_argument("--check", action="store_true")
    dist.set_defaults(func=cmd_dist)
    return parser


def load_inputs(args: argparse.Namespace):
    """Scene (with --size applied) and mesh from the arguments; raises PhongpackError."""
    from .model.meshes import load_mesh
    from .model.scene import Scene, load_scene

    scene = load_scene(args.scene) if args.scene else Scene()
    if args.size:
        scene = scene.with_size(*args.size)
    scene = apply_model_options(scene, args)
    loaded = load_mesh(args.model, scene.normals or "file")
    print_warnings(args.command, loaded, scene)
    return scene, loaded


def make_renderer(args: argparse.Namespace):
    """A Renderer from --backend, --api, --glsl-dir and --max-lights."""
    return renderer_options(args).create()


def renderer_options(args: argparse.Namespace):
    """The typed renderer settings of --backend, --api, --glsl-dir and --max-lights."""
    from .gl.renderer import RendererOptions

    return RendererOptions(backend=args.backend, glsl_dir=args.glsl_dir, max_lights=args.max_lights, api=args.api)


def _number_list(text: str, flag: str) -> float | int | tuple:
    """``0.5`` -> 0.5, ``3`` -> 3, ``1,0.9,0.8`` -> (1, 0.9, 0.8)."""
    values = []
    for part in text.split(","):
        try:
            values.append(int(part) if part.strip().lstrip("+-").isdigit() else float(part))
        except ValueError:
            raise PhongpackError(f"{flag}: expected numbers separated by commas; got {text!r}") from None
    return values[0] if len(values) == 1 else tuple(values)


def require_pair(args: argparse.Namespace) -> None:
    """--vertex and --fragment come together."""
    if (args.vertex is None) != (args.fragment is None):
        raise PhongpackError(f"--{'fragment' if args.fragment is None else 'vertex'}: required with "
                             f"--{'vertex' if args.fragment is None else 'fragment'} (a program is two files)")


def program_spec(args: argparse.Namespace, shading: str | None):
    """The ProgramSpec of --vertex/--fragment (or the variant ``shading``), --rename and --uniform."""
    from .model.program import OUR_ATTRIBUTES, ProgramSpec, files_spec, parse_interface, parse_uniform_values

    renames: dict[str, dict[str, str]] = {"uniforms": {}, "attributes": {}}
    for ours, theirs in args.rename:
        renames["attributes" if ours in OUR_ATTRIBUTES else "uniforms"][ours] = theirs
    interface = parse_interface(renames, "--rename")
    uniforms = parse_uniform_values({name: list(v) if isinstance(v, tuple) else v
                                     for name, v in ((n, _number_list(x, f"--uniform {n}")) for n, x in args.uniform)},
                                    "--uniform")
    if args.program is not None:
        from dataclasses import replace

        from .model.program import load_program_table

        clash = next((flag for flag, value in (("--vertex", args.vertex), ("--fragment", args.fragment),
                                               ("--rename", args.rename), ("--specular", args.specular)) if value), None)
        if clash:
            raise PhongpackError(f"{clash}: not with --program (the program table names the files and the names)")
        spec, api = load_program_table(args.program)
        if args.api is not None and args.api != api:
            raise PhongpackError(f"--api {args.api}: the program table {args.program} is for {api}")
        args.api = api  # the renderer is made for the table's API
        return replace(spec, uniforms=uniforms, shading=spec.shading or shading)
    require_pair(args)
    if args.vertex is not None:
        for flag, path in (("--vertex", args.vertex), ("--fragment", args.fragment)):
            if not path.is_file():
                raise PhongpackError(f"{flag} {path}: file not found")
        if args.specular:
            raise PhongpackError("--specular: a program given by --vertex/--fragment fixes its own highlight")
        return files_spec(args.vertex, args.fragment, shading=shading, interface=interface, uniforms=uniforms)
    return ProgramSpec(shading=shading, specular=args.specular, interface=interface, uniforms=uniforms)


def cmd_render(args: argparse.Namespace) -> int:
    """``phongpack render``: one variant of one model to one image file."""
    from .gl.drawing import encodes_srgb
    from .gl.notes import drawing_notes
    from .imageio import check_output, write_image

    check_output(args.output, overwrite=args.overwrite)
    scene, loaded = load_inputs(args)
    spec = program_spec(args, args.shading)
    with make_renderer(args) as renderer:
        loaded, frame = renderer.resolve(loaded, scene)
        image, drawing = renderer.draw_frame(loaded, frame, spec)
        if args.srgb and encodes_srgb(spec, drawing):
            raise PhongpackError("--srgb: the program encodes sRGB already (its output stage: "
                                 + ("the export's --encoding srgb" if spec.from_files else "the scene's [output] "
                                    'encoding = "srgb"') + "); drop --srgb")
        notes = drawing_notes(drawing)
        if args.print_scene:
            from .model.scenetext import scene_toml

            print(scene_toml(frame, str(args.model), loaded.normals_mode), end="")
        backend = renderer.backend + (" (OpenGL ES)" if renderer.api == "gles" else "")
    mark = "# " if args.print_scene else ""  # the output stays a scene file: the rest are its comments
    for note in notes:
        print(f"{mark}note: {note}")
    write_image(args.output, image, srgb=args.srgb, overwrite=args.overwrite)
    print(f"{mark}{args.output}: {image.shape[1]}x{image.shape[0]} {spec.label} on {backend}")
    return 0


def _check_gates(args: argparse.Namespace):
    """The gates of --tol, --max-over and --max-coverage-mismatch (defaults from docs/oracle.md)."""
    from .verify.check import CheckGates

    defaults = CheckGates()
    return CheckGates(tol=args.tol or defaults.tol, max_abs=args.max_abs,
                      max_over=defaults.max_over if args.max_over is None else args.max_over,
                      max_coverage_mismatch=(defaults.max_coverage_mismatch if args.max_coverage_mismatch is None
                                             else args.max_coverage_mismatch))


def cmd_check(args: argparse.Namespace) -> int:
    """``phongpack check``: GPU versus oracle, one row per variant (or per case); 0 all pass, 1 any fails."""
    from .verify.check_cases import is_cases_file

    if is_cases_file(args.model):
        return _check_cases(args)
    if args.shard is not None:
        raise PhongpackError("--shard: applies to check of a cases file (.toml) only; the check of one model "
                             "runs its variants in one go")
    from . import __version__ as version
    from .gl.notes import drawing_notes
    from .verify.check import CheckReport, check_report_dir, format_table, iter_check, parse_variants
    from .model.frame import lighting_summary

    require_pair(args)
    files = args.vertex is not None or args.program is not None
    if files:
        from .model.program import infer_shading, load_program_table

        if args.program is not None:
            shading = args.shading or load_program_table(args.program)[0].shading
        else:
            shading = args.shading or (infer_shading(args.fragment) if args.fragment else None)
        if shading is None or "," in shading or shading == "all":
            raise PhongpackError("--shading: with --vertex/--fragment (or a program table that names none), name the "
                                 f"one variant the files implement ({', '.join(VARIANTS)})")
        variants = parse_variants(shading)
    else:
        variants = parse_variants(args.shading or "all")
        if args.shading in (None, "all"):  # every variant the shader folder draws
            from .gl.shaders import default_glsl_dir, drawable_variants

            variants, lacking = drawable_variants(args.glsl_dir)
            if lacking:
                print(f"note: {args.glsl_dir or default_glsl_dir()} has no files for {', '.join(lacking)}; "
                      f"checking {', '.join(variants)}")
    spec = program_spec(args, variants[0])
    if args.program is not None and spec.shading != variants[0]:  # --shading names the equation checked
        from dataclasses import replace as _replace

        spec = _replace(spec, shading=variants[0])
    report = check_report_dir(args.report, args.overwrite) if args.report else None
    gates = _check_gates(args)
    scene, loaded = load_inputs(args)
    # The report's files are staged as each variant is judged and land together at the end.
    with (CheckReport(report, model=Path(str(args.model)).name) if report else nullcontext()) as pictures:
        with make_renderer(args) as renderer:
            loaded, frame = renderer.resolve(loaded, scene)
            results = []
            # One variant's images at a time: each is written (staged) and dropped before the next is drawn.
            for result in iter_check(renderer, loaded, frame, variants, args.specular, args.visibility, gates,
                                     spec=spec, images=report is not None):
                if pictures is not None:
                    pictures.add(result)
                results.append(result.without_images())
                del result  # before the next variant is drawn: one variant's images at a time
            notes = drawing_notes(results[-1].drawing) if results else []
            context = {"model": str(args.model), "scene": str(args.scene) if args.scene else None,
                       "visibility": args.visibility, "size": [frame.width, frame.height], "lights": len(frame.lights),
                       "lighting": lighting_summary(frame),
                       "backend": renderer.backend, "api": renderer.api, "gl_renderer": renderer.info["GL_RENDERER"],
                       "gl_version": renderer.info["GL_VERSION"], "phongpack": version,
                       "program": spec.label if files else str(renderer.glsl_dir),
                       "tol": gates.tol, "max_over": gates.max_over, "max_coverage_mismatch": gates.max_coverage_mismatch,
                       "max_abs": results[0].max_abs_gate if results else args.max_abs}
        for note in notes:
            print(f"note: {note}")
        print(f"{args.model}: {frame.width}x{frame.height}, {lighting_summary(frame)}, visibility {args.visibility}, "
              f"tol {gates.tol:g}, on {context['backend']}" + (" (OpenGL ES)" if context["api"] == "gles" else "")
              + (f", program {spec.label}" if files else ""))
        print(format_table(results, gates))
        if pictures is not None:
            pictures.finish(context)
            print(f"report: {report / 'index.html'}")
    return 0 if all(r.passed for r in results) else 1


def _not_for_cases(args: argparse.Namespace, command: str) -> None:
    """Flags that name one model's inputs do not apply to a cases file: each case names its own."""
    given = [flag for flag, value in (("--scene", args.scene), ("--size", args.size), ("--shading", args.shading),
                                      ("--specular", args.specular), ("--vertex", args.vertex),
                                      ("--fragment", args.fragment), ("--rename", args.rename),
                                      ("--program", args.program),
                                      ("--uniform", args.uniform), ("--normals", args.normals),
                                      ("--up", args.up)) if value]
    if given:
        raise PhongpackError(f"{given[0]}: does not apply to {command} of a cases file (each case names its own "
                             f"model, scene, size and program; the file's [program] table holds renames)")


def warn_unread(command: str, args: argparse.Namespace, read: set) -> None:
    """One warning line naming the files of --glsl-dir that no case read."""
    from .gl.shaders import unread_warning

    warning = unread_warning(args.glsl_dir, read) if args.glsl_dir is not None else None
    if warning:
        print(f"phongpack {command}: {spell(warning)}", file=sys.stderr)


def _check_cases(args: argparse.Namespace) -> int:
    """``phongpack check CASES.toml``: every case against the oracle, with regress's rows and report."""
    from .verify.cases import cases_api, load_cases
    from .verify.check import check_report_dir
    from .verify.check_cases import iter_check_cases
    from .verify.regress import format_rows
    from .verify.regress import shard_line
    from .verify.report import ReportWriter, write_report
    from .verify.shards import select

    _not_for_cases(args, "check")
    shard = _shard(args)
    every = load_cases(args.model)
    args.api = cases_api(every, args.api, str(args.model))  # the cases' program tables' API unless --api
    cases = select(every, shard, lambda c: c.name)
    report = check_report_dir(args.report, args.overwrite) if args.report else None
    gates = _check_gates(args)
    if shard is not None:
        print(shard_line(shard, len(cases), len(every), args.model))
        if not cases:
            if report is not None:  # an empty report, so that a merge of every shard's report finds this one
                page = write_report(report, [], title="phongpack check report", context={"cases file": args.model},
                                    reference="oracle", shard=str(shard))
                print(f"report: {page}")
            return 0
    # One case's images at a time: its report entry is staged and its images dropped before the
    # next case is drawn; the report lands whole at the end.
    with (ReportWriter(report, gates.tol) if report is not None else nullcontext()) as pictures:
        with make_renderer(args) as renderer:
            results = []
            for result in iter_check_cases(renderer, cases, args.visibility, gates, images=report is not None):
                if pictures is not None:
                    pictures.add(result.entry())
                results.append(result.without_images())
                del result  # before the next case is drawn: one case's images at a time
            read = renderer.files_read()
            folder = renderer.shaders
            gl_renderer = renderer.info["GL_RENDERER"]
        for warning in dict.fromkeys(w for r in results for w in r.facts["warnings"]):
            print(f"phongpack check: warning: {warning}", file=sys.stderr)
        for note in dict.fromkeys(n for r in results for n in r.facts["notes"]):
            print(f"note: {note}")
        entries = [r.entry() for r in results]
        outcomes = [r.outcome() for r in results]
        print(f"{args.model}: {len(cases)} cases against the oracle, visibility {args.visibility}, tol {gates.tol:g}")
        print(format_rows(entries, outcomes))
        passed = sum(o.passed for o in outcomes)
        print(f"{passed} passed, {len(outcomes) - passed} failed")
        if shard is None or shard.count == 1:  # a shard's unread file may be another shard's
            warn_unread("check", args, read)
        if pictures is not None:
            context = {"cases file": args.model, "reference": f"the float64 oracle, visibility {args.visibility}",
                       "GL renderer": gl_renderer, "shaders": str(folder.path)}
            page = pictures.finish(title="phongpack check report", context=context, reference="oracle",
                                   shard=None if shard is None else str(shard))
            print(f"report: {page}")
    return 0 if passed == len(outcomes) else 1


def cmd_compare(args: argparse.Namespace) -> int:
    """``phongpack compare``: the labelled grid of models x variants."""
    from .verify.compare import CompareOptions, run

    return run(CompareOptions(
        output=args.output, models=list(args.models), scene=args.scene, shading=args.shading, specular=args.specular,
        oracle=args.oracle, diff=args.diff, pyrender=args.pyrender, tile=args.tile, turntable=args.turntable,
        srgb=args.srgb, html=args.html, overwrite=args.overwrite, renderer=renderer_options(args),
        normals=args.normals, up=args.up))


def _shard(args: argparse.Namespace):
    """The Shard of --shard I/N, or None; PhongpackError naming --shard otherwise."""
    from .verify.shards import parse_shard

    return None if args.shard is None else parse_shard(args.shard)


def _update_mode(text: str) -> str:
    """``--update=MODE`` of regress: one of choices.UPDATE_MODES."""
    if text not in UPDATE_MODES:
        raise argparse.ArgumentTypeError(f"expected one of {', '.join(UPDATE_MODES)}; got {text!r} (write "
                                         "--update=MODE, or put a bare --update after CASES)")
    return text


def cmd_regress(args: argparse.Namespace) -> int:
    """``phongpack regress``: baselines, one row per case; 0 all pass, 1 any fails, 130 Ctrl-C."""
    from .verify.regress import RegressOptions, run

    return run(RegressOptions(cases=args.cases, baselines=args.baselines, update=args.update, report=args.report,
                              jobs=args.jobs, renderer=renderer_options(args), shard=_shard(args), prune=args.prune,
                              renderer_key=args.renderer_key))


def cmd_report_approve(args: argparse.Namespace) -> int:
    """``phongpack report approve REPORT [CASE ...]``: the report's candidates as the baselines."""
    from .verify.approve import approve

    for done in approve(args.report, list(args.cases), args.baselines):
        print(f"approved {done.name}: {', '.join(str(done.folder / f) for f in done.files)}")
    return 0


def cmd_report_merge(args: argparse.Namespace) -> int:
    """``phongpack report merge OUT DIR...``: one report of several; 0 every case passed, 1 one failed."""
    from .verify.merge import merge_reports

    merged = merge_reports(args.out, list(args.dirs), overwrite=args.overwrite)
    for line in merged.warnings:
        print(f"phongpack report merge: warning: {line}", file=sys.stderr)
    for line in merged.summary_lines():
        print(line)
    print(f"report: {merged.page}")
    return 0 if merged.failed == 0 else 1


def cmd_info(args: argparse.Namespace) -> int:
    """``phongpack info``: each backend's and API's status, GL strings and the limits on lights
    and size; 0 when one works, 1 when none does."""
    from .gl.context import BACKENDS, probe, resolve_backend
    from .gl.renderer import light_limit, size_limit

    chosen = resolve_backend(args.backend)
    print(f"phongpack {__version__}")
    print(f"MAX_LIGHTS default: {DEFAULT_MAX_LIGHTS} (raise with --max-lights N, up to the uniform limit below)")
    # OpenGL ES comes through EGL only: probed when EGL is (auto or egl).
    attempts = [(name, "gl") for name in (BACKENDS if chosen == "auto" else (chosen,)) if args.api in (None, "gl")]
    if args.api in (None, "gles") and chosen in ("auto", "egl"):
        attempts.append(("egl", "gles"))
    if not attempts:
        raise PhongpackError("--api gles: OpenGL ES comes through EGL only; --backend osmesa makes desktop "
                             "OpenGL contexts (use --backend egl or auto)")
    working = 0
    for name, api in attempts:
        label = f"backend {name}" if api == "gl" else f"backend {name}, api gles"
        gl, status = probe(name, api)
        if gl is None:
            print(f"{label}: unavailable: {status}")
            continue
        working += 1
        info = gl.ctx.info
        print(f"{label}: ok")
        print(f"  vendor: {info['GL_VENDOR']}")
        print(f"  renderer: {info['GL_RENDERER']}")
        print(f"  version: {info['GL_VERSION']}")
        print(f"  GLSL version: {gl.glsl_version()}")
        print(f"  shaders: {'#version 330 core (glsl/dist/330)' if api == 'gl' else '#version 300 es (glsl/dist/300es)'}")
        print(f"  max lights: {light_limit(info)} (GL_MAX_VERTEX_UNIFORM_COMPONENTS {info['GL_MAX_VERTEX_UNIFORM_COMPONENTS']}, "
              f"GL_MAX_FRAGMENT_UNIFORM_COMPONENTS {info['GL_MAX_FRAGMENT_UNIFORM_COMPONENTS']}, 20 per light)")
        print(f"  max image side: {size_limit(info)} (GL_MAX_RENDERBUFFER_SIZE {info['GL_MAX_RENDERBUFFER_SIZE']}, "
              f"GL_MAX_VIEWPORT_DIMS {info['GL_MAX_VIEWPORT_DIMS']})")
        gl.release()
    return 0 if working else 1


def cmd_export(args: argparse.Namespace) -> int:
    """``phongpack export``: one variant's two files for an app (or ``--check`` an export)."""
    import shlex

    from .gl.export import ExportSpec, check_export, write_export

    if args.check is not None:
        if args.shading is not None or args.out is not None:
            raise PhongpackError("--check: takes the folder of an export only (its header holds the rest)")
        differences = check_export(args.check)
        for line in differences:
            print(line)
        if not differences:
            print(f"{args.check}: what phongpack {__version__} writes for the export its program table records")
        return 1 if differences else 0
    if args.shading is None or args.out is None:
        raise PhongpackError("export: give SHADING and --out DIR (or --check DIR)")
    renames = []
    for item in args.rename:
        ours, sep, yours = item.partition("=")
        if not sep or not ours or not yours:
            raise PhongpackError(f"--rename {item}: expected OURS=YOURS, e.g. u_eye=cameraPosition")
        renames.append((ours, yours))
    spec = ExportSpec(args.shading, args.api, args.max_lights, tuple(args.option), tuple(renames),
                      tone_map=args.tone_map, encoding=args.encoding, lights=args.lights)
    words = ["phongpack", "export", spec.shading, "--api", spec.api, "--max-lights", str(spec.max_lights)]
    words += ["--lights", spec.lights] if spec.lights != "arrays" else []  # the default, as earlier headers had it
    words += [w for name in spec.options for w in ("--option", name)]
    words += [w for flag, value, off in (("--tone-map", spec.tone_map, "none"), ("--encoding", spec.encoding, "linear"))
              if value != off for w in (flag, value)]
    words += [w for ours, yours in spec.renames for w in ("--rename", f"{ours}={yours}")]
    for path in write_export(spec, args.out, overwrite=args.overwrite, command=shlex.join(words)):
        print(path)
    return 0


def cmd_dist(args: argparse.Namespace) -> int:
    """``phongpack dist``: the self-contained shader copies."""
    from .gl.dist import main as dist_main

    return dist_main(["--check"] if args.check else [])


def flag_spelling(parser: argparse.ArgumentParser, command: str, inner: str | None = None) -> dict[str, str]:
    """Option field -> the flag that sets it in ``command`` (its long form; ``inner``: the
    subcommand of ``command``, as merge of ``report``), for messages."""
    from .libprivate import argparse_actions, argparse_subcommands

    sub = next(argparse_subcommands(parser))[command]
    nested = list(argparse_subcommands(sub))
    if nested and inner is not None:  # "report merge": the flags are the inner command's
        sub = nested[0][inner]
    return {a.dest: next((s for s in a.option_strings if s.startswith("--")), a.option_strings[0])
            for a in argparse_actions(sub) if a.option_strings}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    import os
    import signal
    import threading

    from .errors import SPELLING, clear_interrupt, interrupted, note_interrupt

    parser = build_parser()
    args = parser.parse_args(argv)
    spelling = flag_spelling(parser, args.command, getattr(args, "report_command", None))
    # A setting that came from the environment is named as the variable the user set.
    for field, variable in (("glsl_dir", "PHONGPACK_GLSL_DIR"), ("backend", "PHONGPACK_BACKEND")):
        if getattr(args, field, None) is None and os.environ.get(variable):
            spelling[field] = variable
    token = SPELLING.set(spelling)
    clear_interrupt()
    previous = None
    if threading.current_thread() is threading.main_thread():
        def on_sigint(signum, frame):  # noqa: ARG001 - the signal module's signature
            note_interrupt()
            raise KeyboardInterrupt

        previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        status = args.func(args)
        sys.stdout.flush()  # here, so that a reader gone (`phongpack info | head -3`) is caught below
        if interrupted() and status != 130:  # a library swallowed the KeyboardInterrupt
            print(f"phongpack {args.command}: interrupted", file=sys.stderr)
            return 130
        return status
    except PhongpackError as exc:
        message = " ".join(str(exc).split()) if "\n" not in str(exc).strip() else str(exc).strip().replace("\n", " | ")
        print(f"phongpack: error: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"phongpack {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader of stdout left (head): nothing more to say, and no traceback at exit either,
        # so stdout points at /dev/null from here; 141 is a shell's status for SIGPIPE.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except MemoryError:
        # Nothing is written before the images are whole, so nothing is left half-written.
        hint = ("lower --size, or --jobs" if args.command == "regress" else
                "lower --size (or --tile), or the scene's light count" if args.command in ("check", "compare", "render")
                else "free some memory")
        print(f"phongpack: error: out of memory ({hint})", file=sys.stderr)
        return EXIT_BAD_INPUT
    finally:
        SPELLING.reset(token)
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


if __name__ == "__main__":
    sys.exit(main())
