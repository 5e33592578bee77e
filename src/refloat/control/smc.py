"""Sliding-mode controller of [V18] eq. (28)-(29) (Healey & Lienard 1993; docs/PHYSICS.md C2).

The gain ``k`` comes from pole placement (Ackermann's formula for the single input),
the sliding vector ``s`` is the left eigenvector of the closed-loop matrix
A_c = A - B k for its zero eigenvalue ("right eigenvector" of A_c^T), scaled so that its
depth component is 1. Then sigma = s^T (x - x_d) and

    u_c = -k (x - x_d) + (s^T B)^-1 [s^T xdot_d - eta sat(sigma / phi)],

written, as [V18] section 3.1 defines it, in the error e = x - x_d; for x_d = 0 it is
eq. (29) exactly. With k_z = 0 the depth target enters through sigma only, and a static
trim in x_d (which eq. 19 drops, B3) does not leave a depth offset.

so sigma obeys sigma_dot = -eta sat(sigma / phi): far from the target the depth ramps at
eta [m/s], inside the boundary layer phi [m] it closes exponentially with tau = phi/eta.
"""

from __future__ import annotations

import numpy as np

from refloat._jit import jitable

__all__ = ["ackermann", "sliding_vector", "SlidingModeController", "default_poles", "smc_volume", "saturation"]


@jitable
def saturation(v):
    """sat(v) = clip(v, -1, 1) [-] (NaN passes through)."""
    if v < -1.0:
        return -1.0
    if v > 1.0:
        return 1.0
    return v


@jitable
def smc_volume(e0, e1, e2, e3, k, s, s_b, eta, boundary_layer):
    """Gas volume in excess of neutral demanded by eq. (29), u_c = -k e - (s^T B)^-1 eta sat(sigma / phi) [m^3].

    For a fixed target (x_d constant, so s^T xdot_d = 0), with sigma = s^T e.

    Parameters
    ----------
    e0, e1, e2, e3 : float
        Error e = x - x_d of the design state [q, theta, w, z] [rad/s, rad, m/s, m].
    k, s : numpy.ndarray
        Gain row and sliding vector, shape (4,).
    s_b : float
        s^T B [m per m^3].
    eta : float
        Reaching rate [m/s].
    boundary_layer : float
        phi [m].

    Returns
    -------
    float
        u_c [m^3].
    """
    sigma = e0 * s[0] + e1 * s[1] + e2 * s[2] + e3 * s[3]
    feedback = (-e0) * k[0] + (-e1) * k[1] + (-e2) * k[2] + (-e3) * k[3]
    return feedback + (-eta * saturation(sigma / boundary_layer)) / s_b


