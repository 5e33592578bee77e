"""Lookup tables, plots and the CLI helpers (read_any / write_any / describe)."""

import logging

import numpy as np
import pytest

from refloat.fuzzy import (FisFormatError, FuzzySystem, MembershipFunction as MF, Rule, Variable,
                           compile_lookup, describe, paper_supervisor, read_any, write_any)
from refloat._io import save_figure
from refloat.plotting.fuzzy import plot_membership, plot_surface


def test_lookup_error_is_measured_and_small(caplog):
    sup = paper_supervisor("prod-probor")
    with caplog.at_level(logging.INFO, logger="refloat.fuzzy"):
        lut = compile_lookup(sup, resolution=129)
    assert "max error" in caplog.text
    # bilinear error on this smooth surface ~ h^2: measured 2.9e-4 at h = 2/128
    assert 0 < lut.max_error < 1e-3
    x = np.random.default_rng(3).uniform(-1, 1, (5000, 2))
    err = np.abs(lut.evaluate(x) - sup.evaluate(x)).max() / 2.0
    assert err <= lut.max_error * 1.05  # fresh points stay within the reported bound (+5 %)
    # at the grid nodes the table is exact (to rounding)
    nodes = np.array([[-1.0, -1.0], [0.0, 0.0], [1.0, 0.25]])
    np.testing.assert_allclose(lut.evaluate(nodes), sup.evaluate(nodes), rtol=0, atol=1e-14)
    # outside the ranges the table clamps to its edge
    np.testing.assert_allclose(lut.evaluate([[2.0, 0.0]]), lut.evaluate([[1.0, 0.0]]), rtol=0, atol=0)


def test_lookup_one_input_and_refusals():
    one = FuzzySystem("one", "mamdani", (Variable("x", (0, 1), (MF("A", "trimf", (0, 1, 1)),)),),
                      (Variable("y", (0, 1), (MF("B", "trimf", (0, 0, 1)),)),), (Rule((1,), (1,)),))
    lut = compile_lookup(one, resolution=201)
    # the curve jumps at x = 0 (nothing fires -> midpoint 0.5, then ~0.495): the measured
    # error (4.9e-3) is the jump over one cell, which the build reports honestly
    assert 1e-3 < lut.max_error < 1e-2
    assert lut.evaluate([[0.5]]).shape == (1, 1)
    three = one.replace(inputs=one.inputs * 3, rules=(Rule((1, 1, 1), (1,)),))
    with pytest.raises(ValueError, match="1 or 2 inputs"):
        compile_lookup(three)


def test_plots_return_figures_that_save(tmp_path):
    sup = paper_supervisor()
    fig = plot_membership(sup, units={"ze": "-", "w": "-", "u": "-"})
    assert len(fig.axes) == 3
    assert fig.axes[0].get_xlabel() == "input ze [-]"
    fig = plot_surface(sup, units=("-", "-", "-"), resolution=21)
    ax = fig.axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()) == ("ze [-]", "w [-]", "u [-]")
    assert not list(tmp_path.iterdir())  # a plot writes nothing
    out = save_figure(fig, tmp_path / "surface.png")
    assert out.exists() and out.stat().st_size > 1000
    assert not list(tmp_path.glob(".*"))  # no temp file left behind


def test_read_write_any_and_describe(tmp_path):
    sup = paper_supervisor("min-max")
    for ext in (".fis", ".fll"):
        write_any(sup, tmp_path / f"sup{ext}")
        back = read_any(tmp_path / f"sup{ext}")
        x = np.random.default_rng(0).uniform(-1, 1, (50, 2))
        # .fis and .fll (with refloat's integration comment) keep the meaning exactly
        np.testing.assert_allclose(back.evaluate(x), sup.evaluate(x), rtol=0, atol=1e-15)
    with pytest.raises(FisFormatError, match="unknown file extension '.txt'"):
        read_any(tmp_path / "sup.txt")
    text = describe(sup)
    assert "49 rule(s)" in text and "if ze is PB and w is NB then u is ZE" in text


def test_systems_and_tables_pickle(tmp_path):
    """Batch studies ship the supervisor to worker processes."""
    import pickle

    sup = paper_supervisor()
    lut = compile_lookup(sup, resolution=33)
    x = np.random.default_rng(1).uniform(-1, 1, (20, 2))
    sup2, lut2 = pickle.loads(pickle.dumps((sup, lut)))
    assert sup2 == sup
    np.testing.assert_array_equal(sup2.evaluate(x), sup.evaluate(x))
    np.testing.assert_array_equal(lut2.evaluate(x), lut.evaluate(x))
    assert "49 rule(s)" in repr(sup) and len(repr(lut)) < 200


def test_describe_and_plots_on_other_shapes(tmp_path):
    one = FuzzySystem("one", "mamdani", (Variable("x", (0, 1), (MF("A", "trimf", (0, 1, 1)),)),),
                      (Variable("y", (0, 1), (MF("B", "trimf", (0, 0, 1)),)),),
                      (Rule((-1,), (1,), weight=0.5, connective=2),))
    assert "if x is not A then y is B (weight 0.5)" in describe(one)
    (curve,) = plot_surface(one, units={"x": "m", "y": "m/s"}, resolution=11).axes[0].get_lines()
    x = curve.get_xdata()
    assert len(x) == 11 and x[0] == one.inputs[0].range[0] and x[-1] == one.inputs[0].range[1]
    np.testing.assert_allclose(curve.get_ydata(), one.evaluate(x[:, None])[:, 0], rtol=0, atol=0)  # the system itself
    tsk = FuzzySystem("tsk", "sugeno", one.inputs,
                      (Variable("z", (0, 2), (MF("c", "constant", (1,)), MF("l", "linear", (2, 0)))),),
                      (Rule((1,), (2,)), Rule((0,), (1,))))
    text = describe(tsk)
    assert "sugeno" in text and "if (always) then z is c" in text
    assert len(plot_membership(tsk).axes) == 1  # Sugeno outputs are not fuzzy sets
    with pytest.raises(ValueError, match="input_indices"):
        plot_surface(paper_supervisor(), input_indices=(0, 5))
