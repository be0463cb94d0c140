"""pytest plugin (entry point ``pytest11``): baseline checks of rendered images in your tests.

Fixtures
--------
phongpack_renderer
    A session-wide :class:`~phongpack.Renderer` (one GL context per pytest-xdist worker),
    loading shaders from PHONGPACK_GLSL_DIR when it is set.
phongpack_renderers
    ``.get("gl")`` / ``.get("gles")``: a Renderer of either API for the session, so one session
    tests 330 and 300 es files.
phongpack_baseline
    ``phongpack_baseline.check(name, image, **tolerances)`` compares ``image`` ((H, W, 4)
    float) with the stored baseline ``name`` and fails the test with the reasons, the notes
    (shaders or GL renderer changed), the metrics and the path of a diff picture. Tolerances
    are those of :class:`phongpack.verify.baselines.Tolerances`. Baselines are read, judged and
    written by :class:`phongpack.verify.baselines.BaselineStore`, as ``phongpack regress`` does.

Options: ``--phongpack-baselines DIR`` (default: the ini option ``phongpack_baselines``, a path
relative to the ini file, else ``baselines/`` beside each test file; a baseline only the old
default ``<rootdir>/baselines`` holds is still read and rewritten there, with a note saying how to
move it),
``--phongpack-update[=changed|missing|all|facts]`` (write the baselines of the checks that fail
or have none, ``changed``, the default; ``=missing``: only those that have none; ``=all``: every
check's; ``=facts``: only the stored facts of the checks that pass, their images kept), ``--phongpack-report DIR`` (one HTML report, merged
across xdist workers), ``--phongpack-shard I/N`` (run only the tests of shard I of N, chosen by a
stable hash of each test's node id, :mod:`phongpack.verify.shards`; the others are deselected),
``--phongpack-api gl|gles`` (the client API of ``phongpack_renderer``: desktop OpenGL, default, or
OpenGL ES 3, which compiles ``#version 300 es`` files), ``--phongpack-unused`` (list the baselines
of the checked folders that no check named, in a run of the whole suite).

This module's top level imports only pytest and the standard library: an unrelated pytest
session pays nothing for NumPy, OpenGL or the harness, which load when a fixture or an option
of the plugin is used.
"""

from __future__ import annotations

import argparse
import json
import shutil
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

from .choices import APIS, UPDATE_MODES  # the update modes are regress's

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

    from .verify.baselines import Outcome

PARTS = ".parts"  # where xdist workers leave their report entries for the controller to merge
UPDATE_HINT = "run pytest with --phongpack-update"  # how a user asks for a baseline to be written
WORKEROUTPUT_KEY = "phongpack"  # what a worker hands the controller: baselines written, names checked


@dataclass
class _State:
    """What the plugin keeps for one pytest process (the controller, or one xdist worker)."""

    entries: list = field(default_factory=list)  # report Entry objects recorded in this process
    checks: dict[str, str] = field(default_factory=dict)  # baseline name -> test id that checked it
    written: list[tuple[str, str, str]] = field(default_factory=list)  # (baseline name, test id, folder), in order
    moved: list[str] = field(default_factory=list)  # notes on baselines read from <rootdir>/baselines
    renderer: Any = None  # the phongpack_renderer fixture's Renderer, once the session made it
    workers: set[str] = field(default_factory=set)  # controller: the xdist workers that reported
    seen: dict[str, tuple[str, str]] = field(default_factory=dict)  # controller: name -> (test id, worker)
    duplicates: list[str] = field(default_factory=list)  # controller: names checked in two workers
    report_page: Path | None = None
    shard: Any = None  # the Shard of --phongpack-shard, or None
    shard_counts: tuple[int, int] | None = None  # (tests kept, tests collected) in this process
    deselected: int = 0  # tests deselected (-k, -m, a shard): then some checks did not run
    collected: set[str] = field(default_factory=set)  # the test files collected (for --phongpack-unused)


