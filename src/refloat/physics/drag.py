"""Physical-mode hydrodynamics: plate added mass, quadratic cross-flow drag, linear damping.

Pure functions of numbers or numpy arrays (the drag terms compiled into the engine as they are) (docs/PHYSICS.md H1 physical mode, H3, H4). Every argument
broadcasts, so batches of shape ``(n_runs,)`` or ``(n_runs, n_bags)`` pass straight
through; nothing is mutated in place and no Python loop runs over the batch.

Body axes as in docs/PHYSICS.md section 2: x forward, z down, pitch positive bow-up, so a
point at x moves down at w - x q. Forces are along body z (down positive) [N],
moments about body y (bow-up positive) [N m].
"""

from __future__ import annotations

import numpy as np

from refloat._jit import jitable
from refloat.physics.numeric import where
from refloat.constants import GRAVITY, RHO_SEA

__all__ = [
    "heave_added_mass",
    "pitch_added_inertia",
    "surge_added_mass",
    "crossflow_drag",
    "bag_drag",
    "surge_drag",
    "critical_damping",
    "boyle_heave_stiffness",
    "linear_damping",
]


def heave_added_mass(breadth, length, bag_volume=0.0, ca_plate=0.757, ca_bag=0.5, rho_water=RHO_SEA):
    """Heave added mass of a flat pontoon with lift bags, m_az = C_A rho (pi/4) B^2 L + C_A,bag rho V_bags (H1).

    Parameters
    ----------
    breadth : array-like
        Pontoon breadth B [m].
    length : array-like
        Pontoon length L [m].
    bag_volume : array-like
        Total envelope volume of all bags, sum_j V_bag,j [m^3] (sum over bags first).
    ca_plate : array-like
        Rectangular-plate coefficient C_A [-] (0.757 for L/B = 2).
    ca_bag : array-like
        Bag added-mass coefficient C_A,bag [-].
    rho_water : float
        Sea-water density [kg/m^3].

    Returns
    -------
    numpy.ndarray
        Heave added mass [kg] (about 38.4 t for the paper pontoon with 6 bags).

    Notes
    -----
    ASSUMED (H1): C_A = 0.757 from the DNV-RP-C205/H103 plate table as recalled
    (unverified; a finite pontoon height lowers it), C_A,bag = 0.5; the increase near
    the seabed is not modelled.
    """
    b = np.asarray(breadth, dtype=float)
    plate = np.asarray(ca_plate, dtype=float) * rho_water * np.pi / 4.0 * b * b * np.asarray(length, dtype=float)
    return plate + np.asarray(ca_bag, dtype=float) * rho_water * np.asarray(bag_volume, dtype=float)


def pitch_added_inertia(breadth, length, ca_plate=0.757, strip_factor=0.8, rho_water=RHO_SEA):
    """Pitch added moment of inertia, I_ay = 0.8 C_A rho (pi/4) B^2 L^3 / 12 (H1).

    Parameters
    ----------
    breadth : array-like
        Pontoon breadth B [m].
    length : array-like
        Pontoon length L [m].
    ca_plate : array-like
        Rectangular-plate coefficient C_A [-].
    strip_factor : array-like
        Strip-theory reduction factor [-] (0.8 in H1).
    rho_water : float
        Sea-water density [kg/m^3].

    Returns
    -------
    numpy.ndarray
        Pitch added inertia about CO [kg m^2] (about 7.9e4 for the paper pontoon).

    Notes
    -----
    ASSUMED (H1): strip estimate; the bags' contribution to pitch added inertia is
    not included (the spec gives none).
    """
    b = np.asarray(breadth, dtype=float)
    length = np.asarray(length, dtype=float)
    return (
        np.asarray(strip_factor, dtype=float)
        * np.asarray(ca_plate, dtype=float)
        * rho_water
        * np.pi
        / 4.0
        * b
        * b
        * length**3
        / 12.0
    )


