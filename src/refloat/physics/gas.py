"""Lift-bag gas: ambient pressure, equation of state, density and Boyle expansion.

Pure functions of numbers or numpy arrays, compiled into the engine as they are (docs/PHYSICS.md G1, G2, G3, G6, G7). Every argument broadcasts, so a
batch of runs of shape ``(n_runs,)`` or ``(n_runs, n_bags)`` passes straight through.
"""

from __future__ import annotations

import numpy as np

from refloat._jit import jitable
from refloat.physics.numeric import where
from refloat.constants import GRAVITY, P_ATM, R_UNIVERSAL, RHO_SEA

__all__ = [
    "ambient_pressure",
    "specific_gas_constant",
    "gas_density",
    "gas_volume",
    "gas_mass",
    "boyle_expansion_rate",
    "polytropic_temperature",
    "polytropic_pressure",
    "gas_temperature_rate",
]

#: Smallest positive normal double: a floor that keeps fractional powers of a pressure real [Pa].
_TINY = 2.2250738585072014e-308


@jitable
def ambient_pressure(depth, rho_water=RHO_SEA, gravity=GRAVITY, p_atm=P_ATM):
    """Hydrostatic water pressure at a depth (G1).

    Parameters
    ----------
    depth : array-like
        Depth below the sea surface, positive down [m].
    rho_water : float
        Sea-water density [kg/m^3].
    gravity : float
        Gravitational acceleration [m/s^2].
    p_atm : float
        Atmospheric pressure at the surface [Pa].

    Returns
    -------
    numpy.ndarray
        Absolute pressure [Pa].
    """
    return p_atm + rho_water * gravity * depth


@jitable
def specific_gas_constant(molar_mass):
    """Specific gas constant R_s = R_u / M (G2).

    Parameters
    ----------
    molar_mass : float
        Molar mass of the gas [kg/mol].

    Returns
    -------
    float
        Specific gas constant [J/(kg K)].
    """
    return R_UNIVERSAL / molar_mass


@jitable
def gas_density(pressure, temperature, molar_mass, compressibility=1.0):
    """Ideal-gas density rho_g = p M / (Z R_u T) (G7).

    Parameters
    ----------
    pressure : array-like
        Absolute gas pressure [Pa].
    temperature : array-like
        Gas temperature [K].
    molar_mass : float
        Molar mass [kg/mol].
    compressibility : float
        Compressibility factor Z [-] (1 = ideal gas, G2).

    Returns
    -------
    numpy.ndarray
        Gas density [kg/m^3].
    """
    return pressure * molar_mass / (compressibility * R_UNIVERSAL * temperature)


@jitable
def gas_volume(mass, pressure, temperature, molar_mass, compressibility=1.0):
    """Volume occupied by a gas mass at a pressure, V = Z m R_s T / p (G2).

    Parameters
    ----------
    mass : array-like
        Gas mass [kg].
    pressure : array-like
        Absolute pressure [Pa].
    temperature : array-like
        Temperature [K].
    molar_mass : float
        Molar mass [kg/mol].
    compressibility : float
        Compressibility factor Z [-].

    Returns
    -------
    numpy.ndarray
        Gas volume [m^3].
    """
    return compressibility * mass * R_UNIVERSAL * temperature / (molar_mass * pressure)


@jitable
def gas_mass(volume, pressure, temperature, molar_mass, compressibility=1.0):
    """Gas mass filling a volume at a pressure, m = p V / (Z R_s T) (G2).

    Parameters
    ----------
    volume : array-like
        Gas volume [m^3].
    pressure : array-like
        Absolute pressure [Pa].
    temperature : array-like
        Temperature [K].
    molar_mass : float
        Molar mass [kg/mol].
    compressibility : float
        Compressibility factor Z [-].

    Returns
    -------
    numpy.ndarray
        Gas mass [kg].
    """
    return volume * pressure * molar_mass / (compressibility * R_UNIVERSAL * temperature)


@jitable
def boyle_expansion_rate(volume, pressure, ascent_rate, rho_water=RHO_SEA, gravity=GRAVITY):
    """Isothermal expansion rate of a fixed gas mass while ascending (G7, second term).

    dV/dt = V rho g w_up / p, from p V = const and dp/dt = -rho g w_up.

    Parameters
    ----------
    volume : array-like
        Current gas volume [m^3].
    pressure : array-like
        Current absolute gas pressure [Pa].
    ascent_rate : array-like
        Earth-frame ascent rate, positive up [m/s].
    rho_water : float
        Sea-water density [kg/m^3].
    gravity : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    numpy.ndarray
        Volume rate of change [m^3/s].
    """
    return volume * rho_water * gravity * ascent_rate / pressure

