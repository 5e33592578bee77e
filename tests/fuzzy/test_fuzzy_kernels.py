"""The optional numba kernel agrees with the numpy paths for every operator combination."""

import itertools
import logging

import numpy as np
import pytest

from refloat.fuzzy import _kernels
from refloat.fuzzy import FuzzySystem, MembershipFunction as MF, Rule, Variable

pytestmark = pytest.mark.skipif(not _kernels.available(), reason="numba not installed")


def _system():
    # NOT, don't care, OR, weights, a 0 consequent and a negated consequent, two outputs
    tri = lambda a, b, c, n: MF(n, "trimf", (a, b, c))
    x1 = Variable("x1", (0, 1), (tri(0, 0, 0.6, "lo"), tri(0.2, 0.5, 0.8, "mid"), tri(0.4, 1, 1, "hi")))
    x2 = Variable("x2", (-1, 1), (MF("n", "gaussmf", (0.4, -1)), MF("p", "gaussmf", (0.4, 1))))
    y1 = Variable("y1", (0, 10), (tri(0, 0, 5, "s"), MF("m", "gbellmf", (2, 3, 5)), MF("l", "smf", (5, 10))))
    y2 = Variable("y2", (-5, 5), (MF("a", "zmf", (-5, 0)), MF("b", "pimf", (-3, -1, 1, 3))))
    rules = (Rule((1, 1), (1, 2)), Rule((2, 0), (2, 0), weight=0.7), Rule((3, -2), (3, 1)),
             Rule((-1, 2), (-1, 2), weight=0.4, connective=2), Rule((0, 2), (2, -1)),
             Rule((2, 1), (0, 1), connective=2))
    return FuzzySystem("mix", "mamdani", (x1, x2), (y1, y2), rules)


COMBOS = list(itertools.product(["min", "prod"], ["max", "sum", "probor"],
                                ["centroid", "bisector", "mom", "som", "lom"]))


@pytest.mark.parametrize("imp, agg, defuzz", COMBOS)
def test_kernel_matches_numpy(imp, agg, defuzz, monkeypatch):
    logging.getLogger("refloat.fuzzy").setLevel(logging.ERROR)
    sys = _system().replace(imp_method=imp, agg_method=agg, defuzz_method=defuzz,
                            and_method="prod" if imp == "prod" else "min",
                            or_method="probor" if agg == "probor" else "max")
    rng = np.random.default_rng(5)
    x = np.column_stack([rng.uniform(0, 1, 400), rng.uniform(-1, 1, 400)])
    fast = sys.evaluate(x)
    monkeypatch.setattr(_kernels, "available", lambda: False)
    slow = sys.evaluate(x)
    if defuzz in ("centroid",):
        # same algorithm, different summation order and contraction: rounding only
        np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-12)
    else:
        # bisector/mom/som/lom pick grid samples: a 1e-16 difference can move a tie to a
        # neighbouring sample, so require agreement on at least 99 % of the cases
        close = np.abs(fast - slow) <= 1e-12
        assert close.mean() >= 0.99
