"""The one compiled fuzzy inference: Mamdani (and Sugeno) with MATLAB ``evalfis`` semantics, and
the (bi)linear lookup table, on arrays packed from a system once.

:meth:`FuzzySystem.evaluate <refloat.fuzzy.FuzzySystem.evaluate>` and
:meth:`LookupTable.evaluate <refloat.fuzzy.LookupTable.evaluate>` map :func:`evaluate_sample`
over a batch with :func:`evaluate_batch`; the closed-loop engine calls :func:`evaluate_sample`
itself, once per run and control step.  Every function but the two compiled batch entries
(:func:`evaluate_batch`, :func:`strengths_batch`) is marked :func:`refloat._jit.jitable`: plain Python for Python callers,
compiled into the compiled caller that uses it (so the engine's disk cache keeps working).

Use from a compiled caller
--------------------------
::

    pk = pack(system)            # FuzzySystem or LookupTable (system.pack()), or None -> Packed
                                 # (once, in Python; None gives kind NONE: outputs NaN)
    # inside the compiled loop, once per run (allocates):
    ws = workspace(pk)
    # per control step (allocates nothing):
    evaluate_sample(pk, x, out, ws)        # x: float64 (n_inputs,), out: float64 (n_outputs,)
    u = evaluate_pair(pk, ze, w, ws)       # two inputs, first output, through ws.x / ws.out

``pk`` is a :class:`Packed` namedtuple whose field types never depend on the system (every
array is C-contiguous, writeable, float64 or int64, with a fixed number of dimensions; every
scalar an int), so one compiled engine serves every system, exact or lookup, without a
recompile.  ``ws`` is a :class:`Workspace` of scratch arrays sized for ``pk``: one per thread.

What is computed (``kind == MAMDANI``), per sample, as MATLAB's ``fis.c``
-------------------------------------------------------------------------
1. input degrees ``mu[j, m] = MF_m(x_j)`` (:mod:`refloat.fuzzy.mf`, any of its 13 types);
2. rule strengths: AND (``min``/``prod``) or OR (``max``/``probor``) of the antecedent
   degrees (a negative index is NOT, ``1 - mu``; 0 is don't care), times the rule weight;
3. if no rule fires (total strength not > 0) every output is the midpoint of its range;
4. per output, implication (``min``/``prod``) of each driving rule's consequent set (sampled
   on the output grid beforehand; a negated consequent is the complement ``1 - mu``) and
   aggregation (``max``/``sum``/``probor``);
5. defuzzification (``centroid``/``bisector``/``mom``/``som``/``lom``) by the integration
   convention (``discrete`` = MATLAB, ``midpoint`` = fuzzylite, ``trapezoid`` =
   scikit-fuzzy, with scikit-fuzzy's exact max-min centroid); an output whose aggregated
   set has zero area is the midpoint of its range.

A NaN input gives NaN outputs (MATLAB's ``evalfis`` refuses NaN; ``FuzzySystem.evaluate``
does too, and a compiled caller sees the NaN).

Exact shortcuts (no bit of the result changes; they are why the closed loop is fast)
-----------------------------------------------------------------------------------
* ``max`` aggregation: ``max_r imp(w_r, mu_s) = imp(max_r w_r, mu_s)`` over the rules of one
  consequent set ``s`` (``min`` and rounded ``prod`` are monotone in ``w``): one pass over
  the grid per set instead of per rule.
* ``probor`` is accumulated as ``1 - prod_r (1 - v_r)``; a factor with ``v <= 2**-54`` is
  exactly 1.  A rule of strength ``w < 2**-j`` under ``prod`` implication therefore only
  touches the grid points inside window ``j`` of its set (outside it the set is
  ``<= 2**(j - 54)``); windows are precomputed per set and level and aligned to blocks of 8
  points (sets are padded with zeros to whole blocks), so the loops vectorise without a
  remainder.
* a rule of strength 0 changes no aggregate and is skipped.

Sums over the grid use eight interleaved partial sums (:func:`lane_sum`), which vectorise
without ``fastmath``; results agree with a sequential sum to rounding.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from refloat._jit import announce_compile, compiled, jitable, source_stamp

from .mf import dsigmf, gauss2mf, gaussmf, gbellmf, linsmf, linzmf, pimf, psigmf, sigmf, smf, trapmf, trimf, zmf
from .packed import (AGG_CODES, BLOCK, DEFUZZ_CODES, IMP_CODES, INTEGRATION_CODES, LOOKUP, MAMDANI, NONE,
                     OR_CODES, SUGENO, WINDOW_LEVELS, AND_CODES, Packed, Workspace, empty_pack, lookup_pack,
                     mamdani_pack, pack, sugeno_pack, windows, workspace)

__all__ = [
    "NONE", "MAMDANI", "SUGENO", "LOOKUP",
    "AND_CODES", "OR_CODES", "IMP_CODES", "AGG_CODES", "DEFUZZ_CODES", "INTEGRATION_CODES",
    "BLOCK", "WINDOW_LEVELS",
    "Packed", "Workspace", "pack", "empty_pack", "mamdani_pack", "sugeno_pack", "lookup_pack", "windows",
    "workspace", "mf_value", "input_degrees", "rule_strengths", "aggregate", "defuzzify",
    "exact_pl_centroid", "lane_sum", "lane_moments", "mamdani_rows", "sugeno_rows", "lookup_rows",
    "evaluate_rows", "evaluate_sample", "evaluate_pair", "evaluate_batch", "strengths_batch", "run_batch", "COMPILE_NOTICE",
]

# the codes as compile-time constants of this module
_MIN, _PROD = IMP_CODES["min"], IMP_CODES["prod"]
_AND_PROD = AND_CODES["prod"]
_OR_PROBOR = OR_CODES["probor"]
_MAX, _SUM, _PROBOR = AGG_CODES["max"], AGG_CODES["sum"], AGG_CODES["probor"]
_CENTROID, _BISECTOR, _MOM = DEFUZZ_CODES["centroid"], DEFUZZ_CODES["bisector"], DEFUZZ_CODES["mom"]
_SOM, _WTSUM = DEFUZZ_CODES["som"], DEFUZZ_CODES["wtsum"]
_DISCRETE, _TRAPEZOID = INTEGRATION_CODES["discrete"], INTEGRATION_CODES["trapezoid"]

_TINY = 2.0 ** -54  # fl(1 - v) == 1 for 0 <= v <= 2**-54 (1 - 2**-54 ties to the even 1.0)

# ---------------------------------------------------------------------------- per sample

@jitable(refcounted=False)
def mf_value(kind, p, v):
    """Degree [-] of the membership function of code ``kind`` (:data:`~refloat.fuzzy.mf.MF_CODES`)
    with parameters ``p`` at the scalar ``v``."""
    if kind == 0:
        return trimf(v, p)
    if kind == 1:
        return trapmf(v, p)
    if kind == 2:
        return gaussmf(v, p)
    if kind == 3:
        return gauss2mf(v, p)
    if kind == 4:
        return gbellmf(v, p)
    if kind == 5:
        return sigmf(v, p)
    if kind == 6:
        return dsigmf(v, p)
    if kind == 7:
        return psigmf(v, p)
    if kind == 8:
        return zmf(v, p)
    if kind == 9:
        return smf(v, p)
    if kind == 10:
        return pimf(v, p)
    if kind == 11:
        return linsmf(v, p)
    return linzmf(v, p)


@jitable(refcounted=False)
def input_degrees(mf_kind, mf_par, mf_count, x, mu):
    """``mu[j, m]``: degree of input ``x[j]`` in its MF ``m`` [-] (tables of :class:`Packed`)."""
    for j in range(mf_count.shape[0]):
        v = x[j]
        for m in range(mf_count[j]):
            # a tuple, not a view of the table: a view passed down the 13 branches of
            # mf_value costs reference counting in the loop
            p = (mf_par[j, m, 0], mf_par[j, m, 1], mf_par[j, m, 2], mf_par[j, m, 3])
            mu[j, m] = mf_value(mf_kind[j, m], p, v)


@jitable(refcounted=False)
def rule_strengths(ant, conn, weight, plain, and_prod, or_probor, mu, w):
    """Weighted firing strength ``w[r]`` of every rule [-]; returns their sum.

    ``ant``, ``conn``, ``weight`` and ``plain`` are the rule tables and flag of :class:`Packed`;
    ``and_prod`` (``or_probor``) selects ``prod`` (``probor``) over ``min`` (``max``).
    """
    n_in = ant.shape[1]
    total = 0.0
    if plain == 1 and n_in == 2:  # the supervisor's form: the same numbers without the branches
        for r in range(ant.shape[0]):
            a = mu[0, ant[r, 0] - 1]  # = 1 AND a exactly, as below (degrees are <= 1)
            b = mu[1, ant[r, 1] - 1]
            s = a * b if and_prod else (b if b < a else a)  # min(a, b) as Python's min picks it
            s *= weight[r]
            w[r] = s
            total += s
        return total
    if plain == 1:  # AND rules on positive indices only
        for r in range(ant.shape[0]):
            s = mu[0, ant[r, 0] - 1]
            for j in range(1, n_in):
                g = mu[j, ant[r, j] - 1]
                s = s * g if and_prod else min(s, g)
            s *= weight[r]
            w[r] = s
            total += s
        return total
    for r in range(ant.shape[0]):
        is_and = conn[r] == 1
        s = 1.0 if is_and else 0.0  # the connective's identity: exact for the first degree
        for j in range(n_in):
            a = ant[r, j]
            if a == 0:  # don't care
                continue
            g = mu[j, a - 1] if a > 0 else 1.0 - mu[j, -a - 1]
            if is_and:
                s = s * g if and_prod else min(s, g)
            else:
                s = s + g - s * g if or_probor else max(s, g)
        s *= weight[r]
        w[r] = s
        total += s
    return total


@jitable(refcounted=False)
def aggregate(imp_min, agg, sets_le_one, sets, win_lo, win_hi, live_rule, live_set, s0, s1, l0, l1, w, acc, bw):
    """Aggregated set of one output on its (padded) grid into ``acc`` [-].

    The output's sets are rows ``s0:s1`` of ``sets``, its live entries ``l0:l1`` of
    ``live_rule`` / ``live_set`` (tables of :class:`Packed`).  For ``max`` aggregation
    ``bw[s - s0]`` is left holding the strength of each set (the per-set maximum), which the
    exact max-min centroid reads.
    """
    n_pad = acc.shape[0]
    if agg == _PROBOR:
        for p in range(n_pad):
            acc[p] = 1.0
        tiny = _TINY if sets_le_one == 1 else -1.0
        top = win_lo.shape[1] - 1
        for k_l in range(l0, l1):
            wr = w[live_rule[k_l]]
            if wr <= tiny:  # every factor 1 - v is exactly 1
                continue
            s = live_set[k_l]
            lo = 0
            hi = n_pad - 1
            if imp_min:
                lo = win_lo[s, 0]
                hi = win_hi[s, 0]
            elif wr < 1.0:
                j = min(-math.frexp(wr)[1], top)  # wr < 2**-j
                lo = win_lo[s, j]
                hi = win_hi[s, j]
            # views from 0: the index is known non-negative and the loop vectorises
            a_win = acc[lo:hi + 1]
            r_win = sets[s, lo:hi + 1]
            if imp_min:
                for q in range(a_win.shape[0]):
                    a_win[q] = a_win[q] * (1.0 - min(wr, r_win[q]))
            else:
                for q in range(a_win.shape[0]):
                    a_win[q] = a_win[q] * (1.0 - wr * r_win[q])
        for p in range(n_pad):
            acc[p] = 1.0 - acc[p]
        return
    for p in range(n_pad):
        acc[p] = 0.0
    if agg == _SUM:
        for k_l in range(l0, l1):
            wr = w[live_rule[k_l]]
            if wr == 0.0:
                continue
            row = sets[live_set[k_l]]
            if imp_min:
                for p in range(n_pad):
                    acc[p] += min(wr, row[p])
            else:
                for p in range(n_pad):
                    acc[p] += wr * row[p]
        return
    for s in range(s1 - s0):
        bw[s] = 0.0
    for k_l in range(l0, l1):
        wr = w[live_rule[k_l]]
        s = live_set[k_l] - s0
        if wr > bw[s]:
            bw[s] = wr
    for s in range(s1 - s0):
        ws = bw[s]
        if ws == 0.0:
            continue
        row = sets[s0 + s]
        if imp_min:
            for p in range(n_pad):
                acc[p] = max(acc[p], min(ws, row[p]))
        else:
            for p in range(n_pad):
                acc[p] = max(acc[p], ws * row[p])


@jitable(refcounted=False)
def lane_sum(a, n):
    """``sum(a[:n])`` with eight interleaved partial sums (vectorises without fastmath)."""
    r0 = r1 = r2 = r3 = r4 = r5 = r6 = r7 = 0.0
    stop = n - n % 8
    for i in range(0, stop, 8):
        r0 += a[i]
        r1 += a[i + 1]
        r2 += a[i + 2]
        r3 += a[i + 3]
        r4 += a[i + 4]
        r5 += a[i + 5]
        r6 += a[i + 6]
        r7 += a[i + 7]
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for i in range(stop, n):
        res += a[i]
    return res


@jitable(refcounted=False)
def lane_moments(a, b, n):
    """``(sum(a[:n]), sum(a[:n] * b[:n]))`` in one pass, each with eight interleaved partial sums
    (the first exactly as :func:`lane_sum`)."""
    r0 = r1 = r2 = r3 = r4 = r5 = r6 = r7 = 0.0
    q0 = q1 = q2 = q3 = q4 = q5 = q6 = q7 = 0.0
    stop = n - n % 8
    for i in range(0, stop, 8):
        r0 += a[i]
        r1 += a[i + 1]
        r2 += a[i + 2]
        r3 += a[i + 3]
        r4 += a[i + 4]
        r5 += a[i + 5]
        r6 += a[i + 6]
        r7 += a[i + 7]
        q0 += a[i] * b[i]
        q1 += a[i + 1] * b[i + 1]
        q2 += a[i + 2] * b[i + 2]
        q3 += a[i + 3] * b[i + 3]
        q4 += a[i + 4] * b[i + 4]
        q5 += a[i + 5] * b[i + 5]
        q6 += a[i + 6] * b[i + 6]
        q7 += a[i + 7] * b[i + 7]
    den = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    num = ((q0 + q1) + (q2 + q3)) + ((q4 + q5) + (q6 + q7))
    for i in range(stop, n):
        den += a[i]
        num += a[i] * b[i]
    return den, num


@jitable(refcounted=False)
def defuzzify(method, integration, mu, y, mid, cum):
    """Crisp value of the aggregated set ``mu[:P]`` on the grid ``y`` (shape (P,)) [output units].

    ``method`` is a :data:`DEFUZZ_CODES` value, ``integration`` an :data:`INTEGRATION_CODES`
    value; ``cum`` is scratch of P points.  Returns ``mid`` if the set has zero area.

    * ``discrete`` (fis.c): centroid ``sum y mu / sum mu``; bisector: the first sample at which
      the running sum reaches half the total; mom: the mean index of the maxima mapped to the
      grid; som / lom: the maximum of smallest / largest *magnitude* ``|y|``.
    * ``midpoint`` (fuzzylite): the same sums on cell midpoints; bisector: the mean of the
      midpoints whose normalised running area is closest to 0.5; som / lom: the first / last
      maximum.
    * ``trapezoid`` (scikit-fuzzy): exact integrals of the piecewise-linear interpolant; the
      bisector solves for the point within its segment; som / lom as ``midpoint``.
    """
    n_p = y.shape[0]
    if method == _CENTROID and integration != _TRAPEZOID:  # the common case, in one pass
        total, moment = lane_moments(mu, y, n_p)
        if not total > 0.0:
            return mid
        return moment / total
    if integration == _TRAPEZOID:
        total = 0.0
        for i in range(n_p - 1):
            total += (y[i + 1] - y[i]) * (mu[i] + mu[i + 1]) / 2.0
    else:
        total = lane_sum(mu, n_p)
    if not total > 0.0:
        return mid
    if method == _CENTROID:
        moment = 0.0
        for i in range(n_p - 1):
            x1, x2, v1, v2 = y[i], y[i + 1], mu[i], mu[i + 1]
            moment += (x2 - x1) / 6.0 * (x1 * (2.0 * v1 + v2) + x2 * (v1 + 2.0 * v2))
        return moment / total
    if method == _BISECTOR:
        if integration == _TRAPEZOID:
            run = 0.0
            for i in range(n_p - 1):
                run += (y[i + 1] - y[i]) * (mu[i] + mu[i + 1]) / 2.0
                cum[i] = run
            half = run / 2.0
            k = 0
            while k < n_p - 2 and not cum[k] >= half:
                k += 1
            before = cum[k - 1] if k > 0 else 0.0
            need = half - before
            a, b, h = mu[k], mu[k + 1], y[k + 1] - y[k]
            slope = (b - a) / h
            if abs(slope) > 1e-300:  # a t + slope t**2 / 2 = need, t in [0, h]
                t = (math.sqrt(max(a * a + 2.0 * slope * need, 0.0)) - a) / slope
            else:
                t = need / a if a > 0.0 else 0.0
            return y[k] + min(max(t, 0.0), h)
        run = 0.0
        for i in range(n_p):
            run += mu[i]
            cum[i] = run
        if integration == _DISCRETE:
            half = run / 2.0
            for i in range(n_p):
                if cum[i] >= half:
                    return y[i]
            return y[n_p - 1]
        best = np.inf
        for i in range(n_p):
            best = min(best, abs(cum[i] / run - 0.5))
        num = 0.0
        cnt = 0
        for i in range(n_p):
            if abs(cum[i] / run - 0.5) == best:
                num += y[i]
                cnt += 1
        return num / max(cnt, 1)
    top = mu[0]
    for i in range(1, n_p):
        top = max(top, mu[i])
    if method == _MOM:
        num = 0.0
        cnt = 0
        for i in range(n_p):
            if mu[i] == top:
                num += i if integration == _DISCRETE else y[i]
                cnt += 1
        if integration == _DISCRETE:  # fis.c: the mean index of the maxima, on the grid
            return y[0] + (y[n_p - 1] - y[0]) / (n_p - 1) * num / cnt
        return num / cnt
    if integration == _DISCRETE:  # MATLAB: smallest / largest magnitude among the maxima
        pick = -1
        for i in range(n_p):
            if mu[i] == top and (pick < 0 or (abs(y[i]) < abs(y[pick]) if method == _SOM
                                              else abs(y[i]) > abs(y[pick]))):
                pick = i
        return y[pick]
    if method == _SOM:
        for i in range(n_p):
            if mu[i] == top:
                return y[i]
    for i in range(n_p - 1, -1, -1):
        if mu[i] == top:
            return y[i]
    return mid


@jitable(refcounted=False)
def exact_pl_centroid(sets, y, bw, mid, pts):
    """scikit-fuzzy's max-min centroid of one output: exact for the piecewise-linear sets.

    ``sets`` (shape (S, >= P)) are the output's sampled sets, ``bw[s]`` their clip levels, ``y``
    the grid (P,), ``pts`` scratch of S + 2 points.  Within each grid segment the breakpoints
    are the segment ends plus every point where a set crosses its clip level (as
    scikit-fuzzy's ``interp_universe``); the aggregate ``max_s min(bw[s], L_s(y))`` is
    integrated as piecewise linear through them (crossings of two different sets are not
    added, as in scikit-fuzzy).  Returns ``mid`` for zero area.
    """
    n_sets = sets.shape[0]
    area = 0.0
    moment = 0.0
    for i in range(y.shape[0] - 1):
        x0, x1 = y[i], y[i + 1]
        h = x1 - x0
        n = 0
        for s in range(n_sets):
            ws = bw[s]
            a, b = sets[s, i], sets[s, i + 1]
            if ws > 0.0 and (a - ws) * (b - ws) < 0.0:
                t = x0 + h * (ws - a) / (b - a)
                j = n  # insertion into the sorted crossings
                while j > 0 and pts[j - 1] > t:
                    pts[j] = pts[j - 1]
                    j -= 1
                pts[j] = t
                n += 1
        p_prev = x0
        v_prev = 0.0
        for s in range(n_sets):
            if bw[s] > 0.0:
                v_prev = max(v_prev, min(bw[s], sets[s, i]))
        for q in range(n + 1):
            p_now = pts[q] if q < n else x1
            frac = (p_now - x0) / h
            v_now = 0.0
            for s in range(n_sets):
                if bw[s] > 0.0:
                    a, b = sets[s, i], sets[s, i + 1]
                    v_now = max(v_now, min(bw[s], a + (b - a) * frac))
            dx = p_now - p_prev
            area += dx * (v_prev + v_now) / 2.0
            moment += dx / 6.0 * (p_prev * (2.0 * v_prev + v_now) + p_now * (v_prev + 2.0 * v_now))
            p_prev = p_now
            v_prev = v_now
    if area > 0.0:
        return moment / area
    return mid


@jitable(refcounted=False)
def _finite_row(x, n_in):
    for j in range(n_in):
        if math.isnan(x[j]):
            return False
    return True


@jitable(refcounted=False)
def _nan_row(out, n_out):
    for k in range(n_out):
        out[k] = np.nan


@jitable(refcounted=False)
def mamdani_rows(pk, x, out, ws):
    """``out[i, :n_outputs]``: the Mamdani system ``pk`` at the inputs ``x[i]``, for every row ``i``
    (NaN for a row with a NaN input)."""
    # fields bound once per call, helpers given arrays: the record is not passed down per sample
    mu, w, acc, bw, cum, pts = ws.mu, ws.w, ws.acc, ws.bw, ws.cum, ws.pts
    mf_kind, mf_par, mf_count = pk.mf_kind, pk.mf_par, pk.mf_count
    ant, conn, weight, plain = pk.ant, pk.conn, pk.weight, pk.plain
    and_prod, or_probor = pk.and_method == _AND_PROD, pk.or_method == _OR_PROBOR
    imp_min, agg, le_one = pk.imp_method == _MIN, pk.agg_method, pk.sets_le_one
    sets, win_lo, win_hi, live_rule, live_set = pk.sets, pk.win_lo, pk.win_hi, pk.live_rule, pk.live_set
    out_sets, out_live, y, mid = pk.out_sets, pk.out_live, pk.y, pk.mid
    method, integration, exact_pl = pk.defuzz_method, pk.integration, pk.exact_pl
    n_in, n_out, n_p = pk.n_inputs, pk.n_outputs, y.shape[1]
    for i in range(x.shape[0]):
        if not _finite_row(x[i], n_in):
            _nan_row(out[i], n_out)
            continue
        input_degrees(mf_kind, mf_par, mf_count, x[i], mu)
        total = rule_strengths(ant, conn, weight, plain, and_prod, or_probor, mu, w)
        for k in range(n_out):
            if not total > 0.0:  # no rule fired
                out[i, k] = mid[k]
                continue
            s0, s1 = out_sets[k], out_sets[k + 1]
            aggregate(imp_min, agg, le_one, sets, win_lo, win_hi, live_rule, live_set, s0, s1, out_live[k],
                      out_live[k + 1], w, acc, bw)
            if exact_pl == 1:
                out[i, k] = exact_pl_centroid(sets[s0:s1], y[k], bw, mid[k], pts)
            else:
                out[i, k] = defuzzify(method, integration, acc[:n_p], y[k], mid[k], cum)


@jitable(refcounted=False)
def sugeno_rows(pk, x, out, ws):
    """As :func:`mamdani_rows` for a Sugeno system: ``wtaver`` ``sum(w z) / sum(w)`` or ``wtsum``
    ``sum(w z)``, where the denominator sums the strengths of *all* rules (as fis.c)."""
    mu, w = ws.mu, ws.w
    and_prod, or_probor = pk.and_method == _AND_PROD, pk.or_method == _OR_PROBOR
    n_in, n_out = pk.n_inputs, pk.n_outputs
    coef, live_rule, live_set, out_live, mid = pk.coef, pk.live_rule, pk.live_set, pk.out_live, pk.mid
    for i in range(x.shape[0]):
        if not _finite_row(x[i], n_in):
            _nan_row(out[i], n_out)
            continue
        input_degrees(pk.mf_kind, pk.mf_par, pk.mf_count, x[i], mu)
        total = rule_strengths(pk.ant, pk.conn, pk.weight, pk.plain, and_prod, or_probor, mu, w)
        for k in range(n_out):
            if not total > 0.0:
                out[i, k] = mid[k]
                continue
            num = 0.0
            k_l = out_live[k]
            while k_l < out_live[k + 1]:  # live entries are grouped by set
                s = live_set[k_l]
                strength = 0.0
                while k_l < out_live[k + 1] and live_set[k_l] == s:
                    strength += w[live_rule[k_l]]
                    k_l += 1
                level = 0.0
                for j in range(n_in):
                    level += x[i, j] * coef[s, j]
                num += strength * (level + coef[s, n_in])
            out[i, k] = num if pk.defuzz_method == _WTSUM else num / total


@jitable(refcounted=False)
def lookup_rows(pk, x, out):
    """As :func:`mamdani_rows` for a lookup table: (bi)linear interpolation, inputs clamped to
    the table's edges."""
    lut, lo, hi, n_out = pk.lut, pk.lut_lo, pk.lut_hi, pk.n_outputs
    n0, n1 = lut.shape[0], lut.shape[1]
    for i in range(x.shape[0]):
        if not _finite_row(x[i], pk.n_inputs):
            _nan_row(out[i], n_out)
            continue
        u0 = (x[i, 0] - lo[0]) / (hi[0] - lo[0]) * (n0 - 1)
        u0 = min(max(u0, 0.0), n0 - 1.0)
        i0 = min(int(u0), n0 - 2)
        f0 = u0 - i0
        if pk.n_inputs == 1:
            for k in range(n_out):
                a = lut[i0, 0, k]
                out[i, k] = a + f0 * (lut[i0 + 1, 0, k] - a)
            continue
        # (bottom - top) as the closed loop has always interpolated: bit for bit its former numbers
        u1 = (x[i, 1] - lo[1]) / (hi[1] - lo[1]) * (n1 - 1)
        u1 = min(max(u1, 0.0), n1 - 1.0)
        i1 = min(int(u1), n1 - 2)
        f1 = u1 - i1
        for k in range(n_out):
            c00, c01 = lut[i0, i1, k], lut[i0, i1 + 1, k]
            c10, c11 = lut[i0 + 1, i1, k], lut[i0 + 1, i1 + 1, k]
            top = c00 + f1 * (c01 - c00)
            bottom = c10 + f1 * (c11 - c10)
            out[i, k] = top + f0 * (bottom - top)


@jitable(refcounted=False)
def evaluate_rows(pk, x, out, ws):
    """``out[i, :n_outputs]`` of the packed system at ``x[i, :n_inputs]`` for every row ``i``.

    Dispatches on ``pk.kind`` (MAMDANI, SUGENO, LOOKUP; NONE writes NaN), allocates nothing,
    and writes NaN for every output of a row with a NaN input.  ``ws`` is a :func:`workspace`
    for ``pk`` (unused by a lookup table).
    """
    if pk.kind == MAMDANI:
        mamdani_rows(pk, x, out, ws)
    elif pk.kind == LOOKUP:
        lookup_rows(pk, x, out)
    elif pk.kind == SUGENO:
        sugeno_rows(pk, x, out, ws)
    else:
        for i in range(x.shape[0]):
            _nan_row(out[i], pk.n_outputs)


@jitable(refcounted=False)
def evaluate_sample(pk, x, out, ws):
    """Outputs ``out[:pk.n_outputs]`` of the packed system at the inputs ``x[:pk.n_inputs]``.

    The entry for a compiled caller, once per run and step: :func:`evaluate_rows` on one row.
    ``x`` and ``out`` are C-contiguous float64 1-D arrays (such as ``ws.x``, ``ws.out``, or a row
    of a C-contiguous 2-D array).
    """
    evaluate_rows(pk, x.reshape((1, x.shape[0])), out.reshape((1, out.shape[0])), ws)


@jitable(refcounted=False)
def evaluate_pair(pk, x0, x1, ws):
    """First output of a two-input system at ``(x0, x1)``: :func:`evaluate_sample` through the
    workspace's ``x`` and ``out`` (the supervisor's form: normalised error and rate in, one
    command out)."""
    ws.x[0] = x0
    ws.x[1] = x1
    evaluate_sample(pk, ws.x, ws.out, ws)
    return ws.out[0]


# ---------------------------------------------------------------------------- batches

def _make_batches(stamp):
    def evaluate_batch(pk, x, out):
        """:func:`evaluate_rows` over every row of ``x`` (shape (n, n_inputs)) into ``out`` (shape
        (n, n_outputs)).  Serial: threads measured no faster on the shared
        2-core machine, and waking them costs ~1 ms, more than a small batch."""
        evaluate_rows(pk, x, out, workspace(pk))
        return stamp

    def strengths_batch(pk, x, w):
        """Weighted rule strengths ``w[i, r]`` of every row of ``x`` (Mamdani or Sugeno ``pk``)."""
        ws = workspace(pk)
        and_prod, or_probor = pk.and_method == _AND_PROD, pk.or_method == _OR_PROBOR
        for i in range(x.shape[0]):
            input_degrees(pk.mf_kind, pk.mf_par, pk.mf_count, x[i], ws.mu)
            rule_strengths(pk.ant, pk.conn, pk.weight, pk.plain, and_prod, or_probor, ws.mu, w[i])
        return stamp

    return compiled(evaluate_batch), compiled(strengths_batch)


evaluate_batch, strengths_batch = _make_batches(source_stamp(Path(__file__).resolve().parent))

#: measured from an empty cache on a shared 2-core machine (load 4.3): 11 s of CPU, 23 s of wall time
COMPILE_NOTICE = ("refloat: compiling the fuzzy inference (first use only: about 10 s of CPU, longer on a busy "
                  "machine; then cached on disk)")


def run_batch(batch, pk, x, out):
    """Call ``batch`` (:func:`evaluate_batch` or :func:`strengths_batch`), announcing a compile."""
    if batch.signatures:  # compiled or loaded in this process already
        batch(pk, x, out)
        return
    with announce_compile((batch,), COMPILE_NOTICE):
        batch(pk, x, out)
