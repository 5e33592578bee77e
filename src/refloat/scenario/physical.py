"""Physical-mode scenario sections (``[physical]`` and its sub-tables).

Every key carries its unit; every number is bounds-checked; unknown keys are rejected
(``extra="forbid"``). The defaults are the docs/PHYSICS.md section 12 parameter set for the
[V18] pontoon; values marked ASSUMED are modelling choices (see ``docs/physical-mode.md``).

The pre-run plan check of both modes is :func:`refloat.plan.check.check_plan`.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from refloat.physics.shape_table import SHAPES, shape_problem

__all__ = [
    "PhysicalSettings",
    "HullSettings",
    "ValveSettings",
    "SupplySettings",
    "GeneratorCharge",
    "PhysicalSeabed",
    "CurrentSettings",
    "SensorSettings",
    "GasSettings",
    "BagSpec",
    "PhysicalControllerOverrides",
    "SurfaceSettings",
    "shape_problem",
]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True, allow_inf_nan=False)


class HullSettings(_Section):
    """Rigid body and hydrodynamics of the hull (H1, H3, H4, R1)."""

    pitch_inertia_kg_m2: float | None = Field(None, gt=0, description="Rigid-body pitch inertia about CO [kg m^2]; omitted: vessel.pitch_inertia_kg_m2 (docs/design.md D0).")
    added_mass_plate: float | None = Field(None, ge=0, le=3, description="Rectangular-plate heave added-mass coefficient C_A [-]; omitted: DNV-RP-C205 table at the vessel's L/B (D1).")
    added_mass_bag: float = Field(0.5, ge=0, le=3, description="Bag added-mass coefficient C_A,bag [-] (ASSUMED).")
    pitch_strip_factor: float = Field(0.8, ge=0, le=2, description="Strip factor of the pitch added inertia [-] (H1).")
    surge_added_mass_fraction: float = Field(0.1, ge=0, le=2, description="Surge added mass / (rho L B H_p) [-] (H1, ASSUMED).")
    drag_heave: float = Field(1.2, ge=0, le=5, description="Cross-flow drag coefficient of the hull C_D,z [-] (flat plate broadside, ASSUMED).")
    drag_bag: float = Field(0.85, ge=0, le=5, description="Bag drag coefficient C_D,bag [-] (short cylinder end-on, ASSUMED).")
    drag_surge: float = Field(1.1, ge=0, le=5, description="Surge drag coefficient C_D,x [-] (ASSUMED).")
    linear_damping_fraction: float = Field(0.01, ge=0, le=1, description="Linear damping as a fraction of critical, heave, pitch and surge [-] (H4, ASSUMED).")
    surge: bool = Field(False, description="Let surge u be free (R1 with the Munk moment); False fixes u = 0 as [V18].")


class ValveSettings(_Section):
    """Purge valves, one on top of every bag (V1-V7)."""

    diameter_m: float | None = Field(None, gt=0, le=2, description="Purge-valve bore [m]; omitted: sized from the purge demand (D13).")
    discharge_coefficient: float = Field(0.65, gt=0, le=1, description="Discharge coefficient C_d [-] (V6, ASSUMED).")
    time_constant_s: float = Field(0.2, gt=0, le=30, description="Actuator lag tau_v [s] (V6).")
    stroke_time_s: float = Field(0.5, gt=0, le=60, description="Full-stroke time T_stroke; rate limit 1/T_stroke [s] (ASSUMED).")
    relief_set_pa: float = Field(10_000.0, gt=0, description="Closed-bag relief-valve set overpressure [Pa] (V7, ~1 msw).")
    relief_band_pa: float = Field(2_000.0, gt=0, description="Overpressure above the set point at which the relief valve is fully open [Pa] (ASSUMED).")
    relief_diameter_m: float = Field(0.1, gt=0, le=1, description="Relief-valve bore of a closed bag [m] (ASSUMED).")


class GeneratorCharge(_Section):
    """One discrete, non-throttleable gas-generator charge (A3) feeding the supply plenum."""

    mass_kg: float = Field(gt=0, description="Gas mass of the charge m_c [kg].")
    burn_time_s: float = Field(15.0, gt=0, description="Burn duration t_burn [s] (SuSy: ~15 s).")
    fire_time_s: float = Field(0.0, ge=0, description="Ignition time [s].")


class SupplySettings(_Section):
    """Gas supply: reservoir (plenum) with a choked injector and a finite budget (A1, A2, A4)."""

    mass_kg: float | None = Field(None, ge=0, description="Gas on board at t = 0, in the reservoir [kg] (A4); omitted: 2 x the breakout gas deliverable (D2).")
    pressure_pa: float = Field(2.0e7, gt=0, le=1e8, description="Reservoir pressure at t = 0 [Pa] (200 bar, ASSUMED); sets the reservoir volume.")
    temperature_k: float | None = Field(None, gt=200, lt=400, description="Reservoir temperature (isothermal blow-down) [K]; default the water temperature.")
    injector_diameter_m: float | None = Field(None, gt=0, le=0.5, description="Injector bore A_in,max [m]; omitted: passes max_inflow_kg_s at half the reservoir pressure (D14).")
    injector_discharge_coefficient: float = Field(0.65, gt=0, le=1)
    max_inflow_kg_s: float | None = Field(None, gt=0, description="Aggregate inflow limit mdot_in,max [kg/s] (A4); omitted: the breakout gas within the breakout time (D2).")
    charges: list[GeneratorCharge] = Field(default_factory=list, description="Gas-generator charges feeding the plenum (A3).")
    distribution: Literal["capacity", "equal"] = Field("capacity", description="Split of the inflow over the bags: in proportion to remaining capacity, or equally.")


class PhysicalSeabed(_Section):
    """Breakout progress and contact (S1-S6); k_p and the soil come from ``[seabed]``."""

    breakout_exponent: float = Field(1.0, gt=0, le=30, description="n of S2: 1 Darcy-type, ~14 Liu-type [-].")
    progress_threshold_fraction: float = Field(0.0, ge=0, lt=1, description="S0 as a fraction of S_ref = k_p G [-] (0 in the paper calibration).")
    reference_time_s: float | None = Field(None, gt=0, description="t_ref of S2 [s]; default seabed.breakout_time_s (100 s).")
    immediate_factor: float = Field(2.0, gt=1, description="S_imm / S_ref of S3 [-] (ASSUMED 2).")
    release_time_constant_s: float = Field(2.0, ge=0, le=60, description="tau_s of the residual-suction decay S4 [s] (ASSUMED; 0 = [V18] step).")
    contact_stiffness_n_m: float | None = Field(
        None, ge=0, description="Keel contact spring k (S6) per keel point [N/m]; default derived from the hull and the "
                                "time step (refloat.physics.seabed.keel_contact_parameters).")
    contact_damping_n_s_m: float | None = Field(
        None, ge=0, description="Keel contact damper c (S6) per keel point [N s/m]; default derived with the spring.")


class CurrentSettings(_Section):
    """Horizontal current: constant plus first-order Gauss-Markov speed and direction (E1)."""

    speed_m_s: float = Field(0.0, ge=0, le=5, description="Mean current speed [m/s].")
    direction_deg: float = Field(0.0, description="Direction the current flows towards, from the vessel's x_n axis [deg].")
    speed_sigma_m_s: float = Field(0.0, ge=0, le=2, description="Stationary std of the speed [m/s].")
    direction_sigma_deg: float = Field(0.0, ge=0, le=180, description="Stationary std of the direction [deg].")
    mu_1_s: float = Field(0.01, ge=0, le=10, description="Inverse correlation time of the Gauss-Markov process [1/s].")
    update_interval_s: float = Field(1.0, gt=0, le=60, description="Interval of the current update (exact GM step) [s].")

    @model_validator(mode="after")
    def _along_hull_only(self):
        # The hull moves in its vertical plane only (heave, pitch, optional surge): no sway, roll
        # or yaw, and the bags hang in that plane. A current across the hull would load degrees
        # of freedom the model does not have; keeping only its along-hull component would drop
        # the larger part of an oblique current's load without a word. So it is refused.
        off_axis = abs(math.sin(math.radians(self.direction_deg))) > 1e-9
        if self.speed_m_s > 0.0 and off_axis:
            along = self.speed_m_s * math.cos(math.radians(self.direction_deg))
            raise ValueError(
                f"physical.current.direction_deg: {self.direction_deg:g} deg is across the hull, which the model "
                "cannot represent (it moves only in the hull's vertical plane: heave, pitch, surge); set "
                f"direction_deg = 0 or 180 and speed_m_s = {abs(along):.3g} for the along-hull component")
        if self.direction_sigma_deg > 0.0:
            raise ValueError(
                "physical.current.direction_sigma_deg: a wandering direction makes the current oblique, which the "
                "model cannot represent (no sway, roll or yaw); set it to 0 and vary speed_sigma_m_s instead")
        return self


class SensorSettings(_Section):
    """Pressure-derived depth and differenced ascent rate (E3, V8)."""

    pressure_noise_pa: float = Field(50.0, ge=0, description="Pressure noise sigma_p [Pa] (5 mm of water, ASSUMED).")
    pressure_resolution_pa: float = Field(10.0, ge=0, description="Transducer resolution [Pa] (ASSUMED).")
    sample_time_s: float = Field(0.1, gt=0, le=10, description="Pressure sample interval [s]; a multiple of controller.sample_time_s.")
    rate_filter_s: float = Field(0.5, ge=0, le=60, description="Low-pass time constant of the differenced ascent rate [s] (ASSUMED).")


class GasSettings(_Section):
    """Bag gas thermodynamics (G2, G3, G6)."""

    polytropic_exponent: float = Field(1.0, ge=1.0, le=1.67, description="n of p V^n = const along the ascent (1 = isothermal default, 1.4 = adiabatic) [-].")
    compressibility: float = Field(1.0, gt=0.5, lt=1.5, description="Compressibility factor Z [-] (1 = ideal gas, ASSUMED).")


class BagSpec(_Section):
    """One bag of an explicit ``[[physical.bags]]`` list."""

    x_m: float = Field(description="Attachment point forward of the origin [m].")
    z_m: float = Field(-0.75, description="Attachment point below the origin (negative = above) [m].")
    diameter_m: float = Field(1.129, gt=0, le=20)
    length_m: float = Field(1.8, gt=0, le=50, description="Height (vertical cylinder, parachute) or length (horizontal cylinder) [m].")
    kind: Literal["open", "closed"] = "open"
    shape: Literal[tuple(SHAPES)] | None = Field(None, description="Bag shape (G4); default [bags].shape.")
    sling_m: float = Field(0.0, ge=0, le=100, description="Sling length between attachment and bag mouth [m].")

    @model_validator(mode="after")
    def _check_shape(self):
        problem = shape_problem(self.shape, self.kind, self.diameter_m, self.length_m, "physical.bags.shape")
        if problem:
            raise ValueError(problem)
        return self


class SurfaceSettings(_Section):
    """The surface phase (W2): when an open bag capsizes at the surface and how fast it vents."""

    capsize_speed_m_s: float = Field(0.5, gt=0, le=20, description="An open bag whose top reaches the surface rising faster than this capsizes [m/s] (W2, ASSUMED).")
    capsize_tilt_deg: float = Field(30.0, gt=0, le=90, description="An open bag at the surface tilted (hull pitch) beyond this capsizes [deg] (W2, ASSUMED).")
    vent_time_constant_s: float = Field(5.0, gt=0, le=3600, description="A capsized bag releases its gas as m / tau_vent [s] (W2, ASSUMED).")


class PhysicalControllerOverrides(_Section):
    """Physical-mode overrides of the ``[controller]`` settings (merged before the controller is built)."""

    pid_kp_1_m3: float | None = Field(None, ge=0)
    pid_ki_1_m3_s: float | None = Field(None, ge=0)
    smc_eta_m_s: float | None = Field(None, gt=0)
    smc_boundary_layer_m: float | None = Field(None, gt=0)
    smc_heave_pole: float | None = Field(None, lt=0)
    supervisor_depth_error_scale_m: float | None = Field(None, gt=0)
    supervisor_rate_scale_m_s: float | None = Field(None, gt=0)
    design_model: Literal["paper", "plant"] | None = Field(None, description="Linear model the SMC is designed on: 'paper' ([V18]'s derivatives) or 'plant' (added mass, drag secant and bag layout of the physical plant, the default; docs/design.md D10).")


class PhysicalSettings(_Section):
    """Everything the physical mode adds to a scenario (docs/PHYSICS.md sections 2-10)."""

    hull: HullSettings = Field(default_factory=HullSettings)
    valves: ValveSettings = Field(default_factory=ValveSettings)
    supply: SupplySettings = Field(default_factory=SupplySettings)
    seabed: PhysicalSeabed = Field(default_factory=PhysicalSeabed)
    current: CurrentSettings = Field(default_factory=CurrentSettings)
    sensors: SensorSettings = Field(default_factory=SensorSettings)
    gas: GasSettings = Field(default_factory=GasSettings)
    surface: SurfaceSettings = Field(default_factory=SurfaceSettings)
    bags: list[BagSpec] | None = Field(None, description="Explicit bags; default: [bags].count equal bags packed around the lift point (refloat.models.layout.bag_layout).")
    bag_centre_x_m: float | None = Field(None, description="Mean x of the default bag layout [m]; default the lift point x_L (refloat.models.layout.lift_point).")
    controller: PhysicalControllerOverrides = Field(default_factory=PhysicalControllerOverrides)
    time_step_s: float | None = Field(None, gt=0, le=0.5, description="Physical-mode RK4 step [s]; default simulation.time_step_s. Keep tau_v >= 0.4 dt.")

    @model_validator(mode="after")
    def _check(self):
        dt = self.time_step_s
        if dt is not None and self.valves.time_constant_s < 0.4 * dt:
            raise ValueError(
                f"physical.valves.time_constant_s: {self.valves.time_constant_s:g} s is below 0.4 x the step "
                f"({dt:g} s) and RK4 would be unstable; raise it or lower physical.time_step_s"
            )
        return self
