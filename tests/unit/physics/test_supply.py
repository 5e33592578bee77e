"""Tests for refloat.physics.supply (PHYSICS.md A1-A4)."""

import numpy as np
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from refloat.constants import MOLAR_MASS_N2
from refloat.physics.gas import ambient_pressure, specific_gas_constant
from refloat.physics.supply import (
    generator_mass_flow,
    generator_mass_released,
    injector_mass_flow,
    limit_total_flow,
    reservoir_adiabatic_state,
    reservoir_pressure,
    supply_mass_rate,
)
from refloat.physics.valves import critical_pressure_ratio

T = 283.0
M = MOLAR_MASS_N2
R_S = specific_gas_constant(M)
GAMMA = 1.4


def test_isothermal_reservoir_pressure():
    m = np.array([0.0, 100.0, 700.0, -3.0])
    p = reservoir_pressure(m, 1.5, T, M)
    # ideal gas written out; round-off only
    assert_allclose(p, np.maximum(m, 0) * R_S * T / 1.5, rtol=1e-15)
    # 700 kg N2 in 1.5 m^3 at 283 K is ~392 bar (hand value, 1 bar)
    assert_allclose(p[2], 392e5, atol=1e5)


def test_adiabatic_reservoir_state_is_isentropic_and_ideal():
    m0, v_s = 700.0, 1.5
    p0 = reservoir_pressure(m0, v_s, T, M)
    m = np.array([700.0, 350.0, 70.0, 0.0, -1.0])
    p, t = reservoir_adiabatic_state(m, m0, p0, T, GAMMA)
    rho = np.maximum(m, 0) / v_s
    # p / rho^gamma constant along the isentrope (skip the empty states), round-off only
    assert_allclose(p[:3] / rho[:3] ** GAMMA, p0 / (m0 / v_s) ** GAMMA, rtol=1e-13)
    # and the ideal-gas law still holds with the adiabatic temperature
    assert_allclose(p * v_s, np.maximum(m, 0) * R_S * t, rtol=1e-13, atol=1e-9)
    assert p[3] == 0.0 and p[4] == 0.0 and np.all(np.isfinite(t))
    # adiabatic blow-down falls faster than isothermal
    assert p[1] < reservoir_pressure(350.0, v_s, T, M)


def test_choked_isothermal_blowdown_is_exponential():
    # a bottle discharging choked into a bag: mdot = m / tau with
    # tau = V_s / (cd A Gamma sqrt(gamma R_s T)), Gamma = (2/(gamma+1))^((gamma+1)/(2(gamma-1)))
    v_s, area, cd, m0 = 0.5, 2e-4, 0.8, 100.0
    p_bag = ambient_pressure(350.0)
    big_gamma = (2 / (GAMMA + 1)) ** ((GAMMA + 1) / (2 * (GAMMA - 1)))
    tau = v_s / (cd * area * big_gamma * np.sqrt(GAMMA * R_S * T))

    def rhs(t, y):
        p_s = reservoir_pressure(y[0], v_s, T, M)
        return [-injector_mass_flow(p_s, p_bag, 1.0, area, cd, T, M, GAMMA, y[0])]

    t_end = 0.5 * tau  # p_s stays above p_bag / r_cr on this interval (checked below)
    sol = solve_ivp(rhs, (0, t_end), [m0], rtol=1e-11, atol=1e-11)
    assert reservoir_pressure(sol.y[0, -1], v_s, T, M) * critical_pressure_ratio(GAMMA) > p_bag
    # ODE tolerance 1e-11 -> 1e-8 relative on the exact exponential
    assert_allclose(sol.y[0, -1], m0 * np.exp(-t_end / tau), rtol=1e-8)


