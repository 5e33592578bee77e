"""Faults in Monte Carlo studies: the [[uncertainty.faults]] schema (refloat.scenario.uncertain_faults)
and the draws (refloat.studies.fault_sampling), without simulating."""

import math
import tomllib

import numpy as np
import pytest

from refloat.errors import ScenarioError
from refloat.scenario import Scenario, load_scenario, packaged_text
from refloat.scenario.uncertain_faults import UncertainFault, entry_labels
from refloat.studies.fault_sampling import draw_faults, fault_uniforms, stream_id
from refloat.studies.plan import run_seeds

LEAK = {"kind": "bag_leak", "probability": 0.01, "per": "bag", "area_m2": 5e-4,
        "at_s": {"dist": "uniform", "low": 0.0, "high": 1500.0}}


def _physical(entries, **extra):
    """The 250 m case in physical mode with ``entries`` as its [[uncertainty.faults]]."""
    data = tomllib.loads(packaged_text("velayudhan2018-250m"))
    data["mode"] = "physical"
    data.setdefault("uncertainty", {})["faults"] = entries
    data.update(extra)
    return Scenario.from_dict(data, "test")


def _problems(entries, **extra):
    with pytest.raises(ScenarioError) as err:
        _physical(entries, **extra)
    return err.value.problems


# --- schema -------------------------------------------------------------------------------


def test_entries_load_and_go_back_to_the_file_layout():
    sc = _physical([LEAK])
    assert sc.uncertain_faults[0].kind == "bag_leak" and sc.uncertain_faults[0].per == "bag"
    dumped = sc.model_dump(mode="json")
    assert "uncertain_faults" not in dumped
    assert dumped["uncertainty"]["faults"][0]["kind"] == "bag_leak"
    # the dotted-path table is unchanged for its readers
    assert "faults" not in sc.uncertainty and all(isinstance(k, str) and "." in k for k in sc.uncertainty)
    again = Scenario.model_validate(dumped)
    assert again.uncertain_faults == sc.uncertain_faults
    # a sampled plant's copy drops them with the rest of the uncertainty
    assert sc.with_values({}, keep_uncertainty=False).uncertain_faults == []


@pytest.mark.parametrize("change, expected", [
    ({"kindd": "x"}, "uncertainty.faults.0.kindd: unknown key; did you mean 'kind'?"),
    ({"probability": 1.5}, "uncertainty.faults.0.probability: input should be less than or equal to 1"),
    ({"probability": -0.1}, "uncertainty.faults.0.probability: input should be greater than or equal to 0"),
    ({"bias_m": 1.0}, "uncertainty.faults.0: bias_m is not a field of bag_leak"),
    ({"on": "breakout"}, "uncertainty.faults.0: a bag_leak fault needs exactly one trigger of at_s, at_depth_m"),
    ({"area_m2": None}, "uncertainty.faults.0: bag_leak needs area_m2"),
    ({"area_m2": -1.0}, "uncertainty.faults.0: area_m2 input should be greater than 0 (got -1.0)"),
    ({"area_m2": {"dist": "normal", "mean": 5e-4, "sd": 1e-4}},
     "uncertainty.faults.0: area_m2 is a field that must be > 0 but dist = 'normal' can go below; use dist = 'truncnormal'"),
    ({"delay_s": {"dist": "uniform", "low": -5.0, "high": 5.0}},
     "uncertainty.faults.0: delay_s is a field that must be >= 0 but dist = 'uniform' can go below"),
    ({"per": "run", "bag": 7}, "uncertainty.faults.0.bag: bag 7 does not exist (the plan has 6 bags); give 1 to 6"),
    ({"per": "charge"}, "uncertainty.faults.0: per = 'charge' is for charge_misfire only"),
    ({"bag": 2}, "uncertainty.faults.0: bag is not used: per = 'bag' draws every bag"),
    ({"at_s": {"dist": "uniform", "low": 5.0, "high": 1.0}}, "uncertainty.faults.0.at_s.dist.uniform: low (5) must be < high (1)"),
    ({"at_s": math.nan}, "uncertainty.faults.0: at_s must be a finite number"),
])
def test_bad_entries_name_the_field_and_the_fix(change, expected):
    problems = _problems([{**LEAK, **change}])
    assert len(problems) == 1 and problems[0].startswith(expected), problems


