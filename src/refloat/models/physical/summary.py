"""What a physical-mode run adds to its summary: the gas budget and where the gas went (G7, A1-A3), the surface
phase (W4) and what its faults did (F1-F8)."""

from __future__ import annotations

import math

import numpy as np

from refloat.models.physical.state import N_FIXED
from refloat.physics.faults import CHARGE_MISFIRE, FAULT_KINDS
from refloat.physics.supply import generator_mass_released

__all__ = ["gas_balance", "physical_metrics", "fault_metrics", "LANDED_BACK", "SURFACE_KEYS"]

#: Termination reasons of a run that ended back on the seabed after breakout.
LANDED_BACK = ("resank", "resettled")
#: The surface-phase keys of a physical summary and their column types in a run table (W4).
SURFACE_KEYS = {"broached": "bool", "resank": "bool", "impact_speed_m_s": "float", "impact_limit_exceeded": "bool",
                "time_at_surface_s": "float", "gas_vented_surface_kg": "float"}


def gas_balance(first, last, n_bags, names):
    """Gas mass balance over a run [kg]: what came in minus where it went (G7 mass balance).

    change of (injected) - change of (in bags + purged + spilled + relieved + vented at the
    surface by capsized bags + lost to faults); zero to round-off when no path creates or
    destroys gas.

    Parameters
    ----------
    first, last : numpy.ndarray
        States at the start and the end, shape (n_runs, n_states).
    n_bags : int
        Number of bags.
    names : sequence of str
        State names (``gas_lost`` and every ``fault_lost_k`` are counted when the state has them).

    Returns
    -------
    error : numpy.ndarray
        Balance error per run [kg].
    scale : numpy.ndarray
        Gas that took part, initial in bags + injected [kg] (for a relative error).
    """
    def col(name):
        k = names.index(name)
        return last[:, k] - first[:, k]

    ms = slice(N_FIXED, N_FIXED + n_bags)
    out = col("gas_purged") + col("gas_spilled") + col("gas_relieved") + col("gas_vented_surface")
    if "gas_lost" in names:
        out = out + col("gas_lost")
    for name in names:
        if name.startswith("fault_lost_"):  # gas through tears and with parted bags (F1, F2)
            out = out + col(name)
    stored = last[:, ms].sum(axis=1) - first[:, ms].sum(axis=1)
    injected = col("gas_injected")
    return injected - stored - out, first[:, ms].sum(axis=1) + np.abs(injected)


