"""Lift-bag gas: ambient pressure, equation of state, density and Boyle expansion.

Pure array functions (docs/PHYSICS.md G1, G2, G3, G7). Every argument broadcasts, so a
batch of runs of shape ``(n_runs,)`` or ``(n_runs, n_bags)`` passes straight through.
"""

from __future__ import annotations

import numpy as np

from refloat._jit import jitable

from refloat.constants import GRAVITY, P_ATM, R_UNIVERSAL, RHO_SEA

__all__ = [
    "ambient_pressure",
    "specific_gas_constant",
    "gas_density",
    "gas_volume",
    "gas_mass",
    "boyle_expansion_rate",
]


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
    return compressibility * np.asarray(mass, dtype=float) * R_UNIVERSAL * temperature / (molar_mass * pressure)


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
    return np.asarray(volume, dtype=float) * pressure * molar_mass / (compressibility * R_UNIVERSAL * temperature)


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
