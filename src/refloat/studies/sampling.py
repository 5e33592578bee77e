"""Sampling a scenario's ``[uncertainty]`` table, and the scenarios a study runs.

The table itself (the distributions and their checks) is :mod:`refloat.scenario.uncertainty`;
this module draws from it and makes the scenarios a study simulates, each through
:meth:`refloat.scenario.schema.Scenario.with_values` (the one dotted-path setter):

* :func:`run_plant`: one run's plant, the design with that run's samples set;
* :func:`sweep_design`: one sweep point's design, the base scenario with the point set.

Sampling is by inverse CDF. The uniform deviate of parameter ``path`` in a run with seed
``s`` comes from ``numpy.random.SeedSequence([STREAM_TAG, s, crc32(path)])``, so a
sample depends only on the run's seed and the parameter's path: adding or removing
another uncertain parameter does not change it, nor does the order of the table.
"""

from __future__ import annotations

import zlib

import numpy as np

from refloat.errors import ScenarioError
from refloat.models import modes
from refloat.scenario import Scenario, numeric_paths

__all__ = ["STREAM_TAG", "uniform_deviates", "sample_values", "active_table", "run_plant", "sweep_design"]

#: First entropy word of every parameter-sampling stream (keeps them apart from the
#: engine's own streams, which are seeded with the run seed alone).
STREAM_TAG = 0x4D43_5041  # "MCPA"


def uniform_deviates(seeds, path):
    """Uniform deviates in (0, 1), one per run seed, for parameter ``path``.

    Parameters
    ----------
    seeds : sequence of int
        Run seeds.
    path : str
        Dotted path of the parameter.

    Returns
    -------
    numpy.ndarray
        Shape ``(len(seeds),)``; from ``SeedSequence([STREAM_TAG, seed, crc32(path)])``.
    """
    key = zlib.crc32(path.encode("utf-8"))
    words = np.array([np.random.SeedSequence([STREAM_TAG, int(s), key]).generate_state(1, np.uint64)[0] for s in seeds], dtype=np.uint64)
    # the top 53 bits, centred in their interval: never exactly 0 or 1
    return ((words >> np.uint64(11)).astype(np.float64) + 0.5) / 2.0**53


def sample_values(table, seeds):
    """Sampled values of every uncertain parameter for each run seed.

    Parameters
    ----------
    table : dict
        ``{dotted_path: Distribution}`` (a scenario's ``uncertainty``).
    seeds : sequence of int
        Run seeds.

    Returns
    -------
    dict
        ``{path: numpy.ndarray of shape (len(seeds),)}``, paths sorted.
    """
    return {path: np.asarray(table[path].ppf(uniform_deviates(seeds, path)), dtype=float) for path in sorted(table)}


def active_table(table, mode, scenario=None, controller=None):
    """Entries of an uncertainty table that act in ``mode``, and the ignored paths.

    Which fields a mode reads is the one table of :mod:`refloat.models.modes` (``physical.*``
    in paper mode, ``actuators.max_purge_rate_m3_s`` in physical mode, ...): entries the
    run would not read are left out (and listed as ignored) rather than sampled to no
    effect. With ``scenario`` the conditional entries count too (an override that
    replaces a field, the controller that uses it).

    Parameters
    ----------
    table : dict
        ``{dotted_path: Distribution}``.
    mode : str
        ``paper`` or ``physical``.
    scenario : refloat.scenario.schema.Scenario, optional
        The nominal scenario (for the conditional entries).
    controller : str, optional
        Controller override.

    Returns
    -------
    tuple
        ``(active table, sorted list of ignored paths)``.
    """
    if scenario is None:
        ignored = {p for p in table if modes.never_read_reason(p, mode) is not None}
    else:
        ignored = set(modes.ignored_fields(scenario, mode, controller, paths=table))
    return {p: d for p, d in table.items() if p not in ignored}, sorted(ignored)


def run_plant(design, values, run=None, faults=()):
    """The plant of one run: ``design`` with the run's sampled ``values`` and drawn ``faults`` set, its uncertainty emptied.

    Parameters
    ----------
    design : refloat.scenario.schema.Scenario
        Nominal scenario (the controller is designed on it).
    values : dict
        ``{dotted_path: number}``; an integer field's value is taken as the integer it holds.
    run : int, optional
        Run number, named in error messages.
    faults : sequence of dict, optional
        The run's drawn faults as ``[[faults]]`` entries
        (:func:`refloat.studies.fault_sampling.draw_faults`), added after the design's own.

    Returns
    -------
    refloat.scenario.schema.Scenario

    Raises
    ------
    refloat.errors.ScenarioError
        When the values break a rule of the scenario (never clipped): each line names the
        run, its values and the fix.
    """
    kinds = numeric_paths(Scenario, include_forbidden=True)
    plain = {p: int(round(float(v))) if kinds.get(p, ("float",))[0] == "int" else float(v) for p, v in values.items()}
    changes = dict(plain)
    if faults:
        changes["faults"] = [f.model_dump(exclude_none=True) for f in design.faults] + [dict(f) for f in faults]
    try:
        return design.with_values(changes, keep_uncertainty=False)
    except ScenarioError as exc:
        shown = ", ".join([f"{p} = {v:.6g}" for p, v in plain.items()] +
                          [", ".join(f"{k} = {v}" for k, v in f.items()) for f in faults])
        label = f"run {run}" if run is not None else "sample"
        raise ScenarioError([f"{p} ({label}: {shown}); narrow the distributions so every sample is a valid scenario"
                             for p in exc.problems], design.name) from None


def sweep_design(scenario, point):
    """The design of one sweep point: ``scenario`` with the point's values set (its uncertainty table kept).

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        Base scenario.
    point : dict
        ``{dotted_path: value}``.

    Returns
    -------
    refloat.scenario.schema.Scenario

    Raises
    ------
    refloat.errors.ScenarioError
        When the point breaks a rule of the scenario; each line names the point.
    """
    try:
        return scenario.with_values(point)
    except ScenarioError as exc:
        shown = ", ".join(f"{p}={v}" for p, v in point.items())
        raise ScenarioError([f"{p} (sweep point {shown})" for p in exc.problems], scenario.name) from None
