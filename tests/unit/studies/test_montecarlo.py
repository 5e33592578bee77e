"""Monte Carlo studies: seeding, chunking, resuming, distributed execution, risk tables."""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import textwrap
import time
import tomllib

import numpy as np
import pytest

pd = pytest.importorskip("pandas")
pytest.importorskip("pyarrow")

from refloat.errors import RefloatError  # noqa: E402
from refloat.studies.plan import montecarlo_plan, parse_set, run_seeds, sweep_plan  # noqa: E402
from refloat.studies.risk import failure_flags, failure_margins, risk_block, wilson_interval  # noqa: E402
from refloat.studies.runner import run_study  # noqa: E402
from refloat.scenario import Scenario, packaged_text  # noqa: E402

SHORT = 150.0  # s: the hull breaks out at 100 s, so the runs differ in ascent and pitch
TABLE = {
    "seabed.breakout_factor": {"dist": "uniform", "low": 0.25, "high": 0.45},
    "bags.lift_x_m": {"dist": "normal", "mean": 0.10, "sd": 0.05},
    "hydrodynamics.z_w": {"dist": "truncnormal", "mean": -0.043938, "sd": 0.0066, "high": 0.0},
}


def _scenario(table=TABLE, duration=SHORT):
    data = tomllib.loads(packaged_text("velayudhan2018-250m"))
    data["simulation"]["duration_s"] = duration
    data["uncertainty"] = table
    return Scenario.from_dict(data, "velayudhan2018-250m")


def _toml(tmp_path, duration=SHORT):
    text = packaged_text("velayudhan2018-250m").replace("duration_s = 2000.0", f"duration_s = {duration}")
    path = tmp_path / "short.toml"
    path.write_text(text)
    return path


def _runs(out):
    return pd.read_parquet(out / "runs.parquet").sort_values("run").reset_index(drop=True)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """A 12-run study with the default batch size (one chunk), shared by the tests."""
    out = tmp_path_factory.mktemp("mc") / "ref"
    plan = montecarlo_plan(_scenario(), 12, 2024)
    result = run_study(plan, out_dir=out, figures=False)
    return plan, out, result


def test_run_seeds_are_the_spawned_children():
    children = np.random.SeedSequence(99).spawn(7)
    expected = [int(c.generate_state(1, np.uint64)[0] >> np.uint64(1)) for c in children]
    assert run_seeds(99, 0, 7) == expected
    assert run_seeds(99, 3, 5) == expected[3:5]
    assert all(0 <= s < 2**63 for s in expected)


def test_wilson_interval_against_hand_computed_values():
    # 3 failures in 20 runs, z = 1.96: centre (0.15 + 1.96^2/40)/(1 + 1.96^2/20) = 0.20639,
    # half width 1.96/(1.19207) sqrt(0.15*0.85/20 + 1.96^2/1600) = 0.15402
    lo, hi = wilson_interval(3, 20)
    assert lo == pytest.approx(0.05237, abs=1e-5)
    assert hi == pytest.approx(0.36042, abs=1e-5)
    # no failure in 40 runs: upper bound z^2/(n + z^2)
    assert wilson_interval(0, 40) == pytest.approx((0.0, 1.959964**2 / (40 + 1.959964**2)))
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_table_has_one_row_per_run_with_inputs_and_metrics(reference):
    plan, out, result = reference
    runs = _runs(out)
    assert list(runs["run"]) == list(range(12))
    assert list(runs["seed"]) == run_seeds(2024, 0, 12)
    for col in ("seabed.breakout_factor", "bags.lift_x_m", "hydrodynamics.z_w", "termination_reason",
                "max_ascent_rate_m_s", "max_abs_pitch_deg", "breakout_time_s", "overshoot_m"):
        assert col in runs.columns
    assert runs["bags.lift_x_m"].nunique() == 12
    assert runs["max_abs_pitch_deg"].nunique() > 1  # the sampled inputs act on the plant
    csv = pd.read_csv(out / "runs.csv")
    assert len(csv) == 12 and list(csv.columns) == list(runs.columns)
    risk = json.loads((out / "risk.json").read_text())
    assert risk["n_runs"] == 12
    pitch = risk["failures"]["pitch_above_limit"]
    k = int((runs["max_abs_pitch_deg"] > 15.0).sum())
    assert pitch["count"] == k and pitch["wilson95"] == pytest.approx(list(wilson_interval(k, 12)))
    assert set(risk["failures"]) >= {"ascent_above_limit", "pitch_above_limit", "overshoot_over_limit", "broached", "no_breakout",
                                     "re_landing", "supply_exhausted", "any_failure"}
    assert set(risk["sensitivity"]) == set(TABLE)
    assert "Wilson" in (out / "report.md").read_text()
    fan = pd.read_csv(out / "fan.csv")
    assert (fan["depth_p05_m"] <= fan["depth_median_m"] + 1e-9).all() and (fan["depth_median_m"] <= fan["depth_p95_m"] + 1e-9).all()


