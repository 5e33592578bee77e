"""Controller and equipment design from the lift plan (docs/design.md, equations D1-D14).

Every controller gain and scale, and the equipment numbers that used to keep the [V18]
pontoon's values (physical-mode inertia, plate added-mass coefficient, fill and purge
limits, purge-valve bore, gas budget, inflow limit, injector bore), is derived here from
the scenario by a stated rule. A value the user writes in the file overrides the rule:
the fields are ``None`` (= derived) in :mod:`refloat.scenario.schema` and
:mod:`refloat.scenario.physical`.

:func:`resolve` is the one resolution function: it returns the scenario with every
derived field filled in. ``run_batch`` (paper and physical mode, numpy and numba engines)
runs on the resolved scenario, so what is printed by ``refloat design`` is exactly what
the controller uses. :func:`design_items` lists each value with its rule and whether it
was derived or given.

Equation numbers refer to ``docs/design.md``.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass

import numpy as np

from refloat.constants import GASES, R_UNIVERSAL
from refloat.physics.drag import heave_added_mass
from refloat.physics.gas import ambient_pressure, boyle_expansion_rate, gas_density
from refloat.plan.plants import bag_layout, lift_point, paper_params, physical_params

__all__ = [
    "DesignItem",
    "resolve",
    "design_items",
    "apply_items",
    "resolve_plant",
    "plate_added_mass_coefficient",
    "breakout_gas",
    "purge_capacity",
    "fill_at_breakout",
    "valve_bore_for_flow",
    "pi_gains_for_integrator",
    "design_plant",
    "underivable_defaults",
    "DNV_PLATE_TABLE",
    "AUTHORITY_GAIN",
]

logger = logging.getLogger(__name__)

#: DNV-RP-C205 (2010) Table D-2 / DNV-RP-H103 (2011) Table A-2, "rectangular plates":
#: heave added mass C_A rho (pi/4) a^2 b of a plate with sides b >= a, against b/a [-].
DNV_PLATE_TABLE = (
    (1.00, 0.579), (1.25, 0.642), (1.50, 0.690), (1.59, 0.704), (2.00, 0.757), (2.50, 0.801),
    (3.00, 0.830), (3.17, 0.840), (4.00, 0.872), (5.00, 0.897), (6.25, 0.917), (8.00, 0.934),
    (10.00, 0.947),
)
#: Sub-controller authority min(1, g |u|) (D9): full from |u| = 1/g = 0.25, the output
#: between the PS and PM sets of the normalised table; a property of Table 1, not of the
#: plant, because (D5, D6) normalise the plant out of the inputs.
AUTHORITY_GAIN = 4.0
#: Fraction of the ascent limit taken as the cruise (reaching) rate eta (D7) [-].
ETA_FRACTION = 2.0 / 3.0
#: Depth-error scale / trip (D5) [-]; rate scale / ascent limit (D6) [-].
DEPTH_SCALE_PER_TRIP = 2.0
RATE_SCALE_PER_LIMIT = 0.5
#: Boundary layer / trip (D8) [-]; the heave pole as a multiple of the open-loop one (D10).
BOUNDARY_PER_TRIP = 0.4
#: Largest boundary layer (D8) [m]: beyond it the exponential approach only adds time.
BOUNDARY_MAX_M = 100.0
HEAVE_POLE_FACTOR = 1.5
#: Physical plant: the drag secant's damping vanishes near the target, so the SMC's own
#: velocity feedback (|p| - |p_open|) must stay at |p_open| at zero speed (D10) [-].
HEAVE_POLE_FACTOR_PLANT = 2.0
#: Design heave damping of the quadratic drag at eta, as a multiple of its secant (D10) [-]:
#: the mean of the secant (1, the force balance at cruise) and the tangent (2, the
#: small-signal damping at cruise).
SECANT_FRACTION = 1.5
#: Purge PI: damping ratio and bandwidth w_n = 1 / (N (T_s + tau_v)) (D11-D12).
PID_ZETA = 2.0
PID_BANDWIDTH_SAMPLES = 5.0
#: Valve capacity / Boyle expansion at the ascent limit at the target (D13) [-].
PURGE_MARGIN = 2.0
#: Breakout surge peak the purge is sized for, as a fraction of the ascent limit (D13) [-].
SURGE_PEAK_FRACTION = 0.5
#: Physical mode: vent the excess this many times as fast as the residual suction releases it (D13) [-].
SUCTION_VENT_MARGIN = 4.0


@dataclass(frozen=True)
class DesignItem:
    """One designed value.

    Attributes
    ----------
    path : str
        Dotted field of the scenario (``controller.smc.eta_m_s``).
    value : float or str
        The value used [unit of the field].
    rule : str
        The rule that made it (equation number of docs/design.md), or "given".
    derived : bool
        True when the rule made it, False when the file gave it.
    """

    path: str
    value: object
    rule: str
    derived: bool


# --- small pure functions -------------------------------------------------------------


def plate_added_mass_coefficient(length, breadth):
    """Heave added-mass coefficient of a rectangular plate from its aspect ratio (D1).

    Linear interpolation in the DNV-RP-C205 table (:data:`DNV_PLATE_TABLE`); beyond
    b/a = 10 it tends to the strip limit 1 as 1 - 0.53 a / b (matched at 10).

    Parameters
    ----------
    length, breadth : float
        Plate sides [m] (either order).

    Returns
    -------
    float
        C_A [-], with the added mass C_A rho (pi/4) a^2 b, a the shorter side.
    """
    ratio = max(length, breadth) / min(length, breadth)
    xs, ys = zip(*DNV_PLATE_TABLE)
    if ratio <= xs[-1]:
        return float(np.interp(ratio, xs, ys))
    return 1.0 - (1.0 - ys[-1]) * xs[-1] / ratio


def breakout_gas(scenario, depth=None):
    """Gas that gives the breakout lift (1 + k_p) G at a depth (D2).

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        The scenario.
    depth : float, optional
        Depth of the bags [m]; default the seabed.

    Returns
    -------
    volume : float
        Gas volume at local pressure [m^3].
    mass : float
        Gas mass [kg].
    density : float
        Gas density at that depth [kg/m^3].
    """
    s = scenario
    rho, g = s.site.water_density_kg_m3, s.site.gravity_m_s2
    d = s.site.water_depth_m if depth is None else depth
    rho_g = _gas_density(s, d)
    volume = (1.0 + s.seabed.breakout_factor) * s.wet_weight_n / ((rho - rho_g) * g)
    return volume, rho_g * volume, rho_g


def _gas_density(s, depth):
    return float(gas_density(_pressure(s, depth), s.site.water_temperature_k, GASES[s.bags.gas]["molar_mass"]))


def _pressure(s, depth):
    """Water pressure at ``depth`` of the scenario's site, G1 [Pa]."""
    return float(ambient_pressure(depth, s.site.water_density_kg_m3, s.site.gravity_m_s2,
                                  s.site.atmospheric_pressure_pa))


