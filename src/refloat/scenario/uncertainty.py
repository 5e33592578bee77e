"""Uncertain scenario parameters for Monte Carlo studies.

A scenario's ``[uncertainty]`` table puts a probability distribution on any numeric
plant field, named by its dotted path::

    [uncertainty]
    "seabed.breakout_factor" = { dist = "uniform", low = 0.25, high = 0.45 }
    "hydrodynamics.z_w" = { dist = "truncnormal", mean = -0.0439, sd = 0.0066, high = 0.0 }
    "bags.count" = { dist = "choice", values = [5, 6, 7], weights = [1, 2, 1] }

Distributions (``dist``):

``normal``      ``mean``, ``sd`` (> 0)
``truncnormal`` ``mean``, ``sd`` (> 0), ``low`` and/or ``high`` (the support)
``uniform``     ``low`` < ``high``
``lognormal``   ``median`` (> 0), ``sigma`` (> 0, standard deviation of ln X)
``triangular``  ``low`` <= ``mode`` <= ``high``, ``low`` < ``high``
``choice``      ``values`` (non-empty), optional ``weights`` (>= 0, same length)

Validation (at load time, before any simulation):

* the path must name a numeric field of the scenario; an unknown path is an error that
  names the closest valid one;
* ``simulation.*``, ``controller.*``, ``physical.controller.*`` and the physical-mode
  step and sampling intervals cannot be uncertain: every run of a batch shares the
  integration grids, and the controller is designed on the nominal scenario, so a
  sampled controller setting would have no effect (use ``refloat sweep`` for those);
* entries the chosen mode does not read (``physical.*`` in paper mode,
  ``actuators.max_purge_rate_m3_s`` in physical mode; the table is :mod:`refloat.models.modes`)
  are dropped from the study with one warning; list entries (``physical.bags``, ``physical.supply.charges``) have
  no dotted path and cannot be uncertain;
* the distribution's support must lie inside the field's bounds (e.g. a ``normal`` on a
  field that must be > 0 is rejected: use ``truncnormal`` with ``low``). Sampled values
  are therefore never clipped; a sample that still breaks a cross-field rule (e.g. a
  target deeper than the seabed) is reported with the run number, never silently
  repaired;
* integer fields (``bags.count``) accept only ``choice`` with integer values.

Sampling is by inverse CDF. The uniform deviate of parameter ``path`` in a run with seed
``s`` comes from ``numpy.random.SeedSequence([STREAM_TAG, s, crc32(path)])``, so a
sample depends only on the run's seed and the parameter's path: adding or removing
another uncertain parameter does not change it, nor does the order of the table.
"""

from __future__ import annotations

import difflib
import functools
import math
import types
import typing
import zlib
from typing import Annotated, Literal, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = [
    "Distribution",
    "Normal",
    "TruncNormal",
    "Uniform",
    "LogNormal",
    "Triangular",
    "Choice",
    "numeric_paths",
    "check_uncertainty",
    "uniform_deviates",
    "sample_values",
    "apply_values",
    "active_table",
    "STREAM_TAG",
]

#: First entropy word of every parameter-sampling stream (keeps them apart from the
#: engine's own streams, which are seeded with the run seed alone).
STREAM_TAG = 0x4D43_5041  # "MCPA"

_SHARED = "every run of a batch shares the integration and sampling grids; vary them with 'refloat sweep --set'"
_DESIGN = "the controller is designed on the nominal scenario, so a sampled setting has no effect; vary it with 'refloat sweep --set'"

#: Path prefixes whose fields cannot carry uncertainty, with the reason.
_FORBIDDEN = {
    "simulation": _SHARED,
    "controller": _DESIGN,
    "physical.controller": _DESIGN,
    "physical.time_step_s": _SHARED,
    "physical.sensors.sample_time_s": _SHARED,
    "physical.current.update_interval_s": _SHARED,
    # the controller's target height is set from these: vary them with 'refloat sweep'
    "site.water_depth_m": "the controller's target is set from it; vary it with 'refloat sweep'",
    "site.target_depth_m": "the controller's target is set from it; vary it with 'refloat sweep'",
}


