"""Monte Carlo risk studies and parameter sweeps of a lift plan.

A *study* is ``N`` runs of one scenario. Run ``i`` draws everything random from the
``i``-th child of one root ``numpy.random.SeedSequence(seed)`` -- built directly as
``SeedSequence(seed, spawn_key=(i,))``, which equals ``SeedSequence(seed).spawn(N)[i]``
-- so a run's result depends only on the scenario, the root seed and ``i``: not on the
batch size, the executor or the number of workers.

* The run's integer **seed** (column ``seed``) is
  ``SeedSequence(seed, spawn_key=(i,)).generate_state(1, numpy.uint64)[0] >> 1`` (63 bits,
  fits a signed int64 column). It is passed to :func:`refloat.simulation.run_batch` for the
  engine's own streams (sensor noise, currents) and seeds the parameter samples (see
  :mod:`refloat.scenario.uncertainty`), so ``run_batch(design, [plant_i], seeds=[seed_i])``
  reproduces row ``i`` on its own.
* Runs are simulated in **chunks** (``batch_size`` runs, one vectorised
  :func:`~refloat.simulation.run_batch` call each). The controller is designed on the nominal
  scenario; each run's plant is the nominal scenario with its sampled values.
* Every finished chunk is written at once, atomically, to
  ``DIR/chunks/chunk-<start>-<stop>.parquet`` with a metadata header holding the
  *study hash* (scenario, mode, controller, ``N``, root seed, sweep points; not the
  batch size). Starting the same study again skips the runs already on disk, whatever
  batch size wrote them, and computes only the missing ranges; a chunk file that cannot
  be read, or that belongs to another study, is reported as an error naming the file,
  never merged.
* At the end ``DIR`` holds ``runs.parquet`` and ``runs.csv`` (one row per run),
  ``risk.json``, ``report.md``, ``fan.csv`` and the figures.

Failure definitions (``risk.json``; each with a Wilson 95 % interval):

``ascent_above_limit``  ``max_ascent_rate_m_s > simulation.ascent_rate_limit_m_s``
``pitch_above_limit``   ``max_abs_pitch_deg > simulation.pitch_limit_deg``
``overshoot_over_limit`` ``overshoot_m > OVERSHOOT_LIMIT_M``: rose more than 0.5 m above
                        the target (not the surface: that is ``broached``)
``broached``            ``termination_reason == "surfaced"``: reached the surface
``no_breakout``         ``breakout_time_s`` undefined (the hull never left the seabed)
``re_landing``          ``termination_reason == "resettled"``
``supply_exhausted``    ``termination_reason == "supply_exhausted"``
``diverged``            ``termination_reason == "diverged"`` (numerical failure)
``any_failure``         any of the above

A *sweep* is the Cartesian product of ``--set path=v1,v2,...`` values. Each point is a
lift plan of its own, so the controller is designed on the point, and a point's runs
form their own chunks (points never share a batch; this also keeps ``simulation.*`` and
``mode``, which a batch must share, apart). With ``runs_per_point = 0`` every point runs
once, nominally (its uncertainty table ignored); with ``R > 0`` each point is a Monte
Carlo study of ``R`` runs. Rows are numbered globally: point ``p`` holds runs
``p*R ... p*R + R - 1``.
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import itertools
import json
import logging
import math
import re
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from refloat._io import atomic_write
from refloat.errors import RefloatError
from refloat.scenario.schema import with_mode

__all__ = [
    "StudyPlan",
    "montecarlo_plan",
    "sweep_plan",
    "parse_set",
    "run_study",
    "run_seeds",
    "wilson_interval",
    "failure_flags",
    "risk_summary",
    "StudyInterrupted",
    "OVERSHOOT_LIMIT_M",
    "FAILURES",
]

logger = logging.getLogger(__name__)

#: Rise above the target depth counted as a failure (``overshoot_over_limit``) [m].
OVERSHOOT_LIMIT_M = 0.5
#: Number of depth samples kept per run for the fan chart (at most).
FAN_POINTS = 201
#: Chunk file format version.
CHUNK_FORMAT = 1
_META_KEY = b"refloat.chunk"
_CHUNK_RE = re.compile(r"^chunk-(\d+)-(\d+)\.parquet$")
_MC_HINT = "pip install 'refloat[mc]'"

#: Failure names and their one-line definitions.
FAILURES = {
    "ascent_above_limit": "max_ascent_rate_m_s > simulation.ascent_rate_limit_m_s",
    "pitch_above_limit": "max_abs_pitch_deg > simulation.pitch_limit_deg",
    "overshoot_over_limit": f"overshoot_m > {OVERSHOOT_LIMIT_M} m (rose that far above the target)",
    "broached": "termination_reason == 'surfaced' (reached the surface)",
    "no_breakout": "breakout_time_s undefined (never left the seabed)",
    "re_landing": "termination_reason == 'resettled'",
    "supply_exhausted": "termination_reason == 'supply_exhausted'",
    "diverged": "termination_reason == 'diverged' (numerical failure)",
}


#: Default chunk size of the compiled loop: ~5-10 s of work on 2 cores, the latency of Ctrl-C.
NUMBA_DEFAULT_BATCH = 250


class StudyInterrupted(RefloatError):
    """The study was interrupted; finished chunks are kept, rerun to resume."""


def _require_tables():
    try:
        import pandas as pd
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as exc:
        raise RefloatError(f"Monte Carlo tables need pandas and pyarrow ({exc.name} is missing); {_MC_HINT}") from None
    return pd, pa, pq


# --- seeds and plans ---------------------------------------------------------------------


def run_seeds(root_seed, start, stop):
    """Integer seeds of runs ``start ... stop-1`` of a study with ``root_seed``.

    Parameters
    ----------
    root_seed : int
        Root seed of the study (>= 0).
    start, stop : int
        Run range.

    Returns
    -------
    list of int
        ``SeedSequence(root_seed, spawn_key=(i,)).generate_state(1, uint64)[0] >> 1``.
    """
    return [int(np.random.SeedSequence(root_seed, spawn_key=(i,)).generate_state(1, np.uint64)[0] >> np.uint64(1)) for i in range(start, stop)]


@dataclass
class StudyPlan:
    """What a study runs (everything that determines its results).

    Attributes
    ----------
    kind : str
        ``"montecarlo"`` or ``"sweep"``.
    scenario : refloat.scenario.schema.Scenario
        Base scenario (mode already applied).
    n_runs : int
        Total number of runs.
    seed : int
        Root seed.
    controller : str or None
        Controller override.
    groups : list of tuple
        ``(start, stop, overrides, sample)``: runs ``start..stop-1`` use the base scenario
        with ``overrides`` (``{path: value}``) as design, sampling the uncertainty table
        when ``sample``.
    swept : list of str
        Swept paths (sweep only).
    """

    kind: str
    scenario: object
    n_runs: int
    seed: int
    controller: str | None = None
    groups: list = field(default_factory=list)
    swept: list = field(default_factory=list)
    # run although the plan check refuses (not in study_hash: the results do not change)
    force: bool = False
    plan_errors_overridden: list = field(default_factory=list)

    @property
    def study_hash(self):
        """SHA-256 of everything that determines the results (not the batch size)."""
        from refloat import __version__
        from refloat.scenario.schema import scenario_hash

        doc = {
            "format": CHUNK_FORMAT, "refloat": __version__, "kind": self.kind,
            "scenario": scenario_hash(self.scenario), "n_runs": self.n_runs, "seed": self.seed,
            "controller": self.controller, "groups": [[a, b, _jsonable(o), s] for a, b, o, s in self.groups],
        }
        return hashlib.sha256(json.dumps(doc, sort_keys=True, separators=(",", ":")).encode()).hexdigest()

    def describe(self):
        """Small JSON-able description (for study.json and risk.json)."""
        return {
            "kind": self.kind, "scenario": self.scenario.name, "mode": self.scenario.mode,
            "controller": self.controller or self.scenario.controller.type, "n_runs": self.n_runs,
            "seed": self.seed, "study_hash": self.study_hash, "swept": self.swept,
            "uncertain": sorted(self.active_uncertainty), "ignored_uncertain": self.ignored_uncertainty,
            "forced": bool(self.plan_errors_overridden), "plan_errors_overridden": self.plan_errors_overridden,
        }

    @property
    def samples(self):
        """True when some runs sample the uncertainty table (not a nominal sweep)."""
        return any(sample for *_, sample in self.groups)

    @property
    def active_uncertainty(self):
        """The uncertainty entries that act in this study's mode (none in a nominal sweep)."""
        from refloat.scenario.uncertainty import active_table

        if not self.samples:
            return {}
        return active_table(self.scenario.uncertainty, self.scenario.mode, self.scenario, self.controller)[0]

    @property
    def ignored_uncertainty(self):
        """Uncertain paths the mode does not read (``physical.*`` in paper mode; :mod:`refloat.models.modes`)."""
        from refloat.scenario.uncertainty import active_table

        if not self.samples:
            return []
        return active_table(self.scenario.uncertainty, self.scenario.mode, self.scenario, self.controller)[1]


