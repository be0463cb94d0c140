"""``phongpack compare``: models x shading variants in one labelled picture.

Rows are models, columns the chosen variants, plus on request the oracle of each variant and
its diff, both from ``phongpack check``'s judgement of the variant (the diff tile: the error its
gates judge, after the allowances, on the fixed scale of every diff picture, with check's
pass/FAIL), and pyrender's render of the same scene. Every tile is framed on its own model
(unless the scene fixes the camera) and lit by the same rig. ``--turntable N`` also writes N
views around each model as an animated image next to the picture, ``--html`` a page with the
grid and, per variant, check's verdict, its numbers and words.
"""

from __future__ import annotations

import html
import io
import math
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import PhongpackError, opt
from ..gl.renderer import RendererOptions
from ..model.frame import Frame
from ..imageio import to_rgba8, write_files
from ..model.meshes import LoadedMesh, load_mesh
from ..model.program import ProgramSpec
from .metrics import DIFF_LOW, DIFF_TOP, draw_scale, heatmap_rgb
from ..resources import DEMO_MODELS, models_dir
from ..model.scene import MAX_SIZE, Scene
from ..model.variants import LIT_VARIANTS

if TYPE_CHECKING:  # pragma: no cover
    from .check import VariantResult

#: File extensions taken as meshes when MODEL arguments are filtered (others are skipped with a note).
MESH_EXTENSIONS = {".obj", ".ply", ".stl", ".off", ".glb", ".gltf", ".dae", ".3mf", ".xaml", ".stl_ascii"}
LABEL_W, LABEL_H, CAPTION_H = 120, 22, 62
PROGRESS_MIN_TILES = 6
VERDICT_MIN = (96, 64)  # the smallest tile (W, H) a diff tile's pass/FAIL is written on
TILE_BG = (24, 24, 28)


@dataclass(frozen=True)
class Column:
    """One column of the grid: what it shows and for which variant."""

    kind: str  # "gpu", "oracle", "diff" or "pyrender"
    variant: str | None
    label: str


@dataclass
class Tile:
    """One rendered tile and, where the variant was checked against the oracle, check's result."""

    rgb: np.ndarray  # (H, W, 3) uint8
    result: "VariantResult | None" = None  # check's verdict (without images), on check's default gates
    seconds: float = 0.0  # a GPU tile: its draw; another: making its picture (check's work apart)
    check_seconds: float = 0.0  # a GPU tile whose variant was checked: the check (oracle and allowances)


@dataclass
class Grid:
    """The labelled grid: tiles[row][col], plus labels and caption lines."""

    rows: list[str]
    columns: list[Column]
    tiles: list[list[Tile]] = field(default_factory=list)


def mesh_paths(args: list[Path], default_dir: Path) -> tuple[list[Path], list[str]]:
    """The models to draw and the notes about skipped files.

    No argument: the bundled demo models (``DEMO_MODELS``) in ``default_dir``; its other
    files are not mentioned. Files without a mesh extension among the arguments (as a shell glob like
    ``models/*`` brings) are skipped with a note; a missing file is an error.
    """
    notes: list[str] = []
    if args:
        candidates = list(args)
    else:
        candidates = [default_dir / name for name in DEMO_MODELS]
    paths = []
    for path in candidates:
        if path.is_dir():
            notes.append(f"skipping {path}: a folder")
            continue
        if path.suffix.lower() not in MESH_EXTENSIONS:
            if path.exists():
                notes.append(f"skipping {path}: not a mesh file")
                continue
        paths.append(path)
    if not paths:
        raise PhongpackError("compare: no models to draw" + (f" ({'; '.join(notes)})" if notes else ""))
    return paths, notes


def build_columns(variants: list[str], specular: str | None, oracle: bool, diff: bool, peer: bool) -> list[Column]:
    """The columns asked for, in order: variants, oracles, diffs, pyrender."""
    suffix = f" ({specular} spec)" if specular else ""
    columns = [Column("gpu", v, v + suffix) for v in variants]
    if oracle:
        columns += [Column("oracle", v, f"oracle {v}") for v in variants]
    if diff:
        columns += [Column("diff", v, f"|diff| {v}") for v in variants]
    if peer:
        columns.append(Column("pyrender", None, "pyrender"))
    return columns


