"""The HTML regression report: one row per case, failures first, images beside each other.

The report is a self-contained folder (``index.html`` and ``img/``) that opens from disk: for
each case the baseline, the new image and the diff heatmap, side by side; hovering over or
clicking the baseline swaps in the new image to blink between them.
"""

from __future__ import annotations

import html
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..imageio import encode, write_files
from .metrics import diff_heatmap, png_bytes


@dataclass
class Entry:
    """One case as the report shows it."""

    name: str
    passed: bool
    reasons: list[str] = field(default_factory=list)
    metrics: dict = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    baseline: np.ndarray | None = None  # (H, W, 4) float
    image: np.ndarray | None = None  # (H, W, 4) float


def entry_files(entry: Entry, tol: float) -> dict[str, bytes]:
    """The image files of one entry: img/<name>.{baseline,new,diff}.png."""
    files: dict[str, bytes] = {}
    if entry.image is not None:
        files[f"img/{entry.name}.new.png"] = encode(entry.image, ".png")
    if entry.baseline is not None:
        files[f"img/{entry.name}.baseline.png"] = encode(entry.baseline, ".png")
        if entry.image is not None and entry.image.shape == entry.baseline.shape:
            files[f"img/{entry.name}.diff.png"] = png_bytes(diff_heatmap(entry.image, entry.baseline, tol))
    return files


_STYLE = """body{font-family:sans-serif;background:#18181c;color:#ddd;margin:1.5em}
table{border-collapse:collapse}td,th{border:1px solid #444;padding:4px 8px;vertical-align:top}
tr.fail td.status{color:#ff6b6b;font-weight:bold}tr.pass td.status{color:#6bdc8b}
.swap{position:relative;display:inline-block;cursor:pointer}.swap img.new{display:none}
.swap:hover img.new,.swap.flipped img.new{display:inline}.swap:hover img.old,.swap.flipped img.old{display:none}
.none{display:inline-block;padding:2em;border:1px dashed #666;color:#999}small{color:#aaa}"""


def _img(path: str | None, alt: str, cls: str = "") -> str:
    """An <img> tag, or a placeholder when there is no image."""
    if path is None:
        return f'<span class="none">no {html.escape(alt)}</span>'
    return f'<img class="{cls}" src="{html.escape(path)}" alt="{html.escape(alt)}">'


def render_html(entries: list[Entry], title: str, context: dict) -> str:
    """The page (failures first, then by name)."""
    ordered = sorted(entries, key=lambda e: (e.passed, e.name))
    passed = sum(e.passed for e in entries)
    failed = len(entries) - passed
    rows = []
    for e in ordered:
        new = f"img/{e.name}.new.png" if e.image is not None else None
        old = f"img/{e.name}.baseline.png" if e.baseline is not None else None
        diff = f"img/{e.name}.diff.png" if old and new and e.image.shape == e.baseline.shape else None
        swap = (f'<div class="swap" title="hover or click: new image" onclick="this.classList.toggle(\'flipped\')">'
                f'{_img(old, "baseline", "old")}{_img(new, "new image", "new")}</div>') if old and new else _img(old, "baseline")
        metrics = "<br>".join(f"{html.escape(k)}: {v:.3g}" if isinstance(v, float) else f"{html.escape(k)}: {v}"
                              for k, v in e.metrics.items())
        detail = "<br>".join(html.escape(r) for r in e.reasons + e.notes)
        rows.append(f'<tr class="{"pass" if e.passed else "fail"}" data-case="{html.escape(e.name)}">'
                    f'<td>{html.escape(e.name)}</td><td class="status">{"pass" if e.passed else "FAIL"}</td>'
                    f"<td>{swap}</td><td>{_img(new, 'new image')}</td><td>{_img(diff, 'diff')}</td>"
                    f"<td><small>{metrics}</small></td><td><small>{detail}</small></td></tr>")
    ctx = "".join(f"<li>{html.escape(str(k))}: {html.escape(str(v))}</li>" for k, v in context.items())
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title><style>{_STYLE}</style></head>
<body><h1>{html.escape(title)}</h1>
<p id="summary"><span id="passed">{passed}</span> passed, <span id="failed">{failed}</span> failed</p>
<ul>{ctx}</ul>
<table><tr><th>case</th><th>result</th><th>baseline (hover: new)</th><th>new</th><th>diff</th><th>metrics</th><th>why</th></tr>
{chr(10).join(rows)}
</table>
<script>document.body.dataset.cases = {json.dumps(len(entries))};</script>
</body></html>
"""


def write_report(folder: Path, entries: list[Entry], title: str = "phongpack regression report",
                 context: dict | None = None, tol: float = 1e-3) -> Path:
    """Write ``folder/index.html`` and its images (all or nothing, see ``imageio.write_files``); returns the page."""
    files: dict[str, bytes] = {}
    for e in entries:
        files.update(entry_files(e, tol))
    files["index.html"] = render_html(entries, title, context or {}).encode()
    write_files(folder, files)
    return folder / "index.html"