def _jsonable(obj):
    return json.loads(json.dumps(obj, default=str))


def montecarlo_plan(scenario, n_runs, seed, mode=None, controller=None):
    """Plan of a Monte Carlo study.

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        Nominal scenario with its ``uncertainty`` table.
    n_runs : int
        Number of runs (>= 1).
    seed : int
        Root seed (>= 0).
    mode : str, optional
        ``"paper"`` or ``"physical"``, overriding ``scenario.mode``.
    controller : str, optional
        Controller override.

    Returns
    -------
    StudyPlan
    """
    _check_counts(n_runs, seed)
    scenario = with_mode(scenario, mode)
    return StudyPlan("montecarlo", scenario, int(n_runs), int(seed), controller, [(0, int(n_runs), {}, True)])


def _check_counts(n_runs, seed):
    if int(n_runs) < 1:
        raise RefloatError(f"--runs: must be at least 1 (got {n_runs})")
    if int(seed) < 0:
        raise RefloatError(f"--seed: must be >= 0 (got {seed})")


def _field_kind(path):
    from refloat.scenario.uncertainty import numeric_paths

    kinds = numeric_paths(include_forbidden=True)
    return kinds[path][0] if path in kinds else None


def parse_set(spec):
    """Parse one ``--set path=v1,v2,...`` into ``(path, [values])``.

    Numbers are converted to the field's type; other values are kept as strings (or
    JSON literals such as ``true``).

    Raises
    ------
    RefloatError
        For a malformed spec or an unknown path (naming the closest valid one).
    """
    from refloat.scenario.uncertainty import _all_leaf_paths

    if "=" not in spec:
        raise RefloatError(f"--set {spec}: expected path=v1,v2,... (e.g. --set bags.count=5,6,7)")
    path, _, text = spec.partition("=")
    path = path.strip()
    valid = sorted(_all_leaf_paths() - {"uncertainty"})
    if path not in valid:
        import difflib

        close = difflib.get_close_matches(path, valid, n=1, cutoff=0.6)
        hint = f"did you mean '{close[0]}'?" if close else "see 'refloat scenarios show' for the field names"
        raise RefloatError(f"--set {path}: unknown path; {hint}")
    tokens = [t.strip() for t in text.split(",") if t.strip()]
    if not tokens:
        raise RefloatError(f"--set {path}: give at least one value after '='")
    kind = _field_kind(path)
    values = []
    for tok in tokens:
        try:
            val = json.loads(tok)
        except ValueError:
            val = tok
        if kind is not None:
            try:
                val = int(tok) if kind == "int" else float(tok)
            except ValueError:
                raise RefloatError(f"--set {path}: '{tok}' is not a number") from None
        values.append(val)
    return path, values


