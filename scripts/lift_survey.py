"""Random realistic lifts, sized by ordinary rules, run in both modes: is any lift called safe that is not?

Each lift is what a salvage engineer would write with no controller gains and no bag
positions: a steel hull of 2-200 t with proportions drawn from box and ship shapes, a depth
of 30-600 m, a soil preset, 2-24 open bags whose capacity is 1.15-1.6 x the breakout volume
at the seabed, and 2 x the breakout gas mass on board. Every outcome is one of

* ``refused``  - the plan check rejected the plan before simulating (with its one line);
* ``safe``     - reached and held the target band, ascent and pitch inside their limits,
  no rise of more than 0.5 m above the target;
* ``UNSAFE``   - anything else (the defect this survey looks for).

With ``--uncertain`` the wreck is not what the plan says: each lift's controller is designed on
the plan and run on five plants, the plan and the four corners of mass x (1 +- 0.05) and k_p x
(1 +- 0.5) (a salvor's weight estimate and the breakout prediction, docs/plan-check.md section 9),
and a lift is ``safe`` only if every one of them is. ``--set FIELD=VALUE`` (repeatable) changes
every lift's plan, e.g. ``--set controller.estimator=observer --set controller.breakout=stepped``.

Usage: ``python scripts/lift_survey.py --lifts 40 --seed 1 [--mode both] [--uncertain] [--set F=V]
[--out survey.md] [--json survey.json]``. Runs go through the compiled closed loop; a lift costs
~0.1-0.5 s per mode. The table goes to stdout once, at the end; stderr gets one short progress line
per run. ``--json`` records every row and the counts, which scripts/design_numbers.py turns into
the survey paragraph of docs/design.md. The exit status is 1 while any lift is UNSAFE.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import tomli_w

from refloat.errors import RefloatError
from refloat.apps.common import parse_sets
from refloat.plan.build import build_plan
from refloat.plan.check import load_case
from refloat.simulation import run_batch
from refloat.scenario import load_scenario

STEEL = 7850.0  # [kg/m^3]
RHO, G = 1025.0, 9.81
#: The soils drawn from: the [V18] eq. (10) presets of the one soil table, refloat.physics.soils.SOILS (not mud).
SURVEYED_SOILS = ("coarse_sand", "fine_sand", "clay")


def random_lift(rng, index):
    """One lift as the nested dict a user's TOML file would hold (module docstring)."""
    mass = float(np.exp(rng.uniform(math.log(2_000.0), math.log(200_000.0))))
    shape = rng.choice(["box", "ship"])
    l_over_b = rng.uniform(1.2, 2.5) if shape == "box" else rng.uniform(2.5, 5.0)
    # a hull's length grows with the cube root of its mass; 2.5 t -> ~3-5 m, 200 t -> ~15-25 m
    length = float(rng.uniform(2.2, 3.8) * (mass / 1000.0) ** (1 / 3))
    breadth = length / l_over_b
    height = breadth * rng.uniform(0.35, 0.7)
    displacement = mass / STEEL
    inertia = mass * (length**2 + height**2) / 12.0 * rng.uniform(0.7, 1.0)  # solid box .. hull shell
    depth = float(np.exp(rng.uniform(math.log(30.0), math.log(600.0))))
    soil = str(rng.choice(SURVEYED_SOILS))
    n_bags = int(rng.integers(2, 25))
    return {
        "name": f"survey-{index:03d}",
        "site": {"water_depth_m": round(depth, 1), "target_depth_m": 10.0},
        "vessel": {"mass_kg": round(mass, 0), "length_m": round(length, 2), "breadth_m": round(breadth, 2),
                   "height_m": round(height, 2), "displacement_m3": round(displacement, 4),
                   "pitch_inertia_kg_m2": round(inertia, 0),
                   "cg_x_m": round(float(rng.uniform(-0.03, 0.03) * length), 3)},
        "seabed": {"soil": soil},
        "bags": {"count": n_bags},
        "_capacity_factor": float(rng.uniform(1.15, 1.6)),
        "_shape": str(shape),
    }


