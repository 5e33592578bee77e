"""Faults in the closed loop (docs/PHYSICS.md section 18, F1-F8), physical mode.

Each fault kind runs to a defined end without NaN and shows its physical consequence, on the
[V18] pontoon (``velayudhan2018-250m``, six open bags; breakout at 187.6 s, the target reached
at ~950 s fault-free) and on the closed-bag example lift. The gas balance closes in every run.
Figures quoted in comments were measured with these scenarios (refloat 0.x, 2026-12-15).
"""

import math
from pathlib import Path

import numpy as np
import pytest

from refloat.physics.faults import FAULT_KINDS
from refloat.scenario import load_scenario
from refloat.simulation import Simulation
from refloat.solvers.trajectory import TERMINATION_REASONS

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "lifts"


@pytest.fixture(scope="module")
def pontoon():
    return load_scenario("velayudhan2018-250m").with_values({"mode": "physical", "simulation.duration_s": 1500.0})


def _run(scenario, faults=(), controller=None, **values):
    sc = scenario.with_values({**values, "faults": list(faults)})
    return Simulation(sc, controller=controller).run()


def _state(res, name):
    sim = res.run_result.simulation
    return sim.states[0, :, list(sim.state_names).index(name)]


def _balanced(res):
    s = res.summary[0]
    scale = s["gas_injected_kg"] + s["gas_in_bags_kg"] + 1.0
    assert abs(s["gas_balance_error_kg"]) < 1e-9 * scale, s["gas_balance_error_kg"]


def _ended_cleanly(res):
    sim = res.run_result.simulation
    reason = res.summary[0]["termination_reason"]
    assert reason in TERMINATION_REASONS and reason != "diverged"
    n_end = int(np.searchsorted(res.time, res.summary[0]["end_time_s"]))
    finite = [c for c, n in enumerate(sim.state_names) if not (n.startswith("fault_start") or n == "t_breakout")]
    assert np.isfinite(sim.states[0, :n_end + 1][:, finite]).all()
    _balanced(res)


def _window(res, start, stop):
    return (res.time >= start) & (res.time < stop)


# --- F1: a leak with no control sinks the vessel back (positive feedback) ---------------------


def test_leak_without_control_sinks_back_by_positive_feedback(pontoon):
    # an uncontrolled lift at (1 + 0.05) G: it breaks out and rises; one of six bags leaking
    # (30 cm^2) then takes it below neutral, and each metre down compresses the rest
    values = {"controller.type": "uncontrolled", "seabed.breakout_factor": 0.05}
    sc = pontoon.with_values(values)
    clean = _run(sc)
    leak = _run(sc, [{"kind": "bag_leak", "bag": 3, "on": "breakout", "area_m2": 3e-3}])
    assert clean.depth_m.min() < 20.0  # without the leak it goes all the way up
    s = leak.summary[0]
    assert s["termination_reason"] in ("resettled", "resank")
    depth = leak.depth_m
    top = int(np.argmin(depth))
    assert depth[top] < 250.0 - 5.0  # it broke out and rose first (to 236.7 m)
    n_end = int(np.searchsorted(leak.time, s["end_time_s"]))
    assert depth[n_end] > 250.0 - 0.05  # back on the seabed
    # the leaking bag only loses gas; the gas volume shrinks (leak and compression) all the way
    # down, so the net weight grows and the descent keeps speeding up (0.28 m/s a quarter of the
    # way down, 0.48 m/s at the last output before landing) instead of settling at a terminal speed
    start = s["faults"][0]["started_s"]
    assert start == pytest.approx(s["breakout_time_s"])
    m3 = leak.gas_mass_bag3_kg[leak.time >= start + 1.0]
    assert np.all(np.diff(m3[: n_end - top]) <= 1e-9)
    fall = -leak.ascent_rate_m_s[top:n_end]
    quarter = len(fall) // 4
    assert fall[-1] > 1.5 * fall[quarter] > 0.0
    assert np.all(np.diff(leak.gas_volume_m3[top + 1:n_end]) < 0.0)
    assert s["gas_lost_faults_kg"] > 0.5 * leak.gas_mass_bag3_kg[leak.time <= start].max()
    _ended_cleanly(leak)


