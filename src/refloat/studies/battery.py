"""The standard fault battery of a lift plan: each fault kind, at three moments, under each controller.

``refloat faults SCENARIO`` runs it (:mod:`refloat.apps.cli_faults`); :mod:`refloat.studies.battery_report`
writes its table, JSON and figures. Faults exist in physical mode only, so a paper-mode scenario is
run in physical mode (its ``[physical]`` section, or the defaults derived from the plan); the
battery says so in its table and manifest.

The rules (each a derived number, never a constant of one lift; docs/faults.md):

Moments (the trigger of every fault but ``charge_misfire``)
    ``breakout``: ``on = "breakout"`` with ``delay_s`` = one rate-filter time constant
    (``physical.sensors.rate_filter_s``, at least one controller sample): the fault hits the
    controller's first reaction to the release. ``mid_ascent``: ``at_depth_m`` halfway between
    the seabed and the target. ``near_target``: ``at_depth_m`` = target + 10 % of the lift height.
    ``charge_misfire`` has no trigger (the charge never fires): it runs once, only for a plan
    with gas-generator charges, on the charge of the largest mass.
Targets
    Bag faults (leak, tear, parted sling) act on the end bag, the one of largest ``|x|`` (the
    largest pitch moment when it goes); valve faults act on every purge valve (one control line
    or panel; a single valve of several is covered by the others).
Sizes
    The leak's area empties the end bag, full at the seabed, in :data:`LEAK_VENT_TIME_S` at its
    initial flow through the tear (F1); a depth bias of
    :data:`DEPTH_BIAS_FRACTION` of the target depth, reading deeper than true (the controller
    then lifts the hull toward the surface); a drift reaching that bias in :data:`DRIFT_TIME_S`;
    spikes of the target depth with probability :data:`SPIKE_PROBABILITY` per sample; a pitch
    bias of half the pitch limit; a slow valve :data:`VALVE_SLOW_FACTOR` x slower; an injector at
    :data:`INJECTOR_FACTOR` of its discharge coefficient; a gust of the larger of
    :data:`GUST_CURRENT_MULTIPLE` x the site's mean current and the ascent-rate limit.
Durations
    Sensor dropout and control loss :data:`DROPOUT_S` / :data:`CONTROL_LOSS_S`; the gust
    :data:`GUST_DURATION_S` (ramped over :data:`GUST_RAMP_S`); every other fault to the end.

Every run of a controller (the fault-free reference and all its fault cases) is one batch of
:func:`refloat.simulation.run_batch`, the way a Monte Carlo chunk passes its plants, with one
seed for all, so that two runs differ by their fault only.
"""

from __future__ import annotations

import difflib
import math
import time
from dataclasses import dataclass, field

import numpy as np

from refloat.plan.build import build_plan
from refloat.control.kinds import CONTROLLER_TYPES, lifting
from refloat.errors import RefloatError
from refloat.physics.faults import FAULT_CLASS_KINDS, FAULT_CLASS_TITLES, FAULT_KINDS, FAULT_SPEC, UNTRIGGERED_KINDS
from refloat.plan.faults import (
    CONTROL_LOSS_S, DEPTH_BIAS_FRACTION, DEPTH_LOST_FRACTION, DRIFT_TIME_S, DROPOUT_S, GUST_CURRENT_MULTIPLE,
    GUST_DURATION_S, GUST_RAMP_S, INJECTOR_FACTOR, LEAK_VENT_TIME_S, NEAR_TARGET_FRACTION, PITCH_BIAS_FRACTION,
    SPIKE_FRACTION, SPIKE_PROBABILITY, VALVE_SLOW_FACTOR, battery_fault, battery_rules, end_bag, leak_area,
)
from refloat.result import Result
from refloat.scenario.io import with_mode
from refloat.simulation import run_batch
from refloat.studies.risk import OVERSHOOT_LIMIT_M

__all__ = [
    "FAULT_CLASSES", "KINDS", "MOMENTS", "LIFTING_CONTROLLERS", "NOT_LIFTING", "BatteryCase", "BatteryPlan", "BatteryResult",
    "battery_plan", "battery_rules", "run_battery", "depth_lost", "end_bag", "leak_area", "select", "class_of",
    "LEAK_VENT_TIME_S", "DEPTH_BIAS_FRACTION", "DRIFT_TIME_S", "SPIKE_FRACTION", "SPIKE_PROBABILITY",
    "PITCH_BIAS_FRACTION", "VALVE_SLOW_FACTOR", "INJECTOR_FACTOR", "GUST_CURRENT_MULTIPLE", "GUST_RAMP_S",
    "GUST_DURATION_S", "DROPOUT_S", "CONTROL_LOSS_S", "NEAR_TARGET_FRACTION", "DEPTH_LOST_FRACTION",
]

