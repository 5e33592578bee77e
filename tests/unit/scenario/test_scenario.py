"""Scenario validation: unknown keys, bounds, cross-field rules, packaged library, Scenario.with_values."""

import ast
import math
import tomllib
import typing
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from refloat.apps.cli import main
from refloat.errors import ScenarioError
from refloat.physics.seabed import SOILS, soil_kp
from refloat.scenario import list_packaged, load_scenario, packaged_text, scenario_hash, validate_file, with_mode
from refloat.scenario.schema import CUSTOM_BREAKOUT_FACTOR, Seabed

SCENARIO_PACKAGE = Path(__file__).resolve().parents[3] / "src" / "refloat" / "scenario"
#: A lift whose file names a soil and leaves breakout_factor out (fine sand: k_p 0.15-0.20).
SAND_LIFT = Path(__file__).resolve().parents[3] / "examples" / "lifts" / "closed-bags-10t-60m-sand.toml"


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
    # the midpoint of eq. (10)'s clay range 0.25-0.45
    assert sc.seabed.breakout_factor == pytest.approx(0.35, rel=1e-15) == soil_kp("clay")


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


# --- one soil table -------------------------------------------------------------------------------


def test_soil_names_are_the_keys_of_the_one_soil_table():
    assert typing.get_args(Seabed.model_fields["soil"].annotation) == (*SOILS, "custom")


def test_custom_soil_without_breakout_factor_is_the_papers(tmp_path):
    path = _mutated(tmp_path, "breakout_factor = 0.3", "")
    assert load_scenario(path).seabed.breakout_factor == CUSTOM_BREAKOUT_FACTOR == 0.3


def test_unknown_soil_is_one_line_listing_the_soils_exit_2():
    res = CliRunner().invoke(main, ["validate", "velayudhan2018-250m", "--set", "seabed.soil=gravel"])
    assert res.exit_code == 2
    assert res.stderr.strip().splitlines() == [
        "--set seabed.soil=gravel: input should be 'coarse_sand', 'fine_sand', 'clay', 'mud' or 'custom' (got 'gravel')"]


# --- Scenario.with_values: the one dotted-path setter ---------------------------------------------


@pytest.fixture(scope="module")
def base():
    return load_scenario("velayudhan2018-250m")


def test_with_values_sets_nested_paths_and_leaves_the_original(base):
    sc = base.with_values({"seabed.breakout_factor": 0.35, "physical.valves.discharge_coefficient": 0.6, "bags.count": 7})
    assert (sc.seabed.breakout_factor, sc.physical.valves.discharge_coefficient, sc.bags.count) == (0.35, 0.6, 7)
    assert base.seabed.breakout_factor == 0.3 and base.bags.count == 6
    # everything else as it was
    assert sc.with_values({"seabed.breakout_factor": 0.3, "physical.valves.discharge_coefficient": 0.65, "bags.count": 6}) == base


def test_with_values_validates_the_values_together(base):
    # a seabed of 20 m alone is above the 10 m target's... no: below it; a target of 25 m alone is fine,
    # but a target of 25 m needs the deeper seabed first: only the pair is valid in the other order
    sc = base.with_values({"site.target_depth_m": 300.0, "site.water_depth_m": 400.0})
    assert (sc.site.target_depth_m, sc.site.water_depth_m) == (300.0, 400.0)
    with pytest.raises(ScenarioError, match=r"site\.target_depth_m: the target \(300 m\) must be shallower"):
        base.with_values({"site.target_depth_m": 300.0})


@pytest.mark.parametrize(("path", "message"), [
    ("seabed.breakout_factr", "seabed.breakout_factr: unknown key; did you mean 'breakout_factor'?"),
    ("sebed.breakout_factor", "sebed: unknown key; did you mean 'seabed'?"),
    ("physical.valves.diameter", "physical.valves.diameter: unknown key; did you mean 'diameter_m'?"),
    ("vessel.mass_kg.x", "vessel.mass_kg.x: vessel.mass_kg holds a value, not a section; set vessel.mass_kg itself"),
    ("vessel..mass_kg", "vessel..mass_kg: empty or padded name in the dotted path"),
])
def test_with_values_bad_path_names_the_fix(base, path, message):
    with pytest.raises(ScenarioError) as err:
        base.with_values({path: 1.0})
    assert len(err.value.problems) == 1 and err.value.problems[0].startswith(message)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, np.float64("nan")])
def test_with_values_refuses_non_finite_numbers(base, value):
    with pytest.raises(ScenarioError) as err:
        base.with_values({"vessel.mass_kg": value})
    assert err.value.problems == [f"vessel.mass_kg: must be a finite number (got {float(value)!r})"]


