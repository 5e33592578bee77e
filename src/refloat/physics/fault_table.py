"""The fault table: every fault kind's name, code, class, target, timing and sizes, and the triggers.

The names of the fault kinds and of the triggers are defined here once; a fault's integer code
is its position in :data:`FAULT_KINDS` plus one (0 is an empty slot of the run record), a
trigger's code its position in :data:`TRIGGERS` plus one (0: none, the charge misfire). The
scenario layer takes the names from here, the plant the codes.

Plain Python, no numpy and no numba, so that the scenario schema validates its faults without
loading the compiled physics; :mod:`refloat.physics.faults` (the equations, docs/PHYSICS.md
section 18) re-exports it.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "MAX_FAULTS", "FAULT_KINDS", "FAULT_CODES", "TRIGGERS", "TRIGGER_CODES", "BAG_KINDS", "VALVE_KINDS",
    "CHARGE_KINDS", "UNTRIGGERED_KINDS", "FAULT_SPECS", "FAULT_SPEC", "FAULT_CLASS_TITLES", "FAULT_CLASS_KINDS",
    "FaultSpec", "SizeField",
    "BAG_LEAK", "BAG_TEAR", "SLING_PARTS", "VALVE_STUCK", "VALVE_FAIL_OPEN", "VALVE_FAIL_CLOSED", "VALVE_SLOW",
    "COMPRESSOR_TRIP", "INJECTOR_BLOCKED", "CHARGE_MISFIRE", "DEPTH_BIAS", "DEPTH_DRIFT", "DEPTH_DROPOUT",
    "DEPTH_SPIKES", "PITCH_FROZEN", "PITCH_BIAS", "CURRENT_GUST", "CONTROL_LOSS",
    "TRIGGER_NONE", "TRIGGER_TIME", "TRIGGER_DEPTH", "TRIGGER_BREAKOUT",
]

#: Faults a run holds (slots of the run record) [-].
MAX_FAULTS = 8

#: The fault classes of docs/PHYSICS.md section 18, in order: id -> title.
FAULT_CLASS_TITLES = {
    "F1": "bag tear or leak", "F2": "sling or shackle parts", "F3": "purge valves", "F4": "gas supply",
    "F5": "depth sensor", "F6": "pitch sensor", "F7": "current gust", "F8": "control loss",
}


@dataclass(frozen=True)
class SizeField:
    """One size field of a fault kind (a key of its ``[[faults]]`` entry).

    Attributes
    ----------
    name : str
        The key.
    unit : str
        Its unit (``-`` for none).
    bounds : dict
        Its bounds as pydantic ``Field`` arguments (``gt``, ``ge``, ``lt``, ``le``).
    description : str
        Its description in a ``[[faults]]`` entry.
    default : float or None
        Its default; None: required.
    entry_description : str
        Its description in an ``[[uncertainty.faults]]`` entry (given once, by the first kind with the field).
    """

    name: str
    unit: str
    bounds: dict
    description: str
    default: float | None = None
    entry_description: str = ""


@dataclass(frozen=True)
class FaultSpec:
    """One fault kind of the table: everything the scenario, the plant and the battery read of it.

    Attributes
    ----------
    name : str
        The ``kind`` of a ``[[faults]]`` entry.
    model : str
        Name of its scenario model (:mod:`refloat.scenario.faults`).
    fault_class : str
        Its class of docs/PHYSICS.md section 18 (``F1``..``F8``, :data:`FAULT_CLASS_TITLES`).
    doc : str
        What it does (its model's docstring).
    target : str or None
        What it strikes: ``"bag"`` (one bag, required), ``"valve"`` (a purge valve, or every one),
        ``"charge"`` (one gas-generator charge, required), or None.
    timing : str
        ``"lasting"`` (a trigger and a duration), ``"triggered"`` (a trigger, no end) or
        ``"none"`` (no trigger: it holds from the start).
    sizes : tuple of SizeField
        Its size fields.
    battery : tuple of (str, str)
        The battery's default size rule: ``(key of the entry, rule of refloat.plan.faults.battery_rules)``
        for each key the battery sets besides the target and the trigger.
    """

    name: str
    model: str
    fault_class: str
    doc: str
    target: str | None = None
    timing: str = "lasting"
    sizes: tuple = ()
    battery: tuple = ()


_FACTOR_ENTRY = "Slow-down (valve_slow, > 1) or C_d factor (injector_blocked, (0, 1]) [-]."

#: Every fault kind, in the order of its code (code = index + 1; 0 = an empty slot).
FAULT_SPECS = (
    FaultSpec("bag_leak", "BagLeak", "F1", "F1: a leak of area ``area_m2`` in the envelope at the bag's top.", "bag",
              sizes=(SizeField("area_m2", "m^2", {"gt": 0, "le": 10.0}, "Leak area A_t [m^2] (a leak: cm^2).",
                               entry_description="Leak area (bag_leak) [m^2]."),),
              battery=(("area_m2", "leak_area_m2"),)),
    FaultSpec("bag_tear", "BagTear", "F1", "F1: the envelope tears open at the top over the bag's plan (mouth) area; "
              "a closed bag becomes open.", "bag"),
    FaultSpec("sling_parts", "SlingParts", "F2", "F2: the bag's sling or shackle parts; the bag leaves with its gas.",
              "bag", timing="triggered"),
    FaultSpec("valve_stuck", "ValveStuck", "F3", "F3: the purge valve sticks at its opening at the trigger.", "valve"),
    FaultSpec("valve_fail_open", "ValveFailOpen", "F3", "F3: the purge valve fails open (to 1 through its actuator).",
              "valve"),
    FaultSpec("valve_fail_closed", "ValveFailClosed", "F3",
              "F3: the purge valve fails closed (to 0 through its actuator).", "valve"),
    FaultSpec("valve_slow", "ValveSlow", "F3",
              "F3: the purge valve's actuator is slow: time constant and stroke time x ``factor``.", "valve",
              sizes=(SizeField("factor", "-", {"gt": 1, "le": 1000},
                               "Slow-down factor of the time constant and stroke time [-].",
                               entry_description=_FACTOR_ENTRY),),
              battery=(("factor", "valve_slow_factor"),)),
    FaultSpec("compressor_trip", "CompressorTrip", "F4",
              "F4: the compressor trips: no inflow from the reservoir (charges still burn into it)."),
    FaultSpec("injector_blocked", "InjectorBlocked", "F4",
              "F4: the injector is partly blocked: its discharge coefficient x ``factor``.",
              sizes=(SizeField("factor", "-", {"gt": 0, "le": 1}, "Factor on the injector's C_d [-].",
                               entry_description=_FACTOR_ENTRY),),
              battery=(("factor", "injector_factor"),)),
    FaultSpec("charge_misfire", "ChargeMisfire", "F4", "F4: a gas-generator charge never fires (no trigger).",
              "charge", timing="none"),
    FaultSpec("depth_bias", "DepthBias", "F5",
              "F5: the depth sensor reads ``bias_m`` too deep (negative: too shallow).",
              sizes=(SizeField("bias_m", "m", {"ge": -1000, "le": 1000}, "Depth bias b [m].",
                               entry_description="Depth bias (depth_bias) [m]."),),
              battery=(("bias_m", "depth_bias_m"),)),
    FaultSpec("depth_drift", "DepthDrift", "F5", "F5: the depth sensor drifts at ``rate_m_s`` from the fault's start.",
              sizes=(SizeField("rate_m_s", "m/s", {"ge": -10, "le": 10}, "Drift rate of the reading [m/s].",
                               entry_description="Depth drift rate (depth_drift) [m/s]."),),
              battery=(("rate_m_s", "depth_drift_m_s"),)),
    FaultSpec("depth_dropout", "DepthDropout", "F5",
              "F5: the depth sensor delivers no samples; the controller holds its last command.",
              battery=(("duration_s", "dropout_s"),)),
    FaultSpec("depth_spikes", "DepthSpikes", "F5",
              "F5: spikes of +/- ``spike_m`` in a sample with probability ``probability``.",
              sizes=(SizeField("spike_m", "m", {"gt": 0, "le": 1000}, "Spike size s [m].",
                               entry_description="Spike size (depth_spikes) [m]."),
                     SizeField("probability", "-", {"gt": 0, "le": 1}, "Probability p of a spike per sample [-].",
                               entry_description="Probability of a spike per sample (depth_spikes; 'probability' "
                                                 "in [[faults]]) [-].")),
              battery=(("spike_m", "depth_spike_m"), ("probability", "depth_spike_probability"))),
    FaultSpec("pitch_frozen", "PitchFrozen", "F6",
              "F6: the pitch sensor freezes: pitch and pitch rate read their values at the fault's start."),
    FaultSpec("pitch_bias", "PitchBias", "F6", "F6: the pitch sensor reads ``bias_deg`` too far bow-up (negative: bow-down).",
              sizes=(SizeField("bias_deg", "deg", {"ge": -90, "le": 90}, "Pitch bias [deg].",
                               entry_description="Pitch bias (pitch_bias) [deg]."),),
              battery=(("bias_deg", "pitch_bias_deg"),)),
    FaultSpec("current_gust", "CurrentGust", "F7",
              "F7: a current gust, a step (``ramp_s = 0``) or a linear ramp of ``delta_m_s`` added to the current speed.",
              sizes=(SizeField("delta_m_s", "m/s", {"gt": 0, "le": 5}, "Added current speed Delta U [m/s].",
                               entry_description="Added current speed (current_gust) [m/s]."),
                     SizeField("ramp_s", "s", {"ge": 0}, "Ramp time to the full gust, 0 = a step [s].", default=0.0,
                               entry_description="Ramp time of the gust (current_gust) [s].")),
              battery=(("delta_m_s", "gust_delta_m_s"), ("ramp_s", "gust_ramp_s"), ("duration_s", "gust_duration_s"))),
    FaultSpec("control_loss", "ControlLoss", "F8",
              "F8: control is lost: every command frozen (valves hold, inflow stops).",
              battery=(("duration_s", "control_loss_s"),)),
)
#: Every fault kind, in the order of its code (code = index + 1; 0 = an empty slot).
FAULT_KINDS = tuple(spec.name for spec in FAULT_SPECS)
#: The table's entry of each kind.
FAULT_SPEC = {spec.name: spec for spec in FAULT_SPECS}
#: The kinds of each class, in the order of :data:`FAULT_CLASS_TITLES`.
FAULT_CLASS_KINDS = {cls: tuple(s.name for s in FAULT_SPECS if s.fault_class == cls) for cls in FAULT_CLASS_TITLES}
#: Code of each kind name [-].
FAULT_CODES = {name: code + 1 for code, name in enumerate(FAULT_KINDS)}
(BAG_LEAK, BAG_TEAR, SLING_PARTS, VALVE_STUCK, VALVE_FAIL_OPEN, VALVE_FAIL_CLOSED, VALVE_SLOW, COMPRESSOR_TRIP,
 INJECTOR_BLOCKED, CHARGE_MISFIRE, DEPTH_BIAS, DEPTH_DRIFT, DEPTH_DROPOUT, DEPTH_SPIKES, PITCH_FROZEN, PITCH_BIAS,
 CURRENT_GUST, CONTROL_LOSS) = range(1, len(FAULT_KINDS) + 1)
#: Kinds that act on one bag (its 1-based index required in the scenario).
BAG_KINDS = tuple(s.name for s in FAULT_SPECS if s.target == "bag")
#: Kinds that act on a purge valve (one bag's, or every valve when the bag is omitted).
VALVE_KINDS = tuple(s.name for s in FAULT_SPECS if s.target == "valve")
#: Kinds that act on one gas-generator charge (its 1-based index required in the scenario).
CHARGE_KINDS = tuple(s.name for s in FAULT_SPECS if s.target == "charge")
#: Kinds without a trigger (they hold from the start).
UNTRIGGERED_KINDS = tuple(s.name for s in FAULT_SPECS if s.timing == "none")

#: Trigger keys of a scenario fault, in the order of their code (code = index + 1; 0 = none).
TRIGGERS = ("at_s", "at_depth_m", "on")
#: Code of each trigger key [-].
TRIGGER_CODES = {name: code + 1 for code, name in enumerate(TRIGGERS)}
TRIGGER_NONE, TRIGGER_TIME, TRIGGER_DEPTH, TRIGGER_BREAKOUT = range(len(TRIGGERS) + 1)
