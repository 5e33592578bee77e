"""Scenarios: the parameter layer, validated by pydantic.

A scenario (read by :func:`refloat.scenario.load_scenario` from a TOML file or a packaged
name such as ``velayudhan2018-250m``) holds everything a run needs: site, vessel, bags,
hydrodynamics, seabed, actuators, controller and simulation settings. Keys carry their unit as a suffix (``mass_kg``,
``water_depth_m``); inside the library everything is SI without suffixes.

Unknown keys are rejected with the closest valid key suggested, numbers are
bounds-checked, and cross-field rules (e.g. the target must lie above the seabed)
are checked, so that a bad file fails before any simulation starts.
:meth:`Scenario.with_values` is the one way to change fields by dotted path: every change
(``--set``, sweep points, Monte Carlo samples, tuned gains) is validated as a file would be.
"""

from __future__ import annotations

import difflib
import math
import typing
from typing import Literal

import numpy as np
import tomli_w
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_serializer, model_validator

from refloat.control.kinds import CONTROLLER_TYPES, DEFAULT_KIND
from refloat.errors import ScenarioError
from refloat.physics.soils import SOILS, soil_kp
from refloat.physics.shape_table import DEFAULT_BAG_DIAMETER_M, DEFAULT_BAG_LENGTH_M, DEFAULT_SHAPE, SHAPES, size_for_volume
from refloat.scenario.faults import Fault, fault_problems
from refloat.scenario.paths import list_item_class, list_item_union, section_class, set_path
from refloat.scenario.physical import PhysicalSettings, shape_problem
from refloat.scenario.uncertain_faults import UncertainFault, check_uncertain_faults, set_fault_entry
from refloat.scenario.uncertainty import Distribution, check_uncertainty

__all__ = [
    "Scenario",
    "Site",
    "Vessel",
    "Bags",
    "Hydrodynamics",
    "Seabed",
    "Actuators",
    "SmcSettings",
    "PidSettings",
    "SupervisorSettings",
    "Controller",
    "Simulation",
    "CUSTOM_BREAKOUT_FACTOR",
    "trapped_air_problem",
    "WEIGHT_CONTINGENCY_UNWEIGHED",
    "BREAKOUT_CONTINGENCY_UNTESTED",
    "validation_problems",
]

#: k_p of a ``soil = "custom"`` seabed whose breakout_factor is omitted: [V18]'s 0.3 (total lift 1.3 G) [-].
CUSTOM_BREAKOUT_FACTOR = 0.3
#: vessel.weight_contingency of a wreck nobody has weighed: its mass is known to +-5-10 % at best
#: (water in the compartments, mud and cargo, fuel, corrosion), so the rule takes the upper end;
#: the marine-lifting practice it follows (GL Noble Denton 0027/ND, DNV-ST-N001) is in docs/plan-check.md [-].
WEIGHT_CONTINGENCY_UNWEIGHED = 0.10
#: seabed.breakout_contingency of a seabed without soil tests: the suction breakout force is
#: predicted to +-50 % (NCEL R-755, docs/plan-check.md) [-].
BREAKOUT_CONTINGENCY_UNTESTED = 0.50


def _contingency(fix):
    """A ``mode="before"`` validator: a finite number is a fraction in [0, 1], with one line naming the fix."""

    def check(value):
        if isinstance(value, bool):
            return value  # pydantic says what a bool is not
        # NaN and inf are left to the sections' finite-number check, which names every such field alike
        if isinstance(value, (int, float)) and math.isfinite(value) and not 0.0 <= value <= 1.0:
            raise ValueError(f"{value!r} is not a fraction in [0, 1]; {fix}")
        return value

    return check


#: The largest hull refloat takes, well beyond any vessel ever built (the heaviest, Seawise Giant, displaced about
#: 6.6e8 kg fully laden), so that every derived force, gas volume and time stays a finite, non-zero float:
#: a mass of 1e308 kg made the wet weight overflow to inf and the purge sizing divide by zero.
#: field -> (largest value, unit, what the bound stands for).
_HULL_LIMITS = {
    "mass_kg": (1e9, "kg", "a million tonnes"),
    "displacement_m3": (1e6, "m^3", "a million cubic metres"),
    "length_m": (1000.0, "m", "a kilometre"),
    "breadth_m": (1000.0, "m", "a kilometre"),
    "height_m": (1000.0, "m", "a kilometre"),
    "pitch_inertia_kg_m2": (1e17, "kg m^2", "a million tonnes a kilometre long"),
}


def _hull_limit(value, info):
    """An ``after`` validator: a hull size no larger than :data:`_HULL_LIMITS` allows, with one line naming the fix."""
    top, unit, words = _HULL_LIMITS[info.field_name]
    if value > top:
        raise ValueError(f"{value:g} {unit} is beyond any vessel; give at most {top:g} {unit} ({words}, more than the "
                         "largest ship ever built), so that the derived forces and gas volumes stay finite")
    return value


