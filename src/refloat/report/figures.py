"""The dossier's figures, twice: a plotly figure (zoom, hover) and a matplotlib PNG (print).

Each figure block of a dossier (``refloat.report.dossier``) names a ``kind`` and carries
plain lists. :func:`plotly_figure` turns it into a plotly.js figure dict (``data``,
``layout``), built by hand rather than through ``plotly.graph_objects``: the dict is what
the page embeds, and validating thousands of points through the object layer only costs
time. :func:`static_png` draws the same data with matplotlib for the printed page (a
browser prints a plotly div as whatever the screen showed, at screen resolution). Both
read the same fields, so the two can only differ in looks.

Kinds: ``timeseries`` (stacked panels, shared x), ``fan`` (median and band), ``bars``
(horizontal bars with interval ends) and ``layout`` (the bag layout to scale,
:func:`refloat.plotting.layout.plot_bag_layout`).
"""

from __future__ import annotations

import base64
import io

from refloat.plotting.canvas import new_figure
from refloat.report.blocks import NOISE_FLOOR
from refloat.plotting.layout import plot_bag_layout

__all__ = ["FIGURE_KINDS", "plotly_figure", "static_png", "static_data_uri", "STATIC_DPI", "PALETTE"]

#: Figure kinds a dossier may hold.
FIGURE_KINDS = ("timeseries", "fan", "bars", "layout")
#: Resolution of the printed twins [dots per inch]: sharp on A4 at ~17 cm wide, ~100 kB each.
STATIC_DPI = 110
#: Trace colours in order (colour-blind safe, Okabe-Ito), shared by both renderings.
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442")
#: Colour of the limit lines.
_LIMIT = "#B22222"
_FONT = "system-ui, -apple-system, 'Segoe UI', Roboto, 'Helvetica Neue', Arial, sans-serif"
#: Gap between a limit line and its label [pt]: clear of the line's width.
_LABEL_GAP_PT = 3
#: Height of one time-series panel and of the fixed parts of a plot [px].
_PANEL_PX = 190
_FRAME_PX = 90


def _axis_title(label, unit):
    return f"{label} [{unit}]" if unit else str(label)


def _check_kind(kind):
    if kind not in FIGURE_KINDS:
        raise ValueError(f"unknown figure kind {kind!r}; expected one of {', '.join(FIGURE_KINDS)}")


def _base_layout(height):
    return {
        "height": height,
        "margin": {"l": 70, "r": 20, "t": 40, "b": 50},
        "font": {"family": _FONT, "size": 12, "color": "#1d2733"},
        "paper_bgcolor": "white",
        "plot_bgcolor": "white",
        "colorway": list(PALETTE),
        "legend": {"orientation": "h", "x": 0, "y": 1.01, "yanchor": "bottom", "font": {"size": 11},
                   "bgcolor": "rgba(0,0,0,0)"},
        "hoverlabel": {"namelength": -1},
    }


def _axis(title, **extra):
    return {"title": {"text": title, "font": {"size": 12}}, "showline": True, "linecolor": "#6b7785", "mirror": True,
            "ticks": "outside", "gridcolor": "#e3e7eb", "zeroline": False, "automargin": True, **extra}


def _denoised(values):
    """A series with its rounding noise of zero at 0 (NOISE_FLOOR), so that hovering a level hull's pitch
    reads 0 deg rather than 2.44e-15."""
    return [v if v is None or abs(v) >= NOISE_FLOOR else 0.0 for v in values]


def _label_side(value, values, inverted):
    """A limit label's plotly anchor: off its line, towards the middle of the plot (as :func:`_limit_labels`).

    plotly sets the axis range in the browser; the range of the drawn values is what it autoranges to.
    """
    finite = [v for v in values if v is not None and v == v]
    lo, hi = (min(finite), max(finite)) if finite else (value, value)
    fraction = 0.5 if hi <= lo else (value - lo) / (hi - lo)
    below = (1.0 - fraction if inverted else fraction) > 0.5
    return {"showarrow": False, "xanchor": "right", "yanchor": "top" if below else "bottom",
            "yshift": -_LABEL_GAP_PT if below else _LABEL_GAP_PT, "bgcolor": "rgba(255,255,255,0.85)",
            "font": {"size": 10, "color": _LIMIT}}


def _colour(i):
    return PALETTE[i % len(PALETTE)]


