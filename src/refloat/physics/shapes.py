"""Bag shapes: volume, section and gas-column height h(V) of each shape (G4 geometry, L4).

Pure functions of numbers or numpy arrays: called from Python on arrays (analysis, layout,
tests) and compiled into the engine on one bag's scalars. Whole-shape branches are taken
with a test that is uniform over the arguments (always, for one bag), so a compiled call
on a vertical cylinder evaluates only the closed form; mixed arrays take every branch and
select with ``np.where``.
"""

from __future__ import annotations

import numpy as np

from refloat._jit import jitable
from refloat.physics.numeric import uniform, where
# re-exported: the shape table (codes, names, rules) the functions below branch on
from refloat.physics.shape_table import (
    DEFAULT_SHAPE,
    HORIZONTAL_CYLINDER,
    PARACHUTE,
    SHAPE_TABLE,
    SHAPES,
    VERTICAL_CYLINDER,
    Shape,
    shape_problem,
)

__all__ = [
    "VERTICAL_CYLINDER", "HORIZONTAL_CYLINDER", "PARACHUTE", "SHAPES", "SHAPE_TABLE", "DEFAULT_SHAPE", "Shape",
    "shape_problem", "shape_height", "shape_volume",
    "shape_plan_area", "shape_volume_at_height", "shape_section_at_height", "shape_column_height",
    "shape_centroid_depth", "interface_height",
]


@jitable
def shape_height(shape, diameter, length):
    """Vertical extent of a bag from its top to its mouth (or bottom) H [m].

    Parameters
    ----------
    shape : array-like of int
        Shape code (``VERTICAL_CYLINDER``, ``HORIZONTAL_CYLINDER``, ``PARACHUTE``) [-].
    diameter : array-like
        Bag diameter D [m].
    length : array-like
        Second length L [m]: height (vertical cylinder, parachute) or horizontal length
        (horizontal cylinder).

    Returns
    -------
    numpy.ndarray
        Height H [m]: L, D and L respectively.
    """
    d, ln = diameter, length
    return where(shape == HORIZONTAL_CYLINDER, d, ln) + 0.0 * d * ln


@jitable
def shape_volume(shape, diameter, length):
    """Full volume of a bag V_max [m^3] (G4, L4).

    Parameters
    ----------
    shape, diameter, length : array-like
        As :func:`shape_height` [-, m, m].

    Returns
    -------
    numpy.ndarray
        pi D^2 L / 4 (both cylinders); pi D^3/12 + pi D^2 (L - D/2)/12 (parachute) [m^3].
    """
    d, ln = diameter, length
    cyl = np.pi / 4.0 * d * d * ln
    r = 0.5 * d
    para = 2.0 * np.pi * r**3 / 3.0 + np.pi * r * r * np.maximum(ln - r, 0.0) / 3.0
    return where(shape == PARACHUTE, para, cyl)


@jitable
def shape_plan_area(shape, diameter, length):
    """Horizontal projected (plan) area of a bag, for its vertical drag (H3) [m^2].

    Parameters
    ----------
    shape, diameter, length : array-like
        As :func:`shape_height` [-, m, m].

    Returns
    -------
    numpy.ndarray
        pi D^2 / 4 (vertical cylinder, parachute) or D L (horizontal cylinder) [m^2].
    """
    d, ln = diameter, length
    return where(shape == HORIZONTAL_CYLINDER, d * ln, np.pi / 4.0 * d * d)


@jitable
def _segment(h, r):
    """Area [m^2] and area moment about the chord-parallel top tangent [m^3] of a circular
    segment of height h cut from the top of a circle of radius r."""
    h = np.minimum(np.maximum(h, 0.0), 2.0 * r)
    c = np.minimum(np.maximum((r - h) / where(r > 0.0, r, 1.0), -1.0), 1.0)
    alpha = 2.0 * np.arccos(c)  # central angle
    area = 0.5 * r * r * (alpha - np.sin(alpha))
    # centroid of a segment, distance from the circle centre: 4 r sin^3(alpha/2) / (3 (alpha - sin alpha))
    lever = (2.0 / 3.0) * r**3 * np.sin(0.5 * alpha) ** 3  # = area * centroid distance
    return area, r * area - lever


