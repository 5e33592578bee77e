"""Benchmark: the paper's 49-rule supervisor on N inputs, refloat vs pyfuzzylite vs scikit-fuzzy.

Run (from the repository root, refloat's venv)::

    python benchmarks/bench_fuzzy.py --n 100000 --fl-python /work/venv-fl/bin/python --skfuzzy-n 400

  (the pyfuzzylite venv: ``python3 -m venv /work/venv-fl && /work/venv-fl/bin/pip install pyfuzzylite``)

* refloat exact engine: ``FuzzySystem.evaluate`` (MATLAB's 101-point discrete
  centroid), best of 7 after a warm-up call (which loads or compiles the
  compiled inference, :mod:`refloat.fuzzy.compiled`).
* pyfuzzylite 8 (GPL, numpy < 2) cannot share refloat's process; it runs in its
  own venv through ``scripts/make_fuzzy_golden.py bench`` on the same inputs
  (``.npy``) and the ``.fll`` refloat exports at fuzzylite's midpoint rule with
  resolution 101; its fastest path is the vectorised ``engine.process()`` on
  arrays (best of 3, timed inside its process, so import/startup is excluded).
  refloat is compared against it at the same convention
  (``integration="midpoint"``, ``n_points=101``).
* scikit-fuzzy ``ControlSystemSimulation`` (min-max only: it has no prod/probor)
  caches results per distinct input; it is timed on ``--skfuzzy-n`` *distinct*
  inputs drawn without repetition from the 101 x 101 universe grid with
  ``cache=False``, both one input at a time and with array inputs; the faster
  per-input time is extrapolated to N.  Answers are compared with refloat's
  ``integration="trapezoid"`` on the same 101-point universes.
* lookup table: :func:`refloat.fuzzy.compile_lookup` at 257 x 257, its measured
  maximum error, and its evaluation time on the N inputs.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _bridge_dir():
    """The folder of the scikit-fuzzy bridge the tests use (wherever the test tree keeps it)."""
    found = sorted((ROOT / "tests").rglob("skfuzzy_bridge.py"))
    if not found:
        sys.exit("bench_fuzzy: tests/**/skfuzzy_bridge.py not found; run from a full checkout, or pass --skfuzzy-n 0")
    return str(found[0].parent)


def _best(fn, repeat=3):
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _fuzzylite(fl_python, system, x, workdir):
    from refloat.fuzzy import format_fll

    fll = Path(workdir) / "sup.fll"
    fll.write_text(format_fll(system), encoding="utf-8")
    xin, yout = Path(workdir) / "x.npy", Path(workdir) / "y.npy"
    np.save(xin, x)
    cmd = [fl_python, str(ROOT / "scripts" / "make_fuzzy_golden.py"), "bench", str(fll), str(xin), str(yout)]
    res = subprocess.run(cmd, capture_output=True, text=True, check=True)
    info = json.loads(res.stdout.strip().splitlines()[-1])
    return info, np.load(yout)


def _skfuzzy(system, m, seed):
    sys.path.insert(0, _bridge_dir())
    import skfuzzy_bridge as bridge
    from skfuzzy import control as ctrl

    ins, _ = bridge.universes(system)
    rng = np.random.default_rng(seed)
    flat = rng.choice(ins[0].size * ins[1].size, size=m, replace=False)  # distinct inputs
    x = np.column_stack([ins[0][flat // ins[1].size], ins[1][flat % ins[1].size]])
    cs, in_labels, out_labels = bridge.build(system)
    sim = ctrl.ControlSystemSimulation(cs, cache=False)
    y_loop = np.empty(m)
    t0 = time.perf_counter()
    for i, row in enumerate(x):
        for label, v in zip(in_labels, row):
            sim.input[label] = v
        sim.compute()
        y_loop[i] = sim.output[out_labels[0]]
    t_loop = (time.perf_counter() - t0) / m
    sim = ctrl.ControlSystemSimulation(cs, cache=False)
    t0 = time.perf_counter()
    for k, label in enumerate(in_labels):
        sim.input[label] = x[:, k]
    sim.compute()
    y_arr = np.asarray(sim.output[out_labels[0]], dtype=float)
    t_arr = (time.perf_counter() - t0) / m
    return x, y_loop, y_arr, t_loop, t_arr


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=100_000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--fl-python", default="/work/venv-fl/bin/python",
                   help="python of a venv with pyfuzzylite installed ('' to skip)")
    p.add_argument("--skfuzzy-n", type=int, default=400, help="distinct inputs timed in scikit-fuzzy (0 to skip)")
    p.add_argument("--json", default=None, help="also write the results to this JSON file")
    args = p.parse_args(argv)
    if args.fl_python and not Path(args.fl_python).is_file():
        p.error(f"--fl-python {args.fl_python}: no such interpreter; make the pyfuzzylite venv "
                "(python3 -m venv /work/venv-fl && /work/venv-fl/bin/pip install pyfuzzylite) or pass --fl-python ''")

    from refloat.fuzzy import compile_lookup, paper_supervisor

    x = np.random.default_rng(args.seed).uniform(-1, 1, size=(args.n, 2))
    results = {"n": args.n, "cpus": os.cpu_count(),
               "load_avg": os.getloadavg()[0], "variants": {}}
    with tempfile.TemporaryDirectory() as work:
        for variant in ("prod-probor", "min-max"):
            r: dict = {}
            sup = paper_supervisor(variant)
            sup.evaluate(x[:1000])  # warm-up (numba compile)
            r["refloat_s"], y_exact = _best(lambda: sup.evaluate(x), repeat=7)
            sup_mid = paper_supervisor(variant, integration="midpoint", n_points=101)
            sup_mid.evaluate(x[:1000])
            r["refloat_midpoint_s"], y_mid = _best(lambda: sup_mid.evaluate(x), repeat=7)
            if args.fl_python:
                info, y_fl = _fuzzylite(args.fl_python, sup_mid, x, work)
                r["fuzzylite_s"] = info["seconds"]
                r["fuzzylite_version"] = info["fuzzylite"]
                r["fuzzylite_max_diff"] = float(np.max(np.abs(y_fl[:, 0] - y_mid[:, 0])))
                r["speedup_vs_fuzzylite"] = info["seconds"] / r["refloat_s"]
            if variant == "min-max" and args.skfuzzy_n:
                sup_trap = paper_supervisor(variant, integration="trapezoid", n_points=101)
                xs, y_loop, y_arr, t_loop, t_arr = _skfuzzy(sup_trap, args.skfuzzy_n, args.seed)
                y_ref = sup_trap.evaluate(xs)[:, 0]
                r["skfuzzy_per_input_loop_s"] = t_loop
                r["skfuzzy_per_input_array_s"] = t_arr
                r["skfuzzy_extrapolated_s"] = min(t_loop, t_arr) * args.n
                r["skfuzzy_max_diff"] = float(max(np.max(np.abs(y_loop - y_ref)),
                                                  np.max(np.abs(y_arr - y_ref))))
                r["speedup_vs_skfuzzy"] = r["skfuzzy_extrapolated_s"] / r["refloat_s"]
            t0 = time.perf_counter()
            lut = compile_lookup(sup, resolution=257)
            r["lookup_build_s"] = time.perf_counter() - t0
            r["lookup_max_error"] = lut.max_error
            lut.evaluate(x[:10])
            r["lookup_s"], y_lut = _best(lambda: lut.evaluate(x), repeat=5)
            r["lookup_speedup_vs_exact"] = r["refloat_s"] / r["lookup_s"]
            r["lookup_observed_max_diff"] = float(np.max(np.abs(y_lut - y_exact)))
            results["variants"][variant] = r
    print(_markdown(results))
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1), encoding="utf-8")
    return results


def _markdown(res):
    lines = [f"n = {res['n']} inputs, {res['cpus']} CPUs "
             f"(load average {res['load_avg']:.2f} at start)", "",
             "| variant | engine | time [s] | vs refloat exact | max abs diff of answers |",
             "| --- | --- | ---: | ---: | --- |"]
    for variant, r in res["variants"].items():
        lines.append(f"| {variant} | refloat exact (MATLAB 101-point) | {r['refloat_s']:.4f} | 1 | - |")
        lines.append(f"| {variant} | refloat exact (fuzzylite midpoint, 101) | {r['refloat_midpoint_s']:.4f} | "
                     f"{r['refloat_midpoint_s'] / r['refloat_s']:.2f} | - |")
        if "fuzzylite_s" in r:
            lines.append(f"| {variant} | pyfuzzylite {r['fuzzylite_version']} engine.process() (own venv) | "
                         f"{r['fuzzylite_s']:.3f} | {r['speedup_vs_fuzzylite']:.0f}x slower | "
                         f"{r['fuzzylite_max_diff']:.1e} (vs refloat midpoint) |")
        if "skfuzzy_extrapolated_s" in r:
            lines.append(f"| {variant} | scikit-fuzzy ControlSystemSimulation (extrapolated; "
                         f"{r['skfuzzy_per_input_loop_s'] * 1e3:.2f} ms/input loop, "
                         f"{r['skfuzzy_per_input_array_s'] * 1e3:.2f} ms/input array) | "
                         f"{r['skfuzzy_extrapolated_s']:.0f} | {r['speedup_vs_skfuzzy']:.0f}x slower | "
                         f"{r['skfuzzy_max_diff']:.1e} (vs refloat trapezoid) |")
        lines.append(f"| {variant} | refloat lookup table 257x257 (build {r['lookup_build_s']:.2f} s, "
                     f"measured max error {r['lookup_max_error']:.1e} of range) | {r['lookup_s']:.4f} | "
                     f"{r['lookup_speedup_vs_exact']:.0f}x faster | {r['lookup_observed_max_diff']:.1e} (vs exact) |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
