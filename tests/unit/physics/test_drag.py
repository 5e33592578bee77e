"""Tests for refloat.physics.drag (PHYSICS.md H1 physical mode, H3, H4)."""

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from refloat.constants import GRAVITY, RHO_SEA
from refloat.physics.drag import (
    bag_drag,
    boyle_heave_stiffness,
    critical_damping,
    crossflow_drag,
    heave_added_mass,
    linear_damping,
    pitch_added_inertia,
    surge_added_mass,
    surge_drag,
)
from refloat.physics.gas import ambient_pressure

L, B, H_P = 6.0, 3.0, 1.5
G_WET = 79_493.6
CD = 1.2
K = 0.5 * RHO_SEA * CD * B


def reference_integrals(w, q):
    """H3 strip integrals by Gauss-Legendre on each side of the kink (independent of the closed form).

    On each side of the zero-velocity point the integrand is a polynomial of degree <= 3, which an
    8-point Gauss-Legendre rule integrates exactly.
    """
    nodes, weights = np.polynomial.legendre.leggauss(8)
    edges = [-L / 2, L / 2]
    if q != 0 and abs(w / q) < L / 2:
        edges = [-L / 2, w / q, L / 2]
    i0 = i1 = 0.0
    for a, b in itertools.pairwise(edges):
        x = 0.5 * (b - a) * nodes + 0.5 * (a + b)
        rel = w - x * q
        i0 += 0.5 * (b - a) * np.sum(weights * np.abs(rel) * rel)
        i1 += 0.5 * (b - a) * np.sum(weights * x * np.abs(rel) * rel)
    return -K * i0, K * i1


def test_pure_pitch_closed_form():
    q = np.array([-0.3, -0.01, 0.0, 0.02, 0.5])
    z, m = crossflow_drag(0.0, q, B, L, cd=CD)
    # PHYSICS.md H3: M_d = -1/2 rho C_D B (L^4/32) |q| q; the force vanishes by symmetry; round-off only
    assert_allclose(m, -K * L**4 / 32 * np.abs(q) * q, rtol=1e-13)
    assert_allclose(z, 0.0, atol=1e-9)


def test_pure_heave_closed_form():
    w = np.array([-1.3, -0.45, 0.0, 0.45])
    z, m = crossflow_drag(w, 0.0, B, L, cd=CD)
    assert_allclose(z, -K * L * np.abs(w) * w, rtol=1e-14)
    assert np.all(m == 0.0)


def test_combined_heave_pitch_against_quadrature():
    # both regimes: zero-velocity point outside (|w| > |q| L/2) and inside the hull, both signs
    cases = [(0.5, 0.05), (-0.5, 0.05), (0.5, -0.4), (-0.2, 0.3), (0.05, -0.02), (0.3, 0.1), (1e-6, 0.2)]
    w = np.array([c[0] for c in cases])
    q = np.array([c[1] for c in cases])
    z, m = crossflow_drag(w, q, B, L, cd=CD)
    for k, (wk, qk) in enumerate(cases):
        z_ref, m_ref = reference_integrals(wk, qk)
        # both are exact up to round-off (terms of size ~K q^2 L^4 summed): 1e-11 relative, 1e-9 N absolute
        assert_allclose(z[k], z_ref, rtol=1e-11, atol=1e-9)
        assert_allclose(m[k], m_ref, rtol=1e-11, atol=1e-9)


def test_crossflow_continuous_across_regime_boundary():
    # root exactly at the bow when |w| = |q| L/2; approach from both sides
    q = 0.2
    w_edge = q * L / 2
    z, m = crossflow_drag(w_edge * np.array([1 - 1e-12, 1.0, 1 + 1e-12]), q, B, L)
    # the integrals are C1 in w, so a 1e-12 relative change moves them by ~1e-12 relative: 1e-10
    assert_allclose(z, z[1], rtol=1e-10)
    assert_allclose(m, m[1], rtol=1e-10)


def test_crossflow_batch_shape_and_odd_symmetry():
    rng = np.random.default_rng(3)
    w = rng.normal(0, 0.5, (8, 1))
    q = rng.normal(0, 0.1, (1, 5))
    z, m = crossflow_drag(w, q, B, L)
    assert z.shape == m.shape == (8, 5)
    z2, m2 = crossflow_drag(-w, -q, B, L)
    # drag is odd in the velocity field: exact
    assert_allclose(z2, -z, rtol=1e-14)
    assert_allclose(m2, -m, rtol=1e-14, atol=1e-12)
    assert np.all(np.isfinite(z)) and np.all(np.isfinite(m))


