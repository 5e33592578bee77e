"""The ``[[faults]]`` of a scenario (docs/PHYSICS.md section 18, F1-F8): one model per fault kind.

Each entry names its ``kind`` (the names of :data:`refloat.physics.fault_table.FAULT_KINDS`) and
carries only the keys that kind uses; any other key is rejected. A fault starts at a time
(``at_s``), at the first upward crossing of a depth of the hull's origin (``at_depth_m``) or at
the breakout (``on = "breakout"``) — exactly one of them — plus ``delay_s``, and lasts
``duration_s`` (default: to the end of the run). A charge misfire has no trigger: that charge
never fires. A parted sling does not mend, so it has no duration.

Bag and charge indices are 1-based, as a lift plan numbers them. Whether they exist, and the
physical mode that faults need, are checked with the whole scenario
(:func:`fault_problems`, called by :class:`refloat.scenario.schema.Scenario`).

>>> from refloat.scenario.faults import BagLeak
>>> BagLeak(kind="bag_leak", bag=2, at_s=600.0, area_m2=1e-3).trigger
'at_s'
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, create_model, model_validator

from refloat.physics.fault_table import BAG_KINDS, CHARGE_KINDS, FAULT_SPECS, MAX_FAULTS, TRIGGERS, VALVE_KINDS

__all__ = [
    "Fault", "FAULT_MODELS", "BagLeak", "BagTear", "SlingParts", "ValveStuck", "ValveFailOpen", "ValveFailClosed",
    "ValveSlow", "CompressorTrip", "InjectorBlocked", "ChargeMisfire", "DepthBias", "DepthDrift", "DepthDropout",
    "DepthSpikes", "PitchFrozen", "PitchBias", "CurrentGust", "ControlLoss", "fault_problems",
]

PAPER_REFUSAL = ("faults: faults are modelled in physical mode only (paper mode has lumped bags and ideal "
                 "actuators); set mode = \"physical\" or remove [[faults]]")


class _Fault(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True, allow_inf_nan=False)

    kind: str  # each kind's model narrows it to its name (declared here so that it comes first)

    @property
    def trigger(self):
        """The trigger key given (``at_s``, ``at_depth_m``, ``on``), or ``""`` for none."""
        return ""


class _Triggered(_Fault):
    at_s: float | None = Field(None, ge=0, description="Trigger: start at this time [s].")
    at_depth_m: float | None = Field(None, ge=0, description="Trigger: start when the hull's origin first rises to this true depth [m].")
    on: Literal["breakout"] | None = Field(None, description="Trigger: start at the event named (the breakout).")
    delay_s: float = Field(0.0, ge=0, description="Delay after the trigger [s].")

    @property
    def trigger(self):
        return next(name for name in TRIGGERS if getattr(self, name) is not None)

    @model_validator(mode="after")
    def _one_trigger(self):
        given = [name for name in TRIGGERS if getattr(self, name) is not None]
        if len(given) != 1:
            what = "none" if not given else " and ".join(given)
            raise ValueError(f"a {self.kind} fault needs exactly one trigger of at_s, at_depth_m, on = \"breakout\" "
                             f"(got {what}); give one")
        return self


class _Lasting(_Triggered):
    duration_s: float = Field(math.inf, gt=0, allow_inf_nan=True, description="How long the fault lasts [s]; default (inf): to the end of the run.")


class _OnBag(_Fault):
    bag: int = Field(ge=1, description="The bag (1-based, in the order of the plan).")


class _OnValve(_Fault):
    bag: int | None = Field(None, ge=1, description="The bag whose purge valve fails (1-based); omitted: every purge valve.")


class _OnCharge(_Fault):
    charge: int = Field(ge=1, description="The charge (1-based, in the order of physical.supply.charges).")


#: The base of each timing and each target of the fault table (refloat.physics.fault_table.FaultSpec).
_TIMING_BASES = {"lasting": _Lasting, "triggered": _Triggered, "none": _Fault}
_TARGET_BASES = {"bag": _OnBag, "valve": _OnValve, "charge": _OnCharge, None: None}


def _model(spec):
    """The ``[[faults]]`` model of one kind of the fault table: its timing and target bases, its sizes."""
    timing, target = _TIMING_BASES[spec.timing], _TARGET_BASES[spec.target]
    bases = tuple(b for b in (timing, target) if b is not None and not (b is _Fault and target is not None))
    sizes = {f.name: (float, Field(... if f.default is None else f.default, **f.bounds, description=f.description))
             for f in spec.sizes}
    return create_model(spec.model, __base__=bases, __module__=__name__, __doc__=spec.doc,
                        kind=(Literal[spec.name], ...), **sizes)


#: The model of each kind, in the order of FAULT_KINDS (made from the fault table, refloat.physics.fault_table).
FAULT_MODELS = tuple(_model(spec) for spec in FAULT_SPECS)
(BagLeak, BagTear, SlingParts, ValveStuck, ValveFailOpen, ValveFailClosed, ValveSlow, CompressorTrip,
 InjectorBlocked, ChargeMisfire, DepthBias, DepthDrift, DepthDropout, DepthSpikes, PitchFrozen,
 PitchBias, CurrentGust, ControlLoss) = FAULT_MODELS[:18]  # the built-in kinds by name

#: One ``[[faults]]`` entry: the model its ``kind`` names.
Fault = Annotated[Union[FAULT_MODELS], Field(discriminator="kind")]


def fault_problems(faults, mode, n_bags, n_charges, water_depth=math.inf):
    """What is wrong with a scenario's faults as a whole, one line each (empty: nothing).

    Parameters
    ----------
    faults : list of Fault
        The ``[[faults]]`` entries.
    mode : str
        ``"paper"`` or ``"physical"``.
    n_bags : int
        Bags of the plan [-].
    n_charges : int
        Gas-generator charges of the supply [-].
    water_depth : float
        Depth of the seabed [m] (an ``at_depth_m`` trigger must lie above it).

    Returns
    -------
    list of str
    """
    if not faults:
        return []
    if mode != "physical":
        return [PAPER_REFUSAL]
    problems = []
    if len(faults) > MAX_FAULTS:
        problems.append(f"faults: {len(faults)} faults; at most {MAX_FAULTS} can be combined in one run, "
                        "split them over several runs")
    for i, f in enumerate(faults):
        bag = getattr(f, "bag", None)
        if (f.kind in BAG_KINDS or f.kind in VALVE_KINDS) and bag is not None and bag > n_bags:
            problems.append(f"faults.{i}.bag: bag {bag} does not exist (the plan has {n_bags} bags, "
                            f"numbered 1-{n_bags})")
        at_depth = getattr(f, "at_depth_m", None)
        if at_depth is not None and at_depth >= water_depth:
            problems.append(f"faults.{i}.at_depth_m: {at_depth:g} m is not above the seabed (site.water_depth_m = "
                            f"{water_depth:g} m); give a shallower depth, or on = \"breakout\" for the breakout")
        if f.kind in CHARGE_KINDS and f.charge > n_charges:
            have = f"{n_charges} charges, numbered 1-{n_charges}" if n_charges else "no charges"
            problems.append(f"faults.{i}.charge: charge {f.charge} does not exist (physical.supply.charges has "
                            f"{have})")
    return problems
