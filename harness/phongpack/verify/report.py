"""The HTML regression report: one row per case, failures first, images beside each other.

The report is a self-contained folder (``index.html`` and ``img/``) that opens from disk, with
no network and no server. For each case: the baseline, the new image and the diff heatmap, each
scaled up by a whole factor without smoothing (at least :data:`MIN_LONG_SIDE` px on the long
side) so single pixels can be seen; a ring over the worst pixel (largest |difference| among the
pixels both images cover) on all three, and an amplified difference (|new - baseline| per channel
times :data:`AMPLIFY`); hovering over or clicking the baseline swaps in the new image. A case's
pictures, metrics and reasons wrap onto as many lines as the window needs: the page fits 1280 px
(a picture wider than the window scrolls in its own box). Two page-wide toggles: the pixels over the case's threshold painted over the pictures,
and an sRGB-encoded preview of the images (metrics are always of the linear values). Shares
are percentages everywhere on the page (and in ``regress``'s table, through :func:`percent`).

Files per case in ``img/``: ``<name>.{baseline,new}.png`` (linear, clamped, 8-bit),
``<name>.{baseline,new}.srgb.png`` (sRGB-encoded), ``<name>.diff.png`` (the heatmap, one
pixel per image pixel, on the fixed scale of :data:`~phongpack.verify.metrics.DIFF_LOW`..
:data:`~phongpack.verify.metrics.DIFF_TOP`), ``<name>.amplified.png`` and, when some pixel is over the threshold, ``<name>.over.png`` (those
pixels opaque :data:`OVER_RGB`, the rest transparent).

``report.json`` (:data:`REPORT_JSON`) is the machine-readable twin of the page: the title, the
context, the shard the report is of (``"2/4"``, or null), and per case its verdict, reasons,
metrics, facts, the image files it shows and its table row as HTML, so that reports of several
shards can be merged into one page (:mod:`phongpack.verify.merge`) without the float images.
"""

from __future__ import annotations

import html
import hashlib
import json
import shlex
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..imageio import encode
from .baselines import Tolerances, gates_text, judged
from .metrics import DIFF_LOW, DIFF_TOP, RAMP_STOPS, heatmap_rgb, over_mask, png_bytes, worst_in, worst_pixel

MIN_LONG_SIDE = 384  # px: the least long side a picture is shown at
AMPLIFY = 100  # the amplified difference: |new - baseline| per channel times this, clamped to 1
OVER_RGB = (0, 255, 255)  # the over-threshold overlay: cyan is on neither the heatmap ramp nor its marks
REPORT_JSON = "report.json"  # the machine-readable twin of index.html
REPORT_FORMAT = "phongpack report"  # report.json's "format": what marks a folder as a phongpack report
REPORT_VERSION = 2  # 2: rows as wrapping boxes, the amplified difference, approve records of the run's sources


@dataclass
class Entry:
    """One case as the report shows it. Every field but ``name`` and ``passed`` is optional."""

    name: str
    passed: bool
    reasons: list[str] = field(default_factory=list)
    metrics: dict = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    baseline: np.ndarray | None = None  # (H, W, 4) float
    image: np.ndarray | None = None  # (H, W, 4) float
    model: str = ""  # the model's file name
    program: str = ""  # a variant name ("phong") or the program's files ("lit.vert + lit.frag")
    lights: int | None = None  # point lights in the scene
    size: tuple[int, int] | None = None  # (W, H) rendered
    tolerances: dict = field(default_factory=dict)  # the gates applied (Tolerances fields)
    threshold: float | None = None  # a pixel is "over" above this; None: tolerances' or the report's
    # A failed or missing case's candidate baseline (regress): the files its baseline folder would
    # get (name -> bytes, kept in the report under img/) and where they go; None: nothing to approve.
    candidate: dict[str, bytes] | None = None
    approve: dict | None = None  # {"baselines": folder, "was": sha256 of the .npz at run time or None}
    # (H, W) the error the gates judge, shown instead of |image - baseline| (check's, after its
    # allowances; inf where coverage differs); None: the plain difference.
    error: np.ndarray | None = None
    encoded: bool = False  # the images are sRGB-encoded already (the program's output stage): no preview encodes them again


def percent(share: float) -> str:
    """A share in [0, 1] as a percentage, 3 significant digits: 0.338 -> '33.8%'."""
    return f"{100 * share:.3g}%"


