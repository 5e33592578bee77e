"""The numba backend of the paper-mode loop gives the numpy engine's numbers (to round-off)."""

import builtins

import numpy as np
import pytest

numba = pytest.importorskip("numba")

from refloat.errors import RefloatError  # noqa: E402
from refloat.fuzzy import FuzzySystem, MembershipFunction, Rule, Variable, paper_supervisor  # noqa: E402
from refloat.kernels import paper_numba  # noqa: E402
from refloat.simulation import run_batch, run_scenario  # noqa: E402
from refloat.scenario import load_scenario  # noqa: E402

CASE = "velayudhan2018-250m"
RTOL = 1e-9


def scenario(backend, **sections):
    overrides = {k: dict(v) for k, v in sections.items()}
    overrides.setdefault("simulation", {})["backend"] = backend
    return load_scenario(CASE, overrides)


def both(kind=None, plants=None, **sections):
    """The same batch with both backends: (numpy RunResult, numba RunResult)."""
    out = []
    for backend in ("numpy", "numba"):
        design = scenario(backend, **sections)
        if plants is None:
            out.append(run_scenario(design, kind))
        else:
            out.append(run_batch(design, [scenario(backend, **{**sections, **p}) for p in plants], kind))
    return out


def assert_same(a, b):
    """Summaries to 1e-9 relative, time series to 1e-9 of their scale, events exactly."""
    sa, sb = a.simulation, b.simulation
    assert list(sb.termination_reason) == list(sa.termination_reason)
    np.testing.assert_array_equal(sb.end_time, sa.end_time)
    np.testing.assert_array_equal(sb.breakout_time, sa.breakout_time)
    np.testing.assert_array_equal(sb.time, sa.time)
    assert sb.state_names == sa.state_names and sb.states.shape == sa.states.shape
    for c, name in enumerate(sa.state_names):
        x, y = sa.states[..., c], sb.states[..., c]
        scale = np.nanmax(np.abs(np.where(np.isfinite(x), x, 0.0))) or 1.0
        np.testing.assert_allclose(y, x, rtol=RTOL, atol=RTOL * scale, err_msg=name)
    assert set(sb.signals) == set(sa.signals)
    for name, x in sa.signals.items():
        scale = np.abs(x).max() or 1.0
        np.testing.assert_allclose(sb.signals[name], x, rtol=RTOL, atol=RTOL * scale, err_msg=name)
    for name, x in sa.extrema.items():
        np.testing.assert_allclose(sb.extrema[name], x, rtol=RTOL, atol=1e-12, err_msg=name)
    for ra, rb in zip(a.summaries, b.summaries):
        assert ra.keys() == rb.keys()
        for key, va in ra.items():
            vb = rb[key]
            if isinstance(va, float):
                assert vb == pytest.approx(va, rel=RTOL, abs=1e-9), key
            else:
                assert vb == va, key


@pytest.mark.slow
def test_paper_case_250m():
    a, b = both()
    assert a.summary["termination_reason"] == "end_time"
    assert_same(a, b)


@pytest.mark.parametrize("kind", ["supervisor", "smc", "pid", "uncontrolled"])
def test_every_controller_kind_short(kind):
    a, b = both(kind, simulation={"duration_s": 160.0})
    assert_same(a, b)


@pytest.mark.parametrize("variant", ["prod-probor", "min-max"])
def test_batch_of_varying_plants(variant):
    plants = [{"seabed": {"breakout_factor": kp}, "bags": {"lift_x_m": lx}}
              for kp in (0.25, 0.45) for lx in (0.05, 0.15)]
    a, b = both(plants=plants, simulation={"duration_s": 300.0},
                controller={"supervisor": {"variant": variant}})
    assert len({s["max_abs_pitch_deg"] for s in a.summaries}) > 1  # the plants differ
    assert_same(a, b)


def test_runs_that_surface_or_reland():
    # the SMC alone surfaces; a batch where some runs re-land while the others go on
    # (the numpy loop keeps sampling the controller on the frozen runs), and a lone run
    # that surfaces (the loop stops early: zero signals to the end)
    a, b = both("smc", simulation={"duration_s": 300.0})
    assert a.summary["termination_reason"] == "surfaced"
    assert_same(a, b)
    plants = [{"bags": {"lift_x_m": lx}} for lx in (0.1, 0.25)]
    a, b = both("pid", plants=plants, site={"target_depth_m": 249.0}, simulation={"duration_s": 300.0})
    assert [s["termination_reason"] for s in a.summaries] == ["resettled", "end_time"]
    assert_same(a, b)


