"""Benchmark: physical-mode closed loop vs paper mode, one run and a batch.

Usage (repository root, refloat's venv)::

    python benchmarks/bench_physical.py                       # one 2000 s run each, 1000-run batches over 200 s
    python benchmarks/bench_physical.py --runs 1000 --batch-duration 2000 --json /tmp/bphys.json

* ``single`` - one 2000 s run of ``velayudhan2018-250m`` (supervisor, exact inference) in
  physical mode and in paper mode (numpy engine), wall and CPU time.
* ``batch`` - ``--runs`` identical runs (distinct seeds in physical mode: sensor noise)
  over ``--batch-duration`` seconds in both modes, numpy engine; the per-run cost is the
  batch time / runs, extrapolated linearly to the scenario's 2000 s when the batch
  duration is shorter (said so in the output). The ratio physical / paper per run is
  the acceptance figure (<= 3).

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

    over = {"mode": mode}
    if duration:
        over["simulation"] = {"duration_s": duration}
    return load_scenario(CASE, over)


def _timed(fn):
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - w0, time.process_time() - c0, out


def main(argv=None):
    from refloat.simulation import run_batch, run_scenario

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--batch-duration", type=float, default=200.0)
    ap.add_argument("--parts", default="single,batch")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    parts = args.parts.split(",")
    doc = {"case": CASE, "cpus": os.cpu_count()}
    if "single" in parts:
        for mode in ("paper", "physical"):
            sc = _scenario(mode)
            wall, cpu, res = _timed(lambda: run_scenario(sc))
            doc[f"single_{mode}"] = {"wall_s": wall, "cpu_s": cpu, "load_avg": os.getloadavg()[0],
                                     "steps": int(round(sc.simulation.duration_s / sc.simulation.time_step_s)),
                                     "summary": {k: res.summary[k] for k in ("max_ascent_rate_m_s", "max_abs_pitch_deg",
                                                                            "overshoot_m", "time_to_target_s")}}
            print(f"single {mode}: {wall:.2f} s wall, {cpu:.2f} s CPU (load {os.getloadavg()[0]:.1f})")
        doc["single_ratio"] = doc["single_physical"]["wall_s"] / doc["single_paper"]["wall_s"]
        print(f"single run physical/paper: {doc['single_ratio']:.2f}x")
    if "batch" in parts:
        n, dur = args.runs, args.batch_duration
        for mode in ("paper", "physical"):
            sc = _scenario(mode, dur)
            full = _scenario(mode).simulation.duration_s
            seeds = list(range(n))
            wall, cpu, res = _timed(lambda: run_batch(sc, [sc] * n, seeds=seeds))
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
