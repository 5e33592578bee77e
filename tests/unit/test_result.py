"""Simulation -> Result: named series against analytic values, the table and files agreeing, bad input refused."""

from __future__ import annotations

import csv
import json
import sys

import numpy as np
import pytest

import refloat
from refloat.errors import RefloatError
from refloat.contracts.measurement import MEASUREMENT_NAMES
from refloat.result import CSV_COLUMNS


@pytest.fixture(scope="module")
def short():
    """The paper's pontoon, 20 s on the seabed (the bags cannot lift it that soon)."""
    return refloat.load_scenario("velayudhan2018-250m").with_values({"simulation.duration_s": 20.0})


@pytest.fixture(scope="module")
def result(short):
    return refloat.Simulation(short).run()


class ConstantInflow:
    """A Python controller: a fixed inflow at local pressure, purge valves shut."""

    sample_time = 1.0

    def __init__(self, inflow_m3_s):
        self.inflow = inflow_m3_s
        self.seen = set()

    def reset(self, n_runs):
        self.n_runs = n_runs

    def step(self, t, measurement):
        self.seen |= set(measurement)
        return np.tile([self.inflow, 0.0], (self.n_runs, 1))


def test_a_python_controller_fills_the_bags_as_the_analytic_integral(short):
    # held by the seabed at a fixed depth, the paper's gas volume at local pressure grows by the
    # commanded inflow only: V(t) = q t (V(0) = 0), which RK4 integrates exactly (to round-off)
    ctrl = ConstantInflow(0.05)
    res = refloat.Simulation(short, controller=ctrl).run()
    assert res.controller == "ConstantInflow"
    assert ctrl.seen == set(MEASUREMENT_NAMES)
    assert np.all(res.attached == 1.0)
    np.testing.assert_allclose(res.gas_volume_m3, 0.05 * res.time, rtol=1e-12, atol=1e-12)
    # the commands held over each step; the last sample is the end time, where nothing is commanded any more
    np.testing.assert_allclose(res.fill_rate_m3_s[:-1], 0.05, rtol=1e-12)
    np.testing.assert_allclose(res.depth_m, 250.0, rtol=0, atol=0)


def test_single_run_drops_the_run_axis_and_a_batch_keeps_it(short, result):
    n_out = len(result.time)
    assert result.n_runs == 1 and result.depth_m.shape == (n_out,) and result["pitch_deg"].shape == (n_out,)
    assert isinstance(result.termination_reason, str) and result.termination_reason == "end_time"
    assert len(result.summary) == 1 and result.summary[0]["seed"] == short.simulation.seed
    batch = refloat.Simulation(short).run(n_runs=3, seeds=[4, 5, 6])
    assert batch.depth_m.shape == (3, n_out) and batch.termination_reason == ("end_time",) * 3
    assert [row["seed"] for row in batch.summaries] == [4, 5, 6] and batch.seeds == (4, 5, 6)
    # paper mode has no random streams: the seeds change nothing
    np.testing.assert_array_equal(batch.gas_volume_m3, np.broadcast_to(result.gas_volume_m3, (3, n_out)))


def test_named_series_are_the_states_in_the_units_of_their_names(result):
    sim = result.run_result.simulation
    state = dict(zip(sim.state_names, np.moveaxis(sim.states[0], -1, 0)))
    np.testing.assert_array_equal(result.depth_m, state["depth"])
    np.testing.assert_allclose(result.pitch_deg, np.degrees(state["theta"]), rtol=1e-15)
    np.testing.assert_allclose(result.pitch_rate_deg_s, np.degrees(state["q"]), rtol=1e-15)
    np.testing.assert_allclose(result.height_above_seabed_m, result.scenario.site.water_depth_m - state["depth"])
    np.testing.assert_allclose(result.net_flow_m3_s, result.fill_rate_m3_s - result.purge_rate_m3_s)
    assert set(CSV_COLUMNS[1:]) <= set(result.names)
    assert all(name == name.lower() and " " not in name for name in result.names)


