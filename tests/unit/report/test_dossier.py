"""The dossier built from real result folders: its sections, tables, numbers and verdict."""

import json
import math
import shutil

import pytest

from refloat._io import atomic_write_text
from refloat.studies.compare import compare
from refloat.report.bundle import BUNDLE_KIND, load_bundle
from refloat.report.blocks import DOSSIER_FORMAT
from refloat.report import dossier
from refloat.report.dossier import SECTION_IDS, SECTION_TITLES, build_dossier
from refloat._io import manifest
from refloat.result import write_run
from refloat.scenario import load_scenario
from refloat.simulation import run_scenario
from refloat.studies.battery import battery_plan, run_battery
from refloat.studies.battery_report import write_battery
from refloat.studies.runner import run_study
from refloat.studies.weight import weight_sweep, write_weight

LIFT = "examples/lifts/box-2t5-40m-sand.toml"


def _bundle(root, scenario, parts, options=None):
    """A report bundle folder around result folders already written into ``root/<part>``."""
    import tomli_w

    atomic_write_text(root / "scenario.toml", tomli_w.dumps(scenario.to_toml_dict()))
    opts = {"runs": 4, "seed": 0, "skip": [], "force": False, "acceptable_risk": 0.05, **(options or {})}
    skipped = {name: f"skipped (--skip {name})" for name in opts["skip"]}
    data = manifest(scenario, [root / "scenario.toml"], root, BUNDLE_KIND, extra=
                    {"parts": list(parts), "options": opts, "command": "refloat report box.toml",
                     "not_computed": skipped})
    atomic_write_text(root / "manifest.json", json.dumps(data))
    return load_bundle(root)


#: The box's pitch damping +-2 %: a study that draws something (one with nothing uncertain is no evidence),
#: and something the four runs survive (its mass is another matter: +-1 kg already loses the target)
BOX_UNCERTAINTY = {"uncertainty": {"hydrodynamics.m_q": {"dist": "uniform", "low": -0.0115, "high": -0.0111}}}


@pytest.fixture(scope="module")
def box():
    return load_scenario(LIFT, BOX_UNCERTAINTY)


@pytest.fixture(scope="module")
def full(tmp_path_factory, box):
    """The box lift with all four parts, written by the writers of the single commands."""
    root = tmp_path_factory.mktemp("full")
    write_run(run_scenario(box), root / "lift", figures=False, command="refloat run box")
    compare(box, root / "compare", controllers=("uncontrolled", "supervisor"))
    plan = battery_plan(box, controllers=["supervisor"], kinds=["bag_leak", "valve_fail_closed"], moments=["breakout"])
    write_battery(run_battery(plan), root / "faults", figures=False)
    run_study(box, 4, out_dir=root / "montecarlo", figures=False)
    write_weight(weight_sweep(box, errors=(-0.05, 0.0, 0.05)), root / "weight")
    return root


def _walk_numbers(obj):
    if isinstance(obj, dict):
        for v in obj.values():
            yield from _walk_numbers(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _walk_numbers(v)
    elif isinstance(obj, float):
        yield obj


def _check_structure(d):
    assert d["format"] == DOSSIER_FORMAT
    assert [s["id"] for s in d["sections"]] == list(SECTION_IDS)
    json.dumps(d, allow_nan=False)  # JSON-able, no NaN anywhere
    assert all(math.isfinite(v) for v in _walk_numbers(d))
    for s in d["sections"]:
        assert s["computed"] is (s["missing"] is None)
        assert s["title"] == SECTION_TITLES[s["id"]] and s["intro"]
        if not s["computed"]:
            assert s["blocks"] == [] and "refloat report SCENARIO" in s["missing"]
        for b in s["blocks"]:
            if b["type"] == "table":
                keys = [c["key"] for c in b["columns"]]
                if b.get("status_column") and b["status_key"] not in keys:
                    keys.append(b["status_key"])  # the words that colour another column, not shown themselves
                assert b["rows"], b["id"]
                for row in b["rows"]:
                    assert list(row) == keys, b["id"]
                if b["status_key"]:
                    assert {r[b["status_key"]] for r in b["rows"]} <= {
                        "ok", "warning", "error", "note", "safe", "unsafe", None}
            elif b["type"] == "figure":
                assert b["kind"] in ("timeseries", "fan", "bars", "layout")
    for key, value in d["numbers"].items():
        assert isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value), key
    assert not any(k.endswith(("elapsed_s", "created_utc")) or "timing" in k for k in d["numbers"])


def _section(d, ident):
    return next(s for s in d["sections"] if s["id"] == ident)


