"""The paper's supervisor (Velayudhan 2018, Table 1) against a loop-by-loop oracle."""

import math
import os

import numpy as np
import pytest

from refloat.fuzzy import FuzzySystem, paper_supervisor

SIGMA = 0.1416
CENTRES = [-1, -2 / 3, -1 / 3, 0, 1 / 3, 2 / 3, 1]


def _g(x, c):
    return math.exp(-(((x - c) / SIGMA) ** 2) / 2)


def _oracle(ze, w, variant):
    """Scalar re-derivation of MATLAB's algorithm straight from the paper's table."""
    y_grid = [-1 + 2 * k / 100 for k in range(101)]
    agg = [0.0] * 101
    for i in range(-3, 4):          # ze set index, NB=-3 .. PB=+3
        for j in range(-3, 4):      # w set index
            o = max(-3, min(3, i + j))  # Table 1
            a, b = _g(ze, CENTRES[i + 3]), _g(w, CENTRES[j + 3])
            fire = a * b if variant == "prod-probor" else min(a, b)
            for k, y in enumerate(y_grid):
                m = _g(y, CENTRES[o + 3])
                imp = fire * m if variant == "prod-probor" else min(fire, m)
                agg[k] = agg[k] + imp - agg[k] * imp if variant == "prod-probor" else max(agg[k], imp)
    return sum(y * m for y, m in zip(y_grid, agg)) / sum(agg)


@pytest.mark.parametrize("variant", ["prod-probor", "min-max"])
def test_matches_scalar_oracle(variant):
    sup = paper_supervisor(variant)
    assert isinstance(sup, FuzzySystem)
    points = np.array([[0.3, -0.1], [0.5, 0.2], [-0.8, 0.45], [1.0, 1.0], [0.0, 0.0], [0.17, 0.91]])
    got = sup.evaluate(points)
    assert got.shape == (len(points), 1)
    want = [_oracle(ze, w, variant) for ze, w in points]
    # same algorithm, different summation order: agreement to ~1e-15; 1e-12 leaves margin
    np.testing.assert_allclose(got[:, 0], want, rtol=0, atol=1e-12)


def test_hand_computed_origin_and_saturation():
    sup = paper_supervisor("prod-probor")
    # at the origin the rule base and all sets are symmetric, so u = 0 exactly up to rounding
    assert abs(sup.evaluate([[0.0, 0.0]])[0, 0]) < 1e-15
    # far positive error and rate: every strong rule says PB, so u is near the PB side of [-1, 1]
    assert sup.evaluate([[1.0, 1.0]])[0, 0] > 0.85


@pytest.mark.parametrize("variant", ["prod-probor", "min-max"])
def test_surface_is_odd(variant):
    sup = paper_supervisor(variant)
    x = np.random.default_rng(1).uniform(-1, 1, size=(2000, 2))
    # the table is antisymmetric and the sets symmetric; rounding only (1e-13 margin)
    np.testing.assert_allclose(sup.evaluate(-x), -sup.evaluate(x), rtol=0, atol=1e-13)


def test_batch_sizes_agree():
    sup = paper_supervisor("prod-probor")
    x = np.random.default_rng(2).uniform(-1, 1, size=(3000, 2))
    whole = sup.evaluate(x)
    singles = np.vstack([sup.evaluate(x[i:i + 1]) for i in range(0, 3000, 97)])
    # tiny batches use a different (broadcast) aggregation path; agreement to rounding
    np.testing.assert_allclose(whole[::97], singles, rtol=0, atol=1e-12)


def test_unknown_variant_is_refused():
    with pytest.raises(ValueError, match="unknown supervisor variant"):
        paper_supervisor("max-min")


def test_lookup_tables_are_built_once_per_source(tmp_path):
    """The supervisor's lookup table is cached by (variant or file identity, points): the same
    settings give the same (read-only) table, another size or an edited .fis file a new one."""
    from refloat.control.supervisor import load_supervisor_system
    from refloat.fuzzy import paper_supervisor, write_any
    from refloat.scenario.schema import SupervisorSettings

    a = load_supervisor_system(SupervisorSettings(lookup_table_points=65))
    assert load_supervisor_system(SupervisorSettings(lookup_table_points=65)) is a
    assert not a.table.flags.writeable
    b = load_supervisor_system(SupervisorSettings(lookup_table_points=33))
    assert b is not a and b.table.shape[:2] == (33, 33)
    c = load_supervisor_system(SupervisorSettings(lookup_table_points=65, variant="min-max"))
    assert c is not a and not np.array_equal(c.table, a.table)
    path = tmp_path / "sup.fis"
    write_any(paper_supervisor("prod-probor"), path)
    d = load_supervisor_system(SupervisorSettings(lookup_table_points=33, fis_file=str(path)))
    assert load_supervisor_system(SupervisorSettings(lookup_table_points=33, fis_file=str(path))) is d
    np.testing.assert_allclose(d.table, b.table, atol=1e-12)
    write_any(paper_supervisor("min-max"), path)  # edited in place: size or mtime changes
    os.utime(path, ns=(path.stat().st_atime_ns, path.stat().st_mtime_ns + 10**9))
    e = load_supervisor_system(SupervisorSettings(lookup_table_points=33, fis_file=str(path)))
    assert e is not d and not np.array_equal(e.table, d.table)
