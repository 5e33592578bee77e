"""Runs: wire a scenario's model, parameters, controller and solver together.

``run_scenario`` is the library entry point that the CLI, the reproduction and the
benchmarks call; it returns a :class:`RunResult` holding the solver output and the
summary metrics of every run in the batch.
"""

from __future__ import annotations

import difflib
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from refloat.control.kinds import CONTROLLER_TYPES, build_controller
from refloat.result.metrics import summarize
from refloat.control.supervisor import SIGNAL_NAMES as CONTROLLER_SIGNALS
from refloat.errors import RefloatError, ScenarioError
from refloat.models import paper, physical
from refloat.models.modes import ignored_reason
from refloat.models.paper import paper_batch
from refloat.plan.build import Plan, as_plan, build_plan
from refloat.scenario.io import load_scenario, with_mode
from refloat.scenario.schema import Scenario
from refloat.solvers.closed_loop import make_closed_loop
from refloat.solvers.trajectory import SimulationResult

__all__ = ["RunResult", "run_scenario", "run_batch", "paper_batch", "SIGNALS", "actual_plant", "NOT_ACTUAL"]

logger = logging.getLogger(__name__)

#: Signals logged from the controller at each output time.
SIGNALS = paper.SIGNAL_NAMES + CONTROLLER_SIGNALS

#: Each mode's model: its compiled plant, its batch builder and what it adds to the summaries.
MODELS = {"paper": paper, "physical": physical}


@dataclass
class RunResult:
    """A finished run (or batch of runs).

    Attributes
    ----------
    scenario : refloat.scenario.schema.Scenario
        The scenario that was run.
    controller : str
        Controller kind (a controller object: its class name).
    simulation : refloat.solvers.trajectory.SimulationResult
        Time series and events.
    summaries : list of dict
        One summary per run (see :func:`refloat.result.metrics.summarize`).
    params : object
        The plant parameters used.
    plan : refloat.plan.check.PlanReport or None
        The plan check of the design scenario; errors in it were overridden with ``force=True``.
    actual : dict
        ``{dotted path: value}`` where the plant differed from the plan (:func:`actual_plant`);
        empty when the plant is the plan.
    """

    scenario: object
    controller: str
    simulation: SimulationResult
    summaries: list
    params: object
    plan: object = None
    actual: dict = field(default_factory=dict)

    @property
    def summary(self):
        """Summary of the first (or only) run."""
        return self.summaries[0]


def run_scenario(scenario, controller=None, n_runs=1, progress=None, force=False):
    """Simulate a scenario.

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario or refloat.plan.build.Plan
        Validated scenario, or its plan already built.
    controller : str, optional
        Controller kind overriding ``scenario.controller.type``
        (``supervisor``, ``smc``, ``pid``, ``uncontrolled``, ``fault_aware``).
    n_runs : int
        Number of identical runs in the batch (for timing; Monte Carlo varies them).
    progress : callable, optional
        ``progress(fraction)``.
    force : bool
        Run even when the plan check (:func:`refloat.plan.check.check_plan`) finds errors.

    Returns
    -------
    RunResult
        Results with one summary per run.

    Raises
    ------
    refloat.plan.check.PlanError
        When the plan check refuses the scenario and ``force`` is False.
    """
    plan = as_plan(scenario)
    return run_batch(plan, [plan.resolved] * n_runs, controller, progress=progress, force=force)