def surge_added_mass(length, breadth, height, coefficient=0.1, rho_water=RHO_SEA):
    """Surge added mass, m_ax = 0.1 rho L B H_p (H1).

    Parameters
    ----------
    length : array-like
        Pontoon length L [m].
    breadth : array-like
        Pontoon breadth B [m].
    height : array-like
        Pontoon height H_p [m] (1.5 m ASSUMED in section 12).
    coefficient : array-like
        Fraction of the displaced mass [-] (0.1 ASSUMED in H1).
    rho_water : float
        Sea-water density [kg/m^3].

    Returns
    -------
    numpy.ndarray
        Surge added mass [kg].
    """
    return (
        np.asarray(coefficient, dtype=float)
        * rho_water
        * np.asarray(length, dtype=float)
        * np.asarray(breadth, dtype=float)
        * np.asarray(height, dtype=float)
    )


@jitable
def _strip_integrals(w, q, length):
    """Exact I0 = int |f| f dx and I1 = int x |f| f dx, f = w - q x, x in [-L/2, L/2]."""
    half = 0.5 * length
    sign_change = np.abs(w) < np.abs(q) * half
    # no root inside the hull: f keeps the sign of w, the integrand is sign(w) f^2 (a polynomial)
    i0_poly = np.sign(w) * (w * w * length + q * q * length**3 / 12.0)
    i1_poly = -np.abs(w) * q * length**3 / 6.0
    # root inside (|w| < |q| L/2, hence q != 0): with s = w/(q L/2) in (-1, 1), integrating the two
    # polynomial pieces on either side of the root x = w/q and simplifying gives
    #   I0 = q|q| (L/2)^3 (2 s + 2 s^3/3),   I1 = -q|q| (L/2)^4 (3 + 6 s^2 - s^4)/6,
    # which match the polynomial branch at |s| = 1 and never divide by a small q
    q_half = where(sign_change, q * half, 1.0)
    s = where(sign_change, w / q_half, 0.0)
    qq = q * np.abs(q)
    i0_root = qq * half**3 * (2.0 * s + 2.0 * s**3 / 3.0)
    i1_root = -qq * half**4 * (3.0 + 6.0 * s * s - s**4) / 6.0
    return where(sign_change, i0_root, i0_poly), where(sign_change, i1_root, i1_poly)


@jitable
def crossflow_drag(w_r, q, breadth, length, cd=1.2, rho_water=RHO_SEA):
    """Quadratic cross-flow drag on the hull, strip integral over the length in closed form (H3).

    Z_d = -1/2 rho C_D B int_{-L/2}^{L/2} |w_r - x q| (w_r - x q) dx and
    M_d = -int x dZ_d; pure pitch gives M_d = -1/2 rho C_D B (L^4/32) |q| q and pure
    heave Z_d = -1/2 rho C_D B L |w_r| w_r. The integral is evaluated exactly (the
    kink at the zero-velocity point included), so there is no quadrature error.

    Parameters
    ----------
    w_r : array-like
        Relative heave velocity at CO, body z [m/s].
    q : array-like
        Pitch rate [rad/s].
    breadth : array-like
        Hull breadth B (projected width of every strip) [m].
    length : array-like
        Hull length L, centred on CO [m].
    cd : array-like
        Cross-flow drag coefficient C_D,z [-] (1.2 ASSUMED: flat plate broadside, 1.1-2.0).
    rho_water : float
        Sea-water density [kg/m^3].

    Returns
    -------
    z_force : numpy.ndarray
        Heave drag force along body z [N].
    pitch_moment : numpy.ndarray
        Pitch drag moment about CO [N m].

    Notes
    -----
    ASSUMED (H3): the hull spans x in [-L/2, L/2] about CO with constant breadth.
    """
    i0, i1 = _strip_integrals(w_r, q, length)
    k = 0.5 * rho_water * cd * breadth
    return -k * i0, k * i1


