"""Fixed-step solver: RK4 between controller samples, batch-first, with events.

The state has shape ``(n_runs, n_states)`` from the start, so one run and ten thousand
runs share this code. Controllers are sampled every ``sample_time`` with a zero-order
hold (the step divides the sample time, so the integration never crosses a controller
tick: python-control's advice for discontinuous inputs). After each step the model's
discrete update applies events (breakout, spill, surfacing, re-landing); a run that
ends is frozen while the others go on. Outputs are preallocated; running extrema are
tracked at every step so that short peaks between output samples are not missed.
"""

from __future__ import annotations

import logging
import numpy as np

from refloat.solvers.trajectory import TERMINATION_REASONS, SimulationResult

__all__ = ["SimulationResult", "integrate", "rk4_step", "TERMINATION_REASONS"]

logger = logging.getLogger(__name__)

#: Most steps between two progress calls (~0.1-0.7 s of numpy work; the callback is cheap).
PROGRESS_EVERY_STEPS = 500


def rk4_step(rhs, t, x, u, params, dt):
    """One classical Runge-Kutta step with the input held constant.

    Parameters
    ----------
    rhs : callable
        ``rhs(t, x, u, params) -> dx/dt``.
    t : float
        Time [s].
    x : numpy.ndarray
        State, shape (n_runs, n_states).
    u : numpy.ndarray
        Input, held over the step.
    params : object
        Model parameters.
    dt : float
        Step [s].

    Returns
    -------
    numpy.ndarray
        State at t + dt.
    """
    k1 = rhs(t, x, u, params)
    k2 = rhs(t + 0.5 * dt, x + 0.5 * dt * k1, u, params)
    k3 = rhs(t + 0.5 * dt, x + 0.5 * dt * k2, u, params)
    k4 = rhs(t + dt, x + dt * k3, u, params)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def integrate(model, params, x0, controller, duration, dt, output_interval, signal_names=(), progress=None):
    """Integrate a batch of runs under a sampled controller.

    Parameters
    ----------
    model : module or object
        Provides ``rhs(t, x, u, p)``, ``update_discrete(t, x, p) -> (x, events)``,
        ``observe(x, p) -> dict`` (with ``depth``, ``ascent_rate``, ``theta``, ``q``),
        ``CONTINUOUS`` (slice of states that must stay finite), ``STATE_NAMES``.
    params : object
        Model parameters.
    x0 : numpy.ndarray
        Initial state, shape (n_runs, n_states).
    controller : callable
        ``controller(t, x) -> (u, signals)``, called every ``controller.sample_time``.
    duration : float
        End time [s].
    dt : float
        Integration step [s]; must divide ``controller.sample_time``.
    output_interval : float
        Interval of the stored outputs [s] (rounded to a multiple of ``dt``).
    signal_names : sequence of str
        Names of controller signals to store.
    progress : callable, optional
        ``progress(fraction)`` called every 1 % of the steps, and at least every
        ``PROGRESS_EVERY_STEPS`` steps (a long run reports every second or so).

    Returns
    -------
    SimulationResult
        Time series, termination reasons and extrema.
    """
    x = np.array(x0, dtype=float, copy=True)
    n_runs = x.shape[0]
    n_steps = int(round(duration / dt))
    ctrl_every = max(1, int(round(controller.sample_time / dt)))
    out_every = max(1, int(round(output_interval / dt)))
    n_out = n_steps // out_every + 1
    time = np.arange(n_out) * out_every * dt
    states = np.empty((n_runs, n_out, x.shape[1]))
    signals = {name: np.zeros((n_runs, n_out)) for name in signal_names}
    reason = np.full(n_runs, "end_time", dtype=object)
    end_time = np.full(n_runs, n_steps * dt)
    breakout_time = np.full(n_runs, np.nan)
    surfaced_part = np.full(n_runs, "", dtype=object)
    part_name = getattr(model, "surfaced_part_name", lambda code: "hull")
    active = np.ones(n_runs, dtype=bool)
    max_ascent = np.full(n_runs, -np.inf)
    max_theta = np.zeros(n_runs)
    max_q = np.zeros(n_runs)
    min_depth = np.full(n_runs, np.inf)
    cont = model.CONTINUOUS
    progress_every = max(1, min(n_steps // 100, PROGRESS_EVERY_STEPS))

    u, sig = None, {}
    held = None  # final states of the runs that have ended
    out_index = 0
    for k in range(n_steps):
        t = k * dt
        if k % ctrl_every == 0:
            u, sig = controller(t, x)
            if not active.all():
                u = np.where(active[:, None], u, 0.0)
        if k % out_every == 0:
            states[:, out_index] = x
            for name in signal_names:
                # a run that has ended is frozen: its state holds, its signals read zero
                signals[name][:, out_index] = sig[name] if active.all() else np.where(active, sig[name], 0.0)
            out_index += 1
        x_new = rk4_step(model.rhs, t, x, u, params, dt)
        if active.all():
            x = x_new
        else:
            x[active] = x_new[active]
        x, events = model.update_discrete(t + dt, x, params)
        if held is not None:  # a run that has ended is frozen: undo what the discrete update moved
            x[~active] = held[~active]

        obs = model.observe(x, params)
        np.maximum(max_ascent, np.where(active, obs["ascent_rate"], -np.inf), out=max_ascent)
        np.maximum(max_theta, np.where(active, np.abs(obs["theta"]), 0.0), out=max_theta)
        np.maximum(max_q, np.where(active, np.abs(obs["q"]), 0.0), out=max_q)
        np.minimum(min_depth, np.where(active, obs["depth"], np.inf), out=min_depth)

        new_breakout = events["breakout"] & active & np.isnan(breakout_time)
        if new_breakout.any():
            breakout_time[new_breakout] = t + dt
            logger.debug("breakout of %d run(s) at t = %.2f s", int(new_breakout.sum()), t + dt)
        finite = np.isfinite(x[:, cont]).all(axis=1)
        ended = active & ~finite
        if ended.any():
            reason[ended] = "diverged"
        for name in ("surfaced", "resettled", "supply_exhausted"):
            hit = events.get(name)
            if hit is not None:
                hit = hit & active & finite
                reason[hit] = name
                ended |= hit
                if name == "surfaced" and hit.any():
                    part = np.broadcast_to(events.get("surfaced_part", 0), (n_runs,))
                    for i in np.flatnonzero(hit):
                        surfaced_part[i] = part_name(part[i])
        if ended.any():
            end_time[ended] = t + dt
            active &= ~ended
            held = x.copy() if held is None else held
            held[ended] = x[ended]
            if not active.any():
                break
        if progress is not None and k % progress_every == 0:
            progress(k / n_steps)
    # the loop ended early (all runs terminated): hold the final state to the end
    while out_index < n_out:
        states[:, out_index] = x
        for name in signal_names:
            signals[name][:, out_index] = 0.0
        out_index += 1
    if progress is not None:
        progress(1.0)
    extrema = {
        "max_ascent_rate": np.maximum(max_ascent, 0.0),
        "max_abs_theta": max_theta,
        "max_abs_q": max_q,
        "min_depth": min_depth,
    }
    return SimulationResult(time, states, signals, reason, end_time, breakout_time, extrema, tuple(model.STATE_NAMES),
                            surfaced_part)
