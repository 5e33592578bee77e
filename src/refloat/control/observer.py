"""In-loop estimate of the net buoyancy error and breakout by observation (docs/design.md D17, D18).

**The estimate (D17).** The lift controllers take the plan's wet weight as the truth: the gas they
aim at is the plan's neutral volume. Any error in it (wet weight, trapped air, a slow leak, the drag
the design model assumes) leaves the SMC inside its boundary layer with a standing depth offset
phi dF / (eta |p_h| M_e), or sinks a heavy hull back to the seabed. A disturbance observer on heave
estimates that error as one force F (positive: the hull is heavier than planned) from the
measurements the controllers already have (depth, gas volume); the controllers add F to the load
their neutral volume balances.

Model (up positive, height h = water depth - depth):

    h' = v
    v' = (L - F - c v - c_q v |v|) / M_e,        L = (rho - rho_g(z)) g (V - V_n,plan(z))
    F' = 0

with M_e, c, c_q handed in by the plan (:mod:`refloat.plan.observer`). With a = -c / M_e the observer

    e   = h_meas - h^
    h^' = v^ + l1 e
    v^' = (L - F^ - c v^ - c_q v^ |v^|) / M_e + l2 e
    F^' = -l3 e

has the error polynomial s^3 + (l1 - a) s^2 + (l2 - a l1) s + l3 / M_e; the gains place it at
(s + w)^3: l1 = 3 w + a, l2 = 3 w^2 + a l1, l3 = M_e w^3. It is stepped at the controller's samples
(forward Euler). Schedule: w_fast for ``t_fast`` after the hull leaves the seabed, then w_slow.
While the hull is held the observer only tracks the depth (F^ is held); while an actuator saturated
at the last sample F^ is not integrated (anti-windup). After a gap of more than a few samples (a
sensor dropout) h^ restarts from the measurement.

**Breakout by observation (D18).** While the hull is held the demand allows for a suction a G on top
of the plan's wet weight G; a stepped breakout starts a at ``brk_start`` (below 0: the wreck may be
lighter than planned) and raises it by ``brk_step`` each time the gas has reached the step's demand
and held it for ``brk_hold`` without the hull moving, up to ``brk_cap``. Once the hull is seen to
move (the load cell lets go) the allowance at release ramps out of the demand over ``est_ramp``
instead of dropping out as a step. The fill of [V18] ((1 + k_p) G, or the staged fraction) is the
special case start = cap.

Everything here is jitable and reads the controller's record and state only. When ``est_on`` and
``brk_on`` are 0 the functions give exactly the plan's demand (0.0 added).
"""

from __future__ import annotations

import math

import numpy as np

from refloat._jit import jitable
from refloat.models.paper import neutral_gas_volume

__all__ = ["OBSERVER_FIELDS", "N_OBSERVER_STATE", "INITIAL_STATE", "OFF_VALUES", "observer_update",
           "estimated_load", "suction_allowance", "releasing", "observer_bandwidth", "mark_saturation", "lift_per_m3", "release_vent_opening", "boyle_ratio", "EST_F", "EST_STAGE", "EST_FA"]

