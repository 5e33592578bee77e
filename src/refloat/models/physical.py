"""Physical-mode plant: real bags, real valves, a finite supply and a seabed (docs/PHYSICS.md sections 2-10).

The [V18] controllers act through hardware here. Gas *mass* per bag is a state; the
volume follows from the ideal gas at the hydrostatic pressure of the gas-water
interface, p = p_w(d_top + h(V)) with the bag shape's gas-column height h(V) (G4): open
bags spill when full (G5); closed bags follow the same law while slack and hold V_max at
p = m R T / V_max when full, venting through a relief valve on the top (G4c as refloat
takes it, V7; docs/physical-mode.md says why not the centroid). Gas mass is conserved
to round-off on every path (``gas_balance``). Purge valves on the bag tops pass the compressible
orifice flow (V3-V5) driven by the gas-column overpressure (V2), through a first-order
actuator with a rate limit (V6). Inflation comes from a reservoir through a choked
injector with a finite budget (A1, A2, A4), optionally topped up by gas-generator
charges (A3). The hull is held by the seabed while a breakout progress variable builds
(S1-S3), lets go through a residual-suction transient (S4) and can land again on a
unilateral keel contact (S6). Hydrodynamics: plate added mass (H1), quadratic
cross-flow drag of hull and bags (H3), small linear damping (H4), optional surge with
the Munk moment (R1), a horizontal Gauss-Markov current (E1).

Frames: NED body frame, x forward, z down, pitch bow-up positive (docs/PHYSICS.md section 2).

State layout, one row per run, shape ``(n_runs, n_states)``, N = number of bags:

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

Input ``u``, shape ``(n_runs, 2)``: ``[fill_rate, purge_opening]``, the controller's
inflow demand at local pressure [m^3/s] and its purge-valve opening command [-] (C3).

Actuator realisation (C3). The fill demand times the gas density at each bag's
pressure is a mass-flow demand, split over the bags in proportion to their remaining
capacity (``physical.supply.distribution = "capacity"``; an all-full set splits equally)
or equally; the total is limited by the choked injector capacity of the reservoir at
its current pressure against the highest bag pressure (A2), by ``max_inflow_kg_s`` (A4)
and by what is left (the flow tapers to 0 over the last 0.5 kg). The purge opening
command goes to every bag's valve (equal openings).

ASSUMED choices (besides those of docs/PHYSICS.md section 12; see ``docs/physical-mode.md``):

* Bags hang vertically from taut, massless slings (B2): the mouth is ``sling_m`` above
  the attachment point, the top a bag length higher, and the bag's net force acts
  vertically at its attachment. The gas column's tilt is neglected (G4).
* Injector valve without lag (opening = realised / capacity); the purge valves lag.
* The polytropic option takes T_j = T_w (p_top,j / p_w(H))^((n-1)/n), the gas starting
  at the water temperature on the seabed; n = 1 (default) is isothermal.
* Gas masses enter the weight exactly and the inertia as point masses at the bag
  attachments on the diagonal only (gas heave-pitch coupling, < 1 % of the effective
  mass, neglected); the bags' added mass C_A,bag rho V_bag adds to heave and, at their
  x_j, to the pitch added inertia.
* Linear damping coefficients are constant: heave and surge at 1 % of critical for the
  gas spring of the neutral fill at the seabed, pitch for the metacentric stiffness of
  the wet weight carried at the centre of lift.
* Keel contact points at the origin's level, x = +/-L/2, so that the resting depth is
  ``site.water_depth_m`` as in paper mode. The origin back within 1 cm of the seabed,
  sinking, with a net downward force ends the run as ``resettled`` (a pitched keel
  corner touching is only contact).
* Residual suction (S4) acts vertically at the origin.
* Breakout progress counts from when the uplift first exceeds S0 (S5, physical mode).
* ``supply_exhausted``: the reservoir is empty or down to the bag pressure (the rest of
  its gas cannot flow into the bags), no charge is left to burn, and the hull
  is still on the seabed with an uplift that cannot complete the breakout before the end
  of the simulation.
* The current is horizontal (no vertical component) and updated every
  ``update_interval_s`` by the exact Gauss-Markov step; random numbers come from a
  counter-based generator keyed by each run's seed, so a run's numbers do not depend on
  its batch.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass, field

import numpy as np

from refloat.constants import GASES, R_UNIVERSAL
from refloat.physics import bags as bagphys
from refloat.physics.drag import (
    bag_drag,
    boyle_heave_stiffness,
    critical_damping,
    crossflow_drag,
    heave_added_mass,
    pitch_added_inertia,
    surge_added_mass,
    surge_drag,
)
from refloat.physics.environment import current_components, current_step
from refloat.physics.gas import ambient_pressure, gas_density, gas_mass
from refloat.physics.seabed import breakout_progress_rate, immediate_breakout, keel_contact_force, residual_suction
from refloat.physics.sensors import ascent_rate_estimate, pressure_depth
from refloat.physics.supply import generator_mass_flow, generator_mass_released, injector_mass_flow, reservoir_pressure
from refloat.physics.valves import (
    open_bag_valve_pressures,
    orifice_mass_flow,
    valve_opening_rate,
)
from refloat.physics.hydrostatics import hull_buoyancy
from refloat.models.layout import bag_layout, lift_point

logger = logging.getLogger(__name__)

__all__ = [
    "PhysicalParams", "PhysicalModel", "Sensors", "state_names", "params_from_scenario", "stack_params",
    "initial_state", "rhs", "update_discrete", "measure", "observe", "flows", "to_paper_frame",
    "physical_metrics", "run_physical_batch", "counter_normals", "seed_keys", "STATE_NAMES", "CONTINUOUS",
    "DEPTH", "DRIFT", "THETA", "W", "Q", "VOLUME", "ATTACHED", "U", "XI", "SUPPLY", "S_BREAK",
    "INJECTED", "PURGED", "SPILLED", "MAX_FILL", "CUR_SPEED", "CUR_DIR", "RELIEVED", "N_FIXED", "gas_balance",
]

(DEPTH, DRIFT, THETA, W, Q, VOLUME, ATTACHED, U, XI, SUPPLY, S_BREAK, INJECTED, PURGED, SPILLED, MAX_FILL,
 CUR_SPEED, CUR_DIR, RELIEVED) = range(18)
N_FIXED = 18
_FIXED_NAMES = ("depth", "drift", "theta", "w", "q", "volume", "attached", "u", "xi", "supply_mass",
                "uplift_breakout", "gas_injected", "gas_purged", "gas_spilled", "max_fill", "current_speed",
                "current_dir", "gas_relieved")
_SUPPLY_TAPER_KG = 0.5
#: Valve openings below this are seated (shut) after each step [-].
_VALVE_SHUT = 1e-6
#: Residual suction is evaluated until this many tau_s after breakout (e^-40 ~ 0) [-].
_SUCTION_SPAN = 40.0
#: Inflow tapers to 0 as the free bag volume falls below this (capacity split) [m^3].
_ROOM_TAPER_M3 = 0.02
#: The origin within this of the seabed, sinking with negative net lift: re-landed [m].
_LANDED_M = 0.01
_STREAM_SENSOR, _STREAM_CURRENT = 1, 2


def state_names(n_bags):
    """Column names of the state for ``n_bags`` bags."""
    return (_FIXED_NAMES + tuple(f"mass_{j + 1}" for j in range(n_bags))
            + tuple(f"valve_{j + 1}" for j in range(n_bags)) + ("t_breakout",))


#: State names of the default six-bag layout (the batch's model object carries its own).
STATE_NAMES = state_names(6)
#: Columns that must stay finite (t_breakout, last, is +inf until breakout).
CONTINUOUS = slice(0, -1)


@dataclass(frozen=True)
class PhysicalParams:
    """Numbers of the physical-mode plant, SI, resolved from a scenario.

    Run-level numbers are floats, or arrays of shape ``(n_runs, 1)`` when they vary in a
    batch; bag-level numbers are arrays ``(n_bags,)`` or ``(n_runs, n_bags)``. Units:
    masses [kg], lengths [m], areas [m^2], forces [N], pressures [Pa], times [s].
    """

    rho: float
    gravity: float
    p_atm: float
    temperature: float
    molar_mass: float
    gamma: float
    z_factor: float
    poly_n: float
    water_depth: float
    target_depth: float
    duration: float
    time_step: float
    m_hull: float
    inertia: float
    x_g: float
    z_g: float
    x_b: float
    z_b: float
    displacement: float
    compressibility: float
    length: float
    breadth: float
    height: float
    m_ax: float
    m_az: float
    i_ay: float
    c_u: float
    c_w: float
    c_q: float
    cd_z: float
    cd_bag: float
    cd_x: float
    surge: bool
    bag_x: np.ndarray
    bag_z: np.ndarray
    bag_len: np.ndarray
    bag_area: np.ndarray
    bag_vmax: np.ndarray
    bag_sling: np.ndarray
    bag_open: np.ndarray
    all_open: bool
    any_closed: bool
    bag_shape: np.ndarray
    bag_diameter: np.ndarray
    bag_length: np.ndarray
    all_vertical: bool
    valve_area: float
    valve_cd: float
    tau_v: float
    valve_rate: float
    relief_area: float
    relief_set: float
    relief_band: float
    supply_volume: float
    supply_temperature: float
    injector_area: float
    injector_cd: float
    max_inflow: float
    split_capacity: bool
    charge_fire: np.ndarray
    charge_burn: np.ndarray
    charge_mass: np.ndarray
    s_ref: float
    s0: float
    t_ref: float
    n_exp: float
    imm_factor: float
    tau_s: float
    k_contact: float
    c_contact: float
    current_mean: np.ndarray
    current_sigma: np.ndarray
    current_mu: float
    current_interval: float
    sigma_p: float
    resolution_p: float
    sensor_dt: float
    rate_tau: float
    initial_supply: float
    n_bags: int = field(default=6)

    @property
    def wet_weight(self):
        """Submerged weight of the hull G = m g - rho g nabla [N]."""
        return self.m_hull * self.gravity - self.rho * self.gravity * self.displacement

    @property
    def capacity(self):
        """Total bag volume [m^3]."""
        return np.sum(self.bag_vmax, axis=-1)


def params_from_scenario(scenario):
    """Physical-mode parameters from a validated :class:`refloat.scenario.schema.Scenario`.

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        The scenario (its ``[physical]`` section and the shared sections).

    Returns
    -------
    PhysicalParams
        SI numbers for :func:`rhs`.
    """
    s, ph = scenario, scenario.physical
    rho, g, p_atm = s.site.water_density_kg_m3, s.site.gravity_m_s2, s.site.atmospheric_pressure_pa
    temp = s.site.water_temperature_k
    gas = GASES[s.bags.gas]
    hull = ph.hull
    bags = bag_layout(s)
    bx = np.array([b.x_m for b in bags])
    bz = np.array([b.z_m for b in bags])
    from refloat.errors import RefloatError
    from refloat.scenario.physical import shape_problem

    for j, b in enumerate(bags):  # an explicit bag inheriting [bags].shape with its own kind
        problem = shape_problem(b.shape or s.bags.shape, b.kind, b.diameter_m, b.length_m, f"physical.bags[{j}]")
        if problem:
            raise RefloatError(problem)
    bshape = np.array([bagphys.SHAPES[b.shape or s.bags.shape] for b in bags], dtype=np.int64)
    bdiam = np.array([b.diameter_m for b in bags])
    bl = np.array([b.length_m for b in bags])
    # bag_len is the vertical extent top to mouth (the geometry), bag_area the plan area (drag)
    blen = bagphys.shape_height(bshape, bdiam, bl)
    barea = bagphys.shape_plan_area(bshape, bdiam, bl)
    bvmax = bagphys.shape_volume(bshape, bdiam, bl)
    bopen = np.array([b.kind == "open" for b in bags])
    length, breadth, height = s.vessel.length_m, s.vessel.breadth_m, s.vessel.height_m
    m_az = float(heave_added_mass(breadth, length, bvmax.sum(), hull.added_mass_plate, hull.added_mass_bag, rho))
    i_ay = float(pitch_added_inertia(breadth, length, hull.added_mass_plate, hull.pitch_strip_factor, rho)
                 + np.sum(hull.added_mass_bag * rho * bvmax * bx**2))
    m_ax = float(surge_added_mass(length, breadth, height, hull.surge_added_mass_fraction, rho))
    m_hull = s.vessel.mass_kg
    g_wet = m_hull * g - rho * g * s.vessel.displacement_m3
    p_sea = p_atm + rho * g * s.site.water_depth_m
    rho_g_sea = p_sea * gas["molar_mass"] / (R_UNIVERSAL * temp)
    v_neutral = g_wet / ((rho - rho_g_sea) * g)
    k_heave = float(boyle_heave_stiffness(v_neutral, p_sea, rho, g))
    k_pitch = abs(lift_point(s)[1]) * g_wet + 1.0
    frac = hull.linear_damping_fraction
    c_w = float(critical_damping(m_hull + m_az, k_heave, frac))
    c_u = float(critical_damping(m_hull + m_ax, k_heave, frac))
    c_q = float(critical_damping(hull.pitch_inertia_kg_m2 + i_ay, k_pitch, frac))
    sup = ph.supply
    t_sup = sup.temperature_k or temp
    r_s = R_UNIVERSAL / gas["molar_mass"]
    supply_volume = max(sup.mass_kg, 1e-6) * ph.gas.compressibility * r_s * t_sup / sup.pressure_pa
    sb = ph.seabed
    kp = float(s.seabed.breakout_factor)
    s_ref = max(kp * g_wet, 1.0)
    cur = ph.current
    valves = ph.valves
    return PhysicalParams(
        rho=rho, gravity=g, p_atm=p_atm, temperature=temp, molar_mass=gas["molar_mass"], gamma=gas["gamma"],
        z_factor=ph.gas.compressibility, poly_n=ph.gas.polytropic_exponent, water_depth=s.site.water_depth_m,
        target_depth=s.site.target_depth_m, duration=s.simulation.duration_s,
        time_step=ph.time_step_s or s.simulation.time_step_s, m_hull=m_hull, inertia=hull.pitch_inertia_kg_m2,
        x_g=s.vessel.cg_x_m, z_g=s.vessel.cg_z_m, x_b=s.vessel.cb_x_m, z_b=s.vessel.cb_z_m,
        displacement=s.vessel.displacement_m3, compressibility=s.vessel.compressibility_n_m, length=length,
        breadth=breadth, height=height, m_ax=m_ax, m_az=m_az, i_ay=i_ay, c_u=c_u, c_w=c_w, c_q=c_q,
        cd_z=hull.drag_heave, cd_bag=hull.drag_bag, cd_x=hull.drag_surge, surge=hull.surge,
        bag_x=bx, bag_z=bz, bag_len=blen, bag_area=barea, bag_vmax=bvmax,
        bag_sling=np.array([b.sling_m for b in bags]), bag_open=bopen, all_open=bool(bopen.all()),
        any_closed=bool((~bopen).any()), bag_shape=bshape, bag_diameter=bdiam, bag_length=bl,
        all_vertical=bool((bshape == bagphys.VERTICAL_CYLINDER).all()), valve_area=math.pi / 4 * valves.diameter_m**2,
        valve_cd=valves.discharge_coefficient, tau_v=valves.time_constant_s, valve_rate=1.0 / valves.stroke_time_s,
        relief_area=math.pi / 4 * valves.relief_diameter_m**2, relief_set=valves.relief_set_pa,
        relief_band=valves.relief_band_pa, supply_volume=supply_volume, supply_temperature=t_sup,
        injector_area=math.pi / 4 * sup.injector_diameter_m**2, injector_cd=sup.injector_discharge_coefficient,
        max_inflow=sup.max_inflow_kg_s, split_capacity=sup.distribution == "capacity",
        charge_fire=np.array([c.fire_time_s for c in sup.charges], dtype=float),
        charge_burn=np.array([c.burn_time_s for c in sup.charges], dtype=float),
        charge_mass=np.array([c.mass_kg for c in sup.charges], dtype=float),
        s_ref=s_ref, s0=sb.progress_threshold_fraction * s_ref, t_ref=sb.reference_time_s or s.seabed.breakout_time_s,
        n_exp=sb.breakout_exponent, imm_factor=sb.immediate_factor, tau_s=sb.release_time_constant_s,
        k_contact=sb.contact_stiffness_n_m, c_contact=sb.contact_damping_n_s_m,
        current_mean=np.array([cur.speed_m_s, math.radians(cur.direction_deg)]),
        current_sigma=np.array([cur.speed_sigma_m_s, math.radians(cur.direction_sigma_deg)]),
        current_mu=cur.mu_1_s, current_interval=cur.update_interval_s,
        sigma_p=ph.sensors.pressure_noise_pa, resolution_p=ph.sensors.pressure_resolution_pa,
        sensor_dt=ph.sensors.sample_time_s, rate_tau=ph.sensors.rate_filter_s, initial_supply=sup.mass_kg,
        n_bags=len(bags),
    )


_RUN_ARRAYS = {"current_mean", "current_sigma"}  # (2,) vectors: stacked to (n_runs, 2)
_BAG_FIELDS = {"bag_x", "bag_z", "bag_len", "bag_area", "bag_vmax", "bag_sling", "bag_open", "bag_diameter",
               "bag_length", "bag_shape"}
_CHARGE_FIELDS = {"charge_fire", "charge_burn", "charge_mass"}
#: Sampling and integration settings shared by a batch.
_BATCH_FIELDS = {"time_step", "duration", "sensor_dt", "current_interval", "rate_tau"}


def stack_params(params_list):
    """One :class:`PhysicalParams` whose fields vary over a batch of plants.

    Run-level scalars that differ become ``(n_runs, 1)`` arrays; bag arrays that differ
    ``(n_runs, n_bags)``. The number of bags, the bag kinds, surge, the charges and the
    time step must be equal in one batch.
    """
    values = {}
    for f in dataclasses.fields(PhysicalParams):
        items = [getattr(p, f.name) for p in params_list]
        if isinstance(items[0], np.ndarray):
            stacked = np.stack(items)
            same = all(np.array_equal(items[0], it) for it in items[1:])
            if same:
                values[f.name] = items[0]
            elif f.name in _BAG_FIELDS - {"bag_open", "bag_shape"} or f.name in _RUN_ARRAYS:
                values[f.name] = stacked
            else:
                raise ValueError(f"{f.name}: cannot vary within one batch")
        elif isinstance(items[0], (bool, np.bool_, int)) or f.name in _BATCH_FIELDS:
            if len(set(items)) > 1:
                raise ValueError(f"{f.name}: cannot vary within one batch")
            values[f.name] = items[0]
        else:
            arr = np.asarray(items, dtype=float)
            values[f.name] = arr[:, None] if np.ptp(arr) > 0 else items[0]
    return PhysicalParams(**values)


def _col(x, i):
    return x[:, i:i + 1]


def _weighted_sums(values, *weights):
    """Sums over the bag axis of ``values`` and ``values * w`` per weight, shape (n, 1 + len(weights)).

    Column-by-column additions, not a matrix product: each run's sum is then the same
    floating-point sequence whatever the batch size (BLAS kernels differ by an ulp with
    the shape), so a run's result does not depend on its batch.
    """
    out = np.empty((values.shape[0], 1 + len(weights)))
    out[:, 0:1] = _bag_total(values)
    for k, w in enumerate(weights):
        out[:, k + 1:k + 2] = _bag_total(values * w)
    return out


def _any(flag):
    """``any`` of a Python or numpy bool / bool array without numpy's reduction overhead for scalars."""
    return bool(flag) if np.ndim(flag) == 0 else bool(np.count_nonzero(flag))