@pytest.mark.parametrize(("value", "message"), [
    (-5.0, "vessel.mass_kg: input should be greater than 0 (got -5.0)"),
    ("abc", "vessel.mass_kg: input should be a valid number"),
])
def test_with_values_refuses_bad_values_naming_the_field(base, value, message):
    with pytest.raises(ScenarioError) as err:
        base.with_values({"vessel.mass_kg": value})
    assert len(err.value.problems) == 1 and err.value.problems[0].startswith(message)


def test_with_values_takes_numpy_scalars_as_python_numbers(base):
    sc = base.with_values({"bags.count": np.float64(7.0), "vessel.mass_kg": np.float32(9400.0)})
    assert sc.bags.count == 7 and type(sc.bags.count) is int
    assert sc.vessel.mass_kg == 9400.0 and type(sc.vessel.mass_kg) is float


def test_with_values_merges_a_dict_into_a_section(base):
    sc = base.with_values({"physical": {"valves": {"diameter_m": 0.2}}, "simulation": {"duration_s": 300.0}})
    assert sc.physical.valves.diameter_m == 0.2 and sc.simulation.duration_s == 300.0
    # the other keys of those sections are kept
    assert sc.physical.valves.discharge_coefficient == base.physical.valves.discharge_coefficient
    assert sc.simulation.time_step_s == base.simulation.time_step_s


def test_with_values_indexes_a_list_of_bags(base):
    two = base.with_values({"physical.bags": [{"x_m": -1.0}, {"x_m": 1.0, "sling_m": 2.0}]})
    moved = two.with_values({"physical.bags.1.x_m": 1.5})
    assert [b.x_m for b in moved.physical.bags] == [-1.0, 1.5] and moved.physical.bags[1].sling_m == 2.0
    assert [b.x_m for b in two.physical.bags] == [-1.0, 1.0]
    for path, message in [("physical.bags.2.x_m", "physical.bags.2: the list has entries 0 to 1"),
                          ("physical.bags.first.x_m", "physical.bags.first: physical.bags is a list; name an entry by its index"),
                          ("physical.bags.0.sling", "physical.bags.0.sling: unknown key; did you mean 'sling_m'?")]:
        with pytest.raises(ScenarioError) as err:
            two.with_values({path: 0.0})
        assert err.value.problems[0].startswith(message), path
    with pytest.raises(ScenarioError, match=r"physical\.bags\.0: the list has no entries"):
        base.with_values({"physical.bags.0.x_m": 0.0})
    with pytest.raises(ScenarioError, match=r"physical\.bags\.1\.diameter_m: input should be greater than 0"):
        two.with_values({"physical.bags.1.diameter_m": -1.0})


def test_with_values_sets_an_uncertainty_entry_by_its_key(base):
    entry = {"dist": "uniform", "low": 9000.0, "high": 9600.0}
    sc = base.with_values({"uncertainty.vessel.mass_kg": entry})
    assert sc.uncertainty["vessel.mass_kg"].high == 9600.0
    assert set(sc.uncertainty) == set(base.uncertainty) | {"vessel.mass_kg"}
    # and it is checked as the file's table is
    with pytest.raises(ScenarioError, match="uncertainty.vessel.mass_kg: the field must be > 0"):
        base.with_values({"uncertainty.vessel.mass_kg": {"dist": "normal", "mean": 9000.0, "sd": 100.0}})


def test_with_values_can_empty_the_uncertainty_table(base):
    assert base.uncertainty
    plant = base.with_values({"seabed.breakout_factor": 0.4}, keep_uncertainty=False)
    assert plant.uncertainty == {} and plant.seabed.breakout_factor == 0.4
    assert base.with_values({}).uncertainty == base.uncertainty


def test_with_values_derives_an_omitted_breakout_factor_again_from_the_soil(base):
    sand = load_scenario(SAND_LIFT)
    assert sand.seabed.soil == "fine_sand" and sand.seabed.breakout_factor == pytest.approx(0.175, rel=1e-15)
    # the file left k_p out: a changed soil changes it, as a changed file would
    assert sand.with_values({"seabed.soil": "clay"}).seabed.breakout_factor == pytest.approx(0.35, rel=1e-15)
    assert sand.with_values({"seabed.soil": "clay"}) == load_scenario(SAND_LIFT, {"seabed": {"soil": "clay"}})
    # the packaged file gives k_p = 0.3: the soil no longer decides it
    assert base.with_values({"seabed.soil": "clay"}).seabed.breakout_factor == 0.3


