"""The surface phase of the physical plant (docs/PHYSICS.md W1-W4), called from :mod:`refloat.models.physical.plant`.

A physical run that reaches the surface goes on. The bags and the hull give the buoyancy of
their parts under water only (W1, :func:`bag_displacement`, :func:`hull_displacement_fraction`;
the gas law with the pressure clamped at p_atm is :func:`refloat.physics.bags.bag_gas_state`).
An open bag whose top reaches the surface too fast or too tilted capsizes and vents its gas
(W2, :func:`surface_venting`); a closed bag floats and relieves through its relief valve (V7,
with the clamped outside pressure). The vessel then floats, hangs or sinks back (W3), and
:func:`surface_events` keeps the record of it: broached, the time with a part at or above the
surface, the impact speed at the first landing back after breakout (W4 reads them).

ASSUMED choices (docs/physical-mode.md):

* The tilt of a bag at the surface is the hull's pitch |theta|: the bags' gas columns are taken
  vertical for the hydrostatics (G4), but a bag on a short sling turns with the deck it is
  rigged to.
* A capsized bag stays capsized; its remaining gas leaves at m / tau_vent, and the gas the
  supply still sends to it escapes at once through its upturned mouth (counted as vented at the
  surface, like the rest of its gas). Its purge valve, spill and buoyancy follow the same
  equations as before, on what gas is left.
* The impact speed is the vertical speed of the lowest keel corner (x = +/-L/2 on the origin's
  level, the contact points of S6) in the step before it comes back within 1 cm of the seabed
  after breakout, having been off it (the sag of the breakout transient is not a landing).
"""

from __future__ import annotations

import math

from refloat._jit import jitable
from refloat.models.physical.state import (
    ATTACHED, BROACHED, DEPTH, IMPACT, Q, R_DTOP, R_HEIGHT, R_INFLOW, R_VOL, T_SURFACE, THETA, U, W,
    capsized_index, mass_index, scratch_index,
)
from refloat.models.physical.faults import bag_detached, bag_is_open
from refloat.physics.surface import bag_capsizes, capsized_vent_rate, hull_submerged_fraction, submerged_gas_volume

__all__ = [
    "HULL", "attachment_depth_rate", "bag_displacement", "hull_displacement_fraction", "surface_venting",
    "surface_events", "LANDED_M", "OFF_SEABED",
]

#: Surfaced-part code of the hull; bag j (0-based) surfacing is code j + 1.
HULL = 0
#: The lowest keel point within this of the seabed counts as landed [m].
LANDED_M = 0.01
#: ``impact_speed`` while the hull is off the seabed after breakout and has not landed back [m/s]
#: (0 before it first leaves the seabed, the descent speed >= 0 once it has landed back).
OFF_SEABED = -1.0
#: ``ev`` entry of the surfaced part (refloat.solvers.closed_loop.EV_PART).
_EV_PART = 1


@jitable
def attachment_depth_rate(z_rate, q, x_a, z_a, cos_theta, sin_theta):
    """Rate of change of the depth of a body point (x_a, z_a): d/dt (z_n + z_a cos theta - x_a sin theta) (R2) [m/s].

    Parameters
    ----------
    z_rate : float
        Depth rate of the origin, dz_n/dt [m/s].
    q : float
        Pitch rate [rad/s].
    x_a, z_a : float
        Body-frame coordinates of the point (x forward, z down) [m].
    cos_theta, sin_theta : float
        Cosine and sine of the pitch [-].

    Returns
    -------
    float
        Depth rate of the point, positive sinking [m/s].
    """
    return z_rate - q * (x_a * cos_theta + z_a * sin_theta)


@jitable
def bag_displacement(ws, b, j):
    """Gas volume of bag j under the water (W1), after :func:`refloat.models.physical.plant.bag_states` [m^3]."""
    n_b = b.shape[0]
    bj = b[j]
    return submerged_gas_volume(ws[scratch_index(R_VOL, j, n_b)], ws[scratch_index(R_HEIGHT, j, n_b)],
                                ws[scratch_index(R_DTOP, j, n_b)], bj["shape"], bj["diameter"], bj["length"])


