"""``refloat faults SCENARIO``: the standard fault battery of a lift plan (docs/faults.md)."""

from __future__ import annotations

from pathlib import Path

import click

from refloat.apps.common import FORCE, OutPath, Progress, command_line, default_out, handle_errors, load, plan_gate

__all__ = ["faults"]


def _names(text):
    """``"a,b, c"`` -> ``["a", "b", "c"]``; None stays None (everything)."""
    if text is None:
        return None
    return [name.strip() for name in text.split(",") if name.strip()]


@click.command("faults")
@click.argument("scenario", default="velayudhan2018-250m")
@click.option("--out", "out_dir", type=OutPath(path_type=Path), default=None,
              help="Output folder [default: results/faults-SCENARIO].")
@click.option("--controllers", metavar="NAMES", default=None,
              help="Comma-separated controller kinds [default: every kind that lifts].")
@click.option("--kinds", metavar="NAMES", default=None, help="Comma-separated fault kinds [default: all].")
@click.option("--moments", metavar="NAMES", default=None,
              help="Comma-separated moments: breakout, mid_ascent, near_target [default: all three].")
@click.option("--set", "sets", multiple=True, metavar="FIELD=VALUE",
              help="Override a scenario field, as 'run --set' (repeatable).")
@click.option("--no-figures", is_flag=True, help="Skip the figures.")
@click.option("--overwrite", is_flag=True, help="Replace the results in an existing, non-empty --out folder.")
@FORCE
@handle_errors
def faults(scenario, out_dir, controllers, kinds, moments, sets, no_figures, overwrite, force):
    """Run the standard fault battery of SCENARIO: each fault kind at three moments under each controller.

    Faults exist in physical mode only: a paper-mode scenario is run in physical mode
    (said on stderr and in the manifest). Each controller's runs, the fault-free
    reference first, are one batch. Writes battery.md (rules, overview, table),
    battery.json (the same rows with the column definitions), figures/F*.png (depth
    and pitch per fault class against the fault-free run) and manifest.json; an
    existing result is never replaced unless --overwrite is given.
    """
    from refloat._io import check_output_dir
    from refloat.studies.battery import KINDS, LIFTING_CONTROLLERS, MOMENTS, NOT_LIFTING, battery_plan, run_battery, select
    from refloat.studies.battery_report import battery_markdown, write_battery

    chosen = dict(controllers=select(_names(controllers), LIFTING_CONTROLLERS, "--controllers", NOT_LIFTING),
                  kinds=select(_names(kinds), KINDS, "--kinds"), moments=select(_names(moments), MOMENTS, "--moments"))
    sc = load(scenario, None, sets)
    out_dir = out_dir or default_out(scenario, kind="faults")
    check_output_dir(out_dir, overwrite)
    plan = battery_plan(sc, **chosen)
    if plan.converted_from_paper:
        click.echo(f"note: {sc.name} is a paper-mode plan; faults exist in physical mode only, so the battery runs "
                   "it in physical mode", err=True)
    for line in plan.skipped:
        click.echo(f"note: not run: {line}", err=True)
    plan_gate(plan.scenario, force)
    with Progress(f"faults {sc.name}", plan.n_runs, "run") as bar:
        result = run_battery(plan, progress=bar, force=force)
    write_battery(result, out_dir, figures=not no_figures, overwrite=overwrite,
                  command=command_line())
    text = battery_markdown(result)
    start = text.index("## Overview")
    click.echo(text[start:text.index("## Table")].rstrip())
    click.echo(f"{plan.n_runs} runs in {result.elapsed_s:.1f} s; wrote {out_dir}/battery.md, battery.json"
               + ("" if no_figures else ", figures/") + " and manifest.json")
