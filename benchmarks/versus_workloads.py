"""The workloads of ``versus.py``, run inside one version of refloat (one subprocess each).

Usage (``versus.py`` calls it; by hand for a check)::

    python benchmarks/versus_workloads.py paper_batch --runs 10 --inner 1

The same file runs in every version: at 08ca3f4 and in the current checkout, so it imports
nothing of refloat at module level and finds the API at run time (:func:`detect_api`):

``simulation``  ``refloat.Simulation(scenario).run(n_runs, seeds)`` and ``Scenario.with_values``
                (the public API of the architecture refactor)
``run_batch``   ``refloat.simulation.run_batch(design, plants, seeds=...)`` (the role layout)
``run``         ``refloat.run.run_batch(design, plants, seeds=...)`` (08ca3f4's flat layout)

What a workload computes is pinned here, not taken on trust from each version's defaults:
the packaged ``velayudhan2018-250m``, the mode, the controller (``supervisor``) and its
variant (``prod-probor``), exact inference or a 257 x 257 lookup table, and, where the
version has the field, ``simulation.backend = "numba"`` (08ca3f4's compiled engine; without
the field the compiled engine is the only one). A batch is n copies of that one plant with
seeds 0..n-1: the physical runs differ by their sensor noise, the paper runs are identical
(paper mode draws nothing). Copies, not sampled plants, because how a plant is sampled and
set moved in the refactor (``uncertainty.apply_values`` at 08ca3f4, ``Scenario.with_values``
after it), and copies are the same plants in either version whatever the sampler does. (A
Monte Carlo batch of sampled plants can cost a little more or less per run: runs that end
early are frozen.) The run count, the seeds and the
settings that size the work (duration, time step, sample time, output interval) are printed
back as the workload's *fingerprint*, with a digest of the answers; ``versus.py`` refuses to
put a ratio on two versions whose fingerprints differ and prints how far the answers agree.

Timing: one warm-up call (it loads or compiles every kernel and builds a lookup table, so
neither is timed), then ``--inner`` timed calls (``time.perf_counter``). A timed call covers
what a user's call does: for the runs, the controller, parameters, solver and summaries
(``run_batch`` or ``Simulation(...).run``), scenario loading excluded; for the fuzzy
workload one ``FuzzySystem.evaluate`` on the (n, 2) inputs. The last stdout line is JSON.
"""

from __future__ import annotations

import argparse
import inspect
import json
import logging
import os
import sys
import time

CASE = "velayudhan2018-250m"
VARIANT = "prod-probor"
LOOKUP_POINTS = 257
#: Summary fields compared between versions (whatever subset a version has).
ANSWER_FIELDS = ("max_ascent_rate_m_s", "max_abs_pitch_deg", "overshoot_m", "time_to_target_s")


class _Records(logging.Handler):
    """Keeps refloat's log records: a silent fall-back to a slower engine must show."""

    def __init__(self):
        super().__init__(logging.INFO)
        self.messages = []

    def emit(self, record):
        self.messages.append(f"{record.name}: {record.getMessage()}")


def detect_api():
    """Return ``(name, namespace)`` of the run API this version has."""
    import refloat

    if hasattr(refloat, "Simulation"):
        return "simulation", refloat
    try:
        import refloat.simulation as sim

        if hasattr(sim, "run_batch"):
            return "run_batch", sim
    except ImportError:
        pass
    import refloat.run as run  # 08ca3f4

    return "run", run


def _load_function():
    """``load_scenario(name, overrides=None)`` of this version."""
    import refloat

    if hasattr(refloat, "load_scenario"):
        return refloat.load_scenario
    for module in ("refloat.scenario.io", "refloat.scenario.schema", "refloat.scenario"):
        try:
            mod = __import__(module, fromlist=["load_scenario"])
        except ImportError:
            continue
        if hasattr(mod, "load_scenario"):
            return mod.load_scenario
    raise RuntimeError("no load_scenario in this version of refloat")


def _nested(values):
    out = {}
    for path, value in values.items():
        node = out
        *head, last = path.split(".")
        for key in head:
            node = node.setdefault(key, {})
        node[last] = value
    return out


def _has_field(scenario, dotted):
    node = scenario
    for key in dotted.split("."):
        if not hasattr(node, key):
            return False
        node = getattr(node, key)
    return True


def scenario_for(mode, lookup_points):
    """The packaged case with this workload's settings applied, as this version spells them."""
    load = _load_function()
    base = load(CASE)
    values = {"mode": mode, "controller.type": "supervisor", "controller.supervisor.variant": VARIANT}
    if _has_field(base, "controller.supervisor.lookup_table_points"):
        values["controller.supervisor.lookup_table_points"] = lookup_points
    elif lookup_points:
        raise RuntimeError("this version has no controller.supervisor.lookup_table_points: teach "
                           "versus_workloads.scenario_for how it chooses the lookup table")
    if _has_field(base, "simulation.backend"):
        values["simulation.backend"] = "numba"
    if hasattr(base, "with_values"):
        return base.with_values(values)
    return load(CASE, _nested(values))


def fingerprint(scenario, n_runs):
    sim, ctl = scenario.simulation, scenario.controller
    sup = getattr(ctl, "supervisor", None)
    return {
        "case": getattr(scenario, "name", CASE), "mode": scenario.mode, "n_runs": n_runs,
        "duration_s": sim.duration_s, "time_step_s": sim.time_step_s,
        "output_interval_s": sim.output_interval_s, "sample_time_s": ctl.sample_time_s,
        "controller": ctl.type, "variant": getattr(sup, "variant", None),
        "lookup_table_points": getattr(sup, "lookup_table_points", None),
    }