def _forbidden(path):
    """Reason why ``path`` cannot be uncertain, or None."""
    for prefix, reason in _FORBIDDEN.items():
        if path == prefix or path.startswith(prefix + "."):
            return reason
    return None


def active_table(table, mode, scenario=None, controller=None):
    """Entries of an uncertainty table that act in ``mode``, and the ignored paths.

    Which fields a mode reads is the one table of :mod:`refloat.models.modes` (``physical.*``
    in paper mode, ``actuators.max_purge_rate_m3_s`` in physical mode, ...): entries the
    run would not read are left out (and listed as ignored) rather than sampled to no
    effect. With ``scenario`` the conditional entries count too (an override that
    replaces a field, the controller that uses it).

    Parameters
    ----------
    table : dict
        ``{dotted_path: Distribution}``.
    mode : str
        ``paper`` or ``physical``.
    scenario : refloat.scenario.schema.Scenario, optional
        The nominal scenario (for the conditional entries).
    controller : str, optional
        Controller override.

    Returns
    -------
    tuple
        ``(active table, sorted list of ignored paths)``.
    """
    from refloat.models import modes

    if scenario is None:
        never = modes.NEVER_READ.get(mode, {})
        ignored = {p for p in table if any(modes._matches(e, p) for e in never)}
    else:
        ignored = set(modes.ignored_fields(scenario, mode, controller, paths=table))
    return {p: d for p, d in table.items() if p not in ignored}, sorted(ignored)


