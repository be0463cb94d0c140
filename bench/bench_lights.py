"""Benchmark: what light types, two-sided lighting and the fixed-function model cost the GPU renderer.

Frames per second of each lit variant (gouraud, phong, blinn-phong) with 4 and 16 lights, every
frame Renderer.render_frame as a user's render runs it (draw, GL finish, readback), on
models/sphere_high.obj at 512x512 (and the Stanford bunny, PHONGPACK_EXTRA_MODELS/bunny.ply,
when it is there). The rows, each drawn by the program the renderer picks for it:

    a0  point lights, the program of the shaders before light types existed (--before)
    a   point lights, the plain program (PP_LIGHT_TYPES off): what point-light scenes draw
    a'  the same as a, timed again: the noise of the measurement (a' / a would be 1 on a quiet machine)
    b   the same point lights drawn by the PP_LIGHT_TYPES program (all type 0): the cost of the
        type machinery itself, if an application turned the option on for point lights
    c   all directional          d  all spot, GL cone          e  all spot, smooth cone
    f   mixed: point, directional and GL spot in turn (a third each)
    g   the fixed-function model with the mixed lights of f
    h   two-sided lighting, the point lights of a

Row a0 compiles the variant from the glsl/ folder of the commit before the one that added
PP_LIGHT_TYPES to glsl/chunks/common.glsl (found with git; --before names another revision),
with the same MAX_LIGHTS and options; it must draw the same pixels as a (printed). Before the
figures, the plain programs of a0 and a are compared twice: their preprocessed sources
(glslangValidator -E, where it is installed) and the NIR Mesa compiles them to (MESA_GLSL=dump,
in a second process; llvmpipe prints it): identical, or the same instructions in another order.

The rows of one variant take turns in rounds (shuffled order, bench_render.shuffled_rounds), two
warm-up frames before each timing left out; printed: the median fps (and the fastest round's),
and each row's ratio to a: the median of per-round ratios by wall time and by the process's CPU
time (llvmpipe's threads included), and the ratio of the fastest rounds. Other jobs on the
machine move the CPU ratio least (the range of a' / a shows it), so the rule "the cost of the
light type must not make point-light scenes slower by more than 10%" is judged on it: a / a0 at
least 0.90 by CPU time in every case. Also printed: the range of a' / a (the
noise), and b / a, what turning PP_LIGHT_TYPES on for point lights would cost.

A benchmark, not a test: nothing here asserts on time.

    PHONGPACK_EXTRA_MODELS=/path/to/meshes python bench/bench_lights.py [--seconds 2] [--rounds 8]
    python bench/bench_lights.py --quick     # 128x128, the sphere, a few seconds (tests/test_bench_lights.py)
"""

from __future__ import annotations

import argparse
import io
import os
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "harness"))
sys.path.insert(0, str(ROOT / "bench"))

import phongpack  # noqa: E402
from bench_render import VARIANTS, image_size, lights_for, shuffled_rounds  # noqa: E402
from phongpack.gl.shaders import ShaderFolder, open_shader_folder, program_sources, variant_defines  # noqa: E402
from phongpack.model.camera import bounding_sphere, frame_camera  # noqa: E402
from phongpack.model.program import ProgramSpec  # noqa: E402
from phongpack.model.scene import Light, Lighting, Scene  # noqa: E402
from phongpack.model.variants import Features, lighting_features  # noqa: E402

#: Row -> what it draws (the module docstring says why each is there).
ROWS = {
    "a0": "point, pre-change program",
    "a": "point, plain program",
    "a'": "point, plain program again",
    "b": "point, PP_LIGHT_TYPES program",
    "c": "directional",
    "d": "spot (GL cone)",
    "e": "spot (smooth cone)",
    "f": "mixed (a third each)",
    "g": "fixed-function, mixed",
    "h": "two-sided, point",
}
#: The spots' cones, aimed at the model's centre from about 3 radii away (where the model spans
#: about 19 degrees): both light a disc of the model and leave the rest dark, so the cone's edge
#: is on screen. GL form: cut-off and exponent; smooth form: inner and outer angles.
SPOT_CUTOFF, SPOT_EXPONENT = 15.0, 8.0
SPOT_INNER, SPOT_OUTER = 8.0, 16.0
#: The rule the figures are held to: point-light scenes at least this fast as before.
RULE = 0.90


