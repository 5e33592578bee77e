"""What a study runs: Monte Carlo and sweep plans, run seeds, the study hash.

A *study* is ``N`` runs of one scenario. Run ``i`` draws everything random from the
``i``-th child of one root ``numpy.random.SeedSequence(seed)`` -- built directly as
``SeedSequence(seed, spawn_key=(i,))``, which equals ``SeedSequence(seed).spawn(N)[i]``
-- so a run's result depends only on the scenario, the root seed and ``i``: not on the
batch size, the executor or the number of workers.

* The run's integer **seed** (column ``seed``) is
  ``SeedSequence(seed, spawn_key=(i,)).generate_state(1, numpy.uint64)[0] >> 1`` (63 bits,
  fits a signed int64 column). It is passed to :func:`refloat.simulation.run_batch` for the
  engine's own streams (sensor noise, currents) and seeds the parameter samples, so
  ``run_batch(design, [plant_i], seeds=[seed_i])`` reproduces row ``i`` on its own.
* The controller is designed on the nominal scenario (a sweep point's scenario); each
  run's plant is that scenario with its sampled values.

A *sweep* is the Cartesian product of ``path = [v1, v2, ...]`` values. Each point is a
lift plan of its own, so the controller is designed on the point, and a point's runs
form their own chunks (points never share a batch; this also keeps ``simulation.*`` and
``mode``, which a batch must share, apart). With ``runs_per_point = 0`` every point runs
once, nominally (its uncertainty table ignored); with ``R > 0`` each point is a Monte
Carlo study of ``R`` runs. Rows are numbered globally: point ``p`` holds runs
``p*R ... p*R + R - 1``.
"""

from __future__ import annotations

import difflib
import hashlib
import itertools
import json
import re
from dataclasses import dataclass, field

import numpy as np

from refloat._version import __version__
from refloat.errors import RefloatError
from refloat.models.modes import ignored_reason, used_in
from refloat.scenario import Scenario, leaf_paths, numeric_paths, scenario_hash, with_mode
from refloat.scenario.uncertain_faults import UncertainFault
from refloat.studies.fault_sampling import check_fault_slots, fault_labels
from refloat.studies.sampling import active_table, sweep_design

__all__ = [
    "StudyPlan",
    "montecarlo_plan",
    "sweep_plan",
    "parse_set",
    "run_seeds",
    "STUDY_FORMAT",
]

#: Version of the study layout (chunk files, hash); part of the study hash.
STUDY_FORMAT = 1


def run_seeds(root_seed, start, stop):
    """Integer seeds of runs ``start ... stop-1`` of a study with ``root_seed``.

    Parameters
    ----------
    root_seed : int
        Root seed of the study (>= 0).
    start, stop : int
        Run range.

    Returns
    -------
    list of int
        ``SeedSequence(root_seed, spawn_key=(i,)).generate_state(1, uint64)[0] >> 1``.
    """
    return [int(np.random.SeedSequence(root_seed, spawn_key=(i,)).generate_state(1, np.uint64)[0] >> np.uint64(1))
            for i in range(start, stop)]


def jsonable(obj):
    """A JSON round trip of ``obj`` (numbers and strings as JSON writes them)."""
    return json.loads(json.dumps(obj, default=str))