#: The fault classes of docs/PHYSICS.md section 18 in order: id -> (title, kinds) (the fault table's).
FAULT_CLASSES = {cls: (title, FAULT_CLASS_KINDS[cls]) for cls, title in FAULT_CLASS_TITLES.items()}
#: Every fault kind (:data:`refloat.physics.faults.FAULT_KINDS`, whose order is that of :data:`FAULT_CLASSES`).
KINDS = FAULT_KINDS
#: The three moments a fault is started at.
MOMENTS = ("breakout", "mid_ascent", "near_target")
#: The controller kinds that lift (every built-in kind but ``uncontrolled``).
LIFTING_CONTROLLERS = lifting()
#: Controller kinds left out of the battery, and why.
NOT_LIFTING = {kind: "does not lift (no controller: nothing to measure against the faults)"
               for kind in CONTROLLER_TYPES if kind not in LIFTING_CONTROLLERS}

def class_of(kind):
    """The class id (``F1``..``F8``) of a fault kind."""
    return FAULT_SPEC[kind].fault_class


def select(names, allowed, what, excluded=None):
    """Check a selection of names against the allowed ones; returns them in the allowed order.

    Parameters
    ----------
    names : sequence of str or None
        The selection; None (or empty): every allowed name.
    allowed : sequence of str
        Valid names, in their order.
    what : str
        Name of the selection for the message (``--kinds``, ``kinds``).
    excluded : dict, optional
        ``{name: why}`` of names that exist elsewhere but are not allowed here.

    Returns
    -------
    tuple of str

    Raises
    ------
    refloat.errors.RefloatError
        One line naming the unknown name, the closest valid one and the list.
    """
    if not names:
        return tuple(allowed)
    for name in names:
        if excluded and name in excluded:
            raise RefloatError(f"{what}: '{name}' {excluded[name]}; choose from {', '.join(allowed)}")
        if name not in allowed:
            close = difflib.get_close_matches(str(name), allowed, n=1)
            hint = f"did you mean '{close[0]}'? " if close else ""
            raise RefloatError(f"{what}: unknown '{name}'; {hint}choose from {', '.join(allowed)}")
    return tuple(name for name in allowed if name in names)


@dataclass(frozen=True)
class BatteryCase:
    """One fault of the battery, at one moment.

    Attributes
    ----------
    kind : str
        Fault kind (:data:`KINDS`).
    moment : str
        One of :data:`MOMENTS`, or ``"never"`` for a fault without a trigger (``charge_misfire``).
    fault : dict
        The ``[[faults]]`` entry of the run, as a scenario file gives it.
    """

    kind: str
    moment: str
    fault: dict

    @property
    def fault_class(self):
        """Class id ``F1``..``F8``."""
        return class_of(self.kind)

    @property
    def label(self):
        """``kind@moment``, unique in a battery."""
        return f"{self.kind}@{self.moment}"


@dataclass
class BatteryPlan:
    """What a battery runs: the physical-mode scenario, its controllers, its fault cases, the rules.

    Attributes
    ----------
    scenario : refloat.scenario.schema.Scenario
        The scenario in physical mode, without faults (the reference).
    controllers : tuple of str
        Controller kinds.
    cases : list of BatteryCase
        Fault cases (each run once under each controller).
    rules : dict
        ``{name: {"value": number, "unit": str, "rule": str}}``: every derived size, target and moment.
    converted_from_paper : bool
        The scenario file was in paper mode and is run in physical mode.
    skipped : list of str
        Kinds of the selection that do not apply to this plan, with why.
    plants : list of refloat.scenario.schema.Scenario
        The validated scenario of each case, in the order of ``cases`` (empty: made when run).
    """

    scenario: object
    controllers: tuple
    cases: list
    rules: dict
    converted_from_paper: bool = False
    skipped: list = field(default_factory=list)
    plants: list = field(default_factory=list)

    @property
    def n_runs(self):
        """Runs of the battery: (cases + one reference) per controller."""
        return (len(self.cases) + 1) * len(self.controllers)