def test_depth_spikes_takes_its_spike_probability_by_its_own_name():
    entry = {"kind": "depth_spikes", "probability": 0.1, "spike_m": 2.0, "at_s": 0.0}
    assert _problems([entry]) == ["uncertainty.faults.0: depth_spikes needs spike_probability"]
    sc = _physical([{**entry, "spike_probability": 0.05}])
    faults, _ = draw_faults(sc.uncertain_faults, run_seeds(0, 0, 200), 6, 0)
    drawn = [f for run in faults for f in run]
    assert drawn and all(f["probability"] == 0.05 and f["spike_m"] == 2.0 for f in drawn)


def test_charge_misfire_needs_a_charge_and_no_trigger():
    assert "charge_misfire needs charge" in _problems([{"kind": "charge_misfire", "probability": 0.1}])[0]
    assert "at_s is not a field of charge_misfire (a charge that misfires simply never fires)" in _problems(
        [{"kind": "charge_misfire", "probability": 0.1, "charge": 1, "at_s": 3.0}])[0]
    assert "duration_s is not a field of sling_parts" in _problems(
        [{"kind": "sling_parts", "probability": 0.1, "on": "breakout", "duration_s": 5.0}])[0]
    assert "no gas-generator charges" in _problems([{"kind": "charge_misfire", "probability": 0.1, "per": "charge"}])[0]


def test_paper_mode_refuses_faults_in_one_line():
    with pytest.raises(ScenarioError) as err:
        load_scenario("velayudhan2018-250m").with_values({"uncertainty.faults": [LEAK]})
    assert err.value.problems == ["uncertainty.faults: paper mode has no faults (its lumped bags have no valves, "
                                  "slings, supply or sensors to fail); remove [[uncertainty.faults]] or set "
                                  "mode = 'physical'"]


def test_an_entry_takes_the_size_fields_of_its_kinds_faults_model():
    # the entry declares every size field; each kind accepts exactly its [[faults]] model's
    from refloat.scenario.uncertain_faults import KIND_MODELS, SIZE_FIELDS, VALUE_FIELDS, kind_fields

    sizes = set().union(*(kind_fields(k) for k in KIND_MODELS)) - {"bag", "charge", "on", "at_s", "at_depth_m",
                                                                    "delay_s", "duration_s"}
    assert sizes == set(SIZE_FIELDS) and set(VALUE_FIELDS) <= set(UncertainFault.model_fields)


def test_labels_number_a_repeated_kind():
    entries = [UncertainFault(**LEAK), UncertainFault(kind="control_loss", probability=0.1, at_s=5.0),
               UncertainFault(**{**LEAK, "area_m2": 1e-3})]
    assert entry_labels(entries) == ["bag_leak_1", "control_loss", "bag_leak_2"]


# --- draws --------------------------------------------------------------------------------

N = 4000


def test_fraction_of_runs_with_a_leak_is_one_minus_one_minus_p_to_the_n():
    # each of 6 bags leaks independently with p: P(at least one) = 1 - (1 - p)^6, and the
    # number of leaks is Binomial(6, p); tolerance 4 binomial standard deviations (a false
    # alarm about once in 16 000 seeds)
    p, n_bags = 0.2, 6
    entry = UncertainFault(**{**LEAK, "probability": p})
    faults, cols = draw_faults([entry], run_seeds(7, 0, N), n_bags, 0)
    any_leak = np.array([len(f) > 0 for f in faults])
    q = 1 - (1 - p) ** n_bags
    assert abs(any_leak.mean() - q) < 4 * math.sqrt(q * (1 - q) / N)
    counts = cols["fault.bag_leak.count"]
    assert np.array_equal(counts, [len(f) for f in faults])
    assert abs(counts.mean() - n_bags * p) < 4 * math.sqrt(n_bags * p * (1 - p) / N)
    # every bag is struck as often as the others: 4 sd of Binomial(N, p) each
    per_bag = np.bincount([f["bag"] for run in faults for f in run], minlength=n_bags + 1)[1:]
    assert np.all(np.abs(per_bag - N * p) < 4 * math.sqrt(N * p * (1 - p))), per_bag


