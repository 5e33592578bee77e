"""The numbers of the in-loop buoyancy-error observer and of the stepped breakout, from the plan (docs/design.md D17, D18).

The controllers may not read the plant's modules (the layering rule of ``src/refloat/control``):
the heave added mass, the drag and the sensor noise the observer needs are computed here and
handed in through the controller's record (:mod:`refloat.control.observer`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from refloat.control.observer import boyle_ratio
from refloat.plan.design import fill_at_breakout, purge_capacity
from refloat.plan.plants import physical_params

__all__ = ["ObserverGains", "observer_gains", "depth_noise_m", "FAST_STEP", "FAST_NOISE", "SLOW_FACTOR",
           "NOISE_BUDGET", "RAMP_TIME_CONSTANTS", "FAST_HOLD", "STEP_SPEED_FRACTION",
           "HOLD_TIME_CONSTANTS", "MAX_STEPS", "INTEGRAL_FACTOR", "WINDOW_BANDS", "DEADBAND_BANDS", "BOYLE_NOISE_FLOOR"]

#: D17. w_fast <= FAST_STEP / T: the fastest the Euler-stepped observer follows accurately (w T = 0.5;
#: the (s + w)^3 error dynamics stepped at T are stable to w T < 2) [-].
FAST_STEP = 0.5
#: D17. The fast noise rule: the fast estimate's noise at most this x the plan's wet weight G [-].
FAST_NOISE = 0.01
#: D17. w_slow <= SLOW_FACTOR |p_h|: the slow estimate acts as the loop's integral, 4x below the heave pole [-].
SLOW_FACTOR = 0.25
#: D17. The slow noise rule: the depth offset the slow estimate's noise gives at most this x the target band [-].
NOISE_BUDGET = 0.1
#: D17. The suction allowance ramps out over at least this many fast time constants, so that the
#: observer has settled before the allowance is gone [-].
RAMP_TIME_CONSTANTS = 2.5
#: D17. The fast phase lasts the ramp plus this many closed-loop heave time constants 1/|p_h| [-].
FAST_HOLD = 5.0
#: D18. A step releases at most the excess lift whose terminal ascent speed under the heave drag is
#: this fraction of the ascent limit [-]: what one step lets go the controller can take.
STEP_SPEED_FRACTION = 0.5
#: D18. Each hold lasts this many closed-loop heave time constants 1/|p_h| (and at least the fast
#: observer's time constant and two samples): a hull that lets go is seen to move within it [-].
HOLD_TIME_CONSTANTS = 1.0
#: D18. A climb of (k_p + c) G (c the weight contingency as a fraction of G) takes at most
#: this many steps (a step is at least 1/this of it), by mode: the paper model's drag is linear and
#: small (the drag rule alone would take hundreds of holds) and its suction lets go at t_b whatever
#: the fill, so 10 holds; physical mode's quadratic drag gives the step, bounded to 30 holds [-].
MAX_STEPS = {"paper": 10.0, "physical": 30.0}
#: D17. In the hold window the slow phase integrates the depth error with the pole at this fraction
#: of the boundary layer's approach rate eta / phi [-]: the integral is slower than the loop it trims.
INTEGRAL_FACTOR = 0.5
#: D17. The hold window, x the target band: the integral acts only this close to the target, so the
#: approach (hundreds of metres of error) never winds it up [-].
WINDOW_BANDS = 2.0
#: D17. The integral holds inside this x the target band: it keeps the hull in the band, the overshoot
#: limit of the risk table is half the band, and integrating to zero error limit-cycled [-].
DEADBAND_BANDS = 0.5
#: D17. The Boyle split's measurement noise is at least this x G: F^'s resolution where the depth
#: sensor has no noise (it keeps the split's covariance from collapsing in one sample) [-].
BOYLE_NOISE_FLOOR = 1e-4


@dataclass(frozen=True)
class ObserverGains:
    """The observer's and the stepped breakout's numbers (:func:`observer_gains`)."""

    effective_mass: float
    damping: float
    quadratic: float
    w_fast: float
    w_slow: float
    t_fast: float
    ramp: float
    limit: float
    stepped: bool
    start: float
    step: float
    hold: float
    cap: float
    integral: float = 0.0
    window: float = 0.0
    decay: bool = False
    dump: bool = False
    boyle: bool = False
    sigma_m: float = 0.0
    sigma_a: float = 0.0
    noise_gain: float = 0.0
    noise_floor: float = 0.0
    vent_rate: float = 0.0
    close_rate: float = 0.0
    deadband: float = 0.0

    def record_values(self, estimate=True):
        """The record's observer fields (:data:`refloat.control.observer.OBSERVER_FIELDS`)."""
        return dict(est_on=1.0 if estimate else 0.0, est_mass=self.effective_mass, est_damping=self.damping,
                    est_quadratic=self.quadratic, est_w_fast=self.w_fast, est_w_slow=self.w_slow,
                    est_t_fast=self.t_fast, est_ramp=self.ramp if estimate else 0.0, est_limit=self.limit,
                    brk_on=1.0 if self.stepped else 0.0, brk_start=self.start, brk_step=self.step,
                    brk_hold=self.hold, brk_cap=self.cap, est_integral=self.integral if estimate else 0.0,
                    est_window=self.window, est_decay=1.0 if self.decay else 0.0,
                    est_dump=1.0 if self.dump else 0.0, est_boyle=1.0 if (self.boyle and estimate) else 0.0,
                    est_sigma_m=self.sigma_m, est_sigma_a=self.sigma_a, est_noise_gain=self.noise_gain,
                    est_noise_floor=self.noise_floor, est_vent_rate=self.vent_rate if estimate else 0.0,
                    est_close_rate=self.close_rate, est_deadband=self.deadband)