def display_scale(height: int, width: int) -> int:
    """The whole factor a (height, width) picture is scaled up by: its long side >= MIN_LONG_SIDE."""
    return max(1, math.ceil(MIN_LONG_SIDE / max(height, width, 1)))


def threshold_of(entry: Entry, default: float) -> float:
    """The over-threshold of ``entry``: its own, else its tolerances', else ``default``."""
    if entry.threshold is not None:
        return float(entry.threshold)
    return float(entry.tolerances.get("threshold", default))


def _comparable(entry: Entry) -> bool:
    return entry.image is not None and entry.baseline is not None and entry.image.shape == entry.baseline.shape


def _over_png(mask: np.ndarray) -> bytes:
    """(H, W) bool -> RGBA PNG: masked pixels opaque OVER_RGB, the rest transparent."""
    from PIL import Image

    rgba = np.zeros(mask.shape + (4,), dtype=np.uint8)
    rgba[mask] = (*OVER_RGB, 255)
    return png_bytes(Image.fromarray(rgba, mode="RGBA"))


def _worst(entry: Entry) -> tuple[int, int, float] | None:
    """The ringed pixel: the largest error the entry shows (its ``error`` map's, if it has one)."""
    if entry.error is None:
        return worst_pixel(entry.image, entry.baseline)
    return worst_in(np.where(np.isfinite(entry.error), entry.error, 0.0))


