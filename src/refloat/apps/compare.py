"""Controller comparison on one scenario: uncontrolled, SMC only, PID only, supervisor."""

from __future__ import annotations

import json
from pathlib import Path

from refloat.control.supervisor import CONTROLLER_TYPES
from refloat.studies.montecarlo import OVERSHOOT_LIMIT_M
from refloat.result import staged_output

__all__ = ["compare", "BASELINES", "verdict"]

#: Order of the comparison (baselines first).
BASELINES = ("uncontrolled", "smc", "pid", "supervisor")


def verdict(summary, scenario):
    """One-line safety verdict of a run against the limits L1-L3.

    Parameters
    ----------
    summary : dict
        Run summary.
    scenario : refloat.scenario.schema.Scenario
        For the limits.

    Returns
    -------
    str
        E.g. ``"UNSAFE: ascent 1.20 m/s > 0.6; broached"`` or ``"safe"``.
    """
    sim = scenario.simulation
    problems = []
    rate = summary["max_ascent_rate_m_s"]
    if rate is not None and rate > sim.ascent_rate_limit_m_s:
        problems.append(f"ascent {rate:.2f} m/s > {sim.ascent_rate_limit_m_s:g}")
    pitch = summary["max_abs_pitch_deg"]
    if pitch is not None and pitch > sim.pitch_limit_deg:
        problems.append(f"pitch {pitch:.1f}° > {sim.pitch_limit_deg:g}")
    if summary["termination_reason"] == "surfaced":
        problems.append("broached")  # reached the surface
    elif (summary["overshoot_m"] or 0.0) > OVERSHOOT_LIMIT_M:
        problems.append(f"overshoot {summary['overshoot_m']:.2f} m > {OVERSHOOT_LIMIT_M:g} m above the target")
    if summary["termination_reason"] == "resettled":
        problems.append("sank back to the seabed")
    if summary["breakout_time_s"] is None:
        problems.append("no breakout")
    elif summary["time_to_target_s"] is None and not problems:
        problems.append("target not reached")
    return "UNSAFE: " + "; ".join(problems) if problems else "safe"


def compare(scenario, out_dir, controllers=BASELINES, progress=None, force=False):
    """Run several controllers on one scenario and write ``compare.json``, ``.md``, ``.png``.

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        The scenario.
    out_dir : str or pathlib.Path
        Output folder.
    controllers : sequence of str
        Controller kinds to run.
    progress : callable, optional
        ``progress(runs_done, n_runs, label)``, with fractions of the run in hand.
    force : bool
        Run even when the plan check refuses the scenario; every verdict is then UNSAFE.

    Returns
    -------
    str
        The markdown table.
    """
    from refloat.plotting.figures import paper_figures
    from refloat.simulation import run_scenario

    results = {}
    for kind in controllers:
        if kind not in CONTROLLER_TYPES:
            raise ValueError(f"controller: unknown '{kind}'; choose from {', '.join(CONTROLLER_TYPES)}")
    n = len(controllers)
    for i, kind in enumerate(controllers):
        step = None
        if progress:
            label = f"{scenario.name} ({scenario.mode} mode): {kind}"
            progress(i, n, label)
            step = lambda f, i=i, label=label: progress(i + f, n, label)  # noqa: E731
        results[kind] = run_scenario(scenario, kind, progress=step, force=force)
    keys = ("termination_reason", "breakout_time_s", "max_ascent_rate_m_s", "max_abs_pitch_deg", "overshoot_m", "time_to_target_s")
    lines = [f"# Controllers on {scenario.name} ({scenario.mode} mode)", "",
             "| controller | " + " | ".join(keys) + " | verdict |", "|---|" + "---|" * (len(keys) + 1)]
    table = {}
    for kind, res in results.items():
        s = res.summary
        table[kind] = {**s, "verdict": verdict(s, scenario)}
        if res.plan is not None and res.plan.errors:  # forced past the plan check: never called safe
            refused = ", ".join(e.field for e in res.plan.errors)
            table[kind]["verdict"] = f"UNSAFE: plan check refused ({refused}), run with --force"
            table[kind]["plan_errors_overridden"] = [e.message for e in res.plan.errors]
        cells = ["—" if s[k] is None else (f"{s[k]:.3g}" if isinstance(s[k], float) else str(s[k])) for k in keys]
        lines.append(f"| {kind} | " + " | ".join(cells) + f" | {table[kind]['verdict']} |")
    text = "\n".join(lines) + "\n"
    out_dir = Path(out_dir)
    with staged_output(out_dir) as stage:
        (stage / "compare.json").write_text(json.dumps(table, indent=2) + "\n", encoding="utf-8")
        (stage / "compare.md").write_text(text, encoding="utf-8")
        fig_dir = stage / "figures"
        fig_dir.mkdir()
        paper_figures(list(results.values()), fig_dir, labels=list(results))
        # the overlay the issue asks for: height and ascent rate side by side
        _overlay(results, stage / "compare.png", scenario)
    return text


def _overlay(results, path, scenario):
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), layout="constrained")
    for kind, res in results.items():
        sim = res.simulation
        end = sim.time <= sim.end_time[0] + 1e-9
        ended = res.summary["termination_reason"] != "end_time"
        label = f"{kind} ({res.summary['termination_reason']} at {sim.end_time[0]:.0f} s)" if ended else kind
        for ax, y in zip(axes, (sim.series("depth"), sim.ascent_rate(), np.degrees(sim.series("theta")))):
            (line,) = ax.plot(sim.time[end], y[end], label=label)
            if ended:  # the same end marker as the figure set
                ax.plot(sim.time[end][-1:], y[end][-1:], marker="X", ms=8, ls="none", color=line.get_color(), mec="k", mew=0.6)
    axes[0].axhline(scenario.site.target_depth_m, color="k", ls="--", lw=0.8, label="target")
    axes[0].invert_yaxis()
    axes[0].set_ylabel("depth [m]")
    axes[1].axhline(scenario.simulation.ascent_rate_limit_m_s, color="k", ls="--", lw=0.8, label="limit")
    axes[1].set_ylabel("ascent rate [m/s]")
    axes[2].axhline(scenario.simulation.pitch_limit_deg, color="k", ls="--", lw=0.8, label="limit")
    axes[2].set_ylabel("pitch [deg]")
    for ax in axes:
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{scenario.name}: controllers compared ({scenario.mode} mode)", fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)
