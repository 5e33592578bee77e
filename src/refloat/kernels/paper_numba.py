"""numba backend of the paper-mode closed loop (``simulation.backend = "numba"``).

One ``@numba.njit(parallel=True, cache=True)`` kernel integrates every run of a batch
in its own thread (``numba.prange``): plant of :mod:`refloat.models.paper`, the
:class:`~refloat.control.supervisor.LiftController` (SMC demand, purge PID, the
supervisor's exact Mamdani inference or its bilinear lookup table) and the solver loop
of :func:`refloat.solvers.numpy_loop.integrate`, statement for statement in the same order:

* RK4 at ``dt`` with the commands held between controller samples (ZOH), the
  controller every ``round(sample_time / dt)`` steps, outputs every
  ``round(output_interval / dt)`` steps, ``update_discrete`` after each step, the
  running extrema at every step, termination (diverged, surfaced, resettled) and
  freezing of runs that ended;
* one run's loop never reads another run's state: a run that has ended is frozen (its
  state holds, its logged signals read zero), in both engines, so each run's loop stops
  at its own end.

Every number is read from the Python objects (:class:`~refloat.models.paper.PaperParams`
with scalar or per-run fields, the controller, its SMC, PID and supervisor) into flat
arrays, so the kernel is compiled once (and cached on disk) for every scenario.

Results agree with the numpy engine to round-off: the expressions are the same, in the
same order, but numpy's ``matmul`` (BLAS dot products of the SMC and of the centroid's
moment) and its SIMD ``exp``/``cos`` may round differently (the 2000 s paper case agrees
to ~1e-16 in the states). The kernel aggregates the rules as the numpy fuzzy engine does
for one sample (probor as ``1 - prod(1 - v)``, rules grouped by consequent set; ``max``
over the rules of a set first, which is exact) and sums the centroid's area in numpy's
pairwise order; for larger batches the engine switches to other, equivalent orders (its
numba kernel folds ``a + v - a v`` in file order, as MATLAB's ``fis.c``), so a batch's
numpy reference differs from its single runs by round-off too. The probor product skips
the rules and grid points whose factor ``1 - v`` is exactly 1 (``v <= 2**-54``), which
changes no bit.

Supported supervisors: a Mamdani :class:`~refloat.fuzzy.FuzzySystem` with one output,
``gaussmf``/``trimf``/``trapmf`` inputs (any output sets: they are sampled on the grid
beforehand), AND/OR rules with weights, NOT and don't-care, any implication and
aggregation, centroid defuzzification with ``integration="discrete"`` (MATLAB) or
``"midpoint"``; or a :class:`~refloat.fuzzy.LookupTable` (``lookup_table_points > 1``),
interpolated exactly as :meth:`LookupTable.evaluate`. Anything else raises
``NotImplementedError`` and the caller falls back to the numpy engine.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from refloat.constants import R_UNIVERSAL
from refloat.errors import RefloatError
from refloat.solvers.numpy_loop import TERMINATION_REASONS, SimulationResult

__all__ = ["simulate_paper_numba", "KNOWN_SIGNALS", "compile_supervisor"]

logger = logging.getLogger(__name__)

#: Signals the kernel computes, in its internal order.
KNOWN_SIGNALS = ("fill_rate", "purge_rate", "fuzzy_u", "volume_demand", "valve_opening")

_MISSING = "simulation.backend: 'numba' needs the fast extra: pip install 'refloat[fast]'"

# per-run plant parameters (columns of the plant table)
(P_RHO, P_G, P_PATM, P_T, P_M, P_WD, P_MASS, P_XG, P_ZG, P_XB, P_ZB, P_DISP, P_COMP, P_LX, P_LZ,
 P_CAP, P_KP, P_TB, P_MP, P_ZW, P_ZQ, P_MW, P_MQ, P_M00, P_M01, P_M10, P_M11) = range(27)
N_PLANT = 27
_PLANT_FIELDS = ("rho", "gravity", "p_atm", "temperature", "molar_mass", "water_depth", "mass", "x_g", "z_g",
                 "x_b", "z_b", "displacement", "compressibility", "lift_x", "lift_z", "bag_capacity", "k_p",
                 "breakout_time", "max_purge")
_DERIV_FIELDS = ("z_w", "z_q", "m_w", "m_q")

# controller parameters (its design plant, SMC, PID, supervisor scaling)
(C_RHO, C_G, C_PATM, C_T, C_M, C_WD, C_TD, C_MASS, C_DISP, C_COMP, C_KP, C_MF, C_TRIM,
 C_K0, C_K1, C_K2, C_K3, C_S0, C_S1, C_S2, C_S3, C_SB, C_ETA, C_PHI, C_ST, C_GAIN,
 C_KPID, C_KI, C_KD, C_PDT, C_PFILT, C_PLO, C_PHI_LIM, C_ZSCALE, C_RSCALE, C_RSIGN) = range(36)
N_CTRL = 36
_KINDS = {"supervisor": 0, "smc": 1, "pid": 2, "uncontrolled": 3}

# fuzzy operator codes
_AND = {"min": 0, "prod": 1}
_OR = {"max": 0, "probor": 1}
_IMP = {"min": 0, "prod": 1}
_AGG = {"max": 0, "sum": 1, "probor": 2}
_MF_KINDS = {"gaussmf": 0, "trimf": 1, "trapmf": 2}

_STATE: dict = {}


# ---------------------------------------------------------------------------- packing


def _per_run(value, n_runs, name):
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return np.full(n_runs, float(arr))
    if arr.shape != (n_runs,):
        raise ValueError(f"{name}: expected a scalar or shape ({n_runs},), got {arr.shape}")
    return arr


def _plant_table(p, n_runs):
    table = np.empty((n_runs, N_PLANT))
    for col, name in enumerate(_PLANT_FIELDS):
        table[:, col] = _per_run(getattr(p, name), n_runs, name)
    for col, name in enumerate(_DERIV_FIELDS, P_ZW):
        table[:, col] = _per_run(getattr(p.derivatives, name), n_runs, f"derivatives.{name}")
    minv = np.asarray(p.mass_matrix_inv, dtype=float)
    minv = np.broadcast_to(minv, (n_runs, 2, 2)) if minv.shape == (2, 2) else minv
    if minv.shape != (n_runs, 2, 2):
        raise ValueError(f"mass_matrix_inv: expected (2, 2) or ({n_runs}, 2, 2), got {minv.shape}")
    table[:, P_M00], table[:, P_M01] = minv[:, 0, 0], minv[:, 0, 1]
    table[:, P_M10], table[:, P_M11] = minv[:, 1, 0], minv[:, 1, 1]
    return table


def _controller_table(ctrl, n_runs):
    p = ctrl.plant
    smc, pid = ctrl.smc, ctrl.pid
    sup = ctrl.supervisor
    cols = {
        C_RHO: p.rho, C_G: p.gravity, C_PATM: p.p_atm, C_T: p.temperature, C_M: p.molar_mass,
        C_WD: p.water_depth, C_TD: p.target_depth, C_MASS: p.mass, C_DISP: p.displacement,
        C_COMP: p.compressibility, C_KP: ctrl.suction_factor, C_MF: p.max_fill, C_TRIM: ctrl.trim,
        C_SB: smc.s_b, C_ETA: smc.eta, C_PHI: smc.boundary_layer, C_ST: ctrl.sample_time,
        C_GAIN: ctrl.authority_gain, C_KPID: pid.kp, C_KI: pid.ki, C_KD: pid.kd, C_PDT: pid.sample_time,
        C_PFILT: pid.derivative_filter, C_PLO: pid.limits[0], C_PHI_LIM: pid.limits[1],
        C_ZSCALE: sup.depth_error_scale if sup is not None else 1.0,
        C_RSCALE: sup.rate_scale if sup is not None else 1.0,
        C_RSIGN: sup.rate_sign if sup is not None else 1.0,
    }
    k = np.asarray(smc.k, dtype=float).reshape(-1)
    s = np.asarray(smc.s, dtype=float).reshape(-1)
    if k.size != 4 or s.size != 4:
        raise NotImplementedError("numba backend: the SMC must act on the 4-state design model")
    for j in range(4):
        cols[C_K0 + j] = k[j]
        cols[C_S0 + j] = s[j]
    table = np.empty((n_runs, N_CTRL))
    for col, value in cols.items():
        table[:, col] = _per_run(value, n_runs, f"controller[{col}]")
    return table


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
                raise NotImplementedError(f"numba backend: input membership function '{mf.kind}' "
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


def compile_supervisor(system):
    """Flat arrays of a supervisor's fuzzy system (or lookup table) for the kernel.

    Parameters
    ----------
    system : refloat.fuzzy.FuzzySystem or refloat.fuzzy.LookupTable or None
        The supervisor's system (None: no supervisor).

    Returns
    -------
    dict
        ``mode`` (0 none, 1 exact Mamdani, 2 lookup table) and the arrays.

    Raises
    ------
    NotImplementedError
        If the system uses something the kernel does not implement.
    """
    from refloat.fuzzy import FuzzySystem, LookupTable

    empty_i = np.zeros(1, dtype=np.int64)
    fz = dict(mode=0, codes=np.zeros(6, dtype=np.int64), in_kind=np.zeros((1, 1), dtype=np.int64),
              in_par=np.zeros((1, 1, 4)), in_count=empty_i, ant=np.zeros((1, 1), dtype=np.int64),
              conn=empty_i, rule_w=np.zeros(1), live=empty_i, live_rows=empty_i,
              sets=np.zeros((1, 1)), win_lo=np.zeros((1, 1), dtype=np.int64),
              win_hi=np.zeros((1, 1), dtype=np.int64),
              y=np.zeros(1), mid=0.0,
              lut_lo=np.zeros(2), lut_hi=np.ones(2), lut=np.zeros((2, 2)))
    if system is None:
        return fz
    if isinstance(system, LookupTable):
        if system.n_inputs != 2 or system.table.ndim != 3 or system.table.shape[-1] < 1:
            raise NotImplementedError("numba backend: the supervisor's lookup table must have 2 inputs")
        fz.update(mode=2, lut_lo=np.asarray(system.lo, dtype=float).copy(),
                  lut_hi=np.asarray(system.hi, dtype=float).copy(),
                  lut=np.ascontiguousarray(system.table[:, :, 0], dtype=float))
        return fz
    if not isinstance(system, FuzzySystem):
        raise NotImplementedError(f"numba backend: unsupported supervisor system {type(system).__name__}")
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
        raise NotImplementedError("numba backend: supervisor " + ", ".join(why) + " is not implemented")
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
    return fz


# ---------------------------------------------------------------------------- kernel


def _clip(v, lo, hi):  # np.clip semantics (NaN passes through)
    if v < lo:
        return lo
    if v > hi:
        return hi
    return v

def _nanmax(a, b):  # np.maximum (NaN propagates)
    if a != a or b != b:
        return math.nan
    return a if a >= b else b

def _nanmin(a, b):  # np.minimum
    if a != a or b != b:
        return math.nan
    return a if a <= b else b

def _rhs(P, i, depth, theta, w, q, vol, att, u0, u1):
    rho = P[i, P_RHO]
    g = P[i, P_G]
    mass = P[i, P_MASS]
    z_g = P[i, P_ZG]
    free = 1.0 - att
    pressure = P[i, P_PATM] + rho * g * depth
    rho_g = pressure * P[i, P_M] / (1.0 * R_UNIVERSAL * P[i, P_T])
    lift = (rho - rho_g) * g * vol
    hull_b = rho * g * P[i, P_DISP] + P[i, P_COMP] * (P[i, P_WD] - depth) * (rho / 1025.0)
    cos_t = math.cos(theta)
    sin_t = math.sin(theta)
    weight = mass * g
    heave_force = (weight - hull_b - lift) * cos_t + P[i, P_ZW] * w + P[i, P_ZQ] * q + mass * z_g * q * q
    pitch_moment = (
        (P[i, P_ZB] * hull_b + P[i, P_LZ] * lift - z_g * weight) * sin_t
        + (P[i, P_XB] * hull_b + P[i, P_LX] * lift - P[i, P_XG] * weight) * cos_t
        + P[i, P_MW] * w + P[i, P_MQ] * q - mass * z_g * w * q
    )
    d_w = free * (P[i, P_M00] * heave_force + P[i, P_M01] * pitch_moment)
    d_q = free * (P[i, P_M10] * heave_force + P[i, P_M11] * pitch_moment)
    depth_rate = free * w * cos_t
    d_drift = free * w * sin_t
    d_theta = free * q
    d_vol = u0 - u1 * P[i, P_MP] + vol * rho * g * (-depth_rate) / pressure
    return depth_rate, d_drift, d_theta, d_w, d_q, d_vol

def _rk4(P, i, x, u0, u1, dt):
    # x: the run's state row (8), advanced in place; attached and t_load have zero rates
    att = x[6]
    h = 0.5 * dt
    a0, a1, a2, a3, a4, a5 = _rhs(P, i, x[0], x[2], x[3], x[4], x[5], att, u0, u1)
    b0, b1, b2, b3, b4, b5 = _rhs(P, i, x[0] + h * a0, x[2] + h * a2, x[3] + h * a3, x[4] + h * a4,
                                 x[5] + h * a5, att, u0, u1)
    c0, c1, c2, c3, c4, c5 = _rhs(P, i, x[0] + h * b0, x[2] + h * b2, x[3] + h * b3, x[4] + h * b4,
                                 x[5] + h * b5, att, u0, u1)
    d0, d1, d2, d3, d4, d5 = _rhs(P, i, x[0] + dt * c0, x[2] + dt * c2, x[3] + dt * c3, x[4] + dt * c4,
                                 x[5] + dt * c5, att, u0, u1)
    f = dt / 6.0
    x[0] = x[0] + f * (a0 + 2.0 * b0 + 2.0 * c0 + d0)
    x[1] = x[1] + f * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
    x[2] = x[2] + f * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
    x[3] = x[3] + f * (a3 + 2.0 * b3 + 2.0 * c3 + d3)
    x[4] = x[4] + f * (a4 + 2.0 * b4 + 2.0 * c4 + d4)
    x[5] = x[5] + f * (a5 + 2.0 * b5 + 2.0 * c5 + d5)
    x[6] = x[6] + f * 0.0
    x[7] = x[7] + f * 0.0

def _update_discrete(P, i, t, x, from_load):
    """In place; returns (breakout, surfaced, resettled)."""
    rho = P[i, P_RHO]
    g = P[i, P_G]
    x[5] = _clip(x[5], 0.0, P[i, P_CAP])
    attached = x[6] > 0.5
    depth = x[0]
    pressure = P[i, P_PATM] + rho * g * depth
    rho_g = pressure * P[i, P_M] / (1.0 * R_UNIVERSAL * P[i, P_T])
    lift = (rho - rho_g) * g * x[5]
    weight = P[i, P_MASS] * g
    load = weight - (rho * g * P[i, P_DISP] + P[i, P_COMP] * (P[i, P_WD] - depth) * (rho / 1025.0))
    if attached and lift > load and math.isinf(x[7]):
        x[7] = t
    release_time = P[i, P_TB] + (x[7] if from_load else 0.0)
    wet = weight - rho * g * P[i, P_DISP]
    suction = P[i, P_KP] * wet if t < release_time else 0.0
    breakout = attached and (lift - load - suction > 0.0)
    if breakout:
        x[6] = 0.0
    free = not attached
    resettled = free and (depth >= P[i, P_WD]) and (x[3] > 0.0)
    if resettled:
        x[0] = P[i, P_WD]
        x[3] = 0.0
    # models.paper.update_discrete: the origin or the bags' centre of lift at z = 0
    bag_depth = x[0] + P[i, P_LZ] * math.cos(x[2]) - P[i, P_LX] * math.sin(x[2])
    surfaced = free and (x[0] <= 0.0 or bag_depth <= 0.0)
    return breakout, surfaced, resettled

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

def _pid_step(C, i, pid, measurement, active):
    # pid = [integral, previous, derivative]; reference 0
    dt = C[i, C_PDT]
    error = measurement - 0.0
    previous = measurement if math.isnan(pid[1]) else pid[1]
    raw = (measurement - previous) / dt
    alpha = dt / (C[i, C_PFILT] + dt)
    pid[2] = pid[2] + alpha * (raw - pid[2])
    pid[1] = measurement
    low = C[i, C_PLO]
    high = C[i, C_PHI_LIM]
    kp, ki, kd = C[i, C_KPID], C[i, C_KI], C[i, C_KD]
    unclamped = kp * error + ki * pid[0] + kd * pid[2]
    pushing_high = (unclamped >= high) and (error > 0)
    pushing_low = (unclamped <= low) and (error < 0)
    if active and not pushing_high and not pushing_low:
        pid[0] = pid[0] + error * dt
    else:
        pid[0] = pid[0] + 0.0
    out = kp * error + ki * pid[0] + kd * pid[2]
    return _clip(out, low, high)

def _controller(P, C, i, x, kind, pid, fz_mode, codes, in_kind, in_par, in_count, ant, conn, rule_w,
                live, live_rows, sets, win_lo, win_hi, y, mid, lut_lo, lut_hi, lut, mu, w, acc, bw, cache,
                u, sig):
    """LiftController.step + flows for run i; writes u (2) and sig (5 KNOWN_SIGNALS)."""
    depth, theta, wv, q, vol, att = x[0], x[2], x[3], x[4], x[5], x[6]
    ascent = -wv * math.cos(theta) * (1.0 - att)
    # design state [q, theta, w, z] in [V18]'s frame (per-run plant water depth)
    _lift_control(C, i, depth, -q, -theta, -wv, P[i, P_WD] - depth, vol, att > 0.5, ascent, kind, pid, fz_mode,
                  codes, in_kind, in_par, in_count, ant, conn, rule_w, live, live_rows, sets, win_lo, win_hi, y,
                  mid, lut_lo, lut_hi, lut, mu, w, acc, bw, cache, u, sig)
    sig[0] = u[0]
    sig[1] = u[1] * P[i, P_MP]


def _lift_control(C, i, depth, d0, d1, d2, d3, vol, attached, ascent, kind, pid, fz_mode, codes, in_kind, in_par,
                  in_count, ant, conn, rule_w, live, live_rows, sets, win_lo, win_hi, y, mid, lut_lo, lut_hi, lut,
                  mu, w, acc, bw, cache, u, sig):
    """LiftController.step for run i from its measurements: the (measured) depth, the design state
    [d0..d3] = [q, theta, w, z] in [V18]'s frame, the gas volume, the attachment and the ascent
    rate; writes the commands u (2) and sig[2:5] (fuzzy_u, volume_demand, valve_opening)."""
    e0 = d0 - 0.0
    e1 = d1 - C[i, C_TRIM]
    e2 = d2 - 0.0
    e3 = d3 - (C[i, C_WD] - C[i, C_TD])
    height_error = depth - C[i, C_TD]
    error_rate = -ascent
    rho = C[i, C_RHO]
    g = C[i, C_G]
    weight = C[i, C_MASS] * g
    wet = weight - rho * g * C[i, C_DISP]
    suction = C[i, C_KP] * wet if attached else 0.0
    pressure = C[i, C_PATM] + rho * g * depth
    rho_g = pressure * C[i, C_M] / (1.0 * R_UNIVERSAL * C[i, C_T])
    load = weight - (rho * g * C[i, C_DISP] + C[i, C_COMP] * (C[i, C_WD] - depth) * (rho / 1025.0)) + suction
    neutral = load / ((rho - rho_g) * g)
    sigma = e0 * C[i, C_S0] + e1 * C[i, C_S1] + e2 * C[i, C_S2] + e3 * C[i, C_S3]
    ek = (-e0) * C[i, C_K0] + (-e1) * C[i, C_K1] + (-e2) * C[i, C_K2] + (-e3) * C[i, C_K3]
    smc = ek + (0.0 - C[i, C_ETA] * _clip(sigma / C[i, C_PHI], -1.0, 1.0)) / C[i, C_SB]
    demand = neutral + smc
    gap_fill = _clip((demand - vol) / C[i, C_ST], 0.0, C[i, C_MF])
    excess = vol - demand
    fill = 0.0
    purge = 0.0
    opening = 0.0
    fuzzy_u = 0.0
    if kind == 0:
        z_in = _clip(height_error / C[i, C_ZSCALE], -1.0, 1.0)
        r_in = _clip(C[i, C_RSIGN] * error_rate / C[i, C_RSCALE], -1.0, 1.0)
        if cache[0] == z_in and cache[1] == r_in:  # same inputs as last sample: same output
            fuzzy_u = cache[2]
        else:
            if fz_mode == 1:
                fuzzy_u = _fuzzy_exact(z_in, r_in, codes, in_kind, in_par, in_count, ant, conn, rule_w,
                                       live, live_rows, sets, y, mid, mu, w, acc, bw, win_lo, win_hi)
            else:
                fuzzy_u = _fuzzy_lut(z_in, r_in, lut_lo, lut_hi, lut)
            cache[0] = z_in
            cache[1] = r_in
            cache[2] = fuzzy_u
        authority = _nanmin(1.0, C[i, C_GAIN] * abs(fuzzy_u))
        filling = fuzzy_u > 0
        purging = fuzzy_u < 0
        opening = _pid_step(C, i, pid, excess, purging)
        fill = authority * gap_fill if filling else 0.0
        purge = authority * opening if purging else 0.0
    elif kind == 1:
        fill = gap_fill
    elif kind == 2:
        opening = _pid_step(C, i, pid, excess, not attached)
        fill = C[i, C_MF] if attached else 0.0
        purge = 0.0 if attached else opening
    else:
        fill = C[i, C_MF] if attached else 0.0
    u[0] = fill
    u[1] = purge
    sig[2] = fuzzy_u
    sig[3] = demand
    sig[4] = opening


def _kernel_py(P, C, X, PID, kind, from_load, n_steps, dt, ctrl_every, out_every, fz_mode, codes, in_kind,
           in_par, in_count, ant, conn, rule_w, live, live_rows, sets, win_lo, win_hi, y, mid, lut_lo, lut_hi,
           lut, states, signals, reason, end_time, breakout_time, extrema, end_step):
    n_runs = X.shape[0]
    n_out = states.shape[1]
    n_mf = in_kind.shape[1]
    # pass 1: each run until it ends (or the end time)
    for i in prange(n_runs):
        x = X[i]
        pid = PID[i]
        mu = np.empty((in_kind.shape[0], n_mf))
        w = np.empty(max(ant.shape[0], 1))
        acc = np.empty(sets.shape[1])
        bw = np.empty(max(sets.shape[0], 1))
        cache = np.full(3, np.nan)
        u = np.zeros(2)
        sig = np.zeros(5)
        max_ascent = -np.inf
        max_theta = 0.0
        max_q = 0.0
        min_depth = np.inf
        out_index = 0
        last = n_steps - 1
        for k in range(n_steps):
            t = k * dt
            if k % ctrl_every == 0:
                _controller(P, C, i, x, kind, pid, fz_mode, codes, in_kind, in_par, in_count, ant, conn,
                            rule_w, live, live_rows, sets, win_lo, win_hi, y, mid, lut_lo, lut_hi, lut, mu, w,
                            acc, bw, cache, u, sig)
            if k % out_every == 0:
                for c in range(8):
                    states[i, out_index, c] = x[c]
                for c in range(5):
                    signals[i, out_index, c] = sig[c]
                out_index += 1
            _rk4(P, i, x, u[0], u[1], dt)
            t_end = t + dt
            breakout, surfaced, resettled = _update_discrete(P, i, t_end, x, from_load)
            ascent = -x[3] * math.cos(x[2]) * (1.0 - x[6])
            max_ascent = _nanmax(max_ascent, ascent)
            max_theta = _nanmax(max_theta, abs(x[2]))
            max_q = _nanmax(max_q, abs(x[4]))
            min_depth = _nanmin(min_depth, x[0])
            if breakout and math.isnan(breakout_time[i]):
                breakout_time[i] = t_end
            finite = True
            for c in range(6):
                if not math.isfinite(x[c]):
                    finite = False
            ended = False
            if not finite:
                reason[i] = 4
                ended = True
            else:
                if surfaced:
                    reason[i] = 1
                    ended = True
                if resettled:
                    reason[i] = 2
                    ended = True
            if ended:
                end_time[i] = t_end
                last = k
                break
        end_step[i] = last
        extrema[i, 0] = max_ascent
        extrema[i, 1] = max_theta
        extrema[i, 2] = max_q
        extrema[i, 3] = min_depth
    # after its end a run is frozen (as in refloat.solvers.numpy_loop.integrate): the final state held
    # to the end, zero signals
    k_stop = -1
    for i in range(n_runs):
        if end_step[i] > k_stop:
            k_stop = end_step[i]
    for i in prange(n_runs):
        for o in range(end_step[i] // out_every + 1, n_out):
            for c in range(8):
                states[i, o, c] = X[i, c]
            for c in range(5):
                signals[i, o, c] = 0.0
    return k_stop


#: Helpers compiled (and cached on disk) by :func:`_build`; module-level functions, not
#: closures, so that numba's cache index does not depend on the process.
_HELPERS = ("_clip", "_nanmax", "_nanmin", "_rhs", "_rk4", "_update_discrete", "_mf_value", "_pairwise_sum",
            "_fuzzy_exact", "_fuzzy_lut", "_pid_step", "_lift_control", "_controller")

prange = range  # numba.prange once built


def _build():
    import numba

    module = globals()
    module["prange"] = numba.prange
    for name in _HELPERS:
        if not hasattr(module[name], "py_func"):  # not yet a dispatcher
            module[name] = numba.njit(cache=True)(module[name])
    return numba.njit(parallel=True, cache=True)(_kernel_py)


def _kernel():
    if "kernel" not in _STATE:
        try:
            import numba  # noqa: F401
        except ImportError as exc:
            raise RefloatError(_MISSING) from exc
        _STATE["kernel"] = _build()
    return _STATE["kernel"]


# ---------------------------------------------------------------------------- shared packing of a call


def _check_request(controller, signal_names):
    """NotImplementedError (the caller falls back to numpy) for what no kernel computes."""
    for name in signal_names:
        if name not in KNOWN_SIGNALS:
            raise NotImplementedError(f"numba backend: signal '{name}' is not computed by the kernel")
    if controller.kind not in _KINDS:
        raise NotImplementedError(f"numba backend: controller kind '{controller.kind}'")


def _fuzzy_args(controller):
    """The supervisor's compiled arrays, in the kernels' argument order."""
    supervisor = controller.supervisor if controller.kind == "supervisor" else None
    fz = compile_supervisor(supervisor.system if supervisor is not None else None)
    return (np.int64(fz["mode"]), fz["codes"], fz["in_kind"], fz["in_par"], fz["in_count"], fz["ant"], fz["conn"],
            fz["rule_w"], fz["live"], fz["live_rows"], fz["sets"], fz["win_lo"], fz["win_hi"], fz["y"],
            float(fz["mid"]), fz["lut_lo"], fz["lut_hi"], fz["lut"])


def _pid_table(controller, n_runs):
    """The PID's [integral, previous, derivative] per run, shape (n_runs, 3)."""
    pid = controller.pid
    table = np.empty((n_runs, 3))
    table[:, 0] = np.broadcast_to(np.asarray(pid.integral, dtype=float), (n_runs,))
    table[:, 1] = np.broadcast_to(np.asarray(pid.previous, dtype=float), (n_runs,))
    table[:, 2] = np.broadcast_to(np.asarray(pid.derivative, dtype=float), (n_runs,))
    return table