def _takes_bool(annotation):
    """Whether a field's annotation admits True/False (a bool, or a union or literal holding one)."""
    if annotation is bool:
        return True
    return any(_takes_bool(a) or isinstance(a, bool) for a in typing.get_args(annotation))


#: The longest scenario name [characters]: it is part of the default result folder's name.
NAME_LIMIT = 120


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True, allow_inf_nan=False)

    @field_validator("*", mode="before")
    @classmethod
    def _no_bool_for_a_number(cls, value, info):
        # pydantic's lax mode reads true as 1 and false as 0: "mass_kg = true" became a 1 kg hull
        if isinstance(value, bool) and not _takes_bool(cls.model_fields[info.field_name].annotation):
            raise ValueError(f"input should be a number, not the boolean {str(value).lower()}; give the value "
                             "(TOML true/false are for switches only)")
        return value


class Site(_Section):
    """Where the wreck lies."""

    water_depth_m: float = Field(gt=0, le=11_000, description="Depth of the seabed below the surface [m].")
    target_depth_m: float = Field(10.0, ge=0, description="Depth to bring the vessel's origin to [m] (L7, ASSUMED 10 m).")
    water_density_kg_m3: float = Field(1025.0, gt=900, lt=1100, description="Sea-water density [kg/m^3].")
    gravity_m_s2: float = Field(9.81, gt=9.7, lt=9.9, description="Gravitational acceleration [m/s^2].")
    atmospheric_pressure_pa: float = Field(101_325.0, gt=50_000, lt=120_000, description="Surface pressure [Pa].")
    water_temperature_k: float = Field(283.0, gt=260, lt=320, description="Water and (isothermal) gas temperature [K].")


class Vessel(_Section):
    """The sunken body (the [V18] pontoon by default)."""

    mass_kg: float = Field(gt=0, description="Dry mass of the hull [kg]. At most 1e9 kg (a million tonnes): larger sizes overflow the derived forces and gas volumes.")
    length_m: float = Field(gt=0, description="Length, also the reference length l of eq. (8) [m]. At most 1000 m (a kilometre): larger sizes overflow the derived forces and gas volumes.")
    breadth_m: float = Field(gt=0, description="Breadth [m]. At most 1000 m (a kilometre): larger sizes overflow the derived forces and gas volumes.")
    height_m: float = Field(1.5, gt=0, description="Hull height H_p [m] (ASSUMED 1.5 m for the pontoon). At most 1000 m (a kilometre): larger sizes overflow the derived forces and gas volumes.")
    displacement_m3: float = Field(gt=0, description="Volume of water displaced by the hull structure [m^3]. At most 1e6 m^3 (a million cubic metres): larger sizes overflow the derived forces and gas volumes.")
    pitch_inertia_kg_m2: float = Field(gt=0, description="Rigid-body pitch inertia I_yy about the origin [kg m^2]. At most 1e17 kg m^2 (a million tonnes a kilometre long): larger sizes overflow the derived forces and gas volumes.")
    cg_x_m: float = Field(0.0, description="Centre of gravity, forward of the origin [m].")
    cg_z_m: float = Field(0.0, description="Centre of gravity, below the origin (z down) [m].")
    cb_x_m: float = Field(0.0, description="Hull centre of buoyancy, forward of the origin [m].")
    cb_z_m: float = Field(0.0, description="Hull centre of buoyancy, below the origin (z down) [m].")
    compressibility_n_m: float = Field(0.0, ge=0, description="Hull buoyancy change per metre of depth, mu of eq. (3) [N/m].")
    trapped_air_m3: float = Field(0.0, ge=0, description="Air trapped in the hull, its volume at the seabed [m^3] (physical mode, docs/PHYSICS.md B4): it expands by Boyle's law as the hull rises and lifts at the hull's centre of buoyancy; at most vessel.displacement_m3.")
    trapped_air_vent_depth_m: float | None = Field(None, ge=0, description="Depth above which the trapped air vents what it gains, e.g. through an open hatch [m] (B4); omitted: it never vents.")
    weight_contingency: float = Field(
        WEIGHT_CONTINGENCY_UNWEIGHED,
        description="How well mass_kg is known, as a fraction of it [-]: the plan check lifts mass x (1 + this) and "
                    "checks the jolt at mass x (1 - this) (docs/plan-check.md, load cases); default 0.10, the rule for "
                    "a wreck nobody has weighed; give a smaller one for a weighed hull.")

    _check_hull_limits = field_validator(*_HULL_LIMITS, mode="after")(_hull_limit)
    _check_weight_contingency = field_validator("weight_contingency", mode="before")(_contingency(
        "give how well vessel.mass_kg is known as a fraction of it, e.g. 0.1 for a wreck nobody has weighed, "
        "less for a hull that was weighed"))