def depth_noise_m(scenario):
    """The depth sensor's noise sigma_z [m]: pressure noise and resolution (uniform, q / sqrt 12); paper mode 0."""
    if scenario.mode != "physical":
        return 0.0
    s = scenario.physical.sensors
    rho_g = scenario.site.water_density_kg_m3 * scenario.site.gravity_m_s2
    return math.hypot(s.pressure_noise_pa, s.pressure_resolution_pa / math.sqrt(12.0)) / rho_g


def observer_gains(scenario, plant, a_w, b_w, rho_g, heave_pole, eta, boundary_layer, suction_factor=None):
    """The observer's gains and the stepped breakout from the plan (docs/design.md D17, D18).

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        The resolved design scenario (sample time, sensors, band, limits).
    plant : refloat.models.paper.PaperParams
        The design plant (wet weight, k_p, bag capacity).
    a_w, b_w : float
        The heave row of the SMC's design model: A_ww [1/s] and B_w [m/s^2 per m^3].
    rho_g : float
        Gas density at the design depth [kg/m^3].
    heave_pole : float
        The closed-loop heave pole p_h [1/s].
    eta, boundary_layer : float
        The SMC's reaching rate [m/s] and boundary layer [m].
    suction_factor : float, optional
        A fixed fill while held, x G ([V18]'s k_p or the staged fraction): no stepped breakout.

    Returns
    -------
    ObserverGains
    """
    m_e = (plant.rho - rho_g) * plant.gravity / b_w
    damping = -a_w * m_e
    quadratic = 0.0
    if scenario.mode == "physical":
        pp, bags = physical_params(scenario)
        ph = scenario.physical
        m_e = float(plant.mass) + float(pp["m_az"])
        damping = float(pp["c_w"])
        quadratic = 0.5 * plant.rho * (ph.hull.drag_heave * scenario.vessel.length_m * scenario.vessel.breadth_m
                                       + ph.hull.drag_bag * float(np.sum(bags["plan_area"])))
    p_h = abs(float(heave_pole))
    sample = float(scenario.controller.sample_time_s)
    if scenario.mode == "physical":
        sample = max(sample, float(scenario.physical.sensors.sample_time_s))
    g_wet = abs(float(plant.wet_weight))
    sigma_z = depth_noise_m(scenario)
    # white depth noise sigma_z at T through the (s + w)^3 observer: std(F^) = M_e sigma_z sqrt(3 T / 16) w^(5/2)
    noise_gain = sigma_z * math.sqrt(3.0 * sample / 16.0)
    w_fast = FAST_STEP / sample
    if noise_gain > 0:
        w_fast = min(w_fast, (FAST_NOISE * g_wet / (m_e * noise_gain)) ** 0.4)
    w_slow = min(w_fast, SLOW_FACTOR * p_h)
    if noise_gain > 0:
        # the SMC inside its boundary layer turns a force error dF into phi dF / (eta |p_h| M_e) of depth
        band = float(scenario.simulation.target_band_m)
        w_slow = min(w_slow, (NOISE_BUDGET * band * eta * p_h / (boundary_layer * noise_gain)) ** 0.4)
    ramp = RAMP_TIME_CONSTANTS / w_fast
    decay = scenario.mode == "physical"
    if decay:  # the allowance decays as the seabed's residual suction does (S4), and the observer knows it
        ramp = float(scenario.physical.seabed.release_time_constant_s)
    t_fast = ramp + FAST_HOLD / p_h
    # D18: the stepped breakout
    w_lim = float(scenario.simulation.ascent_rate_limit_m_s)
    v_step = STEP_SPEED_FRACTION * w_lim
    step = (damping * v_step + quadratic * v_step * v_step) / g_wet if g_wet > 0 else 0.0
    capacity_lift = float(plant.bag_capacity) * ((plant.rho - rho_g) * plant.gravity)
    cap = max(capacity_lift / g_wet - 1.0, 0.0) if g_wet > 0 else 0.0
    stepped = suction_factor is None and step > 0.0
    if stepped:
        # the first hold point is below the lightest wreck the plan allows: its weight contingency, a
        # fraction of the mass, as a fraction of the wet weight
        c = float(scenario.vessel.weight_contingency) * float(scenario.vessel.mass_kg) * float(plant.gravity) / g_wet
        start = -c
        climb = float(plant.k_p) + c
        step = min(max(step, climb / MAX_STEPS[scenario.mode]), climb)
        # the steps stop at the heaviest wreck the plan allows at its own suction; from there the seabed
        # lets go with time (paper: at t_b; physical: S2), as it does under [V18]'s fill
        cap = min(cap, float(plant.k_p) + c)
    else:
        start = cap = float(plant.k_p if suction_factor is None else suction_factor)
    hold = max(HOLD_TIME_CONSTANTS / p_h, 1.0 / w_fast, 2.0 * sample)
    # the integral: inside the boundary layer the SMC holds a depth offset dF phi / (eta |p_h| M_e), a
    # stiffness K = eta |p_h| M_e / phi [N/m] with the approach rate eta / phi; the integral's pole sits
    # at INTEGRAL_FACTOR of that rate
    stiffness = eta * p_h * m_e / boundary_layer
    # only a noisy depth sensor leaves such an offset (paper mode has none: there the integral would only slow the approach)
    integral = INTEGRAL_FACTOR * (eta / boundary_layer) * stiffness if sigma_z > 0 else 0.0
    window = WINDOW_BANDS * float(scenario.simulation.target_band_m)
    # the Boyle split (physical mode: only there can the hull hold a pocket of gas): the prior takes the
    # constant part as large as the weight contingency (at least the fast noise budget), and lets a pocket
    # carry as much by the time the hull reaches its target, so at the seabed nearly all of F^ is weight
    boyle = scenario.mode == "physical"
    contingency = float(scenario.vessel.weight_contingency) * float(scenario.vessel.mass_kg) * float(plant.gravity)
    sigma_m = max(contingency, FAST_NOISE * g_wet)
    site = dict(rho=float(plant.rho), gravity=float(plant.gravity), p_atm=float(plant.p_atm),
                temperature=float(plant.temperature), molar_mass=float(plant.molar_mass),
                water_depth=float(plant.water_depth), rho_reference=float(plant.rho_reference))
    sigma_a = sigma_m / boyle_ratio(float(scenario.site.target_depth_m), site)
    # the vent at release follows the residual suction with every valve's capacity at the seabed (D3)
    vent_rate = 0.0
    if decay and scenario.physical.valves.diameter_m is not None:
        vent_rate = purge_capacity(scenario, float(scenario.site.water_depth_m), float(scenario.physical.valves.diameter_m),
                                   fill_at_breakout(scenario))
    return ObserverGains(effective_mass=m_e, damping=damping, quadratic=quadratic, w_fast=w_fast, w_slow=w_slow,
                         t_fast=t_fast, ramp=ramp, limit=g_wet, stepped=stepped, start=start, step=step,
                         hold=hold, cap=cap, integral=integral, window=window, decay=decay,
                         dump=decay, boyle=boyle, sigma_m=sigma_m, sigma_a=sigma_a,
                         noise_gain=m_e * noise_gain, noise_floor=BOYLE_NOISE_FLOOR * g_wet,
                         vent_rate=vent_rate, close_rate=INTEGRAL_FACTOR * eta / boundary_layer,
                         deadband=DEADBAND_BANDS * float(scenario.simulation.target_band_m))
