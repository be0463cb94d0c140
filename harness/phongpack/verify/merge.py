"""``phongpack report merge OUT DIR...``: the reports of several shards as one report.

Each DIR is a report folder written by :func:`phongpack.verify.report.write_report` (``regress
--report``, ``check CASES.toml --report``, the pytest plugin): its ``report.json`` holds every
case's verdict, its table row (HTML) and the image files the row shows. The merged folder holds
one page with every row (failures first, then by name, as one report orders them), a summary of
each source report (its shard, cases, passed, failed), the images copied, and its own
``report.json`` (each entry keeps the shard it came from), so a merged report can be merged again.

Refused, before anything is written: a DIR that is not a phongpack report, two reports that
hold the same case, reports of different references (baselines and the oracle), an OUT that
exists (without ``overwrite``; with it, OUT must be empty or hold a phongpack report) or that is
one of the DIRs. Everything lands in one write (:func:`phongpack.imageio.write_files`).
"""

from __future__ import annotations

import html
import json
import os
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from ..errors import PhongpackError, opt
from ..imageio import check_output_folder, write_files
from .report import REPORT_FORMAT, REPORT_JSON, REPORT_VERSION, json_document, render_page

DEFAULT_TITLE = "phongpack regression report"


@dataclass
class Source:
    """One report folder that is merged: what its report.json says."""

    folder: Path
    title: str
    reference: str
    shard: str | None  # "2/4", or None for a report of no (or of several) shards
    context: dict
    entries: list[dict]  # report.json's entry records, each with "name", "passed", "row", "files"

    @property
    def passed(self) -> int:
        return sum(bool(e["passed"]) for e in self.entries)

    def groups(self) -> list[tuple[str | None, int, int]]:
        """(shard, cases, passed) per shard among this report's entries (a merged report holds several)."""
        if not self.entries:
            return [(self.shard, 0, 0)]
        out: dict[str | None, list[int]] = {}
        for e in self.entries:
            counts = out.setdefault(e.get("shard", self.shard), [0, 0])
            counts[0] += 1
            counts[1] += bool(e["passed"])
        return [(shard, n, p) for shard, (n, p) in out.items()]


@dataclass
class Merged:
    """What a merge wrote: the page, its sources and counts, and warnings for the user."""

    page: Path
    sources: list[Source]
    cases: int
    passed: int
    warnings: list[str] = field(default_factory=list)

    @property
    def failed(self) -> int:
        return self.cases - self.passed

    def summary_lines(self) -> list[str]:
        """The terminal summary: one line per shard (per source report), then the totals."""
        lines = []
        for src in self.sources:
            for shard, n, p in src.groups():
                lines.append(f"shard {shard or '-'} ({src.folder}): {n} cases, {p} passed, {n - p} failed")
        lines.append(f"merged {len(self.sources)} reports: {self.cases} cases, {self.passed} passed, "
                     f"{self.failed} failed")
        return lines


def _not_a_report(folder: Path, why: str) -> PhongpackError:
    return PhongpackError(f"DIR {folder}: not a phongpack report ({why}); give report folders that regress, "
                          f"check or the pytest plugin wrote")


def _image_path(folder: Path, rel) -> bool:
    """Whether ``rel`` is a plain path below ``img/`` (no '..', not absolute)."""
    if not isinstance(rel, str):
        return False
    parts = PurePosixPath(rel).parts
    return len(parts) >= 2 and parts[0] == "img" and ".." not in parts and not PurePosixPath(rel).is_absolute()


