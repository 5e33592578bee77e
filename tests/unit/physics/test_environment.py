"""Tests for refloat.physics.environment (PHYSICS.md E1, R1)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from refloat.physics.environment import (
    current_components,
    current_profile,
    current_step,
    gauss_markov_step,
    relative_velocity,
)


def test_gauss_markov_deterministic_relaxation():
    # zero noise: exact exponential approach to the mean for any dt
    x = gauss_markov_step(np.array([1.0, -2.0]), 3.0, 0.0, 0.1, 0.5, mean=0.2)
    assert_allclose(x, 0.2 + (np.array([1.0, -2.0]) - 0.2) * np.exp(-0.3), rtol=1e-15)


def test_gauss_markov_stationary_and_transient_variance():
    rng = np.random.default_rng(20261214)
    n_runs, mu, sigma, dt = 20_000, 0.05, 0.1, 2.0
    x = np.zeros(n_runs)
    for k in range(1, 61):
        x = gauss_markov_step(x, dt, rng.standard_normal(n_runs), mu, sigma)
        if k == 5:
            # exact discretisation: Var_k = sigma^2 (1 - e^{-2 mu k dt}) at every step
            expected = sigma**2 * -np.expm1(-2 * mu * k * dt)
            # sample-variance standard error is Var sqrt(2/(N-1)) = 1 %: allow 5 standard errors
            assert_allclose(x.var(), expected, rtol=5 * np.sqrt(2 / (n_runs - 1)))
    # after 60 steps (mu t = 6) the transient is e^{-12} ~ 6e-6 of sigma^2: stationary
    assert_allclose(x.var(), sigma**2, rtol=5 * np.sqrt(2 / (n_runs - 1)))
    # mean: standard error sigma/sqrt(N) = 7e-4; 5 standard errors
    assert abs(x.mean()) < 5 * sigma / np.sqrt(n_runs)


def test_gauss_markov_lag_one_autocorrelation():
    rng = np.random.default_rng(7)
    n, mu, dt = 50_000, 0.2, 1.0
    normals = rng.standard_normal(n)
    x = np.empty(n)
    x[0] = 0.0
    for k in range(1, n):
        x[k] = gauss_markov_step(x[k - 1], dt, normals[k], mu, 1.0)
    rho = np.corrcoef(x[:-1], x[1:])[0, 1]
    # AR(1) with phi = e^{-mu dt}; the estimator's standard error ~ sqrt((1-phi^2)/n) = 2e-3: 5 of them
    phi = np.exp(-mu * dt)
    assert abs(rho - phi) < 5 * np.sqrt((1 - phi**2) / n)


def test_current_step_batch_layout_and_saturation():
    rng = np.random.default_rng(1)
    state = np.tile([0.3, 0.5], (6, 1))
    normals = rng.standard_normal(state.shape)
    mu = np.array([0.01, 0.002])
    sigma = np.array([0.05, 0.1])
    mean = np.array([0.3, 0.5])
    new = current_step(state, 1.0, normals, mu, sigma, mean)
    assert new.shape == (6, 2)
    # each column follows its own process
    assert_allclose(new[:, 1], gauss_markov_step(0.5, 1.0, normals[:, 1], 0.002, 0.1, 0.5), rtol=1e-15)
    assert np.all(state == np.tile([0.3, 0.5], (6, 1)))  # input untouched
    # a huge negative kick is saturated at speed 0, direction unaffected by the speed limits
    kicked = current_step(np.array([0.1, 0.0]), 1.0, np.array([-1e3, -1e3]), 0.1, 1.0, np.array([0.1, 0.0]))
    assert kicked[0] == 0.0 and kicked[1] < 0.0
    capped = current_step(np.array([0.1, 0.0]), 1.0, np.array([1e3, 0.0]), 0.1, 1.0, 0.0, speed_max=1.5)
    assert capped[0] == 1.5


def test_constant_current_stays_constant():
    state = np.array([[0.25, 1.0]])
    new = current_step(state, 5.0, np.ones((1, 2)), 0.1, 0.0, state)
    assert_allclose(new, state, rtol=1e-15)


def test_current_profile_interpolation():
    z = np.array([0.0, 100.0, 350.0])
    u = np.array([0.5, 0.2, 0.05])
    got = current_profile(np.array([[-10.0, 0.0, 50.0], [225.0, 350.0, 500.0]]), z, u)
    assert_allclose(got, [[0.5, 0.5, 0.35], [0.125, 0.05, 0.05]], rtol=1e-14)
    with pytest.raises(ValueError, match="strictly increasing"):
        current_profile(1.0, [0.0, 0.0, 1.0], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="same length"):
        current_profile(1.0, [0.0, 1.0], [1.0, 2.0, 3.0])


def test_current_components():
    u_c, w_c = current_components(0.4, np.pi / 3, heading=0.0)
    assert_allclose([u_c, w_c], [0.2, 0.0], atol=1e-15)
    u_c, w_c = current_components(0.4, 0.0, elevation=np.pi / 6)
    assert_allclose([u_c, w_c], [0.4 * np.cos(np.pi / 6), 0.2], rtol=1e-14)


def test_relative_velocity_inverts_kinematics():
    theta = np.array([0.0, 0.2, -0.25, np.pi / 2])
    U, W = 0.3, -0.05
    u_r, w_r = relative_velocity(0.0, 0.0, theta, U, W)
    # a body at rest sees -nu_c; mapping nu_c back with R2 (x_dot = u c + w s, z_dot = -u s + w c)
    # must recover the earth-frame current exactly (rotation, round-off only)
    uc, wc = -u_r, -w_r
    assert_allclose(uc * np.cos(theta) + wc * np.sin(theta), U, rtol=1e-14)
    assert_allclose(-uc * np.sin(theta) + wc * np.cos(theta), W, rtol=1e-13)
    # level hull: plain subtraction
    assert_allclose(relative_velocity(1.0, 0.5, 0.0, 0.3, 0.1), (0.7, 0.4), rtol=1e-15)