def _set_paths(scenario, values, keep_uncertainty=True):
    from pydantic import ValidationError

    from refloat.errors import ScenarioError
    from refloat.scenario.schema import Scenario, _problems

    data = scenario.model_dump()
    if not keep_uncertainty:
        data["uncertainty"] = {}
    for path, value in values.items():
        node = data
        parts = path.split(".")
        for part in parts[:-1]:
            node = node[part]
        node[parts[-1]] = value
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        shown = ", ".join(f"{p}={v}" for p, v in values.items())
        raise ScenarioError([f"{p} (sweep point {shown})" for p in _problems(exc)], scenario.name) from None


def _refuse_ignored(paths, designs, mode, controller):
    """A swept field that no point's run reads is an error naming the mode that uses it."""
    from refloat.models.modes import ignored_reason, used_in

    for path in paths:
        reasons = [ignored_reason(path, d, mode, controller) for d in designs]
        if all(reasons):
            other = [m for m in used_in(path, designs[0], controller) if m != mode]
            fix = f"add --mode {other[0]}" if other else "sweep a field the run reads"
            raise RefloatError(f"--set {path}: {mode} mode ignores it ({reasons[0]}), so every point would give the "
                               f"same result; {fix}")


def sweep_plan(scenario, sets, runs_per_point=0, seed=0, mode=None, controller=None):
    """Plan of a parameter sweep over the Cartesian product of ``sets``.

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        Base scenario.
    sets : list of str or list of (str, list)
        ``"path=v1,v2"`` specs (or parsed pairs).
    runs_per_point : int
        0: one nominal run per point; R > 0: R Monte Carlo runs per point.
    seed : int
        Root seed.
    mode, controller : str, optional
        Overrides.

    Returns
    -------
    StudyPlan
    """
    scenario = with_mode(scenario, mode)
    pairs = [parse_set(s) if isinstance(s, str) else (s[0], list(s[1])) for s in sets]
    if not pairs:
        raise RefloatError("--set: give at least one path=v1,v2,... to sweep")
    paths = [p for p, _ in pairs]
    dup = {p for p in paths if paths.count(p) > 1}
    if dup:
        raise RefloatError(f"--set {sorted(dup)[0]}: given twice; put all its values in one --set")
    both = sorted(set(paths) & set(scenario.uncertainty)) if runs_per_point else []
    if both:
        raise RefloatError(f"--set {both[0]}: also in [uncertainty]; sweep it or sample it, not both")
    per = max(1, int(runs_per_point))
    points = [dict(zip(paths, combo)) for combo in itertools.product(*[v for _, v in pairs])]
    _check_counts(len(points) * per, seed)
    designs = [_set_paths(scenario, point) for point in points]  # validate every point before anything runs
    _refuse_ignored(paths, designs, scenario.mode, controller)
    groups = [(k * per, (k + 1) * per, point, runs_per_point > 0) for k, point in enumerate(points)]
    return StudyPlan("sweep", scenario, len(points) * per, int(seed), controller, groups, paths)


# --- the chunk task (runs in workers) -------------------------------------------------------


_FLOAT_KEYS = None


def _summary_types():
    from refloat.control.metrics import SUMMARY_KEYS

    out = {}
    for key in SUMMARY_KEYS:
        out[key] = "str" if key == "termination_reason" else ("bool" if key.endswith("_exceeded") else "float")
    return out


def run_chunk(task):
    """Simulate one chunk of a study; user errors come back as picklable RefloatError."""
    try:
        return _run_chunk(task)
    except RefloatError as exc:  # ScenarioError does not survive pickling to another process
        raise RefloatError(str(exc)) from None


