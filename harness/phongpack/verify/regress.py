"""``phongpack regress``: render every case of a cases file and compare it with its baseline.

The cases file is read by :mod:`phongpack.verify.cases`; baselines are read, judged and written
by :class:`phongpack.verify.baselines.BaselineStore`. Nothing is created or replaced without
``update``, which writes only the cases that failed, had no baseline, or had a corrupt one, all
in one write that lands whole or not at all. A corrupt baseline fails its own case only.
Ctrl-C ends the run with status 130 and no baseline changed. With ``shard`` only the cases of
that shard (:mod:`phongpack.verify.shards`) are rendered, judged, reported and updated.
"""

from __future__ import annotations

import re
import sys
from concurrent.futures import ProcessPoolExecutor
from contextlib import ExitStack
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Iterator

import numpy as np

from . import baselines as bl
from .cases import Case, cases_api, load_baseline_settings, load_cases, resolve_case
from ..errors import PhongpackError, in_context, interrupted, opt, spell
from ..gl.drawing import encodes_srgb, facts as drawing_facts
from ..gl.notes import drawing_notes
from ..gl.shaders import unread_warning
from ..gl.renderer import RendererOptions
from ..imageio import StagedFiles, check_name_length, check_output_folder
from .report import Entry, ReportWriter, percent, write_report
from .shards import Shard, select
from ..model.frame import load_warnings
from ..model.variants import DEFAULT_MAX_LIGHTS

REPORT_MARK = "phongpack regression report"


# --- rendering, in this process or in workers (one GL context each) ----------------------------

_WORKER = None  # the Renderer of a worker process


def _init_worker(backend: str | None, glsl_dir: str | None, max_lights: int, api: str = "gl") -> None:
    """Process-pool initialiser: one Renderer per worker."""
    global _WORKER
    from ..gl.renderer import Renderer

    _WORKER = Renderer(backend=backend, glsl_dir=glsl_dir, max_lights=max_lights, api=api)


def render_case(renderer, case: Case) -> tuple[np.ndarray, dict]:
    """Render one case: the image and the facts its baseline records."""
    loaded, frame = resolve_case(renderer, case)
    try:
        lights = len(frame.lights)
        image, drawing = renderer.draw_frame(loaded, frame, case.program)
    except PhongpackError as exc:
        # The message unspelled (its option markers kept): a worker process of ``jobs`` knows no
        # flag spelling, the process that prints it does.
        raise in_context(exc, f"case {case.name!r}: ") from None
    # The hash covers exactly the sources of the program that drew the image.
    facts = {**drawing_facts(drawing), "warnings": load_warnings(loaded, frame), "glsl_dir": str(renderer.glsl_dir),
             "lights": lights, "notes": drawing_notes(drawing),
             "files": sorted({str(f) for info in drawing.infos if info is not None for f in info.files}),
             "encoded": encodes_srgb(case.program, drawing), "scene_hash": scene_hash(frame, loaded)}
    return image, facts


def scene_hash(frame, loaded) -> str:
    """A hash of what the resolved scene lights and shades with (lights, materials, lighting, the
    output stage, the background: the scene file ``render --print-scene`` writes, less its camera,
    which has a note of its own), for the note saying the scene changed since a baseline."""
    import hashlib

    from ..model.scenetext import scene_toml

    text = scene_toml(frame, "", loaded.normals_mode)
    text = re.sub(r"(?ms)^\[camera\]\n.*?(?=^\[|\Z)", "", text)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _render_in_worker(case: Case) -> tuple[np.ndarray, dict]:
    """Worker entry point."""
    return render_case(_WORKER, case)


