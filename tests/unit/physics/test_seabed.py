"""Tests for refloat.physics.seabed (PHYSICS.md S1-S6, [V18] eq. 10)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from refloat.physics.seabed import (
    SOILS,
    breakout_progress_rate,
    breakout_time,
    immediate_breakout,
    keel_contact_force,
    keel_contact_parameters,
    CONTACT_OMEGA_DT,
    net_uplift,
    residual_suction,
    soil_kp,
)

G_WET = 79_493.6  # reconstructed wet weight [N]
S_REF = 0.3 * G_WET  # paper calibration k_p G [N]


def test_soil_table_and_lookup():
    assert SOILS == {"coarse_sand": (0.05, 0.10), "fine_sand": (0.15, 0.20), "clay": (0.25, 0.45), "mud": (1.0, 1.5)}
    assert_allclose(soil_kp("clay"), 0.35, rtol=1e-15)
    assert soil_kp("fine_sand", "low") == 0.15
    assert soil_kp("coarse_sand", "high") == 0.10
    with pytest.raises(ValueError, match=r"^unknown soil 'x'; choose one of coarse_sand, fine_sand, clay, mud$"):
        soil_kp("x")
    with pytest.raises(ValueError, match="range selector"):
        soil_kp("clay", "max")


def test_paper_calibration_breaks_out_in_100_s():
    # n = 1, S0 = 0, S = S_ref: xi reaches 1 after exactly t_ref; the critical impulse is 2.38e6 N s
    assert_allclose(breakout_time(S_REF, S_REF, 100.0), 100.0, rtol=1e-15)
    assert_allclose(S_REF * 100.0, 2.38e6, atol=0.005e6)  # PHYSICS.md S2 quotes 3 digits
    assert_allclose(breakout_progress_rate(S_REF, S_REF, 100.0) * 100.0, 1.0, rtol=1e-15)


@pytest.mark.parametrize("n, s0", [(1.0, 0.0), (14.0, 0.0), (2.0, 0.1 * G_WET)])
def test_integrated_progress_gives_analytic_breakout_time(n, s0):
    uplift = np.array([0.25, 0.3, 0.36]) * G_WET
    expected = breakout_time(uplift, S_REF, 100.0, s0=s0, n=n)

    def rhs(t, xi):
        return breakout_progress_rate(uplift, S_REF, 100.0, s0=s0, n=n)

    # integrate each run separately through an event; with constant S it is t_ref((S_ref-S0)/(S-S0))^n
    for k in range(uplift.size):

        def event(t, xi, k=k):
            return xi[k] - 1.0

        event.terminal = True
        sol = solve_ivp(rhs, (0.0, 1e9), np.zeros(uplift.size), events=event, rtol=1e-10, atol=1e-12)
        # linear growth of xi: the event root is found to round-off; 1e-9 relative
        assert_allclose(sol.t_events[0][0], expected[k], rtol=1e-9)
    # the formula written out directly (S2 text): only round-off
    assert_allclose(expected, 100.0 * ((S_REF - s0) / (uplift - s0)) ** n, rtol=1e-14)


def test_no_progress_below_threshold_and_no_nan():
    uplift = np.array([0.0, 0.05, 0.1, -1.0]) * G_WET
    rate = breakout_progress_rate(uplift, S_REF, 100.0, s0=0.1 * G_WET, n=14.0)
    assert np.all(rate == 0.0)
    t_b = breakout_time(uplift, S_REF, 100.0, s0=0.1 * G_WET, n=0.5)
    assert np.all(np.isinf(t_b))


def test_liu_type_exponent_is_steep():
    # n = 14: 10 % more pull than S_ref shortens the breakout by 1.1^14 = 3.8x
    assert_allclose(breakout_time(1.1 * S_REF, S_REF, 100.0, n=14.0), 100.0 / 1.1**14, rtol=1e-13)


def test_immediate_breakout_threshold():
    got = immediate_breakout(np.array([0.3, 0.59, 0.6, 0.9]) * G_WET, S_REF)
    assert got.tolist() == [False, False, True, True]
    assert immediate_breakout(0.45 * G_WET, S_REF, factor=1.5)


def test_net_uplift():
    assert_allclose(net_uplift([1.3e5, 0.9e5], [1.0e5, 1.0e5]), [0.3e5, 0.0], rtol=1e-15)


def test_residual_suction_decay_and_step():
    t = np.array([50.0, 100.0, 101.0, 103.0, 200.0])
    r = residual_suction(t, 100.0, S_REF, tau_s=2.0)
    # exponential decay written out; round-off only
    assert_allclose(r, S_REF * np.exp(-np.maximum(t - 100.0, 0.0) / 2.0), rtol=1e-15)
    step = residual_suction(t, 100.0, S_REF, tau_s=0.0)
    assert_allclose(step, [S_REF, 0.0, 0.0, 0.0, 0.0], rtol=0)
    # not broken out yet
    assert residual_suction(1e4, np.inf, S_REF, tau_s=2.0) == S_REF
    # batch: per-run breakout times and constants
    batch = residual_suction(10.0, np.array([5.0, 8.0, np.inf]), np.array([1.0, 2.0, 3.0]), np.array([5.0, 0.0, 1.0]))
    assert_allclose(batch, [np.exp(-1.0), 0.0, 3.0], rtol=1e-15)


def test_keel_contact_unilateral():
    delta = np.array([-0.01, 0.0, 0.001, 0.001, 0.001])
    rate = np.array([-1.0, -1.0, 0.0, 0.05, -0.05])
    got = keel_contact_force(delta, rate)
    # not touching -> 0; spring only; spring + damper; rebounding fast -> damper would pull -> 0
    assert_allclose(got, [0.0, 0.0, 2e3, 2e3 + 1e4, 0.0], rtol=1e-15)
    assert np.all(got >= 0.0)


@pytest.mark.parametrize("heave_mass, pitch_inertia, length", [
    (4.8e4, 1.24e5, 6.0),      # the 250 m pontoon (pitch sets the spring)
    (4.5e3, 2.0e3, 2.5),       # a 2.5 t box
    (2.0e6, 5.0e8, 60.0),      # a 2000 t wreck (heave sets the spring)
])
def test_keel_contact_parameters_keep_both_modes_inside_the_step(heave_mass, pitch_inertia, length):
    """Both contact modes ring at most at omega_c = CONTACT_OMEGA_DT / dt and are at most
    critically damped, one of them exactly (the stiffest spring and damper that allow it)."""
    dt = 0.1
    k, c = keel_contact_parameters(heave_mass, pitch_inertia, length, dt)
    omega_c = CONTACT_OMEGA_DT / dt
    # heave: m z'' + 2c z' + 2k z = 0; pitch: I th'' + c L^2/2 th' + k L^2/2 th = 0
    w_heave = np.sqrt(2 * k / heave_mass)
    w_pitch = np.sqrt(k * length ** 2 / 2 / pitch_inertia)
    zeta_heave = 2 * c / (2 * np.sqrt(2 * k * heave_mass))
    zeta_pitch = (c * length ** 2 / 2) / (2 * np.sqrt(k * length ** 2 / 2 * pitch_inertia))
    assert max(w_heave, w_pitch) == pytest.approx(omega_c, rel=1e-12)
    assert max(zeta_heave, zeta_pitch) == pytest.approx(1.0, rel=1e-12)
    # every eigenvalue of both modes inside RK4's stability region with a margin: |lambda| dt <= 2 omega_c dt
    for w, z in ((w_heave, zeta_heave), (w_pitch, zeta_pitch)):
        lam = np.roots([1.0, 2 * z * w, w ** 2])
        assert np.all(np.abs(lam) * dt <= 2 * CONTACT_OMEGA_DT + 1e-12)