class Bags(_Section):
    """The lift bags, lumped as one centre of lift in paper mode."""

    count: int = Field(6, ge=1, le=200, description="Number of bags [-].")
    rated_lift_t: float | None = Field(
        None, gt=0, le=1000,
        description="Rated lift of one bag [t] ('5 t bags'), instead of diameter_m and length_m: the full volume is "
                    "rated_lift_t x 1000 / site.water_density_kg_m3 (the bag lifts its rating, less its own weight, "
                    "in the water of the site) and the bag keeps the default bag's proportions, length = 1.594 x "
                    "diameter (refloat.physics.shape_table.size_for_volume).")
    diameter_m: float = Field(DEFAULT_BAG_DIAMETER_M, gt=0, description="Bag diameter [m]; omitted: from rated_lift_t, "
                              "else the [V18] pontoon's 1.129 m (a warning says so).")
    length_m: float = Field(DEFAULT_BAG_LENGTH_M, gt=0, description="Bag length (height of the vertical cylinder) [m]; "
                            "omitted: from rated_lift_t, else the [V18] pontoon's 1.8 m (a warning says so).")
    kind: Literal["open", "closed"] = Field("open", description="Open-bottom (spills when full) or closed (relief valve).")
    shape: Literal[tuple(SHAPES)] = Field(DEFAULT_SHAPE, description="Bag shape (physical mode, G4): vertical cylinder (diameter x height), horizontal cylinder / pillow (closed; diameter x length, lying down), parachute (open; crown diameter x height).")
    gas: Literal["air", "nitrogen"] = "air"
    lift_x_m: float | None = Field(None, description="Centre of lift forward of the origin x_L [m]; omitted: the trim rule x_L = (x_g W - x_b B) / G (refloat.models.layout).")
    lift_z_m: float | None = Field(None, le=0, description="Centre of lift below the origin (negative = above) z_L [m]; omitted: the deck, -height_m / 2.")
    initial_gas_volume_m3: float = Field(0.0, ge=0, description="Gas already in the bags at t = 0 [m^3].")

    @model_validator(mode="after")
    def _check_shape(self):
        given = sorted({"diameter_m", "length_m"} & self.model_fields_set)
        if self.rated_lift_t is not None and given:
            raise ValueError(f"bags.rated_lift_t: give a bag's rated lift or its size (bags.{given[0]}), not both; "
                             f"remove one (the rated lift sizes the bag)")
        problem = shape_problem(self.shape, self.kind, self.diameter_m, self.length_m, "bags")
        if problem:
            raise ValueError(problem)
        return self

    @model_serializer(mode="wrap")
    def _size_out(self, handler):
        # a bag given by its rated lift is written as it was given (its size is derived again
        # on the way in, and written beside the rating would be refused as both); a file
        # without the field dumps as before, so the hash of every earlier scenario stands
        data = handler(self)
        if isinstance(data, dict):
            if data.get("rated_lift_t") is None:
                data.pop("rated_lift_t", None)
            else:
                data.pop("diameter_m", None)
                data.pop("length_m", None)
        return data


class Hydrodynamics(_Section):
    """Non-dimensional hydrodynamic derivatives of eq. (8), corrected as in docs/PHYSICS.md H2."""

    reference_speed_m_s: float = Field(1.0, gt=0, description="Reference speed U of eq. (8) (ASSUMED 1 m/s).")
    z_wdot: float = Field(-0.0157, le=0, description="Z'_wdot, heave added mass [-].")
    z_qdot: float = Field(-0.00041, description="Z'_qdot [-].")
    m_wdot: float = Field(-0.00053, description="M'_wdot [-].")
    m_qdot: float = Field(-0.00079, le=0, description="M'_qdot, pitch added inertia [-].")
    z_w: float = Field(-0.043938, le=0, description="Z'_w, heave damping [-] (printed Z'_v in [V18]).")
    z_q: float = Field(-0.017455, description="Z'_q [-] (printed Z'_qdot in [V18]).")
    m_w: float = Field(-0.011175, description="M'_w [-] (printed M'_v; the DSRV set has +0.011175).")
    m_q: float = Field(-0.01131, le=0, description="M'_q, pitch damping [-] (printed M'_qdot in [V18]).")


class Seabed(_Section):
    """Suction breakout (paper mode: eq. 9-12 with S5)."""

    # the soil names are the keys of the one soil table (refloat.physics.soils.SOILS)
    soil: Literal[(*SOILS, "custom")] = Field("custom", description="Soil preset of k_p (the table refloat.physics.soils.SOILS): eq. (10) sands and clay, or mud (very soft clay, k_p 1.0-1.5, NCEL R-591/R-755); 'custom' uses breakout_factor.")
    breakout_factor: float | None = Field(None, ge=0, le=2.0, description="k_p of eq. (9) [-]; omitted: mid-range of the soil preset, or [V18]'s 0.3 for 'custom'.")
    breakout_time_s: float = Field(100.0, ge=0, description="Time at which the suction lets go if the lift exceeds the wet weight [s].")
    breakout_time_origin: Literal["start", "load"] = Field("start", description="'start': t_b counted from t = 0 ([V18]); 'load': from when the lift first exceeds the wet weight.")
    breakout_contingency: float = Field(
        BREAKOUT_CONTINGENCY_UNTESTED,
        description="How well breakout_factor is known, as a fraction of it [-]: the plan check lifts with "
                    "k_p x (1 + this) and checks the jolt at k_p x (1 - this) (docs/plan-check.md, load cases); "
                    "default 0.50, the +-50 % of a suction breakout prediction (NCEL R-755) for an untested seabed.")

    _check_breakout_contingency = field_validator("breakout_contingency", mode="before")(_contingency(
        "give how well seabed.breakout_factor is known as a fraction of it, e.g. 0.5 for an untested seabed "
        "(NCEL R-755's +-50 %)"))

    @model_validator(mode="after")
    def _resolve_breakout_factor(self):
        # set past validate_assignment, so the field stays unset: Scenario.with_values then
        # derives it again from a changed soil, as loading the changed file would
        if self.breakout_factor is None:
            k_p = CUSTOM_BREAKOUT_FACTOR if self.soil == "custom" else soil_kp(self.soil)
            object.__setattr__(self, "breakout_factor", k_p)
        return self