def _trigger(moment, rules):
    if moment == "breakout":
        return {"on": "breakout", "delay_s": rules["breakout_delay_s"]["value"]}
    if moment == "mid_ascent":
        return {"at_depth_m": rules["mid_ascent_depth_m"]["value"]}
    return {"at_depth_m": rules["near_target_depth_m"]["value"]}


def battery_plan(scenario, controllers=None, kinds=None, moments=None):
    """The fault battery of a lift plan (module docstring: the rules).

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        The lift plan, in either mode (a paper-mode plan is run in physical mode), without
        ``[[faults]]`` of its own.
    controllers : sequence of str, optional
        Controller kinds (default :data:`LIFTING_CONTROLLERS`).
    kinds : sequence of str, optional
        Fault kinds (default :data:`KINDS`).
    moments : sequence of str, optional
        Moments (default :data:`MOMENTS`).

    Returns
    -------
    BatteryPlan

    Raises
    ------
    refloat.errors.RefloatError
        For an unknown name in a selection, a plan that has faults of its own, or a selection
        that leaves no case to run.
    """
    controllers = select(controllers, LIFTING_CONTROLLERS, "controllers", NOT_LIFTING)
    kinds = select(kinds, KINDS, "kinds")
    moments = select(moments, MOMENTS, "moments")
    own = getattr(scenario, "faults", None) or []
    if own:
        raise RefloatError(f"faults: {scenario.name} has {len(own)} [[faults]] of its own; the battery adds one fault "
                           "at a time to a fault-free plan, so remove them (or run the file with 'refloat run')")
    converted = scenario.mode != "physical"
    sc = with_mode(scenario, "physical")
    rules = battery_rules(sc)
    cases, skipped = [], []
    for kind in kinds:
        if kind in UNTRIGGERED_KINDS:
            if not sc.physical.supply.charges:
                skipped.append(f"{kind}: the plan has no gas-generator charges (physical.supply.charges)")
                continue
            cases.append(BatteryCase(kind, "never", {"kind": kind, **battery_fault(kind, rules)}))
            continue
        for moment in moments:
            cases.append(BatteryCase(kind, moment, {"kind": kind, **battery_fault(kind, rules), **_trigger(moment, rules)}))
    if not cases:
        raise RefloatError("kinds: " + "; ".join(skipped) + "; choose other kinds" if skipped
                           else "kinds: the selection leaves no fault to run; choose other kinds")
    # every fault is validated as a scenario file's [[faults]] entry would be
    plants = [_with_fault(sc, case) for case in cases]
    return BatteryPlan(sc, controllers, cases, rules, converted, skipped, plants)


def _with_fault(sc, case):
    return sc.with_values({"faults": [case.fault]})


@dataclass
class BatteryResult:
    """A battery that ran: one row per (case or reference, controller), the depth and pitch series.

    Attributes
    ----------
    plan : BatteryPlan
        What ran.
    rows : list of dict
        One row per run (:data:`refloat.studies.battery_report.COLUMNS`); the reference rows have
        ``fault = "none"``.
    time : numpy.ndarray
        Output times [s].
    depth : dict
        ``{(controller, label): depth [m] per output time, NaN after the run's end}``; the
        reference's label is ``"none"``.
    pitch : dict
        The same for the pitch [deg].
    elapsed_s : float
        Wall-clock time of the runs [s].
    check : refloat.plan.check.PlanReport or None
        The plan check; errors in it were overridden with ``force=True``.
    """

    plan: BatteryPlan
    rows: list
    time: np.ndarray
    depth: dict
    pitch: dict
    elapsed_s: float = 0.0
    check: object = None


def depth_lost(time_s, depth_m, started_s):
    """How far the hull sank below its depth at the fault's start, at the output samples [m].

    Parameters
    ----------
    time_s : numpy.ndarray
        Output times [s].
    depth_m : numpy.ndarray
        Depth of the hull origin at those times, NaN after the run's end [m].
    started_s : float or None
        When the fault started [s]; None: it never did.

    Returns
    -------
    float or None
        max(depth after the start) - depth at the start, >= 0 [m]; None when the fault never started.
    """
    if started_s is None:
        return None
    i = min(int(np.searchsorted(time_s, started_s)), time_s.size - 1)
    later = depth_m[i:][np.isfinite(depth_m[i:])]
    if not later.size:
        return None
    return float(max(0.0, later.max() - later[0]))


def _held(value, limit):
    return None if value is None else bool(value <= limit)