def iter_render(cases: list[Case], jobs: int, backend: str | None, glsl_dir: Path | None,
                max_lights: int = DEFAULT_MAX_LIGHTS, api: str = "gl") -> Iterator[tuple[np.ndarray, dict]]:
    """Every case's (image, facts), in order, each yielded as soon as it is drawn; ``jobs`` > 1
    uses that many worker processes (each with its own context of ``backend`` and ``api``),
    with at most two cases per worker drawn ahead of the one the caller is at, so memory holds
    a few images, not the suite's."""
    if jobs <= 1 or len(cases) <= 1:
        from ..gl.renderer import Renderer

        with Renderer(backend=backend, glsl_dir=glsl_dir, max_lights=max_lights, api=api) as renderer:
            for case in cases:
                yield render_case(renderer, case)
        return
    import multiprocessing
    from collections import deque

    with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"),
                             initializer=_init_worker,
                             initargs=(backend, str(glsl_dir) if glsl_dir else None, max_lights, api)) as pool:
        ahead: deque = deque()
        waiting = iter(cases)
        for case in waiting:
            ahead.append(pool.submit(_render_in_worker, case))
            if len(ahead) >= 2 * jobs:
                break
        while ahead:
            result = ahead.popleft().result()
            case = next(waiting, None)
            if case is not None:
                ahead.append(pool.submit(_render_in_worker, case))
            yield result


# --- the command ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class RegressOptions:
    """Everything ``regress`` takes (the command line fills it from its flags)."""

    cases: Path
    baselines: Path | None = None  # None: the cases file's folder / "baselines"
    update: str | None = None  # None, or what to write (baselines.UPDATE_MODES; "changed": what did not pass)
    report: Path | None = None  # an HTML report folder
    jobs: int = 1  # render with this many processes
    renderer: RendererOptions = field(default_factory=RendererOptions)
    shard: Shard | None = None  # only this shard's cases (None: every case)
    prune: bool = False  # remove the baselines of the folder that no case of the file names
    renderer_key: str | None = None  # with [baselines] per_renderer: this run's set (None: from GL_RENDERER)


def check_report_folder(folder: Path, flag: str | None = None) -> Path:
    """A report folder must be absent (its parent writable), empty, or hold an earlier phongpack
    report, which is replaced; ``flag`` names the setting in the message (default: the report
    option as the caller spells it). PhongpackError otherwise."""
    flag = flag or opt("report")
    folder = check_output_folder(folder, flag)
    if folder.exists():
        index = folder / "index.html"
        earlier = index.is_file() and REPORT_MARK in index.read_text(errors="replace")[:2000]
        # ".parts" alone: the pytest plugin's workers left entries and the run stopped before merging.
        others = [p for p in folder.iterdir() if p.name != ".parts"]
        if others and not earlier:
            raise PhongpackError(f"{flag} {folder}: folder is not empty and holds no earlier phongpack report; "
                                 f"choose another {flag} folder or empty it")
    return folder


def source_hashes(shader_files: list[str], scene: Path | None) -> dict[str, str]:
    """sha256 of each file an image was made from (its shader files, with includes, and the case's
    scene file), by path as the run named it (relative to the current folder when inside it):
    ``report approve`` holds a checkout to them, so a report of other sources is not approved
    into it."""
    out = {}
    for name in [*shader_files, *([str(scene)] if scene else [])]:
        path = Path(name)
        digest = bl.file_hash(path)
        if digest is None:
            continue
        try:
            shown = str(path.resolve().relative_to(Path.cwd().resolve()))
        except ValueError:
            shown = str(path)
        out[shown] = digest
    return out


def meta_for(case: Case, facts: dict) -> dict:
    """The metadata stored with a case's baseline."""
    program = case.program
    return bl.baseline_meta(facts, case.tolerances, case={
        "model": case.model.name, "scene": case.scene.name if case.scene else None,
        "shading": case.shading, "specular": case.specular, "size": case.size,
        "vertex": program.vertex.name if program.from_files else None,
        "fragment": program.fragment.name if program.from_files else None,
        "uniforms": {k: list(v) if isinstance(v, tuple) else v for k, v in program.uniforms.items()},
        "interface": {"uniforms": dict(program.interface.uniforms), "attributes": dict(program.interface.attributes)}})


