"""Click command ``tune`` (registered by :mod:`refloat.apps.cli`, like ``montecarlo``)."""

from __future__ import annotations

import shlex
import sys

import click

from refloat.apps.common import MODE, OutPath, Progress, fail, load
from refloat.errors import RefloatError

__all__ = ["tune"]


def _progress(evaluations, budget_s=None):
    """``progress(event)`` of the search: a bar over the evaluations on a terminal, one line per
    evaluation otherwise; ``progress.close()`` ends the bar."""
    bar = Progress("tuning", evaluations, "eval")
    bar = bar.__enter__() if bar.tty else None

    def best_text(best):
        if best["feasible"]:
            return f"best {best['objective_s']:.1f} s (feasible)"
        return f"best infeasible (violation {best['violation']:.3g})"

    def progress(event):
        if event["phase"] == "search":
            text = f"eval {event['evals']}, {best_text(event['best'])}, {evaluations - event['evals']} evaluations left"
            if budget_s is not None:
                text += f" (or {event['left_s']:.0f} s)"
            if bar is not None and progress.open:
                bar(event["evals"], label=f"tuning: {text}")
            else:
                click.echo(f"tune: {text}", err=True)
        elif event["phase"] == "validation":
            close()
            click.echo(f"tune: validating before/after on {event['n_runs']} fresh runs (seed {event['seed']})", err=True)

    def close():
        if bar is not None and progress.open:
            bar.__exit__(None, None, None)
        progress.open = False

    progress.open = bar is not None
    progress.close = close
    return progress


@click.command()
@click.argument("scenario")
@click.option("--out", type=OutPath(file_okay=False), required=True, help="Output folder (must not exist, or be empty).")
@click.option("--mode", type=MODE, default=None, help="Override the scenario's mode.")
@click.option("--runs", "n_runs", type=int, default=200, show_default=True,
              help="Runs per evaluation: the same sampled plants and seeds for every candidate.")
@click.option("--evaluations", type=click.IntRange(min=1), default=50, show_default=True,
              help="Budget of the search: candidates evaluated (the scenario's own controller first); the same command "
                   "finds the same controller on any machine.")
@click.option("--budget-s", type=float, default=None,
              help="Also stop the search after this wall time [s] (default: none; a wall-time budget makes the result "
                   "depend on the machine's speed).")
@click.option("--target", type=float, default=0.01, show_default=True,
              help="Largest allowed probability of each failure (ascent, pitch, overshoot over 0.5 m, surfacing, re-landing).")
@click.option("--confidence", type=float, default=0.8, show_default=True,
              help="Confidence of the search's count rule: failures allowed in --runs runs (0 of 200 at 1 %).")
@click.option("--seed", type=int, default=None, help="Root seed of the search sample (default: simulation.seed).")
@click.option("--validation-runs", type=click.IntRange(min=0), default=400, show_default=True,
              help="Runs of the before/after validation on a fresh sample (0: none).")
@click.option("--validation-seed", type=int, default=None, help="Root seed of the validation sample (default: --seed + 1).")
@click.option("--max-evals", type=int, default=None, hidden=True, help="The former name of --evaluations.")
@click.option("--method", type=click.Choice(["cobyqa", "de"]), default="cobyqa", show_default=True,
              help="Optimiser: COBYQA from the scenario's values (local, few evaluations) or differential evolution (global).")
def tune(scenario, out, mode, n_runs, evaluations, budget_s, target, confidence, seed, validation_runs, validation_seed,
         max_evals, method):
    """Tune the controller of SCENARIO under its [uncertainty] table.

    Minimises the mean time to target subject to P(ascent over limit), P(pitch over
    limit), P(more than 0.5 m above the target) and P(re-landing) each <= --target on
    --runs sampled plants (the same for every candidate), with scipy's COBYQA (or
    differential evolution), then validates the nominal and tuned controllers on a fresh sample.
    Writes OUT/tuned.toml, risk.md, risk.json, convergence.png/.csv and manifest.json;
    prints the before/after table. When no candidate meets the targets (or the validation
    fails one), tuned.toml is headed NOT SAFE, a last line says which failure broke, and the
    exit code is 1. Ctrl-C ends the search and writes the best found so
    far (validated); a second Ctrl-C abandons the run (nothing written, exit 130).
    """
    from refloat.studies.tuning import tune as run_tune
    from refloat.studies.tuning_report import check_out_dir, risk_table_markdown, write_outputs

    command = "refloat tune " + " ".join(shlex.quote(a) for a in sys.argv[2:])
    progress = None
    try:
        check_out_dir(out)
        # --mode is applied while loading, so a problem only that mode has is reported as one line
        scen = load(scenario, mode, blame_mode=False)
        if max_evals is not None:  # the former name; the budget is one number of evaluations
            evaluations = max_evals
        progress = _progress(evaluations, budget_s)
        result = run_tune(scen, n_runs=n_runs, budget_s=budget_s, target=target, confidence=confidence,
                          seed=scen.simulation.seed if seed is None else seed, validation_runs=validation_runs,
                          validation_seed=validation_seed, max_evals=evaluations, progress=progress,
                          method=method)
        progress.close()
        if result.stop_reason == "interrupted":
            click.echo("tune: interrupted; writing the best found so far (Ctrl-C again abandons it)", err=True)
        # written into a temporary folder renamed at the end: a Ctrl-C here leaves nothing
        write_outputs(result, out, command)
    except KeyboardInterrupt:
        if progress is not None:
            progress.close()
        fail("interrupted; nothing written", 130)
    except RefloatError as exc:
        if progress is not None:
            progress.close()
        fail(str(exc).splitlines()[0])
    s = result.search
    click.echo(f"tune: {s['evaluations']} evaluations in {s['elapsed_s']:.0f} s ({result.stop_reason}); wrote {out}", err=True)
    click.echo(risk_table_markdown(result), nl=False)
    if not result.meets_targets:  # ran, but found nothing within the targets: not a tuned controller
        click.echo(f"error: tune: the targets were not met: {result.shortfall()}; {out}/tuned.toml is marked NOT SAFE "
                   "(raise --evaluations or --runs, or relax --target)", err=True)
        sys.exit(1)
