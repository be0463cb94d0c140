"""The ``phongpack`` command line: ``render``, ``check``, ``compare``, ``regress``, ``info`` and ``dist``.

Every bad input ends with one line on stderr (``phongpack: error: ...``), exit status 2, no
traceback and no output file. Outputs are validated before anything is rendered.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from typing import NoReturn, Sequence

from . import __version__
from .errors import PhongpackError
from .gl.shaders import DEFAULT_MAX_LIGHTS, VARIANTS

EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage block) and exit status 2."""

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
    parser.add_argument("--specular", choices=("phong", "blinn"), help="override the variant's highlight model")
    parser.add_argument("--size", type=parse_size, metavar="WxH", help="image size, overrides [render]")
    parser.add_argument("--backend", choices=("auto", "egl", "osmesa"), default=None,
                        help="GL context backend (default: PHONGPACK_BACKEND or auto)")
    parser.add_argument("--glsl-dir", type=Path, default=None,
                        help="load shader sources from this folder (default: PHONGPACK_GLSL_DIR or the pack's glsl/)")
    parser.add_argument("--max-lights", type=int, default=DEFAULT_MAX_LIGHTS, metavar="N",
                        help=f"MAX_LIGHTS define, the light arrays' capacity (default {DEFAULT_MAX_LIGHTS})")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = _Parser(prog="phongpack", description="GLSL lighting shaders and a headless harness that proves them.")
    parser.add_argument("--version", action="version", version=f"phongpack {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    render = sub.add_parser("render", help="render a model to .png or .npy")
    render.add_argument("model", type=Path, metavar="MODEL", help="mesh file (anything trimesh loads)")
    _common(render)
    render.add_argument("--shading", choices=tuple(VARIANTS), default="phong")
    render.add_argument("--srgb", action="store_true", help="sRGB-encode the 8-bit PNG")
    render.add_argument("-o", "--output", type=Path, required=True, metavar="OUT", help=".png (RGBA8) or .npy (float32)")
    render.add_argument("--overwrite", action="store_true", help="replace OUT if it exists")
    render.set_defaults(func=cmd_render)

    check = sub.add_parser("check", help="render every variant on the GPU and with the oracle, compare")
    check.add_argument("model", type=Path, metavar="MODEL", help="mesh file (anything trimesh loads)")
    _common(check)
    check.add_argument("--shading", default="all", help="all, or a comma-separated list of variants")
    check.add_argument("--visibility", choices=("gpu", "raycast"), default="raycast",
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
    check.set_defaults(func=cmd_check)

    compare = sub.add_parser("compare", help="models x shading variants in one labelled picture")
    compare.add_argument("models", type=Path, nargs="*", metavar="MODEL", help="meshes (default: the bundled models)")
    compare.add_argument("--scene", type=Path, help="scene file (.toml or .json)")
    compare.add_argument("--shading", default=None, help="comma-separated variants (default: all three)")
    compare.add_argument("--specular", choices=("phong", "blinn"), help="override the variants' highlight model")
    compare.add_argument("--oracle", action="store_true", help="add the oracle's image of each variant")
    compare.add_argument("--diff", action="store_true", help="add the |GPU - oracle| heatmap of each variant")
    compare.add_argument("--pyrender", action="store_true", help="add pyrender's render of the same scene")
    compare.add_argument("--tile", type=parse_size, metavar="WxH", help="tile size (default 256x256)")
    compare.add_argument("--turntable", type=int, metavar="N", help="also write N views around each model (GIF)")
    compare.add_argument("--srgb", action="store_true", help="sRGB-encode the tiles")
    compare.add_argument("--backend", choices=("auto", "egl", "osmesa"), default=None)
    compare.add_argument("--glsl-dir", type=Path, default=None)
    compare.add_argument("--max-lights", type=int, default=DEFAULT_MAX_LIGHTS, metavar="N")
    compare.add_argument("-o", "--output", type=Path, required=True, metavar="OUT", help="picture (.png, .jpg, .webp, ...)")
    compare.add_argument("--html", type=Path, metavar="OUT.html", help="also write a page with the grid and metrics")
    compare.add_argument("--overwrite", action="store_true", help="replace existing outputs")
    compare.set_defaults(func=cmd_compare)

    regress = sub.add_parser("regress", help="render the cases of a cases file and compare with baselines")
    regress.add_argument("cases", type=Path, metavar="CASES", help="cases file (TOML)")
    regress.add_argument("--baselines", type=Path, metavar="DIR", help="baseline folder (default: CASES' folder/baselines)")
    regress.add_argument("--update", action="store_true", help="write baselines for the cases that failed or had none")
    regress.add_argument("--report", type=Path, metavar="DIR", help="write an HTML report here")
    regress.add_argument("--glsl-dir", type=Path, default=None, help="shader sources to test")
    regress.add_argument("--backend", choices=("auto", "egl", "osmesa"), default=None)
    regress.add_argument("--max-lights", type=int, default=DEFAULT_MAX_LIGHTS, metavar="N")
    regress.add_argument("-j", "--jobs", type=int, default=1, metavar="N", help="render with N processes")
    regress.set_defaults(func=cmd_regress)

    info = sub.add_parser("info", help="show each backend's status and GL limits")
    info.add_argument("--backend", choices=("auto", "egl", "osmesa"), default=None, help="probe only this backend")
    info.set_defaults(func=cmd_info)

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
    return scene, load_mesh(args.model)


def make_renderer(args: argparse.Namespace):
    """A Renderer from --backend, --glsl-dir and --max-lights."""
    from .gl.renderer import Renderer

    return Renderer(backend=args.backend, glsl_dir=args.glsl_dir, max_lights=args.max_lights)


def cmd_render(args: argparse.Namespace) -> int:
    """``phongpack render``: one variant of one model to one image file."""
    from .imageio import check_output, write_image

    check_output(args.output, overwrite=args.overwrite)
    scene, loaded = load_inputs(args)
    with make_renderer(args) as renderer:
        image = renderer.render(loaded, scene, shading=args.shading, specular=args.specular)
        backend = renderer.backend
    write_image(args.output, image, srgb=args.srgb, overwrite=args.overwrite)
    print(f"{args.output}: {image.shape[1]}x{image.shape[0]} {args.shading} on {backend}")
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    """``phongpack check``: GPU versus oracle, one row per variant; 0 all pass, 1 any fails."""
    from . import __version__ as version
    from .verify.check import (DEFAULT_MAX_COVERAGE_MISMATCH, DEFAULT_MAX_OVER, DEFAULT_TOL, check_report_dir,
                        format_table, parse_variants, run_check, write_report)

    variants = parse_variants(args.shading)
    report = check_report_dir(args.report, args.overwrite) if args.report else None
    tol = args.tol or DEFAULT_TOL
    max_over = DEFAULT_MAX_OVER if args.max_over is None else args.max_over
    max_cov = DEFAULT_MAX_COVERAGE_MISMATCH if args.max_coverage_mismatch is None else args.max_coverage_mismatch
    scene, loaded = load_inputs(args)
    with make_renderer(args) as renderer:
        loaded, frame = renderer.resolve(loaded, scene)
        results = run_check(renderer, loaded, frame, variants, args.specular, args.visibility, tol, max_over, max_cov,
                            max_abs=args.max_abs)
        context = {"model": str(args.model), "scene": str(args.scene) if args.scene else None,
                   "visibility": args.visibility, "size": [frame.width, frame.height], "lights": len(frame.lights),
                   "backend": renderer.backend, "gl_renderer": renderer.info["GL_RENDERER"],
                   "gl_version": renderer.info["GL_VERSION"], "phongpack": version, "glsl_dir": str(renderer.glsl_dir),
                   "tol": tol, "max_over": max_over, "max_coverage_mismatch": max_cov,
                   "max_abs": results[0].max_abs_gate if results else args.max_abs}
    print(f"{args.model}: {frame.width}x{frame.height}, {len(frame.lights)} lights, visibility {args.visibility}, "
          f"tol {tol:g}, on {context['backend']}")
    print(format_table(results))
    if report is not None:
        write_report(report, results, context)
        print(f"report: {report}")
    return 0 if all(r.passed for r in results) else 1


def cmd_compare(args: argparse.Namespace) -> int:
    """``phongpack compare``: the labelled grid of models x variants."""
    from .verify.compare import run

    return run(args)


def cmd_regress(args: argparse.Namespace) -> int:
    """``phongpack regress``: baselines, one row per case; 0 all pass, 1 any fails."""
    from .verify.regress import run

    return run(args)


def cmd_info(args: argparse.Namespace) -> int:
    """``phongpack info``: each backend's status, GL strings and the limits on lights and size."""
    from .gl.context import BACKENDS, probe, resolve_backend
    from .gl.renderer import light_limit, size_limit

    chosen = resolve_backend(args.backend)
    print(f"phongpack {__version__}")
    print(f"MAX_LIGHTS default: {DEFAULT_MAX_LIGHTS} (raise with --max-lights N, up to the uniform limit below)")
    working = 0
    for name in BACKENDS if chosen == "auto" else (chosen,):
        gl, status = probe(name)
        if gl is None:
            print(f"backend {name}: unavailable: {status}")
            continue
        working += 1
        info = gl.ctx.info
        print(f"backend {name}: ok")
        print(f"  vendor: {info['GL_VENDOR']}")
        print(f"  renderer: {info['GL_RENDERER']}")
        print(f"  version: {info['GL_VERSION']}")
        print(f"  GLSL version: {gl.glsl_version()}")
        print(f"  max lights: {light_limit(info)} (GL_MAX_VERTEX_UNIFORM_COMPONENTS {info['GL_MAX_VERTEX_UNIFORM_COMPONENTS']}, "
              f"GL_MAX_FRAGMENT_UNIFORM_COMPONENTS {info['GL_MAX_FRAGMENT_UNIFORM_COMPONENTS']}, 20 per light)")
        print(f"  max image side: {size_limit(info)} (GL_MAX_RENDERBUFFER_SIZE {info['GL_MAX_RENDERBUFFER_SIZE']}, "
              f"GL_MAX_VIEWPORT_DIMS {info['GL_MAX_VIEWPORT_DIMS']})")
        gl.release()
    return 0 if working else 1


def cmd_dist(args: argparse.Namespace) -> int:
    """``phongpack dist``: the self-contained shader copies."""
    from .gl.dist import main as dist_main

    return dist_main(["--check"] if args.check else [])


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except PhongpackError as exc:
        message = " ".join(str(exc).split()) if "\n" not in str(exc).strip() else str(exc).strip().replace("\n", " | ")
        print(f"phongpack: error: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
