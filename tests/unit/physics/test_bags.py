"""Tests for refloat.physics.bags (PHYSICS.md G4, G4c, G5, G6, V7, B1, B2)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from refloat.constants import GRAVITY, MOLAR_MASS_AIR, RHO_SEA
from refloat.physics.bags import (
    bag_buoyancy,
    bag_point_of_action,
    closed_bag_state,
    gas_column_height,
    gas_temperature_rate,
    open_bag_full_mass,
    open_bag_pressure,
    open_bag_spill,
    open_bag_spill_rate,
    open_bag_volume,
    open_bag_volume_rate,
    polytropic_pressure,
    polytropic_temperature,
    relief_valve_area,
    relief_valve_mass_flow,
)
from refloat.physics.gas import ambient_pressure, gas_density, specific_gas_constant
from refloat.physics.valves import orifice_mass_flow

T = 283.0
M = MOLAR_MASS_AIR
R_S = specific_gas_constant(M)
AREA = np.pi / 4 * 1.129**2  # paper bag section [m^2]
V_MAX = 1.802  # paper bag volume [m^3]
G_WET = 79_493.6  # reconstructed wet weight of the pontoon [N]


def test_open_bag_root_satisfies_interface_pressure_law():
    mass = np.array([0.5, 5.0, 40.0, 80.0])
    for depth in (10.0, 250.0, 350.0):
        v = open_bag_volume(mass, depth, AREA, T, M)
        p = open_bag_pressure(v, depth, AREA)
        # p(d_top + V/A) V = m R_s T is the defining equation; 1e-13 relative is round-off
        assert_allclose(p * v, mass * R_S * T, rtol=1e-13)


def test_partially_filled_open_bag_follows_boyle_with_exact_column_correction():
    mass = 20.0  # about 0.4 m^3 at 350 m: partially filled
    d1, d2 = 350.0, 100.0
    v1 = open_bag_volume(mass, d1, AREA, T, M)
    v2 = open_bag_volume(mass, d2, AREA, T, M)
    # Boyle's law from state 1 to state 2 using the bag-top pressures
    boyle_top = v1 * ambient_pressure(d1) / ambient_pressure(d2)
    # it is off only by the gas-column correction, which is exactly p_w(d_top)/p_w(d_top + h) at each
    # depth: with it the ratio is exact to round-off (1e-13)
    corr1 = ambient_pressure(d1) / ambient_pressure(d1 + v1 / AREA)
    corr2 = ambient_pressure(d2) / ambient_pressure(d2 + v2 / AREA)
    assert_allclose(v2, boyle_top * corr2 / corr1, rtol=1e-13)
    # and the correction is small: Boyle alone holds to within rho g L / p_w(d2) (1.6 % at 100 m)
    assert_allclose(v2, boyle_top, rtol=RHO_SEA * GRAVITY * (V_MAX / AREA) / ambient_pressure(d2))
    assert not np.isclose(v2, boyle_top, rtol=1e-5)  # but it is not zero


def test_open_bag_tiny_and_zero_mass_are_stable():
    tiny = np.array([0.0, 1e-300, 1e-15, 1e-9])
    v = open_bag_volume(tiny, 350.0, AREA, T, M)
    assert v[0] == 0.0
    # for m -> 0 the column correction vanishes, V -> m R_s T / p_w(d_top); the stable root form keeps
    # full relative accuracy (a naive (-b + sqrt(b^2 + 4ac))/2a would return 0 or noise here)
    assert_allclose(v[1:], tiny[1:] * R_S * T / ambient_pressure(350.0), rtol=1e-12)
    assert np.all(open_bag_volume(-1.0, 350.0, AREA, T, M) == 0.0)


def test_full_open_bag_keeps_vmax_and_spills_exact_excess():
    depth = np.array([350.0, 300.0, 10.0])
    m_full = open_bag_full_mass(depth, AREA, V_MAX, T, M)
    # independent: a full cylinder holds gas at the mouth pressure p_w(d_top + L), L = V_max/A
    expected = gas_density(ambient_pressure(depth + V_MAX / AREA), T, M) * V_MAX
    assert_allclose(m_full, expected, rtol=1e-13)
    excess = np.array([1.0, 100.0, 0.5])
    v, kept, spilled = open_bag_spill(m_full + excess, depth, AREA, V_MAX, T, M)
    assert np.all(v == V_MAX)
    assert_allclose(kept, m_full, rtol=1e-15)
    # spilled mass equals the excess up to cancellation in (m_full + e) - m_full (~ulp(m_full) = 1e-14 kg)
    assert_allclose(spilled, excess, atol=1e-11)
    # the unclamped G4 root at m_full is V_max (consistency of G4 and G5), round-off only
    assert_allclose(open_bag_volume(m_full, depth, AREA, T, M), V_MAX, rtol=1e-13)


def test_partial_bag_does_not_spill():
    v, kept, spilled = open_bag_spill(np.array([0.0, 30.0]), 350.0, AREA, V_MAX, T, M)
    assert np.all(spilled == 0.0)
    assert_allclose(kept, [0.0, 30.0], rtol=0)
    assert v[1] < V_MAX


def test_spill_broadcasts_over_runs_and_bags():
    mass = np.linspace(0, 120, 5 * 6).reshape(5, 6)
    depth = np.linspace(300.0, 350.0, 5)[:, None]
    v, kept, spilled = open_bag_spill(mass, depth, AREA, V_MAX, T, M)
    assert v.shape == kept.shape == spilled.shape == (5, 6)
    assert_allclose(kept + spilled, mass, rtol=1e-15)
    assert np.all(v <= V_MAX)


def test_gas_column_height_and_pressure():
    assert_allclose(gas_column_height(V_MAX, AREA), 1.8, atol=5e-4)  # 1.802 m^3 / 1.0011 m^2, 3 digits
    p = open_bag_pressure(V_MAX / 2, 350.0, AREA)
    assert_allclose(p, ambient_pressure(350.0 + V_MAX / 2 / AREA), rtol=1e-15)


def test_section5_table():
    # PHYSICS.md section 5 table. Every entry is reproduced to half a unit of its last printed digit
    # with T = 283.15 K; with T = 283 K (G3, constants.T_WATER) three entries come out one unit off
    # (rho_air 44.57 at 350 m, air mass 341.6 kg at 250 m, V neutral 8.265 m^3 at 350 m).
    t_table = 283.15
    rows = {
        # depth: (p [bar], rho_air, V for 1.3 G, bags, air mass [kg], V neutral)
        250.0: (26.15, 32.2, 10.61, 5.89, 341.0, 8.16),
        300.0: (31.18, 38.4, 10.68, 5.93, 410.0, 8.21),
        350.0: (36.21, 44.5, 10.74, 5.96, 479.0, 8.26),
    }
    for depth, (p_bar, rho_air, v_lift, n_bags, m_air, v_neutral) in rows.items():
        p = ambient_pressure(depth)
        rho_g = gas_density(p, t_table, M)
        v = 1.3 * G_WET / ((RHO_SEA - rho_g) * GRAVITY)
        # the lift of that volume with its gas weight (B1) is 1.3 G: round-off only
        assert_allclose(bag_buoyancy(v, rho_g * v), 1.3 * G_WET, rtol=1e-13)
        assert_allclose(p / 1e5, p_bar, atol=0.005 + 1e-9)
        assert_allclose(rho_g, rho_air, atol=0.05 + 1e-9)
        assert_allclose(v, v_lift, atol=0.005 + 1e-9)
        assert_allclose(v / V_MAX, n_bags, atol=0.005 + 1e-9)  # 5.925 at 300 m sits on the rounding edge
        assert_allclose(rho_g * v, m_air, atol=0.5)
        assert_allclose(G_WET / ((RHO_SEA - rho_g) * GRAVITY), v_neutral, atol=0.005 + 1e-9)
    # surface row: rho 1.25, neutral volume 7.92 m^3 holding 9.9 kg
    rho0 = gas_density(ambient_pressure(0.0), t_table, M)
    v0 = G_WET / ((RHO_SEA - rho0) * GRAVITY)
    assert_allclose(rho0, 1.25, atol=0.005)
    assert_allclose(v0, 7.92, atol=0.005)
    assert_allclose(rho0 * v0, 9.9, atol=0.05)


def test_bag_buoyancy_includes_gas_weight():
    assert_allclose(bag_buoyancy(1.802, 80.0), (RHO_SEA * 1.802 - 80.0) * GRAVITY, rtol=1e-15)
    assert bag_buoyancy(0.0, 0.0) == 0.0


def test_closed_bag_slack_and_full():
    depth = 350.0
    p_top = ambient_pressure(depth)
    p_bottom = ambient_pressure(depth + V_MAX / AREA)
    m_fill = p_bottom * V_MAX / (R_S * T)
    mass = np.array([0.0, 0.5 * m_fill, m_fill, 1.2 * m_fill])
    v, p = closed_bag_state(mass, depth, AREA, V_MAX, T, M)
    # slack: the open-bag law (G4) - pressure at the pocket bottom; exactly p_w(top) when empty
    v_open = open_bag_volume(mass[:2], depth, AREA, T, M)
    assert_allclose(v[:2], v_open, rtol=1e-13)
    assert p[0] == p_top
    assert_allclose(p[1], ambient_pressure(depth + v_open[1] / AREA), rtol=1e-13)
    # full: V_max, and 20 % more gas is 20 % more pressure than the full-bag pressure
    assert_allclose(v[2:], V_MAX, rtol=1e-13)
    assert_allclose(p[2:], [p_bottom, 1.2 * p_bottom], rtol=1e-12)


def test_relief_valve_area_and_flow():
    dp = np.array([0.0, 10e3, 11e3, 12e3, 20e3])
    assert_allclose(relief_valve_area(dp, 0.01), [0.0, 0.0, 0.005, 0.01, 0.01], rtol=1e-13)
    assert_allclose(relief_valve_area(dp, 0.01, dp_band=0.0), [0, 0, 0.01, 0.01, 0.01], rtol=0)
    p_out = ambient_pressure(300.0)
    mdot = relief_valve_mass_flow(p_out + dp, p_out, 0.01, T, M, 1.4)
    expected = orifice_mass_flow(p_out + dp, p_out, relief_valve_area(dp, 0.01), 0.65, T, M, 1.4)
    assert_allclose(mdot, expected, rtol=1e-15)
    assert mdot[0] == 0.0 and mdot[1] == 0.0 and mdot[4] > mdot[2] > 0.0


def test_polytropic_relations():
    p0, t0 = 3.6e6, 283.0
    assert polytropic_temperature(1e5, p0, t0, 1.0) == t0  # n = 1 is isothermal
    # adiabatic ascent 350 m -> surface: T = 283 (1.013/36.2)^(0.4/1.4) ~ 102 K (hand value, 1 K)
    assert_allclose(polytropic_temperature(1.01325e5, 3.6206625e6, t0, 1.4), 101.9, atol=1.0)
    v = np.array([1.0, 1.5, 2.0])
    p = polytropic_pressure(v, 1.0, p0, 1.3)
    assert_allclose(p * v**1.3, p0, rtol=1e-14)
    # the two are consistent with the ideal gas: p V / T constant along the polytrope
    t = polytropic_temperature(p, p0, t0, 1.3)
    assert_allclose(p * v / t, p0 * 1.0 / t0, rtol=1e-13)
    assert np.isfinite(polytropic_temperature(-5.0, p0, t0, 1.4))


def test_energy_equation_adiabatic_expansion_is_polytrope_gamma():
    gamma = 1.4
    mass, t0, v0 = 50.0, 283.0, 0.4

    def rhs(t, y):
        temp = y[0]
        v = v0 * (1 + 0.5 * t)  # prescribed expansion
        p = mass * R_S * temp / v
        return [
            gas_temperature_rate(
                temp,
                mass,
                p,
                0.5 * v0,
                0.0,
                0.0,
                inflow_temperature=300.0,
                water_temperature=283.0,
                heat_transfer=0.0,
                molar_mass=M,
                gamma=gamma,
            )
        ]

    sol = solve_ivp(rhs, (0.0, 2.0), [t0], rtol=1e-11, atol=1e-11)
    v_end = 2 * v0
    # closed, adiabatic: T V^(gamma-1) = const; ODE solved to 1e-11, so 1e-8 relative
    assert_allclose(sol.y[0, -1], t0 * (v0 / v_end) ** (gamma - 1), rtol=1e-8)
    p_end = mass * R_S * sol.y[0, -1] / v_end
    assert_allclose(sol.y[0, -1], polytropic_temperature(p_end, mass * R_S * t0 / v0, t0, gamma), rtol=1e-8)


def test_energy_equation_terms():
    kw = dict(inflow_temperature=400.0, water_temperature=283.0, molar_mass=M, gamma=1.4)
    cv = R_S / 0.4
    # pure heat exchange: dT/dt = hA (T_w - T)/(m c_v)
    got = gas_temperature_rate(300.0, 10.0, 1e6, 0.0, 0.0, 0.0, heat_transfer=50.0, **kw)
    assert_allclose(got, 50.0 * (283.0 - 300.0) / (10.0 * cv), rtol=1e-14)
    # inflow of hot gas at constant volume: m c_v dT = mdot (c_p T_in - c_v T)
    got = gas_temperature_rate(300.0, 10.0, 1e6, 0.0, 2.0, 0.0, heat_transfer=0.0, **kw)
    assert_allclose(got, 2.0 * (1.4 * cv * 400.0 - cv * 300.0) / (10.0 * cv), rtol=1e-14)
    # outflow (purge) at fixed volume cools: -mdot R_s T/(m c_v)
    got = gas_temperature_rate(300.0, 10.0, 1e6, 0.0, 0.0, 1.0, heat_transfer=0.0, **kw)
    assert_allclose(got, -1.0 * R_S * 300.0 / (10.0 * cv), rtol=1e-14)
    # empty bag: no NaN, frozen
    assert gas_temperature_rate(300.0, 0.0, 1e6, 0.1, 1.0, 0.0, heat_transfer=5.0, **kw) == 0.0


def test_point_of_action_internal_vs_slung():
    x = np.array([-1.5, 1.5])
    z_ref = np.array([-0.75, -0.75])
    h = np.array([1.2, 1.2])
    xa, za = bag_point_of_action(x, z_ref, h, np.array([True, False]))
    assert_allclose(xa, x, rtol=0)
    # internal: centroid h/2 below the compartment top (z down); slung: the attachment itself
    assert_allclose(za, [-0.75 + 0.6, -0.75], rtol=1e-15)
    xb, zb = bag_point_of_action(0.1, -0.75, np.zeros((4, 6)), True)
    assert xb.shape == zb.shape == (4, 6)


@settings(max_examples=300, deadline=None)
@given(
    mass=st.floats(0.0, 1e4),
    depth=st.floats(0.0, 1000.0),
    area=st.floats(0.05, 5.0),
    v_max=st.floats(0.01, 10.0),
)
def test_open_bag_spill_property(mass, depth, area, v_max):
    v, kept, spilled = open_bag_spill(mass, depth, area, v_max, T, M)
    assert np.isfinite(v) and np.isfinite(kept) and np.isfinite(spilled)
    assert 0.0 <= v <= v_max and kept >= 0.0 and spilled >= 0.0
    # mass bookkeeping exact up to one rounding of the subtraction
    assert_allclose(kept + spilled, mass, rtol=1e-15, atol=0)
    # the retained gas satisfies the interface law p(d_top + V/A) V = m R_s T (round-off, 1e-12)
    assert_allclose(open_bag_pressure(v, depth, area) * v, kept * R_S * T, rtol=1e-12, atol=1e-300)


def test_open_bag_volume_rate_matches_finite_difference_and_g7():
    m0, mdot, d0, ddot = 40.0, 0.8, 300.0, -0.45  # filling while rising at 0.45 m/s
    t0, tdot = 283.0, -0.02
    h = 1e-3

    def volume(t):
        return open_bag_volume(m0 + mdot * t, d0 + ddot * t, AREA, t0 + tdot * t, M)

    fd = (volume(h) - volume(-h)) / (2 * h)
    v = volume(0.0)
    got = open_bag_volume_rate(
        v, d0, AREA, mdot, ddot, t0, M, mass=m0, temperature_rate=tdot, volume_max=V_MAX
    )
    # central difference: truncation O(h^2) ~1e-9 relative, cancellation ~1e-13/h: 1e-8
    assert_allclose(got, fd, rtol=1e-8)
    # G7 without the gas-column term differs by the factor 1 + rho g h_gas / p (computed exactly)
    p = open_bag_pressure(v, d0, AREA)
    g7 = mdot / gas_density(p, t0, M) + v * RHO_SEA * GRAVITY * (-ddot) / p + v * tdot / t0
    assert_allclose(got * (1 + RHO_SEA * GRAVITY * v / AREA / p), g7, rtol=1e-12)


def test_open_bag_volume_rate_full_bag():
    # full bag: cannot grow (spills) but shrinks at once under a net purge
    assert open_bag_volume_rate(V_MAX, 300.0, AREA, 1.0, -0.5, T, M, volume_max=V_MAX) == 0.0
    assert open_bag_volume_rate(V_MAX, 300.0, AREA, -1.0, 0.0, T, M, volume_max=V_MAX) < 0.0


def test_spill_rate_keeps_a_full_bag_exactly_full_during_ascent():
    d0, w_up, mdot_in = 350.0, 0.5, 0.3

    def rhs(t, y):
        depth = d0 - w_up * t
        return [mdot_in - open_bag_spill_rate(y[0], mdot_in, depth, -w_up, AREA, V_MAX, T, M)]

    m_start = open_bag_full_mass(d0, AREA, V_MAX, T, M)
    sol = solve_ivp(rhs, (0.0, 200.0), [m_start], rtol=1e-11, atol=1e-10, max_step=1.0)
    # a full bag stays exactly full: m(t) = m_full(d(t)) (linear in t); ODE tolerance 1e-11 -> 1e-8
    assert_allclose(sol.y[0], open_bag_full_mass(d0 - w_up * sol.t, AREA, V_MAX, T, M), rtol=1e-8)
    # spill of a full bag with no inflow is the Boyle expansion rho g V_max w_up / (R_s T)
    spill = open_bag_spill_rate(m_start, 0.0, d0, -w_up, AREA, V_MAX, T, M)
    assert_allclose(spill, RHO_SEA * GRAVITY * V_MAX * w_up / (R_S * T), rtol=1e-14)
    # a partially filled bag, or a full bag purged faster than it expands, does not spill
    assert open_bag_spill_rate(0.5 * m_start, 1.0, d0, -w_up, AREA, V_MAX, T, M) == 0.0
    assert open_bag_spill_rate(m_start, -5.0, d0, -w_up, AREA, V_MAX, T, M) == 0.0


def test_batch_pipeline_runs_by_bags_without_mutating_inputs():
    # (n_runs, n_bags) chain as the physical-mode rhs will use it: G4/G5 -> V1/V2 -> V3 -> B1
    n_runs, n_bags = 4, 6
    mass = np.linspace(1.0, 90.0, n_runs * n_bags).reshape(n_runs, n_bags)
    depth_top = np.linspace(250.0, 350.0, n_runs)[:, None] + np.zeros(n_bags)
    opening = np.full((n_runs, n_bags), 0.5)
    saved = [mass.copy(), depth_top.copy(), opening.copy()]
    v, kept, spilled = open_bag_spill(mass, depth_top, AREA, V_MAX, T, M)
    h = gas_column_height(v, AREA)
    p_gas = open_bag_pressure(v, depth_top, AREA)
    rho_g = gas_density(p_gas, T, M)
    p_up = p_gas - rho_g * GRAVITY * h
    p_dn = ambient_pressure(depth_top)
    mdot = orifice_mass_flow(p_up, p_dn, opening * np.pi / 4 * 0.2**2, 0.65, T, M, 1.4)
    lift = bag_buoyancy(v, kept).sum(axis=-1)
    assert mdot.shape == (n_runs, n_bags) and lift.shape == (n_runs,)
    assert np.all(np.isfinite(mdot)) and np.all(mdot >= 0.0)
    for before, after in zip(saved, [mass, depth_top, opening], strict=True):
        assert np.array_equal(before, after)
    # the first run's row equals the same computation done run by run (no cross-talk), exactly
    v0, _, _ = open_bag_spill(mass[0], depth_top[0], AREA, V_MAX, T, M)
    assert np.array_equal(v0, v[0])