#: The observer's and the stepped breakout's record fields (appended to the lift controller's record).
OBSERVER_FIELDS = [
    ("est_on", "f8"),  # 1: the observer runs and its estimate corrects the demand
    ("est_mass", "f8"),  # M_e [kg]
    ("est_damping", "f8"),  # linear heave damping c [N s/m]
    ("est_quadratic", "f8"),  # quadratic heave drag c_q [N s^2/m^2]
    ("est_w_fast", "f8"),  # [rad/s]
    ("est_w_slow", "f8"),  # [rad/s]
    ("est_t_fast", "f8"),  # fast phase after release [s]
    ("est_ramp", "f8"),  # the suction allowance ramps out over this after release [s]
    ("est_limit", "f8"),  # |F^| bound [N]
    ("brk_on", "f8"),  # 1: stepped breakout (the allowance steps up with hold points)
    ("brk_start", "f8"),  # first allowance [x G]
    ("brk_step", "f8"),  # allowance step [x G]
    ("brk_hold", "f8"),  # hold at each step [s]
    ("brk_cap", "f8"),  # largest allowance [x G]
    ("est_integral", "f8"),  # integral gain on the depth error in the hold window [N/(m s)]
    ("est_window", "f8"),  # the hold window: |depth - target| below this [m]
    ("est_decay", "f8"),  # 1: the allowance decays as e^(-t / est_ramp) after release (S4); 0: linear ramp
    ("est_dump", "f8"),  # 1: after release the purge vents the gas above the demand whichever way the supervisor points (D18)
    ("est_boyle", "f8"),  # 1: F is split into a constant part and a gas pocket's part that grows by Boyle's law
    ("est_sigma_m", "f8"),  # prior std of the constant part [N]
    ("est_sigma_a", "f8"),  # prior std of the pocket's part, as its lift at the seabed [N]
    ("est_noise_gain", "f8"),  # std(F^) / w^(5/2) for the depth noise [N s^(5/2)]
    ("est_noise_floor", "f8"),  # std(F^) at least [N]
    ("est_deadband", "f8"),  # the integral holds while |depth - target| is below this [m]
    ("est_close_rate", "f8"),  # the hull closes on the target if |v| / |depth error| is at least this [1/s]
    ("est_vent_rate", "f8"),  # the purge's capacity, every valve open, at the seabed at the breakout fill [m^3/s]
]

#: The per-run state: h^ [m], v^ [m/s], F^ [N], release time [s] (NaN while held), last update
#: time [s], last command saturated (0/1), the breakout allowance [x G], the time its step was
#: reached [s] (NaN until it is), the allowance at release [x G]; the Boyle split: the regressor k
#: at the last sample [-] (NaN until the first free sample), the constant part F_m [N], the pocket's
#: part F_a [N] and their covariance P11, P12, P22 [N^2]; the measured uplift over the plan's wet
#: weight at release [N]; the hold window's integral of the depth error [N].
(EST_H, EST_V, EST_F, EST_T_RELEASE, EST_T_LAST, EST_SAT, EST_STAGE, EST_T_REACHED, EST_A_RELEASE,
 EST_K, EST_FM, EST_FA, EST_P11, EST_P12, EST_P22, EST_S_RELEASE, EST_I) = range(17)
N_OBSERVER_STATE = 17

#: After a gap of more than this many samples h^ restarts from the measurement (a sensor dropout).
_GAP_SAMPLES = 5.0

#: The block of a run before its first sample (the stage is set at the first sample).
INITIAL_STATE = np.array([np.nan, 0.0, 0.0, np.nan, np.nan, 0.0, np.nan, np.nan, 0.0,
                          np.nan, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])

#: The record values of an observer and a stepped breakout that are off.
OFF_VALUES = dict(est_on=0.0, est_mass=1.0, est_damping=0.0, est_quadratic=0.0, est_w_fast=0.0, est_w_slow=0.0,
                  est_t_fast=0.0, est_ramp=0.0, est_limit=0.0, brk_on=0.0, brk_start=0.0, brk_step=0.0,
                  brk_hold=0.0, brk_cap=0.0, est_integral=0.0, est_window=0.0, est_decay=0.0, est_dump=0.0,
                  est_boyle=0.0, est_sigma_m=0.0, est_sigma_a=0.0, est_noise_gain=0.0, est_noise_floor=0.0, est_deadband=0.0, est_close_rate=0.0, est_vent_rate=0.0)


@jitable
def lift_per_m3(depth, cp):
    """Net lift of one cubic metre of gas at ``depth``, (rho - rho_g) g [N/m^3], by the record's gas law."""
    return 1.0 / neutral_gas_volume(depth, cp["water_depth"], 0.0, 0.0, 0.0, cp["rho_reference"], cp["rho"],
                                    cp["gravity"], cp["p_atm"], cp["temperature"], cp["molar_mass"], 1.0)


