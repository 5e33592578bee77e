"""numba backend of the physical-mode closed loop (``mode = "physical"``, ``simulation.backend = "numba"``).

One ``@numba.njit(parallel=True, cache=True)`` kernel integrates every run of a batch in
its own thread (``numba.prange``): the plant of :mod:`refloat.models.physical` (its
all-open-bag right-hand side, :func:`~refloat.models.physical.update_discrete`, the
counter-based random streams of the sensors and the current), the
:class:`~refloat.models.physical.Sensors`, the
:class:`~refloat.control.supervisor.LiftController` (the paper-mode kernel's
``_lift_control``: SMC demand, purge PID, exact Mamdani inference or its lookup table)
and the solver loop of :func:`refloat.solvers.numpy_loop.integrate`, statement for statement in
the same order:

* RK4 at the plant's ``time_step`` with the commands held between controller samples,
  the sensors and the controller every ``round(sample_time / dt)`` steps, the realised
  flows logged at output times, ``update_discrete`` after each step, the running extrema
  at every step, termination (diverged, surfaced, resettled, supply exhausted; the later
  one wins as in the numpy engine) and the freezing of runs that ended;
* one run's loop never reads another run's state, so each run stops at its own end.

The numpy engine takes some branches for the whole batch (the polynomial drag branch
when no run has a zero-velocity point on the hull, the purge flow only when a valve is
open somewhere, the residual suction while any run is within 40 tau_s of its breakout);
the kernel takes them per run. The formulas are the same, so a run's numbers agree up to
the e^-40 residual-suction tail that the numpy engine adds to runs past their span when
another run of its batch is within it, and up to the round-off of numpy's SIMD
transcendental functions (the tests hold the two engines to 1e-9, and in the hold at the
target, where the quantised pressure sensor makes either engine sensitive to its own
round-off, to the envelope of a perturbed numpy twin; ``docs/physical-mode.md``).

Supported: open and closed bags of any shape (any number, layout and mix),
isothermal or polytropic gas, surge on or off, gas-generator charges, a Gauss-Markov
current, pressure-sensor noise and resolution, every controller kind and the supervisors
of :mod:`refloat.kernels.paper_numba`. Open and closed bags of every shape (vertical and
horizontal cylinders, parachutes: the bracketed Newton root of G4 for the non-cylindrical
ones; closed: the open-bag law while slack, m R T / V_max when full, the V7 relief valve)
are in the kernel.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from refloat.constants import R_UNIVERSAL
from refloat.kernels import paper_numba as _pk

__all__ = ["simulate_physical_numba"]

logger = logging.getLogger(__name__)

# per-run plant numbers (columns of the run table)
_RUN_FIELDS = (
    "rho", "gravity", "p_atm", "temperature", "molar_mass", "gamma", "z_factor", "poly_n", "water_depth",
    "m_hull", "inertia", "x_g", "z_g", "x_b", "z_b", "displacement", "compressibility", "length", "breadth",
    "height", "m_ax", "m_az", "i_ay", "c_u", "c_w", "c_q", "cd_z", "cd_bag", "cd_x", "valve_area", "valve_cd",
    "tau_v", "valve_rate", "supply_volume", "supply_temperature", "injector_area", "injector_cd", "max_inflow",
    "s_ref", "s0", "t_ref", "n_exp", "imm_factor", "tau_s", "k_contact", "c_contact", "current_mu", "sigma_p",
    "resolution_p", "relief_area", "relief_set", "relief_band",
)
(R_RHO, R_G, R_PATM, R_T, R_M, R_GAMMA, R_Z, R_POLY, R_WD, R_MH, R_INERTIA, R_XG, R_ZG, R_XB, R_ZB, R_DISP, R_COMP,
 R_L, R_B, R_H, R_MAX, R_MAZ, R_IAY, R_CU, R_CW, R_CQ, R_CDZ, R_CDBAG, R_CDX, R_VAREA, R_VCD, R_TAUV, R_VRATE,
 R_SVOL, R_ST, R_IAREA, R_ICD, R_MAXIN, R_SREF, R_S0, R_TREF, R_NEXP, R_IMM, R_TAUS, R_KC, R_CC, R_CMU, R_SIGP,
 R_RESP, R_RAREA, R_RSET, R_RBAND) = range(len(_RUN_FIELDS))
# derived per-run numbers, computed once with the numpy engine's operations (so bit for bit the same)
(R_L3, R_L4H, R_L3H, R_CMS, R_CMD, R_CSS, R_CSD, R_RS, R_RG, R_RG4, R_PREF, R_RCR, R_ZRT,
 R_KV) = range(len(_RUN_FIELDS), len(_RUN_FIELDS) + 14)
N_RUN = len(_RUN_FIELDS) + 14
# per-bag columns
_BAG_FIELDS = ("bag_x", "bag_z", "bag_len", "bag_area", "bag_vmax", "bag_sling", "bag_open", "bag_shape",
               "bag_diameter", "bag_length")
(B_X, B_Z, B_LEN, B_AREA, B_VMAX, B_SLING, B_OPEN, B_SHAPE, B_DIAM, B_BLEN, B_OFF, B_RGV, B_RGVA, B_VTOL,
 B_MOUTH) = range(15)
N_BAG = 15

# state columns (refloat.models.physical)
(DEPTH, DRIFT, THETA, W, Q, VOLUME, ATTACHED, U, XI, SUPPLY, S_BREAK, INJECTED, PURGED, SPILLED, MAX_FILL,
 CUR_SPEED, CUR_DIR, RELIEVED) = range(18)
N_FIXED = 18

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_STREAM_OFFSET = np.uint64(0x632BE59BD9B4E019)
_U11 = np.uint64(11)
_U27 = np.uint64(27)
_U30 = np.uint64(30)
_U31 = np.uint64(31)
_INV53 = 1.0 / 9007199254740992.0

_SUPPLY_TAPER_KG = 0.5
_VALVE_SHUT = 1e-6
_SUCTION_SPAN = 40.0
_ROOM_TAPER_M3 = 0.02
_LANDED_M = 0.01
_TINY = float(np.finfo(float).tiny)

_STATE: dict = {}


# ---------------------------------------------------------------------------- packing


def _run_table(p, n_runs):
    table = np.empty((n_runs, N_RUN))
    for col, name in enumerate(_RUN_FIELDS):
        value = getattr(p, name)  # scalar, or (n_runs, 1) when it varies in the batch
        table[:, col] = _pk._per_run(np.ravel(value) if np.ndim(value) == 2 else value, n_runs, name)
    length = table[:, R_L]
    half = 0.5 * length
    table[:, R_L3] = length**3
    table[:, R_L4H] = half**4
    table[:, R_L3H] = half**3
    mean = np.broadcast_to(np.asarray(p.current_mean, dtype=float), (n_runs, 2))
    sigma = np.broadcast_to(np.asarray(p.current_sigma, dtype=float), (n_runs, 2))
    table[:, R_CMS], table[:, R_CMD] = mean[:, 0], mean[:, 1]
    table[:, R_CSS], table[:, R_CSD] = sigma[:, 0], sigma[:, 1]
    rho, g, gamma = table[:, R_RHO], table[:, R_G], table[:, R_GAMMA]
    table[:, R_RS] = R_UNIVERSAL / table[:, R_M]
    table[:, R_RG] = rho * g
    table[:, R_RG4] = 4.0 * table[:, R_RG]
    table[:, R_PREF] = table[:, R_PATM] + rho * g * table[:, R_WD]
    table[:, R_RCR] = (2.0 / (gamma + 1.0)) ** (gamma / (gamma - 1.0))
    # isothermal gas (poly_n = 1): Z R_s T and the purge-valve factor are constants of the run
    table[:, R_ZRT] = table[:, R_Z] * table[:, R_RS] * table[:, R_T]
    table[:, R_KV] = table[:, R_VCD] * table[:, R_VAREA] * np.sqrt(
        2.0 * gamma / ((gamma - 1.0) * table[:, R_RS] * table[:, R_T]))
    return table


def _bag_table(p, n_runs):
    n_b = p.n_bags
    table = np.empty((n_runs, n_b, N_BAG))
    for col, name in enumerate(_BAG_FIELDS):
        table[:, :, col] = np.broadcast_to(np.asarray(getattr(p, name), dtype=float), (n_runs, n_b))
    rg = np.broadcast_to(np.asarray(p.rho, dtype=float) * np.asarray(p.gravity, dtype=float), (n_runs, 1))
    table[:, :, B_OFF] = table[:, :, B_SLING] + table[:, :, B_LEN]
    table[:, :, B_RGV] = rg * table[:, :, B_VMAX]
    vertical = table[:, :, B_SHAPE] == 0.0
    # the mouth below the top: V_max / A for the vertical cylinder (as the numpy fast path), H otherwise
    table[:, :, B_MOUTH] = np.where(vertical, table[:, :, B_VMAX] / table[:, :, B_AREA], table[:, :, B_LEN])
    table[:, :, B_RGVA] = np.where(vertical, table[:, :, B_RGV] / table[:, :, B_AREA], rg * table[:, :, B_LEN])
    table[:, :, B_VTOL] = table[:, :, B_VMAX] * (1.0 - 1e-9)
    return table


# ---------------------------------------------------------------------------- compiled helpers


def _splitmix(z):
    z = (z ^ (z >> _U30)) * _MIX1
    z = (z ^ (z >> _U27)) * _MIX2
    return z ^ (z >> _U31)


def _uniform(key, stream, index):
    """The ``index``-th uniform of a run's stream (as ``counter_normals`` draws them)."""
    base = key ^ _splitmix(np.uint64(stream) * _GOLDEN + _STREAM_OFFSET)
    z = _splitmix(base + (np.uint64(index) + np.uint64(1)) * _GOLDEN)
    return (float(z >> _U11) + 0.5) * _INV53