def _all(flag):
    """``all`` of a Python or numpy bool / bool array."""
    return bool(flag) if np.ndim(flag) == 0 else bool(np.all(flag))


def _bag_total(v):
    """Sum over the bag axis, shape (n, 1); a scalar (an inactive flow, 0.0) passes through."""
    if np.ndim(v) != 2:
        return v
    total = v[:, 0:1].copy()
    for j in range(1, v.shape[1]):  # a few (n, 1) additions beat a short-axis reduction
        total += v[:, j:j + 1]
    return total


def _bag_geometry(x, p):
    """Depths of bag tops [m] and their rates [m/s], shape (n, n_bags), plus cos/sin of pitch (n, 1)."""
    depth, theta = _col(x, DEPTH), _col(x, THETA)
    c, s = np.cos(theta), np.sin(theta)
    d_top = depth + (p.bag_z * c - p.bag_x * s - (p.bag_sling + p.bag_len))
    return d_top, c, s


def _temperature(d_top, p):
    if _all(p.poly_n == 1.0):
        return p.temperature
    p_top = ambient_pressure(d_top, p.rho, p.gravity, p.p_atm)
    p_ref = p.p_atm + p.rho * p.gravity * p.water_depth
    return bagphys.polytropic_temperature(p_top, p_ref, p.temperature, p.poly_n)