STATE = pytest.StashKey[_State]()


def _update_mode(text: str) -> str:
    """``--phongpack-update=MODE``: one of UPDATE_MODES (baselines.update_writes says what each writes)."""
    if text not in UPDATE_MODES:
        raise argparse.ArgumentTypeError(
            f"expected one of {', '.join(repr(m) for m in UPDATE_MODES)}; got {text!r} (before a test path, write "
            "--phongpack-update=changed)")
    return text


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("phongpack", "phongpack shader baselines")
    group.addoption("--phongpack-baselines", metavar="DIR", default=None,
                    help="baseline folder (default: the ini option phongpack_baselines, else baselines/ beside "
                         "each test file)")
    parser.addini("phongpack_baselines", default=None,
                  help="phongpack's baseline folder, relative to the ini file (--phongpack-baselines overrides it)")
    group.addoption("--phongpack-update", nargs="?", const="changed", default=None, type=_update_mode,
                    metavar="changed|missing|all|facts",
                    help="write baselines for checks that fail or have none (=changed, the default); =missing: only "
                         "those that have none; =all: every check's; =facts: only the stored facts of the checks that "
                         "pass (their images kept); before a test path write --phongpack-update=changed")
    group.addoption("--phongpack-per-renderer", action="store_true", default=False,
                    help="keep one set of baselines per GL renderer (DIR/<renderer key>/), as regress's "
                         "[baselines] per_renderer = true")
    group.addoption("--phongpack-renderer-key", metavar="KEY", default=None,
                    help="with --phongpack-per-renderer: the set to read and write (default: a slug of GL_RENDERER)")
    group.addoption("--phongpack-reference", metavar="KEY", default="llvmpipe",
                    help="with --phongpack-per-renderer: the set a renderer without one of its own is compared with "
                         "(default llvmpipe), under check(..., cross={...}) gates")
    group.addoption("--phongpack-report", metavar="DIR", default=None, help="write an HTML report here")
    group.addoption("--phongpack-shard", metavar="I/N", default=None, type=_shard,
                    help="run only the tests of shard I of N (by a stable hash of each test's node id)")
    group.addoption("--phongpack-unused", action="store_true", default=False,
                    help="list the baselines of the folders this session checked that no check named (a rename "
                         "leaves them); only for a run of the whole suite")
    group.addoption("--phongpack-api", choices=APIS, default="gl",
                    help="client API of phongpack_renderer: gl, desktop OpenGL 3.3 core (default), or gles, "
                         "OpenGL ES 3 (compiles #version 300 es files)")


def _shard(text: str):
    """``--phongpack-shard I/N``: a Shard (the module that parses it loads only the standard library)."""
    from .errors import PhongpackError
    from .verify.shards import parse_shard

    try:
        return parse_shard(text, "--phongpack-shard")
    except PhongpackError as exc:
        # argparse prefixes "argument --phongpack-shard: ", so the message goes without its flag.
        raise argparse.ArgumentTypeError(str(exc).split(": ", 1)[1]) from None


LEGACY = "baselines"  # the old default, under pytest's rootdir: still read where it holds a baseline


def _fixed_folder(config: pytest.Config) -> Path | None:
    """The folder the flag or the ini option names, or None (then each test's own folder)."""
    value = config.getoption("--phongpack-baselines")
    if value:
        return Path(value)
    value = config.getini("phongpack_baselines")
    if value:
        base = Path(config.inipath).parent if config.inipath else Path(config.rootpath)
        return base / value
    return None


def _folder(config: pytest.Config, test_file: Path | None = None) -> Path:
    """The baseline folder of a test in ``test_file``: the fixed one, else ``<test dir>/baselines``."""
    fixed = _fixed_folder(config)
    if fixed is not None or test_file is None:
        return fixed if fixed is not None else Path(config.rootpath) / LEGACY
    return Path(test_file).parent / "baselines"


