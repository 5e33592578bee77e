"""The trajectory of a batch of runs, as every solver returns it."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["SimulationResult", "TERMINATION_REASONS"]

#: Why a run ended: end time reached (truncated), or a terminal event.
TERMINATION_REASONS = ("end_time", "surfaced", "resettled", "supply_exhausted", "diverged", "resank", "supply_lost")


@dataclass
class SimulationResult:
    """Output of a solver (:mod:`refloat.solvers.closed_loop`).

    Attributes
    ----------
    time : numpy.ndarray
        Output times, shape (n_out,) [s].
    states : numpy.ndarray
        States at the output times, shape (n_runs, n_out, n_states) (SI).
    signals : dict of numpy.ndarray
        Controller and derived signals at the output times, each (n_runs, n_out).
    termination_reason : numpy.ndarray of str
        One of ``TERMINATION_REASONS`` per run.
    end_time : numpy.ndarray
        Time each run ended [s].
    breakout_time : numpy.ndarray
        Time each run left the seabed [s] (NaN: never).
    extrema : dict of numpy.ndarray
        Per-run extrema tracked at every step: ``max_ascent_rate`` [m/s],
        ``max_abs_theta`` [rad], ``max_abs_q`` [rad/s], ``min_depth`` [m].
    state_names : tuple of str
        Column names of ``states``.
    surfaced_part : numpy.ndarray of str
        Which part broke the surface first (``hull``, ``bag 3``, ``bags``: the model's
        ``surfaced_part_name`` of its ``surfaced_part`` event), whether the run ended there
        (paper mode: ``surfaced``) or went on (physical mode: the surface phase); ``""`` for
        a run that never reached the surface.
    """

    time: np.ndarray
    states: np.ndarray
    signals: dict
    termination_reason: np.ndarray
    end_time: np.ndarray
    breakout_time: np.ndarray
    extrema: dict
    state_names: tuple = field(default=())
    surfaced_part: np.ndarray = None

    def __post_init__(self):
        if self.surfaced_part is None:
            self.surfaced_part = np.full(self.states.shape[0], "", dtype=object)

    @property
    def n_runs(self):
        """Number of runs in the batch."""
        return self.states.shape[0]

    def series(self, name, run=0):
        """One state column of one run at the output times (SI), by name."""
        return self.states[run, :, self.state_names.index(name)]

    def ascent_rate(self, run=0):
        """Earth-frame ascent rate -dz_n/dt = u sin(theta) - w cos(theta) of one run [m/s] (R2).

        Zero while the hull is held by the seabed; the surge term counts where the model
        has a surge state ``u`` (physical mode), as in the models' ``measure``.
        """
        theta = self.series("theta", run)
        rate = -self.series("w", run) * np.cos(theta)
        if "u" in self.state_names:
            rate = rate + self.series("u", run) * np.sin(theta)
        return rate * (1.0 - self.series("attached", run)) + 0.0  # + 0.0 turns -0 into 0
