"""Supervisory fuzzy controller of [V18] section 3.3 (docs/PHYSICS.md C5) and the lift controllers built on it.

The supervisor reads the depth error z_e (commanded minus measured, in [V18]'s upward
height coordinate, so z_e > 0 while the vessel is below its target) and the rate of that
error. Its output u selects and scales the sub-controllers (Table 2): u > 0 lets the
sliding-mode controller fill the bags, u < 0 lets the PID open the purge valves, and
u = Z leaves both off.

**Sign of the rate input.** [V18] calls the second input "depth rate (w)". Table 1 is a
PD-type table (the output index is the sum of the two input indices), which is stable
only if the rate input is d(z_e)/dt = -(ascent rate): a vessel rising fast then reads NB
and the table purges. Feeding +ascent rate turns the table into positive feedback on
velocity and the ascent runs away; ``tests/validation/test_paper_mode.py`` shows it.

**Authority.** |u| scales the selected sub-controller's authority as
``min(1, authority_gain * |u|)``: with the default gain 4, the sub-controller has its full
authority from |u| = 0.25 (between PS and PM) and fades out linearly towards Z.
[V18] does not say how |u| scales each sub-controller.
"""

from __future__ import annotations

import os

import numpy as np

from refloat import fuzzy
from refloat._jit import compiled, jitable
from refloat.control import kinds
from refloat.control.observer import (
    INITIAL_STATE, N_OBSERVER_STATE, OBSERVER_FIELDS, OFF_VALUES, mark_saturation, observer_update, release_vent_opening, releasing,
    suction_allowance,
)
from refloat.control.pid import N_PID_STATE, PurgePID, pid_step
from refloat.control.protocol import ControllerFunctions, RecordController
from refloat.control.smc import SlidingModeController, default_poles, saturation, smc_volume
from refloat.fuzzy.compiled import empty_pack, evaluate_pair, workspace
from refloat.contracts.measurement import (
    C_FILL, C_PURGE, C_TRIM, M_ASCENT_RATE, M_ATTACHED, M_DEPTH, M_Q, M_THETA, M_VOLUME, M_W,
)
from refloat.models.paper import gas_density_at, linear_model, neutral_gas_volume, trim_angle
from refloat.physics.hydrostatics import wet_weight
from refloat.physics.numeric import clip
from refloat.plan.design import AUTHORITY_GAIN
from refloat.plan.observer import observer_gains

__all__ = ["FuzzySupervisor", "LiftController", "build_controller", "CONTROLLER_TYPES", "LIFT_RECORD", "lift_step",
           "lift_workspace", "LIFT", "SIGNAL_NAMES", "load_supervisor_system", "supervisor_inputs"]

#: The kinds this module builds (:mod:`refloat.control.kinds`), in the order of the record's ``kind`` codes.
CONTROLLER_TYPES = kinds.built_by(f"{__name__}:build_controller")
#: The kinds as the record's ``kind`` codes (their index in CONTROLLER_TYPES).
SUPERVISOR, SMC, PID, UNCONTROLLED = range(len(CONTROLLER_TYPES))
#: The kind run under the fuzzy supervisor ([V18]'s).
_SUPERVISED = CONTROLLER_TYPES[SUPERVISOR]
#: The lift controller's logged signals: supervisor output [-], SMC volume demand [m^3], PID
#: valve opening [-].
SIGNAL_NAMES = ("fuzzy_u", "volume_demand", "valve_opening")

#: One run's lift-controller parameters (SI): its design plant's numbers for the neutral-volume
#: feedforward, the SMC, the PID and the supervisor's input scaling.
LIFT_RECORD = np.dtype([
    ("kind", "i8"), ("rho", "f8"), ("gravity", "f8"), ("p_atm", "f8"), ("temperature", "f8"), ("molar_mass", "f8"),
    ("water_depth", "f8"), ("target_depth", "f8"), ("mass", "f8"), ("displacement", "f8"),
    ("compressibility", "f8"), ("rho_reference", "f8"), ("suction_factor", "f8"), ("max_fill", "f8"),
    ("trim", "f8"), ("k", "f8", (4,)), ("s", "f8", (4,)), ("s_b", "f8"), ("eta", "f8"), ("boundary_layer", "f8"),
    ("sample_time", "f8"), ("authority_gain", "f8"), ("pid_kp", "f8"), ("pid_ki", "f8"), ("pid_kd", "f8"),
    ("pid_dt", "f8"), ("pid_filter", "f8"), ("pid_low", "f8"), ("pid_high", "f8"), ("z_scale", "f8"),
    ("r_scale", "f8"), ("r_sign", "f8"),
] + OBSERVER_FIELDS, align=True)