def test_with_mode_names_the_mode_in_its_problems(base):
    physical = with_mode(base, "physical")
    assert physical.mode == "physical" and with_mode(base, None) is base
    coarse = base.with_values({"physical.time_step_s": 0.3})  # read in physical mode only
    with pytest.raises(ScenarioError, match=r"physical\.time_step_s: 0\.3 s must divide .* \(with --mode physical\)$"):
        with_mode(coarse, "physical")


def test_load_scenario_overrides_go_through_with_values(base):
    assert load_scenario("velayudhan2018-250m", {"seabed.breakout_factor": 0.35}) == base.with_values({"seabed.breakout_factor": 0.35})
    with pytest.raises(ScenarioError, match=r"^velayudhan2018-250m: seabed\.breakout_factr: unknown key"):
        load_scenario("velayudhan2018-250m", {"seabed.breakout_factr": 0.35})


# --- --set goes through with_values ----------------------------------------------------------------


@pytest.mark.parametrize(("sets", "code", "stderr"), [
    (["physical.valves.diameter_m=0.2"], 0, ""),  # a physical field, in paper mode: accepted
    (["--mode", "physical", "physical.valves.diameter_m=-0.2"], 2, "--set physical.valves.diameter_m=-0.2: input should be greater than 0"),
    # the last --set wins; a section replaces the --set of a field inside it
    (["vessel.mass_kg=-1", "vessel={mass_kg = 9400.0}"], 0, ""),
    (["vessel={mass_kg = 9400.0}", "vessel.mass_kg=-1"], 2, "--set vessel.mass_kg=-1: input should be greater than 0"),
    (["vessel.mass_kg=-1", "vessel.mass_kg=9400"], 0, ""),
    (["physical.bags.0.x_m=1"], 2, "--set physical.bags.0.x_m=1: physical.bags.0: the list has no entries"),
])
def test_set_option_goes_through_with_values(sets, code, stderr):
    args = ["validate", "velayudhan2018-250m"]
    for item in sets:
        args += [item] if item.startswith("--") or item == "physical" else ["--set", item]
    res = CliRunner().invoke(main, args)
    assert res.exit_code == code, res.output
    errors = [ln for ln in res.stderr.splitlines() if not ln.startswith("warning:")]
    assert (errors[0] if errors else "").startswith(stderr)
    assert len(errors) == (1 if code else 0)


# --- layering: the scenario package imports only what lies below it ------------------------------


