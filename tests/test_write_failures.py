"""Writes the operating system refuses: one line naming the path and why, exit 2, nothing left behind.

Each command that writes (render, check --report, compare with --html and --turntable, regress
--report and --update) meets each way a write fails: a pseudo file system (/proc, /sys), a path
under a regular file, a name too long, a full disk (from the first file on, or midway through a
set of files) and a rename refused midway. The tests run as root, where chmod stops nothing, so
the full disk is made real by pointing the temporary file's descriptor at /dev/full (the kernel
then answers ENOSPC to every write) and the refused rename by a patched ``os.replace``.
"""

from __future__ import annotations

import errno
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from phongpack.cli import main
from phongpack.errors import WriteError
from phongpack.imageio import write_files
from phongpack.verify import baselines as bl

from conftest import MODELS

QUAD = str(MODELS / "quad.obj")
LONG = "n" * 300  # longer than any common file system's 255-byte name limit

# command -> (file name the "midway" failures hit: a later file of the set, or None for one file)
COMMANDS = {
    "render": None,
    "check": "metrics.json",
    "compare-html": "grid.html",
    "compare-turntable": "grid.turntable.gif",
    "regress-report": "index.html",
    "regress-update": "b.npz",
}
PREFLIGHT_KINDS = ["proc", "sys", "under-file", "name-too-long"]
WRITE_KINDS = ["full-disk", "full-disk-midway", "rename-midway"]
REASONS = {"full-disk": os.strerror(errno.ENOSPC), "full-disk-midway": os.strerror(errno.ENOSPC),
           "rename-midway": os.strerror(errno.EIO)}

CASES = f"""
[defaults]
size = "8x8"

[[cases]]
name = "a"
model = "{QUAD}"
shading = "phong"

[[cases]]
name = "b"
model = "{QUAD}"
shading = "gouraud"
"""


def command(name: str, tmp_path: Path, base: Path, long: bool) -> tuple[list[str], list[Path]]:
    """The arguments of ``name`` writing under ``base``, and every path it would write."""
    def at(default: str, suffix: str = "") -> Path:
        return base / ((LONG if long else default) + suffix)

    if name == "render":
        out = at("out", ".png")
        return ["render", QUAD, "--size", "8x8", "-o", str(out)], [out]
    if name == "check":
        report = at("report")
        return ["check", QUAD, "--size", "8x8", "--shading", "phong", "--report", str(report)], [report]
    if name == "compare-html":
        out, page = tmp_path / "grid.png", at("grid", ".html")
        return ["compare", QUAD, "--tile", "16x16", "--shading", "phong", "-o", str(out), "--html", str(page)], [page, out]
    if name == "compare-turntable":
        out = at("grid", ".png")
        gif = out.with_name(out.stem + ".turntable.gif")
        return ["compare", QUAD, "--tile", "16x16", "--shading", "phong", "-o", str(out), "--turntable", "2"], [out, gif]
    cases = tmp_path / "cases.toml"
    if name == "regress-report":
        report = at("report")
        return ["regress", str(cases), "--baselines", str(tmp_path / "none"), "--report", str(report)], [report]
    baselines = at("baselines")
    return ["regress", str(cases), "--update", "--baselines", str(baselines)], [baselines]


def snapshot(root: Path) -> dict[str, bytes | None]:
    """Every file (its bytes) and folder (None) under ``root``, by relative path."""
    tree: dict[str, bytes | None] = {}
    for folder, dirs, files in os.walk(root):
        for d in dirs:
            tree[os.path.relpath(os.path.join(folder, d), root)] = None
        for f in files:
            tree[os.path.relpath(os.path.join(folder, f), root)] = Path(folder, f).read_bytes()
    return tree


def full_disk(monkeypatch, under: Path, only: str | None = None) -> None:
    """Temporary files made under ``under`` (those for ``only``, when given) write to /dev/full."""
    real = tempfile.mkstemp

    def mkstemp(*args, **kwargs):
        fd, name = real(*args, **kwargs)
        if Path(name).resolve().is_relative_to(under.resolve()) and (only is None or Path(name).name.startswith(f".{only}.")):
            full = os.open("/dev/full", os.O_WRONLY)
            os.dup2(full, fd)
            os.close(full)
        return fd, name

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)


def rename_fails(monkeypatch, name: str) -> None:
    """``os.replace`` onto a file called ``name`` fails once, as on a disk that went bad midway."""
    real = os.replace
    failed = []

    def replace(src, dst, **kwargs):
        if Path(dst).name == name and not failed:
            failed.append(dst)
            raise OSError(errno.EIO, os.strerror(errno.EIO), str(dst))
        return real(src, dst, **kwargs)

    monkeypatch.setattr(os, "replace", replace)