def models(quick: bool) -> list[Path]:
    """sphere_high.obj, and the bunny when PHONGPACK_EXTRA_MODELS holds bunny.ply (not with --quick)."""
    out = [ROOT / "models" / "sphere_high.obj"]
    extra = os.environ.get("PHONGPACK_EXTRA_MODELS")
    if not quick and extra and (Path(extra) / "bunny.ply").is_file():
        out.append(Path(extra) / "bunny.ply")
    return out


def typed_lights(centre: np.ndarray, radius: float, count: int, kind: str) -> tuple[Light, ...]:
    """bench_render.lights_for's ``count`` lights made ``kind``: "point" (as they are),
    "directional", "spot-gl", "spot-smooth" (each travelling from its position towards
    ``centre``), or "mixed" (point, directional, spot-gl in turn)."""
    out = []
    for i, light in enumerate(lights_for(centre, radius, count)):
        k = ("point", "directional", "spot-gl")[i % 3] if kind == "mixed" else kind
        towards = centre - light.position
        if k == "directional":
            light = replace(light, type="directional", direction=towards)
        elif k == "spot-gl":
            light = replace(light, type="spot", direction=towards, spot_cutoff=SPOT_CUTOFF, spot_exponent=SPOT_EXPONENT)
        elif k == "spot-smooth":
            light = replace(light, type="spot", direction=towards, spot_inner=SPOT_INNER, spot_outer=SPOT_OUTER)
        out.append(light)
    return tuple(out)


def before_revision(requested: str | None) -> str:
    """The full hash of ``requested`` (a git revision), or by default of the parent of the first
    commit that put PP_LIGHT_TYPES in glsl/chunks/common.glsl. SystemExit when git cannot tell."""
    def git(*args: str) -> str:
        try:
            got = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True, check=True)
        except (OSError, subprocess.CalledProcessError) as exc:
            raise SystemExit(f"bench_lights: git {' '.join(args)} failed ({getattr(exc, 'stderr', '') or exc}); "
                             "give the pre-change revision with --before") from None
        return got.stdout.strip()

    if requested is None:
        added = git("log", "--format=%H", "--reverse", "-S", "PP_LIGHT_TYPES", "--", "glsl/chunks/common.glsl")
        if not added:
            raise SystemExit("bench_lights: no commit added PP_LIGHT_TYPES to glsl/chunks/common.glsl; "
                             "give the pre-change revision with --before")
        requested = added.split()[0] + "^"
    return git("rev-parse", "--verify", requested + "^{commit}")


def extract_glsl(revision: str, into: Path) -> ShaderFolder:
    """The glsl/ folder of ``revision`` written under ``into`` (git archive), opened."""
    data = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", revision, "glsl"],
                          capture_output=True, check=True).stdout
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(into, filter="data")
    return open_shader_folder(into / "glsl")


def preprocessed(text: str, stage: str, scratch: Path) -> list[str] | None:
    """``text`` run through glslangValidator -E (the GLSL preprocessor: includes already
    resolved, defines applied, #if blocks dropped), non-empty lines stripped; None without the tool."""
    tool = shutil.which("glslangValidator")
    if tool is None:
        return None
    path = scratch / f"pp.{stage}"
    path.write_text(text, encoding="utf-8")
    got = subprocess.run([tool, "-E", str(path)], capture_output=True, text=True)
    if got.returncode != 0:
        raise SystemExit(f"bench_lights: glslangValidator -E {path} failed: {got.stdout.strip() or got.stderr.strip()}")
    return [line.strip() for line in got.stdout.splitlines() if line.strip()]


