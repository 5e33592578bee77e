"""Physical-mode plant: invariants with written-down tolerances, events, bad input, acceptance.

The invariants drive :mod:`refloat.models.physical` directly through the solver with
hand controllers (constant commands), so they test the plant and not the controllers.
"""

import math

import numpy as np
import pytest

from refloat.errors import RefloatError
from refloat.models import physical as ph
from refloat.physics.gas import ambient_pressure
from refloat.physics.valves import orifice_mass_flow
from refloat.scenario import load_scenario
from refloat.control.plancheck import PlanError, check_plan
from refloat.solvers.numpy_loop import integrate

from conftest import assert_gas_balance

DEFINED = {"end_time", "surfaced", "resettled", "supply_exhausted"}


def _scenario(depth=250, **over):
    return load_scenario(f"velayudhan2018-{depth}m", {"mode": "physical", **over})


class _Hold:
    """Constant commands [fill_rate, purge_opening]."""

    sample_time = 0.1

    def __init__(self, fill=0.0, purge=0.0):
        self.fill, self.purge = fill, purge

    def __call__(self, t, x):
        u = np.column_stack([np.full(x.shape[0], self.fill), np.full(x.shape[0], self.purge)])
        return u, {}


def _free_state(p, depth, volume, theta=0.0):
    """A vessel released at ``depth`` with ``volume`` of gas split over the bags."""
    x = ph.initial_state(p, 1, 0.0)
    x[:, ph.DEPTH] = depth
    x[:, ph.ATTACHED] = 0.0
    x[:, ph.THETA] = theta
    x[:, -1] = -1e9  # broken out long ago: no residual suction
    d_top, _, _ = ph._bag_geometry(x, p)
    v_j = np.minimum(volume * p.bag_vmax / p.bag_vmax.sum(), p.bag_vmax)
    pres = ambient_pressure(d_top + v_j / p.bag_area, p.rho, p.gravity, p.p_atm)
    from refloat.physics.gas import gas_mass

    x[:, ph.N_FIXED:ph.N_FIXED + p.n_bags] = gas_mass(v_j, pres, p.temperature, p.molar_mass)
    return ph.update_discrete(0.0, x, p)[0]


def _run(p, x0, duration, controller=None, dt=0.1):
    model = ph.PhysicalModel(p)
    res = integrate(model, p, x0, controller or _Hold(), duration, dt, dt, ())
    assert_gas_balance(res, p.n_bags)
    return res


def _bag_volumes(states, p):
    out = []
    for x in states:
        x = x[None, :]
        d_top, _, _ = ph._bag_geometry(x, p)
        _, _, vol, pres, _, _ = ph._bag_state(x, p, d_top)
        out.append((vol[0], pres[0], d_top[0]))
    return out


def test_gas_mass_conserved_with_valves_shut():
    """Every valve shut, partial bags: sum of bag gas masses constant to 1e-9 relative."""
    sc = _scenario()
    p = ph.params_from_scenario(sc)
    x0 = _free_state(p, 150.0, 8.3)  # a little above neutral (8.06 m³): rises, bags stay partial
    res = _run(p, x0, 40.0)
    masses = res.states[0, :, ph.N_FIXED:ph.N_FIXED + p.n_bags].sum(axis=1)
    assert res.states[0, -1, ph.DEPTH] < 149.0  # it moved
    assert res.states[0, :, ph.MAX_FILL].max() < 0.99  # and no bag filled up
    np.testing.assert_allclose(masses, masses[0], rtol=1e-9)
    assert res.states[0, -1, ph.SPILLED] == 0.0
    assert res.states[0, -1, ph.SUPPLY] == pytest.approx(p.initial_supply, rel=1e-12)


def test_partial_open_bag_follows_boyle():
    """A partial open bag: p_interface V constant (isothermal Boyle) to 1e-9 along the ascent."""
    sc = _scenario()
    p = ph.params_from_scenario(sc)
    x0 = _free_state(p, 150.0, 8.3)
    res = _run(p, x0, 40.0)
    vols = _bag_volumes(res.states[0, ::100], p)
    pv = np.array([v * pr for v, pr, _ in vols])  # (n_samples, n_bags)
    np.testing.assert_allclose(pv, np.broadcast_to(pv[0], pv.shape), rtol=1e-9)
    v0, v1 = vols[0][0], vols[-1][0]
    assert np.all(v1 > v0 * 1.01)  # it did expand