def runner(api, ns, scenario, n_runs):
    """A no-argument callable doing one batch of ``n_runs`` runs, seeds 0..n-1."""
    seeds = list(range(n_runs))
    if api == "simulation":
        def call():
            return ns.Simulation(scenario).run(n_runs=n_runs, seeds=seeds)
    else:
        plants = [scenario] * n_runs

        def call():
            return ns.run_batch(scenario, plants, seeds=seeds)
    return call


def summary_rows(result):
    """The per-run summaries as a list of dicts, whatever container this version returns."""
    rows = getattr(result, "summaries", None)
    if rows is None:
        rows = result.summary
    if hasattr(rows, "to_dict"):  # a DataFrame
        return rows.to_dict("records")
    if isinstance(rows, dict):  # columns
        keys = list(rows)
        return [dict(zip(keys, vals)) for vals in zip(*(rows[k] for k in keys))]
    return list(rows)


def answers(rows):
    """Run 0's answers, the mean of each over the batch and the count of termination reasons."""
    def num(v):
        try:
            v = float(v)
        except (TypeError, ValueError):
            return None
        return None if v != v else v

    out = {"run0": {}, "mean": {}, "reasons": {}}
    for key in ANSWER_FIELDS:
        vals = [num(r.get(key)) for r in rows]
        if vals and vals[0] is not None:
            out["run0"][key] = vals[0]
        good = [v for v in vals if v is not None]
        if good:
            out["mean"][key] = sum(good) / len(good)
    for r in rows:
        reason = str(r.get("termination_reason"))
        out["reasons"][reason] = out["reasons"].get(reason, 0) + 1
    return out


def timed(call, inner):
    times, out = [], None
    for _ in range(inner):
        t0 = time.perf_counter()
        out = call()
        times.append(time.perf_counter() - t0)
    return times, out


def run_workload(name, runs, inner, inputs):
    api, ns = detect_api()
    if name == "fuzzy":
        import numpy as np
        from refloat.fuzzy import paper_supervisor

        x = np.random.default_rng(0).uniform(-1.0, 1.0, size=(inputs, 2))
        system = paper_supervisor(VARIANT)
        system.evaluate(x[:1000])  # warm-up: loads or compiles the kernel
        times, y = timed(lambda: system.evaluate(x), inner)
        y = np.asarray(y, dtype=float).reshape(inputs, -1)
        return api, {"what": "FuzzySystem.evaluate", "variant": VARIANT, "n_inputs": inputs}, times, \
            {"sum": float(y.sum()), "first": float(y[0, 0]), "last": float(y[-1, 0])}
    mode, lut = {"paper_single": ("paper", 0), "paper_batch": ("paper", 0),
                 "physical_exact": ("physical", 0), "physical_lookup": ("physical", LOOKUP_POINTS)}[name]
    scenario = scenario_for(mode, lut)
    runner(api, ns, scenario, min(runs, 2))()  # warm-up: kernel from the disk cache (or compiled), table built
    times, result = timed(runner(api, ns, scenario, runs), inner)
    rows = summary_rows(result)
    if len(rows) != runs:
        raise RuntimeError(f"{name}: asked for {runs} runs, the result has {len(rows)} summaries")
    engine = getattr(scenario.simulation, "backend", "the one engine (no simulation.backend field)")
    return api, fingerprint(scenario, runs) | {"engine": engine}, times, answers(rows)


def cold(inputs):
    """First calls of a process whose numba cache is empty (``versus.py`` points it at a new directory)."""
    t0 = time.perf_counter()
    api, ns = detect_api()
    import numpy as np
    from refloat.fuzzy import paper_supervisor

    papers, physical = scenario_for("paper", 0), scenario_for("physical", 0)
    out = {"import_s": time.perf_counter() - t0}
    for key, sc in (("paper_first_run_s", papers), ("physical_first_run_s", physical)):
        t0 = time.perf_counter()
        runner(api, ns, sc, 1)()
        out[key] = time.perf_counter() - t0
    x = np.random.default_rng(0).uniform(-1.0, 1.0, size=(inputs, 2))
    t0 = time.perf_counter()
    paper_supervisor(VARIANT).evaluate(x)
    out["fuzzy_first_evaluate_s"] = time.perf_counter() - t0
    return api, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("workload", choices=["paper_single", "paper_batch", "physical_exact", "physical_lookup",
                                         "fuzzy", "cold"])
    ap.add_argument("--runs", type=int, default=1)
    ap.add_argument("--inner", type=int, default=1, help="timed calls after the warm-up")
    ap.add_argument("--inputs", type=int, default=100_000, help="fuzzy inputs")
    args = ap.parse_args(argv)
    records = _Records()
    logging.getLogger("refloat").addHandler(records)
    logging.getLogger("refloat").setLevel(logging.INFO)
    import refloat

    doc = {"workload": args.workload, "refloat_file": refloat.__file__, "python": sys.executable,
           "numba_cache_dir": os.environ.get("NUMBA_CACHE_DIR"),
           "numba_num_threads": os.environ.get("NUMBA_NUM_THREADS")}
    import numpy

    doc["numpy"] = numpy.__version__
    try:
        import numba

        doc["numba"] = numba.__version__
        doc["threads"] = numba.get_num_threads()
    except ImportError:
        doc["numba"] = None
    if args.workload == "cold":
        doc["api"], doc["cold"] = cold(args.inputs)
    else:
        doc["api"], doc["fingerprint"], doc["times_s"], doc["answers"] = run_workload(
            args.workload, args.runs, args.inner, args.inputs)
    if args.workload != "fuzzy" and args.workload != "cold" and doc["api"] == "simulation":
        doc["simulation_signature"] = str(inspect.signature(refloat.Simulation))
    doc["log"] = records.messages
    print(json.dumps(doc))


if __name__ == "__main__":
    main()
