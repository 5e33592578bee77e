"""Write docs/bad-input.md: what refloat answers to each case of the bad-input battery.

The cases are tests/integration/bad_input_cases.py, the list tests/integration/test_bad_input.py checks; every
command is run here as the test runs it (in a scratch folder, through the click entry
point) and its real output and exit code go into the table.

Usage: python scripts/bad_input_table.py [--check]   (--check: fail if the file is stale)
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path
from unittest import mock

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "integration"))

from bad_input_cases import CASES, command_text, prepare, run_apart

DOC = ROOT / "docs" / "bad-input.md"
#: The memory the table's answers are given on [bytes], whatever this machine has: the answer to a
#: study too large for the memory names it, and the table must not change from machine to machine.
SHOWN_MEMORY = 16 * 2**30

HEAD = """# Bad input: what refloat answers

Every mistake below is answered with one line naming the field, option or file at
fault and how to fix it, exit code 2, and nothing written (no output folder, no
half-written or staging files). A run stopped by Ctrl-C (SIGINT) or SIGTERM says
`error: interrupted` and exits with 130, leaving nothing; of two runs started together
into one `--out`, one writes its result and the other refuses, as into any folder that
holds a result. Each row is a case of `tests/integration/bad_input_cases.py`,
checked by `tests/integration/test_bad_input.py`; this table is generated from the same list by
`python scripts/bad_input_table.py` and shows refloat's actual answers. Files named
in the commands live in a scratch folder: `case.toml` is the `velayudhan2018-250m`
scenario cut to 5 s with the one edit of the "input" column, `sup.fis` the packaged
supervisor (`refloat fis convert velayudhan2018 sup.fis`) edited, `old/` an earlier
result, `afile` a plain file, `mc/` the folder of another Monte Carlo study. The answers are
those of a machine with 16 GiB of memory available (a study is refused when its results would
not fit in the memory of the machine it runs on). The permission cases run as a user, not
root (root may read and write any file), and the signal and concurrent cases as processes of
their own; the status lines a run prints on stderr (its progress) are left out of their answers.

Problems of a scenario *file* are prefixed by the file (`case.toml: ...`); problems
caused by a command-line override are put on the `--set` (or `--mode`) that caused
them. `refloat validate FILE [--set ...] [--mode ...]` lists every problem of a file at
once; `run` and the other commands stop at the first and say how many more there are.

| case | input | command | message | exit code |
|---|---|---|---|---|
"""


def _cell(text):
    return text.replace("|", "\\|")


def answer(case):
    """(one-line output, exit code) of ``case``, run in a scratch folder."""
    from click.testing import CliRunner

    from refloat.apps.cli import main

    import refloat.studies.runner

    if case.how != "cli":  # a process of its own (a user without root's rights, a signal, two runs at once)
        with tempfile.TemporaryDirectory() as folder:
            prepare(case, folder)
            code, answer, _ = run_apart(case, folder)
        return " / ".join(answer.strip().splitlines()), code
    here = os.getcwd()
    with tempfile.TemporaryDirectory() as folder, mock.patch.object(refloat.studies.runner, "available_memory",
                                                                     lambda: SHOWN_MEMORY):
        prepare(case, folder)
        os.chdir(folder)
        try:
            res = CliRunner().invoke(main, list(case.args), prog_name="refloat")
        finally:
            os.chdir(here)
    return " / ".join(res.output.strip().splitlines()), res.exit_code


def table():
    rows = []
    for case in CASES:
        message, code = answer(case)
        rows.append(f"| {case.id} | {_cell(case.what)} | `{command_text(case)}` | {_cell(message)} | {code} |")
    return HEAD + "\n".join(rows) + "\n"


def main(argv):
    text = table()
    if "--check" in argv:
        if DOC.read_text(encoding="utf-8") != text:
            print(f"{DOC} is stale; run python scripts/bad_input_table.py", file=sys.stderr)
            return 1
        return 0
    DOC.write_text(text, encoding="utf-8")
    print(f"wrote {DOC} ({len(CASES)} cases)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