# per-run controller state: the PID's memory, then the supervisor's last inputs and output, then the
# buoyancy-error observer's and the stepped breakout's block (refloat.control.observer)
_Z_LAST, _R_LAST, _U_LAST = N_PID_STATE, N_PID_STATE + 1, N_PID_STATE + 2
OBSERVER_OFFSET = N_PID_STATE + 3
N_LIFT_STATE = OBSERVER_OFFSET + N_OBSERVER_STATE


@jitable
def supervisor_inputs(depth_error, depth_error_rate, depth_error_scale, rate_scale, rate_sign):
    """The supervisor's normalised inputs, each saturated to [-1, 1] [-].

    Parameters
    ----------
    depth_error : float
        z_e, target height minus height (= depth minus target depth) [m].
    depth_error_rate : float
        d(z_e)/dt = -ascent rate [m/s].
    depth_error_scale, rate_scale : float
        The error and the rate mapped to 1 [m, m/s].
    rate_sign : float
        +1 feeds d(z_e)/dt (correct); -1 its negative (the demonstration of instability).

    Returns
    -------
    tuple of float
        (z_in, r_in) [-].
    """
    return saturation(depth_error / depth_error_scale), saturation(rate_sign * depth_error_rate / rate_scale)


@jitable
def _pid(cp, error, active, cs):
    return pid_step(error, 0.0, active, cp["pid_kp"], cp["pid_ki"], cp["pid_kd"], cp["pid_dt"], cp["pid_filter"],
                    cp["pid_low"], cp["pid_high"], cs)