def _legacy_folder(config: pytest.Config, test_file: Path) -> Path | None:
    """``<rootdir>/baselines`` where the default applies and differs from the test's own folder."""
    if _fixed_folder(config) is not None:
        return None
    legacy = Path(config.rootpath) / LEGACY
    return legacy if legacy.is_dir() and legacy.resolve() != _folder(config, test_file).resolve() else None


def _report(config: pytest.Config) -> Path | None:
    value = config.getoption("--phongpack-report")
    return Path(value) if value else None


def _worker_id(config: pytest.Config) -> str | None:
    """The xdist worker id ('gw0', ...), or None in the controller / without xdist."""
    workerinput = getattr(config, "workerinput", None)
    return workerinput["workerid"] if workerinput else None


def _store(config: pytest.Config, folder: Path):
    """The baseline sets in ``folder`` (the folder, or one per renderer with --phongpack-per-renderer)."""
    from .verify.baselines import RendererSets

    return RendererSets(folder, config.getoption("--phongpack-per-renderer"),
                        config.getoption("--phongpack-reference"), {}, config.getoption("--phongpack-renderer-key"),
                        update_hint=UPDATE_HINT)


#: The plugin's flags for the fields phongpack's messages name: an error inside a test (a program
#: table of the other API, say) names the pytest flag, not the Python argument.
PLUGIN_SPELLING = {"api": "--phongpack-api", "baselines": "--phongpack-baselines", "update": "--phongpack-update",
                   "report": "--phongpack-report", "renderer_key": "--phongpack-renderer-key"}


def pytest_configure(config: pytest.Config) -> None:
    config.stash[STATE] = _State(shard=config.getoption("--phongpack-shard"))
    if _worker_id(config) is not None:
        return  # the controller has checked the folders
    report = _report(config)
    if report is not None:
        from .errors import PhongpackError
        from .verify.regress import check_report_folder

        try:
            check_report_folder(report, "--phongpack-report")
        except PhongpackError as exc:
            raise pytest.UsageError(str(exc)) from None
        shutil.rmtree(report / PARTS, ignore_errors=True)
    for flag in ("--phongpack-renderer-key", "--phongpack-reference"):
        value = config.getoption(flag)
        if value is None or value == "llvmpipe":
            continue
        from .verify.baselines import KEY_RE  # only when asked: an unrelated session loads no NumPy

        if not KEY_RE.match(value):
            raise pytest.UsageError(f"{flag}: expected lower-case letters, digits and '-' (e.g. "
                                    f"nvidia-geforce-rtx-3080); got {value!r}")
    if config.getoption("--phongpack-renderer-key") is not None and not config.getoption("--phongpack-per-renderer"):
        raise pytest.UsageError("--phongpack-renderer-key: used only with --phongpack-per-renderer")
    fixed = _fixed_folder(config)
    if config.getoption("--phongpack-update") and fixed is not None:  # each test's own folder: at its write
        from .errors import PhongpackError
        from .verify.baselines import check_writable

        what = "--phongpack-baselines" if config.getoption("--phongpack-baselines") else "ini option phongpack_baselines"
        try:
            check_writable(fixed, what, "--phongpack-update")
        except PhongpackError as exc:
            raise pytest.UsageError(str(exc)) from None


@pytest.fixture(scope="session")
def phongpack_renderer(pytestconfig: pytest.Config):
    """One Renderer for the session (per xdist worker) of the API --phongpack-api names; honours
    PHONGPACK_GLSL_DIR.

    The session remembers it: ``phongpack_baseline.check`` records its facts (GL renderer and
    version, the label and shader hash of the program it drew last) with each baseline.
    """
    from .errors import SPELLING
    from .gl.renderer import Renderer

    token = SPELLING.set(PLUGIN_SPELLING)  # for the session's tests: their errors name the plugin's flags
    renderer = Renderer(api=pytestconfig.getoption("--phongpack-api"))
    state = pytestconfig.stash[STATE]
    state.renderer = renderer
    yield renderer
    state.renderer = None
    renderer.release()
    SPELLING.reset(token)


