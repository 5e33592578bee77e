"""New figures for the plotting functions, without pyplot.

A figure is a :class:`matplotlib.figure.Figure` with an Agg canvas of its own: it is not
registered with pyplot (so nothing has to close it, and the caller's backend is never
switched), it can be saved (:func:`refloat._io.save_figure`) and a notebook displays it.
matplotlib is an optional dependency, imported when a figure is made.
"""

from __future__ import annotations

from refloat.errors import RefloatError

__all__ = ["new_figure", "PLOT_HINT"]

#: Install hint of the figures' dependency.
PLOT_HINT = "pip install matplotlib (or pass figures=False / --no-figures)"


def new_figure(**kwargs):
    """A new matplotlib figure on its own Agg canvas.

    Parameters
    ----------
    **kwargs
        Passed to :class:`matplotlib.figure.Figure` (``figsize``, ``layout``, ...).

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    refloat.errors.RefloatError
        When matplotlib is not installed (one line with the install hint).
    """
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        raise RefloatError(f"figures need matplotlib; {PLOT_HINT}") from None
    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig
