"""The supervisory fuzzy controller of Velayudhan (2018), shipped as data."""

from __future__ import annotations

from functools import lru_cache
from importlib import resources

from .fis import parse_fis
from .system import FuzzySystem

__all__ = ["PAPER_VARIANTS", "paper_supervisor"]

PAPER_VARIANTS = {
    "prod-probor": dict(and_method="prod", or_method="probor", imp_method="prod", agg_method="probor"),
    "min-max": dict(and_method="min", or_method="max", imp_method="min", agg_method="max"),
}
"""Operator sets: AND, OR, implication and aggregation methods."""


@lru_cache(maxsize=None)
def _base() -> FuzzySystem:
    text = resources.files("refloat.fuzzy").joinpath("data/velayudhan2018.fis").read_text("utf-8")
    return parse_fis(text, source="velayudhan2018.fis")


def paper_supervisor(variant: str = "prod-probor", **options) -> FuzzySystem:
    """Return the paper's 49-rule Mamdani supervisor (Velayudhan 2018, §3.3, Table 1).

    Inputs ``ze`` (normalised depth error) and ``w`` (its normalised rate), output
    ``u``; all on [-1, 1] with seven ``gaussmf`` sets NB..PB (sigma 0.1416);
    centroid defuzzification on MATLAB's 101-point grid.

    Parameters
    ----------
    variant : {"prod-probor", "min-max"}
        Operator set (AND, OR, implication, aggregation).
    **options
        Further :class:`FuzzySystem` fields, e.g. ``n_points`` or ``integration``.

    Returns
    -------
    FuzzySystem
        ``evaluate(x)`` maps an ``(n, 2)`` array ``[ze, w]`` to ``(n, 1)``.

    References
    ----------
    Velayudhan, A. (2018). Ocean Engineering. doi:10.1016/j.oceaneng.2018.10.049
    """
    if variant not in PAPER_VARIANTS:
        raise ValueError(f"unknown supervisor variant {variant!r} (choose one of: "
                         f"{', '.join(PAPER_VARIANTS)})")
    if not options:
        return _variant(variant)
    return _base().replace(name=f"velayudhan2018-{variant}", **PAPER_VARIANTS[variant], **options)


@lru_cache(maxsize=None)
def _variant(variant):
    # a FuzzySystem is frozen, so one packed system per variant serves every run (packing the
    # 49 rules and their output windows is a few ms, a tenth of a paper run)
    return _base().replace(name=f"velayudhan2018-{variant}", **PAPER_VARIANTS[variant])