def test_scenario_package_imports_only_lower_layers_at_module_level():
    # the controller registry is a leaf (it imports nothing of refloat when loaded: tests/test_registries.py),
    # so the schema can take controller.type's choice from it
    below = ("refloat.errors", "refloat.constants", "refloat.physics", "refloat.scenario", "refloat.control.kinds")
    for path in sorted(SCENARIO_PACKAGE.glob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        top = set(map(id, tree.body))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("refloat"):
                assert node.module.startswith(below), f"{path.name} imports {node.module}"
                assert id(node) in top, f"{path.name}:{node.lineno} imports {node.module} inside a function"
                assert not [a.name for a in node.names if a.name.startswith("_")], f"{path.name}:{node.lineno}"
            elif isinstance(node, ast.Import):
                assert not any(a.name.startswith("refloat") for a in node.names), f"{path.name}:{node.lineno}"
    # and the uncertainty schema, the path helpers and the physical sections stand below the schema
    for name in ("uncertainty.py", "paths.py", "physical.py"):
        tree = ast.parse((SCENARIO_PACKAGE / name).read_text(encoding="utf-8"))
        imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
        assert not imported & {"refloat.scenario", "refloat.scenario.schema", "refloat.scenario.io"}, name


def test_a_byte_order_mark_is_accepted_and_a_nul_byte_named(tmp_path):
    text = packaged_text("velayudhan2018-250m")
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbf" + text.encode())  # as Windows Notepad saves UTF-8
    assert load_scenario(bom).model_dump(exclude={"name"}) == load_scenario("velayudhan2018-250m").model_dump(exclude={"name"})
    nul = tmp_path / "nul.toml"
    nul.write_bytes(text.encode().replace(b"[vessel]", b"[ves\x00sel]", 1))
    line = text[:text.index("[vessel]")].count("\n") + 1
    with pytest.raises(ScenarioError, match=rf"nul.toml: contains a NUL byte at line {line}, column 5: not a text file"):
        load_scenario(nul)


# --- the bag size: given, rated, or the default with a warning ------------------------------------

BOX = Path(__file__).resolve().parents[3] / "examples" / "lifts" / "box-2t5-40m-sand.toml"


def _box_bags(tmp_path, bags_lines):
    """The box lift with its [bags] size lines replaced by ``bags_lines`` [path]."""
    text = BOX.read_text(encoding="utf-8")
    head, rest = text.split("diameter_m = 1.1 ", 1)
    tail = rest.split("length_m = 1.85\n", 1)[1]
    path = tmp_path / "bags.toml"
    path.write_text(head + bags_lines + tail, encoding="utf-8")
    return path


def test_a_rated_lift_sizes_the_bag_in_the_water_of_the_site(tmp_path):
    """'5 t bags': the full volume lifts 5 t of the site's water, the bag the default one scaled."""
    sc = load_scenario(_box_bags(tmp_path, "rated_lift_t = 5.0\n"))
    b = sc.bags
    assert math.pi / 4 * b.diameter_m**2 * b.length_m * sc.site.water_density_kg_m3 == pytest.approx(5000.0)
    assert b.length_m / b.diameter_m == pytest.approx(1.8 / 1.129)
    # written as given, read back the same, derived again from a changed rating or water
    assert "diameter_m" not in sc.to_toml_dict()["bags"] and sc.to_toml_dict()["bags"]["rated_lift_t"] == 5.0
    again = tmp_path / "again.toml"
    again.write_text(sc.to_toml(), encoding="utf-8")
    assert load_scenario(again).bags.diameter_m == b.diameter_m
    fresh = sc.with_values({"site.water_density_kg_m3": 1000.0}).bags
    assert math.pi / 4 * fresh.diameter_m**2 * fresh.length_m * 1000.0 == pytest.approx(5000.0)
    assert sc.with_values({"bags.rated_lift_t": 2.5}).bags.diameter_m == pytest.approx(b.diameter_m / 2 ** (1 / 3))
    para = sc.with_values({"bags.shape": "parachute"}).bags  # its own volume law, the same proportions
    from refloat.physics.shape_table import full_volume
    assert full_volume("parachute", para.diameter_m, para.length_m) * 1025.0 == pytest.approx(5000.0)


def test_a_rated_lift_and_a_size_are_refused_together(tmp_path):
    with pytest.raises(ScenarioError) as err:
        load_scenario(_box_bags(tmp_path, "rated_lift_t = 5.0\ndiameter_m = 1.1\n"))
    assert err.value.problems == ["bags.rated_lift_t: give a bag's rated lift or its size (bags.diameter_m), not "
                                  "both; remove one (the rated lift sizes the bag)"]
    res = CliRunner().invoke(main, ["validate", str(tmp_path / "bags.toml")])
    assert res.exit_code == 2 and res.output.count("\n") == 1 and "bags.rated_lift_t" in res.output


def test_a_missing_bag_size_is_the_pontoons_bag_with_a_warning(tmp_path, caplog):
    with caplog.at_level("WARNING", logger="refloat.scenario.io"):
        sc = load_scenario(_box_bags(tmp_path, ""))
    assert (sc.bags.diameter_m, sc.bags.length_m) == (1.129, 1.8)
    assert [r.getMessage() for r in caplog.records] == [
        f"{tmp_path / 'bags.toml'}: bags: no bag size given; taking the default 1.129 m x 1.8 m bag of the [V18] "
        "pontoon (1.8 m^3 each); give bags.rated_lift_t (the bags' rated lift in t), or bags.diameter_m and "
        "bags.length_m"]
    caplog.clear()
    with caplog.at_level("WARNING", logger="refloat.scenario.io"):
        load_scenario(_box_bags(tmp_path, "diameter_m = 1.1\n"))
    assert [r.getMessage() for r in caplog.records] == [
        f"{tmp_path / 'bags.toml'}: bags.length_m not given; taking the default 1.8 m of the [V18] pontoon's bag "
        "(1.71 m^3 each); give it, or bags.rated_lift_t instead of the size"]
    # the command line shows it on stderr
    res = CliRunner().invoke(main, ["validate", str(_box_bags(tmp_path, ""))])
    assert res.exit_code == 0 and "bags: no bag size given; taking the default 1.129 m x 1.8 m bag" in res.stderr


def test_every_shipped_scenario_gives_its_bag_size(caplog):
    """The packaged scenarios and the example lifts size their bags: none relies on the default."""
    root = Path(__file__).resolve().parents[3]
    files = [*list_packaged(), *sorted(str(p) for p in (root / "examples").rglob("*.toml"))]
    with caplog.at_level("WARNING", logger="refloat.scenario.io"):
        for f in files:
            load_scenario(f)
    assert not caplog.records, [r.getMessage() for r in caplog.records]