def _normal(key, stream, counter, width, j):
    """Normal ``j`` of sample ``counter`` (``width`` per sample) of a run's stream: Box-Muller."""
    base = counter * (2 * width)
    u1 = _uniform(key, stream, base + j)
    u2 = _uniform(key, stream, base + width + j)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


def _segment_area(h, r):
    """refloat.physics.bags._segment: area of a circular segment of height h from the top [m^2]."""
    h = min(max(h, 0.0), 2.0 * r)
    cc = min(max((r - h) / (r if r > 0.0 else 1.0), -1.0), 1.0)
    alpha = 2.0 * math.acos(cc)
    return 0.5 * r * r * (alpha - math.sin(alpha))


def _shape_volume_at(h, shape, d, ln, height):
    """refloat.physics.bags.shape_volume_at_height for one bag [m^3]."""
    hh = min(max(h, 0.0), height)
    r = 0.5 * d
    if shape == 0.0:
        return math.pi * r * r * hh
    if shape == 1.0:
        return ln * _segment_area(hh, r)
    hc = min(hh, r)
    cap = math.pi * hc * hc * (3.0 * r - hc) / 3.0
    cone_h = max(ln - r, 0.0)
    if cone_h > 0.0:
        below = max(ln - max(hh, r), 0.0)
        return cap + math.pi * r * r * (cone_h ** 3 - below ** 3) / (3.0 * cone_h * cone_h)
    return cap


def _shape_section_at(h, shape, d, ln, height):
    """refloat.physics.bags.shape_section_at_height for one bag [m^2]."""
    hh = min(max(h, 0.0), height)
    r = 0.5 * d
    if shape == 0.0:
        return math.pi * r * r
    if shape == 1.0:
        return ln * 2.0 * math.sqrt(max(2.0 * r * hh - hh * hh, 0.0))
    if hh <= r:
        return math.pi * (2.0 * r * hh - hh * hh)
    cone_h = max(ln - r, 0.0)
    return math.pi * r * r * ((ln - hh) / (cone_h if cone_h > 0.0 else 1.0)) ** 2