def _run_chunk(task):
    """Simulate one chunk of a study (top-level so that executors can pickle it).

    Parameters
    ----------
    task : dict
        ``scenario`` (JSON dict), ``overrides``, ``sample``, ``start``, ``stop``,
        ``seed``, ``controller``, ``point`` (or None), ``swept``.

    Returns
    -------
    dict
        ``columns`` (name -> list), ``depth`` (float32 array, runs x FAN_POINTS at most),
        ``time`` (list), ``start``, ``stop``, ``elapsed_s``.
    """
    from refloat.simulation import run_batch
    from refloat.scenario.schema import Scenario
    from refloat.scenario.uncertainty import active_table, apply_values, sample_values

    t0 = time.perf_counter()
    base = Scenario.model_validate(task["scenario"])
    design = _set_paths(base, task["overrides"]) if task["overrides"] else base
    start, stop = task["start"], task["stop"]
    seeds = run_seeds(task["seed"], start, stop)
    n = stop - start
    sampled = {}
    table = active_table(design.uncertainty, design.mode, design, task["controller"])[0] if task["sample"] else {}
    if table:
        sampled = sample_values(table, seeds)
        plants = [apply_values(design, {p: v[j] for p, v in sampled.items()}, run=start + j) for j in range(n)]
    else:
        plants = [design] * n
    result = run_batch(design, plants, task["controller"], seeds=seeds, force=task.get("force", False))
    columns = {"run": list(range(start, stop)), "seed": seeds}
    if task["point"] is not None:
        columns["point"] = [task["point"]] * n
        for path in task["swept"]:
            columns[path] = [task["overrides"][path]] * n
    for path, vals in sampled.items():
        columns[path] = [float(v) for v in vals]
    for key, kind in _summary_types().items():
        vals = [s.get(key) for s in result.summaries]
        if kind == "float":
            vals = [math.nan if v is None else float(v) for v in vals]
        elif kind == "bool":
            vals = [bool(v) for v in vals]
        else:
            vals = [str(v) for v in vals]
        columns[key] = vals
    sim = result.simulation
    depth_col = list(sim.state_names).index("depth") if hasattr(sim, "state_names") else 0
    every = max(1, math.ceil((len(sim.time) - 1) / (FAN_POINTS - 1))) if len(sim.time) > 1 else 1
    depth = np.ascontiguousarray(sim.states[:, ::every, depth_col], dtype=np.float32)
    return {"columns": columns, "depth": depth, "time": [float(t) for t in sim.time[::every]],
            "start": start, "stop": stop, "elapsed_s": time.perf_counter() - t0}


def _ignore_sigint():
    signal.signal(signal.SIGINT, signal.SIG_IGN)


# --- chunk files -------------------------------------------------------------------------------


_atomic_write = atomic_write  # the one implementation, refloat._io


def _chunk_table(result, study_hash):
    pd, pa, pq = _require_tables()
    cols = dict(result["columns"])
    arrays = {k: pa.array(v) for k, v in cols.items()}
    depth = result["depth"]
    n_t = depth.shape[1] if depth.ndim == 2 else 0
    flat = pa.array(depth.reshape(-1), type=pa.float32())
    arrays["depth_m"] = pa.FixedSizeListArray.from_arrays(flat, n_t)
    meta = {"format": CHUNK_FORMAT, "study": study_hash, "start": result["start"], "stop": result["stop"], "time_s": result["time"]}
    table = pa.table(arrays)
    return table.replace_schema_metadata({_META_KEY: json.dumps(meta).encode()})


def _write_chunk(chunk_dir, result, study_hash):
    _, _, pq = _require_tables()
    table = _chunk_table(result, study_hash)
    target = Path(chunk_dir) / f"chunk-{result['start']}-{result['stop']}.parquet"
    _atomic_write(target, lambda tmp: pq.write_table(table, tmp))
    return target


def _read_chunk(path, study_hash, n_runs):
    """Read and check one chunk file; RefloatError naming the file when it is bad."""
    _, _, pq = _require_tables()
    m = _CHUNK_RE.match(path.name)
    start, stop = int(m.group(1)), int(m.group(2))
    fix = f"delete {path} to recompute runs {start}-{stop - 1}"
    try:
        table = pq.read_table(path)
    except Exception as exc:  # noqa: BLE001 - any read failure means a corrupt file
        raise RefloatError(f"{path}: corrupt chunk file ({exc.__class__.__name__}); {fix}") from None
    raw = (table.schema.metadata or {}).get(_META_KEY)
    try:
        meta = json.loads(raw) if raw else None
    except ValueError:
        meta = None
    if not isinstance(meta, dict) or "study" not in meta:
        raise RefloatError(f"{path}: not a refloat chunk file (no study header); {fix}")
    if meta["study"] != study_hash:
        raise RefloatError(
            f"{path}: chunk of a different study ({meta['study'][:12]} != {study_hash[:12]}: another scenario, seed, "
            f"--runs, mode or refloat version); remove it or use another --out"
        )
    runs = table.column("run").to_pylist() if "run" in table.column_names else None
    if (meta.get("start"), meta.get("stop")) != (start, stop) or runs != list(range(start, stop)) or stop > n_runs:
        raise RefloatError(f"{path}: chunk content does not match its name (runs {start}-{stop - 1}); {fix}")
    return table, meta


def _scan_chunks(chunk_dir, study_hash, n_runs):
    found = []
    for path in sorted(Path(chunk_dir).iterdir()):
        if path.name.startswith(".tmp-"):
            path.unlink(missing_ok=True)  # left by a killed process; never complete
            continue
        if not _CHUNK_RE.match(path.name):
            if path.suffix == ".parquet":
                raise RefloatError(f"{path}: unexpected file in the chunk folder (names are chunk-<start>-<stop>.parquet); remove it")
            continue
        table, meta = _read_chunk(path, study_hash, n_runs)
        found.append((meta["start"], meta["stop"], path))
    found.sort()
    for (a0, b0, p0), (a1, b1, p1) in itertools.pairwise(found):
        if a1 < b0:
            raise RefloatError(f"{p1}: overlaps {p0.name} (runs {a1}-{b0 - 1} twice); two studies wrote to this folder at once? remove one")
    return found


