"""Supervisory fuzzy controller of [V18] section 3.3 and the lift controllers built on it.

The supervisor reads the depth error z_e (commanded minus measured, in [V18]'s upward
height coordinate, so z_e > 0 while the vessel is below its target) and the rate of that
error. Its output u selects and scales the sub-controllers (Table 2): u > 0 lets the
sliding-mode controller fill the bags, u < 0 lets the PID open the purge valves, and
u = Z leaves both off.

**Sign of the rate input.** [V18] calls the second input "depth rate (w)". Table 1 is a
PD-type table (the output index is the sum of the two input indices), which is stable
only if the rate input is d(z_e)/dt = -(ascent rate): a vessel rising fast then reads NB
and the table purges. Feeding +ascent rate turns the table into positive feedback on
velocity and the ascent runs away; ``tests/test_paper_mode.py`` shows it.

**Authority.** |u| scales the selected sub-controller's authority as
``min(1, authority_gain * |u|)``: with the default gain 4, the sub-controller has its full
authority from |u| = 0.25 (between PS and PM) and fades out linearly towards Z.
[V18] does not say how |u| scales each sub-controller.
"""

from __future__ import annotations

import os

import numpy as np

from refloat.control.pid import PurgePID
from refloat.control.smc import SlidingModeController, default_poles
from refloat.models.paper import linear_model, neutral_volume, trim_angle

__all__ = ["FuzzySupervisor", "LiftController", "build_controller", "CONTROLLER_TYPES"]

CONTROLLER_TYPES = ("supervisor", "smc", "pid", "uncontrolled")


class FuzzySupervisor:
    """Mamdani supervisor on (depth error, its rate) with input scaling.

    Parameters
    ----------
    system : refloat.fuzzy.FuzzySystem or object with ``evaluate``
        Two-input, one-output fuzzy system on normalised universes [-1, 1].
    depth_error_scale : float
        Depth error mapped to +/-1 [m]; larger errors saturate.
    rate_scale : float
        Error rate mapped to +/-1 [m/s].
    sample_time : float
        Sample time [s].
    rate_sign : int
        +1 feeds d(z_e)/dt (correct); -1 feeds its negative (demonstration of instability).
    """

    def __init__(self, system, depth_error_scale, rate_scale, sample_time, rate_sign=1):
        self.system = system
        self.depth_error_scale = float(depth_error_scale)
        self.rate_scale = float(rate_scale)
        self.sample_time = float(sample_time)
        self.rate_sign = int(rate_sign)

    def step(self, depth_error, depth_error_rate):
        """Supervisor output u in [-1, 1], shape (n_runs,).

        Parameters
        ----------
        depth_error : numpy.ndarray
            z_e, target height minus height [m].
        depth_error_rate : numpy.ndarray
            d(z_e)/dt = -ascent rate [m/s].

        Returns
        -------
        numpy.ndarray
            Normalised control action u [-].
        """
        x = np.empty((np.shape(depth_error)[0], 2))
        x[:, 0] = np.clip(depth_error / self.depth_error_scale, -1.0, 1.0)
        x[:, 1] = np.clip(self.rate_sign * depth_error_rate / self.rate_scale, -1.0, 1.0)
        return self.system.evaluate(x)[:, 0]


