"""Benchmark: paper-mode closed loop, numpy vs numba backend vs a scipy + scikit-fuzzy peer.

Usage (repository root, refloat's venv)::

    python benchmarks/bench_paper.py --parts single,batch --json /tmp/bp-a.json
    python benchmarks/bench_paper.py --parts peer --peer-duration 2000 --json /tmp/bp-b.json
    python benchmarks/bench_paper.py --report /tmp/bp-a.json /tmp/bp-b.json > /tmp/paper-section.md  (then paste into benchmarks/RESULTS.md)

Parts:

* ``single`` - one 2000 s run of ``velayudhan2018-250m`` (supervisor prod-probor, dt 0.1 s,
  20 000 steps) with the numpy engine (once) and the numba backend: a cold compile in a
  subprocess with an empty ``NUMBA_CACHE_DIR`` (time of the first ``run_scenario`` call,
  imports excluded), the first call of this process (kernel loaded from the disk cache)
  and warm calls (best of 5). Summaries numpy vs numba are compared.
* ``batch`` - 1000 runs of 2000 s with the numba backend (``numba.get_num_threads()``
  threads), plants sampled from the scenario's default ``[uncertainty]`` table (setup
  excluded from the time); and the numpy engine on the same batch size, exact inference
  and a 257 x 257 lookup table, over a **shorter** duration (``--numpy-batch-duration``,
  default 200 s), extrapolated linearly to 2000 s (its cost per step does not depend on
  the phase of the lift: every step evaluates all runs).
* ``peer`` - a straightforward implementation: ``scipy.integrate.solve_ivp`` (RK45,
  rtol 1e-6, atol 1e-6) of the same plant :func:`refloat.models.paper.rhs` (n_runs = 1,
  the six continuous states) from one controller sample to the next (0.1 s), the
  discrete events after each sample, and the same controller logic
  (:class:`~refloat.control.supervisor.LiftController`) with the supervisor evaluated
  by scikit-fuzzy's ``ControlSystemSimulation`` (min-max: scikit-fuzzy has no
  prod/probor; 7 gaussmf sets per variable on [-1, 1], sigma 0.1416, 101-point
  universes, the 49 rules of Table 1, output index clip(i_ze + i_w, -3, 3)). Its
  answers are compared with refloat's min-max run. scikit-fuzzy caches the output of
  repeated inputs (the default ``cache=True`` is kept, as a user would): the script
  counts how many of the supervisor's inputs repeat. With ``--peer-duration`` shorter
  than the scenario, the peer's time is extrapolated linearly (and said so).

Times are wall-clock (``time.perf_counter``) and CPU (``time.process_time``) on a shared
machine; the 1-minute load average is recorded with each part.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np

CASE = "velayudhan2018-250m"
ANSWERS = ("max_ascent_rate_m_s", "max_abs_pitch_deg", "time_to_target_s")


def _scenario(backend="numpy", duration=None, variant=None, lut=0):
    from refloat.scenario import load_scenario

    over = {"simulation": {"backend": backend}}
    if duration:
        over["simulation"]["duration_s"] = duration
    sup = {}
    if variant:
        sup["variant"] = variant
    if lut:
        sup["lookup_table_points"] = lut
    if sup:
        over["controller"] = {"supervisor": sup}
    return load_scenario(CASE, over)


def _timed(fn):
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - w0, time.process_time() - c0, out


def _max_rel(a, b):
    worst = 0.0
    for key, va in a.items():
        vb = b[key]
        if isinstance(va, float) and isinstance(vb, float):
            worst = max(worst, abs(va - vb) / max(abs(va), 1e-300))
        elif va != vb:
            return float("inf")
    return worst


def _answers(summary):
    return {k: summary[k] for k in ANSWERS}


# --------------------------------------------------------------------------- single
_COLD = r"""
import json, time
from refloat.simulation import run_scenario
from refloat.scenario import load_scenario
s = load_scenario("velayudhan2018-250m", {"simulation": {"backend": "numba"}})
t0 = time.perf_counter()
run_scenario(s)
t1 = time.perf_counter()
run_scenario(s)
print(json.dumps({"first_call_s": t1 - t0, "second_call_s": time.perf_counter() - t1}))
"""


def part_single(args):
    from refloat.simulation import run_scenario

    doc = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        res = subprocess.run([sys.executable, "-c", _COLD], env=env, capture_output=True, text=True, check=True)
        doc["numba_cold"] = json.loads(res.stdout.strip().splitlines()[-1])
    print(f"numba, cold compile (empty cache, subprocess): first call {doc['numba_cold']['first_call_s']:.1f} s, "
          f"then {doc['numba_cold']['second_call_s'] * 1e3:.1f} ms")
    nb = _scenario("numba")
    wall, cpu, r_nb = _timed(lambda: run_scenario(nb))
    doc["numba_first_call_cached"] = {"wall_s": wall, "cpu_s": cpu}
    print(f"numba, first call of this process (disk cache): {wall:.2f} s")
    warm = [_timed(lambda: run_scenario(nb))[:2] for _ in range(5)]
    doc["numba_warm"] = {"wall_s": min(w for w, _ in warm), "cpu_s": min(c for _, c in warm),
                         "all_wall_s": [w for w, _ in warm]}
    print(f"numba, warm: {doc['numba_warm']['wall_s'] * 1e3:.1f} ms (best of 5)")
    wall, cpu, r_np = _timed(lambda: run_scenario(_scenario("numpy")))
    doc["numpy"] = {"wall_s": wall, "cpu_s": cpu}
    print(f"numpy engine: {wall:.2f} s wall, {cpu:.2f} s CPU")
    doc["speedup_numba_vs_numpy"] = wall / doc["numba_warm"]["wall_s"]
    doc["summary_max_rel_diff"] = _max_rel(r_np.summary, r_nb.summary)
    sa, sb = r_np.simulation, r_nb.simulation
    doc["states_max_rel_diff"] = float(np.nanmax(np.abs(sa.states[..., :6] - sb.states[..., :6])
                                                 / np.maximum(np.abs(sa.states[..., :6]), 1.0)))
    doc["answers_numpy"] = _answers(r_np.summary)
    doc["answers_numba"] = _answers(r_nb.summary)
    print(f"speed-up numba/numpy {doc['speedup_numba_vs_numpy']:.0f}x; summaries agree to "
          f"{doc['summary_max_rel_diff']:.1e} (relative), states to {doc['states_max_rel_diff']:.1e}")
    return doc


# --------------------------------------------------------------------------- batch
def _plants(design, n, seed):
    from refloat.studies.plan import run_seeds
    from refloat.studies.sampling import run_plant, sample_values

    seeds = run_seeds(seed, 0, n)
    values = sample_values(design.uncertainty, seeds)
    return [run_plant(design, {p: v[j] for p, v in values.items()}, run=j) for j in range(n)]


def part_batch(args):
    import numba

    from refloat.simulation import run_batch

    n = args.runs
    doc = {"runs": n, "numba_threads": numba.get_num_threads()}
    design = _scenario("numba")
    w0 = time.perf_counter()
    plants = _plants(design, n, args.seed)
    doc["setup_s"] = time.perf_counter() - w0
    run_batch(design, plants[:2])  # load the kernel
    wall, cpu, res = _timed(lambda: run_batch(design, plants))
    reasons = {}
    for s in res.summaries:
        reasons[s["termination_reason"]] = reasons.get(s["termination_reason"], 0) + 1
    doc["numba"] = {"wall_s": wall, "cpu_s": cpu, "duration_s": design.simulation.duration_s, "reasons": reasons,
                    "load_avg": os.getloadavg()[0]}
    print(f"numba, {n} sampled plants x {design.simulation.duration_s:g} s on {doc['numba_threads']} threads: "
          f"{wall:.1f} s wall, {cpu:.1f} s CPU ({reasons}); plant setup {doc['setup_s']:.1f} s excluded")
    short = args.numpy_batch_duration
    scale = design.simulation.duration_s / short
    for label, lut in (("numpy_exact", 0), ("numpy_lut257", 257)):
        d = _scenario("numpy", duration=short, lut=lut)
        pl = [p.model_copy(update={"simulation": d.simulation, "controller": d.controller}) for p in plants]
        wall, cpu, _ = _timed(lambda: run_batch(d, pl))
        doc[label] = {"wall_s_measured": wall, "cpu_s_measured": cpu, "duration_s_measured": short,
                      "wall_s_extrapolated": wall * scale, "load_avg": os.getloadavg()[0]}
        print(f"{label}: {n} runs x {short:g} s: {wall:.1f} s -> {wall * scale:.0f} s extrapolated to "
              f"{design.simulation.duration_s:g} s")
    return doc


# --------------------------------------------------------------------------- peer
class SkfuzzySupervisor:
    """scikit-fuzzy ControlSystemSimulation behind the ``evaluate`` interface, counting inputs."""

    NAMES = ("NB", "NM", "NS", "ZE", "PS", "PM", "PB")

    def __init__(self):
        import skfuzzy as fuzz
        from skfuzzy import control as ctrl

        u = np.linspace(-1.0, 1.0, 101)
        ze, w, out = ctrl.Antecedent(u, "ze"), ctrl.Antecedent(u, "w"), ctrl.Consequent(u, "u")
        for k, name in enumerate(self.NAMES):
            centre = -1.0 + k / 3.0
            for var in (ze, w, out):
                var[name] = fuzz.gaussmf(u, centre, 0.1416)
        rules = [ctrl.Rule(ze[self.NAMES[i]] & w[self.NAMES[j]], out[self.NAMES[min(6, max(0, i + j - 3))]])
                 for i in range(7) for j in range(7)]
        self.sim = ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))  # cache=True (default)
        self.calls = 0
        self.seen = set()

    def evaluate(self, x):
        a, b = float(x[0, 0]), float(x[0, 1])
        self.calls += 1
        self.seen.add((a, b))
        self.sim.input["ze"] = a
        self.sim.input["w"] = b
        self.sim.compute()
        return np.array([[self.sim.output["u"]]])


def run_peer(duration):
    """The scipy + scikit-fuzzy closed loop; returns (answers, counters)."""
    from scipy.integrate import solve_ivp

    from refloat.control.supervisor import build_controller
    from refloat.control.metrics import time_to_band
    from refloat.models import paper

    sc = _scenario("numpy", duration=duration, variant="min-max")
    params = paper.params_from_scenario(sc)
    ctrl = build_controller(sc, params, "supervisor")
    ctrl.reset(1)
    sup = SkfuzzySupervisor()
    ctrl.supervisor.system = sup
    ts = ctrl.sample_time
    x = paper.initial_state(params, 1)
    n_samples = int(round(duration / ts))
    out_every = int(round(sc.simulation.output_interval_s / ts))
    depth_log, time_log = [], []
    max_ascent, max_theta, reason, breakout = 0.0, 0.0, "end_time", None
    t_free = None
    for k in range(n_samples):
        t = k * ts
        if k % out_every == 0:
            depth_log.append(x[0, paper.DEPTH])
            time_log.append(t)
        meas = paper.measure(x, params)
        u, _ = ctrl.step(t, meas, paper.to_paper_frame(x, params))
        held = x[0, 6:].copy()

        def f(tt, y, u=u, held=held):
            return paper.rhs(tt, np.concatenate([y, held])[None, :], u, params)[0, :6]

        sol = solve_ivp(f, (t, t + ts), x[0, :6], method="RK45", rtol=1e-6, atol=1e-6)
        x = np.concatenate([sol.y[:, -1], held])[None, :]
        x, ev = paper.update_discrete(t + ts, x, params)
        obs = paper.measure(x, params)
        max_ascent = max(max_ascent, float(obs["ascent_rate"][0]))
        max_theta = max(max_theta, abs(float(obs["theta"][0])))
        if ev["breakout"][0] and breakout is None:
            breakout = t + ts
            t_free = time.perf_counter()
        if ev["surfaced"][0] or ev["resettled"][0]:
            reason = "surfaced" if ev["surfaced"][0] else "resettled"
            break
    while len(time_log) < n_samples // out_every + 1:
        depth_log.append(x[0, paper.DEPTH])
        time_log.append(len(time_log) * out_every * ts)
    ttt = time_to_band(np.array(time_log), np.array(depth_log)[None, :], sc.site.target_depth_m,
                       sc.simulation.target_band_m)[0]
    answers = {"max_ascent_rate_m_s": max_ascent, "max_abs_pitch_deg": float(np.degrees(max_theta)),
               "time_to_target_s": None if np.isnan(ttt) else float(ttt)}
    counters = {"supervisor_calls": sup.calls, "distinct_inputs": len(sup.seen), "breakout_s": breakout,
                "termination_reason": reason, "t_free_start": t_free}
    return answers, counters


def part_peer(args):
    from refloat.simulation import run_scenario

    full = _scenario("numpy").simulation.duration_s
    dur = args.peer_duration or full
    w0, c0 = time.perf_counter(), time.process_time()
    answers, counters = run_peer(dur)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    free_wall = time.perf_counter() - counters.pop("t_free_start") if counters.get("t_free_start") else None
    doc = {"duration_s": dur, "wall_s": wall, "cpu_s": cpu, "load_avg": os.getloadavg()[0], **counters,
           "answers": answers, "extrapolated": dur < full}
    if dur < full:
        # the attached phase (inputs repeat: scikit-fuzzy's cache) is cheap; extrapolate the
        # free phase's cost per simulated second
        bt = counters["breakout_s"] or 0.0
        attached_wall = wall - (free_wall or 0.0)
        per_s = (free_wall or wall) / max(dur - bt, 1e-9)
        doc["wall_s_full"] = attached_wall + per_s * (full - bt)
        doc["cpu_s_full"] = doc["wall_s_full"] * cpu / wall
    else:
        doc["wall_s_full"], doc["cpu_s_full"] = wall, cpu
    print(f"peer: {dur:g} s simulated in {wall:.1f} s wall ({cpu:.1f} s CPU); "
          f"{counters['supervisor_calls']} supervisor calls, {counters['distinct_inputs']} distinct inputs"
          + (f"; extrapolated to {full:g} s: {doc['wall_s_full']:.0f} s" if dur < full else ""))
    for variant in ("min-max", "prod-probor"):
        r = run_scenario(_scenario("numba", duration=dur, variant=variant))
        doc[f"refloat_{variant}"] = _answers(r.summary)
    print("answers (peer | refloat min-max | refloat prod-probor):")
    for k in ANSWERS:
        print(f"  {k}: {answers[k]} | {doc['refloat_min-max'][k]} | {doc['refloat_prod-probor'][k]}")
    return doc


# --------------------------------------------------------------------------- report
def _machine():
    lscpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines()[:10]
    nproc = subprocess.run(["nproc"], capture_output=True, text=True).stdout.strip()
    import numba
    import scipy
    import skfuzzy

    return {"nproc": nproc, "lscpu": lscpu, "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "python": platform.python_version(), "numpy": np.__version__, "numba": numba.__version__,
            "scipy": scipy.__version__, "skfuzzy": skfuzzy.__version__}


def report(paths):
    doc, dates = {}, []
    for p in paths:
        with open(p, encoding="utf-8") as fh:
            part = json.load(fh)
        dates.append(f"{part['machine']['date']} ({', '.join(k for k in part if k != 'machine')})")
        doc.update(part)
    m = doc["machine"]
    m["date"] = "; ".join(dates)
    lines = ["# Paper-mode benchmark: numpy engine, numba backend, scipy + scikit-fuzzy peer", "",
             f"Machine: `nproc` = {m['nproc']}; {m['date']}; Python {m['python']}, numpy {m['numpy']}, "
             f"numba {m['numba']}, scipy {m['scipy']}, scikit-fuzzy {m['skfuzzy']}. The 2 cores were shared "
             "with other jobs (load average noted per part); times are wall-clock unless said.", "",
             "```", "$ lscpu | head", *m["lscpu"], "```", "",
             "Command: `python benchmarks/bench_paper.py --parts single,batch --json A.json`, "
             "`python benchmarks/bench_paper.py --parts peer --json B.json`, "
             "`python benchmarks/bench_paper.py --report A.json B.json`.", ""]
    s = doc.get("single")
    if s:
        lines += ["## One 2000 s run (velayudhan2018-250m, supervisor prod-probor, dt 0.1 s, 20 000 steps)", "",
                  "| engine | time |", "|---|---|",
                  f"| numpy engine | {s['numpy']['wall_s']:.2f} s ({s['numpy']['cpu_s']:.2f} s CPU) |",
                  f"| numba, cold: compile + run (empty cache, fresh process) | {s['numba_cold']['first_call_s']:.1f} s |",
                  f"| numba, first call of a process (kernel from the disk cache) | {s['numba_first_call_cached']['wall_s']:.2f} s |",
                  f"| numba, warm (best of 5) | {s['numba_warm']['wall_s'] * 1e3:.1f} ms "
                  f"({s['numba_warm']['cpu_s'] * 1e3:.1f} ms CPU) |", "",
                  f"numba / numpy speed-up (warm): **{s['speedup_numba_vs_numpy']:.0f}x**. Agreement: summaries "
                  f"to {s['summary_max_rel_diff']:.1e} relative, states to {s['states_max_rel_diff']:.1e} "
                  "(relative, floor 1).", ""]
    b = doc.get("batch")
    if b:
        nb = b["numba"]
        lines += [f"## Batch of {b['runs']} runs of 2000 s", "",
                  f"Plants sampled from the scenario's default `[uncertainty]` table (setup {b['setup_s']:.1f} s, "
                  "excluded); each time is one `run_batch` call (parameters, controller, solver, summaries). "
                  f"On the shared machine the numba batch got {nb['cpu_s'] / nb['wall_s']:.1f} cores on average; "
                  "its CPU time over the thread count is what 2 free cores would take.",
                  "", "| engine | time for the batch |", "|---|---|",
                  f"| numba, {b['numba_threads']} threads | **{nb['wall_s']:.1f} s** ({nb['cpu_s']:.1f} s CPU, i.e. "
                  f"{nb['cpu_s'] / b['numba_threads']:.1f} s on {b['numba_threads']} free cores; load "
                  f"{nb['load_avg']:.1f}; ends: {nb['reasons']}) |"]
        for label, name in (("numpy_exact", "numpy engine, exact inference"),
                            ("numpy_lut257", "numpy engine, 257 x 257 lookup table")):
            r = b[label]
            lines.append(f"| {name} | {r['wall_s_extrapolated']:.0f} s, **extrapolated** linearly from "
                         f"{r['wall_s_measured']:.1f} s measured over {r['duration_s_measured']:g} s |")
        lines.append("")
    p = doc.get("peer")
    if p:
        ext = p["extrapolated"]
        lines += ["## Peer: scipy `solve_ivp` (RK45, rtol 1e-6) + scikit-fuzzy `ControlSystemSimulation` (min-max)", "",
                  f"Simulated {p['duration_s']:g} s in {p['wall_s']:.1f} s wall ({p['cpu_s']:.1f} s CPU, load "
                  f"{p['load_avg']:.1f})" + (f"; **extrapolated** to 2000 s: {p['wall_s_full']:.0f} s "
                                             "(attached phase as measured, free phase linearly)." if ext
                                             else ": the full duration, not extrapolated."),
                  f"Supervisor calls {p['supervisor_calls']}, distinct inputs {p['distinct_inputs']}: inputs repeat "
                  "while the hull sits on the seabed (scikit-fuzzy's cache serves them); during the ascent they "
                  "do not.", ""]
        if s:
            lines += ["| ratio | value |", "|---|---|",
                      f"| peer / refloat numba (warm) | **{p['wall_s_full'] / s['numba_warm']['wall_s']:.0f}x** |",
                      f"| peer / refloat numba (first call, disk cache) | "
                      f"{p['wall_s_full'] / s['numba_first_call_cached']['wall_s']:.0f}x |",
                      f"| peer / refloat numba (warm), CPU time | {p['cpu_s_full'] / s['numba_warm']['cpu_s']:.0f}x |",
                      f"| peer / refloat numpy | {p['wall_s_full'] / s['numpy']['wall_s']:.0f}x |", "",
                      "(The peer and refloat were timed in separate invocations, at the loads noted; the CPU-time "
                      "ratio is the less load-sensitive one.)", ""]
        lines += ["| answer | peer (min-max) | refloat min-max | refloat prod-probor |", "|---|---|---|---|"]
        for k in ANSWERS:
            lines.append(f"| {k} | {p['answers'][k]} | {p['refloat_min-max'][k]} | {p['refloat_prod-probor'][k]} |")
        lines += ["", "The peer answers the same question as refloat's min-max run: it differs by its adaptive "
                  "RK45 trajectory (refloat: fixed-step RK4 at 0.1 s) and scikit-fuzzy's centroid (exact "
                  "integral of the piecewise-linear aggregate, refloat: MATLAB's discrete 101-point sum); "
                  "both track the peaks at the same 0.1 s instants.", ""]
    print("\n".join(lines))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", default="single,batch,peer")
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--numpy-batch-duration", type=float, default=200.0)
    ap.add_argument("--peer-duration", type=float, default=None, help="simulated seconds of the peer (default: all)")
    ap.add_argument("--json", default=None)
    ap.add_argument("--report", nargs="+", default=None, help="render JSON files as markdown and exit")
    args = ap.parse_args(argv)
    if args.report:
        report(args.report)
        return None
    doc = {"machine": _machine()}
    parts = {"single": part_single, "batch": part_batch, "peer": part_peer}
    for name in args.parts.split(","):
        doc[name] = parts[name](args)
        doc[name]["load_avg_end"] = os.getloadavg()[0]
        if args.json:  # after every part, so a long run keeps what it has
            with open(args.json, "w", encoding="utf-8") as fh:
                json.dump(doc, fh, indent=2, default=str)
    return doc


if __name__ == "__main__":
    main()