def _timeseries_plotly(data):
    panels = data["panels"]
    n = len(panels)
    if n == 0:
        raise ValueError("a timeseries figure needs at least one panel")
    gap = 0.06 if n > 1 else 0.0
    height = (1.0 - gap * (n - 1)) / n
    layout = _base_layout(_PANEL_PX * n + _FRAME_PX)
    layout["hovermode"] = "x unified"
    layout["shapes"], layout["annotations"] = [], []
    traces = []
    colours = {}
    for i, panel in enumerate(panels):
        suffix = "" if i == 0 else str(i + 1)
        top = 1.0 - i * (height + gap)
        yaxis = _axis(_axis_title(panel["label"], panel.get("unit", "")), domain=[top - height, top],
                      anchor=f"x{suffix}")
        if panel.get("invert_y"):
            yaxis["autorange"] = "reversed"
        layout[f"yaxis{suffix}"] = yaxis
        xaxis = _axis(_axis_title(data["x_label"], data.get("x_unit", "")) if i == n - 1 else "",
                      anchor=f"y{suffix}", showticklabels=i == n - 1)
        if i > 0:
            xaxis["matches"] = "x"
        layout[f"xaxis{suffix}"] = xaxis
        unit = panel.get("unit", "")
        for trace in panel["traces"]:
            # one colour and one legend entry per trace name across the panels
            first = trace["name"] not in colours
            colour = colours.setdefault(trace["name"], _colour(len(colours)))
            traces.append({"type": "scatter", "mode": "lines", "name": trace["name"], "x": trace["x"], "y": _denoised(trace["y"]),
                           "xaxis": f"x{suffix}", "yaxis": f"y{suffix}", "line": {"color": colour, "width": 1.6},
                           "legendgroup": trace["name"], "showlegend": first,
                           "hovertemplate": f"%{{y:.4g}} {unit}<extra>{trace['name']}</extra>"})
        for limit in panel.get("limits", []):
            layout["shapes"].append({"type": "line", "xref": f"x{suffix} domain", "yref": f"y{suffix}", "x0": 0,
                                     "x1": 1, "y0": limit["value"], "y1": limit["value"],
                                     "line": {"color": _LIMIT, "width": 1.2, "dash": "dash"}})
        values = [v for t in panel["traces"] for v in t["y"]] + [lim["value"] for lim in panel.get("limits", [])]
        for limit in panel.get("limits", []):
            layout["annotations"].append({"xref": f"x{suffix} domain", "yref": f"y{suffix}", "x": 1, "y": limit["value"],
                                          "text": limit["name"], **_label_side(limit["value"], values,
                                                                               panel.get("invert_y", False))})
    return {"data": traces, "layout": layout}


def _fan_plotly(data):
    layout = _base_layout(380)
    layout["hovermode"] = "x unified"
    layout["xaxis"] = _axis(_axis_title(data["x_label"], data.get("x_unit", "")))
    layout["yaxis"] = _axis(_axis_title(data["y_label"], data.get("y_unit", "")))
    if data.get("invert_y"):
        layout["yaxis"]["autorange"] = "reversed"
    unit = data.get("y_unit", "")
    band = data.get("band_name", "band")
    traces = [
        {"type": "scatter", "mode": "lines", "x": data["x"], "y": data["hi"], "line": {"width": 0, "color": PALETTE[0]},
         "name": f"{band} (upper)", "showlegend": False, "legendgroup": "band",
         "hovertemplate": f"%{{y:.4g}} {unit}<extra>upper</extra>"},
        {"type": "scatter", "mode": "lines", "x": data["x"], "y": data["lo"], "line": {"width": 0, "color": PALETTE[0]},
         "fill": "tonexty", "fillcolor": "rgba(0,114,178,0.22)", "name": band, "legendgroup": "band",
         "hovertemplate": f"%{{y:.4g}} {unit}<extra>lower</extra>"},
        {"type": "scatter", "mode": "lines", "x": data["x"], "y": data["mid"], "line": {"width": 2, "color": PALETTE[0]},
         "name": data.get("mid_name", "median"), "hovertemplate": f"%{{y:.4g}} {unit}<extra>median</extra>"},
    ]
    layout["shapes"] = [{"type": "line", "xref": "x domain", "yref": "y", "x0": 0, "x1": 1, "y0": lim["value"],
                         "y1": lim["value"], "line": {"color": _LIMIT, "width": 1.2, "dash": "dash"}}
                        for lim in data.get("limits", [])]
    values = list(data["lo"]) + list(data["hi"]) + list(data["mid"]) + [lim["value"] for lim in data.get("limits", [])]
    layout["annotations"] = [{"xref": "x domain", "yref": "y", "x": 1, "y": lim["value"], "text": lim["name"],
                              **_label_side(lim["value"], values, data.get("invert_y", False))}
                             for lim in data.get("limits", [])]
    return {"data": traces, "layout": layout}


