"""Runs: wire a scenario's model, parameters, controller and solver together.

``run_scenario`` is the library entry point that the CLI, the reproduction and the
benchmarks call; it returns a :class:`RunResult` holding the solver output and the
summary metrics of every run in the batch.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from refloat.control.metrics import summarize
from refloat.solvers.numpy_loop import SimulationResult, integrate

__all__ = ["RunResult", "run_scenario", "run_batch", "SIGNALS"]

logger = logging.getLogger(__name__)

#: Signals logged from the controller at each output time.
SIGNALS = ("fill_rate", "purge_rate", "fuzzy_u", "volume_demand", "valve_opening")


@dataclass
class RunResult:
    """A finished run (or batch of runs).

    Attributes
    ----------
    scenario : refloat.scenario.schema.Scenario
        The scenario that was run.
    controller : str
        Controller kind.
    simulation : refloat.solvers.numpy_loop.SimulationResult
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
    controller : str, optional
        Controller kind overriding ``design.controller.type``.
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
    from refloat.control.supervisor import build_controller
    from refloat.models import paper
    from refloat.control.plancheck import enforce_plan

    # derived gains, scales and equipment (refloat.control.design): the plan's, shared by every plant
    from refloat.control.design import resolve, resolve_plant

    resolved = resolve(design)
    plants = [resolved if plant is design else resolve_plant(plant, resolved) for plant in plants]
    design = resolved
    _check_batch(design, plants)
    plan = enforce_plan(design, force)  # before anything is simulated, in either mode
    if design.mode == "physical":
        from refloat.models import physical

        result = physical.run_physical_batch(design, plants, controller, seeds, progress)
        result.plan = plan
        return result
    if design.mode != "paper":
        from refloat.errors import RefloatError

        raise RefloatError(f"mode: unknown mode '{design.mode}'; use 'paper' or 'physical'")
    sim = design.simulation
    n_runs = len(plants)
    nominal = paper.params_from_scenario(design)
    if all(plant is design for plant in plants):
        params = nominal
    else:
        params = paper.stack_params([paper.params_from_scenario(plant) for plant in plants])
    ctrl = build_controller(design, nominal, controller)
    ctrl.reset(n_runs)
    x0 = paper.initial_state(nominal, n_runs, np.array([plant.bags.initial_gas_volume_m3 for plant in plants]))

    def control(t, x):
        meas = paper.measure(x, params)
        commands, internal = ctrl.step(t, meas, paper.to_paper_frame(x, params))
        internal.update(paper.flows(x, commands, params))
        return commands, internal

    control.sample_time = ctrl.sample_time
    # --- simulation.backend = "numba": compiled paper-mode loop (refloat.kernels.paper_numba) ---
    result = None
    if sim.backend == "numba":
        from refloat.kernels import simulate_paper_numba

        try:
            result = simulate_paper_numba(design, params, ctrl, x0, sim.duration_s, sim.time_step_s,
                                          sim.output_interval_s, SIGNALS, progress)
        except NotImplementedError as exc:  # a supervisor the kernel does not implement
            logger.info("%s; using the numpy engine", exc)
    if result is None:
        result = integrate(paper, params, x0, control, sim.duration_s, sim.time_step_s, sim.output_interval_s, SIGNALS, progress)
    # --- end of the backend switch ---
    summaries = summarize(result, design, params, plants)
    return RunResult(design, ctrl.kind, result, summaries, params, plan)


def _check_batch(design, plants):
    """Refuse batches the shared controller cannot serve (one clear line each)."""
    from refloat.errors import RefloatError

    for i, plant in enumerate(plants):
        if plant.mode != design.mode or plant.simulation != design.simulation:
            raise RefloatError(f"run {i}: plants in one batch must share the mode and the [simulation] settings")
        if plant.site.water_depth_m != design.site.water_depth_m or plant.site.target_depth_m != design.site.target_depth_m:
            raise RefloatError(
                f"run {i}: site.water_depth_m / site.target_depth_m differ from the design's; the controller's target is "
                "set from them, so vary them with 'refloat sweep', not within one batch")