def physical_metrics(result, P, n_bags, impact_limit_m_s=math.inf):
    """Physical-mode summary additions, one dict per run (W4 for the surface phase).

    Parameters
    ----------
    result : refloat.solvers.trajectory.SimulationResult
        The batch's trajectory.
    P : numpy.ndarray
        Run records (:data:`refloat.models.physical.params.RUN`), shape (n_runs,).
    n_bags : int
        Number of bags.
    impact_limit_m_s : float
        Landing speed above which ``impact_limit_exceeded`` is set [m/s]
        (``simulation.impact_speed_limit_m_s``).

    Returns
    -------
    list of dict
        The surface phase: ``broached`` (a bag top or the hull reached z = 0), ``resank`` (back
        on the seabed after breakout, broached or not: ended ``resank`` or ``resettled``),
        ``impact_speed_m_s`` (descent speed at the first landing back after breakout; NaN if it
        never landed back), ``impact_limit_exceeded``, ``time_at_surface_s`` (time with a part
        at or above the surface), ``gas_vented_surface_kg`` (vented by capsized bags). The gas:
        ``gas_injected_kg``, ``gas_vented_kg`` (purged + spilled + relieved + vented at the
        surface), ``gas_purged_kg``,
        ``gas_spilled_kg`` (open-bag mouths), ``gas_relieved_kg`` (closed-bag relief valves),
        ``gas_balance_error_kg`` (:func:`gas_balance`), ``gas_remaining_kg`` (reservoir plus
        unburnt charges, a misfired one whole), ``gas_in_bags_kg``, ``max_bag_fill_fraction``,
        ``horizontal_drift_m`` (x_n at the end); the faults (:func:`fault_metrics`).
    """
    names = result.state_names
    final = result.states[:, -1, :]
    balance, _ = gas_balance(result.states[:, 0, :], final, n_bags, names)
    # unburnt charges: the A3 mass not yet released at each run's end
    released = generator_mass_released(result.end_time[:, None], P["charge_fire"], P["charge_burn"], P["charge_mass"])
    left = (P["charge_mass"] - np.where(_misfired(P), 0.0, released)).sum(axis=1)
    faults = fault_metrics(result, P)
    out = []
    for i in range(result.n_runs):
        value = {name: float(final[i, names.index(name)]) for name in
                 ("gas_injected", "gas_purged", "gas_spilled", "gas_relieved", "supply_mass", "max_fill", "drift",
                  "broached", "impact_speed", "time_at_surface", "gas_vented_surface")}
        landed = str(result.termination_reason[i]) in LANDED_BACK
        # the state holds the descent speed (>= 0) once the hull has landed back, a negative
        # marker while it is off the seabed, 0 before it left it
        speed = value["impact_speed"]
        impact = speed if speed > 0.0 or (speed == 0.0 and landed) else math.nan
        out.append({
            "broached": value["broached"] > 0.5,
            "resank": landed,
            "impact_speed_m_s": impact,
            "impact_limit_exceeded": bool(impact > impact_limit_m_s),
            "time_at_surface_s": value["time_at_surface"],
            "gas_vented_surface_kg": value["gas_vented_surface"],
            "gas_injected_kg": value["gas_injected"],
            "gas_vented_kg": (value["gas_purged"] + value["gas_spilled"] + value["gas_relieved"]
                              + value["gas_vented_surface"]),
            "gas_purged_kg": value["gas_purged"],
            "gas_spilled_kg": value["gas_spilled"],
            "gas_relieved_kg": value["gas_relieved"],
            "gas_balance_error_kg": float(balance[i]),
            "gas_remaining_kg": value["supply_mass"] + float(left[i]),
            "gas_in_bags_kg": float(final[i, N_FIXED:N_FIXED + n_bags].sum()),
            "max_bag_fill_fraction": value["max_fill"],
            "horizontal_drift_m": value["drift"],
            **faults[i],
        })
    return out


def _misfired(P):
    """Which charges a misfire fault names, shape (n_runs, MAX_CHARGES) (F4)."""
    out = np.zeros(P["charge_mass"].shape, dtype=bool)
    for i in range(P.shape[0]):
        for k in range(int(P["n_faults"][i])):
            if P["fault_kind"][i, k] == CHARGE_MISFIRE:
                out[i, P["fault_target"][i, k]] = True
    return out


def fault_metrics(result, P):
    """What each run's faults did, one dict per run (F1-F8).

    Parameters
    ----------
    result : refloat.solvers.trajectory.SimulationResult
        The batch's trajectory (its final state holds the faults' start times and losses).
    P : numpy.ndarray
        Run records, shape (n_runs,).

    Returns
    -------
    list of dict
        ``faults``: one entry per fault of the run (empty slots left out), ``{"kind", "target"
        (1-based bag or charge, None for every valve or no target), "started_s" (None if its
        trigger never fired, or it would have started after the run ended), "gas_lost_kg"}``;
        ``gas_lost_faults_kg`` their sum [kg]; ``sensor_dropouts`` depth samples lost [-].
    """
    names = result.state_names
    final = result.states[:, -1, :]
    out = []
    for i in range(result.n_runs):
        entries = []
        for k in range(int(P["n_faults"][i])):
            code = int(P["fault_kind"][i, k])
            if code == 0:
                continue
            start = float(final[i, names.index(f"fault_start_{k + 1}")])
            target = int(P["fault_target"][i, k])
            entries.append({
                "kind": FAULT_KINDS[code - 1],
                "target": target + 1 if target >= 0 else None,
                "started_s": start if start <= float(result.end_time[i]) else None,
                "gas_lost_kg": float(final[i, names.index(f"fault_lost_{k + 1}")]),
            })
        out.append({"faults": entries, "gas_lost_faults_kg": float(sum(e["gas_lost_kg"] for e in entries)),
                    "sensor_dropouts": int(final[i, names.index("sensor_dropouts")])})
    return out
