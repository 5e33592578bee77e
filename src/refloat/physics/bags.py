"""Lift bags: the gas in open-bottom and closed bags of any shape, spill, relief, buoyancy.

Pure functions of numbers or numpy arrays (docs/PHYSICS.md G4, G4c, G5, V7, B1, B2): called from
Python on batches of shape ``(n_runs,)`` or ``(n_runs, n_bags)`` (every argument broadcasts,
nothing is mutated in place) and compiled into the engine on one bag's scalars. The shape
geometry is in :mod:`refloat.physics.shapes`, the gas temperature (G6) in
:mod:`refloat.physics.gas`.

Depths are positive down [m]; body-frame coordinates follow docs/PHYSICS.md section 2
(x forward, z down, origin CO).
"""

from __future__ import annotations

import numpy as np

from refloat._jit import jitable
from refloat.physics.numeric import anywhere, uniform, where
from refloat.constants import GRAVITY, P_ATM, RHO_SEA
from refloat.physics.gas import (
    ambient_pressure,
    gas_temperature_rate,
    polytropic_pressure,
    polytropic_temperature,
    specific_gas_constant,
)
from refloat.physics.shapes import (
    HORIZONTAL_CYLINDER,
    PARACHUTE,
    SHAPES,
    VERTICAL_CYLINDER,
    interface_height,
    shape_centroid_depth,
    shape_column_height,
    shape_height,
    shape_plan_area,
    shape_section_at_height,
    shape_volume,
    shape_volume_at_height,
)
from refloat.physics.surface import surface_water_pressure
from refloat.physics.valves import orifice_mass_flow

__all__ = [
    "gas_column_height",
    "open_bag_volume",
    "open_bag_pressure",
    "open_bag_full_mass",
    "open_bag_spill",
    "open_bag_volume_rate",
    "open_bag_spill_rate",
    "closed_bag_state",
    "relief_valve_area",
    "relief_valve_mass_flow",
    "polytropic_temperature",
    "polytropic_pressure",
    "gas_temperature_rate",
    "bag_buoyancy",
    "bag_point_of_action",
    "bag_gas_state",
    # re-exported: the shapes (refloat.physics.shapes) and the G6 gas temperature (refloat.physics.gas)
    # are part of what a bag is, and callers reach them here
    "VERTICAL_CYLINDER", "HORIZONTAL_CYLINDER", "PARACHUTE", "SHAPES", "shape_height", "shape_volume",
    "shape_plan_area", "shape_volume_at_height", "shape_section_at_height", "shape_column_height",
    "shape_centroid_depth", "interface_height",
]


@jitable
def gas_column_height(volume, area):
    """Gas column height of a vertical cylindrical open bag, h = V / A (G4).

    Parameters
    ----------
    volume : array-like
        Gas volume in the bag [m^3].
    area : array-like
        Horizontal cross-section of the bag [m^2].

    Returns
    -------
    numpy.ndarray
        Height of the gas column below the bag top [m].

    Notes
    -----
    ASSUMED: vertical cylinder (docs/PHYSICS.md G4 asks for a tabulated h(V) for
    parachute shapes; that is not implemented here) and the bag axis stays vertical
    (pitch tilt of the gas column neglected).
    """
    return volume / area


