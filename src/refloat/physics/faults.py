"""Faults of a lift (docs/PHYSICS.md section 18, F1-F8): kind and trigger codes, and their equations.

The names of the fault kinds and of the triggers, and their codes, are the fault table's
(:mod:`refloat.physics.fault_table`, plain Python for the scenario layer), re-exported here.

Each equation is one small pure function of numbers or numpy arrays (a ``kind`` argument is
one integer code), compiled into the engine as it is:

* F1 :func:`tear_mass_flow` — gas through a tear or leak at the bag top (V3-V5);
* F2 :func:`parted_sling_gas` — the gas a bag takes with it when its sling parts;
* F3 :func:`faulty_valve_rate` — a stuck, failed or slow purge-valve actuator (V6);
* F4 :func:`faulty_supply` — a tripped compressor, a blocked injector, a charge that misfires;
* F5 :func:`depth_sensor_fault` — bias, drift, dropout and spikes of the depth sensor (E3);
* F6 :func:`pitch_sensor_fault` — a frozen or biased pitch sensor;
* F7 :func:`current_gust` — a step or ramp added to the current speed (E1);
* F8 :func:`lost_control_command` — every command frozen.

When a fault acts is :func:`fault_active` (its start resolved by :func:`fault_start_time`).
"""

from __future__ import annotations

import math

import numpy as np

from refloat._jit import jitable
from refloat.physics.fault_table import (  # re-exported: the fault table
    BAG_KINDS,
    BAG_LEAK,
    BAG_TEAR,
    CHARGE_KINDS,
    CHARGE_MISFIRE,
    COMPRESSOR_TRIP,
    CONTROL_LOSS,
    CURRENT_GUST,
    DEPTH_BIAS,
    DEPTH_DRIFT,
    DEPTH_DROPOUT,
    DEPTH_SPIKES,
    FAULT_CLASS_KINDS,
    FAULT_CLASS_TITLES,
    FAULT_CODES,
    FAULT_KINDS,
    FAULT_SPEC,
    FAULT_SPECS,
    INJECTOR_BLOCKED,
    MAX_FAULTS,
    PITCH_BIAS,
    PITCH_FROZEN,
    SLING_PARTS,
    TRIGGERS,
    TRIGGER_BREAKOUT,
    TRIGGER_CODES,
    TRIGGER_DEPTH,
    TRIGGER_NONE,
    TRIGGER_TIME,
    UNTRIGGERED_KINDS,
    VALVE_FAIL_CLOSED,
    VALVE_FAIL_OPEN,
    VALVE_KINDS,
    VALVE_SLOW,
    VALVE_STUCK,
    FaultSpec,
    SizeField,
)
from refloat.physics.numeric import where
from refloat.physics.valves import orifice_mass_flow, valve_opening_rate

__all__ = [
    "MAX_FAULTS", "FAULT_KINDS", "FAULT_CODES", "TRIGGERS", "TRIGGER_CODES", "BAG_KINDS", "VALVE_KINDS",
    "CHARGE_KINDS", "UNTRIGGERED_KINDS", "FAULT_SPECS", "FAULT_SPEC", "FAULT_CLASS_TITLES", "FAULT_CLASS_KINDS",
    "FaultSpec", "SizeField",
    "BAG_LEAK", "BAG_TEAR", "SLING_PARTS", "VALVE_STUCK", "VALVE_FAIL_OPEN", "VALVE_FAIL_CLOSED", "VALVE_SLOW",
    "COMPRESSOR_TRIP", "INJECTOR_BLOCKED", "CHARGE_MISFIRE", "DEPTH_BIAS", "DEPTH_DRIFT", "DEPTH_DROPOUT",
    "DEPTH_SPIKES", "PITCH_FROZEN", "PITCH_BIAS", "CURRENT_GUST", "CONTROL_LOSS",
    "TRIGGER_NONE", "TRIGGER_TIME", "TRIGGER_DEPTH", "TRIGGER_BREAKOUT", "TEAR_DISCHARGE_COEFFICIENT",
    "fault_active", "fault_start_time", "tear_mass_flow", "parted_sling_gas", "faulty_valve_rate", "faulty_supply",
    "depth_sensor_fault", "pitch_sensor_fault", "current_gust", "lost_control_command",
]

#: Discharge coefficient of a tear or leak in the envelope [-]. ASSUMED: a sharp-edged orifice
#: (0.61, the vena-contracta value of ISO 5167 plates at high Reynolds number), below the 0.65 of
#: the purge valves: a tear has no rounded inlet.
TEAR_DISCHARGE_COEFFICIENT = 0.61