@dataclass
class StudyPlan:
    """What a study runs (everything that determines its results).

    Attributes
    ----------
    kind : str
        ``"montecarlo"`` or ``"sweep"``.
    scenario : refloat.scenario.schema.Scenario
        Base scenario (mode already applied).
    n_runs : int
        Total number of runs.
    seed : int
        Root seed.
    controller : str or None
        Controller override.
    groups : list of tuple
        ``(start, stop, overrides, sample)``: runs ``start..stop-1`` use the base scenario
        with ``overrides`` (``{path: value}``) as design, sampling the uncertainty table
        when ``sample``.
    swept : list of str
        Swept paths (sweep only).
    force : bool
        Run although the plan check refuses (not in the study hash: the results do not change).
    plan_errors_overridden : list of str
        The plan-check errors ``force`` overrode (recorded in ``study.json``).
    """

    kind: str
    scenario: object
    n_runs: int
    seed: int
    controller: str | None = None
    groups: list = field(default_factory=list)
    swept: list = field(default_factory=list)
    force: bool = False
    plan_errors_overridden: list = field(default_factory=list)

    @property
    def study_hash(self):
        """SHA-256 of everything that determines the results (not the batch size)."""
        doc = {
            "format": STUDY_FORMAT, "refloat": __version__, "kind": self.kind,
            "scenario": scenario_hash(self.scenario), "n_runs": self.n_runs, "seed": self.seed,
            "controller": self.controller, "groups": [[a, b, jsonable(o), s] for a, b, o, s in self.groups],
        }
        return hashlib.sha256(json.dumps(doc, sort_keys=True, separators=(",", ":")).encode()).hexdigest()

    def design(self, group):
        """The scenario of group ``group`` (a sweep point's lift plan; the base scenario otherwise)."""
        overrides = self.groups[group][2]
        return sweep_design(self.scenario, overrides) if overrides else self.scenario

    def describe(self):
        """Small JSON-able description (for ``study.json`` and ``risk.json``)."""
        return {
            "kind": self.kind, "scenario": self.scenario.name, "mode": self.scenario.mode,
            "controller": self.controller or self.scenario.controller.type, "n_runs": self.n_runs,
            "seed": self.seed, "study_hash": self.study_hash, "swept": self.swept,
            "uncertain": sorted(self.active_uncertainty), "ignored_uncertain": self.ignored_uncertainty,
            "uncertain_faults": [{"label": label, "kind": e.kind, "probability": e.probability, "per": e.per}
                                 for label, e in self.uncertain_faults.items()],
            "forced": bool(self.plan_errors_overridden), "plan_errors_overridden": self.plan_errors_overridden,
        }

    @property
    def samples(self):
        """True when some runs sample the uncertainty table (not a nominal sweep)."""
        return any(sample for *_, sample in self.groups)

    @property
    def active_uncertainty(self):
        """The uncertainty entries that act in this study's mode (none in a nominal sweep)."""
        if not self.samples:
            return {}
        return active_table(self.scenario.uncertainty, self.scenario.mode, self.scenario, self.controller)[0]

    @property
    def uncertain_faults(self):
        """``{label: entry}`` of the ``[[uncertainty.faults]]`` this study draws (none in a nominal sweep)."""
        return fault_labels(self.scenario) if self.samples else {}

    @property
    def certain(self):
        """True when runs are to be sampled but nothing they draw acts (no uncertain input, no uncertain fault).

        Such a study runs ``N`` copies of the nominal lift (in physical mode differing only in
        sensor noise and current turbulence): its Wilson intervals shrink with ``N`` without
        anything unknown of the plan having been tried. A nominal sweep (``runs_per_point = 0``)
        samples nothing and is not "certain" in this sense: it asks for nominal runs.
        """
        return self.samples and not self.active_uncertainty and not self.uncertain_faults

    @property
    def ignored_uncertainty(self):
        """Uncertain paths the mode does not read (``physical.*`` in paper mode; :mod:`refloat.models.modes`)."""
        if not self.samples:
            return []
        return active_table(self.scenario.uncertainty, self.scenario.mode, self.scenario, self.controller)[1]


def montecarlo_plan(scenario, n_runs, seed, mode=None, controller=None):
    """Plan of a Monte Carlo study.

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        Nominal scenario with its ``uncertainty`` table.
    n_runs : int
        Number of runs (>= 1).
    seed : int
        Root seed (>= 0).
    mode : str, optional
        ``"paper"`` or ``"physical"``, overriding ``scenario.mode``.
    controller : str, optional
        Controller override.

    Returns
    -------
    StudyPlan
    """
    check_counts(n_runs, seed)
    scenario = with_mode(scenario, mode)
    check_fault_slots(scenario)
    return StudyPlan("montecarlo", scenario, int(n_runs), int(seed), controller, [(0, int(n_runs), {}, True)])


def check_counts(n_runs, seed):
    """Refuse a study of fewer than one run or with a negative root seed (one line naming the option)."""
    if int(n_runs) < 1:
        raise RefloatError(f"--runs: must be at least 1 (got {n_runs})")
    if int(seed) < 0:
        raise RefloatError(f"--seed: must be >= 0 (got {seed})")


def _field_kind(path):
    kinds = numeric_paths(Scenario, include_forbidden=True)
    return kinds[path][0] if path in kinds else None