class RendererPerAPI:
    """What the ``phongpack_renderers`` fixture returns: ``.get(api)``, the session's Renderer of
    ``api`` ("gl" or "gles"), made on first use (the ``phongpack_renderer`` one for its own API),
    so one session tests 330 and 300 es files side by side. The renderer ``get`` returns last is
    the one whose facts ``phongpack_baseline.check`` records."""

    def __init__(self, config: pytest.Config, default) -> None:
        self.config, self.made = config, {default.api: default}

    def get(self, api: str):
        """The session's Renderer of ``api``."""
        from .choices import APIS
        from .gl.renderer import Renderer

        if api not in APIS:
            raise ValueError(f"api: expected one of {', '.join(APIS)}; got {api!r}")
        if api not in self.made:
            self.made[api] = Renderer(api=api)
        self.config.stash[STATE].renderer = self.made[api]
        return self.made[api]

    def release(self) -> None:
        """Release the renderers this made (not the ``phongpack_renderer`` one)."""
        for api, renderer in list(self.made.items())[1:]:
            renderer.release()


@pytest.fixture(scope="session")
def phongpack_renderers(pytestconfig: pytest.Config, phongpack_renderer):
    """``.get("gl")`` / ``.get("gles")``: a Renderer of either API for the session (per xdist
    worker), so one session draws both APIs' files; see :class:`RendererPerAPI`."""
    renderers = RendererPerAPI(pytestconfig, phongpack_renderer)
    yield renderers
    renderers.release()
    pytestconfig.stash[STATE].renderer = phongpack_renderer


