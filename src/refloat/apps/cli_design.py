"""``refloat design SCENARIO``: the controller and equipment design from the plan (docs/design.md)."""

from __future__ import annotations

from pathlib import Path

import click

from refloat.apps.common import MODE, OutPath, handle_errors, load

__all__ = ["design"]


@click.command("design")
@click.argument("scenario")
@click.option("--mode", type=MODE, help="Override the scenario's mode.")
@click.option("--out", "out_file", type=OutPath(dir_okay=False, path_type=Path, example="lift-design.toml"),
              help="Write the complete scenario, every derived value explicit, as TOML.")
@click.option("--set", "sets", multiple=True, metavar="FIELD=VALUE", help="Override a scenario field (repeatable).")
@click.option("--weight-band/--no-weight-band", default=True, show_default=True,
              help="Run the designed controller on wrecks of mass -10 ... +10 %% of the plan's (9 runs) and print "
                   "the band of weight errors it holds.")
@handle_errors
def design(scenario, mode, out_file, sets, weight_band):
    """Print each designed gain, scale and equipment number with the rule that made it.

    It ends with the weight error band the designed controller holds: the band of wreck masses
    around the plan's (-10 ... +10 %, one batch of 9 runs) in which each run reaches the target
    band and holds it to the end, with the ascent and the pitch within their limits and no broach.
    """
    from refloat.plan.design import design_items, resolve

    sc = load(scenario, mode, sets)
    items = design_items(sc)
    resolved = resolve(sc)
    click.echo(f"{sc.name}: {sc.mode} mode, trip {sc.site.water_depth_m - sc.site.target_depth_m:g} m "
               f"(seabed {sc.site.water_depth_m:g} m -> target {sc.site.target_depth_m:g} m)")
    own = [i for i in items if (sc.mode == "physical") or not i.path.startswith("physical.")]
    width = max(len(i.path) for i in own)
    for item in own:
        value = f"{item.value:.5g}" if isinstance(item.value, float) else str(item.value)
        tag = "derived" if item.derived else "given  "
        click.echo(f"  {item.path:{width}s} = {value:>10s}  [{tag}] {item.rule if item.derived else ''}".rstrip())
    if sc.mode == "physical":
        from refloat.models.layout import bag_layout, pitch_stability

        bags = bag_layout(resolved)
        source = "[[physical.bags]] (given)" if sc.physical.bags else "compact default layout (refloat.models.layout)"
        click.echo(f"bag layout: {len(bags)} bags, {source}")
        click.echo("  x [m]: " + ", ".join(f"{b.x_m:.2f}" for b in bags))
        click.echo(f"  z [m]: {bags[0].z_m:.2f}" if len({b.z_m for b in bags}) == 1 else
                   "  z [m]: " + ", ".join(f"{b.z_m:.2f}" for b in bags))
        prof = pitch_stability(resolved)
        i = prof.worst
        click.echo(f"pitch stability along the ascent: {'stable' if prof.stable else 'UNSTABLE'}, smallest margin "
                   f"K_r/K_e = {float(prof.margin[i]):.3g} at {float(prof.depth_m[i]):.1f} m")
    from refloat.plan.check import check_plan

    report = check_plan(sc)
    q = report.quantities
    click.echo("lift margins along the ascent (plan check, refloat.plan.check):")
    click.echo(f"  {'depth [m]':>9s} {'lift margin':>11s} {'gas [kg]':>9s} {'pitch margin':>12s}")
    for row in report.margins:
        pitch = row.get("pitch_margin")
        click.echo(f"  {row['depth_m']:9.1f} {row['lift_margin']:11.3f} {row['gas_kg']:9.1f} "
                   f"{'-' if pitch is None else format(pitch, '.3f'):>12s}")
    for key, label, unit in (("fill_time_s", "fill to breakout", "s"),
                             ("predicted_peak_ascent_m_s", "predicted peak ascent after breakout", "m/s")):
        if q.get(key) is not None:
            click.echo(f"  {label}: {q[key]:.3g} {unit}")
    from refloat.plan.check import load_case_lines

    for line in load_case_lines(report):  # the contingencies: vessel.weight_contingency, seabed.breakout_contingency
        click.echo(f"  {line}")
    for level, message in report.lines():
        click.echo(f"{level}: {message}")
    click.echo("plan check: " + ("ok" if report.ok else f"REFUSED ({len(report.errors)} error(s)); "
                                 "'refloat run' will not simulate it without --force"))
    if weight_band:
        _print_weight_band(sc, report)
    if out_file is not None:
        from refloat._io import atomic_write_text

        atomic_write_text(out_file, resolved.to_toml())
        click.echo(f"wrote {out_file}")


def _print_weight_band(sc, report):
    """The weight error band of the designed controller (:func:`refloat.studies.weight.weight_sweep`), one row per mass."""
    from refloat.studies.weight import WEIGHT_ERRORS, band_text, weight_sweep

    span = f"vessel.mass_kg {100 * WEIGHT_ERRORS[0]:+g} ... {100 * WEIGHT_ERRORS[-1]:+g} % of the plan's {sc.vessel.mass_kg:g} kg"
    if report.errors:
        click.echo(f"weight error band: not computed ({span}): the plan check refuses the plan")
        return
    sweep = weight_sweep(sc)
    held = [r["held"] for r in sweep.rows]
    click.echo(f"weight error band the designed controller holds ({span}, {len(sweep.rows)} runs, {sweep.controller}): "
               f"{band_text(sweep.band, sweep.errors, held)}")
    click.echo(f"  held: reaches the {sc.simulation.target_band_m:g} m target band and holds it to the end, ascent <= "
               f"{sc.simulation.ascent_rate_limit_m_s:g} m/s, |pitch| <= {sc.simulation.pitch_limit_deg:g} deg, no broach")

    def f(v, fmt):
        return "-" if v is None else format(v, fmt)

    click.echo(f"  {'error':>7s} {'mass [kg]':>9s} {'ended':>10s} {'on target [s]':>13s} {'ascent [m/s]':>12s} "
               f"{'|pitch| [deg]':>13s} {'final [m]':>9s} {'held':>4s}")
    for r in sweep.rows:
        click.echo(f"  {100 * r['weight_error']:+6.1f}% {r['mass_kg']:9.0f} {r['termination_reason']:>10s} "
                   f"{f(r['time_to_target_s'], '.0f'):>13s} {f(r['max_ascent_rate_m_s'], '.3f'):>12s} "
                   f"{f(r['max_abs_pitch_deg'], '.2f'):>13s} {f(r['final_depth_m'], '.1f'):>9s} "
                   f"{'yes' if r['held'] else 'no':>4s}")
