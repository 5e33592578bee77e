"""plot_bag_layout: the side view is to scale and draws what it is given."""

from __future__ import annotations

import matplotlib.patches as mpatches
import pytest

from refloat.models.layout import bag_layout, lift_point
from refloat.physics.shapes import SHAPES, shape_height
from refloat.plotting.layout import plot_bag_layout
from refloat.scenario import load_scenario


def _bags(scenario):
    v = scenario.vessel
    return [{"label": f"B{i + 1}", "x_m": b.x_m, "z_m": 0.5 * v.height_m - b.z_m, "diameter_m": b.diameter_m,
             "height_m": float(shape_height(SHAPES[b.shape], b.diameter_m, b.length_m)), "open": b.kind == "open"}
            for i, b in enumerate(bag_layout(scenario))]


@pytest.fixture
def case():
    scenario = load_scenario("velayudhan2018-250m")
    return scenario, _bags(scenario)


def test_drawn_to_scale_with_every_bag(case):
    scenario, bags = case
    v = scenario.vessel
    fig = plot_bag_layout(v.length_m, v.height_m, bags, lift_point_x_m=lift_point(scenario)[0], cg_x_m=v.cg_x_m,
                          seabed_depth_m=scenario.site.water_depth_m)
    ax = fig.axes[0]
    fig.canvas.draw()
    # equal aspect: one metre is as long across as up, on the page
    (x0, y0), (x1, y1) = ax.transData.transform([(0.0, 0.0), (1.0, 1.0)])
    assert x1 - x0 == pytest.approx(y1 - y0, rel=1e-6)
    hull = [p for p in ax.patches if isinstance(p, mpatches.Rectangle) and p.get_label() == "hull"]
    assert len(hull) == 1 and hull[0].get_width() == pytest.approx(v.length_m)
    assert hull[0].get_height() == pytest.approx(v.height_m)
    drawn = [p for p in ax.patches if isinstance(p, mpatches.FancyBboxPatch)]
    assert len(drawn) == len(bags) == scenario.bags.count
    for patch, bag in zip(drawn, bags):
        extent = patch.get_window_extent().transformed(ax.transData.inverted())
        # the outline (rounding included) spans the bag's diameter and height at its place
        assert extent.x0 == pytest.approx(bag["x_m"] - bag["diameter_m"] / 2, abs=1e-6)
        assert extent.x1 == pytest.approx(bag["x_m"] + bag["diameter_m"] / 2, abs=1e-6)
        assert extent.y0 == pytest.approx(bag["z_m"], abs=1e-6)
        assert extent.y1 == pytest.approx(bag["z_m"] + bag["height_m"], abs=1e-6)
    # every bag inside the view
    xlim, ylim = ax.get_xlim(), ax.get_ylim()
    assert all(xlim[0] < b["x_m"] - b["diameter_m"] / 2 and b["x_m"] + b["diameter_m"] / 2 < xlim[1] for b in bags)
    assert all(b["z_m"] + b["height_m"] < ylim[1] for b in bags) and ylim[0] < 0.0
    labels = ax.get_legend_handles_labels()[1]
    assert any(label.startswith("lift point") for label in labels)
    assert any(label.startswith("centre of gravity") for label in labels)
    assert f"seabed ({scenario.site.water_depth_m:g} m deep)" in labels


def test_open_and_closed_bags_differ(case):
    scenario, bags = case
    mixed = [dict(bags[0], open=True), dict(bags[1], open=False)]
    fig = plot_bag_layout(scenario.vessel.length_m, scenario.vessel.height_m, mixed)
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert "open bag" in labels and "closed bag" in labels
    colours = {p.get_facecolor() for p in fig.axes[0].patches if isinstance(p, mpatches.FancyBboxPatch)}
    assert len(colours) == 2


def test_draws_into_given_axes_and_returns_its_figure(case):
    from refloat.plotting.canvas import new_figure

    scenario, bags = case
    fig = new_figure()
    ax = fig.subplots()
    assert plot_bag_layout(scenario.vessel.length_m, scenario.vessel.height_m, bags, ax=ax) is fig


@pytest.mark.parametrize(("length", "height", "bag"), [
    (0.0, 2.0, None), (10.0, -1.0, None), (10.0, 2.0, {"x_m": 0.0, "z_m": 2.0, "diameter_m": 0.0, "height_m": 1.0}),
])
def test_bad_sizes_are_refused(length, height, bag):
    with pytest.raises(ValueError, match="must be positive"):
        plot_bag_layout(length, height, [] if bag is None else [bag])


def test_a_bag_rides_its_sling_above_the_attachment(case):
    scenario, bags = case
    slung = [dict(bags[0], sling_m=1.5)]
    fig = plot_bag_layout(scenario.vessel.length_m, scenario.vessel.height_m, slung)
    ax = fig.axes[0]
    fig.canvas.draw()
    (patch,) = [p for p in ax.patches if isinstance(p, mpatches.FancyBboxPatch)]
    extent = patch.get_window_extent().transformed(ax.transData.inverted())
    assert extent.y0 == pytest.approx(slung[0]["z_m"] + 1.5, abs=1e-6)
    assert ax.get_ylim()[1] > slung[0]["z_m"] + 1.5 + slung[0]["height_m"]


def test_bags_side_by_side_share_one_label(case):
    scenario, bags = case
    pair = [dict(bags[0], label="bag 1"), dict(bags[0], label="bag 2")]
    fig = plot_bag_layout(scenario.vessel.length_m, scenario.vessel.height_m, pair)
    texts = [t.get_text() for t in fig.axes[0].texts]
    assert texts == ["bag 1\nbag 2"]
