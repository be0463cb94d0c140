"""``phongpack check CASES.toml``: every case of a cases file against the oracle, in one process.

The cases are those ``regress`` reads (:mod:`phongpack.verify.cases`); no baselines are needed:
each case's GPU image is compared with the float64 oracle of the equation its program
implements (``shading``), through :func:`phongpack.verify.check.check_variant` and its gates.
The rows, the exit status and the HTML report are those of ``regress``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Iterator

from ..errors import PhongpackError, in_context
from ..gl.drawing import encodes_srgb, facts as drawing_facts
from ..gl.notes import drawing_notes
from ..model.frame import load_warnings
from ..model.variants import VARIANTS
from .baselines import Outcome
from .cases import Case, resolve_case
from .check import verdict_words, CheckGates, SLACK_PIXELS, VariantResult, check_memory, check_variant  # noqa: F401 (CheckGates re-exported)
from .report import Entry, percent


@dataclass
class CaseResult:
    """One case checked: its result and the row, outcome and report entry regress would show."""

    case: Case
    result: VariantResult
    lights: int
    facts: dict
    gates: dict
    size: tuple[int, int] = (0, 0)  # (W, H) drawn

    def without_images(self) -> "CaseResult":
        """The same result with the images dropped (its entry then shows none)."""
        return replace(self, result=self.result.without_images())

    def outcome(self) -> Outcome:
        """The verdict in regress's terms (the same rows and report)."""
        r = self.result
        m = r.metrics
        # How it passed or failed, in words whose numbers are the gated ones (after the
        # allowances; the max_abs column is the plain largest error): check's verdict_words.
        g = self.gates
        words = verdict_words(r, CheckGates(tol=g.get("threshold", m.tol), max_over=g.get("max_over_fraction", 1e-3),
                                            max_coverage_mismatch=g.get("max_coverage_mismatch_fraction", 1e-3)))
        reasons = [words]  # a clean pass too: its words name the gates it passed
        metrics = {"max_abs": m.max_abs, "mean_abs": m.mean_abs, "rmse": m.rmse,
                   "psnr": 999.0 if m.psnr == float("inf") else m.psnr, "over_fraction": m.over_tol_fraction,
                   "coverage_mismatch": m.coverage_mismatch, "excused": m.excused,
                   "gated_max_abs": r.gated_max_abs, "over_max_abs_pixels": r.over_max_abs_pixels}
        return Outcome(passed=r.passed, reasons=reasons,
                       metrics=metrics)

    def entry(self) -> Entry:
        """The report's row: the oracle stands where regress shows the baseline."""
        o = self.outcome()
        gpu = self.result.gpu
        return Entry(name=self.case.name, passed=o.passed, reasons=o.reasons, metrics=o.metrics,
                     notes=list(self.facts.get("notes", [])), baseline=self.result.oracle, image=gpu,
                     error=self.result.gated,
                     encoded=self.result.drawing is not None and encodes_srgb(self.case.program, self.result.drawing),
                     model=self.case.model.name, program=self.case.program.label, lights=self.lights,
                     size=self.size,
                     tolerances={**self.gates, "max_abs": self.result.max_abs_gate}, threshold=self.result.metrics.tol)


def check_case(renderer, case: Case, visibility: str, gates: CheckGates, images: bool = True) -> CaseResult:
    """Render one case on the GPU and with the oracle, and compare them (``images``: keep the
    GPU and oracle images in the result, what its report entry shows)."""
    if case.shading is None:
        raise PhongpackError(f"case {case.name!r}.shading: required for check with vertex/fragment files: "
                             f"the equation they implement ({', '.join(VARIANTS)})")
    loaded, frame = resolve_case(renderer, case)
    check_memory(frame.width, frame.height, images, f"case {case.name!r}.size")
    try:
        result = check_variant(renderer, loaded, frame, case.shading, case.specular, visibility, gates,
                               spec=case.program, images=images)
    except PhongpackError as exc:
        raise in_context(exc, f"case {case.name!r}: ") from None
    facts = {**drawing_facts(result.drawing), "notes": drawing_notes(result.drawing),
             "warnings": load_warnings(loaded, frame)}
    return CaseResult(case=case, result=result, lights=len(frame.lights), facts=facts, gates=gates.as_dict(),
                      size=(frame.width, frame.height))


def iter_check_cases(renderer, cases: list[Case], visibility: str, gates: CheckGates,
                     images: bool = True) -> Iterator[CaseResult]:
    """Every case, in order, on one renderer, each result yielded before the next case is drawn
    (a caller that writes its report entry and drops its images holds one case's arrays)."""
    for case in cases:
        yield check_case(renderer, case, visibility, gates, images)



def is_cases_file(path: Path) -> bool:
    """Whether ``check``'s argument is a cases file (TOML) rather than a mesh."""
    return Path(path).suffix.lower() == ".toml"
