"""The one closed loop: zero-order hold, the Python-controller loop against the compiled one,
every controller kind, and the announcement of a first compile."""

from __future__ import annotations

import logging
from dataclasses import replace

import numba
import numpy as np
import pytest

from refloat._jit import announce_compile
from refloat.control.supervisor import build_controller
from refloat.models import paper
from refloat.scenario.io import load_scenario
from refloat.simulation import paper_batch, run_batch
from refloat.solvers import closed_loop
from refloat.solvers.closed_loop import make_closed_loop


@pytest.fixture
def plant():
    return paper.params_from_scenario(load_scenario("velayudhan2018-250m"))


class _Ramp:
    """Commands fill rate ``c * j`` at its j-th sample, purge shut."""

    def __init__(self, c, sample_time):
        self.c, self.sample_time = c, sample_time

    def reset(self, n_runs):
        self.j = 0

    def step(self, t, m):
        u = np.zeros((m["depth"].shape[0], 2))
        u[:, 0] = self.c * self.j
        self.j += 1
        return u


def test_commands_are_held_between_samples(plant):
    """On the seabed dV/dt is the commanded fill alone, so V after n samples of a ramp held for T
    each is c T n (n - 1) / 2 (RK4 integrates a constant rate exactly; only rounding is left)."""
    c, T, dt = 1e-3, 0.2, 0.05
    x0 = paper.initial_state(plant, 1)
    p = replace(plant, k_p=1e6)  # held on the seabed for the whole test
    res = make_closed_loop(paper.PLANT).run_python(paper_batch(paper.records([p]), x0), _Ramp(c, T), 4.0, dt, T)
    n = np.arange(res.time.size)
    np.testing.assert_allclose(res.states[0, :, paper.VOLUME], c * T * n * (n - 1) / 2, rtol=1e-12, atol=1e-15)
    # the logged fill rate is the command in force at each output time (the last slot, after the end, is 0)
    np.testing.assert_array_equal(res.signals["fill_rate"][0, :-1], c * n[:-1])
    assert res.termination_reason[0] == "end_time" and np.isnan(res.breakout_time[0])


@pytest.mark.parametrize("kind", ["supervisor", "smc"])
def test_the_python_loop_gives_the_compiled_loops_trajectory(short_scenario, kind):
    """The built-in controller object, stepped from Python between control intervals of the
    compiled plant, gives the compiled loop's trajectory to the last bit."""
    compiled_run = run_batch(short_scenario, [short_scenario], kind).simulation
    ctrl = build_controller(short_scenario, paper.params_from_scenario(short_scenario), kind)
    python_run = run_batch(short_scenario, [short_scenario], ctrl).simulation
    np.testing.assert_array_equal(python_run.states, compiled_run.states)
    for name in compiled_run.signals:
        np.testing.assert_array_equal(python_run.signals[name], compiled_run.signals[name], err_msg=name)
    assert python_run.breakout_time[0] == compiled_run.breakout_time[0]
    for name, value in compiled_run.extrema.items():
        np.testing.assert_array_equal(python_run.extrema[name], value, err_msg=name)


class _Uncontrolled:
    """Fill at the maximum rate while the hull is held, then hold the gas: written in numpy."""

    sample_time = 0.1

    def __init__(self, max_fill):
        self.max_fill = max_fill

    def reset(self, n_runs):
        pass

    def step(self, t, m):
        fill = np.where(m["attached"] > 0.5, self.max_fill, 0.0)
        return np.column_stack([fill, np.zeros_like(fill)])


def test_a_numpy_controller_equal_to_a_built_in_kind_gives_its_trajectory(short_scenario):
    built_in = run_batch(short_scenario, [short_scenario] * 2, "uncontrolled")
    mine = run_batch(short_scenario, [short_scenario] * 2, _Uncontrolled(short_scenario.actuators.max_fill_rate_m3_s))
    assert mine.controller == "_Uncontrolled"
    np.testing.assert_array_equal(mine.simulation.states, built_in.simulation.states)
    assert [s["termination_reason"] for s in mine.summaries] == [s["termination_reason"] for s in built_in.summaries]


def test_pid_kind_purges_after_breakout_only(short_scenario):
    """The PID baseline fills at the limit until breakout, then only opens the purge valve."""
    res = run_batch(short_scenario, [short_scenario], "pid").simulation
    t_b = res.breakout_time[0]
    fill, purge = res.signals["fill_rate"][0], res.signals["purge_rate"][0]
    before, after = res.time < t_b - 0.5, res.time > t_b + 0.5
    assert np.all(fill[before] == short_scenario.actuators.max_fill_rate_m3_s) and np.all(purge[before] == 0.0)
    assert np.all(fill[after] == 0.0) and purge[after].max() > 0.0


