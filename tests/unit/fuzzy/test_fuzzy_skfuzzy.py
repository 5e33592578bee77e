"""Agreement with scikit-fuzzy's ControlSystemSimulation (integration="trapezoid").

scikit-fuzzy samples every set on its universe and interpolates linearly, so
inputs are taken on the input universes (101 points) and refloat evaluates with
``integration="trapezoid"`` on the same 101-point output universe.
"""

import logging
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("skfuzzy")
pytest.importorskip("networkx")

from refloat.fuzzy import paper_supervisor, read_fis  # noqa: E402

import skfuzzy_bridge as bridge  # noqa: E402

CORPUS = Path("/work/shared/fis-corpus")


@pytest.fixture(autouse=True)
def _quiet(caplog):
    caplog.set_level(logging.ERROR, logger="refloat.fuzzy")


def _cases():
    cases = ["paper"]
    for p in sorted(CORPUS.glob("*.fis")) if CORPUS.is_dir() else []:
        try:
            s = read_fis(p)
        except ValueError:
            continue
        if bridge.supported(s) and s.defuzz_method == "centroid" and len(s.rules) <= 100:
            # scikit-fuzzy needs > 5 s for these (18 outputs; 72 rules on 5 inputs)
            slow = p.name in SLOW
            cases.append(pytest.param(p.name, marks=pytest.mark.slow) if slow else p.name)
    return cases


SLOW = {"nilushaj-TouristDestination__history.fis", "arvindsharma23-ckd__FIS_Layer_1.fis"}


def _points(system, n, seed):
    ins, _ = bridge.universes(system)
    rng = np.random.default_rng(seed)
    return np.column_stack([u[rng.integers(0, u.size, n)] for u in ins])


@pytest.mark.parametrize("case", _cases())
def test_centroid_matches_scikit_fuzzy(case):
    system = paper_supervisor("min-max") if case == "paper" else read_fis(CORPUS / case)
    system = system.replace(integration="trapezoid", n_points=101)
    x = _points(system, 6, seed=len(case))  # scikit-fuzzy is slow per point
    want = bridge.evaluate(system, x)
    got = system.evaluate(x)
    fired = system.firing_strengths(x).sum(axis=1) > 0
    ok = fired[:, None] & ~np.isnan(want)
    assert ok.any()
    span = np.array([o.range[1] - o.range[0] for o in system.outputs])
    # acceptance: 1e-9 of the output range (observed ~1e-15)
    assert np.max(np.abs(got - want)[ok] / np.broadcast_to(span, got.shape)[ok]) <= 1e-9
