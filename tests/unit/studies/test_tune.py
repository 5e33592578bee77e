"""refloat tune: tuning the controller under uncertainty (refloat.studies.tuning, refloat.apps.cli_tune).

The cases are the mistuned pontoon of examples/tune/mistuned.toml on a shorter trip (150 m
of water, 600 s) so that an evaluation of 16 runs costs about a second on the numba engine.
On 16 runs (seed 3) its controller climbs too fast in every run and broaches in most; the
packaged pontoon gains on the same plants fail in none.
"""

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

pd = pytest.importorskip("pandas")
pytest.importorskip("pyarrow")
pytest.importorskip("numba")

from click.testing import CliRunner  # noqa: E402

from refloat.apps.cli import main  # noqa: E402
from refloat.studies.plan import montecarlo_plan  # noqa: E402
from refloat.studies.risk import failure_flags  # noqa: E402
from refloat.studies.runner import run_study  # noqa: E402
from refloat.scenario import load_scenario  # noqa: E402
from refloat.studies.tuning import (  # noqa: E402
    CONSTRAINED,
    TUNABLE,
    _from_unit,
    _to_unit,
    allowed_failures,
    runs_needed,
    apply_gains,
    crn_sample,
    evaluate,
    knob_bounds,
    resolved_values,
    tune,
)
from refloat.studies.tuning_report import write_outputs  # noqa: E402

MISTUNED = Path(__file__).resolve().parents[3] / "examples" / "tune" / "mistuned.toml"
SHORT = {"site": {"water_depth_m": 150.0}, "simulation": {"duration_s": 600.0}}


def _short():
    return load_scenario(MISTUNED, SHORT)


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    """One small tuning of the short mistuned lift, and its output folder."""
    scen = _short()
    result = tune(scen, n_runs=16, budget_s=600.0, seed=3, validation_runs=16, max_evals=24)
    out = tmp_path_factory.mktemp("tune") / "out"
    files = write_outputs(result, out, command="test")
    return scen, result, out, files


def test_unit_cube_round_trip_and_bounds():
    scen = load_scenario(MISTUNED)
    bounds = knob_bounds(scen)
    values = resolved_values(scen)
    # the physical overrides are what is resolved (smc_eta_m_s = 3 in the file, 0.4 in [controller])
    assert values["controller.smc.eta_m_s"] == 3.0 and scen.controller.smc.eta_m_s == 0.4
    for path, knob in TUNABLE.items():
        a, b = bounds[path]
        assert a <= values[path] <= b
        ref = values[knob.relative_to or path]
        assert math.isclose(max(abs(a), abs(b)), max(abs(knob.low * ref), abs(knob.high * ref), abs(values[path])))
    u = _to_unit(values, bounds, TUNABLE)
    back = _from_unit(u, bounds, TUNABLE)
    for path in TUNABLE:
        assert back[path] == pytest.approx(values[path], rel=1e-12, abs=1e-15)
    corners = _from_unit(np.zeros(len(TUNABLE)), bounds, TUNABLE), _from_unit(np.ones(len(TUNABLE)), bounds, TUNABLE)
    for path in TUNABLE:
        assert sorted((corners[0][path], corners[1][path])) == pytest.approx(list(bounds[path]), rel=1e-12, abs=1e-15)


def test_apply_gains_goes_where_the_mode_reads_it():
    phys = load_scenario(MISTUNED)
    out = apply_gains(phys, {"controller.smc.eta_m_s": 0.9})
    assert out.physical.controller.smc_eta_m_s == 0.9 and resolved_values(out)["controller.smc.eta_m_s"] == 0.9
    paper = load_scenario(MISTUNED, {"mode": "paper"})
    out = apply_gains(paper, {"controller.pid.kp_1_m3": 2.5})
    assert out.controller.pid.kp_1_m3 == 2.5 and resolved_values(out)["controller.pid.kp_1_m3"] == 2.5


def test_constraint_is_the_count_rule(monkeypatch):
    """g <= 0 exactly when at most floor(target N) runs fail, for made-up run tables."""
    import refloat.studies.tuning as tm

    scen = _short()
    crn = crn_sample(scen, 7, 0)
    rng = np.random.default_rng(5)
    for trial in range(40):
        n_fail = trial % 4
        ascent = rng.uniform(0.1, 0.59, 7)
        ascent[rng.choice(7, n_fail, replace=False)] = rng.uniform(0.61, 2.0, n_fail)
        frame = pd.DataFrame({"termination_reason": ["end"] * 7, "max_ascent_rate_m_s": ascent,
                              "max_abs_pitch_deg": np.full(7, 3.0), "overshoot_m": np.zeros(7),
                              "breakout_time_s": np.full(7, 100.0), "time_to_target_s": np.full(7, 200.0)})

        class Fake:
            summaries = frame.to_dict("records")

        monkeypatch.setattr(tm, "run_batch", lambda *a, **k: Fake)
        for allowed in range(4):
            ev = tm.evaluate(scen, crn, None, allowed=allowed)
            assert ev["counts"]["ascent_above_limit"] == n_fail
            assert (ev["constraints"]["ascent_above_limit"] <= 0) == (n_fail <= allowed)
            assert ev["objective_s"] == 200.0