@jitable
def hull_displacement_fraction(x, p):
    """Fraction of the hull's displacement under the water (W1): the L x H box around the centre of buoyancy [-]."""
    theta = x[THETA]
    c = math.cos(theta)
    s = math.sin(theta)
    depth_cb = x[DEPTH] + p["z_b"] * c - p["x_b"] * s
    return hull_submerged_fraction(depth_cb, theta, p["length"], p["height"])


@jitable
def surface_venting(x, p, b, ws, dx):
    """Venting of the capsized bags (W2), after the plant's gas flows: takes it off their mass rates in ``dx``.

    Returns
    -------
    float
        Mass flow vented at the surface, m / tau_vent plus the inflow sent to the capsized bags [kg/s].
    """
    n_b = b.shape[0]
    total = 0.0
    for j in range(n_b):
        if x[capsized_index(j, n_b)] > 0.5:
            vent = capsized_vent_rate(x[mass_index(j)], p["tau_vent"]) + ws[scratch_index(R_INFLOW, j, n_b)]
            dx[mass_index(j)] -= vent
            total += vent
    return total


@jitable
def surface_events(t, x, p, b, ws, ev):
    """Broach, time at the surface, capsize and the landing back (W1-W4), in the plant's update after :func:`bag_states`.

    * The first time a bag top (shallowest first) or the hull reaches z = 0, ``broached`` is
      set and ``ev[1]`` names the part (:data:`HULL` or bag j + 1).
    * ``time_at_surface`` grows by the step while a part is at or above the surface.
    * An open bag whose top is at the surface capsizes when it rises faster than
      ``capsize_speed`` or the hull is pitched beyond ``capsize_tilt`` (latched).
    * ``impact_speed`` is 0 until the lowest keel corner leaves the seabed (more than
      :data:`LANDED_M` above it) after breakout, :data:`OFF_SEABED` while it is off, and the
      descent speed of that corner in the step before it comes back within :data:`LANDED_M`.

    Changes ``x`` in place; writes ``ev[1]`` at the first broach only.
    """
    n_b = b.shape[0]
    theta = x[THETA]
    c = math.cos(theta)
    s = math.sin(theta)
    free = 1.0 - x[ATTACHED]
    z_rate = free * (x[W] * c - x[U] * s)
    q = free * x[Q]
    part = -1
    shallowest = math.inf
    for j in range(n_b):
        if bag_detached(t, x, p, n_b, j):  # a bag whose sling parted is no longer the vessel's (F2)
            continue
        d_top = ws[scratch_index(R_DTOP, j, n_b)]
        if d_top <= 0.0:
            if d_top < shallowest:
                part = j + 1
                shallowest = d_top
            bj = b[j]
            k = capsized_index(j, n_b)
            if bag_is_open(b, ws, j) and x[k] < 0.5:  # a closed bag torn open (F1) is an open one
                # the top moves with the attachment point: the bag hangs plumb above it
                rise = -attachment_depth_rate(z_rate, q, bj["x"], bj["z"], c, s)
                if bag_capsizes(d_top, rise, theta, p["capsize_speed"], p["capsize_tilt"]):
                    x[k] = 1.0
    if part < 0 and hull_displacement_fraction(x, p) < 1.0:
        part = HULL
    if part >= 0:
        if x[BROACHED] < 0.5:
            x[BROACHED] = 1.0
            ev[_EV_PART] = part
        if t > 0.0:
            x[T_SURFACE] += p["time_step"]
    # the first landing back after breakout: the lowest keel corner back at the seabed, moving
    # down, after it had left it (the sag of the breakout transient is not a landing). The speed
    # is taken in the step before the contact: within the step the stiff keel contact (S6)
    # would already have braked it.
    if free > 0.0 and x[IMPACT] <= 0.0:
        xk = -0.5 * p["length"] if s >= 0.0 else 0.5 * p["length"]  # the deeper end of the keel
        gap = p["water_depth"] - (x[DEPTH] - xk * s)
        descent = max(attachment_depth_rate(z_rate, q, xk, 0.0, c, s), 0.0)
        if gap > LANDED_M and x[IMPACT] == 0.0:
            x[IMPACT] = OFF_SEABED
        elif gap - descent * p["time_step"] <= LANDED_M and x[IMPACT] == OFF_SEABED:
            x[IMPACT] = descent