def _row(summary, case, controller, sc):
    summary = {k: _nan_none(v) for k, v in summary.items()}  # NaN (e.g. no landing) is None, as in the JSON
    sim = sc.simulation
    faults = summary.get("faults") or []
    started = faults[0].get("started_s") if faults else None
    rate, pitch, over = summary["max_ascent_rate_m_s"], summary["max_abs_pitch_deg"], summary["overshoot_m"]
    return {
        "fault": case.kind if case else "none", "fault_class": case.fault_class if case else "—",
        "moment": case.moment if case else "—", "controller": controller,
        "termination_reason": summary["termination_reason"], "end_time_s": summary["end_time_s"],
        "breakout_time_s": summary["breakout_time_s"], "started_s": started,
        "time_to_target_s": summary["time_to_target_s"],
        "max_ascent_rate_m_s": rate, "ascent_limit_held": _held(rate, sim.ascent_rate_limit_m_s),
        "max_abs_pitch_deg": pitch, "pitch_limit_held": _held(pitch, sim.pitch_limit_deg),
        "overshoot_m": over, "overshoot_limit_held": _held(over or 0.0, OVERSHOOT_LIMIT_M),
        "broached": summary.get("broached"), "resank": summary.get("resank"),
        "impact_speed_m_s": summary.get("impact_speed_m_s"),
        "impact_limit_held": _held(summary.get("impact_speed_m_s"), sim.impact_speed_limit_m_s),
        "time_at_surface_s": summary.get("time_at_surface_s"),
        "gas_lost_faults_kg": summary.get("gas_lost_faults_kg"),
        "gas_vented_surface_kg": summary.get("gas_vented_surface_kg"),
        "sensor_dropouts": summary.get("sensor_dropouts"), "final_depth_m": summary.get("final_depth_m"),
    }


def _nan_none(v):
    return None if v is None or (isinstance(v, float) and not math.isfinite(v)) else v


def run_battery(plan, progress=None, force=False, built=None):
    """Run a battery: one batch per controller, the reference first.

    Parameters
    ----------
    plan : BatteryPlan
        From :func:`battery_plan`.
    progress : callable, optional
        ``progress(runs_done, n_runs, label)``, also with fractions of a batch.
    force : bool
        Run even when the plan check refuses the plan (as ``refloat run --force``).
    built : refloat.plan.build.Plan, optional
        The lift plan of ``plan.scenario``, already built (a report's); default built here, once
        for every controller.

    Returns
    -------
    BatteryResult

    Raises
    ------
    refloat.plan.check.PlanError
        When the plan check refuses the plan and ``force`` is False.
    """
    sc = plan.scenario
    if built is None or built.scenario != sc:
        built = build_plan(sc)
    plants = [built.scenario] + (list(plan.plants) or [_with_fault(sc, case) for case in plan.cases])
    seeds = [sc.simulation.seed] * len(plants)
    n_total = plan.n_runs
    rows, depth, pitch = [], {}, {}
    times = check = None
    t0 = time.perf_counter()
    for i, kind in enumerate(plan.controllers):
        done = i * len(plants)
        label = f"faults {sc.name}: {kind}"
        step = None
        if progress is not None:
            progress(done, n_total, label)
            step = lambda f, done=done, label=label: progress(done + f * len(plants), n_total, label)  # noqa: E731
        run = run_batch(built, plants, kind, seeds=seeds, progress=step, force=force)
        check = run.plan
        result = Result(run, seeds)
        times = np.asarray(result.time, dtype=float)
        end = np.atleast_1d(result.end_time)
        d, p = result.series("depth_m"), result.series("pitch_deg")
        d, p = np.atleast_2d(d), np.atleast_2d(p)
        for r, (case, summary) in enumerate(zip([None, *plan.cases], result.summaries)):
            rows.append({k: _nan_none(v) for k, v in _row(summary, case, kind, sc).items()})
            key = (kind, case.label if case else "none")
            after = times > end[r] + 1e-9
            depth[key] = np.where(after, np.nan, d[r])
            pitch[key] = np.where(after, np.nan, p[r])
            lost = depth_lost(times, depth[key], rows[-1]["started_s"])
            rows[-1]["depth_lost_m"] = lost
            rows[-1]["depth_lost_held"] = _held(lost, plan.rules["depth_lost_limit_m"]["value"])
    if progress is not None:
        progress(n_total, n_total, f"faults {sc.name}")
    return BatteryResult(plan, rows, times, depth, pitch, time.perf_counter() - t0, check)
