"""The controller kinds a scenario can name (``controller.type``) and the one builder of them.

:mod:`refloat.control.supervisor` builds the [V18] lift controller and its baselines
(``supervisor``, ``smc``, ``pid``, ``uncontrolled``); :mod:`refloat.control.fault_aware` builds
on the supervisor. This module sits above both, so that neither imports the other's builder.
"""

from __future__ import annotations

from refloat.control import supervisor
from refloat.control.fault_aware import FaultAwareController, response_thresholds

__all__ = ["CONTROLLER_TYPES", "LIFT_TYPES", "build_controller"]

#: The lift controller's kinds (its record's ``kind`` codes, in this order).
LIFT_TYPES = supervisor.CONTROLLER_TYPES
#: Every kind ``controller.type`` accepts.
CONTROLLER_TYPES = LIFT_TYPES + ("fault_aware",)


def build_controller(scenario, plant, kind=None):
    """Build the controller a scenario asks for.

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        The (resolved) design scenario (``controller`` section).
    plant : refloat.models.paper.PaperParams
        The design plant's parameters (feedforward, actuator limits).
    kind : str, optional
        Override of ``scenario.controller.type``.

    Returns
    -------
    refloat.control.supervisor.LiftController or refloat.control.fault_aware.FaultAwareController
        Ready to ``reset`` and ``step``; ``compiled()`` gives its arrays and functions.
    """
    kind = kind or scenario.controller.type
    if kind not in CONTROLLER_TYPES:
        raise ValueError(f"controller.type: unknown controller '{kind}'; choose one of {', '.join(CONTROLLER_TYPES)}")
    if kind == "fault_aware":
        lift = supervisor.build_controller(scenario, plant, "supervisor")
        return FaultAwareController(lift, response_thresholds(scenario, lift.smc.eta))
    return supervisor.build_controller(scenario, plant, kind)
