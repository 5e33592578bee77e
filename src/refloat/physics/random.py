"""Counter-based random numbers: a run's normals depend only on (run key, stream, counter).

A run's sensor noise and current (E1, E3) must not depend on the batch it runs in, nor on
the order in which threads reach it. Each number is therefore a pure function of the run's
64-bit key, a stream id and a sample counter: SplitMix64 (Steele, Lea & Flood 2014) hashes
the three into a uniform, and Box-Muller turns two uniforms into a normal. The functions
take numbers or numpy arrays of ``uint64`` keys and are compiled into the engine as they are.
"""

from __future__ import annotations

import numpy as np
from numba.extending import overload

from refloat._jit import jitable

__all__ = ["seed_keys", "splitmix64", "counter_uniform", "counter_normal", "counter_normals",
           "STREAM_SENSOR", "STREAM_CURRENT", "STREAM_SPIKES"]

#: Stream of the pressure sensor's noise (E3) [-].
STREAM_SENSOR = 1
#: Stream of the Gauss-Markov current (E1) [-].
STREAM_CURRENT = 2
#: Stream of the depth sensor's spikes (F5): two uniforms per sample and fault slot [-].
STREAM_SPIKES = 3

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_STREAM_OFFSET = np.uint64(0x632BE59BD9B4E019)
_ONE = np.uint64(1)
_S11, _S27, _S30, _S31 = np.uint64(11), np.uint64(27), np.uint64(30), np.uint64(31)
#: 2^-53: a 53-bit integer to a double in [0, 1) [-].
_INV53 = 1.0 / 9007199254740992.0


def seed_keys(seeds):
    """64-bit keys of the counter-based generator, one per run seed (via ``numpy.random.SeedSequence``).

    Parameters
    ----------
    seeds : sequence of int
        Run seeds [-].

    Returns
    -------
    numpy.ndarray of uint64
        One key per seed [-].
    """
    return np.array([np.random.SeedSequence(int(s)).generate_state(1, dtype=np.uint64)[0] for s in seeds],
                    dtype=np.uint64)


@jitable
def splitmix64(z):
    """The SplitMix64 finaliser of a 64-bit integer (wrapping arithmetic) [-]."""
    z = (z ^ (z >> _S30)) * _MIX1
    z = (z ^ (z >> _S27)) * _MIX2
    return z ^ (z >> _S31)


@jitable
def _hashed_uniform(key, stream, index):
    base = key ^ splitmix64(np.uint64(stream) * _GOLDEN + _STREAM_OFFSET)
    z = splitmix64(base + (np.uint64(index) + _ONE) * _GOLDEN)
    return ((z >> _S11) * 1.0 + 0.5) * _INV53


def counter_uniform(key, stream, index):
    """The ``index``-th uniform in (0, 1) of a run's stream [-].

    Parameters
    ----------
    key : numpy.uint64 or numpy.ndarray of uint64
        Run key (:func:`seed_keys`) [-].
    stream : int
        Stream id [-].
    index : int or numpy.ndarray of int
        Position in the stream, >= 0 [-].

    Returns
    -------
    float or numpy.ndarray
        Uniform number, (k + 0.5) 2^-53 with k a 53-bit integer [-].
    """
    with np.errstate(over="ignore"):  # the hash wraps around 2^64 by design
        return _hashed_uniform(key, stream, index)


@overload(counter_uniform)
def _counter_uniform_compiled(key, stream, index):
    def uniform(key, stream, index):
        return _hashed_uniform(key, stream, index)
    return uniform


@jitable
def counter_normal(key, stream, counter, width, j):
    """Standard normal ``j`` of sample ``counter`` of a run's stream (``width`` normals a sample) [-].

    Box-Muller of the uniforms 2 width counter + j and 2 width counter + width + j.

    Parameters
    ----------
    key : numpy.uint64 or numpy.ndarray of uint64
        Run key [-].
    stream : int
        Stream id [-].
    counter : int
        Sample index within the stream, >= 0 [-].
    width : int
        Normals per sample [-].
    j : int or numpy.ndarray of int
        Which normal of the sample, 0 <= j < width [-].

    Returns
    -------
    float or numpy.ndarray
        Standard normal number [-].
    """
    base = counter * (2 * width)
    u1 = counter_uniform(key, stream, base + j)
    u2 = counter_uniform(key, stream, base + width + j)
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)


def counter_normals(keys, stream, counter, width=1):
    """Standard normals of a batch of runs, shape ``(n_runs, width)`` (:func:`counter_normal`) [-].

    Parameters
    ----------
    keys : numpy.ndarray of uint64
        One key per run, shape (n_runs,) [-].
    stream : int
        Stream id [-].
    counter : int
        Sample index within the stream [-].
    width : int
        Normals per run [-].

    Returns
    -------
    numpy.ndarray
        Shape (n_runs, width) [-].
    """
    keys = np.asarray(keys, dtype=np.uint64)[:, None]
    return counter_normal(keys, stream, int(counter), int(width), np.arange(int(width), dtype=np.int64))