@jitable
def open_bag_volume(
    mass,
    depth_top,
    area,
    temperature,
    molar_mass,
    compressibility=1.0,
    rho_water=RHO_SEA,
    gravity=GRAVITY,
    p_atm=P_ATM,
):
    """Gas volume of an open-bottom vertical cylindrical bag, before any spill (G4).

    The gas pressure equals the water pressure at the gas-water interface,
    p = p_w(d_top + V/A), so with p V = Z m R_s T the volume is the positive root of::

        (rho g / A) V^2 + p_w(d_top) V - Z m R_s T = 0.

    It is evaluated in the cancellation-free form V = 2c / (b + sqrt(b^2 + 4 a c)),
    exact for tiny masses and exactly 0 for m = 0. The result is *not* limited to
    the bag volume; use :func:`open_bag_spill` for that (G5).

    Parameters
    ----------
    mass : array-like
        Gas mass in the bag [kg]; negative values are treated as 0.
    depth_top : array-like
        Depth of the bag top (closed end), positive down [m].
    area : array-like
        Horizontal cross-section of the bag [m^2].
    temperature : array-like
        Gas temperature [K] (isothermal default T_w = 283 K, G3, ASSUMED).
    molar_mass : array-like
        Molar mass of the gas [kg/mol].
    compressibility : array-like
        Compressibility factor Z [-] (1 = ideal gas, ASSUMED in G2).
    rho_water : float
        Sea-water density [kg/m^3].
    gravity : float
        Gravitational acceleration [m/s^2].
    p_atm : float
        Atmospheric pressure [Pa].

    Returns
    -------
    numpy.ndarray
        Gas volume [m^3].

    Notes
    -----
    ASSUMED: vertical cylinder with constant cross-section (see :func:`gas_column_height`).
    """
    c = np.maximum(compressibility * mass * specific_gas_constant(molar_mass) * temperature, 0.0)
    a = rho_water * gravity / area
    b = ambient_pressure(depth_top, rho_water, gravity, p_atm)
    # the positive root of a V^2 + b V - c = 0 in its cancellation-free form for each sign of b: a top
    # more than p_atm / (rho g) above the surface makes b <= 0, where 2c / (b + sqrt) is 0 / 0 for an
    # empty bag (the caller then takes the gas at p_atm, W1)
    root = np.sqrt(b * b + 4.0 * a * c)
    den = b + root
    return where(b > 0.0, 2.0 * c / where(den > 0.0, den, 1.0), (root - b) / (2.0 * a))


@jitable
def open_bag_pressure(volume, depth_top, area, rho_water=RHO_SEA, gravity=GRAVITY, p_atm=P_ATM):
    """Gas pressure of an open-bottom bag = water pressure at the interface (G4).

    p = p_w(d_top + h), h = V / A.

    Parameters
    ----------
    volume : array-like
        Gas volume (after spill, i.e. at most V_max) [m^3].
    depth_top : array-like
        Depth of the bag top [m].
    area : array-like
        Horizontal cross-section of the bag [m^2].
    rho_water : float
        Sea-water density [kg/m^3].
    gravity : float
        Gravitational acceleration [m/s^2].
    p_atm : float
        Atmospheric pressure [Pa].

    Returns
    -------
    numpy.ndarray
        Absolute gas pressure at the gas-water interface [Pa].
    """
    return ambient_pressure(depth_top + gas_column_height(volume, area), rho_water, gravity, p_atm)


@jitable
def open_bag_full_mass(
    depth_top,
    area,
    volume_max,
    temperature,
    molar_mass,
    compressibility=1.0,
    rho_water=RHO_SEA,
    gravity=GRAVITY,
    p_atm=P_ATM,
    height=None,
):
    """Gas mass that exactly fills an open-bottom bag, m_full = p_w(d_mouth) V_max / (Z R_s T) (G5).

    The mouth of a vertical cylinder is at d_mouth = d_top + V_max / A; of any shape at
    d_top + H (give ``height``, :func:`shape_height`).

    Parameters
    ----------
    depth_top : array-like
        Depth of the bag top [m].
    area : array-like
        Horizontal cross-section of the bag [m^2].
    volume_max : array-like
        Bag volume V_max [m^3] (1.802 m^3 for the paper bags).
    temperature : array-like
        Gas temperature [K].
    molar_mass : array-like
        Molar mass of the gas [kg/mol].
    compressibility : array-like
        Compressibility factor Z [-].
    rho_water : float
        Sea-water density [kg/m^3].
    gravity : float
        Gravitational acceleration [m/s^2].
    p_atm : float
        Atmospheric pressure [Pa].
    height : array-like, optional
        Bag height top to mouth H [m]; default V_max / A (vertical cylinder).

    Returns
    -------
    numpy.ndarray
        Gas mass of a full bag [kg].
    """
    # a mouth above the sea surface meets the atmosphere (W1)
    if height is None:
        p_mouth = surface_water_pressure(depth_top + gas_column_height(volume_max, area), rho_water, gravity, p_atm)
    else:
        p_mouth = surface_water_pressure(depth_top + height, rho_water, gravity, p_atm)
    return p_mouth * volume_max / (compressibility * specific_gas_constant(molar_mass) * temperature)