def purge_capacity(scenario, depth, bore, fill_fraction=None):
    """Volumetric purge capacity of all the bags' valves, fully open, at a depth (D3).

    Each open bag's valve passes the incompressible orifice flow
    Q = C_d A sqrt(2 dp / rho_g) driven by its gas column dp = (rho - rho_g) g h, with the
    column h = bag length x fill fraction (default the neutral fill at that depth).

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        The scenario (bag layout, valve discharge coefficient).
    depth : float
        Depth of the bags [m].
    bore : float
        Valve bore [m].
    fill_fraction : float, optional
        Fraction of the bags filled [-].

    Returns
    -------
    float
        Total capacity at local pressure [m^3/s].
    """
    s = scenario
    rho, g = s.site.water_density_kg_m3, s.site.gravity_m_s2
    bags = bag_layout(s)
    capacity = sum(math.pi / 4 * b.diameter_m**2 * b.length_m for b in bags)
    rho_g = _gas_density(s, depth)
    if fill_fraction is None:
        fill_fraction = min(1.0, s.wet_weight_n / ((rho - rho_g) * g) / capacity)
    area = math.pi / 4 * bore**2
    cd = s.physical.valves.discharge_coefficient
    return sum(cd * area * math.sqrt(2.0 * (rho - rho_g) * g * b.length_m * fill_fraction / rho_g) for b in bags)


def valve_bore_for_flow(scenario, depth, flow, fill_fraction=None):
    """Valve bore at which all the valves pass ``flow`` at ``depth`` (inverse of D3) [m]."""
    unit = purge_capacity(scenario, depth, 1.0, fill_fraction)  # capacity scales with bore^2
    return math.sqrt(flow / unit) if unit > 0 else float("nan")


