"""The numba backend of the physical-mode loop gives the numpy engine's numbers (to round-off).

Every test runs the same batch through ``run_batch`` twice, with ``simulation.backend``
``"numpy"`` (the reference, :func:`refloat.solvers.numpy_loop.integrate`) and ``"numba"``, and
compares states, signals, summaries, events and extrema. The numpy engine is watched
while the numba batch runs: a numba run that quietly used it would compare equal to
itself, so the kernel tests first require that it was not called (and the fallback
test that it was).

The numpy physical engine is the expensive part (~1-2 ms per 0.1 s step for these small
batches, the supervisor the most), so the runs are short: breakout comes at ~188 s,
surfacing (SMC, uncontrolled) at ~369 s; the full 2000 s runs are marked slow. There
the loop holding the target amplifies round-off (a 1e-13 change of one plant number moves
the numpy engine itself by ~1e-3 m by 1500 s), so those are held to RTOL only as long as
a numpy "twin" run stays that close, and to ten times the twin's difference after.
"""

import builtins
import contextlib
import logging
import time
from dataclasses import dataclass, field

import numpy as np
import pytest

numba = pytest.importorskip("numba")

from refloat.solvers import numpy_loop as simulate  # noqa: E402
from refloat.errors import RefloatError  # noqa: E402
from refloat.models import physical  # noqa: E402
from refloat.simulation import run_batch  # noqa: E402
from refloat.scenario import load_scenario  # noqa: E402

CASE = "velayudhan2018-250m"
#: Agreement of every number: |numba - numpy| <= RTOL * max(1, |numpy|), in the column's units.
RTOL = 1e-9

#: A Gauss-Markov current with nonzero spreads (E1): the current states are random per seed.
CURRENT = {"speed_m_s": 0.1, "speed_sigma_m_s": 0.05}


# ---------------------------------------------------------------------------- helpers


def _merge(base, extra):
    """Nested dict ``extra`` over ``base`` (new dicts; lists and values replaced)."""
    out = dict(base)
    for key, value in extra.items():
        out[key] = _merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def scenario(backend, sections=None):
    """The packaged 250 m case in physical mode with ``sections`` merged over it."""
    over = _merge({"mode": "physical"}, sections or {})
    return load_scenario(CASE, _merge(over, {"simulation": {"backend": backend}}))


@dataclass
class Ran:
    result: object = field(repr=False)  # refloat.simulation.RunResult
    used_numpy_engine: bool
    seconds: float


