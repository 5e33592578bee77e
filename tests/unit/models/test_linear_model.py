"""The linear design model of [V18] eq. (19)-(27) and the SMC design (eq. 28-29)."""

import numpy as np
import pytest
from scipy.signal import place_poles

from refloat.control.smc import SlidingModeController, ackermann, default_poles, sliding_vector
from refloat.models import paper
from refloat.scenario import load_scenario


@pytest.fixture
def plant():
    return paper.params_from_scenario(load_scenario("velayudhan2018-250m"))


def test_dimensional_derivatives_by_hand(plant):
    d = plant.derivatives
    # 1/2 rho l^n [U] X' with rho = 1025, l = 6, U = 1, worked by hand:
    # 512.5*216*-0.0157, 512.5*1296*-0.00041, 512.5*1296*-0.00053, 512.5*7776*-0.00079,
    # 512.5*36*-0.043938, 512.5*216*-0.017455, 512.5*216*-0.011175, 512.5*1296*-0.01131
    expected = [-1738.0, -272.3, -352.0, -3148.3, -810.7, -1932.3, -1237.1, -7512.1]
    got = [d.z_wdot, d.z_qdot, d.m_wdot, d.m_qdot, d.z_w, d.z_q, d.m_w, d.m_q]
    np.testing.assert_allclose(got, expected, rtol=2e-4)  # hand values rounded to 0.1


def test_linear_model_against_hand_computation(plant):
    a, b, m0, a0, b0 = paper.linear_model(plant)
    # Hand computation with the derivatives above (x_G = 0): the q/w rows of M0 are
    #   [-Z_qdot, m - Z_wdot] = [272.32, 11058.03],  [I - M_qdot, -M_wdot] = [4629.62, 352.02]
    # det = 272.32*352.02 - 11058.03*4629.62 = -5.10986e7.
    # Pitch stiffness -1.3 (z_B B - z_G W) with bags carrying G = 79 493.6 N at 0.75 m
    # above the CG: -1.3*0.75*79493.6 = -77 506.3 N m/rad.
    # dq/dtheta = (-11058.03 * -77506.3) / det = -16.773 1/s^2
    # dw/dtheta = ( 272.32 * -77506.3) / -det... = 0.41307 m/s^2/rad
    # dw/dw     = (-4629.62 * -810.66 + 272.32 * -1237.07) / det = -0.066853 1/s
    # B: rho - rho_g = 1025 - 32.18 at 250 m (26.15 bar, 283 K air), (rho - rho_g) g = 9739.8
    # b_q = (352.02*9739.8 - 11058.03*(-9739.8*0.1)) / det = -0.27786,  b_w = 0.88760
    assert a[0, 1] == pytest.approx(-16.773, rel=1e-4)
    assert a[2, 1] == pytest.approx(0.41307, rel=1e-4)
    assert a[2, 2] == pytest.approx(-0.066853, rel=1e-4)
    assert b[0, 0] == pytest.approx(-0.27786, rel=2e-4)
    assert b[2, 0] == pytest.approx(0.88760, rel=2e-4)
    # kinematic rows: theta_dot = q, z_dot = w; z is a pure integrator
    np.testing.assert_array_equal(a[1], [1, 0, 0, 0])
    np.testing.assert_array_equal(a[3], [0, 0, 1, 0])
    assert np.all(a[:, 3] == 0)
    np.testing.assert_allclose(m0 @ a, a0, atol=1e-9)
    np.testing.assert_allclose(m0 @ b, b0, atol=1e-9)