@jitable
def fault_active(time, start, duration):
    """Whether a fault acts at ``time``: start <= t < start + duration (F1-F8 triggers).

    Parameters
    ----------
    time : array-like
        Time [s].
    start : array-like
        Start of the fault, ``inf`` until its trigger fired [s].
    duration : array-like
        How long it lasts, ``inf`` to the end of the run [s].

    Returns
    -------
    bool or numpy.ndarray
        True while the fault acts.
    """
    return (time >= start) & (time - start < duration)


@jitable
def fault_start_time(trigger, time, at, delay, breakout_time, depth, free):
    """Start time of a fault whose trigger fires at the step end ``time``, or ``inf`` (F1-F8 triggers).

    ``at_s``: start = at + delay (known from t = 0). ``at_depth_m``: the first step end where the
    hull, free of the seabed, has its origin at or above the depth ``at``: start = t + delay.
    ``breakout``: start = t_b + delay once the hull has broken out. No trigger (a charge that
    misfires): the fault holds from t = 0.

    Parameters
    ----------
    trigger : int
        Trigger code (:data:`TRIGGER_TIME`, :data:`TRIGGER_DEPTH`, :data:`TRIGGER_BREAKOUT`, or 0).
    time : float
        End of the step just taken [s].
    at : float
        Trigger time [s] or depth [m] (unused for the breakout).
    delay : float
        Delay after the trigger [s].
    breakout_time : float
        Breakout time, ``inf`` while held [s].
    depth : float
        True depth of the hull's origin [m].
    free : bool
        Whether the hull is off the seabed.

    Returns
    -------
    float
        Start time [s]; ``inf`` while the trigger has not fired.
    """
    if trigger == TRIGGER_TIME:
        return at + delay
    if trigger == TRIGGER_DEPTH:
        return time + delay if (free and depth <= at) else math.inf
    if trigger == TRIGGER_BREAKOUT:
        return breakout_time + delay
    return 0.0


@jitable
def tear_mass_flow(gas_pressure_top, water_pressure_top, area, temperature, molar_mass, gamma):
    """Gas leaving a bag through a tear or leak of area A_t at its top (F1; V3-V5 with the tear's C_d).

    The tear is an orifice from the gas at the bag top (p_j less the gas column's weight, V1) to
    the sea water there; nothing flows when the water side is at or above the gas (V5).

    Parameters
    ----------
    gas_pressure_top : array-like
        Gas pressure at the bag top [Pa].
    water_pressure_top : array-like
        Water pressure at the bag top [Pa].
    area : array-like
        Tear area A_t [m^2].
    temperature : array-like
        Gas temperature [K].
    molar_mass : array-like
        Molar mass of the gas [kg/mol].
    gamma : array-like
        Heat-capacity ratio [-].

    Returns
    -------
    numpy.ndarray
        Mass flow out of the bag, >= 0 [kg/s].
    """
    return orifice_mass_flow(gas_pressure_top, water_pressure_top, area, TEAR_DISCHARGE_COEFFICIENT, temperature,
                             molar_mass, gamma)


@jitable
def parted_sling_gas(mass, parted):
    """Gas a bag keeps on the vessel and gas it takes away when its sling parts (F2).

    A parted bag leaves with all its gas: from then on it adds no buoyancy, gas weight or
    inertia to the hull, and its gas counts as lost.

    Parameters
    ----------
    mass : array-like
        Gas mass in the bag [kg].
    parted : array-like of bool
        Whether the sling has parted.

    Returns
    -------
    kept : numpy.ndarray
        Gas left on the vessel [kg].
    lost : numpy.ndarray
        Gas lost with the bag [kg].
    """
    return where(parted, 0.0, mass), where(parted, mass, 0.0)


@jitable
def faulty_valve_rate(kind, opening, command, tau, max_rate, factor):
    """Opening rate of a purge-valve actuator with a fault (F3; V6 otherwise).

    ``valve_stuck``: the opening holds (rate 0). ``valve_fail_open`` / ``valve_fail_closed``:
    the actuator drives to 1 / 0 whatever the command. ``valve_slow``: time constant and stroke
    time x ``factor``. Any other kind: the healthy actuator.

    Parameters
    ----------
    kind : int
        Fault code.
    opening : array-like
        Valve opening [-].
    command : array-like
        Commanded opening [-].
    tau : array-like
        Actuator time constant tau_v [s].
    max_rate : array-like
        Rate limit 1/T_stroke [1/s].
    factor : array-like
        Slow-down factor (> 1) of ``valve_slow`` [-].

    Returns
    -------
    numpy.ndarray
        Opening rate [1/s].
    """
    if kind == VALVE_STUCK:
        return opening * 0.0
    if kind == VALVE_FAIL_OPEN:
        return valve_opening_rate(opening, 1.0, tau, max_rate)
    if kind == VALVE_FAIL_CLOSED:
        return valve_opening_rate(opening, 0.0, tau, max_rate)
    if kind == VALVE_SLOW:
        return valve_opening_rate(opening, command, tau * factor, max_rate / factor)
    return valve_opening_rate(opening, command, tau, max_rate)


