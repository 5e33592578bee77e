"""Benchmark: Monte Carlo runs per second, batched, against looping single runs.

Usage::

    python benchmarks/bench_montecarlo.py --runs 10000 --workers 2 [--mode physical]

* The study is ``velayudhan2018-250m`` with only the uncertain k_p, drag and valve
  coefficient of its default ``[uncertainty]`` table kept (``KEEP``; in paper mode there
  is no drag or valve coefficient: the heave/pitch damping derivatives ``z_w``, ``m_q``
  and the purge-rate limit stand in for them; the script prints the paths it used).
* ``--mode`` defaults to ``physical`` when the engine supports it, else ``paper``
  (printed).
* The study runs through :func:`refloat.studies.runner.run_study` exactly as
  ``refloat montecarlo`` does (chunking, chunk files, tables, risk.json; figures off),
  so the time includes all of that.
* "Looping single runs" is ``run_batch(design, [plant_i], seeds=[seed_i])`` for
  ``--single`` sampled plants in this process after one untimed warm-up run, the median
  **extrapolated** to N runs (running 10 000 single runs would take hours).
* ``--peer-duration S`` also times, in the same invocation, the straightforward peer of
  ``bench_paper.py`` (scipy ``solve_ivp`` + scikit-fuzzy, paper mode: the simpler plant)
  for S simulated seconds, extrapolated to the study's duration as ``bench_paper.py``
  does, and prints the per-run ratio.
* ``--lookup-table N`` sets ``controller.supervisor.lookup_table_points = N`` (the
  supervisor's bilinear table instead of exact inference; 0 = exact, the default).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time

#: The acceptance study: uncertain k_p, drag and valve discharge coefficient.
KEEP = {
    "physical": ("seabed.breakout_factor", "physical.hull.drag_heave", "physical.hull.drag_bag",
                 "physical.valves.discharge_coefficient"),
    # paper mode has no drag or valve coefficient: damping derivatives and purge limit stand in
    "paper": ("seabed.breakout_factor", "hydrodynamics.z_w", "hydrodynamics.m_q", "actuators.max_purge_rate_m3_s"),
}


def _physical_available():
    from refloat.errors import RefloatError
    from refloat.simulation import run_batch
    from refloat.scenario import load_scenario

    try:
        sc = load_scenario("velayudhan2018-250m", {"mode": "physical", "simulation": {"duration_s": 1.0}})
        run_batch(sc, [sc])
    except (RefloatError, NotImplementedError):
        return False
    return True


def _scenario(mode, duration, backend=None, lut=0):
    import tomllib

    from refloat.scenario import Scenario, packaged_text

    data = tomllib.loads(packaged_text("velayudhan2018-250m"))
    data["mode"] = mode
    if duration:
        data["simulation"]["duration_s"] = duration
    if backend:
        data["simulation"]["backend"] = backend
    if lut:
        data["controller"].setdefault("supervisor", {})["lookup_table_points"] = lut
    table = data.get("uncertainty", {})
    data["uncertainty"] = {k: v for k, v in table.items() if k in KEEP[mode]}
    return Scenario.from_dict(data, "velayudhan2018-250m")


def main(argv=None):
    sys.stdout.reconfigure(line_buffering=True)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10_000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--batch-size", type=int, default=None)
    parser.add_argument("--mode", choices=["paper", "physical"], default=None)
    parser.add_argument("--duration", type=float, default=None, help="override simulation.duration_s [s]")
    parser.add_argument("--backend", choices=["numpy", "numba"], default=None, help="override simulation.backend")
    parser.add_argument("--single", type=int, default=3, help="single runs timed for the loop estimate")
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--json", default=None, help="also write the figures to this JSON file")
    parser.add_argument("--peer-duration", type=float, default=0.0,
                        help="also time the paper-mode peer of bench_paper.py for this many simulated seconds")
    parser.add_argument("--lookup-table", type=int, default=0, help="supervisor lookup table points (0 = exact)")
    args = parser.parse_args(argv)

    from refloat.studies.plan import montecarlo_plan, run_seeds
    from refloat.studies.runner import run_study
    from refloat.simulation import run_batch
    from refloat.studies.sampling import run_plant, sample_values

    mode = args.mode or ("physical" if _physical_available() else "paper")
    if args.mode is None and mode == "paper":
        print("physical mode is not available in this version: benchmarking paper mode", file=sys.stderr)
    sc = _scenario(mode, args.duration, args.backend, args.lookup_table)
    plan = montecarlo_plan(sc, args.runs, args.seed)
    print(f"mode {mode}, backend {sc.simulation.backend}, supervisor lookup table {args.lookup_table or 'off (exact)'}, NUMBA_NUM_THREADS={os.environ.get('NUMBA_NUM_THREADS', 'default')}, {args.runs} runs of {sc.simulation.duration_s:g} s (dt {sc.simulation.time_step_s:g} s), "
          f"{args.workers} worker(s), uncertain: {', '.join(sorted(plan.active_uncertainty))}")

    # looping single runs of the same engine (extrapolated)
    seeds = run_seeds(args.seed, 0, args.single + 1)
    values = sample_values(sc.uncertainty, seeds)
    single = []
    for j in range(args.single + 1):  # run 0 is a warm-up (imports, numba compilation), not timed
        plant = run_plant(sc, {p: v[j] for p, v in values.items()}, run=j)
        t0 = time.perf_counter()
        run_batch(sc, [plant], seeds=[seeds[j]])
        if j:
            single.append(time.perf_counter() - t0)
    t_single = sorted(single)[len(single) // 2]  # median: the machine is shared
    loop_s = t_single * args.runs

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = run_study(plan, out_dir=os.path.join(tmp, "study"), batch_size=args.batch_size, workers=args.workers, figures=False)
        study_s = time.perf_counter() - t0
    assert result.n_runs == args.runs and result.computed == args.runs
    rate = args.runs / study_s
    doc = {
        "mode": mode, "backend": sc.simulation.backend, "numba_num_threads": os.environ.get("NUMBA_NUM_THREADS"), "runs": args.runs, "workers": args.workers, "batch_size": args.batch_size,
        "duration_s": sc.simulation.duration_s, "study_s": study_s, "runs_per_s": rate,
        "single_run_s": t_single, "single_runs_timed": args.single, "loop_extrapolated_s": loop_s,
        "speedup_vs_loop": loop_s / study_s, "speedup_vs_loop_per_core": loop_s / study_s / max(1, args.workers),
        "uncertain": sorted(plan.active_uncertainty), "ignored": plan.ignored_uncertainty, "cpu_count": os.cpu_count(), "python": platform.python_version(),
        "load_average_1min_at_end": os.getloadavg()[0], "lookup_table_points": args.lookup_table,
    }
    print(f"study: {study_s:.1f} s -> {rate:.1f} runs/s")
    print(f"single run: {t_single:.2f} s (median of {args.single}, after a warm-up run); loop of {args.runs} extrapolated: {loop_s:.0f} s")
    print(f"speed-up vs looping single runs: {doc['speedup_vs_loop']:.1f}x ({doc['speedup_vs_loop_per_core']:.1f}x per worker)")
    if args.peer_duration:
        sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
        import bench_paper

        peer_args = argparse.Namespace(peer_duration=min(args.peer_duration, sc.simulation.duration_s))
        peer = bench_paper.part_peer(peer_args)
        per_run = study_s / args.runs
        doc["peer"] = {k: peer[k] for k in ("duration_s", "wall_s", "cpu_s", "wall_s_full", "cpu_s_full", "extrapolated")}
        doc["speedup_vs_peer"] = peer["wall_s_full"] / per_run
        print(f"peer (paper mode, {peer['duration_s']:g} s simulated in {peer['wall_s']:.1f} s"
              + (f", extrapolated to {sc.simulation.duration_s:g} s: {peer['wall_s_full']:.0f} s" if peer["extrapolated"] else "")
              + f"): {doc['speedup_vs_peer']:.0f}x slower per run than the study")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(doc, fh, indent=2)
    return doc


if __name__ == "__main__":
    main()
