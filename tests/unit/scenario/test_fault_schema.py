"""The [[faults]] schema: one model per kind, exactly one trigger, cross-checks, packing into the run record."""

import math

import numpy as np
import pytest

from refloat.errors import ScenarioError
from refloat.models.physical.params import batch_params, params_from_scenario
from refloat.physics.faults import FAULT_CODES, FAULT_KINDS, TRIGGER_BREAKOUT, TRIGGER_DEPTH, TRIGGER_NONE, TRIGGER_TIME
from refloat.scenario import load_scenario
from refloat.scenario.faults import FAULT_MODELS


@pytest.fixture(scope="module")
def physical():
    return load_scenario("velayudhan2018-250m").with_values({"mode": "physical"})


def test_one_model_per_kind_in_code_order():
    assert tuple(m.model_fields["kind"].annotation.__args__[0] for m in FAULT_MODELS) == FAULT_KINDS
    assert [FAULT_CODES[k] for k in FAULT_KINDS] == list(range(1, len(FAULT_KINDS) + 1))


def test_packing_codes_targets_triggers_and_sizes(physical):
    sc = physical.with_values({"faults": [
        {"kind": "bag_leak", "bag": 2, "at_s": 600.0, "delay_s": 5.0, "area_m2": 1e-3},
        {"kind": "bag_tear", "bag": 6, "at_depth_m": 150.0, "duration_s": 30.0},
        {"kind": "valve_stuck", "on": "breakout"},
        {"kind": "pitch_bias", "at_s": 0.0, "bias_deg": 2.0},
        {"kind": "depth_spikes", "at_s": 0.0, "spike_m": 0.5, "probability": 0.1},
    ]})
    run, bags = params_from_scenario(sc)
    assert run["n_faults"] == 5
    assert list(run["fault_kind"][:6]) == [FAULT_CODES[k] for k in
                                           ("bag_leak", "bag_tear", "valve_stuck", "pitch_bias", "depth_spikes")] + [0]
    assert list(run["fault_target"][:4]) == [1, 5, -1, -1]  # 0-based bags; -1 every valve / no target
    assert list(run["fault_trigger"][:5]) == [TRIGGER_TIME, TRIGGER_DEPTH, TRIGGER_BREAKOUT, TRIGGER_TIME, TRIGGER_TIME]
    assert run["fault_at"][0] == 600.0 and run["fault_delay"][0] == 5.0 and run["fault_at"][1] == 150.0
    assert run["fault_duration"][0] == math.inf and run["fault_duration"][1] == 30.0
    assert run["fault_size"][0] == 1e-3
    assert run["fault_size"][1] == pytest.approx(bags["plan_area"][5])  # a tear opens the mouth area
    assert run["fault_size"][3] == pytest.approx(math.radians(2.0))
    assert (run["fault_size"][4], run["fault_size2"][4]) == (0.5, 0.1)


def test_misfire_targets_its_charge_without_trigger(physical):
    sc = physical.with_values({"physical.supply.charges": [{"mass_kg": 5.0, "fire_time_s": 10.0}] * 2,
                               "faults": [{"kind": "charge_misfire", "charge": 2}]})
    run, _ = params_from_scenario(sc)
    assert (run["fault_target"][0], run["fault_trigger"][0]) == (1, TRIGGER_NONE)


def test_batch_pads_to_the_largest_fault_count(physical):
    one = physical.with_values({"faults": [{"kind": "compressor_trip", "at_s": 10.0}]})
    three = physical.with_values({"faults": [{"kind": "compressor_trip", "at_s": 10.0}] * 3})
    P, _ = batch_params([one, physical, three])
    assert list(P["n_faults"]) == [3, 3, 3]
    assert list((P["fault_kind"] != 0).sum(axis=1)) == [1, 0, 3]


@pytest.mark.parametrize("faults, expect", [
    ([{"kind": "bag_leak", "bag": 7, "at_s": 1.0, "area_m2": 1e-3}],
     "faults.0.bag: bag 7 does not exist (the plan has 6 bags, numbered 1-6)"),
    ([{"kind": "valve_fail_open", "bag": 9, "at_s": 1.0}], "faults.0.bag: bag 9 does not exist"),
    ([{"kind": "bag_leak", "bag": 1, "area_m2": 1e-3}], "needs exactly one trigger"),
    ([{"kind": "charge_misfire", "charge": 1, "at_s": 3.0}], "faults.0.at_s: unknown key"),
    ([{"kind": "injector_blocked", "at_s": 3.0, "factor": 1.5}], "faults.0.factor: input should be less than or equal to 1"),
    ([{"kind": "current_gust", "at_s": 3.0, "delta_m_s": 0.2, "bias_m": 1.0}], "faults.0.bias_m: unknown key"),
    ([{"kind": "control_loss", "on": "surfaced"}], "faults.0.on: input should be 'breakout'"),
    ([{"kind": "control_loss", "at_s": 1.0}, {"kind": "pitch_frozen", "at_depth_m": 250.0}],
     "faults.1.at_depth_m: 250 m is not above the seabed (site.water_depth_m = 250 m)"),
])
def test_bad_faults_one_line_naming_the_field(physical, faults, expect):
    with pytest.raises(ScenarioError) as err:
        physical.with_values({"faults": faults})
    assert expect in str(err.value)


def test_paper_mode_refuses_faults(physical):
    with pytest.raises(ScenarioError, match="faults are modelled in physical mode only"):
        physical.with_values({"mode": "paper", "faults": [{"kind": "control_loss", "at_s": 1.0}]})


def test_with_values_reaches_a_fault_field(physical):
    sc = physical.with_values({"faults": [{"kind": "bag_leak", "bag": 2, "at_s": 600.0, "area_m2": 1e-3}]})
    assert sc.with_values({"faults.0.at_s": 300.0}).faults[0].at_s == 300.0
    with pytest.raises(ScenarioError, match="did you mean 'area_m2'"):
        sc.with_values({"faults.0.area_mm": 1.0})
    assert np.isinf(sc.faults[0].duration_s)