def _interval_arms(data):
    """Error-bar arms (plus, minus) from the interval ends, or None without them."""
    lo, hi, values = data.get("lo"), data.get("hi"), data["values"]
    if lo is None or hi is None:
        return None
    plus = [None if (h is None or v is None) else max(h - v, 0.0) for h, v in zip(hi, values)]
    minus = [None if (lo_ is None or v is None) else max(v - lo_, 0.0) for lo_, v in zip(lo, values)]
    return plus, minus


def _bars_plotly(data):
    categories, values = data["categories"], data["values"]
    horizontal = data.get("orientation", "h") == "h"
    layout = _base_layout(max(220, 34 * len(categories) + 110))
    value_axis = _axis(_axis_title(data["x_label"], data.get("x_unit", "")))
    category_axis = _axis("", automargin=True)
    if horizontal:
        category_axis["autorange"] = "reversed"  # the first category on top, as in the table
        layout["xaxis"], layout["yaxis"] = value_axis, category_axis
    else:
        layout["xaxis"], layout["yaxis"] = category_axis, value_axis
    layout["showlegend"] = False
    unit = data.get("x_unit", "")
    trace = {"type": "bar", "orientation": "h" if horizontal else "v",
             "x": values if horizontal else categories, "y": categories if horizontal else values,
             "marker": {"color": PALETTE[0]},
             "hovertemplate": f"%{{{'y' if horizontal else 'x'}}}: %{{{'x' if horizontal else 'y'}:.4g}} {unit}<extra></extra>"}
    arms = _interval_arms(data)
    if arms is not None:
        trace["error_x" if horizontal else "error_y"] = {"type": "data", "array": arms[0], "arrayminus": arms[1],
                                                         "color": "#333333", "thickness": 1.2, "width": 5}
    return {"data": [trace], "layout": layout}


def _rounded_rect_path(x0, y0, x1, y1, r):
    """SVG path of a rectangle with rounded corners (a bag's outline) [m]."""
    return (f"M {x0 + r},{y0} L {x1 - r},{y0} Q {x1},{y0} {x1},{y0 + r} L {x1},{y1 - r} Q {x1},{y1} {x1 - r},{y1} "
            f"L {x0 + r},{y1} Q {x0},{y1} {x0},{y1 - r} L {x0},{y0 + r} Q {x0},{y0} {x0 + r},{y0} Z")


