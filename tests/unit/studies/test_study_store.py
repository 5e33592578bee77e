"""The chunk bookkeeping of studies.store, on made-up ranges (no simulation)."""

from __future__ import annotations

import numpy as np
import pytest

from refloat.studies.store import missing_ranges


def _covered(tasks, n):
    hit = np.zeros(n, dtype=int)
    for _, a, b in tasks:
        hit[a:b] += 1
    return hit


def test_missing_ranges_fill_the_gaps_within_each_group():
    groups = [(0, 5, {}, True), (5, 10, {"x": 1}, True)]
    done = [(0, 2, None), (6, 8, None)]
    tasks = missing_ranges(groups, done, batch_size=2)
    assert tasks == [(0, 2, 4), (0, 4, 5), (1, 5, 6), (1, 8, 10)]  # never across the group edge at 5


@pytest.mark.parametrize("batch", [1, 3, 7, 100])
def test_missing_ranges_cover_every_missing_run_once(batch):
    rng = np.random.default_rng(batch)
    edges = np.unique(np.r_[0, rng.integers(1, 60, 4), 60])
    groups = [(int(a), int(b), {}, True) for a, b in zip(edges[:-1], edges[1:])]
    done_mask = rng.random(60) < 0.4
    done = [(i, i + 1, None) for i in np.flatnonzero(done_mask)]
    tasks = missing_ranges(groups, done, batch)
    np.testing.assert_array_equal(_covered(tasks, 60), (~done_mask).astype(int))
    for gi, a, b in tasks:
        assert 0 < b - a <= batch and groups[gi][0] <= a < b <= groups[gi][1]