class BaselineChecker:
    """What the ``phongpack_baseline`` fixture returns."""

    def __init__(self, config: pytest.Config, nodeid: str, test_file: Path, scratch: pytest.TempPathFactory) -> None:
        self.config = config
        self.nodeid = nodeid
        self.folder = _folder(config, test_file)
        self.store = _store(config, self.folder)
        legacy = _legacy_folder(config, test_file)
        self.legacy = None if legacy is None else _store(config, legacy)
        # With a folder named (flag or ini option): the default folders, where a baseline missing
        # from it may be (the option set after baselines were made), for the hint.
        self.elsewhere = [] if _fixed_folder(config) is None else [
            f for f in dict.fromkeys((Path(test_file).parent / "baselines", Path(config.rootpath) / LEGACY))
            if f.resolve() != self.folder.resolve()]
        self.update = config.getoption("--phongpack-update")  # None, or one of UPDATE_MODES
        self.keep_entries = _report(config) is not None
        self._scratch = scratch

    def check(self, name: str, image: np.ndarray, cross: dict | None = None, **tolerances: float) -> Outcome:
        """Compare ``image`` ((H, W, 4) float) with baseline ``name``; fail the test unless every
        gate holds (or the update mode wrote it). Returns the :class:`Outcome`. ``cross``: with
        --phongpack-per-renderer, the gates (tolerance keys, over these) of a comparison with the
        reference renderer's baseline when this renderer has none of its own."""
        import numpy as np

        from .verify import baselines as bl

        if not bl.NAME_RE.match(name):
            raise ValueError(f"baseline name {name!r}: use letters, digits, '.', '_' or '-' (at most 128)")
        tol = bl.Tolerances().with_overrides(tolerances, f"check({name!r})")
        state = self.config.stash[STATE]
        image = np.asarray(image, dtype=np.float32)
        if image.ndim != 3 or image.shape[2] != 4 or 0 in image.shape[:2]:
            raise ValueError(f"check({name!r}): image: expected an (H, W, 4) array with H, W >= 1 (RGBA, alpha the "
                             f"coverage, as Renderer.render returns); got shape {tuple(image.shape)}")
        # Facts of the fixture's renderer when the session made one; none when the image came
        # from elsewhere (the baseline then records tolerances, version, date and test only).
        facts = {}
        if state.renderer is not None:  # its last frame's program and camera, when it drew one
            from .gl.drawing import facts as drawing_facts

            r = state.renderer
            facts = (drawing_facts(r.last) if r.last is not None
                     else {"gl_renderer": r.info["GL_RENDERER"], "gl_version": r.info["GL_VERSION"]})
        if cross is not None:
            tol.with_overrides(cross, f"check({name!r}).cross")  # validated now, named as the argument
        cross = dict(cross or {})
        outcome = self.store.judge(name, image, tol, facts, cross=cross)
        own = self.store.own  # this test's set (per renderer: its key's), where a new baseline goes
        if outcome.state == bl.MISSING and self.legacy is not None:
            outcome, own = self._legacy(name, image, tol, facts, cross, outcome, own)
        if outcome.state == bl.MISSING and outcome.baseline is None:
            sub = own.folder.relative_to(self.folder)  # per renderer, the key's subfolder
            found = [f / sub for f in self.elsewhere if (f / sub / f"{name}.npz").is_file()]
            if found:
                outcome.notes.append(f"{name}.npz is in {_shown(found[0])}, not in the folder this run names "
                                     f"({_shown(own.folder)}): move it there, or name that folder")
        key = _check_key(own.folder, name)  # one name in the folder it is read from and written to
        if key in state.checks:
            pytest.fail(f"phongpack baseline {name!r}: checked twice in this session, by {state.checks[key]} "
                        f"and {self.nodeid}; give each check its own name", pytrace=False)
        state.checks[key] = self.nodeid
        if self.keep_entries:  # two images per check, held to the end of the session: only for a report
            from .verify.report import Entry

            state.entries.append(Entry(name=name, passed=outcome.passed, reasons=outcome.reasons,
                                       metrics=outcome.metrics, notes=outcome.notes, baseline=outcome.baseline,
                                       image=image, error=outcome.error, size=(image.shape[1], image.shape[0]),
                                       tolerances=asdict(outcome.gates or tol), threshold=(outcome.gates or tol).threshold))
        writes = bl.update_writes(self.update, outcome)
        if writes is not None:
            from .errors import PhongpackError

            kept = image if writes == "image" else outcome.baseline
            try:
                top = own.folder  # the outermost folder the write would create, or the folder itself
                while not top.exists() and not top.parent.exists() and top.parent != top:
                    top = top.parent
                bl.check_writable(top, "baseline folder", "--phongpack-update")
            except PhongpackError as exc:
                pytest.fail(f"phongpack baseline {name!r}: {exc}", pytrace=False)
            own.record(name, kept, bl.baseline_meta(facts, tol, test=self.nodeid))
            state.written.append((name, self.nodeid, str(own.folder)))
            return outcome
        if outcome.passed:
            return outcome
        detail = "; ".join(outcome.reasons + outcome.notes)
        if outcome.baseline is not None and outcome.baseline.shape == image.shape:
            from .verify.metrics import diff_heatmap, png_bytes

            picture = self._scratch.mktemp("phongpack-diffs", numbered=True) / f"{name}.diff.png"
            gates = outcome.gates or tol
            picture.write_bytes(png_bytes(diff_heatmap(image, outcome.baseline, gates.threshold, error=outcome.error)))
            from .verify.report import percent

            # Shares in percent, as the reasons, the regress rows and the report write them.
            shown = {k: percent(v) if k == "over_fraction" else round(v, 6) for k, v in outcome.metrics.items()}
            detail += f"; metrics {json.dumps(shown)}; diff picture: {picture}"
        pytest.fail(f"phongpack baseline {name!r}: {detail}", pytrace=False)

    def _legacy(self, name: str, image, tol, facts: dict, cross: dict, outcome, own):
        """(outcome, the set a write goes to) when this test's folder holds no baseline of its own
        for ``name``: the old default folder's, if it holds one this test's file wrote (one a test
        of another folder wrote is that test's). Its own set's baseline is compared with and
        rewritten there; else, per renderer with no reference baseline beside the test, its
        reference set's is compared with under the cross gates, a new baseline going beside the
        test. Each one read is noted, with the command that moves it."""
        from .verify import baselines as bl

        state = self.config.stash[STATE]
        legacy_own = self.legacy.resolve(facts)
        found = legacy_own.lookup(name)
        if found.state == bl.STORED and _written_here(found.meta, self.nodeid):
            outcome, own, source = legacy_own.judge(name, image, tol, facts), legacy_own, legacy_own.folder
            target = self.store.resolve(facts).folder
        elif outcome.baseline is None and self.legacy.reference is not None:
            ref = self.legacy.reference.lookup(name)
            if ref.state != bl.STORED or not _written_here(ref.meta, self.nodeid):
                return outcome, own
            outcome = self.legacy.judge(name, image, tol, facts, cross=cross)  # its own set holds none: the reference's
            source, target = self.legacy.reference.folder, self.store.folder / self.legacy.reference.folder.name
        else:
            return outcome, own
        outcome.notes.append(_move_note(source, target, name, self.legacy.folder))
        state.moved.append(f"{name} ({self.nodeid}): {outcome.notes[-1]}")
        return outcome, own


