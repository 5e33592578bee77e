"""The limit labels of the dossier's figures sit beside their lines, inside the plot, never on the line.

A label drawn on its line is struck through by it, and one drawn above a line at the top of a plot by
the frame; both renderings (the printed matplotlib twin and the interactive plotly figure) place it on
the side of the line that faces the middle of the plot.
"""

from __future__ import annotations

import pytest

from refloat.report import figures

pytest.importorskip("matplotlib")


def _timeseries():
    t = [float(i) for i in range(101)]
    depth = [120.0 - 1.1 * i for i in range(101)]
    rate = [0.0] * 20 + [0.45] * 60 + [0.0] * 21
    return {"x_label": "time", "x_unit": "s", "panels": [
        {"label": "depth", "unit": "m", "invert_y": True, "traces": [{"name": "run", "x": t, "y": depth}],
         "limits": [{"name": "target 10 m", "value": 10.0}, {"name": "seabed 120 m", "value": 120.0}]},
        {"label": "ascent rate", "unit": "m/s", "traces": [{"name": "run", "x": t, "y": rate}],
         "limits": [{"name": "ascent limit 0.6 m/s", "value": 0.6}]},
        {"label": "pitch", "unit": "deg", "traces": [{"name": "run", "x": t, "y": [0.0] * 101}],
         "limits": [{"name": "+15° limit", "value": 15.0}, {"name": "-15° limit", "value": -15.0}]},
    ]}


def _fan():
    x = [float(i) for i in range(50)]
    return {"x_label": "time", "x_unit": "s", "y_label": "depth", "y_unit": "m", "invert_y": True, "x": x,
            "lo": [100.0 - 2 * i for i in x], "mid": [105.0 - 2 * i for i in x], "hi": [110.0 - 2 * i for i in x],
            "limits": [{"name": "target 10 m", "value": 10.0}]}


@pytest.mark.parametrize("kind, data", [("timeseries", _timeseries()), ("fan", _fan())])
def test_printed_limit_labels_clear_their_lines_and_the_frame(kind, data):
    fig = figures._STATIC[kind](data)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    labels = 0
    for ax in fig.axes:
        frame = ax.get_window_extent(renderer)
        for text in ax.texts:
            box = text.get_window_extent(renderer)
            value = text.xy[1]
            y = ax.transData.transform((0.0, value))[1]
            half_line = 1.0 * fig.dpi / 72.0  # the 1 pt dashed line, with its half width each side
            assert box.y0 > y + half_line / 2 or box.y1 < y - half_line / 2, (text.get_text(), box, y)
            assert frame.y0 <= box.y0 and box.y1 <= frame.y1, (text.get_text(), box, frame)
            labels += 1
    assert labels == sum(len(p["limits"]) for p in data["panels"]) if kind == "timeseries" else labels == 1


def test_interactive_limit_labels_face_the_middle_of_the_plot():
    spec = figures.plotly_figure("timeseries", _timeseries())
    side = {a["text"]: (a["yanchor"], a["yshift"]) for a in spec["layout"]["annotations"]}
    # depth is drawn downwards: the 10 m target is at the top of its panel, the seabed at the bottom
    assert side["target 10 m"][0] == "top" and side["target 10 m"][1] < 0
    assert side["seabed 120 m"][0] == "bottom" and side["seabed 120 m"][1] > 0
    assert side["ascent limit 0.6 m/s"][0] == "top" and side["+15° limit"][0] == "top"
    assert side["-15° limit"][0] == "bottom"
    fan = figures.plotly_figure("fan", _fan())
    (target,) = fan["layout"]["annotations"]
    assert target["yanchor"] == "top" and target["yshift"] < 0


def test_hover_values_of_a_zero_are_zero_not_rounding_noise():
    data = _timeseries()
    data["panels"][2]["traces"][0]["y"] = [2.44e-15, -3.1e-16, 0.25, None] + [0.0] * 97
    spec = figures.plotly_figure("timeseries", data)
    pitch = next(t for t in spec["data"] if t["yaxis"] == "y3")
    assert pitch["y"][:4] == [0.0, 0.0, 0.25, None]