def source_comparison(old: ShaderFolder, new: ShaderFolder, capacity: int, scratch: Path) -> list[str]:
    """One line per lit variant: whether its plain program (options off, MAX_LIGHTS
    ``capacity``) preprocesses to the same text in ``old`` and ``new``, stage by stage."""
    import difflib

    lines = []
    for shading in VARIANTS:
        defines = {**variant_defines(shading, None, capacity), **Features().defines()}
        before = program_sources(old.path, shading, defines, line_directives=False)
        after = program_sources(new.path, shading, defines, line_directives=False)
        cells = []
        for stage, a, b in zip(("vert", "frag"), before, after):
            pa, pb = preprocessed(a.text, stage, scratch), preprocessed(b.text, stage, scratch)
            if pa is None or pb is None:
                return ["  sources: not compared (no glslangValidator on PATH)"]
            changed = sum(1 for line in difflib.ndiff(pa, pb) if line[:1] in "+-")
            cells.append(f"{stage} {'identical' if pa == pb else f'differs ({changed} lines added or removed)'}")
        lines.append(f"  sources, {shading:>11} (MAX_LIGHTS {capacity}): " + ", ".join(cells))
    return lines


def nir_dump(folder: Path, capacities: list[int]) -> int:
    """The hidden --nir-dump mode: compile the plain program of each lit variant and MAX_LIGHTS
    from ``folder``, each after a marker line on stderr, where Mesa prints the NIR it compiled
    under MESA_GLSL=dump (the caller sets it, with the shader cache off)."""
    with phongpack.Renderer(backend="egl", glsl_dir=folder) as renderer:
        for shading in VARIANTS:
            for capacity in capacities:
                print(f"{NIR_MARKER} {shading} {capacity}", file=sys.stderr, flush=True)
                renderer.program(shading, lights=capacity)
    return 0


NIR_MARKER = "@@bench_lights"


def nir_programs(folder: Path, capacities: list[int]) -> dict[tuple[str, int], dict[str, list[str]]]:
    """(variant, MAX_LIGHTS) -> stage -> the lines of the NIR Mesa compiled that stage of the
    plain program from ``folder`` to (source hash and name lines dropped); empty when this GL
    prints none."""
    env = dict(os.environ, MESA_GLSL="dump", MESA_SHADER_CACHE_DISABLE="true")
    got = subprocess.run([sys.executable, __file__, "--nir-dump", str(folder), "--lights", *map(str, capacities)],
                         capture_output=True, text=True, env=env)
    if got.returncode != 0:
        raise SystemExit(f"bench_lights: the NIR dump of {folder} failed: {got.stderr.strip()[-500:]}")
    out: dict = {}
    section, block = None, None
    for line in got.stderr.splitlines():
        if line.startswith(NIR_MARKER):
            _, shading, capacity = line.split()
            section = out.setdefault((shading, int(capacity)), {})
        elif section is not None and line.startswith("shader: MESA_SHADER_"):
            block = section.setdefault(line.split("_")[-1].lower(), [])
        elif block is not None:
            if not line.startswith(("source_sha1", "name:")):
                block.append(line)
            if line == "}":  # the end of impl main: what follows is the next stage or program
                block = None
    return out