@jitable
def bag_drag(w_r, q, x_bag, area, cd=0.85, rho_water=RHO_SEA):
    """Quadratic drag of a bag moving with the hull, acting at its attachment x_b (H3).

    Z_b = -1/2 rho C_D,bag A_bag |w_r - x_b q| (w_r - x_b q), M_b = -x_b Z_b.

    Parameters
    ----------
    w_r : array-like
        Relative heave velocity at CO [m/s]; e.g. ``(n_runs, 1)`` against bags ``(n_runs, n_bags)``.
    q : array-like
        Pitch rate [rad/s].
    x_bag : array-like
        Body-frame x of the bag's attachment [m].
    area : array-like
        Projected bag area normal to the heave flow A_bag [m^2].
    cd : array-like
        Bag drag coefficient C_D,bag [-] (0.85 ASSUMED: short cylinder end-on).
    rho_water : float
        Sea-water density [kg/m^3].

    Returns
    -------
    z_force : numpy.ndarray
        Heave drag of each bag along body z [N]; sum over the bag axis for the total.
    pitch_moment : numpy.ndarray
        Pitch moment of each bag about CO [N m].

    Notes
    -----
    ASSUMED (B2, H3): the bag moves rigidly with its attachment (no swing).
    """
    v = w_r - x_bag * q
    z = -0.5 * rho_water * cd * area * np.abs(v) * v
    return z, -x_bag * z


@jitable
def surge_drag(u_r, breadth, height, cd=1.1, rho_water=RHO_SEA):
    """Quadratic surge drag, X_d = -1/2 rho C_D,x B H_p |u_r| u_r (H3).

    Parameters
    ----------
    u_r : array-like
        Relative surge velocity [m/s].
    breadth : array-like
        Hull breadth B [m].
    height : array-like
        Hull height H_p [m].
    cd : array-like
        Surge drag coefficient C_D,x [-] (1.1 ASSUMED).
    rho_water : float
        Sea-water density [kg/m^3].

    Returns
    -------
    numpy.ndarray
        Surge drag force along body x [N].
    """
    return -0.5 * rho_water * cd * breadth * height * np.abs(u_r) * u_r


def critical_damping(mass, stiffness, fraction=0.01):
    """Linear damping coefficient at a fraction of critical, c = 2 zeta sqrt(k m) (H4).

    Parameters
    ----------
    mass : array-like
        Rigid-body plus added mass (or inertia) of the degree of freedom [kg] or [kg m^2].
    stiffness : array-like
        Reference stiffness of the degree of freedom [N/m] or [N m/rad]; its magnitude
        is used (a destabilising gas spring still defines a time scale).
    fraction : array-like
        Damping ratio zeta [-] (0.01 ASSUMED).

    Returns
    -------
    numpy.ndarray
        Damping coefficient [N s/m] or [N m s/rad].

    Notes
    -----
    ASSUMED (H4): a small skin-friction term that keeps the model well posed at
    w -> 0. A submerged body has no hydrostatic heave stiffness; use
    :func:`boyle_heave_stiffness` as the heave reference and the metacentric
    restoring (z_B B - z_G W) for pitch.
    """
    k = np.abs(np.asarray(stiffness, dtype=float))
    return 2.0 * np.asarray(fraction, dtype=float) * np.sqrt(k * np.asarray(mass, dtype=float))


def boyle_heave_stiffness(volume, pressure, rho_water=RHO_SEA, gravity=GRAVITY):
    """Magnitude of the gas-spring heave stiffness, |dB/dz| = rho g V rho g / p (H4 reference).

    A fixed gas mass rising by dz expands by V rho g dz / p (G7), so the buoyancy
    changes by rho g times that.

    Parameters
    ----------
    volume : array-like
        Total gas volume [m^3].
    pressure : array-like
        Gas pressure [Pa].
    rho_water : float
        Sea-water density [kg/m^3].
    gravity : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    numpy.ndarray
        Stiffness magnitude [N/m] (destabilising: buoyancy grows as the body rises).
    """
    rg = rho_water * gravity
    return rg * rg * np.asarray(volume, dtype=float) / np.asarray(pressure, dtype=float)


def linear_damping(velocity, mass, stiffness, fraction=0.01):
    """Linear damping force or moment, -c v with c at a fraction of critical (H4).

    Parameters
    ----------
    velocity : array-like
        Relative velocity of the degree of freedom [m/s] or [rad/s].
    mass : array-like
        Mass or inertia including added mass [kg] or [kg m^2].
    stiffness : array-like
        Reference stiffness [N/m] or [N m/rad].
    fraction : array-like
        Damping ratio [-] (0.01 ASSUMED).

    Returns
    -------
    numpy.ndarray
        Damping force [N] or moment [N m].
    """
    return -critical_damping(mass, stiffness, fraction) * np.asarray(velocity, dtype=float)
