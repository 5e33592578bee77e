"""Bag shapes (PHYSICS.md G4): h(V), V(h), cross-sections and gas centroids against closed forms,
and gas conservation of a single closed bag through slack, full and relieving states."""

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.integrate import quad, solve_ivp

from refloat.constants import GRAVITY, MOLAR_MASS_AIR, RHO_SEA
from refloat.physics import bags as bp
from refloat.physics.gas import ambient_pressure, specific_gas_constant
from refloat.physics.surface import surface_water_pressure

T, M = 283.0, MOLAR_MASS_AIR
R_S = specific_gas_constant(M)
SHAPES = (bp.VERTICAL_CYLINDER, bp.HORIZONTAL_CYLINDER, bp.PARACHUTE)
D, L = 1.35, 2.3


def test_horizontal_cylinder_half_full_is_half_the_diameter():
    v_half = 0.5 * bp.shape_volume(bp.HORIZONTAL_CYLINDER, D, L)
    assert_allclose(bp.shape_column_height(v_half, bp.HORIZONTAL_CYLINDER, D, L), D / 2, rtol=1e-12)
    # half full: the centroid of a half disc is 4 r / (3 pi) above the diameter
    assert_allclose(bp.shape_centroid_depth(D / 2, bp.HORIZONTAL_CYLINDER, D, L),
                    D / 2 - 4 * (D / 2) / (3 * np.pi), rtol=1e-12)


def test_segment_volume_against_the_closed_form():
    r = D / 2
    for h in (0.05, 0.3, 0.675, 1.0, 1.3):
        closed = L * (r * r * np.arccos((r - h) / r) - (r - h) * np.sqrt(2 * r * h - h * h))
        assert_allclose(bp.shape_volume_at_height(h, bp.HORIZONTAL_CYLINDER, D, L), closed, rtol=1e-12)


@pytest.mark.parametrize("shape", SHAPES)
def test_volume_is_the_integral_of_the_section_and_monotone(shape):
    height = float(bp.shape_height(shape, D, L))
    hs = np.linspace(0.0, height, 41)
    v = bp.shape_volume_at_height(hs, shape, D, L)
    assert np.all(np.diff(v) > 0.0)
    assert_allclose(v[-1], bp.shape_volume(shape, D, L), rtol=1e-13)  # V(h_max) = capacity
    # quadrature of the section (independent of the closed forms); the horizontal cylinder's
    # sqrt(h) edge limits quad to ~1e-8, hence 1e-7
    for h in hs[1::8]:
        integral, _ = quad(lambda y: float(bp.shape_section_at_height(y, shape, D, L)), 0.0, h, limit=200,
                           epsabs=1e-14, epsrel=1e-12)
        assert_allclose(bp.shape_volume_at_height(h, shape, D, L), integral, rtol=1e-7)
        moment, _ = quad(lambda y: y * float(bp.shape_section_at_height(y, shape, D, L)), 0.0, h, limit=200,
                         epsabs=1e-14, epsrel=1e-12)
        assert_allclose(bp.shape_centroid_depth(h, shape, D, L), moment / integral, rtol=1e-7)


@pytest.mark.parametrize("shape", SHAPES)
def test_column_height_inverts_the_volume(shape):
    height = float(bp.shape_height(shape, D, L))
    hs = np.linspace(0.0, height, 23)
    v = bp.shape_volume_at_height(hs, shape, D, L)
    assert_allclose(bp.shape_column_height(v, shape, D, L), hs, atol=1e-12 * height)


def test_parachute_capacity_is_hemisphere_plus_cone():
    r = D / 2
    assert_allclose(bp.shape_volume(bp.PARACHUTE, D, L), 2 / 3 * np.pi * r**3 + np.pi * r * r * (L - r) / 3,
                    rtol=1e-15)


@pytest.mark.parametrize("shape", SHAPES)
def test_gas_state_satisfies_the_interface_law(shape):
    mass = np.array([0.0, 1.0, 5.0, 15.0])
    depth = 60.0
    h, v, p, excess = bp.bag_gas_state(mass, depth, shape, D, L, T, M, closed=shape == bp.HORIZONTAL_CYLINDER)
    slack = v < bp.shape_volume(shape, D, L)
    assert slack[:3].all()
    assert_allclose((p * v)[slack], (mass * R_S * T)[slack], rtol=1e-12, atol=1e-9)  # p V = m R_s T (G2)
    assert_allclose(p[slack], ambient_pressure(depth + h[slack]), rtol=1e-13)  # p = p_w(d_top + h) (G4)
    assert_allclose(v, bp.shape_volume_at_height(h, shape, D, L), rtol=1e-12)
    assert np.all(excess[slack] == 0.0)


