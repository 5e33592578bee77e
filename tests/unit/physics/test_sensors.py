"""Tests for refloat.physics.sensors (PHYSICS.md E3, V8)."""

import numpy as np
from numpy.testing import assert_allclose

from refloat.constants import GRAVITY, RHO_SEA
from refloat.physics.gas import ambient_pressure
from refloat.physics.sensors import (
    ascent_rate_estimate,
    depth_from_pressure,
    differenced_ascent_rate,
    low_pass_step,
    pressure_depth,
    pressure_sensor,
    quantize,
    sample_and_hold,
)
from refloat.physics.valves import farrell_velocity_estimate

RG = RHO_SEA * GRAVITY


def test_quantize_grid_ties_and_error_bound():
    assert_allclose(quantize([0.24, 0.25, 0.26, -0.25, -0.26], 0.5), [0.0, 0.5, 0.5, 0.0, -0.5], rtol=0)
    rng = np.random.default_rng(11)
    x = rng.uniform(-1e6, 4e6, 10_000)
    q = quantize(x, 100.0)
    # every output is a multiple of the step, within half a step of the input (+ round-off of 4e6)
    assert_allclose(q / 100.0, np.round(q / 100.0), atol=1e-9)
    assert np.all(np.abs(q - x) <= 50.0 + 1e-6)
    assert np.all(quantize(x, 0.0) == x)


def test_noise_free_depth_is_exact():
    depth = np.array([0.0, 10.0, 350.0])
    got = pressure_depth(depth, np.zeros(3))
    # G1 and its inverse: round-off of 3.6e6 Pa numbers, 1e-9 m
    assert_allclose(got, depth, atol=1e-9)
    assert_allclose(depth_from_pressure(ambient_pressure(depth)), depth, atol=1e-9)


def test_quantised_depth_resolution():
    # a 1 kPa transducer resolution is a 0.0995 m depth step: readings lie on that grid
    depth = np.linspace(300.0, 301.0, 101)
    got = pressure_depth(depth, np.zeros_like(depth), resolution=1000.0)
    p = pressure_sensor(depth, np.zeros_like(depth), resolution=1000.0)
    assert_allclose(p / 1000.0, np.round(p / 1000.0), atol=1e-9)
    assert np.all(np.abs(got - depth) <= 500.0 / RG + 1e-9)
    assert np.unique(got).size < depth.size


def test_noise_statistics_seeded():
    rng = np.random.default_rng(2026)
    n = 40_000
    sigma_p = 200.0
    got = pressure_depth(np.full(n, 250.0), rng.standard_normal(n), noise_std=sigma_p, bias=50.0)
    err = got - 250.0
    # mean = bias/(rho g) within 5 standard errors; std = sigma_p/(rho g) within 5 standard errors (~0.35 %)
    assert abs(err.mean() - 50.0 / RG) < 5 * sigma_p / RG / np.sqrt(n)
    assert_allclose(err.std(), sigma_p / RG, rtol=5 / np.sqrt(2 * n))


def test_sample_and_hold_on_grid_with_non_dividing_step():
    dt, interval = 0.03, 0.5  # 0.5 is not a multiple of 0.03
    t_grid = np.arange(0, 20.0, dt)
    held, last = np.array(np.nan), np.array(-np.inf)
    stamps = []
    for t in t_grid:
        held, last, due = sample_and_hold(t, last, held, np.sin(t), interval)
        if due:
            stamps.append(float(last))
    stamps = np.array(stamps)
    # first sample at t = 0, then exactly on the 0.5 s grid (round-off of accumulated times: 1e-12)
    assert_allclose(stamps, np.arange(stamps.size) * interval, atol=1e-12)
    assert stamps.size == 40
    # the held value is the measurement of the step that crossed the grid point
    assert np.isfinite(held)


def test_sample_and_hold_batch():
    t = np.array([1.0, 1.0, 1.0])
    last = np.array([0.6, 0.4, -np.inf])
    value, stamp, due = sample_and_hold(t, last, np.array([1.0, 2.0, 3.0]), np.array([9.0, 9.0, 9.0]), 0.5)
    assert due.tolist() == [False, True, True]
    assert_allclose(value, [1.0, 9.0, 9.0], rtol=0)
    assert_allclose(stamp, [0.6, 0.9, 1.0], rtol=1e-15)


def test_differenced_rate_exact_and_equal_to_farrell():
    interval = 1.0
    d = 300.0 - 0.4 * interval * np.arange(5)
    v = differenced_ascent_rate(d[:-1], d[1:], interval)
    assert_allclose(v, 0.4, rtol=1e-12)  # linear motion: exact up to round-off of 300 m
    p = ambient_pressure(d)
    assert_allclose(farrell_velocity_estimate(p[:-1], p[1:], interval), v, rtol=1e-9)


def test_low_pass_step_response_and_noise_reduction():
    dt, tau = 0.5, 2.0
    y = 0.0
    for k in range(1, 11):
        y = low_pass_step(y, 1.0, dt, tau)
        # exact discretisation: y_k = 1 - e^{-k dt/tau}; round-off only
        assert_allclose(y, -np.expm1(-k * dt / tau), rtol=1e-14)
    assert low_pass_step(0.3, 0.7, dt, 0.0) == 0.7
    # white input of variance s^2: AR(1) output variance is s^2 alpha/(2 - alpha), alpha = 1 - e^{-dt/tau}
    rng = np.random.default_rng(5)
    n_runs = 20_000
    y = np.zeros(n_runs)
    for _ in range(100):  # 25 time constants: stationary
        y = low_pass_step(y, rng.standard_normal(n_runs), dt, tau)
    alpha = -np.expm1(-dt / tau)
    # sample variance standard error sqrt(2/N) = 1 %: 5 standard errors
    assert_allclose(y.var(), alpha / (2 - alpha), rtol=5 * np.sqrt(2 / n_runs))


def test_filtered_ascent_rate_from_quantised_depth():
    # constant 0.3 m/s ascent measured by a 1 kPa-resolution transducer every 1 s; raw differences jump
    # between multiples of 0.0995 m/s, the filtered estimate converges to the true rate
    interval, tau = 1.0, 10.0
    t = np.arange(0, 200.0, interval)
    d_meas = pressure_depth(340.0 - 0.3 * t, np.zeros_like(t), resolution=1000.0)
    raw = differenced_ascent_rate(d_meas[:-1], d_meas[1:], interval)
    step = 1000.0 / RG
    assert_allclose(raw / step, np.round(raw / step), atol=1e-6)
    rate = 0.0
    for k in range(1, t.size):
        rate = ascent_rate_estimate(d_meas[k - 1], d_meas[k], interval, rate, tau)
    # summation by parts: the filtered quantisation error is bounded by alpha*step/dt <= step/tau
    # (~0.01 m/s); the start-up transient has decayed by e^-20. Margin 1.5 on that bound
    assert abs(rate - 0.3) < step / tau * 1.5