@jitable
def faulty_supply(injector_capacity, charge_flow, tripped, blocked_factor, charge_fires):
    """Injector capacity and charge flow with supply faults (F4).

    A tripped compressor delivers nothing from the reservoir (its charges still burn into it); a
    partly blocked injector passes ``blocked_factor`` of its flow (the orifice flow V3-V4 is linear
    in C_d, so C_d x k is flow x k); a charge that misfires releases no gas.

    Parameters
    ----------
    injector_capacity : array-like
        Healthy injector capacity [kg/s].
    charge_flow : array-like
        Healthy gas flow of a charge [kg/s].
    tripped : array-like of bool
        Whether the compressor has tripped.
    blocked_factor : array-like
        C_d factor of the injector, 1 when unblocked [-].
    charge_fires : array-like of bool
        Whether the charge fires.

    Returns
    -------
    capacity : numpy.ndarray
        Injector capacity [kg/s].
    charge : numpy.ndarray
        Charge flow [kg/s].
    """
    return where(tripped, 0.0, injector_capacity * blocked_factor), where(charge_fires, charge_flow, 0.0)


@jitable
def depth_sensor_fault(depth, kind, elapsed, size, size2, u_occur, u_sign):
    """The depth sensor's reading with a fault, and whether a sample arrived (F5).

    ``depth_bias``: reading + b. ``depth_drift``: reading + rate x (t - start). ``depth_dropout``:
    no sample (the reading is returned unchanged and flagged invalid; the sensor holds its last
    sample). ``depth_spikes``: + s or - s (even odds, by ``u_sign``) in a sample whose uniform
    ``u_occur`` is below the probability p.

    Parameters
    ----------
    depth : float
        Healthy reading [m].
    kind : int
        Fault code.
    elapsed : float
        Time since the fault started [s].
    size : float
        Bias b [m], drift rate [m/s] or spike size s [m].
    size2 : float
        Spike probability p per sample [-].
    u_occur, u_sign : float
        Uniforms in (0, 1) of this sample [-].

    Returns
    -------
    reading : float
        Depth reading [m].
    valid : bool
        False for a lost sample.
    """
    if kind == DEPTH_BIAS:
        return depth + size, True
    if kind == DEPTH_DRIFT:
        return depth + size * elapsed, True
    if kind == DEPTH_DROPOUT:
        return depth, False
    if kind == DEPTH_SPIKES and u_occur < size2:
        return depth + (size if u_sign < 0.5 else -size), True
    return depth, True


@jitable
def pitch_sensor_fault(theta, q, kind, theta_held, q_held, bias):
    """Pitch and pitch-rate readings with a faulty pitch sensor (F6).

    ``pitch_frozen``: both read the values held at the fault's start. ``pitch_bias``: theta + bias.

    Parameters
    ----------
    theta, q : float
        True pitch [rad] and pitch rate [rad/s].
    kind : int
        Fault code.
    theta_held, q_held : float
        Readings at the fault's start [rad], [rad/s].
    bias : float
        Pitch bias [rad].

    Returns
    -------
    theta : float
        Pitch reading [rad].
    q : float
        Pitch-rate reading [rad/s].
    """
    if kind == PITCH_FROZEN:
        return theta_held, q_held
    if kind == PITCH_BIAS:
        return theta + bias, q
    return theta, q


@jitable
def current_gust(elapsed, delta, ramp):
    """Current speed added by a gust (F7): a step of delta, or a linear ramp to delta over ``ramp``.

    Parameters
    ----------
    elapsed : array-like
        Time since the gust started, >= 0 [s].
    delta : array-like
        Added speed Delta U [m/s].
    ramp : array-like
        Ramp time, 0 for a step [s].

    Returns
    -------
    numpy.ndarray
        Added current speed [m/s].
    """
    return delta * where(ramp > 0.0, np.minimum(elapsed / np.maximum(ramp, 1e-300), 1.0), 1.0)


@jitable
def lost_control_command(fill, valve_rate, lost):
    """Inflow demand and purge-valve rate while control is lost (F8): inflow stops, valves hold.

    Parameters
    ----------
    fill : array-like
        Commanded inflow [m^3/s].
    valve_rate : array-like
        Valve opening rate under the command [1/s].
    lost : array-like of bool
        Whether control is lost.

    Returns
    -------
    fill : numpy.ndarray
        Inflow demand [m^3/s].
    valve_rate : numpy.ndarray
        Valve opening rate [1/s].
    """
    return where(lost, 0.0, fill), where(lost, 0.0, valve_rate)
