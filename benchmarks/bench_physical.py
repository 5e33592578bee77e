"""Benchmark: physical-mode closed loop vs paper mode, one run and a batch.

Usage (repository root, refloat's venv)::

    python benchmarks/bench_physical.py                       # one 2000 s run each, 1000-run batches over 200 s
    python benchmarks/bench_physical.py --runs 1000 --batch-duration 2000 --json /tmp/bphys.json

Both modes run on the one compiled closed loop (:mod:`refloat.solvers.closed_loop`), each
mode's loop compiled once and cached on disk; before anything is timed, one short run of
each mode loads it (or compiles it, announced on stderr), so the times are of warm loops.

* ``single`` - one run of ``velayudhan2018-250m`` (supervisor, exact inference; 2000 s, or
  ``--single-duration``) in physical mode and in paper mode, ``refloat.Simulation(...).run()``,
  best of 3, wall and CPU time.
* ``batch`` - ``--runs`` runs (``Simulation.run(n_runs, seeds)``: distinct seeds, which in
  physical mode drive the sensor noise) over ``--batch-duration`` seconds in both modes; the
  per-run cost is the batch time / runs, extrapolated linearly to the scenario's 2000 s when
  the batch duration is shorter (said so in the output). The ratio physical / paper per
  run is the acceptance figure (<= 3).

Times are wall-clock (``time.perf_counter``) and CPU (``time.process_time``) on a
shared machine; the 1-minute load average is printed with each part.
"""

from __future__ import annotations

import argparse
import json
import os
import time

CASE = "velayudhan2018-250m"


def _scenario(mode, duration=None):
    from refloat.scenario import load_scenario

    scenario = load_scenario(CASE).with_values({"mode": mode})
    return scenario.with_values({"simulation.duration_s": float(duration)}) if duration else scenario


def _timed(fn):
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - w0, time.process_time() - c0, out


def main(argv=None):
    import refloat

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--batch-duration", type=float, default=200.0)
    ap.add_argument("--single-duration", type=float, default=None, help="simulated seconds of the single run "
                    "(default: the scenario's, 2000 s)")
    ap.add_argument("--parts", default="single,batch")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    parts = args.parts.split(",")
    doc = {"case": CASE, "cpus": os.cpu_count()}
    for mode in ("paper", "physical"):  # load (or compile) each mode's loop before timing
        refloat.Simulation(_scenario(mode, 1.0)).run(n_runs=2, seeds=[0, 1])
    if "single" in parts:
        for mode in ("paper", "physical"):
            sc = _scenario(mode, args.single_duration)
            runs = [_timed(lambda: refloat.Simulation(sc).run()) for _ in range(3)]
            wall, cpu, res = min(runs, key=lambda r: r[0])
            doc[f"single_{mode}"] = {"wall_s": wall, "cpu_s": cpu, "load_avg": os.getloadavg()[0],
                                     "all_wall_s": [r[0] for r in runs], "duration_s": sc.simulation.duration_s,
                                     "steps": int(round(sc.simulation.duration_s / sc.simulation.time_step_s)),
                                     "summary": {k: res.summary[0][k] for k in ("max_ascent_rate_m_s", "max_abs_pitch_deg",
                                                                            "overshoot_m", "time_to_target_s")}}
            print(f"single {mode}, {sc.simulation.duration_s:g} s: {wall:.3f} s wall, {cpu:.3f} s CPU (best of 3; "
                  f"load {os.getloadavg()[0]:.1f})")
        doc["single_ratio"] = doc["single_physical"]["wall_s"] / doc["single_paper"]["wall_s"]
        print(f"single run physical/paper: {doc['single_ratio']:.2f}x")
    if "batch" in parts:
        n, dur = args.runs, args.batch_duration
        for mode in ("paper", "physical"):
            sc = _scenario(mode, dur)
            full = _scenario(mode).simulation.duration_s
            seeds = list(range(n))
            wall, cpu, res = _timed(lambda: refloat.Simulation(sc).run(n_runs=n, seeds=seeds))
            per_run = wall / n * full / dur
            doc[f"batch_{mode}"] = {"runs": n, "duration_s": dur, "wall_s": wall, "cpu_s": cpu,
                                    "per_run_s_at_2000s": per_run, "runs_per_s_at_2000s": 1.0 / per_run,
                                    "load_avg": os.getloadavg()[0]}
            print(f"batch {mode}: {n} runs x {dur:g} s: {wall:.1f} s wall, {cpu:.1f} s CPU -> "
                  f"{per_run * 1e3:.1f} ms per 2000 s run ({1 / per_run:.1f} runs/s"
                  f"{', extrapolated' if dur < full else ''}) (load {os.getloadavg()[0]:.1f})")
        doc["batch_ratio"] = doc["batch_physical"]["per_run_s_at_2000s"] / doc["batch_paper"]["per_run_s_at_2000s"]
        print(f"batch per-run cost physical/paper: {doc['batch_ratio']:.2f}x (acceptance: <= 3)")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(doc, fh, indent=2)
    return doc


if __name__ == "__main__":
    main()