def size_lift(doc):
    """Bag size and gas budget by the ordinary rules, using refloat's own soil preset for k_p.

    The bags and the gas are sized for the plan's heaviest load case (mass and k_p raised by the
    plan's weight and breakout contingencies, refloat.plan.check.load_case), as the plan check
    checks them; the fill rate too, so that even that wreck gets its breakout gas in ~100 s.
    """
    # the probe reads only the hull, the site and the soil; a placeholder bag size keeps the loader
    # from warning, once per lift, about a default bag that the lines below replace
    probe = _base({**doc, "bags": {**doc["bags"], "diameter_m": 1.0, "length_m": 1.0}})
    mass, kp = load_case(probe, "heavy_strong")
    g_wet = probe.with_values({"vessel.mass_kg": mass}).wet_weight_n
    depth = probe.site.water_depth_m
    p = 101_325.0 + RHO * G * depth
    rho_gas = p * 0.028965 / (8.314462618 * probe.site.water_temperature_k)
    v_need = (1 + kp) * g_wet / ((RHO - rho_gas) * G)
    per_bag = doc["_capacity_factor"] * v_need / doc["bags"]["count"]
    diameter = (4 * per_bag / (math.pi * 1.5)) ** (1 / 3)  # vertical cylinders 1.5 diameters tall
    doc["bags"].update({"diameter_m": round(diameter, 3), "length_m": round(1.5 * diameter, 3)})
    doc["physical"] = {"supply": {"mass_kg": round(2.0 * rho_gas * v_need, 1)}}
    fill_time = 100.0  # the pontoon's rule of thumb: the breakout gas in ~100 s
    doc["actuators"] = {"max_fill_rate_m3_s": round(v_need / fill_time, 4)}
    trip = depth - doc["site"]["target_depth_m"]
    doc["simulation"] = {"duration_s": float(math.ceil(600.0 + 4.0 * trip / 0.6))}
    return doc


def _base(doc, mode=None):
    """The lift as a validated Scenario, through a TOML file as a user would give it, with the --set values."""
    data = {k: v for k, v in doc.items() if not k.startswith("_")}
    if mode:
        data["mode"] = mode
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{doc['name']}.toml"
        path.write_text(tomli_w.dumps(data), encoding="utf-8")
        sc = load_scenario(path)
    return sc.with_values(doc["_sets"]) if doc.get("_sets") else sc


def classify(summary, scenario):
    """``safe`` or the first broken promise."""
    lim = scenario.simulation
    if summary["termination_reason"] != "end_time":
        return f"UNSAFE: ended {summary['termination_reason']}"
    if summary.get("time_to_target_s") is None:
        return "UNSAFE: never held the target band"
    if summary["max_ascent_rate_m_s"] > lim.ascent_rate_limit_m_s:
        return f"UNSAFE: ascent {summary['max_ascent_rate_m_s']:.2f} m/s"
    if summary["max_abs_pitch_deg"] > lim.pitch_limit_deg:
        return f"UNSAFE: pitch {summary['max_abs_pitch_deg']:.1f} deg"
    if (summary.get("overshoot_m") or 0.0) > 0.5:
        return f"UNSAFE: {summary['overshoot_m']:.2f} m above target"
    return "safe"


#: The plants a plan runs on, (mass factor, k_p factor): the plan itself, and with ``--uncertain``
#: also the corners of a 5 % weight estimate and a 50 % breakout prediction.
NOMINAL = ((1.0, 1.0),)
#: The summary numbers a row shows (and --json records).
SUMMARY_KEYS = ("max_ascent_rate_m_s", "max_abs_pitch_deg", "overshoot_m", "time_to_target_s", "termination_reason",
                "final_depth_m")
UNCERTAIN_PLANTS = NOMINAL + ((0.95, 0.5), (0.95, 1.5), (1.05, 0.5), (1.05, 1.5))


