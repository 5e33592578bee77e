"""Optional numba kernels for the Mamdani aggregation (the ``fast`` extra).

The kernels fuse implication, aggregation and (optionally) the discrete centroid
per sample (serially: a busy shared machine makes
threaded kernels slower, and batch studies parallelise across processes), so
neither the ``(n, rules, points)`` nor the ``(n, points)``
intermediate is stored; rules are folded in file order as in ``fis.c``.
``fastmath`` lets LLVM vectorise and contract the loops: results differ from
the numpy path by rounding only (~1e-16).
Import is lazy: without numba, or with ``REFLOAT_NUMBA=0`` in the environment,
:func:`available` returns False and the engine uses its numpy paths.
"""

from __future__ import annotations

import logging
import os

import numpy as np

logger = logging.getLogger(__name__)

_STATE: dict = {}


def available() -> bool:
    """Whether the numba kernels can be used (compiled on first use, cached on disk)."""
    if "ok" not in _STATE:
        if os.environ.get("REFLOAT_NUMBA", "1") == "0":
            _STATE["ok"] = False
        else:
            try:
                _STATE["kernels"] = _build()
                _STATE["ok"] = True
            except Exception as exc:  # numba missing or broken: numpy fallback
                logger.debug("numba kernels unavailable (%s); using numpy", exc)
                _STATE["ok"] = False
    return _STATE["ok"]


def aggregate(w, rows, sets, imp_min: bool, agg: str, y=None, out=None):
    """Aggregate, and optionally take the discrete centroid, one sample per thread.

    Computes ``mu[i, p] = AGG_r IMP(w[i, r], sets[rows[r], p])`` (AGG folded over r
    in order).  With ``y`` given, returns the centroids ``sum_p y_p mu_p / sum_p
    mu_p`` (NaN where the area is 0) without storing ``mu``; otherwise fills
    and returns ``out`` (shape ``(n, P)``).

    Parameters
    ----------
    w : numpy.ndarray, shape (n, R)
        Firing strengths (or per-set reduced strengths).
    rows : numpy.ndarray of int, shape (R,)
        Row of ``sets`` used by each column of ``w``.
    sets : numpy.ndarray, shape (S, P)
        Output sets sampled on the grid.
    imp_min : bool
        Implication ``min`` (True) or ``prod`` (False).
    agg : {"max", "sum", "probor"}
        Aggregation.
    y : numpy.ndarray, shape (P,), optional
        Output grid, for the fused centroid.
    out : numpy.ndarray, shape (n, P), optional
        Storage for ``mu`` when ``y`` is None.
    """
    k = _STATE["kernels"]
    code = {"max": 0, "sum": 1, "probor": 2}[agg]
    w = np.ascontiguousarray(w, dtype=np.float64)
    rows = np.ascontiguousarray(rows, dtype=np.int64)
    sets = np.ascontiguousarray(sets, dtype=np.float64)
    n, p_count = w.shape[0], sets.shape[1]
    if y is not None:
        res = np.empty(n)
        k(w, rows, sets, imp_min, code, np.ascontiguousarray(y, dtype=np.float64), True,
          np.empty((1, p_count)), res)
        return res
    if out is None:
        out = np.empty((n, p_count))
    k(w, rows, sets, imp_min, code, np.zeros(p_count), False, out, np.empty(0))
    return out


