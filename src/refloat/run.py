"""Runs: wire a scenario's model, parameters, controller and solver together.

``run_scenario`` is the library entry point that the CLI, the reproduction and the
benchmarks call; it returns a :class:`RunResult` holding the solver output and the
summary metrics of every run in the batch.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from refloat.metrics import summarize
from refloat.simulate import SimulationResult, integrate

__all__ = ["RunResult", "run_scenario", "SIGNALS"]

logger = logging.getLogger(__name__)

#: Signals logged from the controller at each output time.
SIGNALS = ("fill_rate", "purge_rate", "fuzzy_u", "volume_demand", "valve_opening")


@dataclass
class RunResult:
    """A finished run (or batch of runs).

    Attributes
    ----------
    scenario : refloat.scenario.Scenario
        The scenario that was run.
    controller : str
        Controller kind.
    simulation : refloat.simulate.SimulationResult
        Time series and events.
    summaries : list of dict
        One summary per run (see :func:`refloat.metrics.summarize`).
    params : object
        The plant parameters used.
    """

    scenario: object
    controller: str
    simulation: SimulationResult
    summaries: list
    params: object

    @property
    def summary(self):
        """Summary of the first (or only) run."""
        return self.summaries[0]


def _paper_pieces(scenario, controller_kind):
    from refloat.control.supervisor import build_controller
    from refloat.models import paper

    params = paper.params_from_scenario(scenario)
    ctrl = build_controller(scenario, params, controller_kind)
    return paper, params, ctrl


def run_scenario(scenario, controller=None, n_runs=1, progress=None):
    """Simulate a scenario.

    Parameters
    ----------
    scenario : refloat.scenario.Scenario
        Validated scenario.
    controller : str, optional
        Controller kind overriding ``scenario.controller.type``
        (``supervisor``, ``smc``, ``pid``, ``uncontrolled``).
    n_runs : int
        Number of identical runs in the batch (for timing; Monte Carlo varies them).
    progress : callable, optional
        ``progress(fraction)``.

    Returns
    -------
    RunResult
        Results with one summary per run.
    """
    if scenario.mode != "paper":
        from refloat.errors import RefloatError

        raise RefloatError("mode: physical mode is not available in this version; use mode = 'paper'")
    model, params, ctrl = _paper_pieces(scenario, controller)
    ctrl.reset(n_runs)
    x0 = model.initial_state(params, n_runs, scenario.bags.initial_gas_volume_m3)

    def control(t, x):
        meas = model.measure(x, params)
        commands, internal = ctrl.step(t, meas, model.to_paper_frame(x, params))
        internal["fill_rate"] = commands[:, 0]
        internal["purge_rate"] = commands[:, 1]
        return commands, internal

    control.sample_time = ctrl.sample_time
    sim = scenario.simulation
    result = integrate(model, params, x0, control, sim.duration_s, sim.time_step_s, sim.output_interval_s, SIGNALS, progress)
    summaries = summarize(result, scenario, params)
    return RunResult(scenario, ctrl.kind, result, summaries, params)
