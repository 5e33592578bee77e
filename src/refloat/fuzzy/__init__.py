"""Fuzzy inference with MATLAB ``evalfis`` semantics, ``.fis``/``.fll`` interchange.

Main entry points
-----------------
:class:`FuzzySystem`          the system; ``evaluate(x)`` is vectorised over a batch
:func:`paper_supervisor`      the 49-rule supervisor of Velayudhan (2018)
:func:`read_fis`, :func:`write_fis`   MATLAB ``.fis`` files
:func:`read_fll`, :func:`write_fll`   fuzzylite ``.fll`` files
:func:`read_any`, :func:`write_any`   either, by extension (a system without rules refused); :func:`describe` a summary
:func:`compile_lookup`        opt-in (bi)linear lookup table for 1- and 2-input systems
figures: refloat.plotting.fuzzy
:class:`FisFormatError`       raised for malformed or unsupported files (one line)
"""

from .errors import FisFormatError
from .fis import format_fis, parse_fis, read_fis, write_fis
from .fll import format_fll, parse_fll, read_fll, write_fll
from .io import describe, read_any, require_rules, write_any
from .lookup import LookupTable, compile_lookup
from .mf import evaluate_mf
from .supervisor import PAPER_VARIANTS, paper_supervisor
from .system import FuzzySystem, MembershipFunction, Rule, Variable

__all__ = [
    "FisFormatError",
    "FuzzySystem",
    "LookupTable",
    "MembershipFunction",
    "PAPER_VARIANTS",
    "Rule",
    "Variable",
    "compile_lookup",
    "describe",
    "evaluate_mf",
    "format_fis",
    "format_fll",
    "parse_fll",
    "read_any",
    "require_rules",
    "read_fll",
    "write_any",
    "write_fll",
    "paper_supervisor",
    "parse_fis",
    "read_fis",
    "write_fis",
]