def test_torn_closed_bag_vents_as_an_open_bag():
    # closed-bag example lift: bag 1 torn open over its plan area at 40 m on the way up
    sc = load_scenario(str(EXAMPLES / "closed-bags-10t-60m-sand.toml"))
    res = _run(sc, [{"kind": "bag_tear", "bag": 1, "at_depth_m": 40.0}])
    s = res.summary[0]
    start = s["faults"][0]["started_s"]
    before = res.gas_mass_bag1_kg[res.time <= start][-1]
    assert before > 5.0
    after = res.gas_mass_bag1_kg[res.time >= start + 10.0]
    assert after.max() < 0.01 * before  # a mouth-sized hole empties the bag within seconds
    # its gas and its share of the inflow that follows (the supply does not know) leave by the tear
    assert s["gas_lost_faults_kg"] > 0.99 * before
    assert s["gas_relieved_kg"] == 0.0  # torn open: no overpressure left for its relief valve
    assert s["termination_reason"] in ("resettled", "resank")  # 3 of 4 bags cannot hold it
    _ended_cleanly(res)


# --- F2: a parted sling pitches the hull toward the remaining lift ---------------------------


@pytest.mark.parametrize("bag, x_sign", [(5, 1.0), (1, -1.0)], ids=["bow-bag", "stern-bag"])
def test_parted_end_sling_pitches_toward_the_remaining_lift(pontoon, bag, x_sign):
    # bags 5-6 hang at x = +1.32 m (bow), 1-2 at x = -1.16 m (stern); pitch is bow-up positive
    clean = _run(pontoon)
    parted = _run(pontoon, [{"kind": "sling_parts", "bag": bag, "at_depth_m": 150.0}])
    s = parted.summary[0]
    start = s["faults"][0]["started_s"]
    w = _window(parted, start + 2.0, start + 30.0)
    dtheta = (parted.pitch_deg[w] - clean.pitch_deg[w]).mean()
    assert np.sign(dtheta) == -x_sign and abs(dtheta) > 1.0  # the end that lost its lift drops
    mass = getattr(parted, f"gas_mass_bag{bag}_kg")
    assert mass[parted.time >= start + 0.2].max() == 0.0
    assert s["gas_lost_faults_kg"] == pytest.approx(mass[parted.time < start][-1], rel=0.05)
    _ended_cleanly(parted)


# --- F3: purge valves ---------------------------------------------------------------------------


def test_fail_closed_purge_after_breakout_rises_through_the_target(pontoon):
    clean = _run(pontoon)
    failed = _run(pontoon, [{"kind": "valve_fail_closed", "on": "breakout", "delay_s": 10.0}])
    target = pontoon.site.target_depth_m
    assert clean.depth_m.min() > target - 1.0  # the supervisor holds the target (9.8 m at worst)
    assert failed.depth_m.min() < target - 5.0  # no purge: the expanding gas carries it through (to 2.6 m)
    start = failed.summary[0]["faults"][0]["started_s"]
    purged = failed.gas_purged_kg[failed.time >= start + 2.0]  # shut within its stroke time
    assert np.ptp(purged) < 1e-6 * purged[0]
    _ended_cleanly(failed)


def test_stuck_valve_keeps_its_opening(pontoon):
    res = _run(pontoon, [{"kind": "valve_stuck", "bag": 2, "at_depth_m": 100.0}])
    start = res.summary[0]["faults"][0]["started_s"]
    w = res.time >= start + 0.2
    stuck = res.valve_opening_bag2[w]
    assert np.ptp(stuck) == 0.0
    assert np.ptp(res.valve_opening_bag1[w]) > 1e-3  # the healthy valves go on moving (by 0.01)
    _ended_cleanly(res)