def test_terminal_speed_and_sustaining_lift_section3():
    # H3: 0.3 G excess -> terminal speed 1.3-1.5 m/s with 6 bags of 1 m^2 section
    bag_area = np.full(6, np.pi / 4 * 1.129**2)
    x_b = np.linspace(-2.5, 2.5, 6)

    def total_drag(w):
        z_h, _ = crossflow_drag(w, 0.0, B, L)
        z_b, _ = bag_drag(w, 0.0, x_b, bag_area)
        return z_h + z_b.sum()

    # upward motion is w < 0 in body z (down): the drag then points down (+z)
    coefficient = total_drag(-1.0)
    w_term = np.sqrt(0.3 * G_WET / coefficient)
    assert 1.3 <= w_term <= 1.5
    # 2.8 kN = 3.5 % of G sustains 0.45 m/s (2 significant figures: +-0.05 kN, +-0.05 %)
    assert_allclose(total_drag(-0.45), 2.8e3, atol=50.0)
    assert_allclose(total_drag(-0.45) / G_WET, 0.035, atol=5e-4)


def test_bag_drag_moment_and_batch():
    w = np.array([[0.4], [-0.2]])
    x_b = np.array([-1.5, 0.0, 1.5])
    z, m = bag_drag(w, 0.1, x_b, 1.0, cd=0.85)
    v = w - x_b * 0.1
    assert_allclose(z, -0.5 * RHO_SEA * 0.85 * np.abs(v) * v, rtol=1e-15)
    assert_allclose(m, -x_b * z, rtol=1e-15)
    assert z.shape == (2, 3)


def test_surge_drag():
    u = np.array([-0.2, 0.0, 0.3])
    assert_allclose(surge_drag(u, B, H_P), -0.5 * RHO_SEA * 1.1 * B * H_P * np.abs(u) * u, rtol=1e-15)


def test_added_mass_section12_values():
    # section 13: plate estimate 32.9 t; section 12: m_az ~ 38.4 t with 6 bags; I_ay ~ 7.9e4 kg m^2
    # (the spec quotes 3 / 2 significant figures; tolerances are half a unit of the last digit)
    assert_allclose(heave_added_mass(B, L), 32.9e3, atol=50.0)
    assert_allclose(heave_added_mass(B, L, bag_volume=6 * 1.802), 38.4e3, atol=50.0)
    assert_allclose(pitch_added_inertia(B, L), 7.9e4, atol=0.05e4)
    assert_allclose(surge_added_mass(L, B, H_P), 0.1 * RHO_SEA * L * B * H_P, rtol=1e-15)
    batch = heave_added_mass(B, L, bag_volume=np.array([0.0, 10.8]), ca_plate=np.array([0.6, 0.757]))
    assert batch.shape == (2,)


def test_linear_damping_fraction_of_critical():
    m, k = 5e4, 300.0
    c = critical_damping(m, k, 0.01)
    assert_allclose(c, 0.02 * np.sqrt(m * k), rtol=1e-15)
    # a mass-spring-damper with this c has damping ratio c / (2 sqrt(k m)) = 0.01 exactly
    assert_allclose(c / (2 * np.sqrt(k * m)), 0.01, rtol=1e-15)
    assert_allclose(linear_damping(np.array([0.5, -0.5]), m, k), [-0.5 * c, 0.5 * c], rtol=1e-15)
    assert critical_damping(m, -k) == c  # destabilising gas spring: magnitude used


def test_boyle_heave_stiffness_matches_finite_difference():
    # buoyancy of a fixed gas mass vs depth: B(z) = rho g m R T / p_w(z); stiffness = |dB/dz|
    mrt = 3.6e7  # m R_s T [J]
    z0, dz = 350.0, 1e-3
    buoyancy = RHO_SEA * GRAVITY * mrt / ambient_pressure(np.array([z0 - dz, z0 + dz]))
    fd = (buoyancy[0] - buoyancy[1]) / (2 * dz)
    p0 = ambient_pressure(z0)
    # central difference: O(dz^2) truncation ~1e-12 relative; cancellation ~1e-9 relative: 1e-7
    assert_allclose(boyle_heave_stiffness(mrt / p0, p0), fd, rtol=1e-7)


@settings(max_examples=300, deadline=None)
@given(w=st.floats(-3.0, 3.0), q=st.floats(-1.0, 1.0))
def test_crossflow_property_against_piecewise_gauss_legendre(w, q):
    z, m = crossflow_drag(w, q, B, L, cd=CD)
    z_ref, m_ref = reference_integrals(w, q)
    scale = K * (abs(w) + abs(q) * L / 2) ** 2 * L**2  # size of the largest terms involved
    # both evaluations are exact up to round-off relative to that scale
    assert abs(z - z_ref) <= 1e-12 * scale + 1e-300
    assert abs(m - m_ref) <= 1e-12 * scale + 1e-300
