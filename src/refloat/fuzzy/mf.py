"""Membership functions with MATLAB Fuzzy Logic Toolbox semantics, written once for numpy and numba.

Every function takes ``x`` (a float or a numpy array of any shape) and an indexable ``p`` of
parameters in MATLAB's order (a tuple from Python, a row of the packed parameter table inside
the compiled engine), and returns membership degrees of the same kind and shape as ``x``.
Value branches on ``x`` are written as masks (``1.0 * (x <= c)``) and ``np.minimum`` /
``np.maximum``, so that the same source broadcasts over arrays and compiles on scalars
(:func:`refloat._jit.jitable`); branches on the parameters are plain ``if``.  Edge cases
(coincident vertices, ``a >= b`` for ``smf``/``zmf``, ``b == 0`` for ``gbellmf``) follow the
toolbox's C implementation (``fis.c``).

Array callers should wrap a call in ``np.errstate(over="ignore", divide="ignore")``: a sigmoid's
``exp`` may overflow to ``inf`` (the degree is then exactly 0 or 1, as in MATLAB) and
``gbellmf`` with ``b < 0`` divides by zero at its centre (degree 0); :func:`evaluate_mf` does.

Sugeno output "membership functions" (``constant`` and ``linear``) are not
functions of the output variable; they are evaluated by the engine.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from refloat._jit import jitable

__all__ = [
    "MF_CODES",
    "MF_FUNCTIONS",
    "MF_N_PARAMS",
    "SUGENO_TYPES",
    "check_params",
    "evaluate_mf",
]


@jitable
def trimf(x, p):
    """Triangle with feet ``a``, ``c`` and peak ``b`` (``a <= b <= c``) [-]."""
    a, b, c = p[0], p[1], p[2]
    if a == b and b == c:
        return 1.0 * (x == a)
    if a == b:
        return (c - x) / (c - b) * ((b <= x) & (x <= c))
    if b == c:
        return (x - a) / (b - a) * ((a <= x) & (x <= b))
    return np.maximum(np.minimum((x - a) / (b - a), (c - x) / (c - b)), 0.0)


@jitable
def trapmf(x, p):
    """Trapezoid with feet ``a``, ``d`` and shoulders ``b``, ``c`` [-]."""
    a, b, c, d = p[0], p[1], p[2], p[3]
    # a rising (falling) flank of zero width is a step at b (c)
    if a != b:
        rise = np.minimum(np.maximum((x - a) / (b - a), 0.0), 1.0)
    else:
        rise = 1.0 * (b <= x)
    if c != d:
        fall = np.minimum(np.maximum((d - x) / (d - c), 0.0), 1.0)
    else:
        fall = 1.0 * (x <= c)
    return np.minimum(rise, fall)


@jitable
def gaussmf(x, p):
    """Gaussian ``exp(-((x - c) / sigma)**2 / 2)`` with parameters ``[sigma c]`` [-]."""
    t = (x - p[1]) / p[0]
    return np.exp(-t * t / 2.0)


@jitable
def gauss2mf(x, p):
    """Two-sided Gaussian ``[sigma1 c1 sigma2 c2]``: left flank below c1, right above c2 [-]."""
    s1, c1, s2, c2 = p[0], p[1], p[2], p[3]
    left = (np.minimum(x, c1) - c1) / s1  # 0 (degree 1) at and above c1
    right = (np.maximum(x, c2) - c2) / s2  # 0 (degree 1) at and below c2
    return np.exp(-left * left / 2.0) * np.exp(-right * right / 2.0)


@jitable
def sigmf(x, p):
    """Sigmoid ``1 / (1 + exp(-a (x - c)))`` with parameters ``[a c]`` [-]."""
    return 1.0 / (1.0 + np.exp(-p[0] * (x - p[1])))


@jitable
def dsigmf(x, p):
    """Absolute difference of two sigmoids ``[a1 c1 a2 c2]`` [-]."""
    return np.abs(1.0 / (1.0 + np.exp(-p[0] * (x - p[1]))) - 1.0 / (1.0 + np.exp(-p[2] * (x - p[3]))))


@jitable
def psigmf(x, p):
    """Product of two sigmoids ``[a1 c1 a2 c2]`` [-]."""
    return (1.0 / (1.0 + np.exp(-p[0] * (x - p[1])))) * (1.0 / (1.0 + np.exp(-p[2] * (x - p[3]))))


@jitable
def gbellmf(x, p):
    """Generalised bell ``1 / (1 + |(x - c) / a|**(2 b))`` with parameters ``[a b c]`` [-].

    At the centre (``t = 0``) fis.c gives 0.5 for ``b == 0`` and 0 for ``b < 0``, which is
    what IEEE ``0**0 = 1`` and ``0**-b = inf`` give.
    """
    t = (x - p[2]) / p[0]
    return 1.0 / (1.0 + (t * t) ** p[1])


@jitable
def smf(x, p):
    """S-shaped spline from 0 at ``a`` to 1 at ``b`` (``[a b]``) [-]."""
    a, b = p[0], p[1]
    if a >= b:
        return 1.0 * (x >= (a + b) / 2.0)
    m = (a + b) / 2.0
    xc = np.minimum(np.maximum(x, a), b)  # 0 below a, 1 above b: both flanks end there
    lo = (xc - a) / (b - a)
    hi = (b - xc) / (b - a)
    return 2.0 * lo * lo * (xc <= m) + (1.0 - 2.0 * hi * hi) * (xc > m)


@jitable
def zmf(x, p):
    """Z-shaped spline from 1 at ``a`` to 0 at ``b`` (``[a b]``) [-]."""
    a, b = p[0], p[1]
    if a >= b:
        return 1.0 * (x <= (a + b) / 2.0)
    m = (a + b) / 2.0
    xc = np.minimum(np.maximum(x, a), b)  # 1 below a, 0 above b: both flanks end there
    lo = (xc - a) / (b - a)
    hi = (b - xc) / (b - a)
    return (1.0 - 2.0 * lo * lo) * (xc <= m) + 2.0 * hi * hi * (xc > m)


@jitable
def pimf(x, p):
    """Pi-shaped ``smf(x, [a b]) * zmf(x, [c d])`` with parameters ``[a b c d]`` [-]."""
    return smf(x, (p[0], p[1])) * zmf(x, (p[2], p[3]))


@jitable
def linsmf(x, p):
    """Linear s-shaped (MATLAB R2022b+): 0 below ``a``, 1 above ``b``, linear between [-]."""
    a, b = p[0], p[1]
    if a == b:
        return 1.0 * (x >= a)
    return np.minimum(np.maximum((x - a) / (b - a), 0.0), 1.0)


@jitable
def linzmf(x, p):
    """Linear z-shaped (MATLAB R2022b+): 1 below ``a``, 0 above ``b``, linear between [-]."""
    a, b = p[0], p[1]
    if a == b:
        return 1.0 * (x < a)
    return np.minimum(np.maximum((b - x) / (b - a), 0.0), 1.0)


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

MF_CODES: dict[str, int] = {name: code for code, name in enumerate(MF_FUNCTIONS)}
"""Integer code of each type in the packed tables of :mod:`refloat.fuzzy.compiled`."""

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
    x = np.asarray(x, dtype=float)
    with np.errstate(over="ignore", divide="ignore"):
        mu = MF_FUNCTIONS[kind](x, tuple(float(v) for v in params))
    return np.asarray(mu, dtype=float)
