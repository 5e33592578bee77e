"""The surface phase W1-W2 (refloat.physics.surface and the clamped gas law) against hand-computed values.

Tolerances: closed forms are compared to round-off (rtol 1e-12); the hull's submerged fraction
is compared to a midpoint-rule area integral on a 2000 x 2000 grid of the box, whose error is
below 1e-3 of the area (the waterline cuts at most 2 x 2000 cells, each 1/4e6 of the area).
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from refloat.constants import GRAVITY, MOLAR_MASS_AIR, P_ATM, RHO_SEA
from refloat.models import physical as ph
from refloat.models.physical import state as st
from refloat.models.physical.plant import bag_states, hydrostatic_loads
from refloat.physics.bags import (
    PARACHUTE, VERTICAL_CYLINDER, bag_buoyancy, bag_gas_state, open_bag_full_mass, open_bag_spill_rate,
    relief_valve_mass_flow, shape_section_at_height,
)
from refloat.physics.gas import ambient_pressure, specific_gas_constant
from refloat.physics.surface import (
    bag_capsizes, capsized_vent_rate, hull_submerged_fraction, submerged_gas_volume, surface_water_pressure,
)
from refloat.physics.valves import open_bag_valve_pressures
from refloat.scenario import load_scenario

T = 283.0
RT = specific_gas_constant(MOLAR_MASS_AIR) * T
RG = RHO_SEA * GRAVITY
D, L = 1.129, 1.8  # the paper's bag: a vertical cylinder
A = np.pi / 4 * D * D


def test_surface_pressure_is_ambient_below_and_atmospheric_above():
    depth = np.array([-30.0, -1.0, 0.0, 0.5, 250.0])
    p = surface_water_pressure(depth, RHO_SEA, GRAVITY, P_ATM)
    assert_allclose(p, [P_ATM, P_ATM, P_ATM, P_ATM + RG * 0.5, P_ATM + RG * 250.0], rtol=1e-15)
    # bit for bit the G1 value under water: the engine's numbers do not move where nothing surfaces
    assert np.array_equal(p[2:], ambient_pressure(depth[2:], RHO_SEA, GRAVITY, P_ATM))


def test_vertical_bag_with_its_top_out_of_the_water():
    """Top 0.5 m above the surface: the gas above z = 0 is at p_atm, the column below it in the
    hydrostatic law, p V = m R_s T holds, and only the column under the water displaces."""
    d_top = -0.5
    # a mass whose interface is 0.6 m under the water: h = 1.1 m, p = p_atm + rho g 0.6
    h_true = 1.1
    p_true = P_ATM + RG * (d_top + h_true)
    m = p_true * A * h_true / RT
    h, v, p, excess = bag_gas_state(m, d_top, VERTICAL_CYLINDER, D, L, T, MOLAR_MASS_AIR)
    assert_allclose([h, v, p], [h_true, A * h_true, p_true], rtol=1e-12)
    assert excess == 0.0
    v_sub = submerged_gas_volume(v, h, d_top, VERTICAL_CYLINDER, D, L)
    assert_allclose(v_sub, A * (h_true + d_top), rtol=1e-12)  # the 0.6 m column under the water
    # buoyancy of the submerged column only, less the weight of all the gas
    assert_allclose(bag_buoyancy(v_sub, m, RHO_SEA, GRAVITY), GRAVITY * (RHO_SEA * A * 0.6 - m), rtol=1e-12)


def test_bag_wholly_above_the_surface_holds_gas_at_p_atm_and_gives_no_buoyancy():
    d_top = -1.0
    m = 0.5 * P_ATM * A * 0.8 / RT  # at p_atm this fills 0.4 m of the 1.8 m bag: interface 0.6 m above water
    h, v, p, excess = bag_gas_state(m, d_top, VERTICAL_CYLINDER, D, L, T, MOLAR_MASS_AIR)
    assert_allclose([h, p], [0.4, P_ATM], rtol=1e-12)
    assert submerged_gas_volume(v, h, d_top, VERTICAL_CYLINDER, D, L) == 0.0


def test_mouth_above_the_surface_spills_to_the_atmosphere():
    """Top 2 m above the water: the mouth (1.8 m below the top) is out too; a full bag holds
    p_atm V_max, the rest spills, and the full mass no longer changes with depth."""
    d_top = -2.0
    v_max = A * L
    m_full = P_ATM * v_max / RT
    assert_allclose(open_bag_full_mass(d_top, A, v_max, T, MOLAR_MASS_AIR, 1.0, RHO_SEA, GRAVITY, P_ATM, L), m_full,
                    rtol=1e-12)
    h, v, p, excess = bag_gas_state(1.5 * m_full, d_top, VERTICAL_CYLINDER, D, L, T, MOLAR_MASS_AIR)
    assert_allclose([h, v, p, excess], [L, v_max, P_ATM, 0.5 * m_full], rtol=1e-12)
    # rising further does not shrink the full mass: nothing spills for the motion alone
    rate = open_bag_spill_rate(m_full, 0.0, d_top, -1.0, A, v_max, T, MOLAR_MASS_AIR, 1.0, 1e-9, RHO_SEA, GRAVITY,
                               P_ATM, L)
    assert rate == 0.0


@pytest.mark.parametrize("d_top", [-0.3, -0.9, -1.5])
def test_parachute_bag_at_the_surface(d_top):
    """A parachute bag (crown on a cone) with its top out: p V(h) = m R_s T at the clamped
    interface pressure, and the submerged volume is the section integrated from the waterline
    to the interface (midpoint rule, 20 000 slices: rtol 1e-6)."""
    dp, lp = 1.5, 2.0
    m = 1.0
    h, v, p, excess = bag_gas_state(m, d_top, PARACHUTE, dp, lp, T, MOLAR_MASS_AIR)
    assert excess == 0.0
    assert p >= P_ATM
    assert_allclose(p, max(P_ATM + RG * (d_top + h), P_ATM), rtol=1e-12)
    assert_allclose(p * v, m * RT, rtol=1e-9)
    top_out = min(-d_top, h)
    edges = np.linspace(top_out, h, 20_001)
    mid = 0.5 * (edges[1:] + edges[:-1])
    expected = np.sum(shape_section_at_height(mid, PARACHUTE, dp, lp)) * (edges[1] - edges[0])
    assert_allclose(submerged_gas_volume(v, h, d_top, PARACHUTE, dp, lp), expected, rtol=1e-6, atol=1e-12)


def test_gas_law_never_sees_a_pressure_below_p_atm_and_is_continuous_at_the_surface():
    """Across top depths from 5 m above to 5 m below the water, for open and closed bags of any
    fill: p >= p_atm, p V = m R_s T while not full, and the volume varies continuously (no jump
    where the interface crosses the surface): from p V = const, |dV/dd| = V rho g / p <=
    V_max rho g / p_atm, so neighbouring depths 1 mm apart differ by at most 1 mm times that."""
    tops = np.linspace(-5.0, 5.0, 10_001)
    for m in (0.2, 1.0, 2.0, 2.6):
        for closed in (False, True):
            h, v, p, excess = bag_gas_state(np.full_like(tops, m), tops, VERTICAL_CYLINDER, D, L, T, MOLAR_MASS_AIR,
                                            closed)
            assert (p >= P_ATM).all()
            slack = v < A * L * (1 - 1e-12)
            assert_allclose(p[slack] * v[slack], m * RT, rtol=1e-9)
            assert np.abs(np.diff(v)).max() <= 1e-3 * A * L * RG / P_ATM * (1 + 1e-9)


def test_closed_bag_at_the_surface_relieves_against_the_atmosphere():
    """A full closed bag with its top above the water: the relief valve sees p_gas - p_atm."""
    d_top = -0.5
    v_max = A * L
    m = 1.3 * P_ATM * v_max / RT  # 30 % more than p_atm holds in the full bag
    h, v, p, _ = bag_gas_state(m, d_top, VERTICAL_CYLINDER, D, L, T, MOLAR_MASS_AIR, True)
    assert_allclose([v, p], [v_max, m * RT / v_max], rtol=1e-12)
    rho_g = p / RT
    p_up, p_dn = open_bag_valve_pressures(p, rho_g, h, d_top, RHO_SEA, GRAVITY, P_ATM)
    assert p_dn == P_ATM and p_up == pytest.approx(p - rho_g * GRAVITY * L, rel=1e-12)
    assert relief_valve_mass_flow(p_up, p_dn, 7.85e-3, T, MOLAR_MASS_AIR, 1.4, 0.65, 10_000.0, 2_000.0) > 0.0


def _box_fraction(depth_centre, theta, length, height, n=2000):
    x = (np.arange(n) + 0.5) / n * length - 0.5 * length
    z = (np.arange(n) + 0.5) / n * height - 0.5 * height
    xx, zz = np.meshgrid(x, z)
    return np.mean(depth_centre + zz * np.cos(theta) - xx * np.sin(theta) > 0.0)


@pytest.mark.parametrize(("depth", "theta"), [(0.0, 0.0), (0.3, 0.0), (-0.5, 0.0), (0.2, 0.15), (-0.4, -0.3),
                                              (1.0, 0.2), (0.5, 1.2), (-2.0, 0.1), (3.0, 0.0)])
def test_hull_submerged_fraction_against_an_area_integral(depth, theta):
    frac = hull_submerged_fraction(depth, theta, 6.0, 1.5)
    assert_allclose(frac, _box_fraction(depth, theta, 6.0, 1.5), atol=1e-3)


def test_hull_half_out_and_wholly_in_or_out():
    # centred on the surface: half, at any pitch (the box is symmetric about its centre)
    assert_allclose(hull_submerged_fraction(0.0, np.linspace(-1.2, 1.2, 9), 6.0, 1.5), 0.5, rtol=1e-12)
    # level: the submerged height over the hull height
    assert_allclose(hull_submerged_fraction(0.25, 0.0, 6.0, 1.5), (0.75 + 0.25) / 1.5, rtol=1e-12)
    assert hull_submerged_fraction(0.75, 0.0, 6.0, 1.5) == 1.0 and hull_submerged_fraction(-0.75, 0.0, 6.0, 1.5) == 0.0
    assert hull_submerged_fraction(250.0, 0.3, 6.0, 1.5) == 1.0  # exactly: nothing changes under water


def _plant():
    sc = load_scenario("velayudhan2018-250m", {"mode": "physical"})
    run, bags = ph.params_from_scenario(sc)
    return run[()], bags


def test_plant_hull_half_out_gives_half_its_buoyancy():
    """The plant's hydrostatics with the hull's centre of buoyancy on the surface and no gas:
    half the displacement's rho g V (compressibility 0 in the packaged pontoon)."""
    p, b = _plant()
    x = ph.initial_state(p, b)
    x[st.ATTACHED] = 0.0
    x[st.mass_index(0):st.mass_index(0) + b.shape[0]] = 0.0
    x[st.DEPTH] = -p["z_b"]  # CB at z = 0, level
    ws = ph.initial_workspace(b.shape[0])
    bag_states(x, p, b, ws)
    buoyancy, weight, _, _ = hydrostatic_loads(x, p, b, ws)
    assert_allclose(buoyancy, 0.5 * p["rho"] * p["gravity"] * p["displacement"], rtol=1e-12)
    assert weight == p["m_hull"] * p["gravity"]