def _block(section, ident):
    return next(b for b in section["blocks"] if b.get("id") == ident)


def test_a_full_bundle_gives_every_section_with_its_tables_and_numbers(full, box, tmp_path):
    for name in ("lift", "compare", "faults", "montecarlo", "weight"):
        shutil.copytree(full / name, tmp_path / name)
    bundle = _bundle(tmp_path, box, ["lift", "compare", "faults", "montecarlo", "weight"], {"acceptable_risk": 0.6})
    d = build_dossier(bundle)
    _check_structure(d)
    assert all(s["computed"] for s in d["sections"])
    summary = bundle.part("lift").data["summary"]
    assert d["numbers"]["lift.max_ascent_rate_m_s"] == summary["max_ascent_rate_m_s"]
    # four runs without a failure: the Wilson upper bound is 0.49, below the 0.6 asked for
    assert d["numbers"]["risk.any_failure.count"] == 0
    assert d["verdict"]["status"] == "safe", d["verdict"]
    assert d["verdict"]["sentence"].startswith("Safe:") and d["verdict"]["sentence"].count(". ") == 0
    # one bag row per bag of the layout, and the layout figure draws the same bags
    plan = _section(d, "plan")
    bags = _block(plan, "plan-bags")["rows"]
    assert len(bags) == box.bags.count == len(_block(plan, "plan-layout")["data"]["bags"])
    assert {r["kind"] for r in bags} == {box.bags.kind}
    # drawn by their height above the keel: bags on the deck stand the hull's height above it
    drawn = _block(plan, "plan-layout")["data"]
    assert [b["z_m"] for b in drawn["bags"]] == pytest.approx([box.vessel.height_m] * box.bags.count)
    assert drawn["hull"]["height_m"] == box.vessel.height_m
    # every designed value of a paper-mode plan, no physical-only ones
    design = _block(_section(d, "design"), "design-items")["rows"]
    assert design and not any(r["quantity"].startswith("physical.") for r in design)
    assert all(r["rule"] for r in design)
    # time series: four panels, decimated to at most 2000 points, the limit drawn
    fig = _block(_section(d, "lift"), "lift-timeseries")["data"]
    assert [p["label"] for p in fig["panels"]] == ["depth", "ascent rate", "pitch", "gas volume"]
    rate = fig["panels"][1]
    assert rate["limits"][0]["value"] == box.simulation.ascent_rate_limit_m_s
    assert 0 < len(rate["traces"][0]["x"]) <= 2000
    assert max(rate["traces"][0]["y"]) == pytest.approx(max(bundle.part("lift").data["series"]["ascent_rate_m_s"]))
    cmp = _block(_section(d, "compare"), "compare-table")["rows"]
    assert [r["controller"] for r in cmp] == ["uncontrolled", "supervisor"]
    assert len(_block(_section(d, "compare"), "compare-timeseries")["data"]["panels"][0]["traces"]) == 2
    faults = _section(d, "faults")
    assert "does not decide the verdict" in faults["intro"]
    overview = {r["class"]: r for r in _block(faults, "faults-overview")["rows"]}
    assert list(overview) == ["—", "F1", "F3"]
    battery = bundle.part("faults").data["battery"]["rows"]
    for cls, row in overview.items():
        runs = [r for r in battery if (r["fault_class"] == cls)]
        held = sum(r["outcome"] == "ok" for r in runs)
        assert row["supervisor"] == f"{held} / {len(runs)}"
    assert overview["F3"]["supervisor"] == "0 / 1"  # a purge failed closed at breakout breaks a limit
    assert "faults.valve_fail_closed@breakout.supervisor.max_ascent_rate_m_s" in d["numbers"]
    risk = _section(d, "risk")
    assert {b["id"] for b in risk["blocks"]} >= {"risk-table", "risk-bars", "risk-fan"}
    manifest_blocks = _section(d, "manifest")["blocks"]
    assert _block(_section(d, "manifest"), "scenario-toml")["text"] == bundle.scenario_toml
    assert any(r["value"] == "refloat report box.toml" for r in manifest_blocks[0]["rows"])
    assert d["meta"]["command"] == "refloat report box.toml" and d["meta"]["options"]["acceptable_risk"] == 0.6
    # the same bundle gives the same numbers (the rerun compares them)
    assert build_dossier(bundle)["numbers"] == d["numbers"]