def mamdani(ext, cols, conn, and_prod, or_probor, weights, rule_group, group_rows, sets,
            imp_min, agg, y=None, out=None):
    """Firing strengths, implication, aggregation and (optionally) centroid, fused per sample.

    Parameters
    ----------
    ext : numpy.ndarray, shape (n_inputs, n, C)
        Per input ``[mu_1..mu_m, 1 - mu_1..1 - mu_m, 1, 0]`` (padded to ``C``).
    cols : numpy.ndarray of int, shape (n_inputs, R)
        Column of ``ext`` for each rule and input (NOT and don't care resolved).
    conn : numpy.ndarray of int, shape (R,)
        1 = AND, 2 = OR.
    and_prod, or_probor : bool
        AND is ``prod`` (else ``min``); OR is ``probor`` (else ``max``).
    weights : numpy.ndarray, shape (R,)
        Rule weights.
    rule_group : numpy.ndarray of int, shape (R,)
        Consequent group of each rule for this output, -1 if it does not drive it.
    group_rows : numpy.ndarray of int, shape (G,)
        Row of ``sets`` for each group.
    sets : numpy.ndarray, shape (S, P)
        Output sets (and complements) sampled on the grid.
    imp_min : bool
        Implication ``min`` (else ``prod``).
    agg : {"max", "sum", "probor"}
        Aggregation; for ``max`` the strengths are reduced per group first.
    y : numpy.ndarray, shape (P,), optional
        Output grid: return centroids (NaN for zero area) instead of the sets.
    out : numpy.ndarray, shape (n, P), optional
        Storage for the aggregated sets when ``y`` is None.
    """
    k = _STATE["fused"]
    code = {"max": 0, "sum": 1, "probor": 2}[agg]
    n, p_count = ext.shape[1], sets.shape[1]
    args = (np.ascontiguousarray(ext, dtype=np.float64), np.ascontiguousarray(cols, dtype=np.int64),
            np.ascontiguousarray(conn, dtype=np.int64), bool(and_prod), bool(or_probor),
            np.ascontiguousarray(weights, dtype=np.float64), np.ascontiguousarray(rule_group, dtype=np.int64),
            np.ascontiguousarray(group_rows, dtype=np.int64), np.ascontiguousarray(sets, dtype=np.float64),
            bool(imp_min), code)
    if y is not None:
        res = np.empty(n)
        k(*args, np.ascontiguousarray(y, dtype=np.float64), True, np.empty((1, p_count)), res)
        return res
    if out is None:
        out = np.empty((n, p_count))
    k(*args, np.zeros(p_count), False, out, np.empty(0))
    return out


