"""Purge-valve PID (docs/PHYSICS.md V8, C4): clamped output, anti-windup, filtered derivative."""

from __future__ import annotations

import math

import numpy as np

from refloat._jit import compiled, jitable
from refloat.physics.numeric import clip

__all__ = ["PurgePID", "pid_step", "INTEGRAL", "PREVIOUS", "DERIVATIVE", "N_PID_STATE"]

#: The PID's memory, one float64 vector per run: integral [m^3 s], previous measurement [m^3]
#: (NaN before the first sample), filtered derivative [m^3/s].
INTEGRAL, PREVIOUS, DERIVATIVE = range(3)
N_PID_STATE = 3


@jitable
def pid_step(measurement, reference, active, kp, ki, kd, dt, derivative_filter, low, high, state):
    """One sample of the clamped PID with conditional integration and a filtered derivative (V8, C4).

    Parameters
    ----------
    measurement : float
        Measured value [m^3 or m/s: the loop's error unit].
    reference : float
        Reference [same unit].
    active : bool
        False freezes the integrator (the valve is not in use, so it cannot wind up).
    kp, ki, kd : float
        Proportional [1/unit], integral [1/(unit s)] and derivative [s/unit] gains.
    dt : float
        Sample time [s].
    derivative_filter : float
        Time constant of the first-order derivative filter [s] (0 = unfiltered).
    low, high : float
        Output range [-].
    state : numpy.ndarray
        ``[integral, previous, derivative]``, changed in place.

    Returns
    -------
    float
        The command in ``[low, high]`` [-].
    """
    error = measurement - reference
    previous = measurement if math.isnan(state[PREVIOUS]) else state[PREVIOUS]
    raw = (measurement - previous) / dt
    alpha = dt / (derivative_filter + dt)
    state[DERIVATIVE] = state[DERIVATIVE] + alpha * (raw - state[DERIVATIVE])
    state[PREVIOUS] = measurement
    unclamped = kp * error + ki * state[INTEGRAL] + kd * state[DERIVATIVE]
    # conditional integration: integrate only where it does not drive further into a limit
    pushing_high = (unclamped >= high) and (error > 0)
    pushing_low = (unclamped <= low) and (error < 0)
    if active and not pushing_high and not pushing_low:
        state[INTEGRAL] = state[INTEGRAL] + error * dt
    out = kp * error + ki * state[INTEGRAL] + kd * state[DERIVATIVE]
    return clip(out, low, high)


@compiled
def _pid_batch(measurement, reference, active, kp, ki, kd, dt, derivative_filter, low, high, state, out):
    for i in range(measurement.shape[0]):
        out[i] = pid_step(measurement[i], reference[i], active[i], kp, ki, kd, dt, derivative_filter, low, high,
                          state[i])


class PurgePID:
    """Discrete PID with clamped output, conditional-integration anti-windup and a
    filtered derivative on the measurement.

    The error is ``e = ascent_rate - reference`` (positive: rising too fast, open the
    valve). The derivative acts on the measured ascent rate (not the error), so steps of
    the reference do not kick the valve, and is low-pass filtered.

    Parameters
    ----------
    kp : float
        Proportional gain [s/m] (opening per m/s of error).
    ki : float
        Integral gain [1/m].
    kd : float
        Derivative gain [s^2/m] (opening per m/s^2 of acceleration).
    sample_time : float
        Sample time [s].
    derivative_filter : float
        Time constant of the first-order derivative filter [s] (0 = unfiltered).
    limits : tuple of float
        Output range of the valve opening [-].
    """

    def __init__(self, kp, ki, kd, sample_time, derivative_filter=0.0, limits=(0.0, 1.0)):
        self.kp, self.ki, self.kd = float(kp), float(ki), float(kd)
        self.sample_time = float(sample_time)
        self.derivative_filter = float(derivative_filter)
        self.limits = (float(limits[0]), float(limits[1]))
        self.reset(1)

    def reset(self, n_runs):
        """Clear the integrator and derivative memory for a batch of ``n_runs``."""
        self.state = np.zeros((n_runs, N_PID_STATE))
        self.state[:, PREVIOUS] = np.nan

    @property
    def integral(self):
        """Integrator of each run [m^3 s]."""
        return self.state[:, INTEGRAL]

    @integral.setter
    def integral(self, value):
        self.state[:, INTEGRAL] = value

    @property
    def previous(self):
        """Previous measurement of each run (NaN before the first sample)."""
        return self.state[:, PREVIOUS]

    @previous.setter
    def previous(self, value):
        self.state[:, PREVIOUS] = value

    @property
    def derivative(self):
        """Filtered derivative of each run."""
        return self.state[:, DERIVATIVE]

    @derivative.setter
    def derivative(self, value):
        self.state[:, DERIVATIVE] = value

    def step(self, measurement, reference, active=True):
        """One sample of every run: the valve opening command (:func:`pid_step`).

        Parameters
        ----------
        measurement : numpy.ndarray
            Measurement, shape (n_runs,).
        reference : float or numpy.ndarray
            Reference.
        active : bool or numpy.ndarray of bool
            Where False the integrator is frozen (the valve is not in use), so it cannot
            wind up while another controller acts.

        Returns
        -------
        numpy.ndarray
            Valve opening in ``limits``, shape (n_runs,) [-].
        """
        measurement = np.ascontiguousarray(measurement, dtype=float)
        n = measurement.shape[0]
        out = np.empty(n)
        _pid_batch(measurement, np.broadcast_to(np.asarray(reference, dtype=float), (n,)).copy(),
                   np.broadcast_to(np.asarray(active, dtype=bool), (n,)).copy(), self.kp, self.ki, self.kd,
                   self.sample_time, self.derivative_filter, self.limits[0], self.limits[1], self.state, out)
        return out