def test_the_acceptable_risk_decides_on_the_wilson_upper_bound(full, box, tmp_path):
    for name in ("lift", "montecarlo"):
        shutil.copytree(full / name, tmp_path / name)
    bundle = _bundle(tmp_path, box, ["lift", "montecarlo"], {"skip": ["compare", "faults"]})
    d = build_dossier(bundle)  # the options' 0.05: four clean runs do not show it
    _check_structure(d)
    assert d["verdict"]["status"] == "unsafe"
    risk = next(r for r in d["verdict"]["reasons"] if r.startswith("P(failure)"))
    assert "upper bound is above the acceptable risk 5 %" in risk
    assert risk.endswith("with no failure, 73 runs would show it")  # z^2 (1 - a) / a
    assert "skipped (--skip compare)" in _section(d, "compare")["missing"]
    # a reason the bundle records is the one said
    bundle.manifest["not_computed"]["faults"] = "the battery needs a plan without [[faults]] of its own"
    assert "not computed: the battery needs a plan" in build_dossier(bundle)["sections"][5]["missing"]
    assert build_dossier(bundle, acceptable_risk=0.6)["verdict"]["status"] == "safe"
    with pytest.raises(ValueError, match="acceptable_risk"):
        build_dossier(bundle, acceptable_risk=1.5)


def test_a_single_result_folder_is_not_shown_safe(full):
    d = build_dossier(load_bundle(full / "lift"))
    _check_structure(d)
    assert [s["id"] for s in d["sections"] if s["computed"]] == ["plan", "design", "checks", "lift", "assumptions",
                                                                 "manifest"]
    assert d["verdict"]["status"] == "unsafe"
    assert "not shown safe: the Monte Carlo study was not computed" in d["verdict"]["reasons"]
    assert "`refloat montecarlo SCENARIO`" in _section(d, "risk")["missing"]


def test_a_study_with_nothing_uncertain_is_not_shown_safe(tmp_path):
    """The box as written has no [uncertainty] table: its study's runs are the nominal lift four times over,
    whose clean Wilson bound would otherwise pass a 60 % acceptable risk."""
    sc = load_scenario(LIFT)
    write_run(run_scenario(sc), tmp_path / "lift", figures=False)
    run_study(sc, 4, out_dir=tmp_path / "montecarlo", figures=False)
    d = build_dossier(_bundle(tmp_path, sc, ["lift", "montecarlo"]), acceptable_risk=0.6)
    _check_structure(d)
    assert d["verdict"]["status"] == "unsafe", d["verdict"]
    assert d["verdict"]["reasons"] == ["not shown safe: nothing in the plan is uncertain, so the Monte Carlo "
                                       "study's 4 runs repeat the nominal lift; give the plan an [uncertainty] table"]
    assert "P(failure)" not in d["verdict"]["sentence"]


def test_a_nominal_lift_that_breaks_a_limit_is_unsafe(tmp_path):
    # the box pitches 0.34 deg: a 0.2 deg limit is broken, and nothing in the plan check looks at it
    sc = load_scenario(LIFT, {"simulation": {"pitch_limit_deg": 0.2}})
    write_run(run_scenario(sc), tmp_path / "lift", figures=False)
    d = build_dossier(_bundle(tmp_path, sc, ["lift"]))
    _check_structure(d)
    assert d["verdict"]["status"] == "unsafe"
    assert any(r.startswith("the nominal lift is unsafe (pitch 0.3") for r in d["verdict"]["reasons"]), d["verdict"]
    row = next(r for r in _block(_section(d, "lift"), "lift-summary")["rows"] if r["key"] == "max_abs_pitch_deg")
    assert row["status"] == "error" and row["limit"] == 0.2


def test_a_plan_the_check_refuses_is_refused_and_a_forced_one_unsafe(tmp_path):
    sc = load_scenario(LIFT, {"bags": {"count": 1}})  # one bag cannot give the breakout lift
    (tmp_path / "refused").mkdir()
    d = build_dossier(_bundle(tmp_path / "refused", sc, []))
    _check_structure(d)
    assert d["verdict"]["status"] == "refused"
    assert d["verdict"]["sentence"].startswith("Refused by the plan check: bags.count:")
    assert [s["id"] for s in d["sections"] if not s["computed"]] == ["lift", "compare", "faults", "risk", "weight"]
    assert "the plan check refused the plan" in _section(d, "lift")["missing"]
    assert _section(d, "risk")["missing"].endswith("`refloat report SCENARIO --force`")
    checks = _block(_section(d, "checks"), "checks-summary")["rows"]
    lift = next(r for r in checks if r["check"] == "lift")
    assert lift["status"] == "error" and lift["margin"] < 0
    # the same plan run with --force: not refused, never safe
    forced = tmp_path / "forced"
    forced.mkdir()
    write_run(run_scenario(sc, force=True), forced / "lift", figures=False)
    d = build_dossier(_bundle(forced, sc, ["lift"], {"force": True}))
    assert d["verdict"]["status"] == "unsafe"
    assert d["verdict"]["reasons"][0].startswith("forced past the plan check")


