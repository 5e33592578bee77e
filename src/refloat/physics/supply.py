"""Inflation supply: reservoir blow-down, injector flow, finite gas budget, gas generators.

Pure functions of numbers or numpy arrays (those the plant calls compiled into the engine as they are) (docs/PHYSICS.md A1-A4). Every argument broadcasts, so batches of
shape ``(n_runs,)``, ``(n_runs, n_bags)`` or ``(n_runs, n_charges)`` pass straight
through; nothing is mutated in place and no Python loop runs over the batch.

For per-bag injectors fed by one reservoir per run, pass run-level quantities with a
trailing axis, e.g. ``supply_mass[:, None]`` against ``(n_runs, n_bags)`` bag arrays.
"""

from __future__ import annotations

import numpy as np

from refloat._jit import jitable
from refloat.physics.numeric import where
from refloat.physics.gas import specific_gas_constant
from refloat.physics.valves import orifice_mass_flow

__all__ = [
    "reservoir_pressure",
    "reservoir_adiabatic_state",
    "injector_mass_flow",
    "limit_total_flow",
    "supply_mass_rate",
    "generator_mass_flow",
    "generator_mass_released",
]


@jitable
def reservoir_pressure(mass, volume, temperature, molar_mass, compressibility=1.0):
    """Reservoir (bottle / plenum) pressure, isothermal blow-down p_s = Z m_s R_s T_s / V_s (A1).

    Parameters
    ----------
    mass : array-like
        Gas mass left in the reservoir m_s [kg]; negative values are treated as 0.
    volume : array-like
        Reservoir volume V_s [m^3].
    temperature : array-like
        Reservoir gas temperature T_s [K] (constant: isothermal default, ASSUMED).
    molar_mass : array-like
        Molar mass of the gas [kg/mol].
    compressibility : array-like
        Compressibility factor Z [-] (1 ASSUMED; at 200 bar real N2/air deviate by ~5-10 %).

    Returns
    -------
    numpy.ndarray
        Absolute reservoir pressure [Pa].
    """
    return compressibility * np.maximum(mass, 0.0) * specific_gas_constant(molar_mass) * temperature / volume


@jitable
def reservoir_adiabatic_state(mass, initial_mass, initial_pressure, initial_temperature, gamma):
    """Reservoir pressure and temperature for an adiabatic (isentropic) blow-down (A1 option).

    At fixed volume the density is proportional to the mass, so
    p_s = p_0 (m_s/m_0)^gamma and T_s = T_0 (m_s/m_0)^(gamma-1).

    Parameters
    ----------
    mass : array-like
        Gas mass left m_s [kg]; negative values are treated as 0.
    initial_mass : array-like
        Initial gas mass m_0, > 0 [kg].
    initial_pressure : array-like
        Initial pressure p_0 [Pa].
    initial_temperature : array-like
        Initial temperature T_0 [K].
    gamma : array-like
        Heat-capacity ratio [-].

    Returns
    -------
    pressure : numpy.ndarray
        Reservoir pressure [Pa].
    temperature : numpy.ndarray
        Reservoir gas temperature [K] (0 K for an empty reservoir, where it no longer
        matters because no gas flows).

    Notes
    -----
    ASSUMED: no heat exchange with the bottle wall (the isothermal default is the
    opposite limit); the real blow-down lies between the two.
    """
    ratio = np.maximum(mass, 0.0) / initial_mass
    pressure = initial_pressure * ratio**gamma
    temperature = initial_temperature * ratio ** (gamma - 1.0)
    return pressure, temperature


@jitable
def injector_mass_flow(
    supply_pressure,
    bag_pressure,
    opening,
    area_max,
    cd,
    temperature,
    molar_mass,
    gamma,
    supply_mass,
):
    """Inflation injector flow from the reservoir into a bag (A2: V3/V4 with area a_in A_in,max).

    The flow is zero when the reservoir is empty (m_s <= 0, finite budget), when the
    valve is shut, or when the bag pressure is not below the supply pressure (check
    valve, V5). At depth it chokes whenever p_s > 1.9 p_j.

    Parameters
    ----------
    supply_pressure : array-like
        Reservoir pressure p_s [Pa].
    bag_pressure : array-like
        Bag gas pressure p_j [Pa].
    opening : array-like
        Injector valve opening a_in [-], clipped to [0, 1].
    area_max : array-like
        Full injector flow area A_in,max [m^2].
    cd : array-like
        Discharge coefficient [-].
    temperature : array-like
        Reservoir gas temperature [K].
    molar_mass : array-like
        Molar mass of the gas [kg/mol].
    gamma : array-like
        Heat-capacity ratio [-].
    supply_mass : array-like
        Gas mass left in the reservoir m_s [kg].

    Returns
    -------
    numpy.ndarray
        Injected mass flow, >= 0 [kg/s].
    """
    area = np.minimum(np.maximum(opening, 0.0), 1.0) * area_max
    mdot = orifice_mass_flow(supply_pressure, bag_pressure, area, cd, temperature, molar_mass, gamma)
    return where(supply_mass > 0.0, mdot, 0.0)


