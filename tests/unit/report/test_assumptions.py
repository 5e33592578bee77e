"""The ASSUMED statements of docs/PHYSICS.md as package data, and their values in a plan."""

import subprocess
import sys
from pathlib import Path

import pytest

from refloat.report.assumptions import (
    MODES,
    assumption_modes,
    assumption_rows,
    field_unit,
    load_assumptions,
    parse_assumptions,
)
from refloat.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[3]

DOC = """# title

**[src]** = cited, **ASSUMED** = a modelling choice (the legend, before section 0).

## 1. Gaps

| # | gap | decision |
|---|---|---|
| a2 | isothermal | (G3, ASSUMED) |

## 3. Hydrodynamics

**(H3) quadratic drag, physical mode** (crossflow strip):

  Z_d = -1/2 rho C_D B w|w|

ASSUMED: C_D,z = 1.2 (flat plate). Terminal speed 1.3 m/s.

**(H2) eq. (8) corrected** (U_ref = 1 m/s ASSUMED in paper mode):

## 5. Gas

**(G3) temperature:** T_j = T_w (isothermal, default, ASSUMED; T_w = 283 K).
**(V6) actuator:** A = a_p A_max; C_d ≈ 0.6–0.7 (ASSUMED).

## 10. Limits

| id | quantity | default limit | source |
|---|---|---|---|
| L7 | target depth | 10 m below surface (ASSUMED) | — |
| L1 | ascent rate | 0.6 m/s | [V18] |

## 12. Parameters

| parameter | value | status |
|---|---|---|
| purge valve | C_d = 0.65 | ASSUMED |
| height H_p | 1.5 m | ASSUMED (fits a bag) |

## 18. Surface

- (W2) an open bag capsizes (ASSUMED defaults 0.5 m/s; `[physical.surface]`); a closed bag floats.
"""


def test_each_assumed_statement_gets_the_id_it_belongs_to():
    found = parse_assumptions(DOC)
    assert [e["id"] for e in found] == ["H3", "H2", "G3", "V6", "L7", "§12 purge valve", "§12 height H_p", "W2"]
    by = {e["id"]: e for e in found}
    # the equation's id holds past the blank lines of its display, down to the ASSUMED sentence
    assert by["H3"]["text"] == "ASSUMED: C_D,z = 1.2 (flat plate)."
    assert by["H3"]["topic"] == "quadratic drag, physical mode" and by["H3"]["section"] == 3
    assert by["G3"]["text"] == "temperature: T_j = T_w (isothermal, default, ASSUMED; T_w = 283 K)."
    assert by["L7"]["text"] == "target depth: 10 m below surface (ASSUMED)"
    assert by["§12 height H_p"]["text"] == "height H_p: 1.5 m — ASSUMED (fits a bag)"
    assert "`" not in by["W2"]["text"] and by["W2"]["topic"] == "Surface"
    # the legend and the summary table of section 1 are not assumptions of their own
    assert not any(e["section"] in (None, 1) for e in found)


def test_the_modes_follow_the_stated_rule():
    by = {e["id"]: e for e in parse_assumptions(DOC)}
    assert assumption_modes(by["H3"], ["physical.hull.drag_heave"]) == ["physical"]  # names physical mode
    assert assumption_modes(by["H2"], ["hydrodynamics.reference_speed_m_s"]) == ["paper"]  # names paper mode
    assert assumption_modes(by["V6"], []) == ["physical"]  # the valve family
    assert assumption_modes(by["W2"], []) == ["physical"]  # the surface phase
    assert assumption_modes(by["G3"], ["site.water_temperature_k"]) == list(MODES)
    assert assumption_modes(by["§12 purge valve"], ["physical.valves.discharge_coefficient"]) == ["physical"]
    assert assumption_modes(by["§12 height H_p"], ["vessel.height_m"]) == list(MODES)


def test_the_packaged_data_is_what_physics_md_gives():
    # the json is package data (docs/ is not installed); the script keeps it in step with the doc
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "assumptions_data.py"), "--check"],
                         capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    data = load_assumptions()
    ids = [e["id"] for e in data["assumptions"]]
    assert {"G3", "H3", "S2", "L7", "W2"} <= set(ids)
    assert all(e["text"] and "ASSUMED" in e["text"] and e["modes"] for e in data["assumptions"])


def test_check_fails_when_the_json_is_out_of_date(tmp_path):
    import json

    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import assumptions_data
    finally:
        sys.path.pop(0)
    doc = (ROOT / "docs" / "PHYSICS.md").read_text(encoding="utf-8")
    built = assumptions_data.build(doc)
    assert built == load_assumptions()
    changed = doc.replace("(G3) temperature:** T_j = T_w (isothermal, default, ASSUMED;",
                          "(G3) temperature:** T_j = T_w (isothermal by default, ASSUMED;")
    assert assumptions_data.build(changed) != built
    with pytest.raises(SystemExit, match="Q9 marked ASSUMED"):
        assumptions_data.build(doc + "\n## 19. More\n\n**(Q9) new:** x = 1 (ASSUMED).\n")
    json.dumps(built, allow_nan=False)


def test_every_field_named_exists_in_the_scenario():
    s = load_scenario("velayudhan2018-250m", {"mode": "physical"})
    for entry in load_assumptions()["assumptions"]:
        for path in entry["fields"]:
            obj = s
            for key in path.split("."):
                assert key in type(obj).model_fields, f"{entry['id']}: {path}"
                obj = getattr(obj, key)


@pytest.mark.parametrize("mode", MODES)
def test_the_rows_of_a_plan_show_its_own_values(mode):
    sc = load_scenario("examples/lifts/box-2t5-40m-sand.toml", {"mode": mode})
    rows = assumption_rows(sc)
    ids = [r["id"] for r in rows]
    assert len(ids) == sum(mode in e["modes"] for e in load_assumptions()["assumptions"])
    assert ("H3" in ids) is (mode == "physical") and ("H2" in ids) is (mode == "paper")
    target = next(r for r in rows if r["id"] == "L7")
    assert target["value"] == f"site.target_depth_m = {sc.site.target_depth_m:g} m"
    temp = next(r for r in rows if r["id"] == "G3")
    assert temp["values"]["site.water_temperature_k"] == sc.site.water_temperature_k


def test_units_come_from_the_field_suffix():
    assert field_unit("site.water_depth_m") == "m"
    assert field_unit("controller.pid.ki_1_m3_s") == "1/(m³ s)"
    assert field_unit("controller.pid.kp_1_m3") == "1/m³"
    assert field_unit("physical.supply.max_inflow_kg_s") == "kg/s"
    assert field_unit("physical.seabed.contact_damping_n_s_m") == "N s/m"
    assert field_unit("site.water_temperature_k") == "K"
    assert field_unit("bags.count") == "" and field_unit("bags.gas") == ""
