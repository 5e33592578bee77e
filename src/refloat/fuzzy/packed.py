"""The packed form of a fuzzy system for the compiled inference of :mod:`.compiled`.

A :class:`Packed` namedtuple holds a system (Mamdani, Sugeno) or a lookup table as flat,
C-contiguous, writeable float64 / int64 arrays of a fixed number of dimensions and int scalars,
so its numba type never depends on the system and one compiled caller serves them all
(:meth:`FuzzySystem.pack <refloat.fuzzy.FuzzySystem.pack>`,
:meth:`LookupTable.pack <refloat.fuzzy.LookupTable.pack>`, :func:`pack`).  A :class:`Workspace`
holds the scratch arrays of one thread (:func:`workspace`, jitable: a compiled caller allocates
one per run).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from refloat._jit import jitable

from .mf import MF_CODES

__all__ = [
    "NONE", "MAMDANI", "SUGENO", "LOOKUP",
    "AND_CODES", "OR_CODES", "IMP_CODES", "AGG_CODES", "DEFUZZ_CODES", "INTEGRATION_CODES",
    "BLOCK", "WINDOW_LEVELS", "Packed", "Workspace", "pack", "empty_pack", "mamdani_pack", "sugeno_pack",
    "lookup_pack", "windows", "workspace",
]

# kinds of packed system
NONE, MAMDANI, SUGENO, LOOKUP = 0, 1, 2, 3

AND_CODES = {"min": 0, "prod": 1}
OR_CODES = {"max": 0, "probor": 1}
IMP_CODES = {"min": 0, "prod": 1}
AGG_CODES = {"max": 0, "sum": 1, "probor": 2}
DEFUZZ_CODES = {"centroid": 0, "bisector": 1, "mom": 2, "som": 3, "lom": 4, "wtaver": 5, "wtsum": 6}
INTEGRATION_CODES = {"discrete": 0, "midpoint": 1, "trapezoid": 2}

BLOCK = 8
"""Grid points per vector block: sets are padded with zeros to a multiple of it."""
WINDOW_LEVELS = 56
"""Window levels j = 0 .. 55 (a strength below 2**-55 is handled by level 55)."""

Packed = namedtuple("Packed", [
    "kind",            # NONE, MAMDANI, SUGENO or LOOKUP
    "n_inputs",        # number of inputs
    "n_outputs",       # number of outputs
    "and_method",      # AND_CODES
    "or_method",       # OR_CODES
    "imp_method",      # IMP_CODES
    "agg_method",      # AGG_CODES
    "defuzz_method",   # DEFUZZ_CODES
    "integration",     # INTEGRATION_CODES
    "exact_pl",        # 1: scikit-fuzzy's exact max-min centroid (trapezoid, min, max, centroid)
    "sets_le_one",     # 1: every sampled set is <= 1 (so w <= 2**-54 gives factors of exactly 1)
    "max_sets",        # largest number of consequent sets of one output
    "mf_kind",         # (n_inputs, M) int64: MF_CODES of input MF m of input j
    "mf_par",          # (n_inputs, M, 4) float64: its parameters in MATLAB's order
    "mf_count",        # (n_inputs,) int64: number of MFs of each input
    "ant",             # (R, n_inputs) int64: MATLAB antecedent indices (0 don't care, < 0 NOT)
    "conn",            # (R,) int64: 1 AND, 2 OR
    "plain",           # 1: every rule is AND on positive antecedent indices (no NOT, don't care)
    "weight",          # (R,) float64: rule weights
    "y",               # (n_outputs, P) float64: output grid (P = n_points)
    "mid",             # (n_outputs,) float64: range midpoint (the no-fire value)
    "sets",            # (S, P_pad) float64: consequent sets (or complements) on the grid, zero-padded
    "win_lo",          # (S, WINDOW_LEVELS) int64: first point of window j of set s
    "win_hi",          # (S, WINDOW_LEVELS) int64: last point (lo > hi: empty window)
    "out_sets",        # (n_outputs + 1,) int64: sets of output k are rows out_sets[k]:out_sets[k + 1]
    "live_rule",       # (L,) int64: rules driving each output, grouped by set, file order in a set
    "live_set",        # (L,) int64: row of sets (Sugeno: of coef) of each
    "out_live",        # (n_outputs + 1,) int64: live entries of output k
    "coef",            # (S, n_inputs + 1) float64: Sugeno output levels sum_j c_j x_j + c_n
    "lut",             # (n_1, n_2, n_outputs) float64: lookup table samples (n_2 = 1 for one input)
    "lut_lo",          # (2,) float64: lower end of each table axis
    "lut_hi",          # (2,) float64: upper end
])
Packed.__doc__ = """A fuzzy system (or lookup table) as flat arrays for :func:`evaluate_sample`."""

Workspace = namedtuple("Workspace", ["x", "out", "mu", "w", "acc", "bw", "cum", "pts"])
Workspace.__doc__ = """Scratch arrays of one thread: ``x`` (inputs), ``out`` (outputs), ``mu`` (input
degrees), ``w`` (rule strengths), ``acc`` (aggregated set), ``bw`` (per-set strengths), ``cum``
(running sums), ``pts`` (breakpoints of one grid segment)."""


def _i(a):
    return np.array(a, dtype=np.int64, copy=True, order="C").reshape(-1)


def _f(a):
    return np.array(a, dtype=np.float64, copy=True, order="C")


def _base(kind, n_inputs, n_outputs):
    """Every field with a neutral value of its fixed type."""
    return dict(
        kind=int(kind), n_inputs=int(n_inputs), n_outputs=int(n_outputs), and_method=0, or_method=0, plain=0,
        imp_method=0, agg_method=0, defuzz_method=0, integration=0, exact_pl=0, sets_le_one=1, max_sets=0,
        mf_kind=np.zeros((1, 1), np.int64), mf_par=np.zeros((1, 1, 4)), mf_count=np.zeros(1, np.int64),
        ant=np.zeros((0, 1), np.int64), conn=np.zeros(0, np.int64), weight=np.zeros(0),
        y=np.zeros((1, 1)), mid=np.full(max(n_outputs, 1), np.nan), sets=np.zeros((0, BLOCK)),
        win_lo=np.zeros((0, WINDOW_LEVELS), np.int64), win_hi=np.zeros((0, WINDOW_LEVELS), np.int64),
        out_sets=np.zeros(max(n_outputs, 1) + 1, np.int64), live_rule=np.zeros(0, np.int64),
        live_set=np.zeros(0, np.int64), out_live=np.zeros(max(n_outputs, 1) + 1, np.int64),
        coef=np.zeros((0, max(n_inputs, 1) + 1)), lut=np.zeros((2, 1, 1)), lut_lo=np.zeros(2),
        lut_hi=np.ones(2))


def pack(system) -> Packed:
    """``system.pack()`` for a :class:`~refloat.fuzzy.FuzzySystem` or
    :class:`~refloat.fuzzy.LookupTable`, :func:`empty_pack` for None."""
    return empty_pack() if system is None else system.pack()


def empty_pack() -> Packed:
    """The packed form of "no fuzzy system": :func:`evaluate_sample` writes nothing but NaN."""
    return Packed(**_base(NONE, 1, 1))


def _inputs(inputs):
    """MF tables of the input variables: ``(mf_kind, mf_par, mf_count)``.

    ``inputs`` is a sequence of ``[(kind name, params), ...]``, one list per input.
    """
    n_in = len(inputs)
    m_max = max([len(v) for v in inputs] + [1])
    kinds = np.zeros((n_in, m_max), np.int64)
    pars = np.zeros((n_in, m_max, 4))
    counts = np.zeros(n_in, np.int64)
    for j, mfs in enumerate(inputs):
        counts[j] = len(mfs)
        for m, (name, params) in enumerate(mfs):
            kinds[j, m] = MF_CODES[name]
            pars[j, m, :len(params)] = params
    return kinds, pars, counts


def _rules(antecedents, connectives, weights, n_inputs):
    r = len(weights)
    ant = np.array(antecedents, dtype=np.int64).reshape(r, n_inputs)
    conn = _i(connectives).reshape(r)
    plain = int(n_inputs > 0 and bool(np.all(conn == 1)) and bool(np.all(ant > 0)))
    return ant, conn, _f(weights).reshape(r), plain


def windows(sets, levels=WINDOW_LEVELS, align=BLOCK):
    """Per set ``s`` and level ``j``, the point range outside which the set is ``<= 2**(j - 54)``.

    Parameters
    ----------
    sets : numpy.ndarray, shape (S, P_pad)
        Sampled sets [-], padded with zeros to a multiple of ``align`` points.
    levels : int
        Number of levels.
    align : int
        The ranges are widened to whole blocks of ``align`` points (the extra factors are
        exactly 1 too), so the loops over a window have no scalar remainder.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``lo``, ``hi`` of shape (S, levels), int64; an empty range has ``lo > hi``.
    """
    n_sets, n_pad = sets.shape
    lo = np.zeros((n_sets, levels), dtype=np.int64)
    hi = np.full((n_sets, levels), n_pad - 1, dtype=np.int64)
    for s in range(n_sets):
        for j in range(levels):
            above = np.flatnonzero(sets[s] > 2.0 ** (j - 54))
            if above.size:
                lo[s, j] = above[0] // align * align
                hi[s, j] = min(above[-1] // align * align + align - 1, n_pad - 1)
            else:
                lo[s, j], hi[s, j] = 1, 0
    return lo, hi


def mamdani_pack(inputs, antecedents, connectives, weights, outputs, *, and_method, or_method, imp_method,
                 agg_method, defuzz_method, integration) -> Packed:
    """Pack a Mamdani system.

    Parameters
    ----------
    inputs : sequence of sequence of (str, sequence of float)
        Per input, its MFs as (MATLAB type name, parameters).
    antecedents : sequence of sequence of int
        Per rule, one MATLAB index per input.
    connectives : sequence of int
        Per rule, 1 (AND) or 2 (OR).
    weights : sequence of float
        Per rule, its weight [-].
    outputs : sequence of dict
        Per output: ``y`` (grid, shape (P,), the same P for every output), ``mid`` (no-fire
        value), ``sets`` (shape (G, P): the sampled sets used, complements included),
        ``rules`` (per set row, the rules that drive it, in file order).
    and_method, or_method, imp_method, agg_method, defuzz_method, integration : str
        The system's methods (names as in :class:`~refloat.fuzzy.FuzzySystem`).
    """
    n_in, n_out = len(inputs), len(outputs)
    c = _base(MAMDANI, n_in, n_out)
    c["mf_kind"], c["mf_par"], c["mf_count"] = _inputs(inputs)
    c["ant"], c["conn"], c["weight"], c["plain"] = _rules(antecedents, connectives, weights, n_in)
    p = int(outputs[0]["y"].size)
    p_pad = -(-p // BLOCK) * BLOCK
    c["y"] = np.array([o["y"] for o in outputs], dtype=np.float64).reshape(n_out, p)
    c["mid"] = _f([o["mid"] for o in outputs])
    n_sets = sum(len(o["rules"]) for o in outputs)
    sets = np.zeros((n_sets, p_pad))
    out_sets = np.zeros(n_out + 1, np.int64)
    out_live = np.zeros(n_out + 1, np.int64)
    live_rule, live_set = [], []
    row = 0
    for k, o in enumerate(outputs):
        for g, rules in enumerate(o["rules"]):
            sets[row, :p] = o["sets"][g]
            live_rule.extend(int(r) for r in rules)
            live_set.extend([row] * len(rules))
            row += 1
        out_sets[k + 1] = row
        out_live[k + 1] = len(live_rule)
    c["sets"] = sets
    c["win_lo"], c["win_hi"] = windows(sets)
    c["out_sets"], c["out_live"] = out_sets, out_live
    c["live_rule"], c["live_set"] = _i(live_rule), _i(live_set)
    c["max_sets"] = int(max([len(o["rules"]) for o in outputs] + [0]))
    c["sets_le_one"] = int(bool(np.all(sets <= 1.0)))
    c.update(and_method=AND_CODES[and_method], or_method=OR_CODES[or_method], imp_method=IMP_CODES[imp_method],
             agg_method=AGG_CODES[agg_method], defuzz_method=DEFUZZ_CODES[defuzz_method],
             integration=INTEGRATION_CODES[integration])
    # scikit-fuzzy inserts the points where each set crosses its clip level, so its max-min
    # centroid is exact for the piecewise-linear sets: the trapezoid convention does the same
    c["exact_pl"] = int(integration == "trapezoid" and imp_method == "min" and agg_method == "max"
                        and defuzz_method == "centroid")
    return Packed(**c)


def sugeno_pack(inputs, antecedents, connectives, weights, outputs, *, and_method, or_method,
                defuzz_method) -> Packed:
    """Pack a Sugeno system: as :func:`mamdani_pack`, each output with ``mid``, ``coef`` (shape
    (G, n_inputs + 1): the levels ``sum_j c_j x_j + c_n`` of its sets) and ``rules``."""
    n_in, n_out = len(inputs), len(outputs)
    c = _base(SUGENO, n_in, n_out)
    c["mf_kind"], c["mf_par"], c["mf_count"] = _inputs(inputs)
    c["ant"], c["conn"], c["weight"], c["plain"] = _rules(antecedents, connectives, weights, n_in)
    c["mid"] = _f([o["mid"] for o in outputs])
    coef, out_sets, out_live, live_rule, live_set = [], [0], [0], [], []
    for o in outputs:
        for g, rules in enumerate(o["rules"]):
            live_rule.extend(int(r) for r in rules)
            live_set.extend([len(coef)] * len(rules))
            coef.append(np.asarray(o["coef"][g], dtype=float))
        out_sets.append(len(coef))
        out_live.append(len(live_rule))
    c["coef"] = np.array(coef, dtype=np.float64).reshape(len(coef), n_in + 1)
    c["out_sets"], c["out_live"] = _i(out_sets), _i(out_live)
    c["live_rule"], c["live_set"] = _i(live_rule), _i(live_set)
    c["max_sets"] = int(max([len(o["rules"]) for o in outputs] + [0]))
    c.update(and_method=AND_CODES[and_method], or_method=OR_CODES[or_method],
             defuzz_method=DEFUZZ_CODES[defuzz_method])
    return Packed(**c)


def lookup_pack(table, lo, hi) -> Packed:
    """Pack a lookup table: ``table`` of shape (n_1, n_outputs) or (n_1, n_2, n_outputs) sampled on
    a regular grid from ``lo`` to ``hi`` (both ends included) on each axis."""
    table = np.asarray(table, dtype=float)
    n_in = table.ndim - 1
    c = _base(LOOKUP, n_in, table.shape[-1])
    c["lut"] = _f(table.reshape(table.shape[0], table.shape[1] if n_in == 2 else 1, table.shape[-1]))
    c["lut_lo"] = _f(np.resize(np.asarray(lo, dtype=float), 2))
    c["lut_hi"] = _f(np.resize(np.asarray(hi, dtype=float), 2))
    return Packed(**c)


@jitable
def workspace(pk):
    """Scratch arrays for one thread evaluating ``pk`` (allocates; call once per run)."""
    n_p = pk.y.shape[1]
    return Workspace(np.zeros(max(pk.n_inputs, 2)), np.zeros(max(pk.n_outputs, 1)),  # x: evaluate_pair
                     np.zeros((pk.mf_kind.shape[0], pk.mf_kind.shape[1])), np.zeros(max(pk.ant.shape[0], 1)),
                     np.zeros(max(pk.sets.shape[1], BLOCK)), np.zeros(max(pk.max_sets, 1)),
                     np.zeros(max(n_p, 1)), np.zeros(pk.max_sets + 2))