class Actuators(_Section):
    """Gas inflow and purge limits (paper mode: volumetric rates at local pressure)."""

    max_fill_rate_m3_s: float | None = Field(None, gt=0, description="Largest inflow rate at local pressure [m^3/s]; omitted: derived (docs/design.md D2).")
    max_purge_rate_m3_s: float | None = Field(None, gt=0, description="Largest purge rate at local pressure [m^3/s]; omitted: derived from the purge valves (D3).")


class SmcSettings(_Section):
    """Sliding-mode controller (eq. 28-29, docs/PHYSICS.md C2)."""

    heave_pole: float | None = Field(None, lt=0, description="Closed-loop heave pole [1/s]; the depth pole is 0 and the pitch pair stays at its open-loop value; omitted: derived (D10).")
    eta_m_s: float | None = Field(None, gt=0, description="Reaching rate eta: the ascent speed far from the target [m/s]; omitted: derived (D7).")
    boundary_layer_m: float | None = Field(None, gt=0, description="Boundary-layer thickness phi [m]; inside it the approach is exponential with tau = phi/eta; omitted: derived (D8).")
    design_depth: Literal["initial", "target"] = Field("initial", description="Depth at which the gas density of the design model is taken.")


class PidSettings(_Section):
    """Purge-valve PID on the excess gas volume (docs/PHYSICS.md C4, V8)."""

    kp_1_m3: float | None = Field(None, ge=0, description="Proportional gain: valve opening per m^3 of gas beyond the SMC's demand [1/m^3]; omitted: derived (D11).")
    ki_1_m3_s: float | None = Field(None, ge=0, description="Integral gain [1/(m^3 s)]; omitted: derived (D11).")
    kd_s_m3: float = Field(0.0, ge=0, description="Derivative gain [s/m^3].")
    derivative_filter_s: float = Field(0.2, ge=0, description="Time constant of the first-order filter on the derivative [s].")


class SupervisorSettings(_Section):
    """Supervisory Mamdani fuzzy controller ([V18] section 3.3, Table 1)."""

    variant: Literal["prod-probor", "min-max"] = Field("prod-probor", description="Inference operators: prod/probor ([V18]'s best) or min/max.")
    depth_error_scale_m: float | None = Field(None, gt=0, description="Depth error mapped to the edge (+/-1) of the normalised universe [m]; omitted: derived (D5).")
    rate_scale_m_s: float | None = Field(None, gt=0, description="Depth-error rate mapped to +/-1 [m/s]; omitted: derived (D6).")
    rate_sign: Literal[1, -1] = Field(1, description="+1: rate input = d(z_e)/dt = -ascent rate (correct); -1 feeds +ascent rate (unstable, for demonstration).")
    fis_file: str | None = Field(None, description="Replace the packaged supervisor by a MATLAB .fis or fuzzylite .fll file.")
    lookup_table_points: int = Field(0, ge=0, le=2001, description="0 = exact inference; N > 1 = bilinear lookup table on an N x N grid (faster for big batches).")


class Controller(_Section):
    """Which controller runs and how often."""

    type: Literal[CONTROLLER_TYPES] = Field(
        DEFAULT_KIND, description="supervisor: [V18]'s; smc, pid, uncontrolled: baselines; fault_aware: the "
                                  "supervisor with dropout, runaway and lost-bag responses (docs/fault-aware.md).")
    sample_time_s: float = Field(0.1, gt=0, le=10, description="Controller sample time (zero-order hold) [s].")
    smc: SmcSettings = Field(default_factory=SmcSettings)
    pid: PidSettings = Field(default_factory=PidSettings)
    supervisor: SupervisorSettings = Field(default_factory=SupervisorSettings)
    staged_breakout_fraction: float | None = Field(
        None, gt=0, le=2.0,
        description="Staged breakout: while the hull is held, fill only to (1 + this) G and let the suction let go with "
                    "time (paper: the t_b rule; physical: S2) instead of filling to (1 + k_p) G, so only this x G is "
                    "released at breakout [-]; omitted: [V18]'s (1 + k_p) G (docs/plan-check.md). With breakout = "
                    "\"stepped\" it is the special case of one step held until the hull lets go.")
    estimator: Literal["off", "observer"] = Field(
        "off", description="Online estimate of the net buoyancy error (wet weight, trapped air, a leak, a wrong "
                                "drag in one force): a disturbance observer on heave whose estimate corrects the "
                                "neutral volume the controllers aim at, with the suction allowance ramped out at "
                                "release (docs/design.md D17); off (the default until the physical-mode breakout surge is held, D17): the "
                                "plan's mass is taken as the truth ([V18]).")
    breakout: Literal["fill", "stepped"] = Field(
        "fill", description="stepped: while the hull is held, fill in steps with hold points from below the lightest "
                            "wreck the weight contingency allows until the "
                               "hull is seen to move, as salvors do (docs/design.md D18); fill: [V18]'s fill to "
                               "(1 + k_p) G (or the staged fraction) and wait.")


