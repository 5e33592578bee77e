"""Mamdani inference of the supervisor inside the compiled loop (until fuzzy/ provides its own).

Flat arrays of a :class:`~refloat.fuzzy.FuzzySystem` (or its :class:`~refloat.fuzzy.LookupTable`)
packed once in Python by :func:`pack_supervisor`, and the jitable inference on them for one sample,
with the engine's own aggregation order (see ``refloat.fuzzy.system``).
"""

from __future__ import annotations

import math

import numpy as np

from refloat._jit import jitable
from refloat.fuzzy import FuzzySystem, LookupTable

__all__ = ["pack_supervisor", "supervisor_workspace", "supervisor_eval"]

_AND = {"min": 0, "prod": 1}
_OR = {"max": 0, "probor": 1}
_IMP = {"min": 0, "prod": 1}
_AGG = {"max": 0, "sum": 1, "probor": 2}
_MF_KINDS = {"gaussmf": 0, "trimf": 1, "trapmf": 2}


def _input_mf_arrays(system):
    n_in = system.n_inputs
    m_max = max(len(v.mfs) for v in system.inputs)
    kinds = np.zeros((n_in, max(m_max, 1)), dtype=np.int64)
    pars = np.zeros((n_in, max(m_max, 1), 4))
    counts = np.zeros(n_in, dtype=np.int64)
    for j, var in enumerate(system.inputs):
        counts[j] = len(var.mfs)
        for m, mf in enumerate(var.mfs):
            if mf.kind not in _MF_KINDS:
                raise NotImplementedError(f"compiled supervisor: input membership function '{mf.kind}' "
                                          f"(supported: {', '.join(_MF_KINDS)})")
            kinds[j, m] = _MF_KINDS[mf.kind]
            pars[j, m, :len(mf.params)] = mf.params
    return kinds, pars, counts