def _interrupted() -> int:
    """Ctrl-C: every write lands whole or not at all, so none was made; status 130."""
    print("interrupted before any baseline was written", file=sys.stderr)
    return 130


def run(options: RegressOptions) -> int:
    """The ``regress`` tool; returns the exit status (0 pass, 1 a case failed, 130 Ctrl-C)."""
    if options.prune and options.shard is not None:
        # Shards run side by side as separate jobs: one removing files while another reads or
        # writes the same folder is a race, so pruning is one whole run's job.
        raise PhongpackError(f"{opt('prune')}: not with {opt('shard')}: shards run side by side on one baselines "
                             f"folder, so prune in one run of the whole file (without {opt('shard')})")
    every = load_cases(options.cases)
    # The API the cases' program tables (or [defaults] api) say, unless the caller gave one.
    options = replace(options, renderer=replace(options.renderer,
                                                api=cases_api(every, options.renderer.api, str(options.cases))))
    cases = select(every, options.shard, lambda c: c.name)
    flip = next((c for c in cases if c.tolerances.flip is not None), None)
    if flip is not None:  # before anything is drawn: the gate is never skipped
        bl.require_flip(f"case {flip.name!r}: ")
    folder = Path(options.baselines) if options.baselines else Path(options.cases).parent / "baselines"
    check_name_length(folder)  # before anything stats it: a name too long makes even exists() raise
    if folder.exists() and not folder.is_dir():
        raise PhongpackError(f"{opt('baselines')} {folder}: exists and is not a folder")
    if options.update:
        bl.check_writable(folder, opt("baselines"), opt("update"))
    if options.prune and folder.exists():
        bl.check_writable(folder, opt("baselines"), opt("prune"))
    report = check_report_folder(options.report) if options.report else None
    if options.jobs < 1:
        raise PhongpackError(f"{opt('jobs')}: expected at least 1; got {options.jobs}")
    settings = load_baseline_settings(options.cases)
    if options.renderer_key is not None:
        if not settings.per_renderer:
            raise PhongpackError(f"{opt('renderer_key')}: {options.cases} keeps one set of baselines; set "
                                 "[baselines] per_renderer = true to keep one per renderer")
        if not bl.KEY_RE.match(options.renderer_key):
            raise PhongpackError(f"{opt('renderer_key')}: expected lower-case letters, digits and '-' (e.g. "
                                 f"nvidia-geforce-rtx-3080); got {options.renderer_key!r}")
    store = bl.RendererSets(folder, settings.per_renderer, settings.reference, settings.cross,
                            options.renderer_key, update_hint=f"run with {opt('update')}")
    if options.shard is not None:
        print(shard_line(options.shard, len(cases), len(every), options.cases))
        if not cases:
            if report is not None:  # an empty report, so that a merge of every shard's report finds this one
                page = write_report(report, [], context=_context(options, folder, cases, None), shard=str(options.shard))
                print(f"report: {page}")
            return 0
    try:
        status = _judge_and_update(options, cases, folder, report, store)
    except KeyboardInterrupt:
        return _interrupted()
    if store.own is not None:  # a run that drew nothing (an empty shard) knows no renderer's set
        _unused(store.own, every, options.prune)
    return status