def parse_set(spec):
    """Parse one ``--set path=v1,v2,...`` into ``(path, [values])``.

    Numbers are converted to the field's type; other values are kept as strings (or
    JSON literals such as ``true``).

    Parameters
    ----------
    spec : str
        ``"path=v1,v2,..."``.

    Returns
    -------
    tuple
        ``(path, values)``.

    Raises
    ------
    RefloatError
        For a malformed spec or an unknown path (naming the closest valid one).
    """
    if "=" not in spec:
        raise RefloatError(f"--set {spec}: expected path=v1,v2,... (e.g. --set bags.count=5,6,7)")
    path, _, text = spec.partition("=")
    path = path.strip()
    valid = sorted(leaf_paths(Scenario) - {"uncertainty", "uncertain_faults"})
    # a field of one [[uncertainty.faults]] entry (a fault's probability, say) can be swept too
    entry = re.fullmatch(r"uncertainty\.faults\.\d+\.(\w+)", path)
    if entry and entry.group(1) not in UncertainFault.model_fields:
        close = difflib.get_close_matches(entry.group(1), list(UncertainFault.model_fields), n=1)
        hint = f"did you mean '{close[0]}'?" if close else f"one of {', '.join(UncertainFault.model_fields)}"
        raise RefloatError(f"--set {path}: unknown field of a [[uncertainty.faults]] entry; {hint}")
    if path not in valid and not entry:
        close = difflib.get_close_matches(path, valid, n=1, cutoff=0.6)
        hint = f"did you mean '{close[0]}'?" if close else "see 'refloat scenarios show' for the field names"
        raise RefloatError(f"--set {path}: unknown path; {hint}")
    tokens = [t.strip() for t in text.split(",") if t.strip()]
    if not tokens:
        raise RefloatError(f"--set {path}: give at least one value after '='")
    kind = _field_kind(path) if not entry else {"bag": "int", "charge": "int"}.get(entry.group(1), "float")
    if entry and entry.group(1) in ("kind", "per", "on"):
        kind = None  # a word
    values = []
    for tok in tokens:
        try:
            val = json.loads(tok)
        except ValueError:
            val = tok
        if kind is not None:
            try:
                val = int(tok) if kind == "int" else float(tok)
            except ValueError:
                raise RefloatError(f"--set {path}: '{tok}' is not a number") from None
        values.append(val)
    return path, values


def _refuse_ignored(paths, designs, mode, controller):
    """A swept field that no point's run reads is an error naming the mode that uses it."""
    for path in paths:
        reasons = [ignored_reason(path, d, mode, controller) for d in designs]
        if all(reasons):
            other = [m for m in used_in(path, designs[0], controller) if m != mode]
            fix = f"add --mode {other[0]}" if other else "sweep a field the run reads"
            raise RefloatError(f"--set {path}: {mode} mode ignores it ({reasons[0]}), so every point would give the "
                               f"same result; {fix}")


def sweep_plan(scenario, sets, runs_per_point=0, seed=0, mode=None, controller=None):
    """Plan of a parameter sweep over the Cartesian product of ``sets``.

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        Base scenario.
    sets : dict, list of str or list of (str, list)
        ``{path: [v1, v2]}``, ``"path=v1,v2"`` specs or parsed pairs.
    runs_per_point : int
        0: one nominal run per point; R > 0: R Monte Carlo runs per point.
    seed : int
        Root seed.
    mode : str, optional
        Mode override.
    controller : str, optional
        Controller override.

    Returns
    -------
    StudyPlan
    """
    scenario = with_mode(scenario, mode)
    if isinstance(sets, dict):
        sets = list(sets.items())
    pairs = [parse_set(s) if isinstance(s, str) else (s[0], list(s[1])) for s in sets]
    if not pairs:
        raise RefloatError("--set: give at least one path=v1,v2,... to sweep")
    paths = [p for p, _ in pairs]
    dup = {p for p in paths if paths.count(p) > 1}
    if dup:
        raise RefloatError(f"--set {sorted(dup)[0]}: given twice; put all its values in one --set")
    both = sorted(set(paths) & set(scenario.uncertainty)) if runs_per_point else []
    if both:
        raise RefloatError(f"--set {both[0]}: also in [uncertainty]; sweep it or sample it, not both")
    per = max(1, int(runs_per_point))
    points = [dict(zip(paths, combo)) for combo in itertools.product(*[v for _, v in pairs])]
    check_counts(len(points) * per, seed)
    designs = [sweep_design(scenario, point) for point in points]  # validate every point before anything runs
    if runs_per_point > 0:
        for point, design in zip(points, designs):
            check_fault_slots(design, "point " + ", ".join(f"{k}={v}" for k, v in point.items()) + ": ")
    _refuse_ignored(paths, designs, scenario.mode, controller)
    groups = [(k * per, (k + 1) * per, point, runs_per_point > 0) for k, point in enumerate(points)]
    return StudyPlan("sweep", scenario, len(points) * per, int(seed), controller, groups, paths)
