"""refloat.plan.design: rules checked against independent values (docs/design.md D0-D15)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from refloat.apps.cli import main
from refloat.constants import GASES, R_UNIVERSAL
from refloat.plan.design import (
    DNV_PLATE_TABLE,
    breakout_gas,
    design_items,
    pi_gains_for_integrator,
    plate_added_mass_coefficient,
    resolve,
    resolve_plant,
)
from refloat.physics.valves import orifice_mass_flow
from refloat.scenario import load_scenario

BOX = Path(__file__).resolve().parents[3] / "examples" / "lifts" / "box-2t5-40m-sand.toml"


def test_plate_coefficient_is_the_dnv_table_and_symmetric():
    for ratio, ca in DNV_PLATE_TABLE:
        assert plate_added_mass_coefficient(ratio * 2.0, 2.0) == pytest.approx(ca, abs=1e-12)
    assert plate_added_mass_coefficient(3.0, 6.0) == pytest.approx(0.757)  # sides in either order
    assert plate_added_mass_coefficient(2.25, 1.0) == pytest.approx(0.5 * (0.757 + 0.801))
    assert 0.947 < plate_added_mass_coefficient(20.0, 1.0) < 1.0  # towards the strip limit


@pytest.mark.parametrize("q, wn, zeta", [(8.0, 2.0, 2.0), (0.4, 0.667, 1.0), (90.0, 1.0, 0.7)])
def test_pi_gains_place_the_integrator_loop(q, wn, zeta):
    kp, ki = pi_gains_for_integrator(q, wn, zeta)
    roots = np.roots([1.0, q * kp, q * ki])  # d(e)/dt = -Q (kp e + ki int e)
    assert np.sqrt(np.prod(roots)).real == pytest.approx(wn, rel=1e-9)
    assert (-np.sum(roots)).real / (2 * wn) == pytest.approx(zeta, rel=1e-9)


def test_pi_rule_gives_the_paper_gains_for_the_pontoon():
    """kp = 2 zeta w_n / Q, ki = w_n^2 / Q with Q = 8 m^3/s, w_n = 1/(5 T_s), zeta = 2: [V18]'s 1 and 0.5."""
    s = load_scenario("velayudhan2018-250m", {"controller": {"pid": {"kp_1_m3": None, "ki_1_m3_s": None}}})
    r = resolve(s)
    assert r.controller.pid.kp_1_m3 == pytest.approx(1.0)
    assert r.controller.pid.ki_1_m3_s == pytest.approx(0.5)


def test_fill_and_injector_rules_against_the_gas_law_and_the_orifice():
    s = load_scenario(BOX, {"mode": "physical"})
    r = resolve(s)
    rho, g = 1025.0, 9.81
    p = 101_325.0 + rho * g * 40.0
    rho_g = p * GASES["air"]["molar_mass"] / (R_UNIVERSAL * 283.0)
    v_break = 1.175 * (2500.0 * g - rho * g * 0.318) / ((rho - rho_g) * g)
    assert breakout_gas(s)[0] == pytest.approx(v_break, rel=1e-9)
    assert r.actuators.max_fill_rate_m3_s == pytest.approx(v_break / 100.0, rel=1e-9)
    assert r.physical.supply.max_inflow_kg_s == pytest.approx(rho_g * v_break / 100.0, rel=1e-9)
    usable = r.physical.supply.mass_kg * (1.0 - p / r.physical.supply.pressure_pa)
    assert usable == pytest.approx(2.0 * rho_g * v_break, rel=1e-9)
    area = math.pi / 4 * r.physical.supply.injector_diameter_m**2
    flow = orifice_mass_flow(1e7, p, area, 0.65, 283.0, GASES["air"]["molar_mass"], GASES["air"]["gamma"])
    assert float(flow) == pytest.approx(r.physical.supply.max_inflow_kg_s, rel=1e-6)
    assert r.physical.hull.pitch_inertia_kg_m2 == s.vessel.pitch_inertia_kg_m2


