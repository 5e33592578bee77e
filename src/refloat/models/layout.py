"""Where the lift acts: the lift point, the default bag layout and its pitch stability.

Three rules, each derived from the plan rather than from the [V18] pontoon:

* **Lift point** (``bags.lift_x_m`` / ``bags.lift_z_m`` left out). Bags that carry the
  wet weight G at x_L trim the hull level when their moment balances the weight's and the
  hull buoyancy's (B2): x_L G = x_g W - x_b B, so x_L = (x_g W - x_b B) / G. The lift acts
  at the deck, z_L = -H/2 (origin CO at mid-height, ASSUMED as for the pontoon).
* **Compact layout** (``[[physical.bags]]`` left out). Pitching moves the bags up and down
  by x_k theta and a partly filled bag's gas follows its depth (Boyle), so the
  destabilising stiffness grows with sum x_k^2 (``refloat.physics.stability``). The
  default layout therefore packs the bags as close to the lift point as they fit: as
  many side by side across the breadth as fit with a clearance (2-DOF: across-breadth
  position has no moment), in rows along the length at one bag diameter plus clearance,
  the rows nearest the lift point filled first, and the whole set shifted so its mean x
  is exactly x_L (equal bags and equal fills then trim the hull). When the rows do not fit
  on the hull the spacing shrinks to L / rows (bags overhanging each other's rows is then
  what the plan check's pitch margin and the user's explicit layout must resolve).
* **Pitch stability along the ascent** (:func:`pitch_stability`): the righting stiffness
  against the differential-expansion stiffness with the bags holding the neutral gas
  volume at each depth from the seabed to the target, split in proportion to capacity
  (the supply's default split), partly filled bags expanding, full ones not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from refloat.constants import GASES
from refloat.physics.bags import SHAPES, shape_column_height, shape_height, shape_section_at_height, shape_volume
from refloat.physics.gas import ambient_pressure, gas_density
from refloat.physics.hydrostatics import wet_weight
from refloat.physics.stability import expansion_pitch_stiffness, righting_pitch_stiffness
from refloat.scenario.physical import BagSpec

__all__ = ["lift_point", "compact_positions", "bag_layout", "pitch_stability", "StabilityProfile",
           "BAG_CLEARANCE"]

#: Centre-to-centre spacing of neighbouring bags as a multiple of their diameter [-] (ASSUMED:
#: a 10 % gap so inflated bags do not chafe; riggers keep bags apart for the same reason).
BAG_CLEARANCE = 1.1


def lift_point(scenario):
    """Centre of lift (x_L, z_L) of a scenario [m]: the written values, or the trim rule.

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        The scenario (``[vessel]``, ``[site]`` and ``[bags]``).

    Returns
    -------
    tuple of float
        x_L forward of the origin [m] and z_L below the origin [m] (negative = above).
    """
    v, b, site = scenario.vessel, scenario.bags, scenario.site
    x_l = b.lift_x_m
    if x_l is None:
        g, rho = site.gravity_m_s2, site.water_density_kg_m3
        weight = v.mass_kg * g
        buoyancy = rho * g * v.displacement_m3
        g_wet = weight - buoyancy
        x_l = (v.cg_x_m * weight - v.cb_x_m * buoyancy) / g_wet if g_wet > 0 else v.cg_x_m
    z_l = -0.5 * v.height_m if b.lift_z_m is None else b.lift_z_m
    return float(x_l), float(z_l)


def compact_positions(n_bags, diameter, hull_length, hull_breadth, centre=0.0, clearance=BAG_CLEARANCE):
    """x positions of ``n_bags`` equal bags packed around ``centre`` (module docstring) [m].

    Parameters
    ----------
    n_bags : int
        Number of bags [-].
    diameter : float
        Bag diameter [m].
    hull_length, hull_breadth : float
        Hull length and breadth [m].
    centre : float
        Wanted mean x of the bags [m].
    clearance : float
        Centre spacing / diameter [-].

    Returns
    -------
    numpy.ndarray
        x of each bag, shape (n_bags,), mean exactly ``centre``, sorted aft to fore [m].
    """
    pitch = clearance * diameter
    across = max(1, int(math.floor(hull_breadth / pitch + 1e-9)))
    rows = int(math.ceil(n_bags / across))
    spacing = pitch if rows * pitch <= hull_length + 1e-9 else hull_length / rows
    row_x = (np.arange(rows) - 0.5 * (rows - 1)) * spacing
    slots = np.repeat(row_x, across)
    # the slots nearest the middle first; a stable sort keeps aft-fore pairs together
    chosen = slots[np.argsort(np.abs(slots), kind="stable")][:n_bags]
    return np.sort(chosen - chosen.mean() + centre)


def bag_layout(scenario):
    """Bag list of a scenario: the explicit ``[[physical.bags]]`` or the compact default.

    Returns
    -------
    list of refloat.scenario.physical.BagSpec
    """
    if scenario.physical.bags:
        return list(scenario.physical.bags)
    b, v = scenario.bags, scenario.vessel
    x_l, z_l = lift_point(scenario)
    centre = x_l if scenario.physical.bag_centre_x_m is None else scenario.physical.bag_centre_x_m
    xs = compact_positions(b.count, b.diameter_m, v.length_m, v.breadth_m, centre)
    return [BagSpec(x_m=float(x), z_m=z_l, diameter_m=b.diameter_m, length_m=b.length_m, kind=b.kind, shape=b.shape)
            for x in xs]


@dataclass(frozen=True)
class StabilityProfile:
    """Pitch stiffness along the ascent (see :func:`pitch_stability`).

    Attributes
    ----------
    depth_m : numpy.ndarray
        Depths from the seabed to the target [m].
    righting_n_m_rad : numpy.ndarray
        K_r at each depth [N m/rad].
    expansion_n_m_rad : numpy.ndarray
        K_e at each depth [N m/rad].
    fill_fraction : numpy.ndarray
        Neutral gas volume / bag capacity at each depth [-].
    """

    depth_m: np.ndarray
    righting_n_m_rad: np.ndarray
    expansion_n_m_rad: np.ndarray
    fill_fraction: np.ndarray

    @property
    def margin(self):
        """K_r / K_e at each depth [-] (inf where no bag expands)."""
        with np.errstate(divide="ignore"):
            return np.where(self.expansion_n_m_rad > 0, self.righting_n_m_rad / self.expansion_n_m_rad, np.inf)

    @property
    def worst(self):
        """Index of the depth with the smallest margin."""
        return int(np.argmin(self.margin))

    @property
    def stable(self):
        """True when K_r > K_e at every depth."""
        return bool(np.all(self.righting_n_m_rad > self.expansion_n_m_rad))


def pitch_stability(scenario, layout=None, n_points=60):
    """Static pitch stability of the bag layout from the seabed to the target (module docstring).

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        The scenario.
    layout : list of BagSpec, optional
        Bags to assess; default :func:`bag_layout`.
    n_points : int
        Number of depths, evenly spaced from the seabed to the target [-].

    Returns
    -------
    StabilityProfile
    """
    s = scenario
    bags = bag_layout(s) if layout is None else layout
    rho, g, p_atm = s.site.water_density_kg_m3, s.site.gravity_m_s2, s.site.atmospheric_pressure_pa
    temp = s.site.water_temperature_k
    molar = GASES[s.bags.gas]["molar_mass"]
    v = s.vessel
    g_wet = wet_weight(v.mass_kg, v.displacement_m3, rho, g)
    depth = np.linspace(s.site.water_depth_m, s.site.target_depth_m, n_points)
    x = np.array([b.x_m for b in bags])
    z = np.array([b.z_m for b in bags])
    shape = np.array([SHAPES[b.shape or s.bags.shape] for b in bags])
    diam = np.array([b.diameter_m for b in bags])
    blen = np.array([b.length_m for b in bags])
    height = shape_height(shape, diam, blen)
    vmax = shape_volume(shape, diam, blen)
    sling = np.array([b.sling_m for b in bags])
    d_top = depth[:, None] + z - sling - height  # level hull
    # neutral gas volume at each depth, taking the gas density at the mean bag pressure
    p_mid = ambient_pressure(depth + float(np.mean(z - sling - 0.5 * height)), rho, g, p_atm)
    v_neutral = g_wet / ((rho - gas_density(p_mid, temp, molar)) * g)
    fill = np.minimum(v_neutral / vmax.sum(), 1.0)
    vol = fill[:, None] * vmax
    # open and slack closed bags alike: gas at the water pressure of the gas-water interface (G4)
    h = shape_column_height(vol, shape, diam, blen)
    pres = ambient_pressure(d_top + h, rho, g, p_atm)
    interface = vol / np.maximum(shape_section_at_height(h, shape, diam, blen), 1e-12)
    expanding = np.broadcast_to(fill[:, None] < 1.0 - 1e-9, vol.shape)
    force = (rho - gas_density(pres, temp, molar)) * g * vol
    k_r = righting_pitch_stiffness(v.mass_kg * g, v.cg_z_m, rho * g * v.displacement_m3, v.cb_z_m, force, z)
    k_e = expansion_pitch_stiffness(x, vol, pres, interface, expanding, rho, g)
    return StabilityProfile(depth_m=depth, righting_n_m_rad=k_r, expansion_n_m_rad=k_e, fill_fraction=fill)