def open_bag_spill(
    mass,
    depth_top,
    area,
    volume_max,
    temperature,
    molar_mass,
    compressibility=1.0,
    rho_water=RHO_SEA,
    gravity=GRAVITY,
    p_atm=P_ATM,
):
    """Open-bottom bag with spill at the mouth: volume, retained mass and spilled mass (G4, G5).

    If the G4 root exceeds V_max the bag is full: V = V_max and everything above
    m_full = p_w(d_mouth) V_max/(Z R_s T) leaves at the mouth instantaneously.

    Parameters
    ----------
    mass : array-like
        Gas mass in the bag before the spill [kg]; negative values are treated as 0.
    depth_top : array-like
        Depth of the bag top [m].
    area : array-like
        Horizontal cross-section of the bag [m^2].
    volume_max : array-like
        Bag volume V_max [m^3].
    temperature : array-like
        Gas temperature [K].
    molar_mass : array-like
        Molar mass of the gas [kg/mol].
    compressibility : array-like
        Compressibility factor Z [-].
    rho_water : float
        Sea-water density [kg/m^3].
    gravity : float
        Gravitational acceleration [m/s^2].
    p_atm : float
        Atmospheric pressure [Pa].

    Returns
    -------
    volume : numpy.ndarray
        Gas volume, at most V_max [m^3].
    mass_retained : numpy.ndarray
        Gas mass left in the bag, min(m, m_full) [kg].
    mass_spilled : numpy.ndarray
        Gas mass that escaped at the mouth, max(0, m - m_full) [kg].

    Notes
    -----
    ASSUMED (G5): the spill is instantaneous. In an ODE right-hand side use the
    retained mass as a reset (event) or convert the excess into a fast spill rate.
    """
    mass = np.maximum(np.asarray(mass, dtype=float), 0.0)
    kw = dict(compressibility=compressibility, rho_water=rho_water, gravity=gravity, p_atm=p_atm)
    m_full = open_bag_full_mass(depth_top, area, volume_max, temperature, molar_mass, **kw)
    mass_retained = np.minimum(mass, m_full)
    volume = open_bag_volume(mass_retained, depth_top, area, temperature, molar_mass, **kw)
    # the root at m_full is V_max up to round-off; pin it
    volume = where(mass >= m_full, np.asarray(volume_max, dtype=float), np.minimum(volume, volume_max))
    return volume, mass_retained, mass - mass_retained


def open_bag_volume_rate(
    volume,
    depth_top,
    area,
    mass_rate,
    depth_rate,
    temperature,
    molar_mass,
    mass=0.0,
    temperature_rate=0.0,
    volume_max=np.inf,
    compressibility=1.0,
    rho_water=RHO_SEA,
    gravity=GRAVITY,
    p_atm=P_ATM,
):
    """Exact rate of change of an open-bottom bag's gas volume (time derivative of G4).

    Differentiating p_w(d_top + V/A) V = Z m R_s T gives::

        dV/dt = (Z R_s (T dm/dt + m dT/dt) - rho g V d(d_top)/dt) / (p + rho g V / A),

    p = p_w(d_top + V/A). With d(d_top)/dt = -w_up this is G7
    (dm/dt / rho_g + V rho g w_up / p) with the gas-column correction included. A full
    bag (V >= V_max) cannot grow: a positive rate is 0 there and the excess leaves as
    spill (:func:`open_bag_spill_rate`); a negative rate (net purge) passes.

    Parameters
    ----------
    volume : array-like
        Current gas volume [m^3].
    depth_top : array-like
        Depth of the bag top [m].
    area : array-like
        Horizontal cross-section of the bag [m^2].
    mass_rate : array-like
        Net gas mass rate dm/dt (inflow minus purge, spill excluded) [kg/s].
    depth_rate : array-like
        Rate of change of the bag-top depth, -w_up [m/s].
    temperature : array-like
        Gas temperature [K].
    molar_mass : array-like
        Molar mass of the gas [kg/mol].
    mass : array-like
        Gas mass [kg]; only needed with a non-zero ``temperature_rate``.
    temperature_rate : array-like
        Gas temperature rate dT/dt [K/s] (0 for the isothermal default).
    volume_max : array-like
        Bag volume V_max [m^3]; ``inf`` for no cap.
    compressibility : array-like
        Compressibility factor Z [-].
    rho_water : float
        Sea-water density [kg/m^3].
    gravity : float
        Gravitational acceleration [m/s^2].
    p_atm : float
        Atmospheric pressure [Pa].

    Returns
    -------
    numpy.ndarray
        Volume rate dV/dt [m^3/s].
    """
    volume = np.asarray(volume, dtype=float)
    rg = rho_water * gravity
    p = open_bag_pressure(volume, depth_top, area, rho_water=rho_water, gravity=gravity, p_atm=p_atm)
    zr = np.asarray(compressibility, dtype=float) * specific_gas_constant(np.asarray(molar_mass, dtype=float))
    numerator = (
        zr
        * (
            np.asarray(temperature, dtype=float) * np.asarray(mass_rate, dtype=float)
            + np.asarray(mass, dtype=float) * np.asarray(temperature_rate, dtype=float)
        )
        - rg * volume * np.asarray(depth_rate, dtype=float)
    )
    rate = numerator / (p + rg * volume / np.asarray(area, dtype=float))
    # a full bag cannot grow (the excess spills) but shrinks at once when it loses gas
    return where((volume >= np.asarray(volume_max, dtype=float)) & (rate > 0.0), 0.0, rate)