def _fast(p):
    """True when every bag is an open vertical cylinder (the fused right-hand side applies)."""
    return p.all_open and p.all_vertical


def _bag_state(x, p, d_top):
    """Gas temperature, volume, pressure, density and column height of every bag (G2-G4c)."""
    n_b = p.n_bags
    m = x[:, N_FIXED:N_FIXED + n_b]
    temp = _temperature(d_top, p)
    kw = dict(compressibility=p.z_factor, rho_water=p.rho, gravity=p.gravity, p_atm=p.p_atm)
    if _fast(p):
        vol = np.minimum(bagphys.open_bag_volume(m, d_top, p.bag_area, temp, p.molar_mass, **kw), p.bag_vmax)
        pres = bagphys.open_bag_pressure(vol, d_top, p.bag_area, p.rho, p.gravity, p.p_atm)
        h = vol / p.bag_area
    else:
        h, vol, pres, _ = bagphys.bag_gas_state(m, d_top, p.bag_shape, p.bag_diameter, p.bag_length, temp,
                                                p.molar_mass, ~p.bag_open, **kw)
    rho_g = gas_density(pres, temp, p.molar_mass, p.z_factor)
    return m, temp, vol, pres, rho_g, h


def _open_bags_fast(x, p, d_top):
    """All-open-bag state for the right-hand side: the G4 root, G4 pressure, G7 density and the
    V1 valve pressures with the water pressure at the bag tops computed once.

    The same formulas as :func:`refloat.physics.bags.open_bag_volume`,
    :func:`~refloat.physics.bags.open_bag_pressure`, :func:`refloat.physics.gas.gas_density`
    and :func:`refloat.physics.valves.open_bag_valve_pressures` (checked against them in
    ``tests/test_physical_mode.py``), fused to avoid recomputing p_w(d_top).
    """
    n_b = p.n_bags
    m = x[:, N_FIXED:N_FIXED + n_b]
    temp = _temperature(d_top, p)
    zrt = p.z_factor * (R_UNIVERSAL / p.molar_mass) * temp
    rg = p.rho * p.gravity
    p_top = p.p_atm + rg * d_top
    c = zrt * np.maximum(m, 0.0)
    vol = np.minimum(2.0 * c / (p_top + np.sqrt(p_top * p_top + (4.0 * rg) * c / p.bag_area)), p.bag_vmax)
    h = vol / p.bag_area
    pres = p_top + rg * h
    rho_g = pres / zrt
    p_up = pres - rho_g * p.gravity * h
    return m, temp, vol, pres, rho_g, p_top, zrt, (p_up, p_top)