def _build():
    import numba

    @numba.njit(cache=True, fastmath=True)
    def kernel(w, rows, sets, imp_min, agg, y, centroid, out, res):  # pragma: no cover
        n, n_rules = w.shape
        p_count = sets.shape[1]
        for i in range(n):
            acc = np.zeros(p_count)
            for r in range(n_rules):
                wr = w[i, r]
                if wr == 0.0:  # imp(0, mu) = 0 leaves max/sum/probor unchanged: exact skip
                    continue
                row = sets[rows[r]]
                if imp_min:
                    if agg == 0:
                        for p in range(p_count):
                            acc[p] = max(acc[p], min(wr, row[p]))
                    elif agg == 1:
                        for p in range(p_count):
                            acc[p] += min(wr, row[p])
                    else:
                        for p in range(p_count):
                            v = min(wr, row[p])
                            acc[p] = acc[p] + v - acc[p] * v
                else:
                    if agg == 0:
                        for p in range(p_count):
                            acc[p] = max(acc[p], wr * row[p])
                    elif agg == 1:
                        for p in range(p_count):
                            acc[p] += wr * row[p]
                    else:
                        for p in range(p_count):
                            v = wr * row[p]
                            acc[p] = acc[p] + v - acc[p] * v
            if centroid:
                num = 0.0
                den = 0.0
                for p in range(p_count):  # sequential sums, as fis.c
                    den += acc[p]
                    num += acc[p] * y[p]
                res[i] = num / den if den > 0.0 else np.nan
            else:
                for p in range(p_count):
                    out[i, p] = acc[p]

    tiny = 2.0 ** -54  # fl(1 - v) == 1 for 0 <= v <= tiny: such a probor factor is exactly 1

    @numba.njit(cache=True, fastmath=True)
    def fused(ext, cols, conn, and_prod, or_probor, weights, rule_group, group_rows, sets,
              imp_min, agg, y, centroid, out, res):  # pragma: no cover - compiled
        n_in, n, _ = ext.shape
        n_rules = cols.shape[1]
        n_groups = group_rows.shape[0]
        p_count = sets.shape[1]
        rowmax = np.zeros(n_groups)
        for g in range(n_groups):
            rowmax[g] = sets[group_rows[g]].max()
        acc = np.empty(p_count)
        big = np.empty(n_groups)
        pend = np.empty((n_groups, n_rules))  # probor: strengths waiting per set
        cnt = np.zeros(n_groups, dtype=np.int64)
        for i in range(n):
            for p in range(p_count):
                acc[p] = 1.0 if agg == 2 else 0.0  # probor accumulates prod(1 - v)
            for g in range(n_groups):
                big[g] = 0.0
            for r in range(n_rules):
                g = rule_group[r]
                if g < 0:
                    continue
                if conn[r] == 1:
                    wr = 1.0
                    for j in range(n_in):
                        d = ext[j, i, cols[j, r]]
                        wr = wr * d if and_prod else min(wr, d)
                else:
                    wr = 0.0
                    for j in range(n_in):
                        d = ext[j, i, cols[j, r]]
                        wr = wr + d - wr * d if or_probor else max(wr, d)
                wr *= weights[r]
                if wr == 0.0:  # imp(0, mu) = 0 changes no aggregate: exact skip
                    continue
                if agg == 0:
                    big[g] = max(big[g], wr)
                    continue
                row = sets[group_rows[g]]
                if agg == 1:
                    if imp_min:
                        for p in range(p_count):
                            acc[p] += min(wr, row[p])
                    else:
                        for p in range(p_count):
                            acc[p] += wr * row[p]
                else:
                    top = min(wr, rowmax[g]) if imp_min else wr * rowmax[g]
                    if top > tiny:  # else every factor 1 - v rounds to exactly 1
                        pend[g, cnt[g]] = wr
                        cnt[g] += 1
            if agg == 2:
                # probor: acc = prod (1 - v).  Rules sharing a set are multiplied in
                # blocks of four per pass over the grid (one load of acc and of the set
                # row per block instead of per rule): rounding-level reassociation only.
                for g in range(n_groups):
                    k = cnt[g]
                    if k == 0:
                        continue
                    row = sets[group_rows[g]]
                    t = 0
                    while t + 4 <= k:
                        w0, w1, w2, w3 = pend[g, t], pend[g, t + 1], pend[g, t + 2], pend[g, t + 3]
                        if imp_min:
                            for p in range(p_count):
                                m = row[p]
                                acc[p] *= ((1.0 - min(w0, m)) * (1.0 - min(w1, m))) * \
                                    ((1.0 - min(w2, m)) * (1.0 - min(w3, m)))
                        else:
                            for p in range(p_count):
                                m = row[p]
                                acc[p] *= ((1.0 - w0 * m) * (1.0 - w1 * m)) * ((1.0 - w2 * m) * (1.0 - w3 * m))
                        t += 4
                    while t < k:
                        w0 = pend[g, t]
                        if imp_min:
                            for p in range(p_count):
                                acc[p] *= 1.0 - min(w0, row[p])
                        else:
                            for p in range(p_count):
                                acc[p] *= 1.0 - w0 * row[p]
                        t += 1
                    cnt[g] = 0
            if agg == 0:
                for g in range(n_groups):
                    wg = big[g]
                    if wg == 0.0:
                        continue
                    row = sets[group_rows[g]]
                    if imp_min:
                        for p in range(p_count):
                            acc[p] = max(acc[p], min(wg, row[p]))
                    else:
                        for p in range(p_count):
                            acc[p] = max(acc[p], wg * row[p])
            elif agg == 2:
                for p in range(p_count):
                    acc[p] = 1.0 - acc[p]
            if centroid:
                num = 0.0
                den = 0.0
                for p in range(p_count):
                    den += acc[p]
                    num += acc[p] * y[p]
                res[i] = num / den if den > 0.0 else np.nan
            else:
                for p in range(p_count):
                    out[i, p] = acc[p]

    _STATE["fused"] = fused
    return kernel
