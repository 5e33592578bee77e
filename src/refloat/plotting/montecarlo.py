"""Figures of a Monte Carlo study: fan chart, metric histograms, sensitivity chart.

They take plain arrays, tables and dicts (never a study object), take ``ax=None`` (or
``fig=None``) and return the figure, so callers can restyle or save it; they never write
files (:meth:`refloat.studies.result.StudyResult.save` does). New figures come from
:func:`refloat.plotting.canvas.new_figure` (no pyplot).
"""

from __future__ import annotations

import numpy as np

from refloat.plotting.canvas import new_figure

__all__ = ["fan_chart", "metric_histograms", "sensitivity_chart"]


def fan_chart(time_s, quantiles, target_depth_m=None, water_depth_m=None, ax=None, title=None):
    """Depth against time: median and 5-95 % band.

    Parameters
    ----------
    time_s : numpy.ndarray
        Times [s], shape (n_t,).
    quantiles : numpy.ndarray
        Depth quantiles [m], shape (3, n_t): 5 %, 50 %, 95 %.
    target_depth_m, water_depth_m : float, optional
        Reference lines [m].
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    if ax is None:
        fig = new_figure(figsize=(7, 4.2))
        ax = fig.subplots()
    else:
        fig = ax.figure
    ax.fill_between(time_s, quantiles[0], quantiles[2], color="tab:blue", alpha=0.25, label="5-95 % of runs")
    ax.plot(time_s, quantiles[1], color="tab:blue", lw=1.8, label="median")
    if target_depth_m is not None:
        ax.axhline(target_depth_m, color="tab:green", ls="--", lw=1, label=f"target {target_depth_m:g} m")
    if water_depth_m is not None:
        ax.axhline(water_depth_m, color="tab:brown", ls=":", lw=1, label=f"seabed {water_depth_m:g} m")
    ax.invert_yaxis()
    ax.set_xlabel("Time [s]")
    ax.set_ylabel("Depth [m]")
    ax.set_title(title or "Depth of the vessel")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    return fig


#: (column, axis label, limit key, limit label, limit unit)
_HISTS = (
    ("max_ascent_rate_m_s", "Largest ascent rate [m/s]", "ascent_rate_limit_m_s", "limit", "m/s"),
    ("max_abs_pitch_deg", "Largest |pitch| [deg]", "pitch_limit_deg", "limit", "deg"),
    ("overshoot_m", "Overshoot above the target [m]", "overshoot_limit_m", "limit", "m"),
    ("time_to_target_s", "Time to reach the target band [s]", None, None, None),
)


def metric_histograms(frame, limits, fig=None):
    """Histograms of the key metrics with their limits marked.

    Parameters
    ----------
    frame : pandas.DataFrame
        Run table.
    limits : dict
        ``ascent_rate_limit_m_s``, ``pitch_limit_deg``, ``overshoot_limit_m``.
    fig : matplotlib.figure.Figure, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    if fig is None:
        fig = new_figure(figsize=(9, 6))
    axes = fig.subplots(2, 2).ravel()
    for ax, (col, label, lim_key, lim_label, unit) in zip(axes, _HISTS):
        values = frame[col].to_numpy(dtype=float) if col in frame.columns else np.array([])
        finite = values[np.isfinite(values)]
        if finite.size:
            ax.hist(finite, bins=min(50, max(5, int(np.sqrt(finite.size)))), color="tab:gray", alpha=0.8)
        else:
            ax.text(0.5, 0.5, "no finite values", transform=ax.transAxes, ha="center")
        if lim_key is not None and lim_key in limits:
            ax.axvline(limits[lim_key], color="tab:red", lw=1.5, label=f"{lim_label} {limits[lim_key]:g} {unit}")
            ax.legend(fontsize=8)
        missing = values.size - finite.size
        ax.set_xlabel(label + (f"  ({missing} undefined)" if missing else ""))
        ax.set_ylabel("Runs [-]")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def sensitivity_chart(sens, ax=None):
    """Heat map of Spearman rank correlations, inputs x failure margins.

    Parameters
    ----------
    sens : dict
        ``{input: {margin: rho or None}}``.
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.figure.Figure or None
        None when there is nothing to show.
    """
    # an input with no defined correlation (every margin constant) would be a row of '-'
    sens = {k: row for k, row in sens.items() if any(v is not None for v in row.values())}
    if not sens:
        return None
    inputs = list(sens)
    margins = list(next(iter(sens.values())))
    grid = np.array([[np.nan if sens[i][m] is None else sens[i][m] for m in margins] for i in inputs], dtype=float)
    if ax is None:
        fig = new_figure(figsize=(1.4 * len(margins) + 3.5, 0.55 * len(inputs) + 2.2))
        ax = fig.subplots()
    else:
        fig = ax.figure
    im = ax.imshow(np.ma.masked_invalid(grid), cmap="RdBu", vmin=-1, vmax=1, aspect="auto")
    ax.set_xticks(range(len(margins)), margins, rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(len(inputs)), inputs, fontsize=8)
    for r in range(len(inputs)):
        for c in range(len(margins)):
            txt = "-" if not np.isfinite(grid[r, c]) else f"{grid[r, c]:+.2f}"
            ax.text(c, r, txt, ha="center", va="center", fontsize=7)
    fig.colorbar(im, ax=ax, label="Spearman rank correlation [-] (+ = safer)")
    ax.set_title("Sensitivity of the failure margins")
    fig.tight_layout()
    return fig
