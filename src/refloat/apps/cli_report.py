"""``refloat report``: the lift-plan dossier, one self-contained HTML file (docs/report.md).

``refloat report SCENARIO`` computes a bundle (:func:`refloat.report.compute.compute_bundle`)
into a temporary folder (kept with ``--keep DIR``) and then takes the same path as
``refloat report DIR`` for a folder already computed: load the bundle, build the dossier,
render the HTML, write it atomically. ``refloat report --rerun FILE.html`` recomputes a
report from the scenario and options it embeds and says whether its numbers match.

Exit codes: 0 when the report was written, also for a plan the check refuses (the report
then says "refused" and why; nothing is simulated unless ``--force``) and for an unsafe
plan: the report is the answer, the verdict line says which it is. 2 for bad input
(nothing written). With ``--rerun``: 0 when every number matches, 1 when some differ.
"""

from __future__ import annotations

import contextlib
import sys
import tempfile
from pathlib import Path

import click

from refloat.apps.common import MODE, OutPath, Progress, command_line, default_out, handle_errors, load
from refloat.errors import RefloatError

__all__ = ["report", "verdict_line"]

_DEFAULT_SCENARIO = "velayudhan2018-250m"


def _names(text):
    """``"a,b, c"`` -> ``("a", "b", "c")``; None -> ()."""
    return () if text is None else tuple(name.strip() for name in text.split(",") if name.strip())


def _write_html(bundle, out, acceptable_risk):
    """Build the dossier of a loaded bundle, render it, write it atomically; return the dossier."""
    from refloat._io import atomic_write_text
    from refloat.report.dossier import build_dossier
    from refloat.report.html import render_html

    dossier = build_dossier(bundle, acceptable_risk=acceptable_risk)
    atomic_write_text(out, render_html(dossier))
    return dossier


def verdict_line(verdict):
    """``verdict: <sentence>``, the status named first unless the sentence begins with it."""
    status, sentence = verdict["status"], verdict["sentence"]
    return f"verdict: {sentence}" if sentence.lower().startswith(status) else f"verdict: {status}: {sentence}"


def _say_verdict(dossier, out):
    click.echo(verdict_line(dossier["verdict"]))
    click.echo(f"wrote {out}")


def _plan_lines(manifest):
    """The plan check's findings, on stderr as the other commands show them."""
    for message in manifest.get("plan_warnings", []):
        click.echo(f"warning: {message}", err=True)
    if manifest.get("forced"):
        for message in manifest.get("plan_errors", []):
            click.echo(f"warning: plan check overridden by --force: {message}", err=True)
    elif manifest.get("refused"):
        for message in manifest.get("plan_errors", []):
            click.echo(f"refused: {message}", err=True)


@click.command("report")
@click.argument("source", required=False, metavar="[SCENARIO|DIR]")
@click.option("--out", "out", type=OutPath(path_type=Path, example="report.html"), default=None,
              help="HTML file to write [default: results/report-SCENARIO.html].")
@click.option("--runs", type=int, default=None, help="Monte Carlo runs [default: 200].")
@click.option("--seed", type=int, default=None, help="Seed of the whole report [default: the scenario's simulation.seed].")
@click.option("--skip", metavar="PARTS", default=None, help="Comma-separated parts to leave out: compare, faults, montecarlo, weight.")
@click.option("--keep", type=OutPath(path_type=Path, example="results/report-runs"), default=None,
              help="Keep the computed bundle in this folder ('refloat report DIR' reads it again).")
@click.option("--set", "sets", multiple=True, metavar="FIELD=VALUE",
              help="Override a scenario field, as 'run --set' (repeatable).")
@click.option("--mode", type=MODE, default=None, help="Override the scenario's mode.")
@click.option("--acceptable-risk", "acceptable_risk", type=float, default=None,
              help="Probability of failure up to which the plan is called safe [default: 0.05].")
@click.option("--force", is_flag=True, help="Simulate even when the plan check refuses the lift (recorded in the manifest).")
@click.option("--overwrite", is_flag=True, help="Replace an existing --out file (and the files of a non-empty --keep folder).")
@click.option("--rerun", type=click.Path(path_type=Path), default=None, metavar="FILE.html",
              help="Recompute a report from the scenario and options it embeds and compare its numbers.")