class LiftController:
    """The lift controller: supervisor over SMC inflow and PID purge, or a baseline.

    Kinds (``kind``):

    * ``"supervisor"`` - [V18]: the fuzzy supervisor gates the SMC (fill) and the PID (purge).
    * ``"smc"`` - the primary controller alone: SMC inflow, purge valves shut.
    * ``"pid"`` - the secondary controller alone: fill at the maximum rate until breakout,
      then only the purge PID.
    * ``"uncontrolled"`` - fill at the maximum rate until breakout, then hold the gas.

    The SMC's volume demand is the neutral volume at the current depth (with the
    estimated suction k_p G added while the hull sits on the seabed: the "buoyancy
    requirement based on the hydrostatic force due to weight, buoyancy and suction" of
    [V18] section 3.1) plus the u_c of eq. (29). The desired state holds the static trim
    angle, which eq. (19) leaves out (B3); without it the SMC settles with a depth offset
    of s_theta * trim. The fill rate closes the gap between the
    demand and the gas in the bags within one sample, within the fill limit.
    The PID opens the purge valves "in accordance with the excess buoyancy" ([V18]
    section 3.2): its error is the gas volume beyond the SMC's demand, so the purge
    removes the breakout excess and the Boyle expansion and both sub-controllers pursue
    the SMC's sliding trajectory. (Farrell's device regulates the ascent rate from
    differenced pressure; in paper mode the bag volume is the model's input and known.)

    Parameters
    ----------
    kind : str
        One of ``CONTROLLER_TYPES``.
    plant : refloat.models.paper.PaperParams
        Plant parameters (for the neutral-volume feedforward and actuator limits).
    smc : SlidingModeController
        Primary controller.
    pid : PurgePID
        Secondary controller.
    supervisor : FuzzySupervisor or None
        Supervisor (required for ``kind="supervisor"``).
    authority_gain : float
        Sub-controller authority = min(1, authority_gain |u|) [-].
    suction_factor : float, optional
        Suction the demand allows for while the hull is held, as a multiple of G [-]:
        default k_p ([V18]: fill to (1 + k_p) G); a staged breakout
        (``controller.staged_breakout_fraction``) fills only to just above G.
    """

    def __init__(self, kind, plant, smc, pid, supervisor=None, authority_gain=4.0, suction_factor=None):
        if kind not in CONTROLLER_TYPES:
            raise ValueError(f"controller.type: unknown controller '{kind}'; choose one of {', '.join(CONTROLLER_TYPES)}")
        if kind == "supervisor" and supervisor is None:
            raise ValueError("controller.type = 'supervisor' needs a fuzzy supervisor")
        self.kind = kind
        self.plant = plant
        self.smc = smc
        self.pid = pid
        self.supervisor = supervisor
        self.authority_gain = float(authority_gain)
        self.sample_time = smc.sample_time
        self.n_runs = 0
        self.trim = -trim_angle(plant)
        # suction allowed for in the demand while attached, as a multiple of G: k_p ([V18]), or the
        # staged-breakout fraction (fill to just above G and let the suction let go with time)
        self.suction_factor = float(plant.k_p if suction_factor is None else suction_factor)

    def reset(self, n_runs):
        """Prepare for a batch of ``n_runs``."""
        self.n_runs = n_runs
        self.pid.reset(n_runs)
        self.previous_depth_error = np.full(n_runs, np.nan)

    def step(self, t, meas, design_state):
        """Actuator commands for one sample.

        Parameters
        ----------
        t : float
            Time [s].
        meas : dict of numpy.ndarray
            Measurements (see :func:`refloat.models.paper.measure`).
        design_state : numpy.ndarray
            Design-model state [q, theta, w, z], shape (n_runs, 4).

        Returns
        -------
        commands : numpy.ndarray
            ``[fill_rate, purge_opening]``, shape (n_runs, 2): inflow demand at local
            pressure [m^3/s] and purge-valve opening command [-].
        signals : dict of numpy.ndarray
            Internal signals for logging: ``fuzzy_u`` [-], ``volume_demand`` [m^3],
            ``valve_opening`` [-].
        """
        p = self.plant
        depth = meas["depth"]
        attached = meas["attached"]
        height_error = depth - p.target_depth  # z_e: target height minus height [m]
        ascent = meas["ascent_rate"]
        error_rate = -ascent  # d(z_e)/dt [m/s]
        target = np.zeros_like(design_state)
        target[:, 1] = self.trim  # [V18] frame: bow-down positive
        target[:, 3] = p.water_depth - p.target_depth
        suction_estimate = np.where(attached, self.suction_factor * p.wet_weight, 0.0)
        demand = neutral_volume(depth, p, suction_estimate) + self.smc.volume(design_state, target)
        gap_fill = np.clip((demand - meas["volume"]) / self.sample_time, 0.0, p.max_fill)
        excess = meas["volume"] - demand  # gas beyond the SMC's demand [m^3]

        n = depth.shape[0]
        fill = np.zeros(n)
        purge = np.zeros(n)
        opening = np.zeros(n)
        fuzzy_u = np.zeros(n)
        if self.kind == "supervisor":
            fuzzy_u = self.supervisor.step(height_error, error_rate)
            authority = np.minimum(1.0, self.authority_gain * np.abs(fuzzy_u))
            filling = fuzzy_u > 0
            purging = fuzzy_u < 0
            opening = self.pid.step(excess, 0.0, active=purging)
            fill = np.where(filling, authority * gap_fill, 0.0)
            purge = np.where(purging, authority * opening, 0.0)
        elif self.kind == "smc":
            fill = gap_fill
        elif self.kind == "pid":
            opening = self.pid.step(excess, 0.0, active=~attached)
            fill = np.where(attached, p.max_fill, 0.0)
            purge = np.where(attached, 0.0, opening)
        else:  # uncontrolled
            fill = np.where(attached, p.max_fill, 0.0)
        commands = np.column_stack([fill, purge])
        return commands, {"fuzzy_u": fuzzy_u, "volume_demand": demand, "valve_opening": opening}


