"""Reading back what :meth:`refloat.Result.save` and ``refloat run`` wrote: :func:`load_result`.

The folder holds ``timeseries.csv`` (the columns :data:`refloat.result.series.CSV_COLUMNS`
at 6 significant digits, up to the run's end), ``summary.json`` (the run's metrics, undefined
ones as null: None, as in ``Result.summaries``), ``scenario.toml`` (the plan as run) and ``manifest.json`` (kind ``lift``, the
SHA-256 of every file, the seed when it was not the scenario's). :func:`load_result`
checks the manifest's hashes, so that a result edited since refloat wrote it is refused,
and returns a :class:`SavedResult`, which reads like the single-run :class:`refloat.Result`.
"""

from __future__ import annotations

import difflib
import json
import math
from pathlib import Path

import numpy as np

from refloat._io import file_sha256
from refloat.errors import RefloatError, ScenarioError, lazy_import
from refloat.result.table import summary_table
from refloat.scenario import load_scenario

__all__ = ["SavedResult", "load_result"]

#: Keys of summary.json that say what was run rather than measure the run.
_ABOUT = ("scenario", "mode", "controller", "actual")
_FIX = "give a folder that 'refloat run' or Result.save wrote"


class SavedResult:
    """One run read back from the folder :meth:`refloat.Result.save` (``refloat run``) wrote.

    The read side of a single-run :class:`refloat.Result`: :attr:`time`, the series of
    ``timeseries.csv`` by name (``saved.depth_m``, ``saved["depth_m"]``,
    :meth:`series`), :attr:`summary`, :attr:`termination_reason`, :attr:`end_time` and
    :meth:`to_pandas`. The series are those ``timeseries.csv`` holds (not every series of
    the mode), at the 6 significant digits it was written with; the summary is exact.

    Parameters
    ----------
    path : pathlib.Path
        The result folder.
    scenario : refloat.scenario.schema.Scenario
        The plan as run (``scenario.toml``).
    manifest : dict
        ``manifest.json``.
    summary : dict
        ``summary.json``.
    table : dict
        ``{column: array}`` of ``timeseries.csv``.

    Attributes
    ----------
    path : pathlib.Path
        The folder read.
    scenario : refloat.scenario.schema.Scenario
        The plan as run.
    controller : str
        The controller kind.
    seed : int
        The run's seed.
    actual : dict
        ``{dotted path: value}`` where the plant was not the plan (empty when it was).
    manifest : dict
        ``manifest.json`` as written (version, command, hashes, plan-check messages).
    """

    n_runs = 1

    def __init__(self, path, scenario, manifest, summary, table):
        self.path = Path(path)
        self.scenario = scenario
        self.manifest = manifest
        self.controller = summary.get("controller", manifest.get("controller"))
        self.seed = int(manifest.get("seed", scenario.simulation.seed))
        self.actual = dict(summary.get("actual") or manifest.get("actual") or {})
        # a value not defined for the run (no time to target) is null in the file and None in Result.summaries
        self._summary = {k: v for k, v in summary.items() if k not in _ABOUT}
        self._time = table.pop("time_s")
        self._series = table
        for values in [self._time, *self._series.values()]:
            values.setflags(write=False)

    @property
    def time(self):
        """Output times up to the run's end, shape ``(n_out,)`` [s]."""
        return self._time

    @property
    def names(self):
        """Names of the series read (the columns of ``timeseries.csv`` after ``time_s``)."""
        return tuple(self._series)

    def series(self, name):
        """One named series, shape ``(n_out,)``, in the unit of the name's suffix.

        Parameters
        ----------
        name : str
            A name of :attr:`names`, e.g. ``"depth_m"``.

        Returns
        -------
        numpy.ndarray

        Raises
        ------
        KeyError
            For a name the file does not hold (the message suggests the closest).
        """
        if name not in self._series:
            close = difflib.get_close_matches(str(name), self.names, n=1)
            hint = f"did you mean '{close[0]}'?" if close else "see SavedResult.names (the columns of timeseries.csv)"
            raise KeyError(f"{name!r}: not in {self.path / 'timeseries.csv'}; {hint}")
        return self._series[name]

    def __getitem__(self, name):
        return self.series(name)

    def __getattr__(self, name):
        if name.startswith("_") or "_series" not in self.__dict__:
            raise AttributeError(name)
        if name in self._series:
            return self._series[name]
        raise AttributeError(f"'SavedResult' object has no attribute {name!r} (its series are listed in .names)")

    def __dir__(self):
        return sorted(set(super().__dir__()) | set(self._series))

    def __repr__(self):
        return (f"<SavedResult {self.scenario.name!r} from {str(self.path)!r}: {self.scenario.mode} mode, "
                f"{self.controller} controller, {self.end_time:g} s; ended by {self.termination_reason}>")

    @property
    def summary(self):
        """The run's metrics as a one-row table, as :attr:`refloat.Result.summary` gives them (a pandas
        DataFrame, or a numpy record array without pandas; ``summary[0]`` is the row's dict)."""
        return summary_table(self.summaries)

    @property
    def summaries(self):
        """The run's metrics as :attr:`refloat.Result.summaries` gives them: ``[{key: value, "seed": s}]``."""
        return [{**self._summary, "seed": self.seed}]

    @property
    def termination_reason(self):
        """Why the run ended (``end_time``, ``surfaced``, ``resettled``, ...)."""
        return str(self._summary["termination_reason"])

    @property
    def end_time(self):
        """Time the run ended [s]."""
        return float(self._summary.get("end_time_s", self._time[-1] if self._time.size else math.nan))

    def to_pandas(self):
        """The series as a table: columns ``run`` (0), ``time_s`` and :attr:`names`, one row per output time.

        Returns
        -------
        pandas.DataFrame

        Raises
        ------
        ImportError
            When pandas is not installed.
        """
        try:
            pd = lazy_import("pandas")
        except ImportError:
            raise ImportError("SavedResult.to_pandas needs pandas, which is not installed; "
                              "pip install 'refloat[mc]'") from None
        return pd.DataFrame({"run": np.zeros(self._time.size, dtype=int), "time_s": self._time, **self._series})


