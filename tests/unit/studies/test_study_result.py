"""run_study -> StudyResult: the Python entry point of ``refloat montecarlo``, in memory or on disk."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

pd = pytest.importorskip("pandas")
pytest.importorskip("pyarrow")

from refloat.errors import RefloatError  # noqa: E402
from refloat.scenario import Scenario, packaged_text  # noqa: E402
from refloat.studies.plan import montecarlo_plan, sweep_plan  # noqa: E402
from refloat.studies.result import StudyResult  # noqa: E402
from refloat.studies.risk import wilson_interval  # noqa: E402
from refloat.studies.runner import run_study  # noqa: E402

TABLE = {
    "seabed.breakout_factor": {"dist": "uniform", "low": 0.25, "high": 0.45},
    "bags.lift_x_m": {"dist": "normal", "mean": 0.10, "sd": 0.05},
}


def _scenario(duration=150.0):
    data = tomllib.loads(packaged_text("velayudhan2018-250m"))
    data["simulation"]["duration_s"] = duration  # breakout at ~100 s, then the runs differ in ascent and pitch
    data["uncertainty"] = TABLE
    return Scenario.from_dict(data, "velayudhan2018-250m")


@pytest.fixture(scope="module")
def studies(tmp_path_factory):
    """The same 8-run study in memory and in a folder."""
    plan = montecarlo_plan(_scenario(), 8, 31)
    out = tmp_path_factory.mktemp("study") / "disk"
    return plan, run_study(plan), run_study(plan, out_dir=out, figures=True), out


def test_in_memory_and_on_disk_give_the_same_runs(studies, tmp_path, monkeypatch):
    plan, memory, disk, out = studies
    assert isinstance(memory, StudyResult) and (memory.n_runs, memory.computed, memory.reused) == (8, 8, 0)
    assert memory.termination_reason == tuple(memory.runs["termination_reason"]) and len(memory.termination_reason) == 8
    frame = memory.to_pandas()
    assert list(frame["run"]) == list(range(8)) and frame["bags.lift_x_m"].nunique() == 8
    pd.testing.assert_frame_equal(frame, disk.to_pandas())
    pd.testing.assert_frame_equal(frame, pd.read_parquet(out / "runs.parquet"))
    np.testing.assert_array_equal(memory.depth_m, disk.depth_m)
    assert memory.failures == disk.failures == json.loads((out / "risk.json").read_text())["failures"]
    # to_pandas is a copy: changing it leaves the result alone
    frame.loc[0, "max_ascent_rate_m_s"] = -1.0
    assert memory.runs.loc[0, "max_ascent_rate_m_s"] != -1.0
    # a study without a folder writes nothing
    monkeypatch.chdir(tmp_path)
    run_study(plan, batch_size=3)
    assert list(tmp_path.iterdir()) == []


def test_risk_table_is_the_wilson_table(studies):
    _, memory, _, _ = studies
    table = memory.risk_table()
    runs = memory.runs
    k = int((runs["max_abs_pitch_deg"] > memory.scenario.simulation.pitch_limit_deg).sum())
    row = table.loc["pitch_above_limit"]
    assert row["count"] == k and row["probability"] == pytest.approx(k / 8)
    assert (row["wilson95_low"], row["wilson95_high"]) == pytest.approx(wilson_interval(k, 8), abs=1e-15)
    assert table.loc["any_failure", "count"] >= table["count"].drop("any_failure").max()


def test_save_writes_the_files_of_refloat_montecarlo(studies, tmp_path):
    _, memory, _, out = studies
    saved = memory.save(tmp_path / "saved")
    # the same files as the study folder, without the resumable chunks
    assert sorted(p.name for p in saved.iterdir()) == sorted(p.name for p in out.iterdir() if p.name != "chunks")
    assert {"runs.parquet", "runs.csv", "fan.csv", "risk.json", "report.md", "study.json", "fan.png"} <= {p.name for p in saved.iterdir()}
    pd.testing.assert_frame_equal(pd.read_parquet(saved / "runs.parquet"), pd.read_parquet(out / "runs.parquet"))
    assert json.loads((saved / "study.json").read_text()) == json.loads((out / "study.json").read_text())
    fan = pd.read_csv(saved / "fan.csv")
    np.testing.assert_allclose(fan["depth_median_m"], np.median(memory.depth_m.astype(float), axis=0), rtol=0, atol=1e-9)
    assert "![fan](fan.png)" in (saved / "report.md").read_text()
    # saving again into the same study's folder replaces its files
    assert memory.save(saved, figures=False) == saved
    # a folder that holds another study, or anything else, is refused unless overwrite
    other = montecarlo_plan(_scenario(), 8, 32)
    (tmp_path / "other" / "chunks").mkdir(parents=True)
    (tmp_path / "other" / "chunks" / "chunk-0-8.parquet").write_bytes(b"another study's runs")
    (tmp_path / "other" / "study.json").write_text(json.dumps(other.describe()))
    with pytest.raises(RefloatError, match=r"holds a different study \(velayudhan2018-250m, 8 runs, seed 32\); .*overwrite=True"):
        memory.save(tmp_path / "other")
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "todo.txt").write_text("mine")
    with pytest.raises(RefloatError, match="exists and is not empty"):
        memory.save(tmp_path / "notes")
    memory.save(tmp_path / "other", figures=False, overwrite=True)
    assert not (tmp_path / "other" / "chunks").exists()  # nothing of the other study is left to be resumed
    assert json.loads((tmp_path / "other" / "study.json").read_text())["seed"] == 31


def test_plot_returns_figures_drawn_from_the_runs(studies):
    import matplotlib.figure

    _, memory, _, _ = studies
    fig = memory.plot()
    assert isinstance(fig, matplotlib.figure.Figure)
    assert fig._repr_png_()[:8] == b"\x89PNG\r\n\x1a\n"  # what a notebook displays
    median = [ln for ln in fig.axes[0].get_lines() if ln.get_label() == "median"][0]
    np.testing.assert_allclose(median.get_xdata(), memory.time)
    np.testing.assert_allclose(median.get_ydata(), np.median(memory.depth_m.astype(float), axis=0), rtol=0, atol=1e-9)
    # on the caller's axes
    own = matplotlib.figure.Figure()
    ax = own.subplots()
    assert memory.plot("fan", ax=ax) is own and ax.get_ylabel() == "Depth [m]"
    hist = memory.plot("histograms")
    assert len(hist.axes) == 4 and hist.axes[0].get_xlabel().startswith("Largest ascent rate")
    assert set(memory.figures()) <= {"fan", "histograms", "sensitivity"} and "fan" in memory.figures()
    with pytest.raises(ValueError, match="kind: unknown plot 'pie'"):
        memory.plot("pie")


def test_run_study_takes_a_scenario_file_or_a_plan(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(packaged_text("velayudhan2018-250m").replace("duration_s = 2000.0", "duration_s = 20.0"))
    res = run_study(path, 2, seed=5)
    assert res.plan.seed == 5 and res.n_runs == 2 and res.plan.kind == "montecarlo"
    sweep = sweep_plan(_scenario(duration=20.0), {"bags.lift_x_m": [0.0, 0.2]})
    res = run_study(sweep)
    assert list(res.runs["bags.lift_x_m"]) == [0.0, 0.2] and [p["values"] for p in res.risk["points"]] == [
        {"bags.lift_x_m": 0.0}, {"bags.lift_x_m": 0.2}]
    with pytest.raises(RefloatError, match="^n_runs: the StudyPlan already fixes it"):
        run_study(sweep, 3)
    with pytest.raises(TypeError):
        run_study(sweep, outdir=tmp_path)  # unknown keywords are refused


def test_the_python_example_of_docs_montecarlo_runs_as_written(tmp_path, monkeypatch, capsys):
    from pathlib import Path

    text = (Path(__file__).resolve().parents[3] / "docs" / "montecarlo.md").read_text(encoding="utf-8")
    section = text.split("## From Python: `run_study` -> `StudyResult`", 1)[1]
    code = section.split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "docs/montecarlo.md", "exec"), {})
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].startswith("{'count': ") and "'wilson95': [" in printed[0]
    assert (tmp_path / "study-250m" / "risk.json").is_file() and not (tmp_path / "study-250m" / "chunks").exists()


def test_worker_processes_start_after_the_loop_ran_in_this_process():
    """A forked child of a process whose compiled loop has started its OpenMP threads aborts;
    the workers are started by a forkserver, so a study after a run in the same process works."""
    import refloat

    sc = refloat.load_scenario("velayudhan2018-250m").with_values({"simulation.duration_s": 30.0})
    refloat.Simulation(sc).run()
    study = refloat.run_study(sc, n_runs=4, seed=1, workers=2, figures=False)
    assert len(study.summary) == 4
    assert set(study.termination_reason) == {"end_time"}
