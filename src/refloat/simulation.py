"""Runs: wire a scenario's model, parameters, controller and solver together.

``run_scenario`` is the library entry point that the CLI, the reproduction and the
benchmarks call; it returns a :class:`RunResult` holding the solver output and the
summary metrics of every run in the batch.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from refloat.control.design import design_plant, resolve, resolve_plant
from refloat.control.metrics import summarize
from refloat.control.plancheck import enforce_plan
from refloat.control.supervisor import SIGNAL_NAMES as CONTROLLER_SIGNALS
from refloat.control.supervisor import LIFT, build_controller
from refloat.errors import RefloatError
from refloat.models import paper, physical
from refloat.models.physical import summary as physical_summary
from refloat.models.measurement import MEASUREMENT_NAMES, N_COMMANDS
from refloat.physics.random import seed_keys
from refloat.solvers.closed_loop import Batch, make_closed_loop
from refloat.solvers.trajectory import SimulationResult

__all__ = ["RunResult", "run_scenario", "run_batch", "paper_batch", "SIGNALS"]

logger = logging.getLogger(__name__)

#: Signals logged from the controller at each output time.
SIGNALS = paper.SIGNAL_NAMES + CONTROLLER_SIGNALS

#: A model without bags passes each run an empty per-bag array of this dtype.
_NO_BAGS = np.dtype([("unused", "f8")])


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
        One summary per run (see :func:`refloat.control.metrics.summarize`).
    params : object
        The plant parameters used.
    plan : refloat.control.plancheck.PlanReport or None
        The plan check of the design scenario; errors in it were overridden with ``force=True``.
    """

    scenario: object
    controller: str
    simulation: SimulationResult
    summaries: list
    params: object
    plan: object = None

    @property
    def summary(self):
        """Summary of the first (or only) run."""
        return self.summaries[0]


def run_scenario(scenario, controller=None, n_runs=1, progress=None, force=False):
    """Simulate a scenario.

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        Validated scenario.
    controller : str, optional
        Controller kind overriding ``scenario.controller.type``
        (``supervisor``, ``smc``, ``pid``, ``uncontrolled``).
    n_runs : int
        Number of identical runs in the batch (for timing; Monte Carlo varies them).
    progress : callable, optional
        ``progress(fraction)``.
    force : bool
        Run even when the plan check (:func:`refloat.control.plancheck.check_plan`) finds errors.

    Returns
    -------
    RunResult
        Results with one summary per run.

    Raises
    ------
    refloat.control.plancheck.PlanError
        When the plan check refuses the scenario and ``force`` is False.
    """
    return run_batch(scenario, [scenario] * n_runs, controller, progress=progress, force=force)


def run_batch(design, plants, controller=None, seeds=None, progress=None, force=False):
    """Simulate a batch of plants, all under a controller designed for ``design``.

    The controller (gains, feedforward, limits it assumes) comes from the nominal
    ``design`` scenario, as it would in a real lift plan; each run's plant comes from its
    own scenario, so uncertain parameters act on the plant only. All plants must share
    the mode and the simulation settings.

    Parameters
    ----------
    design : refloat.scenario.schema.Scenario
        Nominal scenario the controller is designed on.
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
    refloat.control.plancheck.PlanError
        When the plan check refuses ``design`` and ``force`` is False.
    """
    resolved = resolve(design)
    plants = [resolved if plant is design else resolve_plant(plant, resolved) for plant in plants]
    design = resolved
    _check_batch(design, plants)
    plan = enforce_plan(design, force)  # before anything is simulated, in either mode
    if design.mode == "physical":
        return _run_physical(design, plants, controller, seeds, progress, plan)
    if design.mode != "paper":
        raise RefloatError(f"mode: unknown mode '{design.mode}'; use 'paper' or 'physical'")
    sim = design.simulation
    n_runs = len(plants)
    nominal = paper.params_from_scenario(design)
    if all(plant is design for plant in plants):
        params = nominal
        records = np.repeat(paper.records([nominal]), n_runs)
    else:
        each = [nominal if plant is design else paper.params_from_scenario(plant) for plant in plants]
        params = paper.stack_params(each)
        records = paper.records(each)
    x0 = paper.initial_state(nominal, n_runs, np.array([plant.bags.initial_gas_volume_m3 for plant in plants]))
    batch = paper_batch(records, x0)
    args = (sim.duration_s, sim.time_step_s, sim.output_interval_s, progress)
    if controller is None or isinstance(controller, str):
        ctrl = build_controller(design, nominal, controller)
        ctrl.reset(n_runs)
        result = make_closed_loop(paper.PLANT, LIFT).run(batch, ctrl.compiled(), *args)
        kind = ctrl.kind
    else:  # a controller object written in Python: the slower loop over the same compiled plant
        result = make_closed_loop(paper.PLANT).run_python(batch, controller, *args)
        kind = type(controller).__name__
    summaries = summarize(result, design, params, plants)
    return RunResult(design, kind, result, summaries, params, plan)


