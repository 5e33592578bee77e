"""Compiled lookup tables for 1- and 2-input systems (opt-in, for large batches).

The exact engine is sampled once on a regular grid over the input ranges and
evaluated afterwards by linear (1 input) or bilinear (2 inputs) interpolation
(:func:`refloat.fuzzy.compiled.lookup_rows`, the same function a compiled caller uses).
Inputs outside the ranges are clamped to the table's edge, unlike the exact
engine, which evaluates them unclipped (MATLAB's behaviour).

The build measures the interpolation error against exact evaluation at the
centres of all grid cells (where bilinear error peaks for smooth surfaces) plus
random points, and returns it; nothing is printed.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from . import compiled, packed
from .system import FuzzySystem

__all__ = ["LookupTable", "compile_lookup"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class LookupTable:
    """A sampled fuzzy surface with (bi)linear interpolation.

    Attributes
    ----------
    lo, hi : numpy.ndarray
        Input ranges covered by the table.
    table : numpy.ndarray
        Samples, shape ``(n_1, n_outputs)`` or ``(n_1, n_2, n_outputs)``.
    max_error : float
        Largest measured |table - exact| relative to the output range.
    max_abs_error : numpy.ndarray
        Largest measured absolute error per output [output units].
    """

    name: str
    lo: np.ndarray = field(repr=False)
    hi: np.ndarray = field(repr=False)
    table: np.ndarray = field(repr=False)
    max_error: float = 0.0
    max_abs_error: np.ndarray = field(default=None, repr=False)
    _packed: packed.Packed = field(default=None, init=False, repr=False, compare=False)

    @property
    def n_inputs(self) -> int:
        """Number of inputs (1 or 2)."""
        return self.lo.size

    def pack(self) -> packed.Packed:
        """The table as the flat arrays of :mod:`refloat.fuzzy.packed` (for a compiled caller)."""
        if self._packed is None:
            object.__setattr__(self, "_packed", packed.lookup_pack(self.table, self.lo, self.hi))
        return self._packed

    def evaluate(self, x) -> np.ndarray:
        """Interpolate the table at ``x`` (shape ``(n, n_inputs)``), returning ``(n, n_outputs)``."""
        x = np.asarray(x, dtype=float)
        if x.ndim == 1 and x.size == self.n_inputs:
            x = x[None, :]
        if x.ndim != 2 or x.shape[1] != self.n_inputs:
            raise ValueError(f"{self.name}: lookup table expects shape (n, {self.n_inputs}), got {x.shape}")
        if not (x.flags.c_contiguous and x.flags.writeable):
            x = np.array(x, order="C")
        out = np.empty((x.shape[0], self.table.shape[-1]))
        if x.shape[0]:
            compiled.run_batch(compiled.evaluate_batch, self.pack(), x, out)
        return out


def compile_lookup(system: FuzzySystem, resolution: int | tuple = 257, n_random: int = 20000,
                   seed: int = 0) -> LookupTable:
    """Sample ``system`` on a grid and return a :class:`LookupTable`.

    Parameters
    ----------
    system : FuzzySystem
        A system with 1 or 2 inputs.
    resolution : int or tuple of int
        Grid points per input (both ends included).
    n_random : int
        Extra random check points for the error measurement.
    seed : int
        Seed of the check points.

    Returns
    -------
    LookupTable
        With ``max_error`` (relative to the output range) measured and logged.
    """
    if system.n_inputs not in (1, 2):
        raise ValueError(f"{system.name}: lookup tables need 1 or 2 inputs, the system has "
                         f"{system.n_inputs}; use FuzzySystem.evaluate")
    sizes = np.broadcast_to(np.asarray(resolution, dtype=int), (system.n_inputs,))
    if np.any(sizes < 2):
        raise ValueError(f"{system.name}: lookup resolution must be >= 2 per input")
    lo = np.array([v.range[0] for v in system.inputs])
    hi = np.array([v.range[1] for v in system.inputs])
    axes = [np.linspace(a, b, n) for a, b, n in zip(lo, hi, sizes)]
    mesh = np.meshgrid(*axes, indexing="ij")
    pts = np.column_stack([m.ravel() for m in mesh])
    table = system.evaluate(pts).reshape(*sizes, system.n_outputs)
    lut = LookupTable(system.name, lo, hi, table, 0.0, np.zeros(system.n_outputs))
    centres = np.meshgrid(*[(ax[:-1] + ax[1:]) / 2 for ax in axes], indexing="ij")
    check = np.column_stack([c.ravel() for c in centres])
    rng = np.random.default_rng(seed)
    check = np.vstack([check, lo + (hi - lo) * rng.random((n_random, system.n_inputs))])
    err = np.abs(lut.evaluate(check) - system.evaluate(check)).max(axis=0)
    span = np.array([v.range[1] - v.range[0] for v in system.outputs])
    rel = float(np.max(err / np.where(span > 0, span, 1.0)))
    logger.info("%s: lookup table %s built; max error %.3g of the output range (%d check points)",
                system.name, "x".join(map(str, sizes)), rel, len(check))
    return LookupTable(system.name, lo, hi, table, rel, err)