def _shape_root(p_top, rg, cm, shape, d, ln, height, guess):
    """Gas-column height of a non-cylindrical bag: refloat.physics.bags.bag_gas_state's bracketed
    Newton root of (p_top + rg h) V(h) = Z m R T on [0, H] [m]."""
    lo = 0.0
    hi = height
    x = min(max(guess, lo), hi)
    for _ in range(80):
        v = _shape_volume_at(x, shape, d, ln, height)
        fx = (p_top + rg * x) * v - cm
        if fx <= 0.0:
            lo = x
        if fx >= 0.0:
            hi = x
        slope = rg * v + (p_top + rg * x) * _shape_section_at(x, shape, d, ln, height)
        newton = x - fx / slope if slope > 0.0 else -math.inf
        x_new = newton if (newton > lo and newton < hi and math.isfinite(newton)) else 0.5 * (lo + hi)
        if x_new == x:
            break
        x = x_new
    return x


def _bag_states(R, BG, i, n_b, x, c, s, d_top, temp, zrt, p_top, vol, pres, rho_g, hh):
    """Bag-top depths, temperatures, and the bag state (G4, G4c, G7) of run i into the work arrays
    (gas-column heights into hh)."""
    p_atm = R[i, R_PATM]
    rg = R[i, R_RG]
    rg4 = R[i, R_RG4]
    poly = R[i, R_POLY] != 1.0
    depth = x[DEPTH]
    for j in range(n_b):
        d_top[j] = depth + (BG[i, j, B_Z] * c - BG[i, j, B_X] * s - BG[i, j, B_OFF])
        p_top[j] = p_atm + rg * d_top[j]
        if poly:
            n = R[i, R_POLY]
            ratio = max(p_top[j], _TINY) / R[i, R_PREF]
            temp[j] = R[i, R_T] * ratio ** ((n - 1.0) / n)
            zrt[j] = R[i, R_Z] * R[i, R_RS] * temp[j]
        else:
            temp[j] = R[i, R_T]
            zrt[j] = R[i, R_ZRT]
        cm = zrt[j] * max(x[N_FIXED + j], 0.0)
        area = BG[i, j, B_AREA]
        v = 2.0 * cm / (p_top[j] + math.sqrt(p_top[j] * p_top[j] + rg4 * cm / area))
        vmax = BG[i, j, B_VMAX]
        shape = BG[i, j, B_SHAPE]
        if shape != 0.0:  # horizontal cylinder or parachute (bags.bag_gas_state, general shapes)
            height = BG[i, j, B_LEN]
            p_bottom = p_top[j] + rg * height
            pv = p_bottom * vmax
            if max(x[N_FIXED + j], 0.0) >= pv / zrt[j]:
                hh[j] = height
                vol[j] = vmax
                pres[j] = max(cm / vmax, p_bottom) if BG[i, j, B_OPEN] == 0.0 else p_top[j] + rg * height
            else:
                guess = min(max(height * cm / (pv if pv > 0.0 else 1.0), 0.0), height)
                hh[j] = min(_shape_root(p_top[j], rg, cm, shape, BG[i, j, B_DIAM], BG[i, j, B_BLEN], height, guess),
                            height)
                vol[j] = _shape_volume_at(hh[j], shape, BG[i, j, B_DIAM], BG[i, j, B_BLEN], height)
                pres[j] = p_top[j] + rg * hh[j]
        elif BG[i, j, B_OPEN] != 0.0:
            vol[j] = min(v, vmax)
            h = vol[j] / area
            hh[j] = h
            pres[j] = p_top[j] + rg * h
        else:  # closed (bags.bag_gas_state): the open-bag law while slack, m R T / V_max when full
            height = BG[i, j, B_LEN]
            p_bottom = p_top[j] + rg * height
            if max(x[N_FIXED + j], 0.0) >= p_bottom * vmax / zrt[j]:
                vol[j] = vmax
                hh[j] = height
                pres[j] = max(cm / vmax, p_bottom)
            else:
                vol[j] = min(v, vmax)
                hh[j] = min(v / area, height)
                pres[j] = p_top[j] + rg * hh[j]
        rho_g[j] = pres[j] / zrt[j]


def _orifice(p_up, p_dn, area, cd, temperature, r_s, gamma, r_cr):
    """refloat.physics.valves.orifice_mass_flow for one orifice [kg/s] (r_s = R / M, r_cr its critical ratio)."""
    flowing = (p_up > 0.0) and (p_up > p_dn)
    if not flowing:
        return 0.0
    xx = min((p_up - p_dn) / p_up, 1.0 - r_cr)
    log_r = math.log1p(-xx)
    psi = math.exp(2.0 / gamma * log_r) * -math.expm1((gamma - 1.0) / gamma * log_r)
    return (cd * area * p_up * math.sqrt(2.0 * gamma / ((gamma - 1.0) * r_s * temperature))
            * math.sqrt(max(psi, 0.0)))