def _shown(path) -> str:
    """``path`` as the user typed it: relative to the current folder when inside it."""
    path = Path(path)
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def _check_key(folder: Path, name: str) -> str:
    """What must be checked once a session: one baseline name in one folder."""
    return str(folder / name)


def _written_here(meta: dict, nodeid: str) -> bool:
    """Whether a baseline's stored test (the plugin records it) is of the test file of ``nodeid``;
    one that records none (regress wrote it, or an older plugin) counts as this test's."""
    test = meta.get("test")
    return not test or str(test).split("::")[0] == nodeid.split("::")[0]


def _move_note(source: Path, target: Path, name: str, old_root: Path) -> str:
    """The note on a baseline read from the old default folder ``old_root`` (``source``: the set
    it was in): the command that moves it to ``target``, the set beside its test."""
    source, target = _shown(source), _shown(target)
    return (f"read from {source} (the old default folder); baselines now live beside each test: move it with "
            f"mkdir -p {target} && mv {source}/{name}.npz {source}/{name}.png {target}/ "
            f"(or keep the old folder with --phongpack-baselines {_shown(old_root)})")


@pytest.fixture
def phongpack_baseline(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> BaselineChecker:
    """Compare rendered images with stored baselines: ``phongpack_baseline.check(name, image)``."""
    return BaselineChecker(request.config, request.node.nodeid, Path(request.node.path), tmp_path_factory)


def pytest_deselected(items: list) -> None:
    """-k, -m or a shard left tests out: --phongpack-unused cannot tell unused from not run."""
    if items:
        config = items[0].config
        state = config.stash.get(STATE, None)
        if state is not None:
            state.deselected += len(items)


def pytest_collection_modifyitems(session: pytest.Session, config: pytest.Config, items: list) -> None:
    """--phongpack-shard: keep the tests of the shard, deselect the rest (by node id, so every
    xdist worker, which collects on its own, keeps the same ones)."""
    state = config.stash.get(STATE, None)
    if state is None:
        return
    state.collected.update(str(Path(item.path).resolve()) for item in items)
    if state.shard is None:
        return
    kept = [item for item in items if state.shard.holds(item.nodeid)]
    dropped = [item for item in items if not state.shard.holds(item.nodeid)]
    state.shard_counts = (len(kept), len(items))
    if dropped:
        config.hook.pytest_deselected(items=dropped)
        items[:] = kept


# --- the end of the session: xdist hand-over, the report, the summary --------------------------

def _save_parts(folder: Path, worker: str, entries: list) -> None:
    """A worker's report entries as one .npz each, for the controller to merge."""
    import numpy as np

    from .verify.report import Entry

    folder.mkdir(parents=True, exist_ok=True)
    for i, e in enumerate(entries):
        arrays = {k: v for k, v in (("image", e.image), ("baseline", e.baseline)) if v is not None}
        meta = {f.name: getattr(e, f.name) for f in fields(Entry) if f.name not in ("image", "baseline", "error")}
        np.savez_compressed(folder / f"{worker}-{i}.npz", meta=np.array(json.dumps(meta)), **arrays)


def _load_parts(folder: Path) -> list:
    import numpy as np

    from .verify.report import Entry

    entries = []
    for path in sorted(folder.glob("*.npz")):
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            entries.append(Entry(**meta, image=data["image"] if "image" in data else None,
                                 baseline=data["baseline"] if "baseline" in data else None))
    return entries


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error) -> None:
    """xdist, in the controller: a worker finished; take what it wrote and which names it checked."""
    state = node.config.stash[STATE]
    worker = node.workerinput["workerid"]
    state.workers.add(worker)
    out = getattr(node, "workeroutput", {}).get(WORKEROUTPUT_KEY, {})
    state.written.extend(tuple(w) for w in out.get("written", []))
    state.moved.extend(out.get("moved", []))
    state.deselected = max(state.deselected, int(out.get("deselected", 0)))  # each worker collects them all
    state.collected.update(out.get("collected", []))
    if out.get("shard_counts"):  # every worker collects the same tests and keeps the same shard
        state.shard_counts = tuple(out["shard_counts"])
    for key, test in out.get("checks", {}).items():
        if key in state.seen:  # one name in one folder in two workers: they overwrite each other's baseline
            first, where = state.seen[key]
            state.duplicates.append(f"baseline {Path(key).name!r} checked twice in this session, by {first} "
                                    f"({where}) and {test} ({worker}); give each check its own name")
        else:
            state.seen[key] = (test, worker)


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    config = session.config
    state = config.stash.get(STATE, None)
    if state is None:
        return
    worker = _worker_id(config)
    report = _report(config)
    if worker is not None:
        config.workeroutput[WORKEROUTPUT_KEY] = {"written": state.written, "checks": state.checks,
                                                 "shard_counts": state.shard_counts, "moved": state.moved,
                                                 "deselected": state.deselected, "collected": sorted(state.collected)}
        if report is not None:
            _save_parts(report / PARTS, worker, state.entries)
        return
    if state.duplicates:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED
    if (state.shard_counts is not None and state.shard_counts[0] == 0 and state.shard_counts[1] > 0
            and session.exitstatus == pytest.ExitCode.NO_TESTS_COLLECTED):
        session.exitstatus = pytest.ExitCode.OK  # a shard that holds no test is not an error
    if report is None:
        return
    entries = state.entries + _load_parts(report / PARTS)
    shutil.rmtree(report / PARTS, ignore_errors=True)
    if entries:
        from .verify.report import write_report

        workers = len(state.workers) or 1  # the workers that reported; 1 without xdist
        fixed = _fixed_folder(config)
        context = {"baselines": fixed if fixed is not None else "baselines/ beside each test file",
                   "workers": workers}
        shard = None if state.shard is None else str(state.shard)
        state.report_page = write_report(report, entries, title="phongpack regression report", context=context,
                                         shard=shard)


