"""Results of a simulation: the :class:`Result` object and the files of one run.

:class:`Result` is what :meth:`refloat.Simulation.run` returns: the time, every state and
signal by a name with its unit suffix (:data:`SERIES`, :mod:`refloat.result.series`), one
summary row per run (:mod:`refloat.result.metrics`, a table: :mod:`refloat.result.table`), why each run ended, a pandas table,
a figure (drawn by :func:`refloat.plotting.figures.plot_result`), and :meth:`Result.save`,
which writes the files ``refloat run`` writes, with :mod:`refloat._io`'s staged output
folder and manifest.
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import math
from pathlib import Path

import numpy as np

from refloat._io import check_output_dir, save_figure, staged_output, write_manifest
from refloat.control.kinds import SUPERVISOR, readers
from refloat.control.supervisor import load_supervisor_system
from refloat.errors import RefloatError, lazy_import
from refloat.plotting import figures as plots
from refloat.result.metrics import SUMMARY_KEYS
from refloat.result.series import CSV_COLUMNS, SERIES, available, timeseries_table
from refloat.result.table import summary_table

__all__ = ["Result", "SERIES", "CSV_COLUMNS", "write_run", "timeseries_table", "SUMMARY_KEYS"]


def write_run(result, out_dir, figures=True, command=None, seed=None, option="--out", overwrite=True):
    """Write ``timeseries.csv``, ``summary.json``, ``scenario.toml``, ``figures/*.png`` and ``manifest.json``.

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
    seed : int, optional
        The run's seed, recorded in the manifest (default ``simulation.seed`` of the scenario).
    option : str
        Name of the option the folder came from, for the messages.
    overwrite : bool
        False: refuse, writing nothing, when ``out_dir`` holds files by the time the run is written
        (another process wrote a result there meanwhile); True replaces their namesakes.

    Returns
    -------
    pathlib.Path
        The output folder.
    """
    out_dir = Path(out_dir)
    with staged_output(out_dir, option, overwrite=overwrite) as stage:
        (stage / "timeseries.csv").write_text(timeseries_table(result), encoding="utf-8")
        summary = {k: result.summary[k] for k in SUMMARY_KEYS}
        summary.update({k: v for k, v in result.summary.items() if k not in summary})
        summary = {"scenario": result.scenario.name, "mode": result.scenario.mode, "controller": result.controller, **summary}
        actual = dict(getattr(result, "actual", None) or {})
        if actual:  # the plant was not the plan: which fields, at what values (scenario.toml is the plan)
            summary["actual"] = actual
        # JSON has no NaN: a value not defined for the run (an impact speed without a landing) is null
        summary = {k: None if isinstance(v, float) and not math.isfinite(v) else v for k, v in summary.items()}
        (stage / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
        (stage / "scenario.toml").write_text(result.scenario.to_toml(), encoding="utf-8")
        if figures:
            (stage / "figures").mkdir()
            sup = _supervisor_of(result)
            for name, fig in plots.paper_figures([result], supervisor=sup[0], supervisor_scales=sup[1]).items():
                save_figure(fig, stage / "figures" / f"{name}.png", dpi=120)
        plan = getattr(result, "plan", None)
        overridden = [e.message for e in plan.errors] if plan is not None else []
        write_manifest(stage, result.scenario, "lift", command, {
            "controller": result.controller,
            # run although the plan check refused it (--force / force=True), and what it refused
            "forced": bool(overridden), "plan_errors_overridden": overridden,
            "plan_warnings": [w.message for w in plan.warnings] if plan is not None else [],
            "plan_notes": [n.message for n in plan.notes] if plan is not None else [],
            # the controller was designed on scenario.toml, the plant had these fields otherwise
            "actual": actual,
            **({} if seed is None else {"seed": int(seed)})})
    return out_dir


def _supervisor_of(result):
    c = result.scenario.controller
    if result.controller not in readers(SUPERVISOR):  # the kinds that run the fuzzy supervisor
        return None, None
    settings = c.supervisor.model_copy(update={"lookup_table_points": 0})
    return load_supervisor_system(settings), (c.supervisor.depth_error_scale_m, c.supervisor.rate_scale_m_s)


def _one_run(run, i):
    """A RunResult holding run ``i`` of a batch only (every per-run array sliced to length 1)."""
    sim = run.simulation
    n = sim.n_runs
    per_run = {}
    for f in dataclasses.fields(sim):
        value = getattr(sim, f.name)
        if f.name in ("time", "state_names"):
            continue
        if isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[0] == n:
            per_run[f.name] = value[i:i + 1]
        elif isinstance(value, dict):
            per_run[f.name] = {k: (v[i:i + 1] if np.ndim(v) >= 1 and np.shape(v)[0] == n else v) for k, v in value.items()}
    return dataclasses.replace(run, simulation=dataclasses.replace(sim, **per_run), summaries=[run.summaries[i]])


_PANDAS_HINT = "pip install pandas (or pip install 'refloat[mc]')"


class Result:
    """The outcome of :meth:`refloat.Simulation.run`: one or more runs of one plan.

    Every state and signal is available by a name that ends in its unit (``depth_m``,
    ``pitch_deg``, ``ascent_rate_m_s``, ``fill_rate_m3_s``; ``docs/api.md`` gives the
    rule and the list, :attr:`names` those of this result's mode), as an attribute or by
    ``result["depth_m"]``. Per-run values drop the run axis when the result holds a single
    run, as python-control's responses do: ``result.depth_m`` has the shape of
    :attr:`time` for one run and ``(n_runs, len(time))`` for several. A run that ended
    before the end time (surfaced, resettled, resank, ...) holds its final state in the arrays;
    :meth:`to_pandas` and :meth:`save` keep its rows up to its end only.

    Parameters
    ----------
    run : refloat.simulation.RunResult
        The solver output and summaries of the batch.
    seeds : sequence of int, optional
        The seed of each run (default ``simulation.seed`` of the scenario for all).

    Attributes
    ----------
    scenario : refloat.scenario.schema.Scenario
        The scenario that was run (its mode applied).
    controller : str
        The controller kind (``supervisor``, ``smc``, ``pid``, ``uncontrolled``, or the
        name of a controller object's class).
    seeds : tuple of int
        The seed of each run.
    plan : refloat.plan.check.PlanReport or None
        The plan check; errors in it were overridden with ``force=True``.
    run_result : refloat.simulation.RunResult
        The underlying solver output (raw SI states by the model's state names).
    actual : dict
        ``{dotted path: value}`` where the plant was not the plan (``Simulation(actual=...)``);
        empty when it was.
    """

    def __init__(self, run, seeds=None):
        self.run_result = run
        self.scenario = run.scenario
        self.controller = run.controller
        self.plan = getattr(run, "plan", None)
        self.actual = dict(getattr(run, "actual", None) or {})
        n = run.simulation.n_runs
        self.seeds = tuple(int(s) for s in seeds) if seeds is not None else (int(run.scenario.simulation.seed),) * n
        if len(self.seeds) != n:
            raise ValueError(f"seeds: {len(self.seeds)} seed(s) for {n} run(s)")
        self._series = available(run)
        self._cache = {}

    # --- shape ---------------------------------------------------------------------------
    @property
    def n_runs(self):
        """Number of runs [-]."""
        return self.run_result.simulation.n_runs

    @property
    def time(self):
        """Output times, shape ``(n_out,)`` [s]."""
        return self.run_result.simulation.time

    @property
    def names(self):
        """Names of the series this result holds (the mode decides which), in a fixed order."""
        return tuple(self._series)

    def _squeeze(self, values):
        return values[0] if self.n_runs == 1 else values

    # --- series --------------------------------------------------------------------------
    def series(self, name, run=None):
        """One named series.

        Parameters
        ----------
        name : str
            A name of :attr:`names`, e.g. ``"depth_m"``.
        run : int, optional
            Index of one run; default all runs (the run axis dropped for a single run).

        Returns
        -------
        numpy.ndarray
            Shape ``(n_out,)`` for one run, ``(n_runs, n_out)`` for all; in the unit of the name's suffix.

        Raises
        ------
        KeyError
            For a name this result does not hold (the message suggests the closest).
        """
        if name not in self._series:
            close = difflib.get_close_matches(str(name), self.names, n=1)
            hint = f"did you mean '{close[0]}'?" if close else "see Result.names"
            raise KeyError(f"{name!r}: no such series in this {self.scenario.mode}-mode result; {hint}")
        if name not in self._cache:
            values = np.asarray(self._series[name][1](self.run_result), dtype=float)
            values.setflags(write=False)  # one array shared by every caller
            self._cache[name] = values
        values = self._cache[name]
        return self._squeeze(values) if run is None else values[run]

    def __getitem__(self, name):
        return self.series(name)

    def __getattr__(self, name):
        # only called when normal lookup fails: the named series, as attributes
        if name.startswith("_") or "_series" not in self.__dict__:
            raise AttributeError(name)
        if name in self._series:
            return self.series(name)
        raise AttributeError(f"'Result' object has no attribute {name!r} (its series are listed in Result.names)")

    def __dir__(self):
        return sorted(set(super().__dir__()) | set(self._series))

    def __repr__(self):
        reasons = ", ".join(sorted(set(self.run_result.simulation.termination_reason)))
        return (f"<Result {self.scenario.name!r}: {self.scenario.mode} mode, {self.controller} controller, "
                f"{self.n_runs} run(s), {self.time[-1]:g} s; ended by {reasons}>")

    # --- per-run values ------------------------------------------------------------------
    @property
    def summary(self):
        """The metrics of each run as a table, one row per run.

        Columns: :data:`refloat.result.metrics.SUMMARY_KEYS` (names with units) plus the
        mode's additions (physical mode: gas budget, surface phase, faults) and ``seed``.
        A ``pandas.DataFrame`` (index ``run``) where pandas is installed, else a numpy
        record array (:func:`refloat.result.table.summary_table`): ``summary["max_ascent_rate_m_s"]``
        is that metric for every run in both. ``summary[i]``, an integer, is run ``i``'s row as the
        dict :attr:`summaries` holds (None where a metric is undefined).
        """
        return summary_table(self.summaries)

    @property
    def summaries(self):
        """The metrics of each run as a list with one dict per run (the rows of :attr:`summary`)."""
        return [{**row, "seed": seed} for row, seed in zip(self.run_result.summaries, self.seeds)]

    @property
    def termination_reason(self):
        """Why each run ended: ``end_time`` (truncated) or a terminal event (``surfaced`` in paper
        mode; ``resettled``, ``resank`` (landed back after a broach, physical mode), ``supply_exhausted``,
        ``supply_lost``, ``diverged``); a str for a single run, else a tuple."""
        reasons = tuple(str(r) for r in self.run_result.simulation.termination_reason)
        return reasons[0] if self.n_runs == 1 else reasons

    @property
    def end_time(self):
        """Time each run ended [s]; a float for a single run, else an array."""
        return self._squeeze(np.asarray(self.run_result.simulation.end_time, dtype=float))

    # --- conversions ---------------------------------------------------------------------
    def to_pandas(self):
        """Every series as a tidy table: one row per run and output time, up to each run's end.

        Returns
        -------
        pandas.DataFrame
            Columns ``run``, ``time_s`` and :attr:`names`; the rows of one run are the
            rows of its ``timeseries.csv`` (same columns, unrounded).

        Raises
        ------
        ImportError
            When pandas is not installed (the message says how to install it).
        """
        try:
            pd = lazy_import("pandas")
        except ImportError:
            raise ImportError(f"Result.to_pandas needs pandas, which is not installed; {_PANDAS_HINT}") from None
        time = self.time
        end = np.asarray(self.run_result.simulation.end_time, dtype=float)
        frames = []
        for i in range(self.n_runs):
            keep = time <= end[i] + 1e-9
            data = {"run": np.full(int(keep.sum()), i), "time_s": time[keep]}
            data.update({name: self.series(name, i)[keep] for name in self.names})
            frames.append(pd.DataFrame(data))
        return pd.concat(frames, ignore_index=True)

    def plot(self, *names, ax=None):
        """Draw named series against time, one line per run, each run up to its end.

        Parameters
        ----------
        *names : str
            Series to draw (default ``depth_m``, ``ascent_rate_m_s``, ``pitch_deg``).
        ax : matplotlib.axes.Axes or sequence of Axes, optional
            One Axes for every name, or one Axes per name; default a new figure with one
            row per name.

        Returns
        -------
        matplotlib.figure.Figure
            The figure drawn on (a new figure is not registered with pyplot, so it needs no closing).

        Raises
        ------
        KeyError
            For a name this result does not hold.
        ValueError
            When ``ax`` is a sequence whose length differs from the number of names.
        """
        names = names or ("depth_m", "ascent_rate_m_s", "pitch_deg")
        for name in names:
            self.series(name)  # an unknown name is refused before anything is drawn
        n = self.n_runs
        return plots.plot_runs(
            self.time, np.asarray(self.run_result.simulation.end_time, dtype=float),
            {name: [self.series(name, i) for i in range(n)] for name in names},
            {name: self._series[name][0] for name in names},
            [f"run {i} (seed {self.seeds[i]})" for i in range(n)] if n > 1 else [None],
            f"{self.scenario.name}: {self.scenario.mode} mode, {self.controller} controller", ax=ax)

    def save(self, out_dir, run=0, overwrite=False, figures=True, command=None, option="out_dir"):
        """Write one run as ``refloat run`` does: ``timeseries.csv``, ``summary.json``,
        ``scenario.toml``, ``figures/*.png`` and ``manifest.json``, atomically.

        Parameters
        ----------
        out_dir : str or pathlib.Path
            Output folder (created; an existing non-empty one is refused unless ``overwrite``).
        run : int
            Which run of the result to write.
        overwrite : bool
            Replace the files of an earlier result in ``out_dir``.
        figures : bool
            Also draw the figure set ([V18] Figs. 5-7 and 9-13).
        command : str, optional
            Command line recorded in the manifest.
        option : str
            What the messages call the folder: ``out_dir`` from Python, ``--out`` from ``refloat run``.

        Returns
        -------
        pathlib.Path
            The output folder.

        Raises
        ------
        refloat.errors.RefloatError
            When ``out_dir`` cannot be written or holds an earlier result and ``overwrite``
            is False (nothing is written), or ``run`` is not a run of this result.
        """
        if isinstance(run, bool) or not isinstance(run, (int, np.integer)) or not 0 <= run < self.n_runs:
            raise RefloatError(f"run: {run!r} is not a run of this result; give an index from 0 to {self.n_runs - 1}")
        check_output_dir(out_dir, overwrite, option=option,
                         overwrite_option="overwrite=True" if option == "out_dir" else "--overwrite")
        one = self.run_result if self.n_runs == 1 else _one_run(self.run_result, int(run))
        seed = self.seeds[run]
        return write_run(one, out_dir, figures=figures, command=command,
                         seed=None if seed == self.scenario.simulation.seed else seed, option=option, overwrite=overwrite)
