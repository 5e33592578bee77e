"""``refloat faults`` end to end through the installed command: a small subset of the battery.

Two fault kinds at two moments under two controllers, on the pontoon cut to 600 s: the table's
columns, the JSON (rows, definitions, rules), the figures, the manifest, and the refusal of an
existing --out. The reference row must be the run ``refloat run --mode physical`` gives (a
battery's batch changes nothing in a run).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from refloat.simulation import Simulation
from refloat.scenario import load_scenario

ARGS = ["velayudhan2018-250m", "--set", "simulation.duration_s=600", "--kinds", "bag_leak,control_loss",
        "--moments", "breakout,mid_ascent", "--controllers", "supervisor,pid"]


def _refloat():
    exe = shutil.which("refloat") or str(Path(sys.executable).with_name("refloat"))
    assert Path(exe).exists(), "refloat is not installed in this environment"
    return exe


@pytest.fixture(scope="module")
def battery(tmp_path_factory):
    folder = tmp_path_factory.mktemp("faults")
    proc = subprocess.run([_refloat(), "faults", *ARGS, "--out", "out"], cwd=folder, capture_output=True, text=True,
                          timeout=600, env={**os.environ, "COLUMNS": "100"}, check=False)
    assert proc.returncode == 0, proc.stderr
    return folder, proc


def test_writes_the_table_json_figures_and_manifest(battery):
    folder, proc = battery
    out = folder / "out"
    assert sorted(p.name for p in out.iterdir()) == ["battery.json", "battery.md", "figures", "manifest.json", "scenario.toml"]
    assert sorted(p.name for p in (out / "figures").iterdir()) == ["F1-bag-tear-or-leak.png", "F8-control-loss.png"]
    for png in (out / "figures").iterdir():
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the paper-mode file is run in physical mode, and says so
    assert "runs it in physical mode" in proc.stderr
    assert "| fault | moment | supervisor | pid |" in proc.stdout
    manifest = json.loads((out / "manifest.json").read_text())
    for name, digest in manifest["files"].items():
        assert hashlib.sha256((out / name).read_bytes()).hexdigest() == digest, name
    assert manifest["mode"] == "physical" and manifest["converted_from_paper"] is True
    assert manifest["n_runs"] == (2 * 2 + 1) * 2 and manifest["command"].startswith("refloat faults")
    assert len(manifest["scenario_hash_sha256"]) == 64 and manifest["seed"] == 0
    assert [p.name for p in folder.iterdir() if p.name.startswith(".")] == []  # no staging left behind


def test_table_columns_and_rows(battery):
    folder, _ = battery
    md = (folder / "out" / "battery.md").read_text()
    header = ("| fault | moment | controller | termination | ascent [m/s] | pitch [deg] | overshoot [m] | broached | "
              "resank | impact [m/s] | at surface [s] | gas lost [kg] | started [s] | sank [m] | on target [s] |")
    assert header in md
    table = md[md.index(header):].splitlines()[2:]
    assert len([line for line in table if line.startswith("| ")]) == 10
    doc = json.loads((folder / "out" / "battery.json").read_text())
    assert len(doc["rows"]) == 10 and doc["controllers"] == ["supervisor", "pid"]
    for row in doc["rows"]:
        assert set(row) == set(doc["columns"]) | {"outcome"}
    assert {r["fault"] for r in doc["rows"]} == {"none", "bag_leak", "control_loss"}
    ref = next(r for r in doc["rows"] if r["fault"] == "none" and r["controller"] == "supervisor")
    # the fault-free supervisor neither lands back nor breaks a limit in its first 600 s
    assert ref["impact_speed_m_s"] is None and ref["impact_limit_held"] is None and ref["resank"] is False
    assert ref["outcome"] in ("ok", "T")
    assert doc["rules"]["mid_ascent_depth_m"]["value"] == pytest.approx(130.0)
    assert {c["label"] for c in doc["cases"]} == {"bag_leak@breakout", "bag_leak@mid_ascent", "control_loss@breakout",
                                                 "control_loss@mid_ascent"}


def test_faults_start_when_their_moment_comes(battery):
    folder, _ = battery
    doc = json.loads((folder / "out" / "battery.json").read_text())
    dt = 0.1  # the pontoon's integration step [s]
    for row in doc["rows"]:
        if row["fault"] == "none":
            assert row["started_s"] is None
        elif row["moment"] == "breakout":
            assert row["started_s"] == pytest.approx(row["breakout_time_s"] + doc["rules"]["breakout_delay_s"]["value"],
                                                     abs=dt + 1e-9)
        elif row["started_s"] is not None:  # the first upward crossing of 130 m comes after the breakout
            assert row["started_s"] > row["breakout_time_s"]


def test_the_reference_is_the_single_run(battery):
    folder, _ = battery
    doc = json.loads((folder / "out" / "battery.json").read_text())
    sc = load_scenario("velayudhan2018-250m", {"mode": "physical", "simulation": {"duration_s": 600.0}})
    for kind in ("supervisor", "pid"):
        single = Simulation(sc, kind).run().summary[0]
        row = next(r for r in doc["rows"] if r["fault"] == "none" and r["controller"] == kind)
        assert row["termination_reason"] == single["termination_reason"]
        for key in ("max_ascent_rate_m_s", "max_abs_pitch_deg", "breakout_time_s", "final_depth_m"):
            assert row[key] == pytest.approx(single[key], rel=1e-12, abs=1e-12), key


def test_an_existing_result_is_never_replaced(battery):
    folder, _ = battery
    before = {p: p.read_bytes() for p in (folder / "out").rglob("*") if p.is_file()}
    proc = subprocess.run([_refloat(), "faults", *ARGS, "--out", "out"], cwd=folder, capture_output=True, text=True,
                          timeout=120, check=False)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "error: --out out: folder exists and is not empty; choose another --out or add --overwrite to replace its results"]
    assert {p: p.read_bytes() for p in (folder / "out").rglob("*") if p.is_file()} == before
