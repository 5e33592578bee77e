"""The one decorator that marks a function compilable, and the one place numba is configured.

A function marked :func:`jitable` stays a plain Python function for Python callers (numpy arrays
in, numpy arrays out: analysis, plots, tests) and is compiled into any compiled caller that uses
it (``numba.extending.register_jitable``), so the engine and the analysis call the same source.
pvlib's ``spa.py`` decorates one source for numba or plain Python in the same way.

:func:`compiled` is the one set of options every engine entry point is built with: cached on disk
(the first compile of a kernel is announced on stderr by the engine that triggers it), and
numpy's error model, so that a division by zero gives inf/NaN, which the loop detects and reports,
rather than an exception from inside a parallel region.

numba's disk cache of refloat's functions lives in the user's cache folder
(``~/.cache/refloat/numba/<version>-<stamp>`` on Linux, ``$XDG_CACHE_HOME`` respected; see
:func:`cache_root`), not in the package's ``__pycache__``: reinstalling the package (``pip install
'.[mc]'``) replaces its folder, and numba's own per-folder cache would be lost with it and not
shared between virtual environments. The stamp is a hash of every source file of the package, so a
change to any file (a jitable function compiled into another file's kernel, which numba's own
per-file check would miss) gets a fresh cache. A ``NUMBA_CACHE_DIR`` set by the user wins.
"""

from __future__ import annotations

import functools
import hashlib
import logging
import os
import re
import shutil
import time
from contextlib import contextmanager
from pathlib import Path

import numba
from numba.core import caching, event
from numba.extending import register_jitable
from numba.misc.appdirs import AppDirs

from refloat._version import __version__

__all__ = ["jitable", "compiled", "prange", "announce_compile", "cache_root", "package_stamp"]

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


#: The package's folder: every function refloat compiles is defined in a file under it.
_PACKAGE = Path(__file__).resolve().parent
#: A cache folder of another version or other sources that no process has used for this long is
#: removed when a process opens its own: each edit of a working copy would otherwise leave one
#: behind (tens of MB each).
_STALE_AFTER_S = 30 * 24 * 3600.0
_ENTRY = re.compile(r"^[\w.+!-]+-[0-9a-f]{16}$")


@functools.cache
def package_stamp():
    """A hash of every ``.py`` file of the installed package, names and contents (16 hex digits).

    The same sources give the same stamp wherever they are installed; numba's own stamp is per
    file, so the kernels that inline a jitable function of another file were not recompiled
    when only that file changed.
    """
    digest = hashlib.sha256()
    for path in sorted(_PACKAGE.rglob("*.py")):
        digest.update(path.relative_to(_PACKAGE).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()[:16]


def cache_root():
    """The folder numba caches this version's compiled functions in [-]: the user's cache
    folder (numba's platform rules, as its own user-wide cache; ``$XDG_CACHE_HOME`` on Linux),
    ``refloat/numba/<version>-<stamp>``. Not used when ``NUMBA_CACHE_DIR`` is set."""
    base = Path(AppDirs(appname="refloat", appauthor=False).user_cache_dir) / "numba"
    return base / f"{__version__}-{package_stamp()}"


@functools.cache
def _opened(root):
    """Make ``root``, mark it used now, and remove its long-unused siblings (best effort).

    Returns False when ``root`` cannot be written (numba then falls back to its own locations).
    """
    try:
        root.mkdir(parents=True, exist_ok=True)
        os.utime(root)
    except OSError:
        return False
    cutoff = time.time() - _STALE_AFTER_S
    try:
        siblings = [p for p in root.parent.iterdir() if p != root and _ENTRY.match(p.name)]
    except OSError:
        siblings = []
    for path in siblings:
        try:
            stale = path.is_dir() and path.stat().st_mtime < cutoff
        except OSError:
            continue
        if stale:
            logger.info("removing the unused numba cache %s", path)
            shutil.rmtree(path, ignore_errors=True)
    return True


class _PackageCacheLocator(caching._CacheLocator):
    """numba's cache locator for functions defined in refloat's own files: :func:`cache_root`,
    one sub-folder per package folder, invalidated by :func:`package_stamp`."""

    def __init__(self, py_func, py_file, relative):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = str(cache_root().joinpath(relative))

    def get_cache_path(self):
        return self._cache_path

    def get_source_stamp(self):
        return package_stamp()

    def get_disambiguator(self):
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func, py_file):
        try:
            relative = Path(py_file).resolve().parent.relative_to(_PACKAGE)
        except (OSError, ValueError):
            return None  # not one of refloat's files: numba's own locators
        if not _opened(cache_root()):
            return None
        self = cls(py_func, py_file, relative)
        try:
            self.ensure_cache_path()
        except OSError:
            return None
        return self


def _register_locator():
    """Put :class:`_PackageCacheLocator` right after numba's ``NUMBA_CACHE_DIR`` locator, so a
    folder the user set still wins and other packages' functions are untouched."""
    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl  # older numba: _CacheImpl
    locators = impl._locator_classes
    if _PackageCacheLocator in locators:
        return
    at = next((i + 1 for i, c in enumerate(locators) if "UserProvided" in c.__name__), 0)
    locators.insert(at, _PackageCacheLocator)


_register_locator()