def test_failure_flags_definitions():
    sc = _scenario()
    frame = pd.DataFrame({
        "termination_reason": ["end_time", "surfaced", "resettled", "supply_exhausted", "end_time"],
        "max_ascent_rate_m_s": [0.5, 0.7, 0.1, 0.1, np.nan],
        "max_abs_pitch_deg": [16.0, 1.0, 1.0, 1.0, 1.0],
        "overshoot_m": [0.0, 0.0, 0.0, 0.0, 0.6],
        "breakout_time_s": [100.0, 100.0, 100.0, np.nan, 100.0],
        "time_to_target_s": [900.0, np.nan, np.nan, np.nan, 900.0],
    })
    f = failure_flags(frame, sc)
    assert list(f["pitch_above_limit"]) == [True, False, False, False, False]
    assert list(f["ascent_above_limit"]) == [False, True, False, False, False]
    assert list(f["overshoot_over_limit"]) == [False, False, False, False, True]
    assert list(f["broached"]) == [False, True, False, False, False]
    assert list(f["re_landing"]) == [False, False, True, False, False]
    assert list(f["supply_exhausted"]) == [False, False, False, True, False]
    assert list(f["no_breakout"]) == [False, False, False, True, False]
    assert list(f["resank"]) == [False, False, True, False, False]  # without the column: from the reason
    assert not f["impact_above_limit"].any()
    assert f["any_failure"].all()


def test_failure_flags_of_the_surface_phase():
    """Physical runs go on past the surface: broached and resank come from their columns, the
    impact from its speed against simulation.impact_speed_limit_m_s (NaN: no landing, no failure)."""
    sc = _scenario()
    limit = sc.simulation.impact_speed_limit_m_s
    frame = pd.DataFrame({
        "termination_reason": ["end_time", "resank", "resettled", "end_time", "resank"],
        "broached": [True, True, False, False, True],
        "resank": [False, True, True, False, True],
        "impact_speed_m_s": [np.nan, 1.3, 0.2, np.nan, limit],
        "max_ascent_rate_m_s": [0.5, 0.5, 0.5, 0.5, 0.5],
        "max_abs_pitch_deg": [1.0] * 5,
        "overshoot_m": [0.0] * 5,
        "breakout_time_s": [100.0] * 5,
        "time_to_target_s": [np.nan, np.nan, np.nan, 800.0, np.nan],
    })
    f = failure_flags(frame, sc)
    assert list(f["broached"]) == [True, True, False, False, True]
    assert list(f["resank"]) == [False, True, True, False, True]
    assert list(f["impact_above_limit"]) == [False, True, False, False, False]  # at the limit is not above it
    assert list(f["re_landing"]) == [False, False, True, False, False]
    assert list(f["any_failure"]) == [True, True, True, False, True]


def test_target_not_held_is_a_failure_of_its_own():
    """A run that broke no limit but never settled in the target band (hanging deep, say) is a
    failure: target_not_held, counted in the risk table and in any_failure."""
    sc = _scenario()
    frame = pd.DataFrame({
        "termination_reason": ["end_time"] * 4,
        "max_ascent_rate_m_s": [0.3] * 4, "max_abs_pitch_deg": [1.0] * 4, "overshoot_m": [0.0] * 4,
        "breakout_time_s": [100.0] * 4,
        # settled; hung deep; left the band before the end (time_to_band gives NaN); a stored table's None
        "time_to_target_s": [700.0, np.nan, np.nan, None],
    })
    f = failure_flags(frame, sc)
    assert list(f["target_not_held"]) == [False, True, True, True]
    assert list(f["any_failure"]) == [False, True, True, True]
    block = risk_block(frame, sc)
    assert block["target_not_held"]["count"] == 3 and block["any_failure"]["count"] == 3
    assert block["target_not_held"]["definition"].startswith("time_to_target_s undefined")
    assert failure_margins(frame, sc)["target_held"].tolist() == [1.0, 0.0, 0.0, 0.0]