def paper_batch(records, x0):
    """The closed loop's view of a batch of paper-mode plants.

    Parameters
    ----------
    records : numpy.ndarray
        Parameter records (:func:`refloat.models.paper.records`), shape (n_runs,).
    x0 : numpy.ndarray
        Initial states, shape (n_runs, N_STATES); copied.

    Returns
    -------
    refloat.solvers.closed_loop.Batch
    """
    x0 = np.array(x0, dtype=float, copy=True)
    n_runs = x0.shape[0]
    if x0.ndim != 2 or x0.shape[1] != paper.N_STATES or records.shape != (n_runs,):
        raise ValueError(f"x0: expected shape (n_runs, {paper.N_STATES}) and one record per run, "
                         f"got {x0.shape} and {records.shape}")
    return Batch(P=records, B=np.zeros((n_runs, 0), dtype=_NO_BAGS), WS=np.zeros((n_runs, 0)),
                 keys=np.zeros(n_runs, dtype=np.uint64), X=x0, state_names=paper.STATE_NAMES,
                 signal_names=paper.SIGNAL_NAMES, measurement_names=MEASUREMENT_NAMES, n_finite=paper.N_FINITE,
                 n_commands=N_COMMANDS, n_watch=len(paper.WATCH_NAMES), extrema=paper.extrema_from_watch,
                 surfaced_part_name=paper.surfaced_part_name)


# --- physical mode: the plant of refloat.models.physical on the same loop -----------------------------


def _run_physical(design, plants, controller, seeds, progress, plan):
    """Physical-mode body of :func:`run_batch` (same arguments and result)."""
    sim = design.simulation
    n_runs = len(plants)
    if all(plant is design for plant in plants):
        run, bags = physical.params_from_scenario(design)
        P, B = np.repeat(run[None], n_runs), np.repeat(bags[None], n_runs, axis=0)
    else:
        P, B = physical.batch_params(plants)
    seeds = [sim.seed] * n_runs if seeds is None else list(seeds)
    if len(seeds) != n_runs:
        raise RefloatError(f"seeds: {len(seeds)} seeds for {n_runs} plants; give one seed per plant")
    keys = seed_keys(seeds)
    X, WS = physical.batch_state(P, B, keys)
    n_b = B.shape[1]
    batch = Batch(P=P, B=B, WS=WS, keys=keys, X=X, state_names=physical.state_names(n_b),
                  signal_names=physical.SIGNAL_NAMES, measurement_names=MEASUREMENT_NAMES,
                  n_finite=physical.n_finite(n_b), n_commands=N_COMMANDS, n_watch=len(physical.WATCH_NAMES),
                  extrema=physical.extrema_from_watch, surfaced_part_name=physical.surfaced_part_name)
    # the SMC is designed on the physical plant unless [physical.controller] design_model = "paper"
    cdesign = physical.controller_scenario(design)
    plant_model = design_plant(cdesign, cdesign.physical.controller.design_model or "plant",
                               cdesign.controller.smc.eta_m_s)
    args = (sim.duration_s, float(P["time_step"][0]), sim.output_interval_s, progress)
    if controller is None or isinstance(controller, str):
        ctrl = build_controller(cdesign, plant_model, controller)
        ctrl.reset(n_runs)
        result = make_closed_loop(physical.PLANT, LIFT).run(batch, ctrl.compiled(), *args)
        kind = ctrl.kind
    else:  # a controller object written in Python: the slower loop over the same compiled plant
        result = make_closed_loop(physical.PLANT).run_python(batch, controller, *args)
        kind = type(controller).__name__
    summaries = summarize(result, design, P, plants)
    for summary, extra in zip(summaries, physical_summary.physical_metrics(result, P, n_b)):
        summary.update(extra)
    return RunResult(design, kind, result, summaries, (P, B), plan)


def _check_batch(design, plants):
    """Refuse batches the shared controller cannot serve (one clear line each)."""
    for i, plant in enumerate(plants):
        if plant.mode != design.mode or plant.simulation != design.simulation:
            raise RefloatError(f"run {i}: plants in one batch must share the mode and the [simulation] settings")
        if plant.site.water_depth_m != design.site.water_depth_m or plant.site.target_depth_m != design.site.target_depth_m:
            raise RefloatError(
                f"run {i}: site.water_depth_m / site.target_depth_m differ from the design's; the controller's target is "
                "set from them, so vary them with 'refloat sweep', not within one batch")