def test_slow_valve_strokes_slower_by_its_factor(pontoon):
    factor, stroke = 5.0, pontoon.physical.valves.stroke_time_s
    kw = {"simulation.output_interval_s": 0.1, "simulation.duration_s": 400.0}
    clean = _run(pontoon, **kw)
    slow = _run(pontoon, [{"kind": "valve_slow", "on": "breakout", "factor": factor}], **kw)
    start = slow.summary[0]["faults"][0]["started_s"]
    w = slow.time[1:] > start + 0.1
    rate = np.abs(np.diff(slow.valve_opening_bag1)) / 0.1
    rate_clean = np.abs(np.diff(clean.valve_opening_bag1)) / 0.1
    assert rate[w].max() <= 1.0 / (stroke * factor) * (1 + 1e-9)
    assert rate_clean[w].max() > 1.0 / (stroke * factor) * 2  # the healthy valve is rate-limited at 1/T_stroke
    _ended_cleanly(slow)


def test_fail_open_valve_opens_fully(pontoon):
    res = _run(pontoon, [{"kind": "valve_fail_open", "bag": 1, "at_depth_m": 50.0, "duration_s": 5.0}])
    start = res.summary[0]["faults"][0]["started_s"]
    v = res.valve_opening_bag1
    # through its actuator: the stroke time plus a few lags
    assert v[_window(res, start + 0.5 + 5 * 0.2, start + 5.0)].min() > 0.99
    assert v[_window(res, start + 5.0 + 3.0, start + 6.0 + 3.0)].max() < 1.0  # it recovers after 5 s
    _ended_cleanly(res)


# --- F4: supply ------------------------------------------------------------------------------


def test_compressor_trip_before_breakout_ends_supply_lost(pontoon):
    res = _run(pontoon, [{"kind": "compressor_trip", "at_s": 50.0}])
    s = res.summary[0]
    assert s["termination_reason"] == "supply_lost"
    assert s["end_time_s"] == pytest.approx(50.0, abs=0.11)
    assert s["breakout_time_s"] is None
    assert s["gas_remaining_kg"] > 0.5 * pontoon.physical.supply.mass_kg  # not supply_exhausted: the gas is there
    _ended_cleanly(res)
    # a trip that ends lets the lift go on
    short = _run(pontoon, [{"kind": "compressor_trip", "at_s": 50.0, "duration_s": 60.0}])
    assert short.summary[0]["termination_reason"] == "end_time"
    assert short.summary[0]["breakout_time_s"] > 187.6


def test_compressor_trip_on_the_closed_bag_lift():
    sc = load_scenario(str(EXAMPLES / "closed-bags-10t-60m-sand.toml"))
    res = _run(sc, [{"kind": "compressor_trip", "at_s": 30.0}])
    assert res.summary[0]["termination_reason"] == "supply_lost"
    _ended_cleanly(res)


def test_blocked_injector_scales_the_inflow_by_its_factor(pontoon):
    # the choked injector flow is linear in C_d: with the demand and the aggregate limit out of
    # the way, the realised inflow at t = 0 (full reservoir) is the injector capacity x the factor
    kw = {"controller.type": "uncontrolled", "simulation.duration_s": 20.0, "actuators.max_fill_rate_m3_s": 5.0,
          "physical.supply.max_inflow_kg_s": 200.0}
    clean = _run(pontoon, **kw)
    blocked = _run(pontoon, [{"kind": "injector_blocked", "at_s": 0.0, "factor": 0.3}], **kw)
    assert blocked.fill_rate_m3_s[0] == pytest.approx(0.3 * clean.fill_rate_m3_s[0], rel=1e-9)
    assert blocked.fill_rate_m3_s.max() == pytest.approx(0.3 * clean.fill_rate_m3_s.max(), rel=0.01)
    _ended_cleanly(blocked)