def test_the_manifest_names_the_out_file_not_the_makers_folder(tmp_path):
    import dataclasses

    from refloat.report.blocks import shown_command

    sc = load_scenario(LIFT)
    bundle = _bundle(tmp_path, sc, [])
    made = "refloat report box.toml --runs 4 --out '/home/maker/plans/my lift.html' --overwrite"
    bundle = dataclasses.replace(bundle, command=made, manifest={**bundle.manifest, "command": made})
    d = build_dossier(bundle)
    manifest_rows = _block(_section(d, "manifest"), "manifest-table")["rows"]
    shown = next(r["value"] for r in manifest_rows if r["key"] == "command")
    assert shown == "refloat report box.toml --runs 4 --out 'my lift.html' --overwrite"
    assert d["meta"]["command"] == shown and d["meta"]["bundle_manifest"]["command"] == shown
    assert "/home/maker" not in json.dumps(d)
    assert shown_command("refloat report x.toml --out=/tmp/a/b.html") == "refloat report x.toml --out=b.html"
    assert shown_command(None) is None and shown_command("refloat report x.toml") == "refloat report x.toml"


def test_a_new_section_is_one_entry_of_the_table(tmp_path, monkeypatch):
    from refloat.report.blocks import section

    extra = dossier.Section("extra", "The extra", lambda c: (section("extra", "The extra", "Made from the plan.",
                                                                     []), {"extra.n": 1.0}))
    monkeypatch.setattr(dossier, "SECTIONS", dossier.SECTIONS + (extra,))
    sc = load_scenario(LIFT, {"bags": {"count": 1}})  # refused: nothing to simulate
    d = build_dossier(_bundle(tmp_path, sc, []))
    assert [s["id"] for s in d["sections"]] == [*SECTION_IDS, "extra"]
    assert d["numbers"]["extra.n"] == 1.0


def test_the_250m_pontoon_is_unsafe_by_its_monte_carlo_risk(tmp_path):
    sc = load_scenario("velayudhan2018-250m")
    write_run(run_scenario(sc), tmp_path / "lift", figures=False)
    run_study(sc, 40, out_dir=tmp_path / "montecarlo", figures=False)
    d = build_dossier(_bundle(tmp_path, sc, ["lift", "montecarlo"]))
    _check_structure(d)
    assert d["verdict"]["status"] == "unsafe"
    reasons = d["verdict"]["reasons"]
    assert not any("nominal lift" in r for r in reasons), reasons  # the nominal lift holds the limits
    risk = next(r for r in reasons if r.startswith("P(failure)"))
    assert "mostly pitch above limit" in risk and "most sensitive to" in risk
    assert d["numbers"]["risk.any_failure.probability"] > 0.1


def test_the_weight_error_section_tabulates_the_sweep(full, box, tmp_path):
    """The box's controller on a wreck 5 % lighter and 5 % heavier: one row per mass with its time to
    target, peak ascent and final depth, the band in the text and the numbers."""
    for name in ("lift", "weight"):
        shutil.copytree(full / name, tmp_path / name)
    d = build_dossier(_bundle(tmp_path, box, ["lift", "weight"], {"skip": ["compare", "faults", "montecarlo"]}))
    _check_structure(d)
    sec = _section(d, "weight")
    assert sec["computed"] and sec["title"] == "Outcome against weight error"
    rows = _block(sec, "weight-table")["rows"]
    sweep = json.loads((full / "weight" / "weight.json").read_text())
    assert [r["error"] for r in rows] == ["-5 %", "0 %", "+5 %"]
    for row, r in zip(rows, sweep["rows"]):
        assert row["time_to_target_s"] == r["time_to_target_s"] and row["final_depth_m"] == r["final_depth_m"]
        assert row["max_ascent_rate_m_s"] == r["max_ascent_rate_m_s"]
        assert row["status"] == ("ok" if r["held"] else "error")
    n = d["numbers"]
    assert n["weight.+5pct.mass_kg"] == pytest.approx(1.05 * box.vessel.mass_kg)
    assert n["weight.0pct.held"] == int(sweep["rows"][1]["held"])
    assert n["weight.-5pct.max_ascent_rate_m_s"] == sweep["rows"][0]["max_ascent_rate_m_s"]
    said = _block(sec, "weight-table")["caption"] + " ".join(b.get("text", "") for b in sec["blocks"])
    assert "Weight error band held:" in said
    if sweep["band"] is not None:
        assert (n["weight.band_low"], n["weight.band_high"]) == tuple(sweep["band"])