@contextlib.contextmanager
def _watch_numpy_engine():
    """Record whether :func:`refloat.solvers.numpy_loop.integrate` (the numpy engine) is called."""
    calls = []
    real = simulate.integrate

    def spy(*args, **kwargs):
        calls.append(True)
        return real(*args, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(simulate, "integrate", spy)
        if hasattr(physical, "integrate"):  # in case the model module binds it at import
            mp.setattr(physical, "integrate", spy)
        yield calls


def run(backend, sections=None, kind=None, plants=None, seeds=None, n_runs=1, force=False):
    """One batch on one backend.

    ``plants`` (list of section dicts merged over ``sections``) gives one plant per run;
    without it the batch is ``n_runs`` copies of the design, as ``run_scenario`` builds it.
    """
    design = scenario(backend, sections)
    if plants is None:
        batch = [design] * n_runs
    else:
        batch = [scenario(backend, _merge(sections or {}, p)) for p in plants]
    with _watch_numpy_engine() as calls:
        start = time.perf_counter()
        result = run_batch(design, batch, kind, seeds=seeds, force=force)
        seconds = time.perf_counter() - start
    return Ran(result, bool(calls), seconds)


def both(sections=None, kind=None, plants=None, seeds=None, n_runs=1, force=False):
    """The same batch with both backends: (numpy Ran, numba Ran)."""
    a = run("numpy", sections, kind, plants, seeds, n_runs, force)
    assert a.used_numpy_engine, "the numpy engine was not seen: the spy on refloat.solvers.numpy_loop.integrate is broken"
    b = run("numba", sections, kind, plants, seeds, n_runs, force)
    return a, b


def assert_kernel_ran(b):
    if b.used_numpy_engine:
        raise AssertionError("simulation.backend = 'numba' ran the numpy engine (no physical kernel, or a fallback)")


def assert_close(got, want, what, time=None):
    """|got - want| <= RTOL max(1, |want|) where ``want`` is finite; non-finite entries equal."""
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    assert got.shape == want.shape, f"{what}: shape {got.shape}, numpy {want.shape}"
    finite = np.isfinite(want)
    with np.errstate(invalid="ignore"):
        bad = finite & ~(np.abs(got - want) <= RTOL * np.maximum(1.0, np.abs(want)))
        bad |= ~finite & ~((got == want) | (np.isnan(got) & np.isnan(want)))
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        at = f" (run {idx[0]}, t = {time[idx[1]]:g} s)" if time is not None and len(idx) == 2 else ""
        with np.errstate(invalid="ignore"):
            worst = np.nanmax(np.where(finite, np.abs(got - want) / np.maximum(1.0, np.abs(want)), np.nan)) \
                if finite.any() else np.nan
        raise AssertionError(f"{what}: {int(bad.sum())} of {bad.size} values differ; first at {idx}{at}: "
                             f"numba {got[idx]!r}, numpy {want[idx]!r}; largest scaled difference {worst:.3g} "
                             f"(RTOL {RTOL:g})")


def assert_same(a, b, exact=False):
    """Every output of the numba run (b) against the numpy run (a): to RTOL, or bit for bit."""
    ra, rb = a.result, b.result
    sa, sb = ra.simulation, rb.simulation
    assert rb.controller == ra.controller
    assert list(sb.termination_reason) == list(sa.termination_reason)
    np.testing.assert_array_equal(sb.end_time, sa.end_time, err_msg="end_time")
    np.testing.assert_array_equal(sb.breakout_time, sa.breakout_time, err_msg="breakout_time")
    np.testing.assert_array_equal(sb.time, sa.time, err_msg="time")
    assert tuple(sb.state_names) == tuple(sa.state_names)
    assert sb.states.shape == sa.states.shape
    assert set(sb.signals) == set(sa.signals)
    assert set(sb.extrema) == set(sa.extrema)
    if exact:
        np.testing.assert_array_equal(sb.states, sa.states)
        for name, x in sa.signals.items():
            np.testing.assert_array_equal(sb.signals[name], x, err_msg=name)
        for name, x in sa.extrema.items():
            np.testing.assert_array_equal(sb.extrema[name], x, err_msg=name)
        assert rb.summaries == ra.summaries
        return
    for c, name in enumerate(sa.state_names):
        assert_close(sb.states[..., c], sa.states[..., c], f"states[{name}]", sa.time)
    for name, x in sa.signals.items():
        assert_close(sb.signals[name], x, f"signals[{name}]", sa.time)
    for name, x in sa.extrema.items():
        assert_close(sb.extrema[name], x, f"extrema[{name}]")
    assert len(rb.summaries) == len(ra.summaries)
    for i, (da, db) in enumerate(zip(ra.summaries, rb.summaries)):
        assert da.keys() == db.keys()
        for key, va in da.items():
            vb = db[key]
            if isinstance(va, (int, float)) and not isinstance(va, bool):
                assert isinstance(vb, (int, float)) and not isinstance(vb, bool), f"run {i} {key}: {vb!r} vs {va!r}"
                assert abs(vb - va) <= RTOL * max(1.0, abs(va)), f"run {i} {key}: numba {vb!r}, numpy {va!r}"
            else:  # str, bool, None (a non-finite metric)
                assert vb == va, f"run {i} {key}: numba {vb!r}, numpy {va!r}"


def reasons(ran):
    return [s["termination_reason"] for s in ran.result.summaries]


# ---------------------------------------------------------------------------- shared runs


@pytest.fixture(scope="module")
def supervisor_runs():
    """The packaged 250 m case, supervisor, 400 s (breakout at ~188 s, then the ascent), seeds 0-2."""
    return both({"simulation": {"duration_s": 400.0}}, n_runs=3, seeds=[0, 1, 2])


#: One batch of different plants and seeds, with sensor noise and a random current: the
#: design plant; a lighter-held, draggier plant with leakier valves, noisier sensors and
#: its own current; a plant whose supply cannot break out (it ends early, the others go on).
PLANTS = [
    {},
    {"seabed": {"breakout_factor": 0.25},
     "physical": {"hull": {"drag_heave": 1.5}, "valves": {"discharge_coefficient": 0.6},
                  "sensors": {"pressure_noise_pa": 200.0},
                  "current": {"speed_m_s": 0.2, "direction_deg": 180.0, "speed_sigma_m_s": 0.1}}},
    {"physical": {"supply": {"mass_kg": 150.0}}},
]
PLANT_SEEDS = [3, 7, 11]
PLANT_SECTIONS = {"simulation": {"duration_s": 250.0}, "physical": {"current": CURRENT}}


@pytest.fixture(scope="module")
def plant_runs():
    return both(PLANT_SECTIONS, plants=PLANTS, seeds=PLANT_SEEDS)


# ---------------------------------------------------------------------------- tests


def test_packaged_case_supervisor(supervisor_runs):
    """The packaged case, three seeds (sensor noise): breakout and the first 200 s of the ascent."""
    a, b = supervisor_runs
    assert reasons(a) == ["end_time"] * 3
    assert np.all(np.abs(a.result.simulation.breakout_time - 188.0) < 5.0)
    assert all(s["final_depth_m"] < 200.0 for s in a.result.summaries)  # it is on its way up
    st = a.result.simulation.states
    assert not np.array_equal(st[0], st[1]) and not np.array_equal(st[1], st[2])  # the seeds matter (noise)
    assert_kernel_ran(b)
    assert_same(a, b)


@pytest.mark.parametrize("kind, sections, reason", [
    ("smc", {"simulation": {"duration_s": 400.0}}, "surfaced"),
    ("uncontrolled", {"simulation": {"duration_s": 400.0}}, "surfaced"),
    ("pid", {"simulation": {"duration_s": 400.0}}, "end_time"),
    # the paper's PID integral (k_i = 0.5) over-purges right after breakout: resettled at ~189 s
    ("pid", {"simulation": {"duration_s": 250.0}, "physical": {"controller": {"pid_ki_1_m3_s": 0.5}}},
     "resettled"),
], ids=["smc", "uncontrolled", "pid", "pid-resettles"])
def test_every_controller_kind(kind, sections, reason):
    a, b = both(sections, kind)
    assert reasons(a) == [reason]
    assert a.result.controller == kind
    assert_kernel_ran(b)
    assert_same(a, b)


def test_batch_of_different_plants_and_seeds(plant_runs):
    """Run-level parameters varying over the batch, and a run that ends while the others go on."""
    a, b = plant_runs
    assert reasons(a) == ["end_time", "end_time", "supply_exhausted"]
    sim = a.result.simulation
    assert sim.breakout_time[1] < sim.breakout_time[0]  # k_p 0.25 lets go first
    speed = sim.states[:, :, sim.state_names.index("current_speed")]
    assert np.ptp(speed[0]) > 0.0 and np.ptp(speed[1]) > 0.0  # the current is random
    assert_kernel_ran(b)
    assert_same(a, b)


def test_run_independent_of_its_batch(plant_runs):
    """numba: each run of the mixed batch, run alone with its seed, gives the same bits."""
    _, b = plant_runs
    assert_kernel_ran(b)
    sb = b.result.simulation
    for i in (1, 2):
        alone = run("numba", PLANT_SECTIONS, plants=[PLANTS[i]], seeds=[PLANT_SEEDS[i]])
        assert_kernel_ran(alone)
        s1 = alone.result.simulation
        assert s1.termination_reason[0] == sb.termination_reason[i]
        assert s1.end_time[0] == sb.end_time[i]
        np.testing.assert_array_equal(s1.breakout_time[0], sb.breakout_time[i])
        np.testing.assert_array_equal(s1.states[0], sb.states[i], err_msg=f"run {i} states")
        for name, x in sb.signals.items():
            np.testing.assert_array_equal(s1.signals[name][0], x[i], err_msg=f"run {i} {name}")
        for name, x in sb.extrema.items():
            np.testing.assert_array_equal(s1.extrema[name][0], x[i], err_msg=f"run {i} {name}")
        for key, va in b.result.summaries[i].items():
            vb = alone.result.summaries[0][key]
            if isinstance(va, float):
                assert vb == pytest.approx(va, rel=1e-12, abs=1e-12), key
            else:
                assert vb == va, key


def test_surge_and_current():
    a, b = both({"simulation": {"duration_s": 220.0},
                 "physical": {"hull": {"surge": True}, "current": {"speed_m_s": 0.3}}})
    assert reasons(a) == ["end_time"]
    sim = a.result.simulation
    assert np.abs(sim.states[0, :, sim.state_names.index("u")]).max() > 1e-3  # surge is free
    assert_kernel_ran(b)
    assert_same(a, b)


def test_polytropic_gas(supervisor_runs):
    a, b = both({"simulation": {"duration_s": 220.0}, "physical": {"gas": {"polytropic_exponent": 1.4}}})
    assert reasons(a) == ["end_time"]
    # the same plant and seed as run 0 of the shared isothermal batch, so the exponent acts
    iso = supervisor_runs[0].result.simulation.states[0, :221]
    assert not np.allclose(a.result.simulation.states[0], iso, rtol=1e-6, atol=1e-6)
    assert_kernel_ran(b)
    assert_same(a, b)


def test_generator_charge():
    # 100 kg in the reservoir (~87 kg deliverable at 250 m) and a 300 kg charge fired at 5 s
    charge = {"mass_kg": 300.0, "burn_time_s": 15.0, "fire_time_s": 5.0}
    a, b = both({"simulation": {"duration_s": 220.0}, "physical": {"supply": {"mass_kg": 100.0, "charges": [charge]}}})
    assert reasons(a) == ["end_time"]
    assert a.result.summary["breakout_time_s"] is not None
    assert a.result.summary["gas_injected_kg"] > 150.0  # more than the reservoir alone holds
    assert_kernel_ran(b)
    assert_same(a, b)


def test_supply_exhausted():
    sections = {"simulation": {"duration_s": 400.0}, "physical": {"supply": {"mass_kg": 150.0}}}
    # the plan check refuses the supply; forced, the run still ends defined
    a = run("numpy", sections, force=True)
    b = run("numba", sections, force=True)
    assert [e.field for e in a.result.plan.errors] == ["physical.supply.mass_kg"]
    assert a.used_numpy_engine
    assert reasons(a) == ["supply_exhausted"]
    assert a.result.simulation.end_time[0] < 100.0
    assert_kernel_ran(b)
    assert_same(a, b)


def test_closed_bags_in_the_kernel():
    """Closed bags (slack, full and relieving: relief set below rho g H of the 1.8 m bags so the
    relief acts while they fill, and a second run with a mixed open/closed layout) run in the kernel
    and give the numpy engine's numbers; the conftest hook asserts both gas balances."""
    sections = {"simulation": {"duration_s": 260.0}, "bags": {"kind": "closed"},
                "physical": {"valves": {"relief_set_pa": 15_000.0}}}
    # the plan check refuses this set point (the bags relieve before they hold the breakout gas): forced,
    # since relieving is what the engines are compared on
    with pytest.raises(RefloatError, match="relief_set_pa"):
        run("numba", sections)
    a, b = both(sections, force=True)
    assert_kernel_ran(b)
    assert_same(a, b)
    s = a.result.summaries[0]
    assert s["gas_relieved_kg"] > 1.0 and s["gas_spilled_kg"] == 0.0
    mixed = {"simulation": {"duration_s": 60.0},
             "physical": {"bags": [{"x_m": 2.0, "kind": "closed"}, {"x_m": 0.0}, {"x_m": -2.0, "kind": "closed"},
                                   {"x_m": 1.0}, {"x_m": -1.0}, {"x_m": 0.5, "kind": "closed"}]}}
    a, b = both(mixed, force=True)  # the default 10 kPa relief is refused for 1.8 m closed bags, as above
    assert_kernel_ran(b)
    assert_same(a, b)


@pytest.mark.parametrize("bags", [{"kind": "closed", "shape": "horizontal_cylinder", "diameter_m": 1.2, "length_m": 2.0},
                                  {"shape": "parachute", "diameter_m": 1.6, "length_m": 1.9}])
def test_bag_shapes_in_the_kernel(bags):
    """Horizontal closed cylinders and parachutes (the Newton root of G4) run in the kernel and give
    the numpy engine's numbers through breakout; the hook asserts both gas balances."""
    sections = {"simulation": {"duration_s": 200.0}, "bags": bags,
                "physical": {"valves": {"relief_set_pa": 15_000.0}}}
    a, b = both(sections)
    assert_kernel_ran(b)
    assert_same(a, b)
    assert a.result.summaries[0]["breakout_time_s"] is not None


def test_missing_numba_says_how_to_install(monkeypatch):
    import importlib

    real_import = builtins.__import__

    def no_numba(name, *args, **kwargs):
        if name == "numba" or name.startswith("numba."):
            raise ImportError("No module named 'numba'")
        return real_import(name, *args, **kwargs)

    # forget compiled kernels (as the paper test does), so that numba is imported again
    for name in ("refloat.kernels.paper_numba", "refloat.kernels.physical_numba"):
        try:
            module = importlib.import_module(name)
        except ImportError:
            continue
        if isinstance(getattr(module, "_STATE", None), dict):
            monkeypatch.setattr(module, "_STATE", {})
    monkeypatch.setattr(builtins, "__import__", no_numba)
    sc = scenario("numba", {"simulation": {"duration_s": 1.0}})
    with pytest.raises(RefloatError, match=r"pip install 'refloat\[fast\]'"):
        run_batch(sc, [sc])


@pytest.mark.slow
@pytest.mark.parametrize("kind, reason", [("supervisor", "end_time")])
def test_packaged_case_full_run(kind, reason):
    """The full 2000 s: the supervisor reaches and holds the target, and both engines agree to
    RTOL over the whole run.

    The 10 Pa transducer quantisation is off here. With it on, the hold at the target is
    round-off chaotic: a numpy run with one plant number changed by 1e-13 leaves the first
    by ~1e-3 m by 1500 s, so no engine-to-engine bound tighter than that behaviour can be
    stated there (a bound scaled from one such twin was not conservative once the bag
    layout changed). The quantiser itself is compared to RTOL in the fast cases above.
    (The packaged PID's slow re-landing at ~1165 s costs 31 s of numpy engine; the fast
    ``pid-resettles`` case covers the kernel's re-landing.)"""
    a, b = both({"physical": {"sensors": {"pressure_resolution_pa": 0.0}}}, kind=kind)
    assert reasons(a) == [reason]
    assert_kernel_ran(b)
    assert_same(a, b)