def test_to_pandas_holds_the_rows_that_save_writes(result, tmp_path):
    table = result.to_pandas()
    assert list(table.columns[:2]) == ["run", "time_s"] and list(table.columns[2:]) == list(result.names)
    out = result.save(tmp_path / "run", figures=False)
    with open(out / "timeseries.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == CSV_COLUMNS
    written = np.array(rows[1:], dtype=float)
    assert len(written) == len(table)
    # the file holds 6 significant digits
    for j, name in enumerate(CSV_COLUMNS):
        np.testing.assert_allclose(written[:, j], table[name].to_numpy(), rtol=5e-6, atol=1e-12, err_msg=name)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["max_ascent_rate_m_s"] == result.summary[0]["max_ascent_rate_m_s"]
    assert summary["controller"] == result.controller == "supervisor"


def test_save_refuses_an_earlier_result_unless_asked(result, tmp_path):
    out = result.save(tmp_path / "run", figures=False)
    before = (out / "manifest.json").read_text()
    with pytest.raises(RefloatError, match=r"not empty.*overwrite=True"):
        result.save(out, figures=False)
    assert (out / "manifest.json").read_text() == before
    result.save(out, overwrite=True, figures=False)
    assert json.loads((out / "manifest.json").read_text())["files"].keys() >= {"timeseries.csv", "summary.json"}


def test_save_writes_the_chosen_run_of_a_batch_with_its_seed(short, tmp_path):
    batch = refloat.Simulation(short).run(n_runs=2, seeds=[11, 12])
    out = batch.save(tmp_path / "second", run=1, figures=False)
    assert json.loads((out / "manifest.json").read_text())["seed"] == 12
    with open(out / "timeseries.csv", newline="") as f:
        assert len(list(csv.reader(f))) == len(batch.time) + 1  # header + the run's rows
    with pytest.raises(RefloatError, match="run: 2 is not a run"):
        batch.save(tmp_path / "third", run=2)
    assert not (tmp_path / "third").exists()


def test_plot_returns_a_figure_with_one_axes_per_name_and_one_line_per_run(short, result):
    fig = result.plot("depth_m", "pitch_deg")
    assert len(fig.axes) == 2 and fig.axes[0].get_ylabel() == "depth [m]"
    assert [len(ax.lines) for ax in fig.axes] == [1, 1]
    np.testing.assert_array_equal(fig.axes[0].lines[0].get_ydata(), result.depth_m)
    batch = refloat.Simulation(short).run(n_runs=2, seeds=[1, 2])
    from matplotlib.figure import Figure

    ax = Figure().subplots()
    assert batch.plot("depth_m", "gas_volume_m3", ax=ax) is ax.figure and len(ax.lines) == 4
    with pytest.raises(KeyError, match="did you mean 'depth_m'"):
        result.plot("depth")
    with pytest.raises(ValueError, match="ax: 1 Axes for 2 series"):
        result.plot("depth_m", "pitch_deg", ax=[ax])


def test_an_unknown_series_name_suggests_the_closest(result):
    with pytest.raises(KeyError, match="did you mean 'pitch_deg'"):
        result.series("pitch_degs")
    with pytest.raises(AttributeError, match="Result.names"):
        result.no_such_series_m


def test_to_pandas_without_pandas_says_how_to_install_it(result, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match=r"pip install pandas"):
        result.to_pandas()


@pytest.mark.parametrize("kwargs, error, message", [
    ({"n_runs": 2, "seeds": [1, 2, 3]}, RefloatError, r"seeds: 3 seed\(s\) for n_runs=2"),
    ({"n_runs": 0}, RefloatError, "n_runs: 0 runs; give 1 or more"),
    ({"n_runs": 2.0}, TypeError, "n_runs: expected a whole number"),
    ({"seeds": [-1]}, RefloatError, r"seeds\[0\]: -1 is not a whole number >= 0"),
    ({"seeds": 7}, TypeError, "seeds: expected a sequence"),
])
def test_run_refuses_bad_counts_and_seeds_before_running(short, kwargs, error, message):
    with pytest.raises(error, match=message):
        refloat.Simulation(short).run(**kwargs)


@pytest.mark.parametrize("args, kwargs, error, message", [
    ((42,), {}, TypeError, "scenario: expected a Scenario"),
    (("velayudhan2018-25m",), {}, RefloatError, "did you mean 'velayudhan2018-250m'"),
    (("velayudhan2018-250m",), {"controller": "supervsor"}, RefloatError, "did you mean 'supervisor'"),
    (("velayudhan2018-250m",), {"controller": object()}, TypeError, "lacks reset, step, sample_time"),
    (("velayudhan2018-250m",), {"mode": "paperr"}, RefloatError, "mode: unknown mode 'paperr'"),
])
def test_simulation_refuses_bad_arguments_in_one_line(args, kwargs, error, message):
    with pytest.raises(error, match=message) as info:
        refloat.Simulation(*args, **kwargs)
    assert "\n" not in str(info.value)


def test_simulation_takes_a_name_and_applies_the_mode(short):
    sim = refloat.Simulation("velayudhan2018-250m", mode="physical")
    assert sim.scenario.mode == "physical" and sim.scenario.name == "velayudhan2018-250m"
    assert refloat.Simulation(short).scenario is short


def test_physical_mode_names_each_bag_and_its_runs_differ_by_seed_only(short):
    res = refloat.Simulation(short, mode="physical").run(n_runs=3, seeds=[1, 2, 1])
    n_bags = short.bags.count
    per_bag = [f"gas_mass_bag{j}_kg" for j in range(1, n_bags + 1)]
    assert set(per_bag) | {f"valve_opening_bag{j}" for j in range(1, n_bags + 1)} <= set(res.names)
    assert {"supply_gas_kg", "gas_injected_kg", "breakout_progress", "surge_velocity_m_s"} <= set(res.names)
    # the summary's gas in the bags (from the final state) is the sum of the per-bag series
    for i, row in enumerate(res.summaries):
        assert row["gas_in_bags_kg"] == pytest.approx(sum(res.series(n, i)[-1] for n in per_bag), rel=1e-12)
    # the seeds drive the sensor noise the supervisor reads: the same seed gives the same run
    np.testing.assert_array_equal(res.fuzzy_u[0], res.fuzzy_u[2])
    assert np.abs(res.fuzzy_u[0] - res.fuzzy_u[1]).max() > 0.0


# --- reading a saved result back, and the plan functions at the top level ---------------------


def test_load_result_reads_back_what_save_wrote(short, tmp_path):
    """The summary exactly, the series of timeseries.csv to their 6 digits, the plan and the seed."""
    res = refloat.Simulation(short).run(2, seeds=[5, 9])
    out = res.save(tmp_path / "run", run=1, figures=False)
    saved = refloat.load_result(out)
    assert saved.summaries == [res.summaries[1]]  # every metric, None where undefined, and the run's seed
    assert saved.seed == 9 and saved.controller == res.controller and saved.termination_reason == res.termination_reason[1]
    assert saved.scenario == res.scenario and saved.n_runs == 1 and saved.actual == {}
    assert saved.names == CSV_COLUMNS[1:]
    np.testing.assert_allclose(saved.time, res.time, rtol=1e-6)
    np.testing.assert_allclose(saved.depth_m, res.series("depth_m", 1), rtol=1e-5)
    assert saved["pitch_deg"] is saved.pitch_deg and saved.end_time == res.end_time[1]
    with pytest.raises(KeyError, match="did you mean 'depth_m'"):
        saved.series("depth")
    pd = pytest.importorskip("pandas")
    assert list(saved.to_pandas().columns) == ["run", "time_s", *CSV_COLUMNS[1:]] and isinstance(saved.to_pandas(), pd.DataFrame)


def test_load_result_refuses_what_is_not_one_saved_run_in_one_line(result, tmp_path):
    out = result.save(tmp_path / "run", figures=False)
    for path, message in [(tmp_path / "nothing", "not a folder"), (tmp_path, "no manifest.json")]:
        with pytest.raises(RefloatError, match=message) as err:
            refloat.load_result(path)
        assert "\n" not in str(err.value) and "Result.save wrote" in str(err.value)
    with (out / "timeseries.csv").open("a") as fh:  # edited since refloat wrote it
        fh.write("1,2,3\n")
    with pytest.raises(RefloatError, match=r"timeseries.csv: changed since refloat wrote it"):
        refloat.load_result(out)
    manifest = json.loads((out / "manifest.json").read_text())
    (out / "manifest.json").write_text(json.dumps({**manifest, "kind": "montecarlo"}))
    with pytest.raises(RefloatError, match="holds a 'montecarlo' result, not one run"):
        refloat.load_result(out)


def test_the_plan_functions_are_the_librarys_at_the_top_level(short, tmp_path):
    from refloat.plan.check import check_plan
    from refloat.plan.design import design_items
    from refloat.studies.compare import compare

    assert (refloat.design, refloat.check_plan, refloat.compare) == (design_items, check_plan, compare)
    assert {"load_result", "design", "check_plan", "compare"} <= set(refloat.__all__) <= set(dir(refloat))
    assert [i.path for i in refloat.design(short)] == [i.path for i in design_items(short)]
    assert refloat.check_plan(short).errors == []
    table = refloat.compare(short, tmp_path / "cmp", controllers=("uncontrolled",))
    assert "uncontrolled" in table and (tmp_path / "cmp" / "compare.json").is_file()


def test_the_simulation_docstring_examples_run(monkeypatch, tmp_path):
    import doctest

    monkeypatch.chdir(tmp_path)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for test in doctest.DocTestFinder().find(refloat.Simulation, "Simulation", globs={}):
        runner.run(test)
    assert runner.summarize(verbose=False).attempted > 3
    assert runner.summarize(verbose=False).failed == 0
