"""The commands that run a scenario: ``run``, ``compare``, ``reproduce``; and ``validate``, ``scenarios``."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from refloat.apps.common import (
    FORCE,
    MODE,
    Group,
    OutPath,
    Progress,
    check_out,
    command_line,
    default_out,
    fail,
    handle_errors,
    load,
    parse_sets,
    plan_gate,
    short_hash,
)
from refloat.control.kinds import CONTROLLER_TYPES
from refloat.errors import RefloatError

__all__ = ["run", "scenarios", "validate", "reproduce", "compare"]


@click.command()
@click.argument("scenario", default="velayudhan2018-250m")
@click.option("--mode", type=MODE, help="Override the scenario's mode.")
@click.option("--controller", type=click.Choice(CONTROLLER_TYPES), help="Override the controller.")
@click.option("--out", "out_dir", type=OutPath(path_type=Path),
              help="Output folder [default: results/SCENARIO-MODE-CONTROLLER (SCENARIO: a file's name without .toml), plus a short hash of the --set values "
                   "and one of the --actual values].")
@click.option("--overwrite", is_flag=True, help="Replace the results in an existing, non-empty --out folder.")
@click.option("--no-figures", is_flag=True, help="Skip the figures.")
@click.option("--set", "sets", multiple=True, metavar="FIELD=VALUE", help="Override a scenario field, e.g. --set seabed.breakout_factor=0.35 (repeatable).")
@click.option("--actual", "actuals", multiple=True, metavar="FIELD=VALUE",
              help="The plant is not the plan: design the controller on the plan (the scenario and its --set), "
                   "and give the plant this value, e.g. --actual vessel.mass_kg=9800 (repeatable; as --set).")
@click.option("--output-interval", "output_interval", metavar="SECONDS|step",
              help="Write the series every SECONDS (simulation.output_interval_s), or at every integration step "
                   "('step'), where the summary's peaks are taken.")
@FORCE
@handle_errors
def run(scenario, mode, controller, out_dir, overwrite, no_figures, sets, actuals, output_interval, force):
    """Run SCENARIO (a packaged name or a .toml file) and write results.

    SCENARIO defaults to velayudhan2018-250m; 'refloat scenarios' lists the packaged
    ones. --mode paper replicates the paper's 2-DOF model (lumped bags, volumetric gas
    rates); --mode physical adds per-bag gas law, spill, purge valves, a finite gas
    supply and a time-dependent breakout (docs/paper-mode.md, docs/physical-mode.md).

    --set takes the dotted key names of a scenario file (units in the names):
    'refloat scenarios show velayudhan2018-250m' prints a complete file, and
    docs/physical-mode.md lists every [physical] field with its default (e.g. --set
    vessel.mass_kg=9500 --set physical.valves.diameter_m=0.15). 'refloat validate
    FILE --set ...' checks them without running.

    --actual takes the same FIELD=VALUE: the plan (with its --set) designs the controller and
    the equipment, and the plant the run meets has these values instead, as a wreck heavier
    than its estimate would (--actual vessel.mass_kg=9600). The summary and the manifest
    record them.

    Writes timeseries.csv, summary.json, scenario.toml, figures/*.png and manifest.json;
    an existing result is never replaced unless --overwrite is given.
    """
    from refloat.simulation import Simulation
    from refloat.studies.compare import verdict

    sc = load(scenario, mode, sets)
    if output_interval is not None:
        sc = load(scenario, mode, (*sets, f"simulation.output_interval_s={_output_interval(sc, output_interval)!r}"))
    from refloat.models.modes import ignored_settings_line
    from refloat.simulation import actual_plant

    actual = parse_sets(actuals, "--actual")
    actual_plant(sc, actual, controller, option="--actual")  # refused in one line before anything is written
    # a series written at another interval is another result: its own default folder
    out_dir = out_dir or _default_run_out(scenario, sc, controller, (*sets, f"--output-interval={output_interval}") if output_interval else sets,
                                          actuals)
    check_out(out_dir, overwrite)
    plan_gate(sc, force)
    ignored = ignored_settings_line(sc, controller)
    if ignored:
        click.echo(f"warning: {ignored}", err=True)
    with Progress(f"{sc.name} ({sc.mode} mode)", sc.simulation.duration_s, "sim-s") as bar:
        result = Simulation(sc, controller, force=force, actual=actual).run(progress=bar.fraction)
        end = result.summary[0]["end_time_s"]
        if end is not None and end < sc.simulation.duration_s:  # surfaced, resettled, ...: not the whole duration
            bar.end(round(end), f"ended early at {end:.0f} of {sc.simulation.duration_s:g} sim-s "
                                f"({result.summary[0]['termination_reason']})")
    s = result.summary[0]
    if s["termination_reason"] == "diverged":
        fail(f"simulation of {sc.name} diverged at t = {s['end_time_s']:.1f} s (non-finite state); "
              "reduce simulation.time_step_s or check the scenario's numbers", 3)
    # the folder was checked above with the command's own options; an earlier result there is --overwrite's to replace
    result.save(out_dir, overwrite=overwrite, figures=not no_figures, command=command_line(), option="--out")
    click.echo(_summary_text(sc, result.controller, s))
    if actual:
        click.echo(_actual_text(sc, actual))
    # the limits L1-L3 as 'refloat compare' judges them: a run past a limit is never left to be read off the numbers
    click.echo(f"  verdict: {verdict(s, sc)}")
    if result.plan is not None and result.plan.errors:  # a forced run is never reported as a safe plan
        click.echo(f"  UNSAFE plan: run with --force past {len(result.plan.errors)} plan-check error(s) "
                   f"({', '.join(e.field for e in result.plan.errors)})")
    click.echo(f"wrote {out_dir}/")


def _output_interval(sc, text):
    """Seconds of ``--output-interval`` (a number or ``step``), a whole number of integration steps."""
    from refloat.result.metrics import integration_step_s

    step = integration_step_s(sc)
    if text.strip().lower() == "step":
        return step
    try:
        value = float(text)
    except ValueError:
        raise RefloatError(f"--output-interval: '{text}' is not a number of seconds; give e.g. 1.0, or 'step'") from None
    n = value / step if value > 0 else 0.0
    if not (value > 0 and abs(n - round(n)) < 1e-9 * max(1.0, n) and round(n) >= 1):
        raise RefloatError(f"--output-interval: {text} s must be a whole number (>= 1) of integration steps ({step:g} s); "
                           f"give e.g. {step * max(1, round(n)):g}, or 'step'")
    return value


def _default_run_out(scenario, sc, controller, sets, actuals=()):
    """results/<scenario>-<mode>-<controller>[-<hash of the --set values>][-actual-<hash of the --actual values>]:
    one folder per distinct run (<scenario>: :func:`~refloat.apps.common.scenario_stem`)."""
    return default_out(scenario, sc.mode, controller or sc.controller.type, short_hash(sets) if sets else "",
                       f"actual-{short_hash(actuals)}" if actuals else "")


def _actual_text(sc, actual):
    """``  plant differs from the plan: vessel.mass_kg = 9600 (plan 9320)``."""
    def plan_value(path):
        value = sc
        try:
            for key in path.split("."):
                value = value[int(key)] if key.isdigit() else getattr(value, key)
        except (AttributeError, IndexError, KeyError, TypeError):
            return None
        return value if isinstance(value, (int, float, str, bool)) else None

    shown = []
    for path, value in actual.items():
        was = plan_value(path)
        shown.append(f"{path} = {value!r}" + ("" if was is None else f" (plan {was!r})"))
    return "  plant differs from the plan: " + ", ".join(shown) + " (the controller was designed on the plan)"


def _summary_text(sc, controller, s):
    from refloat.physics.faults import CHARGE_KINDS

    def f(v, fmt):
        return "—" if v is None else format(v, fmt)

    ended = s["termination_reason"] == "surfaced"  # paper mode ends at the surface; physical mode goes on
    lines = [
        f"{sc.name}: {sc.mode} mode, {controller} controller, ended by {s['termination_reason']}"
        + (f" ({s['surfaced_part']} reached the surface)" if ended and s.get("surfaced_part") else "")
        + f" at {f(s['end_time_s'], '.0f')} s",
        f"  breakout {f(s['breakout_time_s'], '.1f')} s, required lift {s['required_lift_force_n']:.2f} N",
        f"  max ascent rate {f(s['max_ascent_rate_m_s'], '.3f')} m/s (limit {sc.simulation.ascent_rate_limit_m_s:g}), "
        f"max |pitch| {f(s['max_abs_pitch_deg'], '.2f')} deg (limit {sc.simulation.pitch_limit_deg:g})",
        f"  time to target {'not reached' if s['time_to_target_s'] is None else format(s['time_to_target_s'], '.0f') + ' s'}, overshoot {f(s['overshoot_m'], '.3f')} m, "
        f"steady-state error {f(s['steady_state_error_m'], '.3f')} m",
    ]
    if s.get("broached"):
        impact = s.get("impact_speed_m_s")
        lines.append(
            f"  surface phase: {s['surfaced_part']} reached the surface at {f(s['surfaced_time_s'], '.0f')} s, "
            f"{f(s['time_at_surface_s'], '.0f')} s at the surface, {f(s['gas_vented_surface_kg'], '.1f')} kg vented "
            "by capsized bags"
            + ("" if impact is None or impact != impact else
               f"; landed back at {impact:.2f} m/s (limit {sc.simulation.impact_speed_limit_m_s:g})"))
    for fault in s.get("faults", []):  # physical mode: what each fault did
        what = "charge" if fault["kind"] in CHARGE_KINDS else "bag"
        target = f", {what} {fault['target']}" if fault["target"] is not None else ""
        when = "never started" if fault["started_s"] is None else f"from {fault['started_s']:.1f} s"
        lost = f", {fault['gas_lost_kg']:.1f} kg of gas lost" if fault["gas_lost_kg"] > 0 else ""
        lines.append(f"  fault {fault['kind']}{target}: {when}{lost}")
    if s.get("sensor_dropouts"):
        lines.append(f"  {s['sensor_dropouts']} depth samples lost (the controller held its command)")
    return "\n".join(lines)


@click.group(cls=Group, invoke_without_command=True)
@click.option("--examples", is_flag=True,
              help="List the example lifts shipped with refloat (examples/lifts: 2.5-200 t, 30-600 m, and mud/, "
                   "plans the check refuses with their fixes); each loads by its name.")
@click.pass_context
def scenarios(ctx, examples):
    """List the packaged scenarios (or the example lifts, --examples; or 'show NAME')."""
    if ctx.invoked_subcommand is None:
        from refloat.scenario import list_examples, list_packaged, packaged_text

        names = list_examples() if examples else list_packaged()
        width = max([22, *map(len, names)]) + 2
        for name in names:
            click.echo(f"{name:{width}s} {_description(packaged_text(name))}")
        if not examples:
            click.echo(f"({len(list_examples())} example lifts more: refloat scenarios --examples)")


def _description(text):
    """The ``description`` of a scenario's TOML text (read, not validated: a list need not load each plan)."""
    import tomllib

    return str(tomllib.loads(text).get("description", ""))


@scenarios.command("show")
@click.argument("name")
@handle_errors
def scenarios_show(name):
    """Print a packaged scenario or example lift as TOML (a starting point for your own file)."""
    from refloat.scenario import packaged_text

    click.echo(packaged_text(name), nl=False)


@click.command()
@click.argument("file")
@click.option("--mode", type=MODE, help="Check with the mode overridden (the plan check then uses that mode's model).")
@click.option("--set", "sets", multiple=True, metavar="FIELD=VALUE", help="Check with a field overridden, as 'run --set' (repeatable).")
@handle_errors
def validate(file, mode, sets):
    """Check a scenario file (and any --set/--mode) and its lift plan (refloat.plan.check), printing every problem at once."""
    from refloat.errors import ScenarioError
    from refloat.plan.check import check_plan
    from refloat.scenario import validate_file

    problems = validate_file(file)
    if problems:
        for p in problems:
            click.echo(f"{file}: {p}", err=True)
        sys.exit(2)
    try:
        sc = load(file, mode, sets)
    except ScenarioError as exc:
        for p in exc.problems:
            click.echo(p, err=True)
        sys.exit(2)
    report = check_plan(sc)
    for w in report.warnings:
        click.echo(f"warning: {file}: {w.message}", err=True)
    if report.errors:
        for e in report.errors:
            click.echo(f"{file}: {e.message}", err=True)
        sys.exit(2)
    from refloat.plan.check import load_case_lines

    for line in load_case_lines(report):
        click.echo(f"{file}: {line}")
    click.echo(f"{file}: ok")


@click.command()
@click.argument("paper", default="velayudhan2018")
@click.option("--mode", type=click.Choice(["paper", "physical", "both"]), default="paper", show_default=True)
@click.option("--out", "out_dir", type=OutPath(path_type=Path), default=None,
              help="Output folder [default: results/reproduce-PAPER-MODE].")
@click.option("--overwrite", is_flag=True, help="Replace the results in an existing, non-empty --out folder.")
@handle_errors
def reproduce(paper, mode, out_dir, overwrite):
    """Run a paper's cases and compare refloat's figures with the paper's."""
    from refloat.apps.reproduce import PAPERS
    from refloat.apps.reproduce import reproduce as run_reproduction
    from refloat.scenario import load_scenario

    if paper not in PAPERS:
        raise RefloatError(f"PAPER: no paper named '{paper}'; choose one of {', '.join(PAPERS)}")
    out_dir = out_dir or Path("results") / f"reproduce-{paper}-{mode}"
    check_out(out_dir, overwrite)
    modes = ("paper", "physical") if mode == "both" else (mode,)
    if "physical" in modes:
        modes = ("paper", *[m for m in modes if m != "paper"])
    for m in modes:  # every case is checked before the first one runs
        for name in PAPERS.get(paper, ()):
            plan_gate(load_scenario(name, {"mode": m}), prefix=f"{name} ({m}): ")
    with Progress(f"{paper}", len(PAPERS[paper]) * len(modes), "run") as bar:
        run_reproduction(paper, out_dir, modes, progress=bar, command=command_line())
    click.echo((out_dir / "reproduction.md").read_text(encoding="utf-8"))
    click.echo(f"wrote {out_dir}/reproduction.md and reproduction.json")


@click.command()
@click.argument("scenario", default="velayudhan2018-250m")
@click.option("--mode", type=MODE, help="Override the scenario's mode.")
@click.option("--out", "out_dir", type=OutPath(path_type=Path), default=None,
              help="Output folder [default: results/compare-SCENARIO-MODE].")
@click.option("--overwrite", is_flag=True, help="Replace the results in an existing, non-empty --out folder.")
@FORCE
@handle_errors
def compare(scenario, mode, out_dir, overwrite, force):
    """Run the baselines (uncontrolled, smc, pid) and the supervisor on one scenario."""
    from refloat.studies.compare import compare as run_compare

    sc = load(scenario, mode)
    out_dir = out_dir or default_out(scenario, sc.mode, kind="compare")
    check_out(out_dir, overwrite)
    plan_gate(sc, force)
    from refloat.studies.compare import BASELINES

    with Progress(f"{sc.name} ({sc.mode} mode)", len(BASELINES), "run") as bar:
        text = run_compare(sc, out_dir, progress=bar, force=force, command=command_line())
    click.echo(text)
    click.echo(f"wrote {out_dir}/compare.json, compare.md and compare.png")