def _layout_plotly(data):
    hull = data["hull"]
    length, height = float(hull["length_m"]), float(hull["height_m"])
    tallest = max([float(b["z_m"]) + float(b.get("sling_m") or 0.0) + float(b["height_m"]) for b in data["bags"]]
                  + [height])
    floor = -0.15 * tallest
    # every shape below the traces: the lift point and the centre of gravity stay visible on top
    shapes = [{"type": "rect", "xref": "paper", "x0": 0, "x1": 1, "y0": floor, "y1": 0, "fillcolor": "#efe6d6",
               "line": {"width": 0}, "layer": "below"},
              {"type": "rect", "x0": -length / 2, "x1": length / 2, "y0": 0, "y1": height,
               "fillcolor": "#d6dde2", "line": {"color": "#5b6770", "width": 2}, "layer": "below"},
              {"type": "line", "xref": "paper", "x0": 0, "x1": 1, "y0": 0, "y1": 0,
               "line": {"color": "#a08a6a", "width": 3}, "layer": "below"}]
    # bags abreast share one outline in a side view: one label and one hover text list them
    spots = {}
    for bag in data["bags"]:
        d, h, x, z = float(bag["diameter_m"]), float(bag["height_m"]), float(bag["x_m"]), float(bag["z_m"])
        sling = float(bag.get("sling_m") or 0.0)
        is_open = bool(bag.get("open", True))
        if sling > 0:
            shapes.append({"type": "line", "x0": x, "x1": x, "y0": z, "y1": z + sling,
                           "line": {"color": "#333333", "width": 1}, "layer": "below"})
        bottom = z + sling
        shapes.append({"type": "path", "layer": "below",
                       "path": _rounded_rect_path(x - d / 2, bottom, x + d / 2, bottom + h, 0.3 * min(d, h)),
                       "fillcolor": "#e8793a" if is_open else "#c9a227", "opacity": 0.85,
                       "line": {"color": "#6b3b12", "width": 1}})
        label = str(bag.get("label", "bag"))
        spot = spots.setdefault((round(x, 6), round(bottom, 6)), {"x": x, "y": bottom + h / 2, "labels": [],
                                                                  "hover": []})
        spot["labels"].append(label)
        spot["hover"].append(f"{label}: x = {x:.3g} m, attached {z:.3g} m above the keel"
                             + (f", sling {sling:.3g} m" if sling > 0 else "")
                             + f", {d:.3g} m × {h:.3g} m, {'open' if is_open else 'closed'}")
    places = list(spots.values())
    traces = [{"type": "scatter", "mode": "text", "x": [p["x"] for p in places], "y": [p["y"] for p in places],
               "text": ["<br>".join(p["labels"]) for p in places],
               "hovertext": ["<br>".join(p["hover"]) for p in places], "name": "bags", "showlegend": False,
               "textfont": {"size": 10, "color": "#1d2733"}, "hovertemplate": "%{hovertext}<extra></extra>"}]
    if data.get("lift_point_x_m") is not None:
        traces.append({"type": "scatter", "mode": "markers", "x": [data["lift_point_x_m"]], "y": [height],
                       "name": "lift point", "marker": {"symbol": "triangle-down", "size": 13, "color": "#1f5fa8"},
                       "hovertemplate": "lift point x = %{x:.3g} m<extra></extra>"})
    if data.get("cg_x_m") is not None:
        traces.append({"type": "scatter", "mode": "markers", "x": [data["cg_x_m"]], "y": [height / 2],
                       "name": "centre of gravity",
                       "marker": {"symbol": "circle-cross-open", "size": 13, "color": "black", "line": {"width": 2}},
                       "hovertemplate": "centre of gravity x = %{x:.3g} m<extra></extra>"})
    layout = _base_layout(360)
    layout["shapes"] = shapes
    layout["xaxis"] = _axis("x forward of midships [m]")
    layout["yaxis"] = _axis("height above keel [m]", scaleanchor="x", scaleratio=1, range=[floor, 1.1 * tallest])
    return {"data": traces, "layout": layout}


_PLOTLY = {"timeseries": _timeseries_plotly, "fan": _fan_plotly, "bars": _bars_plotly, "layout": _layout_plotly}


def plotly_figure(kind, data):
    """The plotly.js figure of a figure block.

    Parameters
    ----------
    kind : str
        One of :data:`FIGURE_KINDS`.
    data : dict
        The block's ``data`` (fields per kind: the dossier contract).

    Returns
    -------
    dict
        ``{"data": [trace, ...], "layout": {...}}``, plain JSON-able values.

    Raises
    ------
    ValueError
        For an unknown kind (a programming error of the dossier).
    """
    _check_kind(kind)
    return _PLOTLY[kind](data)


def _style_axes(ax):
    ax.grid(alpha=0.3)
    ax.tick_params(labelsize=8)


def _limit_line(ax, limit):
    ax.axhline(limit["value"], color=_LIMIT, ls="--", lw=1.0)


def _limit_labels(ax, limits):
    """Each limit's name beside its line, on the side of the line away from the nearer frame.

    Called once the axis range (and its inversion) is final. A label sitting on its line was struck
    through by it, and one above a line at the top of the plot by the frame.
    """
    ax.get_ylim()  # settles the autoscaled range that transLimits reads
    for limit in limits:
        fraction = float(ax.transLimits.transform((0.0, limit["value"]))[1])  # 0 bottom .. 1 top, as drawn
        below = fraction > 0.5
        ax.annotate(limit["name"], xy=(0.995, limit["value"]), xycoords=("axes fraction", "data"),
                    xytext=(0, -_LABEL_GAP_PT if below else _LABEL_GAP_PT), textcoords="offset points",
                    ha="right", va="top" if below else "bottom", fontsize=7, color=_LIMIT,
                    bbox={"boxstyle": "square,pad=0.1", "facecolor": "white", "edgecolor": "none", "alpha": 0.7})