def _flows(R, BG, CH, i, n_b, t, x, u0, split, vol, pres, rho_g, temp, p_top, inflow, purge, relief, hh):
    """Injected, purged and relieved mass flows per bag [kg/s] and the supply rate (A1-A5, V1-V7), run i."""
    g = R[i, R_G]
    gamma = R[i, R_GAMMA]
    r_cr = R[i, R_RCR]
    r_s = R[i, R_RS]
    poly = R[i, R_POLY] != 1.0
    for j in range(n_b):
        relief[j] = 0.0
        if BG[i, j, B_OPEN] == 0.0:  # relief valve on a closed bag's top (V7 with the V3/V4 orifice)
            h = hh[j]
            p_up = pres[j] - rho_g[j] * g * h
            excess = (p_up - p_top[j]) - R[i, R_RSET]
            band = R[i, R_RBAND]
            if band > 0.0:
                fraction = min(max(excess / band, 0.0), 1.0)
            else:
                fraction = 1.0 if excess > 0.0 else 0.0
            relief[j] = _orifice(p_up, p_top[j], R[i, R_RAREA] * fraction, R[i, R_VCD], temp[j], r_s, gamma, r_cr)
        a = x[N_FIXED + n_b + j]
        if a != 0.0:  # _purge_flow_fast: p_up >= p_dn > 0 for open bags
            h = hh[j]
            p_up = pres[j] - rho_g[j] * g * h
            p_dn = p_top[j]
            xx = min(max(1.0 - p_dn / p_up, 0.0), 1.0 - r_cr)
            log_r = math.log1p(-xx)
            psi = math.exp((2.0 / gamma) * log_r) * -math.expm1(((gamma - 1.0) / gamma) * log_r)
            if poly:
                k = R[i, R_VCD] * R[i, R_VAREA] * math.sqrt(2.0 * gamma / ((gamma - 1.0) * r_s * temp[j]))
            else:
                k = R[i, R_KV]
            purge[j] = (k * min(max(a, 0.0), 1.0)) * p_up * math.sqrt(psi)
        else:
            purge[j] = 0.0
    fill = max(u0, 0.0)
    ms = x[SUPPLY]
    total = 0.0
    if fill != 0.0:
        taper = 1.0
        denom = 1.0
        if split:  # inflow[] holds each bag's free room until the shares are formed
            total_room = 0.0
            for j in range(n_b):
                room = max(BG[i, j, B_VMAX] - vol[j], 0.0)
                inflow[j] = room
                total_room = room if j == 0 else total_room + room
            taper = min(max(total_room / _ROOM_TAPER_M3, 0.0), 1.0)
            denom = max(total_room, 1e-12)
        demand_total = 0.0
        p_max = pres[0]
        for j in range(n_b):
            share = inflow[j] / denom * taper if split else 1.0 / n_b
            inflow[j] = fill * share * rho_g[j]
            demand_total = inflow[j] if j == 0 else demand_total + inflow[j]
            p_max = max(p_max, pres[j])
        t_s = R[i, R_ST]
        p_s = R[i, R_Z] * max(ms, 0.0) * r_s * t_s / R[i, R_SVOL]
        capacity = _orifice(p_s, p_max, 1.0 * R[i, R_IAREA], R[i, R_ICD], t_s, r_s, gamma, r_cr)
        if not ms > 0.0:
            capacity = 0.0
        total = min(min(demand_total, capacity), R[i, R_MAXIN]) * min(max(ms / _SUPPLY_TAPER_KG, 0.0), 1.0)
        scale = total / max(demand_total, 1e-12)
        for j in range(n_b):
            inflow[j] = inflow[j] * scale
    else:
        for j in range(n_b):
            inflow[j] = 0.0
    supply_rate = -total
    n_c = CH.shape[1]
    if n_c:
        gen = 0.0
        for k in range(n_c):
            t_fire, t_burn, mass = CH[0, k], CH[1, k], CH[2, k]
            burning = (t >= t_fire) and (t < t_fire + t_burn) and (t_burn > 0.0)
            rate = mass / (t_burn if t_burn > 0.0 else 1.0) if burning else 0.0
            gen = rate if k == 0 else gen + rate
        supply_rate = supply_rate + gen
    return supply_rate


def _charges_left(CH, t):
    left = 0.0
    for k in range(CH.shape[1]):
        t_fire, t_burn, mass = CH[0, k], CH[1, k], CH[2, k]
        elapsed = max(t - t_fire, 0.0)
        if t_burn > 0.0:
            fraction = min(max(elapsed / t_burn, 0.0), 1.0)
        else:
            fraction = 1.0 if elapsed > 0.0 else 0.0
        value = mass - mass * fraction
        left = value if k == 0 else left + value
    return left


def _progress_rate(R, i, uplift):
    s0 = R[i, R_S0]
    excess = max(uplift - s0, 0.0)
    return (excess / (R[i, R_SREF] - s0)) ** R[i, R_NEXP] / R[i, R_TREF]


