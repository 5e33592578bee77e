"""The fault equations (refloat.physics.faults, F1-F8) against analytic values, on numbers and arrays."""

import math

import numpy as np
import pytest

from refloat.physics import faults as F
from refloat.physics.random import STREAM_SPIKES, counter_uniform, seed_keys
from refloat.physics.valves import valve_opening_rate

R_U = 8.314462618  # J/(mol K)
AIR = 0.0289647, 1.4  # molar mass [kg/mol], gamma [-]


def test_codes_are_positions_plus_one():
    assert F.FAULT_CODES["bag_leak"] == F.BAG_LEAK == 1
    assert F.FAULT_CODES["control_loss"] == F.CONTROL_LOSS == len(F.FAULT_KINDS)
    assert F.TRIGGER_CODES == {"at_s": F.TRIGGER_TIME, "at_depth_m": F.TRIGGER_DEPTH, "on": F.TRIGGER_BREAKOUT}


def test_fault_active_half_open_window():
    t = np.array([9.999, 10.0, 14.999, 15.0])
    np.testing.assert_array_equal(F.fault_active(t, 10.0, 5.0), [False, True, True, False])
    assert not F.fault_active(1e9, math.inf, math.inf)  # never triggered
    assert F.fault_active(1e9, 0.0, math.inf)  # to the end of the run


def test_fault_start_time_per_trigger():
    # at_s: known at once, delay added
    assert F.fault_start_time(F.TRIGGER_TIME, 0.0, 600.0, 5.0, math.inf, 250.0, False) == 605.0
    # at_depth_m: only free and at or above the depth
    assert F.fault_start_time(F.TRIGGER_DEPTH, 300.0, 150.0, 2.0, 190.0, 150.0, True) == 302.0
    assert F.fault_start_time(F.TRIGGER_DEPTH, 300.0, 150.0, 2.0, 190.0, 150.1, True) == math.inf
    assert F.fault_start_time(F.TRIGGER_DEPTH, 300.0, 260.0, 0.0, math.inf, 250.0, False) == math.inf  # still held
    # breakout: from the breakout time, not the step end
    assert F.fault_start_time(F.TRIGGER_BREAKOUT, 200.0, 0.0, 3.0, 187.6, 249.0, True) == pytest.approx(190.6)
    assert F.fault_start_time(F.TRIGGER_BREAKOUT, 100.0, 0.0, 3.0, math.inf, 250.0, False) == math.inf
    assert F.fault_start_time(F.TRIGGER_NONE, 0.0, 0.0, 0.0, math.inf, 250.0, False) == 0.0


def test_tear_flow_is_the_choked_orifice_flow_with_the_tear_cd():
    molar, gamma = AIR
    temp, area = 283.0, 2e-3
    p_up, p_dn = 4.0e5, 1.5e5  # ratio 0.375 < 0.528: choked
    # choked mass flow Cd A p_up sqrt(gamma M/(R T)) (2/(gamma+1))^((gamma+1)/(2(gamma-1)))
    expect = (F.TEAR_DISCHARGE_COEFFICIENT * area * p_up * math.sqrt(gamma * molar / (R_U * temp))
              * (2 / (gamma + 1)) ** ((gamma + 1) / (2 * (gamma - 1))))
    assert F.tear_mass_flow(p_up, p_dn, area, temp, molar, gamma) == pytest.approx(expect, rel=1e-6)
    # linear in the area (so leaks of one bag share its flow by area); nothing against higher water pressure
    flows = F.tear_mass_flow(p_up, p_dn, np.array([1e-3, 2e-3, 4e-3]), temp, molar, gamma)
    np.testing.assert_allclose(flows / flows[0], [1, 2, 4], rtol=1e-12)
    assert F.tear_mass_flow(1.5e5, 1.6e5, area, temp, molar, gamma) == 0.0


def test_parted_sling_takes_all_the_gas():
    kept, lost = F.parted_sling_gas(np.array([12.0, 12.0]), np.array([False, True]))
    np.testing.assert_array_equal(kept, [12.0, 0.0])
    np.testing.assert_array_equal(lost, [0.0, 12.0])


