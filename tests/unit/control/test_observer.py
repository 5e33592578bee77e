"""The buoyancy-error observer (refloat.control.observer, docs/design.md D17) against analytic values."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.signal import place_poles

from refloat.control.kinds import build_controller
from refloat.control.observer import (EST_F, EST_FA, INITIAL_STATE, N_OBSERVER_STATE, boyle_ratio, lift_per_m3,
                                     observer_update)
from refloat.control.supervisor import LIFT_RECORD, OBSERVER_OFFSET
from refloat.models.paper import neutral_gas_volume
from refloat.plan.build import build_plan
from refloat.scenario import load_scenario

M_E = 2.0e4  # effective heave mass [kg]
C = 800.0  # linear heave damping [N s/m]
W = 0.5  # placed pole [rad/s]
T = 0.01  # sample time [s]


def _record():
    r = np.zeros(1, dtype=LIFT_RECORD)[0]
    for name, value in dict(rho=1025.0, gravity=9.81, p_atm=101325.0, temperature=288.15, molar_mass=0.029,
                            water_depth=100.0, target_depth=10.0, mass=1.0e4, displacement=5.0, compressibility=0.0,
                            rho_reference=1025.0, sample_time=T, est_on=1.0, est_mass=M_E, est_damping=C,
                            est_quadratic=0.0, est_w_fast=W, est_w_slow=W, est_t_fast=1e9, est_ramp=0.0,
                            est_limit=1e9).items():
        r[name] = value
    return r


def _gains(w, a):
    l1 = 3.0 * w + a
    return l1, 3.0 * w * w + a * l1, M_E * w ** 3


def test_gains_place_the_error_poles_where_place_poles_does():
    """The error dynamics [e_h, e_v, e_F]' = (A - L C) e with the D17 gains have the poles (s + w)^3."""
    a = -C / M_E
    A = np.array([[0.0, 1.0, 0.0], [0.0, a, -1.0 / M_E], [0.0, 0.0, 0.0]])
    Cm = np.array([[1.0, 0.0, 0.0]])
    l1, l2, l3 = _gains(W, a)
    L = np.array([l1, l2, -l3])
    assert np.poly(A - np.outer(L, Cm)) == pytest.approx(np.poly([-W, -W, -W]), rel=1e-12)
    # place_poles needs distinct poles for one output: a triple pole split by 1e-4 gives the same gains
    placed = place_poles(A.T, Cm.T, [-W, -W * (1 + 1e-4), -W * (1 - 1e-4)]).gain_matrix.ravel()
    assert placed == pytest.approx(L, rel=1e-3)


def test_a_constant_force_step_is_estimated_with_the_placed_poles():
    """A hull 2 kN heavier than planned, free, gas at the plan's neutral volume: F^ -> 2 kN as (s + w)^3."""
    cp = _record()
    cs = np.zeros(OBSERVER_OFFSET + N_OBSERVER_STATE)
    cs[OBSERVER_OFFSET:] = INITIAL_STATE
    force = 2000.0
    depth, v = 50.0, 0.0  # v up positive
    args = [cp[n] for n in ("water_depth", "mass", "displacement", "compressibility", "rho_reference", "rho",
                            "gravity", "p_atm", "temperature", "molar_mass")]
    errors = {}
    t = 0.0
    for k in range(int(30.0 / W / T) + 1):
        volume = neutral_gas_volume(depth, *args, 0.0)  # the plan's neutral volume: the net force is -F alone
        f_hat = observer_update(t, depth, volume, False, 0.0, cp, cs, OBSERVER_OFFSET)
        errors[round(t, 6)] = force - f_hat
        lift = lift_per_m3(depth, cp) * (volume - neutral_gas_volume(depth, *args, 0.0))
        v += T * (lift - force - C * v) / M_E
        depth -= T * v
        t += T
    assert cs[OBSERVER_OFFSET + EST_F] == pytest.approx(force, rel=1e-3)
    # the error of a triple pole at -w decays as (1 + w t + (w t)^2 / 2) e^(-w t) for a step; the
    # Euler-stepped observer at w T = 0.005 follows it to a few per cent of the step
    for tt in (10.0 / W, 15.0 / W, 20.0 / W):
        x = W * tt
        expected = force * (1 + x + x * x / 2) * np.exp(-x)
        assert abs(errors[round(tt, 6)]) == pytest.approx(expected, abs=0.03 * force)


def test_off_adds_exactly_nothing_and_the_paper_files_pin_it_off():
    plan = build_plan(load_scenario("velayudhan2018-250m"))
    assert plan.resolved.controller.estimator == "off" and plan.resolved.controller.breakout == "fill"
    controller = build_controller(plan.controller_scenario, plan.design_plant)
    record = controller.record(1)[0]
    assert record["est_on"] == 0.0 and record["brk_on"] == 0.0