def boyle_expansion_at(scenario, depth, ascent_rate):
    """Expansion rate of the neutral gas volume rising at ``ascent_rate`` at ``depth`` (D4) [m^3/s]."""
    s = scenario
    rho, g = s.site.water_density_kg_m3, s.site.gravity_m_s2
    v_neutral = s.wet_weight_n / ((rho - _gas_density(s, depth)) * g)
    return float(boyle_expansion_rate(v_neutral, _pressure(s, depth), ascent_rate, rho, g))


def pi_gains_for_integrator(plant_gain, natural_frequency, damping_ratio):
    """PI gains placing the closed loop of an integrating plant (D11).

    Plant d(e)/dt = d - Q u (e the excess gas volume, u the opening, Q the purge
    capacity): with u = kp e + ki int e the closed loop is s^2 + Q kp s + Q ki, so
    kp = 2 zeta w_n / Q and ki = w_n^2 / Q.

    Parameters
    ----------
    plant_gain : float
        Q [m^3/s per unit opening].
    natural_frequency : float
        w_n [rad/s].
    damping_ratio : float
        zeta [-].

    Returns
    -------
    tuple of float
        kp [1/m^3], ki [1/(m^3 s)].
    """
    return 2.0 * damping_ratio * natural_frequency / plant_gain, natural_frequency**2 / plant_gain


#: Bore of the [V18] pontoon's purge valve [m] (docs/PHYSICS.md section 12), whose lag the default
#: ``physical.valves.time_constant_s`` is.
PONTOON_VALVE_DIAMETER_M = 0.2


def _trip(s):
    return s.site.water_depth_m - s.site.target_depth_m


def underivable_defaults(scenario):
    """Defaults no rule derives from the plan and that may not fit this vessel, one line each.

    For the plan check's warnings. Judged on the scenario as loaded (what the file left
    out), not on a resolved copy.

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario

    Returns
    -------
    list of str
        ``"field: why; what to do"`` lines (empty when every default fits).
    """
    s, out = scenario, []
    v = s.vessel
    aspect = max(v.length_m, v.breadth_m) / min(v.length_m, v.breadth_m)
    if "hydrodynamics" not in s.model_fields_set and abs(aspect - 2.0) > 0.2:
        # physical mode's plant has its own added mass and drag; it reads [hydrodynamics] only where
        # the SMC is designed on the paper model (design_model = "paper")
        if s.mode == "paper":
            out.append(f"hydrodynamics: the paper-mode derivatives are the [V18] pontoon's (L/B = 2) scaled by L, "
                       f"this hull has L/B = {aspect:.2g}; give the hull's own [hydrodynamics] or use physical mode")
        elif s.physical.controller.design_model == "paper":
            out.append(f"hydrodynamics: physical.controller.design_model = 'paper' designs the SMC on the [V18] pontoon's "
                       f"derivatives (L/B = 2) scaled by L, this hull has L/B = {aspect:.2g}; give the hull's own "
                       "[hydrodynamics] or leave design_model out (the physical plant)")
    ph = s.physical
    if "pressure_pa" not in ph.supply.model_fields_set:
        p_sea = _pressure(s, s.site.water_depth_m)
        if ph.supply.pressure_pa < 2.0 * p_sea:
            out.append(f"physical.supply.pressure_pa: the default {ph.supply.pressure_pa / 1e5:g} bar is less than twice "
                       f"the seabed pressure ({p_sea / 1e5:.0f} bar), so half the gas cannot reach the bags; give the real "
                       "supply's pressure")
    # the default lag is documented as the 20 cm valve's (docs/PHYSICS.md V6): on that valve it is the
    # stated assumption, on another size (a sweep of the bore, a derived bore) nobody chose it
    bore = ph.valves.diameter_m
    if (s.mode == "physical" and "time_constant_s" not in ph.valves.model_fields_set
            and (bore is None or abs(bore - PONTOON_VALVE_DIAMETER_M) > 1e-9)):
        size = "sized from the purge demand (D13)" if bore is None else f"{100 * bore:g} cm"
        out.append(f"physical.valves.time_constant_s: the {ph.valves.time_constant_s:g} s lag is the pontoon's "
                   f"{100 * PONTOON_VALVE_DIAMETER_M:g} cm valve's (ASSUMED), these valves are {size}; "
                   "give the lag of the valves you rig")
    return out