class Simulation(_Section):
    """Integration settings."""

    duration_s: float = Field(2000.0, gt=0, le=1e6, description="End time [s].")
    time_step_s: float = Field(0.1, gt=0, le=1.0, description="Fixed RK4 step [s]; must divide the controller sample time.")
    output_interval_s: float = Field(1.0, gt=0, description="Interval of the written time series [s].")
    seed: int = Field(0, ge=0, le=2**63 - 1, description="Root seed of every random stream (a 64-bit number: the run tables store it as one).")
    target_band_m: float = Field(1.0, gt=0, description="Half-width of the band used for time_to_target_s [m].")
    ascent_rate_limit_m_s: float = Field(0.6, gt=0, description="L1 safety limit [m/s].")
    pitch_limit_deg: float = Field(15.0, gt=0, description="L2 safety limit [deg].")
    impact_speed_limit_m_s: float = Field(0.5, gt=0, description="Landing speed on the seabed counted as unsafe when exceeded, physical mode (W3) [m/s]; default the 0.5 m/s set-down speed of GL Noble Denton 0027/ND Rev 11 section 19.5.1.")


class Scenario(_Section):
    """A complete lift scenario."""

    name: str = Field("custom", description=f"Scenario name (at most {NAME_LIMIT} characters: it names the result folders).")
    description: str = ""

    @field_validator("name", mode="after")
    @classmethod
    def _short_name(cls, value):
        # the name is part of every default result folder's name, which a file system bounds (255 bytes)
        if len(value) > NAME_LIMIT:
            raise ValueError(f"{len(value)} characters; give a name of at most {NAME_LIMIT} (it names the result "
                             "folders), and put the rest in description")
        if not value.strip() or any(ch in value for ch in "/\\\0\n\r\t"):
            raise ValueError(f"{value[:40]!r} cannot name a folder; give a name without slashes, tabs or line breaks")
        return value
    mode: Literal["paper", "physical"] = Field("paper", description="'paper' replicates [V18]; 'physical' closes its gaps.")
    site: Site
    vessel: Vessel
    bags: Bags = Field(default_factory=Bags)
    hydrodynamics: Hydrodynamics = Field(default_factory=Hydrodynamics)
    seabed: Seabed = Field(default_factory=Seabed)
    actuators: Actuators = Field(default_factory=Actuators)
    controller: Controller = Field(default_factory=Controller)
    simulation: Simulation = Field(default_factory=Simulation)
    physical: PhysicalSettings = Field(default_factory=PhysicalSettings)
    faults: list[Fault] = Field(
        default_factory=list,
        description="Faults put into a physical-mode run (docs/PHYSICS.md section 18, F1-F8): [[faults]] entries.",
    )
    uncertainty: dict[str, Distribution] = Field(
        default_factory=dict,
        description="Distributions on numeric plant fields by dotted path, for 'refloat montecarlo'.",
    )
    # written [[uncertainty.faults]] in a file (the [uncertainty] table holds both): moved
    # here on the way in and back on the way out, so that `uncertainty` stays one table
    # of dotted path -> distribution for every reader
    uncertain_faults: list[UncertainFault] = Field(
        default_factory=list,
        description="[[uncertainty.faults]]: faults that may happen, each with a probability (refloat.scenario.uncertain_faults).",
    )

    @model_validator(mode="before")
    @classmethod
    def _uncertain_faults_in(cls, data):
        if isinstance(data, dict):
            if "uncertain_faults" in data:
                raise ValueError("uncertain_faults: unknown key; write the entries as [[uncertainty.faults]]")
            table = data.get("uncertainty")
            if isinstance(table, dict) and any(k == "faults" or str(k).startswith("faults.") for k in table):
                data = dict(data)
                table = dict(table)
                entries = table.pop("faults", [])
                # a dotted path into an entry (Scenario.with_values({"uncertainty.faults.0.probability": p}))
                for key in [k for k in table if str(k).startswith("faults.")]:
                    entries = set_fault_entry(entries, key, table.pop(key))
                data["uncertain_faults"] = entries
                data["uncertainty"] = table
        return data

    @model_serializer(mode="wrap")
    def _uncertain_faults_out(self, handler):
        data = handler(self)
        if isinstance(data, dict) and "uncertain_faults" in data:
            entries = data.pop("uncertain_faults")
            if entries:
                data["uncertainty"] = {**(data.get("uncertainty") or {}), "faults": entries}
        return data

    @model_validator(mode="after")
    def _size_rated_bags(self):
        # set past validate_assignment, so the size stays unset: with_values derives it again
        # from a changed rating or water density, as loading the changed file would
        bags = self.bags
        if bags.rated_lift_t is not None:
            volume = bags.rated_lift_t * 1000.0 / self.site.water_density_kg_m3
            diameter, length = size_for_volume(bags.shape, volume)
            object.__setattr__(bags, "diameter_m", diameter)
            object.__setattr__(bags, "length_m", length)
        return self

    @model_validator(mode="after")
    def _check_uncertain_faults(self):
        if self.uncertain_faults:
            problems = check_uncertain_faults(self)
            if problems:
                more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
                raise ValueError(problems[0] + more)
        return self

    @model_validator(mode="after")
    def _check_uncertainty_paths(self):
        if self.uncertainty:
            problems = check_uncertainty(self.uncertainty, type(self))
            if problems:
                more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
                raise ValueError(problems[0] + more)
        return self

    @model_validator(mode="after")
    def _cross_checks(self):
        site = self.site
        if site.target_depth_m >= site.water_depth_m:
            raise ValueError(
                f"site.target_depth_m: the target ({site.target_depth_m:g} m) must be shallower than the seabed "
                f"(site.water_depth_m = {site.water_depth_m:g} m); lower target_depth_m or check water_depth_m"
            )
        problem = floating_hull_problem(self)
        if problem:
            raise ValueError(problem)
        sim = self.simulation
        ratio = self.controller.sample_time_s / sim.time_step_s
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(
                f"simulation.time_step_s: {sim.time_step_s:g} s must divide controller.sample_time_s = "
                f"{self.controller.sample_time_s:g} s; choose e.g. {self.controller.sample_time_s / max(1, round(ratio)):g}"
            )
        # the physical engine holds the controller's output over whole steps and reads the
        # sensors at controller ticks, so both grids must nest in the controller's (paper
        # mode uses neither: a paper run with controller.sample_time_s = 0.2 is not held up
        # by the default 0.1 s sensor interval)
        ts, ph = self.controller.sample_time_s, self.physical
        if self.mode == "physical" and ph.time_step_s is not None:
            ratio = ts / ph.time_step_s
            if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
                raise ValueError(
                    f"physical.time_step_s: {ph.time_step_s:g} s must divide controller.sample_time_s = {ts:g} s; "
                    f"choose e.g. {ts / math.ceil(ratio - 1e-9):g}"
                )
        ratio = ph.sensors.sample_time_s / ts
        if self.mode == "physical" and (abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1):
            raise ValueError(
                f"physical.sensors.sample_time_s: {ph.sensors.sample_time_s:g} s must be a whole multiple of "
                f"controller.sample_time_s = {ts:g} s; choose e.g. {ts * max(1, round(ratio)):g}"
            )
        problem = trapped_air_problem(self)
        if problem:
            raise ValueError(problem)
        problems = fault_problems(self.faults, self.mode, len(ph.bags or ()) or self.bags.count,
                                  len(ph.supply.charges), site.water_depth_m)
        if problems:
            more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
            raise ValueError(problems[0] + more)
        # the series can be written at the step the mode integrates with (physical.time_step_s may be finer)
        step = (self.physical.time_step_s or sim.time_step_s) if self.mode == "physical" else sim.time_step_s
        if sim.output_interval_s < step * (1 - 1e-9):
            raise ValueError(f"simulation.output_interval_s: must be at least the integration step ({step:g} s)")
        # the solver writes every round(interval / step) steps: any other interval would be silently changed
        n = sim.output_interval_s / step
        if abs(n - round(n)) > 1e-9 * max(1.0, n):
            raise ValueError(f"simulation.output_interval_s: {sim.output_interval_s:g} s is not a whole number of "
                             f"integration steps ({step:g} s); give e.g. {step * max(1, round(n)):g}")
        return self

    # --- derived quantities (properties, not defaults: STYLE.md 2.5) -------------------
    @property
    def wet_weight_n(self):
        """Submerged weight G = W - B of the hull [N] (eq. 9)."""
        g, rho = self.site.gravity_m_s2, self.site.water_density_kg_m3
        return self.vessel.mass_kg * g - rho * g * self.vessel.displacement_m3

    @property
    def required_lift_force_n(self):
        """Total lift force F = (1 + k_p) G needed for breakout [N] (eq. 9)."""
        return (1.0 + self.seabed.breakout_factor) * self.wet_weight_n

    def to_toml_dict(self):
        """Plain dict in file layout (units in keys), for writing as TOML."""
        # JSON has no infinity, so the JSON dump turns a fault's duration_s = inf ("to the end of
        # the run") into null, which TOML cannot write; TOML has inf: take it from the plain dump
        return _non_finite_back(self.model_dump(mode="json", exclude_none=True), self.model_dump(exclude_none=True))

    def to_toml(self):
        """The scenario as the text of a TOML file, which :func:`refloat.scenario.load_scenario` reads back."""
        return tomli_w.dumps(self.to_toml_dict())

    @classmethod
    def from_dict(cls, data, source="scenario"):
        """Validate a dict in file layout (as TOML reads it) into a scenario.

        Parameters
        ----------
        data : dict
            Sections and keys as in a scenario file.
        source : str
            Where the data came from, named in the error (a path, a packaged name).

        Returns
        -------
        Scenario

        Raises
        ------
        refloat.errors.ScenarioError
            One line per problem, each naming the field and the fix.
        """
        try:
            return cls.model_validate(data)
        except ValidationError as exc:
            raise ScenarioError(validation_problems(exc), source) from None

    def with_values(self, values, *, keep_uncertainty=True):
        """A copy with the fields named by dotted paths set to ``values``, validated as a file would be.

        The values are set all at once and then validated together, so two changes that
        are only valid jointly (a deeper seabed and a deeper target) can be made in one
        call. The copy is the scenario's file with those keys changed: a field the file
        left out and the scenario derived (``seabed.breakout_factor`` from
        ``seabed.soil``) is derived again from the new values.

        Parameters
        ----------
        values : dict
            ``{dotted_path: value}``, applied in order. A path names a field through its
            sections (``seabed.breakout_factor``), an entry of a list by its index
            (``physical.bags.0.x_m``) or an entry of the ``uncertainty`` table by its key
            (``uncertainty.seabed.breakout_factor``). A dict set on a section is merged
            into it. numpy scalars are taken as the Python numbers they hold.
        keep_uncertainty : bool
            False: the copy's ``uncertainty`` table is empty (one sampled plant of a study,
            not a study).

        Returns
        -------
        Scenario
            A new, validated scenario; ``self`` is unchanged.

        Raises
        ------
        refloat.errors.ScenarioError
            One line per problem, each naming the field and the fix: an unknown path (with
            the closest valid key), a value out of bounds, a non-finite number, a broken
            cross-field rule. Values are never clipped.

        Examples
        --------
        >>> from refloat.scenario import load_scenario
        >>> sc = load_scenario("velayudhan2018-250m")
        >>> sc.with_values({"seabed.breakout_factor": 0.35}).seabed.breakout_factor
        0.35
        """
        data = self.model_dump(exclude_unset=True)
        if not keep_uncertainty:
            data["uncertainty"] = {}
        problems = []
        for path, value in dict(values).items():
            if isinstance(value, np.generic):
                value = value.item()
            problem = set_path(type(self), data, str(path), value)
            if problem:
                problems.append(problem)
        if problems:
            raise ScenarioError(problems, self.name)
        return type(self).from_dict(data, self.name)