def _unused(store: bl.BaselineStore, every: list[Case], prune: bool) -> None:
    """Name the baselines of the folder that no case of the cases file (every shard's) names, and
    with ``prune`` remove them, listing each; files that may be a user's are left alone."""
    names, unsure = store.stored_names()
    used = {c.name for c in every}
    unused = [n for n in names if n not in used]
    unsure = [p for p in unsure if p.stem not in used]  # a case's own unreadable baseline: its row says so
    if unsure and prune:
        print(spell(f"phongpack regress: left alone in {store.folder}: {', '.join(p.name for p in unsure)} (not "
                    f"readable as baselines)"), file=sys.stderr)
    if not prune:
        if unused:
            print(spell(f"unused baselines in {store.folder} (no case names them): {', '.join(unused)}; "
                        f"{opt('prune')} removes them"))
        return
    if not unused:
        print(spell(f"{opt('prune')}: no unused baseline in {store.folder}"))
        return
    for name in unused:
        removed = store.remove(name)
        print(spell(f"{opt('prune')}: removed {name} ({', '.join(p.name for p in removed)})"))


def _judge_and_update(options: RegressOptions, cases: list[Case], folder: Path, report: Path | None,
                      store: bl.RendererSets) -> int:
    """Render, judge, print, report and (with update) write; Ctrl-C anywhere writes nothing.

    One case at a time: its report entry and (with update) its new baseline are staged as soon
    as it is judged, and its images dropped, so memory does not grow with the suite; the staged
    files land together at the end (:class:`~phongpack.imageio.StagedFiles`)."""
    settings = options.renderer
    entries, outcomes, all_facts, to_write = [], [], [], []
    with ExitStack() as stack:
        pictures = stack.enter_context(ReportWriter(report)) if report is not None else None
        staged = None
        for case, (image, facts) in zip(cases, iter_render(cases, options.jobs, settings.backend, settings.glsl_dir,
                                                           settings.max_lights, settings.api)):
            outcome = store.judge(case.name, image, case.tolerances, facts)
            if options.update and staged is None:  # this run's own set, now that its renderer is known
                staged = stack.enter_context(StagedFiles(store.own.folder))
            outcomes.append(outcome)
            all_facts.append(facts)
            outcome.reasons = [spell(r) for r in outcome.reasons]  # hints name the caller's flags
            entry = Entry(name=case.name, passed=outcome.passed, reasons=outcome.reasons, metrics=outcome.metrics,
                          notes=outcome.notes, baseline=outcome.baseline, image=image, error=outcome.error,
                          model=case.model.name, program=case.program.label, lights=facts.get("lights"),
                          size=(image.shape[1], image.shape[0]),
                          tolerances=asdict(outcome.gates if outcome.gates is not None else case.tolerances),
                          threshold=(outcome.gates or case.tolerances).threshold, encoded=facts.get("encoded", False))
            if pictures is not None:
                if not outcome.passed:  # what `report approve` writes: the files an --update would
                    entry = replace(entry, candidate=store.own.files(case.name, image, meta_for(case, facts)),
                                    approve={"baselines": str(store.own.folder), "cases": str(options.cases),
                                             "sources": source_hashes(facts.get("files", []), case.scene),
                                             "was": bl.file_hash(store.own.paths(case.name)[0])})
                pictures.add(entry)
            # changed: failing, missing and corrupt baselines alike, whatever did not pass (the modes:
            # baselines.UPDATE_MODES); facts: the stored image again, with this run's facts.
            writes = bl.update_writes(options.update, outcome)
            if staged is not None and writes is not None:
                kept = image if writes == "image" else outcome.baseline
                for rel, data in store.own.files(case.name, kept, meta_for(case, facts)).items():
                    staged.add(rel, data)
                to_write.append(case)
            entries.append(replace(entry, baseline=None, image=None, error=None))
            outcome.baseline = outcome.error = None
            del image, entry  # before the next case is drawn: one case's images at a time
        for warning in dict.fromkeys(w for facts in all_facts for w in facts.get("warnings", [])):
            print(f"phongpack regress: warning: {warning}", file=sys.stderr)
        for note in dict.fromkeys(n for facts in all_facts for n in facts.get("notes", [])):
            print(f"note: {note}")
        print(format_rows(entries, outcomes))
        passed = sum(o.passed for o in outcomes)
        print(f"{passed} passed, {len(outcomes) - passed} failed")
        # A shard sees only its cases: a file it did not read may be read by another shard's.
        if settings.glsl_dir is not None and (options.shard is None or options.shard.count == 1):
            warning = unread_warning(settings.glsl_dir, [f for facts in all_facts for f in facts.get("files", [])])
            if warning:
                print(f"phongpack regress: {spell(warning)}", file=sys.stderr)
        if pictures is not None:
            page = pictures.finish(context=_context(options, store.own.folder if store.own else folder, cases,
                                                    all_facts),
                                   shard=None if options.shard is None else str(options.shard))
            print(f"report: {page}")
        if not options.update:
            return 0 if passed == len(outcomes) else 1
        flag = opt("update") if options.update == "changed" else opt("update") + "=" + options.update
        if not to_write:
            print(spell(f"{flag}: " + {"changed": "every case passed; no baseline written",
                                        "missing": "every case has a baseline; none written",
                                        "facts": "no case passed; no facts refreshed",
                                        "all": "no case; none written"}[options.update]))
            return 0 if passed == len(outcomes) or options.update != "facts" else 1
        if interrupted():  # Ctrl-C that a library swallowed: the user asked to stop, so write nothing
            return _interrupted()
        # One write for all of them: a refused write or Ctrl-C midway puts the old files back.
        staged.commit()
    what = "refreshed the stored facts of" if options.update == "facts" else "wrote"
    # Per renderer, the set it wrote: one key's folder among several.
    where = f" in {store.own.folder}" if store.per_renderer else ""
    print(spell(f"{flag}: {what} {len(to_write)} baseline(s){where}: {', '.join(c.name for c in to_write)}"))
    # An update settles what it wrote; a case it left alone (missing mode's failing ones, facts
    # mode's failing ones) still fails.
    left = [o for c, o in zip(cases, outcomes) if not o.passed and c not in to_write]
    return 1 if left else 0