def build_controller(scenario, plant, kind=None):
    """Build the lift controller a scenario asks for.

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        The scenario (``controller`` section).
    plant : refloat.models.paper.PaperParams
        Plant parameters.
    kind : str, optional
        Override of ``scenario.controller.type``.

    Returns
    -------
    LiftController
        Ready to ``reset`` and ``step``.
    """
    c = scenario.controller
    design_depth = plant.water_depth if c.smc.design_depth == "initial" else plant.target_depth
    a, b, *_ = linear_model(plant, design_depth)
    smc = SlidingModeController(a, b, default_poles(a, c.smc.heave_pole), c.smc.eta_m_s, c.smc.boundary_layer_m, c.sample_time_s)
    pid = PurgePID(c.pid.kp_1_m3, c.pid.ki_1_m3_s, c.pid.kd_s_m3, c.sample_time_s, c.pid.derivative_filter_s)
    kind = kind or c.type
    supervisor = None
    if kind == "supervisor":
        supervisor = FuzzySupervisor(
            load_supervisor_system(c.supervisor), c.supervisor.depth_error_scale_m, c.supervisor.rate_scale_m_s,
            c.sample_time_s, c.supervisor.rate_sign,
        )
    from refloat.control.design import AUTHORITY_GAIN  # docs/design.md D9: not plant dependent

    return LiftController(kind, plant, smc, pid, supervisor, AUTHORITY_GAIN, suction_factor=c.staged_breakout_fraction)


def load_supervisor_system(settings):
    """The fuzzy system of the supervisor: packaged [V18] table or a user's file.

    Parameters
    ----------
    settings : refloat.scenario.schema.SupervisorSettings
        Variant, optional file and lookup-table size.

    Returns
    -------
    object with ``evaluate((n, 2)) -> (n, 1)``
        Exact system or its lookup table.
    """
    from refloat import fuzzy

    key = None
    if settings.lookup_table_points > 1:  # a table is costly to sample (~0.5 s): keep the last few
        source = ("variant", settings.variant)
        if settings.fis_file:
            stat = os.stat(settings.fis_file)
            source = ("file", os.path.realpath(settings.fis_file), stat.st_mtime_ns, stat.st_size)
        key = (source, settings.lookup_table_points)
        if key in _LOOKUP_CACHE:
            return _LOOKUP_CACHE[key]
    if settings.fis_file:
        system = fuzzy.read_any(settings.fis_file)
    else:
        system = fuzzy.paper_supervisor(settings.variant)
    if key is not None:
        system = fuzzy.compile_lookup(system, settings.lookup_table_points)
        for arr in (system.lo, system.hi, system.table, system.max_abs_error):
            if isinstance(arr, np.ndarray):
                arr.setflags(write=False)  # shared by every controller built from it
        while len(_LOOKUP_CACHE) >= _LOOKUP_CACHE_SIZE:
            _LOOKUP_CACHE.pop(next(iter(_LOOKUP_CACHE)))
        _LOOKUP_CACHE[key] = system
    return system


#: Lookup tables by (source, points), oldest first; a changed .fis file (mtime, size) misses.
_LOOKUP_CACHE: dict = {}
_LOOKUP_CACHE_SIZE = 8
