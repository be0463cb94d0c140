"""``phongpack report approve``: the candidates of a regress report written as the new baselines.

A ``regress --report`` keeps, for every case that failed or had no baseline, the two files an
``--update`` would have written (the float image and its preview, with the run's facts), their
hashes, the folder they go to and the hash of the ``.npz`` the folder held at the time. Approving
writes those files into that folder, all at once (``imageio.write_files``), so the CI run's
images become the baselines with nothing rendered again, and nothing else moves. It refuses,
before writing anything, a candidate whose bytes do not match its hash, and a case whose baseline
has changed since the run (someone approved or updated first): the report no longer knows what
it would replace. A merged report (``report merge``) carries every shard's candidates.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

from ..errors import PhongpackError, opt
from ..imageio import write_files
from .baselines import NAME_RE, file_hash
from .merge import read_report


@dataclass(frozen=True)
class Approval:
    """One case approved: its name, the folder written and the files."""

    name: str
    folder: Path
    files: tuple[str, ...]


def _case_names(cases: Path) -> set[str] | None:
    """The case names of the cases file ``cases``, or None when it cannot be read here."""
    import tomllib

    try:
        data = tomllib.loads(cases.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return None
    listed = data.get("cases", [])
    return {c.get("name") for c in listed if isinstance(c, dict)} if isinstance(listed, list) else None


def _plan(report: Path, entry: dict, folder: Path | None) -> tuple[Path, dict[str, bytes]]:
    """(the baseline folder, file name -> bytes) for one entry's candidate, after its checks."""
    name, record = entry["name"], entry["approve"]
    where = f"{report}: case {name!r}"
    cases = record.get("cases")
    if isinstance(cases, str) and cases:
        # The run's cases file, as the run named it: here it must be that file (the baselines
        # folder the run recorded is as relative as it was), and hold the case.
        names = _case_names(Path(cases))
        if names is None and folder is None:
            raise PhongpackError(f"{where}: the run's cases file {cases} is not here; approve from the folder regress "
                                 f"ran in (a checkout of the same branch), or give {opt('baselines')} DIR")
        if names is not None and name not in names:
            raise PhongpackError(f"{where}: not a case of {cases} here, so the report is of another cases file; approve "
                                 f"from the folder regress ran in (a checkout of the same branch)")
    files, hashes = record.get("files"), record.get("sha256")
    if not isinstance(files, dict) or not isinstance(hashes, dict) or set(files) != {f"{name}.npz", f"{name}.png"}:
        raise PhongpackError(f"{where}: its candidate record is not one regress writes")
    sources = record.get("sources")
    if isinstance(sources, dict):
        # The files the image was made from must be the ones here: a report of other sources (an
        # old CI artifact, another branch) would store images these files no longer draw.
        for rel, digest in sources.items():
            path = Path(str(rel))
            now = file_hash(path) if path.is_file() else None
            if now != digest:
                what = "is not here" if now is None else "differs from the run's"
                raise PhongpackError(f"{where}: {rel} {what}, so the report's images are not what the files here "
                                     f"draw; approve in a checkout of what the run drew, or run regress again")
    target = folder if folder is not None else Path(str(record.get("baselines", "")))
    out = {}
    for base_name, rel in files.items():
        path = report / rel
        if not isinstance(rel, str) or not rel.startswith("img/") or ".." in Path(rel).parts or not path.is_file():
            raise PhongpackError(f"{where}: its candidate {rel} is not a file of the report")
        data = path.read_bytes()
        if hashlib.sha256(data).hexdigest() != hashes.get(base_name):
            raise PhongpackError(f"{where}: {rel} does not match the hash the run recorded (changed since?); "
                                 "nothing approved")
        out[base_name] = data
    now = file_hash(target / f"{name}.npz")
    if now != record.get("was"):
        said = "had none" if record.get("was") is None else "held another"
        raise PhongpackError(f"{where}: {target / f'{name}.npz'} has changed since the run (the run {said}; someone "
                             f"approved or updated first); run regress again, or approve from its new report")
    return target, out


def approve(report: Path, names: list[str] | None = None, baselines: Path | None = None) -> list[Approval]:
    """Write the candidates of ``report`` (every failed or missing case's, or only ``names``)
    into their baseline folders (``baselines`` instead of the recorded one); the cases approved.
    PhongpackError, with nothing written, for an unknown or passing name, a candidate that does
    not match its hash, or a baseline changed since the run."""
    source = read_report(Path(report))
    if source.reference != "baseline":
        raise PhongpackError(f"{report}: a check report (its cases against the {source.reference}), which keeps no "
                             f"candidates; approve takes the report of a regress run")
    by_name = {e["name"]: e for e in source.entries}
    no_candidate = ("failed but keeps no candidate: the report is not a regress run's (the pytest plugin's keep "
                    "none: its own update mode writes baselines)")
    if names:
        for name in names:
            if not NAME_RE.match(name) or name not in by_name:
                held = ", ".join(sorted(by_name)) or "no case"
                raise PhongpackError(f"CASE {name}: not a case of {report} (it holds {held})")
            if "approve" not in by_name[name]:
                raise PhongpackError(f"CASE {name}: passed in {report}; nothing to approve" if by_name[name].get("passed")
                                     else f"CASE {name}: {no_candidate}")
        chosen = [by_name[n] for n in dict.fromkeys(names)]
    else:
        chosen = [e for e in source.entries if "approve" in e]
        failed = [e["name"] for e in source.entries if not e.get("passed") and "approve" not in e]
        if failed:
            raise PhongpackError(f"{report}: case {failed[0]!r} {no_candidate}")
        if not source.entries:
            raise PhongpackError(f"{report}: holds no case (an empty shard's report?); nothing to approve")
        if not chosen:
            raise PhongpackError(f"{report}: every case passed; nothing to approve")
    plans = [(e["name"], *_plan(source.folder, e, baselines)) for e in chosen]  # every check before any write
    by_folder: dict[Path, dict[str, bytes]] = {}
    for _, folder, files in plans:
        by_folder.setdefault(folder, {}).update(files)
    for folder, files in by_folder.items():
        # A folder of the user's word must hang off one that exists; the run's own (its cases
        # file here, checked above) is made as an update would make it, per renderer key too.
        if baselines is not None and not folder.parent.is_dir() and not folder.is_dir():
            raise PhongpackError(f"{opt('baselines')} {folder}: its parent folder does not exist")
    for folder, files in by_folder.items():  # each folder's files land together
        write_files(folder, files)
    return [Approval(name=n, folder=f, files=tuple(sorted(files))) for n, f, files in plans]