def test_injector_finite_budget_and_check_valve():
    p_bag = ambient_pressure(300.0)
    # pressure is given but the reservoir mass says empty -> no flow
    assert injector_mass_flow(2e7, p_bag, 1.0, 1e-3, 0.8, T, M, GAMMA, 0.0) == 0.0
    assert injector_mass_flow(2e7, p_bag, 1.0, 1e-3, 0.8, T, M, GAMMA, -0.1) == 0.0
    # supply below bag pressure -> check valve, no back flow
    assert injector_mass_flow(0.9 * p_bag, p_bag, 1.0, 1e-3, 0.8, T, M, GAMMA, 10.0) == 0.0
    # opening is saturated to [0, 1]
    full = injector_mass_flow(2e7, p_bag, 1.0, 1e-3, 0.8, T, M, GAMMA, 10.0)
    assert injector_mass_flow(2e7, p_bag, 3.0, 1e-3, 0.8, T, M, GAMMA, 10.0) == full
    assert injector_mass_flow(2e7, p_bag, -1.0, 1e-3, 0.8, T, M, GAMMA, 10.0) == 0.0


def test_batched_blowdown_conserves_mass_and_never_goes_negative():
    # 4 runs x 6 bags fed from one reservoir each; forward Euler with the mass-budget cutoff
    n_runs, n_bags, dt = 4, 6, 0.05
    m_s = np.array([10.0, 20.0, 50.0, 100.0])
    m_bags = np.zeros((n_runs, n_bags))
    p_bag = ambient_pressure(np.linspace(250, 350, n_runs))[:, None] * np.ones(n_bags)
    total0 = m_s + m_bags.sum(axis=1)
    for _ in range(400):
        p_s = reservoir_pressure(m_s, 0.2, T, M)[:, None]
        mdot = injector_mass_flow(p_s, p_bag, 1.0, 5e-5, 0.8, T, M, GAMMA, m_s[:, None])
        total, scale = limit_total_flow(mdot.sum(axis=1), 8.0)
        mdot = mdot * scale[:, None]
        assert np.all(mdot.sum(axis=1) <= 8.0 * (1 + 1e-12))
        assert_allclose(mdot.sum(axis=1), total, rtol=1e-12)
        m_s = m_s + dt * supply_mass_rate(mdot.sum(axis=1))
        m_bags = m_bags + dt * mdot
        assert np.all(m_s >= 0.0)
    # bookkeeping is exact up to round-off of the sums (1e-12 relative)
    assert_allclose(m_s + m_bags.sum(axis=1), total0, rtol=1e-12)
    # every reservoir has blown down to the bag pressure (flow stopped by the check valve), so the gas
    # left is p_bag V_s/(R_s T); near equilibrium mdot ~ sqrt(dp) so Euler overshoots by at most the
    # last step's flow (observed ~1e-4 relative): 1e-3
    assert_allclose(m_s, p_bag[:, 0] * 0.2 / (R_S * T), rtol=1e-3)


def test_regulated_supply_stops_when_budget_is_spent():
    # a regulator holds the injector inlet at 100 bar until the gas is gone: the flow is then cut by
    # the mass budget, not by the pressure; dt chosen so the budget is not an exact multiple of a step
    p_bag = ambient_pressure(350.0)
    m_s, delivered, dt = 3.0, 0.0, 0.01
    mdot0 = injector_mass_flow(1e7, p_bag, 1.0, 1e-4, 0.8, T, M, GAMMA, 1.0)
    for _ in range(2000):
        mdot = injector_mass_flow(1e7, p_bag, 1.0, 1e-4, 0.8, T, M, GAMMA, m_s)
        m_s -= dt * mdot
        delivered += dt * mdot
    # the explicit step that crosses zero overshoots by less than one step of flow; after that no flow
    assert -mdot0 * dt < m_s <= 0.0
    assert mdot == 0.0
    assert_allclose(delivered, 3.0, atol=mdot0 * dt)


