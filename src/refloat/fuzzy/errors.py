"""Errors raised by :mod:`refloat.fuzzy`."""

from __future__ import annotations

from refloat.errors import RefloatError

__all__ = ["FisFormatError"]


class FisFormatError(RefloatError):
    """A ``.fis`` or ``.fll`` file (or a system built in code) is invalid or unsupported.

    The message is a single line naming the source, the line number, the problem
    and the fix, e.g. ``"tipper.fis line 12: unknown membership function type
    'foomf' (supported: trimf, trapmf, ...)"``.

    Parameters
    ----------
    source : str
        File name (or a short description of where the system came from).
    line : int or None
        1-based line number of the offending line, if known.
    problem : str
        What is wrong and how to fix it.
    """

    def __init__(self, source: str, line: int | None, problem: str):
        self.source = source
        self.line = line
        self.problem = " ".join(str(problem).split())
        where = f"{source} line {line}" if line is not None else source
        super().__init__(f"{where}: {self.problem}")