class _Dist(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _known_keys(cls, data):
        if isinstance(data, dict):
            valid = list(cls.model_fields)
            for key in data:
                if key not in valid:
                    close = difflib.get_close_matches(str(key), valid, n=1)
                    hint = f"did you mean '{close[0]}'?" if close else f"valid keys: {', '.join(valid)}"
                    raise ValueError(f"unknown key '{key}' for dist = '{data.get('dist')}'; {hint}")
        return data

    def support(self):
        """Closed-or-open support ``(low, high, low_attained, high_attained)``."""
        raise NotImplementedError

    def ppf(self, u):
        """Inverse CDF at uniform deviates ``u`` in (0, 1) (array in, array out)."""
        raise NotImplementedError

    def sample(self, rng):
        """One draw using a :class:`numpy.random.Generator`."""
        return float(self.ppf(np.array([rng.random()]))[0])


class Normal(_Dist):
    """Normal distribution N(mean, sd^2)."""

    dist: Literal["normal"]
    mean: float
    sd: float = Field(gt=0)

    def support(self):
        return (-math.inf, math.inf, False, False)

    def ppf(self, u):
        from scipy.special import ndtri

        return self.mean + self.sd * ndtri(u)


class TruncNormal(_Dist):
    """Normal distribution N(mean, sd^2) truncated to [low, high]."""

    dist: Literal["truncnormal"]
    mean: float
    sd: float = Field(gt=0)
    low: float | None = None
    high: float | None = None

    @model_validator(mode="after")
    def _bounds(self):
        if self.low is None and self.high is None:
            raise ValueError("give low and/or high (otherwise use dist = 'normal')")
        if self.low is not None and self.high is not None and not self.low < self.high:
            raise ValueError(f"low ({self.low:g}) must be < high ({self.high:g})")
        lo, hi = self._standard_bounds()
        from scipy.special import ndtr

        if ndtr(hi) - ndtr(lo) < 1e-12:
            raise ValueError("[low, high] lies too far in the tail of N(mean, sd); move mean or widen the bounds")
        return self

    def _standard_bounds(self):
        lo = -math.inf if self.low is None else (self.low - self.mean) / self.sd
        hi = math.inf if self.high is None else (self.high - self.mean) / self.sd
        return lo, hi

    def support(self):
        lo = -math.inf if self.low is None else self.low
        hi = math.inf if self.high is None else self.high
        return (lo, hi, self.low is not None, self.high is not None)

    def ppf(self, u):
        # scipy.special only (scipy.stats costs seconds to import in every worker); the
        # upper-tail form keeps precision when both bounds lie above the mean.
        from scipy.special import ndtr, ndtri

        u = np.asarray(u, dtype=float)
        a, b = self._standard_bounds()
        if a > 0:
            qa, qb = ndtr(-a), ndtr(-b)
            z = -ndtri(qa - u * (qa - qb))
        else:
            pa, pb = ndtr(a), ndtr(b)
            z = ndtri(pa + u * (pb - pa))
        lo_v, hi_v = self.support()[:2]
        return np.clip(self.mean + self.sd * z, lo_v, hi_v)  # guards the last ulp only


class Uniform(_Dist):
    """Uniform distribution on [low, high)."""

    dist: Literal["uniform"]
    low: float
    high: float

    @model_validator(mode="after")
    def _order(self):
        if not self.low < self.high:
            raise ValueError(f"low ({self.low:g}) must be < high ({self.high:g})")
        return self

    def support(self):
        return (self.low, self.high, True, False)

    def ppf(self, u):
        return self.low + (self.high - self.low) * np.asarray(u)


class LogNormal(_Dist):
    """Log-normal distribution: ln X ~ N(ln median, sigma^2)."""

    dist: Literal["lognormal"]
    median: float = Field(gt=0)
    sigma: float = Field(gt=0)

    def support(self):
        return (0.0, math.inf, False, False)

    def ppf(self, u):
        from scipy.special import ndtri

        return self.median * np.exp(self.sigma * ndtri(u))


class Triangular(_Dist):
    """Triangular distribution on [low, high] with its peak at ``mode``."""

    dist: Literal["triangular"]
    low: float
    mode: float
    high: float

    @model_validator(mode="after")
    def _order(self):
        if not (self.low <= self.mode <= self.high and self.low < self.high):
            raise ValueError(f"need low <= mode <= high and low < high (got {self.low:g}, {self.mode:g}, {self.high:g})")
        return self

    def support(self):
        return (self.low, self.high, self.mode == self.low, self.mode == self.high)

    def ppf(self, u):
        u = np.asarray(u, dtype=float)
        a, c, b = self.low, self.mode, self.high
        fc = (c - a) / (b - a)
        left = a + np.sqrt(u * (b - a) * (c - a))
        right = b - np.sqrt((1.0 - u) * (b - a) * (b - c))
        return np.where(u < fc, left, right)


class Choice(_Dist):
    """Discrete distribution over ``values`` (equally likely unless ``weights``)."""

    dist: Literal["choice"]
    values: list[float] = Field(min_length=1)
    weights: list[float] | None = None

    @model_validator(mode="after")
    def _weights(self):
        if self.weights is not None:
            if len(self.weights) != len(self.values):
                raise ValueError(f"weights has {len(self.weights)} entries but values has {len(self.values)}; give one weight per value")
            if any(w < 0 for w in self.weights) or sum(self.weights) <= 0:
                raise ValueError("weights must be >= 0 with a positive sum")
        return self

    def support(self):
        return (min(self.values), max(self.values), True, True)

    def ppf(self, u):
        w = np.ones(len(self.values)) if self.weights is None else np.asarray(self.weights, dtype=float)
        cum = np.cumsum(w) / w.sum()
        idx = np.minimum(np.searchsorted(cum, np.asarray(u), side="right"), len(self.values) - 1)
        return np.asarray(self.values, dtype=float)[idx]


#: One distribution of the ``[uncertainty]`` table, chosen by its ``dist`` key.
Distribution = Annotated[
    Union[Normal, TruncNormal, Uniform, LogNormal, Triangular, Choice],  # noqa: UP007
    Field(discriminator="dist"),
]


# --- paths ------------------------------------------------------------------------------


def _section_class(annotation):
    return annotation if isinstance(annotation, type) and issubclass(annotation, BaseModel) else None


def _numeric_kind(annotation):
    """'float', 'int' or None for a field annotation (Optional allowed, bool/Literal not)."""
    if annotation is bool:
        return None
    if annotation in (float, int):
        return annotation.__name__
    origin = typing.get_origin(annotation)
    if origin in (Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        if len(args) == 1:
            return _numeric_kind(args[0])
    return None


def _walk(model_cls, prefix=""):
    for name, field in model_cls.model_fields.items():
        path = f"{prefix}{name}"
        sub = _section_class(field.annotation)
        if sub is not None:
            yield from _walk(sub, path + ".")
        else:
            yield path, field


def numeric_paths(model_cls=None, include_forbidden=False):
    """Dotted paths of the numeric fields of the scenario model.

    Parameters
    ----------
    model_cls : type, optional
        Pydantic model class (default :class:`refloat.scenario.schema.Scenario`).
    include_forbidden : bool
        Include ``simulation.*`` and ``controller.*`` (which cannot be uncertain).

    Returns
    -------
    dict
        ``{path: (kind, field_info)}`` with kind ``'float'`` or ``'int'``.
    """
    return dict(_numeric_paths(model_cls, include_forbidden))


@functools.lru_cache(maxsize=8)
def _numeric_paths(model_cls=None, include_forbidden=False):
    if model_cls is None:
        from refloat.scenario.schema import Scenario as model_cls
    out = {}
    for path, field in _walk(model_cls):
        kind = _numeric_kind(field.annotation)
        if kind is None:
            continue
        if not include_forbidden and _forbidden(path):
            continue
        out[path] = (kind, field)
    return out


def _bounds(field):
    lo = hi = None  # (value, attained_allowed)
    for m in field.metadata:
        if getattr(m, "gt", None) is not None:
            lo = (float(m.gt), False)
        if getattr(m, "ge", None) is not None:
            lo = (float(m.ge), True)
        if getattr(m, "lt", None) is not None:
            hi = (float(m.lt), False)
        if getattr(m, "le", None) is not None:
            hi = (float(m.le), True)
    return lo, hi


def _check_one(path, dist, paths, all_fields):
    where = f"uncertainty.{path}"
    if path not in paths:
        if _forbidden(path) and path in all_fields:
            return f"{where}: cannot be uncertain: {_forbidden(path)}"
        sections = {p.split(".")[0] for p in all_fields}
        if path in sections or any(p.startswith(path + ".") for p in all_fields):
            example = next(p for p in paths if p.startswith(path + ".")) if any(p.startswith(path + ".") for p in paths) else next(iter(paths))
            return f"{where}: '{path}' is a section, not a numeric field; name a field such as '{example}'"
        if path in _all_leaf_paths():
            return f"{where}: not a numeric field; only numbers can carry a distribution"
        close = difflib.get_close_matches(path, list(paths), n=1, cutoff=0.6)
        hint = f"did you mean '{close[0]}'?" if close else "see 'refloat scenarios show' for the field names"
        return f"{path}: unknown path; {hint}"
    kind, field = paths[path]
    if kind == "int":
        if not isinstance(dist, Choice) or any(v != int(v) for v in dist.values):
            return f"{where}: integer field; use dist = 'choice' with integer values (e.g. values = [5, 6, 7])"
    s_lo, s_hi, lo_att, hi_att = dist.support()
    lo, hi = _bounds(field)
    if lo is not None:
        bound, allowed = lo
        ok = s_lo > bound or (s_lo == bound and (allowed or not lo_att))
        if not ok:
            rel = ">=" if allowed else ">"
            fix = "use dist = 'truncnormal' with low inside the bound" if math.isinf(s_lo) else f"raise the lower end of the distribution (now {s_lo:g})"
            return f"{where}: the field must be {rel} {bound:g} but dist = '{dist.dist}' can go below; {fix}"
    if hi is not None:
        bound, allowed = hi
        ok = s_hi < bound or (s_hi == bound and (allowed or not hi_att))
        if not ok:
            rel = "<=" if allowed else "<"
            fix = "use dist = 'truncnormal' with high inside the bound" if math.isinf(s_hi) else f"lower the upper end of the distribution (now {s_hi:g})"
            return f"{where}: the field must be {rel} {bound:g} but dist = '{dist.dist}' can go above; {fix}"
    return None


_LEAVES = None


def _all_leaf_paths():
    global _LEAVES
    if _LEAVES is None:
        from refloat.scenario.schema import Scenario

        _LEAVES = {p for p, _ in _walk(Scenario)}
    return _LEAVES


def check_uncertainty(table, model_cls=None):
    """Problems of an ``[uncertainty]`` table, as one-line messages (empty when valid).

    Parameters
    ----------
    table : dict
        ``{dotted_path: Distribution}``.
    model_cls : type, optional
        Scenario model class (default :class:`refloat.scenario.schema.Scenario`).

    Returns
    -------
    list of str
        One message per problem, each naming the path and the fix.
    """
    paths = numeric_paths(model_cls)
    all_fields = numeric_paths(model_cls, include_forbidden=True)
    problems = []
    for path in table:
        msg = _check_one(path, table[path], paths, all_fields)
        if msg:
            problems.append(msg)
    return problems


# --- sampling and applying ---------------------------------------------------------------


def uniform_deviates(seeds, path):
    """Uniform deviates in (0, 1), one per run seed, for parameter ``path``.

    Parameters
    ----------
    seeds : sequence of int
        Run seeds.
    path : str
        Dotted path of the parameter.

    Returns
    -------
    numpy.ndarray
        Shape ``(len(seeds),)``; from ``SeedSequence([STREAM_TAG, seed, crc32(path)])``.
    """
    key = zlib.crc32(path.encode("utf-8"))
    words = np.array([np.random.SeedSequence([STREAM_TAG, int(s), key]).generate_state(1, np.uint64)[0] for s in seeds], dtype=np.uint64)
    return ((words >> np.uint64(11)).astype(np.float64) + 0.5) / 2.0**53


def sample_values(table, seeds):
    """Sampled values of every uncertain parameter for each run seed.

    Parameters
    ----------
    table : dict
        ``{dotted_path: Distribution}`` (a scenario's ``uncertainty``).
    seeds : sequence of int
        Run seeds.

    Returns
    -------
    dict
        ``{path: numpy.ndarray of shape (len(seeds),)}``, paths sorted.
    """
    return {path: np.asarray(table[path].ppf(uniform_deviates(seeds, path)), dtype=float) for path in sorted(table)}


def apply_values(scenario, values, run=None):
    """A copy of ``scenario`` with the dotted-path ``values`` set, re-validated.

    The uncertainty table of the copy is empty (it is a plant, not a study).

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        Nominal scenario.
    values : dict
        ``{dotted_path: number}``.
    run : int, optional
        Run number, named in error messages.

    Returns
    -------
    refloat.scenario.schema.Scenario

    Raises
    ------
    refloat.errors.ScenarioError
        When the values break a rule of the scenario (never clipped).
    """
    from pydantic import ValidationError

    from refloat.errors import ScenarioError
    from refloat.scenario.schema import Scenario, _problems

    data = scenario.model_dump()
    data["uncertainty"] = {}
    kinds = _numeric_paths(type(scenario), include_forbidden=True)
    for path, value in values.items():
        node = data
        parts = path.split(".")
        for part in parts[:-1]:
            node = node[part]
        kind = kinds.get(path, ("float",))[0]
        node[parts[-1]] = int(round(float(value))) if kind == "int" else float(value)
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        shown = ", ".join(f"{p} = {float(v):.6g}" for p, v in values.items())
        label = f"run {run}" if run is not None else "sample"
        raise ScenarioError([f"{p} ({label}: {shown}); narrow the distributions so every sample is a valid scenario" for p in _problems(exc)], scenario.name) from None