def test_full_open_bag_keeps_volume_and_spills():
    """Full open bags rising: V = V_max to 1e-9; the spilled mass equals the mass lost to 1e-6."""
    sc = _scenario()
    p = ph.params_from_scenario(sc)
    x0 = _free_state(p, 150.0, float(p.capacity))
    res = _run(p, x0, 40.0)
    vols = _bag_volumes(res.states[0, ::50], p)
    for v, _, _ in vols:
        np.testing.assert_allclose(v, p.bag_vmax, rtol=1e-9)
    m = res.states[0, :, ph.N_FIXED:ph.N_FIXED + p.n_bags].sum(axis=1)
    spilled = res.states[0, -1, ph.SPILLED]
    assert spilled > 1.0
    assert m[0] - m[-1] == pytest.approx(spilled, rel=1e-6)


def test_free_ascent_terminal_speed_is_drag_balance():
    """Symmetric full bags: ascent rate = root of 1/2 rho C_D A w^2 + c_w w = B - W to 0.5 %."""
    sc = _scenario(bags={"lift_x_m": 0.0}, physical={"bag_centre_x_m": 0.0})
    p = ph.params_from_scenario(sc)
    x0 = _free_state(p, 200.0, float(p.capacity))
    res = _run(p, x0, 40.0)
    x = res.states[0, -1][None, :]
    d_top, _, _ = ph._bag_geometry(x, p)
    m, _, vol, _, _, _ = ph._bag_state(x, p, d_top)
    lift = float(ph._lift(x, p, vol, m)[0, 0])
    area = p.cd_z * p.breadth * p.length + p.cd_bag * p.bag_area.sum()
    a, b = 0.5 * p.rho * area, p.c_w
    w_term = (-b + math.sqrt(b * b + 4 * a * lift)) / (2 * a)
    ascent = -x[0, ph.W]
    assert abs(x[0, ph.THETA]) < 1e-9
    assert ascent == pytest.approx(w_term, rel=5e-3)


def test_small_angle_pitch_period():
    """No drag or damping, neutral gas: pitch period = 2 pi sqrt(I_total / K) to 0.5 %."""
    sc = _scenario(bags={"lift_x_m": 0.0},
                   physical={"bag_centre_x_m": 0.0, "hull": {"drag_heave": 0.0, "drag_bag": 0.0, "linear_damping_fraction": 0.0}})
    p = ph.params_from_scenario(sc)
    # neutral gas at 150 m, then a 1 degree pitch
    from refloat.models.paper import neutral_volume, params_from_scenario

    v_n = float(neutral_volume(150.0, params_from_scenario(sc)))
    x0 = _free_state(p, 150.0, v_n, theta=math.radians(1.0))
    res = _run(p, x0, 60.0, dt=0.05)
    theta = res.states[0, :, ph.THETA]
    t = res.time
    up = np.nonzero((theta[:-1] < 0) & (theta[1:] >= 0))[0]
    crossings = t[up] - theta[up] * (t[up + 1] - t[up]) / (theta[up + 1] - theta[up])
    period = np.mean(np.diff(crossings))
    x = x0
    d_top, _, _ = ph._bag_geometry(x, p)
    m, _, vol, pres, _, _ = ph._bag_state(x, p, d_top)
    f_bag = p.gravity * (p.rho * vol - m)
    rg = p.rho * p.gravity
    # metacentric restoring of the bags above CO, less the Boyle moment: a bag at x_j rises by
    # x_j theta and grows by rho g V_j / (p_j + rho g V_j / A) per metre (exact d/dz of G4)
    k = -float((p.bag_z * f_bag).sum()) - float((rg * rg * vol * p.bag_x**2 / (pres + rg * vol / p.bag_area)).sum())
    inertia = p.inertia + p.i_ay + float((m * (p.bag_x**2 + p.bag_z**2)).sum())
    assert period == pytest.approx(2 * math.pi * math.sqrt(inertia / k), rel=5e-3)


@pytest.mark.parametrize("ratio, n", [(0.6, 1.0), (1.5, 2.0)])
def test_constant_uplift_breakout_time(ratio, n):
    """Held gas, constant uplift S: breakout after t_ref (S_ref/S)^n, to one step (0.1 s)."""
    sc = _scenario(physical={"seabed": {"breakout_exponent": n, "release_time_constant_s": 0.0}})
    p = ph.params_from_scenario(sc)
    from refloat.models.paper import neutral_volume, params_from_scenario

    pp = params_from_scenario(sc)
    volume = float(neutral_volume(p.water_depth, pp, ratio * p.s_ref))
    x0 = ph.initial_state(p, 1, volume)
    x0 = ph.update_discrete(0.0, x0, p)[0]
    x = x0[None, 0]
    d_top, _, _ = ph._bag_geometry(x, p)
    m, _, vol, _, _, _ = ph._bag_state(x, p, d_top)
    s = float(ph._lift(x, p, vol, m)[0, 0])
    expected = p.t_ref * (p.s_ref / s) ** n
    res = _run(p, x0, expected + 5.0)
    assert res.breakout_time[0] == pytest.approx(expected, abs=0.11)