def _rhs(R, BG, CH, i, n_b, surge, split, t, x, u0, u1, uc, dx, work):
    """dx/dt of run i (models.physical.rhs, all bags open) into dx."""
    d_top, temp, zrt, p_top, vol, pres, rho_g, inflow, purge, spill, relief, hh = (
        work[0], work[1], work[2], work[3], work[4], work[5], work[6], work[7], work[8], work[9], work[10], work[11])
    theta = x[THETA]
    c = math.cos(theta)
    s = math.sin(theta)
    _bag_states(R, BG, i, n_b, x, c, s, d_top, temp, zrt, p_top, vol, pres, rho_g, hh)
    supply_rate = _flows(R, BG, CH, i, n_b, t, x, u0, split, vol, pres, rho_g, temp, p_top, inflow, purge, relief,
                         hh)
    rho = R[i, R_RHO]
    g = R[i, R_G]
    depth, w, q, uu = x[DEPTH], x[W], x[Q], x[U]
    free = 1.0 - x[ATTACHED]
    z_rate = free * (w * c - uu * s)
    for j in range(n_b):
        m = x[N_FIXED + j]
        net = inflow[j] - purge[j] - relief[j]
        full = BG[i, j, B_OPEN] != 0.0 and m >= (p_top[j] + BG[i, j, B_RGVA]) * BG[i, j, B_VTOL] / zrt[j]
        if full:
            top_rate = z_rate - free * q * (BG[i, j, B_X] * c + BG[i, j, B_Z] * s)
            dm_full = BG[i, j, B_RGV] * top_rate / zrt[j]
            spill[j] = max(net - dm_full, 0.0)
        else:
            spill[j] = 0.0
        dx[N_FIXED + j] = net - spill[j]
    # hydrostatics (B1, B2)
    hull_b = rho * g * R[i, R_DISP] + R[i, R_COMP] * (R[i, R_WD] - depth) * (rho / 1025.0)
    weight = R[i, R_MH] * g
    f0 = 0.0
    f1 = 0.0
    f2 = 0.0
    for j in range(n_b):
        fb = g * (rho * vol[j] - x[N_FIXED + j])
        if j == 0:
            f0, f1, f2 = fb, fb * BG[i, j, B_X], fb * BG[i, j, B_Z]
        else:
            f0 += fb
            f1 += fb * BG[i, j, B_X]
            f2 += fb * BG[i, j, B_Z]
    lift = hull_b + f0 - weight
    mom_x = R[i, R_XB] * hull_b + f1 - R[i, R_XG] * weight
    mom_z = R[i, R_ZB] * hull_b + f2 - R[i, R_ZG] * weight
    fx = lift * s
    fz = -lift * c
    mq = mom_z * s + mom_x * c
    for col in range(N_FIXED):
        dx[col] = 0.0
    if free != 0.0:
        # current and relative velocity (E1, R1)
        wc = x[CUR_SPEED] * 0.0
        u_r = uu - (uc * c - wc * s)
        w_r = w - (uc * s + wc * c)
        length = R[i, R_L]
        half = 0.5 * length
        k_d = 0.5 * rho * R[i, R_CDZ] * R[i, R_B]
        if abs(w_r) >= abs(q) * half:  # no zero-velocity point on the hull (H3, polynomial branch)
            sgn = 1.0 if w_r > 0.0 else (-1.0 if w_r < 0.0 else 0.0)
            zd = -k_d * sgn * (w_r * w_r * length + q * q * R[i, R_L3] / 12.0)
            md = k_d * (-abs(w_r) * q * R[i, R_L3] / 6.0)
        else:
            q_half = q * half
            sr = w_r / q_half
            qq = q * abs(q)
            i0 = qq * R[i, R_L3H] * (2.0 * sr + 2.0 * math.pow(sr, 3.0) / 3.0)
            i1 = -qq * R[i, R_L4H] * (3.0 + 6.0 * sr * sr - math.pow(sr, 4.0)) / 6.0
            zd = -k_d * i0
            md = k_d * i1
        z0 = 0.0
        z1 = 0.0
        cdb = R[i, R_CDBAG]
        for j in range(n_b):
            bx = BG[i, j, B_X]
            v = w_r - bx * q
            zb = -0.5 * rho * cdb * BG[i, j, B_AREA] * abs(v) * v
            if j == 0:
                z0, z1 = zb, zb * -bx
            else:
                z0 += zb
                z1 += zb * -bx
        fz = fz + zd + z0 - R[i, R_CW] * w_r
        mq = mq + md + z1 - R[i, R_CQ] * q
        # residual suction after breakout (S4)
        t_b = x[N_FIXED + 2 * n_b]
        tau_s = R[i, R_TAUS]
        if tau_s > 0.0 and t >= t_b and t - t_b < _SUCTION_SPAN * tau_s:
            elapsed = max(t - t_b, 0.0)
            resid = free * (x[S_BREAK] * math.exp(-elapsed / tau_s))
            fx = fx - resid * s
            fz = fz + resid * c
        # keel contact (S6)
        wd = R[i, R_WD]
        if R[i, R_KC] > 0.0 and depth + half * abs(s) > wd:
            for side in range(2):
                xk = half if side == 0 else -half
                pen = depth - xk * s - wd
                pen_rate = z_rate - free * xk * c * q
                fk = 0.0
                if pen > 0.0:
                    fk = max(R[i, R_KC] * pen + R[i, R_CC] * pen_rate, 0.0)
                fk = free * fk
                fx = fx + fk * s
                fz = fz - fk * c
                mq = mq + xk * fk * c
        # rigid body + added mass (R1)
        m0 = 0.0
        m1 = 0.0
        for j in range(n_b):
            mj = x[N_FIXED + j]
            bx = BG[i, j, B_X]
            bz = BG[i, j, B_Z]
            r2 = bx * bx + bz * bz
            if j == 0:
                m0, m1 = mj, mj * r2
            else:
                m0 += mj
                m1 += mj * r2
        mh = R[i, R_MH]
        mass = mh + m0
        inertia = R[i, R_INERTIA] + R[i, R_IAY] + m1
        z_g = R[i, R_ZG]
        x_g = R[i, R_XG]
        fz = fz + mh * z_g * q * q
        mq = mq - mh * z_g * w * q
        m_az = R[i, R_MAZ]
        m_ax = R[i, R_MAX]
        b = mass + m_az
        e = -mh * x_g
        cc = inertia
        if surge:
            sd = -0.5 * rho * R[i, R_CDX] * R[i, R_B] * R[i, R_H] * abs(u_r) * u_r
            fx = fx - (mass + m_az) * w * q + mh * x_g * q * q + sd - R[i, R_CU] * u_r
            fz = fz + (mass + m_ax) * uu * q
            mq = mq + (m_az - m_ax) * uu * w - mh * x_g * uu * q
            a11 = mass + m_ax
            d = mh * z_g
            det = a11 * (b * cc - e * e) - b * d * d
            udot = ((b * cc - e * e) * fx + e * d * fz - b * d * mq) / det
            wdot = (e * d * fx + (a11 * cc - d * d) * fz - a11 * e * mq) / det
            qdot = (-b * d * fx - a11 * e * fz + a11 * b * mq) / det
            dx[U] = free * udot
        else:
            det = b * cc - e * e
            wdot = (cc * fz - e * mq) / det
            qdot = (-e * fz + b * mq) / det
        dx[W] = free * wdot
        dx[Q] = free * qdot
        dx[DEPTH] = z_rate
        dx[DRIFT] = free * (uu * c + w * s)
        dx[THETA] = free * q
    else:
        dx[XI] = (1.0 - free) * _progress_rate(R, i, max(lift, 0.0))
    dx[SUPPLY] = supply_rate
    i0s = 0.0
    p0s = 0.0
    s0s = 0.0
    r0s = 0.0
    for j in range(n_b):
        if j == 0:
            i0s, p0s, s0s, r0s = inflow[j], purge[j], spill[j] + 0.0, relief[j]
        else:
            i0s += inflow[j]
            p0s += purge[j]
            s0s += spill[j] + 0.0
            r0s += relief[j]
    dx[INJECTED] = i0s
    dx[PURGED] = p0s
    dx[SPILLED] = s0s
    dx[RELIEVED] = r0s
    cmd = min(max(u1, 0.0), 1.0)
    rate = R[i, R_VRATE]
    for j in range(n_b):
        a = x[N_FIXED + n_b + j]
        dx[N_FIXED + n_b + j] = min(max((cmd - a) / R[i, R_TAUV], -rate), rate)
    dx[N_FIXED + 2 * n_b] = 0.0