def check_grid_size(rows: int, columns: int, tile: tuple[int, int], limit: int) -> None:
    """Reject a tile or a grid larger than the GL limit (so it can be rendered and viewed)."""
    w, h = tile
    if w > limit or h > limit:
        raise PhongpackError(f"{opt('tile')}: expected at most {limit}x{limit} (this GL's limit); got {w}x{h}")
    gw, gh = LABEL_W + columns * w, LABEL_H + rows * h + CAPTION_H
    if gw > limit or gh > limit:
        raise PhongpackError(f"{opt('tile')} {w}x{h}: the grid of {rows} rows x {columns} columns would be {gw}x{gh} "
                             f"pixels, above the limit of {limit}; use a smaller {opt('tile')}")


def render_row(renderer, loaded: LoadedMesh, frame: Frame, columns: list[Column], specular: str | None,
               srgb: bool, need_oracle: bool, progress, given: "dict[str, np.ndarray] | None" = None) -> list[Tile]:
    """Every tile of one model's row; ``given`` holds GPU images of some variants already drawn
    (a turntable's batch from ``Renderer.render_many``).

    A variant with an oracle or diff column (or every variant, with ``need_oracle``: the page's
    metrics) is judged as ``phongpack check`` judges it, on its default gates and raycast
    visibility (:func:`phongpack.verify.check.check_variant`): its oracle tile is check's oracle,
    its diff tile the error check's gates judge, after the allowances, and its verdict is check's.
    """
    import time

    from . import peer
    from .check import check_variant

    gpu_images: dict[str, np.ndarray] = dict(given or {})
    # The variants check judges: those with an oracle or diff column, or every one for the page.
    checked = {c.variant for c in columns if c.variant is not None and (need_oracle or c.kind in ("oracle", "diff"))}
    results: dict = {}
    render_seconds: dict[str, float] = {}
    check_seconds: dict[str, float] = {}
    tiles = []
    for column in columns:
        start = time.perf_counter()
        v = column.variant
        if v in checked and v not in results:  # at its first column: its GPU tile is check's draw
            results[v] = check_variant(renderer, loaded, frame, v, specular)
            check_seconds[v] = time.perf_counter() - start
            if v not in gpu_images:
                gpu_images[v], render_seconds[v] = results[v].gpu, results[v].draw_seconds
        elif v is not None and v not in gpu_images and column.kind == "gpu":
            gpu_images[v] = renderer.render_frame(loaded, frame, ProgramSpec(shading=v, specular=specular))
            render_seconds[v] = time.perf_counter() - start
        start = time.perf_counter()  # what follows is the tile's own picture
        result = results.get(v)
        if column.kind == "gpu":
            rgb = to_rgba8(gpu_images[v], srgb=srgb)[..., :3]
        elif column.kind == "oracle":
            rgb = to_rgba8(result.oracle, srgb=srgb)[..., :3]
        elif column.kind == "diff":
            rgb = heatmap_rgb(result.gpu, result.oracle, DIFF_LOW, DIFF_TOP, error=result.gated)
        else:
            rgb = peer.render(loaded, frame, linear=not srgb)
        # A GPU tile's time is its draw alone, and it carries its variant's check time (the page
        # checks every variant at its GPU column); another tile's is making its picture.
        gpu = column.kind == "gpu"
        seconds = render_seconds.get(v, 0.0) if gpu else time.perf_counter() - start
        tiles.append(Tile(rgb=rgb, result=None if result is None else result.without_images(), seconds=seconds,
                          check_seconds=check_seconds.get(v, 0.0) if gpu else 0.0))
        progress.update(1)
    return tiles


def _font(size: int):
    """Pillow's scalable default font (Pillow >= 10.1), else its bitmap one."""
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:
        return ImageFont.load_default()


