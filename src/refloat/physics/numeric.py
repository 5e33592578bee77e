"""Selections that compile to plain branches on numbers and stay ``numpy`` on arrays.

``numpy.where`` compiled by numba returns a 0-d array even for numbers, which breaks the
type of a scalar expression and costs an allocation in the engine's inner loop. :func:`where`
is ``numpy.where`` for Python callers and, in compiled code, a conditional expression when
its arguments are numbers (``numpy.where`` when they are arrays). :func:`uniform` is the test
that the whole-shape branches of :mod:`refloat.physics.shapes` take.
"""

from __future__ import annotations

import numpy as np
from numba.core import types
from numba.extending import overload

from refloat._jit import jitable


__all__ = ["where", "uniform", "anywhere", "clip"]

_SCALAR = (types.Number, types.Boolean)


def where(condition, x, y):
    """``numpy.where(condition, x, y)``; a number for numbers when compiled [same unit as x, y]."""
    return np.where(condition, x, y)


@overload(where)
def _where_compiled(condition, x, y):
    if isinstance(condition, _SCALAR) and isinstance(x, _SCALAR) and isinstance(y, _SCALAR):
        def select(condition, x, y):
            return x if condition else y
        return select

    def broadcast(condition, x, y):
        return np.where(condition, x, y)
    return broadcast


def uniform(flag):
    """True when ``flag`` holds everywhere: for one bag's numbers, the flag itself [-]."""
    return bool(np.all(flag))


def anywhere(flag):
    """True when ``flag`` holds somewhere: for numbers, the flag itself [-]."""
    return bool(np.any(flag))


# compiled, a number's flag is itself: no 0-d array is allocated in the inner loop
@overload(uniform)
def _uniform_compiled(flag):
    if isinstance(flag, _SCALAR):
        return lambda flag: flag
    return lambda flag: np.all(flag)


@overload(anywhere)
def _anywhere_compiled(flag):
    if isinstance(flag, _SCALAR):
        return lambda flag: flag
    return lambda flag: np.any(flag)


@jitable
def clip(v, lo, hi):
    """``numpy.clip`` of a number [same unit as ``v``]; NaN passes through (caught as divergence)."""
    if v < lo:
        return lo
    if v > hi:
        return hi
    return v
