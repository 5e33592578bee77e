"""The plant's side of the faults (F1-F8): which fault acts on what, when, through the equations of
:mod:`refloat.physics.faults`.

A run record holds ``n_faults`` slots (:data:`refloat.models.physical.params.RUN`: ``fault_kind``
code, 0 for an empty slot; ``fault_target`` a 0-based bag or charge, -1 for every valve or
none; ``fault_trigger`` and ``fault_at``, ``fault_delay``, ``fault_duration``, ``fault_size``,
``fault_size2``). Slot k's start time is the state ``fault_start_k`` (+inf until its trigger
fires, :func:`resolve_triggers`); it acts while :func:`refloat.physics.faults.fault_active`.
Every helper loops over the slots, so a run without faults pays one comparison per call.

Each function takes one run's numbers (``t`` [s], the state ``x``, the record ``p``, the bag
count) as the plant does, and is compiled into the engine with it. Where several faults of one
kind act on one thing, their effects add (leaks, gusts, depth errors) or the later slot wins
(valve faults; control loss overrides them all).

ASSUMED choices (docs/physical-mode.md):

* A parted sling takes the bag and all its gas at once; the bag's added mass stays in the
  hull's (constant) added mass, as an empty bag's does.
* A torn closed bag is an open bag while the tear lasts (its gas law, spill and relief).
* A frozen pitch sensor holds the values read at the first controller sample at or after the
  fault's start.
* Depth spikes are +s or -s with even odds, from a stream of their own
  (:data:`refloat.physics.random.STREAM_SPIKES`) keyed by the run, the sample and the slot.
"""

from __future__ import annotations

import math

import numpy as np

from refloat._jit import jitable
from refloat.models.physical.state import (
    ATTACHED, DEPTH, R_TORN, WS_Q_HELD, WS_THETA_HELD, breakout_index, fault_lost_index, fault_start_index,
    mass_index, scratch_index,
)
from refloat.physics.faults import (
    BAG_LEAK, BAG_TEAR, CHARGE_MISFIRE, COMPRESSOR_TRIP, CONTROL_LOSS, CURRENT_GUST, DEPTH_BIAS, DEPTH_SPIKES,
    INJECTOR_BLOCKED, MAX_FAULTS, PITCH_BIAS, PITCH_FROZEN, SLING_PARTS, VALVE_SLOW, VALVE_STUCK,
    current_gust, depth_sensor_fault, fault_active, fault_start_time, faulty_supply, faulty_valve_rate,
    lost_control_command, parted_sling_gas, pitch_sensor_fault,
)
from refloat.physics.random import STREAM_SPIKES, counter_uniform

__all__ = [
    "resolve_triggers", "part_slings", "bag_detached", "bag_torn", "bag_is_open", "tear_area", "leak_slot", "leak_share", "valve_rate",
    "fill_demand", "injector_capacity", "charge_fires", "supply_cut", "gust_speed", "depth_reading",
    "pitch_reading",
]


@jitable
def _start(x, p, n_b, k):
    return x[fault_start_index(k, n_b, p["n_faults"])]


@jitable
def _active(t, x, p, n_b, k):
    return fault_active(t, _start(x, p, n_b, k), p["fault_duration"][k])


@jitable
def resolve_triggers(t, x, p, n_b):
    """Set the start time of every fault whose trigger fired by the step end ``t`` (in place).

    Returns
    -------
    bool
        Whether a start was set.
    """
    n_f = p["n_faults"]
    t_b = x[breakout_index(n_b, n_f)]
    free = x[ATTACHED] < 0.5
    changed = False
    for k in range(n_f):
        i = fault_start_index(k, n_b, n_f)
        if p["fault_kind"][k] == 0 or x[i] < math.inf:
            continue
        start = fault_start_time(p["fault_trigger"][k], t, p["fault_at"][k], p["fault_delay"][k], t_b, x[DEPTH],
                                 free)
        if start < math.inf:
            x[i] = start
            changed = True
    return changed


