"""Scenario validation: unknown keys, bounds, cross-field rules, packaged library."""

import tomllib

import pytest

from refloat.errors import ScenarioError
from refloat.scenario.schema import SOIL_BREAKOUT_FACTORS, list_packaged, load_scenario, packaged_text, scenario_hash, validate_file


def test_packaged_library_names():
    assert list_packaged() == ["velayudhan2018-250m", "velayudhan2018-300m", "velayudhan2018-350m"]


@pytest.mark.parametrize("depth", [250, 300, 350])
def test_required_lift_force_matches_paper(depth):
    sc = load_scenario(f"velayudhan2018-{depth}m")
    # PHYSICS.md section 13: 103 341.68 N comes from intermediate roundings; the
    # acceptance tolerance is 0.01 %.
    assert sc.required_lift_force_n == pytest.approx(103_341.68, rel=1e-4)
    assert sc.site.water_depth_m == depth


def test_show_text_round_trips(tmp_path):
    text = packaged_text("velayudhan2018-300m")
    path = tmp_path / "mine.toml"
    path.write_text(text)
    assert load_scenario(path) == load_scenario("velayudhan2018-300m")


def _write(tmp_path, text):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


def _mutated(tmp_path, old, new):
    text = packaged_text("velayudhan2018-250m")
    assert old in text
    return _write(tmp_path, text.replace(old, new, 1))


def test_typo_key_names_the_field_and_suggests(tmp_path):
    path = _mutated(tmp_path, "mass_kg = 9320.0", "mas_kg = 9320.0")
    problems = validate_file(path)
    assert any("vessel.mas_kg: unknown key; did you mean 'mass_kg'?" in p for p in problems)
    # the real key is then missing too: both are reported at once
    assert any("vessel.mass_kg: required field is missing" in p for p in problems)


def test_negative_mass(tmp_path):
    path = _mutated(tmp_path, "mass_kg = 9320.0", "mass_kg = -5.0")
    with pytest.raises(ScenarioError, match=r"vessel\.mass_kg: input should be greater than 0 \(got -5\.0\)"):
        load_scenario(path)


def test_target_below_seabed(tmp_path):
    path = _mutated(tmp_path, "target_depth_m = 10.0", "target_depth_m = 300.0")
    with pytest.raises(ScenarioError, match=r"site\.target_depth_m: the target \(300 m\) must be shallower"):
        load_scenario(path)


def test_malformed_toml(tmp_path):
    path = _write(tmp_path, "[site\nwater_depth_m = 250")
    with pytest.raises(ScenarioError, match="malformed TOML"):
        load_scenario(path)


def test_unknown_packaged_name_suggests():
    with pytest.raises(ScenarioError, match="did you mean 'velayudhan2018-250m'"):
        load_scenario("velayudhan2018-250")


def test_soil_preset_fills_breakout_factor(tmp_path):
    path = _mutated(tmp_path, 'soil = "custom"\nbreakout_factor = 0.3', 'soil = "clay"')
    sc = load_scenario(path)
    assert sc.seabed.breakout_factor == pytest.approx(sum(SOIL_BREAKOUT_FACTORS["clay"]) / 2)


def test_unknown_soil_is_rejected(tmp_path):
    path = _mutated(tmp_path, 'soil = "custom"', 'soil = "gravel"')
    problems = validate_file(path)
    assert len(problems) == 1 and problems[0].startswith("seabed.soil:")
    assert "coarse_sand" in problems[0]


def test_time_step_must_divide_sample_time(tmp_path):
    path = _mutated(tmp_path, "time_step_s = 0.1", "time_step_s = 0.03")
    with pytest.raises(ScenarioError, match="simulation.time_step_s"):
        load_scenario(path)


def test_hash_changes_with_content():
    a = load_scenario("velayudhan2018-250m")
    b = load_scenario("velayudhan2018-250m", {"seabed": {"breakout_factor": 0.31}})
    assert scenario_hash(a) != scenario_hash(b)
    assert scenario_hash(a) == scenario_hash(load_scenario("velayudhan2018-250m"))


def test_every_packaged_file_is_valid_toml_with_units_in_keys():
    for name in list_packaged():
        data = tomllib.loads(packaged_text(name))
        for key in data["site"]:
            assert key.rsplit("_", 1)[-1] in {"m", "m3", "s2", "pa", "k"}, key
