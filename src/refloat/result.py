"""Writing results atomically, with a manifest.

An output folder is first assembled in a hidden temporary sibling folder, then renamed
into place (a new folder) or moved into place file by file with ``os.replace`` (an
existing one, ``--overwrite``), the manifest last, with Ctrl-C held back during the
move. A failure at any point leaves either the previous complete output or nothing.
:func:`check_output_dir` refuses an unusable or occupied location before any work.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import os
import platform
import shutil
import sys
import tempfile
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

import refloat
from refloat._io import atomic_write_text, save_figure
from refloat.control.metrics import SUMMARY_KEYS
from refloat.scenario import scenario_hash

__all__ = ["atomic_write_text", "check_output_dir", "staged_output", "write_run", "timeseries_table", "manifest"]


def _dir_mode():
    mask = os.umask(0)
    os.umask(mask)
    return 0o777 & ~mask


_DIR_MODE = _dir_mode()


def _nearest_existing(path):
    """``path`` or its closest existing ancestor."""
    probe = path
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    return probe


def check_output_dir(out_dir, overwrite=False, option="--out"):
    """Refuse an output folder that cannot be written or would overwrite a result, before any work.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        The folder the user asked for (created later, on success only).
    overwrite : bool
        Accept an existing non-empty folder (its files with the same names are replaced).
    option : str
        Name of the option the folder came from, for the message.

    Raises
    ------
    refloat.errors.RefloatError
        One line naming the user's path and the fix: the path is a file, a parent is a
        file, the nearest existing folder is not writable, or the folder holds files and
        ``overwrite`` is False.
    """
    from refloat.errors import RefloatError

    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise RefloatError(f"{option} {out_dir}: is a file, not a folder; give a folder path")
    if out_dir.is_dir():
        if not overwrite and any(out_dir.iterdir()):
            raise RefloatError(f"{option} {out_dir}: folder exists and is not empty; choose another {option} "
                               "or add --overwrite to replace its results")
        # results are staged next to the folder and moved into it
        parent = out_dir.parent
    else:
        parent = _nearest_existing(out_dir.parent)
        if not parent.is_dir():
            raise RefloatError(f"{option} {out_dir}: {parent} is a file, so the folder cannot be created; "
                               "give a path under a folder")
    # a real probe: access() says yes to root on read-only mounts and pseudo file systems
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".refloat-probe-", dir=parent))
    except OSError as exc:
        raise RefloatError(f"{option} {out_dir}: cannot write in {parent} ({exc.strerror or exc}); "
                           f"choose a writable {option} folder") from None


class _DeferInterrupt:
    """Hold back Ctrl-C while files are moved into place, then raise it (the output is complete)."""

    def __enter__(self):
        import signal
        import threading

        self.caught = False
        self.previous = None
        if threading.current_thread() is threading.main_thread():
            self.previous = signal.signal(signal.SIGINT, self._note)
        return self

    def _note(self, signum, frame):
        self.caught = True

    def __exit__(self, *exc):
        import signal

        if self.previous is not None:
            signal.signal(signal.SIGINT, self.previous)
        if self.caught and exc[0] is None:
            raise KeyboardInterrupt
        return False


@contextlib.contextmanager
def staged_output(out_dir):
    """Context manager yielding a staging folder that replaces ``out_dir``'s files on success.

    Files written into the staging folder are moved into ``out_dir`` (created if
    needed) only when the block exits without an exception; ``manifest.json`` moves last.
    A new folder is put in place by one rename; into an existing one (``--overwrite``)
    the files move one by one with Ctrl-C held back until the last has moved. Failures
    name ``out_dir``, never the hidden staging folder.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        Final output folder.

    Yields
    ------
    pathlib.Path
        The staging folder.
    """
    from refloat.errors import RefloatError

    out_dir = Path(out_dir)
    try:
        out_dir.parent.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.staging-", dir=out_dir.parent))
    except OSError as exc:
        raise RefloatError(f"--out {out_dir}: cannot create the output folder ({exc.strerror or exc}); "
                           "choose a writable --out folder") from None
    try:
        try:
            yield stage
        except OSError as exc:
            raise RefloatError(f"--out {out_dir}: writing the results failed ({exc.strerror or exc}); "
                               "check free space and permissions") from None
        try:
            with _DeferInterrupt():
                if not out_dir.exists():
                    os.chmod(stage, _DIR_MODE)  # mkdtemp made it private; results get the umask's permissions
                    os.rename(stage, out_dir)
                    return
                files = sorted(p for p in stage.rglob("*") if p.is_file())
                files.sort(key=lambda p: p.name == "manifest.json")
                for src in files:
                    dest = out_dir / src.relative_to(stage)
                    dest.parent.mkdir(parents=True, exist_ok=True)
                    os.replace(src, dest)
        except OSError as exc:
            raise RefloatError(f"--out {out_dir}: moving the results into place failed ({exc.strerror or exc}); "
                               "check that it is a writable folder") from None
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _sha256(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def manifest(scenario, files, stage, extra=None):
    """Manifest dict: versions, scenario hash, seed, file hashes.

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        The scenario run.
    files : sequence of pathlib.Path
        Files in ``stage`` to list with their SHA-256.
    stage : pathlib.Path
        Folder the paths are relative to.
    extra : dict, optional
        More entries (command, controller, ...).

    Returns
    -------
    dict
        JSON-serialisable manifest.
    """
    data = {
        "refloat_version": refloat.__version__,
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "platform": platform.platform(),
        "scenario_name": scenario.name,
        "scenario_hash_sha256": scenario_hash(scenario),
        "mode": scenario.mode,
        "seed": scenario.simulation.seed,
        "files": {str(Path(f).relative_to(stage)): _sha256(f) for f in files},
    }
    if extra:
        data.update(extra)
    return data


#: Columns of timeseries.csv: (name, unit, function of (RunResult, run index) -> array).
def _ts_columns(result, i):
    sim = result.simulation

    def c(name):
        return sim.series(name, i)

    depth = c("depth")
    attached = c("attached")
    ascent = sim.ascent_rate(i)
    sig = sim.signals
    return [
        ("time_s", sim.time),
        ("depth_m", depth),
        ("height_above_seabed_m", result.scenario.site.water_depth_m - depth),
        ("ascent_rate_m_s", ascent),
        ("pitch_deg", np.degrees(c("theta"))),
        ("pitch_rate_deg_s", np.degrees(c("q"))),
        ("horizontal_drift_m", c("drift")),
        ("gas_volume_m3", c("volume")),
        ("attached", attached),
        ("fill_rate_m3_s", sig["fill_rate"][i]),
        ("purge_rate_m3_s", sig["purge_rate"][i]),
        ("net_flow_m3_s", sig["fill_rate"][i] - sig["purge_rate"][i]),
        ("fuzzy_u", sig["fuzzy_u"][i]),
        ("volume_demand_m3", sig["volume_demand"][i]),
        ("valve_opening", sig["valve_opening"][i]),
    ]


def timeseries_table(result, run=0):
    """CSV text of one run's time series, up to the time the run ended.

    Parameters
    ----------
    result : refloat.simulation.RunResult
        The run.
    run : int
        Index in the batch.

    Returns
    -------
    str
        CSV with a header of ``name_unit`` columns.
    """
    cols = _ts_columns(result, run)
    end = result.simulation.end_time[run]
    keep = cols[0][1] <= end + 1e-9
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow([name for name, _ in cols])
    data = np.column_stack([np.asarray(v, dtype=float)[keep] for _, v in cols])
    for row in data:
        writer.writerow([f"{v + 0.0:.6g}" for v in row])
    return buf.getvalue()


def write_run(result, out_dir, figures=True, command=None):
    """Write ``timeseries.csv``, ``summary.json``, ``figures/*.png`` and ``manifest.json``.

    Parameters
    ----------
    result : refloat.simulation.RunResult
        A single run (the first of a batch is written).
    out_dir : str or pathlib.Path
        Output folder.
    figures : bool
        Also draw the [V18] figure set.
    command : str, optional
        Command line recorded in the manifest.

    Returns
    -------
    pathlib.Path
        The output folder.
    """
    out_dir = Path(out_dir)
    with staged_output(out_dir) as stage:
        (stage / "timeseries.csv").write_text(timeseries_table(result), encoding="utf-8")
        summary = {k: result.summary[k] for k in SUMMARY_KEYS}
        summary.update({k: v for k, v in result.summary.items() if k not in summary})
        summary = {"scenario": result.scenario.name, "mode": result.scenario.mode, "controller": result.controller, **summary}
        (stage / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
        (stage / "scenario.toml").write_text(_scenario_toml(result.scenario), encoding="utf-8")
        if figures:
            from refloat.plotting import figures as plots

            (stage / "figures").mkdir()
            sup = _supervisor_of(result)
            for name, fig in plots.paper_figures([result], supervisor=sup[0], supervisor_scales=sup[1]).items():
                save_figure(fig, stage / "figures" / f"{name}.png", dpi=120)
        files = sorted(p for p in stage.rglob("*") if p.is_file())
        plan = getattr(result, "plan", None)
        overridden = [e.message for e in plan.errors] if plan is not None else []
        data = manifest(result.scenario, files, stage, {
            "controller": result.controller, "command": command,
            # run although the plan check refused it (--force / force=True), and what it refused
            "forced": bool(overridden), "plan_errors_overridden": overridden,
            "plan_warnings": [w.message for w in plan.warnings] if plan is not None else [],
            "plan_notes": [n.message for n in plan.notes] if plan is not None else []})
        (stage / "manifest.json").write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    return out_dir


def _supervisor_of(result):
    c = result.scenario.controller
    if result.controller != "supervisor":
        return None, None
    from refloat.control.supervisor import load_supervisor_system

    settings = c.supervisor.model_copy(update={"lookup_table_points": 0})
    return load_supervisor_system(settings), (c.supervisor.depth_error_scale_m, c.supervisor.rate_scale_m_s)


def _scenario_toml(scenario):
    import tomli_w

    return tomli_w.dumps(scenario.to_toml_dict())
