"""The surface phase: what changes when a bag or the hull reaches the sea surface (docs/PHYSICS.md W1, W2).

Pure functions of numbers or numpy arrays, compiled into the engine on one bag's (or the hull's)
scalars and called from Python on arrays (analysis, tests), like the rest of :mod:`refloat.physics`.

* W1, buoyancy above the waterline: the water pressure is clamped at the surface
  (:func:`surface_water_pressure`: above z = 0 the gas meets the atmosphere, never less than
  p_atm), a bag gives the buoyancy of the part of its gas column below z = 0 only
  (:func:`submerged_gas_volume`), and the hull the submerged fraction of its displacement
  (:func:`hull_submerged_fraction`). The gas law of a bag with gas above the water is in
  :func:`refloat.physics.bags.bag_gas_state`, which takes its pressures from
  :func:`surface_water_pressure`.
* W2, capsize and venting: an open bag whose top is at the surface with an upward speed above
  w_cap or a tilt above theta_cap capsizes (:func:`bag_capsizes`) and releases its gas with the
  time constant tau_vent (:func:`capsized_vent_rate`).

Depths are positive down [m]; z = 0 is the sea surface.
"""

from __future__ import annotations

import numpy as np

from refloat._jit import jitable
from refloat.constants import GRAVITY, P_ATM, RHO_SEA
from refloat.physics.gas import ambient_pressure
from refloat.physics.numeric import where
from refloat.physics.shapes import shape_volume_at_height

__all__ = [
    "surface_water_pressure",
    "submerged_gas_volume",
    "hull_submerged_fraction",
    "bag_capsizes",
    "capsized_vent_rate",
]


@jitable
def surface_water_pressure(depth, rho_water=RHO_SEA, gravity=GRAVITY, p_atm=P_ATM):
    """Water pressure at a depth, clamped at the surface: p_atm + rho g max(d, 0) (W1 with G1).

    Above the sea surface (d < 0) the gas of a bag meets the atmosphere, so no pressure a gas
    law or an orifice sees is below p_atm. Below the surface this is :func:`ambient_pressure`
    with the same arithmetic (the same numbers to the last bit).

    Parameters
    ----------
    depth : array-like
        Depth below the sea surface, positive down; negative above it [m].
    rho_water : float
        Sea-water density [kg/m^3].
    gravity : float
        Gravitational acceleration [m/s^2].
    p_atm : float
        Atmospheric pressure [Pa].

    Returns
    -------
    numpy.ndarray
        Absolute pressure, >= p_atm [Pa].
    """
    return ambient_pressure(np.maximum(depth, 0.0), rho_water, gravity, p_atm)


@jitable
def submerged_gas_volume(volume, column_height, depth_top, shape, diameter, length):
    """The part of a bag's gas volume below the sea surface, the volume that displaces water (W1).

    The gas column runs from the bag top (depth d_top) down to the gas-water interface
    (d_top + h). Above z = 0 its top part of height min(max(-d_top, 0), h) displaces no water:

        V_sub = V - V(min(max(-d_top, 0), h))

    with V(h) the shape's volume of a column of height h below the top
    (:func:`refloat.physics.shapes.shape_volume_at_height`). A bag whose top is under water
    gives V_sub = V exactly.

    Parameters
    ----------
    volume : array-like
        Gas volume of the bag [m^3].
    column_height : array-like
        Gas column height h below the bag top [m].
    depth_top : array-like
        Depth of the bag top, negative above the surface [m].
    shape, diameter, length : array-like
        Bag shape code and its two lengths (:func:`refloat.physics.shapes.shape_height`) [-, m, m].

    Returns
    -------
    numpy.ndarray
        Submerged gas volume, 0 <= V_sub <= V [m^3].

    Notes
    -----
    ASSUMED (as G4): the bag hangs vertically, so the waterline cuts its gas column
    horizontally at the height -d_top below its top; waves and the bag's bobbing are not modelled.
    """
    above = np.minimum(np.maximum(-depth_top, 0.0), column_height)
    return np.maximum(volume - shape_volume_at_height(above, shape, diameter, length), 0.0)


@jitable
def _ramp_integral(u, height):
    """Integral from 0 to u of clip(v, 0, H) dv [m^2]."""
    lo = np.maximum(u, 0.0)
    hi = np.maximum(u - height, 0.0)
    return 0.5 * (lo * lo - hi * hi)


