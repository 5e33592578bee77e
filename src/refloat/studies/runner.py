"""Running a study: chunks on local processes or a Dask cluster, resume, progress.

Runs are simulated in **chunks** (``batch_size`` runs, one compiled
:func:`refloat.simulation.run_batch` call each) by :func:`run_chunk`, which an executor
can pickle. Finished chunks go to a store (:mod:`refloat.studies.store`): a folder, from
which a rerun of the same study resumes, or memory. At the end the chunks are collected
into a :class:`refloat.studies.result.StudyResult`; with a folder its tables, risk
summary, report and figures are saved there too (what ``refloat montecarlo`` writes).
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import math
import multiprocessing
import os
import signal
import time
from pathlib import Path

import numpy as np

from refloat.result.metrics import SUMMARY_KEYS
from refloat.models.physical.summary import SURFACE_KEYS
from refloat.plan.build import build_plan
from refloat.errors import RefloatError, lazy_import
from refloat.scenario import Scenario, load_scenario
from refloat.scenario.uncertain_faults import plan_counts
from refloat.simulation import run_batch
from refloat.studies.fault_sampling import draw_faults
from refloat.studies.plan import StudyPlan, montecarlo_plan, run_seeds
from refloat.studies.result import StudyResult
from refloat.studies.risk import risk_summary
from refloat.studies.sampling import active_table, run_plant, sample_values, sweep_design
from refloat.studies.store import MC_HINT, ChunkStore, MemoryStore, missing_ranges, require_tables

__all__ = ["run_study", "run_chunk", "open_pool", "check_memory", "bytes_per_run", "available_memory", "StudyInterrupted", "FAN_POINTS", "DEFAULT_BATCH", "FAULT_KEYS"]

logger = logging.getLogger(__name__)

#: Number of depth samples kept per run for the fan chart (at most).
FAN_POINTS = 201
#: Largest default chunk [runs]: ~5-10 s of the compiled loop on 2 cores, the latency of Ctrl-C.
DEFAULT_BATCH = 250


class StudyInterrupted(RefloatError):
    """The study was interrupted; finished chunks are kept, rerun to resume."""


#: The fault keys of a physical summary a study keeps, with their column types (F1-F8).
FAULT_KEYS = {"gas_lost_faults_kg": "float", "sensor_dropouts": "float"}


def _summary_types(summaries=()):
    """Column types of the run table: the keys of every summary, then the surface phase's and the faults' (physical mode)."""
    types = {key: "str" if key == "termination_reason" else ("bool" if key.endswith("_exceeded") else "float")
             for key in SUMMARY_KEYS}
    if summaries and "broached" in summaries[0]:
        types.update(SURFACE_KEYS)
    if summaries and "sensor_dropouts" in summaries[0]:
        types.update(FAULT_KEYS)
    return types


def run_chunk(task):
    """Simulate one chunk of a study (top-level, so that executors can pickle it).

    Parameters
    ----------
    task : dict
        ``scenario`` (JSON dict), ``overrides``, ``sample``, ``start``, ``stop``,
        ``seed``, ``controller``, ``point`` (or None), ``swept``, ``force``, and optionally
        ``plan``: the group's :class:`refloat.plan.build.Plan` (built from ``scenario`` and
        ``overrides`` when absent).

    Returns
    -------
    dict
        ``columns`` (name -> list), ``depth`` (float32 array [m], runs x FAN_POINTS at most),
        ``time`` (list [s]), ``start``, ``stop``, ``elapsed_s``.

    Raises
    ------
    RefloatError
        A user error, as a plain RefloatError (a ScenarioError does not survive pickling
        to another process).
    """
    try:
        return _run_chunk(task)
    except RefloatError as exc:
        raise RefloatError(str(exc)) from None


def _run_chunk(task):
    t0 = time.perf_counter()
    built = task.get("plan")  # the group's plan, built once by run_study (absent: built here)
    if built is not None:
        design = built.scenario
    else:
        base = Scenario.model_validate(task["scenario"])
        design = sweep_design(base, task["overrides"]) if task["overrides"] else base
        built = build_plan(design)
    start, stop = task["start"], task["stop"]
    seeds = run_seeds(task["seed"], start, stop)
    n = stop - start
    sampled, drawn = {}, {}
    table = active_table(design.uncertainty, design.mode, design, task["controller"])[0] if task["sample"] else {}
    entries = design.uncertain_faults if task["sample"] else []
    faults = [()] * n
    if entries:
        faults, drawn = draw_faults(entries, seeds, *plan_counts(design))
    if table or entries:
        sampled = sample_values(table, seeds)
        plants = [run_plant(design, {p: v[j] for p, v in sampled.items()}, run=start + j, faults=faults[j])
                  for j in range(n)]
    else:
        plants = [design] * n
    result = run_batch(built, plants, task["controller"], seeds=seeds, force=task.get("force", False))
    columns = {"run": list(range(start, stop)), "seed": seeds}
    if task["point"] is not None:
        columns["point"] = [task["point"]] * n
        for path in task["swept"]:
            columns[path] = [task["overrides"][path]] * n
    for path, vals in sampled.items():
        columns[path] = [float(v) for v in vals]
    for name, vals in drawn.items():
        columns[name] = [float(v) for v in vals]
    for key, kind in _summary_types(result.summaries).items():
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


# --- executors ---------------------------------------------------------------------------------


class _InProcess:
    """Runs tasks lazily in the calling process, one at a time (same interface)."""

    n_workers = 1

    def map_completed(self, fn, tasks):
        for task in tasks:
            yield fn(task)


class _Pool:
    def __init__(self, executor, owned, closer=None, n_workers=1):
        self.executor, self.owned, self.closer, self.n_workers = executor, owned, closer, n_workers
        self.closed = False

    def map_completed(self, fn, tasks):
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
        if self.closed:
            return
        self.closed = True
        if self.owned:
            if interrupted:  # do not wait for running chunks: stop the processes we started
                for proc in list(getattr(self.executor, "_processes", {}).values()):
                    proc.terminate()
            self.executor.shutdown(wait=not interrupted, cancel_futures=True)
        if self.closer is not None:
            self.closer()


def _make_executor(executor=None, scheduler=None, workers=1):
    if isinstance(executor, (_Pool, _InProcess)):  # opened already (open_pool)
        return executor
    if executor is not None:
        return _Pool(executor, owned=False)
    if scheduler:
        try:
            Client = lazy_import("distributed").Client
        except ImportError:
            raise RefloatError(f"--scheduler needs dask.distributed; {MC_HINT}") from None
        try:
            client = Client(scheduler, timeout="10s")
        except ValueError as exc:  # distributed's parse of the address: "missing port number in address ..."
            raise RefloatError(f"--scheduler {scheduler}: not a scheduler address ({exc}); give it as "
                               "tcp://HOST:PORT, e.g. tcp://127.0.0.1:8786") from None
        except (OSError, TimeoutError) as exc:
            raise RefloatError(f"--scheduler {scheduler}: cannot connect ({exc.__class__.__name__}); check the address "
                               "and that 'dask scheduler' is running") from None
        # the threads of the cluster now
        return _Pool(client.get_executor(), owned=False, closer=client.close, n_workers=max(1, sum(client.nthreads().values())))
    if workers and workers > 1:
        # not fork: once this process has run the compiled loop, its OpenMP threads make a forked
        # child abort ("fork() called from a process already using GNU OpenMP"); a forkserver
        # child starts clean and loads the loop from the disk cache
        context = multiprocessing.get_context("forkserver" if "forkserver" in multiprocessing.get_all_start_methods()
                                              else "spawn")
        return _Pool(cf.ProcessPoolExecutor(max_workers=workers, initializer=_ignore_sigint, mp_context=context),
                     owned=True, n_workers=workers)
    return _InProcess()


def open_pool(executor=None, scheduler=None, workers=1):
    """Where the chunks of a study will run, opened now: a Dask cluster is connected to here.

    ``refloat montecarlo --scheduler`` opens it before anything is written, so that an
    unreachable cluster leaves no folder behind; :func:`run_study` takes the result as its
    ``executor`` and closes it when the study ends.

    Parameters
    ----------
    executor : concurrent.futures.Executor, optional
        As :func:`run_study`'s.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``).
    workers : int
        Local worker processes when neither is given (1 = in this process).

    Returns
    -------
    object
        The pool, with ``close()``.

    Raises
    ------
    RefloatError
        ``--scheduler ADDRESS: cannot connect ...``, or dask.distributed is not installed.
    """
    return _make_executor(executor, scheduler, max(1, int(workers or 1)))


# --- memory --------------------------------------------------------------------------------------

#: Copies of the run table a study holds at once at its end: the chunks' Arrow tables, the
#: depth fan flattened and then put in run order, and the pandas frame (StoreXXX.collect).
_COPIES = 3


def bytes_per_run(plan):
    """Memory one run of ``plan`` takes when the study is collected [bytes] (an estimate from what is preallocated).

    A run is one row of the run table (8 bytes for each of its columns: the summary keys, the
    sampled inputs, the drawn faults, the swept fields) and its depth fan (``FAN_POINTS``
    float32), held :data:`_COPIES` times while the chunks are collected, plus one byte of the
    bookkeeping of which runs are done.
    """
    columns = (3 + len(plan.swept) + len(plan.active_uncertainty) + 4 * len(plan.uncertain_faults)
               + len(SUMMARY_KEYS) + len(SURFACE_KEYS) + len(FAULT_KEYS))
    return _COPIES * (8 * columns + 4 * FAN_POINTS) + 1


def available_memory():
    """Memory this process may still take [bytes]: the system's available memory, capped by the
    cgroup's limit (a container); None where neither can be read."""
    found = []
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    found.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    if not found:
        try:
            found.append(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (AttributeError, OSError, ValueError):
            pass
    try:
        with open("/sys/fs/cgroup/memory.max", encoding="ascii") as fh:
            limit = fh.read().strip()
        if limit.isdigit():
            found.append(int(limit))
    except OSError:
        pass
    return min(found) if found else None


def _size(n_bytes):
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if n_bytes >= scale:
            return f"{n_bytes / scale:.3g} {unit}"
    return f"{n_bytes / 2**10:.3g} KiB"


def check_memory(plan, available=None):
    """Refuse a study whose results cannot fit in memory, before anything is written or run.

    Parameters
    ----------
    plan : refloat.studies.plan.StudyPlan
        The study.
    available : int, optional
        Memory to fit in [bytes] (default :func:`available_memory`; unknown: no check).

    Raises
    ------
    RefloatError
        One line naming --runs (a Monte Carlo study) or the sweep's size, the memory needed and
        the largest number of runs that fits.
    """
    available = available_memory() if available is None else available
    per_run = bytes_per_run(plan)
    if available is None or plan.n_runs * per_run <= available:
        return
    fits = max(1, available // per_run)
    what = (f"--runs {plan.n_runs}" if plan.kind == "montecarlo"
            else f"--set/--runs-per-point: the sweep's {plan.n_runs} runs")
    raise RefloatError(f"{what}: the results need about {_size(plan.n_runs * per_run)} of memory (about "
                       f"{_size(per_run)} a run) but {_size(available)} is available; give at most {fits} runs, "
                       "or split the study into several with other --seed values")


# --- the study ---------------------------------------------------------------------------------


def _plan_of(study, n_runs, seed, mode, controller):
    if isinstance(study, StudyPlan):
        given = [name for name, v in (("n_runs", n_runs), ("seed", seed), ("mode", mode), ("controller", controller))
                 if v is not None]
        if given:
            raise RefloatError(f"{given[0]}: the StudyPlan already fixes it; build the plan with the value you want")
        return study
    scenario = study if isinstance(study, Scenario) else load_scenario(study)
    return montecarlo_plan(scenario, 1000 if n_runs is None else n_runs,
                           scenario.simulation.seed if seed is None else seed, mode, controller)


def _plan_for(design, built):
    """The plan of ``design``: one of ``built`` whose scenario equals it, else built now."""
    return next((p for p in built if p.scenario == design), None) or build_plan(design)


def run_study(study, n_runs=None, *, seed=None, mode=None, controller=None, out_dir=None, figures=True,
              batch_size=None, workers=1, executor=None, scheduler=None, progress=None, force=None, built=()):
    """Run (or resume) a Monte Carlo study or a sweep and return its :class:`StudyResult`.

    ``refloat montecarlo`` and ``refloat sweep`` are this function with ``out_dir``.

    Parameters
    ----------
    study : refloat.scenario.schema.Scenario, str, pathlib.Path or refloat.studies.plan.StudyPlan
        A scenario (or a packaged name or a file) whose ``[uncertainty]`` table is
        sampled, or a plan from :func:`refloat.studies.plan.montecarlo_plan` or
        :func:`refloat.studies.plan.sweep_plan`.
    n_runs : int, optional
        Number of runs (default 1000; a plan fixes its own).
    seed : int, optional
        Root seed (default ``simulation.seed`` of the scenario; a plan fixes its own).
    mode : str, optional
        ``"paper"`` or ``"physical"``, overriding the scenario's mode.
    controller : str, optional
        Controller kind overriding ``controller.type``.
    out_dir : str or pathlib.Path, optional
        Study folder: each chunk is written to ``out_dir/chunks`` as it finishes (a rerun
        of the same study resumes from them), and at the end the files of
        :meth:`StudyResult.save`. None: everything stays in memory.
    figures : bool
        With ``out_dir``: also write the PNG figures (needs matplotlib).
    batch_size : int, optional
        Runs per chunk (one compiled solver call each); default
        ``min(DEFAULT_BATCH, ceil(N / workers))`` with the local workers or the cluster's
        threads (a chunk cannot be interrupted midway). Does not change the results.
    workers : int
        Local worker processes when neither ``executor`` nor ``scheduler`` is given
        (1 = in this process).
    executor : concurrent.futures.Executor, optional
        Where chunks run (e.g. ``distributed.Client(...).get_executor()``), or a pool from
        :func:`open_pool` (closed when the study ends).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``).
    progress : callable, optional
        ``progress(runs_done, n_runs)``.
    force : bool, optional
        Run even when a design's plan check refuses it (default: the plan's ``force``,
        False for a scenario).
    built : sequence of refloat.plan.build.Plan, optional
        Plans already built (a report's); a design whose scenario equals one's runs on it instead
        of building its own.

    Returns
    -------
    StudyResult

    Raises
    ------
    RefloatError
        Bad arguments, foreign or corrupt chunk files; ``refloat.plan.check.PlanError``
        when a design's plan check refuses it and ``force`` is not set.
    StudyInterrupted
        On Ctrl-C (finished chunks stay in ``out_dir``).
    """
    require_tables()
    plan = _plan_of(study, n_runs, seed, mode, controller)
    if force is not None:
        plan.force = bool(force)
    if batch_size is not None and int(batch_size) < 1:
        raise RefloatError(f"--batch-size: must be at least 1 (got {batch_size})")
    t0 = time.perf_counter()
    check_memory(plan)
    built = [_plan_for(plan.design(gi), built) for gi in range(len(plan.groups))]  # each design's plan, once
    for group in built:  # every design's plan check, before anything is written
        group.enforce(plan.force)
    # a cluster is connected to before anything is written: an unreachable one leaves no folder behind
    pool = _make_executor(executor, scheduler) if executor is not None or scheduler else None
    try:
        store = (ChunkStore(out_dir, plan) if out_dir is not None else MemoryStore(plan)).open(plan.describe())
        done = store.done()
    except BaseException:
        if pool is not None and hasattr(pool, "close"):
            pool.close()
        raise
    reused = sum(b - a for a, b, _ in done)
    if pool is None:
        pool = _make_executor(None, None, max(1, int(workers or 1))) if reused < plan.n_runs else _InProcess()
    n_workers = max(1, int(workers or 1), pool.n_workers)
    if batch_size is None:
        # a compiled loop cannot be interrupted: Ctrl-C waits for the chunk in flight (and
        # loses it), so chunks stay near 5-10 s of work
        batch_size = min(DEFAULT_BATCH, max(1, math.ceil(plan.n_runs / n_workers)))
    scenario_json = plan.scenario.model_dump(mode="json")
    payloads = [{"scenario": scenario_json, "overrides": plan.groups[gi][2], "sample": plan.groups[gi][3], "start": a,
                 "stop": b, "seed": plan.seed, "controller": plan.controller, "point": gi if plan.kind == "sweep" else None,
                 "swept": plan.swept, "force": plan.force, "plan": built[gi]}
                for gi, a, b in missing_ranges(plan.groups, done, int(batch_size))]
    runs_done = reused
    if progress is not None:
        progress(runs_done, plan.n_runs)
    computed = 0
    interrupted = False
    try:
        for chunk in pool.map_completed(run_chunk, payloads):
            store.write(chunk)
            n = chunk["stop"] - chunk["start"]
            computed += n
            runs_done += n
            logger.info("runs %d-%d done in %.2f s", chunk["start"], chunk["stop"] - 1, chunk["elapsed_s"])
            if progress is not None:
                progress(runs_done, plan.n_runs)
    except KeyboardInterrupt:
        interrupted = True
        raise StudyInterrupted(f"interrupted after {runs_done} of {plan.n_runs} runs; rerun the same command to resume") from None
    finally:
        if hasattr(pool, "close"):
            pool.close(interrupted)
    elapsed_compute = time.perf_counter() - t0
    frame, depth, time_s = store.collect()
    risk = risk_summary(frame, plan)
    risk["timing"] = {"elapsed_s": elapsed_compute, "runs_computed": computed, "runs_reused": reused,
                      "runs_per_s": computed / elapsed_compute if computed and elapsed_compute > 0 else None}
    result = StudyResult(plan, frame, depth, time_s, risk, computed=computed, reused=reused,
                         elapsed_s=time.perf_counter() - t0)
    if out_dir is not None:
        result.save(Path(out_dir), figures=figures)  # the study folder: study.json names this study
        result.elapsed_s = time.perf_counter() - t0
    return result
