"""Purge, relief and injector valves: driving pressures, orifice flow, actuator lag.

Pure functions of numbers or numpy arrays (those the plant calls compiled into the engine as they are) (docs/PHYSICS.md V1-V8). Every argument broadcasts, so batches of
shape ``(n_runs,)`` or ``(n_runs, n_bags)`` pass straight through; nothing is
mutated in place and no Python loop runs over the batch.

Sign conventions: pressures are absolute [Pa]; a mass flow is the non-negative rate
from the upstream to the downstream side [kg/s]; a valve opening is a fraction of
the full flow area in [0, 1] [-].
"""

from __future__ import annotations

import numpy as np

from refloat._jit import jitable
from refloat.physics.numeric import anywhere, where
from refloat.constants import GRAVITY, P_ATM, RHO_SEA
from refloat.physics.gas import specific_gas_constant
from refloat.physics.surface import surface_water_pressure

__all__ = [
    "open_bag_valve_pressures",
    "open_bag_overpressure",
    "closed_bag_valve_pressures",
    "critical_pressure_ratio",
    "orifice_mass_flow",
    "valve_opening_rate",
    "solenoid_opening",
    "farrell_velocity_estimate",
]


@jitable
def open_bag_valve_pressures(
    gas_pressure,
    gas_density,
    column_height,
    depth_top,
    rho_water=RHO_SEA,
    gravity=GRAVITY,
    p_atm=P_ATM,
):
    """Upstream and downstream pressures at a top-mounted purge valve (V1).

    p_up = p_j - rho_g g h_j (gas pressure at the top of the gas column) and
    p_dn = p_w(d_top) (sea water just outside the valve; p_atm for a valve above the surface, W1).

    Parameters
    ----------
    gas_pressure : array-like
        Gas pressure at the gas-water interface of the open bag, p_j [Pa].
    gas_density : array-like
        Gas density in the bag [kg/m^3].
    column_height : array-like
        Gas column height h_j [m].
    depth_top : array-like
        Depth of the bag top (valve position), positive down [m].
    rho_water : float
        Sea-water density [kg/m^3].
    gravity : float
        Gravitational acceleration [m/s^2].
    p_atm : float
        Atmospheric pressure [Pa].

    Returns
    -------
    p_up : numpy.ndarray
        Gas pressure at the valve inlet [Pa].
    p_dn : numpy.ndarray
        Water pressure at the valve outlet [Pa].
    """
    p_up = gas_pressure - gas_density * gravity * column_height
    p_dn = surface_water_pressure(depth_top, rho_water, gravity, p_atm)  # a valve above the water vents to the air (W1)
    return p_up, p_dn


@jitable
def open_bag_overpressure(column_height, gas_density, rho_water=RHO_SEA, gravity=GRAVITY):
    """Driving overpressure of an open-bottom bag's purge valve, (rho - rho_g) g h (V2).

    It is at most about 18 kPa for the 1.8 m paper bags and vanishes as the bag
    empties: the purge authority falls with the fill level.

    Parameters
    ----------
    column_height : array-like
        Gas column height h_j [m].
    gas_density : array-like
        Gas density in the bag [kg/m^3].
    rho_water : float
        Sea-water density [kg/m^3].
    gravity : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    numpy.ndarray
        Pressure difference across the valve, p_up - p_dn [Pa].
    """
    return (rho_water - gas_density) * gravity * column_height


@jitable
def closed_bag_valve_pressures(gas_pressure, depth_top, rho_water=RHO_SEA, gravity=GRAVITY, p_atm=P_ATM):
    """Valve pressures of a closed bag, Delta p = p_j - p_w(d_top) (V2, closed bag).

    The gas weight inside a closed bag is neglected (the bag pressure is treated as
    uniform), so p_up = p_j.

    Parameters
    ----------
    gas_pressure : array-like
        Gas pressure in the closed bag [Pa] (see :func:`refloat.physics.bags.closed_bag_state`).
    depth_top : array-like
        Depth of the valve on top of the bag [m].
    rho_water : float
        Sea-water density [kg/m^3].
    gravity : float
        Gravitational acceleration [m/s^2].
    p_atm : float
        Atmospheric pressure [Pa].

    Returns
    -------
    p_up : numpy.ndarray
        Gas pressure at the valve inlet [Pa].
    p_dn : numpy.ndarray
        Water pressure at the valve outlet [Pa].
    """
    p_up = gas_pressure
    p_dn = surface_water_pressure(depth_top, rho_water, gravity, p_atm)  # a valve above the water vents to the air (W1)
    return p_up, p_dn


@jitable
def critical_pressure_ratio(gamma):
    """Critical (choking) pressure ratio r_cr = (2/(gamma+1))^(gamma/(gamma-1)) (V4).

    Parameters
    ----------
    gamma : array-like
        Heat-capacity ratio c_p/c_v of the gas [-], > 1.

    Returns
    -------
    numpy.ndarray
        Downstream-to-upstream pressure ratio below which the flow chokes [-]
        (0.528 for gamma = 1.4).
    """
    return (2.0 / (gamma + 1.0)) ** (gamma / (gamma - 1.0))