def nir_comparison(old: ShaderFolder, new: ShaderFolder, capacities: list[int]) -> list[str]:
    """One line per lit variant and MAX_LIGHTS: whether Mesa compiles the plain program of
    ``old`` and ``new`` to the same NIR, stage by stage: identical, or the same instructions (up
    to the numbering of their values) in another order."""
    before, after = nir_programs(old.path, capacities), nir_programs(new.path, capacities)
    if not any(before.values()) or not any(after.values()):
        return ["  NIR: not compared (this GL prints no NIR under MESA_GLSL=dump)"]

    def unnumbered(lines: list[str]) -> list[str]:
        return sorted(re.sub(r"ssa_\d+", "ssa", line).strip() for line in lines)

    out = []
    for key in sorted(after, key=lambda k: (k[1], VARIANTS.index(k[0]))):
        cells = []
        for stage in ("vertex", "fragment"):
            a, b = before.get(key, {}).get(stage, []), after[key].get(stage, [])
            if a == b:
                cells.append(f"{stage} identical ({len(b)} lines)")
            elif unnumbered(a) == unnumbered(b):
                cells.append(f"{stage} the same {len(b)} lines in another order")
            else:
                cells.append(f"{stage} DIFFERS ({len(a)} lines before, {len(b)} now)")
        out.append(f"  NIR, {key[0]:>11} (MAX_LIGHTS {key[1]}): " + ", ".join(cells))
    return out


def programs_from(renderer: phongpack.Renderer, folder: ShaderFolder, spec: ProgramSpec, loaded, count: int,
                  materials, lighting: Features) -> list:
    """Renderer.programs_for with ``folder`` standing in for the renderer's shader folder (this
    call only): the same options per primitive, MAX_LIGHTS bucket and vertex-lit bookkeeping."""
    own = renderer.shaders
    renderer.shaders = folder
    try:
        return renderer.programs_for(spec, loaded, count, materials, lighting)
    finally:
        renderer.shaders = own


def frames(renderer: phongpack.Renderer, loaded, count: int, width: int, height: int) -> dict:
    """Row -> resolved frame (rows a0, a, a', b and h share the point lights)."""
    centre, radius = bounding_sphere(loaded.positions)
    camera = frame_camera(loaded.positions, width, height)

    def frame(kind: str, lighting: Lighting = Lighting()):
        scene = Scene(camera=camera, lights=typed_lights(centre, radius, count, kind), width=width, height=height,
                      lighting=lighting)
        return renderer.resolve(loaded, scene)[1]

    point = frame("point")
    mixed = frame("mixed")
    return {"a0": point, "a": point, "a'": point, "b": point, "c": frame("directional"), "d": frame("spot-gl"),
            "e": frame("spot-smooth"), "f": mixed, "g": frame("mixed", Lighting(model="fixed-function")),
            "h": frame("point", Lighting(two_sided=True))}


def check_programs(renderer: phongpack.Renderer, programs: dict) -> None:
    """SystemExit unless each row's programs read what the row is about: PP_LIGHT_TYPES's
    uniforms in b to g only, the fixed-function ones in g only, the back material in h only."""
    expect = {"u_light_type": {"b", "c", "d", "e", "f", "g"}, "u_viewer": {"g"}, "u_back_material_diffuse": {"h"}}
    for row, progs in programs.items():
        for name, rows in expect.items():
            reads = all(name in renderer._members(p) for p in progs)
            if reads != (row in rows):
                raise SystemExit(f"bench_lights: row {row}'s program {'reads' if reads else 'does not read'} {name}")


def ratio(wall: dict, cpu: dict, row: str, ref: str) -> tuple[float, float, float]:
    """(wall, cpu, best) ratio of ``row``'s frames per second to ``ref``'s: the medians of the
    per-round ratios by wall and by CPU time, and the ratio of the two fastest rounds (other jobs
    only ever slow a round down, so the fastest is the least disturbed)."""
    return (float(np.median(np.array(wall[row]) / np.array(wall[ref]))),
            float(np.median(np.array(cpu[row]) / np.array(cpu[ref]))),
            max(wall[row]) / max(wall[ref]))


