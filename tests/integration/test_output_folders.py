"""Where the commands write by default, what a sweep prints, and which plan warnings a run shows, end to end.

Every command that runs a scenario writes under ``results/``, in a folder named after what
the user gave (a file's stem, a packaged name, a results folder); a sweep prints one row per
point, not a table pooled over plans; a warning appears where it applies.
"""

import json
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from refloat.apps.cli import main
from refloat.scenario import packaged_text

BOX = Path(__file__).resolve().parents[2] / "examples" / "lifts" / "box-2t5-40m-sand.toml"


@pytest.fixture
def runner():
    return CliRunner()


def _my_file(folder, duration=5.0, name="my.toml"):
    """A plan begun from the packaged 300 m pontoon: its ``name`` field is still ``velayudhan2018-300m``."""
    text = packaged_text("velayudhan2018-300m").replace("duration_s = 2000.0", f"duration_s = {duration}")
    assert 'name = "velayudhan2018-300m"' in text
    path = Path(folder) / name
    path.write_text(text)
    return path


def _ok(res):
    assert res.exit_code == 0, res.output
    return res


def test_every_default_output_is_under_results_and_named_after_the_file(runner, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _my_file(tmp_path)
    quick = ("--no-figures",)
    _ok(runner.invoke(main, ["run", "my.toml", *quick]))
    _ok(runner.invoke(main, ["compare", "my.toml"]))
    _ok(runner.invoke(main, ["montecarlo", "my.toml", "--runs", "2", *quick]))
    _ok(runner.invoke(main, ["sweep", "my.toml", "--set", "bags.count=6,7", *quick]))
    _ok(runner.invoke(main, ["faults", "my.toml", "--controllers", "pid", "--kinds", "bag_leak", "--moments", "breakout",
                             *quick]))
    _ok(runner.invoke(main, ["report", "my.toml", "--skip", "compare,faults,montecarlo,weight"]))
    _ok(runner.invoke(main, ["report", "results/my-paper-supervisor"]))  # a folder: named after the folder
    _ok(runner.invoke(main, ["run", "velayudhan2018-250m", "--set", "simulation.duration_s=5", *quick]))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["my.toml", "results"]  # nothing beside results/
    made = sorted(p.name for p in (tmp_path / "results").iterdir())
    assert not [m for m in made if "velayudhan2018-300m" in m], made  # the file's name field names nothing
    assert {"my-paper-supervisor", "compare-my-paper", "montecarlo-my-paper", "faults-my", "report-my.html",
            "report-my-paper-supervisor.html"} <= set(made), made
    sweeps = [m for m in made if m.startswith("sweep-my-paper-")]
    assert len(sweeps) == 1 and re.fullmatch(r"[0-9a-f]{8}", sweeps[0].rsplit("-", 1)[1]), made
    packaged = [m for m in made if m.startswith("velayudhan2018-250m-paper-supervisor-")]  # a packaged name as it is
    assert len(packaged) == 1, made
    assert len(made) == 8, made
    assert json.loads((tmp_path / "results" / "montecarlo-my-paper" / "risk.json").read_text())["n_runs"] == 2


def test_a_default_study_folder_is_never_silently_replaced(runner, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _my_file(tmp_path)
    cmd = ["montecarlo", "my.toml", "--runs", "2", "--no-figures"]
    _ok(runner.invoke(main, cmd))
    assert "(0 computed, 2 reused)" in _ok(runner.invoke(main, cmd)).output  # the same study resumes
    risk = tmp_path / "results" / "montecarlo-my-paper" / "risk.json"
    before = risk.read_bytes()
    res = runner.invoke(main, [*cmd, "--seed", "5"])
    assert res.exit_code == 2 and "results/montecarlo-my-paper" in res.output and "--overwrite" in res.output
    assert risk.read_bytes() == before
    assert "(2 computed, 0 reused)" in _ok(runner.invoke(main, [*cmd, "--seed", "5", "--overwrite"])).output
    # another mode is another study, in a folder of its own
    _ok(runner.invoke(main, [*cmd, "--mode", "physical"]))
    assert (tmp_path / "results" / "montecarlo-my-physical" / "risk.json").is_file()


def test_sweep_prints_one_row_per_point_and_the_time_report_md_gives(runner, tmp_path):
    out = tmp_path / "sw"
    res = _ok(runner.invoke(main, ["sweep", str(_my_file(tmp_path, duration=150.0)), "--set", "bags.count=6,7",
                                   "--set", "seabed.breakout_factor=0.25,0.3", "--out", str(out), "--no-figures"]))
    stdout = res.stdout
    risk = json.loads((out / "risk.json").read_text())
    lines = stdout.splitlines()
    header = next(i for i, line in enumerate(lines) if line.split()[:1] == ["point"])
    assert lines[header].split()[:3] == ["point", "bags.count", "seabed.breakout_factor"]
    rows = [line.split() for line in lines[header + 1:] if line.strip()]
    assert len(rows) == len(risk["points"]) == 4  # one row per point, and nothing pooled after them
    outcomes = set()
    for row, point in zip(rows, risk["points"]):
        f = point["failures"]["any_failure"]
        assert int(row[0]) == point["point"]
        assert int(row[1]) == point["values"]["bags.count"]
        assert float(row[2]) == pytest.approx(point["values"]["seabed.breakout_factor"])
        assert int(row[3]) == point["n_runs"] and int(row[4]) == f["count"]
        assert float(row[5]) == pytest.approx(100 * f["probability"], abs=0.05)
        lo, hi = (float(x) for x in re.search(r"\[([\d.]+), ([\d.]+)\] %", " ".join(row)).groups())
        assert (lo, hi) == pytest.approx((100 * f["wilson95"][0], 100 * f["wilson95"][1]), abs=0.05)
        outcomes.add(f["count"])
    assert not any(line.split()[:1] == ["any_failure"] for line in lines)  # no table pooled over the four plans
    # the study's time is one measurement: stdout and report.md say the same number under the same words
    timing = re.compile(r"computed (\d+) runs in ([\d.]+) s")
    said = timing.search(stdout)
    assert said is not None, stdout
    assert said.groups() == timing.search((out / "report.md").read_text()).groups()
    assert float(said.group(2)) == pytest.approx(risk["timing"]["elapsed_s"], abs=0.05)


def _warnings(res):
    return [line for line in res.stderr.splitlines() if line.startswith("warning: ")]


def test_physical_runs_warn_only_where_the_warning_applies(runner, tmp_path):
    quick = ("--no-figures", "--set", "simulation.duration_s=5")
    # the packaged pontoon in physical mode: its 20 cm valves are the ones the default lag is documented for,
    # and its SMC is designed on its own [hydrodynamics]
    res = _ok(runner.invoke(main, ["run", "velayudhan2018-250m", "--mode", "physical", "--out", str(tmp_path / "p"),
                                   *quick]))
    assert not [w for w in _warnings(res) if "time_constant_s" in w or "hydrodynamics" in w], res.stderr
    # ... swept to 15 cm valves, the lag is another valve's: said once, for those points only
    res = _ok(runner.invoke(main, ["sweep", str(_my_file(tmp_path)), "--mode", "physical", "--set", "bags.count=6,7",
                                   "--set", "physical.valves.diameter_m=0.15,0.2", "--out", str(tmp_path / "s"),
                                   "--no-figures"]))
    lag = [w for w in _warnings(res) if "time_constant_s" in w]
    assert len(lag) == 1 and "15 cm" in lag[0], res.stderr
    assert lag[0].startswith("warning: 2 of 4 points (physical.valves.diameter_m=0.15): "), res.stderr
    # a hull of L/B 1.67 on the pontoon's paper-mode derivatives: a paper-mode warning, not a physical-mode one
    paper = _ok(runner.invoke(main, ["run", str(BOX), "--out", str(tmp_path / "bp"), *quick]))
    assert [w for w in _warnings(paper) if w.startswith("warning: hydrodynamics:")], paper.stderr
    physical = _ok(runner.invoke(main, ["run", str(BOX), "--mode", "physical", "--out", str(tmp_path / "bq"), *quick]))
    assert not [w for w in _warnings(physical) if "hydrodynamics" in w], physical.stderr
    # its valves are sized from the plan, not the pontoon's: the lag warning applies, once for a whole sweep
    res = _ok(runner.invoke(main, ["sweep", str(BOX), "--mode", "physical", "--set", "simulation.duration_s=5",
                                   "--set", "bags.count=2,3", "--out", str(tmp_path / "bs"), "--no-figures"]))
    lag = [w for w in _warnings(res) if "time_constant_s" in w]
    assert len(lag) == 1 and lag[0].startswith("warning: all 2 points: "), res.stderr
