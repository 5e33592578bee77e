"""Seabed: breakout progress, immediate breakout, release transient, keel contact, soils.

Pure functions of numbers or numpy arrays (those the plant calls compiled into the engine as they are) (docs/PHYSICS.md S1-S6 and [V18] eq. 10). Every argument broadcasts,
so batches of shape ``(n_runs,)`` pass straight through; nothing is mutated in place
and no Python loop runs over the batch.
"""

from __future__ import annotations

import math

import numpy as np

from refloat._jit import jitable
from refloat.physics.numeric import where
from refloat.physics.soils import SOILS, soil_kp  # re-exported: the one soil table

__all__ = [
    "SOILS",
    "soil_kp",
    "net_uplift",
    "breakout_progress_rate",
    "breakout_time",
    "immediate_breakout",
    "residual_suction",
    "keel_contact_force",
    "keel_contact_parameters",
    "CONTACT_OMEGA_DT",
]

def net_uplift(buoyancy, weight):
    """Net uplift pulling an attached object off the seabed, S = max(0, B - W) (S1).

    Parameters
    ----------
    buoyancy : array-like
        Total buoyancy (hull steel and bags) [N].
    weight : array-like
        Total weight (hull, fabric, gas) [N].

    Returns
    -------
    numpy.ndarray
        Net vertical uplift, >= 0 [N].
    """
    return np.maximum(np.asarray(buoyancy, dtype=float) - np.asarray(weight, dtype=float), 0.0)


@jitable
def breakout_progress_rate(uplift, s_ref, t_ref, s0=0.0, n=1.0):
    """Breakout progress ("critical impulse") rate, xi_dot = [max(0, S - S0)/(S_ref - S0)]^n / t_ref (S2).

    Breakout happens when the integral xi reaches 1.

    Parameters
    ----------
    uplift : array-like
        Net uplift S [N].
    s_ref : array-like
        Reference uplift S_ref = k_p G that breaks out in t_ref [N], > s0.
    t_ref : array-like
        Breakout time under S_ref [s] (100 s in [V18], after Foda 1982).
    s0 : array-like
        Threshold below which no progress is made [N] (0 in the paper calibration;
        > 0 gives a Sawicki-type threshold).
    n : array-like
        Sensitivity exponent [-]: 1 Darcy-type, about 14 mimics Liu's F ~ T^-0.07.

    Returns
    -------
    numpy.ndarray
        Progress rate [1/s], >= 0.

    Notes
    -----
    ASSUMED (S2): the critical-impulse form itself, chosen to be consistent with the
    Foda / Mei gap-opening physics; none of the sources gives this law.
    """
    excess = np.maximum(uplift - s0, 0.0)
    return (excess / (s_ref - s0)) ** n / t_ref


def breakout_time(uplift, s_ref, t_ref, s0=0.0, n=1.0):
    """Breakout time under a constant uplift, t_b = t_ref [(S_ref - S0)/(S - S0)]^n (S2).

    Counted from the moment S first exceeds S0 (see S5 for the paper's t = 0 convention).

    Parameters
    ----------
    uplift : array-like
        Constant net uplift S [N].
    s_ref : array-like
        Reference uplift S_ref [N].
    t_ref : array-like
        Breakout time under S_ref [s].
    s0 : array-like
        Progress threshold S0 [N].
    n : array-like
        Sensitivity exponent [-].

    Returns
    -------
    numpy.ndarray
        Breakout time [s]; ``inf`` when S <= S0 (no breakout ever).

    Notes
    -----
    ASSUMED (S2), see :func:`breakout_progress_rate`. Combine with
    :func:`immediate_breakout` (S3) for the instantaneous limit.
    """
    s0 = np.asarray(s0, dtype=float)
    excess = np.asarray(uplift, dtype=float) - s0
    positive = excess > 0.0
    ratio = (np.asarray(s_ref, dtype=float) - s0) / where(positive, excess, 1.0)
    with np.errstate(over="ignore"):  # a vanishing excess overflows to inf: "never", which is right
        t_b = np.asarray(t_ref, dtype=float) * ratio ** np.asarray(n, dtype=float)
    return where(positive, t_b, np.inf)


@jitable
def immediate_breakout(uplift, s_ref, factor=2.0):
    """Immediate breakout test, S >= S_imm = factor * S_ref (S3).

    When true, set the progress xi to 1 at once.

    Parameters
    ----------
    uplift : array-like
        Net uplift S [N].
    s_ref : array-like
        Reference uplift S_ref = k_p G [N].
    factor : array-like
        S_imm / S_ref [-] (ASSUMED default 2, i.e. S_imm = 2 k_p G).

    Returns
    -------
    numpy.ndarray of bool
        True where the uplift tears the object out immediately [-].
    """
    return uplift >= factor * s_ref