def _json(path):
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise RefloatError(f"{path}: not readable as JSON ({type(exc).__name__}); rerun the lift") from None
    if not isinstance(data, dict):
        raise RefloatError(f"{path}: not a JSON object; rerun the lift")
    return data


def _table(path):
    try:
        with open(path, encoding="utf-8") as fh:
            header = fh.readline().strip().split(",")
            values = np.genfromtxt(fh, delimiter=",", dtype=float, ndmin=2)
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise RefloatError(f"{path}: not a readable table ({type(exc).__name__}); rerun the lift") from None
    if values.size == 0:
        values = np.empty((0, len(header)))
    if values.shape[1] != len(header) or header[0] != "time_s":
        raise RefloatError(f"{path}: not the table refloat writes (time_s first, one value per column); rerun the lift")
    return {name: values[:, j].copy() for j, name in enumerate(header)}


def load_result(path):
    """Read back one run that :meth:`refloat.Result.save` or ``refloat run`` wrote.

    Parameters
    ----------
    path : str or pathlib.Path
        The result folder (``timeseries.csv``, ``summary.json``, ``scenario.toml``, ``manifest.json``).

    Returns
    -------
    SavedResult

    Raises
    ------
    refloat.errors.RefloatError
        One line naming the folder or file: not a folder, not a single-run result (another
        kind of result, a file missing), a file changed since refloat wrote it (its SHA-256
        is not the manifest's), or a file that does not parse.

    Examples
    --------
    >>> import refloat
    >>> saved = refloat.load_result("results/velayudhan2018-250m-paper-supervisor")  # doctest: +SKIP
    >>> saved.summary["max_ascent_rate_m_s"][0], saved.depth_m[-1]  # doctest: +SKIP
    """
    folder = Path(path)
    if not folder.is_dir():
        raise RefloatError(f"{folder}: not a folder; {_FIX}")
    manifest_path = folder / "manifest.json"
    if not manifest_path.is_file():
        raise RefloatError(f"{folder}: no manifest.json, so not a refloat result; {_FIX}")
    manifest = _json(manifest_path)
    kind = manifest.get("kind")
    if kind != "lift":
        raise RefloatError(f"{folder}: holds a {kind!r} result, not one run; {_FIX} (refloat report reads the others)")
    files = manifest.get("files")
    if not isinstance(files, dict):
        raise RefloatError(f"{manifest_path}: no table of files; rerun the lift")
    for name in ("timeseries.csv", "summary.json", "scenario.toml"):
        if not (folder / name).is_file():
            raise RefloatError(f"{folder / name}: missing; rerun the lift")
    for name, digest in files.items():
        f = folder / name
        if not f.is_file():
            raise RefloatError(f"{f}: listed in manifest.json but missing; rerun the lift")
        if file_sha256(f) != digest:
            raise RefloatError(f"{f}: changed since refloat wrote it (its SHA-256 is not the manifest's); rerun the lift")
    try:
        scenario = load_scenario(folder / "scenario.toml")
    except ScenarioError as exc:
        raise RefloatError(f"{folder / 'scenario.toml'}: {exc}") from None
    return SavedResult(folder, scenario, manifest, _json(folder / "summary.json"), _table(folder / "timeseries.csv"))