@jitable
def boyle_ratio(depth, cp):
    """The net lift of a fixed mass of gas at ``depth`` over its net lift at the seabed [-].

    (rho / rho_g(z) - 1) / (rho / rho_g(seabed) - 1): about p_seabed / p(z), 1 at the seabed and
    25 at 10 m from 250 m. A pocket of gas trapped in the hull lifts F_a times this.
    """
    # the gas density from the record's gas law, rho_g = rho - (rho - rho_g) g / g (the controllers
    # evaluate no gas law of their own)
    rho = cp["rho"]
    g = cp["gravity"]
    here = rho - lift_per_m3(depth, cp) / g
    seabed = rho - lift_per_m3(cp["water_depth"], cp) / g
    return (rho / here - 1.0) / (rho / seabed - 1.0)


@jitable
def _boyle_feed_forward(depth, cp, cs, i0):
    """Move F^ by the pocket's part as the hull changes depth: F_a (k(z) - k(z_last)) [N]; returns k.

    Between two samples the constant part of the error stays, the pocket's lift follows Boyle's law:
    with F_a known the controllers see the pocket's growth as it happens instead of 3 F'/w later.
    """
    k = boyle_ratio(depth, cp)
    k_last = cs[i0 + EST_K]
    if k_last == k_last:
        limit = cp["est_limit"]
        f = cs[i0 + EST_F] + cs[i0 + EST_FA] * (k - k_last)
        cs[i0 + EST_F] = f if f < limit else limit
        if cs[i0 + EST_F] < -limit:
            cs[i0 + EST_F] = -limit
    cs[i0 + EST_K] = k
    return k


@jitable
def _boyle_split(k, w, cp, cs, i0):
    """One Kalman update of the split F^ = F_m + F_a k, the regressor k = :func:`boyle_ratio`.

    The measurement is the observer's F^ with the variance of its depth noise at the bandwidth w,
    (g w^(5/2))^2 (at least the floor), counted once per time constant 1/w (the samples between are
    not independent): r = var / (w T). The split is what tells a pocket from a weight: a constant
    error is the same at every depth, a pocket's grows as k as the hull rises.
    """
    t_s = cp["sample_time"]
    sigma = cp["est_noise_gain"] * w ** 2.5
    if sigma < cp["est_noise_floor"]:
        sigma = cp["est_noise_floor"]
    r = sigma * sigma / max(w * t_s, 1e-12) if w * t_s < 1.0 else sigma * sigma
    p11 = cs[i0 + EST_P11]
    p12 = cs[i0 + EST_P12]
    p22 = cs[i0 + EST_P22]
    p1 = p11 + p12 * k
    p2 = p12 + p22 * k
    s = p1 + k * p2 + r
    if not s > 0.0:
        return
    innov = cs[i0 + EST_F] - (cs[i0 + EST_FM] + cs[i0 + EST_FA] * k)
    cs[i0 + EST_FM] += p1 / s * innov
    cs[i0 + EST_FA] += p2 / s * innov
    if cs[i0 + EST_FA] > 0.0:
        # a pocket only lifts (F_a <= 0): a load that grows as the hull rises is no gas, so the
        # constant part takes it (the fit at this depth unchanged)
        cs[i0 + EST_FM] += cs[i0 + EST_FA] * k
        cs[i0 + EST_FA] = 0.0
    cs[i0 + EST_P11] = p11 - p1 * p1 / s
    cs[i0 + EST_P12] = p12 - p1 * p2 / s
    cs[i0 + EST_P22] = p22 - p2 * p2 / s


@jitable
def estimated_load(cp, cs, i0):
    """The load the neutral volume carries beyond the plan's wet weight: F^ plus the hold window's
    integral [N] (exactly 0.0 when off)."""
    if cp["est_on"] > 0.5:
        return cs[i0 + EST_F] + cs[i0 + EST_I]
    return 0.0


