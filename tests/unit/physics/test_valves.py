"""Tests for refloat.physics.valves (PHYSICS.md V1-V8)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from refloat.constants import GRAVITY, MOLAR_MASS_AIR, P_ATM, RHO_SEA
from refloat.physics.gas import ambient_pressure, gas_density, specific_gas_constant
from refloat.physics.valves import (
    closed_bag_valve_pressures,
    critical_pressure_ratio,
    farrell_velocity_estimate,
    open_bag_overpressure,
    open_bag_valve_pressures,
    orifice_mass_flow,
    solenoid_opening,
    valve_opening_rate,
)

T = 283.0
M = MOLAR_MASS_AIR
GAMMA = 1.4
R_S = specific_gas_constant(M)


def subsonic_closed_form(p_up, p_dn, area, cd):
    """V3 written out literally (fine for ratios not close to 1)."""
    r = p_dn / p_up
    return (
        cd
        * area
        * p_up
        * np.sqrt(2 * GAMMA / ((GAMMA - 1) * R_S * T))
        * np.sqrt(r ** (2 / GAMMA) - r ** ((GAMMA + 1) / GAMMA))
    )


def choked_closed_form(p_up, area, cd):
    """V4 written out literally."""
    return cd * area * p_up * np.sqrt(GAMMA / (R_S * T)) * (2 / (GAMMA + 1)) ** ((GAMMA + 1) / (2 * (GAMMA - 1)))


def test_critical_ratio_value():
    # 0.528 is the textbook value for gamma = 1.4 quoted in V4; 5e-4 covers its 3-digit rounding
    assert_allclose(critical_pressure_ratio(1.4), 0.528, atol=5e-4)


def test_subsonic_matches_closed_form():
    p_up = np.array([2e5, 3.6e6, 3.6e6, 1e6])
    p_dn = np.array([1.5e5, 3.5e6, 2.5e6, 0.6e6])  # ratios 0.75, 0.97, 0.69, 0.6: all subsonic
    got = orifice_mass_flow(p_up, p_dn, 0.02, 0.65, T, M, GAMMA)
    # same formula, different evaluation (log1p/expm1): agreement to round-off, 1e-12 relative
    assert_allclose(got, subsonic_closed_form(p_up, p_dn, 0.02, 0.65), rtol=1e-12)


def test_choked_matches_closed_form():
    p_up = np.array([2e5, 3.6e6, 7e6, 2e7])
    p_dn = np.array([1e5, 1e6, 3.6e6, 0.0])  # ratios 0.5, 0.28, 0.51, 0: all choked
    got = orifice_mass_flow(p_up, p_dn, 1e-3, 0.8, T, M, GAMMA)
    # choked branch is the subsonic formula at r_cr, mathematically identical to V4: round-off only
    assert_allclose(got, choked_closed_form(p_up, 1e-3, 0.8), rtol=1e-12)


def test_continuity_at_critical_ratio():
    r_cr = critical_pressure_ratio(GAMMA)
    p_up = 3e6
    eps = 1e-7
    below = orifice_mass_flow(p_up, p_up * r_cr * (1 - eps), 0.01, 0.65, T, M, GAMMA)
    above = orifice_mass_flow(p_up, p_up * r_cr * (1 + eps), 0.01, 0.65, T, M, GAMMA)
    at = choked_closed_form(p_up, 0.01, 0.65)
    # the flow function has zero slope at r_cr, so a 1e-7 step in r changes it by O(1e-14): 1e-12
    assert_allclose(below, at, rtol=1e-12)
    assert_allclose(above, at, rtol=1e-12)


def test_small_dp_limit_and_its_first_correction():
    p_up = 3.6e6
    rho_g = gas_density(p_up, T, M)
    for x in (1e-12, 1e-9, 1e-6, 1e-3):
        p_dn = p_up - x * p_up
        dp = p_up - p_dn  # the pressure drop actually represented in floating point
        x = dp / p_up
        got = orifice_mass_flow(p_up, p_dn, 0.03, 0.65, T, M, GAMMA)
        limit = 0.65 * 0.03 * np.sqrt(2 * rho_g * dp)
        # expanding V3 in x = dp/p_up: mdot = limit * (1 - 3x/(4 gamma) + O(x^2));
        # remaining O(x^2) term (~1e-6 at x = 1e-3) and round-off (1e-10 at x = 1e-12) bound the tolerance
        assert_allclose(got / limit, 1 - 3 * x / (4 * GAMMA), rtol=max(2 * x * x, 1e-10))


def test_check_valve_and_degenerate_inputs_give_zero():
    p_up = np.array([1e5, 1e5, 0.0, 0.0, 2e5])
    p_dn = np.array([1e5, 2e5, 0.0, 1e5, 2e5])
    got = orifice_mass_flow(p_up, p_dn, 0.01, 0.65, T, M, GAMMA)
    assert np.all(got == 0.0)


def test_flow_monotone_in_downstream_pressure():
    p_up = 1e6
    p_dn = np.linspace(0, 1.2e6, 2001)
    got = orifice_mass_flow(p_up, p_dn, 0.01, 0.65, T, M, GAMMA)
    assert np.all(np.isfinite(got))
    assert np.all(np.diff(got) <= 1e-12 * got.max())
    assert got[-1] == 0.0


def test_orifice_broadcasts_over_runs_and_bags():
    p_up = np.full((5, 6), 3.0e6)
    p_dn = np.linspace(1.0e6, 3.1e6, 6)
    area = np.linspace(0.0, 0.03, 5)[:, None]
    got = orifice_mass_flow(p_up, p_dn, area, 0.65, T, M, GAMMA)
    assert got.shape == (5, 6)
    # one element recomputed alone must equal the batched value exactly
    assert got[3, 2] == orifice_mass_flow(3.0e6, p_dn[2], area[3, 0], 0.65, T, M, GAMMA)


def test_section6_overpressure_regression():
    h = 1.8
    for depth, expected in ((350.0, 17.3e3), (10.0, 18.1e3)):
        p_gas = ambient_pressure(depth + h)
        rho_g = gas_density(p_gas, T, M)
        # PHYSICS.md quotes 3 significant figures: +-0.05 kPa
        assert_allclose(open_bag_overpressure(h, rho_g), expected, atol=50.0)
        p_up, p_dn = open_bag_valve_pressures(p_gas, rho_g, h, depth)
        # V1 and V2 are the same statement: identical up to round-off of numbers ~1e6 Pa
        assert_allclose(p_up - p_dn, open_bag_overpressure(h, rho_g), atol=1e-8 * p_gas)


def test_section6_pressure_ratio_never_choked():
    h = 1.8
    depth = np.linspace(10.0, 350.0, 341)
    p_gas = ambient_pressure(depth + h)
    p_up, p_dn = open_bag_valve_pressures(p_gas, gas_density(p_gas, T, M), h, depth)
    r = p_dn / p_up
    # section 6: r >= 0.91 for a full bag from the 10 m target down to 350 m
    assert r.min() >= 0.91
    # even at the surface a full bag stays far from choking (r ~ 0.85 > 0.528)
    p_gas0 = ambient_pressure(h)
    p_up0, p_dn0 = open_bag_valve_pressures(p_gas0, gas_density(p_gas0, T, M), h, 0.0)
    assert p_dn0 / p_up0 > critical_pressure_ratio(GAMMA) + 0.3


def test_section6_flux_per_unit_cd_area():
    # V6 quotes ~1240 kg/(m^2 s) at 350 m and ~300 at 10 m for a full bag; these are per unit
    # C_d*A (cd = 1). Quoted to 2-3 figures: 1 % tolerance
    h = 1.8
    for depth, flux in ((350.0, 1240.0), (10.0, 300.0)):
        p_gas = ambient_pressure(depth + h)
        p_up, p_dn = open_bag_valve_pressures(p_gas, gas_density(p_gas, T, M), h, depth)
        assert_allclose(orifice_mass_flow(p_up, p_dn, 1.0, 1.0, T, M, GAMMA), flux, rtol=0.01)


def test_closed_bag_valve_pressures():
    p_up, p_dn = closed_bag_valve_pressures(3.7e6, 350.0)
    assert p_up == 3.7e6
    assert_allclose(p_dn, P_ATM + RHO_SEA * GRAVITY * 350.0, rtol=1e-15)


def test_valve_lag_rate():
    a = np.array([0.0, 0.5, 1.0, 0.2])
    cmd = np.array([1.0, 0.25, 2.0, -1.0])  # commands outside [0, 1] are saturated
    got = valve_opening_rate(a, cmd, 0.25)
    assert_allclose(got, [4.0, -1.0, 0.0, -0.8], rtol=1e-15)


def test_valve_rate_limit_gives_exact_ramp_and_stays_in_range():
    dt, tau, max_rate = 1e-3, 1e-2, 0.5
    a = np.zeros(3)
    cmd = np.array([1.0, 1.0, 0.3])
    for _ in range(3000):
        a = a + dt * valve_opening_rate(a, cmd, tau, max_rate)
        if _ == 999:
            # constant rate 0.5/s for the first second (lag term 50/s > limit): Euler is exact
            assert_allclose(a[:2], 0.5, rtol=1e-12)
        assert np.all((a >= 0.0) & (a <= 1.0 + 1e-12))
    # after 3 s the lag has converged to the commands (time constant 10 ms)
    assert_allclose(a, cmd, atol=1e-9)


def test_valve_rate_at_stops_and_bad_tau():
    assert valve_opening_rate(1.0, 1.0, 0.2) == 0.0
    assert valve_opening_rate(1.05, 1.0, 0.2) < 0.0  # pulled back into range
    assert valve_opening_rate(0.0, 0.0, 0.2, 1.0) == 0.0
    with pytest.raises(ValueError, match="tau must be positive"):
        valve_opening_rate(0.0, 1.0, 0.0)


def test_solenoid_pwm_duty_average():
    t = np.arange(0.0, 10.0, 1e-3)
    opening = solenoid_opening(t, 0.3, 0.5)
    # 20 whole periods sampled on a grid of 1 ms: the mean equals the duty up to one sample per period
    assert_allclose(opening.mean(), 0.3, atol=20 / t.size)
    assert set(np.unique(opening)) <= {0.0, 1.0}


def test_farrell_velocity_estimate_exact_for_constant_ascent():
    dt = 0.5
    w_up = 0.37
    depth = 300.0 - w_up * dt * np.arange(4)
    p = ambient_pressure(depth)
    v = farrell_velocity_estimate(p[:-1], p[1:], dt)
    # pressure is linear in depth, so differencing recovers w_up to round-off of ~3e6 Pa values
    assert_allclose(v, w_up, rtol=1e-9)


@settings(max_examples=300, deadline=None)
@given(
    p_up=st.floats(0.0, 5e7),
    p_dn=st.floats(0.0, 5e7),
    area=st.floats(0.0, 1.0),
    temperature=st.floats(200.0, 700.0),
    gamma=st.floats(1.05, 1.67),
)
def test_orifice_property_finite_bounded_by_choked_flow(p_up, p_dn, area, temperature, gamma):
    got = orifice_mass_flow(p_up, p_dn, area, 0.65, temperature, M, gamma)
    assert np.isfinite(got) and got >= 0.0
    if p_dn >= p_up:
        assert got == 0.0
    r_s = specific_gas_constant(M)
    big_gamma = (2 / (gamma + 1)) ** ((gamma + 1) / (2 * (gamma - 1)))
    choked = 0.65 * area * p_up * np.sqrt(gamma / (r_s * temperature)) * big_gamma
    # the choked flow is the maximum over all back pressures (round-off margin 1e-12)
    assert got <= choked * (1 + 1e-12) + 1e-300  # absolute slack: subnormal areas round differently