def amplified_rgb(image: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8: |image - reference| per channel times :data:`AMPLIFY`, clamped (a colour
    shift keeps its hue: a red channel off shows red); magenta where coverage differs, grey where
    neither image covers, as on the heatmap."""
    a_cov, b_cov = image[..., 3] > 0.5, reference[..., 3] > 0.5
    diff = np.abs(image[..., :3].astype(np.float64) - reference[..., :3].astype(np.float64))
    diff = np.nan_to_num(diff, nan=1.0, posinf=1.0)
    rgb = np.round(np.clip(diff * AMPLIFY, 0, 1) * 255).astype(np.uint8)
    rgb[a_cov ^ b_cov] = (255, 0, 255)
    rgb[~a_cov & ~b_cov] = (48, 48, 48)
    return rgb


def entry_files(entry: Entry, tol: float) -> dict[str, bytes]:
    """The image files of one entry (relative path -> bytes); ``tol``: the threshold when the
    entry has none of its own."""
    from PIL import Image

    files: dict[str, bytes] = {}
    for kind, array in (("new", entry.image), ("baseline", entry.baseline)):
        if array is not None:
            files[f"img/{entry.name}.{kind}.png"] = encode(array, ".png")
            if not entry.encoded:  # an encoded image is its own sRGB preview
                files[f"img/{entry.name}.{kind}.srgb.png"] = encode(array, ".png", srgb=True)
    if _comparable(entry):
        thr = threshold_of(entry, tol)
        files[f"img/{entry.name}.diff.png"] = png_bytes(Image.fromarray(
            heatmap_rgb(entry.image, entry.baseline, error=entry.error)))
        files[f"img/{entry.name}.amplified.png"] = png_bytes(Image.fromarray(amplified_rgb(entry.image, entry.baseline)))
        mask = over_mask(entry.image, entry.baseline, thr, entry.error)
        if mask.any():
            files[f"img/{entry.name}.over.png"] = _over_png(mask)
    return files


# Each case is a table row laid out as a wrapping box: its name, verdict and reasons (with the
# approve command) on the first line, then the pictures and the metrics, flowing onto as many
# lines as the window needs, so the page fits 1280 px; a picture cell scrolls on its own when the
# picture alone is wider than the window.
_STYLE = """body{font-family:sans-serif;background:#18181c;color:#ddd;margin:1em}
table.cases,table.cases>tbody{display:block}table.cases>tbody>tr.head{display:none}
table.cases>tbody>tr[data-case]{display:flex;flex-wrap:wrap;align-items:flex-start;gap:10px 14px;
border:1px solid #444;margin:0 0 12px;padding:8px}
table.cases>tbody>tr[data-case]>td{display:block;padding:0;max-width:100%;box-sizing:border-box}
td.name{flex:0 0 16em;order:0;overflow-wrap:anywhere}td.status{flex:0 0 3.5em;font-size:1.2em;order:1}
td.why{flex:1 1 calc(100% - 24em);min-width:16em;overflow-wrap:anywhere;order:2}
td.picture{overflow-x:auto;order:3}td.metrics{flex:0 1 auto;order:4}
.cap{display:block;font-size:12px;color:#aaa;margin-bottom:3px;line-height:1.3}.ref::before{content:var(--ref)}
tr.fail td.status{color:#ff6b6b;font-weight:bold}tr.pass td.status{color:#6bdc8b}
#toggles label{margin-right:1.5em;cursor:pointer}
.pic{position:relative;display:inline-block;line-height:0}
.pic img{display:block;image-rendering:pixelated;image-rendering:crisp-edges;max-width:none}
.pic img.main{background:#303030}small.note{display:block}
body:not(.show-passing) tr.pass td.picture{display:none}
.pic img.over{position:absolute;left:0;top:0;display:none;pointer-events:none}
body.show-over .pic img.over{display:block}
.swap{cursor:pointer}.swap>img.new{display:none}
.swap:hover>img.new,.swap.flipped>img.new{display:block}.swap:hover>img.old,.swap.flipped>img.old{display:none}
.marker{position:absolute;transform:translate(-50%,-50%);border:2px solid #3f3;border-radius:50%;
box-shadow:0 0 0 1px #000,inset 0 0 0 1px #000;pointer-events:none;box-sizing:border-box}
.legend{position:relative;height:10px;margin-top:4px}
.legend .tick{position:absolute;top:-3px;width:2px;height:16px;background:#0f0}
.legend-labels{display:flex;justify-content:space-between;font-size:11px;color:#aaa;margin-top:3px}
.none{display:inline-block;padding:2em;border:1px dashed #666;color:#999}small{color:#aaa}
code{overflow-wrap:anywhere}
table.m{border-collapse:collapse}table.m td,table.m th{border:none;padding:1px 6px;font-size:12px;text-align:left}
table.m td.v{text-align:right;font-family:monospace}table.m tr.bad td{color:#ff6b6b}"""


# The toggles act on the whole page; their state is re-applied on load (browsers keep a
# checkbox's state across reloads).
_SCRIPT = """(function(){
var srgb=document.getElementById('toggle-srgb'),over=document.getElementById('toggle-over'),
passing=document.getElementById('toggle-passing');
function applyPassing(){document.body.classList.toggle('show-passing',passing.checked);}
passing.addEventListener('change',applyPassing);applyPassing();
function applySrgb(){var on=srgb.checked;document.body.classList.toggle('srgb',on);
document.querySelectorAll('img[data-srgb]').forEach(function(im){im.src=on?im.dataset.srgb:im.dataset.linear;});}
function applyOver(){document.body.classList.toggle('show-over',over.checked);}
srgb.addEventListener('change',applySrgb);over.addEventListener('change',applyOver);applySrgb();applyOver();
})();"""


def _esc(value) -> str:
    return html.escape(str(value), quote=True)


def _num(value) -> str:
    return f"{value:.3g}" if isinstance(value, float) else str(value)


def _picture(entry: Entry, kind: str, array: np.ndarray | None, cls: str = "") -> str:
    """One <img> of the linear picture, carrying both sources for the sRGB toggle."""
    h, w = array.shape[:2]
    k = display_scale(h, w)
    linear = f"img/{entry.name}.{kind}.png"
    srgb = linear if entry.encoded else f"img/{entry.name}.{kind}.srgb.png"
    return (f'<img class="main {cls}" src="{_esc(linear)}" data-linear="{_esc(linear)}" data-srgb="{_esc(srgb)}" '
            f'width="{w * k}" height="{h * k}" alt="{_esc(kind)}">')


def _marks(entry: Entry, worst: tuple[int, int, float] | None, has_over: bool, k: int) -> str:
    """The overlay image and the worst-pixel ring laid over one picture (pixel centre = (x + 0.5) k)."""
    h, w = entry.image.shape[:2]
    out = ""
    if has_over:
        out += f'<img class="over" src="img/{_esc(entry.name)}.over.png" width="{w * k}" height="{h * k}" alt="over threshold">'
    if worst is not None:
        x, y, err = worst
        d = max(3 * k, 14)
        out += (f'<span class="marker" data-x="{x}" data-y="{y}" data-err="{err:.6g}" title="worst pixel ({x}, {y}): {err:.3g}" '
                f'style="left:{(x + 0.5) * k}px;top:{(y + 0.5) * k}px;width:{d}px;height:{d}px"></span>')
    return out


def _legend(entry: Entry, low: float, top: float, thr: float, width: int) -> str:
    """The heatmap's colour bar in CSS: the ramp is linear in log10(error) from ``low`` to ``top``."""
    stops = ",".join(f"rgb{tuple(c)} {100 * i / (len(RAMP_STOPS) - 1):g}%" for i, c in enumerate(RAMP_STOPS))
    span = max(math.log10(top) - math.log10(low), 1e-12)
    at = min(max((math.log10(thr) - math.log10(low)) / span, 0.0), 1.0)
    return (f'<div class="legend" style="width:{width}px;background:linear-gradient(to right,{stops})">'
            f'<span class="tick" style="left:{100 * at:.3f}%"></span></div>'
            f'<div class="legend-labels" style="width:{width}px"><span>{low:.0e}</span>'
            f'<span style="color:#0f0">threshold {thr:g}</span><span>{top:.0e}</span></div>'
            f'<small class="note" style="max-width:{width}px">black: no difference; magenta: covered by one '
            f'image only; grey: background</small>')


# (metric key, label, tolerance key or None); shares are shown as percentages.
_METRICS = (("max_abs", "max |diff|", "max_abs"), ("mean_abs", "mean |diff|", "mean_abs"),
            ("over_fraction", "over threshold", "max_over_fraction"),
            ("coverage_mismatch", "coverage mismatch (px)", "max_coverage_mismatch"),
            ("flip", "mean FLIP", "flip"), ("rmse", "RMSE", None), ("psnr", "PSNR (dB)", None))


def _fmt(key: str, value) -> str:
    if value is None:
        return "off"
    if key == "psnr" and isinstance(value, (int, float)) and abs(value) == 999:  # how report.json writes inf
        return "inf (identical)" if value > 0 else "-inf"
    return percent(value) if key.endswith("fraction") else _num(value)


def _metrics_table(entry: Entry, thr: float, over_pixels: int | None) -> str:
    """Metric | value | limit, one unit per quantity; the threshold itself on its own line. With a
    position deviation the gated rows hold the values within it (what the gates judged), the
    plain ones follow under their own names."""
    tol, plain = entry.tolerances, entry.metrics
    deviation = plain.get("position_deviation")
    m = judged(plain)
    rows = ['<tr><th>metric</th><th>value</th><th>limit</th></tr>']
    known = {k for k, _, _ in _METRICS} | {"position_deviation"} | {f"{k}_within_deviation" for k, _, _ in _METRICS}
    if deviation:
        rows.append(f'<tr data-metric="position_deviation"><td>compared within (px)</td><td class="v"></td>'
                    f'<td class="v">{_esc(deviation)}</td></tr>')
        if over_pixels is not None:
            over_pixels = None  # the overlay's count is of the plain difference, not the gated share
    for key, label, gate in _METRICS:
        if key not in m and (gate is None or gate not in tol or (key == "flip" and tol.get(gate) is None)):
            continue
        value = m.get(key)
        shown = "-" if value is None else _fmt(key, value)
        if key == "over_fraction" and value is not None and over_pixels is not None:
            shown += f" ({over_pixels} px)"
        limit = _fmt(gate, tol[gate]) if gate in tol else ""
        bad = value is not None and gate in tol and tol[gate] is not None and value > tol[gate]
        if deviation and gate is not None and f"{key}_within_deviation" in plain:
            label = f"{label} within {deviation} px"
        rows.append(f'<tr class="{"bad" if bad else ""}" data-metric="{_esc(key)}"><td>{_esc(label)}</td>'
                    f'<td class="v">{_esc(shown)}</td><td class="v">{_esc(limit)}</td></tr>')
    if deviation:  # the plain differences, for reference: not what the gates judged
        for key, label, _ in _METRICS:
            if f"{key}_within_deviation" in plain:
                rows.append(f'<tr data-metric="plain_{_esc(key)}"><td>{_esc(label)}, in place</td>'
                            f'<td class="v">{_esc(_fmt(key, plain[key]))}</td><td></td></tr>')
    for key, value in m.items():
        if key not in known:
            rows.append(f'<tr data-metric="{_esc(key)}"><td>{_esc(key)}</td><td class="v">{_esc(_fmt(key, value))}</td><td></td></tr>')
    rows.append(f'<tr data-metric="threshold"><td>threshold (a pixel is over above it)</td>'
                f'<td class="v"></td><td class="v">{thr:g}</td></tr>')
    return f'<table class="m">{"".join(rows)}</table>'


def _row(entry: Entry, tol: float) -> str:
    """One case's <tr>."""
    thr = threshold_of(entry, tol)
    new, old = entry.image, entry.baseline
    worst, has_over, over_pixels = None, False, None
    if _comparable(entry):
        worst = _worst(entry)
        mask = over_mask(new, old, thr, entry.error)
        has_over, over_pixels = bool(mask.any()), int(mask.sum())
    if old is not None and new is not None:
        k = display_scale(*old.shape[:2])
        marks = _marks(entry, worst, has_over, k) if _comparable(entry) else ""
        base_cell = (f'<div class="pic swap" data-kind="baseline" data-scale="{k}" title="hover or click: new image" '
                     f'onclick="this.classList.toggle(\'flipped\')">{_picture(entry, "baseline", old, "old")}'
                     f'{_picture(entry, "new", new, "new")}{marks}</div>')
    elif old is not None:
        base_cell = f'<div class="pic" data-kind="baseline" data-scale="{display_scale(*old.shape[:2])}">{_picture(entry, "baseline", old)}</div>'
    else:
        base_cell = '<span class="none">no baseline</span>'
    if new is not None:
        k = display_scale(*new.shape[:2])
        marks = _marks(entry, worst, has_over, k) if _comparable(entry) else ""
        new_cell = f'<div class="pic" data-kind="new" data-scale="{k}">{_picture(entry, "new", new)}{marks}</div>'
    else:
        new_cell = '<span class="none">no new image</span>'
    what = ("the error the gates judge, after the allowances" if entry.error is not None
            else '|new − <span class="ref"></span>|')
    if _comparable(entry):
        h, w = new.shape[:2]
        k = display_scale(h, w)
        low, top = DIFF_LOW, DIFF_TOP
        diff_cell = (f'<span class="cap">heatmap: {what}, log scale</span>'
                     f'<div class="pic" data-kind="diff" data-scale="{k}"><img class="diff" src="img/{_esc(entry.name)}.diff.png" '
                     f'width="{w * k}" height="{h * k}" alt="diff">{_marks(entry, worst, has_over, k)}</div>'
                     f'{_legend(entry, low, top, thr, max(w * k, 240))}')
        amp_cell = (f'<span class="cap">|new − <span class="ref"></span>| × {AMPLIFY} per channel</span>'
                    f'<div class="pic" data-kind="amplified" data-scale="{k}"><img class="amplified" '
                    f'src="img/{_esc(entry.name)}.amplified.png" width="{w * k}" height="{h * k}" alt="amplified difference">'
                    f'{_marks(entry, worst, False, k)}</div>')
    else:
        diff_cell = '<span class="none">no diff</span>'
        amp_cell = ""
    size = entry.size or (None if new is None else (new.shape[1], new.shape[0]))
    facts = [("model", entry.model), ("program", entry.program),
             ("lights", "" if entry.lights is None else entry.lights),
             ("size", "" if size is None else f"{size[0]}x{size[1]}")]
    about = "<br>".join(f'<span data-fact="{k}">{k}: {_esc(v)}</span>' for k, v in facts if v != "")
    worst_text = "" if worst is None else f"<br>worst pixel ({worst[0]}, {worst[1]}): {worst[2]:.3g}"
    shown_gates = [gates_text(Tolerances(**entry.tolerances))] if entry.passed and set(entry.tolerances) >= set(
        Tolerances.KEYS) else []  # a case that passed: the gates it passed (check's entries carry its own)
    detail = "<br>".join(_esc(r) for r in shown_gates + entry.reasons + entry.notes)
    if entry.encoded:
        detail += ("<br>" if detail else "") + ("the program's output stage encodes sRGB: its images are shown as "
                                                "written, the sRGB preview leaves them as they are")
    if entry.approve and entry.approve.get("command"):  # what makes this run's image the baseline
        detail += (f'<br><span data-approve="{_esc(entry.name)}">to accept this image: '
                   f'<code>{_esc(entry.approve["command"])}</code> (REPORT: this report\'s folder)</span>')
    base_cap = '<span class="cap"><span class="ref"></span> (hover or click: new)</span>' if old is not None else ""
    new_cap = '<span class="cap">new</span>' if new is not None else ""
    return (f'<tr class="{"pass" if entry.passed else "fail"}" data-case="{_esc(entry.name)}">'
            f'<td class="name"><b>{_esc(entry.name)}</b><br><small>{about}</small></td>'
            f'<td class="status">{"pass" if entry.passed else "FAIL"}</td>'
            f'<td class="picture">{base_cap}{base_cell}</td><td class="picture">{new_cap}{new_cell}</td>'
            f'<td class="picture">{diff_cell}</td>' + (f'<td class="picture">{amp_cell}</td>' if amp_cell else "")
            + f'<td class="metrics">{_metrics_table(entry, thr, over_pixels)}<small>{worst_text}</small></td>'
            f'<td class="why"><small>{detail}</small></td></tr>')


def ordered(entries: list[Entry]) -> list[Entry]:
    """The entries in the page's order: failures first, then by name."""
    return sorted(entries, key=lambda e: (e.passed, e.name))


def render_html(entries: list[Entry], title: str, context: dict, tol: float = 1e-3,
                reference: str = "baseline") -> str:
    """The page (failures first, then by name); ``tol``: the threshold of entries without one."""
    passed = sum(e.passed for e in entries)
    return render_page([_row(e, tol) for e in ordered(entries)], passed, len(entries) - passed, title, context,
                       reference)


def render_page(rows: list[str], passed: int, failed: int, title: str, context: dict, reference: str = "baseline",
                extra: str = "") -> str:
    """The page around its table rows (``<tr>`` HTML, in order); ``extra``: HTML after the context list."""
    ctx = "".join(f"<li>{_esc(k)}: {_esc(v)}</li>" for k, v in context.items())
    cases = len(rows)
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-width">
<title>{_esc(title)}</title><style>{_STYLE}
:root{{--ref:{json.dumps(reference)}}}</style></head>
<body><h1>{_esc(title)}</h1>
<p id="summary"><span id="passed">{passed}</span> passed, <span id="failed">{failed}</span> failed</p>
<ul>{ctx}</ul>
{extra}<p id="toggles"><label><input type="checkbox" id="toggle-over"> show pixels over each case's threshold
<span style="color:rgb{OVER_RGB}">(this colour)</span></label>
<label><input type="checkbox" id="toggle-srgb"> sRGB preview (default: linear values, clamped; metrics are always linear)</label>
<label><input type="checkbox" id="toggle-passing"> show the pictures of cases that passed</label>
<small>pictures are scaled up without smoothing; the ring marks each case's worst pixel</small></p>
<table class="cases"><tr class="head"><th>case</th><th>result</th><th>{html.escape(reference)} (hover: new)</th><th>new</th>
<th>|diff| heatmap</th><th>|diff| amplified</th><th>metrics</th><th>why</th></tr>
{chr(10).join(rows)}
</table>
<script>document.body.dataset.cases = {json.dumps(cases)};
{_SCRIPT}</script>
</body></html>
"""


def _plain(value):
    """A JSON-able stand-in for a NumPy scalar (or anything else) in report.json."""
    return value.item() if hasattr(value, "item") else str(value)


def report_json(entries: list[Entry], rows: list[str], files: list[list[str]], title: str, context: dict,
                reference: str, shard: str | None) -> bytes:
    """report.json: ``entries``, their ``rows`` (HTML) and image ``files`` (relative paths), in page order."""
    records = []
    for e, row, names in zip(entries, rows, files):
        records.append({"name": e.name, "passed": bool(e.passed), "reasons": list(e.reasons), "notes": list(e.notes),
                        "metrics": dict(e.metrics), "model": e.model, "program": e.program, "lights": e.lights,
                        "size": list(e.size) if e.size else None, "tolerances": dict(e.tolerances),
                        "threshold": e.threshold, "encoded": bool(e.encoded), "shard": shard, "files": sorted(names),
                        "row": row,
                        **({"approve": e.approve} if e.approve else {})})
    return json_document(records, title, context, reference, shard)


def json_document(records: list[dict], title: str, context: dict, reference: str, shard: str | None,
                  extra: dict | None = None) -> bytes:
    """report.json around its entry ``records`` (page order); ``extra``: more top-level keys."""
    passed = sum(bool(r["passed"]) for r in records)
    doc = {"format": REPORT_FORMAT, "version": REPORT_VERSION, "title": title, "reference": reference,
           "shard": shard, "context": {str(k): str(v) for k, v in context.items()},
           "cases": len(records), "passed": passed, "failed": len(records) - passed, **(extra or {}),
           "entries": records}
    return json.dumps(_strict(doc), indent=1, default=_plain, allow_nan=False).encode()


def _strict(value):
    """``value`` with every float that is not finite written as a string ("inf", "nan"): JSON has
    none, and a CI job's parser (jq, JavaScript) refuses Python's ``Infinity``."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: _strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_strict(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, np.ndarray):  # a NumPy scalar
        return _strict(value.item())
    return value


class ReportWriter:
    """A report written case by case: each :meth:`add` stages the entry's image files and keeps
    its row as HTML, so the images can be dropped and memory does not grow with the cases;
    :meth:`finish` writes the page and report.json and lands every file together
    (:class:`~phongpack.imageio.StagedFiles`: all or nothing; left unfinished, for instance by
    an exception, nothing is left behind). Use it as a context manager.

    ``tol`` is the over-threshold of entries that carry none (see :func:`threshold_of`).
    """

    def __init__(self, folder: Path, tol: float = 1e-3, staged=None) -> None:
        from ..imageio import StagedFiles

        self.folder = Path(folder)
        self.tol = tol
        # ``staged``: the StagedFiles of a caller whose own files land with the report's.
        self.staged = staged if staged is not None else StagedFiles(self.folder)
        self.kept: list[tuple[Entry, str, list[str]]] = []  # (entry without images, row, file names)

    def __enter__(self) -> "ReportWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        if not self.staged.committed:
            self.staged.abort()

    def add(self, entry: Entry) -> None:
        """Stage ``entry``'s files and keep its row; the entry's images are not kept."""
        own = entry_files(entry, self.tol)
        if entry.candidate is not None:  # the baseline files an approval writes, kept byte for byte
            record = dict(entry.approve or {})
            record["files"] = {name: f"img/{entry.name}.candidate{Path(name).suffix}" for name in entry.candidate}
            record["sha256"] = {name: hashlib.sha256(data).hexdigest() for name, data in entry.candidate.items()}
            # REPORT: the folder of the report the row is in (a shard's, or the merge of the shards).
            record["command"] = shlex.join(["phongpack", "report", "approve", "REPORT", entry.name])
            for name, data in entry.candidate.items():  # staged, not shown: not among the entry's images
                self.staged.add(record["files"][name], data)
            entry = replace(entry, approve=record, candidate=None)
        for rel, data in own.items():
            self.staged.add(rel, data)
        row = _row(entry, self.tol)
        self.kept.append((replace(entry, baseline=None, image=None, error=None), row, list(own)))

    def finish(self, title: str = "phongpack regression report", context: dict | None = None,
               reference: str = "baseline", shard: str | None = None) -> Path:
        """Write index.html and report.json and land every file; returns the page.

        ``reference`` names what the new image is compared with ("baseline", or "oracle" for
        check); ``shard`` ("2/4") says which shard of a suite the entries are, on the page and in
        report.json.
        """
        context = {**({"shard": shard} if shard else {}), **(context or {})}
        kept = sorted(self.kept, key=lambda k: (k[0].passed, k[0].name))  # the order of :func:`ordered`
        entries = [e for e, _, _ in kept]
        rows = [row for _, row, _ in kept]
        passed = sum(e.passed for e in entries)
        self.staged.add("index.html", render_page(rows, passed, len(entries) - passed, title, context,
                                                  reference).encode())
        self.staged.add(REPORT_JSON, report_json(entries, rows, [n for _, _, n in kept], title, context,
                                                 reference, shard))
        self.staged.commit()
        return self.folder / "index.html"


def write_report(folder: Path, entries: list[Entry], title: str = "phongpack regression report",
                 context: dict | None = None, tol: float = 1e-3, reference: str = "baseline",
                 shard: str | None = None) -> Path:
    """Write ``folder/index.html``, ``folder/report.json`` and the images (all or nothing, see
    :class:`ReportWriter`); returns the page.

    ``tol`` is the over-threshold of entries that carry none (see :func:`threshold_of`);
    ``reference`` names what the new image is compared with ("baseline", or "oracle" for check);
    ``shard`` ("2/4") says which shard of a suite the entries are, on the page and in report.json.
    """
    with ReportWriter(folder, tol) as writer:
        for entry in entries:
            writer.add(entry)
        return writer.finish(title, context, reference, shard)