def test_lookup_table_supervisor():
    a, b = both(simulation={"duration_s": 160.0}, controller={"supervisor": {"lookup_table_points": 33}})
    assert_same(a, b)


def _exotic_system(and_m, or_m, imp, agg):
    mfs = (MembershipFunction("lo", "trapmf", (-2, -1.5, -0.6, 0.1)),
           MembershipFunction("mid", "trimf", (-0.5, 0.0, 0.5)),
           MembershipFunction("hi", "gaussmf", (0.3, 0.8)))
    out = (MembershipFunction("n", "trimf", (-1, -1, 0)), MembershipFunction("z", "gaussmf", (0.2, 0)),
           MembershipFunction("p", "trapmf", (0, 0.5, 1, 1)))
    rules = (Rule((1, 1), (1,)), Rule((1, -2), (2,), 0.5), Rule((0, 3), (3,)), Rule((2, 2), (-2,), 0.8, 2),
             Rule((3, 0), (3,)), Rule((-3, 1), (0,)), Rule((2, 3), (1,), 1.0, 2))
    return FuzzySystem("exotic", "mamdani", (Variable("a", (-1, 1), mfs), Variable("b", (-1, 1), mfs)),
                       (Variable("u", (-1, 1), out),), rules, and_m, or_m, imp, agg, n_points=51)


@pytest.mark.parametrize("system", [
    paper_supervisor("prod-probor"), paper_supervisor("min-max"),
    _exotic_system("min", "max", "min", "max"), _exotic_system("prod", "probor", "prod", "probor"),
    _exotic_system("min", "probor", "prod", "sum"), _exotic_system("prod", "max", "min", "probor"),
], ids=["paper-prod-probor", "paper-min-max", "mmmm", "pppp", "mixed-sum", "mixed-probor"])
def test_kernel_inference_matches_the_engine(system):
    paper_numba._kernel()  # compiles (or loads) the helpers
    fz = paper_numba.compile_supervisor(system)
    rng = np.random.default_rng(1)
    x = np.vstack([rng.uniform(-1, 1, (300, 2)), [[0.0, 0.0], [1.0, -1.0], [-1.0, 1.0], [-0.5, 0.5]]])
    ref = system.evaluate(x)[:, 0]
    mu = np.empty((2, fz["in_kind"].shape[1]))
    w, acc, bw = np.empty(max(len(system.rules), 1)), np.empty(fz["sets"].shape[1]), np.empty(len(fz["sets"]))
    got = np.array([paper_numba._fuzzy_exact(a, b, fz["codes"], fz["in_kind"], fz["in_par"], fz["in_count"],
                                             fz["ant"], fz["conn"], fz["rule_w"], fz["live"], fz["live_rows"],
                                             fz["sets"], fz["y"], fz["mid"], mu, w, acc, bw, fz["win_lo"],
                                             fz["win_hi"]) for a, b in x])
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


def test_unsupported_supervisor_is_refused():
    with pytest.raises(NotImplementedError, match="bisector"):
        paper_numba.compile_supervisor(paper_supervisor().replace(defuzz_method="bisector"))
    with pytest.raises(NotImplementedError, match="trapezoid"):
        paper_numba.compile_supervisor(paper_supervisor().replace(integration="trapezoid"))


def test_unsupported_supervisor_falls_back_to_numpy(tmp_path, caplog):
    from refloat.fuzzy import write_fis

    path = tmp_path / "bisector.fis"
    write_fis(paper_supervisor().replace(defuzz_method="bisector"), path)
    with caplog.at_level("INFO", logger="refloat.simulation"):
        a, b = both(simulation={"duration_s": 20.0}, controller={"supervisor": {"fis_file": str(path)}})
    assert "using the numpy engine" in caplog.text
    assert_same(a, b)


def test_missing_numba_says_how_to_install(monkeypatch):
    real_import = builtins.__import__

    def no_numba(name, *args, **kwargs):
        if name == "numba" or name.startswith("numba."):
            raise ImportError("No module named 'numba'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(paper_numba, "_STATE", {})
    monkeypatch.setattr(builtins, "__import__", no_numba)
    with pytest.raises(RefloatError, match=r"pip install 'refloat\[fast\]'"):
        run_scenario(scenario("numba", simulation={"duration_s": 1.0}))