def compose(grid: Grid, tile: tuple[int, int], caption: list[str]):
    """The labelled picture (PIL RGB image)."""
    from PIL import Image, ImageDraw

    label_font, small = _font(15), _font(11)
    w, h = tile
    width = LABEL_W + w * len(grid.columns)
    height = LABEL_H + h * len(grid.rows) + CAPTION_H
    canvas = Image.new("RGB", (width, height), TILE_BG)
    draw = ImageDraw.Draw(canvas)
    for c, column in enumerate(grid.columns):
        draw.text((LABEL_W + c * w + 6, 3), column.label, fill=(235, 235, 235), font=label_font)
    for r, name in enumerate(grid.rows):
        draw.text((6, LABEL_H + r * h + h // 2 - 8), name, fill=(235, 235, 235), font=label_font)
        for c, t in enumerate(grid.tiles[r]):
            x0, y0 = LABEL_W + c * w, LABEL_H + r * h
            canvas.paste(Image.fromarray(t.rgb), (x0, y0))
            if grid.columns[c].kind == "diff" and t.result is not None and w >= VERDICT_MIN[0] and h >= VERDICT_MIN[1]:
                # check's verdict on the tile (not on tiles too small to hold it beside the picture)
                passed = t.result.passed
                text = "pass" if passed else "FAIL"
                draw.rectangle([x0 + 2, y0 + 2, x0 + 40, y0 + 18], fill=(0, 0, 0))
                draw.text((x0 + 5, y0 + 3), text, fill=(107, 220, 139) if passed else (255, 90, 90), font=small)
    y = LABEL_H + h * len(grid.rows) + 4
    x = 6
    if any(col.kind == "diff" for col in grid.columns):
        draw_scale(canvas, 6, y + 2, min(260, width - 12), DIFF_LOW, DIFF_TOP, 1e-3)
        draw.text((min(280, width - 200), y), "|GPU - oracle| after check's allowances, max channel, log scale;",
                  fill=(200, 200, 200), font=small)
        draw.text((min(280, width - 200), y + 12), "pass/FAIL: check's verdict; magenta: coverage differs",
                  fill=(200, 200, 200), font=small)
        y += 30
    for line in caption:
        draw.text((x, y), line, fill=(200, 200, 200), font=small)
        y += 13
    return canvas


def encode_picture(picture, suffix: str) -> bytes:
    """Bytes of a PIL image in the format of ``suffix``."""
    from PIL import Image

    fmt = Image.registered_extensions()[suffix.lower()]
    buf = io.BytesIO()
    picture.save(buf, format=fmt)
    return buf.getvalue()


def check_picture_output(path: Path, overwrite: bool) -> Path:
    """OUT must have an extension Pillow can write, an existing folder, and no file in the way."""
    from PIL import Image

    from ..imageio import check_output

    exts = Image.registered_extensions()
    writable = tuple(sorted(e for e, fmt in exts.items() if fmt in Image.SAVE))
    return check_output(path, overwrite=overwrite, extensions=writable)


def turntable_path(out: Path) -> Path:
    """Where --turntable writes: OUT's name with ``.turntable.gif``."""
    return out.with_name(out.stem + ".turntable.gif")


def rotated(scene: Scene, centre: np.ndarray, degrees: float) -> Scene:
    """The scene with the model turned about the vertical axis through ``centre``."""
    a = math.radians(degrees)
    rot = np.eye(4)
    rot[0, 0], rot[0, 2], rot[2, 0], rot[2, 2] = math.cos(a), math.sin(a), -math.sin(a), math.cos(a)
    to_origin, back = np.eye(4), np.eye(4)
    to_origin[:3, 3], back[:3, 3] = -centre, centre
    return replace(scene, model_matrix=back @ rot @ to_origin @ scene.model_matrix)


def write_html(path: Path, picture_name: str, grid: Grid, caption: list[str]) -> bytes:
    """A self-contained page: the grid picture and, per GPU tile, check's verdict on it (in words
    too) with its metrics, and every tile's time."""
    from .check import came_near, verdict_words

    rows = []
    for name, tiles in zip(grid.rows, grid.tiles):
        for column, tile in zip(grid.columns, tiles):
            r = tile.result
            if r is not None and column.kind == "gpu":
                m = r.metrics
                verdict = "pass" if r.passed else "FAIL"
                words = verdict_words(r) if came_near(r) else ""
                metric_cells = (f'<td class="{verdict.lower()}">{verdict}</td><td>{m.max_abs:.2e}</td>'
                                f"<td>{r.gated_max_abs:.2e}</td><td>{r.max_abs_gate:.2e}</td><td>{m.mean_abs:.2e}</td>"
                                f"<td>{'inf' if math.isinf(m.psnr) else f'{m.psnr:.1f}'}</td>"
                                f"<td>{100 * m.over_tol_fraction:.3f}%</td><td>{m.coverage_mismatch}</td>"
                                f'<td class="words">{html.escape(words)}</td>')
            else:
                metric_cells = "<td colspan=9>—</td>"
            check_ms = f"{1000 * tile.check_seconds:.1f}" if tile.check_seconds else "—"
            rows.append(f"<tr><td>{html.escape(name)}</td><td>{html.escape(column.label)}</td>{metric_cells}"
                        f"<td>{1000 * tile.seconds:.1f}</td><td>{check_ms}</td></tr>")
    body = "\n".join(rows)
    notes = "".join(f"<p>{html.escape(line)}</p>" for line in caption)
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>phongpack compare</title>
<style>body{{font-family:sans-serif;background:#18181c;color:#ddd}}table{{border-collapse:collapse}}
td,th{{border:1px solid #444;padding:2px 8px;text-align:right}}td.words{{text-align:left;font-size:12px;max-width:40em}}
td.pass{{color:#6bdc8b}}td.fail{{color:#ff6b6b;font-weight:bold}}
.grid{{overflow:auto;max-width:100%}}.grid img{{display:block;max-width:none}}</style></head>
<body><h1>phongpack compare</h1>
<!-- At its own size, scrolled rather than shrunk: the tiles' labels stay readable. -->
<div class="grid"><img src="{html.escape(picture_name)}" alt="comparison grid"></div>{notes}
<p>Each variant judged as <code>phongpack check</code> judges it (its default gates, raycast visibility):
<code>max_abs</code> is the plain largest error, <code>gated</code> the largest the max-abs gate judges after the
allowances, <code>over tol</code> the share of pixels over tol after them.</p>
<table><tr><th>model</th><th>column</th><th>check</th><th>max_abs</th><th>gated</th><th>max_abs&lt;</th>
<th>mean_abs</th><th>PSNR</th><th>over tol</th><th>coverage mismatch</th><th>how</th><th>ms</th><th>check ms</th></tr>
{body}
</table></body></html>
""".encode()


@dataclass(frozen=True)
class CompareOptions:
    """Everything ``compare`` takes (the command line fills it from its flags)."""

    output: Path  # the picture (.png, .jpg, .webp, ...)
    models: list[Path] = field(default_factory=list)  # meshes or globs; empty: the bundled models
    scene: Path | None = None
    shading: str | None = None  # comma-separated variants; None: every variant the shader folder draws
    specular: str | None = None
    oracle: bool = False  # add each variant's oracle image
    diff: bool = False  # add each variant's |GPU - oracle| heatmap
    pyrender: bool = False  # add pyrender's render
    tile: tuple[int, int] | None = None  # (W, H); None: 256x256
    turntable: int | None = None  # views around each model, written as a GIF beside the picture
    srgb: bool = False
    html: Path | None = None  # a page with the grid and each tile's metrics
    overwrite: bool = False
    renderer: RendererOptions = field(default_factory=RendererOptions)
    normals: str | None = None  # "file", "smooth" or "flat"; None: the scene's (default file)
    up: str | None = None  # "auto", "y" or "z"; None: the scene's (default auto)


def run(options: "CompareOptions") -> int:
    """The ``compare`` tool: the grid, its turntable and its page; returns the exit status."""
    from .check import parse_variants
    from ..model.scene import load_scene

    if options.shading and options.shading != "all":
        variants = parse_variants(options.shading)
    else:  # every variant the shader folder draws (a copy may predate some), as check's "all"
        from ..gl.shaders import default_glsl_dir, drawable_variants

        variants, lacking = drawable_variants(options.renderer.glsl_dir)
        if lacking:
            print(f"phongpack compare: note: {options.renderer.glsl_dir or default_glsl_dir()} has no files for {', '.join(lacking)}; "
                  f"drawing {', '.join(variants)}", file=sys.stderr)
    out = check_picture_output(options.output, options.overwrite)
    if options.html and Path(options.html).suffix.lower() not in (".html", ".htm"):
        raise PhongpackError(f"{opt('html')} {options.html}: expected a .html file")
    html_path = check_output_html(options.html, options.overwrite) if options.html else None
    if options.turntable is not None:
        if options.turntable < 2:
            raise PhongpackError(f"{opt('turntable')}: expected at least 2 views; got {options.turntable}")
        from ..imageio import check_output

        check_output(turntable_path(out), overwrite=options.overwrite, extensions=(".gif",))
    tile = options.tile or (256, 256)
    if max(tile) > MAX_SIZE:
        raise PhongpackError(f"{opt('tile')}: expected at most {MAX_SIZE}x{MAX_SIZE}; got {tile[0]}x{tile[1]}")
    if options.oracle or options.diff or options.html:  # those tiles are check's judgement, and hold its memory
        from .check import check_memory

        check_memory(tile[0], tile[1], True, what=opt("tile"))
    scene = load_scene(options.scene) if options.scene else Scene()
    scene = scene.with_size(*tile)
    if options.srgb and scene.output.encoding == "srgb" and any(v in LIT_VARIANTS for v in variants):
        raise PhongpackError(f'{opt("srgb")}: the scene\'s [output] encoding = "srgb" encodes the lit variants\' '
                             f"tiles already; drop {opt('srgb')} (or the scene's encoding)")
    if options.pyrender and not scene.output.identity:
        raise PhongpackError(f"{opt('pyrender')}: pyrender has no output stage, so its tiles would not show the "
                             f"scene's [output]; drop {opt('pyrender')} (or [output])")
    paths, notes = mesh_paths(options.models, models_dir())
    for note in notes:
        print(f"phongpack compare: {note}", file=sys.stderr)
    # Load every model before rendering anything: one bad file must not leave a misleading picture.
    scene = replace(scene, **{k: v for k, v in (("normals", options.normals), ("up", options.up)) if v})
    meshes = [(path, load_mesh(path, scene.normals or "file")) for path in paths]
    from ..model.frame import load_warnings

    for _, loaded in meshes:
        for warning in load_warnings(loaded, scene):
            print(f"phongpack compare: warning: {warning}", file=sys.stderr)
    columns = build_columns(variants, options.specular, options.oracle, options.diff, options.pyrender)
    need_oracle = bool(options.html)
    framing = ("camera from the scene" if scene.camera is not None else "each tile framed on its model")
    rig = "lights from the scene" if scene.lights is not None else "the default three-light rig"
    caption = [f"{len(paths)} model{'' if len(paths) == 1 else 's'} x {len(columns)} columns; tiles {tile[0]}x{tile[1]}; "
               + (f"scene {options.scene}; " if options.scene else "") + f"{framing}, {rig}"]
    if options.pyrender:
        from .peer import CAPTION

        caption.append(CAPTION)
    with options.renderer.create() as renderer:
        check_grid_size(len(paths), len(columns), tile, renderer.max_size)
        resolved = [renderer.resolve(loaded, scene) for _, loaded in meshes]
        for v in variants:  # compile first: a bad shader fails before any tile is drawn
            for loaded, frame in resolved:
                renderer.programs_for(ProgramSpec(shading=v, specular=options.specular), loaded, len(frame.lights))
        caption[0] += f"; {renderer.info['GL_RENDERER']}"
        views = options.turntable or 1
        total = len(paths) * len(columns) * views
        progress = _progress(total)
        try:
            from ..model.camera import bounding_sphere
            from ..reference.visibility import world_positions

            grids = [Grid(rows=[p.stem for p in paths], columns=columns) for _ in range(views)]
            gpu_variants = list(dict.fromkeys(c.variant for c in columns if c.variant is not None))
            for loaded, frame in resolved:
                centre, _ = bounding_sphere(world_positions(loaded, frame))
                base = replace(scene, camera=frame.camera, lights=frame.lights)
                turned = [rotated(base, centre, 360.0 * k / views) for k in range(1, views)]
                # The turntable's GPU tiles of a model come from one batch per variant.
                batches = {v: list(renderer.render_many(loaded, turned, v, options.specular)) for v in gpu_variants}
                for k in range(views):
                    view = frame if k == 0 else renderer.resolve(loaded, turned[k - 1])[1]
                    given = None if k == 0 else {v: batches[v][k - 1] for v in gpu_variants}
                    grids[k].tiles.append(render_row(renderer, loaded, view, columns, options.specular, options.srgb,
                                                     need_oracle and k == 0, progress, given))
        finally:
            progress.close()
    picture = compose(grids[0], tile, caption)
    # Every output is encoded first and they land together: a refused write leaves none of them.
    outputs = {out: encode_picture(picture, out.suffix)}
    lines = [f"{out}: {picture.width}x{picture.height}, {len(paths)} model{'' if len(paths) == 1 else 's'} x {len(columns)} columns"]
    if options.turntable:
        frames = [compose(g, tile, caption) for g in grids]
        buf = io.BytesIO()
        frames[0].save(buf, format="GIF", save_all=True, append_images=frames[1:], duration=120, loop=0)
        outputs[turntable_path(out)] = buf.getvalue()
        lines.append(f"{turntable_path(out)}: {len(frames)} views")
    if html_path is not None:
        rel = Path(out).resolve()
        try:
            name = str(rel.relative_to(html_path.resolve().parent))
        except ValueError:
            name = rel.as_uri()
        outputs[html_path] = write_html(html_path, name, grids[0], caption)
        lines.append(f"{html_path}: metrics page")
    write_files(Path(), outputs, make_folders=False)
    print("\n".join(lines))
    return 0


def check_output_html(path: Path, overwrite: bool) -> Path:
    """Validate the page's path like any output."""
    from ..imageio import check_output

    return check_output(path, overwrite=overwrite, extensions=(".html", ".htm"))


class _NoProgress:
    """Stand-in when there are few tiles."""

    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(total: int):
    """A tqdm bar on stderr when more than a few tiles are rendered."""
    if total <= PROGRESS_MIN_TILES:
        return _NoProgress()
    from tqdm import tqdm

    return tqdm(total=total, desc="compare", unit="tile", file=sys.stderr, leave=False)