def floating_hull_problem(scenario):
    """Why the hull would not lie on the seabed (no heavier than the water it displaces), or None.

    The wet weight G is what every lift rule sizes from; with G <= 0 (a 1 kg hull, a mass of 1e-320 kg)
    the design took the square root of a negative gas demand.
    """
    v, site = scenario.vessel, scenario.site
    water_kg = site.water_density_kg_m3 * v.displacement_m3
    if v.mass_kg <= water_kg:
        return (f"vessel.mass_kg: {v.mass_kg:g} kg is no heavier than the {water_kg:.4g} kg of water the hull displaces "
                f"(vessel.displacement_m3 = {v.displacement_m3:g} m³), so it would float and needs no lift bags; "
                "check mass_kg (the dry mass, in kg) and displacement_m3")
    return None


def trapped_air_problem(scenario):
    """Why the scenario's trapped-air pocket (``vessel.trapped_air_*``, B4) is invalid, or None."""
    v, site = scenario.vessel, scenario.site
    if v.trapped_air_m3 > 0 and scenario.mode == "paper":
        return (f"vessel.trapped_air_m3: paper mode has no trapped air ([V18]'s model), so the {v.trapped_air_m3:g} m³ "
                "pocket would be ignored; use mode = \"physical\" (--mode physical), or set it to 0")
    if v.trapped_air_m3 > v.displacement_m3:
        return (f"vessel.trapped_air_m3: the {v.trapped_air_m3:g} m³ pocket is larger than the hull's displacement "
                f"(vessel.displacement_m3 = {v.displacement_m3:g} m³); give its volume at the seabed, at most the displacement")
    vent = v.trapped_air_vent_depth_m
    if vent is not None and vent >= site.water_depth_m:
        return (f"vessel.trapped_air_vent_depth_m: {vent:g} m is not above the seabed (site.water_depth_m = "
                f"{site.water_depth_m:g} m); give a shallower depth, or leave it out for a pocket that never vents")
    return None