def test_plant_bag_half_out_gives_the_buoyancy_of_its_submerged_column():
    """A level hull whose bag tops are 0.5 m out of the water: each bag's net force in the
    plant's hydrostatics is rho g A (h - 0.5) - m g (the hull itself wholly under water)."""
    p, b = _plant()
    n = b.shape[0]
    x = ph.initial_state(p, b)
    x[st.ATTACHED] = 0.0
    x[st.THETA] = 0.0
    bj = b[0]
    x[st.DEPTH] = -0.5 - (bj["z"] - (bj["sling"] + bj["height"]))  # every bag top at d = -0.5 (all at z = -0.75)
    h_true = 1.2
    m = (P_ATM + RG * (h_true - 0.5)) * A * h_true / RT
    x[st.mass_index(0):st.mass_index(0) + n] = m
    ws = ph.initial_workspace(n)
    bag_states(x, p, b, ws)
    buoyancy, _, _, _ = hydrostatic_loads(x, p, b, ws)
    hull = p["rho"] * p["gravity"] * p["displacement"]
    area = b["plan_area"][0]
    assert_allclose(buoyancy - hull, n * GRAVITY * (RHO_SEA * area * (h_true - 0.5) - m), rtol=1e-9)


def test_capsize_condition():
    cap_speed, cap_tilt = 0.5, np.radians(30.0)
    cases = [  # (d_top, rise speed, tilt) -> capsizes
        ((0.1, 2.0, 0.0), False),  # still under water
        ((0.0, 0.6, 0.0), True),  # at the surface, too fast
        ((-0.2, 0.4, 0.0), False),  # slow and level: it floats
        ((-0.2, 0.4, np.radians(31.0)), True),  # tilted beyond 30 deg
        ((-0.2, 0.4, -np.radians(31.0)), True),
        ((-0.2, 0.5, np.radians(30.0)), False),  # the thresholds themselves do not capsize
    ]
    for (d, w, tilt), expected in cases:
        assert bool(bag_capsizes(d, w, tilt, cap_speed, cap_tilt)) is expected, (d, w, tilt)


def test_vent_rate_is_mass_over_tau_and_empties_exponentially():
    assert capsized_vent_rate(10.0, 5.0) == 2.0 and capsized_vent_rate(-1.0, 5.0) == 0.0
    # integrated by RK4 at the plant's step the mass follows m0 exp(-t/tau) (rtol 1e-8 over 5 tau)
    m, dt, tau = 10.0, 0.1, 5.0
    for _ in range(250):
        k1 = -capsized_vent_rate(m, tau)
        k2 = -capsized_vent_rate(m + 0.5 * dt * k1, tau)
        k3 = -capsized_vent_rate(m + 0.5 * dt * k2, tau)
        k4 = -capsized_vent_rate(m + dt * k3, tau)
        m += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert_allclose(m, 10.0 * np.exp(-25.0 / tau), rtol=1e-8)