# --- the design plant ---------------------------------------------------------------------


def design_plant(scenario, model="plant", eta=None):
    """Paper-model parameters the SMC is designed on (D10).

    Paper mode: :func:`refloat.models.paper.params_from_scenario` as it is. Physical mode
    with ``model = "plant"``: the same linear model, but with the physical plant's
    numbers - heave added mass (H1 with the bags), pitch inertia and added inertia, the
    centre of lift and its height from the real bag layout (capacity-weighted, as the
    inflow split fills the bags), and a heave damping equal to the linear damping plus
    1.5 x the secant of the quadratic drag of hull and bags at the cruise rate ``eta`` (the
    mean of the secant, the force balance at cruise, and the tangent, the small-signal
    damping there).

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        Resolved scenario (no ``None`` equipment fields).
    model : str
        ``"paper"`` ([V18]'s hydrodynamic derivatives) or ``"plant"``.
    eta : float, optional
        Cruise rate for the drag secant [m/s].

    Returns
    -------
    refloat.models.paper.PaperParams
    """
    base = paper_params(scenario)
    if model == "paper":
        return base
    pp, bags = physical_params(scenario)
    s, ph = scenario, scenario.physical
    rho = s.site.water_density_kg_m3
    vmax = bags["volume_max"]
    lift_x = float(np.sum(vmax * bags["x"]) / np.sum(vmax))
    lift_z = float(np.sum(vmax * bags["z"]) / np.sum(vmax))
    drag_area = (ph.hull.drag_heave * s.vessel.length_m * s.vessel.breadth_m
                 + ph.hull.drag_bag * float(np.sum(bags["plan_area"])))
    w = ETA_FRACTION * s.simulation.ascent_rate_limit_m_s if eta is None else eta
    damping = float(pp["c_w"]) + 0.5 * rho * drag_area * w * SECANT_FRACTION
    d = base.derivatives
    deriv = dataclasses.replace(d, z_wdot=-float(pp["m_az"]), z_w=-damping, m_qdot=-float(pp["i_ay"]))
    m, xg = base.mass, base.x_g
    inertia = float(pp["inertia"])
    mass_matrix = np.array([[m - deriv.z_wdot, -m * xg - deriv.z_qdot], [-m * xg - deriv.m_wdot, inertia - deriv.m_qdot]])
    return dataclasses.replace(base, lift_x=lift_x, lift_z=lift_z, inertia=inertia, derivatives=deriv,
                               mass_matrix_inv=np.linalg.inv(mass_matrix))


def _open_loop_heave_pole(p):
    """Open-loop heave pole Z_w / (m - Z_wdot) of a design plant [1/s] (D10)."""
    return p.derivatives.z_w / (p.mass - p.derivatives.z_wdot)


# --- resolution ------------------------------------------------------------------------------


def _set(obj, **values):
    return obj.model_copy(update=values)


def resolve(scenario):
    """The scenario with every derived (``None``) field filled in by its rule.

    Idempotent: a resolved scenario resolves to itself. Equipment first (D1-D4, D13-D14),
    then the controller (D5-D12), which is designed on the resolved equipment.

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        Validated scenario.

    Returns
    -------
    refloat.scenario.schema.Scenario
        Copy with no ``None`` in the designed fields.
    """
    items = design_items(scenario)
    return _apply(scenario, items)


def resolve_plant(plant, design):
    """A plant of a batch with its ``None`` fields taken from the resolved design.

    The equipment and controller are chosen once, in the plan: a Monte Carlo plant with
    another k_p keeps the design's valves and gas budget rather than re-deriving them.

    Parameters
    ----------
    plant : refloat.scenario.schema.Scenario
        One run's scenario.
    design : refloat.scenario.schema.Scenario
        The resolved design (:func:`resolve`).

    Returns
    -------
    refloat.scenario.schema.Scenario
    """
    taken = {path: _value_at(design, path) for path in _DESIGNED_PATHS if _value_at(plant, path) is None}
    return plant.with_values(taken) if taken else plant


def _value_at(scenario, path):
    """The value of the field at dotted ``path``."""
    value = scenario
    for key in path.split("."):
        value = getattr(value, key)
    return value