def _purge_flow_fast(p_up, p_dn, a, temp, p):
    """Purge-valve mass flow of open bags [kg/s]: :func:`refloat.physics.valves.orifice_mass_flow`
    (V3/V4 with the V5 check valve) for p_up >= p_dn > 0, which holds for open bags (the
    overpressure (rho - rho_g) g h is never negative), with the scalar factors folded."""
    gamma = p.gamma
    r_cr = (2.0 / (gamma + 1.0)) ** (gamma / (gamma - 1.0))
    x = np.clip(1.0 - p_dn / p_up, 0.0, 1.0 - r_cr)
    log_r = np.log1p(-x)
    psi = np.exp((2.0 / gamma) * log_r) * -np.expm1(((gamma - 1.0) / gamma) * log_r)
    r_s = R_UNIVERSAL / p.molar_mass
    k = p.valve_cd * p.valve_area * np.sqrt(2.0 * gamma / ((gamma - 1.0) * r_s * temp))
    return (k * np.clip(a, 0.0, 1.0)) * p_up * np.sqrt(psi)


def _gas_flows(t, x, u, p, d_top, m, temp, vol, pres, rho_g, valve_pressures=None, h=None):
    """Injected, purged and relieved mass flows per bag [kg/s] and the supply rate (A1-A4, V1-V7)."""
    n_b = p.n_bags
    a = x[:, N_FIXED + n_b:N_FIXED + 2 * n_b]
    ms = _col(x, SUPPLY)
    # purge and relief valves on the bag tops (V1-V5, V7): gas pressure less its column weight
    # against the water at the top, for open and closed bags alike (a slack closed bag's gas
    # is at the interface pressure as an open bag's, so an empty bag has no overpressure)
    if valve_pressures is not None:
        p_up, p_dn = valve_pressures
    else:
        p_up, p_dn = open_bag_valve_pressures(pres, rho_g, vol / p.bag_area if h is None else h, d_top, p.rho,
                                              p.gravity, p.p_atm)
    if np.count_nonzero(a) and valve_pressures is not None:
        purge = _purge_flow_fast(p_up, p_dn, a, temp, p)
    elif np.count_nonzero(a):
        purge = orifice_mass_flow(p_up, p_dn, np.clip(a, 0.0, 1.0) * p.valve_area, p.valve_cd, temp, p.molar_mass,
                                  p.gamma)
    else:
        purge = 0.0
    relief = 0.0
    if p.any_closed:
        relief = np.where(p.bag_open, 0.0, bagphys.relief_valve_mass_flow(
            p_up, p_dn, p.relief_area, temp, p.molar_mass, p.gamma, p.valve_cd, p.relief_set, p.relief_band))
    # inflow (C3, A1-A2, A4)
    fill = np.maximum(u[:, 0:1], 0.0)
    if p.split_capacity:
        room = np.maximum(p.bag_vmax - vol, 0.0)
        total_room = room.sum(axis=1, keepdims=True)
        # shares sum to 1 while there is room; the realisation stops injecting into full bags
        # (tapering over the last _ROOM_TAPER_M3), where the gas would only spill (G5)
        share = room / np.maximum(total_room, 1e-12) * np.clip(total_room / _ROOM_TAPER_M3, 0.0, 1.0)
    else:
        share = 1.0 / n_b
    if np.count_nonzero(fill):
        demand = fill * share * rho_g  # [kg/s] per bag
        demand_total = demand.sum(axis=1, keepdims=True)
        p_s = reservoir_pressure(ms, p.supply_volume, p.supply_temperature, p.molar_mass, p.z_factor)
        capacity = injector_mass_flow(p_s, pres.max(axis=1, keepdims=True), 1.0, p.injector_area, p.injector_cd,
                                      p.supply_temperature, p.molar_mass, p.gamma, ms)
        total = np.minimum(np.minimum(demand_total, capacity), p.max_inflow) * np.clip(ms / _SUPPLY_TAPER_KG, 0.0, 1.0)
        inflow = demand * (total / np.maximum(demand_total, 1e-12))
    else:
        total = 0.0
        inflow = 0.0
        capacity = None
    supply_rate = -total
    if p.charge_mass.size:
        supply_rate = supply_rate + generator_mass_flow(t, p.charge_fire, p.charge_burn, p.charge_mass).sum(axis=-1)
    return inflow, purge, relief, supply_rate, capacity


