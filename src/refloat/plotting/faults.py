"""Figures of the fault battery: depth and pitch of each fault, at each moment, over the fault-free run.

One figure per fault class (``refloat faults``, :func:`refloat.studies.battery_report.battery_figures`):
small multiples with one column per controller and two rows (depth, pitch) per fault kind of the
class. In each panel the fault-free run of that controller is a thin black line, the fault at each
moment a coloured line with a dot where the fault started and a cross where the run ended before
the end time; the target, the surface, the seabed and the pitch limits are drawn.
"""

from __future__ import annotations

import numpy as np

from refloat.plotting.canvas import new_figure

__all__ = ["fault_class_figure", "MOMENT_COLOURS"]

#: Line colour of each moment.
MOMENT_COLOURS = {"breakout": "C3", "mid_ascent": "C0", "near_target": "C2", "never": "C1"}


def _last_finite(y):
    idx = np.flatnonzero(np.isfinite(y))
    return idx[-1] if idx.size else None


def fault_class_figure(time, panels, reference, limits, controllers, title=""):
    """Depth and pitch against time for the faults of one class, against the fault-free runs.

    Parameters
    ----------
    time : numpy.ndarray
        Output times [s], shape (n_out,).
    panels : dict
        ``{kind: {moment: {controller: (depth [m], pitch [deg], started_s or None)}}}``; the series
        have shape (n_out,), NaN after the run's end.
    reference : dict
        ``{controller: (depth [m], pitch [deg])}``, the fault-free runs.
    limits : dict
        ``target_depth_m``, ``water_depth_m`` [m] and ``pitch_limit_deg`` [deg].
    controllers : sequence of str
        Column order.
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    time = np.asarray(time, dtype=float)
    kinds = list(panels)
    n_rows, n_cols = 2 * len(kinds), len(controllers)
    fig = new_figure(figsize=(4.2 * n_cols + 0.6, 2.0 * n_rows + 0.8), layout="constrained")
    axes = np.atleast_2d(fig.subplots(n_rows, n_cols, sharex=True, squeeze=False))
    target, seabed, pitch_limit = limits["target_depth_m"], limits["water_depth_m"], limits["pitch_limit_deg"]
    for r, kind in enumerate(kinds):
        for c, ctrl in enumerate(controllers):
            ax_d, ax_p = axes[2 * r, c], axes[2 * r + 1, c]
            ref_d, ref_p = reference[ctrl]
            ax_d.plot(time, ref_d, color="k", lw=0.9, label="no fault")
            ax_p.plot(time, ref_p, color="k", lw=0.9)
            for moment, runs in panels[kind].items():
                if ctrl not in runs:
                    continue
                depth, pitch, started = runs[ctrl]
                colour = MOMENT_COLOURS.get(moment, "C4")
                for ax, y in ((ax_d, depth), (ax_p, pitch)):
                    ax.plot(time, y, color=colour, lw=1.2, label=moment if ax is ax_d else None)
                    if started is not None and np.isfinite(started):
                        i = min(int(np.searchsorted(time, started)), time.size - 1)
                        if np.isfinite(y[i]):
                            ax.plot(time[i], y[i], "o", color=colour, ms=4, mec="k", mew=0.5)
                    last = _last_finite(y)
                    if last is not None and last < time.size - 1:  # ended before the end time
                        ax.plot(time[last], y[last], "X", color=colour, ms=7, mec="k", mew=0.5)
            ax_d.axhline(target, color="g", ls="--", lw=0.8)
            ax_d.axhline(0.0, color="tab:blue", ls=":", lw=0.8)
            ax_d.axhline(seabed, color="sienna", ls=":", lw=0.8)
            ax_d.set_ylim(seabed * 1.04, -0.04 * seabed)  # depth down, surface and seabed in view
            for sign in (1, -1):
                ax_p.axhline(sign * pitch_limit, color="r", ls="--", lw=0.8)
            ax_d.grid(alpha=0.3)
            ax_p.grid(alpha=0.3)
            if r == 0:
                ax_d.set_title(ctrl, fontsize=10)
            if c == 0:
                ax_d.set_ylabel(f"{kind}\ndepth [m]", fontsize=9)
                ax_p.set_ylabel("pitch [deg]", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    probe = axes[0, 0]
    handles += [probe.plot([], [], color="g", ls="--", lw=0.8)[0], probe.plot([], [], color="r", ls="--", lw=0.8)[0],
                probe.plot([], [], "o", color="0.6", ms=4, mec="k", mew=0.5)[0],
                probe.plot([], [], "X", color="0.6", ms=7, mec="k", mew=0.5)[0]]
    labels += ["target", "pitch limit", "fault starts", "run ended"]
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels), fontsize=8)
    if title:
        fig.suptitle(title, fontsize=11)
    return fig