def test_immediate_breakout_above_threshold():
    """Uplift above 2 k_p G (k_p = 0.1 so that the bags can hold it): breakout at the first step."""
    sc = _scenario(seabed={"breakout_factor": 0.1})
    p = ph.params_from_scenario(sc)
    from refloat.models.paper import neutral_volume, params_from_scenario

    volume = float(neutral_volume(p.water_depth, params_from_scenario(sc), 2.05 * p.s_ref))
    x0 = ph.initial_state(p, 1, min(volume, float(p.capacity)))
    res = _run(p, x0, 1.0)
    assert res.breakout_time[0] == pytest.approx(0.1)


def test_orifice_flow_both_regimes_closed_form():
    """Orifice law against the closed forms V3 (subsonic) and V4 (choked), to 1e-12."""
    cd, area, temp, molar, gamma = 0.65, 0.0314, 283.0, 0.028965, 1.4
    r_s = 8.314462618 / molar
    p_up = 3.0e6
    for r in (0.95, 0.7):
        expected = cd * area * p_up * math.sqrt(2 * gamma / ((gamma - 1) * r_s * temp)) * math.sqrt(
            r ** (2 / gamma) - r ** ((gamma + 1) / gamma))
        assert float(orifice_mass_flow(p_up, r * p_up, area, cd, temp, molar, gamma)) == pytest.approx(expected, rel=1e-12)
    choked = cd * area * p_up * math.sqrt(gamma / (r_s * temp)) * (2 / (gamma + 1)) ** ((gamma + 1) / (2 * (gamma - 1)))
    for r in (0.5, 0.2):
        assert float(orifice_mass_flow(p_up, r * p_up, area, cd, temp, molar, gamma)) == pytest.approx(choked, rel=1e-12)


def test_purge_flow_in_the_plant_is_the_small_dp_orifice():
    """A full open bag, valve open: purge = C_d A sqrt(2 rho_g dp), dp = (rho - rho_g) g h, to 1 %."""
    sc = _scenario()
    p = ph.params_from_scenario(sc)
    x = _free_state(p, 100.0, float(p.capacity))
    x[:, ph.N_FIXED + p.n_bags:ph.N_FIXED + 2 * p.n_bags] = 1.0
    f = ph.flows(x, np.array([[0.0, 1.0]]), p)
    d_top, _, _ = ph._bag_geometry(x, p)
    _, _, vol, _, rho_g, _ = ph._bag_state(x, p, d_top)
    dp = (p.rho - rho_g) * p.gravity * vol / p.bag_area
    expected = (p.valve_cd * p.valve_area * np.sqrt(2 * rho_g * dp)).sum()
    assert float(f["purge_kg_s"][0]) == pytest.approx(float(expected), rel=1e-2)


def test_supply_exhausted_is_a_defined_end():
    """A supply smaller than the breakout needs: refused before the run; forced, it ends as supply_exhausted."""
    from refloat.simulation import run_scenario

    sc = _scenario(physical={"supply": {"mass_kg": 150.0}}, simulation={"duration_s": 400.0})
    with pytest.raises(PlanError, match="^physical.supply.mass_kg"):
        run_scenario(sc)
    res = run_scenario(sc, force=True)
    assert res.summary["termination_reason"] == "supply_exhausted"
    # what is left sits at the bag pressure and cannot flow: 150 kg x 26.2 / 200 bar ~ 19.6 kg
    assert res.summary["gas_remaining_kg"] == pytest.approx(150.0 * 26.2 / 200.0, rel=0.02)


def test_bags_too_small_reported_and_run_defined():
    """Four bags cannot hold the breakout gas: error names bags.count; forced, the run still ends defined, no NaN."""
    from refloat.simulation import run_scenario

    sc = _scenario(bags={"count": 4}, simulation={"duration_s": 300.0})
    with pytest.raises(RefloatError, match=r"^bags.count: 4 bags hold 7\.\d\d m³"):
        run_scenario(sc)
    res = run_scenario(sc, force=True)
    assert res.summary["termination_reason"] in DEFINED
    assert res.summary["breakout_time_s"] is None
    assert np.isfinite(res.simulation.states[..., ph.CONTINUOUS]).all()


