"""Faults that may happen, for Monte Carlo studies: the ``[[uncertainty.faults]]`` entries.

A scenario's ``[[faults]]`` list says which faults *do* happen in a run; an entry of
``[[uncertainty.faults]]`` says which fault *may* happen, how likely it is and when::

    [[uncertainty.faults]]
    kind = "bag_leak"
    probability = 0.01      # the chance that the fault happens ...
    per = "bag"             # ... to each bag independently ("run": once per run; "charge": per charge)
    area_m2 = 0.0005        # the kind's own fields: a number or a distribution
    at_s = { dist = "uniform", low = 0.0, high = 1500.0 }

The fields of an entry are those of a ``[[faults]]`` entry of the same kind (``bag``,
``charge``, the trigger ``at_s`` / ``at_depth_m`` / ``on``, ``delay_s``, ``duration_s`` and
the size fields), each number optionally replaced by a distribution of
:mod:`refloat.scenario.uncertainty`, plus:

``probability``  the chance the fault happens, in [0, 1]
``per``          ``"run"`` (default): one Bernoulli draw per run; ``"bag"``: one per bag
                 (bag, sling and valve kinds); ``"charge"``: one per gas-generator charge
                 (``charge_misfire``)

``depth_spikes`` takes its per-sample spike probability as ``spike_probability`` here
(``probability`` is the chance that the fault happens at all).

A bag kind drawn once per run (``per = "run"``) without ``bag`` strikes a bag drawn
uniformly; a valve kind without ``bag`` strikes every purge valve, as in ``[[faults]]``.

This module is the schema of the entries and their checks (at load time, one line
each, naming ``uncertainty.faults.<i>.<field>``); drawing them is
:mod:`refloat.studies.fault_sampling`.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, ValidationError, create_model, model_validator

from refloat.physics.fault_table import BAG_KINDS, CHARGE_KINDS, FAULT_KINDS, FAULT_SPECS, VALVE_KINDS
from refloat.scenario.faults import FAULT_MODELS
from refloat.scenario.uncertainty import Distribution, support_problem

__all__ = [
    "UncertainFault",
    "KIND_MODELS",
    "VALUE_FIELDS",
    "SIZE_FIELDS",
    "entry_labels",
    "fault_field_name",
    "entry_field_name",
    "kind_fields",
    "plan_counts",
    "set_fault_entry",
    "check_uncertain_faults",
]

#: Size fields an entry can give (a kind takes those of its [[faults]] model, with
#: ``spike_probability`` for the ``probability`` of depth_spikes).
SIZE_FIELDS = tuple(dict.fromkeys("spike_probability" if f.name == "probability" else f.name
                                  for spec in FAULT_SPECS for f in spec.sizes))
#: The [[faults]] model of each kind.
KIND_MODELS = dict(zip(FAULT_KINDS, FAULT_MODELS))
#: Every field that takes a number or a distribution, in the order draws are recorded.
VALUE_FIELDS = ("at_s", "at_depth_m", "delay_s", "duration_s", *SIZE_FIELDS)


def _value_tag(v):
    return "dist" if isinstance(v, dict | BaseModel) else "number"


#: A number, or a distribution of :mod:`refloat.scenario.uncertainty` (a table): a
#: problem is reported for the one the value is, not for both.
Value = Annotated[
    Union[Annotated[float, Tag("number")], Annotated[Distribution, Tag("dist")]],  # noqa: UP007
    Discriminator(_value_tag),
]


def fault_field_name(name):
    """The ``[[faults]]`` key of entry field ``name`` (``spike_probability`` -> ``probability``)."""
    return "probability" if name == "spike_probability" else name


def entry_field_name(name):
    """The entry field of ``[[faults]]`` key ``name`` (``probability`` -> ``spike_probability``)."""
    return "spike_probability" if name == "probability" else name


def kind_fields(kind):
    """The entry fields a kind takes: its [[faults]] model's, ``probability`` as ``spike_probability``."""
    return {entry_field_name(n) for n in KIND_MODELS[kind].model_fields} - {"kind"}