def run_one(doc, mode, factors=NOMINAL):
    """The plan's controller on each plant of ``factors``: the first verdict that is not safe (else safe),
    its reason when refused, and the summary it was read from."""
    try:
        plan = build_plan(_base(doc, mode))  # checked once: the runs below use its report
        if plan.report.errors:
            return "refused", plan.report.errors[0].message, None
        sc = plan.resolved
        m, k_p = sc.vessel.mass_kg, float(sc.seabed.breakout_factor)
        plants = [sc if f == (1.0, 1.0) else sc.with_values({"vessel.mass_kg": m * f[0], "seabed.breakout_factor": k_p * f[1]})
                  for f in factors]
        result = run_batch(plan, plants)
    except RefloatError as exc:
        return "refused", str(exc).splitlines()[0], None
    for (fm, fk), s in zip(factors, result.summaries):
        verdict = classify(s, sc)
        if verdict != "safe":
            return verdict + ("" if (fm, fk) == (1.0, 1.0) else f" (mass x {fm:g}, k_p x {fk:g})"), "", s
    return "safe", "", result.summaries[0]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lifts", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--mode", choices=("paper", "physical", "both"), default="both")
    ap.add_argument("--uncertain", action="store_true",
                    help="run each plan on the corners of mass +-5 %% and k_p +-50 %% too (the plan's controller)")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="FIELD=VALUE",
                    help="change every lift's plan (repeatable)")
    ap.add_argument("--out", help="write the table as markdown here")
    ap.add_argument("--json", help="write every row and the counts as JSON here (scripts/design_numbers.py reads it)")
    args = ap.parse_args(argv)
    try:
        sets = parse_sets(args.sets)
    except RefloatError as exc:
        ap.error(str(exc))
    rng = np.random.default_rng(args.seed)
    modes = ("paper", "physical") if args.mode == "both" else (args.mode,)
    rows = []
    records = []
    counts = {}
    t0 = time.perf_counter()
    total = args.lifts * len(modes)
    for i in range(args.lifts):
        doc = {**size_lift(random_lift(rng, i)), "_sets": sets}
        v = doc["vessel"]
        for mode in modes:
            verdict, why, s = run_one(doc, mode, UNCERTAIN_PLANTS if args.uncertain else NOMINAL)
            key = verdict.split(":")[0]
            counts[key] = counts.get(key, 0) + 1
            records.append({"lift": doc["name"], "mode": mode, "shape": doc["_shape"],
                            "mass_kg": v["mass_kg"], "length_m": v["length_m"], "breadth_m": v["breadth_m"],
                            "water_depth_m": doc["site"]["water_depth_m"],
                            "target_depth_m": doc["site"]["target_depth_m"], "soil": doc["seabed"]["soil"],
                            "bags": doc["bags"]["count"], "outcome": key, "verdict": verdict, "why": why,
                            "summary": None if s is None else {k: s.get(k) for k in SUMMARY_KEYS}})
            peak = "" if s is None else f"{s['max_ascent_rate_m_s']:.2f} | {s['max_abs_pitch_deg']:.1f} | " \
                f"{(s.get('overshoot_m') or 0):.2f} | {s.get('time_to_target_s')}"
            rows.append(f"| {doc['name']} | {mode} | {v['mass_kg'] / 1000:.1f} t {v['length_m']:.1f}x{v['breadth_m']:.1f} m "
                        f"({doc['_shape']}) | {doc['site']['water_depth_m']:.0f} m | {doc['seabed']['soil']} | "
                        f"{doc['bags']['count']} | {verdict} {why} | {peak} |")
            # progress only: the row itself is printed once, in the table on stdout
            print(f"[{len(rows)}/{total}] {doc['name']} {mode}: {verdict}", file=sys.stderr, flush=True)
    header = ("| lift | mode | hull | depth | soil | bags | verdict | max ascent m/s \\| pitch deg \\| above target m "
              "\\| time to target s |\n|---|---|---|---|---|---|---|---|")
    options = "".join([" --uncertain" * args.uncertain, *(f" --set {item}" for item in args.sets)])
    command = f"python scripts/lift_survey.py --lifts {args.lifts} --seed {args.seed} --mode {args.mode}{options}"
    elapsed = time.perf_counter() - t0
    text = "\n".join([header, *rows, "", f"{counts} in {elapsed:.0f} s (`{command}`)"])
    print(text)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"command": command, "counts": counts, "elapsed_s": round(elapsed, 1), "rows": records},
                      fh, indent=1, default=float)
            fh.write("\n")
    return 1 if counts.get("UNSAFE") else 0


if __name__ == "__main__":
    sys.exit(main())
