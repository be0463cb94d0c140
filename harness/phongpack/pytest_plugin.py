"""pytest plugin (entry point ``pytest11``): baseline checks of rendered images in your tests.

Fixtures
--------
phongpack_renderer
    A session-wide :class:`~phongpack.Renderer` (one GL context per pytest-xdist worker),
    loading shaders from PHONGPACK_GLSL_DIR when it is set.
phongpack_baseline
    ``phongpack_baseline.check(name, image, **tolerances)`` compares ``image`` ((H, W, 4)
    float) with the stored baseline ``name`` and fails the test with the metrics and the path
    of a diff picture. Tolerances are those of :class:`phongpack.verify.baselines.Tolerances`.

Options: ``--phongpack-baselines DIR`` (default ``<rootdir>/baselines``), ``--phongpack-update``
(write the baselines of the checks that fail or have none), ``--phongpack-report DIR`` (one
HTML report, merged across xdist workers).
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import asdict, fields
from pathlib import Path

import numpy as np
import pytest

from .verify import baselines as bl
from .verify.metrics import diff_heatmap, png_bytes
from .verify.report import Entry, write_report

PARTS = ".parts"  # where xdist workers leave their entries for the controller to merge


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("phongpack", "phongpack shader baselines")
    group.addoption("--phongpack-baselines", metavar="DIR", default=None,
                    help="baseline folder (default: <rootdir>/baselines)")
    group.addoption("--phongpack-update", action="store_true", default=False,
                    help="write baselines for checks that fail or have none")
    group.addoption("--phongpack-report", metavar="DIR", default=None, help="write an HTML report here")


def _folder(config: pytest.Config) -> Path:
    value = config.getoption("--phongpack-baselines")
    return Path(value) if value else Path(config.rootpath) / "baselines"


def _report(config: pytest.Config) -> Path | None:
    value = config.getoption("--phongpack-report")
    return Path(value) if value else None


def _worker_id(config: pytest.Config) -> str | None:
    """The xdist worker id ('gw0', ...), or None in the controller / without xdist."""
    workerinput = getattr(config, "workerinput", None)
    return workerinput["workerid"] if workerinput else None


def pytest_configure(config: pytest.Config) -> None:
    config._phongpack_entries = []  # Entry objects recorded in this process
    if _worker_id(config) is None and _report(config) is not None:
        shutil.rmtree(_report(config) / PARTS, ignore_errors=True)
    if config.getoption("--phongpack-update") and _worker_id(config) is None:
        try:
            bl.check_writable(_folder(config))
        except bl.PhongpackError as exc:
            raise pytest.UsageError(str(exc)) from None


@pytest.fixture(scope="session")
def phongpack_renderer():
    """One Renderer for the session (per xdist worker); honours PHONGPACK_GLSL_DIR."""
    from .gl.renderer import Renderer

    renderer = Renderer()
    yield renderer
    renderer.release()


class BaselineChecker:
    """What the ``phongpack_baseline`` fixture returns."""

    def __init__(self, config: pytest.Config, scratch: Path) -> None:
        self.config = config
        self.folder = _folder(config)
        self.update = config.getoption("--phongpack-update")
        self.scratch = scratch

    def check(self, name: str, image: np.ndarray, **tolerances) -> bl.Outcome:
        """Compare ``image`` with baseline ``name``; fail the test unless every gate holds."""
        if not bl.NAME_RE.match(name):
            raise ValueError(f"baseline name {name!r}: use letters, digits, '.', '_' or '-'")
        tol = bl.Tolerances().with_overrides(tolerances, f"check({name!r})")
        image = np.asarray(image, dtype=np.float32)
        try:
            stored = bl.load(self.folder, name)
        except bl.BaselineError as exc:
            if not self.update:
                pytest.fail(str(exc), pytrace=False)
            stored = None
        if stored is None:
            outcome = bl.Outcome(passed=False, missing=True, reasons=[
                f"no baseline at {bl.paths(self.folder, name)[0]}; run pytest with --phongpack-update to create it"])
        else:
            outcome = bl.evaluate(image, stored[0], tol)
        self.config._phongpack_entries.append(Entry(name=name, passed=outcome.passed, reasons=outcome.reasons,
                                                    metrics=outcome.metrics,
                                                    baseline=None if stored is None else stored[0], image=image,
                                                    size=(image.shape[1], image.shape[0]), tolerances=asdict(tol),
                                                    threshold=tol.threshold))
        if outcome.passed:
            return outcome
        if self.update:
            from . import __version__

            self.folder.mkdir(parents=True, exist_ok=True)
            bl.save(self.folder, name, image, {"phongpack": __version__, "tolerances": tol.__dict__,
                                               "source": "pytest --phongpack-update"})
            return outcome
        detail = "; ".join(outcome.reasons)
        if stored is not None and stored[0].shape == image.shape:
            picture = self.scratch / f"{name}.diff.png"
            picture.write_bytes(png_bytes(diff_heatmap(image, stored[0], tol.threshold)))
            detail += f"; metrics {json.dumps({k: round(v, 6) for k, v in outcome.metrics.items()})}; diff picture: {picture}"
        pytest.fail(f"phongpack baseline {name!r}: {detail}", pytrace=False)


@pytest.fixture
def phongpack_baseline(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> BaselineChecker:
    """Compare rendered images with stored baselines: ``phongpack_baseline.check(name, image)``."""
    return BaselineChecker(request.config, tmp_path_factory.mktemp("phongpack-diffs", numbered=True))


def _save_parts(folder: Path, worker: str, entries: list[Entry]) -> None:
    """A worker's entries as one .npz each, for the controller to merge."""
    folder.mkdir(parents=True, exist_ok=True)
    for i, e in enumerate(entries):
        arrays = {k: v for k, v in (("image", e.image), ("baseline", e.baseline)) if v is not None}
        meta = {f.name: getattr(e, f.name) for f in fields(Entry) if f.name not in ("image", "baseline")}
        np.savez_compressed(folder / f"{worker}-{i}.npz", meta=np.array(json.dumps(meta)), **arrays)


def _load_parts(folder: Path) -> list[Entry]:
    entries = []
    for path in sorted(folder.glob("*.npz")):
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            entries.append(Entry(**meta, image=data["image"] if "image" in data else None,
                                 baseline=data["baseline"] if "baseline" in data else None))
    return entries


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    config = session.config
    report = _report(config)
    if report is None:
        return
    entries = config._phongpack_entries
    worker = _worker_id(config)
    if worker is not None:
        _save_parts(report / PARTS, worker, entries)
        return
    entries = entries + _load_parts(report / PARTS)
    shutil.rmtree(report / PARTS, ignore_errors=True)
    if entries:
        context = {"baselines": _folder(config), "workers": os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1")}
        write_report(report, entries, title="phongpack regression report", context=context)
