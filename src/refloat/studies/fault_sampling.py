"""Drawing the faults of a Monte Carlo study: each run's ``[[faults]]`` list from ``[[uncertainty.faults]]``.

For every entry (:class:`refloat.scenario.uncertain_faults.UncertainFault`) and every slot
it can strike (the run itself, each bag or each charge) a run draws

* whether the fault happens: ``u < probability``, ``u`` uniform in (0, 1);
* for a bag kind drawn once per run without ``bag``: the bag, ``floor(u n_bags) + 1``;
* each field given as a distribution (trigger, delay, duration, sizes): by inverse CDF.

Every uniform is :func:`refloat.physics.random.counter_uniform` of the run's key (the
engine's key of the run seed, :func:`refloat.physics.random.seed_keys`), a stream named by
the entry's label and the quantity (:func:`stream_id`) and the slot as the counter. A
draw therefore depends only on the run's seed, the entry's label and the slot: not on the
batch size, the worker count, the order of the entries or the other entries. The streams
are apart from the engine's own (sensor noise 1, current 2) by the tag in their top bits.

The drawn faults of a run become that run plant's ``[[faults]]`` list, after the
scenario's own faults (:func:`refloat.studies.sampling.run_plant`); what was drawn is
recorded in study columns (:func:`fault_columns`) so that the risk table can count them
and the sensitivity analysis rank them.
"""

from __future__ import annotations

import math
import zlib

import numpy as np

from refloat.errors import RefloatError
from refloat.physics.faults import BAG_KINDS, MAX_FAULTS
from refloat.physics.random import counter_uniform, seed_keys
from refloat.scenario.uncertain_faults import entry_labels, plan_counts

__all__ = ["FAULT_STREAM_TAG", "stream_id", "fault_uniforms", "draw_faults", "column_prefix", "check_fault_slots",
           "fault_labels"]

#: Top 32 bits of every fault stream id ("MCFA"): keeps them apart from the engine's streams.
FAULT_STREAM_TAG = 0x4D43_4641


def stream_id(label, quantity):
    """Stream id of one quantity of one entry: ``FAULT_STREAM_TAG << 32 | crc32("label.quantity")`` [-].

    Parameters
    ----------
    label : str
        The entry's label (:func:`refloat.scenario.uncertain_faults.entry_labels`).
    quantity : str
        ``"occurs"``, ``"bag"`` or a field name (``"at_s"``, ``"area_m2"``, ...).

    Returns
    -------
    int
    """
    return (FAULT_STREAM_TAG << 32) | zlib.crc32(f"{label}.{quantity}".encode())


def fault_uniforms(keys, label, quantity, n_slots):
    """Uniforms in (0, 1) of one quantity for every run and slot, shape ``(n_runs, n_slots)`` [-].

    Parameters
    ----------
    keys : numpy.ndarray of uint64
        Run keys (:func:`refloat.physics.random.seed_keys`).
    label, quantity : str
        Entry label and quantity (:func:`stream_id`).
    n_slots : int
        Slots (1, the bags or the charges).

    Returns
    -------
    numpy.ndarray
    """
    keys = np.asarray(keys, dtype=np.uint64)[:, None]
    slots = np.arange(int(n_slots), dtype=np.int64)[None, :]
    return np.asarray(counter_uniform(keys, stream_id(label, quantity), slots), dtype=float).reshape(len(keys), n_slots)


def column_prefix(label):
    """Prefix of an entry's study columns: ``fault.<label>.``."""
    return f"fault.{label}."