def table(renderer: phongpack.Renderer, old: ShaderFolder, path: Path, size: tuple[int, int], count: int,
          args, ratios: dict) -> None:
    """Time every row for each variant (rows of one variant interleaved); print the table and
    collect a / a0 and each row's ratio to a into ``ratios`` ((model, count, variant, "a/a0" or
    "ROW/a") -> ratio())."""
    width, height = size
    loaded = phongpack.load_mesh(path)
    rows_frames = frames(renderer, loaded, count, width, height)
    cells: dict[str, dict[str, str]] = {row: {} for row in ROWS}
    notes = []
    for shading in VARIANTS:
        spec = ProgramSpec(shading=shading)
        programs = {}
        for row, frame in rows_frames.items():
            lighting = lighting_features(frame.lights, frame.lighting, frame.output)
            if row == "b":
                lighting = replace(lighting, light_types=True)  # the point lights, drawn as typed lights
            if row == "a0":
                programs[row] = programs_from(renderer, old, spec, loaded, count, frame.materials, lighting)
            else:
                programs[row] = renderer.programs_for(spec, loaded, count, frame.materials, lighting)
        check_programs(renderer, programs)
        contenders = {row: (lambda f=rows_frames[row], p=progs: renderer.render_frame(loaded, f, p))
                      for row, progs in programs.items()}
        images = {row: fn() for row, fn in contenders.items()}  # compile, upload, make the framebuffer
        covered = images["a"][..., 3] > 0
        notes.append(f"  {shading}: a0 vs a max |difference| {np.abs(images['a0'] - images['a']).max():.3g}")
        wall, cpu = shuffled_rounds(contenders, args.seconds, args.rounds, count * 7919 + width * 31 + height
                                    + len(loaded.faces) + VARIANTS.index(shading))
        for row in contenders:
            w, c, best = ratio(wall, cpu, row, "a")
            ratios[path.name, count, shading, f"{row}/a"] = (w, c, best)
            mean = float(images[row][covered][:, :3].mean())
            cells[row][shading] = (f" {np.median(wall[row]):>7.1f} {f'({max(wall[row]):.1f})':>8} {w:>5.3f}x {c:>5.3f}x "
                                   f"{best:>5.3f}x {mean:>5.3f}")
        ratios[path.name, count, shading, "a/a0"] = ratio(wall, cpu, "a", "a0")
    print(f"\n{path.name} ({len(loaded.faces)} triangles) {width}x{height}, {int(covered.sum())} px covered, "
          f"{count} lights; load average {os.getloadavg()[0]:.1f}")
    print(f"{'':>3} {'':<30}" + "".join(f" {v:^45}" for v in VARIANTS))
    print(f"{'row':>3} {'lights':<30}" + f" {'fps':>7} {'(best)':>8} {'/ a':>6} {'(cpu)':>6} {'best':>6} {'mean':>5}" * 3)
    for row, label in ROWS.items():
        print(f"{row:>3} {label:<30}" + "".join(cells[row][v] for v in VARIANTS))
    print("\n".join(notes), flush=True)