#: Every field :func:`design_items` may fill in.
_DESIGNED_PATHS = (
    "bags.lift_x_m", "bags.lift_z_m",
    "physical.hull.pitch_inertia_kg_m2", "physical.hull.added_mass_plate", "actuators.max_fill_rate_m3_s",
    "physical.supply.max_inflow_kg_s", "physical.supply.mass_kg", "physical.valves.diameter_m",
    "actuators.max_purge_rate_m3_s", "physical.supply.injector_diameter_m",
    "controller.supervisor.depth_error_scale_m", "controller.supervisor.rate_scale_m_s", "controller.smc.eta_m_s",
    "controller.smc.heave_pole", "controller.smc.boundary_layer_m", "controller.pid.kp_1_m3",
    "controller.pid.ki_1_m3_s", "physical.controller.design_model", "physical.controller.smc_eta_m_s",
    "physical.controller.smc_heave_pole", "physical.controller.smc_boundary_layer_m",
    "physical.controller.pid_kp_1_m3", "physical.controller.pid_ki_1_m3_s",
    "physical.controller.supervisor_depth_error_scale_m", "physical.controller.supervisor_rate_scale_m_s",
)


def apply_items(scenario, items):
    """The scenario with the derived values of ``items`` (:func:`design_items`) filled in: ``resolve`` without designing again."""
    return scenario.with_values({item.path: item.value for item in items if item.derived})


_apply = apply_items