def _write_unused(terminalreporter, state: _State, exitstatus: int, rootpath: Path) -> None:
    """--phongpack-unused: per folder this session checked, its baselines no check named."""
    if state.deselected or exitstatus == pytest.ExitCode.INTERRUPTED or state.shard is not None:
        terminalreporter.write_line(f"--phongpack-unused: not listed: this run left tests out ({state.deselected} "
                                    f"deselected) or stopped early, so a baseline no check named may be one a test "
                                    f"that did not run uses")
        return
    from .verify.baselines import BaselineStore

    checked: dict[Path, set[str]] = {}
    testers: dict[Path, set[Path]] = {}  # folder -> the directories of the test files that checked into it
    for key, test in [*state.checks.items(), *((k, t) for k, (t, _) in state.seen.items())]:
        checked.setdefault(Path(key).parent, set()).add(Path(key).name)
        testers.setdefault(Path(key).parent, set()).add((Path(rootpath) / test.split("::")[0]).resolve().parent)
    lines, partial = [], []
    for folder in sorted(checked):
        # A test file of those directories that was not collected may use the folder too.
        missed = [f for d in testers[folder] for f in sorted(d.glob("test_*.py")) + sorted(d.glob("*_test.py"))
                  if str(f.resolve()) not in state.collected]
        if missed:
            partial.append(f"  {_shown(folder)}: not listed: {_shown(missed[0])} was not collected, and may use it")
            continue
        names, _ = BaselineStore(folder, update_hint="").stored_names()
        left = [n for n in names if n not in checked[folder]]
        if left:
            lines.append(f"  {_shown(folder)}: {', '.join(left)}")
    if not lines:
        if not partial:
            terminalreporter.write_line("--phongpack-unused: every baseline of the folders checked was named by a check")
        else:
            terminalreporter.write_line("--phongpack-unused: no unused baseline listed")
        for line in partial:
            terminalreporter.write_line(line)
        return
    terminalreporter.write_line("--phongpack-unused: baselines no check of this session named (a renamed or removed "
                                "test's; delete them if so):")
    for line in lines + partial:
        terminalreporter.write_line(line)