@jitable
def polytropic_temperature(pressure, pressure_ref, temperature_ref, n):
    """Gas temperature on a polytrope p V^n = const, T = T_ref (p/p_ref)^((n-1)/n) (G6 option).

    Use it as a cheap sensitivity knob instead of the energy equation: n = 1 is
    isothermal (the G3 default), n = gamma = 1.4 adiabatic.

    Parameters
    ----------
    pressure : array-like
        Current gas pressure, > 0 [Pa].
    pressure_ref : array-like
        Pressure of the reference state (e.g. at the start of the ascent), > 0 [Pa].
    temperature_ref : array-like
        Temperature of the reference state [K].
    n : array-like
        Polytropic exponent, 1 <= n <= 1.4 [-].

    Returns
    -------
    numpy.ndarray
        Gas temperature [K].

    Notes
    -----
    ASSUMED (G6): a polytrope describes a fixed gas mass; with inflow or purge the
    reference state is a modelling choice of the caller. Non-positive pressures are
    floored at a tiny positive value so that no fractional power of a negative number
    is taken.
    """
    ratio = np.maximum(pressure, _TINY) / pressure_ref
    return temperature_ref * ratio ** ((n - 1.0) / n)


def polytropic_pressure(volume, volume_ref, pressure_ref, n):
    """Pressure of a fixed gas mass on a polytrope, p = p_ref (V_ref/V)^n (G6 option).

    Parameters
    ----------
    volume : array-like
        Current gas volume, > 0 [m^3].
    volume_ref : array-like
        Reference volume [m^3].
    pressure_ref : array-like
        Reference pressure [Pa].
    n : array-like
        Polytropic exponent [-].

    Returns
    -------
    numpy.ndarray
        Gas pressure [Pa].
    """
    ratio = np.asarray(volume_ref, dtype=float) / np.maximum(np.asarray(volume, dtype=float), _TINY)
    return np.asarray(pressure_ref, dtype=float) * ratio ** np.asarray(n, dtype=float)


def gas_temperature_rate(
    temperature,
    mass,
    pressure,
    volume_rate,
    mass_in_rate,
    mass_out_rate,
    *,
    inflow_temperature,
    water_temperature,
    heat_transfer,
    molar_mass,
    gamma,
    mass_floor=1e-9,
):
    """Lumped energy equation of the gas in one bag (G6).

    m c_v dT/dt = mdot_in (c_p T_in - c_v T) - mdot_out R_s T - p dV/dt + hA (T_w - T),

    with c_v = R_s/(gamma - 1) and c_p = gamma c_v. ``mdot_out`` collects every
    outflow (purge, spill, relief), which leaves at the bag temperature.

    Parameters
    ----------
    temperature : array-like
        Gas temperature T [K].
    mass : array-like
        Gas mass m [kg].
    pressure : array-like
        Gas pressure p [Pa].
    volume_rate : array-like
        Rate of change of the gas volume dV/dt [m^3/s].
    mass_in_rate : array-like
        Inflow mdot_in, >= 0 [kg/s].
    mass_out_rate : array-like
        Total outflow mdot_out, >= 0 [kg/s].
    inflow_temperature : array-like
        Temperature of the injected gas T_in [K].
    water_temperature : array-like
        Sea-water temperature T_w [K].
    heat_transfer : array-like
        Heat-transfer conductance hA between gas and water [W/K]. No value is known
        (docs/PHYSICS.md section 16, open question 7); 0 gives an adiabatic bag.
    molar_mass : array-like
        Molar mass of the gas [kg/mol].
    gamma : array-like
        Heat-capacity ratio [-].
    mass_floor : float
        Below this gas mass the temperature is frozen (rate 0) [kg].

    Returns
    -------
    numpy.ndarray
        Temperature rate dT/dt [K/s].

    Notes
    -----
    ASSUMED: an (almost) empty bag has no defined temperature; its rate is 0 below
    ``mass_floor`` and the caller should reset T (e.g. to T_in or T_w) when filling
    starts.
    """
    gamma = np.asarray(gamma, dtype=float)
    r_s = specific_gas_constant(np.asarray(molar_mass, dtype=float))
    cv = r_s / (gamma - 1.0)
    cp = gamma * cv
    t = np.asarray(temperature, dtype=float)
    m = np.asarray(mass, dtype=float)
    power = (
        np.asarray(mass_in_rate, dtype=float) * (cp * np.asarray(inflow_temperature, dtype=float) - cv * t)
        - np.asarray(mass_out_rate, dtype=float) * r_s * t
        - np.asarray(pressure, dtype=float) * np.asarray(volume_rate, dtype=float)
        + np.asarray(heat_transfer, dtype=float) * (np.asarray(water_temperature, dtype=float) - t)
    )
    present = m > mass_floor
    return where(present, power / (where(present, m, 1.0) * cv), 0.0)