def draw_faults(entries, seeds, n_bags, n_charges):
    """The faults each run draws, and the columns that record them.

    Parameters
    ----------
    entries : sequence of refloat.scenario.uncertain_faults.UncertainFault
        The ``[[uncertainty.faults]]`` entries.
    seeds : sequence of int
        Run seeds.
    n_bags, n_charges : int
        Bags and gas-generator charges of the plant.

    Returns
    -------
    faults : list of list of dict
        Per run, the drawn faults as ``[[faults]]`` entries (file layout, 1-based ``bag`` /
        ``charge``), entry by entry, slot by slot.
    columns : dict
        ``{name: numpy.ndarray of float}``: per entry ``fault.<label>.count`` (faults drawn
        in the run), ``fault.<label>.bag`` / ``.charge`` when the target is drawn, and
        ``fault.<label>.<field>`` for each field given as a distribution. A field's (and
        the target's) value is that of the entry's first drawn fault (lowest slot), NaN
        when the entry drew none (it then had no effect).
    """
    seeds = list(seeds)
    n_runs = len(seeds)
    keys = seed_keys(seeds)
    faults = [[] for _ in range(n_runs)]
    columns = {}
    for entry, label in zip(entries, entry_labels(entries)):
        n_slots = entry.slots(n_bags, n_charges)
        prefix = column_prefix(label)
        occurs = fault_uniforms(keys, label, "occurs", n_slots) < entry.probability
        drawn = {name: np.asarray(dist.ppf(fault_uniforms(keys, label, name, n_slots)), dtype=float)
                 for name, dist in entry.distributions().items()}
        target = None
        if entry.per == "bag":
            target = "bag"
            index = np.broadcast_to(np.arange(1, n_slots + 1), (n_runs, n_slots))
        elif entry.per == "charge":
            target = "charge"
            index = np.broadcast_to(np.arange(1, n_slots + 1), (n_runs, n_slots))
        elif entry.kind in BAG_KINDS and entry.bag is None:
            target = "bag"
            u = fault_uniforms(keys, label, "bag", 1)
            index = np.minimum(np.floor(u * n_bags).astype(np.int64), n_bags - 1) + 1
        else:
            index = None
        count = occurs.sum(axis=1)
        columns[prefix + "count"] = count.astype(float)
        first = np.argmax(occurs, axis=1)  # the lowest drawn slot (0 when none: masked below)
        rows = np.arange(n_runs)
        none = count == 0
        if target is not None:
            columns[prefix + target] = np.where(none, math.nan, index[rows, first].astype(float))
        for name, vals in drawn.items():
            columns[prefix + name] = np.where(none, math.nan, vals[rows, first])
        for i, j in zip(*np.nonzero(occurs)):
            faults[i].append(entry.concrete({name: vals[i, j] for name, vals in drawn.items()},
                                            None if target is None else index[i, j]))
    return faults, columns


def fault_labels(scenario):
    """``{label: entry}`` of a scenario's ``[[uncertainty.faults]]`` (the labels of the study columns)."""
    entries = scenario.uncertain_faults
    return dict(zip(entry_labels(entries), entries))


def check_fault_slots(scenario, where=""):
    """Refuse a study whose runs could draw more faults than a run holds (before anything runs).

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        A study's design (its ``[[faults]]`` and ``[[uncertainty.faults]]``).
    where : str
        Prefix of the message (a sweep point).

    Raises
    ------
    refloat.errors.RefloatError
        When the scenario's own faults plus the most every entry can draw exceed
        :data:`refloat.models.physical.params.MAX_FAULTS`.
    """
    entries = scenario.uncertain_faults
    if not entries:
        return
    n_bags, n_charges = plan_counts(scenario)
    fixed = len(scenario.faults)
    most = fixed + sum(e.slots(n_bags, n_charges) for e in entries)
    if most > MAX_FAULTS:
        parts = [f"{e.slots(n_bags, n_charges)} ({label}, per {e.per})" for label, e in fault_labels(scenario).items()]
        own = f"{fixed} of [[faults]] + " if fixed else ""
        raise RefloatError(f"{where}uncertainty.faults: a run could draw up to {most} faults ({own}{' + '.join(parts)}) "
                           f"but holds at most {MAX_FAULTS}; draw fewer entries per bag (per = 'run' strikes one bag)")