@jitable
def open_bag_spill_rate(
    mass,
    mass_rate,
    depth_top,
    depth_rate,
    area,
    volume_max,
    temperature,
    molar_mass,
    compressibility=1.0,
    full_tolerance=1e-9,
    rho_water=RHO_SEA,
    gravity=GRAVITY,
    p_atm=P_ATM,
    height=None,
):
    """Continuous-time spill rate of a full open-bottom bag (G5 as a rate, for ODE right-hand sides).

    A full bag holds m_full = p_w(d_mouth) V_max/(Z R_s T); while it stays full, gas
    leaves at the mouth at max(0, dm/dt - dm_full/dt), with
    dm_full/dt = rho g V_max d(d_top)/dt / (Z R_s T) (negative during an ascent: the
    Boyle expansion spills). A bag that is not full does not spill.

    Parameters
    ----------
    mass : array-like
        Gas mass [kg].
    mass_rate : array-like
        Net gas mass rate without spill (inflow minus purge and relief) [kg/s].
    depth_top : array-like
        Depth of the bag top [m].
    depth_rate : array-like
        Rate of change of the bag-top depth, -w_up [m/s].
    area : array-like
        Horizontal cross-section of the bag [m^2].
    volume_max : array-like
        Bag volume V_max [m^3].
    temperature : array-like
        Gas temperature [K] (held constant: isothermal default).
    molar_mass : array-like
        Molar mass of the gas [kg/mol].
    compressibility : array-like
        Compressibility factor Z [-].
    full_tolerance : float
        Relative margin below m_full at which the bag counts as full [-], so that
        integration round-off does not switch the spill off.
    rho_water : float
        Sea-water density [kg/m^3].
    gravity : float
        Gravitational acceleration [m/s^2].
    p_atm : float
        Atmospheric pressure [Pa].
    height : array-like, optional
        Bag height top to mouth H [m] for shapes other than the vertical cylinder.

    Returns
    -------
    numpy.ndarray
        Spill mass rate out of the bag, >= 0 [kg/s].

    Notes
    -----
    ASSUMED (G5): the spill is instantaneous, i.e. as fast as needed to hold
    m <= m_full. Combine with :func:`open_bag_spill` as a projection after each step
    to remove accumulated integration drift.
    """
    m_full = open_bag_full_mass(depth_top, area, volume_max, temperature, molar_mass, compressibility, rho_water,
                                gravity, p_atm, height)
    zrt = compressibility * specific_gas_constant(molar_mass) * temperature
    dm_full = rho_water * gravity * volume_max * depth_rate / zrt
    # with its mouth above the sea surface a full bag holds p_atm V_max / (Z R_s T) at any depth (W1)
    if height is None:
        mouth = depth_top + volume_max / area
    else:
        mouth = depth_top + height
    dm_full = where(mouth > 0.0, dm_full, 0.0)
    full = mass >= m_full * (1.0 - full_tolerance)
    return where(full, np.maximum(mass_rate - dm_full, 0.0), 0.0)