def test_target_not_held_makes_the_verdict_unsafe(tmp_path):
    """A Monte Carlo study in which no limit breaks but the hull hangs short of the target counts it:
    target_not_held is in the risk table and in the verdict's P(failure)."""
    from refloat.report.bundle import Bundle, Part
    from refloat.plan.build import build_plan
    from refloat.studies.risk import risk_block

    import numpy as np
    import pandas as pd

    sc = load_scenario(LIFT)
    frame = pd.DataFrame({"termination_reason": ["end_time"] * 20, "max_ascent_rate_m_s": [0.3] * 20,
                          "max_abs_pitch_deg": [1.0] * 20, "overshoot_m": [0.0] * 20, "breakout_time_s": [50.0] * 20,
                          "time_to_target_s": [400.0] * 18 + [np.nan] * 2})
    risk = {"n_runs": 20, "failures": risk_block(frame, sc), "sensitivity": {}}
    assert risk["failures"]["target_not_held"]["count"] == 2 and risk["failures"]["any_failure"]["count"] == 2
    lift = run_scenario(sc).summary
    parts = {"lift": Part("lift", tmp_path, {}, {"summary": lift}),
             "montecarlo": Part("montecarlo", tmp_path, {}, {"risk": risk})}
    bundle = Bundle(tmp_path, sc, "", {}, parts, None, {})
    verdict = dossier.dossier_verdict(bundle, build_plan(sc).report, 0.9)
    assert verdict["status"] == "safe", verdict  # 2 of 20 within a 90 % acceptable risk
    verdict = dossier.dossier_verdict(bundle, build_plan(sc).report, 0.05)
    assert verdict["status"] == "unsafe"
    assert "2 of the 20 simulated lifts failed" in verdict["sentence"]
    assert "mostly by not holding the target depth" in verdict["sentence"]
    assert any(r.startswith("P(failure) = 10.0 % (2 of 20 runs") and "mostly target not held" in r
               for r in verdict["reasons"]), verdict["reasons"]


def test_the_verdict_says_it_in_plain_words_first_and_the_statistics_after(tmp_path):
    """The sentence at the top names what fails and what decides it in words; P(failure), Wilson,
    Spearman rho and the margin's field name are in the reasons listed under it."""
    from refloat.report.bundle import Bundle, Part
    from refloat.plan.build import build_plan
    from refloat.studies.risk import risk_block

    import pandas as pd

    sc = load_scenario(LIFT)
    pitch = [1.0] * 14 + [30.0] * 6
    frame = pd.DataFrame({"termination_reason": ["end_time"] * 20, "max_ascent_rate_m_s": [0.3] * 20,
                          "max_abs_pitch_deg": pitch, "overshoot_m": [0.0] * 20, "breakout_time_s": [50.0] * 20,
                          "time_to_target_s": [400.0] * 20})
    risk = {"n_runs": 20, "failures": risk_block(frame, sc),
            "sensitivity": {"bags.lift_x_m": {"pitch_margin_deg": -0.93}, "vessel.mass_kg": {"pitch_margin_deg": 0.1},
                            "hydrodynamics.z_w": {"pitch_margin_deg": 0.2}}}
    parts = {"lift": Part("lift", tmp_path, {}, {"summary": run_scenario(sc).summary}),
             "montecarlo": Part("montecarlo", tmp_path, {}, {"risk": risk})}
    verdict = dossier.dossier_verdict(Bundle(tmp_path, sc, "", {}, parts, None, {}), build_plan(sc).report, 0.05)
    assert verdict["status"] == "unsafe"
    sentence = verdict["sentence"]
    for jargon in ("Spearman", "ρ", "P(failure)", "Wilson", "pitch_margin_deg", "pitch_above_limit"):
        assert jargon not in sentence, (jargon, sentence)
    assert sentence.startswith("Unsafe: 6 of the 20 simulated lifts failed")
    assert "mostly by pitching past the pitch limit" in sentence
    assert "where along the hull the bags lift (bags.lift_x_m) decides it most" in sentence
    (said,) = verdict["reasons"]
    assert said.startswith("P(failure) = 30.0 % (6 of 20 runs, Wilson 95 %")
    assert "Spearman ρ = -0.93 with pitch_margin_deg" in said