@jitable
def suction_allowance(t, attached, volume, wet, cp, cs, i0):
    """The suction the demand allows for [N] with the stepped breakout and the ramp at release.

    ``wet`` is the plan's wet weight G [N]. While held: a G, a stepped up after each hold with the
    gas at the step's demand; once free the allowance at release ramps out over ``est_ramp``.
    """
    a = cs[i0 + EST_STAGE]
    if a != a:
        a = cp["brk_start"]
        cs[i0 + EST_STAGE] = a
    if attached:
        cs[i0 + EST_A_RELEASE] = a
        if cp["brk_on"] > 0.5 and a < cp["brk_cap"]:
            target = neutral_gas_volume(cp["water_depth"], cp["water_depth"], cp["mass"], cp["displacement"],
                                        cp["compressibility"], cp["rho_reference"], cp["rho"], cp["gravity"],
                                        cp["p_atm"], cp["temperature"], cp["molar_mass"], a * wet)
            reached = cs[i0 + EST_T_REACHED]
            # the step is reached once the gas is within half a step of its demand
            tolerance = 0.5 * cp["brk_step"] * wet / lift_per_m3(cp["water_depth"], cp)
            if reached != reached:
                if volume >= target - tolerance:
                    cs[i0 + EST_T_REACHED] = t
            elif t - reached >= cp["brk_hold"] - 1e-9:
                a = min(a + cp["brk_step"], cp["brk_cap"])
                cs[i0 + EST_STAGE] = a
                cs[i0 + EST_T_REACHED] = np.nan
        return a * wet
    released = cs[i0 + EST_T_RELEASE]
    if released != released:
        released = t  # the first free sample
        cs[i0 + EST_T_RELEASE] = t
        # the uplift the seabed let go of, measured: the gas's net lift over the plan's wet weight
        neutral = neutral_gas_volume(cp["water_depth"], cp["water_depth"], cp["mass"], cp["displacement"],
                                     cp["compressibility"], cp["rho_reference"], cp["rho"], cp["gravity"],
                                     cp["p_atm"], cp["temperature"], cp["molar_mass"], 0.0)
        cs[i0 + EST_S_RELEASE] = lift_per_m3(cp["water_depth"], cp) * (volume - neutral)
    ramp = cp["est_ramp"]
    if ramp > 0.0:
        if cp["est_decay"] > 0.5:  # the seabed's residual suction S e^(-t / tau_s) (physical S4)
            x = (t - released) / ramp
            if x < 40.0:
                if cp["est_on"] > 0.5:
                    # S4's residual is the uplift at release less the weight error, (S_rel - F) e^(-x):
                    # at release the hull held by the seabed carried exactly its lift, whatever it weighs,
                    # and the weight shows only as the suction lets go. Taking the plan's allowance a G
                    # as the residual read a lighter hull's extra suction as weight (F^ +5 % of G in the
                    # first second, a fill into the surge) and a heavier hull's as lightness (a resettle)
                    residual = cs[i0 + EST_S_RELEASE] - cs[i0 + EST_F]
                    return (residual if residual > 0.0 else 0.0) * math.exp(-x)
                return cs[i0 + EST_A_RELEASE] * wet * math.exp(-x)
        else:
            left = 1.0 - (t - released) / ramp
            if left > 0.0:
                return cs[i0 + EST_A_RELEASE] * wet * left
    return 0.0


#: The dump after release lasts while the residual suction the plan expects is above this fraction
#: of the allowance at release (e^-x = 1 %: x = ln 100) [-].
_DUMP_RESIDUAL = 0.01


@jitable
def releasing(t, attached, cp, cs, i0):
    """Whether the hull has just let go and its breakout gas is being vented (D18; False when off).

    From the first free sample while the seabed's residual suction the plan expects (a e^(-t / ramp),
    or the linear ramp) is above 1 % of the allowance at release. In that window the purge vents
    whatever gas is above the demand, whichever way the supervisor points: the residual suction lets
    go of the excess lift at 1/tau_s, faster than the supervisor, which purges only once the ascent
    rate has built up, would open the valves.
    """
    if attached or cp["est_dump"] < 0.5:
        return False
    released = cs[i0 + EST_T_RELEASE]
    if released != released:
        return True  # the first free sample (the allowance sets the release time at this sample)
    ramp = cp["est_ramp"]
    window = ramp * math.log(1.0 / _DUMP_RESIDUAL) if cp["est_decay"] > 0.5 else ramp
    return t - released < window


