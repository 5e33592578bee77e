"""Membership functions with MATLAB Fuzzy Logic Toolbox semantics.

Every function takes an array ``x`` of any shape and a tuple of parameters in
MATLAB's order, and returns an array of membership degrees of the same shape.
Edge cases (coincident vertices, ``a >= b`` for ``smf``/``zmf``, ``b == 0`` for
``gbellmf``) follow the toolbox's C implementation (``fis.c``) exactly.

Sugeno output "membership functions" (``constant`` and ``linear``) are not
functions of the output variable; they are evaluated by the engine.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

__all__ = [
    "MF_FUNCTIONS",
    "MF_N_PARAMS",
    "SUGENO_TYPES",
    "check_params",
    "evaluate_mf",
]


def trimf(x, p):
    """Triangle with feet ``a``, ``c`` and peak ``b`` (``a <= b <= c``)."""
    a, b, c = p
    x = np.asarray(x, dtype=float)
    if a == b == c:
        return (x == a).astype(float)
    if a == b:
        return (c - x) / (c - b) * ((b <= x) & (x <= c))
    if b == c:
        return (x - a) / (b - a) * ((a <= x) & (x <= b))
    return np.maximum(np.minimum((x - a) / (b - a), (c - x) / (c - b)), 0.0)


def trapmf(x, p):
    """Trapezoid with feet ``a``, ``d`` and shoulders ``b``, ``c``."""
    a, b, c, d = p
    x = np.asarray(x, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        rise = np.where(b <= x, 1.0, np.where(x < a, 0.0, (x - a) / (b - a) if a != b else 0.0))
        fall = np.where(x <= c, 1.0, np.where(d < x, 0.0, (d - x) / (d - c) if c != d else 0.0))
    return np.minimum(rise, fall)


def gaussmf(x, p):
    """Gaussian ``exp(-((x - c) / sigma)**2 / 2)`` with parameters ``[sigma c]``."""
    sigma, c = p
    t = (np.asarray(x, dtype=float) - c) / sigma
    return np.exp(-t * t / 2.0)


def gauss2mf(x, p):
    """Two-sided Gaussian ``[sigma1 c1 sigma2 c2]``: left flank below c1, right above c2."""
    s1, c1, s2, c2 = p
    x = np.asarray(x, dtype=float)
    left = np.where(x >= c1, 1.0, np.exp(-(((x - c1) / s1) ** 2) / 2.0))
    right = np.where(x <= c2, 1.0, np.exp(-(((x - c2) / s2) ** 2) / 2.0))
    return left * right


def _sig(x, a, c):
    return 1.0 / (1.0 + np.exp(-a * (x - c)))


def sigmf(x, p):
    """Sigmoid ``1 / (1 + exp(-a (x - c)))`` with parameters ``[a c]``."""
    a, c = p
    with np.errstate(over="ignore"):
        return _sig(np.asarray(x, dtype=float), a, c)


def dsigmf(x, p):
    """Absolute difference of two sigmoids ``[a1 c1 a2 c2]``."""
    a1, c1, a2, c2 = p
    x = np.asarray(x, dtype=float)
    with np.errstate(over="ignore"):
        return np.abs(_sig(x, a1, c1) - _sig(x, a2, c2))


def psigmf(x, p):
    """Product of two sigmoids ``[a1 c1 a2 c2]``."""
    a1, c1, a2, c2 = p
    x = np.asarray(x, dtype=float)
    with np.errstate(over="ignore"):
        return _sig(x, a1, c1) * _sig(x, a2, c2)


def gbellmf(x, p):
    """Generalised bell ``1 / (1 + |(x - c) / a|**(2 b))`` with parameters ``[a b c]``."""
    a, b, c = p
    t = ((np.asarray(x, dtype=float) - c) / a) ** 2
    with np.errstate(divide="ignore", over="ignore"):
        out = 1.0 / (1.0 + t**b)
    if b == 0:
        out = np.where(t == 0, 0.5, out)
    elif b < 0:
        out = np.where(t == 0, 0.0, out)
    return out


def smf(x, p):
    """S-shaped spline from 0 at ``a`` to 1 at ``b`` (``[a b]``)."""
    a, b = p
    x = np.asarray(x, dtype=float)
    if a >= b:
        return (x >= (a + b) / 2.0).astype(float)
    m = (a + b) / 2.0
    lo = 2.0 * ((x - a) / (b - a)) ** 2
    hi = 1.0 - 2.0 * ((b - x) / (b - a)) ** 2
    return np.where(x <= a, 0.0, np.where(x <= m, lo, np.where(x <= b, hi, 1.0)))


def zmf(x, p):
    """Z-shaped spline from 1 at ``a`` to 0 at ``b`` (``[a b]``)."""
    a, b = p
    x = np.asarray(x, dtype=float)
    if a >= b:
        return (x <= (a + b) / 2.0).astype(float)
    m = (a + b) / 2.0
    lo = 1.0 - 2.0 * ((x - a) / (b - a)) ** 2
    hi = 2.0 * ((b - x) / (b - a)) ** 2
    return np.where(x <= a, 1.0, np.where(x <= m, lo, np.where(x <= b, hi, 0.0)))


def pimf(x, p):
    """Pi-shaped ``smf(x, [a b]) * zmf(x, [c d])`` with parameters ``[a b c d]``."""
    a, b, c, d = p
    return smf(x, (a, b)) * zmf(x, (c, d))


def linsmf(x, p):
    """Linear s-shaped (MATLAB R2022b+): 0 below ``a``, 1 above ``b``, linear between."""
    a, b = p
    x = np.asarray(x, dtype=float)
    if a == b:
        return (x >= a).astype(float)
    return np.clip((x - a) / (b - a), 0.0, 1.0)


def linzmf(x, p):
    """Linear z-shaped (MATLAB R2022b+): 1 below ``a``, 0 above ``b``, linear between."""
    a, b = p
    x = np.asarray(x, dtype=float)
    if a == b:
        return (x < a).astype(float)
    return np.clip((b - x) / (b - a), 0.0, 1.0)


MF_FUNCTIONS: dict[str, Callable] = {
    "trimf": trimf,
    "trapmf": trapmf,
    "gaussmf": gaussmf,
    "gauss2mf": gauss2mf,
    "gbellmf": gbellmf,
    "sigmf": sigmf,
    "dsigmf": dsigmf,
    "psigmf": psigmf,
    "zmf": zmf,
    "smf": smf,
    "pimf": pimf,
    "linsmf": linsmf,
    "linzmf": linzmf,
}
"""Membership functions of a variable, by MATLAB type name."""

SUGENO_TYPES = ("constant", "linear")
"""Sugeno (TSK) output types; ``linear`` takes ``n_inputs + 1`` coefficients."""

MF_N_PARAMS: dict[str, int] = {
    "trimf": 3, "trapmf": 4, "gaussmf": 2, "gauss2mf": 4, "gbellmf": 3, "sigmf": 2,
    "dsigmf": 4, "psigmf": 4, "zmf": 2, "smf": 2, "pimf": 4, "linsmf": 2, "linzmf": 2,
    "constant": 1,
}
"""Number of parameters of each type (``linear`` depends on the number of inputs)."""


def check_params(kind: str, params, n_inputs: int) -> str | None:
    """Return a description of what is wrong with ``params`` for ``kind``, or None.

    Parameters
    ----------
    kind : str
        MATLAB type name, e.g. ``"trimf"``.
    params : sequence of float
        Parameters in MATLAB's order.
    n_inputs : int
        Number of system inputs (for ``linear``).
    """
    need = n_inputs + 1 if kind == "linear" else MF_N_PARAMS[kind]
    if len(params) != need:
        return f"'{kind}' needs {need} parameters, got {len(params)}"
    if not all(np.isfinite(params)):
        return f"'{kind}' parameters must be finite numbers"
    if kind == "trimf" and not (params[0] <= params[1] <= params[2]):
        return "'trimf' parameters [a b c] must satisfy a <= b <= c"
    if kind == "trapmf" and not (params[0] <= params[1] <= params[2] <= params[3]):
        return "'trapmf' parameters [a b c d] must satisfy a <= b <= c <= d"
    if kind == "gaussmf" and params[0] == 0:
        return "'gaussmf' sigma must be non-zero"
    if kind == "gauss2mf" and (params[0] == 0 or params[2] == 0):
        return "'gauss2mf' sigmas must be non-zero"
    if kind == "gbellmf" and params[0] == 0:
        return "'gbellmf' width a must be non-zero"
    return None


def evaluate_mf(kind: str, params, x):
    """Evaluate the membership function ``kind`` with ``params`` at ``x``.

    Parameters
    ----------
    kind : str
        MATLAB type name (see :data:`MF_FUNCTIONS`).
    params : sequence of float
        Parameters in MATLAB's order.
    x : array_like
        Points of the variable's universe.

    Returns
    -------
    numpy.ndarray
        Membership degrees in [0, 1], same shape as ``x``.
    """
    return np.asarray(MF_FUNCTIONS[kind](x, tuple(float(v) for v in params)), dtype=float)