def _windows(sets, levels=56, align=8):
    """Per set and level j, an index range outside which the set is <= 2**(j - 54).

    A rule of strength w < 2**-j implies (prod) values w mu <= 2**-54 outside it, and
    1 - v rounds to 1 exactly for v <= 2**-54, so the probor product may skip those
    points without changing a bit. The ranges are widened to whole blocks of ``align``
    points (``sets`` is padded with zeros to a multiple of it): the extra factors are 1
    too, and the loops have no scalar remainder. Empty ranges have lo > hi.
    """
    n_sets, n_pad = sets.shape
    lo = np.zeros((n_sets, levels), dtype=np.int64)
    hi = np.full((n_sets, levels), n_pad - 1, dtype=np.int64)
    for s_i in range(n_sets):
        for j in range(levels):
            above = np.flatnonzero(sets[s_i] > 2.0 ** (j - 54))
            if above.size:
                lo[s_i, j] = above[0] // align * align
                hi[s_i, j] = min(above[-1] // align * align + align - 1, n_pad - 1)
            else:
                lo[s_i, j], hi[s_i, j] = 1, 0
    return lo, hi


def pack_supervisor(system):
    """Flat arrays of a supervisor's fuzzy system (or lookup table) for the kernel.

    Parameters
    ----------
    system : refloat.fuzzy.FuzzySystem or refloat.fuzzy.LookupTable or None
        The supervisor's system (None: no supervisor).

    Returns
    -------
    tuple
        ``mode`` (0 none, 1 exact Mamdani, 2 lookup table) and the arrays, for :func:`supervisor_eval`.

    Raises
    ------
    NotImplementedError
        If the system uses something the kernel does not implement.
    """
    empty_i = np.zeros(1, dtype=np.int64)
    fz = dict(mode=0, codes=np.zeros(6, dtype=np.int64), in_kind=np.zeros((1, 1), dtype=np.int64),
              in_par=np.zeros((1, 1, 4)), in_count=empty_i, ant=np.zeros((1, 1), dtype=np.int64),
              conn=empty_i, rule_w=np.zeros(1), live=empty_i, live_rows=empty_i,
              sets=np.zeros((1, 1)), win_lo=np.zeros((1, 1), dtype=np.int64),
              win_hi=np.zeros((1, 1), dtype=np.int64),
              y=np.zeros(1), mid=0.0,
              lut_lo=np.zeros(2), lut_hi=np.ones(2), lut=np.zeros((2, 2)))
    if system is None:
        return _pack_tuple(fz)
    if isinstance(system, LookupTable):
        if system.n_inputs != 2 or system.table.ndim != 3 or system.table.shape[-1] < 1:
            raise NotImplementedError("compiled supervisor: the supervisor's lookup table must have 2 inputs")
        fz.update(mode=2, lut_lo=np.asarray(system.lo, dtype=float).copy(),
                  lut_hi=np.asarray(system.hi, dtype=float).copy(),
                  lut=np.ascontiguousarray(system.table[:, :, 0], dtype=float))
        return _pack_tuple(fz)
    if not isinstance(system, FuzzySystem):
        raise NotImplementedError(f"compiled supervisor: unsupported supervisor system {type(system).__name__}")
    why = []
    if system.kind != "mamdani":
        why.append(f"type '{system.kind}'")
    if system.n_inputs != 2 or system.n_outputs != 1:
        why.append(f"{system.n_inputs} inputs / {system.n_outputs} outputs (need 2 / 1)")
    if system.defuzz_method != "centroid":
        why.append(f"defuzzification '{system.defuzz_method}'")
    if system.integration not in ("discrete", "midpoint"):
        why.append(f"integration '{system.integration}'")
    if why:
        raise NotImplementedError("compiled supervisor: supervisor " + ", ".join(why) + " is not implemented")
    kinds, pars, counts = _input_mf_arrays(system)
    # the engine's own compiled output arrays: grid, sampled (or complemented) sets, and
    # the rules driving the output grouped by consequent set (the engine's order for one
    # sample), each with its set row
    spec = system._compiled["outputs"][0]
    rules = system.rules
    n_p = spec["y"].size
    sets = np.zeros((len(spec["groups"]), -(-n_p // 8) * 8))  # padded with zeros to whole blocks of 8
    sets[:, :n_p] = np.asarray(spec["sets"], dtype=float).reshape(-1, n_p)
    win_lo, win_hi = _windows(sets)
    fz.update(
        mode=1,
        codes=np.array([_AND[system.and_method], _OR[system.or_method], _IMP[system.imp_method],
                        _AGG[system.agg_method], int(np.all(np.asarray(spec["sets"]) <= 1.0)),
                        int(system.n_inputs == 2 and all(r.connective == 1 and min(r.antecedent) > 0
                                                         for r in rules))], dtype=np.int64),
        in_kind=kinds, in_par=pars, in_count=counts,
        ant=np.array([r.antecedent for r in rules], dtype=np.int64).reshape(len(rules), system.n_inputs)
        if rules else np.zeros((0, system.n_inputs), dtype=np.int64),
        conn=np.array([r.connective for r in rules], dtype=np.int64),
        rule_w=np.array([r.weight for r in rules], dtype=float),
        live=np.ascontiguousarray(spec["perm"], dtype=np.int64),
        live_rows=np.repeat(np.arange(len(spec["groups"]), dtype=np.int64), [len(r) for _, r in spec["groups"]]),
        sets=sets, win_lo=win_lo, win_hi=win_hi,
        y=np.ascontiguousarray(spec["y"], dtype=float), mid=float(spec["mid"]),
    )
    return _pack_tuple(fz)


@jitable
def _clip(v, lo, hi):  # np.clip semantics (NaN passes through)
    if v < lo:
        return lo
    if v > hi:
        return hi
    return v


@jitable
def _nanmax(a, b):  # np.maximum (NaN propagates)
    if a != a or b != b:
        return math.nan
    return a if a >= b else b


@jitable
def _nanmin(a, b):  # np.minimum
    if a != a or b != b:
        return math.nan
    return a if a <= b else b


@jitable
def _mf_value(kind, par, v, all_gauss):
    if kind == 0:  # gaussmf [sigma c]
        t = (v - par[1]) / par[0]
        if all_gauss:  # the engine's vectorised path
            return math.exp(-0.5 * t * t)
        return math.exp(-t * t / 2.0)
    if kind == 1:  # trimf [a b c]
        a, b, c = par[0], par[1], par[2]
        if a == b and b == c:
            return 1.0 if v == a else 0.0
        if a == b:
            return (c - v) / (c - b) * (1.0 if (b <= v and v <= c) else 0.0)
        if b == c:
            return (v - a) / (b - a) * (1.0 if (a <= v and v <= b) else 0.0)
        return _nanmax(_nanmin((v - a) / (b - a), (c - v) / (c - b)), 0.0)
    # trapmf [a b c d]
    a, b, c, d = par[0], par[1], par[2], par[3]
    if b <= v:
        rise = 1.0
    elif v < a:
        rise = 0.0
    else:
        rise = (v - a) / (b - a) if a != b else 0.0
    if v <= c:
        fall = 1.0
    elif d < v:
        fall = 0.0
    else:
        fall = (d - v) / (d - c) if c != d else 0.0
    return _nanmin(rise, fall)


@jitable
def _pairwise_sum(a, b, product, n):
    """sum(a[:n]) (or of a * b) in numpy's pairwise order for up to 128 terms (8 partial
    sums), so that the centroid's area is bit-identical to ``mu.sum(axis=1)``; longer
    grids are summed in order."""
    if n < 8 or n > 128:
        res = 0.0
        for i in range(n):
            res += a[i] * b[i] if product else a[i]
        return res
    r0 = a[0] * b[0] if product else a[0]
    r1 = a[1] * b[1] if product else a[1]
    r2 = a[2] * b[2] if product else a[2]
    r3 = a[3] * b[3] if product else a[3]
    r4 = a[4] * b[4] if product else a[4]
    r5 = a[5] * b[5] if product else a[5]
    r6 = a[6] * b[6] if product else a[6]
    r7 = a[7] * b[7] if product else a[7]
    i = 8
    stop = n - n % 8
    while i < stop:
        if product:
            r0 += a[i] * b[i]
            r1 += a[i + 1] * b[i + 1]
            r2 += a[i + 2] * b[i + 2]
            r3 += a[i + 3] * b[i + 3]
            r4 += a[i + 4] * b[i + 4]
            r5 += a[i + 5] * b[i + 5]
            r6 += a[i + 6] * b[i + 6]
            r7 += a[i + 7] * b[i + 7]
        else:
            r0 += a[i]
            r1 += a[i + 1]
            r2 += a[i + 2]
            r3 += a[i + 3]
            r4 += a[i + 4]
            r5 += a[i + 5]
            r6 += a[i + 6]
            r7 += a[i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[i] * b[i] if product else a[i]
        i += 1
    return res



@jitable
def _fuzzy_exact(x0, x1, codes, in_kind, in_par, in_count, ant, conn, rule_w, live, live_rows, sets, y,
                 mid, mu, w, acc, bw, win_lo, win_hi):
    n_in = in_count.shape[0]
    for j in range(n_in):
        v = x0 if j == 0 else x1
        all_gauss = True
        for m in range(in_count[j]):
            if in_kind[j, m] != 0:
                all_gauss = False
        for m in range(in_count[j]):
            mu[j, m] = _mf_value(in_kind[j, m], in_par[j, m], v, all_gauss)
    and_c, or_c, imp_c, agg_c = codes[0], codes[1], codes[2], codes[3]
    n_rules = ant.shape[0]
    total_w = 0.0
    if codes[5] == 1:  # two inputs, AND rules without NOT or don't care: the same arithmetic, no branches
        for r in range(n_rules):
            g0 = mu[0, ant[r, 0] - 1]
            g1 = mu[1, ant[r, 1] - 1]
            s = (_nanmin(g0, g1) if and_c == 0 else g0 * g1) * rule_w[r]
            w[r] = s
            total_w += s
        n_rules = 0
    for r in range(n_rules):
        is_and = conn[r] == 1
        op = and_c if is_and else or_c
        s = 0.0
        for j in range(n_in):
            a = ant[r, j]
            if a > 0:
                g = mu[j, a - 1]
            elif a < 0:
                g = 1.0 - mu[j, -a - 1]
            else:
                g = 1.0 if is_and else 0.0
            if j == 0:
                s = g
            elif is_and:
                s = _nanmin(s, g) if op == 0 else s * g
            else:
                s = _nanmax(s, g) if op == 0 else s + g - s * g
        s = s * rule_w[r]
        w[r] = s
        total_w += s
    if not total_w > 0.0:
        return mid
    n_p = y.shape[0]
    # below this strength a rule's implied set v stays <= 2**-54, so 1 - v == 1.0 (sets <= 1)
    tiny = 2.0**-54 if codes[4] == 1 else -1.0
    for p in range(n_p):
        acc[p] = 0.0
    if agg_c == 0:
        # max_r imp(w_r, mu_s) = imp(max_r w_r, mu_s) over the rules of one set s (min, and
        # rounded prod, are monotone in w): exact, and 1/(rules per set) of the work
        for si in range(bw.shape[0]):
            bw[si] = 0.0
        for k in range(live.shape[0]):
            bw[live_rows[k]] = _nanmax(bw[live_rows[k]], w[live[k]])
        for si in range(bw.shape[0]):
            ws = bw[si]
            if ws == 0.0:
                continue
            row = sets[si]
            if imp_c == 0:
                for p in range(n_p):
                    acc[p] = max(acc[p], min(ws, row[p]))
            else:
                for p in range(n_p):
                    acc[p] = max(acc[p], ws * row[p])
    elif agg_c == 1:  # sum
        for k in range(live.shape[0]):
            wr = w[live[k]]
            if wr == 0.0:  # imp(0, mu) = 0 adds nothing: exact skip
                continue
            row = sets[live_rows[k]]
            if imp_c == 0:
                for p in range(n_p):
                    acc[p] += min(wr, row[p])
            else:
                for p in range(n_p):
                    acc[p] += wr * row[p]
    else:  # probor: 1 - prod_r (1 - imp(w_r, mu)), as the engine computes one sample
        for p in range(acc.shape[0]):
            acc[p] = 1.0
        for k in range(live.shape[0]):
            wr = w[live[k]]
            if wr <= tiny:  # every factor 1 - v rounds to 1 (v <= 2**-54): exact skip
                continue
            row = sets[live_rows[k]]
            # outside win[j] = [lo, hi] the set is <= 2**(j - 54), so with w < 2**-j every
            # factor 1 - v there is exactly 1 (min: j = 0); skipping those points is exact
            lo = 0
            hi = acc.shape[0] - 1
            if imp_c == 0 or wr < 1.0:
                j = 0 if imp_c == 0 else min(-math.frexp(wr)[1], win_lo.shape[1] - 1)  # wr < 2**-j
                lo = win_lo[live_rows[k], j]
                hi = win_hi[live_rows[k], j]
            # views indexed from 0: numba then knows the index is not negative and the loop vectorises
            a_win = acc[lo:hi + 1]
            r_win = row[lo:hi + 1]
            if imp_c == 0:
                for q in range(a_win.shape[0]):
                    a_win[q] = a_win[q] * (1.0 - min(wr, r_win[q]))
            else:
                for q in range(a_win.shape[0]):
                    a_win[q] = a_win[q] * (1.0 - wr * r_win[q])
        for p in range(n_p):
            acc[p] = 1.0 - acc[p]
    den = _pairwise_sum(acc, acc, False, n_p)
    num = _pairwise_sum(acc, y, True, n_p)
    if not den > 0.0:
        return mid
    return num / den


@jitable
def _fuzzy_lut(x0, x1, lo, hi, table):
    n0 = table.shape[0]
    n1 = table.shape[1]
    u0 = _clip((x0 - lo[0]) / (hi[0] - lo[0]) * (n0 - 1), 0.0, n0 - 1.0)
    u1 = _clip((x1 - lo[1]) / (hi[1] - lo[1]) * (n1 - 1), 0.0, n1 - 1.0)
    i0 = min(int(u0), n0 - 2)
    i1 = min(int(u1), n1 - 2)
    f0 = u0 - i0
    f1 = u1 - i1
    c00 = table[i0, i1]
    c01 = table[i0, i1 + 1]
    c10 = table[i0 + 1, i1]
    c11 = table[i0 + 1, i1 + 1]
    top = c00 + f1 * (c01 - c00)
    bottom = c10 + f1 * (c11 - c10)
    return top + f0 * (bottom - top)


def _pack_tuple(fz):
    return (np.int64(fz["mode"]), fz["codes"], fz["in_kind"], fz["in_par"], fz["in_count"], fz["ant"], fz["conn"],
            fz["rule_w"], fz["live"], fz["live_rows"], fz["sets"], fz["win_lo"], fz["win_hi"], fz["y"],
            float(fz["mid"]), fz["lut_lo"], fz["lut_hi"], fz["lut"])


@jitable
def supervisor_workspace(cd):
    """Scratch arrays for :func:`supervisor_eval`, one set per run."""
    in_kind = cd[2]
    ant = cd[5]
    sets = cd[10]
    mu = np.empty((in_kind.shape[0], in_kind.shape[1]))
    w = np.empty(max(ant.shape[0], 1))
    acc = np.empty(sets.shape[1])
    bw = np.empty(max(sets.shape[0], 1))
    return mu, w, acc, bw


@jitable
def supervisor_eval(cd, x0, x1, cw):
    """The supervisor's output for inputs (x0, x1) [-]; NaN without a system."""
    mode = cd[0]
    if mode == 1:
        return _fuzzy_exact(x0, x1, cd[1], cd[2], cd[3], cd[4], cd[5], cd[6], cd[7], cd[8], cd[9], cd[10], cd[13],
                            cd[14], cw[0], cw[1], cw[2], cw[3], cd[11], cd[12])
    if mode == 2:
        return _fuzzy_lut(x0, x1, cd[15], cd[16], cd[17])
    return math.nan
