"""Plots of membership functions and control surfaces of any fuzzy system.

Figures come from :func:`refloat.plotting.canvas.new_figure` (matplotlib imported lazily,
no pyplot), so the caller's backend is left alone; they are returned, never written
(the caller saves them, e.g. :func:`refloat._io.save_figure`).
"""

from __future__ import annotations

import numpy as np

from refloat.fuzzy.mf import MF_FUNCTIONS
from refloat.fuzzy.system import FuzzySystem
from refloat.plotting.canvas import new_figure

__all__ = ["plot_membership", "plot_surface"]


def _unit(units, name, index):
    if units is None:
        return ""
    if isinstance(units, dict):
        u = units.get(name, "")
    else:
        u = units[index] if index < len(units) else ""
    return f" [{u}]" if u else ""


def _label(var, units, index):
    return f"{var.name}{_unit(units, var.name, index)}"


def plot_membership(system: FuzzySystem, ax=None, units=None):
    """Plot the membership functions of every variable, labelled with their terms.

    Parameters
    ----------
    system : FuzzySystem
        The system.
    ax : matplotlib Axes or sequence of Axes, optional
        One axes per variable (inputs, then outputs for Mamdani systems); a new
        figure is made when omitted.
    units : dict or sequence of str, optional
        Unit per variable name (or per position, inputs then outputs), shown in
        square brackets on the x axis.

    Returns
    -------
    matplotlib.figure.Figure
    """
    variables = list(system.inputs)
    if system.kind == "mamdani":
        variables += list(system.outputs)
    if ax is None:
        fig = new_figure(figsize=(6.0, 2.2 * len(variables)), layout="constrained")
        axes = fig.subplots(len(variables), 1, squeeze=False)[:, 0]
    else:
        axes = np.atleast_1d(np.asarray(ax, dtype=object))
        if axes.size < len(variables):
            raise ValueError(f"plot_membership needs {len(variables)} axes, got {axes.size}")
        fig = axes[0].figure
    for i, (var, a) in enumerate(zip(variables, axes)):
        lo, hi = var.range
        x = np.linspace(lo, hi, 401)
        for mf in var.mfs:
            mu = MF_FUNCTIONS[mf.kind](x, mf.params)
            (line,) = a.plot(x, mu, label=mf.name)
            k = int(np.argmax(mu))
            a.annotate(mf.name, (x[k], mu[k]), textcoords="offset points", xytext=(0, 3),
                       ha="center", fontsize=8, color=line.get_color())
        role = "input" if i < system.n_inputs else "output"
        a.set_xlabel(f"{role} {_label(var, units, i)}")
        a.set_ylabel("membership [-]")
        a.set_xlim(lo, hi)
        a.set_ylim(-0.02, 1.12)
        a.grid(alpha=0.3)
    return fig


def plot_surface(system: FuzzySystem, input_indices=(0, 1), output_index: int = 0,
                 units=None, resolution: int = 61, fixed=None):
    """Plot an output against one or two inputs (a curve or a 3-D surface).

    Parameters
    ----------
    system : FuzzySystem
        The system.
    input_indices : tuple of int
        The one or two inputs on the axes; the others are held at ``fixed``.
    output_index : int
        Output to plot.
    units : dict or sequence of str, optional
        Units per variable name or position (inputs, then outputs).
    resolution : int
        Grid points per axis.
    fixed : sequence of float, optional
        Values of all inputs (those on the axes are ignored); default: range midpoints.

    Returns
    -------
    matplotlib.figure.Figure
    """
    idx = tuple(int(i) for i in np.atleast_1d(input_indices))
    if system.n_inputs == 1:
        idx = (0,)
    if not idx or len(idx) > 2 or any(not 0 <= i < system.n_inputs for i in idx):
        raise ValueError(f"input_indices must name one or two of the {system.n_inputs} inputs, got {input_indices}")
    if not 0 <= output_index < system.n_outputs:
        raise ValueError(f"output_index must be in 0..{system.n_outputs - 1}, got {output_index}")
    base = np.array(fixed if fixed is not None else [sum(v.range) / 2 for v in system.inputs], dtype=float)
    out_var = system.outputs[output_index]
    out_label = _label(out_var, units, system.n_inputs + output_index)
    fig = new_figure(figsize=(6.4, 4.8), layout="constrained")
    axes_vals = [np.linspace(*system.inputs[i].range, resolution) for i in idx]
    if len(idx) == 1:
        x = np.tile(base, (resolution, 1))
        x[:, idx[0]] = axes_vals[0]
        y = system.evaluate(x)[:, output_index]
        ax = fig.add_subplot()
        ax.plot(axes_vals[0], y)
        ax.set_xlabel(_label(system.inputs[idx[0]], units, idx[0]))
        ax.set_ylabel(out_label)
        ax.grid(alpha=0.3)
    else:
        g0, g1 = np.meshgrid(*axes_vals, indexing="ij")
        x = np.tile(base, (g0.size, 1))
        x[:, idx[0]], x[:, idx[1]] = g0.ravel(), g1.ravel()
        z = system.evaluate(x)[:, output_index].reshape(g0.shape)
        ax = fig.add_subplot(projection="3d")
        ax.plot_surface(g0, g1, z, cmap="viridis", linewidth=0, antialiased=True)
        ax.set_xlabel(_label(system.inputs[idx[0]], units, idx[0]))
        ax.set_ylabel(_label(system.inputs[idx[1]], units, idx[1]))
        ax.set_zlabel(out_label)
    ax.set_title(f"{system.name}: {out_var.name}")
    return fig
