"""A wreck nobody has weighed: each lift designed on its plan holds its target when the plant's mass is
off by -10 ... +10 % (the buoyancy-error observer and the stepped breakout, docs/design.md D17, D18).

One ``run_batch`` per lift, mode and controller, with every mass as a plant. Each run must reach the
target band and stay in it to the end (``time_to_target_s`` is the time after which the depth stays
in the band), with the peak ascent under ``simulation.ascent_rate_limit_m_s``, the pitch under
``simulation.pitch_limit_deg``, no broach and no resettle. The cases that do not yet hold are listed
in :data:`KNOWN` with the reason measured (docs/design.md, "Unweighed wrecks"); every other case must
pass, and so must a listed case that comes to hold (the table is then out of date).
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from refloat.scenario import load_scenario
from refloat.simulation import run_batch

pytestmark = pytest.mark.slow  # two compiled loops (about a minute each from a cold cache), then seconds a batch

ROOT = Path(__file__).resolve().parents[2]
LIFTS = ["velayudhan2018-250m"] + sorted(str(p.relative_to(ROOT)) for p in (ROOT / "examples" / "lifts").glob("*.toml"))
MASS_ERRORS = (-10.0, -5.0, -2.0, -0.5, 0.5, 2.0, 5.0, 10.0)
#: Both are opt-in (docs/design.md D17: not yet the default), and the packaged pontoon pins them off.
ON = {"controller": {"estimator": "observer", "breakout": "stepped"}}

#: (lift, mode) -> {mass error [%]: what fails}: measured, not yet held (docs/design.md "Unweighed wrecks").
KNOWN: dict = {
    ("examples/lifts/box-2t5-40m-sand.toml", "paper"): {
        -0.5: "sinks about 1 m out of the band 500 s after reaching it and climbs back by the end (the supervisor's "
              "fill authority near zero error is small)"},
}


def _failures(summary, scenario):
    sim = scenario.simulation
    out = []
    if summary["termination_reason"] != "end_time":
        out.append(f"ended {summary['termination_reason']}")
    ttt = summary.get("time_to_target_s")
    if ttt is None or (isinstance(ttt, float) and math.isnan(ttt)):
        out.append(f"not held in the band (final depth {summary['final_depth_m']:.2f} m)")
    if summary["max_ascent_rate_m_s"] >= sim.ascent_rate_limit_m_s:
        out.append(f"peak ascent {summary['max_ascent_rate_m_s']:.2f} m/s")
    if summary["max_abs_pitch_deg"] >= sim.pitch_limit_deg:
        out.append(f"pitch {summary['max_abs_pitch_deg']:.1f} deg")
    if summary.get("broached"):
        out.append("broached")
    return out


def _compare(case, keys, summaries, design, known):
    """Every run holds but those ``known`` lists, and each of those still fails (else the table is stale)."""
    unexpected, stale = {}, []
    for key, summary in zip(keys, summaries):
        failures = _failures(summary, design)
        if failures and key not in known:
            unexpected[key] = failures
        elif not failures and key in known:
            stale.append(key)
    assert not unexpected, f"{case}: {unexpected}"
    assert not stale, f"{case}: listed as not yet held but now holds at {stale} %: update the table"


@pytest.mark.parametrize("mode", ["paper", "physical"])
@pytest.mark.parametrize("lift", LIFTS)
def test_the_lift_holds_its_target_whatever_the_wreck_weighs(lift, mode):
    source = lift if lift.startswith("velayudhan") else str(ROOT / lift)
    overrides = {"mode": mode, **ON}
    design = load_scenario(source, overrides)
    mass = design.vessel.mass_kg
    plants = [design.with_values({"vessel.mass_kg": mass * (1.0 + x / 100.0)}) for x in MASS_ERRORS]
    result = run_batch(design, plants, force=True)
    _compare(f"{lift} {mode}", MASS_ERRORS, result.summaries, design, KNOWN.get((lift, mode), {}))


@pytest.mark.parametrize("mode", ["paper", "physical"])
def test_fault_aware_vents_a_light_hull_to_its_estimated_demand(mode):
    """Fault-aware's runaway and dropout responses vent to the demand of the estimated weight, not the
    plan's: a hull lighter than planned is not vented down onto the seabed."""
    design = load_scenario("velayudhan2018-250m", {"mode": mode, **ON})
    mass = design.vessel.mass_kg
    errors = (-10.0, -5.0, -2.0)
    plants = [design.with_values({"vessel.mass_kg": mass * (1.0 + x / 100.0)}) for x in errors]
    result = run_batch(design, plants, "fault_aware", force=True)
    for x, summary in zip(errors, result.summaries):
        assert summary["termination_reason"] == "end_time", (x, summary["termination_reason"])
        assert summary["time_to_target_s"] is not None, (x, summary["final_depth_m"])


#: Pockets of trapped air, % of the hull's displacement at the seabed (physical mode, B4).
AIR_FRACTIONS = (0.5, 1.0, 2.0)
#: (lift) -> {pocket [%]: what fails}: measured, not yet held (none: with the Boyle split of D17 every pocket here holds).
KNOWN_AIR: dict = {}


@pytest.mark.parametrize("lift", LIFTS)
def test_the_lift_holds_its_target_with_air_trapped_in_the_hull(lift):
    """The plan knows of no trapped air; the plant has a pocket of 0.5, 1 and 2 % of the displacement."""
    source = lift if lift.startswith("velayudhan") else str(ROOT / lift)
    design = load_scenario(source, {"mode": "physical", **ON})
    volume = design.vessel.displacement_m3
    plants = [design.with_values({"vessel.trapped_air_m3": f / 100.0 * volume}) for f in AIR_FRACTIONS]
    result = run_batch(design, plants, force=True)
    _compare(lift, AIR_FRACTIONS, result.summaries, design, KNOWN_AIR.get(lift, {}))
