"""The fuzzy inference system: data model and vectorised Mamdani/Sugeno engine.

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
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass, field

import numpy as np

from . import _kernels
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

_CHUNK_BYTES = 4 * 2**20  # bound on the largest temporary of one chunk (cache-friendly)
_KERNEL_MIN_BATCH = 2  # a kernel call costs a few microseconds more than numpy for one row
_POLY_MAX_GROUP = 12  # probor polynomial trick: bounded cancellation (< 2**12 eps)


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
    The system is immutable; use :meth:`replace` to change settings.  All arrays
    needed by :meth:`evaluate` are precomputed at construction.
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
    _compiled: dict = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "inputs", tuple(self.inputs))
        object.__setattr__(self, "outputs", tuple(self.outputs))
        object.__setattr__(self, "rules", tuple(self.rules))
        object.__setattr__(self, "kind", str(self.kind).lower())
        if self.defuzz_method is None:  # MATLAB's defaults (mamfis / sugfis)
            object.__setattr__(self, "defuzz_method", "wtaver" if self.kind == "sugeno" else "centroid")
        self._validate()
        object.__setattr__(self, "_compiled", self._compile())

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
        spec = self._compiled["outputs"][k]
        return {"y": spec["y"].copy(), "sets": spec["sets"].copy(), "live": spec["live"].copy(),
                "live_rows": spec["live_rows"].copy(), "mid": float(spec["mid"])}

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

    def _compile(self) -> dict:
        c: dict = {}
        # input degrees: per input, a list of (fn, params), or a vectorised gaussian
        c["inputs"] = []
        for var in self.inputs:
            if var.mfs and all(m.kind == "gaussmf" for m in var.mfs):
                sig = np.array([m.params[0] for m in var.mfs])
                cen = np.array([m.params[1] for m in var.mfs])
                c["inputs"].append(("gauss", sig, cen))
            else:
                c["inputs"].append(("generic", [(MF_FUNCTIONS[m.kind], m.params) for m in var.mfs]))
        ranges = np.array([v.range for v in self.inputs])
        c["in_lo"], c["in_hi"] = ranges[:, 0], ranges[:, 1]
        # rule antecedent gathers into [mu (m), 1 - mu (m), ones, zeros]
        rules = self.rules
        c["n_rules"] = len(rules)
        c["weights"] = np.array([r.weight for r in rules], dtype=float)
        conn = np.array([r.connective for r in rules], dtype=int)
        c["and_idx"] = np.flatnonzero(conn == 1)
        c["or_idx"] = np.flatnonzero(conn == 2)
        cols_and, cols_or = [], []
        for j, var in enumerate(self.inputs):
            m = len(var.mfs)
            def col(i, zero_col):
                return i - 1 if i > 0 else (m + (-i) - 1 if i < 0 else zero_col)
            cols_and.append(np.array([col(rules[r].antecedent[j], 2 * m) for r in c["and_idx"]], dtype=int))
            cols_or.append(np.array([col(rules[r].antecedent[j], 2 * m + 1) for r in c["or_idx"]], dtype=int))
        c["cols_and"], c["cols_or"] = cols_and, cols_or
        c["unit_weights"] = bool(np.all(c["weights"] == 1.0))
        # an input needs the [mu, 1 - mu, 1, 0] extension only for NOT / don't care
        c["plain"] = [all(r.antecedent[j] > 0 for r in rules) and c["or_idx"].size == 0
                      for j in range(self.n_inputs)]
        # for the fused kernel: one column table over [mu, 1 - mu, 1, 0] of every input,
        # or over mu alone when no rule uses NOT, don't care or OR
        c["conn"] = conn
        c["ext_plain"] = all(c["plain"])
        c["ext_width"] = max([(len(v.mfs) if c["ext_plain"] else 2 * len(v.mfs) + 2) for v in self.inputs])
        full = np.zeros((self.n_inputs, len(rules)), dtype=np.int64)
        for j, var in enumerate(self.inputs):
            m = len(var.mfs)
            for r, rule in enumerate(rules):
                i = rule.antecedent[j]
                full[j, r] = i - 1 if i > 0 else (m - i - 1 if i < 0 else (2 * m if rule.connective == 1 else 2 * m + 1))
        c["cols_full"] = full
        c["outputs"] = [self._compile_output(k) for k in range(self.n_outputs)]
        return c

    def _grid(self, lo, hi):
        p = int(self.n_points)
        if self.integration == "midpoint":
            dx = (hi - lo) / p
            return lo + (np.arange(p) + 0.5) * dx
        if self.integration == "trapezoid":
            return np.linspace(lo, hi, p)
        step = (hi - lo) / (p - 1)
        return lo + step * np.arange(p)  # fis.c: X[j] = min + step*j

    def _compile_output(self, k: int) -> dict:
        var = self.outputs[k]
        lo, hi = var.range
        out: dict = {"mid": (lo + hi) / 2.0}
        cons = np.array([r.consequent[k] for r in self.rules], dtype=int)
        m = len(var.mfs)
        if self.kind == "sugeno":
            coef = np.zeros((m, self.n_inputs + 1))
            for s, mf in enumerate(var.mfs):
                if mf.kind == "constant":
                    coef[s, -1] = mf.params[0]
                else:
                    coef[s, :] = mf.params
            out["coef"] = coef
            live = np.flatnonzero(cons > 0)
            out["groups"] = _groups(live, cons[live] - 1)
            return out
        y = self._grid(lo, hi)
        out["y"] = y
        mf_grid = np.array([MF_FUNCTIONS[mf.kind](y, mf.params) for mf in var.mfs]).reshape(m, y.size)
        ext = np.vstack([mf_grid, 1.0 - mf_grid])  # row m + s: NOT set s
        live = np.flatnonzero(cons != 0)
        col = np.where(cons[live] > 0, cons[live] - 1, m + (-cons[live]) - 1)
        groups = _groups(live, col)
        out["groups"] = groups
        out["sets"] = ext[[g[0] for g in groups]] if groups else np.zeros((0, y.size))
        # rules sorted by consequent set, for one reduceat per chunk
        out["perm"] = np.concatenate([r for _, r in groups]) if groups else np.zeros(0, int)
        out["starts"] = np.cumsum([0] + [len(r) for _, r in groups])[:-1]
        out["rule_sets"] = ext[np.concatenate([[s] * len(r) for s, r in groups]).astype(int)] \
            if groups else np.zeros((0, y.size))
        imp, agg = self.imp_method, self.agg_method
        if agg == "max" or (agg == "sum" and imp == "prod"):
            out["strategy"] = "reduced"  # per consequent set first
        elif agg == "probor" and imp == "prod" and all(len(g[1]) <= _POLY_MAX_GROUP for g in groups):
            out["strategy"] = "poly"
            out["powers"] = [ext[s][None, :] ** np.arange(len(r) + 1)[:, None] for s, r in groups]
        else:
            out["strategy"] = "rules"
            # rules in file order, as fis.c folds them (matters for ties in mom/som/lom)
            order = np.sort(np.concatenate([rs for _, rs in groups]))
            row_of = {int(r): ext[s] for s, rs in groups for r in rs}
            out["rule_rows"] = [(int(r), row_of[int(r)]) for r in order]
        # scikit-fuzzy inserts the points where each set crosses its clip level, so
        # its max-min centroid is exact for the piecewise-linear sets: do the same
        out["exact_pl"] = (self.integration == "trapezoid" and imp == "min" and agg == "max"
                           and self.defuzz_method == "centroid")
        live_rules = np.concatenate([r for _, r in groups]) if groups else np.zeros(0, int)
        group_of = np.concatenate([[g] * len(r) for g, (_, r) in enumerate(groups)]).astype(int) \
            if groups else np.zeros(0, int)
        order = np.argsort(live_rules, kind="stable")  # rules back in file order
        out["live"], out["live_rows"] = live_rules[order], group_of[order]
        rule_group = np.full(len(self.rules), -1, dtype=np.int64)
        rule_group[live_rules] = group_of
        out["rule_group"] = rule_group
        # numba path: everything but the sum-of-products GEMM and scikit-fuzzy's exact PL centroid
        out["kernel"] = bool(groups) and not out["exact_pl"] and not (agg == "sum" and imp == "prod")
        out["work"] = y.size * max(len(groups), 1) * 8 * (len(groups) + 2 if out["exact_pl"] else 1)
        return out

    # ------------------------------------------------------------- evaluation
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
        x = np.asarray(x, dtype=float)
        if x.ndim == 1 and x.size == self.n_inputs:
            x = x[None, :]
        if x.ndim != 2 or x.shape[1] != self.n_inputs:
            raise ValueError(f"{self.name}: evaluate expects an array of shape (n, {self.n_inputs}), "
                             f"got {x.shape}")
        if not np.isfinite(x).all():
            raise ValueError(f"{self.name}: inputs must be finite numbers (found NaN or inf)")
        c = self._compiled
        if not c.get("warned") and x.size and (
                np.any(x < c["in_lo"]) or np.any(x > c["in_hi"])):
            c["warned"] = True
            logger.warning("%s: inputs outside their ranges are evaluated unclipped, as MATLAB's "
                           "evalfis does (it only warns)", self.name)
        n = x.shape[0]
        result = np.empty((n, self.n_outputs))
        use_kernel = n >= _KERNEL_MIN_BATCH and any(o.get("kernel") for o in c["outputs"]) \
            and _kernels.available()
        if use_kernel and self.kind == "mamdani" and all(o["kernel"] for o in c["outputs"]):
            work = 8 * self.n_inputs * c["ext_width"] * 2  # fused: only the input degrees
        else:
            work = max([8 * 4 * max(c["n_rules"], 1)] + [
                8 * 2 * o["y"].size if (use_kernel and o.get("kernel")) else o.get("work", 8)
                for o in c["outputs"]])
        chunk = max(1, _CHUNK_BYTES // work)
        for start in range(0, n, chunk):
            result[start:start + chunk] = self._evaluate_chunk(x[start:start + chunk])
        return result

    def firing_strengths(self, x) -> np.ndarray:
        """Weighted firing strength of every rule, shape (n, n_rules).

        Parameters
        ----------
        x : numpy.ndarray, shape (n, n_inputs)
            Crisp inputs.
        """
        c = self._compiled
        x = np.asarray(x, dtype=float)
        n = x.shape[0]
        ext = []
        for j, spec in enumerate(c["inputs"]):
            xj = x[:, j:j + 1]
            if spec[0] == "gauss":
                t = (xj - spec[2]) / spec[1]
                mu = np.exp(-0.5 * t * t)
            elif spec[1]:
                mu = np.empty((n, len(spec[1])))
                for k, (fn, p) in enumerate(spec[1]):
                    mu[:, k] = fn(xj[:, 0], p)
            else:
                mu = np.zeros((n, 0))
            if c["plain"][j]:
                ext.append(mu)
            else:
                ext.append(np.hstack([mu, 1.0 - mu, np.ones((n, 1)), np.zeros((n, 1))]))
        if c["or_idx"].size == 0:
            parts = ((None, c["cols_and"], self.and_method),)
        else:
            parts = ((c["and_idx"], c["cols_and"], self.and_method),
                     (c["or_idx"], c["cols_or"], self.or_method))
        w = None if parts[0][0] is None else np.empty((n, c["n_rules"]))
        for idx, cols, op in parts:
            if idx is not None and idx.size == 0:
                continue
            acc = ext[0][:, cols[0]]
            for j in range(1, len(ext)):
                g = ext[j][:, cols[j]]
                if op == "min":
                    np.minimum(acc, g, out=acc)
                elif op == "max":
                    np.maximum(acc, g, out=acc)
                elif op == "prod":
                    acc *= g
                else:  # probor
                    acc += g - acc * g
            if idx is None:
                w = acc
            else:
                w[:, idx] = acc
        if w is None:
            w = np.zeros((n, 0))
        if c["unit_weights"]:
            return w
        return w * c["weights"]

    def _ext_stack(self, x):
        """Per-input ``[mu, 1 - mu, 1, 0]``, stacked to ``(n_inputs, n, C)`` for the kernel."""
        c = self._compiled
        n = x.shape[0]
        ext = (np.empty if c["ext_plain"] and len({len(v.mfs) for v in self.inputs}) == 1
               else np.zeros)((self.n_inputs, n, c["ext_width"]))
        for j, spec in enumerate(c["inputs"]):
            xj = x[:, j:j + 1]
            if spec[0] == "gauss":
                t = (xj - spec[2]) / spec[1]
                mu = np.exp(-0.5 * t * t)
            else:
                mu = np.empty((n, len(spec[1])))
                for k, (fn, p) in enumerate(spec[1]):
                    mu[:, k] = fn(xj[:, 0], p)
            m = mu.shape[1]
            ext[j, :, :m] = mu
            if not c["ext_plain"]:
                ext[j, :, m:2 * m] = 1.0 - mu
                ext[j, :, 2 * m] = 1.0
        return ext

    def _evaluate_chunk(self, x):
        c = self._compiled
        n = x.shape[0]
        if (self.kind == "mamdani" and n >= _KERNEL_MIN_BATCH and c["n_rules"]
                and all(o["kernel"] for o in c["outputs"]) and _kernels.available()):
            return self._evaluate_fused(x)
        w = self.firing_strengths(x)
        fired = w.sum(axis=1) > 0
        out = np.empty((n, self.n_outputs))
        for k, spec in enumerate(c["outputs"]):
            if self.kind == "sugeno":
                out[:, k] = self._sugeno(x, w, spec)
            elif spec["kernel"] and n >= _KERNEL_MIN_BATCH and _kernels.available():
                out[:, k] = self._kernel_output(w, spec)
            elif spec.get("exact_pl") and spec["groups"]:
                big_w = np.maximum.reduceat(w[:, spec["perm"]], spec["starts"], axis=1)
                out[:, k] = _pl_maxmin_centroid(big_w, spec["sets"], spec["y"], spec["mid"])
            else:
                out[:, k] = self._defuzz(self._aggregate(w, spec), spec)
            out[~fired, k] = spec["mid"]
        return out

    def _evaluate_fused(self, x):
        c = self._compiled
        ext = self._ext_stack(x)
        out = np.empty((x.shape[0], self.n_outputs))
        fused = self.defuzz_method == "centroid" and self.integration in ("discrete", "midpoint")
        for k, spec in enumerate(c["outputs"]):
            args = (ext, c["cols_full"], c["conn"], self.and_method == "prod", self.or_method == "probor",
                    c["weights"], spec["rule_group"], np.arange(len(spec["groups"])), spec["sets"],
                    self.imp_method == "min", self.agg_method)
            if fused:
                res = _kernels.mamdani(*args, y=spec["y"])
                out[:, k] = np.where(np.isnan(res), spec["mid"], res)
            else:
                out[:, k] = self._defuzz(_kernels.mamdani(*args), spec)
        return out

    def _kernel_output(self, w, spec):
        imp_min = self.imp_method == "min"
        fused = self.defuzz_method == "centroid" and self.integration in ("discrete", "midpoint")
        if self.agg_method == "max":  # max_r imp(w_r, mu_s) = imp(max_r w_r, mu_s) per set
            big_w = np.maximum.reduceat(w[:, spec["perm"]], spec["starts"], axis=1)
            cols, rows = big_w, np.arange(len(spec["groups"]))
        else:
            cols, rows = w[:, spec["live"]], spec["live_rows"]
        if fused:
            res = _kernels.aggregate(cols, rows, spec["sets"], imp_min, self.agg_method, y=spec["y"])
            return np.where(np.isnan(res), spec["mid"], res)
        mu = _kernels.aggregate(cols, rows, spec["sets"], imp_min, self.agg_method)
        return self._defuzz(mu, spec)

    def _sugeno(self, x, w, spec):
        levels = x @ spec["coef"][:, :-1].T + spec["coef"][:, -1]
        num = np.zeros(x.shape[0])
        for s, rules in spec["groups"]:
            num += w[:, rules].sum(axis=1) * levels[:, s]
        if self.defuzz_method == "wtsum":
            return num
        total = w.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(total > 0, num / np.where(total > 0, total, 1.0), spec["mid"])

    def _aggregate(self, w, spec):
        """Aggregated output fuzzy set on the output grid, shape (n, n_points)."""
        n = w.shape[0]
        groups = spec["groups"]
        p = spec["y"].size
        if not groups:
            return np.zeros((n, p))
        imp, agg = self.imp_method, self.agg_method
        strategy = spec["strategy"]
        if strategy == "reduced":
            red = np.maximum if agg == "max" else np.add
            big_w = red.reduceat(w[:, spec["perm"]], spec["starts"], axis=1)
            sets = spec["sets"]
            if agg == "sum":  # sum_r w_r * mu_s(y) = (sum_r w_r) * mu_s(y)
                return big_w @ sets
            if imp == "min":
                return np.minimum(big_w[:, :, None], sets[None, :, :]).max(axis=1)
            return (big_w[:, :, None] * sets[None, :, :]).max(axis=1)
        if n * spec["perm"].size * p <= 500_000 and agg == "probor":
            # tiny batches: one broadcast over (n, rules, points) is cheapest
            wr = w[:, spec["perm"], None]
            rs = spec["rule_sets"][None, :, :]
            v = np.minimum(wr, rs) if imp == "min" else wr * rs
            return 1.0 - np.prod(1.0 - v, axis=1)
        if strategy == "poly":
            # probor of prod-implied sets: 1 - prod_r (1 - w_r mu_s(y)); per set s the
            # product is a polynomial in mu_s(y) whose coefficients are elementary
            # symmetric polynomials of the w_r, so it is one matrix product per set.
            keep = np.ones((n, p))
            for (s, rules), powers in zip(groups, spec["powers"]):
                e = np.zeros((n, len(rules) + 1))
                e[:, 0] = 1.0
                for t, r in enumerate(rules, 1):
                    e[:, 1:t + 1] = e[:, 1:t + 1] + w[:, r:r + 1] * e[:, 0:t]
                e[:, 1::2] *= -1.0
                keep *= e @ powers
            return 1.0 - keep
        acc = np.zeros((n, p))
        for r, row in spec["rule_rows"]:
            wr = w[:, r:r + 1]
            v = np.minimum(wr, row) if imp == "min" else wr * row
            if agg == "max":
                acc = np.maximum(acc, v)
            elif agg == "sum":
                acc = acc + v
            else:
                acc = acc + v - acc * v
        return acc

    def _defuzz(self, mu, spec):
        y = spec["y"]
        method, mode = self.defuzz_method, self.integration
        n = mu.shape[0]
        if mode == "trapezoid":
            dx = np.diff(y)
            y1, y2 = mu[:, :-1], mu[:, 1:]
            area_seg = dx * (y1 + y2) / 2.0
            total = area_seg.sum(axis=1)
        else:
            total = mu.sum(axis=1)
        empty = ~(total > 0)
        safe = np.where(empty, 1.0, total)
        if method == "centroid":
            if mode == "trapezoid":
                x1, x2 = y[:-1], y[1:]
                moment = (dx / 6.0 * (x1 * (2 * y1 + y2) + x2 * (y1 + 2 * y2))).sum(axis=1)
                res = moment / safe
            else:
                res = (mu @ y) / safe
        elif method == "bisector":
            res = _bisector(mu, y, mode)
        else:
            mx = mu.max(axis=1, keepdims=True)
            mask = mu == mx
            if mode == "discrete":
                if method == "mom":
                    idx = np.arange(y.size, dtype=float)
                    step = (y[-1] - y[0]) / (y.size - 1)
                    res = y[0] + step * (mask @ idx) / mask.sum(axis=1)
                elif method == "som":
                    res = y[np.argmin(np.where(mask, np.abs(y), np.inf), axis=1)]
                else:
                    res = y[np.argmax(np.where(mask, np.abs(y), -np.inf), axis=1)]
            else:
                if method == "mom":
                    res = (mask @ y) / mask.sum(axis=1)
                elif method == "som":
                    res = y[np.argmax(mask, axis=1)]
                else:
                    res = y[y.size - 1 - np.argmax(mask[:, ::-1], axis=1)]
        res = np.asarray(res, dtype=float).reshape(n)
        return np.where(empty, spec["mid"], res)


def _groups(rule_ids, cols):
    """Group rule indices by consequent column: list of (col, int array of rules)."""
    out = []
    for s in np.unique(cols):
        out.append((int(s), np.asarray(rule_ids[cols == s], dtype=int)))
    return out


def _bisector(mu, y, mode):
    n = mu.shape[0]
    if mode == "discrete":
        # fis.c: first sample at which the running sum reaches half the total
        cs = np.cumsum(mu, axis=1)
        k = np.argmax(cs >= cs[:, -1:] / 2.0, axis=1)
        return y[k]
    if mode == "midpoint":
        # fuzzylite 8: mean of the midpoints whose normalised running area is
        # closest to 0.5
        cs = np.cumsum(mu, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            a = np.abs(cs / cs[:, -1:] - 0.5)
        a = np.where(np.isnan(a), np.inf, a)
        best = a == a.min(axis=1, keepdims=True)
        return (best @ y) / np.maximum(best.sum(axis=1), 1)
    # exact bisector of the piecewise-linear interpolant
    dx = np.diff(y)
    y1, y2 = mu[:, :-1], mu[:, 1:]
    seg = dx * (y1 + y2) / 2.0
    cs = np.cumsum(seg, axis=1)
    half = cs[:, -1:] / 2.0
    k = np.argmax(cs >= half, axis=1)
    rows = np.arange(n)
    before = np.where(k > 0, cs[rows, np.maximum(k - 1, 0)], 0.0)
    need = half[:, 0] - before
    a, b, h = y1[rows, k], y2[rows, k], dx[k]
    slope = (b - a) / h
    # solve a t + slope t^2 / 2 = need for t in [0, h]
    with np.errstate(invalid="ignore", divide="ignore"):
        disc = np.sqrt(np.maximum(a * a + 2.0 * slope * need, 0.0))
        t_quad = np.where(np.abs(slope) > 0, (disc - a) / np.where(slope == 0, 1.0, slope), 0.0)
        t_lin = np.where(a > 0, need / np.where(a > 0, a, 1.0), 0.0)
    t = np.where(np.abs(slope) > 1e-300, t_quad, t_lin)
    return y[k] + np.clip(t, 0.0, h)


def _pl_maxmin_centroid(big_w, sets, y, mid):
    """Exact centroid of ``max_s min(W_s, L_s(y))`` for piecewise-linear sets ``L_s``.

    Within each grid segment the breakpoints are the segment ends plus every point
    where a set crosses its clip level ``W_s`` (as scikit-fuzzy's
    ``interp_universe``); the aggregate is integrated as piecewise linear through
    them (crossings of two different sets are not added, as in scikit-fuzzy).
    """
    n, n_sets = big_w.shape
    a, b = sets[:, :-1], sets[:, 1:]                      # (S, K) segment end values
    x0, x1 = y[:-1], y[1:]
    h = x1 - x0
    wv = big_w[:, :, None]                                 # (n, S, 1)
    crosses = (a[None] - wv) * (b[None] - wv) < 0
    with np.errstate(invalid="ignore", divide="ignore"):
        t = x0 + h * (wv - a[None]) / (b - a)[None]
    t = np.where(crosses, t, np.nan)                       # (n, S, K)
    pts = np.concatenate([np.broadcast_to(x0, (n, 1, x0.size)), t], axis=1)
    pts = np.sort(pts, axis=1)                             # NaN last
    pts = np.where(np.isnan(pts), x1, pts)
    pts = np.concatenate([pts, np.broadcast_to(x1, (n, 1, x1.size))], axis=1)  # (n, S+2, K)
    frac = (pts - x0) / h                                  # (n, S+2, K)
    val = np.zeros_like(pts)
    for s in range(n_sets):
        line = a[s] + (b[s] - a[s]) * frac
        np.maximum(val, np.minimum(big_w[:, s, None, None], line), out=val)
    dx = np.diff(pts, axis=1)
    v1, v2 = val[:, :-1], val[:, 1:]
    p1, p2 = pts[:, :-1], pts[:, 1:]
    area = (dx * (v1 + v2) / 2.0).sum(axis=(1, 2))
    moment = (dx / 6.0 * (p1 * (2 * v1 + v2) + p2 * (v1 + 2 * v2))).sum(axis=(1, 2))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(area > 0, moment / np.where(area > 0, area, 1.0), mid)
