"""Tuning a lift plan's controller under uncertainty (``refloat tune``).

The controller's gains and scales (:data:`TUNABLE`) are searched to **minimise the mean
time to target** subject to each of six failure probabilities being at most a target
``p`` (default 1 %) over the scenario's ``[uncertainty]`` table:

``ascent_above_limit``, ``pitch_above_limit``, ``overshoot_over_limit`` (more than 0.5 m
above the target), ``broached`` (reached the surface), ``re_landing`` and
``target_not_held`` (never entered the target band, or left it before the end) -- the
definitions of :func:`refloat.studies.risk.failure_flags`. A fast candidate whose runs hang
short of the band is not feasible, however good its mean time looks.

* **Common random numbers.** The ``N`` plants (and their engine seeds) are sampled once,
  exactly as run ``0 ... N-1`` of ``refloat montecarlo --seed S``, and every candidate is
  simulated on the same plants, so the objective and constraints are deterministic
  functions of the gains and the optimiser compares candidates, not samples.
* **The constraint is judged by count**, with the allowance set by a confidence bound.
  A candidate is feasible when, for each failure, at most ``k`` of the ``N`` runs fail;
  ``k`` (:func:`allowed_failures`) is the largest count whose one-sided Clopper-Pearson
  upper bound at ``confidence`` (default 0.8) is within ``p``: 0 of 200 at 1 %. Minimising
  the time pushes the binding margin (usually the ascent rate) to its limit, and a
  candidate whose ``(k+1)``-th worst run sits at the limit has a true failure
  probability distributed as ``Beta(k+1, N-k)``; the rule makes it meet ``p`` with
  probability ``confidence``, where the plain ``k/N <= p`` would meet it about half the
  time. The optimiser sees the equivalent continuous form: the ``(k+1)``-th largest
  *exceedance* (for instance ``max_ascent_rate / limit - 1``) must be <= 0, which is
  <= 0 exactly when the count is within ``k``, yet tells it how far an infeasible
  candidate is from feasibility. A 95 % bound (Wilson or Clopper-Pearson) would need
  ``N >= 299`` runs per candidate even with no failure, more than the 15-minute budget
  pays for. The Wilson 95 % intervals are reported by the **validation**: the scenario's
  and the tuned controller on a fresh sample (another seed), so the before/after table
  is not judged on the sample the optimiser fitted.
* **Optimiser**: COBYQA (:func:`scipy.optimize.minimize`, Powell's derivative-free
  trust-region method with quadratic models of the objective and of each constraint) on
  the unit cube (each knob mapped log or linearly onto its bounds), started from the
  scenario's own values and restarted from the best point while a pass improves on it.
  CRN make the functions deterministic, which is what a model-based method needs; it
  takes a constraint violation as seriously as the objective and needs few evaluations
  (2n + 1 to start). On the mistuned pontoon it found a feasible controller in ~18
  evaluations where :func:`scipy.optimize.differential_evolution` (``method = "de"``,
  kept as the global alternative) had none after 56 (docs/tuning.md). The best point is
  chosen by the feasibility rules: a feasible candidate beats an infeasible one, feasible
  ones compare by the objective, infeasible ones by their violation.
* The **budget** is a number of evaluations (``max_evals``; ``refloat tune --evaluations``),
  so that the same command finds the same controller on any machine; a wall time
  (``budget_s``) can cap it too (each candidate is checked against it before it is
  simulated). The validation runs after it.
* A search whose best candidate is infeasible, or whose validation fails a target, has
  **not met the targets** (:attr:`TuneResult.meets_targets`): its scenario is the
  least-failing one found, marked NOT SAFE, never a tuned controller.

The tunable set is the one table :data:`TUNABLE` (dotted path -> bounds relative to the
scenario's resolved value); the resolved values are read through
:func:`resolved_controller` alone.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
from pydantic_core import PydanticSerializationError

from refloat.plan.build import Plan, build_plan
from refloat.plan.design import resolve
from refloat.result.metrics import SUMMARY_KEYS
from refloat.models.physical.summary import SURFACE_KEYS
from refloat.errors import RefloatError, lazy_import
from refloat.models.physical.params import controller_scenario
from refloat.scenario import with_mode
from refloat.scenario.uncertain_faults import plan_counts
from refloat.simulation import run_batch
from refloat.studies.fault_sampling import draw_faults
from refloat.studies.plan import run_seeds
from refloat.studies.risk import OVERSHOOT_LIMIT_M, failure_flags, wilson_interval
from refloat.studies.sampling import active_table, run_plant, sample_values

__all__ = [
    "Knob",
    "TUNABLE",
    "CONSTRAINED",
    "resolved_controller",
    "resolved_values",
    "knob_bounds",
    "apply_gains",
    "CrnSample",
    "crn_sample",
    "allowed_failures",
    "runs_needed",
    "evaluate",
    "TuneResult",
    "tune",
    "METHODS",
]

logger = logging.getLogger(__name__)

#: Failures constrained by the search (names of :func:`refloat.studies.risk.failure_flags`).
CONSTRAINED = ("ascent_above_limit", "pitch_above_limit", "overshoot_over_limit", "broached", "re_landing",
               "target_not_held")


#: COBYQA trust-region radius at the start and at convergence, in the unit cube of the
#: knobs: a quarter of each range first (the 2n + 1 starting points span the box), then
#: 0.1 % of a range (0.5 % in a gain over a 100:1 log range: below what the metrics resolve).
COBYQA_RADIUS = (0.25, 1e-3)


@dataclass(frozen=True)
class Knob:
    """Search range of one controller field, relative to the scenario's resolved value.

    Attributes
    ----------
    low, high : float
        Bounds as factors of the resolved value (``scale = "log"``: of its magnitude, the
        sign kept), or, with ``relative_to``, as factors of that field's resolved value
        (for a gain whose own value may be 0).
    scale : str
        ``"log"`` (ratios matter: gains, time scales) or ``"linear"``.
    relative_to : str or None
        Dotted path whose resolved value sets the bounds (None: this field's own).
    why : str
        Why these bounds.
    """

    low: float
    high: float
    scale: str = "log"
    relative_to: str | None = None
    why: str = ""


#: The tunable set: dotted path of the ``[controller]`` field -> search range.
#: Change this table to change what is tuned; everything else follows from it.
TUNABLE = {
    "controller.smc.heave_pole": Knob(0.25, 4.0, why="closed-loop heave pole: 4x slower to 4x faster"),
    "controller.smc.eta_m_s": Knob(0.25, 4.0, why="reaching rate: the cruise speed far from the target"),
    "controller.smc.boundary_layer_m": Knob(0.05, 10.0, why="phi: with eta it sets the approach time constant phi/eta"),
    "controller.pid.kp_1_m3": Knob(0.1, 10.0, why="purge gain: a decade either way"),
    "controller.pid.ki_1_m3_s": Knob(0.0, 1.0, scale="linear", relative_to="controller.pid.kp_1_m3",
                                     why="integral gain as kp / T_i with T_i >= 1 s; may be 0, so bounded by kp"),
    "controller.supervisor.depth_error_scale_m": Knob(0.02, 2.0, why="depth error at the edge of the universe: down to a short trip"),
    "controller.supervisor.rate_scale_m_s": Knob(0.25, 4.0, why="depth-error rate at the edge of the universe"),
}

#: ``[physical.controller]`` override of each ``[controller]`` field (applied in physical mode).
_PHYSICAL_OVERRIDE = {
    "controller.smc.heave_pole": "physical.controller.smc_heave_pole",
    "controller.smc.eta_m_s": "physical.controller.smc_eta_m_s",
    "controller.smc.boundary_layer_m": "physical.controller.smc_boundary_layer_m",
    "controller.pid.kp_1_m3": "physical.controller.pid_kp_1_m3",
    "controller.pid.ki_1_m3_s": "physical.controller.pid_ki_1_m3_s",
    "controller.supervisor.depth_error_scale_m": "physical.controller.supervisor_depth_error_scale_m",
    "controller.supervisor.rate_scale_m_s": "physical.controller.supervisor_rate_scale_m_s",
}


def resolved_controller(scenario):
    """The ``[controller]`` settings the scenario's controller is built from.

    The one place that knows how a mode resolves its controller settings: fields left out
    take their design rule (:func:`refloat.plan.design.resolve`), and in physical mode the
    ``[physical.controller]`` overrides apply (:func:`refloat.models.physical.params.controller_scenario`).

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario or refloat.plan.build.Plan
        The scenario, or its plan already built (its controller scenario is the answer).

    Returns
    -------
    refloat.scenario.schema.Controller
    """
    if isinstance(scenario, Plan):
        return scenario.controller_scenario.controller
    scenario = resolve(scenario)  # derived (None) gains take their design-rule values
    if scenario.mode == "physical":
        return controller_scenario(scenario).controller
    return scenario.controller


def _get(obj, dotted):
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj


def resolved_values(scenario, paths=None):
    """Resolved value of each tunable field.

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario or refloat.plan.build.Plan
    paths : iterable of str, optional
        Dotted ``controller.*`` paths (default: :data:`TUNABLE`).

    Returns
    -------
    dict
        ``{path: float}``.
    """
    ctrl = resolved_controller(scenario)
    out = {}
    for path in paths or TUNABLE:
        value = _get(ctrl, path.removeprefix("controller."))
        if value is None:
            raise RefloatError(f"{path}: has no resolved value to tune around; give it a value in the scenario")
        out[path] = float(value)
    return out


def knob_bounds(scenario, table=None):
    """Absolute search bounds of each knob.

    Returns
    -------
    dict
        ``{path: (low, high)}`` with ``low <= high`` in the field's own units (for a
        negative field such as the heave pole, both negative).
    """
    table = TUNABLE if table is None else table
    values = resolved_values(scenario, set(table) | {k.relative_to for k in table.values() if k.relative_to})
    out = {}
    for path, knob in table.items():
        ref = values[knob.relative_to or path]
        if knob.scale == "log" and ref == 0.0:
            raise RefloatError(f"{path}: resolved value is 0, so a log range relative to it is empty; "
                               f"give it a non-zero value or bound it relative to another field")
        a, b = sorted((knob.low * ref, knob.high * ref))
        own = values[path]  # the scenario's own value is always inside its range
        out[path] = (min(a, own), max(b, own))
    return out


def _interrupted(exc):
    """Whether ``exc`` is a Ctrl-C that landed inside pydantic's serializer.

    pydantic-core calls the scenario's wrap serializer from compiled code and reports whatever it
    raised, a KeyboardInterrupt included, as a PydanticSerializationError: a Ctrl-C at that moment of
    an evaluation gave a traceback instead of the best found so far.
    """
    return isinstance(exc, PydanticSerializationError) and "KeyboardInterrupt" in str(exc)


def _from_unit(u, bounds, table):
    """Unit-cube point -> ``{path: value}``."""
    out = {}
    for ui, (path, knob) in zip(u, table.items()):
        a, b = bounds[path]
        ui = min(1.0, max(0.0, float(ui)))
        if knob.scale == "log":
            sign = -1.0 if a < 0 else 1.0
            la, lb = math.log(abs(a)), math.log(abs(b))
            if sign < 0:
                la, lb = lb, la  # a < b < 0: |a| > |b|
            out[path] = sign * math.exp(la + ui * (lb - la))
        else:
            out[path] = a + ui * (b - a)
    return out


def _to_unit(values, bounds, table):
    """``{path: value}`` -> unit-cube point (inverse of :func:`_from_unit`)."""
    u = []
    for path, knob in table.items():
        a, b = bounds[path]
        v = values[path]
        if knob.scale == "log":
            la, lb = math.log(abs(a)), math.log(abs(b))
            if a < 0:
                la, lb = lb, la
            u.append((math.log(abs(v)) - la) / (lb - la) if lb != la else 0.5)
        else:
            u.append((v - a) / (b - a) if b != a else 0.5)
    return np.clip(np.array(u, dtype=float), 0.0, 1.0)


def apply_gains(scenario, values):
    """A copy of ``scenario`` whose controller uses ``values`` (explicitly written).

    In physical mode each value goes to its ``[physical.controller]`` override (which wins
    over ``[controller]`` there); in paper mode to ``[controller]``.

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
    values : dict
        ``{dotted controller path: number}``.

    Returns
    -------
    refloat.scenario.schema.Scenario
        Re-validated.
    """
    physical = scenario.mode == "physical"
    return scenario.with_values({_PHYSICAL_OVERRIDE[p] if physical else p: float(v) for p, v in values.items()})


# --- common random numbers and one evaluation -----------------------------------------------------


@dataclass
class CrnSample:
    """Plants and engine seeds shared by every candidate (common random numbers).

    Run ``j`` is run ``j`` of ``refloat montecarlo --seed seed`` on the same scenario.
    """

    seed: int
    seeds: list
    plants: list
    sampled: dict = field(default_factory=dict)

    @property
    def n_runs(self):
        return len(self.seeds)


def crn_sample(scenario, n_runs, seed):
    """Sample ``n_runs`` plants of ``scenario`` over its ``[uncertainty]`` table.

    The same seeds and samples as runs ``0 ... n_runs-1`` of a Monte Carlo study with root
    ``seed`` (:func:`refloat.studies.plan.run_seeds`, :func:`refloat.studies.sampling.sample_values`).
    """
    seeds = run_seeds(seed, 0, n_runs)
    table = active_table(scenario.uncertainty, scenario.mode)[0]
    sampled = sample_values(table, seeds) if table else {}
    # the faults the study's runs draw ([[uncertainty.faults]]), so the tuned plan meets them too
    faults = (draw_faults(scenario.uncertain_faults, seeds, *plan_counts(scenario))[0] if scenario.uncertain_faults
              else [()] * n_runs)
    plants = [run_plant(scenario, {p: v[j] for p, v in sampled.items()}, run=j, faults=faults[j])
              for j in range(n_runs)]
    return CrnSample(int(seed), seeds, plants, sampled)


def _exceedances(frame, flags, scenario):
    """Continuous exceedance per constrained failure: > 0 exactly where the run fails [-]."""
    sim = scenario.simulation
    raw = {
        "ascent_above_limit": frame["max_ascent_rate_m_s"].to_numpy(dtype=float) / sim.ascent_rate_limit_m_s - 1.0,
        "pitch_above_limit": frame["max_abs_pitch_deg"].to_numpy(dtype=float) / sim.pitch_limit_deg - 1.0,
        "overshoot_over_limit": frame["overshoot_m"].to_numpy(dtype=float) / OVERSHOOT_LIMIT_M - 1.0,
    }
    out = {}
    for name in raw:
        r = np.nan_to_num(raw[name], nan=0.0)
        fail = flags[name]
        # the same runs fail as failure_flags says (a surfaced run, a NaN metric): the
        # count-equivalence of the order statistic rests on it
        out[name] = np.where(fail, np.maximum(r, 1e-6), np.minimum(r, 0.0))
    return out


def allowed_failures(n_runs, target, confidence=0.8):
    """Failures allowed in ``n_runs`` runs for a failure probability of at most ``target``.

    The largest count ``k`` whose one-sided Clopper-Pearson upper bound at ``confidence``,
    ``Beta(k + 1, n - k)`` quantile, is within ``target``. The same number reads the other
    way round for the optimiser's boundary: a candidate whose ``(k + 1)``-th worst run
    sits exactly at a limit fails with a probability distributed as ``Beta(k + 1, n - k)``
    over samples (order statistics, whatever the distribution of the metric), so it
    meets ``target`` with probability ``confidence``.

    Parameters
    ----------
    n_runs : int
        Runs per evaluation [-].
    target : float
        Largest allowed failure probability [-].
    confidence : float
        One-sided confidence [-] (0 < confidence < 1).

    Returns
    -------
    tuple
        ``(k, shown)``: ``shown`` is False when even 0 failures cannot show ``target`` at
        this confidence (too few runs: ``k`` is then 0, the strictest count).
    """
    beta = lazy_import("scipy.stats").beta

    k = -1
    while k + 1 < n_runs and beta.ppf(confidence, k + 2, n_runs - k - 1) <= target:
        k += 1
    return (max(k, 0), k >= 0)


def runs_needed(target, confidence=0.8):
    """Fewest runs for which 0 failures show ``target`` at ``confidence`` [-]."""
    return math.ceil(math.log(1.0 - confidence) / math.log(1.0 - target))


def _time_to_target(frame, scenario):
    """Time to target of each run [s]; a run that never settles is charged more than any that does.

    A run that does not settle within ``simulation.target_band_m`` counts as the
    duration plus the time its final distance from the target would take at the ascent
    limit: it ranks after every settling run, and nearer is better, so the optimiser is
    led towards the target even while no run reaches it.
    """
    sim = scenario.simulation
    ttt = frame["time_to_target_s"].to_numpy(dtype=float)
    final = frame["final_depth_m"].to_numpy(dtype=float)
    left = np.abs(np.nan_to_num(final, nan=scenario.site.water_depth_m) - scenario.site.target_depth_m)
    return np.where(np.isfinite(ttt), ttt, sim.duration_s + left / sim.ascent_rate_limit_m_s)


def evaluate(design, crn, values=None, controller=None, allowed=0):
    """Simulate the CRN sample under the controller of ``design`` with ``values`` applied.

    Parameters
    ----------
    design : refloat.scenario.schema.Scenario
        Nominal scenario (its plant settings are not changed by ``values``).
    crn : CrnSample
        Plants and seeds.
    values : dict, optional
        Controller values (:func:`apply_gains`); None: the scenario's own.
    controller : str, optional
        Controller kind override.
    allowed : int
        Failures allowed per constrained failure (:func:`allowed_failures`) [-].

    Returns
    -------
    dict
        ``objective_s`` (mean time to target, a run that never settles counted as the
        duration plus its final distance at the ascent limit) [s], ``constraints`` (``{failure: g}``, feasible when every g <= 0),
        ``violation`` (sum of the positive g), ``feasible``, ``counts``
        (``{failure: runs}`` for every failure of ``failure_flags``), ``frame``
        (run table).
    """
    pd = lazy_import("pandas")  # an optional dependency (refloat[mc])

    tuned = apply_gains(design, values) if values else design
    result = run_batch(tuned, crn.plants, controller, seeds=crn.seeds)
    # the surface phase's keys too (physical mode): a broach no longer ends a run "surfaced"
    keys = SUMMARY_KEYS + tuple(k for k in SURFACE_KEYS if result.summaries and k in result.summaries[0])
    frame = pd.DataFrame([{k: s.get(k) for k in keys} for s in result.summaries])
    frame.insert(0, "seed", crn.seeds)
    frame.insert(0, "run", np.arange(crn.n_runs))
    for path, vals in crn.sampled.items():
        frame[path] = vals
    for col in frame.columns:
        if col != "termination_reason" and frame[col].dtype == object:
            frame[col] = pd.to_numeric(frame[col], errors="coerce")
    flags = failure_flags(frame, design)
    exceed = _exceedances(frame, flags, design)
    constraints = {name: float(np.sort(e)[-(allowed + 1)]) if allowed < len(e) else -1.0 for name, e in exceed.items()}
    # reaching the surface, re-landing and not holding the target are binary (no margin to measure):
    # the excess count, <= 0 exactly when the count is within the allowance, and growing with every further run
    for name in ("broached", "re_landing", "target_not_held"):
        constraints[name] = float((np.count_nonzero(flags[name]) - allowed - 0.5) / crn.n_runs)
    objective = float(np.mean(_time_to_target(frame, design)))
    counts = {name: int(np.count_nonzero(flag)) for name, flag in flags.items()}
    violation = float(sum(max(0.0, g) for g in constraints.values()))
    return {"objective_s": objective, "constraints": constraints, "violation": violation,
            "feasible": violation == 0.0, "counts": counts, "frame": frame}


# --- the search -------------------------------------------------------------------------------------


class _Stop(Exception):
    """Raised inside the objective to end the search (budget, evaluation cap, Ctrl-C)."""


@dataclass
class TuneResult:
    """What :func:`tune` found.

    Attributes
    ----------
    scenario : refloat.scenario.schema.Scenario
        Input scenario (mode applied).
    tuned : refloat.scenario.schema.Scenario
        Scenario with the best values explicitly written.
    initial, best : dict
        Controller values before and after.
    bounds : dict
        ``{path: (low, high)}`` searched.
    history : list of dict
        One row per evaluation.
    stop_reason : str
        ``"budget"``, ``"max_evals"``, ``"converged"`` or ``"interrupted"``.
    search, validation : dict
        Settings and results of the search and of the fresh-sample validation.
    """

    scenario: object
    tuned: object
    initial: dict
    best: dict
    bounds: dict
    history: list
    stop_reason: str
    search: dict
    validation: dict
    elapsed_s: float = 0.0
    table: dict = field(default_factory=lambda: dict(TUNABLE))

    @property
    def meets_targets(self):
        """Whether the best candidate is feasible on the search sample and, when validated, within the target on the fresh one."""
        return bool(self.search["best"]["feasible"]) and self.validation.get("meets_target", True) is not False

    def shortfall(self):
        """Why the targets were not met, in words (empty when they were).

        Returns
        -------
        str
            E.g. ``"the best of 3 evaluations fails ascent_above_limit (5 of 5 runs, 0 allowed)"``.
        """
        if self.meets_targets:
            return ""
        best, allowed = self.search["best"], self.search["allowed_failures"]
        if not best["feasible"]:
            broken = [f"{n} ({best['counts'][n]} of {self.search['n_runs']} runs, {allowed} allowed)"
                      for n in CONSTRAINED if best["constraints"][n] > 0]
            return f"the best of {self.search['evaluations']} evaluations fails {', '.join(broken)}"
        target = self.validation["target"]
        after = self.validation["after"]["failures"]
        broken = [f"{n} ({100 * after[n]['probability']:.2f} % > {100 * target:g} %)" for n in CONSTRAINED
                  if after[n]["probability"] > target]
        return f"on the fresh validation sample the best controller fails {', '.join(broken)}"


def _risk_rows(counts, n):
    rows = {}
    for name, k in counts.items():
        lo, hi = wilson_interval(k, n)
        rows[name] = {"count": int(k), "probability": k / n, "wilson95": [lo, hi]}
    return rows


def tune(scenario, n_runs=200, budget_s=600.0, target=0.01, seed=0, validation_runs=400, validation_seed=None, confidence=0.8,
         mode=None, controller=None, max_evals=None, table=None, popsize=None, progress=None, method="cobyqa"):
    """Tune the controller of ``scenario`` under its ``[uncertainty]`` table.

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        Nominal scenario with an ``[uncertainty]`` table.
    n_runs : int
        Runs per evaluation (the CRN sample).
    budget_s : float or None
        Wall time of the search [s] (> 0); None: no wall-time limit (``max_evals`` alone
        ends the search, reproducibly).
    target : float
        Largest allowed probability of each constrained failure (0 < target < 1).
    seed : int
        Root seed of the search sample (and of the optimiser).
    validation_runs : int
        Runs of the fresh-sample validation (0: none).
    validation_seed : int, optional
        Root seed of the validation sample (default ``seed + 1``: independent streams).
    confidence : float
        Confidence of the search's count rule (:func:`allowed_failures`).
    mode, controller : str, optional
        Overrides of the scenario's mode and controller kind.
    max_evals : int, optional
        Stop after this many evaluations (besides the budget).
    table : dict, optional
        Tunable set (default :data:`TUNABLE`).
    popsize : int, optional
        Population of differential evolution (``method = "de"``; default ``max(8, 2 * dims)``).
    progress : callable, optional
        ``progress(event)`` with a dict per evaluation (``phase``, ``evals``, ``best``,
        ``left_s``, ...).
    method : str
        ``"cobyqa"`` (default: :func:`scipy.optimize.minimize` with COBYQA from the
        scenario's values, restarted from the best point while a pass improves) or
        ``"de"`` (:func:`scipy.optimize.differential_evolution`).

    Raises
    ------
    KeyboardInterrupt
        When interrupted before the first evaluation finished (nothing to keep); a later
        interrupt ends the search with ``stop_reason = "interrupted"`` instead.

    Returns
    -------
    TuneResult
    """
    optimize = lazy_import("scipy.optimize")
    NonlinearConstraint, differential_evolution = optimize.NonlinearConstraint, optimize.differential_evolution

    table = TUNABLE if table is None else table
    if budget_s is not None and not (budget_s > 0 and math.isfinite(budget_s)):
        raise RefloatError(f"--budget-s: must be a positive number of seconds (got {budget_s})")
    if not 0 < target < 1:
        raise RefloatError(f"--target: must lie between 0 and 1 (got {target}); e.g. 0.01 for 1 %")
    if int(n_runs) < 1:
        raise RefloatError(f"--runs: must be at least 1 (got {n_runs})")
    if int(seed) < 0:
        raise RefloatError(f"--seed: must be >= 0 (got {seed})")
    if not 0 < confidence < 1:
        raise RefloatError(f"--confidence: must lie between 0 and 1 (got {confidence}); e.g. 0.8")
    if method not in ("cobyqa", "de"):
        raise RefloatError(f"--method: unknown method '{method}'; use 'cobyqa' or 'de'")
    if max_evals is not None and int(max_evals) < 1:
        raise RefloatError(f"--max-evals: must be at least 1 (got {max_evals})")
    scenario = with_mode(scenario, mode)
    if not scenario.uncertainty and not scenario.uncertain_faults:
        raise RefloatError(f"{scenario.name}: has no [uncertainty] table to tune over; add one (docs/montecarlo.md)")
    if not active_table(scenario.uncertainty, scenario.mode)[0] and not scenario.uncertain_faults:
        raise RefloatError(f"{scenario.name}: no [uncertainty] entry acts in {scenario.mode} mode; add a plant field to [uncertainty]")
    vseed = int(seed) + 1 if validation_seed is None else int(validation_seed)
    if vseed == int(seed) and validation_runs:
        raise RefloatError(f"--validation-seed: must differ from --seed ({seed}); the validation needs a fresh sample")

    allowed, shown = allowed_failures(int(n_runs), target, confidence)
    if not shown:
        logger.warning("%d runs cannot show a failure probability <= %g at %g confidence (needs %d); "
                       "the search allows no failure at all", n_runs, target, confidence, runs_needed(target, confidence))
    t0 = time.perf_counter()
    built = build_plan(scenario)  # the plan's controller settings, resolved once for the bounds and the start
    bounds = knob_bounds(built, table)
    initial = resolved_values(built, table)
    crn = crn_sample(scenario, int(n_runs), int(seed))
    history = []
    memo = {}
    state = {"best": None, "stop": None}
    deadline = math.inf if budget_s is None else t0 + float(budget_s)
    notify = progress or (lambda event: None)

    def run(u):
        key = tuple(np.round(np.asarray(u, dtype=float), 12))
        if key in memo:
            return memo[key]
        if state["stop"] is not None:
            raise _Stop()
        if max_evals is not None and len(history) >= int(max_evals):
            state["stop"] = "max_evals"
            raise _Stop()
        if time.perf_counter() >= deadline and history:
            state["stop"] = "budget"
            raise _Stop()
        values = initial if not history else _from_unit(u, bounds, table)
        try:
            ev = evaluate(scenario, crn, values, controller, allowed)
        except KeyboardInterrupt:
            state["stop"] = "interrupted"
            raise _Stop() from None
        except Exception as exc:
            if not _interrupted(exc):
                raise
            state["stop"] = "interrupted"
            raise _Stop() from None
        ev.pop("frame")
        row = {"eval": len(history) + 1, "elapsed_s": time.perf_counter() - t0, "values": values, **ev}
        best = state["best"]
        if best is None or _better(row, best):
            state["best"] = row
        row["best_objective_s"] = state["best"]["objective_s"] if state["best"]["feasible"] else None
        row["best_violation"] = state["best"]["violation"]
        history.append(row)
        memo[key] = ev
        notify({"phase": "search", "evals": len(history), "row": row, "best": state["best"],
                "left_s": max(0.0, deadline - time.perf_counter()), "budget_s": budget_s,
                "max_evals": max_evals})
        return ev

    # the scenario's own controller first: the reference, and the optimiser's start
    x0 = _to_unit(initial, bounds, table)
    try:
        run(x0)
    except _Stop:
        raise KeyboardInterrupt from None  # interrupted before anything was found
    dims = len(table)
    pop = int(popsize) if popsize else max(8, 2 * dims)
    constraint = NonlinearConstraint(lambda u: np.array([run(u)["constraints"][n] for n in CONSTRAINED]), -np.inf, 0.0)
    try:
        if method == "cobyqa":
            _cobyqa(run, x0, constraint, state, bounds, table)
        else:
            res = differential_evolution(
                lambda u: run(u)["objective_s"], [(0.0, 1.0)] * dims, constraints=(constraint,),
                popsize=max(1, math.ceil(pop / dims)), init="latinhypercube", x0=x0, seed=int(seed), polish=False,
                maxiter=100_000, tol=1e-6, atol=0.0, mutation=(0.5, 1.0), recombination=0.7, updating="immediate")
            state["stop"] = state["stop"] or ("converged" if res.success else "max_iterations")
    except _Stop:
        pass
    except KeyboardInterrupt:  # between two evaluations, inside the optimiser
        state["stop"] = "interrupted"
    stop_reason = state["stop"] or "converged"
    best = state["best"]
    best_values = best["values"]
    search = {"n_runs": int(n_runs), "seed": int(seed), "target": float(target),
              "budget_s": None if budget_s is None else float(budget_s),
              "max_evals": max_evals, "evaluations": len(history), "method": method, "stop_reason": stop_reason,
              **({"popsize": pop} if method == "de" else {"trust_radius": list(COBYQA_RADIUS)}),
              "confidence": float(confidence), "allowed_failures": allowed, "target_shown": shown,
              "runs_needed": runs_needed(target, confidence), "elapsed_s": time.perf_counter() - t0,
              "initial": {k: history[0][k] for k in ("objective_s", "counts", "constraints", "violation", "feasible")},
              "best": {k: best[k] for k in ("eval", "objective_s", "counts", "constraints", "violation", "feasible")}}
    validation = {}
    if validation_runs:
        notify({"phase": "validation", "n_runs": int(validation_runs), "seed": vseed})
        vcrn = crn_sample(scenario, int(validation_runs), vseed)
        before = evaluate(scenario, vcrn, None, controller)
        after = evaluate(scenario, vcrn, best_values, controller)
        validation = {"n_runs": int(validation_runs), "seed": vseed, "target": float(target),
                      "before": {"objective_s": before["objective_s"], "failures": _risk_rows(before["counts"], vcrn.n_runs)},
                      "after": {"objective_s": after["objective_s"], "failures": _risk_rows(after["counts"], vcrn.n_runs)}}
        validation["meets_target"] = all(validation["after"]["failures"][n]["probability"] <= target for n in CONSTRAINED)
    result = TuneResult(scenario, None, initial, best_values, bounds, history, stop_reason, search, validation,
                        time.perf_counter() - t0, dict(table))
    # a search that met no target gives the least-failing gains it saw, never a "tuned" controller
    what = (f"controller tuned by refloat tune (seed {seed}, {len(history)} evaluations)" if result.meets_targets else
            f"NOT SAFE: refloat tune met no controller within the targets (seed {seed}, {len(history)} evaluations; "
            f"{result.shortfall()}); these are the least-failing gains it found")
    result.tuned = apply_gains(scenario, best_values).model_copy(update={
        "name": f"{scenario.name}-tuned" if result.meets_targets else f"{scenario.name}-not-safe",
        "description": (scenario.description + " -- " if scenario.description else "") + what})
    result.elapsed_s = time.perf_counter() - t0
    return result


def _cobyqa(run, x0, constraint, state, bounds, table):
    """COBYQA from ``x0``, restarted from the best point while a pass improves on it."""
    optimize = lazy_import("scipy.optimize")
    Bounds, minimize = optimize.Bounds, optimize.minimize

    start = x0
    while True:
        before = state["best"]
        minimize(lambda u: run(u)["objective_s"], start, method="COBYQA", bounds=Bounds(0.0, 1.0),
                 constraints=(constraint,), options={"initial_tr_radius": COBYQA_RADIUS[0],
                                                     "final_tr_radius": COBYQA_RADIUS[1], "maxfev": 1_000_000, "scale": False})
        if state["best"] is before:  # a whole pass found nothing better: a local optimum
            state["stop"] = "converged"
            return
        start = _to_unit(state["best"]["values"], bounds, table)


def _better(a, b):
    """Feasibility rules: feasible beats infeasible; then lower objective, or lower violation."""
    if a["feasible"] != b["feasible"]:
        return a["feasible"]
    if a["feasible"]:
        return a["objective_s"] < b["objective_s"]
    return (a["violation"], a["objective_s"]) < (b["violation"], b["objective_s"])


#: The optimisers of :func:`tune`, as the manifest names them.
METHODS = {"cobyqa": "scipy.optimize.minimize(method='COBYQA'), restarted from the best point while a pass improves",
           "de": "scipy.optimize.differential_evolution"}