@jitable
def orifice_mass_flow(p_up, p_dn, area, cd, temperature, molar_mass, gamma):
    """Compressible isentropic orifice mass flow, subsonic (V3) or choked (V4), with check valve (V5).

    Subsonic, r = p_dn/p_up > r_cr::

        mdot = cd A p_up sqrt(2 gamma/((gamma-1) R_s T)) sqrt(r^(2/gamma) - r^((gamma+1)/gamma))

    choked, r <= r_cr::

        mdot = cd A p_up sqrt(gamma/(R_s T)) (2/(gamma+1))^((gamma+1)/(2(gamma-1)))

    The choked value is the subsonic formula evaluated at r_cr, so the flow is
    implemented as the subsonic formula at max(r, r_cr): it is continuous and has a
    continuous derivative in r at the switch. The factor r^(2/gamma)(1 - r^((gamma-1)/gamma))
    is evaluated with log1p/expm1 of Delta p/p_up, so the small-Delta-p limit
    cd A sqrt(2 rho_g Delta p) (rho_g at the upstream state) is free of cancellation.
    No flow passes for p_dn >= p_up (check valve, V5) or for a non-positive p_up.

    Parameters
    ----------
    p_up : array-like
        Upstream (stagnation) pressure [Pa].
    p_dn : array-like
        Downstream (back) pressure [Pa].
    area : array-like
        Geometric flow area, e.g. opening fraction times full area [m^2].
    cd : array-like
        Discharge coefficient [-] (0.6-0.7, ASSUMED in V6).
    temperature : array-like
        Upstream gas temperature [K].
    molar_mass : array-like
        Molar mass of the gas [kg/mol].
    gamma : array-like
        Heat-capacity ratio of the gas [-].

    Returns
    -------
    numpy.ndarray
        Mass flow from upstream to downstream, >= 0 [kg/s].
    """
    r_s = specific_gas_constant(molar_mass)
    flowing = (p_up > 0.0) & (p_up > p_dn)
    p_up_safe = where(flowing, p_up, 1.0)
    # fractional pressure drop x = (p_up - p_dn)/p_up in (0, 1]; clamp at the choking ratio
    x = where(flowing, (p_up - p_dn) / p_up_safe, 0.0)
    x = np.minimum(x, 1.0 - critical_pressure_ratio(gamma))
    log_r = np.log1p(-x)  # x <= 1 - r_cr < 1, so finite
    # r^(2/g) - r^((g+1)/g) = r^(2/g) * (1 - r^((g-1)/g)), both factors >= 0
    psi = np.exp(2.0 / gamma * log_r) * -np.expm1((gamma - 1.0) / gamma * log_r)
    mdot = (
        cd
        * area
        * p_up_safe
        * np.sqrt(2.0 * gamma / ((gamma - 1.0) * r_s * temperature))
        * np.sqrt(np.maximum(psi, 0.0))
    )
    return where(flowing, mdot, 0.0)


@jitable
def valve_opening_rate(a, a_cmd, tau, max_rate=np.inf):
    """Valve actuator: first-order lag with a rate limit, kept inside [0, 1] (V6).

    da/dt = clip((clip(a_cmd, 0, 1) - a)/tau, -max_rate, max_rate); in addition the
    rate never drives the opening further out of [0, 1] (it is 0 outwards at the
    stops and pulls an out-of-range opening back).

    Parameters
    ----------
    a : array-like
        Current opening fraction [-].
    a_cmd : array-like
        Commanded opening fraction [-]; values outside [0, 1] are saturated.
    tau : array-like
        Actuator time constant tau_v, > 0 [s] (0.2-0.3 s ASSUMED in section 12).
    max_rate : array-like
        Rate limit 1/T_stroke, > 0 [1/s]; ``numpy.inf`` for none.

    Returns
    -------
    numpy.ndarray
        Opening rate da/dt [1/s].

    Raises
    ------
    ValueError
        If any ``tau`` is not positive.
    """
    if anywhere(tau <= 0.0):
        raise ValueError("tau must be positive; use a small tau for a near-instant valve")
    target = np.minimum(np.maximum(a_cmd, 0.0), 1.0)
    rate = np.minimum(np.maximum((target - a) / tau, -max_rate), max_rate)
    rate = where((a >= 1.0) & (rate > 0.0), 0.0, rate)
    return where((a <= 0.0) & (rate < 0.0), 0.0, rate)


def solenoid_opening(time, duty, period, phase=0.0):
    """On/off solenoid opening under pulse-width modulation (V6 option).

    The valve is fully open during the first ``duty * period`` of every PWM period.

    Parameters
    ----------
    time : array-like
        Time [s].
    duty : array-like
        Duty cycle [-], clipped to [0, 1].
    period : array-like
        PWM period, > 0 [s].
    phase : array-like
        Start time of the first PWM period [s].

    Returns
    -------
    numpy.ndarray
        Opening fraction, 0.0 or 1.0 [-].
    """
    local = np.mod(time - phase, period)
    on = local < np.clip(duty, 0.0, 1.0) * period
    return on.astype(float)


def farrell_velocity_estimate(pressure_previous, pressure_now, sample_interval, rho_water=RHO_SEA, gravity=GRAVITY):
    """Ascent-rate estimate from two consecutive pressure samples (V8, Farrell & Wood 2009).

    v_k = (p_{k-1} - p_k) / (rho g Delta t_s), ascent positive. Filter it with
    :func:`refloat.physics.sensors.low_pass_step` before feeding the PID.

    Parameters
    ----------
    pressure_previous : array-like
        Pressure sample p_{k-1} [Pa].
    pressure_now : array-like
        Pressure sample p_k [Pa].
    sample_interval : array-like
        Sampling interval Delta t_s, > 0 [s].
    rho_water : float
        Sea-water density [kg/m^3].
    gravity : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    numpy.ndarray
        Estimated earth-frame ascent rate, positive up [m/s].
    """
    dp = pressure_previous - pressure_now
    return dp / (rho_water * gravity * sample_interval)