def test_valves_that_cannot_purge_warned():
    """1 cm purge valves: the plan check names physical.valves.diameter_m."""
    sc = _scenario(physical={"valves": {"diameter_m": 0.01}})
    fields = [e.field for e in check_plan(sc).errors]
    assert "physical.valves.diameter_m" in fields


def test_packaged_scenarios_pass_the_plan_check():
    for d in (250, 300, 350):
        report = check_plan(_scenario(d))
        assert report.errors == []


def test_run_independent_of_batch():
    """Sensor noise and currents are drawn per run seed: a run's result does not depend on its batch."""
    from refloat.simulation import run_batch

    sc = _scenario(simulation={"duration_s": 30.0},
                   physical={"current": {"speed_m_s": 0.1, "speed_sigma_m_s": 0.05}})
    both = run_batch(sc, [sc, sc], "supervisor", seeds=[3, 7])
    alone = run_batch(sc, [sc], "supervisor", seeds=[7])
    np.testing.assert_array_equal(both.simulation.states[1], alone.simulation.states[0])
    assert not np.array_equal(both.simulation.states[0], both.simulation.states[1])


def test_counter_normals_are_standard():
    keys = ph.seed_keys(range(2000))
    z = np.concatenate([ph.counter_normals(keys, 1, k, 3).ravel() for k in range(20)])
    assert abs(z.mean()) < 0.02 and abs(z.std() - 1.0) < 0.02


def test_uncontrolled_baseline_is_unsafe():
    """Inflate to breakout and hold: the ascent exceeds 0.6 m/s or it broaches."""
    from refloat.apps.compare import verdict
    from refloat.simulation import run_scenario

    sc = _scenario(simulation={"duration_s": 700.0})
    s = run_scenario(sc, "uncontrolled").summary
    assert s["max_ascent_rate_m_s"] > 0.6 or s["termination_reason"] == "surfaced"
    assert verdict(s, sc).startswith("UNSAFE")


@pytest.mark.slow
@pytest.mark.parametrize("depth", [250, 300, 350])
def test_physical_acceptance(depth):
    """The supervisor through the hardware: no broaching, < 0.6 m/s, < 15 deg, target reached and held."""
    from refloat.simulation import run_scenario

    s = run_scenario(_scenario(depth)).summary
    assert s["termination_reason"] == "end_time"
    assert s["overshoot_m"] <= 0.5
    assert s["max_ascent_rate_m_s"] < 0.6
    assert s["max_abs_pitch_deg"] < 15.0
    assert s["time_to_target_s"] is not None
    for key in ("gas_injected_kg", "gas_vented_kg", "gas_remaining_kg", "max_bag_fill_fraction", "horizontal_drift_m"):
        assert s[key] is not None and math.isfinite(s[key])


def test_fused_open_bag_state_matches_the_physics_functions():
    """The right-hand side's fused open-bag formulas equal the library functions to 1e-12."""
    from refloat.physics import bags as bp
    from refloat.physics.valves import open_bag_valve_pressures

    sc = _scenario()
    p = ph.params_from_scenario(sc)
    rng = np.random.default_rng(1)
    x = np.repeat(ph.initial_state(p, 1, 0.0), 50, axis=0)
    x[:, ph.DEPTH] = rng.uniform(5, 300, 50)
    x[:, ph.THETA] = rng.uniform(-0.2, 0.2, 50)
    x[:, ph.N_FIXED:ph.N_FIXED + p.n_bags] = rng.uniform(0, 120, (50, p.n_bags))
    d_top, _, _ = ph._bag_geometry(x, p)
    m, _, vol, pres, rho_g, p_top, zrt, (p_up, p_dn) = ph._open_bags_fast(x, p, d_top)
    m_ref = x[:, ph.N_FIXED:ph.N_FIXED + p.n_bags]
    v_ref, m_ret, _ = bp.open_bag_spill(m_ref, d_top, p.bag_area, p.bag_vmax, p.temperature, p.molar_mass)
    assert np.all(vol <= p.bag_vmax) and (vol == p.bag_vmax).any() and (vol < p.bag_vmax).any()
    np.testing.assert_allclose(vol, v_ref, rtol=1e-12)
    pr_ref = bp.open_bag_pressure(v_ref, d_top, p.bag_area)
    np.testing.assert_allclose(pres, pr_ref, rtol=1e-12)
    up_ref, dn_ref = open_bag_valve_pressures(pr_ref, rho_g, v_ref / p.bag_area, d_top)
    np.testing.assert_allclose(p_up, up_ref, rtol=1e-12)
    np.testing.assert_allclose(p_dn, dn_ref, rtol=1e-12)
    full = bp.open_bag_full_mass(d_top, p.bag_area, p.bag_vmax, p.temperature, p.molar_mass)
    np.testing.assert_allclose((p_top + p.rho * p.gravity * p.bag_vmax / p.bag_area) * p.bag_vmax / zrt, full,
                               rtol=1e-12)


