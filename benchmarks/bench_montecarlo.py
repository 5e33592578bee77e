"""Benchmark: Monte Carlo runs per second, batched, against looping single runs.

Usage::

    python benchmarks/bench_montecarlo.py --runs 10000 --workers 2 [--mode physical]

* The study is ``velayudhan2018-250m`` with only the uncertain k_p, drag and valve
  coefficient of its default ``[uncertainty]`` table kept (``KEEP``; in paper mode there
  is no drag or valve coefficient: the heave/pitch damping derivatives ``z_w``, ``m_q``
  and the purge-rate limit stand in for them; the script prints the paths it used).
* ``--mode`` defaults to ``physical``; both modes run on the one compiled closed loop
  (:mod:`refloat.solvers.closed_loop`).
* The study runs through :func:`refloat.run_study` exactly as ``refloat montecarlo``
  does (chunking, chunk files, tables, risk.json; figures off), so the time includes all
  of that.
* "Looping single runs" is ``run_batch(design, [plant_i], seeds=[seed_i])`` (one call of
  the compiled loop per run) for ``--single`` sampled plants in this process after one
  untimed warm-up run (which loads the loop from the disk cache, or compiles it), the
  median **extrapolated** to N runs (running 10 000 single runs would take hours). They
  run after the study: the study's worker processes are forked from this process, which
  must not have started the loop's parallel threads by then.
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
import subprocess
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


#: One short run of the benchmarked scenario in a child process: fills the disk cache.
_WARM = r"""
import sys
sys.path.insert(0, sys.argv[1])
import bench_montecarlo
from refloat.simulation import run_batch
sc = bench_montecarlo._scenario(sys.argv[2], 1.0, int(sys.argv[3]))
run_batch(sc, [sc])
"""


def _scenario(mode, duration, lut=0):
    import tomllib

    from refloat.scenario import Scenario, packaged_text

    data = tomllib.loads(packaged_text("velayudhan2018-250m"))
    data["mode"] = mode
    if duration:
        data["simulation"]["duration_s"] = duration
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
    parser.add_argument("--mode", choices=["paper", "physical"], default="physical")
    parser.add_argument("--duration", type=float, default=None, help="override simulation.duration_s [s]")
    parser.add_argument("--single", type=int, default=3, help="single runs timed for the loop estimate")
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--json", default=None, help="also write the figures to this JSON file")
    parser.add_argument("--peer-duration", type=float, default=0.0,
                        help="also time the paper-mode peer of bench_paper.py for this many simulated seconds")
    parser.add_argument("--lookup-table", type=int, default=0, help="supervisor lookup table points (0 = exact)")
    args = parser.parse_args(argv)

    import numba

    from refloat import run_study
    from refloat.simulation import run_batch
    from refloat.studies.plan import montecarlo_plan, run_seeds
    from refloat.studies.sampling import run_plant, sample_values

    mode = args.mode
    sc = _scenario(mode, args.duration, args.lookup_table)
    plan = montecarlo_plan(sc, args.runs, args.seed)
    print(f"mode {mode}, compiled loop on {numba.config.NUMBA_NUM_THREADS} thread(s) per worker, supervisor lookup table {args.lookup_table or 'off (exact)'}, NUMBA_NUM_THREADS={os.environ.get('NUMBA_NUM_THREADS', 'default')}, {args.runs} runs of {sc.simulation.duration_s:g} s (dt {sc.simulation.time_step_s:g} s), "
          f"{args.workers} worker(s), uncertain: {', '.join(sorted(plan.active_uncertainty))}")

    # The study runs first: its worker processes are forked from this one, and a process that has
    # already run the compiled loop's parallel threads (OpenMP) cannot fork safely (the workers
    # die). The loop is loaded or compiled into the disk cache by a child process beforehand, so
    # that neither the study nor the single runs below time a compile.
    warm = subprocess.run([sys.executable, "-c", _WARM, os.path.dirname(os.path.abspath(__file__)), mode,
                           str(args.lookup_table)], capture_output=True, text=True)
    if warm.returncode:
        sys.exit(f"warm-up of the compiled loop failed:\n{warm.stderr}")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = run_study(plan, out_dir=os.path.join(tmp, "study"), batch_size=args.batch_size, workers=args.workers, figures=False)
        study_s = time.perf_counter() - t0
    assert result.n_runs == args.runs and result.computed == args.runs
    # looping single runs of the same loop (extrapolated); in this process, after the study
    seeds = run_seeds(args.seed, 0, args.single + 1)
    values = sample_values(sc.uncertainty, seeds)
    single = []
    for j in range(args.single + 1):  # run 0 is a warm-up (imports, loading or compiling the loop), not timed
        plant = run_plant(sc, {p: v[j] for p, v in values.items()}, run=j)
        t0 = time.perf_counter()
        run_batch(sc, [plant], seeds=[seeds[j]])
        if j:
            single.append(time.perf_counter() - t0)
    t_single = sorted(single)[len(single) // 2]  # median: the machine is shared
    loop_s = t_single * args.runs

    rate = args.runs / study_s
    doc = {
        "mode": mode, "numba_threads": numba.config.NUMBA_NUM_THREADS, "numba_num_threads": os.environ.get("NUMBA_NUM_THREADS"), "runs": args.runs, "workers": args.workers, "batch_size": args.batch_size,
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
        doc["peer"] = {k: peer[k] for k in ("duration_s", "full_duration_s", "wall_s", "cpu_s", "wall_s_full",
                                            "cpu_s_full", "extrapolated")}
        head = (f"peer (paper mode, {peer['duration_s']:g} s simulated in {peer['wall_s']:.1f} s"
                + (f", extrapolated to {peer['full_duration_s']:g} s: {peer['wall_s_full']:.0f} s" if peer["extrapolated"] else ""))
        if peer["full_duration_s"] == sc.simulation.duration_s:
            doc["speedup_vs_peer"] = peer["wall_s_full"] / per_run
            print(head + f"): {doc['speedup_vs_peer']:.0f}x slower per run than the study")
        else:  # the peer's figure is for the scenario's full duration, the study ran a shorter one
            doc["speedup_vs_peer"] = None
            print(head + f"); no ratio: the study's runs are {sc.simulation.duration_s:g} s long")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(doc, fh, indent=2)
    return doc


if __name__ == "__main__":
    main()