def test_limit_total_flow_proportional():
    # demands 6, 1 and 0 kg/s against limits 3, 8 and 1: halved, untouched, nothing to scale
    flows = np.array([[1.0, 2.0, 3.0], [0.5, 0.5, 0.0], [0.0, 0.0, 0.0]])
    total, scale = limit_total_flow(flows.sum(axis=1), np.array([3.0, 8.0, 1.0]))
    assert_allclose(total, [3.0, 1.0, 0.0], rtol=1e-15)
    assert_allclose(flows * scale[:, None], [[0.5, 1.0, 1.5], [0.5, 0.5, 0.0], [0.0, 0.0, 0.0]], rtol=1e-15)
    total, scale = limit_total_flow(flows.sum(axis=1), np.inf)
    assert_allclose(flows * scale[:, None], flows, rtol=0)
    # the budget taper multiplies the limited total: 6 kg/s demand, 3 kg/s limit, a quarter left -> 0.75
    total, scale = limit_total_flow(6.0, 3.0, 0.25)
    assert total == 0.75 and scale == 0.125


def test_supply_functions_give_the_same_numbers_compiled():
    # the plant calls them compiled on one run's numbers: same answers as the numpy forms, numbers out
    from numba import njit

    @njit
    def both(demand, limit, available, charges):
        total, scale = limit_total_flow(demand, limit, available)
        return total, scale, supply_mass_rate(total, charges)

    for demand, limit, available, charges in ((6.0, 3.0, 0.5, 0.0), (1.0, 8.0, 1.0, 2.5), (0.0, 8.0, 1.0, 0.0)):
        got = both(demand, limit, available, charges)
        total, scale = limit_total_flow(np.array(demand), np.array(limit), available)
        assert all(isinstance(v, float) for v in got)
        assert got == (float(total), float(scale), float(supply_mass_rate(total, charges)))
    # A1 with A3: 2.5 kg/s of charges into the reservoir, 1 kg/s out to the bags
    assert both(1.0, 8.0, 1.0, 2.5)[2] == 1.5


def test_generator_charges_fixed_burn():
    # 3 runs x 4 charges; charges fired at different times, one never
    t_fire = np.array([[0.0, 10.0, 20.0, np.inf]] * 3) + np.array([[0.0], [5.0], [100.0]])
    t_burn = 15.0
    m_c = np.array([160.0, 160.0, 160.0, 160.0])
    t = np.array([[12.0], [12.0], [12.0]])
    rate = generator_mass_flow(t, t_fire, t_burn, m_c)
    assert rate.shape == (3, 4)
    # run 0: charges 0 and 1 burning; run 1: only charge 0 (fired at 5 s); run 2: none yet
    expected = np.array([[1, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 0]]) * 160.0 / 15.0
    assert_allclose(rate, expected, rtol=1e-15)
    # boundaries: on at t_fire, off at t_fire + t_burn
    assert generator_mass_flow(0.0, 0.0, 15.0, 1.0) > 0 and generator_mass_flow(15.0, 0.0, 15.0, 1.0) == 0.0


def test_generator_rate_integrates_to_released_mass():
    t_fire = np.array([2.0, 7.5, np.inf])
    m_c = np.array([160.0, 80.0, 50.0])
    dt = 1e-3
    t = np.arange(0.0, 40.0, dt)
    # left-rectangle sum of the piecewise-constant rate; start/stop fall on the grid to within dt,
    # so the sum matches the exact integral to one step of flow (m_c/t_burn * dt ~ 0.011 kg)
    rates = generator_mass_flow(t[:, None], t_fire, 15.0, m_c)
    integral = rates.sum(axis=0) * dt
    exact = generator_mass_released(40.0, t_fire, 15.0, m_c)
    assert_allclose(exact, [160.0, 80.0, 0.0], rtol=1e-15)
    assert np.all(np.abs(integral - exact) <= m_c / 15.0 * dt * 1.01)
    # mid-burn value
    assert_allclose(generator_mass_released(9.5, 2.0, 15.0, 160.0), 80.0, rtol=1e-15)