def run_batch(design, plants, controller=None, seeds=None, progress=None, force=False):
    """Simulate a batch of plants, all under a controller designed for ``design``.

    The controller (gains, feedforward, limits it assumes) comes from the nominal
    ``design`` scenario, as it would in a real lift plan; each run's plant comes from its
    own scenario, so uncertain parameters act on the plant only. All plants must share
    the mode and the simulation settings.

    Parameters
    ----------
    design : refloat.scenario.schema.Scenario or refloat.plan.build.Plan
        Nominal scenario the controller is designed on, or its plan already built
        (:meth:`Simulation.build`, :func:`refloat.plan.build.build_plan`).
    plants : sequence of refloat.scenario.schema.Scenario
        One scenario per run.
    controller : str or object, optional
        Controller kind overriding ``design.controller.type``, or a controller object written
        in Python (``sample_time``, ``reset(n_runs)``, ``step(t, measurement) -> command``;
        :mod:`refloat.control.protocol`), run through the slower Python-controller loop.
    seeds : sequence of int, optional
        One seed per run for the random streams (sensor noise, currents); default
        ``design.simulation.seed`` for all.
    progress : callable, optional
        ``progress(fraction)``.
    force : bool
        Run even when the plan check of ``design`` finds errors (they are logged and kept in
        ``RunResult.plan``).

    Returns
    -------
    RunResult
        One summary per run, in the order of ``plants``.

    Raises
    ------
    refloat.plan.check.PlanError
        When the plan check refuses ``design`` and ``force`` is False.
    """
    plan = as_plan(design)
    design = plan.resolved
    plants = [plan.plant(plant) for plant in plants]
    _check_batch(design, plants)
    report = plan.enforce(force)  # before anything is simulated, in either mode
    model = MODELS[design.mode]
    batch, params, time_step = model.build_batch(design, plants, plan.nominal, seeds)
    sim = design.simulation
    args = (sim.duration_s, time_step, sim.output_interval_s, progress)
    result, kind = _close_loop(model.PLANT, batch, plan, controller, args)
    summaries = model.add_metrics(summarize(result, design, params, plants), result, params, design)
    return RunResult(design, kind, result, summaries, params, report)


#: Fields an actual plant may not differ in from the plan, and why: what the controller and the run
#: are (``--set`` changes them, in the plan), not what the wreck is.
NOT_ACTUAL = {
    "controller.": "the controller is designed on the plan",
    "physical.controller.": "the controller is designed on the plan",
    "simulation.": "the run's settings are the plan's",
    "mode": "the mode is the plan's (use --mode)",
    "name": "it names the plan", "description": "it describes the plan",
    "uncertainty.": "a single plant has no uncertainty table (a study samples it: refloat montecarlo)",
    "uncertain_faults": "a single plant has no uncertainty table (a study samples it: refloat montecarlo)",
    "site.water_depth_m": "the controller's target is set from it",
    "site.target_depth_m": "the controller's target is set from it",
}