def test_supervisor_scales_follow_the_trip_and_the_limit():
    r = resolve(load_scenario(BOX))
    assert r.controller.supervisor.depth_error_scale_m == pytest.approx(2 * 30.0)
    assert r.controller.supervisor.rate_scale_m_s == pytest.approx(0.3)
    assert r.controller.smc.eta_m_s == pytest.approx(0.4)


def test_given_values_override_and_resolution_is_idempotent():
    s = load_scenario(BOX, {"controller": {"smc": {"eta_m_s": 0.25}}, "physical": {"valves": {"diameter_m": 0.1}}})
    r = resolve(s)
    assert r.controller.smc.eta_m_s == 0.25 and r.physical.valves.diameter_m == 0.1
    assert resolve(r) == r
    assert all(not i.derived for i in design_items(r) if not i.path.startswith("physical.controller"))


def test_packaged_pontoon_keeps_its_pinned_controller():
    for name in ("velayudhan2018-250m", "velayudhan2018-350m"):
        s = load_scenario(name)
        derived = [i.path for i in design_items(s) if i.derived and not i.path.startswith("physical.controller")]
        assert derived == [], derived
        r = resolve(load_scenario(name, {"mode": "physical"}))
        assert r.physical.controller.design_model == "paper"
        assert (r.physical.controller.smc_eta_m_s, r.physical.controller.pid_ki_1_m3_s) == (1.3, 0.0)


def test_monte_carlo_plants_keep_the_design_equipment():
    design = resolve(load_scenario(BOX))
    plant = load_scenario(BOX, {"seabed": {"breakout_factor": 0.4}})
    p = resolve_plant(plant, design)
    assert p.seabed.breakout_factor == 0.4
    assert p.physical.valves.diameter_m == design.physical.valves.diameter_m
    assert p.controller.pid.kp_1_m3 == design.controller.pid.kp_1_m3


def test_cli_design_prints_rules_and_writes_the_complete_scenario(tmp_path):
    out = tmp_path / "box.toml"
    res = CliRunner().invoke(main, ["design", str(BOX), "--mode", "physical", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "[derived] D7" in res.output and "bag layout: 2 bags" in res.output
    full = load_scenario(out)
    assert resolve(full) == full  # nothing left to derive
    assert full.controller.smc.eta_m_s == resolve(load_scenario(BOX, {"mode": "physical"})).controller.smc.eta_m_s
    bad = CliRunner().invoke(main, ["design", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "x.toml")])
    assert bad.exit_code == 2 and not (tmp_path / "x.toml").exists()


def test_underivable_defaults_are_named():
    from refloat.plan.design import underivable_defaults

    lines = underivable_defaults(load_scenario(BOX, {"mode": "physical", "site": {"water_depth_m": 1500.0}}))
    assert any(line.startswith("physical.supply.pressure_pa:") for line in lines)  # 200 bar < 2 x 152 bar
    # L/B 1.67 on the pontoon's derivatives: paper mode's plant, not physical mode's (its own added mass and drag) ...
    assert not any(line.startswith("hydrodynamics:") for line in lines)
    assert any(line.startswith("hydrodynamics:") for line in underivable_defaults(load_scenario(BOX, {"mode": "paper"})))
    # ... unless its SMC is designed on the paper model
    paper_design = load_scenario(BOX, {"mode": "physical", "physical.controller.design_model": "paper"})
    assert any("design_model = 'paper'" in line for line in underivable_defaults(paper_design))
    assert underivable_defaults(load_scenario("velayudhan2018-250m")) == []
    # the packaged pontoon's 20 cm valve is the one the default lag is documented for; 15 cm is another valve
    assert underivable_defaults(load_scenario("velayudhan2018-250m", {"mode": "physical"})) == []
    other = underivable_defaults(load_scenario("velayudhan2018-250m", {"mode": "physical",
                                                                       "physical.valves.diameter_m": 0.15}))
    assert [line.split(":")[0] for line in other] == ["physical.valves.time_constant_s"] and "15 cm" in other[0]