def design_items(scenario):
    """Every designed value of a scenario with its rule (see :class:`DesignItem`).

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        Validated scenario (any mode; physical items are listed in both modes because
        ``--mode physical`` may be asked for later, but only the mode's own are used).

    Returns
    -------
    list of DesignItem
        In dependency order.
    """
    s = scenario
    items = []
    rho, g = s.site.water_density_kg_m3, s.site.gravity_m_s2
    trip = _trip(s)
    w_lim = s.simulation.ascent_rate_limit_m_s
    t_b = s.seabed.breakout_time_s

    def take(path, given, value, rule):
        if given is None:
            items.append(DesignItem(path, _tidy(value) if isinstance(value, (int, float, np.floating)) else value, rule, True))
            return items[-1].value
        items.append(DesignItem(path, given, "given", False))
        return given

    # bag rigging: the lift point (refloat.models.layout.lift_point) ---------------------------------
    x_l, z_l = lift_point(s)
    take("bags.lift_x_m", s.bags.lift_x_m, x_l,
         "D15: where the wet weight carried by the bags trims the hull level, x_L = (x_G W - x_B rho g nabla) / G")
    take("bags.lift_z_m", s.bags.lift_z_m, z_l, "D15: at the deck, z_L = -H/2")
    s = _apply(s, items)
    # equipment -------------------------------------------------------------------------
    hull = s.physical.hull
    take("physical.hull.pitch_inertia_kg_m2", hull.pitch_inertia_kg_m2, s.vessel.pitch_inertia_kg_m2,
         "D0: the vessel's rigid-body pitch inertia, vessel.pitch_inertia_kg_m2 (one body, one inertia)")
    take("physical.hull.added_mass_plate", hull.added_mass_plate,
         plate_added_mass_coefficient(s.vessel.length_m, s.vessel.breadth_m),
         f"D1: DNV-RP-C205 rectangular-plate table at L/B = {s.vessel.length_m / s.vessel.breadth_m:.2f}")
    v_break, m_break, _ = breakout_gas(s)
    # with t_b = 0 the suction lets go as soon as (1 + k_p) G is reached: fill in [V18]'s 100 s
    t_fill = t_b if t_b > 0 else 100.0
    take("actuators.max_fill_rate_m3_s", s.actuators.max_fill_rate_m3_s, v_break / t_fill,
         f"D2: the breakout gas {v_break:.3g} m^3 at the seabed within the breakout time {t_fill:g} s")
    take("physical.supply.max_inflow_kg_s", s.physical.supply.max_inflow_kg_s, m_break / t_fill,
         f"D2: the breakout gas {m_break:.4g} kg within the breakout time {t_fill:g} s")
    p_sea = _pressure(s, s.site.water_depth_m)
    p_s = s.physical.supply.pressure_pa
    usable = max(1e-3, 1.0 - p_sea / p_s)
    take("physical.supply.mass_kg", s.physical.supply.mass_kg, 2.0 * m_break / usable,
         f"D2: deliverable gas 2 x the breakout mass ({2 * m_break:.4g} kg); the reservoir blows down only to the "
         f"seabed pressure, keeping {100 * (1 - usable):.1f} %")
    # purge sizing (D13): at breakout the suction k_p G lets go as a step and the excess
    # gas accelerates the hull; the valves must vent it fast enough that the surge peaks
    # at half the ascent limit, and vent twice the Boyle expansion at the limit near the target
    ts = s.controller.sample_time_s
    excess_lift = max(s.seabed.breakout_factor * s.wet_weight_n, 1e-9)
    v_excess = excess_lift / ((rho - _gas_density(s, s.site.water_depth_m)) * g)
    expansion_t = boyle_expansion_at(s, s.site.target_depth_m, w_lim)
    fill_b = fill_at_breakout(s)

    def surge_flow(m_eff, delay):
        # the excess acts fully for `delay`, then is vented linearly over T_v = V_x / Q:
        # peak = (F_x / m_eff) (delay + T_v / 2) <= SURGE_PEAK_FRACTION w_lim
        t_accel = m_eff * w_lim / excess_lift  # time for the excess to reach the limit [s]
        window = max(SURGE_PEAK_FRACTION * t_accel - delay, t_accel / 6.0)
        return v_excess / (2.0 * window), t_accel

    valves = s.physical.valves
    q_phys, t_phys = surge_flow(s.vessel.mass_kg + float(_heave_added(s)),
                                ts + valves.time_constant_s + 0.5 * valves.stroke_time_s)
    tau_s = s.physical.seabed.release_time_constant_s
    if tau_s > 0:  # physical mode's residual suction (S4) lets the excess go over tau_s, not as a step
        q_phys = min(q_phys, SUCTION_VENT_MARGIN * v_excess / tau_s)
    bore_break = valve_bore_for_flow(s, s.site.water_depth_m, q_phys, fill_b)
    bore_boyle = valve_bore_for_flow(s, s.site.target_depth_m, PURGE_MARGIN * expansion_t)
    take("physical.valves.diameter_m", s.physical.valves.diameter_m, max(bore_break, bore_boyle),
         f"D13: max(vent the suction excess {v_excess:.3g} m^3 at the seabed so the surge peaks at half the limit "
         f"(t_a = {t_phys:.3g} s to the limit with the physical added mass, valve lag and half stroke), or "
         f"{SUCTION_VENT_MARGIN:g} x as fast as the residual suction releases it (tau_s = {s.physical.seabed.release_time_constant_s:g} s) "
         "if slower -> "
         f"{bore_break:.3g} m; {PURGE_MARGIN:g} x the "
         f"Boyle expansion {expansion_t:.3g} m^3/s at {w_lim:g} m/s at the target -> {bore_boyle:.3g} m)")
    paper_plant = design_plant(_apply(s, items), "paper")
    q_paper, t_paper = surge_flow(paper_plant.mass - paper_plant.derivatives.z_wdot, ts)
    take("actuators.max_purge_rate_m3_s", s.actuators.max_purge_rate_m3_s, max(q_paper, PURGE_MARGIN * expansion_t),
         f"D13: max(vent the suction excess {v_excess:.3g} m^3 so the surge peaks at half the limit, t_a = "
         f"{t_paper:.3g} s with the paper model's added mass; {PURGE_MARGIN:g} x the Boyle expansion at the target)")
    t_half = s.physical.supply.temperature_k or s.site.water_temperature_k
    inflow = s.physical.supply.max_inflow_kg_s if s.physical.supply.max_inflow_kg_s is not None else m_break / t_fill
    take("physical.supply.injector_diameter_m", s.physical.supply.injector_diameter_m,
         _injector_bore(s, inflow, 0.5 * p_s, t_half),
         "D14: the choked injector passes max_inflow_kg_s at half the reservoir pressure (the 2x budget half used)")

    # controller -----------------------------------------------------------------------
    c = s.controller
    take("controller.supervisor.depth_error_scale_m", c.supervisor.depth_error_scale_m, DEPTH_SCALE_PER_TRIP * trip,
         f"D5: {DEPTH_SCALE_PER_TRIP:g} x the trip {trip:g} m: the seabed reads 0.5, so the fill has full authority "
         "(D9) and the table can still purge (row PB never does)")
    take("controller.supervisor.rate_scale_m_s", c.supervisor.rate_scale_m_s, RATE_SCALE_PER_LIMIT * w_lim,
         f"D6: {RATE_SCALE_PER_LIMIT:g} x the ascent limit {w_lim:g} m/s: the rate input saturates (NB, full purge) "
         "at half the limit")
    eta = take("controller.smc.eta_m_s", c.smc.eta_m_s, ETA_FRACTION * w_lim,
               f"D7: {ETA_FRACTION:.3g} x the ascent limit {w_lim:g} m/s: cruise on the sliding surface with a third "
               "of the limit in reserve")
    pole_open = _open_loop_heave_pole(paper_plant)  # the heave pole needs no actuator limit: the plant above
    ts = c.sample_time_s
    pole = take("controller.smc.heave_pole", c.smc.heave_pole, max(HEAVE_POLE_FACTOR * pole_open, -0.1 / ts),
                f"D10: {HEAVE_POLE_FACTOR:g} x the open-loop heave pole Z_w/(m - Z_wdot) = {pole_open:.3g} 1/s of "
                f"the design model, no faster than 0.1/T_s")
    take("controller.smc.boundary_layer_m", c.smc.boundary_layer_m,
         _boundary_layer(trip, eta, pole),
         f"D8: max(min({BOUNDARY_PER_TRIP:g} x the trip, {BOUNDARY_MAX_M:g} m), 3 eta/|heave pole|): the approach "
         "tau = phi/eta spans the last 40 % of the trip (at most 100 m, beyond which it only adds time) and is "
         "three times slower than the heave loop")
    q_max = s.actuators.max_purge_rate_m3_s
    if q_max is None:
        q_max = next(i.value for i in items if i.path == "actuators.max_purge_rate_m3_s")
    wn = 1.0 / (PID_BANDWIDTH_SAMPLES * ts)
    kp, ki = pi_gains_for_integrator(q_max, wn, PID_ZETA)
    take("controller.pid.kp_1_m3", c.pid.kp_1_m3, kp,
         f"D11-D12: PI on the excess-volume integrator, Q = {q_max:.3g} m^3/s, w_n = 1/({PID_BANDWIDTH_SAMPLES:g} T_s) "
         f"= {wn:.3g} rad/s, zeta = {PID_ZETA:g}: kp = 2 zeta w_n / Q")
    take("controller.pid.ki_1_m3_s", c.pid.ki_1_m3_s, ki, "D11-D12: ki = w_n^2 / Q")

    # physical-mode controller (designed on the physical plant, D10 with drag) --------------
    items.extend(_physical_controller_items(s, _apply(s, items), trip))
    return items