def closed_bag_state(
    mass,
    depth_top,
    area,
    volume_max,
    temperature,
    molar_mass,
    compressibility=1.0,
    rho_water=RHO_SEA,
    gravity=GRAVITY,
    p_atm=P_ATM,
):
    """Volume and pressure of a closed (enclosed) vertical cylindrical bag, slack or full (G4c).

    Slack: the envelope below the gas is slack, so the gas is at the water pressure of the
    bottom of its pocket, p = p_w(d_top + V/A), as in an open bag (G4). Full (the G4 root
    exceeds V_max): V = V_max and p = Z m R_s T / V_max >= p_w(d_top + V_max/A); nothing
    spills. Any shape: :func:`bag_gas_state` with ``closed=True``.

    Parameters
    ----------
    mass : array-like
        Gas mass in the bag [kg]; negative values are treated as 0.
    depth_top : array-like
        Depth of the bag top [m].
    area : array-like
        Horizontal cross-section [m^2].
    volume_max : array-like
        Bag volume when full V_max [m^3].
    temperature : array-like
        Gas temperature [K].
    molar_mass : array-like
        Molar mass of the gas [kg/mol].
    compressibility : array-like
        Compressibility factor Z [-].
    rho_water, gravity, p_atm : float
        Water density [kg/m^3], gravity [m/s^2], surface pressure [Pa].

    Returns
    -------
    volume : numpy.ndarray
        Gas volume [m^3].
    pressure : numpy.ndarray
        Gas pressure [Pa].

    Notes
    -----
    ASSUMED: fabric stretch neglected (inextensible at V_max). docs/PHYSICS.md G4c takes the
    slack pressure at the centroid; see :func:`bag_gas_state` for why the pocket bottom.
    """
    area = np.asarray(area, dtype=float)
    length = np.asarray(volume_max, dtype=float) / area
    diameter = np.sqrt(4.0 * area / np.pi)
    _, volume, pressure, _ = bag_gas_state(mass, depth_top, VERTICAL_CYLINDER, diameter, length, temperature,
                                           molar_mass, True, compressibility, rho_water, gravity, p_atm)
    return volume, pressure