def rhs(t, x, u, p):
    """Time derivative of the physical-mode state, dx/dt = f(t, x, u, params).

    Parameters
    ----------
    t : float
        Time [s].
    x : numpy.ndarray
        State, shape ``(n_runs, n_states)`` (module docstring).
    u : numpy.ndarray
        ``[fill_rate [m^3/s], purge_opening [-]]``, shape ``(n_runs, 2)``.
    p : PhysicalParams
        Plant parameters.

    Returns
    -------
    numpy.ndarray
        dx/dt, same shape as ``x``.
    """
    n_b = p.n_bags
    d_top, c, s = _bag_geometry(x, p)
    if _fast(p):
        m, temp, vol, pres, rho_g, p_top, zrt, vp = _open_bags_fast(x, p, d_top)
        inflow, purge, relief, supply_rate, _ = _gas_flows(t, x, u, p, d_top, m, temp, vol, pres, rho_g, vp)
    else:
        m, temp, vol, pres, rho_g, h = _bag_state(x, p, d_top)
        inflow, purge, relief, supply_rate, _ = _gas_flows(t, x, u, p, d_top, m, temp, vol, pres, rho_g, h=h)
    depth, w, q, uu = _col(x, DEPTH), _col(x, W), _col(x, Q), _col(x, U)
    free = 1.0 - _col(x, ATTACHED)
    z_rate = free * (w * c - uu * s)  # d(depth)/dt (R2)
    top_rate = z_rate - free * q * (p.bag_x * c + p.bag_z * s)
    net = inflow - purge - relief
    if _fast(p):
        # open_bag_spill_rate (G5 as a rate) with p_w(d_top) reused
        rg = p.rho * p.gravity
        full = m >= (p_top + rg * p.bag_vmax / p.bag_area) * (p.bag_vmax * (1.0 - 1e-9)) / zrt
        if np.count_nonzero(full):
            dm_full = rg * p.bag_vmax * top_rate / zrt
            spill = np.where(full, np.maximum(net - dm_full, 0.0), 0.0)
        else:
            spill = 0.0
    elif p.any_closed and not p.bag_open.any():
        spill = 0.0
    else:
        spill = np.where(p.bag_open, bagphys.open_bag_spill_rate(
            m, net, d_top, top_rate, p.bag_area, p.bag_vmax, temp, p.molar_mass, p.z_factor, 1e-9,
            p.rho, p.gravity, p.p_atm, height=p.bag_len), 0.0)
    # hydrostatics (B1, B2): bag net forces act vertically at the attachments
    g = p.gravity
    f_bag = bagphys.bag_buoyancy(vol, m, p.rho, g)
    hull_b = hull_buoyancy(p.displacement, p.water_depth - depth, p.rho, g, p.compressibility)
    weight = p.m_hull * g
    fsum = _weighted_sums(f_bag, p.bag_x, p.bag_z)  # sum F, sum x F, sum z F in one product
    lift = hull_b + fsum[:, 0:1] - weight  # net upward force [N]
    mom_x = p.x_b * hull_b + fsum[:, 1:2] - p.x_g * weight
    mom_z = p.z_b * hull_b + fsum[:, 2:3] - p.z_g * weight
    fx = lift * s
    fz = -lift * c
    mq = mom_z * s + mom_x * c
    dx = np.zeros_like(x)
    if not np.count_nonzero(free):  # every hull held by the seabed: no motion to compute (S1)
        z_rate = 0.0
    else:
        # current and relative velocity (E1, R1)
        uc, wc = current_components(_col(x, CUR_SPEED), _col(x, CUR_DIR))
        # nu_r = nu - nu_c as refloat.physics.environment.relative_velocity, with cos/sin reused
        u_r, w_r = uu - (uc * c - wc * s), w - (uc * s + wc * c)
        # drag (H3) and linear damping (H4)
        half_l = 0.5 * p.length
        if np.all(np.abs(w_r) >= np.abs(q) * half_l):
            # no zero-velocity point on the hull: crossflow_drag's polynomial branch, evaluated directly
            k_d = 0.5 * p.rho * p.cd_z * p.breadth
            zd = -k_d * np.sign(w_r) * (w_r * w_r * p.length + q * q * p.length**3 / 12.0)
            md = k_d * (-np.abs(w_r) * q * p.length**3 / 6.0)
        else:
            zd, md = crossflow_drag(w_r, q, p.breadth, p.length, p.cd_z, p.rho)
        zb, mb = bag_drag(w_r, q, p.bag_x, p.bag_area, p.cd_bag, p.rho)
        zsum = _weighted_sums(zb, -p.bag_x)  # bag drag force and its moment -x_b Z_b
        fz = fz + zd + zsum[:, 0:1] - p.c_w * w_r
        mq = mq + md + zsum[:, 1:2] - p.c_q * q
        # residual suction after breakout (S4), vertical down at the origin
        t_b = x[:, -1:]
        if _any(p.tau_s > 0.0) and np.count_nonzero((t >= t_b) & (t - t_b < _SUCTION_SPAN * p.tau_s)):
            resid = free * residual_suction(t, t_b, _col(x, S_BREAK), p.tau_s)
            fx = fx - resid * s
            fz = fz + resid * c
        # keel contact (S6) at x = +/- L/2 on the origin's level
        half = 0.5 * p.length
        if _any(p.k_contact > 0.0) and np.count_nonzero((free > 0.0) & (depth + half * np.abs(s) > p.water_depth)):
            for xk in (half, -half):
                pen = depth - xk * s - p.water_depth
                pen_rate = z_rate - free * xk * c * q
                fk = free * keel_contact_force(pen, pen_rate, p.k_contact, p.c_contact)
                fx = fx + fk * s
                fz = fz - fk * c
                mq = mq + xk * fk * c
        # rigid body + added mass (R1): gas as point masses on the diagonal
        msum = _weighted_sums(m, p.bag_x**2 + p.bag_z**2)  # gas mass and its inertia about CO
        mass = p.m_hull + msum[:, 0:1]
        inertia = p.inertia + p.i_ay + msum[:, 1:2]
        mh = p.m_hull
        fz = fz + mh * p.z_g * q * q
        mq = mq - mh * p.z_g * w * q
        b = mass + p.m_az
        e = -mh * p.x_g
        cc = inertia
        if p.surge:
            fx = fx - (mass + p.m_az) * w * q + mh * p.x_g * q * q + surge_drag(u_r, p.breadth, p.height, p.cd_x, p.rho) \
                - p.c_u * u_r
            fz = fz + (mass + p.m_ax) * uu * q
            mq = mq + (p.m_az - p.m_ax) * uu * w - mh * p.x_g * uu * q
            a11 = mass + p.m_ax
            d = mh * p.z_g
            det = a11 * (b * cc - e * e) - b * d * d
            udot = ((b * cc - e * e) * fx + e * d * fz - b * d * mq) / det
            wdot = (e * d * fx + (a11 * cc - d * d) * fz - a11 * e * mq) / det
            qdot = (-b * d * fx - a11 * e * fz + a11 * b * mq) / det
            dx[:, U:U + 1] = free * udot
        else:
            det = b * cc - e * e
            wdot = (cc * fz - e * mq) / det
            qdot = (-e * fz + b * mq) / det
        dx[:, W:W + 1] = free * wdot
        dx[:, Q:Q + 1] = free * qdot
        dx[:, DEPTH:DEPTH + 1] = z_rate
        dx[:, DRIFT:DRIFT + 1] = free * (uu * c + w * s)
        dx[:, THETA:THETA + 1] = free * q
    # seabed progress while attached (S1-S2)
    if np.count_nonzero(free < 1.0):
        dx[:, XI:XI + 1] = (1.0 - free) * breakout_progress_rate(np.maximum(lift, 0.0), p.s_ref, p.t_ref, p.s0,
                                                                 p.n_exp)
    dx[:, SUPPLY:SUPPLY + 1] = supply_rate
    dx[:, INJECTED:INJECTED + 1] = _bag_total(inflow)
    dx[:, PURGED:PURGED + 1] = _bag_total(purge)
    dx[:, SPILLED:SPILLED + 1] = _bag_total(spill)
    dx[:, RELIEVED:RELIEVED + 1] = _bag_total(relief)
    dx[:, N_FIXED:N_FIXED + n_b] = net - spill
    a = x[:, N_FIXED + n_b:N_FIXED + 2 * n_b]
    if _fast(p):
        # V6 as valve_opening_rate, without its stop guards: the command is clipped to [0, 1] and
        # the opening projected onto [0, 1] after every step, so the lag cannot leave the range
        dx[:, N_FIXED + n_b:N_FIXED + 2 * n_b] = np.clip((np.clip(u[:, 1:2], 0.0, 1.0) - a) / p.tau_v,
                                                         -p.valve_rate, p.valve_rate)
    else:
        dx[:, N_FIXED + n_b:N_FIXED + 2 * n_b] = valve_opening_rate(a, u[:, 1:2], p.tau_v, p.valve_rate)
    return dx


def _lift(x, p, vol, m):
    """Net upward force B - W [N], shape (n, 1)."""
    g = p.gravity
    hull_b = hull_buoyancy(p.displacement, p.water_depth - _col(x, DEPTH), p.rho, g, p.compressibility)
    return hull_b + _bag_total(bagphys.bag_buoyancy(vol, m, p.rho, g)) - p.m_hull * g


# --- random numbers: counter-based, per-run keys ----------------------------------------

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)


def _splitmix(z):
    with np.errstate(over="ignore"):
        z = (z ^ (z >> np.uint64(30))) * _MIX1
        z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


def seed_keys(seeds):
    """64-bit keys of the counter-based generator, one per run seed (via SeedSequence)."""
    return np.array([np.random.SeedSequence(int(s)).generate_state(1, dtype=np.uint64)[0] for s in seeds],
                    dtype=np.uint64)


