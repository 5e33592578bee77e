"""Where numba caches refloat's compiled functions, each probed in a fresh interpreter.

The cache must survive a reinstall of the package (``pip install '.[mc]'`` replaces its folder)
and be shared by virtual environments: it is keyed by the version and the package's sources, not
by where they are installed, and a change to any source file gives a fresh cache. A
``NUMBA_CACHE_DIR`` set by the user wins.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import refloat

PACKAGE = Path(refloat.__file__).resolve().parent

#: Prints where numba caches the lift controller's batch (defined in control/supervisor.py, it
#: inlines the observer of control/observer.py) and the PID's batch, without compiling them.
WHERE = ("import json; from refloat.control import pid, supervisor\n"
         "print(json.dumps([supervisor._lift_batch._cache.cache_path, pid._pid_batch._cache.cache_path]))")

#: Runs the PID's batch (a small kernel: seconds to compile) and prints numba's cache counts.
USE = ("import json; import numpy as np; from refloat.control import pid\n"
       "c = pid.PurgePID(1.0, 0.1, 0.1, 0.1); c.reset(2)\n"
       "out = c.step(np.array([0.3, 0.5]), 0.2)\n"
       "assert out.shape == (2,)\n"
       "s = pid._pid_batch.stats\n"
       "print(json.dumps([sum(s.cache_hits.values()), sum(s.cache_misses.values())]))")


def _env(cache_home, pythonpath, **extra):
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "PYTHONPATH", "XDG_CACHE_HOME")}
    env.update(XDG_CACHE_HOME=str(cache_home), PYTHONPATH=str(pythonpath), **extra)
    return env


def _probe(source, env):
    out = subprocess.run([sys.executable, "-c", source], capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def _install(into):
    """A copy of the package's sources in ``into`` (a stand-in for another install of them)."""
    shutil.copytree(PACKAGE, into / "refloat", symlinks=True, ignore=shutil.ignore_patterns("__pycache__"))
    return into


def test_the_kernels_are_cached_in_the_user_cache_folder_by_version(tmp_path):
    lift, pid = _probe(WHERE, _env(tmp_path / "cache", PACKAGE.parent))
    root = tmp_path / "cache" / "refloat" / "numba"
    for path, folder in ((lift, "control"), (pid, "control")):
        path = Path(path)
        assert path.parent.parent == root, path
        assert path.parent.name.startswith(f"{refloat.__version__}-"), path
        assert path.name == folder


def test_a_numba_cache_dir_set_by_the_user_wins(tmp_path):
    lift, _ = _probe(WHERE, _env(tmp_path / "cache", PACKAGE.parent, NUMBA_CACHE_DIR=str(tmp_path / "mine")))
    assert Path(lift).is_relative_to(tmp_path / "mine"), lift
    assert not (tmp_path / "cache" / "refloat").exists()


def test_the_cache_is_the_same_wherever_the_sources_are_installed_and_new_when_any_file_changes(tmp_path):
    cache = tmp_path / "cache"
    here = _probe(WHERE, _env(cache, _install(tmp_path / "a")))
    there = _probe(WHERE, _env(cache, _install(tmp_path / "b")))
    assert here == there
    # the observer is compiled into the supervisor's kernel, which numba's per-file check misses
    observer = tmp_path / "b" / "refloat" / "control" / "observer.py"
    observer.write_text(observer.read_text() + "\n# edited\n")
    edited = _probe(WHERE, _env(cache, tmp_path / "b"))
    assert edited[0] != here[0]
    assert Path(edited[0]).parent.parent == Path(here[0]).parent.parent


def test_a_reinstalled_package_loads_its_kernels_from_the_cache_instead_of_compiling(tmp_path):
    cache = tmp_path / "cache"
    first = _install(tmp_path / "site-a")
    assert _probe(USE, _env(cache, first)) == [0, 1]  # compiled and saved
    shutil.rmtree(first)  # as pip does: the old files go, the new ones have new times and a new place
    assert _probe(USE, _env(cache, _install(tmp_path / "site-b"))) == [1, 0]