# --- validation errors as one line each -------------------------------------------------


def _fields_at(model_cls, loc):
    """Valid keys of the section that ``loc`` points into (for 'did you mean')."""
    cls, i = model_cls, 0
    while i < len(loc) - 1:
        part = loc[i]
        if isinstance(part, int):
            i += 1
            continue  # the entry of a list: its class is the list's item class, already taken
        field = cls.model_fields.get(part)
        if field is None:
            return []
        members = list_item_union(field.annotation)
        if members is not None:  # an entry of a tagged list: pydantic names its tag after the index
            cls = members.get(loc[i + 2]) if i + 2 < len(loc) - 1 else None
            i += 3
        else:
            cls = section_class(field.annotation) or list_item_class(field.annotation)
            i += 1
        if cls is None:
            return []
    return list(cls.model_fields)


def _union_tags(model_cls, loc):
    """The tags of the tagged list whose entry ``loc`` names (``("faults", 0)``), or []."""
    cls = model_cls
    for part in loc[:-1]:
        if isinstance(part, int) or cls is None:
            continue
        field = cls.model_fields.get(part)
        if field is None:
            return []
        members = list_item_union(field.annotation)
        if members is not None:
            return list(members)
        cls = section_class(field.annotation) or list_item_class(field.annotation)
    return []