@handle_errors
def report(source, out, runs, seed, skip, keep, sets, mode, acceptable_risk, force, overwrite, rerun):
    """Write the lift-plan dossier of SCENARIO (or of a computed DIR) as one self-contained HTML file.

    SCENARIO (a packaged name or a .toml file; default velayudhan2018-250m) is run as
    'refloat run', 'compare', 'faults' and 'montecarlo' do, into a temporary bundle
    folder (--keep DIR keeps it); DIR is such a bundle, or one result folder of those
    commands. The report has the plan, the design, the plan checks, the nominal lift,
    the controller comparison, the fault battery, the Monte Carlo risk, the outcome
    against weight error (-10 ... +10 % of the mass, as 'refloat design' prints it), the
    assumptions and the manifest, and a verdict at the top: safe, unsafe or refused.
    A plan the check refuses is reported as refused (exit 0) without a simulation
    unless --force.

    'refloat report --rerun FILE.html' recomputes the numbers of a report from the
    scenario and options it embeds: exit 0 when all match, 1 when some differ.
    """
    from refloat.report.html import require_libraries

    command = command_line()
    # a missing extra is said before minutes of simulation, not after
    parts = _names(skip)
    computes = rerun is not None or source is None or not Path(source).is_dir()
    require_libraries(tables=computes and "montecarlo" not in (parts or ()))
    if rerun is not None:
        _rerun(rerun, source, keep, overwrite, command,
               {"--out": out, "--runs": runs, "--seed": seed, "--skip": skip, "--set": sets, "--mode": mode,
                "--acceptable-risk": acceptable_risk, "--force": force})
        return
    from refloat.report.compute import DEFAULT_RUNS, check_options
    from refloat.report.dossier import DEFAULT_ACCEPTABLE_RISK

    check_options(DEFAULT_RUNS if runs is None else runs, seed, parts,
                  DEFAULT_ACCEPTABLE_RISK if acceptable_risk is None else acceptable_risk)
    if source is not None and Path(source).is_dir():
        given = _given({"--runs": runs, "--seed": seed, "--skip": skip, "--keep": keep, "--set": sets, "--mode": mode,
                        "--force": force})
        if given:
            raise RefloatError(f"{given[0]}: {source} is a folder of computed results, which {given[0]} cannot "
                               f"change; give a SCENARIO to compute a report with {given[0]}")
        _from_folder(Path(source), out, acceptable_risk, overwrite)
        return
    source = source or _DEFAULT_SCENARIO
    _from_scenario(source, load(source, mode, sets), out, keep, overwrite, command,
                   dict(runs=DEFAULT_RUNS if runs is None else runs, seed=seed, skip=parts, force=force,
                        acceptable_risk=DEFAULT_ACCEPTABLE_RISK if acceptable_risk is None else acceptable_risk))



@contextlib.contextmanager
def _progress():
    """A ``progress(done, total, label)`` that opens its bar on the first call: a refused plan
    (nothing simulated, never called) shows none."""
    with contextlib.ExitStack() as stack:
        bars = []

        def bar(done, total, label):
            if not bars:
                bars.append(stack.enter_context(Progress(label, total, "run")))
            bars[0](done, total, label)

        yield bar


def _given(options):
    """The names of the options given on the command line (a value other than None, False or ())."""
    return [name for name, value in options.items() if value is not None and value is not False and value != ()]


def _default_out(source):
    """results/report-NAME.html, NAME what the user gave: a scenario file's stem, a packaged name, a folder's name.

    A folder is named by itself, not by its scenario's ``name`` field, for the reason
    :func:`~refloat.apps.common.scenario_stem` gives (``refloat run my.toml`` wrote ``results/my-...``).
    """
    if Path(source).is_dir():
        return Path("results") / f"report-{Path(source).resolve().name}.html"
    return default_out(source, kind="report", suffix=".html")


def _from_folder(folder, out, acceptable_risk, overwrite):
    from refloat.report.bundle import load_bundle
    from refloat._io import check_output_file

    bundle = load_bundle(folder)
    path = out or _default_out(folder)
    check_output_file(path, overwrite, must_exist_parent=out is not None, kind="HTML file")
    _say_verdict(_write_html(bundle, path, acceptable_risk), path)


def _from_scenario(source, sc, out, keep, overwrite, command, options):
    from refloat.report.bundle import load_bundle
    from refloat.report.compute import compute_bundle
    from refloat._io import check_output_dir, check_output_file

    path = out or _default_out(source)
    check_output_file(path, overwrite, must_exist_parent=out is not None, kind="HTML file")
    if keep is not None:
        check_output_dir(keep, overwrite, option="--keep")
    with tempfile.TemporaryDirectory(prefix="refloat-report-") as tmp:
        folder = keep if keep is not None else Path(tmp) / "bundle"
        with _progress() as bar:
            compute_bundle(sc, folder, command=command, progress=bar, overwrite=overwrite, **options)
        bundle = load_bundle(folder)
        _plan_lines(bundle.manifest)
        dossier = _write_html(bundle, path, options["acceptable_risk"])
    _say_verdict(dossier, path)
    if keep is not None:
        click.echo(f"kept the bundle in {keep}/")


def _rerun(path, source, keep, overwrite, command, others):
    from refloat.report.rerun import read_report, report_options, rerun_report

    if source is not None:
        raise RefloatError(f"--rerun: also given {source}; a rerun takes its scenario from the report, so give "
                           "either SCENARIO|DIR or --rerun FILE.html")
    given = _given(others)
    if given:
        raise RefloatError(f"{given[0]}: --rerun takes the report's own options; give --rerun FILE.html alone (or with --keep DIR)")
    doc = read_report(path)
    report_options(doc, path)  # refused before anything runs
    with _progress() as bar:
        result = rerun_report(path, keep=keep, progress=bar, command=command, overwrite=overwrite)
    click.echo(result.text())
    if keep is not None:
        click.echo(f"kept the bundle in {keep}/")
    if not result.ok:
        sys.exit(1)