def _missing_ranges(groups, done, batch_size):
    covered = np.zeros(groups[-1][1], dtype=bool)
    for a, b, _ in done:
        covered[a:b] = True
    tasks = []
    for gi, (a, b, _, _) in enumerate(groups):
        i = a
        while i < b:
            if covered[i]:
                i += 1
                continue
            j = i
            while j < b and not covered[j] and j - i < batch_size:
                j += 1
            tasks.append((gi, i, j))
            i = j
    return tasks


# --- executors ---------------------------------------------------------------------------------


class _InProcess:
    """Runs tasks lazily in the calling process, one at a time (same interface)."""

    def map_completed(self, fn, tasks, on_partial=None):
        for task in tasks:
            yield fn(task)


class _Pool:
    def __init__(self, executor, owned, closer=None):
        self.executor, self.owned, self.closer = executor, owned, closer

    def map_completed(self, fn, tasks, on_partial=None):
        futures = [self.executor.submit(fn, t) for t in tasks]
        try:
            for fut in cf.as_completed(futures):
                try:
                    result = fut.result()
                except cf.BrokenExecutor:
                    raise RefloatError("a worker process died; the finished chunks are kept: rerun the same command to resume") from None
                yield result
        finally:
            for fut in futures:
                fut.cancel()

    def close(self, interrupted=False):
        if self.owned:
            if interrupted:  # do not wait for running chunks: stop the processes we started
                for proc in list(getattr(self.executor, "_processes", {}).values()):
                    proc.terminate()
            self.executor.shutdown(wait=not interrupted, cancel_futures=True)
        if self.closer is not None:
            self.closer()


def _make_executor(executor=None, scheduler=None, workers=1):
    if executor is not None:
        return _Pool(executor, owned=False)
    if scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise RefloatError(f"--scheduler needs dask.distributed; {_MC_HINT}") from None
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise RefloatError(f"--scheduler {scheduler}: cannot connect ({exc.__class__.__name__}); check the address and that 'dask scheduler' is running") from None
        pool = _Pool(client.get_executor(), owned=False, closer=client.close)
        pool.n_workers = max(1, sum(client.nthreads().values()))  # threads of the cluster now
        return pool
    if workers and workers > 1:
        pool = _Pool(cf.ProcessPoolExecutor(max_workers=workers, initializer=_ignore_sigint), owned=True)
        pool.n_workers = workers
        return pool
    return _InProcess()


# --- the study ---------------------------------------------------------------------------------


def run_study(plan, out_dir, batch_size=None, executor=None, scheduler=None, workers=1, progress=None, figures=True):
    """Run (or resume) a study and write its tables, risk summary, report and figures.

    Parameters
    ----------
    plan : StudyPlan
        From :func:`montecarlo_plan` or :func:`sweep_plan`.
    out_dir : str or pathlib.Path
        Output folder (created; resumed when it holds the same study).
    batch_size : int, optional
        Runs per chunk (one vectorised solver call each); default
        ``min(NUMBA_DEFAULT_BATCH, ceil(N / workers))`` with the local workers or the
        cluster's threads (a compiled chunk cannot be interrupted midway).
        Does not change the results.
    executor : concurrent.futures.Executor, optional
        Where chunks run (e.g. ``distributed.Client(...).get_executor()``).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``).
    workers : int
        Local worker processes when neither executor nor scheduler is given
        (1 = in this process).
    progress : callable, optional
        ``progress(runs_done, n_runs)``.
    figures : bool
        Write the PNG figures (needs matplotlib).

    Returns
    -------
    dict
        ``out_dir``, ``n_runs``, ``computed`` (runs simulated now), ``reused``,
        ``elapsed_s``, ``risk`` (the risk summary).

    Raises
    ------
    RefloatError
        Bad arguments, foreign or corrupt chunk files; ``refloat.control.plancheck.PlanError``
        when a design's plan check refuses it and ``plan.force`` is False.
    StudyInterrupted
        On Ctrl-C (finished chunks stay on disk).
    """
    pd, pa, pq = _require_tables()
    t0 = time.perf_counter()
    from refloat.control.plancheck import enforce_plan

    for _, _, overrides, _ in plan.groups:  # every design's plan check, before anything is written
        enforce_plan(_set_paths(plan.scenario, overrides) if overrides else plan.scenario, plan.force)
    out = Path(out_dir)
    chunk_dir = out / "chunks"
    chunk_dir.mkdir(parents=True, exist_ok=True)
    study_hash = plan.study_hash
    _write_json_atomic(out / "study.json", plan.describe(), keep_if_same=True)
    done = _scan_chunks(chunk_dir, study_hash, plan.n_runs)
    if batch_size is not None and int(batch_size) < 1:
        raise RefloatError(f"--batch-size: must be at least 1 (got {batch_size})")
    reused = sum(b - a for a, b, _ in done)
    n_workers = max(1, int(workers or 1))
    pool = _make_executor(executor, scheduler, n_workers) if reused < plan.n_runs else _InProcess()
    n_workers = max(n_workers, getattr(pool, "n_workers", 1))
    if batch_size is None:
        # a compiled loop cannot be interrupted: Ctrl-C waits for the chunk in flight (and
        # loses it), so chunks stay near 5-10 s of work
        batch_size = min(NUMBA_DEFAULT_BATCH, max(1, math.ceil(plan.n_runs / n_workers)))
    tasks = _missing_ranges(plan.groups, done, int(batch_size))
    scenario_json = plan.scenario.model_dump(mode="json")
    payloads = []
    for gi, a, b in tasks:
        _, _, overrides, sample = plan.groups[gi]
        payloads.append({
            "scenario": scenario_json, "overrides": overrides, "sample": sample, "start": a, "stop": b,
            "seed": plan.seed, "controller": plan.controller, "point": gi if plan.kind == "sweep" else None,
            "swept": plan.swept, "force": plan.force,
        })
    runs_done = reused
    if progress is not None:
        progress(runs_done, plan.n_runs)
    computed = 0
    interrupted = False
    try:
        for result in pool.map_completed(run_chunk, payloads):
            _write_chunk(chunk_dir, result, study_hash)
            n = result["stop"] - result["start"]
            computed += n
            runs_done += n
            logger.info("runs %d-%d done in %.2f s", result["start"], result["stop"] - 1, result["elapsed_s"])
            if progress is not None:
                progress(runs_done, plan.n_runs)
    except KeyboardInterrupt:
        interrupted = True
        raise StudyInterrupted(f"interrupted after {runs_done} of {plan.n_runs} runs; rerun the same command to resume") from None
    finally:
        if hasattr(pool, "close"):
            pool.close(interrupted)
    elapsed_compute = time.perf_counter() - t0
    frame, depth, time_s = _collect(chunk_dir, study_hash, plan.n_runs)
    risk = risk_summary(frame, plan)
    risk["timing"] = {"elapsed_s": elapsed_compute, "runs_computed": computed, "runs_reused": reused,
                      "runs_per_s": computed / elapsed_compute if computed and elapsed_compute > 0 else None}
    _write_outputs(out, frame, depth, time_s, risk, plan, figures)
    return {"out_dir": str(out), "n_runs": plan.n_runs, "computed": computed, "reused": reused,
            "elapsed_s": time.perf_counter() - t0, "risk": risk}