@pytest.mark.slow
def test_batch_size_does_not_change_the_results(reference, tmp_path):
    plan, out, _ = reference
    result = run_study(plan, out_dir=tmp_path / "b17", batch_size=5, figures=False)
    assert sorted(p.name for p in (tmp_path / "b17" / "chunks").iterdir()) == ["chunk-0-5.parquet", "chunk-10-12.parquet", "chunk-5-10.parquet"]
    assert result.computed == 12
    pd.testing.assert_frame_equal(_runs(tmp_path / "b17"), _runs(out))
    # batch size 17 (> N) and a rerun that reuses everything
    run_study(plan, out_dir=tmp_path / "b17x", batch_size=17, figures=False)
    pd.testing.assert_frame_equal(_runs(tmp_path / "b17x"), _runs(out))
    again = run_study(plan, out_dir=tmp_path / "b17", batch_size=17, figures=False)
    assert (again.computed, again.reused) == (0, 12)


@pytest.mark.slow
def test_resume_with_another_batch_size_fills_only_the_gaps(reference, tmp_path):
    plan, out, _ = reference
    part = tmp_path / "part"
    (part / "chunks").mkdir(parents=True)
    # keep runs 0-11 from the reference but delete a hole: write a chunk file set with a gap
    src = run_study(plan, out_dir=tmp_path / "b4", batch_size=4, figures=False)
    assert src.computed == 12
    for name in ("chunk-0-4.parquet", "chunk-8-12.parquet"):
        shutil.copy(tmp_path / "b4" / "chunks" / name, part / "chunks" / name)
    (part / "chunks" / ".tmp-leftover.parquet").write_bytes(b"half written")  # from a killed process
    result = run_study(plan, out_dir=part, batch_size=3, figures=False)
    assert (result.computed, result.reused) == (4, 8)
    assert not (part / "chunks" / ".tmp-leftover.parquet").exists()
    pd.testing.assert_frame_equal(_runs(part), _runs(out))


def test_corrupt_chunk_is_reported(reference, tmp_path):
    plan, _, _ = reference
    bad = tmp_path / "bad"
    (bad / "chunks").mkdir(parents=True)
    (bad / "chunks" / "chunk-0-4.parquet").write_bytes(b"PAR1 not really a parquet file")
    with pytest.raises(RefloatError, match=r"chunk-0-4\.parquet: corrupt chunk file .*delete .* to recompute runs 0-3"):
        run_study(plan, out_dir=bad, figures=False)


def test_foreign_chunk_is_reported(reference, tmp_path):
    plan, out, _ = reference
    other = montecarlo_plan(_scenario(), 12, 7)  # another root seed: another study
    foreign = tmp_path / "foreign"
    (foreign / "chunks").mkdir(parents=True)
    shutil.copy(next((out / "chunks").iterdir()), foreign / "chunks")
    with pytest.raises(RefloatError, match=r"chunk-0-12\.parquet: chunk of a different study"):
        run_study(other, out_dir=foreign, figures=False)
    # a folder whose study.json names another study is refused before anything is read
    with pytest.raises(RefloatError, match="holds a different study"):
        run_study(other, out_dir=out, figures=False)


def test_sweep_is_a_cartesian_product(tmp_path):
    sc = _scenario(duration=120.0)
    assert parse_set("bags.count=5,6") == ("bags.count", [5, 6])
    with pytest.raises(RefloatError, match="did you mean 'bags.lift_x_m'"):
        parse_set("bags.lift_xm=0.1")
    with pytest.raises(RefloatError, match="not a number"):
        parse_set("bags.count=five")
    plan = sweep_plan(sc, ["bags.lift_x_m=0.0,0.2", "actuators.max_purge_rate_m3_s=4,8"], seed=3)
    result = run_study(plan, out_dir=tmp_path / "sweep", figures=False)
    runs = _runs(tmp_path / "sweep")
    assert result.n_runs == 4 and list(runs["point"]) == [0, 1, 2, 3]
    assert list(runs["bags.lift_x_m"]) == [0.0, 0.0, 0.2, 0.2]
    assert list(runs["actuators.max_purge_rate_m3_s"]) == [4.0, 8.0, 4.0, 8.0]
    assert runs.loc[2, "max_abs_pitch_deg"] > runs.loc[0, "max_abs_pitch_deg"]
    risk = json.loads((tmp_path / "sweep" / "risk.json").read_text())
    assert [p["values"]["bags.lift_x_m"] for p in risk["points"]] == [0.0, 0.0, 0.2, 0.2]
    # a point that is not a valid scenario is refused before anything runs
    with pytest.raises(RefloatError, match="site.target_depth_m"):
        sweep_plan(sc, ["site.water_depth_m=5,250"])