def read_report(folder: Path) -> Source:
    """The Source of one report folder; PhongpackError (one line naming DIR) unless it is one."""
    folder = Path(folder)
    if not folder.is_dir():
        raise _not_a_report(folder, "no such folder" if not os.path.lexists(folder) else "not a folder")
    path = folder / REPORT_JSON
    if not path.is_file():
        why = f"no {REPORT_JSON}" + ("; a report written before reports carried one: write it again"
                                     if (folder / "index.html").is_file() else "")
        raise _not_a_report(folder, why)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise _not_a_report(folder, f"{REPORT_JSON} is not readable JSON: {exc}") from None
    if not isinstance(doc, dict) or doc.get("format") != REPORT_FORMAT:
        raise _not_a_report(folder, f"{REPORT_JSON} is not a phongpack report's")
    version = doc.get("version")
    if not isinstance(version, int) or version != REPORT_VERSION:
        # Rows are HTML of one layout, and approve records of one content: another version's
        # would not read right on this page, nor be checked as this version checks them.
        raise _not_a_report(folder, f"{REPORT_JSON} version {version!r}; this phongpack reads version {REPORT_VERSION}: "
                                    f"write it again with this phongpack")
    entries = doc.get("entries")
    if not isinstance(entries, list):
        raise _not_a_report(folder, f"{REPORT_JSON} has no entries list")
    for i, e in enumerate(entries):
        ok = (isinstance(e, dict) and isinstance(e.get("name"), str) and isinstance(e.get("passed"), bool)
              and isinstance(e.get("row"), str) and isinstance(e.get("files"), list)
              and all(_image_path(folder, f) for f in e["files"]))
        if not ok:
            raise _not_a_report(folder, f"{REPORT_JSON} entries[{i}] is not a case's record")
        for rel in e["files"]:
            if not (folder / rel).is_file():
                raise _not_a_report(folder, f"{rel}, an image of case {e['name']!r}, is missing")
    shard = doc.get("shard")
    context = doc.get("context") if isinstance(doc.get("context"), dict) else {}
    return Source(folder=folder, title=str(doc.get("title") or DEFAULT_TITLE), reference=str(doc.get("reference") or "baseline"),
                  shard=shard if isinstance(shard, str) else None, context=context, entries=entries)


def _check_out(out: Path, dirs: list[Path], overwrite: bool) -> Path:
    """OUT may not exist (without ``overwrite``), nor be one of the DIRs; PhongpackError otherwise."""
    out = check_output_folder(out, "OUT")
    if os.path.lexists(out):
        if not overwrite:
            raise PhongpackError(f"OUT {out}: already exists; pass {opt('overwrite')} to replace the report there, "
                                 f"or choose another OUT")
        for folder in dirs:
            if folder.exists() and os.path.samefile(out, folder):
                raise PhongpackError(f"OUT {out}: is one of the DIRs; write the merged report to another folder")
        if any(out.iterdir()) and not ((out / REPORT_JSON).is_file() or (out / "index.html").is_file()):
            raise PhongpackError(f"OUT {out}: folder holds other files and no earlier phongpack report; "
                                 f"choose another OUT or empty it")
    return out


def _shard_warnings(sources: list[Source]) -> list[str]:
    """Shards missing from a set of I/N reports, shards given twice, or different N: the merged
    report would not be the whole suite once."""
    labels = [shard for src in sources for shard, _, _ in src.groups() if shard]
    parsed = []
    for label in labels:
        i, _, n = label.partition("/")
        if i.isdigit() and n.isdigit():
            parsed.append((int(i), int(n)))
    if not parsed:
        return []
    counts = sorted({n for _, n in parsed})
    if len(counts) > 1:
        return [f"the reports are of shards of different counts ({', '.join(sorted(set(labels)))})"]
    n = counts[0]
    out = []
    twice = sorted({i for i, _ in parsed if [j for j, _ in parsed].count(i) > 1})
    if twice:
        out.append(f"shard(s) {', '.join(f'{i}/{n}' for i in twice)} given twice")
    missing = [i for i in range(1, n + 1) if i not in {j for j, _ in parsed}]
    if missing:
        out.append(f"no report of shard(s) {', '.join(f'{i}/{n}' for i in missing)}: the merged report "
                   f"is not the whole suite")
    return out


