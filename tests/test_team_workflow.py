"""docs/regression.md, "A team's workflow": every command of its sh blocks runs as written, in
order, in a fresh folder laid out as the repository root, and prints what the page shows.

A block's ``# `` lines after a command are that command's output, whole: the lines shown follow
one another, from its first line to its last, but where a line of ``...`` alone stands for lines
left out (``...`` inside a line stands for any text in it); ``(exit status N)`` at the end of one
gives the status the command must exit with (else 0). The outputs are llvmpipe's (the renderer
key and the numbers): on another renderer the test is skipped, saying so.
"""

from __future__ import annotations

import fnmatch
import os
import re
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from conftest import ROOT

pytestmark = pytest.mark.slow  # phongpack in subprocesses, a dozen runs

DOC = ROOT / "docs" / "regression.md"
MARKER = "<!-- team-workflow:"
STATUS = re.compile(r"\s*\(exit status (\d+)\)\s*$")


@dataclass
class Step:
    """One command of the page and the output it shows."""

    command: str
    expected: list[str] = field(default_factory=list)
    status: int = 0


def section_blocks(text: str) -> list[str]:
    """The bodies of the ```sh blocks from the marker to the next second-level heading."""
    start = text.index(MARKER)
    end = text.find("\n## ", start)
    body = text[start:] if end < 0 else text[start:end]
    return re.findall(r"```sh\n(.*?)```", body, flags=re.S)


def parse(block: str) -> list[Step]:
    """A block's commands (a heredoc or a trailing backslash continues one) with their outputs."""
    steps: list[Step] = []
    lines = block.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("#"):
            assert steps, f"an output line before any command: {line!r}"
            shown = line[2:] if line.startswith("# ") else line[1:]
            status = STATUS.search(shown)
            if status:
                steps[-1].status = int(status.group(1))
                shown = shown[:status.start()]
            steps[-1].expected.append(shown.rstrip())
            i += 1
            continue
        command = [line]
        heredoc = re.search(r"<<'(\w+)'", line)
        while heredoc or command[-1].endswith("\\"):
            i += 1
            command.append(lines[i])
            if heredoc and lines[i] == heredoc.group(1):
                break
        steps.append(Step("\n".join(command)))
        i += 1
    return steps


def matches(shown: list[str], expected: list[str]) -> bool:
    """Whether the output lines ``shown`` are ``expected`` (fnmatch patterns; "..." lines: any
    number of lines), whole."""
    if not expected:
        return not shown
    first, rest = expected[0], expected[1:]
    if first == "...":
        return any(matches(shown[k:], rest) for k in range(len(shown) + 1))
    pattern = first.replace("[", "[[]").replace("...", "*")
    return bool(shown) and fnmatch.fnmatchcase(shown[0].rstrip(), pattern) and matches(shown[1:], rest)


def test_the_matching_is_whole_and_in_order():
    assert matches(["a", "b", "c"], ["a", "...", "c"]) and matches(["a", "c"], ["a", "...", "c"])
    assert not matches(["a", "b", "c"], ["a", "c"])  # a line left out needs its "..."
    assert not matches(["x", "a"], ["a"]) and not matches(["a", "x"], ["a"])  # nor may it start or end unshown
    assert matches(["row 1.5e-03 [x]"], ["row ... [x]"]) and not matches(["b", "a"], ["a", "...", "b"])


def test_the_section_parses_into_the_steps_it_shows():
    steps = [s for b in section_blocks(DOC.read_text()) for s in parse(b)]
    commands = [s.command.split("\n")[0] for s in steps]
    assert commands[0] == "rm -rf team out/team-*" and "<<'EOF'" in commands[3]
    assert steps[3].command.endswith("\nEOF") and "per_renderer = true" in steps[3].command
    assert sum(c.startswith(".venv/bin/phongpack report approve") for c in commands) == 2
    assert [s.status for s in steps if "--shard" in s.command or "report merge" in s.command] == [1, 1, 1]


def test_a_teams_workflow_runs_as_written(tmp_path, renderer):
    if "llvmpipe" not in renderer.info["GL_RENDERER"]:
        pytest.skip(f"the page shows llvmpipe's output; this GL is {renderer.info['GL_RENDERER']}")
    venv = Path(sys.prefix)
    assert (venv / "bin" / "phongpack").is_file(), f"the tests run from the project's venv; {venv} has no phongpack"
    for name, target in ((".venv", venv), ("examples", ROOT / "examples"), ("models", ROOT / "models")):
        (tmp_path / name).symlink_to(target)
    env = {k: v for k, v in os.environ.items() if not k.startswith("PHONGPACK_")}
    steps = [s for b in section_blocks(DOC.read_text()) for s in parse(b)]
    assert len(steps) >= 16
    for step in steps:
        run = subprocess.run(["bash", "-c", step.command], cwd=tmp_path, env=env, capture_output=True, text=True,
                             timeout=300)
        shown = (run.stdout + run.stderr).splitlines()
        assert run.returncode == step.status, (step.command, run.returncode, run.stdout, run.stderr)
        assert matches(shown, step.expected), (f"{step.command!r} printed:\n" + "\n".join(shown)
                                               + "\n\nthe page shows:\n" + "\n".join(step.expected))
    # What the page says of the sets: llvmpipe's approved, the GPU developer's beside it.
    sets = tmp_path / "team" / "baselines"
    assert sorted(p.name for p in sets.iterdir()) == ["llvmpipe", "nvidia-geforce-rtx-3080"]
    assert sorted(p.stem for p in (sets / "llvmpipe").glob("*.npz")) == [
        "cube-phong-square", "sphere-high-blinn-phong", "sphere-low-gouraud", "torus-blinn-phong", "torus-phong"]