def test_drawn_faults_are_the_scenario_entries_with_numbers_for_the_distributions():
    entry = UncertainFault(**{**LEAK, "probability": 0.3})
    faults, cols = draw_faults([entry], run_seeds(1, 0, 500), 6, 0)
    drawn = [f for run in faults for f in run]
    assert {tuple(sorted(f)) for f in drawn} == {("area_m2", "at_s", "bag", "kind")}
    at = np.array([f["at_s"] for f in drawn])
    assert at.min() >= 0.0 and at.max() < 1500.0
    # uniform on [0, 1500): mean 750, sd 1500 / sqrt(12); 4 standard errors
    assert abs(at.mean() - 750.0) < 4 * 1500.0 / math.sqrt(12 * len(at))
    # the columns hold the first drawn fault's values, NaN where none was drawn
    for i, run in enumerate(faults):
        if run:
            assert cols["fault.bag_leak.at_s"][i] == run[0]["at_s"] and cols["fault.bag_leak.bag"][i] == run[0]["bag"]
        else:
            assert math.isnan(cols["fault.bag_leak.at_s"][i]) and math.isnan(cols["fault.bag_leak.bag"][i])
    assert "fault.bag_leak.area_m2" not in cols  # a constant: not an input that varies


def test_a_bag_kind_drawn_once_per_run_strikes_a_uniform_bag():
    entry = UncertainFault(kind="sling_parts", probability=1.0, on="breakout")
    faults, cols = draw_faults([entry], run_seeds(3, 0, N), 5, 0)
    assert all(len(f) == 1 and f[0]["on"] == "breakout" for f in faults)
    bags = np.array([f[0]["bag"] for f in faults])
    freq = np.bincount(bags, minlength=6)[1:]
    assert np.all(np.abs(freq - N / 5) < 4 * math.sqrt(N * 0.2 * 0.8)), freq
    assert np.array_equal(cols["fault.sling_parts.bag"], bags)


def test_a_valve_kind_without_bag_strikes_every_valve_and_per_charge_names_the_charge():
    valve = UncertainFault(kind="valve_fail_closed", probability=1.0, on="breakout")
    misfire = UncertainFault(kind="charge_misfire", probability=0.5, per="charge")
    faults, cols = draw_faults([valve, misfire], run_seeds(0, 0, 50), 6, 3)
    assert all(run[0] == {"kind": "valve_fail_closed", "on": "breakout"} for run in faults)
    charges = [f["charge"] for run in faults for f in run[1:]]
    assert set(charges) == {1, 2, 3} and all(f["kind"] == "charge_misfire" for run in faults for f in run[1:])
    assert "fault.valve_fail_closed.bag" not in cols and "fault.charge_misfire.charge" in cols


def test_draws_depend_on_the_run_seed_only():
    entries = [UncertainFault(**{**LEAK, "probability": 0.2}),
               UncertainFault(kind="compressor_trip", probability=0.5, at_s={"dist": "uniform", "low": 0.0, "high": 100.0})]
    seeds = run_seeds(11, 0, 300)
    whole, cols = draw_faults(entries, seeds, 6, 0)
    # in chunks of any size (the study's batches), and one run alone
    for size in (1, 7, 128):
        parts = [draw_faults(entries, seeds[a:a + size], 6, 0) for a in range(0, len(seeds), size)]
        assert [f for part, _ in parts for f in part] == whole
        for name in cols:
            assert np.array_equal(np.concatenate([c[name] for _, c in parts]), cols[name], equal_nan=True)
    # another entry (of another kind) before it does not change an entry's draws
    more, _ = draw_faults([UncertainFault(kind="control_loss", probability=0.5, at_s=5.0), *entries], seeds, 6, 0)
    assert [[f for f in run if f["kind"] != "control_loss"] for run in more] == whole


def test_fault_streams_are_apart_from_each_other_and_from_the_engine():
    keys = np.arange(1, 2001, dtype=np.uint64) * np.uint64(0x9E3779B97F4A7C15)
    a = fault_uniforms(keys, "bag_leak", "occurs", 6)
    b = fault_uniforms(keys, "bag_leak", "at_s", 6)
    assert a.shape == (2000, 6) and np.all((a > 0) & (a < 1))
    # independent streams: correlation within 4 / sqrt(n)
    assert abs(np.corrcoef(a.ravel(), b.ravel())[0, 1]) < 4 / math.sqrt(a.size)
    assert stream_id("bag_leak", "occurs") >> 32 == 0x4D434641 and stream_id("bag_leak", "occurs") not in (1, 2)