def test_charge_misfire_leaves_its_gas_unreleased(pontoon):
    charges = [{"mass_kg": 40.0, "fire_time_s": 20.0, "burn_time_s": 15.0}]
    clean = _run(pontoon, **{"physical.supply.charges": charges})
    misfire = _run(pontoon, [{"kind": "charge_misfire", "charge": 1}], **{"physical.supply.charges": charges})
    # both inject at the controller's demand until breakout, so the reservoirs differ by what
    # the charge released into one of them: all of it once its burn is over
    w = _window(clean, 36.0, 150.0)
    np.testing.assert_allclose(clean.supply_gas_kg[w] - misfire.supply_gas_kg[w], 40.0, rtol=1e-6)
    assert np.diff(misfire.supply_gas_kg).max() <= 0.0  # nothing ever comes in
    s = misfire.summary[0]
    assert s["gas_remaining_kg"] == pytest.approx(misfire.supply_gas_kg[-1] + 40.0, rel=1e-9)
    _ended_cleanly(misfire)


# --- F5, F6: sensors ----------------------------------------------------------------------------


def test_dropout_is_recorded_and_the_command_held(pontoon):
    res = _run(pontoon, [{"kind": "depth_dropout", "at_s": 400.0, "duration_s": 20.0}])
    s = res.summary[0]
    assert s["sensor_dropouts"] == 200  # 20 s of 0.1 s samples
    w = _window(res, 400.0, 420.0)
    clean = _run(pontoon)
    for name in ("volume_demand_m3", "fuzzy_u"):
        assert np.ptp(res[name][w]) == 0.0  # the controller was not called: its last command holds
        assert np.ptp(clean[name][w]) > 0.0
    after = _window(res, 421.0, 440.0)
    assert np.ptp(res["volume_demand_m3"][after]) > 0.0  # and it resumes
    _ended_cleanly(res)


class _Recorder:
    """Fills at 0.05 m^3/s until breakout (then holds the gas) and records what it is given."""

    sample_time = 0.1

    def reset(self, n_runs):
        self.seen = []

    def step(self, t, m):
        self.seen.append((t, {k: float(v[0]) for k, v in m.items()}))
        fill = np.where(m["attached"] > 0.5, 0.05, 0.0)
        return np.column_stack([fill, np.zeros_like(fill)])


@pytest.fixture(scope="module")
def short(pontoon):
    return pontoon.with_values({"simulation.duration_s": 300.0, "simulation.output_interval_s": 0.1,
                                "physical.sensors.pressure_noise_pa": 0.0, "physical.sensors.pressure_resolution_pa": 0.0})


def _seen(rec, name, start, stop):
    return np.array([m[name] for t, m in rec.seen if start <= t < stop - 1e-9])


def test_sensor_faults_reach_the_controller(short):
    rec = _Recorder()
    faults = [{"kind": "depth_dropout", "at_s": 100.0, "duration_s": 5.0},
              {"kind": "pitch_bias", "at_s": 0.0, "bias_deg": 2.0},
              {"kind": "depth_bias", "at_s": 150.0, "bias_m": 1.5}]
    res = _run(short, faults, controller=rec)
    # dropout: 50 samples flagged and the depth held at its last sample
    assert int((_seen(rec, "valid", 0.0, 300.0) == 0.0).sum()) == 50 == res.summary[0]["sensor_dropouts"]
    held = _seen(rec, "depth", 100.0, 105.0)
    assert np.ptp(held) == 0.0 and held[0] == _seen(rec, "depth", 99.9, 100.0)[0]
    # biases: the reading less the truth (the states at the same instants: output every sample)
    times = np.array([t for t, _ in rec.seen])
    idx = np.rint(times / 0.1).astype(int)
    theta = np.array([m["theta"] for _, m in rec.seen])
    np.testing.assert_allclose(theta - np.radians(res.pitch_deg[idx]), math.radians(2.0), atol=1e-12)
    depth = np.array([m["depth"] for _, m in rec.seen])
    late = times >= 150.0
    np.testing.assert_allclose(depth[late] - res.depth_m[idx][late], 1.5, atol=1e-9)


