"""Every shell block of README.md and docs/ is run, or says why not.

A fenced ``bash`` block is preceded by one of

- ``<!-- runnable -->``: its commands run as they are, one after the other (``set -e``), in a
  temporary folder holding ``.venv`` (a link to this interpreter's environment);
- ``<!-- runnable: OVERRIDES -->``: the same, with OVERRIDES appended to every command of the
  Hydra app (``python -m wmr_exp``, ``wmr-exp``), e.g. ``sim.duration=2`` (Hydra: the last
  value of a key wins), so that a sweep runs in seconds;
- ``<!-- not runnable: REASON -->``: not run (minutes long, or it installs packages); the reason
  names what does the same work elsewhere.

A block without one fails the first test, so no command is shown untested by accident.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
# pipelines/README.md is a page of the manual too (docs/hooks/reference.py)
PAGES = [ROOT / "README.md", ROOT / "pipelines" / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
BLOCK = re.compile(r"(?:^<!-- (runnable|not runnable)(?::\s*(.*?))? -->\n)?^```(bash|sh|shell|console)\n(.*?)^```$",
                   re.M | re.S)
APP = (("-m", "wmr_exp"), ("wmr-exp",))  # how a command starts the Hydra app (after the interpreter)
TIMEOUT = 120


@dataclass
class Block:
    page: Path
    line: int
    mark: str | None
    arg: str
    text: str

    @property
    def id(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def blocks() -> list[Block]:
    out = []
    for page in PAGES:
        text = page.read_text()
        for m in BLOCK.finditer(text):
            out.append(Block(page, text.count("\n", 0, m.start(3)) + 1, m.group(1), (m.group(2) or "").strip(),
                             m.group(4)))
    return out


def commands(text: str) -> list[str]:
    """The block's commands, continuation lines joined, comments and blank lines dropped."""
    joined = re.sub(r"\\\n\s*", " ", text)
    return [line for line in joined.splitlines() if line.strip() and not line.lstrip().startswith("#")]


def with_overrides(command: str, overrides: list[str]) -> str:
    """``command`` with ``overrides`` appended when it starts the Hydra app (its comment cut)."""
    words = shlex.split(command, comments=True)
    starts = [i for i, w in enumerate(words) if w.endswith(("python", "wmr-exp"))]
    if not overrides or not starts:
        return command
    i = starts[0]
    rest = tuple(words[i + 1:i + 3]) if words[i].endswith("python") else (words[i].rsplit("/", 1)[-1],)
    is_app = any(rest[:len(a)] == a for a in APP) or words[i].endswith("wmr-exp")
    return shlex.join(words + overrides) if is_app else command


def run_elsewhere(block: Block, others: list[Block]) -> Block | None:
    """Another runnable block that runs each of ``block``'s commands with the same overrides
    (e.g. the README's first runs, which the guide shows again): running it once is enough."""
    mine = commands(block.text)
    for other in others:
        if other is not block and other.arg == block.arg and set(mine) <= set(commands(other.text)) \
                and len(commands(other.text)) > len(mine):
            return other
    return None


ALL = blocks()
RUNNABLE = [b for b in ALL if b.mark == "runnable"]


def test_every_shell_block_is_marked():
    unmarked = [b.id for b in ALL if b.mark is None]
    assert not unmarked, f"shell blocks without <!-- runnable --> or <!-- not runnable: REASON -->: {unmarked}"
    assert all(b.arg for b in ALL if b.mark == "not runnable"), "a not runnable block needs its reason"
    assert len(RUNNABLE) >= 8


def test_the_readme_is_short_and_its_quick_start_is_two_commands():
    readme = (ROOT / "README.md").read_text()
    assert readme.count("\n") <= 200
    quick = readme.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    (block,) = [b for b in ALL if b.page.name == "README.md" and b.text in quick]
    assert commands(block.text) == ["make run", "make test"]
    assert "outputs/sweeps/disturbance/report.html" in quick and "docs/img/report-page1.png" in quick


def test_overrides_go_to_the_hydra_app_only():
    assert with_overrides(".venv/bin/python -m wmr_exp +sweep=paper   # the paper", ["sim.duration=2"]) \
        == ".venv/bin/python -m wmr_exp +sweep=paper sim.duration=2"
    assert with_overrides("wmr-exp 'disturbance=[a,b]'", ["x=1"]) == "wmr-exp 'disturbance=[a,b]' x=1"
    archive = ".venv/bin/python -m wmr_exp.archive --verify paper.zip"
    assert with_overrides(archive, ["sim.duration=2"]) == archive


@pytest.mark.slow
@pytest.mark.parametrize("block", RUNNABLE, ids=[b.id for b in RUNNABLE])
def test_the_command_block_runs(block: Block, tmp_path):
    other = run_elsewhere(block, RUNNABLE)
    if other is not None:
        pytest.skip(f"each of its commands runs in {other.id}")
    venv = Path(sys.prefix)
    if not (venv / "bin" / "python").exists() or sys.prefix == sys.base_prefix:
        pytest.skip("the commands use .venv/bin/...: run the tests in a virtual environment")
    (tmp_path / ".venv").symlink_to(venv)
    overrides = shlex.split(block.arg)
    script = "set -euo pipefail\n" + "\n".join(with_overrides(c, overrides) for c in commands(block.text)) + "\n"
    env = {**os.environ, "NO_COLOR": "1"}
    out = subprocess.run(["bash", "-c", script], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=TIMEOUT)
    assert out.returncode == 0, f"{block.id}:\n{script}\n--- stdout\n{out.stdout[-3000:]}\n--- stderr\n{out.stderr[-3000:]}"
