"""Figure of a controller search (``refloat tune``): objective and constraint violation per evaluation."""

from __future__ import annotations

import numpy as np

from refloat.plotting.canvas import new_figure

__all__ = ["convergence_figure"]


def convergence_figure(history, fig=None):
    """Objective and constraint violation of every evaluation, with the best so far.

    Parameters
    ----------
    history : list of dict
        One row per evaluation: ``eval``, ``objective_s`` [s], ``feasible``,
        ``best_objective_s`` [s] (None while nothing is feasible), ``violation`` [-],
        ``best_violation`` [-].
    fig : matplotlib.figure.Figure, optional
        Figure to draw on (two axes are added).

    Returns
    -------
    matplotlib.figure.Figure
    """
    ev = np.array([r["eval"] for r in history])
    obj = np.array([r["objective_s"] if r["feasible"] else np.nan for r in history])
    best = np.array([np.nan if r["best_objective_s"] is None else r["best_objective_s"] for r in history])
    viol = np.array([r["violation"] for r in history])
    best_viol = np.array([r["best_violation"] for r in history])
    if fig is None:
        fig = new_figure(figsize=(7, 5.5), layout="tight")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.plot(ev, obj, ".", color="tab:gray", ms=4, label="feasible candidate")
    ax1.step(ev, best, where="post", color="tab:blue", lw=1.8, label="best feasible")
    ax1.set_ylabel("Mean time to target [s]")
    ax1.legend(loc="upper right", fontsize=8)
    ax2.plot(ev, viol, ".", color="tab:gray", ms=4, label="candidate")
    ax2.step(ev, best_viol, where="post", color="tab:red", lw=1.8, label="best candidate")
    ax2.set_ylabel("Constraint violation [-]")
    ax2.set_xlabel("Evaluation")
    ax2.set_yscale("symlog", linthresh=1e-2)
    ax2.legend(loc="upper right", fontsize=8)
    return fig