# --- where the draws go ----------------------------------------------------------------------


def test_a_run_plant_holds_the_scenarios_faults_then_the_drawn_ones():
    from refloat.studies.sampling import run_plant

    sc = _physical([LEAK], faults=[{"kind": "control_loss", "at_s": 50.0, "duration_s": 10.0}])
    drawn = [{"kind": "bag_leak", "bag": 3, "area_m2": 5e-4, "at_s": 700.0}]
    plant = run_plant(sc, {"seabed.breakout_factor": 0.33}, run=4, faults=drawn)
    assert [f.kind for f in plant.faults] == ["control_loss", "bag_leak"]
    assert plant.faults[1].bag == 3 and plant.faults[1].at_s == 700.0 and plant.faults[1].area_m2 == 5e-4
    assert plant.uncertain_faults == [] and plant.uncertainty == {} and plant.seabed.breakout_factor == 0.33
    # a drawn fault the scenario cannot take is reported with the run and its draws
    with pytest.raises(ScenarioError) as err:
        run_plant(sc, {}, run=4, faults=[{"kind": "bag_leak", "bag": 3, "area_m2": 5e-4, "at_s": -1.0}])
    assert "run 4" in str(err.value) and "at_s = -1.0" in str(err.value)


def test_tuning_samples_the_same_faults_as_the_study_runs():
    from refloat.studies.tuning import crn_sample

    sc = _physical([{**LEAK, "probability": 0.3}])
    sample = crn_sample(sc, 60, 5)
    expected, _ = draw_faults(sc.uncertain_faults, run_seeds(5, 0, 60), 6, 0)
    got = [[f.model_dump(exclude_none=True, exclude_defaults=True) | {"kind": f.kind} for f in p.faults]
           for p in sample.plants]
    assert got == expected and any(expected)


def test_a_study_that_could_draw_more_faults_than_a_run_holds_is_refused_before_it_runs():
    from refloat.errors import RefloatError
    from refloat.studies.plan import montecarlo_plan, sweep_plan

    sc = _physical([LEAK, {**LEAK, "kind": "valve_stuck", "area_m2": None, "at_s": 10.0}])
    with pytest.raises(RefloatError, match=r"uncertainty.faults: a run could draw up to 12 faults"):
        montecarlo_plan(sc, 10, 0)
    with pytest.raises(RefloatError, match=r"point vessel.cg_x_m=0.0: uncertainty.faults: a run could draw"):
        sweep_plan(sc, {"vessel.cg_x_m": [0.0]}, runs_per_point=2)
    sweep_plan(sc, {"vessel.cg_x_m": [0.0]}, runs_per_point=0)  # nominal points draw nothing


def test_a_dotted_path_sets_one_field_of_one_entry():
    sc = _physical([LEAK, {"kind": "control_loss", "probability": 0.1, "at_s": 5.0}])
    changed = sc.with_values({"uncertainty.faults.0.probability": 0.02, "uncertainty.faults.0.at_s": {"high": 900.0}})
    assert changed.uncertain_faults[0].probability == 0.02
    assert (changed.uncertain_faults[0].at_s.low, changed.uncertain_faults[0].at_s.high) == (0.0, 900.0)  # merged
    assert changed.uncertain_faults[1] == sc.uncertain_faults[1] and changed.uncertainty == sc.uncertainty
    for path, value, message in [
        ("uncertainty.faults.5.probability", 0.1, "uncertainty.faults.5.probability: [[uncertainty.faults]] has entries 0 to 1"),
        ("uncertainty.faults.0", 1, "uncertainty.faults.0: name one field of one entry"),
        ("uncertainty.faults.1.probability", 3.0, "uncertainty.faults.1.probability: input should be less than or equal to 1"),
    ]:
        with pytest.raises(ScenarioError) as err:
            sc.with_values({path: value})
        assert err.value.problems[0].startswith(message), err.value.problems
