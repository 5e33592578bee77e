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

import hashlib
import logging
import time
from contextlib import contextmanager
from pathlib import Path

import numba
from numba.core import event
from numba.extending import register_jitable

__all__ = ["jitable", "compiled", "prange", "announce_compile"]

logger = logging.getLogger(__name__)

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


@contextmanager
def announce_compile(dispatchers, notice, *args):
    """Within the block, log ``notice % args`` as a warning when one of ``dispatchers`` starts
    compiling (not when it is loaded from the disk cache), and the time it took as info."""
    targets = {id(d) for d in dispatchers}
    started = []

    class _Listener(event.Listener):
        def on_start(self, ev):
            if id(ev.data["dispatcher"]) in targets and not started:
                started.append(time.perf_counter())
                logger.warning(notice, *args)

        def on_end(self, ev):
            pass

    with event.install_listener("numba:compile", _Listener()):
        yield
    if started:
        logger.info("compiled in %.1f s", time.perf_counter() - started[0])


def source_stamp(*folders):
    """A hash of the ``.py`` sources under ``folders`` (recursively) and of this file [-].

    numba's disk cache checks only the file of a compiled entry, so the jitable functions it
    calls from other files would be used stale after an edit. An entry that takes this stamp as
    a closure value (which numba's cache key includes) gets a new cache entry whenever any of
    those sources changes.
    """
    here = Path(__file__).resolve()
    root = here.parent
    paths = {here}
    for folder in folders:
        paths.update(Path(folder).resolve().rglob("*.py"))
    digest = hashlib.sha256()
    for path in sorted(paths):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    return int.from_bytes(digest.digest()[:7], "little")