def verdict(ratios: dict) -> None:
    """The 10% rule (a / a0), the noise (a' / a) and the cost of PP_LIGHT_TYPES on point lights (b / a)."""
    print("\nratios per model, lights and variant: median per-round wall / median per-round cpu / fastest rounds")
    keys = sorted({k[:3] for k in ratios}, key=lambda k: (k[0], k[1], VARIANTS.index(k[2])))
    for key in keys:
        cells = ["{} {:.3f} / {:.3f} / {:.3f}".format(which, *ratios[(*key, which)]) for which in ("a/a0", "a'/a", "b/a")]
        print(f"  {key[0]:>16} {key[1]:>3} lights {key[2]:>11}: " + ", ".join(cells))

    def worst(which: str) -> list[float]:
        return [min(v[k] for key, v in ratios.items() if key[3] == which) for k in range(3)]

    noise = [(min(v[k] for key, v in ratios.items() if key[3] == "a'/a"),
              max(v[k] for key, v in ratios.items() if key[3] == "a'/a")) for k in range(3)]
    print("noise (a' / a, the same program timed twice): range wall {:.3f}..{:.3f}, cpu {:.3f}..{:.3f}, "
          "fastest {:.3f}..{:.3f}".format(*noise[0], *noise[1], *noise[2]))
    print("CPU time ratio to a, median over the models and light counts above:")
    print(f"{'row':>3} {'lights':<30}" + "".join(f" {v:>11}" for v in VARIANTS))
    for row, label in ROWS.items():
        medians = [np.median([v[1] for key, v in ratios.items() if key[2] == shading and key[3] == f"{row}/a"])
                   for shading in VARIANTS]
        print(f"{row:>3} {label:<30}" + "".join(f" {m:>10.3f}x" for m in medians))
    wall, cpu, best = worst("a/a0")
    # Judged by CPU time: what a frame costs this process, which other jobs on the machine move
    # least (the a' / a range shows it: the fastest round and the wall time move more).
    holds = cpu >= RULE
    print(f"rule: point-light scenes at most 10% slower than before light types (a / a0 >= {RULE:.2f} by cpu time, "
          f"every case): {'PASS' if holds else 'FAIL'} (worst a / a0: cpu {cpu:.3f}; fastest round {best:.3f}, "
          f"median wall {wall:.3f})")
    wall, cpu, best = worst("b/a")
    print(f"PP_LIGHT_TYPES on for point lights (b / a): worst cpu {cpu:.3f} ({'within' if cpu >= RULE else 'over'} "
          f"10%); fastest round {best:.3f}, median wall {wall:.3f}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="time per figure, split over the rounds")
    parser.add_argument("--rounds", type=int, default=8, help="rounds the rows of a variant take turns in")
    parser.add_argument("--sizes", type=image_size, nargs="+", help="N or WxH; default 512 (--quick: 128)")
    parser.add_argument("--lights", type=int, nargs="+", default=[4, 16], help="light counts (default 4 16)")
    parser.add_argument("--before", help="git revision whose glsl/ draws row a0 (default: the parent of the "
                                         "commit that added PP_LIGHT_TYPES)")
    parser.add_argument("--quick", action="store_true", help="128x128, the sphere only, short figures (seconds)")
    parser.add_argument("--nir-dump", type=Path, help=argparse.SUPPRESS)  # internal: see nir_dump
    args = parser.parse_args()
    if args.nir_dump:
        return nir_dump(args.nir_dump, args.lights)
    args.sizes = args.sizes or ([(128, 128)] if args.quick else [(512, 512)])
    if args.quick:
        if args.seconds == parser.get_default("seconds"):
            args.seconds = 0.02
        if args.rounds == parser.get_default("rounds"):
            args.rounds = 2
    revision = before_revision(args.before)
    ratios: dict = {}
    with tempfile.TemporaryDirectory(prefix="bench-lights-") as scratch, \
            phongpack.Renderer(backend="egl") as renderer:
        old = extract_glsl(revision, Path(scratch))
        print(f"GL: {renderer.info['GL_RENDERER']}; {os.cpu_count()} CPUs; {args.rounds} interleaved rounds of "
              f"{args.seconds / args.rounds:.3f} s per row, 2 warm-up frames each left out; fps: median (fastest "
              f"round); / a and (cpu): medians of per-round ratios by wall and CPU time; best: fastest round over "
              f"fastest round; mean: mean linear RGB over the covered pixels (one frame)")
        print(f"row a0: glsl/ of {revision[:12]} (before light types); load average {os.getloadavg()[0]:.1f}")
        capacities = sorted({renderer.light_capacity(n) for n in args.lights})
        for capacity in capacities:
            print("\n".join(source_comparison(old, renderer.shaders, capacity, Path(scratch))))
        print("\n".join(nir_comparison(old, renderer.shaders, capacities)), flush=True)
        for path in models(args.quick):
            for size in args.sizes:
                for count in args.lights:
                    table(renderer, old, path, size, count, args, ratios)
    verdict(ratios)
    if args.quick:
        print("(--quick: figures too short to judge the rule by; run without --quick)")
    print(f"load average at the end {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
