"""Paper-mode plant: Velayudhan (2018) eq. (1)-(27) with the gas volume as input.

The nonlinear model integrates [V18] eq. (1)-(2) and (17)-(18) in Fossen's NED body
frame (x forward, z down, pitch bow-up positive), with

* hydrostatics of eq. (3)-(5) and (14)-(16) (hull buoyancy, bag lift (rho - rho_g) g V at
  the centre of lift),
* hydrodynamic derivatives of eq. (6)-(8), corrected as in docs/PHYSICS.md H2,
* the suction breakout force of eq. (9)-(12): the hull is held on the seabed while the
  lift is below (1 + k_p) G and before the breakout time; it lets go at t_b (S5),
* the gas volume V as a state driven by the commanded fill and purge rates (at local
  pressure, Fig. 13) and expanding with ascent by Boyle's law (isothermal, G1-G3, G7).

Surge is fixed (u = 0) as in [V18]; the horizontal drift along the tilted body axis is
still integrated for information.

The linear design model of eq. (19)-(27) is :func:`linear_model`, built from the same
parameters, in [V18]'s own frame: z up (height above the seabed), w positive up, and
pitch positive bow-down, the frame in which eq. (19) is consistent as printed (see
``docs/paper-mode.md``).

State layout (one row per run, shape ``(n_runs, N_STATES)``):

=====  ==========  =============================================  ======
index  name        meaning                                        unit
=====  ==========  =============================================  ======
0      depth       depth of the origin below the surface z_n      m
1      drift       horizontal position x_n                        m
2      theta       pitch, bow-up positive                         rad
3      w           body heave velocity, positive down             m/s
4      q           pitch rate, bow-up positive                    rad/s
5      volume      gas volume in the bags at local pressure       m^3
6      attached    1 while held by the seabed, else 0             -
7      t_load      time the lift first exceeded the wet weight    s
=====  ==========  =============================================  ======

Input layout, shape ``(n_runs, 2)``: ``[fill_rate, purge_opening]``: the inflow at local
pressure [m^3/s] and the purge-valve opening [-] (1 = the purge limit ``max_purge``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from refloat.constants import GASES
from refloat.models.layout import lift_point
from refloat.physics.bags import SHAPES, shape_volume
from refloat.physics.gas import ambient_pressure, boyle_expansion_rate, gas_density
from refloat.physics.hydrodynamics import Derivatives, dimensional_derivatives
from refloat.physics.hydrostatics import bag_lift, hull_buoyancy, wet_weight

__all__ = [
    "DEPTH", "DRIFT", "THETA", "W", "Q", "VOLUME", "ATTACHED", "T_LOAD", "N_STATES",
    "STATE_NAMES", "PaperParams", "stack_params", "params_from_scenario", "linear_model", "rhs",
    "initial_state", "flows", "neutral_volume", "trim_angle", "update_discrete", "observe", "measure", "to_paper_frame",
]

DEPTH, DRIFT, THETA, W, Q, VOLUME, ATTACHED, T_LOAD = range(8)
N_STATES = 8
STATE_NAMES = ("depth", "drift", "theta", "w", "q", "volume", "attached", "t_load")
#: Columns that must stay finite (t_load is +inf until the load builds up).
CONTINUOUS = slice(0, 6)


@dataclass(frozen=True)
class PaperParams:
    """Numbers of the paper-mode plant, SI, resolved from a scenario.

    Attributes carry units in their docstring names: masses [kg], lengths [m],
    forces [N], inertia [kg m^2], rates [m^3/s], times [s].
    """

    rho: float
    gravity: float
    p_atm: float
    temperature: float
    molar_mass: float
    water_depth: float
    target_depth: float
    mass: float
    inertia: float
    x_g: float
    z_g: float
    x_b: float
    z_b: float
    displacement: float
    compressibility: float
    lift_x: float
    lift_z: float
    bag_capacity: float
    k_p: float
    breakout_time: float
    breakout_from_load: bool
    max_fill: float
    max_purge: float
    derivatives: Derivatives
    mass_matrix_inv: np.ndarray = field(repr=False)

    @property
    def weight(self):
        """Weight of the hull W = m g [N]."""
        return self.mass * self.gravity

    @property
    def wet_weight(self):
        """Submerged weight G = W - rho g nabla [N]."""
        return wet_weight(self.mass, self.displacement, self.rho, self.gravity)


def params_from_scenario(scenario):
    """Paper-mode parameters from a validated :class:`refloat.scenario.schema.Scenario`.

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        The scenario.

    Returns
    -------
    PaperParams
        SI numbers for :func:`rhs` and :func:`linear_model`.
    """
    s = scenario
    rho, g = s.site.water_density_kg_m3, s.site.gravity_m_s2
    deriv = dimensional_derivatives(
        s.hydrodynamics.model_dump(exclude={"reference_speed_m_s"}),
        s.vessel.length_m, rho, s.hydrodynamics.reference_speed_m_s,
    )
    m, iy, xg = s.vessel.mass_kg, s.vessel.pitch_inertia_kg_m2, s.vessel.cg_x_m
    mass_matrix = np.array([
        [m - deriv.z_wdot, -m * xg - deriv.z_qdot],
        [-m * xg - deriv.m_wdot, iy - deriv.m_qdot],
    ])
    capacity = s.bags.count * shape_volume(SHAPES[s.bags.shape], s.bags.diameter_m, s.bags.length_m)
    lift_x, lift_z = lift_point(s)
    return PaperParams(
        rho=rho, gravity=g, p_atm=s.site.atmospheric_pressure_pa, temperature=s.site.water_temperature_k,
        molar_mass=GASES[s.bags.gas]["molar_mass"], water_depth=s.site.water_depth_m,
        target_depth=s.site.target_depth_m, mass=m, inertia=iy, x_g=xg, z_g=s.vessel.cg_z_m,
        x_b=s.vessel.cb_x_m, z_b=s.vessel.cb_z_m, displacement=s.vessel.displacement_m3,
        compressibility=s.vessel.compressibility_n_m, lift_x=lift_x, lift_z=lift_z,
        bag_capacity=float(capacity), k_p=float(s.seabed.breakout_factor), breakout_time=s.seabed.breakout_time_s,
        breakout_from_load=s.seabed.breakout_time_origin == "load", max_fill=s.actuators.max_fill_rate_m3_s,
        max_purge=s.actuators.max_purge_rate_m3_s, derivatives=deriv, mass_matrix_inv=np.linalg.inv(mass_matrix),
    )


def stack_params(params_list):
    """One :class:`PaperParams` whose numeric fields are arrays over a batch of plants.

    Used by Monte Carlo studies: each run has its own plant while the solver still
    advances all of them in one array. Fields equal across runs stay scalars.

    Parameters
    ----------
    params_list : sequence of PaperParams
        One per run.

    Returns
    -------
    PaperParams
        Fields of shape (n_runs,) (mass matrix (n_runs, 2, 2)) where they differ.
    """
    import dataclasses

    first = params_list[0]
    values = {}
    for f in dataclasses.fields(PaperParams):
        items = [getattr(p, f.name) for p in params_list]
        if f.name == "derivatives":
            values[f.name] = Derivatives(**{
                k: (np.array([getattr(d, k) for d in items]) if len({getattr(d, k) for d in items}) > 1 else getattr(first.derivatives, k))
                for k in Derivatives.__dataclass_fields__
            })
        elif f.name == "mass_matrix_inv":
            stacked = np.stack(items)
            values[f.name] = stacked if np.ptp(stacked, axis=0).max() > 0 else first.mass_matrix_inv
        elif isinstance(items[0], (bool, np.bool_)):
            if len(set(items)) > 1:
                raise ValueError(f"{f.name}: cannot vary within one batch")
            values[f.name] = items[0]
        else:
            arr = np.asarray(items, dtype=float)
            values[f.name] = arr if np.ptp(arr) > 0 else items[0]
    return PaperParams(**values)


def gas_density_at(depth, p):
    """Gas density in the bags at a depth [kg/m^3] (bags at the vessel's depth, ASSUMED)."""
    return gas_density(ambient_pressure(depth, p.rho, p.gravity, p.p_atm), p.temperature, p.molar_mass)


def neutral_volume(depth, p, extra_load=0.0):
    """Gas volume whose net lift balances the wet weight (plus ``extra_load``) at a depth.

    Parameters
    ----------
    depth : array-like
        Depth of the bags [m].
    p : PaperParams
        Plant parameters.
    extra_load : array-like
        Additional downward load to balance, e.g. the suction k_p G [N].

    Returns
    -------
    numpy.ndarray
        Gas volume at local pressure [m^3].
    """
    height = p.water_depth - np.asarray(depth, dtype=float)
    load = p.weight - hull_buoyancy(p.displacement, height, p.rho, p.gravity, p.compressibility) + extra_load
    return load / ((p.rho - gas_density_at(depth, p)) * p.gravity)


def trim_angle(p):
    """Static pitch of the free-floating vessel at neutral buoyancy [rad] (NED, bow-up).

    The bags carry the wet weight at the centre of lift; the trim balances their moment
    against the restoring arm: tan(theta) = (sum x B - x_g W) / -(sum z B - z_g W) (B2).
    The linear model of eq. (19) drops this constant moment (B3), so the SMC needs it in
    its desired state to hold the depth without an offset.

    Parameters
    ----------
    p : PaperParams
        Plant parameters.

    Returns
    -------
    float
        Trim angle [rad].
    """
    hull_b = p.rho * p.gravity * p.displacement
    g_wet = p.wet_weight
    moment_x = p.x_b * hull_b + p.lift_x * g_wet - p.x_g * p.weight
    moment_z = p.z_b * hull_b + p.lift_z * g_wet - p.z_g * p.weight
    return float(np.arctan2(moment_x, -moment_z))


def linear_model(p, design_depth=None):
    """Linear design model of [V18] eq. (19)-(27) in [V18]'s frame.

    States ``x_s = [q, theta, w, z]`` (pitch rate and pitch bow-down positive, heave
    velocity up, height above the seabed), input ``u_c = V`` (gas volume in excess of
    neutral, B3).

    Parameters
    ----------
    p : PaperParams
        Plant parameters.
    design_depth : float, optional
        Depth at which rho_g of eq. (23) is taken [m]; default the seabed.

    Returns
    -------
    A : numpy.ndarray
        System matrix M0^-1 A0, shape (4, 4).
    B : numpy.ndarray
        Input matrix M0^-1 B0, shape (4, 1).
    M0, A0, B0 : numpy.ndarray
        The matrices of eq. (21)-(23).
    """
    d = p.derivatives
    depth = p.water_depth if design_depth is None else design_depth
    rho_g = float(gas_density_at(depth, p))
    m, xg = p.mass, p.x_g
    # z_B B - z_G W in [V18]'s up-positive z: hull CB, bags carrying the wet weight at
    # neutral, and the weight at the CG; NED z values change sign.
    g_wet = p.wet_weight
    hull_b = p.rho * p.gravity * p.displacement
    stiffness_arm = -(p.z_b * hull_b + p.lift_z * g_wet) + p.z_g * p.weight
    m0 = np.array([
        [-m * xg - d.z_qdot, 0.0, m - d.z_wdot, 0.0],
        [p.inertia - d.m_qdot, 0.0, -m * xg - d.m_wdot, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0, 0.0],
    ])
    a0 = np.array([
        [d.z_q, 0.0, d.z_w, 0.0],
        [d.m_q, -(1.0 + p.k_p) * stiffness_arm, d.m_w, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [1.0, 0.0, 0.0, 0.0],
    ])
    b0 = np.array([[(p.rho - rho_g) * p.gravity], [-(p.rho - rho_g) * p.gravity * p.lift_x], [0.0], [0.0]])
    m0_inv = np.linalg.inv(m0)
    return m0_inv @ a0, m0_inv @ b0, m0, a0, b0


def initial_state(p, n_runs=1, initial_volume=0.0):
    """State of vessels resting on the seabed, shape ``(n_runs, N_STATES)``.

    Parameters
    ----------
    p : PaperParams
        Plant parameters.
    n_runs : int
        Batch size.
    initial_volume : float or array-like
        Gas already in the bags [m^3].

    Returns
    -------
    numpy.ndarray
        Initial state.
    """
    x = np.zeros((n_runs, N_STATES))
    x[:, DEPTH] = p.water_depth
    x[:, VOLUME] = initial_volume
    x[:, ATTACHED] = 1.0
    x[:, T_LOAD] = np.inf
    return x


def rhs(t, x, u, p):
    """Time derivative of the paper-mode state, dx/dt = f(t, x, u, params).

    Parameters
    ----------
    t : float
        Time [s] (the model is autonomous; kept for the standard signature).
    x : numpy.ndarray
        State, shape ``(n_runs, N_STATES)`` (see module docstring).
    u : numpy.ndarray
        ``[fill_rate, purge_opening]``, shape ``(n_runs, 2)`` [m^3/s, -].
    p : PaperParams
        Plant parameters.

    Returns
    -------
    numpy.ndarray
        dx/dt, same shape as ``x``.
    """
    depth, theta, w, q, vol = x[:, DEPTH], x[:, THETA], x[:, W], x[:, Q], x[:, VOLUME]
    free = 1.0 - x[:, ATTACHED]
    d = p.derivatives
    pressure = ambient_pressure(depth, p.rho, p.gravity, p.p_atm)
    rho_g = gas_density(pressure, p.temperature, p.molar_mass)
    lift = bag_lift(vol, p.rho, rho_g, p.gravity)
    hull_b = hull_buoyancy(p.displacement, p.water_depth - depth, p.rho, p.gravity, p.compressibility)
    cos_t, sin_t = np.cos(theta), np.sin(theta)
    weight = p.weight
    # eq. (1)-(2) right-hand sides in NED body axes (B2; H2 damping; Coriolis of eq. 1-2)
    heave_force = (weight - hull_b - lift) * cos_t + d.z_w * w + d.z_q * q + p.mass * p.z_g * q * q
    pitch_moment = (
        (p.z_b * hull_b + p.lift_z * lift - p.z_g * weight) * sin_t
        + (p.x_b * hull_b + p.lift_x * lift - p.x_g * weight) * cos_t
        + d.m_w * w + d.m_q * q - p.mass * p.z_g * w * q
    )
    minv = p.mass_matrix_inv  # (2, 2), or (n_runs, 2, 2) for a batch of plants
    dx = np.zeros_like(x)
    dx[:, W] = free * (minv[..., 0, 0] * heave_force + minv[..., 0, 1] * pitch_moment)
    dx[:, Q] = free * (minv[..., 1, 0] * heave_force + minv[..., 1, 1] * pitch_moment)
    depth_rate = free * w * cos_t  # eq. (17), R2 with u = 0
    dx[:, DEPTH] = depth_rate
    dx[:, DRIFT] = free * w * sin_t
    dx[:, THETA] = free * q  # eq. (18)
    dx[:, VOLUME] = u[:, 0] - u[:, 1] * p.max_purge + boyle_expansion_rate(vol, pressure, -depth_rate, p.rho, p.gravity)
    return dx


def measure(x, p):
    """Signals the controllers see (noise-free in paper mode).

    Parameters
    ----------
    x : numpy.ndarray
        State, shape ``(n_runs, N_STATES)``.
    p : PaperParams
        Plant parameters.

    Returns
    -------
    dict of numpy.ndarray
        ``depth`` [m], ``height`` above the seabed [m], ``ascent_rate`` (earth frame, up) [m/s],
        ``theta`` [rad], ``q`` [rad/s], ``w`` [m/s], ``volume`` [m^3], ``attached`` [bool].
    """
    depth = x[:, DEPTH]
    return {
        "depth": depth,
        "height": p.water_depth - depth,
        "ascent_rate": -x[:, W] * np.cos(x[:, THETA]) * (1.0 - x[:, ATTACHED]),
        "theta": x[:, THETA],
        "q": x[:, Q],
        "w": x[:, W],
        "volume": x[:, VOLUME],
        "attached": x[:, ATTACHED] > 0.5,
    }


def to_paper_frame(x, p):
    """The design-model state ``[q, theta, w, z]`` of eq. (24) from the NED state.

    Parameters
    ----------
    x : numpy.ndarray
        State, shape ``(n_runs, N_STATES)``.
    p : PaperParams
        Plant parameters.

    Returns
    -------
    numpy.ndarray
        Shape ``(n_runs, 4)``: pitch rate and pitch bow-down positive [rad/s, rad],
        heave velocity up [m/s], height above the seabed [m].
    """
    return np.column_stack([-x[:, Q], -x[:, THETA], -x[:, W], p.water_depth - x[:, DEPTH]])


def update_discrete(t, x, p):
    """Discrete events after a step: breakout (S5), bag spill (G5), surfacing, re-landing.

    The hull is held on the seabed (S1) while the bag lift is below the wet weight plus
    the suction R = k_p G of eq. (9). The suction holds until the breakout time t_b
    ([V18]: 100 s, counted from t = 0, or from when the lift first exceeds G with
    ``breakout_from_load``), after which the lift need only exceed G. Open bags spill
    whatever gas exceeds their capacity.

    Parameters
    ----------
    t : float
        Time at the end of the step [s].
    x : numpy.ndarray
        State, shape ``(n_runs, N_STATES)``; modified in place and returned.
    p : PaperParams
        Plant parameters.

    Returns
    -------
    x : numpy.ndarray
        The updated state.
    events : dict of numpy.ndarray of bool
        ``breakout``, ``surfaced``, ``resettled`` for each run.
    """
    np.clip(x[:, VOLUME], 0.0, p.bag_capacity, out=x[:, VOLUME])
    attached = x[:, ATTACHED] > 0.5
    depth = x[:, DEPTH]
    lift = bag_lift(x[:, VOLUME], p.rho, gas_density_at(depth, p), p.gravity)
    load = p.weight - hull_buoyancy(p.displacement, p.water_depth - depth, p.rho, p.gravity, p.compressibility)
    newly_loaded = attached & (lift > load) & np.isinf(x[:, T_LOAD])
    x[newly_loaded, T_LOAD] = t
    release_time = p.breakout_time + (x[:, T_LOAD] if p.breakout_from_load else 0.0)
    suction = np.where(t < release_time, p.k_p * p.wet_weight, 0.0)
    breakout = attached & (lift - load - suction > 0.0)
    x[breakout, ATTACHED] = 0.0
    free = ~attached
    resettled = free & (depth >= p.water_depth) & (x[:, W] > 0.0)
    x[resettled, DEPTH] = p.water_depth
    x[resettled, W] = 0.0
    # the hull's origin or the bags' centre of lift (the only bag point the lumped model has) at z = 0
    theta = x[:, THETA]
    bag_depth = x[:, DEPTH] + p.lift_z * np.cos(theta) - p.lift_x * np.sin(theta)
    hull_out = x[:, DEPTH] <= 0.0
    surfaced = free & (hull_out | (bag_depth <= 0.0))
    part = np.where(hull_out, 0, 1)
    return x, {"breakout": breakout, "surfaced": surfaced, "resettled": resettled, "surfaced_part": part}


def surfaced_part_name(code):
    """``hull`` (the origin) or ``bags`` (their lumped centre of lift) for a surfacing code."""
    return "hull" if int(code) == 0 else "bags"


def flows(x, u, p):
    """Gas flows at local pressure for logging (Fig. 13).

    Parameters
    ----------
    x : numpy.ndarray
        State, shape ``(n_runs, N_STATES)``.
    u : numpy.ndarray
        ``[fill_rate, purge_opening]``, shape ``(n_runs, 2)``.
    p : PaperParams
        Plant parameters.

    Returns
    -------
    dict of numpy.ndarray
        ``fill_rate`` and ``purge_rate`` [m^3/s].
    """
    return {"fill_rate": u[:, 0], "purge_rate": u[:, 1] * p.max_purge}


#: The solver's name for :func:`measure`.
observe = measure
