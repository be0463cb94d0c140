"""What `phongpack check` costs: seconds per megapixel for each variant and visibility source,
and the memory a check holds, by image size.

1. Time: the bunny (PHONGPACK_EXTRA_MODELS/bunny.ply; models/sphere_high.obj without it) at
   1024 and 4096 pixels a side, every variant, both sources, in this process: the visibility
   once per source (the ID pass, or every pixel's ray), then each variant's GPU image, oracle and
   comparison. Prints seconds per megapixel (of the image, covered or not).
2. Memory: `phongpack check MODEL` of every variant, as a user runs it, in a child process per
   size and source, and `phongpack check CASES` and `phongpack regress CASES` over a cases file
   of two cases of the largest size; prints each child's peak resident memory (its VmHWM) and,
   against the smallest size's, the bytes it adds per pixel.

    PHONGPACK_EXTRA_MODELS=/path/to/meshes python bench/bench_check.py [--quick] [--sizes 1024 4096]
        [--memory-sizes 256 1024 2048 4096] [--no-memory] [--no-time]

``--quick``: time at 512 only and measure memory at 256 and 1024.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "harness"))
sys.path.insert(0, str(ROOT / "bench"))

import phongpack  # noqa: E402
from arguments import after  # noqa: E402
from phongpack.model.scene import Scene  # noqa: E402
from phongpack.model.variants import VARIANTS  # noqa: E402
from phongpack.verify.check import check_variant, compute_visibility  # noqa: E402

SOURCES = ("gpu", "raycast")


def model() -> Path:
    """The bunny when PHONGPACK_EXTRA_MODELS has it, else the bundled high-resolution sphere."""
    extra = os.environ.get("PHONGPACK_EXTRA_MODELS")
    if extra and (Path(extra) / "bunny.ply").exists():
        return Path(extra) / "bunny.ply"
    return ROOT / "models" / "sphere_high.obj"


def values(argv: list[str], flag: str, default: tuple[int, ...]) -> tuple[int, ...]:
    """The integers after ``flag``, or ``default``."""
    given = after(argv, flag)
    return default if given is None else tuple(int(v) for v in given)


def timing(path: Path, sizes: tuple[int, ...]) -> None:
    """Part 1: seconds per megapixel, per size, source and variant."""
    print(f"\n1. check time, {path.name}, every variant; seconds per megapixel of the image")
    print(f"{'size':>5} {'source':<8} {'visibility':>10} " + " ".join(f"{v:>11}" for v in VARIANTS))
    with phongpack.Renderer(backend="egl") as renderer:
        base = phongpack.load_mesh(path)
        for size in sizes:
            loaded, frame = renderer.resolve(base, Scene(width=size, height=size))
            megapixels = size * size / 1e6
            for source in SOURCES:
                renderer.render(loaded, Scene(width=size, height=size), shading="gouraud")  # programs and target made
                renderer.render(loaded, Scene(width=size, height=size), shading="phong")
                visibilities = {}
                start = time.perf_counter()
                for split in ((True, False) if source == "gpu" else (True,)):
                    visibilities[split] = compute_visibility(source, loaded, frame, renderer, split)
                seen = (time.perf_counter() - start) / megapixels
                row = []
                for variant in VARIANTS:
                    split = variant != "gouraud" if source == "gpu" else True
                    start = time.perf_counter()
                    check_variant(renderer, loaded, frame, variant, None, source, vis=visibilities[split], images=False)
                    row.append((time.perf_counter() - start) / megapixels)
                print(f"{size:>5} {source:<8} {seen:>10.2f} " + " ".join(f"{t:>11.2f}" for t in row), flush=True)


# The child reports its own high-water mark (VmHWM of its own address space) as it exits. The
# ru_maxrss that wait4 returns would not do: Linux carries the parent's peak into a child across
# fork and exec, so after part 1 every child would read as large as this process.
_REPORT_PEAK = """
import atexit, runpy, sys
def report(path=sys.argv.pop(1)):
    with open("/proc/self/status") as status:
        peak = next(line.split()[1] for line in status if line.startswith("VmHWM:"))
    with open(path, "w") as out:
        out.write(peak)