def test_linear_model_is_the_linearisation_of_the_nonlinear_plant(plant):
    """Finite-difference Jacobian of rhs at neutral trim-free hover equals A (stiffness factor 1)."""
    from dataclasses import replace

    p = replace(plant, k_p=0.0, lift_x=0.0)  # no trim, and eq. (19) without the 1.3 factor
    a, b, *_ = paper.linear_model(p)
    depth = p.water_depth - 50.0
    x = paper.initial_state(p, 1)[0]
    x[paper.ATTACHED] = 0.0
    x[paper.DEPTH] = depth
    x[paper.VOLUME] = paper.neutral_volume(depth, p)
    u = np.zeros(2)
    rec = paper.records([p])[0]

    def f(xs):  # design state [q, theta, w, z] -> derivative in the same frame
        xx = x.copy()
        xx[paper.Q], xx[paper.THETA], xx[paper.W] = -xs[0], -xs[1], -xs[2]
        xx[paper.DEPTH] = p.water_depth - xs[3]
        dx = np.zeros_like(xx)
        paper.rhs(0.0, xx, u, rec, None, None, dx)  # the plant's own function, called from Python
        return np.array([-dx[paper.Q], -dx[paper.THETA], -dx[paper.W], -dx[paper.DEPTH]])

    x_s = np.array([-x[paper.Q], -x[paper.THETA], -x[paper.W], p.water_depth - x[paper.DEPTH]])
    eps = 1e-6
    jac = np.column_stack([(f(x_s + eps * e) - f(x_s - eps * e)) / (2 * eps) for e in np.eye(4)])
    # The design model takes rho_g at its design depth, the plant at the current one,
    # and the z column differs by the hull compressibility (0 here) and dV/dz of Boyle
    # (zero at V = neutral only through rho_g): compare the q, theta, w columns.
    a_design, _, *_ = paper.linear_model(p, design_depth=depth)
    np.testing.assert_allclose(jac[:, :3], a_design[:, :3], rtol=1e-5, atol=1e-7)


def test_ackermann_matches_scipy_place_poles(plant):
    a, b, *_ = paper.linear_model(plant)
    poles = np.array([-0.05, -0.8 + 3.0j, -0.8 - 3.0j, -0.1])
    k = ackermann(a, b, poles)
    k_scipy = place_poles(a, b, poles).gain_matrix[0]
    np.testing.assert_allclose(k, k_scipy, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(a - b @ k[None])), np.sort_complex(poles), atol=1e-8)


def test_paper_design_poles_and_sliding_vector(plant):
    a, b, *_ = paper.linear_model(plant)
    poles = default_poles(a, -0.1)
    smc = SlidingModeController(a, b, poles, eta=0.4, boundary_layer=100.0, sample_time=0.1)
    # eq. (29): k = (s^T B)^-1 s^T A, and s^T (A - B k) = 0
    np.testing.assert_allclose(smc.s @ smc.a_closed, 0.0, atol=1e-10)
    np.testing.assert_allclose(smc.k, (smc.s @ a) / smc.s_b, rtol=1e-8, atol=1e-12)
    assert smc.s[3] == 1.0
    # a pole at 0 on a pure integrator makes k_z = 0 (PHYSICS.md C2 i)
    assert abs(smc.k[3]) < 1e-12
    # the heave pole -0.1 gives s_w = 1/0.1 s to first order
    assert smc.s[2] == pytest.approx(10.0, rel=0.01)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(smc.a_closed)), np.sort_complex(poles), atol=1e-8)
    # the poles placed by the paper's design equal scipy's gain too
    k_scipy = place_poles(a, b, poles).gain_matrix[0]
    np.testing.assert_allclose(smc.k, k_scipy, rtol=1e-5, atol=1e-9)


def test_sigma_dynamics_far_from_target(plant):
    """Outside the boundary layer sigma_dot = +eta exactly on the design model."""
    a, b, *_ = paper.linear_model(plant)
    smc = SlidingModeController(a, b, default_poles(a, -0.1), 0.4, 100.0, 0.1)
    x = np.array([[0.01, 0.02, 0.1, 0.0]])
    target = np.array([[0.0, 0.0, 0.0, 240.0]])
    u = smc.volume(x, target)
    sigma_dot = smc.s @ (a @ x[0] + b[:, 0] * u[0])
    assert sigma_dot == pytest.approx(0.4, rel=1e-9)


def test_uncontrollable_pair_is_reported():
    a = np.diag([-1.0, -2.0])
    b = np.array([[1.0], [0.0]])
    with pytest.raises(ValueError, match="not controllable"):
        ackermann(a, b, [-1.0, -3.0])


def test_sliding_vector_normalised():
    ac = np.array([[0.0, 1.0], [0.0, -0.5]])
    s = sliding_vector(ac, depth_index=0)
    np.testing.assert_allclose(s @ ac, 0.0, atol=1e-12)
    assert s[0] == 1.0
