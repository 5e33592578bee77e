"""Simulation.run(duration_s=..., output_interval_s=...) end to end, and Result.summary as a table."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import refloat
from refloat.errors import RefloatError
from refloat.result import table as summary_tables
from refloat.scenario import load_scenario, scenario_hash


@pytest.fixture(scope="module")
def scenario():
    return refloat.load_scenario("velayudhan2018-250m").with_values({"simulation.duration_s": 20.0})


@pytest.mark.parametrize("keyword", ["duration_s", "output_interval_s"])
@pytest.mark.parametrize("value, says", [(math.nan, "must be a finite number"), (math.inf, "must be a finite number"),
                                         (-1.0, "input should be greater than 0"), (0.0, "input should be greater than 0"),
                                         (0, "input should be greater than 0")])
def test_a_bad_horizon_or_sampling_is_one_line_naming_the_keyword_before_anything_is_built(scenario, keyword, value, says):
    sim = refloat.Simulation(scenario)
    with pytest.raises(RefloatError) as info:
        sim.run(**{keyword: value})
    message = str(info.value)
    assert message.startswith(f"{keyword}={value!r}: ") and says in message and "\n" not in message
    assert sim._plan is None  # refused before the design and the check


@pytest.mark.parametrize("kw, says", [({"output_interval_s": 0.15}, "output_interval_s=0.15: 0.15 s is not a whole number of "
                                                                  "integration steps (0.1 s)"),
                                      ({"output_interval_s": 0.01}, "output_interval_s=0.01: must be at least the integration step"),
                                      ({"duration_s": 2e6}, "duration_s=2000000.0: input should be less than or equal to 1000000")])
def test_a_sampling_off_the_step_grid_or_an_endless_horizon_is_refused(scenario, kw, says):
    with pytest.raises(RefloatError, match="^" + says.replace("(", r"\(").replace(")", r"\)").replace(".", r"\.")):
        refloat.Simulation(scenario).run(**kw)


@pytest.mark.parametrize("value", [True, "10", None.__class__])
def test_a_horizon_that_is_not_a_number_is_a_type_error(scenario, value):
    with pytest.raises(TypeError, match="^duration_s: expected a number of seconds"):
        refloat.Simulation(scenario).run(duration_s=value)


def test_the_file_refuses_an_interval_the_solver_would_round(tmp_path):
    # the solver writes every round(interval / step) steps: 0.25 s would have been written every 0.2 s
    with pytest.raises(refloat.errors.ScenarioError, match="simulation.output_interval_s: 0.25 s is not a whole number"):
        load_scenario("velayudhan2018-250m").with_values({"simulation.output_interval_s": 0.25})


def test_the_keywords_set_the_series_the_summary_and_the_saved_files(scenario, tmp_path):
    sim = refloat.Simulation(scenario)
    res = sim.run(duration_s=12.0, output_interval_s=0.5)
    assert res.time[-1] == pytest.approx(12.0) and np.diff(res.time) == pytest.approx(np.full(24, 0.5))
    assert res.depth_m.shape == (25,)
    assert (res.scenario.simulation.duration_s, res.scenario.simulation.output_interval_s) == (12.0, 0.5)
    assert sim.scenario is scenario and scenario.simulation.duration_s == 20.0  # for that run only
    assert res.summaries[0]["metrics_sampling"]["output_interval_s"] == pytest.approx(0.5)
    out = res.save(tmp_path / "run", figures=False)
    saved = load_scenario(out / "scenario.toml")
    assert (saved.simulation.duration_s, saved.simulation.output_interval_s) == (12.0, 0.5)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["scenario_hash_sha256"] == scenario_hash(res.scenario) != scenario_hash(scenario)
    rows = (out / "timeseries.csv").read_text().splitlines()
    assert len(rows) == 1 + 25 and rows[2].startswith("0.5,")
    # the plan kept for the scenario's own settings is not replaced by the run's
    assert sim.run().time[-1] == pytest.approx(20.0) and sim.build().scenario is scenario


def test_the_keywords_reach_a_plant_that_is_not_the_plan(scenario):
    res = refloat.Simulation(scenario, actual={"vessel.mass_kg": 9400.0}).run(duration_s=8.0)
    assert res.time[-1] == pytest.approx(8.0) and res.actual == {"vessel.mass_kg": 9400.0}


# --- Result.summary: a table ------------------------------------------------------------------


def _check_table(table, res):
    assert len(table) == 3
    np.testing.assert_array_equal(np.asarray(table["seed"]), [4, 5, 6])
    np.testing.assert_allclose(np.asarray(table["end_time_s"], dtype=float), res.end_time)
    for i in range(3):  # an integer picks run i's row, exactly as the list held it
        assert table[i] == res.summaries[i]
    assert table[1]["time_to_target_s"] is None  # 20 s on the seabed: never at the target


def test_the_summary_is_a_record_array_without_pandas(scenario, monkeypatch):
    res = refloat.Simulation(scenario).run(3, seeds=[4, 5, 6])

    def no_pandas(name, *args, **kwargs):
        raise ImportError(name)

    monkeypatch.setattr(summary_tables, "lazy_import", no_pandas)
    table = res.summary
    assert isinstance(table, np.recarray)
    assert table["end_time_s"].dtype == float and table["seed"].dtype == np.int64
    assert table["termination_reason"].tolist() == ["end_time"] * 3 and table.termination_reason[0] == "end_time"
    _check_table(table, res)


def test_the_summary_is_a_dataframe_with_pandas(scenario):
    pd = pytest.importorskip("pandas")
    res = refloat.Simulation(scenario).run(3, seeds=[4, 5, 6])
    table = res.summary
    assert isinstance(table, pd.DataFrame) and table.index.name == "run"
    assert table.loc[2, "seed"] == 6 and list(table.columns) == list(res.summaries[0])
    assert type(table[["seed"]]) is pd.DataFrame  # a selection is a plain frame
    _check_table(table, res)


def test_a_saved_result_reads_back_the_same_table(scenario, tmp_path):
    res = refloat.Simulation(scenario).run()
    saved = refloat.load_result(res.save(tmp_path / "run", figures=False))
    assert saved.summaries == res.summaries and saved.summary[0] == res.summary[0]
    assert len(saved.summary) == 1 and list(np.asarray(saved.summary["seed"])) == [scenario.simulation.seed]