def test_allowed_failures_is_the_clopper_pearson_rule():
    from scipy.stats import binom

    # 0 failures in n: upper bound 1 - (1 - c)^(1/n) in closed form
    assert allowed_failures(200, 0.01, 0.8) == (0, True)
    assert 1 - 0.2 ** (1 / 200) <= 0.01 < 1 - 0.2 ** (1 / 160)
    assert allowed_failures(160, 0.01, 0.8) == (0, False) and runs_needed(0.01, 0.8) == 161
    assert allowed_failures(161, 0.01, 0.8) == (0, True)
    # in general: the bound is within the target exactly when P(X <= k | p = target) <= 1 - c
    for n, target, conf in ((1000, 0.01, 0.8), (500, 0.05, 0.9), (300, 0.02, 0.5), (50, 0.2, 0.95)):
        k, shown = allowed_failures(n, target, conf)
        assert shown and binom.cdf(k, n, target) <= 1 - conf + 1e-12 < binom.cdf(k + 1, n, target)


def test_crn_sample_is_the_montecarlo_sample():
    scen = _short()
    crn = crn_sample(scen, 5, 11)
    from refloat.studies.plan import run_seeds
    from refloat.studies.sampling import active_table, sample_values

    assert crn.seeds == run_seeds(11, 0, 5)
    expect = sample_values(active_table(scen.uncertainty, "physical")[0], crn.seeds)
    for path, vals in expect.items():
        assert [p for p in path.split(".")] and np.array_equal(crn.sampled[path], vals)
        node = crn.plants[3]
        for part in path.split("."):
            node = getattr(node, part)
        assert node == pytest.approx(vals[3])


@pytest.mark.slow  # the shared tuning takes ~20 s
def test_tuning_improves_the_mistuned_lift(tuned):
    scen, result, out, files = tuned
    first, best = result.history[0], result.search["best"]
    assert first["values"] == result.initial
    # the mistuned controller breaks the limits in most runs; the tuned one is feasible
    # on the search sample and faster than any infeasible candidate could be ranked
    assert not first["feasible"] and first["counts"]["ascent_above_limit"] >= 12
    assert best["feasible"], result.history[-1]
    assert all(best["counts"][n] <= math.floor(0.01 * 16) for n in CONSTRAINED)
    assert result.stop_reason == "max_evals" and len(result.history) == 24
    # best-so-far is monotone under the feasibility rules
    viol = [r["best_violation"] for r in result.history]
    assert all(b <= a for a, b in zip(viol, viol[1:]))
    # the recorded best reproduces on the same common random numbers
    again = evaluate(scen, crn_sample(scen, 16, 3), result.best)
    assert again["counts"] == best["counts"] and again["objective_s"] == best["objective_s"]


