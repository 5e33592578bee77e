"""What a physical-mode run adds to its summary: the gas budget and where the gas went (G7, A1-A3), the surface phase (W4)."""

from __future__ import annotations

import math

import numpy as np

from refloat.models.physical.state import N_FIXED
from refloat.physics.supply import generator_mass_released

__all__ = ["gas_balance", "physical_metrics", "LANDED_BACK", "SURFACE_KEYS"]

#: Termination reasons of a run that ended back on the seabed after breakout.
LANDED_BACK = ("resank", "resettled")
#: The surface-phase keys of a physical summary and their column types in a run table (W4).
SURFACE_KEYS = {"broached": "bool", "resank": "bool", "impact_speed_m_s": "float", "impact_limit_exceeded": "bool",
                "time_at_surface_s": "float", "gas_vented_surface_kg": "float"}


def gas_balance(first, last, n_bags, names):
    """Gas mass balance over a run [kg]: what came in minus where it went (G7 mass balance).

    change of (injected) - change of (in bags + purged + spilled + relieved + vented at the
    surface by capsized bags + lost); zero to round-off when no path creates or destroys gas.

    Parameters
    ----------
    first, last : numpy.ndarray
        States at the start and the end, shape (n_runs, n_states).
    n_bags : int
        Number of bags.
    names : sequence of str
        State names (``gas_lost`` is counted when the state has it).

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
        unburnt charges), ``gas_in_bags_kg``, ``max_bag_fill_fraction``, ``horizontal_drift_m``
        (x_n at the end).
    """
    names = result.state_names
    final = result.states[:, -1, :]
    balance, _ = gas_balance(result.states[:, 0, :], final, n_bags, names)
    # unburnt charges: the A3 mass not yet released at each run's end
    left = (P["charge_mass"] - generator_mass_released(result.end_time[:, None], P["charge_fire"], P["charge_burn"],
                                                        P["charge_mass"])).sum(axis=1)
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
        })
    return out