def test_figures_are_written(tmp_path):
    pytest.importorskip("matplotlib")
    plan = montecarlo_plan(_scenario(duration=110.0), 6, 1)
    run_study(plan, out_dir=tmp_path / "fig")
    for name in ("fan.png", "histograms.png", "sensitivity.png"):
        assert (tmp_path / "fig" / name).stat().st_size > 1000
    assert "![fan](fan.png)" in (tmp_path / "fig" / "report.md").read_text()


def test_cli_reports_user_errors_with_exit_2(tmp_path):
    from click.testing import CliRunner

    from refloat.apps.cli_mc import montecarlo, sweep

    runner = CliRunner()
    r = runner.invoke(sweep, ["velayudhan2018-250m", "--set", "seabed.breakout_factr=0.2", "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "error: --set seabed.breakout_factr: unknown path; did you mean 'seabed.breakout_factor'?" in r.output
    r = runner.invoke(montecarlo, ["velayudhan2018-25m", "--runs", "3", "--out", str(tmp_path / "y")])
    assert r.exit_code == 2 and "did you mean 'velayudhan2018-250m'" in r.output


def test_a_study_with_nothing_uncertain_is_refused_unless_allowed(tmp_path):
    """No uncertain input the mode reads and no uncertain fault: N copies of the nominal lift, no evidence."""
    from click.testing import CliRunner

    from refloat.apps.cli_mc import montecarlo, sweep

    assert not montecarlo_plan(_scenario(), 3, 0).certain
    assert montecarlo_plan(_scenario({}), 3, 0).certain
    physical_only = montecarlo_plan(_scenario({"physical.hull.drag_heave": {"dist": "uniform", "low": 1.0, "high": 1.4}}),
                                    3, 0, mode="paper")
    assert physical_only.certain and physical_only.ignored_uncertainty == ["physical.hull.drag_heave"]
    assert not sweep_plan(_scenario({}), ["bags.count=5,6"], 0, seed=0).certain  # nominal points, as asked
    assert sweep_plan(_scenario({}), ["bags.count=5,6"], 2, seed=0).certain

    text = _toml(tmp_path, duration=5.0).read_text()
    head, rest = text.split("[uncertainty]\n")
    path = tmp_path / "certain.toml"
    path.write_text(head + rest[rest.index("# Physical mode"):])
    runner = CliRunner()
    out = tmp_path / "mc"
    for extra in ([], ["--force"]):  # --force overrides the plan check, not this
        r = runner.invoke(montecarlo, [str(path), "--runs", "3", "--out", str(out), "--no-figures", *extra])
        assert r.exit_code == 2, r.output
        assert r.output.count("\n") == 1 and "nothing in the study is uncertain" in r.output
        assert "--allow-certain" in r.output and not out.exists()
    r = runner.invoke(sweep, [str(path), "--set", "bags.count=6,7", "--runs-per-point", "2", "--out", str(out)])
    assert r.exit_code == 2 and "nothing in the study is uncertain" in r.output and not out.exists()
    r = runner.invoke(montecarlo, [str(path), "--runs", "3", "--out", str(out), "--no-figures", "--allow-certain"])
    assert r.exit_code == 0, r.output
    assert json.loads((out / "risk.json").read_text())["study"]["uncertain"] == []


# --- distributed -----------------------------------------------------------------------------------


_DIST_WARNINGS = [
    "ignore::DeprecationWarning",
    "ignore::UserWarning:distributed.*",
    "ignore::RuntimeWarning:distributed.*",
    "ignore::pytest.PytestUnraisableExceptionWarning",
]


@pytest.mark.slow
@pytest.mark.filterwarnings(*_DIST_WARNINGS)
def test_local_cluster_gives_identical_runs(reference, tmp_path):
    distributed = pytest.importorskip("distributed")
    plan, out, _ = reference
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        result = run_study(plan, out_dir=tmp_path / "dask", batch_size=4, executor=client.get_executor(), figures=False)
    assert result.computed == 12
    pd.testing.assert_frame_equal(_runs(tmp_path / "dask"), _runs(out))


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for(cond, timeout, what):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for {what}")


def _cli(*args):
    return [sys.executable, "-c", "import sys; from refloat.apps.cli_mc import montecarlo; montecarlo.main(sys.argv[1:], prog_name='refloat montecarlo')", *args]


@pytest.mark.slow
def test_scheduler_and_worker_started_by_hand(reference, tmp_path):
    pytest.importorskip("distributed")
    plan, out, _ = reference
    port = _free_port()
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    sched = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", str(port),
                              "--dashboard-address", ":0", "--no-show"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", f"tcp://127.0.0.1:{port}", "--nthreads", "1",
                               "--nworkers", "1", "--no-dashboard", "--host", "127.0.0.1"], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        toml = tmp_path / "study.toml"
        text = packaged_text("velayudhan2018-250m").replace("duration_s = 2000.0", f"duration_s = {SHORT}")
        # the reference study uses TABLE; rewrite the file's table to match it exactly
        text = text[: text.index("[uncertainty]")] + textwrap.dedent("""\
            [uncertainty]
            "seabed.breakout_factor" = { dist = "uniform", low = 0.25, high = 0.45 }
            "bags.lift_x_m" = { dist = "normal", mean = 0.10, sd = 0.05 }
            "hydrodynamics.z_w" = { dist = "truncnormal", mean = -0.043938, sd = 0.0066, high = 0.0 }
            """)
        toml.write_text(text)
        cmd = _cli(str(toml), "--runs", "12", "--seed", "2024", "--batch-size", "5", "--no-figures",
                   "--scheduler", f"tcp://127.0.0.1:{port}", "--out", str(tmp_path / "remote"))
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=240, env=env)
        assert proc.returncode == 0, proc.stderr
        pd.testing.assert_frame_equal(_runs(tmp_path / "remote"), _runs(out))
    finally:
        for p in (worker, sched):
            p.terminate()
        for p in (worker, sched):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