@jitable
def shape_volume_at_height(h, shape, diameter, length):
    """Gas volume V(h) of a gas column of height h below the bag top (G4) [m^3].

    Parameters
    ----------
    h : array-like
        Gas column height, clipped to [0, H] [m].
    shape, diameter, length : array-like
        As :func:`shape_height` [-, m, m].

    Returns
    -------
    numpy.ndarray
        Gas volume [m^3]; V(H) = :func:`shape_volume`.

    Notes
    -----
    Horizontal cylinder: V = L (r^2 acos((r - h)/r) - (r - h) sqrt(2 r h - h^2)), the
    circular-segment area times the length. Parachute (STATED profile): spherical cap
    pi h^2 (3 r - h)/3 for h <= r, then the hemisphere plus the cone frustum
    pi r^2 ((L - r)^3 - (L - h)^3) / (3 (L - r)^2).
    """
    d, ln = diameter, length
    hh = np.minimum(np.maximum(h, 0.0), shape_height(shape, d, ln))
    r = 0.5 * d
    vert = np.pi * r * r * hh
    if uniform(shape == VERTICAL_CYLINDER):
        return vert
    seg, _ = _segment(hh, r)
    horiz = ln * seg
    hc = np.minimum(hh, r)
    cap = np.pi * hc * hc * (3.0 * r - hc) / 3.0
    cone_h = np.maximum(ln - r, 0.0)
    safe = where(cone_h > 0.0, cone_h, 1.0)
    below = np.maximum(ln - np.maximum(hh, r), 0.0)
    cone = where(cone_h > 0.0, np.pi * r * r * (cone_h**3 - below**3) / (3.0 * safe * safe), 0.0)
    para = cap + cone
    return where(shape == VERTICAL_CYLINDER, vert, where(shape == HORIZONTAL_CYLINDER, horiz, para))


@jitable
def shape_section_at_height(h, shape, diameter, length):
    """Horizontal cross-section of the bag at depth h below its top, A(h) = dV/dh [m^2].

    Parameters
    ----------
    h : array-like
        Depth below the bag top, clipped to [0, H] [m].
    shape, diameter, length : array-like
        As :func:`shape_height` [-, m, m].

    Returns
    -------
    numpy.ndarray
        pi r^2 (vertical cylinder); 2 L sqrt(2 r h - h^2) (horizontal cylinder);
        pi (2 r h - h^2) on the crown and pi r^2 ((L - h)/(L - r))^2 on the cone (parachute) [m^2].
    """
    d, ln = diameter, length
    hh = np.minimum(np.maximum(h, 0.0), shape_height(shape, d, ln))
    r = 0.5 * d
    if uniform(shape == VERTICAL_CYLINDER):
        return np.pi * r * r + 0.0 * hh
    chord = 2.0 * np.sqrt(np.maximum(2.0 * r * hh - hh * hh, 0.0))
    cone_h = np.maximum(ln - r, 0.0)
    safe = where(cone_h > 0.0, cone_h, 1.0)
    para = where(hh <= r, np.pi * (2.0 * r * hh - hh * hh), np.pi * r * r * ((ln - hh) / safe) ** 2)
    return where(shape == VERTICAL_CYLINDER, np.pi * r * r + 0.0 * hh,
                    where(shape == HORIZONTAL_CYLINDER, ln * chord, para))