def ackermann(a, b, poles):
    """State-feedback gain placing the poles of a single-input system (Ackermann).

    Parameters
    ----------
    a : numpy.ndarray
        System matrix, shape (n, n) [1/s].
    b : numpy.ndarray
        Input matrix, shape (n, 1) or (n,).
    poles : array-like
        Desired closed-loop poles (complex ones in conjugate pairs) [1/s].

    Returns
    -------
    numpy.ndarray
        Gain row k, shape (n,), such that eig(A - B k) = poles.

    Raises
    ------
    ValueError
        If the pair (A, B) is not controllable.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float).reshape(-1, 1)
    n = a.shape[0]
    ctrb = np.hstack([np.linalg.matrix_power(a, i) @ b for i in range(n)])
    if np.linalg.matrix_rank(ctrb) < n:
        raise ValueError("the design model is not controllable from the gas volume; check the bag lever and inertia")
    coeffs = np.real(np.poly(poles))  # s^n + c1 s^(n-1) + ... + cn
    phi = sum(c * np.linalg.matrix_power(a, n - i) for i, c in enumerate(coeffs))
    last = np.zeros(n)
    last[-1] = 1.0
    return last @ np.linalg.solve(ctrb, phi)


def sliding_vector(a_closed, depth_index=-1):
    """Left eigenvector of the closed-loop matrix for its eigenvalue nearest zero.

    Parameters
    ----------
    a_closed : numpy.ndarray
        Closed-loop matrix A - B k with one pole at 0, shape (n, n) [1/s].
    depth_index : int
        Component normalised to 1 (the depth state).

    Returns
    -------
    numpy.ndarray
        s, shape (n,), with s^T A_c = 0 and s[depth_index] = 1.
    """
    values, vectors = np.linalg.eig(np.asarray(a_closed).T)
    i = int(np.argmin(np.abs(values)))
    s = np.real(vectors[:, i])
    return s / s[depth_index]


def default_poles(a, heave_pole):
    """Closed-loop poles [0, open-loop pitch pair, heave_pole] (docs/PHYSICS.md C2 iv).

    Parameters
    ----------
    a : numpy.ndarray
        Open-loop system matrix of eq. (27) [1/s].
    heave_pole : float
        Desired heave pole [1/s].

    Returns
    -------
    numpy.ndarray
        Four poles [1/s].
    """
    open_loop = np.linalg.eigvals(a)
    complex_pair = open_loop[np.abs(open_loop.imag) > 1e-9]
    if complex_pair.size == 2:
        pitch = complex_pair
    else:  # overdamped pitch: keep the two fastest real poles
        real = np.sort(open_loop.real)[:2]
        pitch = real.astype(complex)
    return np.array([0.0, pitch[0], pitch[1], heave_pole], dtype=complex)


class SlidingModeController:
    """Sliding-mode depth controller producing a gas-volume demand.

    Parameters
    ----------
    a : numpy.ndarray
        Design-model system matrix (eq. 27), states [q, theta, w, z] [1/s].
    b : numpy.ndarray
        Design-model input matrix, shape (4, 1) [per m^3].
    poles : array-like
        Closed-loop poles including one at 0 [1/s].
    eta : float
        Reaching rate [m/s].
    boundary_layer : float
        Boundary-layer thickness phi [m].
    sample_time : float
        Sample time of the zero-order hold [s].
    """

    def __init__(self, a, b, poles, eta, boundary_layer, sample_time):
        self.a = np.asarray(a, dtype=float)
        self.b = np.asarray(b, dtype=float).reshape(-1, 1)
        self.poles = np.asarray(poles)
        self.k = ackermann(self.a, self.b, self.poles)
        self.a_closed = self.a - self.b @ self.k[None, :]
        self.s = sliding_vector(self.a_closed)
        self.s_b = float(self.s @ self.b[:, 0])
        if abs(self.s_b) < 1e-12:
            raise ValueError("s^T B = 0: the sliding surface cannot be reached with the gas volume")
        self.eta = float(eta)
        self.boundary_layer = float(boundary_layer)
        self.sample_time = float(sample_time)

    def sigma(self, x, x_desired):
        """Sliding variable sigma = s^T (x - x_d) [m], shape (n_runs,)."""
        return (np.asarray(x) - np.asarray(x_desired)) @ self.s

    def volume(self, x, x_desired):
        """Gas volume in excess of neutral demanded by eq. (29) for a fixed target [m^3] (:func:`smc_volume`).

        Parameters
        ----------
        x : numpy.ndarray
            Design-model state [q, theta, w, z], shape (n_runs, 4).
        x_desired : numpy.ndarray
            Desired state, broadcastable to ``x``.

        Returns
        -------
        numpy.ndarray
            u_c, shape (n_runs,) [m^3].
        """
        error = np.atleast_2d(np.asarray(x, dtype=float) - np.asarray(x_desired, dtype=float))
        return np.array([smc_volume(e[0], e[1], e[2], e[3], self.k, self.s, self.s_b, self.eta, self.boundary_layer)
                         for e in error])

    def reference_ascent_rate(self, height_error):
        """Ascent rate on the sliding surface, eta sat(e / phi) [m/s].

        Parameters
        ----------
        height_error : array-like
            Target height minus height (= depth minus target depth) [m].

        Returns
        -------
        numpy.ndarray
            Ascent rate the sliding dynamics impose [m/s].
        """
        return self.eta * np.clip(np.asarray(height_error) / self.boundary_layer, -1.0, 1.0)
