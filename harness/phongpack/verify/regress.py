"""``phongpack regress``: render every case of a cases file and compare it with its baseline.

The cases file is read by :mod:`phongpack.verify.cases`. Nothing is created or replaced
without ``--update``, which writes only the cases that failed or had no baseline.
"""

from __future__ import annotations

import datetime
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict
from pathlib import Path

import numpy as np

from . import baselines as bl
from .cases import Case, load_cases
from ..errors import PhongpackError
from .report import Entry, write_report
from ..model.variants import DEFAULT_MAX_LIGHTS

REPORT_MARK = "phongpack regression report"


# --- rendering, in this process or in workers (one GL context each) ----------------------------

_WORKER = None  # (renderer, glsl_dir) of a worker process


def _init_worker(backend: str | None, glsl_dir: str | None, max_lights: int) -> None:
    """Process-pool initialiser: one Renderer per worker."""
    global _WORKER
    from ..gl.renderer import Renderer

    _WORKER = Renderer(backend=backend, glsl_dir=glsl_dir, max_lights=max_lights)


def render_case(renderer, case: Case) -> tuple[np.ndarray, dict]:
    """Render one case: the image and the facts its baseline records."""
    from ..model.scene import Scene, load_scene

    scene = load_scene(case.scene) if case.scene else Scene()
    if case.size:
        scene = scene.with_size(*case.size)
    loaded, frame = renderer.resolve(case.model, scene)
    lights = len(frame.lights)
    try:
        program = renderer.program_for(case.program, lights=lights)
        image = renderer.render_frame(loaded, frame, program, interface=case.program.interface,
                                      uniforms=case.program.uniforms)
    except PhongpackError as exc:
        raise type(exc)(f"case {case.name!r}: {exc}") from None
    # The hash covers exactly the sources of the program that drew the image.
    facts = {**renderer.facts(program), "glsl_dir": str(renderer.glsl_dir),
             "notes": renderer.program_notes(program, case.program.interface),
             "files": sorted(str(f) for f in renderer.programs.info[program.glo].files)}
    return image, facts


def _render_in_worker(case: Case) -> tuple[np.ndarray, dict]:
    """Worker entry point."""
    return render_case(_WORKER, case)


def render_all(cases: list[Case], jobs: int, backend: str | None, glsl_dir: Path | None,
               max_lights: int = DEFAULT_MAX_LIGHTS) -> list[tuple[np.ndarray, dict]]:
    """Every case's (image, facts), in order; ``jobs`` > 1 uses that many worker processes."""
    if jobs <= 1 or len(cases) <= 1:
        from ..gl.renderer import Renderer

        with Renderer(backend=backend, glsl_dir=glsl_dir, max_lights=max_lights) as renderer:
            return [render_case(renderer, c) for c in cases]
    import multiprocessing

    with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"),
                             initializer=_init_worker,
                             initargs=(backend, str(glsl_dir) if glsl_dir else None, max_lights)) as pool:
        return list(pool.map(_render_in_worker, cases))


# --- the command ---------------------------------------------------------------------------------

def check_report_folder(folder: Path) -> Path:
    """--report DIR: absent, empty, or holding an earlier phongpack report (which it replaces)."""
    from .check import check_report_dir

    folder = Path(folder)
    index = folder / "index.html"
    earlier = index.is_file() and REPORT_MARK in index.read_text(errors="replace")[:2000]
    return check_report_dir(folder, overwrite=earlier)