# --- interrupted and resumed -------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_interrupted_study_resumes_to_exactly_n_runs(tmp_path, sig):
    # full-length runs: on the compiled loop a chunk of three 120 s runs ends between two polls
    toml = _toml(tmp_path, duration=2000.0)
    out = tmp_path / "study"
    n, batch = 48, 3
    cmd = _cli(str(toml), "--runs", str(n), "--seed", "5", "--batch-size", str(batch), "--no-figures", "--out", str(out))
    # SIGINT back to its default in the child: a test run started in the background (nohup, `&`)
    # inherits SIG_IGN, and Python then never raises KeyboardInterrupt
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    chunks = out / "chunks"
    _wait_for(lambda: chunks.exists() and len(list(chunks.glob("chunk-*.parquet"))) >= 2, 120, "two chunks")
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    if sig == signal.SIGINT:
        assert proc.returncode == 130
        assert "interrupted; rerun the same command to resume" in err
        assert "Traceback" not in err
    else:
        assert proc.returncode == -signal.SIGKILL
    finished = len(list(chunks.glob("chunk-*.parquet")))
    assert 2 <= finished < n // batch, "the study should have been stopped part way"
    rerun = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert f"{batch * finished} reused" in rerun.stdout
    runs = _runs(out)
    assert len(runs) == n and runs["run"].is_unique and list(runs["run"]) == list(range(n))
    assert list(runs["seed"]) == run_seeds(5, 0, n)


def _children(pid):
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as fh:
            return [int(p) for p in fh.read().split()]
    except OSError:
        return []


@pytest.mark.slow
@pytest.mark.skipif(not os.path.exists("/proc/self/task"), reason="needs /proc to find the worker processes")
def test_killed_worker_is_reported_and_the_study_resumes(tmp_path):
    toml = _toml(tmp_path, duration=120.0)
    out = tmp_path / "study"
    n = 24
    cmd = _cli(str(toml), "--runs", str(n), "--seed", "8", "--batch-size", "3", "--workers", "2", "--no-figures", "--out", str(out))
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    chunks = out / "chunks"
    _wait_for(lambda: chunks.exists() and len(list(chunks.glob("chunk-*.parquet"))) >= 1, 120, "a chunk")
    workers = _children(proc.pid)
    assert workers, "no worker processes found"
    os.kill(workers[0], signal.SIGKILL)
    _, err = proc.communicate(timeout=120)
    if proc.returncode == 0:  # the study finished before the kill took effect: nothing to resume
        pytest.skip("study finished before the worker was killed")
    assert proc.returncode == 2 and "a worker process died" in err and "Traceback" not in err
    rerun = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    runs = _runs(out)
    assert len(runs) == n and list(runs["run"]) == list(range(n))
    assert list(runs["seed"]) == run_seeds(8, 0, n)


