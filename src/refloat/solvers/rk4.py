"""Classical fourth-order Runge-Kutta step with the input held (zero-order hold), written once.

:func:`make_rk4` turns a model's ``rhs(t, x, u, p, b, ws, dx)`` (the protocol of
:mod:`refloat.solvers.closed_loop`) into a jitable step that advances one run's state in place:
compiled inside the closed loop, and callable from Python on numpy arrays (tests, analysis).
"""

from __future__ import annotations

from refloat._jit import jitable

__all__ = ["make_rk4"]


def make_rk4(rhs):
    """An RK4 step for a model's right-hand side.

    Parameters
    ----------
    rhs : callable
        Jitable ``rhs(t, x, u, p, b, ws, dx)`` writing dx/dt into ``dx``.

    Returns
    -------
    callable
        ``step(t, x, u, p, b, ws, dt, scratch)``: advances ``x`` [state units] from ``t`` to
        ``t + dt`` [s] with ``u`` held; ``scratch`` is float64 of shape (5, len(x)).
    """

    def step(t, x, u, p, b, ws, dt, scratch):
        n = x.shape[0]
        k1 = scratch[0]
        k2 = scratch[1]
        k3 = scratch[2]
        k4 = scratch[3]
        xs = scratch[4]
        h = 0.5 * dt
        rhs(t, x, u, p, b, ws, k1)
        for j in range(n):
            xs[j] = x[j] + h * k1[j]
        rhs(t + h, xs, u, p, b, ws, k2)
        for j in range(n):
            xs[j] = x[j] + h * k2[j]
        rhs(t + h, xs, u, p, b, ws, k3)
        for j in range(n):
            xs[j] = x[j] + dt * k3[j]
        rhs(t + dt, xs, u, p, b, ws, k4)
        f = dt / 6.0
        for j in range(n):
            x[j] = x[j] + f * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])

    return jitable(step)