@jitable(refcounted=False)  # allocates nothing; called every sample with the packed system's many arrays
def lift_step(t, y, cp, cs, cd, cw, u, sig):
    """One sample of the lift controller (the class :class:`LiftController` describes the kinds).

    Parameters
    ----------
    t : float
        Time [s].
    y : numpy.ndarray
        Measurement (:mod:`refloat.contracts.measurement`).
    cp : numpy.void or numba record
        Parameters (:data:`LIFT_RECORD`).
    cs : numpy.ndarray
        State (PID memory, the supervisor's last sample), changed in place.
    cd : refloat.fuzzy.compiled.Packed
        The supervisor's packed fuzzy system or lookup table (``system.pack()``; an empty pack
        for the other kinds).
    cw : refloat.fuzzy.compiled.Workspace
        Its scratch (:func:`lift_workspace`).
    u : numpy.ndarray
        Output: ``[fill_rate, purge_opening, trim]`` [m^3/s, -, -] (trim 0).
    sig : numpy.ndarray
        Output: ``fuzzy_u`` [-], ``volume_demand`` [m^3], ``valve_opening`` [-].
    """
    depth = y[M_DEPTH]
    attached = y[M_ATTACHED] > 0.5
    volume = y[M_VOLUME]
    dump = False
    allowance = 0.0
    # design-state error [q, theta, w, z] in [V18]'s frame (bow-down, up positive) against the
    # target [0, trim, 0, water depth - target depth]
    e0 = -y[M_Q]
    e1 = -y[M_THETA] - cp["trim"]
    e2 = -y[M_W]
    e3 = (cp["water_depth"] - depth) - (cp["water_depth"] - cp["target_depth"])
    rho = cp["rho"]
    g = cp["gravity"]
    if cp["est_on"] > 0.5 or cp["brk_on"] > 0.5:
        # the estimated buoyancy error joins the load the neutral volume carries; the suction
        # allowance steps up with hold points while held and ramps out after release (D17, D18)
        dump = releasing(t, attached, cp, cs, OBSERVER_OFFSET)
        allowance = suction_allowance(t, attached, volume, wet_weight(cp["mass"], cp["displacement"], rho, g), cp, cs,
                                      OBSERVER_OFFSET)
        # the load the observer knows of besides the plan's weight: the residual suction that decays after
        # release (physical S4); paper mode's seabed lets go at once (S5) and only the demand ramps
        known = allowance if (attached or cp["est_decay"] > 0.5) else 0.0
        f_hat = observer_update(t, depth, volume, attached, known, cp, cs, OBSERVER_OFFSET) \
            if cp["est_on"] > 0.5 else 0.0
        suction = allowance + f_hat
    else:  # the plan taken as the truth ([V18]; bit for bit as before the observer)
        suction = cp["suction_factor"] * wet_weight(cp["mass"], cp["displacement"], rho, g) if attached else 0.0
    neutral = neutral_gas_volume(depth, cp["water_depth"], cp["mass"], cp["displacement"], cp["compressibility"],
                                 cp["rho_reference"], rho, g, cp["p_atm"], cp["temperature"], cp["molar_mass"],
                                 suction)
    demand = neutral + smc_volume(e0, e1, e2, e3, cp["k"], cp["s"], cp["s_b"], cp["eta"], cp["boundary_layer"])
    gap_fill = clip((demand - volume) / cp["sample_time"], 0.0, cp["max_fill"])
    excess = volume - demand  # gas beyond the SMC's demand [m^3]
    kind = cp["kind"]
    fill = 0.0
    purge = 0.0
    opening = 0.0
    fuzzy_u = 0.0
    if kind == SUPERVISOR:
        z_in, r_in = supervisor_inputs(depth - cp["target_depth"], -y[M_ASCENT_RATE], cp["z_scale"], cp["r_scale"],
                                       cp["r_sign"])
        if cs[_Z_LAST] == z_in and cs[_R_LAST] == r_in:  # same inputs as last sample: same output
            fuzzy_u = cs[_U_LAST]
        else:
            fuzzy_u = evaluate_pair(cd, z_in, r_in, cw)
            cs[_Z_LAST] = z_in
            cs[_R_LAST] = r_in
            cs[_U_LAST] = fuzzy_u
        gain = cp["authority_gain"] * abs(fuzzy_u)
        authority = gain if (gain != gain or gain < 1.0) else 1.0  # numpy.minimum(1, .) (NaN propagates)
        purging = fuzzy_u < 0
        dumping = dump and excess > 0.0  # the breakout gas goes as the residual suction lets go of it
        opening = _pid(cp, excess, purging or dumping, cs)
        fill = authority * gap_fill if fuzzy_u > 0 else 0.0
        if dumping:
            purge = min(opening + release_vent_opening(allowance, depth, cp), cp["pid_high"])
        else:
            purge = authority * opening if purging else 0.0
    elif kind == SMC:
        fill = gap_fill
    elif kind == PID:
        opening = _pid(cp, excess, not attached, cs)
        fill = cp["max_fill"] if attached else 0.0
        purge = 0.0 if attached else opening
    else:  # UNCONTROLLED
        fill = cp["max_fill"] if attached else 0.0
    u[C_FILL] = fill
    u[C_PURGE] = purge
    u[C_TRIM] = 0.0  # the paper's controllers do not trim
    if cp["est_on"] > 0.5:
        mark_saturation((fill > 0.0 and fill >= cp["max_fill"]) or (purge > 0.0 and purge >= cp["pid_high"]), cs,
                        OBSERVER_OFFSET)
    sig[0] = fuzzy_u
    sig[1] = demand
    sig[2] = opening


@jitable
def lift_workspace(cd):
    """The lift controller's scratch for one run: the supervisor's."""
    return workspace(cd)


#: The lift controller's functions for the compiled loop.
LIFT = ControllerFunctions(lift_step, lift_workspace, "lift controller")


@compiled
def _lift_batch(t, Y, CP, CS, cd, U, SIG):
    for i in range(Y.shape[0]):
        cw = lift_workspace(cd)
        lift_step(t, Y[i], CP[i], CS[i], cd, cw, U[i], SIG[i])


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
        pairs = [supervisor_inputs(e, r, self.depth_error_scale, self.rate_scale, self.rate_sign)
                 for e, r in zip(np.ravel(depth_error), np.ravel(depth_error_rate))]
        return self.system.evaluate(np.array(pairs, dtype=float).reshape(-1, 2))[:, 0]