def test_batch_of_different_plants():
    """Plants differing in k_p and water temperature run in one batch, each as it would alone."""
    from refloat.simulation import run_batch

    a = _scenario(simulation={"duration_s": 20.0})
    b = _scenario(simulation={"duration_s": 20.0}, seabed={"breakout_factor": 0.2}, site={"water_temperature_k": 278.0})
    both = run_batch(a, [a, b], "supervisor", seeds=[0, 0])
    alone = run_batch(a, [b], "supervisor", seeds=[0])
    np.testing.assert_allclose(both.simulation.states[1], alone.simulation.states[0], rtol=1e-12, atol=1e-12)
    assert not np.allclose(both.simulation.states[0], both.simulation.states[1])


def _valve_overpressure(x, p):
    """Gas pressure at the top-mounted valves less the water pressure there (V1), per bag [Pa]."""
    x = x[None, :]
    d_top, _, _ = ph._bag_geometry(x, p)
    _, _, vol, pres, rho_g, h = ph._bag_state(x, p, d_top)
    return (pres - rho_g * p.gravity * h - ambient_pressure(d_top, p.rho, p.gravity, p.p_atm))[0], vol[0]


def test_closed_bags_relieve_at_the_set_overpressure():
    """Full closed bags rising, valves shut, relief set above rho g H: the bags stay full, the relief
    vents the expansion, and the overpressure at the valve stays within set + band (+ 1 Pa)."""
    sc = _scenario(bags={"kind": "closed"}, physical={"valves": {"relief_set_pa": 25_000.0}})
    p = ph.params_from_scenario(sc)
    assert p.any_closed and not p.all_open
    x0 = _free_state(p, 150.0, float(p.capacity))
    res = _run(p, x0, 40.0)
    assert res.states[0, -1, ph.DEPTH] < 140.0  # it rose
    assert res.states[0, -1, ph.RELIEVED] > 1.0  # relieved gas, counted apart from spill
    assert res.states[0, -1, ph.SPILLED] == 0.0
    m = res.states[0, :, ph.N_FIXED:ph.N_FIXED + p.n_bags].sum(axis=1)
    assert m[0] - m[-1] == pytest.approx(res.states[0, -1, ph.RELIEVED], rel=1e-12)
    for x in res.states[0, 50::50]:
        over, vol = _valve_overpressure(x, p)
        np.testing.assert_allclose(vol, p.bag_vmax, rtol=1e-12)
        assert np.all(over <= p.relief_set + p.relief_band + 1.0)


def test_slack_closed_bag_never_relieves_and_a_low_set_point_vents_to_its_column():
    """An empty or slack closed bag has no overpressure at its top valve, so nothing is relieved
    (the centroid pressure of the old model relieved gas that never existed). With the set point
    below rho g H a tall bag vents until its gas column gives (rho - rho_g) g h <= set + band."""
    sc = _scenario(bags={"kind": "closed"})  # 1.8 m bags: rho g H = 18.1 kPa > 10 kPa + 2 kPa band
    p = ph.params_from_scenario(sc)
    x0 = _free_state(p, 200.0, 0.3 * float(p.capacity))  # slack: h = 0.54 m, 5.3 kPa
    x0[:, ph.ATTACHED] = 1.0  # held: depth fixed
    res = _run(p, x0, 20.0)
    assert res.states[0, -1, ph.RELIEVED] == 0.0
    x1 = _free_state(p, 200.0, float(p.capacity))
    x1[:, ph.ATTACHED] = 1.0
    res = _run(p, x1, 200.0)
    over, vol = _valve_overpressure(res.states[0, -1], p)
    assert res.states[0, -1, ph.RELIEVED] > 1.0
    assert np.all(over <= p.relief_set + p.relief_band + 1.0) and np.all(over >= p.relief_set - 1.0)
    assert np.all(vol < p.bag_vmax)