@jitable
def part_slings(t, x, p, n_b):
    """Detach every bag whose sling has parted by ``t``: its gas moves to the fault's loss (F2, in place).

    Returns
    -------
    bool
        Whether gas moved (the bag states are then stale).
    """
    moved = False
    for k in range(p["n_faults"]):
        if p["fault_kind"][k] == SLING_PARTS and t >= _start(x, p, n_b, k):
            j = p["fault_target"][k]
            m = x[mass_index(j)]
            if m != 0.0:
                kept, lost = parted_sling_gas(m, True)
                x[mass_index(j)] = kept
                x[fault_lost_index(k, n_b)] += lost
                moved = True
    return moved


@jitable
def bag_detached(t, x, p, n_b, j):
    """Whether bag j's sling has parted by ``t`` (F2): no inflow, buoyancy, drag from then on."""
    for k in range(p["n_faults"]):
        if p["fault_kind"][k] == SLING_PARTS and p["fault_target"][k] == j and t >= _start(x, p, n_b, k):
            return True
    return False


@jitable
def bag_torn(t, x, p, n_b, j):
    """Whether bag j is torn open at ``t`` (F1): a closed bag then behaves as an open one."""
    for k in range(p["n_faults"]):
        if p["fault_kind"][k] == BAG_TEAR and p["fault_target"][k] == j and _active(t, x, p, n_b, k):
            return True
    return False


@jitable
def bag_is_open(b, ws, j):
    """Whether bag j has an open mouth now: built open, or a closed bag torn open (F1), as
    ``update`` last marked it in the workspace (:func:`bag_torn`)."""
    return b[j]["open"] or ws[scratch_index(R_TORN, j, b.shape[0])] != 0.0


@jitable
def _is_tear(kind):
    return kind == BAG_LEAK or kind == BAG_TEAR


@jitable
def tear_area(t, x, p, n_b, j):
    """Total area of the tears and leaks open in bag j at ``t`` [m^2] (F1; orifices in parallel)."""
    area = 0.0
    for k in range(p["n_faults"]):
        if _is_tear(p["fault_kind"][k]) and p["fault_target"][k] == j and _active(t, x, p, n_b, k):
            area += p["fault_size"][k]
    return area


@jitable
def leak_slot(t, x, p, n_b, j):
    """The first fault slot with a tear or leak open in bag j at ``t``, or -1 (F1)."""
    for k in range(p["n_faults"]):
        if _is_tear(p["fault_kind"][k]) and p["fault_target"][k] == j and _active(t, x, p, n_b, k):
            return k
    return -1


@jitable
def leak_share(t, x, p, n_b, k):
    """The bag fault k leaks from and its share of that bag's tear flow at ``t`` (F1).

    The orifice flow is linear in its area, so each of several leaks of one bag carries its
    area's share of the bag's total.

    Returns
    -------
    j : int
        The bag (0-based), -1 when slot k is not an open tear.
    share : float
        Fraction of the bag's tear flow [-].
    """
    if not (_is_tear(p["fault_kind"][k]) and _active(t, x, p, n_b, k)):
        return -1, 0.0
    j = p["fault_target"][k]
    return j, p["fault_size"][k] / tear_area(t, x, p, n_b, j)


@jitable
def valve_rate(t, x, p, n_b, j, opening, command):
    """Opening rate of bag j's purge valve at ``t`` with its faults (F3) and a loss of control (F8) [1/s]."""
    if p["n_faults"] == 0:  # the healthy actuator (V6), without the fault dispatch in the inner loop
        return faulty_valve_rate(0, opening, command, p["tau_v"], p["valve_rate"], 1.0)
    kind = 0
    factor = 1.0
    lost = False
    for k in range(p["n_faults"]):
        code = p["fault_kind"][k]
        if code == CONTROL_LOSS:
            lost = lost or _active(t, x, p, n_b, k)
        elif VALVE_STUCK <= code <= VALVE_SLOW and (p["fault_target"][k] < 0 or p["fault_target"][k] == j):
            if _active(t, x, p, n_b, k):
                kind = code
                factor = p["fault_size"][k]
    rate = faulty_valve_rate(kind, opening, command, p["tau_v"], p["valve_rate"], factor)
    return lost_control_command(0.0, rate, lost)[1]


@jitable
def fill_demand(t, x, p, n_b, fill):
    """The inflow demand at ``t``: the command, or 0 while control is lost (F8) [m^3/s]."""
    if p["n_faults"] == 0:
        return fill
    lost = False
    for k in range(p["n_faults"]):
        if p["fault_kind"][k] == CONTROL_LOSS and _active(t, x, p, n_b, k):
            lost = True
    return lost_control_command(fill, 0.0, lost)[0]