def shard_line(shard: Shard, held: int, total: int, source) -> str:
    """What a sharded run prints first: which shard, and how many of the file's cases it holds."""
    if not held:
        return f"shard {shard} holds no case of the {total} in {source}; nothing to run"
    return f"shard {shard}: {held} of the {total} cases in {source}"


def _context(options: RegressOptions, folder: Path, cases: list[Case], facts: list[dict] | None) -> dict:
    """The report's context lines (``facts``: each rendered case's; None when nothing was rendered)."""
    context = {"cases file": options.cases, "baselines": folder}
    if facts:
        context["GL renderer"] = facts[0]["gl_renderer"]
    if cases:
        context["programs"] = ", ".join(dict.fromkeys(c.program.label for c in cases))
    if facts and any(not c.program.from_files for c in cases):
        context["shader folder (variants)"] = facts[0]["glsl_dir"]
    return context


def format_rows(entries: list[Entry], outcomes: list[bl.Outcome]) -> str:
    """One row per case: the values its gates judged (with a position deviation, those within
    it), the share of pixels over the threshold as a percentage, as the report shows it, and why:
    the reasons and notes, after the gates it passed for a case that passed (the outcome's own:
    a cross-renderer comparison's are the cross gates)."""
    width = max([len(e.name) for e in entries] + [4])
    lines = [f"{'case':<{width}}  result  {'max_abs':>9} {'mean_abs':>9} {'over':>8}  why"]
    for e, o in zip(entries, outcomes):
        m = bl.judged(o.metrics)
        nums = (f"{m['max_abs']:>9.2e} {m['mean_abs']:>9.2e} {percent(m['over_fraction']):>8}" if m
                else f"{'-':>9} {'-':>9} {'-':>8}")
        why = o.reasons + e.notes
        if o.passed and o.gates is not None:
            why = [bl.gates_text(o.gates)] + why
        lines.append(f"{e.name:<{width}}  {'pass' if o.passed else 'FAIL':<6}  {nums}  {'; '.join(why)}")
    return "\n".join(lines)
