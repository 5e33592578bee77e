"""The one decorator that marks a function compilable, and the one place numba is configured.

A function marked :func:`jitable` stays a plain Python function for Python callers (numpy arrays
in, numpy arrays out: analysis, plots, tests) and is compiled into any compiled caller that uses
it (``numba.extending.register_jitable``), so the engine and the analysis call the same source.
pvlib's ``spa.py`` decorates one source for numba or plain Python in the same way.

:func:`compiled` is the one set of options every engine entry point is built with: cached on disk
(the first compile of a kernel is announced on stderr by the engine that triggers it), and
numpy's error model, so that a division by zero gives inf/NaN, which the loop detects and reports,
rather than an exception from inside a parallel region.
"""

from __future__ import annotations

import numba
from numba.extending import register_jitable

__all__ = ["jitable", "compiled", "prange"]

prange = numba.prange


def jitable(func=None, *, refcounted=True):
    """Mark ``func`` as callable from compiled code; Python callers get ``func`` itself.

    Use as ``@jitable`` or ``@jitable(refcounted=False)``.  ``refcounted=False`` compiles it
    without reference counting (numba's ``_nrt=False``): for a function that allocates nothing
    and keeps no array beyond its return (views inside it are fine), called per sample or step
    with a record of many arrays.  Each array read from a record is otherwise counted up and
    down with atomic operations; in the fuzzy inference that made a sample three times slower.
    """
    if func is None:
        return lambda f: jitable(f, refcounted=refcounted)
    if refcounted:
        return register_jitable(func)
    return register_jitable(_nrt=False)(func)


def compiled(func=None, *, parallel=False, **options):
    """``numba.njit`` with the project's options (disk cache, numpy error model).

    Use as ``@compiled`` or ``@compiled(parallel=True)``.
    """
    opts = dict(cache=True, error_model="numpy", parallel=parallel)
    opts.update(options)
    if func is None:
        return lambda f: numba.njit(**opts)(f)
    return numba.njit(**opts)(func)
