"""Self-contained shader copies: every program, include-free, for ``330 core`` and ``300 es``.

``python -m phongpack.gl.dist`` (or ``make dist``) writes ``glsl/dist/<target>/<variant>.<stage>``;
``--check`` exits 1 and names the files whose checked-in copy differs from a fresh build.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..model.variants import ENVIRONMENT_VARIANTS
from .shaders import DEFAULT_MAX_LIGHTS, VARIANTS, default_glsl_dir, program_sources, variant_defines

#: Target folder -> the #version line and what follows it.
TARGETS = {
    "330": ("#version 330 core", []),
    # The samplers' ES default in the fragment stage is lowp, and Mesa honours it in the texel
    # fetch (textured pixels then differ from desktop GL by up to 4.3e-4): declare highp.
    "300es": ("#version 300 es", ["precision highp float;", "precision highp int;", "precision highp sampler2D;",
              "precision highp samplerCube;"]),
}


def build(glsl_dir: Path) -> dict[str, str]:
    """Relative path -> text of every self-contained file generated from ``glsl_dir``."""
    files: dict[str, str] = {}
    for variant in VARIANTS:
        defines = variant_defines(variant, None, DEFAULT_MAX_LIGHTS)
        stages = program_sources(glsl_dir, variant, defines, line_directives=False)
        for stage, src, name in zip(("vert", "frag"), stages, VARIANTS[variant][:2]):
            lines = src.text.splitlines()
            if not lines or not lines[0].startswith("#version"):
                raise ValueError(f"{glsl_dir / name}: first line must be #version")
            body = lines[1:]
            for target, (version, preamble) in TARGETS.items():
                header = [
                    version,
                    *preamble,
                    f"// phongpack {variant} {'vertex' if stage == 'vert' else 'fragment'} shader, "
                    f"self-contained ({version[9:]}).",
                    f"// Generated from glsl/{name} by `make dist`; edit the sources, not this file.",
                    *(["// Interface: docs/shaders.md. Reads the environment cube map u_environment (no lights);",
                       "// bind it as docs/shaders.md's conventions say (linear texels, seamless filtering)."]
                      if variant in ENVIRONMENT_VARIANTS else
                      ["// Interface: docs/shaders.md. Raise MAX_LIGHTS by editing its #define below;",
                       "// turn a surface option on by uncommenting its #define PP_... 1 line below (in both files)."]),
                ]
                files[f"{target}/{variant}.{stage}"] = "\n".join(header + body).rstrip() + "\n"
    return files


def write(glsl_dir: Path, out_dir: Path) -> list[Path]:
    """Write every generated file under ``out_dir``; returns the paths written."""
    written = []
    for rel, text in build(glsl_dir).items():
        path = out_dir / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
        written.append(path)
    return written


def drift(glsl_dir: Path, out_dir: Path) -> list[str]:
    """Relative paths whose file under ``out_dir`` is missing or differs from a fresh build."""
    return [rel for rel, text in build(glsl_dir).items()
            if not (out_dir / rel).is_file() or (out_dir / rel).read_text() != text]


def main(argv: list[str] | None = None) -> int:
    """Command line: regenerate glsl/dist, or check it with --check."""
    parser = argparse.ArgumentParser(prog="python -m phongpack.gl.dist", description=__doc__.splitlines()[0])
    parser.add_argument("--glsl-dir", type=Path, default=None, help="shader sources (default: the pack's glsl/)")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: GLSL_DIR/dist)")
    parser.add_argument("--check", action="store_true", help="exit 1 if the checked-in copies drifted")
    args = parser.parse_args(argv)
    glsl_dir = args.glsl_dir or default_glsl_dir()
    out_dir = args.out or glsl_dir / "dist"
    if args.check:
        stale = drift(glsl_dir, out_dir)
        for rel in stale:
            print(f"{out_dir / rel}: differs from its sources; run `make dist`", file=sys.stderr)
        return 1 if stale else 0
    for path in write(glsl_dir, out_dir):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