@jitable
def residual_suction(time, breakout_time, uplift_at_breakout, tau_s=0.0):
    """Residual seabed suction after breakout, R(t) = S(t_b) exp(-(t - t_b)/tau_s) (S4).

    Before t_b the full value S(t_b) is returned (the object is still held; while
    attached the constraint S1 applies instead). With ``tau_s = 0`` the suction is a
    step: S(t_b) for t < t_b and 0 from t_b on, which reproduces [V18]'s removal of
    the suction term at t_b.

    Parameters
    ----------
    time : array-like
        Current time [s].
    breakout_time : array-like
        Breakout time t_b [s]; ``numpy.inf`` while not broken out.
    uplift_at_breakout : array-like
        Net uplift at breakout S(t_b) [N].
    tau_s : array-like
        Decay time constant, >= 0 [s] (0-5 s ASSUMED).

    Returns
    -------
    numpy.ndarray
        Downward residual suction force on the object, >= 0 [N].

    Notes
    -----
    ASSUMED (S4): exponential release; tau_s is not known from any source.
    """
    elapsed = np.maximum(time - breakout_time, 0.0)  # 0 before breakout and while t_b = inf
    positive = tau_s > 0.0
    # the exponent is capped at 745 (exp(-745) is the last non-zero double), so that a vanishing
    # tau_s gives 0 without an overflow
    smooth = np.exp(-np.minimum(elapsed, 745.0 * where(positive, tau_s, 1.0)) / where(positive, tau_s, 1.0))
    step = where(time < breakout_time, 1.0, 0.0)
    return uplift_at_breakout * where(positive, smooth, step)


#: The keel contact's natural frequency times the time step, omega_c dt [-]. RK4 is stable up to
#: |lambda dt| ~ 2.8 on both axes; 1 keeps a critically damped contact well inside that, with the
#: stiffest spring that allows (ASSUMED: refloat's choice, a departure from the fixed S6 spring of
#: docs/PHYSICS.md).
CONTACT_OMEGA_DT = 1.0


def keel_contact_parameters(heave_mass, pitch_inertia, length, time_step, omega_dt=CONTACT_OMEGA_DT):
    """Keel contact spring and damper per keel point, derived from the hull and the time step (S6).

    The two keel points at x = +/-L/2 act in parallel in heave (stiffness 2k on the mass m_h)
    and as a moment spring k L^2 / 2 on the pitch inertia I_p. The spring is the stiffest for
    which neither mode rings faster than omega_c = ``omega_dt`` / dt, and the damper the
    largest for which neither mode is over-damped (zeta <= 1, critical in the stiffer mode):

    k = min(m_h omega_c^2 / 2, 2 I_p omega_c^2 / L^2),
    c = min(sqrt(2 k m_h), 2 sqrt(2 k I_p) / L).

    A fixed spring (docs/PHYSICS.md's 2e6 N/m and 2e5 N s/m) is stiff for a small hull: a 2.5 t
    box on it rings at omega dt ~ 3 and its damper at c dt / m ~ 9, where RK4 gains energy at
    every bounce and diverges; even the 250 m pontoon's pitch damper sat at c L^2 dt / (2 I_p)
    ~ 2.9, on the edge of RK4's stability.

    Parameters
    ----------
    heave_mass : float
        Hull mass plus heave added mass m_h [kg].
    pitch_inertia : float
        Pitch inertia plus added inertia I_p [kg m^2].
    length : float
        Keel length L, the distance between the two contact points [m].
    time_step : float
        Integration step dt [s].
    omega_dt : float
        omega_c dt [-].

    Returns
    -------
    stiffness : float
        k per keel point [N/m].
    damping : float
        c per keel point [N s/m].
    """
    omega = omega_dt / time_step
    k = min(heave_mass * omega ** 2 / 2.0, 2.0 * pitch_inertia * omega ** 2 / length ** 2)
    c = min(math.sqrt(2.0 * k * heave_mass), 2.0 * math.sqrt(2.0 * k * pitch_inertia) / length)
    return k, c


@jitable
def keel_contact_force(penetration, penetration_rate, stiffness=2.0e6, damping=2.0e5):
    """Unilateral seabed contact force on a keel point, spring-damper without pulling (S6).

    F = max(0, k delta + c delta_dot) for delta > 0, else 0, acting upward (out of
    the seabed). Apply it at every keel contact point (bow and stern corners, say);
    the arguments broadcast over points.

    Parameters
    ----------
    penetration : array-like
        Penetration delta of the keel point below the seabed, z_keel - H, positive
        into the soil [m].
    penetration_rate : array-like
        d delta/dt, positive when moving into the soil [m/s].
    stiffness : array-like
        Contact stiffness k [N/m] (2e6 ASSUMED).
    damping : array-like
        Contact damping c [N s/m] (2e5 ASSUMED).

    Returns
    -------
    numpy.ndarray
        Upward contact force, >= 0 [N]. In the NED equations it enters as -F along z_n.

    Notes
    -----
    ASSUMED (S6): no re-embedment, i.e. no suction after re-landing; the damper
    cannot pull the keel down while it rebounds (force floored at 0).
    """
    force = stiffness * penetration + damping * penetration_rate
    return where(penetration > 0.0, np.maximum(force, 0.0), 0.0)
