"""The command line end to end: outputs, packaged scenarios, and bad input (exit 2, one line)."""

import json
import subprocess
import sys

import pytest
from click.testing import CliRunner

from refloat._io import MANIFEST_KEYS
from refloat.apps.cli import main
from refloat.scenario import packaged_text


@pytest.fixture
def runner():
    return CliRunner()


def _short_file(tmp_path, duration=160.0, replace=None):
    text = packaged_text("velayudhan2018-250m").replace("duration_s = 2000.0", f"duration_s = {duration}")
    if replace:
        assert replace[0] in text
        text = text.replace(*replace)
    path = tmp_path / "case.toml"
    path.write_text(text)
    return path


def test_run_writes_results_figures_and_manifest(runner, tmp_path):
    out = tmp_path / "out"
    res = runner.invoke(main, ["run", str(_short_file(tmp_path)), "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "breakout 100.0 s" in res.output
    summary = json.loads((out / "summary.json").read_text())
    for key in ("termination_reason", "breakout_time_s", "required_lift_force_n", "max_ascent_rate_m_s", "max_abs_pitch_deg",
                "max_abs_pitch_rate_deg_s", "overshoot_m", "time_to_target_s", "steady_state_error_m", "target_depth_m",
                "water_depth_m"):
        assert key in summary
    assert summary["termination_reason"] == "end_time"
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["time_s", "depth_m", "height_above_seabed_m", "ascent_rate_m_s"]
    figures = sorted(p.name for p in (out / "figures").iterdir())
    assert figures == ["fig05_membership_inputs.png", "fig06_membership_output.png", "fig07_control_surface.png",
                       "fig09_height.png", "fig10_ascent_rate.png", "fig11_pitch.png", "fig12_pitch_rate.png",
                       "fig13_net_flow.png"]
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["seed"] == 0 and len(manifest["scenario_hash_sha256"]) == 64
    assert set(manifest["files"]) >= {"summary.json", "timeseries.csv", "figures/fig09_height.png"}
    assert set(MANIFEST_KEYS) <= set(manifest) and manifest["kind"] == "lift"  # the one schema of every command
    # nothing left over from the staging, and the folder is as open as any the user makes
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
    (tmp_path / "ref").mkdir()
    assert out.stat().st_mode & 0o777 == (tmp_path / "ref").stat().st_mode & 0o777


def test_scenarios_list_and_show(runner):
    res = runner.invoke(main, ["scenarios"])
    assert res.exit_code == 0
    assert res.output.split()[0] == "velayudhan2018-250m"
    res = runner.invoke(main, ["scenarios", "show", "velayudhan2018-350m"])
    assert res.exit_code == 0 and "water_depth_m = 350.0" in res.output


def test_the_example_lifts_are_listed_shown_and_loaded_by_name(runner, tmp_path, monkeypatch):
    """examples/lifts ships in the package: listed with --examples, each loadable by its name anywhere."""
    from pathlib import Path

    from refloat.scenario import list_examples, list_packaged, load_scenario

    root = Path(__file__).resolve().parents[2] / "examples" / "lifts"
    files = sorted([*root.glob("*.toml"), *root.glob("*/*.toml")], key=lambda p: p.stem)
    assert list_examples() == [p.stem for p in files] and "box-2t5-40m-sand" in list_examples()
    assert not set(list_examples()) & set(list_packaged())
    res = runner.invoke(main, ["scenarios"])
    assert res.output.splitlines()[-1] == f"({len(files)} example lifts more: refloat scenarios --examples)"
    res = runner.invoke(main, ["scenarios", "--examples"])
    assert res.exit_code == 0 and [line.split()[0] for line in res.output.splitlines()] == list_examples()
    assert "2.5 t steel box raised from 40 m to 10 m" in res.output
    res = runner.invoke(main, ["scenarios", "show", "box-2t5-40m-sand"])
    assert res.exit_code == 0 and res.output == (root / "box-2t5-40m-sand.toml").read_text(encoding="utf-8")
    monkeypatch.chdir(tmp_path)  # not a path: the packaged copy
    assert load_scenario("section-200t-300m-mud-jetted") == load_scenario(root / "mud" / "section-200t-300m-mud-jetted.toml")
    res = runner.invoke(main, ["validate", "box-2t5-40m-snd"])
    assert res.exit_code == 2 and "did you mean 'box-2t5-40m-sand'?" in res.output


def test_the_package_data_holds_every_example_lift():
    """A wheel carries only what [tool.setuptools.package-data] names: every example lift must match it."""
    import fnmatch
    import tomllib
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    patterns = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["refloat"]
    package = root / "src" / "refloat"
    lifts = [*(package / "scenario" / "examples").glob("*.toml"), *(package / "scenario" / "examples").glob("*/*.toml")]
    assert len(lifts) == len(list((root / "examples" / "lifts").rglob("*.toml")))
    for f in lifts:
        rel = f.relative_to(package).as_posix()
        assert any(fnmatch.fnmatchcase(rel, p) and rel.count("/") == p.count("/") for p in patterns), rel


def test_validate_ok_and_all_problems(runner, tmp_path):
    good = _short_file(tmp_path)
    assert runner.invoke(main, ["validate", str(good)]).exit_code == 0
    text = good.read_text().replace("mass_kg = 9320.0", "mass_kg = -1.0").replace("breadth_m = 3.0", "bredth_m = 3.0")
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    res = runner.invoke(main, ["validate", str(bad)])
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert any("vessel.mass_kg" in line for line in lines)
    assert any("vessel.bredth_m: unknown key; did you mean 'breadth_m'?" in line for line in lines)


BAD_INPUTS = [
    (("mass_kg = 9320.0", "mas_kg = 9320.0"), "vessel.mas_kg: unknown key; did you mean 'mass_kg'?"),
    (("mass_kg = 9320.0", "mass_kg = -9320.0"), "vessel.mass_kg: input should be greater than 0"),
    (("water_depth_m = 250.0", "water_depth_m = 5.0"), "site.target_depth_m: the target (10 m) must be shallower"),
    (("[vessel]", "[vessel"), "malformed TOML"),
]


@pytest.mark.parametrize(("edit", "message"), BAD_INPUTS, ids=["typo", "negative-mass", "shallow", "malformed"])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, edit, message):
    path = _short_file(tmp_path, replace=edit)
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "refloat.apps.cli", "run", str(path), "--out", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: ") and message in lines[0]
    assert "Traceback" not in proc.stderr
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case.toml"]


def test_unknown_packaged_name(runner, tmp_path):
    res = runner.invoke(main, ["run", "velayudhan2018-25m", "--out", str(tmp_path / "o")])
    assert res.exit_code == 2
    assert "did you mean 'velayudhan2018-250m'" in res.output
    assert not (tmp_path / "o").exists()


def test_missing_file(runner, tmp_path):
    res = runner.invoke(main, ["run", str(tmp_path / "nope.toml")])
    assert res.exit_code == 2 and "file not found" in res.output


def test_compare_writes_table(runner, tmp_path):
    path = _short_file(tmp_path, duration=140.0)
    out = tmp_path / "cmp"
    res = runner.invoke(main, ["compare", str(path), "--out", str(out)])
    assert res.exit_code == 0, res.output
    table = json.loads((out / "compare.json").read_text())
    assert list(table) == ["uncontrolled", "smc", "pid", "supervisor"]
    assert table["uncontrolled"]["verdict"].startswith("UNSAFE")
    assert (out / "compare.png").exists() and (out / "compare.md").exists()


def test_fis_commands_on_the_packaged_supervisor(runner, tmp_path):
    res = runner.invoke(main, ["fis", "eval", "velayudhan2018", "0", "0"])
    assert res.exit_code == 0 and abs(float(res.output)) < 1e-12  # odd-symmetric table: u(0, 0) = 0
    res = runner.invoke(main, ["fis", "eval", "velayudhan2018", "0"])
    assert res.exit_code == 2 and "2 input(s)" in res.output
    fis = tmp_path / "sup.fis"
    assert runner.invoke(main, ["fis", "convert", "velayudhan2018", str(fis)]).exit_code == 0
    res = runner.invoke(main, ["fis", "show", str(fis)])
    assert res.exit_code == 0 and "ze" in res.output
    corrupt = tmp_path / "corrupt.fis"
    corrupt.write_text(fis.read_text().replace("gaussmf", "foomf", 1))
    res = runner.invoke(main, ["fis", "show", str(corrupt)])
    assert res.exit_code == 2 and "foomf" in res.output and len(res.output.strip().splitlines()) == 1


@pytest.mark.slow
def test_reproduce_writes_side_by_side_table(runner, tmp_path):
    out = tmp_path / "rep"
    res = runner.invoke(main, ["reproduce", "velayudhan2018", "--out", str(out)])
    assert res.exit_code == 0, res.output
    data = json.loads((out / "reproduction.json").read_text())
    for name, s in data["results"]["paper"].items():
        assert s["overshoot_m"] <= 0.1, name
        assert s["max_ascent_rate_m_s"] < 0.6, name
        assert s["max_abs_pitch_deg"] < 15.0, name
        assert 1200 <= s["time_to_target_s"] <= 2000, name
        assert abs(s["required_lift_force_n"] - 103_341.68) / 103_341.68 < 1e-4
    assert "| velayudhan2018-350m | max ascent rate [m/s] (limit 0.6) | 0.45 |" in (out / "reproduction.md").read_text()


def test_diverged_run_is_reported_not_written(runner, tmp_path, monkeypatch):
    import refloat.simulation

    real = refloat.simulation.run_batch

    def poisoned(design, plants, controller=None, seeds=None, progress=None, force=False):
        result = real(design, plants, controller, seeds, progress, force=force)
        result.summaries[0]["termination_reason"] = "diverged"
        return result

    monkeypatch.setattr(refloat.simulation, "run_batch", poisoned)
    out = tmp_path / "out"
    res = runner.invoke(main, ["run", str(_short_file(tmp_path, duration=20.0)), "--out", str(out)])
    assert res.exit_code == 3
    assert "diverged" in res.output and "time_step_s" in res.output
    assert not out.exists()


def test_set_overrides_a_field_and_is_validated(runner, tmp_path):
    path = _short_file(tmp_path, duration=20.0)
    out = tmp_path / "o"
    # 0.25, not 0.45: six bags cannot give 1.45 G at 250 m and the plan check refuses that
    res = runner.invoke(main, ["run", str(path), "--out", str(out), "--no-figures", "--set", "seabed.breakout_factor=0.25"])
    assert res.exit_code == 0, res.output
    assert json.loads((out / "summary.json").read_text())["required_lift_force_n"] == pytest.approx(1.25 * 79_493.618, rel=1e-6)
    res = runner.invoke(main, ["run", str(path), "--out", str(tmp_path / "o2"), "--set", "seabed.breakout_factr=0.45"])
    assert res.exit_code == 2 and "did you mean 'breakout_factor'" in res.output
    assert not (tmp_path / "o2").exists()


def test_reproduction_table_keeps_the_paper_column_apart_from_paper_mode():
    from refloat.apps.reproduce import comparison_rows, reproduction_table

    summary = {"time_to_target_s": 1598.0, "overshoot_m": 0.0, "max_ascent_rate_m_s": 0.398, "max_abs_pitch_deg": 12.3,
               "required_lift_force_n": 103341.7, "breakout_time_s": 100.0, "steady_state_error_m": 0.3}
    rows = comparison_rows({"paper": {"case": summary}, "physical": {"case": dict(summary, max_ascent_rate_m_s=0.47)}})
    text = reproduction_table(rows, ["paper", "physical"])
    assert "| case | max ascent rate [m/s] (limit 0.6) | 0.45 | 0.40 | 0.47 |" in text
    assert "refloat (paper mode) | refloat (physical mode)" in text


# ----------------------------------------------------------------- the first hour (CLI)
def _installed():
    import shutil

    exe = shutil.which("refloat")
    assert exe is not None, "refloat is not installed in this environment"
    return exe


def test_fis_eval_takes_negative_inputs_as_written():
    import numpy as np

    from refloat.fuzzy import paper_supervisor

    proc = subprocess.run([_installed(), "fis", "eval", "velayudhan2018", "0.2", "-0.1"], capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    expected = paper_supervisor("prod-probor").evaluate(np.array([[0.2, -0.1]]))[0, 0]
    assert float(proc.stdout) == pytest.approx(expected, abs=1e-9)  # printed with 10 significant digits
    both = subprocess.run([_installed(), "fis", "eval", "velayudhan2018", "-0.5", "-1e-1"], capture_output=True, text=True, timeout=60, check=False)
    assert both.returncode == 0 and float(both.stdout) == pytest.approx(
        paper_supervisor("prod-probor").evaluate(np.array([[-0.5, -0.1]]))[0, 0], abs=1e-9)
    help_text = CliRunner().invoke(main, ["fis", "eval", "--help"]).output
    assert "0.2 -0.1" in help_text


def test_help_is_not_cut_and_run_help_says_where_to_start():
    import re

    proc = subprocess.run([_installed(), "--help"], capture_output=True, text=True, timeout=60,
                          env={**__import__("os").environ, "COLUMNS": "80"}, check=False)
    assert proc.returncode == 0
    listing = proc.stdout.split("Commands:")[1]
    assert "…" not in listing and "..." not in listing
    flat = re.sub(r"\s+", " ", listing)
    for name, cmd in main.commands.items():
        first = cmd.help.strip().split("\n\n")[0]
        assert re.sub(r"\s+", " ", first) in flat, name  # the whole first sentence of every command
    run_help = re.sub(r"\s+", " ", CliRunner().invoke(main, ["run", "--help"], terminal_width=200).output)
    assert "SCENARIO defaults to velayudhan2018-250m" in run_help
    assert "--mode paper" in run_help and "--mode physical" in run_help
    assert "refloat scenarios show" in run_help and "docs/physical-mode.md" in run_help


def test_run_default_folders_are_distinct_and_results_are_not_replaced(runner, tmp_path, monkeypatch):
    path = _short_file(tmp_path, duration=5.0)
    monkeypatch.chdir(tmp_path)
    base = ["run", str(path), "--no-figures"]
    assert runner.invoke(main, base).exit_code == 0
    assert runner.invoke(main, [*base, "--controller", "uncontrolled"]).exit_code == 0
    assert runner.invoke(main, [*base, "--set", "seabed.breakout_factor=0.25"]).exit_code == 0  # 0.45: refused
    made = sorted(p.name for p in (tmp_path / "results").iterdir())
    assert len(made) == 3
    assert "case-paper-supervisor" in made and "case-paper-uncontrolled" in made
    hashed = [m for m in made if m.startswith("case-paper-supervisor-")]
    assert len(hashed) == 1 and len(hashed[0].rsplit("-", 1)[1]) == 8
    first = tmp_path / "results" / "case-paper-supervisor" / "summary.json"
    before = first.read_bytes()
    again = runner.invoke(main, [*base, "--set", "simulation.duration_s=6"], prog_name="refloat")
    assert again.exit_code == 0  # another --set: another folder
    res = runner.invoke(main, base, prog_name="refloat")
    assert res.exit_code == 2 and "--overwrite" in res.output and "case-paper-supervisor" in res.output
    assert first.read_bytes() == before
    res = runner.invoke(main, [*base, "--overwrite", "--set", "simulation.duration_s=5"])
    assert res.exit_code == 0  # (a --set: its own folder) ...
    res = runner.invoke(main, [*base, "--overwrite", "--controller", "supervisor"])
    assert res.exit_code == 0  # ... and --overwrite replaces the first result
    assert json.loads(first.read_text())["end_time_s"] == pytest.approx(5.0)
    assert [p.name for p in (tmp_path / "results").iterdir() if p.name.startswith(".")] == []


def test_the_output_location_is_checked_before_simulating(runner, tmp_path, monkeypatch):
    import refloat.simulation

    def must_not_run(*args, **kwargs):
        raise AssertionError("simulated before the output location was checked")

    monkeypatch.setattr(refloat.simulation, "run_batch", must_not_run)
    (tmp_path / "afile").write_text("x")
    res = runner.invoke(main, ["run", str(_short_file(tmp_path, duration=5.0)), "--out", str(tmp_path / "afile" / "sub")])
    assert res.exit_code == 2
    assert f"--out {tmp_path / 'afile' / 'sub'}" in res.output and ".staging-" not in res.output


def test_a_write_failure_names_the_users_folder_not_the_staging_one(tmp_path):
    from refloat.errors import RefloatError
    from refloat._io import staged_output

    out = tmp_path / "out"
    with pytest.raises(RefloatError, match=r"--out .*out: writing the results failed") as info, staged_output(out) as stage:
        (stage / "x" / "y.txt").write_text("no folder x")  # an OSError inside the staging folder
    assert ".staging-" not in str(info.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_run_says_unsafe_and_names_the_broken_limits(runner, tmp_path):
    # uncontrolled, the 350 m pontoon shoots up: 22.9 m/s against 0.6 and 29 deg against 15, surfacing at 126 s
    res = runner.invoke(main, ["run", "velayudhan2018-350m", "--controller", "uncontrolled", "--no-figures",
                               "--out", str(tmp_path / "u")])
    assert res.exit_code == 0, res.output
    lines = res.stdout.splitlines()
    verdict = next(line for line in lines if line.startswith("  verdict: "))
    assert verdict.startswith("  verdict: UNSAFE: ascent 22.87 m/s > 0.6; pitch 29.4° > 15; broached"), verdict
    assert "time to target not reached," in res.stdout and "—" not in res.stdout
    assert "ended early at 126 of 2000 sim-s (surfaced)" in res.stderr and "2000/2000" not in res.stderr


def test_a_full_disk_names_the_out_option_not_the_parameter(runner, tmp_path, monkeypatch):
    import errno

    import refloat.result

    def disk_full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(refloat.result, "timeseries_table", disk_full)
    out = tmp_path / "out"
    res = runner.invoke(main, ["run", str(_short_file(tmp_path, duration=5.0)), "--out", str(out), "--no-figures"])
    assert res.exit_code == 2
    assert f"error: --out {out}: writing the results failed (No space left on device)" in res.output
    assert "out_dir" not in res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case.toml"]


def test_ctrl_c_while_writing_leaves_nothing(runner, tmp_path, monkeypatch):
    import refloat.plotting.figures

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(refloat.plotting.figures, "paper_figures", interrupted)
    out = tmp_path / "out"
    res = runner.invoke(main, ["run", str(_short_file(tmp_path, duration=5.0)), "--out", str(out)])
    assert res.exit_code == 130 and "interrupted" in res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case.toml"]


def test_ctrl_c_during_the_final_move_completes_it_then_exits_130(runner, tmp_path, monkeypatch):
    import os
    import signal

    import refloat._io

    real_rename = os.rename

    def rename_under_ctrl_c(src, dst):
        os.kill(os.getpid(), signal.SIGINT)  # delivered while the folder is moved into place
        real_rename(src, dst)

    monkeypatch.setattr(refloat._io.os, "rename", rename_under_ctrl_c)
    out = tmp_path / "out"
    res = runner.invoke(main, ["run", str(_short_file(tmp_path, duration=5.0)), "--out", str(out), "--no-figures"])
    assert res.exit_code == 130
    manifest = json.loads((out / "manifest.json").read_text())
    assert sorted(manifest["files"]) == ["scenario.toml", "summary.json", "timeseries.csv"]  # complete, not half
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case.toml", "out"]


def test_ctrl_c_of_a_background_run_is_honoured_end_to_end(tmp_path):
    """kill -INT on a run started with SIGINT ignored (as a shell starts 'refloat run ... &'), while it writes."""
    import os
    import signal
    import time

    path = _short_file(tmp_path, duration=160.0)
    out = tmp_path / "out"
    proc = subprocess.Popen([_installed(), "run", str(path), "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))  # noqa: PLW1509
    deadline = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < deadline:
        if any(".staging-" in p.name for p in tmp_path.iterdir()):
            break
        time.sleep(0.005)
    assert proc.poll() is None, "the run ended before its output was being written"
    os.kill(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, (stdout, stderr)
    assert "Traceback" not in stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case.toml"]


def test_validate_takes_set_and_mode(runner, tmp_path):
    path = _short_file(tmp_path, duration=5.0)
    res = runner.invoke(main, ["validate", str(path), "--set", "vessel.mass_kg=9400", "--mode", "physical"])
    # the plan check's warnings (one line each, on stderr) may come first
    assert res.exit_code == 0 and res.output.strip().splitlines()[-1] == f"{path}: ok"
    res = runner.invoke(main, ["validate", str(path), "--mode", "physical", "--set", "physical.sensors.sample_time_s=0.25"])
    assert res.exit_code == 2
    assert res.output.strip().startswith("--set physical.sensors.sample_time_s=0.25: ")


def test_physical_grids_must_nest_in_the_controller_sample_time():
    from refloat.errors import ScenarioError
    from refloat.scenario import load_scenario

    def physical(**ph):
        return load_scenario("velayudhan2018-250m", {"mode": "physical", "physical": ph})

    # dividing steps and whole-multiple sensor intervals are accepted
    assert physical(time_step_s=0.05, sensors={"sample_time_s": 0.3}).physical.time_step_s == 0.05
    with pytest.raises(ScenarioError, match=r"physical\.time_step_s: 0\.2 s must divide controller\.sample_time_s = 0\.1 s; choose e\.g\. 0\.1"):
        physical(time_step_s=0.2)
    with pytest.raises(ScenarioError, match=r"choose e\.g\. 0\.05\b"):  # 0.07 does not divide 0.1: the next step that does
        physical(time_step_s=0.07)
    with pytest.raises(ScenarioError, match=r"physical\.sensors\.sample_time_s: 0\.05 s must be a whole multiple"):
        physical(sensors={"sample_time_s": 0.05})
    # paper mode uses neither grid: a slower controller is not held up by the default sensor interval
    sc = load_scenario("velayudhan2018-250m", {"controller": {"sample_time_s": 0.2}})
    assert sc.physical.sensors.sample_time_s == 0.1
    with pytest.raises(ScenarioError, match=r"physical\.sensors\.sample_time_s: 0\.1 s must be a whole multiple of controller\.sample_time_s = 0\.2 s; choose e\.g\. 0\.2"):
        load_scenario("velayudhan2018-250m", {"mode": "physical", "controller": {"sample_time_s": 0.2}})


def test_every_numeric_field_refuses_nan_and_inf():
    """Walk every float field of the scenario model: NaN, +inf and -inf are refused and named."""
    import typing

    from pydantic import BaseModel

    from refloat.errors import ScenarioError
    from refloat.scenario import Scenario, load_scenario

    def float_fields(cls, prefix=()):
        """Dotted paths of float fields; a list of sections (e.g. physical.bags) is entered through one item."""
        for name, f in cls.model_fields.items():
            ann = f.annotation
            args = (ann,) if typing.get_origin(ann) is list else (typing.get_args(ann) or (ann,))
            if any(a is float for a in args):
                yield (*prefix, (name, None))
            for a in args:
                inner = typing.get_args(a) if typing.get_origin(a) is list else (a,)
                for m in inner:
                    if isinstance(m, type) and issubclass(m, BaseModel):
                        yield from float_fields(m, (*prefix, (name, m if inner != (a,) else None)))

    def required_value(field):
        """A valid value for a required field: a tag's first choice, else a number."""
        choices = typing.get_args(field.annotation) if typing.get_origin(field.annotation) is typing.Literal else ()
        return choices[0] if choices else 0.5

    # the [[uncertainty.faults]] entries are the model's uncertain_faults, written in a file under [uncertainty]
    in_file = {"uncertain_faults": ("uncertainty", "faults")}

    def nest(path, value):
        for key, item_cls in reversed(path):
            if item_cls is not None:  # a list: one item with its required fields filled in
                value = [{**{n: required_value(f) for n, f in item_cls.model_fields.items() if f.is_required()},
                          **value}]
            for part in reversed(in_file.get(key, (key,))):
                value = {part: value}
        return value

    paths = list(float_fields(Scenario))
    assert len(paths) > 80  # the sections really were walked
    for path in paths:
        dotted = ".".join(".".join(in_file.get(key, (key,))) + ("" if item_cls is None else ".0")
                          for key, item_cls in path)  # a list entry by its index
        for bad in (float("nan"), float("inf"), float("-inf")):
            with pytest.raises(ScenarioError) as info:
                load_scenario("velayudhan2018-250m", nest(path, bad))
            assert f"{dotted}: must be a finite number (got {bad!r})" in str(info.value), dotted


def test_uncertainty_distributions_refuse_nan_and_inf():
    from refloat.errors import ScenarioError
    from refloat.scenario import load_scenario

    for dist in ({"dist": "normal", "mean": 0.1, "sd": float("inf")}, {"dist": "uniform", "low": float("-inf"), "high": 0.2},
                 {"dist": "lognormal", "median": float("nan"), "sigma": 0.5}):
        with pytest.raises(ScenarioError, match="must be a finite number"):
            load_scenario("velayudhan2018-250m", {"uncertainty": {"vessel.mass_kg": dist}})


def test_a_singular_plan_in_numpy_is_one_line_naming_the_fields(runner, tmp_path, monkeypatch):
    import numpy as np

    import refloat.simulation

    def singular(*args, **kwargs):
        raise np.linalg.LinAlgError("Singular matrix")

    monkeypatch.setattr(refloat.simulation, "run_batch", singular)
    res = runner.invoke(main, ["run", str(_short_file(tmp_path, duration=5.0)), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and "Singular matrix" in lines[0] and "vessel.cg_x_m" in lines[0]


def test_rule_count_far_from_numrules_is_an_error_unless_lenient(runner, tmp_path):
    from refloat.fuzzy import (
        FisFormatError,
        format_fis,
        paper_supervisor,
        parse_fis,
        read_fis,
    )
    from refloat.fuzzy.fis import rule_count_tolerance

    text = format_fis(paper_supervisor("prod-probor"))
    head, rules = text.split("[Rules]\n")
    lines = [line for line in rules.splitlines() if line.strip()]
    assert len(lines) == 49
    five = head + "[Rules]\n" + "\n".join(lines[:5]) + "\n"
    with pytest.raises(FisFormatError, match="NumRules=49 but"):
        parse_fis(five, "five.fis")
    assert len(parse_fis(five, "five.fis", lenient=True).rules) == 5
    # a hand edit within the tolerance still loads: max(1, 49 // 4) = 12 rules may be missing
    assert rule_count_tolerance(49) == 12 and rule_count_tolerance(3) == 1
    edited = head + "[Rules]\n" + "\n".join(lines[:37]) + "\n"
    assert len(parse_fis(edited, "edited.fis").rules) == 37
    with pytest.raises(FisFormatError):
        parse_fis(head + "[Rules]\n" + "\n".join(lines[:36]) + "\n", "cut.fis")
    path = tmp_path / "five.fis"
    path.write_text(five)
    assert len(read_fis(path, lenient=True).rules) == 5
    res = runner.invoke(main, ["fis", "eval", str(path), "0.2", "-0.1"])
    assert res.exit_code == 2 and "--lenient" in res.output
    res = runner.invoke(main, ["fis", "eval", str(path), "0.2", "-0.1", "--lenient"])
    assert res.exit_code == 0, res.output


def test_montecarlo_resumes_its_own_study_and_refuses_another(runner, tmp_path):
    path = _short_file(tmp_path, duration=5.0)
    out = tmp_path / "mc"
    cmd = ["montecarlo", str(path), "--runs", "2", "--out", str(out), "--no-figures"]
    res = runner.invoke(main, cmd)
    assert res.exit_code == 0, res.output
    res = runner.invoke(main, cmd)
    assert res.exit_code == 0 and "(0 computed, 2 reused)" in res.output
    res = runner.invoke(main, [*cmd, "--seed", "5"])
    assert res.exit_code == 2 and "holds a different study" in res.output and "--overwrite" in res.output
    res = runner.invoke(main, [*cmd, "--seed", "5", "--overwrite"])
    assert res.exit_code == 0 and "(2 computed, 0 reused)" in res.output, res.output


def test_run_says_which_part_reached_the_surface(runner, tmp_path):
    """An uncontrolled pontoon surfaces; the one-line result names the part and the time."""
    out = tmp_path / "out"
    res = runner.invoke(main, ["run", str(_short_file(tmp_path, duration=300.0)), "--controller", "uncontrolled",
                               "--out", str(out)])
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["termination_reason"] == "surfaced" and summary["surfaced_part"]
    assert f"ended by surfaced ({summary['surfaced_part']} reached the surface) at " in res.output


# ----------------------------------------------------------------- the plant is not the plan (--actual)
def test_actual_changes_the_plant_not_the_plan_and_is_recorded(runner, tmp_path, monkeypatch):
    """The controller designed on the plan meets a pontoon 1 % heavier: it settles back on the
    seabed where the planned one rises; the summary, the manifest and the default folder say so."""
    path = _short_file(tmp_path, duration=160.0)
    monkeypatch.chdir(tmp_path)
    plan = runner.invoke(main, ["run", str(path), "--no-figures"])
    heavy = runner.invoke(main, ["run", str(path), "--no-figures", "--actual", "vessel.mass_kg=9413.2"])
    assert plan.exit_code == 0 and heavy.exit_code == 0, heavy.output
    assert "plant differs from the plan: vessel.mass_kg = 9413.2 (plan 9320.0)" in heavy.output
    assert "plant differs" not in plan.output
    folders = sorted(p.name for p in (tmp_path / "results").iterdir())
    assert folders[0] == "case-paper-supervisor"
    assert folders[1].startswith("case-paper-supervisor-actual-")
    ran = {name: json.loads((tmp_path / "results" / name / "summary.json").read_text()) for name in folders}
    planned, actual = ran[folders[0]], ran[folders[1]]
    assert planned["termination_reason"] == "end_time" and "actual" not in planned
    assert actual["termination_reason"] == "resettled" and actual["actual"] == {"vessel.mass_kg": 9413.2}
    assert actual["required_lift_force_n"] > planned["required_lift_force_n"]  # the plant's own weight
    manifest = json.loads((tmp_path / "results" / folders[1] / "manifest.json").read_text())
    assert manifest["actual"] == {"vessel.mass_kg": 9413.2}
    assert json.loads((tmp_path / "results" / folders[0] / "manifest.json").read_text())["actual"] == {}
    # scenario.toml is the plan the controller was designed on
    assert "mass_kg = 9320.0" in (tmp_path / "results" / folders[1] / "scenario.toml").read_text()


@pytest.mark.parametrize(("actual", "message"), [
    ("vessel.mass_kgg=9400", "--actual vessel.mass_kgg: unknown key; did you mean 'mass_kg'?"),
    ("physical.valves.diameter_m=0.2", "--actual physical.valves.diameter_m: a paper-mode run does not read it"),
    ("vessel.mass_kg=nan", "--actual vessel.mass_kg: must be a finite number (got nan)"),
    ("vessel.mass_kg=inf", "--actual vessel.mass_kg: must be a finite number (got inf)"),
    ("controller.smc.eta_m_s=0.1", "--actual controller.smc.eta_m_s: not a property of the plant"),
    ("vessel.mass_kg", "--actual vessel.mass_kg: expected FIELD=VALUE"),
], ids=["unknown", "ignored-in-mode", "nan", "inf", "controller", "no-value"])
def test_bad_actual_exits_2_with_one_line_and_writes_nothing(runner, tmp_path, monkeypatch, actual, message):
    path = _short_file(tmp_path, duration=5.0)
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(main, ["run", str(path), "--actual", actual])
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case.toml"]


def test_actual_through_the_installed_command(tmp_path):
    path = _short_file(tmp_path, duration=5.0)
    out = tmp_path / "out"
    proc = subprocess.run([_installed(), "run", str(path), "--out", str(out), "--no-figures",
                           "--actual", "vessel.mass_kg=9400", "--actual", "seabed.breakout_factor=0.4"],
                          capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    assert "plant differs from the plan: vessel.mass_kg = 9400, seabed.breakout_factor = 0.4" in proc.stdout.replace(
        " (plan 9320.0)", "").replace(" (plan 0.35)", "")
    assert json.loads((out / "manifest.json").read_text())["actual"] == {"vessel.mass_kg": 9400,
                                                                          "seabed.breakout_factor": 0.4}