def _outputs(n_runs, n_states, n_steps, dt, out_every):
    """Preallocated kernel outputs, as :func:`refloat.solvers.numpy_loop.integrate` lays them out."""
    n_out = n_steps // out_every + 1
    return {
        "time": np.arange(n_out) * out_every * dt,
        "states": np.empty((n_runs, n_out, n_states)),
        "signals": np.zeros((n_runs, n_out, len(KNOWN_SIGNALS))),
        "reason": np.zeros(n_runs, dtype=np.int64),
        "end_time": np.full(n_runs, n_steps * dt),
        "breakout_time": np.full(n_runs, np.nan),
        "extrema": np.empty((n_runs, 4)),
        "end_step": np.empty(n_runs, dtype=np.int64),
    }


def _finish(controller, pid_state, out, signal_names, state_names):
    """The SimulationResult of a kernel call; the controller's PID left where the numpy engine leaves it."""
    pid = controller.pid
    pid.integral, pid.previous, pid.derivative = (pid_state[:, 0].copy(), pid_state[:, 1].copy(),
                                                  pid_state[:, 2].copy())
    extrema = out["extrema"]
    extrema_out = {
        "max_ascent_rate": np.maximum(extrema[:, 0], 0.0),
        "max_abs_theta": extrema[:, 1].copy(),
        "max_abs_q": extrema[:, 2].copy(),
        "min_depth": extrema[:, 3].copy(),
    }
    signals = out["signals"]
    sig_out = {name: np.ascontiguousarray(signals[:, :, KNOWN_SIGNALS.index(name)]) for name in signal_names}
    reasons = np.array([TERMINATION_REASONS[r] for r in out["reason"]], dtype=object)
    return SimulationResult(out["time"], out["states"], sig_out, reasons, out["end_time"], out["breakout_time"],
                            extrema_out, tuple(state_names))