atexit.register(report)
sys.argv[0] = "phongpack"
runpy.run_module("phongpack", run_name="__main__", alter_sys=True)
"""


def peak_rss(arguments: list[str]) -> tuple[int, float, int]:
    """(peak resident bytes, seconds, exit status) of ``python -m phongpack ARGUMENTS`` run as a
    child process; the peak is -1 where the child was killed before it could report it."""
    with tempfile.TemporaryDirectory() as tmp:
        peak_file = Path(tmp) / "peak"
        start = time.perf_counter()
        status = subprocess.run([sys.executable, "-c", _REPORT_PEAK, str(peak_file), *arguments],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode
        seconds = time.perf_counter() - start
        # No report: the child was killed before it could exit (the out-of-memory killer).
        peak = int(peak_file.read_text()) * 1024 if peak_file.exists() else -1
    return peak, seconds, status


def megabytes(peak: int) -> str:
    """A peak in MB, or "killed" where the child could not report one."""
    return "killed" if peak < 0 else f"{peak / 1e6:.0f}"


def memory(path: Path, sizes: tuple[int, ...]) -> None:
    """Part 2: peak resident memory of the commands, per size."""
    print(f"\n2. peak resident memory (VmHWM) of `phongpack check {path.name}` (every variant) by size;"
          f" bytes per pixel against the {sizes[0]} px run")
    print(f"{'command':<26} {'size':>5} {'peak MB':>9} {'B/px added':>10} {'s':>6} {'exit':>4}")
    for source in SOURCES:
        first = None
        for size in sizes:
            rss, seconds, code = peak_rss(["check", str(path), "--size", f"{size}x{size}", "--visibility", source])
            first = first or (rss, size)
            added = (rss - first[0]) / max(size * size - first[1] ** 2, 1) if size != first[1] else 0.0
            added = added if rss >= 0 and first[0] >= 0 else float("nan")
            print(f"{'check --visibility ' + source:<26} {size:>5} {megabytes(rss):>9} {added:>10.0f} {seconds:>6.1f} "
                  f"{code:>4}", flush=True)
    size = sizes[-1]
    with tempfile.TemporaryDirectory() as tmp:
        # A report of every variant (npy and PNG files of each) costs its files' disk too.
        rss, seconds, code = peak_rss(["check", str(path), "--size", f"{size}x{size}",
                                             "--report", str(Path(tmp) / "report")])
        added = (rss - first[0]) / max(size * size - first[1] ** 2, 1) if rss >= 0 and first[0] >= 0 else float("nan")
        print(f"{'check --report':<26} {size:>5} {megabytes(rss):>9} {added:>10.0f} {seconds:>6.1f} {code:>4}", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        cases = Path(tmp) / "cases.toml"
        cases.write_text(f'[defaults]\nsize = "{size}x{size}"\n\n'
                         f'[[cases]]\nname = "phong"\nmodel = "{path}"\nshading = "phong"\n\n'
                         f'[[cases]]\nname = "glass"\nmodel = "{path}"\nshading = "glass"\n')
        for label, command in (("check CASES", ["check", str(cases)]),
                               ("regress CASES --update", ["regress", str(cases), "--update"]),
                               ("regress CASES", ["regress", str(cases)]),
                               ("regress CASES --report", ["regress", str(cases), "--report", str(Path(tmp) / "report")])):
            rss, seconds, code = peak_rss(command)
            print(f"{label:<26} {size:>5} {megabytes(rss):>9} {'':>10} {seconds:>6.1f} {code:>4}", flush=True)


def main() -> None:
    argv = sys.argv[1:]
    if "--help" in argv or "-h" in argv:
        print(__doc__)
        return
    quick = "--quick" in argv
    path = model()
    if "--no-time" not in argv:
        timing(path, values(argv, "--sizes", (512,) if quick else (1024, 4096)))
    if "--no-memory" not in argv:
        memory(path, values(argv, "--memory-sizes", (256, 1024) if quick else (256, 1024, 2048, 4096)))


if __name__ == "__main__":
    main()