def test_generator_charge_feeds_the_supply():
    """A 300 kg charge burning 15 s into the plenum: reservoir + injected + unburnt = 100 + 300 kg."""
    sc = _scenario(physical={"supply": {"mass_kg": 100.0, "charges": [{"mass_kg": 300.0, "burn_time_s": 15.0,
                                                                         "fire_time_s": 5.0}]}})
    p = ph.params_from_scenario(sc)
    x0 = ph.update_discrete(0.0, ph.initial_state(p, 1, 0.0), p)[0]
    res = _run(p, x0, 60.0, _Hold(fill=0.1))
    st = res.states[0]
    from refloat.physics.supply import generator_mass_released

    unburnt = 300.0 - generator_mass_released(res.time, 5.0, 15.0, 300.0)
    total = st[:, ph.SUPPLY] + st[:, ph.INJECTED] + unburnt
    # exact after the burn; during it RK4 sees the switch at t_fire one stage early
    # (k4 of the step ending at t_fire): at most m_c / t_burn * dt / 6 = 0.33 kg
    assert total[-1] == pytest.approx(400.0, rel=1e-9)
    assert np.all(np.abs(total - 400.0) <= 300.0 / 15.0 * 0.1 / 6.0 + 1e-9)
    assert st[-1, ph.INJECTED] > 150.0


def test_surge_and_current_drift():
    """Surge on with a 0.3 m/s current: the hull drifts with the current while it rises, finite states."""
    sc = _scenario(physical={"hull": {"surge": True}, "current": {"speed_m_s": 0.3}})
    p = ph.params_from_scenario(sc)
    x0 = _free_state(p, 150.0, 8.6)
    res = _run(p, x0, 60.0)
    st = res.states[0]
    assert np.isfinite(st[:, ph.CONTINUOUS]).all()
    assert st[-1, ph.DRIFT] > 5.0 and st[-1, ph.DEPTH] < 149.0


def test_fast_paths_match_the_physics_functions():
    """Fused purge flow and the no-root cross-flow drag equal the library functions to 1e-12."""
    from refloat.physics.drag import crossflow_drag

    sc = _scenario()
    p = ph.params_from_scenario(sc)
    rng = np.random.default_rng(2)
    p_dn = rng.uniform(1e5, 4e6, (40, 6))
    p_up = p_dn * rng.uniform(1.0, 2.5, (40, 6))  # both regimes and zero overpressure
    p_up[0] = p_dn[0]
    a = rng.uniform(0, 1, (40, 6))
    ref = orifice_mass_flow(p_up, p_dn, a * p.valve_area, p.valve_cd, p.temperature, p.molar_mass, p.gamma)
    np.testing.assert_allclose(ph._purge_flow_fast(p_up, p_dn, a, p.temperature, p), ref, rtol=1e-12, atol=1e-300)
    w = rng.uniform(-1, 1, (40, 1))
    q = rng.uniform(-0.05, 0.05, (40, 1))
    x = np.zeros((40, len(ph.state_names(6))))
    x[:, ph.W], x[:, ph.Q], x[:, ph.ATTACHED] = w[:, 0], q[:, 0], 0.0
    x[:, ph.DEPTH] = 100.0
    x[:, ph.N_FIXED:ph.N_FIXED + 6] = 30.0
    x[:, -1] = -1e9
    u = np.zeros((40, 2))
    zd, md = crossflow_drag(w, q, p.breadth, p.length, p.cd_z, p.rho)
    # the rhs uses the direct branch when no run has a zero-velocity point on the hull
    keep = np.abs(w[:, 0]) >= np.abs(q[:, 0]) * 3.0
    k_d = 0.5 * p.rho * p.cd_z * p.breadth
    zf = -k_d * np.sign(w) * (w * w * p.length + q * q * p.length**3 / 12.0)
    mf = k_d * (-np.abs(w) * q * p.length**3 / 6.0)
    np.testing.assert_allclose(zf[keep], zd[keep], rtol=1e-12)
    np.testing.assert_allclose(mf[keep], md[keep], rtol=1e-12)
    assert np.isfinite(ph.rhs(0.0, x, u, p)).all()


def test_batch_with_varied_sensor_noise():
    """Sensor noise varied per plant (Monte Carlo): measurements stay one per run."""
    from refloat.simulation import run_batch

    a = _scenario(simulation={"duration_s": 5.0})
    b = _scenario(simulation={"duration_s": 5.0}, physical={"sensors": {"pressure_noise_pa": 500.0}})
    res = run_batch(a, [a, b], "supervisor", seeds=[0, 0])
    assert res.simulation.states.shape[0] == 2 and np.isfinite(res.simulation.states[..., ph.CONTINUOUS]).all()