class LiftController(RecordController):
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
    observer : refloat.plan.observer.ObserverGains, optional
        The buoyancy-error observer's and the stepped breakout's numbers (docs/design.md D17, D18).
    estimate : bool
        Whether the observer's estimate corrects the demand (``controller.estimator = "observer"``).
    """

    def __init__(self, kind, plant, smc, pid, supervisor=None, authority_gain=4.0, suction_factor=None,
                 observer=None, estimate=False):
        if kind not in CONTROLLER_TYPES:
            raise ValueError(f"controller.type: unknown controller '{kind}'; choose one of {', '.join(CONTROLLER_TYPES)}")
        if kind == _SUPERVISED and supervisor is None:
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
        self.observer = observer
        self.estimate = bool(estimate and observer is not None)

    def reset(self, n_runs):
        """Prepare for a batch of ``n_runs``: clear the PID and the supervisor's memory."""
        self.n_runs = n_runs
        self.pid.reset(n_runs)
        self.state = np.full((n_runs, N_LIFT_STATE), np.nan)
        self.state[:, :N_PID_STATE] = self.pid.state
        self.state[:, OBSERVER_OFFSET:OBSERVER_OFFSET + N_OBSERVER_STATE] = INITIAL_STATE
        self.clear_signals(n_runs)

    functions = LIFT
    signal_names = SIGNAL_NAMES

    def record(self, n_runs):
        """The controller's parameters as :data:`LIFT_RECORD` rows, shape (n_runs,)."""
        p, smc, pid, sup = self.plant, self.smc, self.pid, self.supervisor
        r = np.zeros(1, dtype=LIFT_RECORD)[0]
        values = dict(
            kind=CONTROLLER_TYPES.index(self.kind), rho=p.rho, gravity=p.gravity, p_atm=p.p_atm,
            temperature=p.temperature, molar_mass=p.molar_mass, water_depth=p.water_depth,
            target_depth=p.target_depth, mass=p.mass, displacement=p.displacement, compressibility=p.compressibility,
            rho_reference=p.rho_reference, suction_factor=self.suction_factor, max_fill=p.max_fill, trim=self.trim,
            k=np.asarray(smc.k, dtype=float).reshape(4), s=np.asarray(smc.s, dtype=float).reshape(4), s_b=smc.s_b,
            eta=smc.eta, boundary_layer=smc.boundary_layer, sample_time=self.sample_time,
            authority_gain=self.authority_gain, pid_kp=pid.kp, pid_ki=pid.ki, pid_kd=pid.kd, pid_dt=pid.sample_time,
            pid_filter=pid.derivative_filter, pid_low=pid.limits[0], pid_high=pid.limits[1],
            z_scale=sup.depth_error_scale if sup is not None else 1.0,
            r_scale=sup.rate_scale if sup is not None else 1.0,
            r_sign=sup.rate_sign if sup is not None else 1.0,
        )
        values.update(self.observer.record_values(self.estimate) if self.observer is not None else OFF_VALUES)
        for name, value in values.items():
            r[name] = value
        return np.full(n_runs, r, dtype=LIFT_RECORD)

    def packed_supervisor(self):
        """The supervisor's fuzzy system packed for the compiled loop (an empty pack without one)."""
        if getattr(self, "_packed", None) is None:
            self._packed = self.supervisor.system.pack() if self.kind == _SUPERVISED else empty_pack()
        return self._packed

    def batch_step(self, t, y, params, u, sig):
        _lift_batch(t, y, params, self.state, self.packed_supervisor(), u, sig)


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
    if kind == _SUPERVISED:
        supervisor = FuzzySupervisor(
            load_supervisor_system(c.supervisor), c.supervisor.depth_error_scale_m, c.supervisor.rate_scale_m_s,
            c.sample_time_s, c.supervisor.rate_sign,
        )
    observer = None
    estimate = c.estimator == "observer"
    if estimate or c.breakout == "stepped":
        rho_g = float(gas_density_at(design_depth, plant))
        # a staged fraction is the special case of one step held until the hull lets go
        fixed = c.staged_breakout_fraction
        if fixed is None and c.breakout != "stepped":
            fixed = plant.k_p
        observer = observer_gains(scenario, plant, float(a[2, 2]), float(b[2, 0]), rho_g, float(np.real(smc.poles[-1])),
                                  smc.eta, smc.boundary_layer, fixed)
    return LiftController(kind, plant, smc, pid, supervisor, AUTHORITY_GAIN, suction_factor=c.staged_breakout_fraction,
                          observer=observer, estimate=estimate)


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