def arrange(kind: str, name: str, tmp_path: Path, monkeypatch) -> tuple[list[str], list[Path]]:
    """Set up failure ``kind`` for command ``name``; returns its arguments and targets."""
    (tmp_path / "cases.toml").write_text(CASES)
    (tmp_path / "a-file").write_text("not a folder")
    (tmp_path / "out").mkdir()
    base = {"proc": Path("/proc"), "sys": Path("/sys"), "under-file": tmp_path / "a-file"}.get(kind, tmp_path / "out")
    args, targets = command(name, tmp_path, base, long=kind == "name-too-long")
    if kind == "full-disk":
        full_disk(monkeypatch, tmp_path)
    elif kind == "full-disk-midway":
        full_disk(monkeypatch, tmp_path, only=COMMANDS[name])
    elif kind == "rename-midway":
        rename_fails(monkeypatch, COMMANDS[name])
    return args, targets


MATRIX = [(c, k) for c in COMMANDS for k in PREFLIGHT_KINDS + WRITE_KINDS if COMMANDS[c] or "midway" not in k]


@pytest.mark.parametrize("name,kind", MATRIX, ids=[f"{c}-{k}" for c, k in MATRIX])
def test_refused_write(tmp_path, capsys, monkeypatch, name, kind):
    args, targets = arrange(kind, name, tmp_path, monkeypatch)
    before = snapshot(tmp_path)
    code = main(args)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("phongpack: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    assert any(str(t) in err for t in targets), err  # the line names the path
    if kind in REASONS:
        assert f"({REASONS[kind]})" in err, err
    for target in targets:
        assert not os.path.lexists(target)
    # No output, temporary file or empty folder left behind: the tree is as it was, byte for byte.
    assert snapshot(tmp_path) == before


def no_preflight(monkeypatch) -> None:
    """Every check made before rendering passes, as when the disk changes between check and write."""
    import phongpack.imageio as imageio
    from phongpack.verify import check, regress

    monkeypatch.setattr(imageio, "check_output", lambda path, **kwargs: Path(path))
    monkeypatch.setattr(check, "check_report_dir", lambda path, overwrite: Path(path))
    monkeypatch.setattr(regress, "check_report_folder", lambda folder, flag=None: Path(folder))
    monkeypatch.setattr(bl, "check_writable", lambda folder, what, needed_by: None)


# regress --update reads the baselines folder before writing it; with a name too long that read
# is where it fails, so only the check before it (tested above) can speak for that case.
PRE_MATRIX = [(c, k) for c in COMMANDS for k in PREFLIGHT_KINDS if (c, k) != ("regress-update", "name-too-long")]


@pytest.mark.parametrize("name,kind", PRE_MATRIX, ids=[f"{c}-{k}" for c, k in PRE_MATRIX])
def test_refused_write_without_preflight(tmp_path, capsys, monkeypatch, name, kind):
    # The write path is safe on its own: the same failures, met only when the files are written.
    args, targets = arrange(kind, name, tmp_path, monkeypatch)
    no_preflight(monkeypatch)
    before = snapshot(tmp_path)
    code = main(args)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("phongpack: error: ") and err.count("\n") == 1 and ": cannot write (" in err, err
    assert any(str(t) in err for t in targets), err
    for target in targets:
        assert not os.path.lexists(target)
    assert snapshot(tmp_path) == before


def damaged_baselines(tmp_path: Path) -> dict[str, bytes | None]:
    """Baselines a and b that the cases no longer match (so --update rewrites both); their snapshot."""
    folder = tmp_path / "baselines"
    for name in ("a", "b"):
        bl.save(folder, name, np.zeros((8, 8, 4), np.float32), {"note": "stale"})
    return snapshot(folder)


@pytest.mark.parametrize("kind", ["full-disk-midway", "rename-midway"])
def test_update_failing_midway_keeps_every_baseline(tmp_path, capsys, monkeypatch, kind):
    (tmp_path / "cases.toml").write_text(CASES)
    old = damaged_baselines(tmp_path)
    if kind == "full-disk-midway":
        full_disk(monkeypatch, tmp_path, only="b.npz")
    else:
        rename_fails(monkeypatch, "b.npz")  # a.npz and a.png are already renamed into place by then
    code = main(["regress", str(tmp_path / "cases.toml"), "--update"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and str(tmp_path / "baselines" / "b.npz") in err, err
    assert snapshot(tmp_path / "baselines") == old
    monkeypatch.undo()
    assert main(["regress", str(tmp_path / "cases.toml"), "--update"]) == 0  # nothing blocks the next run
    assert snapshot(tmp_path / "baselines").keys() == old.keys()
    assert snapshot(tmp_path / "baselines") != old


@pytest.mark.parametrize("kind", ["full-disk-midway", "rename-midway"])
def test_check_overwrite_failing_midway_keeps_the_old_report(tmp_path, capsys, monkeypatch, kind):
    report = tmp_path / "report"
    args = ["check", QUAD, "--size", "8x8", "--shading", "phong", "--report", str(report), "--overwrite"]
    (tmp_path / "glow.toml").write_text("[material]\nemission = [0.05, 0.02, 0.0]\n")
    assert main(args + ["--scene", str(tmp_path / "glow.toml")]) == 0  # a report the next run would change
    old = snapshot(report)
    if kind == "full-disk-midway":
        full_disk(monkeypatch, tmp_path, only="metrics.json")
    else:
        rename_fails(monkeypatch, "metrics.json")
    capsys.readouterr()
    assert main(args) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert snapshot(report) == old
    monkeypatch.undo()
    assert main(args) == 0
    assert snapshot(report).keys() == old.keys() and snapshot(report) != old


def test_name_near_the_limit_is_written(tmp_path, capsys):
    # The temporary file beside the target must not be what overflows the name limit.
    out = tmp_path / ("n" * 251 + ".png")
    code = main(["render", QUAD, "--size", "8x8", "-o", str(out)])
    assert code == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [out.name]


def test_write_files_makes_and_removes_only_its_own_folders(tmp_path, monkeypatch):
    (tmp_path / "kept").mkdir()
    files = {"kept/x.bin": b"x", "new/deeper/y.bin": b"y", "new/z.bin": b"z"}
    full_disk(monkeypatch, tmp_path, only="z.bin")
    with pytest.raises(WriteError) as info:
        write_files(tmp_path, files)
    assert str(info.value) == f"{tmp_path / 'new' / 'z.bin'}: cannot write ({os.strerror(errno.ENOSPC)})"
    assert snapshot(tmp_path) == {"kept": None}
    monkeypatch.undo()
    assert write_files(tmp_path, files) == [tmp_path / rel for rel in files]
    assert {rel: (tmp_path / rel).read_bytes() for rel in files} == {k: v for k, v in files.items()}



def test_a_folder_another_process_makes_meanwhile_is_used_and_kept(tmp_path, monkeypatch):
    # Two pytest-xdist workers writing their first baselines into one new folder: both see it
    # missing, both make it, and the second mkdir finds it there.
    real_mkdir = os.mkdir

    def raced(path, *args, **kwargs):
        if Path(path).name == "shared":
            real_mkdir(path)  # the other worker, a moment earlier
        return real_mkdir(path, *args, **kwargs)

    monkeypatch.setattr(os, "mkdir", raced)
    assert write_files(tmp_path / "shared", {"a.bin": b"a"}) == [tmp_path / "shared" / "a.bin"]
    # A failure after it removes what this call made, not the folder the other process made.
    full_disk(monkeypatch, tmp_path, only="b.bin")
    (tmp_path / "shared" / "a.bin").unlink()
    (tmp_path / "shared").rmdir()
    with pytest.raises(WriteError):
        write_files(tmp_path / "shared", {"b.bin": b"b"})
    assert snapshot(tmp_path) == {"shared": None}

def test_write_files_without_hard_links(tmp_path, monkeypatch):
    # File systems without hard links (FAT, some network mounts) still get their files replaced.
    (tmp_path / "a.bin").write_bytes(b"old a")
    (tmp_path / "b.bin").write_bytes(b"old b")

    def link(*args, **kwargs):
        raise OSError(errno.EPERM, os.strerror(errno.EPERM))

    monkeypatch.setattr(os, "link", link)
    write_files(tmp_path, {"a.bin": b"new a"})
    assert snapshot(tmp_path) == {"a.bin": b"new a", "b.bin": b"old b"}
    # Without a link there is no way back for a.bin once renamed, but a failure must not delete it.
    rename_fails(monkeypatch, "b.bin")
    with pytest.raises(WriteError):
        write_files(tmp_path, {"a.bin": b"newer a", "b.bin": b"new b"})
    assert snapshot(tmp_path) == {"a.bin": b"newer a", "b.bin": b"old b"}


def test_refused_folder_is_named(tmp_path):
    (tmp_path / "a-file").write_text("")
    with pytest.raises(WriteError) as info:
        write_files(tmp_path / "a-file" / "sub", {"x.bin": b"x"})
    assert str(info.value) == f"{tmp_path / 'a-file' / 'sub'}: cannot write ({os.strerror(errno.ENOTDIR)})"
    assert snapshot(tmp_path) == {"a-file": b""}


def test_cli_entry_point_reports_one_line(tmp_path):
    # The same through the real command (a fresh interpreter), as a user sees it.
    import phongpack

    site = str(Path(phongpack.__file__).resolve().parents[1])  # the phongpack this session imported
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [site, os.environ.get("PYTHONPATH")])))
    got = subprocess.run([sys.executable, "-m", "phongpack", "render", QUAD, "--size", "8x8", "-o", "/proc/out.png"],
                         capture_output=True, text=True, cwd=tmp_path, env=env, timeout=120)
    assert got.returncode == 2
    assert got.stderr == f"phongpack: error: /proc/out.png: cannot write ({os.strerror(errno.ENOENT)})\n"
