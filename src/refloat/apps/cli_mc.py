"""Click commands ``montecarlo`` and ``sweep`` (registered by :mod:`refloat.apps.cli`).

Both are :func:`refloat.studies.runner.run_study` with an output folder, after the checks
only a command line needs: the plan gate (warnings on stderr, exit 2 on errors unless
``--force``) and what ``--out`` may already hold.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import click

from refloat.apps.common import MODE, OutPath, Progress, command_line, default_out, fail, load, plan_gate, short_hash
from refloat.control.kinds import CONTROLLER_TYPES
from refloat.errors import RefloatError

__all__ = ["montecarlo", "sweep"]

_CONTROLLER = click.Choice(CONTROLLER_TYPES)


def _common(f):
    options = [
        click.option("--seed", type=int, default=None, help="Root seed of the study (default: the scenario's simulation.seed)."),
        click.option("--mode", type=MODE, default=None, help="Override the scenario's mode."),
        click.option("--controller", type=_CONTROLLER, default=None, help="Override the scenario's controller.type."),
        click.option("--batch-size", type=click.IntRange(min=1), default=None,
                     help="Runs per chunk (one compiled solver call each; default up to 250); does not change the results."),
        click.option("--workers", type=click.IntRange(min=1), default=1, show_default=True,
                     help="Local worker processes (1 = run in this process)."),
        click.option("--scheduler", default=None, metavar="ADDRESS",
                     help="Run on an existing Dask cluster, e.g. tcp://127.0.0.1:8786 (needs refloat[mc])."),
        click.option("--no-figures", is_flag=True, help="Skip the PNG figures."),
        click.option("--force", is_flag=True, help="Run even when the plan check refuses the lift (recorded in study.json)."),
        click.option("--allow-certain", is_flag=True,
                     help="Run even when nothing in the study is uncertain (every run the nominal lift, so its "
                          "intervals are no evidence of safety)."),
        click.option("--overwrite", is_flag=True,
                     help="Start afresh in an --out folder that holds another study or other files."),
    ]
    for option in reversed(options):  # click lists options in decorator order
        f = option(f)
    return f


def _check_uncertain(plan, allow_certain):
    """Refuse a study whose runs draw nothing (``StudyPlan.certain``) unless ``--allow-certain``.

    A separate flag rather than ``--force``: ``--force`` overrides the plan check's judgement
    of the lift, and one should not have to accept a refused lift to run a certain study,
    nor get a certain study by forcing past the plan check.
    """
    if not plan.certain or allow_certain:
        return
    sc = plan.scenario
    ignored = plan.ignored_uncertainty
    what = (f"its [uncertainty] inputs are all ones {sc.mode} mode does not read ({', '.join(ignored)})" if ignored
            else "it has no [uncertainty] table and no [[uncertainty.faults]]")
    runs = ("would differ only in sensor noise and current turbulence" if sc.mode == "physical"
            else "would all be the nominal lift")
    raise RefloatError(f"{sc.name}: nothing in the study is uncertain ({what}), so its {plan.n_runs} runs {runs} and "
                       "their failure intervals would be no evidence; give the plan an [uncertainty] table, or add "
                       "--allow-certain to run it anyway")


def _check_plans(plan, force):
    """The plan check of every design in the study (each sweep point is a plan) before any run.

    A warning several points of a sweep share (a default none of the swept fields touches, or
    one only some values of a swept field meet) is one line naming those points, not one line
    a point.
    """
    from refloat.plan.check import check_plan

    designs = [plan.design(gi) for gi in range(len(plan.groups))]
    reports = [check_plan(design) for design in designs]
    having = {}
    for gi, report in enumerate(reports):
        for w in report.warnings:
            having.setdefault(w.message, []).append(gi)
    shared = [message for message, points in having.items() if len(points) > 1]
    for message in shared:
        click.echo(f"warning: {_points_label(plan, having[message])}: {message}", err=True)
    overridden = []
    for (start, stop, overrides, _), design, report in zip(plan.groups, designs, reports):
        label = ("point " + ", ".join(f"{k}={v}" for k, v in overrides.items()) + ": ") if overrides else ""
        plan_gate(design, force, prefix=label, report=report, shown=shared)
        overridden += [label + e.message for e in report.errors]
    plan.force = bool(force)
    plan.plan_errors_overridden = overridden
    plan.command = command_line()  # recorded in the manifest


def _points_label(plan, points):
    """``all 6 points``, ``3 of 6 points (physical.valves.diameter_m=0.15)`` (the swept values that pick out
    exactly those points), or ``points 0, 4 of 6``."""
    n = len(plan.groups)
    if len(points) == n:
        return f"all {n} points"
    values = [{f"{k}={v}" for k, v in plan.groups[gi][2].items()} for gi in range(n)]
    common = set.intersection(*(values[gi] for gi in points)) - set.intersection(*values)  # a one-value --set tells none apart
    if common and [gi for gi in range(n) if common <= values[gi]] == list(points):
        return f"{len(points)} of {n} points ({', '.join(sorted(common))})"
    return f"points {', '.join(map(str, points))} of {n}"


def _check_study_out(plan, out, overwrite):
    """Before any run: resume only the same study; anything else in ``out`` needs --overwrite.

    With --overwrite the previous study's state (``study.json``, ``chunks/``) is removed
    so that none of its runs is mixed into the new tables; other files are replaced by
    name, as ``refloat run --overwrite`` does.
    """
    from refloat._io import check_output_dir

    out = Path(out)
    check_output_dir(out, overwrite=True)  # a file, an unwritable place: refused whatever the flag
    if not out.is_dir() or not any(p.is_file() for p in out.rglob("*")):
        return  # nothing in it yet (a study stopped before its first file leaves only chunks/)
    study = out / "study.json"
    try:
        old = json.loads(study.read_text(encoding="utf-8")) if study.is_file() else None
    except (OSError, ValueError):
        old = None
    if isinstance(old, dict) and old.get("study_hash") == plan.study_hash:
        return  # the same study: resume
    if not overwrite:
        what = (f"holds a different study ({old.get('scenario')}, {old.get('n_runs')} runs, seed {old.get('seed')})"
                if isinstance(old, dict) else "exists and is not empty")
        raise RefloatError(f"--out {out}: {what}; choose another --out or add --overwrite to start afresh")
    if study.is_file():
        study.unlink()
    shutil.rmtree(out / "chunks", ignore_errors=True)


def _execute(plan, out, batch_size, workers, scheduler, no_figures, overwrite=False):
    from refloat.studies.runner import StudyInterrupted, check_memory, open_pool, run_study

    # before anything is written (or removed by --overwrite): the results fit in memory, the cluster answers
    check_memory(plan)
    pool = open_pool(scheduler=scheduler) if scheduler else None
    try:
        _check_study_out(plan, out, overwrite)
        if plan.ignored_uncertainty:  # one line: the table names inputs this mode's run never reads
            click.echo(f"warning: {plan.scenario.mode} mode does not read {len(plan.ignored_uncertainty)} of the "
                       f"[uncertainty] inputs, left out of the study: {', '.join(plan.ignored_uncertainty)}", err=True)
        with Progress(f"{plan.kind} {plan.scenario.name} ({plan.scenario.mode} mode)", plan.n_runs, "run") as bar:
            result = run_study(plan, out_dir=out, batch_size=batch_size, workers=workers, executor=pool,
                               progress=bar, figures=not no_figures)
    except (StudyInterrupted, KeyboardInterrupt):
        click.echo("\ninterrupted; rerun the same command to resume", err=True)
        sys.exit(130)
    finally:
        if pool is not None:
            pool.close()  # run_study closed it already unless something failed before it ran
    click.echo(f"{result.n_runs} runs ({result.computed} computed, {result.reused} reused) -> {out}")
    click.echo(f"  {_timing_text(result)}")
    if plan.kind == "sweep":
        # the points are different plans: a failure count pooled over them is no one plan's risk
        click.echo("\n".join(_points_table(result.risk)))
        return
    for name, f in result.failures.items():
        lo, hi = f["wilson95"]
        click.echo(f"  {name:<20} {f['count']:>7}  {100 * f['probability']:6.2f} %  [{100 * lo:.2f}, {100 * hi:.2f}] %")
    faults = result.risk.get("faults") or {}
    if faults:
        click.echo("  faults drawn: runs with at least one, Wilson 95 %; expected 1 - (1 - p)^n")
    for label, f in faults.items():
        lo, hi = f["wilson95"]
        click.echo(f"  {label:<20} {f['runs_with']:>7}  {100 * f['fraction']:6.2f} %  [{100 * lo:.2f}, {100 * hi:.2f}] %"
                   f"  {f['faults_drawn']} faults, expected {100 * f['expected_fraction']:.2f} %")


def _timing_text(result):
    """The study's time, measured once (risk.json's ``timing``, which report.md quotes), and the writing after it.

    ``timing.elapsed_s`` ends when the last run is in: report.md is written after it, so
    it cannot hold the time its own writing (and the figures') takes; that is said apart.
    """
    timing = result.risk.get("timing") or {}
    written = max(0.0, result.elapsed_s - timing.get("elapsed_s", 0.0))
    if not timing.get("runs_per_s"):
        return f"all {result.reused} runs reused; wrote the tables and figures in {written:.1f} s"
    return (f"computed {timing['runs_computed']} runs in {timing['elapsed_s']:.1f} s ({timing['runs_per_s']:.3g} runs/s), "
            f"then wrote the tables and figures in {written:.1f} s")


def _points_table(risk):
    """Lines of a sweep's per-point table: the swept values, runs, failed runs, P(any failure) with its
    Wilson 95 % interval, and which failures they were."""
    swept = risk["study"]["swept"]
    header = ["point", *swept, "runs", "failed", "P(failure)", "Wilson 95 %", "failures"]
    rows = []
    for p in risk["points"]:
        f = p["failures"]["any_failure"]
        lo, hi = f["wilson95"]
        which = ", ".join(f"{name} {g['count']}" for name, g in p["failures"].items() if name != "any_failure" and g["count"])
        rows.append([str(p["point"]), *(f"{p['values'][k]:g}" if isinstance(p["values"][k], float) else str(p["values"][k])
                                        for k in swept),
                     str(p["n_runs"]), str(f["count"]), f"{100 * f['probability']:.1f} %",
                     f"[{100 * lo:.1f}, {100 * hi:.1f}] %", which or "-"])
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    right = set(range(1 + len(swept), len(header) - 1))  # numbers to the right, names and the list to the left

    def line(cells):
        return "  " + "  ".join(c.rjust(w) if i in right else c.ljust(w) for i, (c, w) in enumerate(zip(cells, widths))).rstrip()

    return ["  per point (each point is a plan of its own; failed: runs with any failure):", line(header), *map(line, rows)]


@click.command()
@click.argument("scenario")
@click.option("--runs", "n_runs", type=click.IntRange(min=1), default=1000, show_default=True, help="Number of runs N.")
@click.option("--out", type=OutPath(), default=None,
              help="Output folder (default: results/montecarlo-SCENARIO-MODE, SCENARIO a file's name without .toml); "
                   "rerun with the same arguments to resume.")
@_common
def montecarlo(scenario, n_runs, out, seed, mode, controller, batch_size, workers, scheduler, no_figures, force,
               allow_certain, overwrite):
    """Monte Carlo risk study of SCENARIO over its [uncertainty] table.

    Writes OUT/runs.parquet and runs.csv (one row per run), risk.json and report.md
    (probability of each failure with Wilson 95 % intervals) and fan, histogram and
    sensitivity figures. Results depend only on the scenario, --runs, --seed and
    --mode, never on --batch-size, --workers or --scheduler. A plan with nothing
    uncertain is refused (its runs would repeat the nominal lift) unless --allow-certain.
    """
    from refloat.studies.plan import montecarlo_plan

    try:
        scen = load(scenario, mode)
        plan = montecarlo_plan(scen, n_runs, scen.simulation.seed if seed is None else seed, mode, controller)
        _check_uncertain(plan, allow_certain)
        _check_plans(plan, force)
        _execute(plan, out or default_out(scenario, scen.mode, kind="montecarlo"), batch_size, workers, scheduler, no_figures, overwrite)
    except RefloatError as exc:
        fail(exc)


@click.command()
@click.argument("scenario")
@click.option("--set", "sets", multiple=True, required=True, metavar="PATH=V1,V2,...",
              help="Values of one scenario field (dotted path); repeat for a Cartesian product.")
@click.option("--runs-per-point", type=click.IntRange(min=0), default=0, show_default=True,
              help="0: one nominal run per point; R > 0: a Monte Carlo study of R runs per point.")
@click.option("--out", type=OutPath(), default=None,
              help="Output folder (default: results/sweep-SCENARIO-MODE-HASH, HASH naming the --set values); rerun "
                   "with the same arguments to resume.")
@_common
def sweep(scenario, sets, runs_per_point, out, seed, mode, controller, batch_size, workers, scheduler, no_figures,
          force, allow_certain, overwrite):
    """Parameter sweep of SCENARIO over the Cartesian product of the --set values.

    Example: refloat sweep velayudhan2018-250m --set bags.count=5,6,7
    --set actuators.max_purge_rate_m3_s=4,8 --set site.water_depth_m=250,300,350.
    Each point is a lift plan of its own (the controller is designed on it); the
    tables are those of 'refloat montecarlo' plus a 'point' column and one column per
    swept field.
    """
    from refloat.studies.plan import sweep_plan

    try:
        scen = load(scenario, mode)
        plan = sweep_plan(scen, list(sets), runs_per_point, scen.simulation.seed if seed is None else seed, mode, controller)
        _check_uncertain(plan, allow_certain)
        _check_plans(plan, force)
        _execute(plan, out or default_out(scenario, scen.mode, short_hash(sets), kind="sweep"), batch_size, workers, scheduler, no_figures, overwrite)
    except RefloatError as exc:
        fail(exc)
