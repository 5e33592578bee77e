"""Pitch stability of a bag layout: the stiffness terms against hand values and finite differences,
and the compact default layout (trim, packing, stability against the old end-to-end spread)."""

import math

import numpy as np
import pytest

from refloat.models.layout import BAG_CLEARANCE, bag_layout, compact_positions, lift_point, pitch_stability
from refloat.physics.bags import open_bag_volume
from refloat.physics.gas import ambient_pressure
from refloat.physics.stability import bag_depth_sensitivity, expansion_pitch_stiffness, righting_pitch_stiffness
from refloat.scenario import load_scenario
from refloat.scenario.physical import BagSpec

RHO, G = 1025.0, 9.81


def test_righting_stiffness_by_hand():
    # 80 kN carried 0.75 m above the origin, CG 0.1 m below it, hull buoyancy 12 kN at the origin
    k = righting_pitch_stiffness(91_000.0, 0.1, 12_000.0, 0.0, [40_000.0, 40_000.0], [-0.75, -0.75])
    assert k == pytest.approx(91_000.0 * 0.1 + 80_000.0 * 0.75, rel=1e-15)


@pytest.mark.parametrize("depth_top", [0.0, 9.0, 240.0])
def test_open_bag_depth_sensitivity_matches_finite_difference(depth_top):
    """-dV/dd of G4's root for a fixed gas mass, against a central difference (rel 1e-6)."""
    area, mass, temp, molar = math.pi / 4 * 1.129**2, 5.0, 283.0, 0.028965
    vol = open_bag_volume(mass, depth_top, area, temp, molar)
    h = vol / area
    pres = ambient_pressure(depth_top + h)
    step = 1e-3
    fd = -(open_bag_volume(mass, depth_top + step, area, temp, molar)
           - open_bag_volume(mass, depth_top - step, area, temp, molar)) / (2 * step)
    assert bag_depth_sensitivity(vol, pres, h) == pytest.approx(fd, rel=1e-6)


def test_closed_slack_bag_is_boyle():
    # p V = const at the centroid: -dV/dd = rho g V / p exactly
    assert bag_depth_sensitivity(2.0, 3.0e5, 0.0) == pytest.approx(RHO * G * 2.0 / 3.0e5, rel=1e-15)


def test_expansion_stiffness_sums_lever_squared_and_skips_full_bags():
    x = np.array([-2.0, 1.0, 3.0])
    vol = np.array([1.0, 1.0, 1.0])
    pres = np.full(3, 2.0e5)
    k = expansion_pitch_stiffness(x, vol, pres, 0.0, np.array([True, True, False]))
    assert k == pytest.approx(RHO * G * (4.0 + 1.0) * RHO * G / 2.0e5, rel=1e-14)


def test_expansion_stiffness_is_the_moment_derivative_of_a_pitched_layout():
    """K_e equals -d(sum x_k F_k)/d(theta) of fixed gas masses whose bags move by -x_k theta (rel 1e-4)."""
    x = np.array([-4.0, -1.0, 2.5])
    area, temp, molar, mass = 1.0, 283.0, 0.028965, np.array([2.0, 3.0, 1.5])
    d0 = 10.0

    def moment(theta):
        d_top = d0 - x * math.sin(theta)
        vol = open_bag_volume(mass, d_top, area, temp, molar)
        return np.sum(x * RHO * G * vol) * math.cos(theta)

    step = 1e-5
    dm = (moment(step) - moment(-step)) / (2 * step)
    vol = open_bag_volume(mass, d0, area, temp, molar)
    k_e = expansion_pitch_stiffness(x, vol, ambient_pressure(d0 + vol / area), vol / area, True)
    assert dm == pytest.approx(k_e, rel=1e-4)


def test_compact_positions_pack_across_then_along_and_keep_the_centre():
    # breadth 5 m fits two 2 m bags with 10 % clearance: 8 bags in four rows 2.2 m apart
    xs = compact_positions(8, 2.0, 15.0, 5.0, centre=0.3)
    assert xs.mean() == pytest.approx(0.3, abs=1e-12)
    rows = np.unique(np.round(xs, 9))
    assert np.diff(rows) == pytest.approx(np.full(3, BAG_CLEARANCE * 2.0))
    # an odd count keeps the mean exactly on the centre too
    assert compact_positions(5, 2.0, 15.0, 5.0, centre=-0.4).mean() == pytest.approx(-0.4, abs=1e-12)
    # rows that do not fit on the hull shrink to L / rows
    tight = compact_positions(6, 2.0, 4.0, 1.0)
    assert np.diff(tight) == pytest.approx(np.full(5, 4.0 / 6))


def test_lift_point_trims_the_hull_and_sits_on_the_deck():
    sc = load_scenario("velayudhan2018-250m", {"bags": {"lift_x_m": None, "lift_z_m": None},
                                              "vessel": {"cg_x_m": 0.2, "cb_x_m": -0.1, "height_m": 2.0}})
    x_l, z_l = lift_point(sc)
    w = sc.vessel.mass_kg * G
    b = RHO * G * sc.vessel.displacement_m3
    assert x_l * (w - b) == pytest.approx(0.2 * w + 0.1 * b, rel=1e-12)  # moment balance B2
    assert z_l == -1.0
    assert lift_point(load_scenario("velayudhan2018-250m")) == (0.10, -0.75)  # written values win


def _long_hull(**bags):
    mass = 40_000.0
    return load_scenario("velayudhan2018-250m", {
        "site": {"water_depth_m": 120.0},
        "vessel": {"mass_kg": mass, "length_m": 15.0, "breadth_m": 5.0, "height_m": 3.0,
                   "displacement_m3": mass / 7850.0, "pitch_inertia_kg_m2": mass * 15.0**2 / 12},
        "bags": {"count": 8, "diameter_m": 2.0, "length_m": 3.0, "lift_x_m": None, "lift_z_m": None, **bags},
        "physical": {"bag_centre_x_m": None},
    })


def test_compact_layout_is_stiffer_than_the_end_to_end_spread():
    sc = _long_hull()
    compact = pitch_stability(sc)
    spread = [BagSpec(x_m=float(x), z_m=-1.5, diameter_m=2.0, length_m=3.0) for x in (np.arange(8) - 3.5) * 15 / 8]
    loose = pitch_stability(sc, spread)
    # same righting stiffness (same forces at the same height), K_e in the ratio of sum x^2
    assert compact.righting_n_m_rad == pytest.approx(loose.righting_n_m_rad, rel=1e-12)
    ratio = sum(b.x_m**2 for b in spread) / sum(b.x_m**2 for b in bag_layout(sc))
    assert loose.expansion_n_m_rad / compact.expansion_n_m_rad == pytest.approx(np.full(60, ratio), rel=1e-9)
    # and K_e grows towards the surface (1/p): the target is the worst depth
    assert compact.worst == len(compact.depth_m) - 1
    assert np.all(np.diff(compact.expansion_n_m_rad) > 0)


def test_full_bags_do_not_expand():
    # capacity below the neutral volume: every bag full, nothing expands, margin infinite
    sc = _long_hull(count=2, diameter_m=1.0, length_m=1.0)
    prof = pitch_stability(sc)
    assert np.all(prof.fill_fraction == 1.0)
    assert np.all(prof.expansion_n_m_rad == 0.0) and prof.stable
