"""Compiled solver backends (the ``fast`` extra: numba).

:func:`simulate_paper_numba` runs the paper-mode closed loop of :func:`refloat.simulation.run_batch` in one numba kernel each, in parallel over the runs of a
batch, with the same order of operations as :func:`refloat.solvers.numpy_loop.integrate`, so
its results agree with the numpy engine to round-off. numba is imported only when
the kernel is first used.
"""

from __future__ import annotations

__all__ = ["simulate_paper_numba"]


def simulate_paper_numba(*args, **kwargs):
    """See :func:`refloat.kernels.paper_numba.simulate_paper_numba`."""
    from refloat.kernels.paper_numba import simulate_paper_numba as impl

    return impl(*args, **kwargs)