@pytest.mark.slow  # the shared tuning takes ~20 s
def test_outputs_written_valid_and_reproducible(tuned, tmp_path):
    scen, result, out, files = tuned
    names = {"tuned.toml", "risk.md", "risk.json", "convergence.png", "convergence.csv", "manifest.json"}
    assert {p.name for p in out.iterdir()} == names
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]  # no temporary folder left
    doc = tomllib.loads((out / "tuned.toml").read_text())
    # complete and explicit: every tuned field is written in [physical.controller]
    over = doc["physical"]["controller"]
    for path, key in (("controller.smc.eta_m_s", "smc_eta_m_s"), ("controller.pid.kp_1_m3", "pid_kp_1_m3"),
                      ("controller.supervisor.depth_error_scale_m", "supervisor_depth_error_scale_m")):
        assert over[key] == pytest.approx(result.best[path], rel=1e-12)
    tuned_scen = load_scenario(out / "tuned.toml")
    assert resolved_values(tuned_scen) == pytest.approx(result.best, rel=1e-12)
    assert tuned_scen.uncertainty.keys() == scen.uncertainty.keys()
    risk = json.loads((out / "risk.json").read_text())
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["search"]["evaluations"] == 24 and manifest["validation"]["seed"] == 4
    assert "COBYQA" in manifest["optimiser"]["method"] and manifest["search"]["method"] == "cobyqa"
    assert manifest["tuned_sha256"] != manifest["scenario_hash_sha256"]
    assert (out / "convergence.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    conv = pd.read_csv(out / "convergence.csv")
    assert len(conv) == 24 and conv["best_violation"].is_monotonic_decreasing
    v = risk["validation"]
    assert v["n_runs"] == 16 and v["seed"] == 4
    for name, f in v["after"]["failures"].items():
        lo, hi = f["wilson95"]
        assert lo <= f["probability"] <= hi
    md = (out / "risk.md").read_text()
    assert "| ascent_above_limit |" in md and "Wilson" in md
    # the tuned file reproduces the reported "after" risk as an ordinary Monte Carlo study
    plan = montecarlo_plan(tuned_scen, v["n_runs"], v["seed"])
    study = run_study(plan, out_dir=tmp_path / "mc", batch_size=7, figures=False)
    got = {n: f["count"] for n, f in study.risk["failures"].items()}
    assert got == {n: f["count"] for n, f in v["after"]["failures"].items()}
    # ... and the input file the "before" risk
    plan0 = montecarlo_plan(scen, v["n_runs"], v["seed"])
    study0 = run_study(plan0, out_dir=tmp_path / "mc0", figures=False)
    assert {n: f["count"] for n, f in study0.risk["failures"].items()} == {n: f["count"] for n, f in v["before"]["failures"].items()}


@pytest.mark.slow  # the shared tuning takes ~20 s
def test_validation_counts_are_failure_flags(tuned):
    scen, result, out, files = tuned
    vcrn = crn_sample(scen, 16, 4)
    ev = evaluate(scen, vcrn, result.best)
    flags = failure_flags(ev["frame"], scen)
    assert {n: int(f.sum()) for n, f in flags.items()} == {n: f["count"] for n, f in result.validation["after"]["failures"].items()}


def test_interrupt_keeps_the_best_so_far(monkeypatch):
    import refloat.studies.tuning as tm

    calls = {"n": 0}
    real = tm.evaluate

    def flaky(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(tm, "evaluate", flaky)
    result = tm.tune(_short(), n_runs=5, budget_s=600.0, seed=0, validation_runs=0, max_evals=50)
    assert result.stop_reason == "interrupted" and len(result.history) == 2
    assert result.best in (result.history[0]["values"], result.history[1]["values"])


def test_a_ctrl_c_inside_the_scenarios_serializer_keeps_the_best_so_far(monkeypatch):
    """pydantic-core reports a KeyboardInterrupt raised in a wrap serializer as its own error."""
    from pydantic_core import PydanticSerializationError

    import refloat.studies.tuning as tm

    calls = {"n": 0}
    real = tm.evaluate

    def interrupted_while_serializing(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise PydanticSerializationError("Error calling function `_uncertain_faults_out`: KeyboardInterrupt: ")
        return real(*args, **kwargs)

    monkeypatch.setattr(tm, "evaluate", interrupted_while_serializing)
    result = tm.tune(_short(), n_runs=5, budget_s=600.0, seed=0, validation_runs=0, max_evals=50)
    assert result.stop_reason == "interrupted" and len(result.history) == 2


def test_another_serialization_error_is_not_taken_for_a_ctrl_c():
    from pydantic_core import PydanticSerializationError

    import refloat.studies.tuning as tm

    assert not tm._interrupted(PydanticSerializationError("Unable to serialize unknown type"))
    assert not tm._interrupted(ValueError("KeyboardInterrupt"))


def _cli(args):
    return CliRunner().invoke(main, ["tune", *args])


def test_cli_end_to_end(tmp_path):
    short = tmp_path / "short.toml"
    text = MISTUNED.read_text().replace("water_depth_m = 250.0", "water_depth_m = 150.0").replace(
        "duration_s = 1200.0", "duration_s = 600.0")
    assert text.count("150.0") >= 1 and "duration_s = 600.0" in text
    short.write_text(text)
    out = tmp_path / "t"
    r = _cli([str(short), "--out", str(out), "--runs", "5", "--evaluations", "3", "--validation-runs", "5", "--seed", "2"])
    # 3 evaluations find nothing within 1 % on this lift: the command ran, and says it did not meet the targets
    assert r.exit_code == 1, r.output
    assert r.stdout.startswith("Validation on a fresh sample: 5 runs, seed 3")
    assert "| ascent_above_limit |" in r.stdout and "tune:" not in r.stdout
    assert "tune: eval 3," in r.stderr and "evaluations in" in r.stderr and "(max_evals)" in r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("error: tune: the targets were not met: the best of 3 evaluations fails ascent_above_limit"), last
    text = (out / "tuned.toml").read_text()
    assert text.startswith("# NOT SAFE: the targets were not met") and "controller tuned by refloat tune" not in text
    assert load_scenario(out / "tuned.toml").description.split(" -- ")[-1].startswith("NOT SAFE: ")
    search = json.loads((out / "risk.json").read_text())["search"]
    assert search["budget_s"] is None and search["max_evals"] == 3  # an evaluation budget: reproducible


def test_the_tuned_file_says_whether_the_targets_were_met(tuned):
    scen, result, out, files = tuned
    text = Path(files["scenario"]).read_text()
    assert result.meets_targets == (result.search["best"]["feasible"] and result.validation["meets_target"])
    if result.meets_targets:
        assert "controller tuned by refloat tune" in result.tuned.description and "NOT SAFE" not in text
        assert result.shortfall() == ""
    else:
        assert text.startswith("# NOT SAFE: ") and "controller tuned by refloat tune" not in text
        assert result.shortfall() in text


@pytest.mark.parametrize("extra, field", [
    (["--budget-s", "0"], "--budget-s"),
    (["--budget-s", "-5"], "--budget-s"),
    (["--runs", "0"], "--runs"),
    (["--target", "1.5"], "--target"),
])
def test_cli_bad_numbers(tmp_path, extra, field):
    out = tmp_path / "t"
    r = _cli([str(MISTUNED), "--out", str(out), *extra])
    assert r.exit_code == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {field}")
    assert not out.exists() and "Traceback" not in r.output


def test_cli_no_uncertainty_table(tmp_path):
    import tomli_w

    doc = tomllib.loads(MISTUNED.read_text())
    del doc["uncertainty"]
    plain = tmp_path / "plain.toml"
    plain.write_text(tomli_w.dumps(doc))
    assert not load_scenario(plain).uncertainty
    out = tmp_path / "t"
    r = _cli([str(plain), "--out", str(out)])
    assert r.exit_code == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "[uncertainty]" in lines[0] and not out.exists()


def test_cli_existing_out(tmp_path):
    out = tmp_path / "t"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    r = _cli([str(MISTUNED), "--out", str(out)])
    assert r.exit_code == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: --out {out}") and [p.name for p in out.iterdir()] == ["keep.txt"]


def test_budget_stops_the_search_and_de_runs():
    scen = _short()
    # the scenario's own controller is always evaluated; then the wall-time budget ends it
    result = tune(scen, n_runs=4, budget_s=1e-3, seed=0, validation_runs=0)
    assert result.stop_reason == "budget" and len(result.history) == 1 and result.best == result.initial
    # differential evolution: the scenario's values are the first candidate, the cap ends it
    result = tune(scen, n_runs=4, budget_s=600.0, seed=0, validation_runs=0, max_evals=10, method="de", popsize=8)
    assert result.stop_reason == "max_evals" and len(result.history) == 10
    assert result.history[0]["values"] == result.initial
    assert result.search["best"]["violation"] <= result.history[0]["violation"]


@pytest.mark.slow  # a real process and a real SIGINT: ~15 s
def test_ctrl_c_writes_the_best_so_far(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    short = tmp_path / "short.toml"
    short.write_text(MISTUNED.read_text().replace("water_depth_m = 250.0", "water_depth_m = 150.0").replace(
        "duration_s = 1200.0", "duration_s = 600.0"))
    out = tmp_path / "t"
    cmd = [sys.executable, "-c", "from refloat.apps.cli import main; main()", "tune", str(short), "--out", str(out),
           "--runs", "4", "--validation-runs", "4", "--budget-s", "600"]
    # a child of a backgrounded shell inherits SIGINT ignored; give it the default back
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    lines = []
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        lines.append(line)
        if line.startswith("tune: eval 3,"):
            break
    os.kill(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert "interrupted; writing the best found so far" in stderr
    manifest = json.loads((out / "manifest.json").read_text())
    # what was found so far is written; exit 1 (and NOT SAFE) unless it already meets the targets
    met = manifest["meets_targets"]
    assert proc.returncode == (0 if met else 1), "".join(lines) + stderr
    assert manifest["search"]["stop_reason"] == "interrupted" and manifest["search"]["evaluations"] >= 3
    assert stdout.startswith("Validation on a fresh sample: 4 runs")
    assert load_scenario(out / "tuned.toml").name.endswith("-tuned" if met else "-not-safe")