def actual_plant(scenario, actual, controller=None, option="actual"):
    """The plant a run meets when the wreck is not the plan: ``scenario`` with the ``actual`` values.

    The controller and the equipment stay designed on ``scenario`` (the plan); the plant is the
    plan with these fields changed, its derived equipment taken from the plan
    (:func:`refloat.plan.design.resolve_plant`). Run it with ``run_batch(scenario, [plant])``.

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        The plan (its mode applied).
    actual : dict
        ``{dotted path: value}``, e.g. ``{"vessel.mass_kg": 10500}``: the fields of the plan's
        scenario file that the actual wreck, seabed or site has otherwise.
    controller : str, optional
        Controller kind overriding ``scenario.controller.type`` (it decides which fields are read).
    option : str
        Name put before each field in the messages (``--actual`` on the command line).

    Returns
    -------
    refloat.scenario.schema.Scenario
        The plant (``scenario`` itself when ``actual`` is empty).

    Raises
    ------
    refloat.errors.RefloatError
        In one line naming the field and the fix: an unknown field or a bad value (as the
        scenario file would be refused), a field the run does not read in this mode
        (:func:`refloat.models.modes.ignored_reason`), a NaN or infinite number, or a field that
        is the controller's or the run's (:data:`NOT_ACTUAL`), not the plant's.
    """
    if not isinstance(actual, dict):
        raise TypeError(f"{option}: expected a dict of {{dotted field: value}}, got {type(actual).__name__}; "
                        "e.g. {'vessel.mass_kg': 10500}")
    if not actual:
        return scenario
    for path, value in actual.items():
        if not isinstance(path, str) or not path.strip():
            raise RefloatError(f"{option}: {path!r} is not a dotted field name; give e.g. vessel.mass_kg")
        for entry, why in NOT_ACTUAL.items():
            if path == entry or (entry.endswith(".") and path.startswith(entry)) or path == entry.rstrip("."):
                raise RefloatError(f"{option} {path}: not a property of the plant ({why}); set it in the plan "
                                   f"with --set {path}=... (Simulation: change the scenario)")
        if isinstance(value, float) and not math.isfinite(value):
            raise RefloatError(f"{option} {path}: must be a finite number (got {value}); give the actual value, "
                               "e.g. vessel.mass_kg=10500")
    try:
        plant = scenario.with_values(dict(actual), keep_uncertainty=False)
    except ScenarioError as exc:
        raise RefloatError(f"{option} {exc.problems[0]}" + (f" (and {len(exc.problems) - 1} more)"
                                                            if len(exc.problems) > 1 else "")) from None
    for path in actual:
        why = ignored_reason(path, plant, None, controller)
        if why is not None:
            raise RefloatError(f"{option} {path}: a {plant.mode}-mode run does not read it ({why}); drop it, or run "
                               "in the mode that reads it (--mode)")
    return plant


def _close_loop(plant, batch, plan, controller, args):
    """Run ``batch`` of ``plant`` under its controller, in either mode.

    A built-in kind (None or a name) is designed on the plan (its controller scenario and design
    plant) and runs in the compiled loop; a controller object written in Python runs through the
    slower loop over the same compiled plant. Returns the trajectory and the controller's name.
    """
    if controller is None or isinstance(controller, str):
        ctrl = build_controller(plan.controller_scenario, plan.design_plant, controller)
        ctrl.reset(batch.X.shape[0])
        arrays = ctrl.compiled()
        return make_closed_loop(plant, arrays.functions).run(batch, arrays, *args), ctrl.kind
    return make_closed_loop(plant).run_python(batch, controller, *args), type(controller).__name__


def _check_batch(design, plants):
    """Refuse batches the shared controller cannot serve (one clear line each)."""
    for i, plant in enumerate(plants):
        if plant.mode != design.mode or plant.simulation != design.simulation:
            raise RefloatError(f"run {i}: plants in one batch must share the mode and the [simulation] settings")
        if plant.site.water_depth_m != design.site.water_depth_m or plant.site.target_depth_m != design.site.target_depth_m:
            raise RefloatError(
                f"run {i}: site.water_depth_m / site.target_depth_m differ from the design's; the controller's target is "
                "set from them, so vary them with 'refloat sweep', not within one batch")


# --- the Python API: Simulation -> Result ----------------------------------------------------
# (imported here, with the class it serves, so that the wiring above stays one block)
from refloat.result import Result  # noqa: E402

__all__ += ["Simulation"]


def _as_scenario(scenario, mode):
    """A validated Scenario from a Scenario, a packaged name or a .toml path, in ``mode``."""
    if isinstance(scenario, (str, Path)):
        scenario = load_scenario(scenario)
    elif not isinstance(scenario, Scenario):
        raise TypeError(f"scenario: expected a Scenario, a packaged scenario name or a .toml path, "
                        f"got {type(scenario).__name__}; load one with refloat.load_scenario(name_or_path)")
    if mode is not None and mode not in ("paper", "physical"):
        raise RefloatError(f"mode: unknown mode {mode!r}; use 'paper', 'physical' or None (the scenario's own)")
    return with_mode(scenario, mode)