@jitable
def release_vent_opening(residual, depth, cp):
    """The purge opening that vents the gas the residual suction lets go of, as it lets go [-].

    The residual R e^(-t / tau_s) frees lift at R / tau_s; the gas carrying it, R / (tau_s (rho - rho_g) g)
    m^3/s, over the valves' capacity Q. The purge PI alone follows a demand falling at 1/tau_s with its
    lag (w_n ~ 1/(5 (T + tau_v)), as slow as tau_s): the gas stayed 5-8 % of G above the demand for
    a second and a half, and a light hull surged past the ascent limit.
    """
    if cp["est_vent_rate"] <= 0.0 or cp["est_ramp"] <= 0.0 or residual <= 0.0:
        return 0.0
    return residual / (cp["est_ramp"] * lift_per_m3(depth, cp) * cp["est_vent_rate"])


@jitable
def mark_saturation(saturated, cs, i0):
    """Record whether this sample's command saturated an actuator (F^ is frozen at the next sample)."""
    cs[i0 + EST_SAT] = 1.0 if saturated else 0.0


@jitable
def observer_bandwidth(since_release, cp):
    """The observer's w [rad/s] ``since_release`` [s] after the hull let go: w_fast while the suction
    allowance ramps out, then swept geometrically down to w_slow by ``est_t_fast``, then w_slow.

    A step from w_fast to w_slow would hand the slow phase whatever the fast estimate's noise was at
    that sample (measured: +-3 % of G on the packaged pontoon, kept as a bias for minutes and turned
    into an overshoot); the sweep averages it out as the bandwidth falls.
    """
    w_fast = cp["est_w_fast"]
    w_slow = cp["est_w_slow"]
    start = cp["est_ramp"]
    end = cp["est_t_fast"]
    if since_release < start:
        return w_fast
    if since_release >= end or end <= start:
        return w_slow
    return w_fast * (w_slow / w_fast) ** ((since_release - start) / (end - start))


