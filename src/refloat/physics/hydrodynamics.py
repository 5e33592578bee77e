"""Hydrodynamic derivatives of [V18] eq. (8), corrected (docs/PHYSICS.md H2).

[V18] prints the added-mass and damping symbols identically (Z_w for both Z_wdot and
Z_w, ...) and leaves the forward speed U out of the damping terms. The corrected
dimensional forms are, with l the vessel length and U a reference speed:

==========  ===================  ==========  ===================
Z_wdot      1/2 rho l^3 Z'_wdot  Z_w         1/2 rho l^2 U Z'_w
Z_qdot      1/2 rho l^4 Z'_qdot  Z_q         1/2 rho l^3 U Z'_q
M_wdot      1/2 rho l^4 M'_wdot  M_w         1/2 rho l^3 U M'_w
M_qdot      1/2 rho l^5 M'_qdot  M_q         1/2 rho l^4 U M'_q
==========  ===================  ==========  ===================

The derivative values are the same in the NED body frame and in [V18]'s z-up,
bow-down-positive frame, because w and q change sign together with Z and M.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Derivatives", "dimensional_derivatives"]


@dataclass(frozen=True)
class Derivatives:
    """Dimensional hydrodynamic derivatives.

    Attributes
    ----------
    z_wdot : float
        Heave added mass [kg].
    z_qdot : float
        Heave force per pitch acceleration [kg m].
    m_wdot : float
        Pitch moment per heave acceleration [kg m].
    m_qdot : float
        Pitch added inertia [kg m^2].
    z_w : float
        Heave damping [kg/s].
    z_q : float
        Heave force per pitch rate [kg m/s].
    m_w : float
        Pitch moment per heave velocity [kg m/s].
    m_q : float
        Pitch damping [kg m^2/s].
    """

    z_wdot: float
    z_qdot: float
    m_wdot: float
    m_qdot: float
    z_w: float
    z_q: float
    m_w: float
    m_q: float


def dimensional_derivatives(nondimensional, length, rho_water, reference_speed):
    """Dimensional derivatives from the non-dimensional ones, eq. (8) corrected (H2).

    Parameters
    ----------
    nondimensional : mapping
        Keys ``z_wdot, z_qdot, m_wdot, m_qdot, z_w, z_q, m_w, m_q`` [-].
    length : float
        Reference length l [m].
    rho_water : float
        Sea-water density [kg/m^3].
    reference_speed : float
        Reference speed U of the damping terms [m/s] (ASSUMED 1 m/s in paper mode).

    Returns
    -------
    Derivatives
        Dimensional values [kg, kg m, kg m^2, kg/s, kg m/s, kg m^2/s].
    """
    d = nondimensional
    half_rho = 0.5 * rho_water
    u = reference_speed
    return Derivatives(
        z_wdot=half_rho * length**3 * d["z_wdot"],
        z_qdot=half_rho * length**4 * d["z_qdot"],
        m_wdot=half_rho * length**4 * d["m_wdot"],
        m_qdot=half_rho * length**5 * d["m_qdot"],
        z_w=half_rho * length**2 * u * d["z_w"],
        z_q=half_rho * length**3 * u * d["z_q"],
        m_w=half_rho * length**3 * u * d["m_w"],
        m_q=half_rho * length**4 * u * d["m_q"],
    )
