"""What the figures draw, read back from matplotlib's artists (not from the PNG pixels)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.figure  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from refloat.studies.compare import compare  # noqa: E402
from refloat.scenario import load_scenario  # noqa: E402

DURATION = 300.0  # the uncontrolled pontoon surfaces at ~120 s, the controlled ones are still rising


@pytest.fixture
def drawn(monkeypatch):
    """{file name: Figure} of every figure saved while the test runs."""
    figures = {}
    real = matplotlib.figure.Figure.savefig

    def savefig(self, fname, *args, **kwargs):
        name = str(getattr(fname, "name", fname)).rsplit("/", 1)[-1]
        if name.startswith("."):  # refloat._io's temporary file ".<stem>.<random><suffix>", renamed to <stem><suffix>
            parts = name[1:].split(".")
            name = ".".join(parts[:-2]) + "." + parts[-1]
        figures[name] = self
        return real(self, fname, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", savefig)
    return figures


@pytest.fixture(scope="module")
def paper_scenario():
    return load_scenario("velayudhan2018-250m", {"simulation": {"duration_s": DURATION}})


def _lines(ax):
    return {line.get_label(): line for line in ax.get_lines() if not line.get_label().startswith("_")}


def _in_axes_fraction(ax, y):
    """Data y values -> fraction of the axes height (0 bottom, 1 top)."""
    pts = ax.transData.transform(np.column_stack([np.zeros_like(y), y]))
    return ax.transAxes.inverted().transform(pts)[:, 1]


def test_compare_does_not_draw_ended_runs_on(tmp_path, drawn, paper_scenario):
    compare(paper_scenario, tmp_path / "cmp")
    summaries = __import__("json").loads((tmp_path / "cmp" / "compare.json").read_text())
    end = summaries["uncontrolled"]["end_time_s"]
    assert summaries["uncontrolled"]["termination_reason"] == "surfaced" and end < 0.5 * DURATION
    for name in ("fig09_height.png", "fig10_ascent_rate.png", "fig11_pitch.png", "fig12_pitch_rate.png", "fig13_net_flow.png"):
        ax = drawn[name].axes[0]
        lines = _lines(ax)
        ended = lines[f"uncontrolled (surfaced at {end:.0f} s)"]
        assert ended.get_xdata().max() == pytest.approx(end, abs=1.0), name  # not drawn past its end
        markers = [ln for ln in ax.get_lines() if ln.get_gid() == "end-marker"]
        assert any(m.get_xdata()[0] == pytest.approx(end, abs=1.0) for m in markers), name
        assert "run ended" in lines
        assert lines["supervisor"].get_xdata().max() == pytest.approx(DURATION), name  # a running run goes on
    # compare.png stops the same runs at the same time
    overlay = drawn["compare.png"]
    for ax in overlay.axes:
        line = _lines(ax)[f"uncontrolled (surfaced at {end:.0f} s)"]
        assert line.get_xdata().max() == pytest.approx(end, abs=1.0)


def test_fig13_keeps_the_small_flows_readable_beside_the_purge_spike(tmp_path, drawn, paper_scenario):
    compare(paper_scenario, tmp_path / "cmp")
    ax = drawn["fig13_net_flow.png"].axes[0]
    lines = _lines(ax)
    assert ax.get_yscale() == "symlog"
    pid = lines["pid"].get_ydata()
    assert pid.min() < -5.0  # the PID's purge spike at breakout is drawn in full, not clipped
    lo, hi = ax.get_ylim()
    assert lo <= pid.min() and hi >= max(np.max(ln.get_ydata()) for ln in lines.values() if len(ln.get_ydata()))
    # the supervisor's fill (+0.1 m^3/s) and its purge (~ -0.01 m^3/s) span a good part of
    # the axes; on a linear axis down to -8 m^3/s they would share 1.4 % of its height
    frac = _in_axes_fraction(ax, lines["supervisor"].get_ydata())
    assert frac.max() - frac.min() > 0.3


def test_a_single_run_without_spikes_keeps_a_linear_flow_axis(tmp_path, drawn, paper_scenario):
    from refloat.plotting.figures import paper_figures
    from refloat.simulation import run_scenario

    figs = paper_figures([run_scenario(paper_scenario, "supervisor")])
    assert list(figs) == ["fig09_height", "fig10_ascent_rate", "fig11_pitch", "fig12_pitch_rate", "fig13_net_flow"]
    assert not drawn and not list(tmp_path.iterdir())  # figures are returned, never saved by the plotting layer
    assert figs["fig13_net_flow"].axes[0].get_yscale() == "linear"
    # the figures say how their series are sampled against the summary's peaks
    for name in ("fig09_height", "fig11_pitch", "fig12_pitch_rate"):
        assert figs[name].axes[0].get_title().endswith("\ndrawn every 1 s; summary peaks at every 0.1 s step"), name
    assert not [ln for ln in figs["fig09_height"].axes[0].get_lines() if ln.get_gid() == "end-marker"]


def _renderer(fig):
    """A drawn Agg renderer of a (closed) figure: the layout engine runs at draw time."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(fig).get_renderer()
    fig.draw(renderer)
    return renderer