def shape_centroid_depth(h, shape, diameter, length):
    """Depth of the centroid of a gas column of height h below the bag top [m] (B2 moments).

    Parameters
    ----------
    h : array-like
        Gas column height [m].
    shape, diameter, length : array-like
        As :func:`shape_height` [-, m, m].

    Returns
    -------
    numpy.ndarray
        Centroid depth below the top [m]; h/2 for the vertical cylinder, 0 for no gas.
    """
    d, ln = diameter, length
    hh = np.clip(np.asarray(h, dtype=float), 0.0, shape_height(shape, d, ln))
    r = 0.5 * d
    vol = shape_volume_at_height(hh, shape, d, ln)
    _, seg_moment = _segment(hh, r)
    hc = np.minimum(hh, r)
    # crown: int_0^h y pi (2 r y - y^2) dy; cone: int_r^h y pi r^2 ((L - y)/(L - r))^2 dy
    cap_moment = np.pi * (2.0 * r * hc**3 / 3.0 - hc**4 / 4.0)
    cone_h = np.maximum(ln - r, 0.0)
    safe = where(cone_h > 0.0, cone_h, 1.0)
    u1, u0 = np.maximum(ln - np.maximum(hh, r), 0.0), cone_h

    def prim(u):
        return ln * u**3 / 3.0 - u**4 / 4.0

    cone_moment = where(cone_h > 0.0, np.pi * r * r * (prim(u0) - prim(u1)) / (safe * safe), 0.0)
    moment = where(shape == HORIZONTAL_CYLINDER, ln * seg_moment, cap_moment + cone_moment)
    general = moment / where(vol > 0.0, vol, 1.0)
    return where(shape == VERTICAL_CYLINDER, 0.5 * hh, where(vol > 0.0, general, 0.0))


@jitable
def interface_height(p_top, rg, gas_pv, shape, diameter, length, guess, iterations=80):
    """Height h of the gas column where (p_top + rho g h) V(h) = Z m R_s T, the G4 root [m].

    The left side increases with h, so the root on [0, H] is found by Newton steps kept
    inside a shrinking bracket (a bisection step whenever Newton would leave it). With
    ``rg = 0`` and ``p_top = 1`` it inverts V(h) (:func:`shape_column_height`).

    Parameters
    ----------
    p_top : array-like
        Water pressure at the bag top [Pa].
    rg : array-like
        rho_w g, the pressure gradient below the top [Pa/m].
    gas_pv : array-like
        Z m R_s T of the gas, at most (p_top + rg H) V_max [Pa m^3].
    shape, diameter, length : array-like
        As :func:`shape_height` [-, m, m].
    guess : array-like
        Starting height, clipped to [0, H] [m].
    iterations : int
        Iteration limit (each at least halves the bracket) [-].

    Returns
    -------
    numpy.ndarray
        Gas column height h [m].
    """
    height = shape_height(shape, diameter, length)
    lo = (guess + height) * 0.0  # zeros of the broadcast shape (a number for one bag)
    hi = lo + height
    x = np.minimum(np.maximum(guess, lo), hi)
    for _ in range(iterations):
        v = shape_volume_at_height(x, shape, diameter, length)
        fx = (p_top + rg * x) * v - gas_pv
        lo = where(fx <= 0.0, x, lo)
        hi = where(fx >= 0.0, x, hi)
        slope = rg * v + (p_top + rg * x) * shape_section_at_height(x, shape, diameter, length)
        newton = x - fx / where(slope > 0.0, slope, 1.0)
        inside = (slope > 0.0) & (newton > lo) & (newton < hi) & np.isfinite(newton)
        x_new = where(inside, newton, 0.5 * (lo + hi))
        if uniform(x_new == x):
            break
        x = x_new
    return x


def shape_column_height(volume, shape, diameter, length, iterations=60):
    """Gas-column height h(V) of a bag shape, the inverse of :func:`shape_volume_at_height` [m].

    Parameters
    ----------
    volume : array-like
        Gas volume, clipped to [0, V_max] [m^3].
    shape, diameter, length : array-like
        As :func:`shape_height` [-, m, m].
    iterations : int
        Safeguarded Newton iterations (each halves the bracket at worst) [-].

    Returns
    -------
    numpy.ndarray
        h [m]; V / A exactly for the vertical cylinder.
    """
    shape = np.asarray(shape)
    d = np.asarray(diameter, dtype=float)
    ln = np.asarray(length, dtype=float)
    vmax = shape_volume(shape, d, ln)
    v = np.clip(np.asarray(volume, dtype=float), 0.0, vmax)
    height = shape_height(shape, d, ln)
    h = interface_height(1.0, 0.0, v, shape, d, ln, height * v / where(vmax > 0.0, vmax, 1.0), iterations)
    return where(shape == VERTICAL_CYLINDER, v / (np.pi / 4.0 * d * d), h)
