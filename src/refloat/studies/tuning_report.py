"""What ``refloat tune`` writes: the tuned scenario, the before/after risk table, the convergence record.

The search itself is :mod:`refloat.studies.tuning`; this module turns its
:class:`refloat.studies.tuning.TuneResult` into files (each written atomically, the folder
renamed into place at the end).
"""

from __future__ import annotations

import json
from pathlib import Path

from refloat._io import atomic_write_text, markdown_table, save_figure, staged_output, write_manifest
from refloat._version import __version__
from refloat.errors import RefloatError
from refloat.plotting.tuning import convergence_figure
from refloat.scenario import load_scenario, scenario_hash
from refloat.studies.risk import clean_json
from refloat.studies.tuning import CONSTRAINED, METHODS, resolved_values

__all__ = ["risk_table_markdown", "check_out_dir", "write_outputs"]


def _pct(x):
    return f"{100 * x:.2f} %"


def risk_table_markdown(result):
    """Before/after risk table (markdown) of a :class:`refloat.studies.tuning.TuneResult`.

    Parameters
    ----------
    result : refloat.studies.tuning.TuneResult

    Returns
    -------
    str
    """
    v = result.validation
    lines = []
    if v:
        lines += [f"Validation on a fresh sample: {v['n_runs']} runs, seed {v['seed']} (the search used seed "
                  f"{result.search['seed']}); target {_pct(v['target'])} per failure; Wilson 95 % intervals.", ""]
        rows = []
        for name in v["before"]["failures"]:
            b, a = v["before"]["failures"][name], v["after"]["failures"][name]
            rows.append([name, f"{b['count']} ({_pct(b['probability'])})", f"{_pct(b['wilson95'][0])} - {_pct(b['wilson95'][1])}",
                         f"{a['count']} ({_pct(a['probability'])})", f"{_pct(a['wilson95'][0])} - {_pct(a['wilson95'][1])}",
                         "yes" if name in CONSTRAINED else ""])
        lines.append(markdown_table(["failure", "before", "before 95 %", "after", "after 95 %", "constrained"], rows, "lrlrlc"))
        lines.append(f"| mean time to target [s] | {v['before']['objective_s']:.1f} | | {v['after']['objective_s']:.1f} | | |")
    else:
        lines.append("No validation was run (validation runs = 0).")
    lines += ["", markdown_table(["field", "before", "after", "searched"],
                                 [[f"`{path}`", f"{result.initial[path]:.6g}", f"{result.best[path]:.6g}",
                                   f"[{result.bounds[path][0]:.4g}, {result.bounds[path][1]:.4g}]"] for path in result.best],
                                 "lrrl")]
    return "\n".join(lines) + "\n"


def check_out_dir(out):
    """Refuse an ``--out`` that exists and is not an empty folder (one line naming the fix).

    Parameters
    ----------
    out : str or pathlib.Path
        The output folder.

    Returns
    -------
    pathlib.Path
    """
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise RefloatError(f"--out {out}: exists and is not an empty folder; choose another --out or remove it")
    return out


def write_outputs(result, out, command=None):
    """Write the tuned scenario, risk table, convergence plot and manifest into ``out``.

    Everything is written into a staged folder (:func:`refloat._io.staged_output`) put in
    place at the end, so ``out`` is either complete or absent. An existing non-empty ``out``
    is refused.

    Parameters
    ----------
    result : refloat.studies.tuning.TuneResult
        What :func:`refloat.studies.tuning.tune` found.
    out : str or pathlib.Path
        The output folder (absent or empty).
    command : str, optional
        The command line, recorded in the manifest.

    Returns
    -------
    dict
        ``{kind: path}`` of the files written.
    """
    out = check_out_dir(out)
    names = {"scenario": "tuned.toml", "risk_md": "risk.md", "risk_json": "risk.json",
             "convergence_png": "convergence.png", "convergence_csv": "convergence.csv", "manifest": "manifest.json"}
    with staged_output(out) as stage:
        warning = ("" if result.meets_targets else
                   f"# NOT SAFE: the targets were not met ({result.shortfall()}); these gains are the least-failing "
                   "ones the search found, not a tuned controller: do not lift with them\n")
        header = (warning + f"# {result.tuned.name}: written by refloat tune {__version__}; tuned fields are explicit\n"
                  + "".join(f"# {p} = {result.best[p]:.6g} (was {result.initial[p]:.6g})\n" for p in result.best))
        atomic_write_text(stage / names["scenario"], header + result.tuned.to_toml())
        reloaded = load_scenario(stage / names["scenario"])  # complete and valid, or this raises
        if resolved_values(reloaded, result.best) != {p: float(v) for p, v in result.best.items()}:
            raise RefloatError(f"{names['scenario']}: the written scenario does not resolve to the tuned values")
        title = f"# refloat tune: {result.scenario.name} ({result.scenario.mode} mode)\n\n"
        atomic_write_text(stage / names["risk_md"], title + risk_table_markdown(result))
        doc = {"scenario": result.scenario.name, "mode": result.scenario.mode, "constrained": list(CONSTRAINED),
               "confidence": "Wilson score interval, 95 %", "search": result.search, "validation": result.validation,
               "initial": result.initial, "tuned": result.best}
        atomic_write_text(stage / names["risk_json"], json.dumps(clean_json(doc), indent=2, allow_nan=False) + "\n")
        atomic_write_text(stage / names["convergence_csv"], _convergence_csv(result))
        save_figure(convergence_figure(result.history), stage / names["convergence_png"], dpi=110)
        write_manifest(stage, result.scenario, "tune", command, allow_nan=False, extra=clean_json({
            "seed": result.search.get("seed"), "tuned_sha256": scenario_hash(reloaded),
            "optimiser": {"method": METHODS[result.search["method"]], "constraint": "count <= allowed_failures (one-sided "
                          "Clopper-Pearson bound at the confidence within the target), as the (allowed + 1)-th largest "
                          "exceedance <= 0", "common_random_numbers": True},
            "tunable": {p: {"low": result.bounds[p][0], "high": result.bounds[p][1], "scale": result.table[p].scale,
                            "why": result.table[p].why}
                        for p in result.best},
            "search": {k: v for k, v in result.search.items() if k not in ("initial", "best")},
            "validation": {k: result.validation.get(k) for k in ("n_runs", "seed", "meets_target")},
            "meets_targets": result.meets_targets,
            "elapsed_s": result.elapsed_s}))
    return {k: str(out / v) for k, v in names.items()}


def _convergence_csv(result):
    """``convergence.csv``: one line per evaluation, the best so far, the values tried."""
    lines = ["eval,elapsed_s,objective_s,violation,feasible,best_objective_s,best_violation," + ",".join(result.best)]
    for r in result.history:
        lines.append(",".join([str(r["eval"]), f"{r['elapsed_s']:.3f}", f"{r['objective_s']:.6g}", f"{r['violation']:.6g}",
                               str(r["feasible"]), "" if r["best_objective_s"] is None else f"{r['best_objective_s']:.6g}",
                               f"{r['best_violation']:.6g}"] + [f"{r['values'][p]:.6g}" for p in result.best]))
    return "\n".join(lines) + "\n"