def test_frozen_pitch_and_depth_spikes(short):
    rec = _Recorder()
    p, s = 0.1, 2.0
    faults = [{"kind": "pitch_frozen", "on": "breakout"},
              {"kind": "depth_spikes", "at_s": 0.0, "spike_m": s, "probability": p}]
    res = _run(short, faults, controller=rec)
    t_b = res.summary[0]["breakout_time_s"]
    frozen = _seen(rec, "theta", t_b + 0.1, 300.0)
    assert np.ptp(frozen) == 0.0 and np.ptp(_seen(rec, "q", t_b + 0.1, 300.0)) == 0.0
    assert np.ptp(np.radians(res.pitch_deg[res.time > t_b + 1.0])) > 1e-3  # the hull does pitch
    times = np.array([t for t, _ in rec.seen])
    idx = np.rint(times / 0.1).astype(int)
    error = np.array([m["depth"] for _, m in rec.seen]) - res.depth_m[idx]
    spikes = np.abs(np.abs(error) - s) < 1e-9
    assert np.all(spikes | (np.abs(error) < 1e-9))  # every sample is exact or off by +/- s
    n = len(error)
    assert abs(spikes.sum() - n * p) < 5 * math.sqrt(n * p * (1 - p))  # binomial, 5 sigma
    assert 0.3 < (error[spikes] > 0).mean() < 0.7  # both signs


def test_depth_bias_moves_the_settled_depth_by_the_bias(pontoon):
    # the controller holds the measured depth at the target, so the hull settles b shallower;
    # the lift controller's own steady-state error changes with depth (its neutral-volume model
    # is taken at the measured depth), which adds 0.55-0.6 m for |b| = 3 m: measured shifts
    # 3.55 m (b = +3) and 3.60 m (b = -3), within 25 % of b
    kw = {"simulation.duration_s": 3000.0}
    settled = _run(pontoon, **kw).depth_m[-500:].mean()
    for b in (3.0, -3.0):
        biased = _run(pontoon, [{"kind": "depth_bias", "at_s": 0.0, "bias_m": b}], **kw)
        shift = settled - biased.depth_m[-500:].mean()
        assert shift == pytest.approx(b, rel=0.25)
        _ended_cleanly(biased)


def test_pitch_bias_moves_the_equilibrium_linearly(pontoon):
    # the SMC's demand has a pitch term (k_theta e_theta and s_theta e_theta in sigma): at the hold
    # the depth error balances it, so a pitch bias b moves the settled depth in proportion to b
    # (measured: -0.367 m for +2 deg, -0.727 m for +4 deg, +0.365 m for -2 deg)
    kw = {"simulation.duration_s": 2500.0}
    settled = _run(pontoon, **kw).depth_m[-500:].mean()
    shift = {}
    for b in (2.0, 4.0, -2.0):
        res = _run(pontoon, [{"kind": "pitch_bias", "at_s": 0.0, "bias_deg": b}], **kw)
        shift[b] = res.depth_m[-500:].mean() - settled
        _ended_cleanly(res)
    assert abs(shift[2.0]) > 0.2
    assert shift[4.0] == pytest.approx(2.0 * shift[2.0], rel=0.05)
    assert shift[-2.0] == pytest.approx(-shift[2.0], rel=0.05)


# --- F7, F8 ------------------------------------------------------------------------------------