def _summary_html(sources: list[Source], cases: int, passed: int) -> str:
    """The per-shard summary table of the merged page."""
    esc = lambda v: html.escape(str(v), quote=True)  # noqa: E731 - a local shorthand
    rows = ['<tr><th>shard</th><th>report</th><th>cases</th><th>passed</th><th>failed</th></tr>']
    for src in sources:
        for shard, n, p in src.groups():
            rows.append(f'<tr data-shard="{esc(shard or "-")}"><td>{esc(shard or "-")}</td><td>{esc(src.folder)}</td>'
                        f'<td class="cases">{n}</td><td class="passed">{p}</td><td class="failed">{n - p}</td></tr>')
    rows.append(f'<tr data-shard="all"><th>all</th><th>{len(sources)} reports</th><th class="cases">{cases}</th>'
                f'<th class="passed">{passed}</th><th class="failed">{cases - passed}</th></tr>')
    return f'<table id="shards">{"".join(rows)}</table>\n'


def merge_reports(out: Path, dirs: list[Path], overwrite: bool = False) -> Merged:
    """Merge the report folders ``dirs`` into the new report folder ``out``; see the module docstring."""
    dirs = [Path(d) for d in dirs]
    if not dirs:
        raise PhongpackError("DIR: expected at least one report folder")
    sources = [read_report(d) for d in dirs]
    out = _check_out(Path(out), dirs, overwrite)
    first = sources[0]
    owner: dict[str, Path] = {}
    files: dict[str, bytes] = {}
    records: list[dict] = []
    for src in sources:
        if src.reference != first.reference:
            raise PhongpackError(f"DIR {src.folder}: a report against the {src.reference}, {first.folder} one against "
                                 f"the {first.reference}; merge the reports of one command")
        for e in src.entries:
            name = e["name"]
            if name in owner:
                raise PhongpackError(f"DIR {src.folder}: case {name!r} is also in {owner[name]}; a case may be in one "
                                     f"report only (give each shard's report once)")
            owner[name] = src.folder
            candidates = list((e.get("approve") or {}).get("files", {}).values())  # what approve writes
            for rel in [*e["files"], *candidates]:
                if not _image_path(src.folder, rel):
                    raise _not_a_report(src.folder, f"case {name!r}: {rel} is not a file of the report")
                if rel in files:
                    raise PhongpackError(f"DIR {src.folder}: {rel} is also an image of another report's case")
                try:
                    files[rel] = (src.folder / rel).read_bytes()
                except OSError as exc:
                    raise _not_a_report(src.folder, f"cannot read {rel}: {exc.strerror or exc}") from None
            records.append({**e, "shard": e.get("shard", src.shard)})
    records.sort(key=lambda r: (bool(r["passed"]), r["name"]))
    passed = sum(bool(r["passed"]) for r in records)
    titles = {src.title for src in sources}
    title = titles.pop() if len(titles) == 1 else DEFAULT_TITLE
    # The context lines every source that has them agrees on (an empty shard's report has no
    # GL renderer line), after what was merged.
    context: dict = {"merged": f"{len(sources)} reports: {', '.join(str(s.folder) for s in sources)}"}
    for key in dict.fromkeys(k for src in sources for k in src.context):
        values = {str(src.context[key]) for src in sources if key in src.context}
        if key != "shard" and len(values) == 1:
            context[key] = values.pop()
    summary = _summary_html(sources, len(records), passed)
    page = render_page([r["row"] for r in records], passed, len(records) - passed, title, context,
                       first.reference, extra=summary)
    files["index.html"] = page.encode()
    shards = [{"report": str(src.folder), "shard": shard, "cases": n, "passed": p, "failed": n - p}
              for src in sources for shard, n, p in src.groups()]
    files[REPORT_JSON] = json_document(records, title, context, first.reference, None, extra={"sources": shards})
    write_files(out, files)
    return Merged(page=out / "index.html", sources=sources, cases=len(records), passed=passed,
                  warnings=_shard_warnings(sources))