class _UncertainFault(BaseModel):
    """One ``[[uncertainty.faults]]`` entry: a fault that happens with a probability."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: Literal[FAULT_KINDS] = Field(description="Fault kind, as in [[faults]].")
    probability: float = Field(ge=0.0, le=1.0, allow_inf_nan=False, description="Chance that the fault happens (per run, bag or charge) [-].")
    per: Literal["run", "bag", "charge"] = Field("run", description="One draw per run, per bag or per charge.")
    bag: int | None = Field(None, ge=1, description="1-based bag (per = 'run'); omitted: a bag drawn uniformly (bag kinds) or every valve (valve kinds).")
    charge: int | None = Field(None, ge=1, description="1-based charge (charge_misfire, per = 'run').")
    on: Literal["breakout"] | None = Field(None, description="Trigger at an event.")
    at_s: Value | None = Field(None, description="Trigger time [s].")
    at_depth_m: Value | None = Field(None, description="Trigger depth, first upward crossing [m].")
    delay_s: Value | None = Field(None, description="Delay after the trigger [s].")
    duration_s: Value | None = Field(None, description="Duration [s]; omitted: to the end of the run.")

    @model_validator(mode="after")
    def _shape(self):
        kind = self.kind
        takes = kind_fields(kind)
        for name, v in self.values().items():
            if name not in takes:
                extra = " (a charge that misfires simply never fires)" if kind in CHARGE_KINDS else ""
                raise ValueError(f"{name} is not a field of {kind}{extra}; remove it")
            if isinstance(v, int | float) and (math.isnan(v) or (math.isinf(v) and name != "duration_s")):
                raise ValueError(f"{name} must be a finite number (got {v!r}); only duration_s may be inf")
        if self.on is not None and "on" not in takes:
            raise ValueError(f"on is not a field of {kind}; remove it")
        per = self.per
        if per == "bag" and kind not in BAG_KINDS + VALVE_KINDS:
            raise ValueError(f"per = 'bag' needs a bag or valve kind, and {kind} strikes no bag; use per = 'run'")
        if per == "charge" and kind not in CHARGE_KINDS:
            raise ValueError(f"per = 'charge' is for charge_misfire only; use per = 'run' for {kind}")
        if self.bag is not None and (per != "run" or kind not in BAG_KINDS + VALVE_KINDS):
            why = "per = 'bag' draws every bag" if per == "bag" else f"{kind} does not strike a bag"
            raise ValueError(f"bag is not used: {why}; remove it")
        if self.charge is not None and (per != "run" or kind not in CHARGE_KINDS):
            why = "per = 'charge' draws every charge" if per == "charge" else f"{kind} does not strike a charge"
            raise ValueError(f"charge is not used: {why}; remove it")
        if kind in CHARGE_KINDS and per == "run" and self.charge is None:
            raise ValueError("charge_misfire needs charge (1-based) with per = 'run', or per = 'charge'")
        model = KIND_MODELS[kind]
        for name, dist in self.distributions().items():
            problem = support_problem(dist, model.model_fields[fault_field_name(name)])
            if problem:
                raise ValueError(f"{name}: {problem}".replace(": the field", " is a field that", 1))
        # the rest (a required size, a number out of bounds, the one trigger) as [[faults]]
        # checks it, on the fault with every distribution at its median
        probe = {"kind": kind, **self.concrete({n: float(d.ppf(np.array([0.5]))[0])
                                                for n, d in self.distributions().items()})}
        if kind in BAG_KINDS and "bag" not in probe:
            probe["bag"] = 1
        if kind in CHARGE_KINDS and "charge" not in probe:
            probe["charge"] = 1
        try:
            model.model_validate(probe)
        except ValidationError as exc:
            raise ValueError(_fault_error(exc.errors()[0], kind)) from None
        return self

    def concrete(self, drawn, target=None):
        """The ``[[faults]]`` entry (file layout) of this entry with the ``drawn`` values of its distributions.

        Parameters
        ----------
        drawn : dict
            ``{field: number}`` for each field given as a distribution.
        target : int, optional
            1-based bag (bag kinds) or charge (``charge_misfire``) drawn for it.

        Returns
        -------
        dict
        """
        fault = {"kind": self.kind}
        if target is not None:
            fault["charge" if self.kind in CHARGE_KINDS else "bag"] = int(target)
        elif self.bag is not None:
            fault["bag"] = self.bag
        elif self.charge is not None:
            fault["charge"] = self.charge
        if self.on is not None:
            fault["on"] = self.on
        for name, v in self.values().items():
            fault[fault_field_name(name)] = float(drawn[name]) if name in drawn else float(v)
        return fault

    @property
    def trigger(self):
        """``"at_s"``, ``"at_depth_m"``, ``"on"`` or None (``charge_misfire``)."""
        for name in ("at_s", "at_depth_m", "on"):
            if getattr(self, name) is not None:
                return name
        return None

    def values(self):
        """``{field: number or Distribution}`` of the fields given (triggers, delay, duration, sizes)."""
        return {n: getattr(self, n) for n in VALUE_FIELDS if getattr(self, n) is not None}

    def distributions(self):
        """``{field: Distribution}`` of the fields that vary from run to run."""
        return {n: v for n, v in self.values().items() if not isinstance(v, int | float)}

    def slots(self, n_bags, n_charges):
        """How many faults this entry can draw in one run: 1, the bags or the charges [-]."""
        return {"run": 1, "bag": n_bags, "charge": n_charges}[self.per]


def _entry_sizes():
    """The size fields of an entry, from the fault table: each a number or a distribution, optional."""
    out = {}
    for spec in FAULT_SPECS:
        for f in spec.sizes:
            name = entry_field_name(f.name)
            if name not in out:  # a field shared by several kinds is described by the first
                out[name] = (Value | None, Field(None, description=f.entry_description))
    return out


#: One ``[[uncertainty.faults]]`` entry; its size fields, each for the kinds whose [[faults]] model has it,
#: come from the fault table (refloat.physics.fault_table.FAULT_SPECS).
UncertainFault = create_model("UncertainFault", __base__=_UncertainFault, __module__=__name__,
                              __doc__=_UncertainFault.__doc__, **_entry_sizes())


def entry_labels(entries):
    """Column label of each entry: its kind, numbered (``bag_leak_2``) when a kind repeats.

    The label also keys the entry's random stream, so that adding an entry of another
    kind does not change the draws of this one.

    Parameters
    ----------
    entries : sequence of UncertainFault

    Returns
    -------
    list of str
    """
    kinds = [e.kind for e in entries]
    seen = {}
    out = []
    for kind in kinds:
        seen[kind] = seen.get(kind, 0) + 1
        out.append(kind if kinds.count(kind) == 1 else f"{kind}_{seen[kind]}")
    return out


def _fault_error(err, kind):
    """One error of validating the probe fault, in the entry's words."""
    name = entry_field_name(str(err["loc"][0])) if err["loc"] else kind
    if err["type"] == "missing":
        return f"{kind} needs {name}"
    text = err["msg"][len("Value error, "):] if err["msg"].startswith("Value error, ") else err["msg"].lower()
    got = err.get("input")
    shown = f" (got {got!r})" if isinstance(got, int | float) else ""
    return f"{name} {text}{shown}" if err["loc"] else text