def _physical_controller_items(s0, s, trip):
    """Physical-mode controller values: [physical.controller] if given, else the
    [controller] value if the file gave it, else derived on the physical plant (D10)."""
    o = s.physical.controller
    c0, c = s0.controller, s.controller
    out = []

    def take(name, given, paper_given, paper_value, value, rule):
        path = f"physical.controller.{name}"
        if given is not None:
            out.append(DesignItem(path, given, "given", False))
        elif paper_given is not None:
            out.append(DesignItem(path, paper_value, "given in [controller]", True))
        else:
            out.append(DesignItem(path, _tidy(value), rule, True))
        return out[-1].value

    model = o.design_model or "plant"
    out.append(DesignItem("physical.controller.design_model", model,
                          "D10: the physical plant (added mass, drag secant, real bag layout)" if o.design_model is None
                          else "given", o.design_model is None))
    eta = take("smc_eta_m_s", o.smc_eta_m_s, c0.smc.eta_m_s, c.smc.eta_m_s, c.smc.eta_m_s,
               "D7: as [controller.smc]; on the drag-secant design plant eta is the cruise rate")
    if model == "plant":
        plant = design_plant(s, "plant", eta)
        pole_open = _open_loop_heave_pole(plant)
        pole_rule = (f"D10: {HEAVE_POLE_FACTOR_PLANT:g} x the physical plant's open-loop heave pole {pole_open:.3g} 1/s "
                     "(drag damping 1.5 x its secant at eta), no faster than 0.1/T_s")
        pole_value = max(HEAVE_POLE_FACTOR_PLANT * pole_open, -0.1 / c.sample_time_s)
    else:
        pole_rule, pole_value = "as [controller.smc] (design model 'paper')", c.smc.heave_pole
    pole = take("smc_heave_pole", o.smc_heave_pole, c0.smc.heave_pole, c.smc.heave_pole, pole_value, pole_rule)
    take("smc_boundary_layer_m", o.smc_boundary_layer_m, c0.smc.boundary_layer_m, c.smc.boundary_layer_m,
         _boundary_layer(trip, eta, pole), "D8 with the physical heave pole")
    # purge PI on the real valves: capacity at the target at neutral fill, lag tau_v
    ph = s.physical
    q_top = purge_capacity(s, s.site.target_depth_m, ph.valves.diameter_m)
    q_bottom = purge_capacity(s, s.site.water_depth_m, ph.valves.diameter_m, fill_at_breakout(s))
    q_max = math.sqrt(q_top * q_bottom)  # the loop gain varies by q_top/q_bottom along the ascent
    wn = 1.0 / (PID_BANDWIDTH_SAMPLES * (c.sample_time_s + ph.valves.time_constant_s))
    kp, ki = pi_gains_for_integrator(q_max, wn, PID_ZETA)
    take("pid_kp_1_m3", o.pid_kp_1_m3, c0.pid.kp_1_m3, c.pid.kp_1_m3, kp,
         f"D11-D12: Q = {q_max:.3g} m^3/s, the geometric mean of the valves' capacity at the seabed "
         f"({q_bottom:.3g}) and at the target ({q_top:.3g}), w_n = 1/({PID_BANDWIDTH_SAMPLES:g} (T_s + tau_v)) "
         f"= {wn:.3g} rad/s: kp = 2 zeta w_n / Q")
    take("pid_ki_1_m3_s", o.pid_ki_1_m3_s, c0.pid.ki_1_m3_s, c.pid.ki_1_m3_s, ki, "D11-D12: ki = w_n^2 / Q")
    sup = c.supervisor
    take("supervisor_depth_error_scale_m", o.supervisor_depth_error_scale_m, c0.supervisor.depth_error_scale_m,
         sup.depth_error_scale_m, sup.depth_error_scale_m, "D5, as [controller.supervisor]")
    take("supervisor_rate_scale_m_s", o.supervisor_rate_scale_m_s, c0.supervisor.rate_scale_m_s,
         sup.rate_scale_m_s, sup.rate_scale_m_s, "D6, as [controller.supervisor]")
    return out


