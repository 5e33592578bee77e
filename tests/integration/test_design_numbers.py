"""docs/design.md's lift-survey numbers are the survey's recorded output, and the survey prints each row once.

scripts/design_numbers.py rebuilds the survey block of docs/design.md from docs/data/lift-survey.json,
which ``scripts/lift_survey.py --json`` writes; the check here is the cheap one (no lift is simulated).
After a change that moves the survey: python scripts/design_numbers.py --write (it reruns the survey).
"""

from __future__ import annotations

import copy
import importlib.util
import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _script(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


dn = _script("design_numbers")


def test_the_design_doc_survey_block_is_the_recorded_survey(capsys):
    assert dn.main(["--check"]) == 0, capsys.readouterr().out


def test_the_record_is_of_the_printed_command_and_its_counts_are_its_rows():
    record = dn.load_record()
    assert record["command"] == dn.SURVEY
    counted = {}
    for row in record["rows"]:
        counted[row["outcome"]] = counted.get(row["outcome"], 0) + 1
    assert counted == record["counts"]
    lifts, modes = int(dn.SURVEY.split("--lifts")[1].split()[0]), 2
    assert len(record["rows"]) == lifts * modes


def test_the_block_states_the_records_counts_and_moves_with_them():
    record = dn.load_record()
    block = dn.survey_block(record)
    safe = sum(r["outcome"] == "safe" for r in record["rows"])
    assert f"{safe} of {len(record['rows'])} runs are safe" in block
    # one more unsafe lift in the record is a different block, so --check would fail on the old doc
    moved = copy.deepcopy(record)
    row = next(r for r in moved["rows"] if r["outcome"] == "safe")
    row.update(outcome="UNSAFE", verdict="UNSAFE: ascent 0.70 m/s")
    new = dn.survey_block(moved)
    assert new != block and f"{safe - 1} of {len(record['rows'])} runs are safe" in new
    assert row["lift"] in new
    assert dn.rewrite(dn.DESIGN.read_text(encoding="utf-8"), {"survey": new}) != dn.DESIGN.read_text(encoding="utf-8")


def test_outcome_changes_names_the_lift_that_moved():
    record = dn.load_record()
    moved = copy.deepcopy(record)
    row = next(r for r in moved["rows"] if r["outcome"] == "safe")
    row["verdict"] = "UNSAFE: never held the target band"
    assert dn.outcome_changes(record, record) == []
    (change,) = dn.outcome_changes(record, moved)
    assert change.startswith(f"{row['lift']} {row['mode']}: safe -> UNSAFE")


def test_the_survey_prints_each_row_once_and_records_it(monkeypatch, capsys, tmp_path):
    survey = _script("lift_survey")
    summary = {"max_ascent_rate_m_s": 0.41, "max_abs_pitch_deg": 0.2, "overshoot_m": 0.0, "time_to_target_s": 812.0,
               "termination_reason": "end_time", "final_depth_m": 10.1}
    # the verdicts are not what is tested here: no lift is simulated
    monkeypatch.setattr(survey, "run_one", lambda doc, mode, factors: ("safe", "", summary))
    out = tmp_path / "survey.json"
    assert survey.main(["--lifts", "3", "--seed", "4", "--mode", "both", "--json", str(out)]) == 0
    captured = capsys.readouterr()
    rows = [line for line in captured.out.splitlines() if line.startswith("| survey-")]
    assert len(rows) == 6 and len(set(rows)) == 6
    for row in rows:
        assert row not in captured.err
    progress = captured.err.splitlines()
    assert len(progress) == 6 and all(re.match(r"\[\d+/6\] survey-\d{3} (paper|physical): safe$", p) for p in progress)
    record = json.loads(out.read_text(encoding="utf-8"))
    assert record["counts"] == {"safe": 6}
    assert [(r["lift"], r["mode"]) for r in record["rows"]] == [(f"survey-{i:03d}", m) for i in range(3)
                                                                  for m in ("paper", "physical")]
    assert record["rows"][0]["summary"]["final_depth_m"] == 10.1