def _check_controller(controller):
    """None, a built-in kind, or an object with the Controller protocol (reset, step, sample_time)."""
    if controller is None or isinstance(controller, str):
        if controller is not None and controller not in CONTROLLER_TYPES:
            close = difflib.get_close_matches(controller, CONTROLLER_TYPES, n=1)
            hint = f"did you mean '{close[0]}'? " if close else ""
            raise RefloatError(f"controller: unknown controller {controller!r}; {hint}choose one of "
                               f"{', '.join(CONTROLLER_TYPES)}, None (the scenario's controller.type) or a "
                               "Controller object (sample_time, reset, step)")
        return controller
    missing = [name for name in ("reset", "step", "sample_time") if not hasattr(controller, name)]
    if missing:
        raise TypeError(f"controller: a {type(controller).__name__} is not a Controller (it lacks "
                        f"{', '.join(missing)}); give a kind name such as 'supervisor', or an object with "
                        "sample_time, reset(n_runs) and step(t, measurement) -> command")
    return controller


def _check_runs(n_runs, seeds, default_seed):
    """The seed of each run, checked against ``n_runs``."""
    if isinstance(n_runs, bool) or not isinstance(n_runs, (int, np.integer)):
        raise TypeError(f"n_runs: expected a whole number of runs, got {type(n_runs).__name__}")
    if n_runs < 1:
        raise RefloatError(f"n_runs: {n_runs} runs; give 1 or more")
    if seeds is None:
        return [int(default_seed)] * int(n_runs)
    if isinstance(seeds, (str, bytes)) or not hasattr(seeds, "__len__"):
        raise TypeError(f"seeds: expected a sequence of {n_runs} whole number(s), got {type(seeds).__name__}")
    seeds = list(seeds)
    if len(seeds) != n_runs:
        raise RefloatError(f"seeds: {len(seeds)} seed(s) for n_runs={n_runs}; give one seed per run "
                           f"(e.g. n_runs={len(seeds)})")
    for i, seed in enumerate(seeds):
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise RefloatError(f"seeds[{i}]: {seed!r} is not a whole number >= 0")
    return [int(s) for s in seeds]


def _with_run_settings(scenario, settings):
    """``scenario`` with the ``[simulation]`` fields of ``settings`` (``{keyword: value or None}``) set.

    The keywords of :meth:`Simulation.run` are the scenario's own fields, so they are set and
    checked by :meth:`Scenario.with_values`, as ``--set simulation.duration_s=...`` would be;
    a problem is put on the keyword. ``scenario`` itself when every value is None.
    """
    given = {k: v for k, v in settings.items() if v is not None}
    for keyword, value in given.items():
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise TypeError(f"{keyword}: expected a number of seconds, got {type(value).__name__} {value!r}; "
                            f"e.g. {keyword}=300.0")
        if not math.isfinite(value):
            raise RefloatError(f"{keyword}={value!r}: must be a finite number of seconds; e.g. {keyword}=300.0, "
                               "or leave it out for the scenario's")
    if not given:
        return scenario
    try:
        return scenario.with_values({f"simulation.{k}": float(v) for k, v in given.items()})
    except ScenarioError as exc:
        problem = exc.problems[0]
        for keyword, value in given.items():
            prefix = f"simulation.{keyword}: "
            if problem.startswith(prefix):
                raise RefloatError(f"{keyword}={value!r}: {problem[len(prefix):]}") from None
        raise RefloatError(f"{', '.join(f'{k}={v!r}' for k, v in given.items())}: {problem}") from None


