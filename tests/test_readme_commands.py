"""The README's command blocks run as written, in order, in one folder.

Checked from the text, without running them (a report runs a study): a line that writes a file
or folder with ``--out`` must not write one an earlier line of its block wrote (the command
refuses an existing file without ``--overwrite``), and what a ``refloat report`` line reads (a
results folder, or a report to ``--rerun``) must be written by an earlier line of the block or
be a packaged scenario. The Quick start's two commands each make their own virtual environment.
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def _blocks():
    """The README's ```bash blocks, each as its lines of commands (comments dropped)."""
    text = README.read_text(encoding="utf-8")
    for body in re.findall(r"```bash\n(.*?)```", text, flags=re.S):
        lines = [line.split(" #")[0].strip() for line in body.splitlines()]
        yield [line for line in lines if line and not line.startswith("#")]


def _option(words, name):
    return words[words.index(name) + 1] if name in words else None


def _collisions_and_missing(lines):
    written, problems = [], []
    for line in lines:
        if " > " in line:  # a shell redirection writes its file
            written.append(line.rsplit(" > ", 1)[1].strip())
        words = shlex.split(line.split(" > ")[0])
        if words[:1] != ["refloat"]:
            continue
        out = _option(words, "--out")
        if words[1:2] == ["report"]:
            rerun = _option(words, "--rerun")
            sources = [rerun] if rerun else [w for w in words[2:3] if "/" in w or w.endswith(".toml")]
            problems += [f"{line!r} reads {s}, which no earlier line writes" for s in sources if s not in written]
        if out is not None:
            if out in written and "--overwrite" not in words:
                problems.append(f"{line!r} writes {out}, which an earlier line wrote")
            written.append(out)
    return problems


def test_each_readme_block_runs_in_order_in_one_folder():
    problems = [p for block in _blocks() for p in _collisions_and_missing(block)]
    assert not problems, "\n".join(problems)


def test_the_checker_sees_a_collision_and_a_missing_input():
    lines = ["refloat report a.toml --out x.html", "refloat report results/r --out x.html"]
    assert _collisions_and_missing(["refloat scenarios show s > a.toml", *lines]) == [
        f"{lines[1]!r} reads results/r, which no earlier line writes",
        f"{lines[1]!r} writes x.html, which an earlier line wrote",
    ]


def test_the_quick_start_commands_each_make_a_new_venv():
    text = README.read_text(encoding="utf-8")
    quick = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    venvs = re.findall(r"python3 -m venv (\S+)", quick)
    assert len(venvs) == 2 and len(set(venvs)) == 2, venvs
