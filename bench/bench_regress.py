"""Benchmark: ``phongpack regress`` and ``phongpack check CASES.toml`` throughput, in cases per second.

A temporary cases file lists the bundled models (models/*.obj) times the three variants
(gouraud, phong, blinn-phong): 15 cases, at 160x120 and at 1024x768 (``[defaults] size``), in
two layouts: the source layout (``shading = ...``, the shader folder with its #include chunks)
and the files layout (``vertex``/``fragment`` from glsl/dist/330, with ``shading`` naming the
equation for check). Baselines are made once with ``--update`` in a temporary folder; the timed
runs are without it and must pass.

Figures, each the median of ``--rounds`` interleaved rounds (the contenders take turns, so a slow
spell of the shared machine hits them all alike), as cases/s and ms/case of the whole command:

- in process: ``phongpack.cli.main([...])``, output discarded. Includes reading the cases file,
  creating the GL context (each call makes its own Renderer), compiling the programs, loading
  the meshes, rendering and reading back every case, loading and decompressing each baseline,
  the metrics, and printing the rows. Not the interpreter's start-up nor the imports (done once).
- fresh command: ``python -m phongpack regress ...`` in a subprocess: all of the above plus
  start-up and imports, which is what a user in a shell or CI waits for.
- ``-j 2``: the same with two worker processes (spawned: each imports phongpack and makes its
  own GL context), images sent back to the parent by pickling.
- check: ``phongpack check CASES.toml --visibility gpu|raycast`` in process: GPU image and the
  float64 oracle per case, no baselines.

Then a breakdown of one regress case at 1024x768 (timers around the functions regress calls,
median over the cases) and the top of a cProfile of one in-process run. A benchmark, not a
test: nothing here asserts on time.

    python bench/bench_regress.py [--rounds 3] [--sizes 160x120 1024x768] [--no-profile]
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import io
import os
import pstats
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "harness"))

from phongpack.resources import SHADING_MODELS  # noqa: E402
from phongpack.cli import main as cli_main  # noqa: E402

MODELS = [ROOT / "models" / name for name in SHADING_MODELS]
DIST = ROOT / "glsl" / "dist" / "330"
VARIANTS = ("gouraud", "phong", "blinn-phong")
LAYOUTS = ("source", "files")


def write_cases(folder: Path, layout: str, size: str) -> tuple[Path, int]:
    """A cases file of every bundled model times every variant at ``size``; (path, case count)."""
    lines = ["[defaults]", f'size = "{size}"', ""]
    count = 0
    for model in MODELS:
        for variant in VARIANTS:
            lines += ["[[cases]]", f'name = "{model.stem}-{variant}"', f'model = "{model}"']
            if layout == "files":
                lines += [f'vertex = "{DIST / f"{variant}.vert"}"', f'fragment = "{DIST / f"{variant}.frag"}"']
            lines += [f'shading = "{variant}"', ""]
            count += 1
    path = folder / f"cases-{layout}-{size}.toml"
    path.write_text("\n".join(lines))
    return path, count


def in_process(argv: list[str]) -> float:
    """Wall seconds of ``phongpack.cli.main(argv)``, its output discarded; raises unless it passed."""
    out = io.StringIO()
    start = time.perf_counter()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
        status = cli_main(argv)
    elapsed = time.perf_counter() - start
    if status != 0:
        raise SystemExit(f"phongpack {' '.join(argv)} exited {status}:\n{out.getvalue()[-3000:]}")
    return elapsed


def fresh(argv: list[str], env: dict) -> float:
    """Wall seconds of ``python -m phongpack argv`` in a new process; raises unless it passed."""
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "phongpack", *argv], env=env, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"python -m phongpack {' '.join(argv)} exited {proc.returncode}:\n"
                         f"{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
    return elapsed


def interleaved(contenders: dict, rounds: int) -> dict[str, float]:
    """Median seconds of each contender over ``rounds`` rounds that take turns."""
    samples: dict[str, list[float]] = {name: [] for name in contenders}
    for _ in range(rounds):
        for name, fn in contenders.items():
            samples[name].append(fn())
    return {name: statistics.median(values) for name, values in samples.items()}


def breakdown(cases_file: Path, baselines: Path, report: Path) -> list[tuple[str, float]]:
    """Median ms per case of each phase regress goes through, timed around the same functions.

    ``draw + readback`` is render_frame; llvmpipe rasterises on its own threads and read_into
    waits for it, so the readback alone is timed apart, after ``ctx.finish()``, on the frame
    just drawn.
    """
    from phongpack.gl.renderer import Renderer
    from phongpack.verify import baselines as bl
    from phongpack.verify.cases import load_cases
    from phongpack.verify.regress import render_case
    from phongpack.verify.report import Entry, write_report

    cases = load_cases(cases_file)
    store = bl.BaselineStore(baselines, update_hint="")
    phases: dict[str, list[float]] = {k: [] for k in (
        "render_case (resolve, program, draw, readback)", "  of which: readback alone (read_into + flip copy)",
        "baseline lookup (read + unzip + parse .npz)", "  of which: read_bytes", "evaluate (metrics gates)",
        "report (write_report, per case)", "encode a baseline (--update only)")}
    keys = list(phases)
    entries = []
    with Renderer() as renderer:
        render_case(renderer, cases[0])  # warm: first program compile and target creation left out
        for case in cases:
            t0 = time.perf_counter()
            image, facts = render_case(renderer, case)
            t1 = time.perf_counter()
            with renderer.ctx:
                renderer.ctx.finish()
                fbo = renderer._target(image.shape[1], image.shape[0])
                staging = np.empty((image.shape[0], image.shape[1], 4), dtype=np.float32)
                t2 = time.perf_counter()
                fbo.read_into(staging, components=4, dtype="f4")
                staging[::-1]
                t3 = time.perf_counter()
            found = store.lookup(case.name)
            t4 = time.perf_counter()
            store.paths(case.name)[0].read_bytes()
            t5 = time.perf_counter()
            outcome = bl.evaluate(image, found.image, case.tolerances)
            t6 = time.perf_counter()
            store.files(case.name, image, {})
            t7 = time.perf_counter()
            if not outcome.passed:
                raise SystemExit(f"{case.name}: {outcome.reasons}")
            entries.append(Entry(name=case.name, passed=True, reasons=[], metrics=outcome.metrics, notes=[],
                                 baseline=found.image, image=image, model=case.model.name,
                                 program=case.program.label, lights=facts.get("lights"),
                                 size=(image.shape[1], image.shape[0]), tolerances={}, threshold=1e-3))
            for key, value in zip((keys[0], keys[1], keys[2], keys[3], keys[4], keys[6]),
                                  (t1 - t0, t3 - t2, t4 - t3, t5 - t4, t6 - t5, t7 - t6)):
                phases[key].append(value)
    t0 = time.perf_counter()
    write_report(report, entries, context={})
    phases[keys[5]].append((time.perf_counter() - t0) / len(entries))
    return [(k, 1000 * statistics.median(v)) for k, v in phases.items()]


def profile_top(argv: list[str], count: int = 14) -> str:
    """The ``count`` functions with the most own time in one in-process run of ``argv``."""
    profiler = cProfile.Profile()
    with contextlib.redirect_stdout(io.StringIO()):
        profiler.runcall(cli_main, argv)
    out = io.StringIO()
    pstats.Stats(profiler, stream=out).sort_stats("tottime").print_stats(count)
    text = out.getvalue()
    return text[text.find("   ncalls"):].rstrip()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds per figure (median)")
    parser.add_argument("--sizes", nargs="+", default=["160x120", "1024x768"], metavar="WxH")
    parser.add_argument("--no-profile", action="store_true", help="skip the 1024x768 breakdown and cProfile")
    args = parser.parse_args()
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "harness"), os.environ.get("PYTHONPATH", "")])}
    env.pop("PHONGPACK_GLSL_DIR", None)
    os.environ.pop("PHONGPACK_GLSL_DIR", None)
    load = os.getloadavg()
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} (1, 5, 15 min) on {os.cpu_count()} CPUs; "
          f"figures are wall time, median of {args.rounds} interleaved rounds")
    rows = []  # (what, size, seconds, cases)
    with tempfile.TemporaryDirectory(prefix="bench-regress-") as tmp:
        work = Path(tmp)
        for size in args.sizes:
            contenders, counts = {}, {}
            for layout in LAYOUTS:
                cases, count = write_cases(work, layout, size)
                base = str(work / f"baselines-{layout}-{size}")
                in_process(["regress", str(cases), "--baselines", base, "--update"])  # creates every baseline
                regress = ["regress", str(cases), "--baselines", base]
                contenders[f"regress {layout}, in process"] = lambda a=regress: in_process(a)
                contenders[f"regress {layout}, in process, -j 2"] = lambda a=regress: in_process([*a, "-j", "2"])
                contenders[f"regress {layout}, fresh command"] = lambda a=regress: fresh(a, env)
                contenders[f"regress {layout}, fresh command, -j 2"] = lambda a=regress: fresh([*a, "-j", "2"], env)
                for visibility in ("gpu", "raycast"):
                    contenders[f"check {layout}, {visibility}, in process"] = (
                        lambda c=cases, v=visibility: in_process(["check", str(c), "--visibility", v]))
                counts[layout] = count
            medians = interleaved(contenders, args.rounds)
            for name, seconds in medians.items():
                rows.append((name, size, seconds, counts[name.split()[1].rstrip(",")]))
        print(f"{len(MODELS)} models x {len(VARIANTS)} variants = {rows[0][3]} cases per run; "
              f"GL: llvmpipe or whatever EGL gives (see phongpack info)")
        width = max(len(r[0]) for r in rows)
        print(f"{'what':<{width}} {'size':>9} {'cases/s':>8} {'ms/case':>8} {'s/run':>7}")
        for name, size, seconds, count in rows:
            print(f"{name:<{width}} {size:>9} {count / seconds:>8.2f} {1000 * seconds / count:>8.1f} {seconds:>7.2f}")
        rate = {(n, s): c / sec for n, s, sec, c in rows}

        def ratio(label: str, a: tuple[str, str], b: tuple[str, str]) -> None:
            if a in rate and b in rate:
                print(f"  {label}: {rate[a] / rate[b]:.2f}x")

        print("ratios of cases/s:")
        for size in args.sizes:
            for layout in LAYOUTS:
                ratio(f"{size} {layout}: in process / fresh command", (f"regress {layout}, in process", size),
                      (f"regress {layout}, fresh command", size))
                ratio(f"{size} {layout}: -j 2 / -j 1 (in process)", (f"regress {layout}, in process, -j 2", size),
                      (f"regress {layout}, in process", size))
                ratio(f"{size} {layout}: -j 2 / -j 1 (fresh command)",
                      (f"regress {layout}, fresh command, -j 2", size), (f"regress {layout}, fresh command", size))
                ratio(f"{size} {layout}: check gpu / regress (in process)",
                      (f"check {layout}, gpu, in process", size), (f"regress {layout}, in process", size))
                ratio(f"{size} {layout}: check raycast / check gpu", (f"check {layout}, raycast, in process", size),
                      (f"check {layout}, gpu, in process", size))
            ratio(f"{size}: files layout / source layout (regress in process)",
                  ("regress files, in process", size), ("regress source, in process", size))
        if len(args.sizes) > 1:
            ratio(f"{args.sizes[-1]} / {args.sizes[0]} (regress source in process)",
                  ("regress source, in process", args.sizes[-1]), ("regress source, in process", args.sizes[0]))
        print('earlier figure, "16 cases/s" for regress at a small size: its cases, size and process set-up '
              'were not recorded, so compare it with the 160x120 rows only loosely')
        if not args.no_profile:
            size = args.sizes[-1]
            cases = work / f"cases-source-{size}.toml"
            base = work / f"baselines-source-{size}"
            print(f"\nwhere a regress case's time goes at {size} (source layout, median ms per case, "
                  f"first case's compile left out):")
            for name, ms in breakdown(cases, base, work / "report"):
                print(f"  {name:<52} {ms:>8.1f}")
            print(f"\ncProfile of one in-process regress run at {size} (own time, top functions):")
            print(profile_top(["regress", str(cases), "--baselines", str(base)]))
        load = os.getloadavg()
        print(f"\nload average at the end {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