class Simulation:
    """One lift plan, ready to run: a scenario, the controller acting on it, the mode.

    The controller is designed from the scenario (``docs/design.md``) and the plan is
    checked (``docs/plan-check.md``) when :meth:`run` is called; a plan the check refuses
    raises unless ``force`` is True.

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario or str or pathlib.Path or refloat.plan.build.Plan
        A validated scenario, or a packaged scenario name or ``.toml`` path
        (loaded with :func:`refloat.load_scenario`), or a plan already built (kept as
        :meth:`build`'s, unless ``mode`` asks for another).
    controller : str or Controller, optional
        None: the scenario's ``controller.type``; a kind (``"supervisor"``, ``"smc"``,
        ``"pid"``, ``"uncontrolled"``, ``"fault_aware"``); or an object with ``sample_time`` [s],
        ``reset(n_runs)`` and ``step(t, measurement) -> command`` (the protocol of
        :mod:`refloat.control.protocol`: a dict of measurement arrays in, an ``(n_runs, 2)``
        command of inflow [m^3/s] and purge opening [-] out, or ``(n_runs, 3)`` with a pitch trim [-]), run by the slower Python loop
        over the compiled plant.
    mode : {"paper", "physical"}, optional
        Model to run; None: the scenario's ``mode``.
    force : bool
        Run even when the plan check refuses the plan (its errors are kept in ``Result.plan``).
    actual : dict, optional
        ``{dotted path: value}``: the plant is not the plan. The controller and the equipment
        are designed on ``scenario``; the plant the runs meet has these fields otherwise, e.g.
        ``{"vessel.mass_kg": 10500}`` for a wreck heavier than planned (:func:`actual_plant`,
        which refuses an unknown field, one the mode does not read, a NaN, or a field of the
        controller or the run). ``Result.actual`` records them.

    Attributes
    ----------
    scenario : refloat.scenario.schema.Scenario
        The scenario, with ``mode`` applied: the plan.
    controller : str or Controller or None
        As given.
    force : bool
        As given.
    actual : dict
        As given (empty: the plant is the plan).

    Raises
    ------
    refloat.errors.ScenarioError
        When a name or file does not load, or the scenario is invalid in ``mode``.
    refloat.errors.RefloatError
        For an unknown ``mode`` or controller kind.
    TypeError
        For a ``scenario`` or ``controller`` of the wrong type.

    Examples
    --------
    The paper's pontoon for 200 s (still rising) with its own supervisor, then with the
    sliding-mode controller on a wreck 5 % heavier than planned:

    >>> import refloat
    >>> scenario = refloat.load_scenario("velayudhan2018-250m").with_values({"simulation.duration_s": 200.0})
    >>> result = refloat.Simulation(scenario).run()
    >>> result.termination_reason, result.depth_m.shape == result.time.shape
    ('end_time', True)
    >>> heavy = refloat.Simulation(scenario, "smc", actual={"vessel.mass_kg": 1.05 * scenario.vessel.mass_kg}).run()
    >>> heavy.actual == {"vessel.mass_kg": 1.05 * scenario.vessel.mass_kg}
    True

    Three runs in one batch (paper mode has no noise, so they are the same lift), one of
    them written as ``refloat run`` writes it and read back:

    >>> batch = refloat.Simulation(scenario).run(3, seeds=[1, 2, 3])
    >>> batch.depth_m.shape == (3, batch.time.size)
    True
    >>> folder = batch.save("pontoon-run-2", run=2, figures=False)
    >>> refloat.load_result(folder).seed
    3

    The README's "Python API" section and ``docs/api.md`` have more (both run by
    ``tests/integration/test_examples.py``).
    """

    def __init__(self, scenario, controller=None, mode=None, *, force=False, actual=None):
        built = scenario if isinstance(scenario, Plan) and mode in (None, scenario.mode) else None
        self.scenario = built.scenario if built is not None else _as_scenario(
            scenario.scenario if isinstance(scenario, Plan) else scenario, mode)
        self.controller = _check_controller(controller)
        self.force = bool(force)
        self._plan = built
        if actual is not None and not isinstance(actual, dict):
            raise TypeError(f"actual: expected a dict of {{dotted field: value}}, got {type(actual).__name__}; "
                            "e.g. actual={'vessel.mass_kg': 10500}")
        self.actual = dict(actual or {})
        self.plant  # an actual value the plant cannot take is refused here, before anything is built

    @property
    def plant(self):
        """The scenario of the runs' plant: :attr:`scenario` with :attr:`actual` (:func:`actual_plant`)."""
        kind = self.controller if self.controller is None or isinstance(self.controller, str) else None
        return actual_plant(self.scenario, self.actual, kind)

    def build(self):
        """The lift plan of the scenario, built once and kept (:func:`refloat.plan.build.build_plan`).

        The design is derived, the plan checked and the nominal records made on the first call;
        later calls return the same :class:`refloat.plan.build.Plan` (a new one only if
        ``scenario`` was replaced). The check is not enforced here: :meth:`run` refuses a plan
        with errors unless ``force``.

        Returns
        -------
        refloat.plan.build.Plan
        """
        if self._plan is None or self._plan.scenario is not self.scenario:
            self._plan = build_plan(self.scenario)
        return self._plan

    def __repr__(self):
        kind = self.controller if self.controller is None or isinstance(self.controller, str) else type(self.controller).__name__
        actual = f", actual={self.actual!r}" if self.actual else ""
        return f"Simulation({self.scenario.name!r}, controller={kind!r}, mode={self.scenario.mode!r}{actual})"

    def run(self, n_runs=1, seeds=None, *, duration_s=None, output_interval_s=None, progress=None):
        """Run the plan ``n_runs`` times, in one batch.

        Runs differ only in their seeds, which drive the random streams of physical mode
        (sensor noise, currents); paper mode has none, so its runs are identical. A study
        over uncertain parameters (one plant per run) is :func:`refloat.run_study`.

        Parameters
        ----------
        n_runs : int
            Number of runs (>= 1).
        seeds : sequence of int, optional
            One seed (>= 0) per run; default ``simulation.seed`` of the scenario for every run.
        duration_s : float, optional
            End time of this run [s] (> 0, at most 1e6); default the scenario's
            ``simulation.duration_s``.
        output_interval_s : float, optional
            Interval of the result's series [s]: a whole number (>= 1) of integration steps;
            default the scenario's ``simulation.output_interval_s``.
        progress : callable, optional
            ``progress(fraction)``, called as the batch advances.

        The two settings are the scenario's ``[simulation]`` fields, set for this run only
        (:meth:`refloat.scenario.schema.Scenario.with_values`, checked as a file's are): the
        plan is built and checked on the scenario with them, and ``Result.scenario``, the
        saved ``scenario.toml`` and its manifest hold them. :attr:`scenario` is unchanged.

        Returns
        -------
        refloat.result.Result
            Time series, summaries and termination reasons of every run.

        Raises
        ------
        refloat.plan.check.PlanError
            When the plan check refuses the plan and ``force`` is False.
        refloat.errors.RefloatError
            For ``n_runs`` < 1, seeds that are not one whole number >= 0 per run, or a
            ``duration_s`` or ``output_interval_s`` that is NaN, infinite, zero, negative or
            out of its bounds (one line naming the keyword).
        TypeError
            For an ``n_runs``, ``seeds``, ``duration_s`` or ``output_interval_s`` of the wrong type.
        """
        seeds = _check_runs(n_runs, seeds, self.scenario.simulation.seed)
        scenario = _with_run_settings(self.scenario, {"duration_s": duration_s, "output_interval_s": output_interval_s})
        if scenario is self.scenario:
            plan = self.build()
            plant = plan.resolved if not self.actual else self.plant
        else:  # another horizon or sampling is another plan (the check judges the run's end); not kept
            plan = build_plan(scenario)
            kind = self.controller if self.controller is None or isinstance(self.controller, str) else None
            plant = plan.resolved if not self.actual else actual_plant(scenario, self.actual, kind)
        run = run_batch(plan, [plant] * len(seeds), self.controller, seeds=seeds, progress=progress, force=self.force)
        run.actual = dict(self.actual)
        return Result(run, seeds)
