"""Hydrostatics with lift bags (docs/PHYSICS.md B1-B3; [V18] eq. 3-5, 9, 14-16).

Body frame: Fossen NED, x forward, z down, pitch theta positive bow-up. All functions
broadcast over a leading batch dimension.
"""

from __future__ import annotations

import numpy as np

from refloat._jit import jitable

__all__ = [
    "hull_buoyancy",
    "wet_weight",
    "bag_lift",
    "restoring_surge",
    "restoring_heave",
    "restoring_pitch",
]


@jitable
def hull_buoyancy(displacement, height_above_seabed, rho_water, gravity, compressibility=0.0, rho_reference=1025.0):
    """Buoyancy of the hull structure, eq. (3): B = rho g nabla + mu z (rho / rho_0).

    Parameters
    ----------
    displacement : float
        Volume displaced by the hull structure nabla [m^3].
    height_above_seabed : array-like
        z of eq. (3), height of the origin above the seabed [m].
    rho_water : float
        Sea-water density [kg/m^3].
    gravity : float
        Gravitational acceleration [m/s^2].
    compressibility : float
        mu, buoyancy change per metre [N/m] (0 = incompressible hull).
    rho_reference : float
        Standard density rho_0 that mu refers to [kg/m^3].

    Returns
    -------
    numpy.ndarray
        Hull buoyancy [N].
    """
    return rho_water * gravity * displacement + compressibility * height_above_seabed * (rho_water / rho_reference)


@jitable
def wet_weight(mass, displacement, rho_water, gravity):
    """Submerged weight G = W - B of a hull, eq. (9).

    Parameters
    ----------
    mass : float
        Dry mass [kg].
    displacement : float
        Displaced volume [m^3].
    rho_water : float
        Sea-water density [kg/m^3].
    gravity : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    float
        Wet weight [N] (positive when the hull sinks).
    """
    return mass * gravity - rho_water * gravity * displacement


@jitable
def bag_lift(volume, rho_water, rho_gas, gravity):
    """Net lift of the bag gas, eq. (14): B_a = (rho - rho_g) g V.

    Parameters
    ----------
    volume : array-like
        Gas volume at local pressure [m^3].
    rho_water : float
        Sea-water density [kg/m^3].
    rho_gas : array-like
        Gas density at local pressure [kg/m^3].
    gravity : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    numpy.ndarray
        Upward force [N] (buoyancy less the gas weight, B1).
    """
    return (rho_water - rho_gas) * gravity * volume


@jitable
def restoring_surge(weight, buoyancy, theta):
    """Surge component of weight and buoyancy in body axes (x forward), (B - W) sin(theta) (B2).

    Parameters
    ----------
    weight : array-like
        Total weight W [N].
    buoyancy : array-like
        Total buoyancy B (including bag lift) [N].
    theta : array-like
        Pitch angle, bow-up positive [rad].

    Returns
    -------
    numpy.ndarray
        Body-frame surge force, positive forward [N].
    """
    return (buoyancy - weight) * np.sin(theta)


@jitable
def restoring_heave(weight, buoyancy, theta):
    """Heave component of weight and buoyancy in body axes (z down), (W - B) cos(theta) (B2).

    Same as [V18] eq. (4) with the sign of its upward z reversed (B3).

    Parameters
    ----------
    weight : array-like
        Total weight W [N].
    buoyancy : array-like
        Total buoyancy B (including bag lift) [N].
    theta : array-like
        Pitch angle, bow-up positive [rad].

    Returns
    -------
    numpy.ndarray
        Body-frame heave force, positive down [N].
    """
    return (weight - buoyancy) * np.cos(theta)


@jitable
def restoring_pitch(moment_z, moment_x, theta):
    """Pitch moment of weights and buoyancies (B2, Fossen g(eta) moved to the right-hand side).

    M = (sum z_k B_k - sum z_i W_i) sin(theta) + (sum x_k B_k - sum x_i W_i) cos(theta),
    with z down and theta bow-up, so a buoyancy above the centre of gravity (z_k < 0)
    restores and one forward of it (x_k > 0) lifts the bow.

    Parameters
    ----------
    moment_z : array-like
        sum z_k B_k - sum z_i W_i [N m].
    moment_x : array-like
        sum x_k B_k - sum x_i W_i [N m].
    theta : array-like
        Pitch angle, bow-up positive [rad].

    Returns
    -------
    numpy.ndarray
        Pitch moment, bow-up positive [N m].
    """
    return moment_z * np.sin(theta) + moment_x * np.cos(theta)