@jitable
def observer_update(t, depth, volume, attached, allowance, cp, cs, i0):
    """One sample of the observer (module docstring); returns the load the demand adds, F^ plus the hold window's integral [N]. Does nothing when off.

    Parameters
    ----------
    t : float
        Time [s].
    depth, volume : float
        Measured depth [m] and gas volume at local pressure [m^3].
    attached : bool
        The hull is held by the seabed.
    allowance : float
        The suction the demand allows for now (:func:`suction_allowance`) [N]: once free, the load the
        model knows of besides the plan's wet weight (the seabed's residual suction), so F^ does not
        learn it as weight.
    cp : numba record
        The controller's record (the lift fields and :data:`OBSERVER_FIELDS`).
    cs : numpy.ndarray
        The run's controller state; the observer's block starts at ``i0``.
    """
    h = cp["water_depth"] - depth
    last = cs[i0 + EST_T_LAST]
    dt = t - last
    cs[i0 + EST_T_LAST] = t
    if attached:
        cs[i0 + EST_H] = h
        cs[i0 + EST_V] = 0.0
        cs[i0 + EST_T_RELEASE] = np.nan
        cs[i0 + EST_K] = np.nan
        return cs[i0 + EST_F] + cs[i0 + EST_I]
    if cs[i0 + EST_T_RELEASE] != cs[i0 + EST_T_RELEASE]:
        cs[i0 + EST_T_RELEASE] = t
    # the Boyle split runs in the slow phase only: the fast phase's F^ is still converging on the
    # weight, and a drift of F^ while k has hardly changed would be read as a pocket's
    boyle = cp["est_boyle"] > 0.5 and t - cs[i0 + EST_T_RELEASE] >= cp["est_t_fast"]
    k = 1.0
    if boyle:
        if cs[i0 + EST_K] != cs[i0 + EST_K]:  # the first slow sample: the prior, all of F^ constant
            cs[i0 + EST_FM] = cs[i0 + EST_F]
            cs[i0 + EST_FA] = 0.0
            cs[i0 + EST_P11] = cp["est_sigma_m"] ** 2
            cs[i0 + EST_P12] = 0.0
            cs[i0 + EST_P22] = cp["est_sigma_a"] ** 2
        k = _boyle_feed_forward(depth, cp, cs, i0)
    if last != last or cs[i0 + EST_H] != cs[i0 + EST_H] or dt > _GAP_SAMPLES * cp["sample_time"]:
        cs[i0 + EST_H] = h  # first free sample, or after a gap: start from the measurement
        if last != last:
            cs[i0 + EST_V] = 0.0
        return cs[i0 + EST_F] + cs[i0 + EST_I]
    plan_neutral = neutral_gas_volume(depth, cp["water_depth"], cp["mass"], cp["displacement"], cp["compressibility"],
                                      cp["rho_reference"], cp["rho"], cp["gravity"], cp["p_atm"], cp["temperature"],
                                      cp["molar_mass"], 0.0)
    lift = lift_per_m3(depth, cp) * (volume - plan_neutral) - allowance
    m_e = cp["est_mass"]
    c = cp["est_damping"]
    a = -c / m_e
    w = observer_bandwidth(t - cs[i0 + EST_T_RELEASE], cp)
    l1 = 3.0 * w + a
    l2 = 3.0 * w * w + a * l1
    l3 = m_e * w * w * w
    h_hat = cs[i0 + EST_H]
    v_hat = cs[i0 + EST_V]
    f_hat = cs[i0 + EST_F]
    e = h - h_hat
    cs[i0 + EST_H] = h_hat + dt * (v_hat + l1 * e)
    drag = c * v_hat + cp["est_quadratic"] * v_hat * abs(v_hat)
    cs[i0 + EST_V] = v_hat + dt * ((lift - f_hat - drag) / m_e + l2 * e)
    if cs[i0 + EST_SAT] < 0.5:
        f_new = f_hat - dt * l3 * e
        limit = cp["est_limit"]
        if f_new > limit:
            f_new = limit
        elif f_new < -limit:
            f_new = -limit
        cs[i0 + EST_F] = f_new
        # in the hold window the slow phase also integrates the depth error: whatever the noise and the
        # valves' dither leave as a standing offset is read as load (a hull too deep needs more gas);
        # not while the hull is closing on the target at least at the integral's own rate, or the
        # approach winds it up into an overshoot (a hull creeping at a tenth of a millimetre a second
        # is not closing: it hung 1.05 m deep, outside the band, to the end)
        offset = depth - cp["target_depth"]
        closing = offset * v_hat > 0.0 and abs(v_hat) >= cp["est_close_rate"] * abs(offset)
        # The integral is a load of its own beside F^: written into F^ it was undone by the observer,
        # which pulls F^ back to the force the hull's motion shows (a hull at rest 1 m deep is neutral
        # there, and F^ is right), and the hull hung outside the band
        # and only outside the inner half of the band: it is there to bring a standing offset into the
        # band, not to zero it; integrating to zero against the supervisor's small authority near zero
        # error held the packaged pontoon in a +-0.3 m, 180 s limit cycle, 0.31 m over its target
        if w == cp["est_w_slow"] and cp["est_deadband"] < abs(offset) < cp["est_window"] and not closing:
            cs[i0 + EST_I] = min(max(cs[i0 + EST_I] + dt * cp["est_integral"] * offset, -limit), limit)
        if boyle:
            _boyle_split(k, w, cp, cs, i0)
    return cs[i0 + EST_F] + cs[i0 + EST_I]