def _rk4(R, BG, CH, i, n_b, surge, split, t, x, u0, u1, dt, xs, k1, k2, k3, k4, work):
    n = x.shape[0]
    h = 0.5 * dt
    # the current's surge component (E1): the current changes only in the discrete update
    uc = x[CUR_SPEED] * 1.0 * math.cos(x[CUR_DIR] - 0.0)
    _rhs(R, BG, CH, i, n_b, surge, split, t, x, u0, u1, uc, k1, work)
    for c in range(n):
        xs[c] = x[c] + h * k1[c]
    _rhs(R, BG, CH, i, n_b, surge, split, t + h, xs, u0, u1, uc, k2, work)
    for c in range(n):
        xs[c] = x[c] + h * k2[c]
    _rhs(R, BG, CH, i, n_b, surge, split, t + h, xs, u0, u1, uc, k3, work)
    for c in range(n):
        xs[c] = x[c] + dt * k3[c]
    _rhs(R, BG, CH, i, n_b, surge, split, t + dt, xs, u0, u1, uc, k4, work)
    f = dt / 6.0
    for c in range(n):
        x[c] = x[c] + f * (k1[c] + 2.0 * k2[c] + 2.0 * k3[c] + k4[c])


def _update_discrete(R, BG, CH, i, n_b, key, t, x, dt, duration, cur_interval, cur_on, work, flags, cs, flags_part):
    """models.physical.update_discrete for run i, in place; flags = [breakout, surfaced, resettled, exhausted],
    cs = [cos, sin] of the pitch (which the update does not change)."""
    d_top, temp, zrt, p_top, vol, pres, rho_g, hh = (work[0], work[1], work[2], work[3], work[4], work[5], work[6],
                                                     work[11])
    deficit = 0.0
    deficit_r = 0.0
    for j in range(n_b):
        # an outflow that overshot the bag's last gas was never vented: it comes off the counter
        # of that outflow (the relief of a closed bag whose purge valve is shut, else the purge)
        if x[N_FIXED + j] < 0.0:
            if BG[i, j, B_OPEN] == 0.0 and x[N_FIXED + n_b + j] <= 0.0:
                deficit_r = deficit_r - x[N_FIXED + j]
            else:
                deficit = deficit - x[N_FIXED + j]
            x[N_FIXED + j] = 0.0
    if deficit != 0.0:
        x[PURGED] = x[PURGED] - deficit
    if deficit_r != 0.0:
        x[RELIEVED] = x[RELIEVED] - deficit_r
    for j in range(n_b):
        a = min(max(x[N_FIXED + n_b + j], 0.0), 1.0)
        x[N_FIXED + n_b + j] = 0.0 if a < _VALVE_SHUT else a
    x[SUPPLY] = max(x[SUPPLY], 0.0)
    theta = x[THETA]
    c = math.cos(theta)
    s = math.sin(theta)
    rho = R[i, R_RHO]
    g = R[i, R_G]
    # G5 projection (uses the temperatures at the bag tops before the projection)
    _bag_states(R, BG, i, n_b, x, c, s, d_top, temp, zrt, p_top, vol, pres, rho_g, hh)
    spilled = 0.0
    projected = False
    for j in range(n_b):
        vmax = BG[i, j, B_VMAX]
        p_mouth = R[i, R_PATM] + rho * g * (d_top[j] + BG[i, j, B_MOUTH])
        m_full = p_mouth * vmax / zrt[j]
        excess = max(x[N_FIXED + j] - m_full, 0.0) if BG[i, j, B_OPEN] != 0.0 else 0.0
        if excess != 0.0:
            projected = True
        x[N_FIXED + j] = x[N_FIXED + j] - excess
        spilled = excess if j == 0 else spilled + excess
    x[SPILLED] = x[SPILLED] + spilled
    if projected:  # the bag states follow the projected masses (else they are those just computed)
        _bag_states(R, BG, i, n_b, x, c, s, d_top, temp, zrt, p_top, vol, pres, rho_g, hh)
    total = 0.0
    fill = 0.0
    p_max = pres[0]
    fb = 0.0
    for j in range(n_b):
        total = vol[j] if j == 0 else total + vol[j]
        fill_j = vol[j] / BG[i, j, B_VMAX]
        fill = fill_j if j == 0 else max(fill, fill_j)
        p_max = max(p_max, pres[j])
        f = g * (rho * vol[j] - x[N_FIXED + j])
        fb = f if j == 0 else fb + f
    x[VOLUME] = total
    x[MAX_FILL] = _pk._nanmax(x[MAX_FILL], fill)
    depth = x[DEPTH]
    hull_b = rho * g * R[i, R_DISP] + R[i, R_COMP] * (R[i, R_WD] - depth) * (rho / 1025.0)
    lift = hull_b + fb - R[i, R_MH] * g
    attached = x[ATTACHED] > 0.5
    uplift = max(lift, 0.0)
    breakout = attached and (uplift > 0.0) and ((x[XI] >= 1.0) or (uplift >= R[i, R_IMM] * R[i, R_SREF]))
    if breakout:
        x[ATTACHED] = 0.0
        x[N_FIXED + 2 * n_b] = t
        x[S_BREAK] = uplift
    free = not attached
    ascent = (x[U] * s - x[W] * c) * (1.0 if free else 0.0)
    landed = free and (depth >= R[i, R_WD] - _LANDED_M)
    resettled = landed and (lift < 0.0) and (ascent <= 0.0)
    # surfacing (models.physical.surfacing): a hull end or a bag top at z = 0
    part = -1
    shallowest = 0.0
    for j in range(n_b):
        if d_top[j] <= 0.0 and (part < 1 or d_top[j] < shallowest):
            part = j + 1
            shallowest = d_top[j]
    if part < 0 and depth - 0.5 * R[i, R_L] * abs(s) <= 0.0:
        part = 0
    surfaced = free and part >= 0
    flags_part[0] = part if surfaced else -1
    exhausted = False
    if attached:
        ms = x[SUPPLY]
        p_s = R[i, R_Z] * max(ms, 0.0) * R[i, R_RS] * R[i, R_ST] / R[i, R_SVOL]
        empty = (ms <= 1e-9) or (p_s <= p_max * (1.0 + 1e-6))
        if CH.shape[1]:
            empty = empty and (_charges_left(CH, t) <= 1e-9)
        if empty:
            rate = _progress_rate(R, i, uplift)
            remaining = duration - t
            hopeless = (rate <= 0.0) or ((1.0 - x[XI]) > rate * remaining)
            exhausted = (not breakout) and hopeless
    # current (E1): exact Gauss-Markov step every update interval
    if cur_on:
        kf = np.rint(t / cur_interval)
        if abs(t - kf * cur_interval) < 0.5 * dt:
            k = np.int64(kf)
            mu = R[i, R_CMU]
            decay_arg = -mu * cur_interval
            decay = math.exp(decay_arg)
            root = math.sqrt(-math.expm1(2.0 * decay_arg))
            n0 = _normal(key, 2, k, 2, 0)
            n1 = _normal(key, 2, k, 2, 1)
            mean0, mean1 = R[i, R_CMS], R[i, R_CMD]
            speed = mean0 + (x[CUR_SPEED] - mean0) * decay + R[i, R_CSS] * root * n0
            x[CUR_SPEED] = max(speed, 0.0)
            x[CUR_DIR] = mean1 + (x[CUR_DIR] - mean1) * decay + R[i, R_CSD] * root * n1
    cs[0] = c
    cs[1] = s
    flags[0] = breakout
    flags[1] = surfaced
    flags[2] = resettled
    flags[3] = exhausted