def counter_normals(keys, stream, counter, width=1):
    """Standard normals that depend only on (run key, stream, counter): SplitMix64 + Box-Muller.

    Parameters
    ----------
    keys : numpy.ndarray of uint64
        One key per run, shape (n_runs,).
    stream : int
        Stream id (sensor, current, ...).
    counter : int
        Sample index within the stream.
    width : int
        Normals per run.

    Returns
    -------
    numpy.ndarray
        Shape (n_runs, width) [-].
    """
    with np.errstate(over="ignore"):
        base = keys[:, None] ^ _splitmix(np.uint64(stream) * _GOLDEN + np.uint64(0x632BE59BD9B4E019))
        idx = np.uint64(counter) * np.uint64(2 * width) + np.arange(2 * width, dtype=np.uint64)
        z = _splitmix(base + (idx + np.uint64(1)) * _GOLDEN)
    uni = ((z >> np.uint64(11)).astype(float) + 0.5) * (1.0 / 9007199254740992.0)
    u1, u2 = uni[:, :width], uni[:, width:]
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)


# --- discrete update ---------------------------------------------------------------------


def update_discrete(t, x, p, keys=None):
    """Events and projections after a step (G5 spill, S2-S3 breakout, S6 re-landing, E1 current).

    Parameters
    ----------
    t : float
        Time at the end of the step [s].
    x : numpy.ndarray
        State; modified in place and returned.
    p : PhysicalParams
        Plant parameters.
    keys : numpy.ndarray of uint64, optional
        Per-run random keys for the Gauss-Markov current (needed only with sigma > 0).

    Returns
    -------
    x : numpy.ndarray
        Updated state.
    events : dict of numpy.ndarray of bool
        ``breakout``, ``surfaced``, ``resettled``, ``supply_exhausted``.
    """
    n_b = p.n_bags
    ms = slice(N_FIXED, N_FIXED + n_b)
    vs = slice(N_FIXED + n_b, N_FIXED + 2 * n_b)
    # a bag whose outflow overshot its last gas within a step: the overshoot was never vented,
    # so it comes off the counter of the outflow that caused it (mass stays conserved)
    deficit = np.maximum(-x[:, ms], 0.0)
    if np.count_nonzero(deficit):
        by_relief = (x[:, vs] <= 0.0) & ~p.bag_open
        x[:, PURGED] -= _bag_total(np.where(by_relief, 0.0, deficit))[:, 0]
        x[:, RELIEVED] -= _bag_total(np.where(by_relief, deficit, 0.0))[:, 0]
        x[:, ms] += deficit
    np.clip(x[:, vs], 0.0, 1.0, out=x[:, vs])
    x[:, vs][x[:, vs] < _VALVE_SHUT] = 0.0  # a lagging valve this close to its seat is shut
    np.maximum(x[:, SUPPLY], 0.0, out=x[:, SUPPLY])
    d_top, c, s = _bag_geometry(x, p)
    temp = _temperature(d_top, p)
    if p.bag_open.any():  # G5 projection: remove integration drift above the full mass
        kw = dict(compressibility=p.z_factor, rho_water=p.rho, gravity=p.gravity, p_atm=p.p_atm)
        m_full = bagphys.open_bag_full_mass(d_top, p.bag_area, p.bag_vmax, temp, p.molar_mass, **kw,
                                            height=None if p.all_vertical else p.bag_len)
        excess = np.maximum(x[:, ms] - m_full, 0.0)
        if not p.all_open:
            excess = np.where(p.bag_open, excess, 0.0)
        x[:, ms] -= excess
        x[:, SPILLED] += _bag_total(excess)[:, 0]
    if _fast(p):
        m, temp, vol, pres, rho_g = _open_bags_fast(x, p, d_top)[:5]
    else:
        m, temp, vol, pres, rho_g, _ = _bag_state(x, p, d_top)
    x[:, VOLUME] = _bag_total(vol)[:, 0]
    np.maximum(x[:, MAX_FILL], (vol / p.bag_vmax).max(axis=1), out=x[:, MAX_FILL])
    lift = _lift(x, p, vol, m)[:, 0]
    attached = x[:, ATTACHED] > 0.5
    uplift = np.maximum(lift, 0.0)
    s_ref = np.ravel(p.s_ref) if np.ndim(p.s_ref) else p.s_ref
    breakout = attached & (uplift > 0.0) & ((x[:, XI] >= 1.0) | immediate_breakout(uplift, s_ref, np.ravel(p.imm_factor) if np.ndim(p.imm_factor) else p.imm_factor))
    if breakout.any():
        x[breakout, ATTACHED] = 0.0
        x[breakout, -1] = t
        x[breakout, S_BREAK] = uplift[breakout]
    free = ~attached
    depth = x[:, DEPTH]
    ascent = (x[:, U] * s[:, 0] - x[:, W] * c[:, 0]) * free
    landed = free & (depth >= np.ravel(p.water_depth) - _LANDED_M)
    resettled = landed & (lift < 0.0) & (ascent <= 0.0)
    surfaced, part = surfacing(depth, s[:, 0], d_top, p.length, free)
    # supply exhausted with the hull still held and the breakout out of reach
    exhausted = np.zeros_like(attached)
    if attached.any():
        # empty: nothing left, or the reservoir no longer above the bag pressure (its check
        # valve holds the rest: that gas is on board but cannot be delivered at this depth)
        p_s = np.ravel(reservoir_pressure(x[:, SUPPLY:SUPPLY + 1], p.supply_volume, p.supply_temperature,
                                          p.molar_mass, p.z_factor))
        empty = (x[:, SUPPLY] <= 1e-9) | (p_s <= pres.max(axis=1) * (1.0 + 1e-6))
        if p.charge_mass.size:
            left = (p.charge_mass - generator_mass_released(t, p.charge_fire, p.charge_burn, p.charge_mass)).sum(axis=-1)
            empty = empty & (np.ravel(left) <= 1e-9)
        if empty.any():
            rate = np.ravel(breakout_progress_rate(uplift, s_ref, np.ravel(p.t_ref) if np.ndim(p.t_ref) else p.t_ref,
                                                   np.ravel(p.s0) if np.ndim(p.s0) else p.s0,
                                                   np.ravel(p.n_exp) if np.ndim(p.n_exp) else p.n_exp))
            remaining = p.duration - t
            hopeless = (rate <= 0.0) | ((1.0 - x[:, XI]) > rate * remaining)
            exhausted = attached & ~breakout & empty & hopeless
    # current (E1): exact Gauss-Markov step every update interval
    if keys is not None and np.any(p.current_sigma > 0.0):
        k = int(round(t / p.current_interval))
        if abs(t - k * p.current_interval) < 0.5 * p.time_step:
            normals = counter_normals(keys, _STREAM_CURRENT, k, 2)
            cur = x[:, CUR_SPEED:CUR_DIR + 1]
            x[:, CUR_SPEED:CUR_DIR + 1] = current_step(cur, p.current_interval, normals, p.current_mu,
                                                       p.current_sigma, p.current_mean)
    return x, {"breakout": breakout, "surfaced": surfaced, "resettled": resettled, "supply_exhausted": exhausted,
               "surfaced_part": part}


def surfacing(depth, sin_theta, d_top, length, free):
    """Which part of a free vessel reached the surface: the hull or a bag top (W1 starts there).

    The hull's reference line (the origin's level, x = -L/2..L/2) or any bag top at or above
    z = 0 ends the run as ``surfaced``: the surface phase (docs/PHYSICS.md W1-W4) is not modelled,
    and a bag above the water would put a pressure below p_atm into its gas law.

    Parameters
    ----------
    depth : numpy.ndarray
        Depth of the origin CO, shape (n,) [m].
    sin_theta : numpy.ndarray
        Sine of the pitch, shape (n,) [-].
    d_top : numpy.ndarray
        Depths of the bag tops, shape (n, n_bags) [m].
    length : float or numpy.ndarray
        Hull length L [m].
    free : numpy.ndarray of bool
        Runs off the seabed, shape (n,).

    Returns
    -------
    surfaced : numpy.ndarray of bool
        Shape (n,).
    part : numpy.ndarray of int
        -1 none, 0 the hull, j >= 1 bag j (the shallowest bag top when several are out), shape (n,).
    """
    hull_top = depth - 0.5 * np.ravel(length) * np.abs(sin_theta)
    bag_out = d_top <= 0.0
    bag_any = bag_out.any(axis=1)
    hull_out = hull_top <= 0.0
    surfaced = free & (hull_out | bag_any)
    part = np.where(bag_any, np.argmin(d_top, axis=1) + 1, np.where(hull_out, 0, -1))
    return surfaced, np.where(surfaced, part, -1)


