"""The summary table of a result: one row per run, a pandas DataFrame or a numpy record array.

pandas is an optional extra (``refloat[mc]``), so :func:`summary_table` imports it only when
called, and gives a numpy record array where pandas is not installed. Both are tables of
the same columns (``table["max_ascent_rate_m_s"]`` is that metric for every run), and both
also answer ``table[i]`` (an integer that is not a column name) with run ``i``'s row as the
exact dict the summary was built from (None where a metric is undefined, nested lists and
dicts as they are), which is how a single run's metrics were read when the summary was a
list of dicts.
"""

from __future__ import annotations

import numbers

import numpy as np

from refloat.errors import lazy_import

__all__ = ["summary_table", "SummaryRecords"]


def _is_row_key(key):
    return isinstance(key, numbers.Integral) and not isinstance(key, bool)


class SummaryRecords(np.recarray):
    """A numpy record array of the summary, one record per run; ``records[i]`` is run ``i``'s dict.

    Fields hold the numbers as float, int or bool arrays where every run has one, and the
    Python objects otherwise (None for an undefined metric, lists, dicts, strings).
    """

    def __array_finalize__(self, obj):
        self._rows = getattr(obj, "_rows", None)

    def __getitem__(self, key):
        rows = getattr(self, "_rows", None)
        if rows is not None and _is_row_key(key):
            return rows[key]
        return super().__getitem__(key)


def _column(values):
    """One field's values as the narrowest array that keeps them all as they are."""
    if all(isinstance(v, bool | np.bool_) for v in values):
        return np.array(values, dtype=bool)
    if all(isinstance(v, numbers.Integral) and not isinstance(v, bool | np.bool_) for v in values) and all(
            -2**63 <= v < 2**63 for v in values):  # a seed beyond int64 stays a Python int
        return np.array(values, dtype=np.int64)
    if all(isinstance(v, numbers.Real) and not isinstance(v, bool | np.bool_) for v in values):
        return np.array(values, dtype=float)
    out = np.empty(len(values), dtype=object)
    out[:] = values  # element by element: a list value stays one object, not a nested array
    return out


def _records(rows, keys):
    arrays = [_column([row.get(k) for row in rows]) for k in keys]
    table = np.rec.fromarrays(arrays, names=list(keys)) if keys else np.recarray((len(rows),), dtype=[])
    table = table.view(SummaryRecords)
    table._rows = tuple(rows)
    return table


_FRAME = None


def _frame_class(pd):
    """The DataFrame subclass (made once, when pandas is first needed)."""
    global _FRAME
    if _FRAME is None:

        class SummaryFrame(pd.DataFrame):
            """A pandas DataFrame of the summary, one row per run (index ``run``); ``frame[i]``,
            for an integer ``i`` that is not a column, is run ``i``'s dict."""

            _metadata = ["_rows"]

            @property
            def _constructor(self):
                # a frame derived from this one (a selection, a copy, a sum) is a plain DataFrame: its
                # rows need not be the runs any more
                return pd.DataFrame

            def __getitem__(self, key):
                rows = getattr(self, "_rows", None)
                if rows is not None and _is_row_key(key) and key not in self.columns:
                    return rows[key]
                return super().__getitem__(key)

        SummaryFrame.__module__ = __name__
        _FRAME = SummaryFrame
    return _FRAME


def summary_table(rows):
    """The summary of each run as one table.

    Parameters
    ----------
    rows : sequence of dict
        One ``{metric: value}`` per run, all with the same keys (in the order of the first).

    Returns
    -------
    pandas.DataFrame or numpy.recarray
        A DataFrame with one row per run (index ``run``) where pandas is installed, else a
        :class:`SummaryRecords`; in both, ``table[i]`` (an integer that is not a column name)
        is the dict ``rows[i]``.
    """
    rows = [dict(row) for row in rows]
    keys = list(rows[0]) if rows else []
    for row in rows[1:]:
        keys += [k for k in row if k not in keys]
    try:
        pd = lazy_import("pandas")
    except ImportError:
        return _records(rows, keys)
    cls = _frame_class(pd)
    frame = cls({k: _column([row.get(k) for row in rows]) for k in keys}, index=pd.RangeIndex(len(rows), name="run"))
    frame._rows = tuple(rows)
    return frame
