"""The one RK4 step against exact solutions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from refloat._jit import jitable
from refloat.solvers.rk4 import make_rk4


@jitable
def _cubic(t, x, u, p, b, ws, dx):
    """dx/dt = t^3 + u: a quartic solution, which RK4 (Simpson's rule in t) integrates exactly."""
    dx[0] = t ** 3 + u[0]


@jitable
def _decay(t, x, u, p, b, ws, dx):
    """dx/dt = -k x."""
    dx[0] = -p * x[0]


def _integrate(rhs, x0, u, p, dt, n):
    step = make_rk4(rhs)
    x = np.array([x0], dtype=float)
    scratch = np.empty((5, 1))
    for k in range(n):
        step(k * dt, x, np.array([u]), p, None, None, dt, scratch)
    return x[0]


def test_a_quartic_solution_is_exact():
    # x(t) = t^4 / 4 + u t from x(0) = 0
    x = _integrate(_cubic, 0.0, 0.5, None, 0.25, 8)
    assert x == pytest.approx(2.0 ** 4 / 4 + 0.5 * 2.0, rel=1e-15)


def test_linear_decay_is_the_fourth_order_taylor_factor_per_step():
    """On dx/dt = -k x one RK4 step multiplies x by 1 - h + h^2/2 - h^3/6 + h^4/24 (h = k dt)."""
    n, dt = 40, 0.05
    h = 1.0 * dt
    factor = 1.0 - h + h ** 2 / 2 - h ** 3 / 6 + h ** 4 / 24
    assert _integrate(_decay, 1.0, 0.0, 1.0, dt, n) == pytest.approx(factor ** n, rel=1e-13)


def test_fourth_order_convergence_on_exponential_decay():
    exact = math.exp(-2.0)
    errors = [abs(_integrate(_decay, 1.0, 0.0, 1.0, 2.0 / n, n) - exact) for n in (40, 80, 160)]
    # halving the step divides the global error by 2^4 = 16 (16.3 and 16.2 here: the next order's share)
    assert errors[0] / errors[1] == pytest.approx(16.0, rel=0.03)
    assert errors[1] / errors[2] == pytest.approx(16.0, rel=0.02)