def surfaced_part_name(code):
    """``hull``, ``bag j`` or ``""`` for a :func:`surfacing` part code."""
    code = int(code)
    return "" if code < 0 else ("hull" if code == 0 else f"bag {code}")


def gas_balance(first, last, n_bags, names):
    """Gas mass balance over a run [kg]: what came in minus where it went (G7 mass balance).

    change of (injected) - change of (in bags + purged + spilled + relieved + lost); zero
    to round-off when no path creates or destroys gas.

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
    out = col("gas_purged") + col("gas_spilled") + col("gas_relieved")
    if "gas_lost" in names:
        out = out + col("gas_lost")
    stored = last[:, ms].sum(axis=1) - first[:, ms].sum(axis=1)
    injected = col("gas_injected")
    return injected - stored - out, first[:, ms].sum(axis=1) + np.abs(injected)


def initial_state(p, n_runs=1, initial_volume=0.0):
    """State of vessels resting on the seabed, shape ``(n_runs, n_states)``.

    Parameters
    ----------
    p : PhysicalParams
        Plant parameters.
    n_runs : int
        Batch size.
    initial_volume : float or array-like
        Gas already in the bags at t = 0, total over the bags at their pressure [m^3],
        split in proportion to the bag volumes.

    Returns
    -------
    numpy.ndarray
        Initial state.
    """
    n_b = p.n_bags
    x = np.zeros((n_runs, N_FIXED + 2 * n_b + 1))
    x[:, DEPTH] = p.water_depth if np.ndim(p.water_depth) == 0 else np.ravel(p.water_depth)
    x[:, ATTACHED] = 1.0
    x[:, SUPPLY] = p.initial_supply if np.ndim(p.initial_supply) == 0 else np.ravel(p.initial_supply)
    x[:, -1] = np.inf
    mean = np.broadcast_to(p.current_mean, (n_runs, 2))
    x[:, CUR_SPEED], x[:, CUR_DIR] = mean[:, 0], mean[:, 1]
    v0 = np.broadcast_to(np.asarray(initial_volume, dtype=float), (n_runs,))[:, None]
    if np.any(v0 > 0):
        d_top, _, _ = _bag_geometry(x, p)
        frac = p.bag_vmax / np.sum(p.bag_vmax, axis=-1, keepdims=True)
        v_j = np.minimum(v0 * frac, p.bag_vmax)
        h_j = bagphys.shape_column_height(v_j, p.bag_shape, p.bag_diameter, p.bag_length)
        pres = ambient_pressure(d_top + h_j, p.rho, p.gravity, p.p_atm)
        x[:, N_FIXED:N_FIXED + n_b] = gas_mass(v_j, pres, _temperature(d_top, p), p.molar_mass, p.z_factor)
        vol = _bag_state(x, p, d_top)[2]
        x[:, VOLUME] = vol.sum(axis=1)
    return x


def observe(x, p):
    """Cheap signals for the solver's extrema: true depth, ascent rate, pitch, pitch rate.

    Returns
    -------
    dict of numpy.ndarray
        ``depth`` [m], ``height`` [m], ``ascent_rate`` (earth frame, up) [m/s], ``theta`` [rad],
        ``q`` [rad/s], ``w`` [m/s], ``volume`` [m^3], ``attached`` [bool].
    """
    theta = x[:, THETA]
    free = 1.0 - x[:, ATTACHED]
    depth = x[:, DEPTH]
    return {
        "depth": depth,
        "height": p.water_depth - depth if np.ndim(p.water_depth) == 0 else np.ravel(p.water_depth) - depth,
        "ascent_rate": (x[:, U] * np.sin(theta) - x[:, W] * np.cos(theta)) * free,
        "theta": theta,
        "q": x[:, Q],
        "w": x[:, W],
        "volume": x[:, VOLUME],
        "attached": x[:, ATTACHED] > 0.5,
    }


#: The true (noise-free) signals; the controller sees :class:`Sensors` instead.
measure = observe


def to_paper_frame(x, p):
    """The design-model state ``[q, theta, w, z]`` of [V18] eq. (24) from the (true) NED state."""
    h = (p.water_depth if np.ndim(p.water_depth) == 0 else np.ravel(p.water_depth)) - x[:, DEPTH]
    return np.column_stack([-x[:, Q], -x[:, THETA], -x[:, W], h])


def flows(x, u, p, t=0.0):
    """Realised gas flows at local pressure for logging [m^3/s] (and mass flows [kg/s]).

    Returns
    -------
    dict of numpy.ndarray
        ``fill_rate``, ``purge_rate`` [m^3/s]; ``inflow_kg_s``, ``purge_kg_s`` [kg/s].
    """
    d_top, _, _ = _bag_geometry(x, p)
    m, temp, vol, pres, rho_g, h = _bag_state(x, p, d_top)
    inflow, purge, relief, _, _ = _gas_flows(t, x, u, p, d_top, m, temp, vol, pres, rho_g, h=h)
    n = x.shape[0]
    return {
        "fill_rate": np.broadcast_to(_bag_total(inflow / rho_g), (n, 1))[:, 0].copy(),
        "purge_rate": np.broadcast_to(_bag_total(purge / rho_g), (n, 1))[:, 0].copy(),
        "inflow_kg_s": np.broadcast_to(_bag_total(inflow), (n, 1))[:, 0].copy(),
        "purge_kg_s": np.broadcast_to(_bag_total(purge), (n, 1))[:, 0].copy(),
    }


class Sensors:
    """Pressure-derived depth and a differenced, low-pass filtered ascent rate (E3, V8).

    Pitch and pitch rate come from an IMU (noise-free, ASSUMED); the gas volume in the
    bags is known to the controller (gas-level sensors, ASSUMED noise-free); the
    attachment state is known (load cell / contact switch, ASSUMED).

    Parameters
    ----------
    p : PhysicalParams
        Plant parameters (noise, resolution, sample time, filter).
    keys : numpy.ndarray of uint64
        Per-run random keys (:func:`seed_keys`).
    """

    def __init__(self, p, keys):
        self.p = p
        self.keys = keys
        n = keys.shape[0]
        self.depth = np.full(n, np.nan)
        self.rate = np.zeros(n)
        self.last = -np.inf

    def read(self, t, x):
        """Measurements at time ``t`` (sampled and held every ``sensor_dt``)."""
        p = self.p
        if t - self.last >= p.sensor_dt - 1e-9:
            k = int(round(t / p.sensor_dt))
            normals = counter_normals(self.keys, _STREAM_SENSOR, k)[:, 0] if np.any(p.sigma_p > 0) else 0.0
            run = (lambda v: np.ravel(v) if np.ndim(v) else v)  # run-level (n_runs, 1) -> (n_runs,)
            d = pressure_depth(x[:, DEPTH], normals, run(p.sigma_p), run(p.resolution_p), 0.0, run(p.rho),
                               run(p.gravity), run(p.p_atm))
            if np.isfinite(self.last):
                self.rate = ascent_rate_estimate(self.depth, d, p.sensor_dt, self.rate, p.rate_tau)
            self.depth = d
            self.last = k * p.sensor_dt
        theta = x[:, THETA]
        attached = x[:, ATTACHED] > 0.5
        rate = np.where(attached, 0.0, self.rate)
        h = (p.water_depth if np.ndim(p.water_depth) == 0 else np.ravel(p.water_depth))
        meas = {
            "depth": self.depth.copy(),
            "height": h - self.depth,
            "ascent_rate": rate,
            "theta": theta,
            "q": x[:, Q],
            "w": -rate / np.cos(theta),
            "volume": x[:, VOLUME],
            "attached": attached,
        }
        design = np.column_stack([-x[:, Q], -theta, rate / np.cos(theta), h - self.depth])
        return meas, design


class PhysicalModel:
    """The physical plant as the solver's model object (its state names depend on the bag count)."""

    def __init__(self, p, keys=None):
        self.params = p
        self.keys = keys
        self.STATE_NAMES = state_names(p.n_bags)
        self.CONTINUOUS = CONTINUOUS
        self.rhs = rhs
        self.observe = observe
        self.surfaced_part_name = surfaced_part_name

    def update_discrete(self, t, x, p):
        """:func:`update_discrete` with this batch's random keys."""
        return update_discrete(t, x, p, self.keys)