@jitable
def bag_gas_state(
    mass,
    depth_top,
    shape,
    diameter,
    length,
    temperature,
    molar_mass,
    closed=False,
    compressibility=1.0,
    rho_water=RHO_SEA,
    gravity=GRAVITY,
    p_atm=P_ATM,
):
    """Gas column height, volume, pressure and excess mass of a bag of any shape (G4, G4c, G5).

    The gas sits on top and its pressure is the water pressure at the gas-water
    interface, p = p_w(d_top + h), with p V(h) = Z m R_s T (G4); h is the root of the
    increasing function (p_w(d_top) + rho g h) V(h) - Z m R_s T on [0, H]
    (:func:`interface_height`; the vertical cylinder has the closed form of
    :func:`open_bag_volume`). If even a full bag (h = H) holds less than m:

    * open bag: V = V_max, p = p_w(d_top + H) and the excess m - m_full spills (G5);
    * closed bag: V = V_max, p = Z m R_s T / V_max above p_w(d_top + H), nothing leaves
      (the relief valve, V7, is a flow, not a projection).

    At the surface (W1) the water pressure is clamped at p_atm
    (:func:`refloat.physics.surface.surface_water_pressure`): gas above z = 0 is at p_atm, so a
    bag whose top is out of the water holds p V(h) = Z m R_s T with
    p = max(p_w(d_top + h), p_atm), and a bag whose mouth is out of the water is full at
    p_atm V_max. The gas law never sees a pressure below p_atm.

    Parameters
    ----------
    mass : array-like
        Gas mass [kg]; negative values are treated as 0.
    depth_top : array-like
        Depth of the bag top [m].
    shape, diameter, length : array-like
        As :func:`shape_height` [-, m, m].
    temperature : array-like
        Gas temperature [K].
    molar_mass : array-like
        Molar mass [kg/mol].
    closed : array-like of bool
        True for a closed (enclosed) bag [-].
    compressibility : array-like
        Z [-].
    rho_water, gravity, p_atm : float
        Water density [kg/m^3], gravity [m/s^2], surface pressure [Pa].

    Returns
    -------
    h : numpy.ndarray
        Gas column height [m].
    volume : numpy.ndarray
        Gas volume, at most V_max [m^3].
    pressure : numpy.ndarray
        Gas pressure [Pa].
    excess : numpy.ndarray
        Mass above what a full open bag holds, m - m_full (0 for closed bags and
        for bags that are not full) [kg].

    Notes
    -----
    ASSUMED: a slack closed bag is hydrostatically an open one - its envelope is slack
    below the gas, so the water pressure reaches the gas at the bottom of the pocket.
    docs/PHYSICS.md G4c takes the centroid instead; that put p_w(d_c) in the bag at any fill,
    so the top-mounted relief valve saw rho g H / 2 of overpressure with no gas in the
    bag. With the interface pressure the overpressure at the top is (rho - rho_g) g h,
    0 for an empty bag.
    """
    d, ln = diameter, length
    m = np.maximum(mass, 0.0)
    zrt = compressibility * specific_gas_constant(molar_mass) * temperature
    c = zrt * m
    rg = rho_water * gravity
    p_top = ambient_pressure(depth_top, rho_water, gravity, p_atm)  # below p_atm for a top above the surface
    height = shape_height(shape, d, ln)
    vmax = shape_volume(shape, d, ln)
    # the interface pressure never falls below p_atm: above the sea surface the gas meets the air (W1)
    p_bottom = np.maximum(p_top + rg * height, p_atm)
    m_full = p_bottom * vmax / zrt
    full = m >= m_full
    vertical = shape == VERTICAL_CYLINDER
    area = np.pi / 4.0 * d * d
    v_vert = open_bag_volume(m, depth_top, area, temperature, molar_mass, compressibility, rho_water, gravity, p_atm)
    if uniform(vertical):
        h = where(full, height, np.minimum(v_vert / area, height))
        vol = where(full, vmax, np.minimum(v_vert, vmax))
    else:
        guess = np.minimum(np.maximum(height * c / where(p_bottom * vmax > 0.0, p_bottom * vmax, 1.0), 0.0), height)
        h_gen = interface_height(p_top, rg, c, shape, d, ln, guess, 80)
        h = where(full, height, np.minimum(where(vertical, v_vert / area, h_gen), height))
        vol = where(full, vmax, where(vertical, np.minimum(v_vert, vmax), shape_volume_at_height(h, shape, d, ln)))
    if anywhere(depth_top < 0.0):
        # W1: where the root of the linear law puts the interface above the surface, the gas is
        # at p_atm and p_atm V(h) = Z m R_s T. The two roots are on the same side of the surface:
        # the clamped left side max(p_w, p_atm) V(h) is the linear one below the surface and
        # above it at and above the surface, and both increase with h.
        up = (depth_top + h < 0.0) & np.logical_not(full)
        if uniform(vertical):
            v_atm = np.minimum(c / p_atm, vmax)
            h_atm = v_atm / area
        else:
            h_atm = where(vertical, np.minimum(c / p_atm, vmax) / area,
                          interface_height(p_atm, 0.0, c, shape, d, ln, h, 80))
            v_atm = where(vertical, np.minimum(c / p_atm, vmax), shape_volume_at_height(h_atm, shape, d, ln))
        h = where(up, h_atm, h)
        vol = where(up, v_atm, vol)
    pressure = where(full & closed, np.maximum(c / vmax, p_bottom), np.maximum(p_top + rg * h, p_atm))
    excess = where(full & np.logical_not(closed), m - m_full, 0.0)
    return h, vol, pressure, excess


@jitable
def relief_valve_area(overpressure, area_max, dp_set=10_000.0, dp_band=2_000.0):
    """Open area of a closed bag's overpressure relief valve (V7).

    A = A_r clip((Delta p - Delta p_set)/Delta p_band, 0, 1); ``dp_band = 0`` gives
    a pop valve (fully open as soon as Delta p > Delta p_set).

    Parameters
    ----------
    overpressure : array-like
        Bag pressure minus outside water pressure at the valve [Pa].
    area_max : array-like
        Full relief flow area A_r [m^2].
    dp_set : array-like
        Cracking overpressure Delta p_set [Pa] (about 10 kPa = 1 msw [Lifting bag]).
    dp_band : array-like
        Overpressure rise from cracking to fully open, >= 0 [Pa].

    Returns
    -------
    numpy.ndarray
        Relief flow area [m^2].

    Notes
    -----
    ASSUMED: the 2 kPa default proportional band (docs/PHYSICS.md gives no value).
    """
    excess = overpressure - dp_set
    band_safe = where(dp_band > 0.0, dp_band, 1.0)
    fraction = where(dp_band > 0.0, np.minimum(np.maximum(excess / band_safe, 0.0), 1.0),
                        where(excess > 0.0, 1.0, 0.0))
    return area_max * fraction


