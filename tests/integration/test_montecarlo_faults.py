"""A Monte Carlo study with fault probabilities ([[uncertainty.faults]]): P(resank) with its Wilson
interval against the analytic chance of a leak, whatever the batch size; the faults in the
sensitivity; the example study of docs/montecarlo.md through the command line.

The lift is the 2.5 t box of examples/lifts (40 m to 10 m, 2 open bags, supervisor) in physical
mode: ~600 s runs of 2 bags, a few milliseconds each once the loop is compiled.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from refloat.apps.cli import main
from refloat.scenario import load_scenario
from refloat.studies.risk import wilson_interval
from refloat.studies.runner import run_study

pytest.importorskip("pandas")

ROOT = Path(__file__).resolve().parents[2]
BOX = ROOT / "examples" / "lifts" / "box-2t5-40m-sand.toml"
EXAMPLE = ROOT / "examples" / "montecarlo" / "box-2t5-40m-faults.toml"

#: Per-bag leak probability of the issue's acceptance study [-].
P_LEAK = 0.01
#: Runs: ~8 leaky ones expected of 400 (1 - 0.99^2 = 1.99 %) [-].
N_RUNS = 400
#: A rupture-sized hole in the crown [m^2]: more gas leaves through it than the injector delivers.
LEAK_AREA_M2 = 0.05

LEAK = {"kind": "bag_leak", "probability": P_LEAK, "per": "bag", "area_m2": LEAK_AREA_M2, "on": "breakout",
        "delay_s": {"dist": "uniform", "low": 0.0, "high": 150.0}}


#: The box's two bags, both on its centre line (a spreader over the lifting eye), so that losing
#: one pitches nothing: the box sinks straight back. (With the default layout, one bag forward
#: and one aft, a lost bag pitches the box past 45 degrees.)
CENTRED_BAG = {"x_m": 0.0, "z_m": -0.6, "diameter_m": 1.1, "length_m": 1.85}


def _leaky_box():
    # no other uncertainty: a run's outcome then depends on its faults (and its sensor noise) only
    base = load_scenario(BOX, {"mode": "physical", "physical.bags": [CENTRED_BAG, CENTRED_BAG]})
    data = base.model_dump(exclude_unset=True)
    data["uncertainty"] = {"faults": [LEAK]}
    return type(base).from_dict(data, "leaky box")


@pytest.fixture(scope="module")
def studies():
    """The same study in one chunk of 400 runs and in chunks of 64."""
    sc = _leaky_box()
    return {size: run_study(sc, N_RUNS, seed=12, batch_size=size) for size in (N_RUNS, 64)}


def test_the_other_bag_alone_cannot_hold_the_box():
    # why every leak resinks: the leaking bag empties (its hole lets out more than the injector
    # brings) and the remaining bag's whole volume lifts less than the box's wet weight
    sc = _leaky_box()
    rho, g = sc.site.water_density_kg_m3, sc.site.gravity_m_s2
    bags = sc.physical.bags
    one_bag = rho * g * math.pi / 4 * bags[0].diameter_m ** 2 * bags[0].length_m
    assert len(bags) == 2 and bags[0] == bags[1] and sc.bags.shape == "vertical_cylinder" and bags[0].x_m == 0.0
    assert one_bag < 0.85 * sc.wet_weight_n  # 17.7 kN against 21.3 kN


@pytest.mark.slow  # the two 400-run studies: ~15-35 s on the shared 2-core machine
def test_every_leak_resinks_the_box_and_nothing_else_does(studies):
    runs = studies[N_RUNS].runs
    leaked = runs["fault.bag_leak.count"].to_numpy() > 0
    assert 0 < leaked.sum() < N_RUNS
    assert np.array_equal(runs["resank"].to_numpy(dtype=bool), leaked)
    reasons = runs["termination_reason"].to_numpy(dtype=str)
    assert set(reasons[~leaked]) == {"end_time"}
    # landed back without having broached: resettled, with a finite landing speed
    assert set(reasons[leaked]) == {"resettled"}
    impact = runs["impact_speed_m_s"].to_numpy(dtype=float)
    assert np.all(np.isfinite(impact[leaked]) & (impact[leaked] > 0)) and np.all(np.isnan(impact[~leaked]))


@pytest.mark.slow  # the two 400-run studies: ~15-35 s on the shared 2-core machine
def test_p_resank_comes_with_a_wilson_interval_that_holds_the_analytic_chance(studies):
    risk = studies[N_RUNS].risk
    resank = risk["failures"]["resank"]
    k = int(studies[N_RUNS].runs["resank"].sum())
    assert resank["count"] == k and resank["probability"] == k / N_RUNS
    assert resank["wilson95"] == pytest.approx(list(wilson_interval(k, N_RUNS)), abs=1e-15)
    # every leak resinks, so P(resank) = P(at least one of the 2 bags leaks) = 1 - (1 - p)^2; the
    # study reports the 95 % interval, which misses the truth for 1 seed in 20 (this seed's first
    # 400 runs drew 14 leaky runs, 2.2 standard deviations above the 7.96 expected, and the draws
    # of 40 000 runs give 2.005 %): the check takes the z = 4 interval (a false alarm ~ 1 in 16 000)
    expected = 1 - (1 - P_LEAK) ** 2
    lo, hi = wilson_interval(k, N_RUNS, z=4.0)
    assert lo <= expected <= hi
    assert resank["wilson95"][0] <= k / N_RUNS <= resank["wilson95"][1]
    drawn = risk["faults"]["bag_leak"]
    assert drawn["runs_with"] == k and drawn["expected_fraction"] == pytest.approx(expected, rel=1e-12)
    assert drawn["failures_given_drawn"]["resank"]["count"] == k  # every run that drew a leak


@pytest.mark.slow  # the two 400-run studies: ~15-35 s on the shared 2-core machine
def test_the_same_seed_gives_the_same_table_whatever_the_batch_size(studies):
    one, chunked = studies[N_RUNS], studies[64]
    assert one.runs.equals(chunked.runs)
    strip = lambda risk: {k: v for k, v in risk.items() if k != "timing"}  # noqa: E731
    assert strip(one.risk) == strip(chunked.risk)
    assert np.array_equal(one.depth_m, chunked.depth_m)


@pytest.mark.slow  # the two 400-run studies: ~15-35 s on the shared 2-core machine
def test_the_drawn_faults_are_inputs_of_the_sensitivity(studies):
    sens = studies[N_RUNS].risk["sensitivity"]
    assert "fault.bag_leak.count" in sens
    # drawing a leak eats the resank margin: a negative rank correlation, the strongest input
    row = sens["fault.bag_leak.count"]
    margin = next(name for name in row if "resank" in name)
    assert row[margin] < -0.9
    fig = studies[N_RUNS].plot("sensitivity")
    labels = [t.get_text() for ax in fig.axes for t in ax.get_yticklabels() + ax.get_xticklabels()]
    assert any("fault.bag_leak.count" in text for text in labels)


def test_the_example_study_runs_from_the_command_line(tmp_path):
    out = tmp_path / "study"
    result = CliRunner().invoke(main, ["montecarlo", str(EXAMPLE), "--runs", "40", "--seed", "1", "--out", str(out),
                                       "--no-figures"])
    assert result.exit_code == 0, result.output
    assert "faults drawn: runs with at least one" in result.output and "resank" in result.output
    line = next(text for text in result.output.splitlines() if text.strip().startswith("bag_leak "))
    assert line.split()[1] == str(json.loads((out / "risk.json").read_text())["faults"]["bag_leak"]["runs_with"])
    risk = json.loads((out / "risk.json").read_text())
    assert set(risk["faults"]) == {"bag_leak", "valve_fail_closed", "depth_dropout"}
    assert sum(f["faults_drawn"] for f in risk["faults"].values()) > 0
    assert {"resank", "broached"} <= set(risk["failures"])
    report = (out / "report.md").read_text()
    assert "## Faults drawn" in report
    runs = json.loads((out / "study.json").read_text())
    assert [f["label"] for f in runs["uncertain_faults"]] == ["bag_leak", "valve_fail_closed", "depth_dropout"]


def test_paper_mode_refuses_a_study_with_faults_in_one_line(tmp_path):
    result = CliRunner().invoke(main, ["montecarlo", str(EXAMPLE), "--mode", "paper", "--runs", "4",
                                       "--out", str(tmp_path / "x")])
    assert result.exit_code == 2
    assert "uncertainty.faults: paper mode has no faults" in result.output
    assert "Traceback" not in result.output and not (tmp_path / "x").exists()


def test_a_sweep_over_a_fault_probability_draws_by_point():
    # every point a study of its own: p = 0 draws no leak, p = 1 a leak on both bags of every run
    from refloat.studies.plan import sweep_plan

    plan = sweep_plan(_leaky_box(), {"uncertainty.faults.0.probability": [0.0, 1.0]}, runs_per_point=3, seed=2)
    study = run_study(plan)
    runs = study.runs
    assert list(runs["point"]) == [0, 0, 0, 1, 1, 1]
    assert list(runs["fault.bag_leak.count"]) == [0, 0, 0, 2, 2, 2]
    assert list(runs["resank"]) == [False] * 3 + [True] * 3
    points = study.risk["points"]
    assert [p["failures"]["resank"]["count"] for p in points] == [0, 3]
    # each point's own probability: the expected fraction 0 and 1 - (1 - 1)^2 = 1, 0.5 over the study
    assert [p["faults"]["bag_leak"]["expected_fraction"] for p in points] == [0.0, 1.0]
    assert [p["faults"]["bag_leak"]["probability"] for p in points] == [0.0, 1.0]
    assert study.risk["faults"]["bag_leak"]["expected_fraction"] == 0.5