# --- metrics and batch runner ----------------------------------------------------------


def physical_metrics(result, scenario, params):
    """Physical-mode summary additions, one dict per run.

    Returns
    -------
    list of dict
        ``gas_injected_kg``, ``gas_vented_kg`` (purged + spilled + relieved),
        ``gas_purged_kg``, ``gas_spilled_kg`` (open-bag mouths), ``gas_relieved_kg`` (closed-bag
        relief valves), ``gas_balance_error_kg`` (:func:`gas_balance`), ``gas_remaining_kg``
        (reservoir plus unburnt charges), ``gas_in_bags_kg``, ``max_bag_fill_fraction``,
        ``horizontal_drift_m`` (x_n at the end; surge on or off, the drift along the tilted axis
        is integrated).
    """
    names = result.state_names
    final = result.states[:, -1, :]
    balance, _ = gas_balance(result.states[:, 0, :], final, params.n_bags, names)
    n_b = params.n_bags
    charges_left = 0.0
    if params.charge_mass.size:
        charges_left = np.ravel((params.charge_mass - generator_mass_released(
            result.end_time[:, None], params.charge_fire, params.charge_burn, params.charge_mass)).sum(axis=-1))
    out = []
    for i in range(result.n_runs):
        purged = float(final[i, names.index("gas_purged")])
        spilled = float(final[i, names.index("gas_spilled")])
        relieved = float(final[i, names.index("gas_relieved")])
        out.append({
            "gas_injected_kg": float(final[i, names.index("gas_injected")]),
            "gas_vented_kg": purged + spilled + relieved,
            "gas_purged_kg": purged,
            "gas_spilled_kg": spilled,
            "gas_relieved_kg": relieved,
            "gas_balance_error_kg": float(balance[i]),
            "gas_remaining_kg": float(final[i, names.index("supply_mass")] + np.broadcast_to(charges_left, (result.n_runs,))[i]),
            "gas_in_bags_kg": float(final[i, N_FIXED:N_FIXED + n_b].sum()),
            "max_bag_fill_fraction": float(final[i, names.index("max_fill")]),
            "horizontal_drift_m": float(final[i, names.index("drift")]),
        })
    return out


def controller_scenario(design):
    """The design scenario with the ``[physical.controller]`` overrides applied to ``[controller]``."""
    o = design.physical.controller
    upd_pid = {k: v for k, v in (("kp_1_m3", o.pid_kp_1_m3), ("ki_1_m3_s", o.pid_ki_1_m3_s)) if v is not None}
    upd_smc = {k: v for k, v in (("eta_m_s", o.smc_eta_m_s), ("boundary_layer_m", o.smc_boundary_layer_m),
                                 ("heave_pole", o.smc_heave_pole)) if v is not None}
    upd_sup = {k: v for k, v in (("depth_error_scale_m", o.supervisor_depth_error_scale_m),
                                 ("rate_scale_m_s", o.supervisor_rate_scale_m_s)) if v is not None}
    if not upd_pid and not upd_smc and not upd_sup:
        return design
    c = design.controller
    ctrl = c.model_copy(update={"pid": c.pid.model_copy(update=upd_pid), "smc": c.smc.model_copy(update=upd_smc),
                                "supervisor": c.supervisor.model_copy(update=upd_sup)})
    return design.model_copy(update={"controller": ctrl})


def run_physical_batch(design, plants, controller=None, seeds=None, progress=None):
    """Physical-mode body of :func:`refloat.simulation.run_batch` (same arguments and result)."""
    from refloat.control.supervisor import build_controller
    from refloat.control.metrics import summarize
    from refloat.simulation import SIGNALS, RunResult
    from refloat.solvers.numpy_loop import integrate

    sim = design.simulation
    for plant in plants:
        if plant.simulation != sim or plant.mode != design.mode:
            raise ValueError("plants in one batch must share the mode and the [simulation] settings")
    n_runs = len(plants)  # the plan check (refloat.control.plancheck) ran in refloat.simulation.run_batch
    nominal = params_from_scenario(design)
    if all(plant is design for plant in plants):
        params = nominal
    else:
        params = stack_params([params_from_scenario(plant) for plant in plants])
    seeds = [sim.seed] * n_runs if seeds is None else list(seeds)
    if len(seeds) != n_runs:
        raise ValueError("seeds: one seed per plant is needed")
    keys = seed_keys(seeds)
    cdesign = controller_scenario(design)
    from refloat.control.design import design_plant  # SMC on the physical plant unless design_model = "paper"

    plant_model = design_plant(cdesign, cdesign.physical.controller.design_model or "plant", cdesign.controller.smc.eta_m_s)
    ctrl = build_controller(cdesign, plant_model, controller)
    ctrl.reset(n_runs)
    model = PhysicalModel(params, keys)
    sensors = Sensors(params, keys)
    x0 = initial_state(params, n_runs, np.array([plant.bags.initial_gas_volume_m3 for plant in plants]))
    x0 = update_discrete(0.0, x0, params)[0]

    out_every = sim.output_interval_s
    zeros = {"fill_rate": np.zeros(n_runs), "purge_rate": np.zeros(n_runs)}
    ratio = out_every / ctrl.sample_time
    aligned = abs(ratio - round(ratio)) < 1e-9

    def control(t, x):
        meas, _ = sensors.read(t, x)
        commands = ctrl.step(t, meas)
        internal = dict(ctrl.signals)
        # the realised flows are logged only at output times: skip them between
        k = t / out_every
        internal.update(flows(x, commands, params, t) if not aligned or abs(k - round(k)) < 1e-6 else zeros)
        return commands, internal

    control.sample_time = ctrl.sample_time
    dt = params.time_step
    result = None
    if True:  # compiled closed loop (refloat.kernels.physical_numba) until the plant is on solvers.closed_loop
        from refloat.kernels import simulate_physical_numba

        try:
            result = simulate_physical_numba(params, keys, ctrl, x0, sim.duration_s, sim.output_interval_s, SIGNALS,
                                             progress)
        except NotImplementedError as exc:  # a supervisor the kernel does not implement
            # a substitution the user asked not to have: said once, at WARNING
            logger.warning("%s; this run uses the numpy engine instead (slower, same model)", exc)
            ctrl.reset(n_runs)
    if result is None:
        result = integrate(model, params, x0, control, sim.duration_s, dt, sim.output_interval_s, SIGNALS, progress)
    summaries = summarize(result, design, params, plants)
    for summary, extra in zip(summaries, physical_metrics(result, design, params)):
        summary.update(extra)
    return RunResult(design, ctrl.kind, result, summaries, params)