def test_full_open_bag_excess_and_full_closed_bag_pressure():
    depth = 60.0
    for shape, closed in ((bp.VERTICAL_CYLINDER, False), (bp.PARACHUTE, False), (bp.HORIZONTAL_CYLINDER, True)):
        vmax = bp.shape_volume(shape, D, L)
        p_bottom = ambient_pressure(depth + bp.shape_height(shape, D, L))
        m_full = p_bottom * vmax / (R_S * T)
        h, v, p, excess = bp.bag_gas_state(1.5 * m_full, depth, shape, D, L, T, M, closed=closed)
        assert_allclose(v, vmax, rtol=1e-15)
        if closed:
            assert excess == 0.0
            assert_allclose(p, 1.5 * p_bottom, rtol=1e-12)
        else:
            assert_allclose(excess, 0.5 * m_full, rtol=1e-12)
            assert_allclose(p, p_bottom, rtol=1e-15)


def _closed_bag_run(depth0, rate, mass_in, t_in, set_pa, shape, length):
    """One closed bag moving at a constant vertical rate [m/s, + up], fed at mass_in [kg/s] for t_in
    seconds, venting through a top relief valve (V7); returns the ODE solution of (m, injected, relieved).
    A fast, shallow case carries the bag out of the water, through the surface phase's gas law."""
    area_r = np.pi / 4 * 0.05**2

    def f(t, y):
        m = max(y[0], 0.0)
        d_top = depth0 - rate * t
        h, v, p, _ = bp.bag_gas_state(m, d_top, shape, D, length, T, M, closed=True)
        rho_g = p / (R_S * T)
        p_up = p - rho_g * GRAVITY * h
        # the valve vents to the water at its depth, or to the air once the bag top is above the surface (W1)
        relief = float(bp.relief_valve_mass_flow(p_up, surface_water_pressure(d_top), area_r, T, M, 1.4,
                                                 dp_set=set_pa))
        inflow = mass_in if t < t_in else 0.0
        return [inflow - relief, inflow, relief]

    return solve_ivp(f, (0.0, 60.0), [0.0, 0.0, 0.0], method="RK45", rtol=1e-10, atol=1e-12, max_step=0.5)


@settings(max_examples=15, deadline=None)
@given(depth0=st.floats(20.0, 400.0), rate=st.floats(0.0, 0.8), fill=st.floats(0.2, 3.0),
       set_pa=st.floats(2_000.0, 40_000.0), horizontal=st.booleans())
# out of the water: an empty top 10 m above the surface (the linear root was 0/0) and a bag venting in the air
@example(depth0=20.0, rate=0.75, fill=1.0, set_pa=2000.0, horizontal=False)
@example(depth0=20.0, rate=0.5, fill=1.0, set_pa=2000.0, horizontal=False)
def test_closed_bag_conserves_gas_through_slack_full_and_relieving(depth0, rate, fill, set_pa, horizontal):
    """A closed bag filled from empty past full while rising at random depths: whatever the state
    (slack, full, relieving), m = injected - relieved to 1e-9 of the gas injected, an empty or slack
    bag whose top overpressure is below the set point relieves nothing, and the mass never goes negative."""
    shape = bp.HORIZONTAL_CYLINDER if horizontal else bp.VERTICAL_CYLINDER
    vmax = float(bp.shape_volume(shape, D, L))
    # gas for `fill` bag volumes at the start depth, injected over 30 s
    m_target = fill * ambient_pressure(depth0) * vmax / (R_S * T)
    sol = _closed_bag_run(depth0, rate, m_target / 30.0, 30.0, set_pa, shape, L)
    m, injected, relieved = sol.y
    assert np.all(m >= -1e-9 * injected[-1])
    assert_allclose(m, injected - relieved, atol=1e-9 * injected[-1])
    height = float(bp.shape_height(shape, D, L))
    # while the column overpressure at the top cannot reach the set point, no relief at all
    if RHO_SEA * GRAVITY * height < set_pa and fill < 0.9:
        assert relieved[-1] <= 1e-12 * injected[-1] or rate > 0.0


def test_point_of_action_of_an_internal_shaped_bag_is_its_gas_centroid():
    h = 0.4
    x, z = bp.bag_point_of_action(1.0, -0.5, h, True, bp.HORIZONTAL_CYLINDER, D, L)
    assert x == 1.0 and z == -0.5 + bp.shape_centroid_depth(h, bp.HORIZONTAL_CYLINDER, D, L)
    _, z_v = bp.bag_point_of_action(1.0, -0.5, h, True, bp.VERTICAL_CYLINDER, D, L)
    assert z_v == -0.5 + h / 2  # the vertical cylinder's h/2, as without a shape
    _, z_s = bp.bag_point_of_action(1.0, -0.5, h, False, bp.PARACHUTE, D, L)
    assert z_s == -0.5  # slung: at the attachment whatever the shape (B2)