RUNAWAY = __import__("pathlib").Path(__file__).parent / "data" / "pitch-runaway.toml"


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_pitch_runaway_ends_surfaced_with_the_bag_and_a_full_summary(backend):
    """Bags spread over a long hull near the surface, uncontrolled: the bow bag pierces the surface.
    The run ends 'surfaced' (not 'diverged'), names bag 1 and the time, and every summary value is
    defined; the bow bag's top is at z <= 0 and was below it one step before."""
    pytest.importorskip("numba") if backend == "numba" else None
    from refloat.simulation import run_scenario

    sc = load_scenario(RUNAWAY, {"simulation": {"backend": backend, "duration_s": 40.0}})
    res = run_scenario(sc, force=True)  # the plan check refuses this layout: it is the runaway
    assert "pitch" in [e.check for e in res.plan.errors]
    s = res.summaries[0]
    assert s["termination_reason"] == "surfaced"
    assert s["surfaced_part"] == "bag 1"
    assert s["surfaced_time_s"] == pytest.approx(s["end_time_s"]) and 5.0 < s["end_time_s"] < 40.0
    assert s["max_abs_pitch_deg"] > 15.0  # it was a pitch runaway
    p = res.params
    x_end = res.simulation.states[0, -1][None, :]
    d_top, _, _ = ph._bag_geometry(x_end, p)
    assert d_top[0, 0] <= 0.0 and d_top[0, 0] == d_top[0].min()
    for key in ("gas_injected_kg", "gas_in_bags_kg", "gas_balance_error_kg", "max_ascent_rate_m_s", "final_depth_m"):
        assert s[key] is not None and math.isfinite(s[key])


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_paper_mode_pitch_runaway_ends_surfaced_at_the_bags(backend):
    """Paper mode, centre of lift 2 m forward on the same hull: the lumped bags reach z = 0 first."""
    pytest.importorskip("numba") if backend == "numba" else None
    from refloat.simulation import run_scenario

    sc = load_scenario(RUNAWAY, {"mode": "paper", "bags": {"lift_x_m": 2.0, "count": 8, "diameter_m": 2.0,
                                                           "length_m": 3.0}, "simulation": {"backend": backend}})
    s = run_scenario(sc, force=True).summaries[0]  # refused by the plan check (jolt, pitch): run anyway
    assert s["termination_reason"] == "surfaced" and s["surfaced_part"] == "bags"
    assert s["max_abs_pitch_deg"] > 15.0 and s["surfaced_time_s"] == pytest.approx(s["end_time_s"])


@pytest.mark.slow
@pytest.mark.parametrize("bags", [{"kind": "closed", "shape": "horizontal_cylinder", "diameter_m": 1.2,
                                   "length_m": 2.0},
                                  {"shape": "parachute", "diameter_m": 1.6, "length_m": 1.9}])
def test_shaped_bags_lift_and_conserve_gas(bags):
    """The paper pontoon on horizontal closed cylinders or parachutes of about the same volume:
    it breaks out and rises; the hook asserts the gas balance at the end."""
    from refloat.simulation import run_scenario

    sc = _scenario(bags=bags, simulation={"duration_s": 260.0},
                   physical={"valves": {"relief_set_pa": 15_000.0}})
    res = run_scenario(sc)
    s = res.summaries[0]
    assert s["breakout_time_s"] is not None
    assert res.simulation.states[0, :, ph.DEPTH].min() < 245.0
    assert abs(s["gas_balance_error_kg"]) <= 1e-9 * s["gas_injected_kg"]


EXAMPLE = __import__("pathlib").Path(__file__).parents[1] / "examples" / "lifts" / "closed-bags-10t-60m-sand.toml"


def test_mud_preset_is_the_one_soil_table():
    """seabed.soil = "mud" resolves k_p to the midpoint of the single table (1.0-1.5 -> 1.25)."""
    from refloat.physics.seabed import SOILS, soil_kp
    assert SOILS["mud"] == (1.0, 1.5)
    sc = load_scenario(EXAMPLE, {"seabed": {"soil": "mud"}})
    assert sc.seabed.breakout_factor == pytest.approx(1.25, rel=1e-15) == soil_kp("mud")
    assert sc.required_lift_force_n == pytest.approx(2.25 * sc.wet_weight_n, rel=1e-12)


@pytest.mark.parametrize("current, field", [({"speed_m_s": 0.3, "direction_deg": 45.0}, "direction_deg"),
                                            ({"speed_m_s": 0.3, "direction_deg": 90.0}, "direction_deg"),
                                            ({"speed_m_s": 0.3, "direction_sigma_deg": 5.0}, "direction_sigma_deg")])