def _write_json_atomic(path, doc, keep_if_same=False):
    path = Path(path)
    if keep_if_same and path.exists():
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
        except ValueError:
            old = None
        if isinstance(old, dict) and old.get("study_hash") not in (None, doc.get("study_hash")):
            raise RefloatError(
                f"{path.parent}: holds a different study ({old.get('scenario')}, {old.get('n_runs')} runs, seed "
                f"{old.get('seed')}); use another --out or remove the folder"
            )
    text = json.dumps(doc, indent=2, sort_keys=False, allow_nan=False) + "\n"
    _atomic_write(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


def _collect(chunk_dir, study_hash, n_runs):
    pd, pa, pq = _require_tables()
    found = _scan_chunks(chunk_dir, study_hash, n_runs)
    tables, time_s = [], None
    for a, b, path in found:
        table, meta = _read_chunk(path, study_hash, n_runs)
        tables.append(table)
        time_s = meta.get("time_s", time_s)
    table = pa.concat_tables(tables, promote_options="default") if tables else None
    runs = table.column("run").to_numpy() if table is not None else np.array([], dtype=int)
    if len(runs) != n_runs or len(np.unique(runs)) != n_runs:
        raise RefloatError(f"{chunk_dir}: holds {len(np.unique(runs))} distinct runs of {n_runs}; rerun the same command to complete it")
    depth_col = table.column("depth_m").combine_chunks()
    width = depth_col.type.list_size
    depth = depth_col.flatten().to_numpy(zero_copy_only=False).reshape(len(runs), width)
    frame = table.drop_columns(["depth_m"]).to_pandas()
    order = np.argsort(frame["run"].to_numpy(), kind="stable")
    frame = frame.iloc[order].reset_index(drop=True)
    return frame, depth[order], np.asarray(time_s if time_s is not None else np.arange(width), dtype=float)


# --- risk ------------------------------------------------------------------------------------------


def wilson_interval(k, n, z=1.959963984540054):
    """Wilson score interval of a binomial proportion.

    Parameters
    ----------
    k : int
        Number of failures.
    n : int
        Number of runs.
    z : float
        Normal quantile (default: 95 % two-sided).

    Returns
    -------
    tuple of float
        ``(low, high)``; ``(0, 1)`` when ``n == 0``.
    """
    if n <= 0:
        return (0.0, 1.0)
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (max(0.0, centre - half), min(1.0, centre + half))


def failure_flags(frame, scenario):
    """Boolean failure columns (see the module docstring for the definitions).

    Parameters
    ----------
    frame : pandas.DataFrame
        Run table.
    scenario : refloat.scenario.schema.Scenario
        For the limits.

    Returns
    -------
    dict of numpy.ndarray of bool
    """
    sim = scenario.simulation
    reason = frame["termination_reason"].astype(str).to_numpy()
    ascent = frame["max_ascent_rate_m_s"].to_numpy(dtype=float)
    pitch = frame["max_abs_pitch_deg"].to_numpy(dtype=float)
    overshoot = frame["overshoot_m"].to_numpy(dtype=float)
    with np.errstate(invalid="ignore"):
        flags = {
            "ascent_above_limit": ascent > sim.ascent_rate_limit_m_s,
            "pitch_above_limit": pitch > sim.pitch_limit_deg,
            "overshoot_over_limit": overshoot > OVERSHOOT_LIMIT_M,
            "broached": reason == "surfaced",
            "no_breakout": ~np.isfinite(frame["breakout_time_s"].to_numpy(dtype=float)),
            "re_landing": reason == "resettled",
            "supply_exhausted": reason == "supply_exhausted",
            "diverged": reason == "diverged",
        }
    flags["any_failure"] = np.logical_or.reduce(list(flags.values()))
    return flags


def failure_margins(frame, scenario):
    """Continuous margins (positive = safe) used for the sensitivity analysis."""
    sim = scenario.simulation
    duration = sim.duration_s
    bt = frame["breakout_time_s"].to_numpy(dtype=float)
    reason = frame["termination_reason"].astype(str).to_numpy()
    return {
        "ascent_margin_m_s": sim.ascent_rate_limit_m_s - frame["max_ascent_rate_m_s"].to_numpy(dtype=float),
        "pitch_margin_deg": sim.pitch_limit_deg - frame["max_abs_pitch_deg"].to_numpy(dtype=float),
        "overshoot_margin_m": OVERSHOOT_LIMIT_M - frame["overshoot_m"].to_numpy(dtype=float),
        "not_broached": (reason != "surfaced").astype(float),
        "breakout_margin_s": duration - np.where(np.isfinite(bt), bt, duration),
        "no_re_landing": (reason != "resettled").astype(float),
        "supply_left": (reason != "supply_exhausted").astype(float),
    }


def input_columns(frame, plan):
    """Uncertain (sampled) and swept numeric input columns that actually vary."""
    names = list(plan.swept) + sorted(plan.active_uncertainty)
    out = []
    for name in dict.fromkeys(names):
        if name in frame.columns:
            col = frame[name]
            if np.issubdtype(col.dtype, np.number) and col.nunique() > 1:
                out.append(name)
    return out


def sensitivity(frame, plan):
    """Spearman rank correlation of each varying input with each failure margin.

    Returns
    -------
    dict
        ``{input: {margin: rho or None}}`` (None where a column is constant).
    """
    from scipy.stats import spearmanr

    margins = failure_margins(frame, plan.scenario)
    out = {}
    for name in input_columns(frame, plan):
        x = frame[name].to_numpy(dtype=float)
        row = {}
        for mname, m in margins.items():
            ok = np.isfinite(x) & np.isfinite(m)
            if ok.sum() < 3 or np.ptp(m[ok]) == 0 or np.ptp(x[ok]) == 0:
                row[mname] = None
                continue
            rho = spearmanr(x[ok], m[ok]).statistic
            row[mname] = None if not np.isfinite(rho) else float(rho)
        out[name] = row
    return out


def _risk_block(frame, scenario):
    flags = failure_flags(frame, scenario)
    n = len(frame)
    block = {}
    for name, flag in flags.items():
        k = int(np.count_nonzero(flag))
        lo, hi = wilson_interval(k, n)
        block[name] = {"count": k, "probability": k / n if n else None, "wilson95": [lo, hi],
                       "definition": FAILURES.get(name, "any of the failures above")}
    return block


def risk_summary(frame, plan):
    """The ``risk.json`` document of a finished study."""
    scenario = plan.scenario
    sim = scenario.simulation
    doc = {
        "study": plan.describe(),
        "n_runs": int(len(frame)),
        "limits": {"ascent_rate_limit_m_s": sim.ascent_rate_limit_m_s, "pitch_limit_deg": sim.pitch_limit_deg,
                   "overshoot_limit_m": OVERSHOOT_LIMIT_M},
        "confidence": "Wilson score interval, 95 %",
        "failures": _risk_block(frame, scenario),
        "termination_reasons": {str(k): int(v) for k, v in frame["termination_reason"].value_counts().sort_index().items()},
        "sensitivity": sensitivity(frame, plan),
    }
    if plan.kind == "sweep":
        points = []
        for gi, (a, b, overrides, _) in enumerate(plan.groups):
            sub = frame[frame["point"] == gi]
            points.append({"point": gi, "values": _jsonable(overrides), "n_runs": int(len(sub)),
                           "failures": {k: v for k, v in _risk_block(sub, _set_paths(scenario, overrides)).items()},
                           "median": {k: _nan_none(sub[k].median()) for k in ("max_ascent_rate_m_s", "max_abs_pitch_deg", "time_to_target_s", "overshoot_m")}})
        doc["points"] = points
    return clean_json(doc)


def _nan_none(v):
    v = float(v)
    return v if math.isfinite(v) else None


def clean_json(obj):
    """JSON-able copy: numpy scalars as Python numbers, non-finite floats as None (for ``allow_nan=False``)."""
    if isinstance(obj, dict):
        return {str(k): clean_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [clean_json(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, np.generic):
        return clean_json(obj.item())
    return obj


# --- outputs ---------------------------------------------------------------------------------------


def _fan_quantiles(depth):
    if depth.size == 0:
        return np.empty((3, 0))
    return np.quantile(depth.astype(float), [0.05, 0.5, 0.95], axis=0)


def _write_outputs(out, frame, depth, time_s, risk, plan, figures):
    pd, pa, pq = _require_tables()
    _atomic_write(out / "runs.parquet", lambda tmp: frame.to_parquet(tmp, index=False))
    _atomic_write(out / "runs.csv", lambda tmp: frame.to_csv(tmp, index=False))
    q = _fan_quantiles(depth)
    fan = pd.DataFrame({"time_s": time_s, "depth_p05_m": q[0], "depth_median_m": q[1], "depth_p95_m": q[2]})
    _atomic_write(out / "fan.csv", lambda tmp: fan.to_csv(tmp, index=False))
    _write_json_atomic(out / "risk.json", risk)
    figs = {}
    if figures:
        from refloat.plotting import montecarlo as mcplots

        figs = mcplots.write_figures(out, frame, time_s, q, risk, plan)
    text = report_markdown(risk, plan, figs)
    _atomic_write(out / "report.md", lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


def _pct(x):
    return "n/a" if x is None else f"{100 * x:.2f} %"


def report_markdown(risk, plan, figures=None):
    """Markdown report of a study (failure table, termination reasons, sensitivity)."""
    st = risk["study"]
    lines = [f"# {'Monte Carlo' if plan.kind == 'montecarlo' else 'Sweep'} study: {st['scenario']}", ""]
    lines += [f"- mode: `{st['mode']}`, controller: `{st['controller']}`",
              f"- runs: {risk['n_runs']}, root seed: {st['seed']}, study hash: `{st['study_hash'][:16]}`",
              (f"- uncertain inputs: {', '.join(f'`{p}`' for p in st['uncertain']) or 'none (runs differ only in their random streams)'}"
               if plan.samples else "- nominal runs: the [uncertainty] table is not sampled")]
    if st.get("ignored_uncertain"):
        lines.append(f"- left out ({st['mode']} mode does not read them): {', '.join(f'`{p}`' for p in st['ignored_uncertain'])}")
    if st["swept"]:
        lines.append(f"- swept: {', '.join(f'`{p}`' for p in st['swept'])} ({len(plan.groups)} points)")
    timing = risk.get("timing") or {}
    if timing.get("runs_per_s"):
        lines.append(f"- computed {timing['runs_computed']} runs in {timing['elapsed_s']:.1f} s ({timing['runs_per_s']:.1f} runs/s); reused {timing['runs_reused']}")
    lim = risk["limits"]
    lines += ["", "## Probability of failure", "",
              f"Limits: ascent rate {lim['ascent_rate_limit_m_s']:g} m/s, pitch {lim['pitch_limit_deg']:g} deg, "
              f"overshoot {lim['overshoot_limit_m']:g} m above the target; broached = reached the surface. "
              "Intervals: Wilson 95 %.", "",
              "| failure | runs | probability | 95 % interval | definition |", "|---|---:|---:|---|---|"]
    for name, f in risk["failures"].items():
        lo, hi = f["wilson95"]
        lines.append(f"| {name} | {f['count']} | {_pct(f['probability'])} | {_pct(lo)} - {_pct(hi)} | {f['definition']} |")
    lines += ["", "## Termination reasons", "", "| reason | runs |", "|---|---:|"]
    lines += [f"| {k} | {v} |" for k, v in risk["termination_reasons"].items()]
    # an input whose rank correlation is undefined with every margin (constant margins) says nothing
    sens = {k: row for k, row in (risk.get("sensitivity") or {}).items() if any(v is not None for v in row.values())}
    if not sens and risk.get("sensitivity"):
        lines += ["", "## Sensitivity", "", "No input could be ranked: a rank correlation needs at least 3 runs and a margin that varies."]
    if sens:
        margins = list(next(iter(sens.values())).keys())
        lines += ["", "## Sensitivity (Spearman rank correlation with each margin; positive = safer as the input grows)", "",
                  "| input | " + " | ".join(margins) + " |", "|---|" + "---:|" * len(margins)]
        for name, row in sens.items():
            lines.append(f"| `{name}` | " + " | ".join("-" if row[m] is None else f"{row[m]:+.2f}" for m in margins) + " |")
    if plan.kind == "sweep" and risk.get("points"):
        lines += ["", "## Sweep points", "", "| point | " + " | ".join(f"`{p}`" for p in st["swept"]) +
                  " | runs | any failure | median max ascent [m/s] | median max pitch [deg] |", "|---|" + "---|" * len(st["swept"]) + "---:|---:|---:|---:|"]
        for p in risk["points"]:
            med = p["median"]
            fmt = lambda v: "n/a" if v is None else f"{v:.3f}"  # noqa: E731
            lines.append(f"| {p['point']} | " + " | ".join(str(p["values"][k]) for k in st["swept"]) +
                         f" | {p['n_runs']} | {_pct(p['failures']['any_failure']['probability'])} | {fmt(med['max_ascent_rate_m_s'])} | {fmt(med['max_abs_pitch_deg'])} |")
    if figures:
        lines += ["", "## Figures", ""]
        lines += [f"![{name}]({Path(path).name})" for name, path in figures.items()]
    lines += ["", "Files: `runs.parquet` / `runs.csv` (one row per run), `risk.json`, `fan.csv` (depth quantiles), `chunks/` (resumable parts).", ""]
    return "\n".join(lines)