@jitable
def relief_valve_mass_flow(
    gas_pressure,
    outside_pressure,
    area_max,
    temperature,
    molar_mass,
    gamma,
    cd=0.65,
    dp_set=10_000.0,
    dp_band=2_000.0,
):
    """Gas mass flow through a closed bag's relief valve (V7 area with the V3/V4 orifice).

    Parameters
    ----------
    gas_pressure : array-like
        Bag gas pressure [Pa] (see :func:`closed_bag_state`).
    outside_pressure : array-like
        Water pressure at the relief valve [Pa].
    area_max : array-like
        Full relief flow area A_r [m^2].
    temperature : array-like
        Gas temperature [K].
    molar_mass : array-like
        Molar mass of the gas [kg/mol].
    gamma : array-like
        Heat-capacity ratio [-].
    cd : array-like
        Discharge coefficient [-] (ASSUMED 0.65, as for the purge valve).
    dp_set : array-like
        Cracking overpressure [Pa].
    dp_band : array-like
        Proportional band [Pa] (ASSUMED 2 kPa).

    Returns
    -------
    numpy.ndarray
        Relief mass flow out of the bag, >= 0 [kg/s].
    """
    area = relief_valve_area(gas_pressure - outside_pressure, area_max, dp_set, dp_band)
    return orifice_mass_flow(gas_pressure, outside_pressure, area, cd, temperature, molar_mass, gamma)


@jitable
def bag_buoyancy(volume, mass, rho_water=RHO_SEA, gravity=GRAVITY):
    """Net upward force of a bag's gas: displaced water minus gas weight, rho g V - m g (B1).

    This equals the paper's (rho - rho_g) g V of [V18] eq. (14).

    Parameters
    ----------
    volume : array-like
        Gas volume [m^3].
    mass : array-like
        Gas mass [kg].
    rho_water : float
        Sea-water density [kg/m^3].
    gravity : float
        Gravitational acceleration [m/s^2].

    Returns
    -------
    numpy.ndarray
        Net upward force [N] (envelope fabric weight not included).
    """
    return gravity * (rho_water * volume - mass)


def bag_point_of_action(x_bag, z_ref, column_height, internal, shape=None, diameter=None, length=None):
    """Body-frame point where a bag's buoyancy and gas weight act (B2).

    * internal bag (in a hull compartment): centroid of the gas pocket,
      x = x_bag, z = z_top + h/2 (``z_ref`` is the compartment top; z is down, so the
      centroid lies h/2 *below* the top);
    * external slung bag: the sling attachment point (x_bag, z_ref), whatever the
      fill level.

    Parameters
    ----------
    x_bag : array-like
        Body-frame x of the bag axis (internal) or of the sling attachment (slung) [m].
    z_ref : array-like
        Body-frame z (down) of the compartment top (internal) or of the sling
        attachment (slung) [m].
    column_height : array-like
        Gas column height h [m].
    internal : array-like of bool
        True for an internal bag, False for a slung bag [-].
    shape, diameter, length : array-like, optional
        Bag shape (:func:`shape_height`) [-, m, m]; with them the gas centroid of an
        internal bag is :func:`shape_centroid_depth` below the top instead of h/2
        (vertical cylinder).

    Returns
    -------
    x : numpy.ndarray
        Body-frame x of the point of action [m].
    z : numpy.ndarray
        Body-frame z of the point of action [m].

    Notes
    -----
    ASSUMED (B2): slings taut and massless, bag swing ignored, so the line of action
    of a slung bag is vertical through its attachment; the gas pocket of an internal
    bag is taken along the body z axis (its shift with pitch is neglected).
    """
    x_bag = np.asarray(x_bag, dtype=float)
    z_ref = np.asarray(z_ref, dtype=float)
    h = np.asarray(column_height, dtype=float)
    internal = np.asarray(internal, dtype=bool)
    below = 0.5 * h if shape is None else shape_centroid_depth(h, shape, diameter, length)
    z = where(internal, z_ref + below, z_ref)
    x = np.broadcast_to(x_bag, np.broadcast_shapes(x_bag.shape, z.shape)).copy()
    return x, z


