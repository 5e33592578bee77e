"""Named state, workspace and signal layout of the physical-mode plant, defined once.

State of one run, 1-D float64, N = number of bags:

=========  ================  ===================================================  ========
index      name              meaning                                              unit
=========  ================  ===================================================  ========
0          depth             depth of the origin CO, z_n                          m
1          drift             horizontal position x_n                              m
2          theta             pitch, bow-up positive                               rad
3          w                 body heave velocity, positive down                   m/s
4          q                 pitch rate                                           rad/s
5          volume            total gas volume (refreshed after each step)         m^3
6          attached          1 while held by the seabed                           -
7          u                 body surge velocity (0 unless hull.surge)            m/s
8          xi                breakout progress (S2), breakout at 1                -
9          supply_mass       gas left in the reservoir m_s                        kg
10         uplift_breakout   net uplift at breakout S(t_b) (S4)                   N
11         gas_injected      cumulative mass injected into the bags               kg
12         gas_purged        cumulative mass vented through the purge valves      kg
13         gas_spilled       cumulative mass spilled at open-bag mouths (G5)      kg
14         max_fill          running maximum of V_j / V_max,j over the bags       -
15         current_speed     current speed V_c (E1)                               m/s
16         current_dir       current direction beta (E1)                          rad
17         gas_relieved      cumulative mass vented by closed-bag relief valves   kg
18..       mass_j            gas mass in bag j, j = 1..N                          kg
18+N..     valve_j           purge-valve opening of bag j                         -
last       t_breakout        breakout time, +inf while attached                   s
=========  ================  ===================================================  ========

The workspace of a run (1-D float64) holds the pressure sensor's memory (its held depth, the
filtered ascent rate and the time of the last sample) followed by per-bag scratch rows that
the plant functions share within one call (bag-top depth, temperature, volume, pressure,
density, gas-column height and the gas flows); nothing in the scratch rows outlives a call.
"""

from __future__ import annotations

from refloat._jit import jitable

__all__ = [
    "DEPTH", "DRIFT", "THETA", "W", "Q", "VOLUME", "ATTACHED", "U", "XI", "SUPPLY", "S_BREAK", "INJECTED",
    "PURGED", "SPILLED", "MAX_FILL", "CUR_SPEED", "CUR_DIR", "RELIEVED", "N_FIXED", "FIXED_NAMES", "mass_index",
    "valve_index", "breakout_index", "n_states", "n_finite", "state_names", "WS_DEPTH", "WS_RATE", "WS_LAST",
    "WS_BAGS", "BAG_ROWS", "R_DTOP", "R_TEMP", "R_VOL", "R_PRES", "R_RHOG", "R_HEIGHT", "R_INFLOW", "R_PURGE",
    "R_RELIEF", "R_SPILL", "workspace_size", "SIGNAL_NAMES", "WATCH_NAMES",
]

(DEPTH, DRIFT, THETA, W, Q, VOLUME, ATTACHED, U, XI, SUPPLY, S_BREAK, INJECTED, PURGED, SPILLED, MAX_FILL,
 CUR_SPEED, CUR_DIR, RELIEVED) = range(18)
#: Number of states that do not depend on the number of bags.
N_FIXED = 18
FIXED_NAMES = ("depth", "drift", "theta", "w", "q", "volume", "attached", "u", "xi", "supply_mass",
               "uplift_breakout", "gas_injected", "gas_purged", "gas_spilled", "max_fill", "current_speed",
               "current_dir", "gas_relieved")


@jitable
def mass_index(j):
    """State index of the gas mass of bag j (0-based)."""
    return N_FIXED + j


@jitable
def valve_index(j, n_bags):
    """State index of the purge-valve opening of bag j (0-based)."""
    return N_FIXED + n_bags + j


@jitable
def breakout_index(n_bags):
    """State index of the breakout time."""
    return N_FIXED + 2 * n_bags


def n_states(n_bags):
    """Length of the state for ``n_bags`` bags."""
    return N_FIXED + 2 * n_bags + 1


def n_finite(n_bags):
    """Leading states that must stay finite (all but the breakout time, +inf until breakout)."""
    return N_FIXED + 2 * n_bags


def state_names(n_bags):
    """Column names of the state for ``n_bags`` bags."""
    return (FIXED_NAMES + tuple(f"mass_{j + 1}" for j in range(n_bags))
            + tuple(f"valve_{j + 1}" for j in range(n_bags)) + ("t_breakout",))


# workspace: the sensor's memory, then per-bag rows of scratch
WS_DEPTH, WS_RATE, WS_LAST = 0, 1, 2
#: Offset of the first per-bag scratch row.
WS_BAGS = 3
(R_DTOP, R_TEMP, R_VOL, R_PRES, R_RHOG, R_HEIGHT, R_INFLOW, R_PURGE, R_RELIEF, R_SPILL) = range(10)
BAG_ROWS = 10


def workspace_size(n_bags):
    """Length of a run's workspace for ``n_bags`` bags."""
    return WS_BAGS + BAG_ROWS * n_bags


#: The model's logged signals: realised gas flows into and out of the bags at local pressure [m^3/s].
SIGNAL_NAMES = ("fill_rate", "purge_rate")
#: What the plant's ``watch`` reports for the running maxima.
WATCH_NAMES = ("ascent_rate", "abs_theta", "abs_q", "minus_depth")