def _tidy(value):
    """A derived number to 12 significant digits (2/3 x 0.6 reads 0.4, not 0.39999999999999997)."""
    return float(f"{float(value):.12g}")


def _boundary_layer(trip, eta, pole):
    """Boundary layer phi of the SMC (D8) [m]."""
    return max(min(BOUNDARY_PER_TRIP * trip, BOUNDARY_MAX_M), 3.0 * eta / abs(pole))


def _heave_added(s):
    ca = s.physical.hull.added_mass_plate
    if ca is None:
        ca = plate_added_mass_coefficient(s.vessel.length_m, s.vessel.breadth_m)
    return heave_added_mass(s.vessel.breadth_m, s.vessel.length_m, 0.0, ca, 0.0, s.site.water_density_kg_m3)


def fill_at_breakout(s):
    """The fraction of the bags' capacity the breakout gas fills (at most 1) [-]."""
    bags = bag_layout(s)
    capacity = sum(math.pi / 4 * b.diameter_m**2 * b.length_m for b in bags)
    return min(1.0, breakout_gas(s)[0] / capacity)


def _injector_bore(s, mass_flow, p0, temperature):
    """Bore of a choked injector passing ``mass_flow`` from ``p0`` (A2, D14) [m]."""
    gas = GASES[s.bags.gas]
    gamma = gas["gamma"]
    r_s = R_UNIVERSAL / gas["molar_mass"]
    cd = s.physical.supply.injector_discharge_coefficient
    flux = cd * p0 * math.sqrt(gamma / (r_s * temperature)) * (2.0 / (gamma + 1.0)) ** ((gamma + 1.0) / (2.0 * (gamma - 1.0)))
    return math.sqrt(4.0 * mass_flow / (math.pi * flux))
