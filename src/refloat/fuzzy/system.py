"""The fuzzy inference system: data model, validation and packing for the compiled engine.

Semantics follow MATLAB's ``evalfis`` (Fuzzy Logic Toolbox; the reference is the
toolbox's C implementation ``fis.c``, which ``evalfis`` used up to R2018a):

* A rule's firing strength is the AND (or OR, for ``: 2`` rules) of its antecedent
  degrees; a 0 index ("don't care") contributes 1 to an AND and 0 to an OR; a
  negative index ``-k`` contributes ``1 - mu_k`` (NOT).  The strength is then
  multiplied by the rule weight.
* Mamdani: each rule's consequent set, sampled on ``n_points`` evenly spaced
  points of the output range (both ends included, 101 by default), is implied
  (``min``/``prod``) by the firing strength, the rule outputs are aggregated
  (``max``/``sum``/``probor``) and the aggregate is defuzzified on the same
  discrete grid.  A negative consequent index uses the complement ``1 - mu``; a 0
  consequent means the rule does not drive that output.
* Sugeno: each output "MF" is a level ``z`` (``constant``, or ``linear`` in the
  inputs); ``wtaver`` is ``sum(w z) / sum(w)`` and ``wtsum`` is ``sum(w z)``,
  where the denominator sums the firing strengths of *all* rules (as ``fis.c``).
* If no rule fires (total firing strength 0), or an output's aggregated set has
  zero area, the output is the midpoint of its range (documented ``evalfis``
  behaviour: "Defuzzified output value set to its mean range value").
* Inputs outside their range are *not* clipped: MATLAB evaluates the membership
  functions at the given value and only warns ("Input 1 expects a value in range
  ..."); refloat does the same and logs one warning per system.

The integration rule is configurable so that other engines can be matched
exactly: ``"discrete"`` (MATLAB, default), ``"midpoint"`` (fuzzylite: ``n_points``
cell midpoints, its bisector/som/lom definitions) and ``"trapezoid"``
(scikit-fuzzy: exact integrals of the piecewise-linear interpolant on
``n_points`` points including both ends; plain smallest/largest of maximum).

:meth:`FuzzySystem.evaluate` runs the one compiled implementation of :mod:`.compiled` on
the arrays :meth:`FuzzySystem.pack` builds once per system.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass, field

import numpy as np

from . import compiled, packed
from .errors import FisFormatError
from .mf import MF_FUNCTIONS, SUGENO_TYPES, check_params

__all__ = [
    "AND_METHODS",
    "OR_METHODS",
    "IMP_METHODS",
    "AGG_METHODS",
    "MAMDANI_DEFUZZ",
    "SUGENO_DEFUZZ",
    "INTEGRATIONS",
    "MembershipFunction",
    "Variable",
    "Rule",
    "FuzzySystem",
]

logger = logging.getLogger(__name__)

AND_METHODS = ("min", "prod")
OR_METHODS = ("max", "probor")
IMP_METHODS = ("min", "prod")
AGG_METHODS = ("max", "sum", "probor")
MAMDANI_DEFUZZ = ("centroid", "bisector", "mom", "som", "lom")
SUGENO_DEFUZZ = ("wtaver", "wtsum")
INTEGRATIONS = ("discrete", "midpoint", "trapezoid")



@dataclass(frozen=True)
class MembershipFunction:
    """One linguistic term (fuzzy set) of a variable.

    Parameters
    ----------
    name : str
        Linguistic label, e.g. ``"NB"``.
    kind : str
        MATLAB type name: ``trimf``, ``gaussmf``, ... or, for Sugeno outputs,
        ``constant`` / ``linear``.
    params : tuple of float
        Parameters in MATLAB's order.
    """

    name: str
    kind: str
    params: tuple[float, ...]

    def __post_init__(self):
        object.__setattr__(self, "params", tuple(float(p) for p in self.params))


@dataclass(frozen=True)
class Variable:
    """An input or output variable.

    Parameters
    ----------
    name : str
        Variable name.
    range : tuple of float
        ``(low, high)`` of the universe of discourse [same units as the values].
    mfs : tuple of MembershipFunction
        Its terms, in MATLAB order (rule index 1 is ``mfs[0]``).
    """

    name: str
    range: tuple[float, float]
    mfs: tuple[MembershipFunction, ...]

    def __post_init__(self):
        object.__setattr__(self, "range", (float(self.range[0]), float(self.range[1])))
        object.__setattr__(self, "mfs", tuple(self.mfs))


@dataclass(frozen=True)
class Rule:
    """One rule in MATLAB's indexed form.

    Parameters
    ----------
    antecedent : tuple of int
        One 1-based MF index per input; 0 = don't care, negative = NOT.
    consequent : tuple of int
        One 1-based MF index per output; 0 = output not driven, negative = NOT.
    weight : float
        Multiplies the firing strength.
    connective : int
        1 = AND, 2 = OR.
    """

    antecedent: tuple[int, ...]
    consequent: tuple[int, ...]
    weight: float = 1.0
    connective: int = 1

    def __post_init__(self):
        object.__setattr__(self, "antecedent", tuple(int(i) for i in self.antecedent))
        object.__setattr__(self, "consequent", tuple(int(i) for i in self.consequent))
        object.__setattr__(self, "weight", float(self.weight))
        object.__setattr__(self, "connective", int(self.connective))


def _fail(source, problem, line=None):
    raise FisFormatError(source, line, problem)


@dataclass(frozen=True, eq=False, repr=False)
class FuzzySystem:
    """A Mamdani or Sugeno fuzzy inference system with MATLAB semantics.

    Parameters
    ----------
    name : str
        System name.
    kind : {"mamdani", "sugeno"}
        Inference type.
    inputs, outputs : tuple of Variable
        Input and output variables.
    rules : tuple of Rule
        Rule base in MATLAB's indexed form.
    and_method, or_method : str
        ``min``/``prod`` and ``max``/``probor``.
    imp_method : str
        Implication ``min``/``prod`` (Mamdani only; ignored by Sugeno, as MATLAB).
    agg_method : str
        Aggregation ``max``/``sum``/``probor`` (Mamdani only).
    defuzz_method : str, optional
        ``centroid``/``bisector``/``mom``/``som``/``lom`` (Mamdani) or
        ``wtaver``/``wtsum`` (Sugeno); default ``centroid`` or ``wtaver``.
    n_points : int
        Number of output samples (MATLAB's ``NumSamplePoints``, default 101); for
        ``integration="midpoint"`` it is fuzzylite's resolution (number of cells).
    integration : {"discrete", "midpoint", "trapezoid"}
        Discretisation convention (see module docstring).

    Notes
    -----
    The system is immutable; use :meth:`replace` to change settings.  The arrays
    :meth:`evaluate` needs (:meth:`pack`) are built at construction.
    """

    name: str
    kind: str
    inputs: tuple[Variable, ...]
    outputs: tuple[Variable, ...]
    rules: tuple[Rule, ...]
    and_method: str = "min"
    or_method: str = "max"
    imp_method: str = "min"
    agg_method: str = "max"
    defuzz_method: str | None = None
    n_points: int = 101
    integration: str = "discrete"
    _packed: dict = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "inputs", tuple(self.inputs))
        object.__setattr__(self, "outputs", tuple(self.outputs))
        object.__setattr__(self, "rules", tuple(self.rules))
        object.__setattr__(self, "kind", str(self.kind).lower())
        if self.defuzz_method is None:  # MATLAB's defaults (mamfis / sugfis)
            object.__setattr__(self, "defuzz_method", "wtaver" if self.kind == "sugeno" else "centroid")
        self._validate()
        object.__setattr__(self, "_packed", self._pack())

    # ------------------------------------------------------------------ setup
    @property
    def n_inputs(self) -> int:
        """Number of input variables."""
        return len(self.inputs)

    @property
    def n_outputs(self) -> int:
        """Number of output variables."""
        return len(self.outputs)

    def replace(self, **changes) -> "FuzzySystem":
        """Return a copy with some fields changed (e.g. ``and_method="prod"``)."""
        return dataclasses.replace(self, **changes)

    def __repr__(self):
        return (f"FuzzySystem({self.name!r}, {self.kind}, {self.n_inputs} input(s), "
                f"{self.n_outputs} output(s), {len(self.rules)} rule(s), AND={self.and_method}, "
                f"OR={self.or_method}, IMP={self.imp_method}, AGG={self.agg_method}, "
                f"DEFUZZ={self.defuzz_method}, n_points={self.n_points}, integration={self.integration!r})")

    def output_arrays(self, k: int = 0) -> dict:
        """Precomputed arrays of Mamdani output ``k``, for external compiled kernels.

        Returns
        -------
        dict
            ``y`` (output grid, shape (P,)), ``sets`` (sampled consequent sets and
            complements actually used, shape (G, P)), ``live`` (indices of the rules
            driving this output, in file order), ``live_rows`` (row of ``sets`` for
            each of them) and ``mid`` (range midpoint, the no-fire value).  Copies;
            stable public names for what :meth:`evaluate` uses internally.
        """
        if self.kind != "mamdani":
            raise ValueError(f"{self.name}: output_arrays is for Mamdani systems")
        pk = self.pack()
        s0, s1 = pk.out_sets[k], pk.out_sets[k + 1]
        l0, l1 = pk.out_live[k], pk.out_live[k + 1]
        order = np.argsort(pk.live_rule[l0:l1], kind="stable")  # the rules back in file order
        return {"y": pk.y[k].copy(), "sets": pk.sets[s0:s1, :pk.y.shape[1]].copy(),
                "live": pk.live_rule[l0:l1][order], "live_rows": pk.live_set[l0:l1][order] - s0,
                "mid": float(pk.mid[k])}

    def __eq__(self, other):
        if not isinstance(other, FuzzySystem):
            return NotImplemented
        names = [f.name for f in dataclasses.fields(self) if f.compare]
        return all(getattr(self, n) == getattr(other, n) for n in names)

    __hash__ = None

    def _validate(self):
        src = self.name or "fuzzy system"
        if self.kind not in ("mamdani", "sugeno"):
            _fail(src, f"unknown system type '{self.kind}' (supported: mamdani, sugeno)")
        for label, value, allowed in (
            ("AndMethod", self.and_method, AND_METHODS),
            ("OrMethod", self.or_method, OR_METHODS),
            ("ImpMethod", self.imp_method, IMP_METHODS),
            ("AggMethod", self.agg_method, AGG_METHODS),
        ):
            if value not in allowed:
                _fail(src, f"unsupported {label} '{value}' (supported: {', '.join(allowed)})")
        defuzz = MAMDANI_DEFUZZ if self.kind == "mamdani" else SUGENO_DEFUZZ
        if self.defuzz_method not in defuzz:
            _fail(src, f"unsupported DefuzzMethod '{self.defuzz_method}' for a {self.kind} "
                       f"system (supported: {', '.join(defuzz)})")
        if self.integration not in INTEGRATIONS:
            _fail(src, f"unknown integration '{self.integration}' (supported: {', '.join(INTEGRATIONS)})")
        if int(self.n_points) < 2:
            _fail(src, f"n_points must be at least 2, got {self.n_points}")
        if not self.inputs:
            _fail(src, "a fuzzy system needs at least one input")
        if not self.outputs:
            _fail(src, "a fuzzy system needs at least one output")
        for role, variables in (("input", self.inputs), ("output", self.outputs)):
            for j, var in enumerate(variables, 1):
                lo, hi = var.range
                ok_equal = role == "output" and self.kind == "sugeno" and lo == hi
                if not (np.isfinite(lo) and np.isfinite(hi) and (lo < hi or ok_equal)):
                    _fail(src, f"{role} {j} '{var.name}': range [{lo:g} {hi:g}] must be finite with low < high")
                for k, mf in enumerate(var.mfs, 1):
                    where = f"{role} {j} '{var.name}' MF{k} '{mf.name}'"
                    sugeno_out = role == "output" and self.kind == "sugeno"
                    if sugeno_out and mf.kind not in SUGENO_TYPES:
                        _fail(src, f"{where}: Sugeno outputs must be 'constant' or 'linear', got '{mf.kind}'")
                    if not sugeno_out and mf.kind not in MF_FUNCTIONS:
                        _fail(src, f"{where}: unknown membership function type '{mf.kind}' "
                                   f"(supported: {', '.join(MF_FUNCTIONS)})")
                    problem = check_params(mf.kind, mf.params, self.n_inputs)
                    if problem:
                        _fail(src, f"{where}: {problem}")
        for r, rule in enumerate(self.rules, 1):
            if len(rule.antecedent) != self.n_inputs or len(rule.consequent) != self.n_outputs:
                _fail(src, f"rule {r}: needs {self.n_inputs} antecedent and {self.n_outputs} consequent indices")
            if rule.connective not in (1, 2):
                _fail(src, f"rule {r}: connective must be 1 (AND) or 2 (OR), got {rule.connective}")
            if not (np.isfinite(rule.weight) and rule.weight >= 0):
                _fail(src, f"rule {r}: weight must be a finite number >= 0, got {rule.weight}")
            for role, idx, variables in (("input", rule.antecedent, self.inputs),
                                         ("output", rule.consequent, self.outputs)):
                for j, (i, var) in enumerate(zip(idx, variables), 1):
                    if abs(i) > len(var.mfs):
                        _fail(src, f"rule {r}: {role} {j} '{var.name}' has no membership function "
                                   f"{abs(i)} (it has {len(var.mfs)})")
                    if i < 0 and role == "output" and self.kind == "sugeno":
                        _fail(src, f"rule {r}: negated consequent in a Sugeno system is undefined "
                                   "in MATLAB's evalfis; use a positive output index")

    def _pack(self) -> dict:
        """The packed arrays of :mod:`.packed`, built once, and the input ranges."""
        inputs = [[(m.kind, m.params) for m in v.mfs] for v in self.inputs]
        antecedents = [r.antecedent for r in self.rules]
        connectives = [r.connective for r in self.rules]
        weights = [r.weight for r in self.rules]
        outputs = [self._pack_output(k) for k in range(self.n_outputs)]
        if self.kind == "sugeno":
            pk = packed.sugeno_pack(inputs, antecedents, connectives, weights, outputs,
                                    and_method=self.and_method, or_method=self.or_method,
                                    defuzz_method=self.defuzz_method)
        else:
            pk = packed.mamdani_pack(inputs, antecedents, connectives, weights, outputs,
                                     and_method=self.and_method, or_method=self.or_method,
                                     imp_method=self.imp_method, agg_method=self.agg_method,
                                     defuzz_method=self.defuzz_method, integration=self.integration)
        ranges = np.array([v.range for v in self.inputs])
        return {"packed": pk, "in_lo": ranges[:, 0], "in_hi": ranges[:, 1], "warned": False}

    def _grid(self, lo, hi):
        p = int(self.n_points)
        if self.integration == "midpoint":
            dx = (hi - lo) / p
            return lo + (np.arange(p) + 0.5) * dx
        if self.integration == "trapezoid":
            return np.linspace(lo, hi, p)
        step = (hi - lo) / (p - 1)
        return lo + step * np.arange(p)  # fis.c: X[j] = min + step*j

    def _pack_output(self, k: int) -> dict:
        """Output ``k``: the sets (or Sugeno levels) that rules drive, and those rules per set."""
        var = self.outputs[k]
        lo, hi = var.range
        cons = np.array([r.consequent[k] for r in self.rules], dtype=int)
        m = len(var.mfs)
        live = np.flatnonzero(cons > 0) if self.kind == "sugeno" else np.flatnonzero(cons != 0)
        # row m + s of the extended table is NOT set s (a negated consequent)
        col = np.where(cons[live] > 0, cons[live] - 1, m - cons[live] - 1)
        used = np.unique(col)
        out = {"mid": (lo + hi) / 2.0, "rules": [live[col == s] for s in used]}
        if self.kind == "sugeno":
            coef = np.zeros((m, self.n_inputs + 1))
            for s, mf in enumerate(var.mfs):
                if mf.kind == "constant":
                    coef[s, -1] = mf.params[0]
                else:
                    coef[s, :] = mf.params
            out["coef"] = coef[used]
            return out
        y = self._grid(lo, hi)
        with np.errstate(over="ignore", divide="ignore"):
            mf_grid = np.array([MF_FUNCTIONS[mf.kind](y, mf.params) for mf in var.mfs]).reshape(m, y.size)
        ext = np.vstack([mf_grid, 1.0 - mf_grid])
        out["y"] = y
        out["sets"] = ext[used].reshape(len(used), y.size)
        return out

    def pack(self) -> packed.Packed:
        """The system as the flat arrays of :mod:`refloat.fuzzy.compiled` (built once; shared, do
        not modify), for :func:`~refloat.fuzzy.compiled.evaluate_sample` in a compiled caller."""
        return self._packed["packed"]

    # ------------------------------------------------------------- evaluation
    def _checked(self, x):
        x = np.asarray(x, dtype=float)
        if x.ndim == 1 and x.size == self.n_inputs:
            x = x[None, :]
        if x.ndim != 2 or x.shape[1] != self.n_inputs:
            raise ValueError(f"{self.name}: evaluate expects an array of shape (n, {self.n_inputs}), "
                             f"got {x.shape}")
        if not np.isfinite(x).all():
            raise ValueError(f"{self.name}: inputs must be finite numbers (found NaN or inf)")
        c = self._packed
        if not c["warned"] and x.size and (np.any(x < c["in_lo"]) or np.any(x > c["in_hi"])):
            c["warned"] = True
            logger.warning("%s: inputs outside their ranges are evaluated unclipped, as MATLAB's "
                           "evalfis does (it only warns)", self.name)
        # one compiled specialisation: C-contiguous, writeable float64
        return x if x.flags.c_contiguous and x.flags.writeable else np.array(x, order="C")

    def evaluate(self, x) -> np.ndarray:
        """Evaluate the system on a batch of inputs.

        Parameters
        ----------
        x : array_like, shape (n, n_inputs)
            Crisp inputs, one row per case (a 1-D array of length ``n_inputs`` is
            taken as one case).

        Returns
        -------
        numpy.ndarray, shape (n, n_outputs)
            Crisp outputs.
        """
        x = self._checked(x)
        out = np.empty((x.shape[0], self.n_outputs))
        if x.shape[0]:
            compiled.run_batch(compiled.evaluate_batch, self._packed["packed"], x, out)
        return out

    def firing_strengths(self, x) -> np.ndarray:
        """Weighted firing strength of every rule, shape (n, n_rules).

        Parameters
        ----------
        x : numpy.ndarray, shape (n, n_inputs)
            Crisp inputs.
        """
        x = self._checked(x)
        w = np.empty((x.shape[0], len(self.rules)))
        if x.shape[0] and self.rules:
            compiled.run_batch(compiled.strengths_batch, self._packed["packed"], x, w)
        return w