def _kernel_py(R, BG, CH, C, X, PID, keys, surge, split, cur_on, sensor_dt, rate_tau, kind, n_steps, dt, ctrl_every,
               out_every, aligned, duration, cur_interval, fz_mode, codes, in_kind, in_par, in_count, ant, conn,
               rule_w, live, live_rows, sets, win_lo, win_hi, y, mid, lut_lo, lut_hi, lut, states, signals, reason,
               end_time, breakout_time, extrema, end_step, surfaced_part):
    n_runs, n_states = X.shape
    n_b = BG.shape[1]
    n_out = states.shape[1]
    n_mf = in_kind.shape[1]
    rate_gain = -math.expm1(-sensor_dt / rate_tau) if rate_tau > 0.0 else 1.0
    for i in prange(n_runs):
        x = X[i]
        pid = PID[i]
        key = keys[i]
        mu = np.empty((in_kind.shape[0], n_mf))
        w = np.empty(max(ant.shape[0], 1))
        acc = np.empty(sets.shape[1])
        bw = np.empty(max(sets.shape[0], 1))
        cache = np.full(3, np.nan)
        work = np.zeros((12, max(n_b, 1)))
        xs = np.empty(n_states)
        k1 = np.empty(n_states)
        k2 = np.empty(n_states)
        k3 = np.empty(n_states)
        k4 = np.empty(n_states)
        flags = np.zeros(4, dtype=np.bool_)
        flags_cs = np.zeros(2)  # cos and sin of the pitch after the step (from _update_discrete)
        part_code = np.full(1, -1, dtype=np.int64)
        u = np.zeros(2)
        ctrl_u = np.zeros(2)
        sig = np.zeros(5)
        max_ascent = -np.inf
        max_theta = 0.0
        max_q = 0.0
        min_depth = np.inf
        sensed_depth = np.nan
        sensed_rate = 0.0
        last_read = -np.inf
        sigma_p = R[i, R_SIGP]
        res_p = R[i, R_RESP]
        rho = R[i, R_RHO]
        g = R[i, R_G]
        p_atm = R[i, R_PATM]
        out_index = 0
        last = n_steps - 1
        for k in range(n_steps):
            t = k * dt
            if k % ctrl_every == 0:
                # Sensors.read: pressure depth and the filtered ascent rate every sensor_dt
                if t - last_read >= sensor_dt - 1e-9:
                    ks = np.int64(np.rint(t / sensor_dt))
                    normal = _normal(key, 1, ks, 1, 0) if sigma_p > 0.0 else 0.0
                    p = p_atm + rho * g * x[DEPTH]
                    p = p + 0.0 + sigma_p * normal
                    if res_p > 0.0:
                        p = res_p * math.floor(p / res_p + 0.5)
                    d = (p - p_atm) / (rho * g)
                    if math.isfinite(last_read):
                        raw = (sensed_depth - d) / sensor_dt
                        sensed_rate = sensed_rate + rate_gain * (raw - sensed_rate)
                    sensed_depth = d
                    last_read = ks * sensor_dt
                theta = x[THETA]
                attached = x[ATTACHED] > 0.5
                rate = 0.0 if attached else sensed_rate
                _pk._lift_control(C, i, sensed_depth, -x[Q], -theta, rate / math.cos(theta),
                                  R[i, R_WD] - sensed_depth, x[VOLUME], attached, rate, kind, pid, fz_mode, codes,
                                  in_kind, in_par, in_count, ant, conn, rule_w, live, live_rows, sets, win_lo, win_hi,
                                  y, mid, lut_lo, lut_hi, lut, mu, w, acc, bw, cache, ctrl_u, sig)
                u[0] = ctrl_u[0]
                u[1] = ctrl_u[1]
                # realised flows at local pressure, logged at output times (models.physical.flows)
                if (not aligned) or k % out_every == 0:
                    c = math.cos(theta)
                    s = math.sin(theta)
                    _bag_states(R, BG, i, n_b, x, c, s, work[0], work[1], work[2], work[3], work[4], work[5],
                                work[6], work[11])
                    _flows(R, BG, CH, i, n_b, t, x, u[0], split, work[4], work[5], work[6], work[1], work[3],
                           work[7], work[8], work[10], work[11])
                    fr = 0.0
                    pr = 0.0
                    for j in range(n_b):
                        fj = work[7, j] / work[6, j]
                        pj = work[8, j] / work[6, j]
                        fr = fj if j == 0 else fr + fj
                        pr = pj if j == 0 else pr + pj
                    sig[0] = fr
                    sig[1] = pr
                else:
                    sig[0] = 0.0
                    sig[1] = 0.0
            if k % out_every == 0:
                for col in range(n_states):
                    states[i, out_index, col] = x[col]
                for col in range(5):
                    signals[i, out_index, col] = sig[col]
                out_index += 1
            _rk4(R, BG, CH, i, n_b, surge, split, t, x, u[0], u[1], dt, xs, k1, k2, k3, k4, work)
            t_end = t + dt
            _update_discrete(R, BG, CH, i, n_b, key, t_end, x, dt, duration, cur_interval, cur_on, work, flags,
                             flags_cs, part_code)
            free = 1.0 - x[ATTACHED]
            ascent = (x[U] * flags_cs[1] - x[W] * flags_cs[0]) * free
            max_ascent = _pk._nanmax(max_ascent, ascent)
            max_theta = _pk._nanmax(max_theta, abs(x[THETA]))
            max_q = _pk._nanmax(max_q, abs(x[Q]))
            min_depth = _pk._nanmin(min_depth, x[DEPTH])
            if flags[0] and math.isnan(breakout_time[i]):
                breakout_time[i] = t_end
            finite = True
            for col in range(n_states - 1):
                if not math.isfinite(x[col]):
                    finite = False
            ended = False
            if not finite:
                reason[i] = 4
                ended = True
            else:
                if flags[1]:
                    reason[i] = 1
                    surfaced_part[i] = part_code[0]
                    ended = True
                if flags[2]:
                    reason[i] = 2
                    ended = True
                if flags[3]:
                    reason[i] = 3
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
    for i in prange(n_runs):
        for o in range(end_step[i] // out_every + 1, n_out):
            for col in range(n_states):
                states[i, o, col] = X[i, col]
            for col in range(5):
                signals[i, o, col] = 0.0


_HELPERS = ("_splitmix", "_uniform", "_normal", "_segment_area", "_shape_volume_at", "_shape_section_at",
            "_shape_root", "_bag_states", "_orifice", "_flows", "_charges_left", "_progress_rate", "_rhs", "_rk4",
            "_update_discrete")

_INLINE = {"_bag_states": "always", "_flows": "always", "_orifice": "always", "_progress_rate": "always"}

prange = range  # numba.prange once built


def _build():
    _pk._kernel()  # the shared controller helpers (compiled, cached); the install hint without numba
    import numba

    module = globals()
    module["prange"] = numba.prange
    for name in _HELPERS:
        if not hasattr(module[name], "py_func"):
            module[name] = numba.njit(cache=True, error_model="numpy", inline=_INLINE.get(name, "never"))(module[name])
    return numba.njit(parallel=True, cache=True, error_model="numpy")(_kernel_py)


def _kernel():
    if "kernel" not in _STATE:
        _STATE["kernel"] = _build()
    return _STATE["kernel"]


# ---------------------------------------------------------------------------- entry point


def simulate_physical_numba(params, keys, controller, x0, duration, output_interval, signal_names=(),
                            progress=None):
    """Physical-mode closed loop of a batch in the numba kernel; same result as the numpy engine.

    Parameters
    ----------
    params : refloat.models.physical.PhysicalParams
        Plant parameters, fields scalar or per run (``stack_params``).
    keys : numpy.ndarray of uint64
        Per-run random keys (:func:`refloat.models.physical.seed_keys`).
    controller : refloat.control.supervisor.LiftController
        The controller, already ``reset(n_runs)``.
    x0 : numpy.ndarray
        Initial state after the first ``update_discrete``, shape (n_runs, n_states).
    duration, output_interval : float
        End time and output interval [s]; the step is ``params.time_step``.
    signal_names : sequence of str
        Signals to store, a subset of ``paper_numba.KNOWN_SIGNALS``.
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
        If the plant or the controller uses something the kernel does not implement (the
        caller then uses the numpy engine).
    """
    from refloat.models import physical

    kernel = _kernel()  # builds the paper kernel's helpers first (the install hint without numba)
    p = params
    _pk._check_request(controller, signal_names)
    x = np.array(x0, dtype=float, copy=True)
    n_runs, n_states = x.shape
    if n_states != physical.N_FIXED + 2 * p.n_bags + 1:
        raise ValueError(f"x0: expected {physical.N_FIXED + 2 * p.n_bags + 1} state columns, got {n_states}")
    fuzzy = _pk._fuzzy_args(controller)
    run = _run_table(p, n_runs)
    bags = _bag_table(p, n_runs)
    charges = np.vstack([np.asarray(p.charge_fire, dtype=float), np.asarray(p.charge_burn, dtype=float),
                         np.asarray(p.charge_mass, dtype=float)]).reshape(3, -1)
    ctrl = _pk._controller_table(controller, n_runs)
    pid_state = _pk._pid_table(controller, n_runs)
    dt = float(p.time_step)
    n_steps = int(round(duration / dt))
    ctrl_every = max(1, int(round(controller.sample_time / dt)))
    out_every = max(1, int(round(output_interval / dt)))
    ratio = output_interval / controller.sample_time
    aligned = abs(ratio - round(ratio)) < 1e-9
    out = _pk._outputs(n_runs, n_states, n_steps, dt, out_every)
    cur_on = bool(np.any(np.asarray(p.current_sigma) > 0.0))
    parts = np.full(n_runs, -1, dtype=np.int64)
    if progress is not None:
        progress(0.0)
    kernel(run, bags, charges, ctrl, x, pid_state, np.ascontiguousarray(keys, dtype=np.uint64), bool(p.surge),
           bool(p.split_capacity), cur_on, float(p.sensor_dt), float(p.rate_tau),
           np.int64(_pk._KINDS[controller.kind]), np.int64(n_steps), dt, np.int64(ctrl_every), np.int64(out_every),
           bool(aligned), float(p.duration), float(p.current_interval), *fuzzy, out["states"], out["signals"],
           out["reason"], out["end_time"], out["breakout_time"], out["extrema"], out["end_step"], parts)
    if progress is not None:
        progress(1.0)
    result = _pk._finish(controller, pid_state, out, signal_names, physical.state_names(p.n_bags))
    result.surfaced_part = np.array([physical.surfaced_part_name(c) if r == "surfaced" else ""
                                     for c, r in zip(parts, result.termination_reason)], dtype=object)
    return result