def pytest_terminal_summary(terminalreporter, exitstatus: int, config: pytest.Config) -> None:
    """Every baseline written (with the test that wrote it), names checked twice, the report."""
    state = config.stash.get(STATE, None)
    if state is None or _worker_id(config) is not None:
        return
    update, report = config.getoption("--phongpack-update"), _report(config)
    unused = config.getoption("--phongpack-unused")
    if not (update or report or state.duplicates or state.shard or state.moved or unused):
        return
    terminalreporter.write_sep("-", "phongpack")
    if state.shard is not None:
        if state.shard_counts is None:  # nothing was collected (a collection error, say)
            terminalreporter.write_line(f"--phongpack-shard {state.shard}: no test was collected")
        elif state.shard_counts[0] == 0:
            terminalreporter.write_line(f"--phongpack-shard {state.shard}: shard {state.shard} holds no test of "
                                        f"the {state.shard_counts[1]} collected")
        else:
            terminalreporter.write_line(f"--phongpack-shard {state.shard}: {state.shard_counts[0]} of the "
                                        f"{state.shard_counts[1]} tests collected")
    if update:
        what = "refreshed the stored facts of" if update == "facts" else "wrote"
        folders = sorted({_shown(folder) for _, _, folder in state.written})
        fixed = _fixed_folder(config)
        if fixed is not None:
            folders = [_shown(fixed)]
        where = f" in {folders[0]}" if len(folders) == 1 else f" in {len(folders)} folders" if folders else ""
        terminalreporter.write_line(f"--phongpack-update={update}: {what} {len(state.written)} baseline(s){where}")
        for name, test, folder in state.written:
            terminalreporter.write_line(f"  {name}  ({test})" + ("" if len(folders) == 1 else f"  -> {_shown(folder)}"))
    for line in state.duplicates:
        terminalreporter.write_line(f"FAILED: {line}", red=True)
    if unused:
        _write_unused(terminalreporter, state, exitstatus, config.rootpath)
    if state.moved:
        terminalreporter.write_line(f"{len(state.moved)} baseline(s) read from the old default folder "
                                    f"{_shown(Path(config.rootpath) / LEGACY)}:", yellow=True)
        for line in sorted(state.moved):
            terminalreporter.write_line(f"  {line}")
    if report is not None:
        if state.report_page is not None:
            terminalreporter.write_line(f"phongpack report: {state.report_page}")
        else:
            terminalreporter.write_line(f"phongpack report: no baseline was checked; nothing written to {report}")