@jitable
def limit_total_flow(demand_total, max_total, available=1.0):
    """Aggregate inflow under the limit, and the factor that scales every bag's demand to it (A4).

    total = min(sum_j mdot_j, mdot_in,max) a and scale = total / sum_j mdot_j (1 with no demand):
    each bag's realised inflow is its demand times ``scale``, so the limit is shared in
    proportion to the demands.

    Parameters
    ----------
    demand_total : array-like
        Sum of the per-bag mass-flow demands, >= 0 [kg/s]; sum over the bag axis for arrays.
    max_total : array-like
        Aggregate limit mdot_in,max [kg/s] (8 kg/s ASSUMED default in A4); the plant passes the
        smaller of it and the injector capacity (A2).
    available : array-like
        Fraction of the flow the remaining budget still allows, in [0, 1] [-] (the plant tapers
        it to 0 over the last of the reservoir's gas, A1).

    Returns
    -------
    total : numpy.ndarray or float
        Realised aggregate inflow [kg/s].
    scale : numpy.ndarray or float
        Factor on each bag's demand [-].
    """
    total = np.minimum(demand_total, max_total) * available
    scale = where(demand_total > 0.0, total / where(demand_total > 0.0, demand_total, 1.0), 1.0)
    return total, scale


@jitable
def supply_mass_rate(inflow_total, charge_flow=0.0):
    """Rate of change of the reservoir mass, dm_s/dt = sum_c mdot_c - sum_j mdot_in,j (A1, A3).

    Parameters
    ----------
    inflow_total : array-like
        Injected mass flow summed over the bags [kg/s].
    charge_flow : array-like
        Gas-generator output summed over the charges (:func:`generator_mass_flow`), which
        feeds the reservoir [kg/s].

    Returns
    -------
    numpy.ndarray or float
        Reservoir mass rate [kg/s] (<= 0 without charges).
    """
    return charge_flow - inflow_total


@jitable
def generator_mass_flow(time, fire_time, burn_time, charge_mass):
    """Gas-generator charge output, fixed burn m_c/t_burn on [t_fire, t_fire + t_burn) (A3).

    Parameters
    ----------
    time : array-like
        Current time [s]; e.g. shape ``(n_runs, 1)`` against charges ``(n_runs, n_charges)``.
    fire_time : array-like
        Ignition time t_fire of each charge [s]; ``numpy.inf`` for a charge not yet fired.
    burn_time : array-like
        Burn duration t_burn, > 0 [s] (about 15 s from SuSy's 0.5 m^3 -> 500 m^3 figure).
    charge_mass : array-like
        Gas mass of each charge m_c [kg].

    Returns
    -------
    numpy.ndarray
        Mass flow of each charge, >= 0 [kg/s]; sum over the charge axis for the total.

    Notes
    -----
    ASSUMED (A3): non-throttleable constant burn rate, gas delivered at T_in (the
    isothermal default takes it at the water temperature). The rate is discontinuous
    at t_fire and t_fire + t_burn: adaptive integrators should stop at these times.
    """
    burning = (time >= fire_time) & (time < fire_time + burn_time) & (burn_time > 0.0)
    return where(burning, charge_mass / where(burn_time > 0.0, burn_time, 1.0), 0.0)


@jitable
def generator_mass_released(time, fire_time, burn_time, charge_mass):
    """Cumulative gas mass released by each charge, m_c clip((t - t_fire)/t_burn, 0, 1) (A3).

    The exact integral of :func:`generator_mass_flow`; use it for event-based
    stepping or to check the gas budget.

    Parameters
    ----------
    time : array-like
        Current time [s].
    fire_time : array-like
        Ignition time of each charge [s]; ``numpy.inf`` for unfired.
    burn_time : array-like
        Burn duration, > 0 [s].
    charge_mass : array-like
        Gas mass of each charge [kg].

    Returns
    -------
    numpy.ndarray
        Mass released so far by each charge [kg].
    """
    elapsed = np.maximum(time - fire_time, 0.0)  # an unfired charge (t_fire = inf) gives 0
    burn_safe = where(burn_time > 0.0, burn_time, 1.0)
    fraction = where(burn_time > 0.0, np.minimum(np.maximum(elapsed / burn_safe, 0.0), 1.0),
                        where(elapsed > 0.0, 1.0, 0.0))
    return charge_mass * fraction