def test_lookup_table_supervisor_follows_the_exact_one(short_scenario):
    exact = run_batch(short_scenario, [short_scenario]).summaries[0]
    table = load_scenario("velayudhan2018-250m", {"simulation": {"duration_s": 160.0},
                                                  "controller": {"supervisor": {"lookup_table_points": 101}}})
    approx = run_batch(table, [table]).summaries[0]
    assert approx["breakout_time_s"] == exact["breakout_time_s"]
    # the table's interpolation error (~1e-3 of the output) moves the peaks by a few per cent at most
    assert approx["max_ascent_rate_m_s"] == pytest.approx(exact["max_ascent_rate_m_s"], rel=0.05)


def test_batch_runs_are_independent(short_scenario):
    """A run's trajectory does not depend on the other runs of its batch (threads share nothing)."""
    plants = [load_scenario("velayudhan2018-250m", {"simulation": {"duration_s": 160.0},
                                                    "seabed": {"breakout_factor": k}}) for k in (0.2, 0.3, 0.4)]
    batch = run_batch(short_scenario, plants).simulation
    alone = run_batch(short_scenario, plants[1:2]).simulation
    np.testing.assert_array_equal(batch.states[1], alone.states[0])


def test_first_compile_is_announced_and_a_compiled_call_is_not(caplog):
    fresh = numba.njit(lambda x: x + 1.0)  # not cached: every session compiles it
    other = numba.njit(lambda x: x - 1.0)

    with caplog.at_level(logging.WARNING, logger="refloat"):
        with announce_compile([fresh], closed_loop.COMPILE_NOTICE, "a test"):
            other(1.0)  # another dispatcher's compile is not announced
            fresh(1.0)
        assert len(caplog.records) == 1 and "compiling the closed loop for a test" in caplog.records[0].message
        caplog.clear()
        with announce_compile([fresh], closed_loop.COMPILE_NOTICE, "a test"):
            fresh(2.0)
        assert not caplog.records


def test_another_lift_or_supervisor_form_does_not_recompile():
    """Records have one dtype and the packed fuzzy system one type, so a new plant, a lookup
    table instead of the exact supervisor, or another controller kind reuse the compiled loop."""
    from refloat.control.supervisor import LIFT

    loop = make_closed_loop(paper.PLANT, LIFT)
    scenarios = [
        load_scenario("velayudhan2018-250m", {"simulation": {"duration_s": 20.0}}),
        load_scenario("velayudhan2018-350m", {"simulation": {"duration_s": 20.0}, "vessel": {"mass_kg": 9200.0}}),
        load_scenario("velayudhan2018-250m", {"simulation": {"duration_s": 20.0},
                                              "controller": {"supervisor": {"lookup_table_points": 33}}}),
    ]
    for sc in scenarios:
        run_batch(sc, [sc])
    run_batch(scenarios[0], [scenarios[0]], "pid")
    assert len(loop.signatures) == 1


@pytest.mark.slow
def test_a_new_process_loads_the_loop_from_the_disk_cache(tmp_path):
    """After one process has compiled the loop, another one runs without compiling (no notice)."""
    import subprocess
    import sys

    script = ("from refloat.scenario.io import load_scenario; from refloat.simulation import run_scenario; "
              "run_scenario(load_scenario('velayudhan2018-250m', {'simulation': {'duration_s': 5.0}}))")
    first = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr
    second = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=600)
    assert second.returncode == 0, second.stderr
    assert "compiling the closed loop" not in second.stderr


class _Incomplete:
    sample_time = 0.1

    def step(self, t, m):
        return np.zeros((1, 2))


class _OffGrid(_Uncontrolled):
    sample_time = 0.15  # not a multiple of the 0.1 s step


class _WrongShape(_Uncontrolled):
    def step(self, t, m):
        return np.zeros(5)


@pytest.mark.parametrize(("controller", "message"), [
    (_Incomplete(), "controller: a _Incomplete has no reset; a controller needs sample_time"),
    (_OffGrid(0.1), "controller sample_time: 0.15 s is not a whole number of integration steps of 0.1 s"),
    (_WrongShape(0.1), r"controller: step returned shape \(5,\); it must return \(1, 3\) or \(1, 2\) \(no trim\)"),
])
def test_a_python_controller_that_does_not_fit_is_refused_in_one_line(short_scenario, controller, message):
    from refloat.errors import SimulationError

    with pytest.raises(SimulationError, match=message) as err:
        run_batch(short_scenario, [short_scenario], controller)
    assert "\n" not in str(err.value)