def meta_for(case: Case, facts: dict) -> dict:
    """The metadata stored with a baseline."""
    from .. import __version__

    return {**{k: v for k, v in facts.items() if k not in ("glsl_dir", "notes", "files")}, "phongpack": __version__,
            "tolerances": asdict(case.tolerances),
            "case": {"model": case.model.name, "scene": case.scene.name if case.scene else None,
                     "shading": case.shading, "specular": case.specular, "size": case.size,
                     "vertex": case.program.vertex.name if case.program.from_files else None,
                     "fragment": case.program.fragment.name if case.program.from_files else None},
            "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}


def run(args) -> int:
    """The ``regress`` subcommand; returns the exit status."""
    cases = load_cases(args.cases)
    folder = Path(args.baselines) if args.baselines else Path(args.cases).parent / "baselines"
    if args.update:
        bl.check_writable(folder)
    report = check_report_folder(args.report) if args.report else None
    if args.jobs < 1:
        raise PhongpackError(f"-j: expected at least 1; got {args.jobs}")
    stored: dict[str, tuple[np.ndarray, dict] | None] = {}
    for case in cases:
        try:
            stored[case.name] = bl.load(folder, case.name)
        except bl.BaselineError:
            if not args.update:
                raise
            stored[case.name] = None  # corrupt: --update replaces it
            print(f"phongpack regress: {bl.paths(folder, case.name)[0]} is corrupt; --update replaces it", file=sys.stderr)
    results = render_all(cases, args.jobs, args.backend, args.glsl_dir, args.max_lights)
    entries, outcomes = [], []
    for case, (image, facts) in zip(cases, results):
        base = stored[case.name]
        if base is None:
            outcome = bl.Outcome(passed=False, missing=True, reasons=[
                f"no baseline at {bl.paths(folder, case.name)[0]}; run with --update to create it"])
        else:
            outcome = bl.evaluate(image, base[0], case.tolerances)
            if base[1].get("gl_renderer") not in (None, facts["gl_renderer"]):
                outcome.renderer_changed = base[1]["gl_renderer"]
        notes = []
        if outcome.renderer_changed:
            notes.append(f"GL renderer changed: baseline from {outcome.renderer_changed!r}, now {facts['gl_renderer']!r}")
        if base is not None and base[1].get("shader_hash") not in (None, facts["shader_hash"]):
            notes.append(f"shader sources changed since the baseline (hash {base[1]['shader_hash']} -> {facts['shader_hash']})")
        outcomes.append(outcome)
        entries.append(Entry(name=case.name, passed=outcome.passed, reasons=outcome.reasons, metrics=outcome.metrics,
                             notes=notes, baseline=None if base is None else base[0], image=image))
    print(format_rows(entries, outcomes))
    passed = sum(o.passed for o in outcomes)
    print(f"{passed} passed, {len(outcomes) - passed} failed")
    if report is not None:
        context = {"cases file": args.cases, "baselines": folder, "GL renderer": results[0][1]["gl_renderer"],
                   "shaders": results[0][1]["glsl_dir"]}
        page = write_report(report, entries, context=context)
        print(f"report: {page}")
    if not args.update:
        return 0 if passed == len(outcomes) else 1
    to_write = [(c, r) for c, r, o in zip(cases, results, outcomes) if not o.passed]
    if not to_write:
        print("--update: every case passed; no baseline written")
        return 0
    folder.mkdir(parents=True, exist_ok=True)
    for case, (image, facts) in to_write:
        bl.save(folder, case.name, image, meta_for(case, facts))
    print(f"--update: wrote {len(to_write)} baseline(s): {', '.join(c.name for c, _ in to_write)}")
    return 0


def format_rows(entries: list[Entry], outcomes: list[bl.Outcome]) -> str:
    """One row per case."""
    width = max([len(e.name) for e in entries] + [4])
    lines = [f"{'case':<{width}}  result  {'max_abs':>9} {'mean_abs':>9} {'over':>8}  why"]
    for e, o in zip(entries, outcomes):
        m = o.metrics
        nums = (f"{m['max_abs']:>9.2e} {m['mean_abs']:>9.2e} {100 * m['over_fraction']:>7.3f}%" if m
                else f"{'-':>9} {'-':>9} {'-':>8}")
        why = "; ".join(o.reasons + e.notes)
        lines.append(f"{e.name:<{width}}  {'pass' if o.passed else 'FAIL':<6}  {nums}  {why}")
    return "\n".join(lines)
