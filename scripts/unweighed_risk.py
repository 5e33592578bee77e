"""Risk of lifting a wreck nobody has weighed: 1000-run studies of the packaged 250 m pontoon and of
every lift in examples/lifts/, each plan's controller designed on the plan and each plant drawn with

* the mass uniform within +-10 % of the plan's,
* k_p (seabed.breakout_factor) uniform within +-50 %,
* the heave drag uniform within +-20 % (physical: the hull's and the bags' drag coefficients;
  paper: the heave derivative Z_w),
* physical mode only: a trapped-air pocket uniform from 0 to 1 % of the hull's displacement at the seabed,

and nothing else uncertain (the file's own [uncertainty] table is replaced). Both modes, with the
controller options given (default: the buoyancy-error observer and the stepped breakout,
docs/design.md D17, D18). Writes the table of P(any failure) with its Wilson 95 % interval,
``target_not_held`` included, as markdown:

    python scripts/unweighed_risk.py --out risk.md                         # about 20 min on 2 cores (docs/unweighed-risk.md)
    python scripts/unweighed_risk.py --runs 100 --lifts box-2t5-40m-sand    # a quick look
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from refloat.scenario import load_scenario
from refloat.scenario.schema import Scenario
from refloat.studies.runner import run_study

ROOT = Path(__file__).resolve().parents[1]
PONTOON = "velayudhan2018-250m"
#: The controller options the table is for (the packaged pontoon pins them off, so they are set here).
OBSERVER = {"estimator": "observer", "breakout": "stepped"}


def lifts(names=None):
    """The packaged pontoon and every examples/lifts/ plan (or those whose file stem is in ``names``)."""
    all_lifts = [PONTOON] + sorted(str(p) for p in (ROOT / "examples" / "lifts").glob("*.toml"))
    if not names:
        return all_lifts
    return [lift for lift in all_lifts if Path(lift).stem in names]


def uncertain_inputs(scenario):
    """The [uncertainty] table of the study (module docstring) for ``scenario`` in its mode."""
    m = scenario.vessel.mass_kg
    k_p = scenario.seabed.breakout_factor
    table = {
        "vessel.mass_kg": {"dist": "uniform", "low": 0.9 * m, "high": 1.1 * m},
        "seabed.breakout_factor": {"dist": "uniform", "low": 0.5 * k_p, "high": 1.5 * k_p},
    }
    if scenario.mode == "physical":
        hull = scenario.physical.hull
        table["physical.hull.drag_heave"] = {"dist": "uniform", "low": 0.8 * hull.drag_heave, "high": 1.2 * hull.drag_heave}
        table["physical.hull.drag_bag"] = {"dist": "uniform", "low": 0.8 * hull.drag_bag, "high": 1.2 * hull.drag_bag}
        table["vessel.trapped_air_m3"] = {"dist": "uniform", "low": 0.0, "high": 0.01 * scenario.vessel.displacement_m3}
    else:
        z_w = scenario.hydrodynamics.z_w  # negative: a drag
        table["hydrodynamics.z_w"] = {"dist": "uniform", "low": 1.2 * z_w, "high": 0.8 * z_w}
    return table


def study_scenario(lift, mode, controller):
    """The lift's plan in ``mode`` with the controller options and the study's uncertain inputs only."""
    plan = load_scenario(lift, {"mode": mode, "controller": dict(controller)})
    doc = plan.model_dump(mode="json", exclude_none=True, by_alias=True)
    doc["uncertainty"] = uncertain_inputs(plan)  # replaces the file's table
    return Scenario.model_validate(doc)


def row(lift, mode, result, seconds):
    failures = result.risk["failures"]
    any_f = failures["any_failure"]
    lo, hi = any_f["wilson95"]
    parts = [f"{name} {block['count']}" for name, block in failures.items() if name != "any_failure" and block["count"]]
    verdict = "meets" if hi <= 0.02 else "misses"
    return (f"| {Path(lift).stem} | {mode} | {result.n_runs} | {any_f['count']} | {100 * any_f['probability']:.1f} % "
            f"| {100 * lo:.1f}–{100 * hi:.1f} % | {verdict} | {', '.join(parts) or '–'} | {seconds:.0f} s |")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--mode", choices=("paper", "physical", "both"), default="both")
    parser.add_argument("--lifts", nargs="*", help="file stems of the lifts (default: all)")
    parser.add_argument("--plan-controller", action="store_true",
                        help="each file's own controller options instead of the observer and stepped breakout")
    parser.add_argument("--out", type=Path, help="write the table as markdown here")
    args = parser.parse_args(argv)
    modes = ("paper", "physical") if args.mode == "both" else (args.mode,)
    controller = {} if args.plan_controller else OBSERVER
    lines = ["| lift | mode | runs | failed | P(any failure) | Wilson 95 % | <= 2 % upper bound | failures (runs) | time |",
             "|---|---|---|---|---|---|---|---|---|"]
    start = time.perf_counter()
    for lift in lifts(args.lifts):
        for mode in modes:
            t0 = time.perf_counter()
            scenario = study_scenario(lift, mode, controller)
            result = run_study(scenario, args.runs, seed=args.seed, figures=False, force=True)
            lines.append(row(lift, mode, result, time.perf_counter() - t0))
            print(lines[-1], flush=True)
    options = "each file's controller" if args.plan_controller else "controller.estimator = \"observer\", controller.breakout = \"stepped\""
    command = "python scripts/unweighed_risk.py " + " ".join(argv if argv is not None else sys.argv[1:])
    text = "\n".join(lines) + (f"\n\n{options}; seed {args.seed}; {time.perf_counter() - start:.0f} s in all "
                               f"(`{command.strip()}`)\n")
    if args.out:
        args.out.write_text(text)
    print(text.splitlines()[-1])
    return 0


if __name__ == "__main__":
    sys.exit(main())
