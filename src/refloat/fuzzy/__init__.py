"""Fuzzy inference with MATLAB ``evalfis`` semantics, ``.fis``/``.fll`` interchange.

Main entry points
-----------------
:class:`FuzzySystem`          the system; ``evaluate(x)`` is vectorised over a batch
:func:`paper_supervisor`      the 49-rule supervisor of Velayudhan (2018)
:func:`read_fis`, :func:`write_fis`   MATLAB ``.fis`` files
:class:`FisFormatError`       raised for malformed or unsupported files (one line)
"""

from .errors import FisFormatError
from .fis import parse_fis, read_fis, write_fis
from .mf import evaluate_mf
from .supervisor import PAPER_VARIANTS, paper_supervisor
from .system import FuzzySystem, MembershipFunction, Rule, Variable

__all__ = [
    "FisFormatError",
    "FuzzySystem",
    "MembershipFunction",
    "PAPER_VARIANTS",
    "Rule",
    "Variable",
    "evaluate_mf",
    "paper_supervisor",
    "parse_fis",
    "read_fis",
    "write_fis",
]