def _drawn_texts(fig):
    """Texts a reader sees: titles, axis labels, free texts and the tick labels within the axis limits."""
    texts = [fig._suptitle] if fig._suptitle is not None else []
    for ax in fig.axes:
        texts += [ax.title, *ax.texts]
        for axis in [ax.xaxis, ax.yaxis, *([ax.zaxis] if hasattr(ax, "zaxis") else [])]:
            texts.append(axis.label)
            lo, hi = sorted(axis.get_view_interval())
            texts += [t.label1 for t in axis.get_major_ticks() if lo - 1e-9 <= t.get_loc() <= hi + 1e-9]
    return [t for t in texts if t.get_visible() and t.get_text().strip()]


def _extents(fig):
    renderer = _renderer(fig)
    return [(t.get_text(), t.get_window_extent(renderer)) for t in _drawn_texts(fig)]


def test_fig05_and_fig07_labels_stay_inside(tmp_path, drawn, paper_scenario):
    from refloat.result import write_run
    from refloat.simulation import run_scenario

    short = load_scenario("velayudhan2018-250m", {"simulation": {"duration_s": 20.0}})
    write_run(run_scenario(short), tmp_path / "run")
    for name in ("fig05_membership_inputs.png", "fig07_control_surface.png"):
        fig = drawn[name]
        box = fig.bbox
        for text, ext in _extents(fig):
            assert ext.x0 >= box.x0 - 0.5 and ext.x1 <= box.x1 + 0.5 and ext.y0 >= box.y0 - 0.5 and ext.y1 <= box.y1 + 0.5, \
                f"{name}: '{text}' is cut by the figure edge"
    # the membership-function names sit inside their axes (NB at -1 and PB at +1 were half outside)
    fig = drawn["fig05_membership_inputs.png"]
    renderer = _renderer(fig)
    for ax in fig.axes[:2]:
        names = [t for t in ax.texts if t.get_text() in ("NB", "NM", "NS", "ZE", "PS", "PM", "PB")]
        assert len(names) == 7
        for t in names:
            ext = t.get_window_extent(renderer)
            assert ax.bbox.x0 - 0.5 <= ext.x0 and ext.x1 <= ax.bbox.x1 + 0.5, t.get_text()


def test_fis_surface_command_saves_the_figure(tmp_path, drawn):
    from click.testing import CliRunner

    from refloat.apps.cli import main
    from refloat.fuzzy import paper_supervisor, write_fis

    src = tmp_path / "sup.fis"
    write_fis(paper_supervisor(), src)
    out = tmp_path / "surface.png"
    res = CliRunner().invoke(main, ["fis", "surface", str(src), "--out", str(out), "--inputs", "1", "0"])
    assert res.exit_code == 0, res.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and not list(tmp_path.glob(".*"))  # renamed into place
    ax = drawn["surface.png"].axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("w", "ze")  # the inputs in the order asked for