@jitable
def injector_capacity(t, x, p, n_b, capacity):
    """Injector capacity at ``t`` with a tripped compressor or a blocked injector (F4) [kg/s]."""
    if p["n_faults"] == 0:
        return capacity
    tripped = False
    factor = 1.0
    for k in range(p["n_faults"]):
        code = p["fault_kind"][k]
        if code == COMPRESSOR_TRIP and _active(t, x, p, n_b, k):
            tripped = True
        elif code == INJECTOR_BLOCKED and _active(t, x, p, n_b, k):
            factor *= p["fault_size"][k]
    return faulty_supply(capacity, 0.0, tripped, factor, True)[0]


@jitable
def charge_fires(p, c):
    """Whether charge c (0-based) fires: not named by a misfire (F4)."""
    for k in range(p["n_faults"]):
        if p["fault_kind"][k] == CHARGE_MISFIRE and p["fault_target"][k] == c:
            return False
    return True


@jitable
def supply_cut(t, x, p, n_b):
    """Whether a fault cuts the inflow at ``t`` for the rest of the run: a compressor trip or a loss of
    control that lasts to the end (F4, F8)."""
    for k in range(p["n_faults"]):
        code = p["fault_kind"][k]
        if (code == COMPRESSOR_TRIP or code == CONTROL_LOSS) and _active(t, x, p, n_b, k):
            if _start(x, p, n_b, k) + p["fault_duration"][k] >= p["duration"]:
                return True
    return False


@jitable
def gust_speed(t, x, p, n_b):
    """Current speed added by the gusts acting at ``t`` (F7) [m/s]."""
    extra = 0.0
    for k in range(p["n_faults"]):
        if p["fault_kind"][k] == CURRENT_GUST and _active(t, x, p, n_b, k):
            extra += current_gust(t - _start(x, p, n_b, k), p["fault_size"][k], p["fault_size2"][k])
    return extra


@jitable
def depth_reading(t, x, p, n_b, key, sample, depth):
    """The depth sensor's sample ``sample`` at ``t`` with its faults (F5).

    Returns
    -------
    depth : float
        Reading [m].
    valid : bool
        False when the sample was lost (a dropout).
    """
    valid = True
    for k in range(p["n_faults"]):
        code = p["fault_kind"][k]
        if DEPTH_BIAS <= code <= DEPTH_SPIKES and _active(t, x, p, n_b, k):
            u_occur = 1.0
            u_sign = 0.0
            if code == DEPTH_SPIKES:
                base = 2 * (np.int64(sample) * MAX_FAULTS + k)
                u_occur = counter_uniform(key, STREAM_SPIKES, base)
                u_sign = counter_uniform(key, STREAM_SPIKES, base + 1)
            depth, ok = depth_sensor_fault(depth, code, t - _start(x, p, n_b, k), p["fault_size"][k],
                                           p["fault_size2"][k], u_occur, u_sign)
            valid = valid and ok
    return depth, valid


@jitable
def pitch_reading(t, x, p, n_b, ws, theta, q):
    """Pitch and pitch-rate readings at ``t`` with a frozen or biased pitch sensor (F6).

    A frozen sensor's values are kept in the workspace from the first reading after its start,
    and forgotten once no frozen fault acts.

    Returns
    -------
    theta : float
        Pitch reading [rad].
    q : float
        Pitch-rate reading [rad/s].
    """
    frozen = False
    theta_m, q_m = theta, q
    for k in range(p["n_faults"]):
        code = p["fault_kind"][k]
        if (code == PITCH_FROZEN or code == PITCH_BIAS) and _active(t, x, p, n_b, k):
            if code == PITCH_FROZEN:
                frozen = True
                if ws[WS_THETA_HELD] != ws[WS_THETA_HELD]:  # NaN: not held yet
                    ws[WS_THETA_HELD] = theta
                    ws[WS_Q_HELD] = q
            theta_m, q_m = pitch_sensor_fault(theta_m, q_m, code, ws[WS_THETA_HELD], ws[WS_Q_HELD],
                                              p["fault_size"][k])
    if not frozen:
        ws[WS_THETA_HELD] = math.nan
        ws[WS_Q_HELD] = math.nan
    return theta_m, q_m