def test_current_gust_drifts_the_hull_downstream(pontoon):
    # with surge free the hull follows the current: a 0.3 m/s gust from the breakout (ramped over
    # 30 s) adds up to 0.3 m/s of drift for the rest of the run (measured: 85 % of that)
    delta, ramp = 0.3, 30.0
    clean = _run(pontoon, **{"physical.hull.surge": True})
    gust = _run(pontoon, [{"kind": "current_gust", "on": "breakout", "delta_m_s": delta, "ramp_s": ramp}],
                **{"physical.hull.surge": True})
    start = gust.summary[0]["faults"][0]["started_s"]
    most = delta * (pontoon.simulation.duration_s - start - ramp / 2)
    extra = gust.horizontal_drift_m[-1] - clean.horizontal_drift_m[-1]
    assert 0.5 * most < extra < 1.05 * most
    _ended_cleanly(gust)


def test_control_loss_freezes_every_command(pontoon):
    res = _run(pontoon, [{"kind": "control_loss", "at_depth_m": 100.0, "duration_s": 60.0}])
    start = res.summary[0]["faults"][0]["started_s"]
    w = _window(res, start + 0.2, start + 60.0)
    for j in range(1, 7):
        assert np.ptp(res[f"valve_opening_bag{j}"][w]) == 0.0
    assert np.ptp(res.gas_injected_kg[w]) == 0.0
    assert np.ptp(res.fill_rate_m3_s[w]) == 0.0
    _ended_cleanly(res)


def test_runs_with_different_faults_share_a_batch(pontoon):
    # the batch pads every run to its largest fault count; a run's numbers do not depend on its batch
    from refloat.simulation import run_batch

    sc = pontoon.with_values({"simulation.duration_s": 400.0})
    two = sc.with_values({"faults": [{"kind": "bag_leak", "bag": 2, "on": "breakout", "area_m2": 2e-3},
                                     {"kind": "depth_spikes", "at_s": 100.0, "spike_m": 1.0, "probability": 0.05}]})
    plants = [two, sc, sc.with_values({"faults": [{"kind": "control_loss", "at_s": 250.0, "duration_s": 10.0}]})]
    batch = run_batch(sc, plants, None, seeds=[3, 3, 3])
    for plant, summary in zip(plants, batch.summaries):
        alone = run_batch(plant, [plant], None, seeds=[3]).summaries[0]
        for key in ("termination_reason", "final_depth_m", "gas_lost_faults_kg", "max_abs_pitch_deg", "faults"):
            assert summary[key] == alone[key], key
    assert batch.summaries[1]["faults"] == [] and len(batch.summaries[0]["faults"]) == 2


# --- every kind ---------------------------------------------------------------------------------

_ONE_OF_EACH = {
    "bag_leak": {"bag": 2, "area_m2": 1e-3}, "bag_tear": {"bag": 2}, "sling_parts": {"bag": 6},
    "valve_stuck": {}, "valve_fail_open": {"bag": 3}, "valve_fail_closed": {}, "valve_slow": {"factor": 4.0},
    "compressor_trip": {}, "injector_blocked": {"factor": 0.5}, "depth_bias": {"bias_m": 1.0},
    "depth_drift": {"rate_m_s": 0.01}, "depth_dropout": {"duration_s": 10.0},
    "depth_spikes": {"spike_m": 1.0, "probability": 0.01}, "pitch_frozen": {}, "pitch_bias": {"bias_deg": 1.0},
    "current_gust": {"delta_m_s": 0.2}, "control_loss": {"duration_s": 20.0},
}


@pytest.mark.parametrize("kind", [k for k in FAULT_KINDS if k != "charge_misfire"])
def test_every_kind_at_every_trigger_ends_cleanly(pontoon, kind):
    sc = pontoon.with_values({"simulation.duration_s": 600.0})
    for trigger in ({"at_s": 150.0}, {"on": "breakout", "delay_s": 2.0}, {"at_depth_m": 200.0}):
        fault = {"kind": kind, **trigger, **_ONE_OF_EACH[kind]}
        res = _run(sc, [fault])
        _ended_cleanly(res)
        started = res.summary[0]["faults"][0]["started_s"]
        if started is not None and "on" in trigger:
            assert started == pytest.approx(res.summary[0]["breakout_time_s"] + 2.0)