def test_a_users_lift_runs_the_observer_and_the_stepped_breakout_when_asked():
    box = Path(__file__).resolve().parents[3] / "examples/lifts/box-2t5-40m-sand.toml"
    plan = build_plan(load_scenario(box, {"controller": {"estimator": "observer", "breakout": "stepped"}}))
    controller = build_controller(plan.controller_scenario, plan.design_plant)
    record = controller.record(1)[0]
    gains = controller.observer
    assert record["est_on"] == 1.0 and record["brk_on"] == 1.0
    assert gains.w_slow <= gains.w_fast <= 0.5 / plan.resolved.controller.sample_time_s
    # D18: from below the lightest wreck the weight contingency allows to the heaviest, as fractions of G
    s = plan.resolved
    c = s.vessel.weight_contingency * s.vessel.mass_kg * s.site.gravity_m_s2 / plan.design_plant.wet_weight
    assert c > s.vessel.weight_contingency  # the mass's fraction is a larger share of the wet weight
    assert gains.start == pytest.approx(-c) and gains.cap == pytest.approx(plan.design_plant.k_p + c)


def test_the_observer_and_the_stepped_breakout_are_opt_in():
    box = Path(__file__).resolve().parents[3] / "examples/lifts/box-2t5-40m-sand.toml"
    plan = build_plan(load_scenario(box))
    record = build_controller(plan.controller_scenario, plan.design_plant).record(1)[0]
    assert record["est_on"] == 0.0 and record["brk_on"] == 0.0


def _boyle_record(boyle):
    cp = _record()
    for name, value in dict(est_boyle=1.0 if boyle else 0.0, est_sigma_m=5000.0, est_sigma_a=5000.0 / 5.0,
                            est_noise_gain=0.0, est_noise_floor=1.0, est_t_fast=0.0).items():
        cp[name] = value
    return cp


def test_boyle_ratio_is_the_lift_of_a_fixed_mass_of_gas_over_its_lift_at_the_seabed():
    """k(z) = (rho / rho_g(z) - 1) / (rho / rho_g(seabed) - 1) with the ideal gas law, written out here."""
    cp = _record()
    gas_constant = 8.314462618
    rho, g, p_atm, temp, molar = 1025.0, 9.81, 101325.0, 288.15, 0.029

    def density(depth):
        return (p_atm + rho * g * depth) * molar / (gas_constant * temp)

    for depth in (100.0, 50.0, 10.0, 0.0):
        expected = (rho / density(depth) - 1.0) / (rho / density(100.0) - 1.0)
        assert boyle_ratio(depth, cp) == pytest.approx(expected, rel=1e-9)
        # about the pressure ratio: the gas's own weight is rho_g / rho of its lift, under 1.5 % at 100 m
        assert boyle_ratio(depth, cp) == pytest.approx((p_atm + rho * g * 100.0) / (p_atm + rho * g * depth), rel=0.015)
    assert boyle_ratio(100.0, cp) == pytest.approx(1.0, rel=1e-12)


def _rise(cp, weight, pocket, speed=0.3, duration=280.0):
    """A hull rising at ``speed`` from 100 m with a constant error ``weight`` and a pocket lifting
    ``pocket`` at the seabed [N]; the gas is what holds the speed. Returns (depths, F, F^, state)."""
    cs = np.zeros(OBSERVER_OFFSET + N_OBSERVER_STATE)
    cs[OBSERVER_OFFSET:] = INITIAL_STATE
    args = [cp[n] for n in ("water_depth", "mass", "displacement", "compressibility", "rho_reference", "rho",
                            "gravity", "p_atm", "temperature", "molar_mass")]
    out = []
    depth = 100.0
    t = 0.0
    while t <= duration:
        force = weight - pocket * boyle_ratio(depth, cp)  # F: positive heavier than planned
        # lift - F - c v = 0 at the constant speed: the gas above the plan's neutral volume gives F + c v
        volume = neutral_gas_volume(depth, *args, 0.0) + (force + C * speed) / lift_per_m3(depth, cp)
        f_hat = observer_update(t, depth, volume, False, 0.0, cp, cs, OBSERVER_OFFSET)
        out.append((depth, force, f_hat))
        depth -= T * speed
        t += T
    return np.array(out), cs


def test_the_boyle_split_follows_a_pocket_as_it_grows_and_learns_its_size():
    """A 1 kN weight error and a pocket lifting 200 N at 100 m (1.3 kN at 16 m): with the split F^
    follows F as the pocket grows, and F_a converges on the pocket; one constant F^ lags it."""
    weight, pocket = 1000.0, 200.0
    split, cs = _rise(_boyle_record(True), weight, pocket)
    single, _ = _rise(_boyle_record(False), weight, pocket)
    lag_split = np.abs(split[-1000:, 1] - split[-1000:, 2]).max()
    lag_single = np.abs(single[-1000:, 1] - single[-1000:, 2]).max()
    assert lag_split < 0.1 * lag_single, (lag_split, lag_single)
    assert -cs[OBSERVER_OFFSET + EST_FA] == pytest.approx(pocket, rel=0.05)


def test_a_load_that_grows_as_the_hull_rises_is_no_pocket():
    """F_a <= 0: a pocket only lifts; an error that grows heavier with k stays in the constant part."""
    _, cs = _rise(_boyle_record(True), 1000.0, -200.0)
    assert cs[OBSERVER_OFFSET + EST_FA] == 0.0


def test_without_the_split_the_estimate_is_the_single_force_observers():
    """est_boyle = 0 (paper mode, or the observer off): F^ is exactly the one-force observer's."""
    cp_off = _boyle_record(False)
    cp_plain = _record()
    a, _ = _rise(cp_off, 1000.0, 200.0, duration=30.0)
    b, _ = _rise(cp_plain, 1000.0, 200.0, duration=30.0)
    assert np.array_equal(a[:, 2], b[:, 2])