@pytest.mark.slow
def test_physical_mode_study_is_batch_size_independent(tmp_path):
    table = {
        "seabed.breakout_factor": {"dist": "uniform", "low": 0.25, "high": 0.45},
        "physical.hull.drag_heave": {"dist": "truncnormal", "mean": 1.2, "sd": 0.24, "low": 0.6, "high": 2.4},
        "physical.valves.discharge_coefficient": {"dist": "truncnormal", "mean": 0.65, "sd": 0.05, "low": 0.5, "high": 0.8},
    }
    sc = _scenario(table, duration=30.0)
    try:
        from refloat.simulation import run_batch

        run_batch(_with_mode_physical(sc), [_with_mode_physical(sc)])
    except (ImportError, NotImplementedError, RefloatError) as exc:
        pytest.skip(f"physical mode not available: {exc}")
    plan = montecarlo_plan(sc, 6, 11, mode="physical")
    assert plan.scenario.mode == "physical" and set(plan.active_uncertainty) == set(table)
    a = run_study(plan, out_dir=tmp_path / "a", figures=False)
    b = run_study(plan, out_dir=tmp_path / "b", batch_size=4, figures=False)
    assert a.n_runs == b.n_runs == 6
    runs = _runs(tmp_path / "a")
    pd.testing.assert_frame_equal(runs, _runs(tmp_path / "b"))
    assert runs["physical.hull.drag_heave"].nunique() == 6


def _with_mode_physical(sc):
    from refloat.scenario import Scenario

    data = sc.model_dump()
    data["mode"] = "physical"
    return Scenario.model_validate(data)


def test_default_table_runs_in_both_modes(tmp_path):
    data = tomllib.loads(packaged_text("velayudhan2018-250m"))
    data["simulation"]["duration_s"] = 5.0
    sc = Scenario.from_dict(data, "velayudhan2018-250m")
    for mode in ("paper", "physical"):
        plan = montecarlo_plan(sc, 3, 4, mode=mode)
        try:
            run_study(plan, out_dir=tmp_path / mode, figures=False)
        except RefloatError as exc:
            if mode == "physical" and "not available" in str(exc):
                pytest.skip(f"physical mode not available: {exc}")
            raise
        runs = _runs(tmp_path / mode)
        assert set(plan.active_uncertainty) <= set(runs.columns)
        ignored = [c for c in runs.columns if c.startswith("physical.")]
        assert (ignored == []) == (mode == "paper")


def test_default_chunks_are_small_and_do_not_change_the_results(tmp_path, monkeypatch):
    """The default chunk is DEFAULT_BATCH runs (a compiled chunk cannot be interrupted, so Ctrl-C
    waits for it), and the chunking does not change the runs: a study in chunks of 2 gives the
    table of one chunk of 5 (each run's trajectory is its own in any batch; numpy's reductions
    over a batch's summaries may round the last bit differently with the batch's shape)."""
    import refloat.studies.runner as mc

    data = tomllib.loads(packaged_text("velayudhan2018-250m"))
    data["mode"] = "physical"
    data["simulation"]["duration_s"] = 250.0  # breakout at ~190 s, then the ascent
    data["uncertainty"] = {k: v for k, v in data["uncertainty"].items()
                           if k in ("seabed.breakout_factor", "physical.hull.drag_heave",
                                    "physical.valves.discharge_coefficient")}
    plan = montecarlo_plan(Scenario.from_dict(data, "velayudhan2018-250m"), 5, 11)
    monkeypatch.setattr(mc, "DEFAULT_BATCH", 2)
    run_study(plan, out_dir=tmp_path / "small", figures=False)
    assert sorted(p.name for p in (tmp_path / "small" / "chunks").iterdir()) == [
        "chunk-0-2.parquet", "chunk-2-4.parquet", "chunk-4-5.parquet"]
    run_study(plan, out_dir=tmp_path / "one", batch_size=5, figures=False)
    assert sorted(p.name for p in (tmp_path / "one" / "chunks").iterdir()) == ["chunk-0-5.parquet"]
    a, b = _runs(tmp_path / "one"), _runs(tmp_path / "small")
    assert a["physical.hull.drag_heave"].nunique() == 5
    assert list(a.columns) == list(b.columns)
    for col in a.columns:
        if pd.api.types.is_float_dtype(a[col]):
            np.testing.assert_allclose(b[col].to_numpy(), a[col].to_numpy(), rtol=1e-14, atol=0, err_msg=col)
        else:
            assert list(b[col]) == list(a[col]), col