def _untagged(model_cls, loc):
    """``loc`` without the tags pydantic puts after the index of a tagged-list entry (faults.0.bag_leak.bag)."""
    out, cls, i = [], model_cls, 0
    while i < len(loc):
        part = loc[i]
        out.append(part)
        field = cls.model_fields.get(part) if (cls is not None and isinstance(part, str)) else None
        members = list_item_union(field.annotation) if field is not None else None
        if members is not None and i + 2 < len(loc) and loc[i + 2] in members:
            out.append(loc[i + 1])
            cls = members[loc[i + 2]]
            i += 3
            continue
        cls = (section_class(field.annotation) or list_item_class(field.annotation)) if field is not None else (
            cls if isinstance(part, int) else None)
        i += 1
    return out


def _format_error(err, model_cls):
    loc = list(err["loc"])
    # a list entry is named by its index, as Scenario.with_values names it (physical.bags.0.x_m);
    # the [[uncertainty.faults]] entries by the file's name of them
    path = ".".join(str(p) for p in _untagged(model_cls, loc)) or "scenario"
    if loc and loc[0] == "uncertain_faults":
        path = "uncertainty.faults" + path[len("uncertain_faults"):]
    kind = err["type"]
    tags = _union_tags(model_cls, loc) if kind in ("union_tag_invalid", "union_tag_not_found") else []
    if tags:  # an entry of a tagged list ([[faults]]) with a missing or unknown tag
        key = str(err.get("ctx", {}).get("discriminator", "kind")).strip("'")
        got = err.get("ctx", {}).get("tag")
        if got is None:
            return f"{path}.{key}: required field is missing; one of {', '.join(tags)}"
        close = difflib.get_close_matches(str(got), tags, n=1)
        hint = f"did you mean '{close[0]}'?" if close else f"one of {', '.join(tags)}"
        return f"{path}.{key}: unknown {key} '{got}'; {hint}"
    if kind == "extra_forbidden":
        valid = _fields_at(model_cls, loc)
        close = difflib.get_close_matches(str(loc[-1]), valid, n=1)
        hint = f"did you mean '{close[0]}'?" if close else f"valid keys here: {', '.join(valid)}"
        return f"{path}: unknown key; {hint}"
    if kind == "missing":
        return f"{path}: required field is missing; add it (see 'refloat scenarios show velayudhan2018-250m')"
    if kind == "finite_number":
        return f"{path}: must be a finite number (got {err.get('input')!r})"
    msg = err["msg"]
    if msg.startswith("Value error, "):
        text = msg[len("Value error, "):]
        return text if ":" in text.split(" ")[0] else f"{path}: {text}"
    got = err.get("input")
    got_txt = f" (got {got!r})" if got is not None and not isinstance(got, dict) else ""
    return f"{path}: {msg.lower()}{got_txt}"


def validation_problems(exc, model_cls=Scenario):
    """A pydantic ``ValidationError`` of a scenario as one-line messages, unknown keys first.

    Parameters
    ----------
    exc : pydantic.ValidationError
        Raised by validating a dict against ``model_cls``.
    model_cls : type
        The model that was validated (for the valid keys of a 'did you mean').

    Returns
    -------
    list of str
        One line per problem, each naming the dotted field path and the fix.
    """
    # unknown keys first: a typo'd key is the cause of the 'missing' report that follows it
    errors = sorted(exc.errors(), key=lambda e: e["type"] != "extra_forbidden")
    return [_format_error(e, model_cls) for e in errors]


def _non_finite_back(data, plain):
    """``data`` (a JSON-mode dump) with the infinities and NaNs of ``plain`` (the same dump, Python mode) put back."""
    if isinstance(data, dict) and isinstance(plain, dict):
        return {k: _non_finite_back(v, plain.get(k)) for k, v in data.items()}
    if isinstance(data, list) and isinstance(plain, (list, tuple)) and len(data) == len(plain):
        return [_non_finite_back(a, b) for a, b in zip(data, plain)]
    if data is None and isinstance(plain, float) and not math.isfinite(plain):
        return plain
    return data