def _timeseries_static(data):
    panels = data["panels"]
    # short panels: four of them and a table fit one printed A4 page
    fig = new_figure(figsize=(7.6, 1.3 * len(panels) + 0.6), layout="constrained")
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    colours = {}
    for ax, panel in zip(axes, panels):
        for trace in panel["traces"]:
            colour = colours.setdefault(trace["name"], _colour(len(colours)))
            ax.plot(trace["x"], [float("nan") if v is None else v for v in trace["y"]], color=colour, lw=1.2,
                    label=trace["name"])
        for limit in panel.get("limits", []):
            _limit_line(ax, limit)
        if panel.get("invert_y"):
            ax.invert_yaxis()
        _limit_labels(ax, panel.get("limits", []))
        ax.set_ylabel(_axis_title(panel["label"], panel.get("unit", "")), fontsize=8)
        _style_axes(ax)
    axes[-1].set_xlabel(_axis_title(data["x_label"], data.get("x_unit", "")), fontsize=9)
    if len(colours) > 1:
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside upper center", ncol=min(len(labels), 6), fontsize=8, frameon=False)
    return fig


def _none_to_nan(values):
    return [float("nan") if v is None else v for v in values]


def _fan_static(data):
    fig = new_figure(figsize=(7.6, 3.4), layout="constrained")
    ax = fig.subplots()
    x = data["x"]
    ax.fill_between(x, _none_to_nan(data["lo"]), _none_to_nan(data["hi"]), color=PALETTE[0], alpha=0.22, lw=0,
                    label=data.get("band_name", "band"))
    ax.plot(x, _none_to_nan(data["mid"]), color=PALETTE[0], lw=1.8, label=data.get("mid_name", "median"))
    for limit in data.get("limits", []):
        _limit_line(ax, limit)
    if data.get("invert_y"):
        ax.invert_yaxis()
    _limit_labels(ax, data.get("limits", []))
    ax.set_xlabel(_axis_title(data["x_label"], data.get("x_unit", "")), fontsize=9)
    ax.set_ylabel(_axis_title(data["y_label"], data.get("y_unit", "")), fontsize=9)
    ax.legend(fontsize=8, loc="best")
    _style_axes(ax)
    return fig


def _bars_static(data):
    categories, values = data["categories"], _none_to_nan(data["values"])
    horizontal = data.get("orientation", "h") == "h"
    fig = new_figure(figsize=(7.6, max(1.8, 0.32 * len(categories) + 1.0)), layout="constrained")
    ax = fig.subplots()
    arms = _interval_arms(data)
    err = None if arms is None else [_none_to_nan(arms[1]), _none_to_nan(arms[0])]
    position = range(len(categories))
    if horizontal:
        ax.barh(position, values, xerr=err, color=PALETTE[0], ecolor="#333333", capsize=3)
        ax.set_yticks(position, [str(c) for c in categories], fontsize=8)
        ax.invert_yaxis()
        ax.set_xlabel(_axis_title(data["x_label"], data.get("x_unit", "")), fontsize=9)
    else:
        ax.bar(position, values, yerr=err, color=PALETTE[0], ecolor="#333333", capsize=3)
        ax.set_xticks(position, [str(c) for c in categories], fontsize=8, rotation=30, ha="right")
        ax.set_ylabel(_axis_title(data["x_label"], data.get("x_unit", "")), fontsize=9)
    _style_axes(ax)
    return fig


def _layout_static(data):
    hull = data["hull"]
    return plot_bag_layout(hull["length_m"], hull["height_m"], data["bags"], lift_point_x_m=data.get("lift_point_x_m"),
                           cg_x_m=data.get("cg_x_m"), seabed_depth_m=data.get("seabed_depth_m"))


_STATIC = {"timeseries": _timeseries_static, "fan": _fan_static, "bars": _bars_static, "layout": _layout_static}


def static_png(kind, data, dpi=STATIC_DPI):
    """The matplotlib twin of a figure block, as PNG bytes.

    Parameters
    ----------
    kind : str
        One of :data:`FIGURE_KINDS`.
    data : dict
        The block's ``data``.
    dpi : float
        Resolution [dots per inch].

    Returns
    -------
    bytes

    Raises
    ------
    ValueError
        For an unknown kind.
    """
    _check_kind(kind)
    fig = _STATIC[kind](data)
    buffer = io.BytesIO()
    # metadata off: the same figure gives the same bytes (no matplotlib version or date in the file)
    fig.savefig(buffer, format="png", dpi=dpi, metadata={"Software": None})
    return buffer.getvalue()


def static_data_uri(kind, data, dpi=STATIC_DPI):
    """:func:`static_png` as a ``data:image/png;base64,...`` URI (embeds in an ``<img src>``)."""
    return "data:image/png;base64," + base64.b64encode(static_png(kind, data, dpi)).decode("ascii")