# ---------------------------------------------------------------------------- entry point


def simulate_paper_numba(design_scenario, plants_params, controller, x0, duration, dt, output_interval,
                         signal_names=(), progress=None):
    """Paper-mode closed loop of a batch in the numba kernel; same result as the numpy engine.

    Parameters
    ----------
    design_scenario : refloat.scenario.schema.Scenario
        The nominal scenario the controller was built for (used for its settings only).
    plants_params : refloat.models.paper.PaperParams
        Plant parameters, fields scalar or per run (``stack_params``).
    controller : refloat.control.supervisor.LiftController
        The controller, already ``reset(n_runs)``; its PID state is advanced as by the
        numpy engine.
    x0 : numpy.ndarray
        Initial state, shape (n_runs, 8).
    duration, dt, output_interval : float
        End time, step and output interval [s], as :func:`refloat.solvers.numpy_loop.integrate`.
    signal_names : sequence of str
        Signals to store, a subset of :data:`KNOWN_SIGNALS`.
    progress : callable, optional
        ``progress(fraction)``, called at the start and the end only.

    Returns
    -------
    refloat.solvers.numpy_loop.SimulationResult
        As :func:`refloat.solvers.numpy_loop.integrate` returns it.

    Raises
    ------
    RefloatError
        If numba is not installed.
    NotImplementedError
        If the controller or its supervisor uses something the kernel does not implement
        (the caller then uses the numpy engine).
    """
    from refloat.models import paper

    kernel = _kernel()
    _check_request(controller, signal_names)
    x = np.array(x0, dtype=float, copy=True)
    if x.ndim != 2 or x.shape[1] != paper.N_STATES:
        raise ValueError(f"x0: expected shape (n_runs, {paper.N_STATES}), got {x.shape}")
    n_runs = x.shape[0]
    fuzzy = _fuzzy_args(controller)
    plant = _plant_table(plants_params, n_runs)
    ctrl = _controller_table(controller, n_runs)
    pid_state = _pid_table(controller, n_runs)
    n_steps = int(round(duration / dt))
    ctrl_every = max(1, int(round(controller.sample_time / dt)))
    out_every = max(1, int(round(output_interval / dt)))
    out = _outputs(n_runs, paper.N_STATES, n_steps, dt, out_every)
    if progress is not None:
        progress(0.0)
    kernel(plant, ctrl, x, pid_state, np.int64(_KINDS[controller.kind]), bool(plants_params.breakout_from_load),
           np.int64(n_steps), float(dt), np.int64(ctrl_every), np.int64(out_every), *fuzzy, out["states"],
           out["signals"], out["reason"], out["end_time"], out["breakout_time"], out["extrema"], out["end_step"])
    if progress is not None:
        progress(1.0)
    result = _finish(controller, pid_state, out, signal_names, paper.STATE_NAMES)
    # which part surfaced, as models.paper.update_discrete tells it (the final state is the frozen one)
    final = result.states[:, -1, :]
    result.surfaced_part = np.array([paper.surfaced_part_name(0 if final[i, paper.DEPTH] <= 0.0 else 1)
                                     if r == "surfaced" else "" for i, r in enumerate(result.termination_reason)],
                                    dtype=object)
    return result
