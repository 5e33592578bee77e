"""The bad-input battery (tests/integration/bad_input_cases.py): exit 2, one line naming the field, no traceback, nothing written.

The same cases make the table of docs/bad-input.md (scripts/bad_input_table.py).
"""

import os
import shutil
import subprocess
from pathlib import Path

import pytest
from bad_input_cases import CASES, command_text, prepare, run_apart, snapshot
from click.testing import CliRunner

from refloat.apps.cli import main

DOC = Path(__file__).resolve().parents[2] / "docs" / "bad-input.md"


IN_PROCESS = [c for c in CASES if c.how == "cli"]
APART = [c for c in CASES if c.how != "cli"]


def _check(case, code, output, before, folder):
    lines = output.strip().splitlines()
    assert code == case.code, output
    assert len(lines) == 1, output
    assert case.expect in lines[0]
    assert "Traceback" not in output
    assert snapshot(folder) == before  # nothing written, nothing left behind (no staging folder either)


def test_at_least_forty_distinct_cases():
    assert len(CASES) >= 40
    assert len({c.id for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", IN_PROCESS, ids=[c.id for c in IN_PROCESS])
def test_bad_input_in_process(case, tmp_path, monkeypatch):
    prepare(case, tmp_path)
    before = snapshot(tmp_path)
    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(main, list(case.args), prog_name="refloat")
    assert not isinstance(res.exception, Exception) or isinstance(res.exception, SystemExit), res.exception
    _check(case, res.exit_code, res.output, before, tmp_path)


@pytest.mark.parametrize("case", [c for c in CASES if c.subprocess], ids=[c.id for c in CASES if c.subprocess])
def test_bad_input_through_the_installed_command(case, tmp_path):
    exe = shutil.which("refloat")
    assert exe is not None, "refloat is not installed in this environment"
    prepare(case, tmp_path)
    before = snapshot(tmp_path)
    proc = subprocess.run([exe, *case.args], cwd=tmp_path, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "COLUMNS": "80"}, check=False)
    assert proc.stdout == ""  # errors go to stderr only
    _check(case, proc.returncode, proc.stderr, before, tmp_path)


@pytest.mark.parametrize("case", APART, ids=[c.id for c in APART])
def test_bad_input_in_a_process_of_its_own(case, tmp_path):
    """Unreadable files and read-only folders as a user meets them, signals, two runs into one folder."""
    prepare(case, tmp_path)
    before = snapshot(tmp_path)
    code, answer, stdout = run_apart(case, tmp_path)
    assert stdout == "" or case.how == "concurrent", stdout
    if case.how == "concurrent":  # the result the other process wrote is all there is (run_apart checked it)
        out = case.args[case.args.index("--out") + 1]
        before = {**before, **{k: v for k, v in snapshot(tmp_path).items() if k == f"{out}/" or k.startswith(f"{out}/")}}
    _check(case, code, answer, before, tmp_path)


def test_the_documented_table_lists_every_case():
    text = DOC.read_text(encoding="utf-8")
    for case in CASES:
        row = next((line for line in text.splitlines() if line.startswith(f"| {case.id} |")), None)
        assert row is not None, f"{case.id} missing from {DOC.name}; run scripts/bad_input_table.py"
        assert f"`{command_text(case)}`" in row
        assert case.expect.replace("|", "\\|") in row
        assert row.rstrip().endswith(f"| {case.code} |")