def test_oblique_current_is_refused_with_one_line(current, field):
    from refloat.errors import ScenarioError

    with pytest.raises(ScenarioError) as exc:
        load_scenario(EXAMPLE, {"physical": {"current": current}})
    assert len(exc.value.problems) == 1
    line = exc.value.problems[0]
    assert line.startswith(f"physical.current.{field}:") and "\n" not in line and "cannot represent" in line


def test_along_hull_currents_are_accepted():
    for direction in (0.0, 180.0, -180.0, 360.0):
        sc = load_scenario(EXAMPLE, {"physical": {"current": {"speed_m_s": 0.3, "direction_deg": direction}}})
        assert sc.physical.current.speed_m_s == 0.3


def test_bag_shape_validation_names_the_field():
    from refloat.errors import ScenarioError

    for bags, word in (({"shape": "horizontal_cylinder", "kind": "open"}, "closed"),
                       ({"shape": "parachute", "kind": "closed"}, "open"),
                       ({"shape": "parachute", "kind": "open", "diameter_m": 3.0, "length_m": 1.0}, "length_m")):
        with pytest.raises(ScenarioError) as exc:
            load_scenario(EXAMPLE, {"bags": bags})
        assert exc.value.problems[0].startswith("bags:") and word in exc.value.problems[0]


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


class _Schedule:
    """Fill for the first half of the run, then the purge valve opens (commands held per sample)."""

    sample_time = 0.1

    def __init__(self, fill, purge, t_switch):
        self.fill, self.purge, self.t_switch = fill, purge, t_switch

    def __call__(self, t, x):
        on = t < self.t_switch
        u = np.column_stack([np.full(x.shape[0], self.fill if on else 0.0),
                             np.full(x.shape[0], 0.0 if on else self.purge)])
        return u, {}


@settings(max_examples=6, deadline=None)
@given(depth=st.floats(15.0, 400.0), fill=st.floats(0.02, 0.3), purge=st.floats(0.0, 1.0),
       relief_set=st.floats(3_000.0, 30_000.0), length=st.floats(0.8, 3.0))
def test_single_closed_bag_plant_conserves_gas(depth, fill, purge, relief_set, length):
    """One closed bag on a hull held at a random depth, filled past full (slack -> full -> relieving
    when its column overpressure reaches the set point), then purged: through the plant's right-hand
    side, RK4 and every discrete projection, no gas is created or destroyed (1e-9 relative)."""
    sc = _scenario(site={"water_depth_m": depth + 1.0, "target_depth_m": 0.5},
                   physical={"bags": [{"x_m": 0.0, "kind": "closed", "length_m": length}],
                             "valves": {"relief_set_pa": relief_set},
                             "supply": {"mass_kg": 5_000.0, "distribution": "equal"}},  # keeps feeding a full bag
                   seabed={"breakout_factor": 2.0, "breakout_time_s": 1e6})
    p = ph.params_from_scenario(sc)
    x0 = ph.update_discrete(0.0, ph.initial_state(p, 1, 0.0), p)[0]
    res = _run(p, x0, 35.0, _Schedule(fill, purge, 25.0))  # _run asserts the balance
    st_ = res.states[0]
    assert st_[:, ph.ATTACHED].min() == 1.0  # held: the depth is the drawn one
    if fill * 25.0 > 1.2 * float(p.capacity):  # enough gas at local pressure to fill it
        column = p.rho * p.gravity * float(p.bag_len[0])  # overpressure of a full bag at its top valve
        if relief_set > column:
            assert st_[:, ph.MAX_FILL].max() == pytest.approx(1.0, rel=1e-12)  # it went full
        assert st_[-1, ph.RELIEVED] > 0.0  # and relieved (full, or slack with a set point below rho g H)


def test_the_gas_balance_hook_is_active_and_catches_created_gas():
    """The conftest hook wraps physical_metrics for every run: a run counts, and a result whose
    bags hold 1 g more than was injected is refused."""
    import conftest
    from refloat.simulation import run_scenario

    before = conftest.GAS_BALANCE_CHECKS["runs"]
    res = run_scenario(_scenario(simulation={"duration_s": 2.0}))
    assert conftest.GAS_BALANCE_CHECKS["runs"] == before + 1
    assert ph.physical_metrics.__name__ == "checked"  # the fixture's wrapper is in place
    sim = res.simulation
    sim.states[:, -1, ph.N_FIXED] += 1e-3  # 1 g of gas from nowhere
    with pytest.raises(AssertionError, match="gas mass balance broken"):
        ph.physical_metrics(sim, res.scenario, res.params)