def set_fault_entry(entries, key, value):
    """``entries`` with ``value`` set at ``key``, a dotted path ``faults.<i>.<field>`` into one of them.

    A dict laid over a dict (a distribution's keys) is merged into it, as
    :meth:`refloat.scenario.schema.Scenario.with_values` merges tables.

    Parameters
    ----------
    entries : list of dict or UncertainFault
        The ``[[uncertainty.faults]]`` entries (file layout).
    key : str
        ``faults.<i>.<field>``, the entry counted from 0.
    value : object
        The value (validated with the entry).

    Returns
    -------
    list
        A new list; ``entries`` is unchanged.

    Raises
    ------
    ValueError
        For an index past the entries or a path that does not name one field.
    """
    entries = list(entries) if isinstance(entries, list | tuple) else []
    index, _, name = str(key)[len("faults."):].partition(".")
    if not index.isdigit() or not name or "." in name:
        raise ValueError(f"uncertainty.{key}: name one field of one entry, e.g. uncertainty.faults.0.probability")
    i = int(index)
    if i >= len(entries):
        have = f"entries 0 to {len(entries) - 1}" if entries else "no entries"
        raise ValueError(f"uncertainty.{key}: [[uncertainty.faults]] has {have}; give the whole list to add entries")
    entry = entries[i].model_dump(exclude_none=True) if isinstance(entries[i], BaseModel) else dict(entries[i])
    old = entry.get(name)
    entry[name] = {**old, **value} if isinstance(old, dict) and isinstance(value, dict) else value
    entries[i] = entry
    return entries


def plan_counts(scenario):
    """``(bags, charges)`` of a scenario's physical plant: the explicit ``[[physical.bags]]`` or ``bags.count``."""
    ph = scenario.physical
    return (len(ph.bags) if ph.bags else scenario.bags.count), len(ph.supply.charges)


def check_uncertain_faults(scenario):
    """Problems of a scenario's ``[[uncertainty.faults]]`` entries, one line each (empty when valid).

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        The scenario (its mode, bags and charges).

    Returns
    -------
    list of str
        Each naming ``uncertainty.faults.<i>.<field>`` and the fix.
    """
    entries = scenario.uncertain_faults
    if not entries:
        return []
    if scenario.mode != "physical":
        return ["uncertainty.faults: paper mode has no faults (its lumped bags have no valves, slings, supply or "
                "sensors to fail); remove [[uncertainty.faults]] or set mode = 'physical'"]
    n_bags, n_charges = plan_counts(scenario)
    problems = []
    for i, e in enumerate(entries):
        where = f"uncertainty.faults.{i}"
        if e.bag is not None and e.bag > n_bags:
            problems.append(f"{where}.bag: bag {e.bag} does not exist (the plan has {n_bags} bags); give 1 to {n_bags}")
        if e.charge is not None and e.charge > n_charges:
            have = f"1 to {n_charges}" if n_charges else "none: add [[physical.supply.charges]]"
            problems.append(f"{where}.charge: charge {e.charge} does not exist (charges: {have})")
        if e.per == "charge" and n_charges == 0:
            problems.append(f"{where}.per: the plan has no gas-generator charges to misfire; add "
                            "[[physical.supply.charges]] or remove the entry")
    return problems
