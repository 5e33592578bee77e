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

__all__ = ["where", "uniform"]


def where(condition, x, y):
    """``numpy.where(condition, x, y)``; a number for numbers when compiled [same unit as x, y]."""
    return np.where(condition, x, y)


@overload(where)
def _where_compiled(condition, x, y):
    scalar = (types.Number, types.Boolean)
    if isinstance(condition, scalar) and isinstance(x, scalar) and isinstance(y, scalar):
        def select(condition, x, y):
            return x if condition else y
        return select

    def broadcast(condition, x, y):
        return np.where(condition, x, y)
    return broadcast


@jitable
def uniform(flag):
    """True when ``flag`` holds everywhere: for one bag's numbers, the flag itself [-]."""
    return np.all(np.asarray(flag))