@jitable
def hull_submerged_fraction(depth_centre, theta, length, height):
    """Submerged fraction of the hull's displacement at a depth and pitch (W1) [-].

    The hull is a box of length L and height H in the x-z plane of the body frame, its
    displacement spread evenly over it and centred at the centre of buoyancy, whose depth is
    d_c. A point (x, z) of the box (body frame, z down, relative to that centre) lies at the
    depth d_c + z cos(theta) - x sin(theta); for each x the submerged height is
    clip(u(x), 0, H) with u(x) = H/2 + d_c / cos(theta) - x tan(theta), so

        fraction = 1 / (L H) * integral over x in [-L/2, L/2] of clip(u(x), 0, H) dx,

    integrated exactly (the integrand is piecewise linear). Fully under water the fraction
    is exactly 1, fully above it 0.

    Parameters
    ----------
    depth_centre : array-like
        Depth of the hull's centre of buoyancy, negative above the surface [m].
    theta : array-like
        Pitch angle, |theta| < 90 deg [rad].
    length : array-like
        Hull length L [m].
    height : array-like
        Hull height H [m].

    Returns
    -------
    numpy.ndarray
        Fraction of the displacement under water, 0..1 [-].

    Notes
    -----
    ASSUMED: the steel (the hull's displacement, B1) is spread evenly over the L x H box
    around its centre of buoyancy, the breadth plays no part (no roll), and the centre of
    buoyancy stays where it is as the hull emerges (the shift of the submerged part's centroid
    is neglected); the hull's drag and added mass are unchanged at the surface.
    """
    c = np.cos(theta)
    s = np.sin(theta)
    half_l = 0.5 * length
    half_h = 0.5 * height
    top = depth_centre - half_h * c - half_l * np.abs(s)  # the highest corner
    bottom = depth_centre + half_h * c + half_l * np.abs(s)  # the lowest corner
    a = half_h + depth_centre / c
    slope = -s / c
    level = np.abs(slope) * length <= 1e-9 * height
    safe = where(level, 1.0, slope)
    sloped = (_ramp_integral(a + slope * half_l, height) - _ramp_integral(a - slope * half_l, height)) / safe
    flat = length * np.minimum(np.maximum(a, 0.0), height)
    area = where(level, flat, sloped)
    frac = np.minimum(np.maximum(area / (length * height), 0.0), 1.0)
    return where(top >= 0.0, 1.0, where(bottom <= 0.0, 0.0, frac))


@jitable
def bag_capsizes(depth_top, rise_speed, tilt, capsize_speed, capsize_tilt):
    """Whether an open bag capsizes: its top at the surface, rising faster than w_cap or tilted beyond theta_cap (W2).

    Parameters
    ----------
    depth_top : array-like
        Depth of the bag top, <= 0 at or above the surface [m].
    rise_speed : array-like
        Upward speed of the bag top (earth frame) [m/s].
    tilt : array-like
        Tilt of the bag from the vertical [rad].
    capsize_speed : array-like
        Capsize speed w_cap [m/s] (ASSUMED 0.5 m/s, ``physical.surface.capsize_speed_m_s``).
    capsize_tilt : array-like
        Capsize tilt theta_cap [rad] (ASSUMED 30 deg, ``physical.surface.capsize_tilt_deg``).

    Returns
    -------
    numpy.ndarray of bool
        True when the bag capsizes.

    Notes
    -----
    An open bag that broaches too fast is thrown over by its momentum and the gas spilling
    round its rim; one that arrives tilted spills at its lower rim until it turns over (the
    lifting-bag literature and the IMCA safety flashes of docs/PHYSICS.md section 18). A closed bag
    does not capsize: the caller applies this to open bags only.
    """
    return (depth_top <= 0.0) & ((rise_speed > capsize_speed) | (np.abs(tilt) > capsize_tilt))


@jitable
def capsized_vent_rate(mass, tau_vent):
    """Gas mass flow out of a capsized bag, m / tau_vent (W2) [kg/s].

    Parameters
    ----------
    mass : array-like
        Gas mass left in the bag [kg]; negative values count as 0.
    tau_vent : array-like
        Venting time constant tau_vent, > 0 [s] (ASSUMED 5 s, ``physical.surface.vent_time_constant_s``).

    Returns
    -------
    numpy.ndarray
        Venting mass flow, >= 0 [kg/s].
    """
    return np.maximum(mass, 0.0) / tau_vent