@pytest.mark.parametrize("opening, command", [(0.3, 0.9), (0.8, 0.1), (0.5, 0.52)])
def test_valve_faults(opening, command):
    tau, rate = 0.2, 2.0
    healthy = valve_opening_rate(opening, command, tau, rate)
    assert F.faulty_valve_rate(0, opening, command, tau, rate, 1.0) == healthy
    assert F.faulty_valve_rate(F.VALVE_STUCK, opening, command, tau, rate, 1.0) == 0.0
    assert F.faulty_valve_rate(F.VALVE_FAIL_OPEN, opening, command, tau, rate, 1.0) == valve_opening_rate(
        opening, 1.0, tau, rate)
    assert F.faulty_valve_rate(F.VALVE_FAIL_CLOSED, opening, command, tau, rate, 1.0) == valve_opening_rate(
        opening, 0.0, tau, rate)
    # slow: the lag (command - a)/(k tau) inside the rate limit 1/(k T_stroke)
    k = 10.0
    slow = F.faulty_valve_rate(F.VALVE_SLOW, opening, command, tau, rate, k)
    assert slow == pytest.approx(np.clip((command - opening) / (k * tau), -rate / k, rate / k), rel=1e-12)


def test_supply_faults():
    cap, charge = F.faulty_supply(np.array([15.0, 15.0, 15.0]), 2.0, np.array([False, True, False]),
                                  np.array([1.0, 1.0, 0.3]), np.array([True, True, False]))
    np.testing.assert_allclose(cap, [15.0, 0.0, 4.5])
    np.testing.assert_allclose(charge, [2.0, 2.0, 0.0])


def test_depth_sensor_faults():
    d = 120.0
    assert F.depth_sensor_fault(d, F.DEPTH_BIAS, 50.0, 3.0, 0.0, 0.5, 0.5) == (123.0, True)
    assert F.depth_sensor_fault(d, F.DEPTH_DRIFT, 50.0, 0.02, 0.0, 0.5, 0.5) == (pytest.approx(121.0), True)
    assert F.depth_sensor_fault(d, F.DEPTH_DROPOUT, 50.0, 0.0, 0.0, 0.5, 0.5) == (d, False)
    # a spike when the sample's uniform is below p, its sign by the second uniform
    assert F.depth_sensor_fault(d, F.DEPTH_SPIKES, 0.0, 2.0, 0.1, 0.05, 0.2) == (122.0, True)
    assert F.depth_sensor_fault(d, F.DEPTH_SPIKES, 0.0, 2.0, 0.1, 0.05, 0.7) == (118.0, True)
    assert F.depth_sensor_fault(d, F.DEPTH_SPIKES, 0.0, 2.0, 0.1, 0.15, 0.2) == (d, True)


def test_spike_stream_rate_and_batch_independence():
    p, n = 0.05, 20000
    key = seed_keys([7])[0]
    u = counter_uniform(key, STREAM_SPIKES, 2 * np.arange(n, dtype=np.int64))
    hits = int((u < p).sum())
    sigma = math.sqrt(n * p * (1 - p))
    assert abs(hits - n * p) < 5 * sigma  # binomial, 5 sigma
    # a pure function of (key, stream, index): the same draw whatever else is drawn alongside
    keys = seed_keys([7, 8, 9])
    assert counter_uniform(keys, STREAM_SPIKES, 10)[0] == counter_uniform(key, STREAM_SPIKES, 10)


def test_pitch_sensor_faults():
    assert F.pitch_sensor_fault(0.1, 0.02, F.PITCH_FROZEN, 0.05, 0.0, 0.0) == (0.05, 0.0)
    assert F.pitch_sensor_fault(0.1, 0.02, F.PITCH_BIAS, 0.0, 0.0, 0.03) == (pytest.approx(0.13), 0.02)
    assert F.pitch_sensor_fault(0.1, 0.02, 0, 0.0, 0.0, 0.03) == (0.1, 0.02)


def test_current_gust_step_and_ramp():
    np.testing.assert_allclose(F.current_gust(np.array([0.0, 5.0, 100.0]), 0.4, 0.0), [0.4, 0.4, 0.4])
    np.testing.assert_allclose(F.current_gust(np.array([0.0, 5.0, 10.0, 100.0]), 0.4, 10.0), [0.0, 0.2, 0.4, 0.4])


def test_control_loss_stops_inflow_and_holds_valves():
    fill, rate = F.lost_control_command(np.array([0.1, 0.1]), np.array([3.0, 3.0]), np.array([True, False]))
    np.testing.assert_array_equal(fill, [0.0, 0.1])
    np.testing.assert_array_equal(rate, [0.0, 3.0])
