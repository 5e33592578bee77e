"""The plant's fault helpers (refloat.models.physical.faults) on hand-made run records: triggers,
parted slings, combined valve faults, leak shares."""

import math

import numpy as np
import pytest

from refloat.models.physical import faults as MF
from refloat.models.physical.params import RUN
from refloat.models.physical.state import (
    ATTACHED, DEPTH, breakout_index, fault_lost_index, fault_start_index, mass_index, n_states,
)
from refloat.physics import faults as F
from refloat.physics.valves import valve_opening_rate

N_B = 3


def _record(*slots):
    """A run record with the given (kind, target, trigger, at, delay, duration, size) slots."""
    p = np.zeros((), dtype=RUN)
    p["n_faults"] = len(slots)
    p["tau_v"], p["valve_rate"], p["duration"] = 0.2, 2.0, 1000.0
    for k, (kind, target, trigger, at, delay, duration, size) in enumerate(slots):
        p["fault_kind"][k], p["fault_target"][k], p["fault_trigger"][k] = kind, target, trigger
        p["fault_at"][k], p["fault_delay"][k], p["fault_duration"][k], p["fault_size"][k] = at, delay, duration, size
    return p[()]


def _state(p):
    n_f = int(p["n_faults"])
    x = np.zeros(n_states(N_B, n_f))
    x[DEPTH], x[ATTACHED] = 250.0, 1.0
    x[breakout_index(N_B, n_f)] = math.inf
    for k in range(n_f):
        x[fault_start_index(k, N_B, n_f)] = math.inf
    return x


def test_triggers_resolve_once_and_only_when_they_fire():
    p = _record((F.SLING_PARTS, 1, F.TRIGGER_DEPTH, 150.0, 2.0, math.inf, 0.0),
                (F.CONTROL_LOSS, -1, F.TRIGGER_BREAKOUT, 0.0, 5.0, 30.0, 0.0),
                (F.COMPRESSOR_TRIP, -1, F.TRIGGER_TIME, 60.0, 1.0, math.inf, 0.0))
    x = _state(p)
    start = [fault_start_index(k, N_B, 3) for k in range(3)]
    MF.resolve_triggers(0.0, x, p, N_B)
    assert [x[i] for i in start] == [math.inf, math.inf, 61.0]
    x[ATTACHED], x[breakout_index(N_B, 3)], x[DEPTH] = 0.0, 190.0, 160.0
    MF.resolve_triggers(200.0, x, p, N_B)
    assert [x[i] for i in start] == [math.inf, 195.0, 61.0]
    x[DEPTH] = 149.9
    MF.resolve_triggers(400.0, x, p, N_B)
    x[DEPTH] = 100.0
    MF.resolve_triggers(500.0, x, p, N_B)  # already started: not moved
    assert x[start[0]] == 402.0


def test_a_parted_sling_moves_its_bag_gas_to_the_fault():
    p = _record((F.SLING_PARTS, 1, F.TRIGGER_TIME, 10.0, 0.0, math.inf, 0.0))
    x = _state(p)
    x[mass_index(0)], x[mass_index(1)] = 5.0, 7.0
    MF.resolve_triggers(0.0, x, p, N_B)
    assert not MF.part_slings(9.9, x, p, N_B) and not MF.bag_detached(9.9, x, p, N_B, 1)
    assert MF.part_slings(10.0, x, p, N_B)
    assert (x[mass_index(0)], x[mass_index(1)], x[fault_lost_index(0, N_B)]) == (5.0, 0.0, 7.0)
    assert MF.bag_detached(10.0, x, p, N_B, 1) and not MF.bag_detached(10.0, x, p, N_B, 0)


def test_valve_faults_combine_later_slot_wins_and_control_loss_overrides():
    opening, command = 0.3, 0.9
    p = _record((F.VALVE_FAIL_OPEN, -1, F.TRIGGER_TIME, 0.0, 0.0, math.inf, 0.0),
                (F.VALVE_SLOW, 2, F.TRIGGER_TIME, 0.0, 0.0, math.inf, 4.0),
                (F.CONTROL_LOSS, -1, F.TRIGGER_TIME, 50.0, 0.0, 10.0, 0.0))
    x = _state(p)
    MF.resolve_triggers(0.0, x, p, N_B)
    # bag 0: fail-open (every valve); bag 2: its own slow fault, listed later, wins
    assert MF.valve_rate(1.0, x, p, N_B, 0, opening, command) == valve_opening_rate(opening, 1.0, 0.2, 2.0)
    assert MF.valve_rate(1.0, x, p, N_B, 2, opening, command) == pytest.approx(
        valve_opening_rate(opening, command, 0.8, 0.5))
    # control loss: every valve holds, the inflow stops; after it, back to the valve faults
    assert MF.valve_rate(55.0, x, p, N_B, 0, opening, command) == 0.0
    assert MF.fill_demand(55.0, x, p, N_B, 0.1) == 0.0 and MF.fill_demand(60.0, x, p, N_B, 0.1) == 0.1
    assert MF.valve_rate(60.0, x, p, N_B, 0, opening, command) > 0.0


def test_leaks_of_one_bag_share_its_flow_by_area():
    p = _record((F.BAG_LEAK, 1, F.TRIGGER_TIME, 0.0, 0.0, math.inf, 1e-3),
                (F.BAG_LEAK, 1, F.TRIGGER_TIME, 20.0, 0.0, math.inf, 3e-3),
                (F.BAG_TEAR, 2, F.TRIGGER_TIME, 0.0, 0.0, 5.0, 0.8))
    x = _state(p)
    MF.resolve_triggers(0.0, x, p, N_B)
    assert MF.tear_area(10.0, x, p, N_B, 1) == 1e-3
    assert MF.tear_area(30.0, x, p, N_B, 1) == pytest.approx(4e-3)
    assert MF.leak_share(30.0, x, p, N_B, 0) == (1, pytest.approx(0.25))
    assert MF.leak_share(30.0, x, p, N_B, 1) == (1, pytest.approx(0.75))
    assert MF.leak_share(30.0, x, p, N_B, 2) == (-1, 0.0)  # the tear lasted 5 s
    assert MF.bag_torn(1.0, x, p, N_B, 2) and not MF.bag_torn(6.0, x, p, N_B, 2)


def test_supply_cut_only_when_it_lasts_to_the_end():
    p = _record((F.COMPRESSOR_TRIP, -1, F.TRIGGER_TIME, 50.0, 0.0, 100.0, 0.0))
    x = _state(p)
    MF.resolve_triggers(0.0, x, p, N_B)
    assert not MF.supply_cut(60.0, x, p, N_B)
    assert MF.injector_capacity(60.0, x, p, N_B, 15.0) == 0.0 and MF.injector_capacity(151.0, x, p, N_B, 15.0) == 15.0
    p2 = _record((F.COMPRESSOR_TRIP, -1, F.TRIGGER_TIME, 50.0, 0.0, math.inf, 0.0))
    x2 = _state(p2)
    MF.resolve_triggers(0.0, x2, p2, N_B)
    assert MF.supply_cut(60.0, x2, p2, N_B) and not MF.supply_cut(40.0, x2, p2, N_B)
