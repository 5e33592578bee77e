"""The building blocks of a dossier: sections, tables, figures, text and code, as plain JSON-able data.

Every value that goes into a block passes :func:`refloat.studies.risk.clean_json`: numpy numbers
become Python numbers, non-finite floats become ``None`` (a dossier is JSON, and JSON has no NaN),
so the renderer and the rerun comparison see one kind of data. The fields of each block are those
:func:`refloat.report.html.render_html` reads (format ``refloat-dossier/1``,
:mod:`refloat.report.dossier`).
"""

from __future__ import annotations

import math
import shlex
from pathlib import PurePath

import numpy as np

from refloat.studies.risk import clean_json

__all__ = ["DOSSIER_FORMAT", "MAX_POINTS", "NOISE_FLOOR", "column", "table", "figure", "text", "code", "section", "decimate",
           "put_number", "shown_command"]

#: Format tag of the dossier data (``format`` at its top level), which the renderer and a rerun check.
DOSSIER_FORMAT = "refloat-dossier/1"
#: Most points of one trace in a time-series figure [-]; longer series are decimated (extrema kept).
MAX_POINTS = 2000
#: Magnitudes below this are shown as 0, in the tables and in the figures' hover values: rounding noise
#: of a quantity that is zero (the pitch of a level, symmetric hull is 1e-15 deg), far below anything the
#: dossier measures in SI units [-].
NOISE_FLOOR = 1e-9


def column(key, label, unit="", significant=None):
    """A table column: ``key`` of the rows, ``label`` shown, ``unit`` (``""`` for none), and the
    ``significant`` figures of its numbers (None: the renderer's default)."""
    out = {"key": key, "label": label, "unit": unit}
    if significant is not None:
        out["significant"] = int(significant)
    return out


def table(ident, caption, columns, rows, status_key=None, status_column=None):
    """A table block; every row gets every declared column (``None`` where it has no value).

    Parameters
    ----------
    ident : str
        Block id (``"plan-bags"``).
    caption : str
        One line.
    columns : list of dict
        :func:`column` entries.
    rows : list of dict
        Values by column key: number, str, bool or None.
    status_key : str, optional
        Key of the rows' status words (``ok``, ``warning``, ``error``, ``safe``, ``unsafe``): a column,
        or with ``status_column`` a value of each row that is not shown.
    status_column : str, optional
        Key of the column whose cells take the status colour (default: ``status_key``'s own), so that a
        wide table need not spend a column on a word its outcome column already says.

    Returns
    -------
    dict
    """
    keys = [c["key"] for c in columns]
    if status_column is not None and status_key is None:
        raise ValueError("status_column: give the status_key whose words colour it")
    if status_column is not None and status_column not in keys:
        raise ValueError(f"status_column: '{status_column}' is not one of the columns {keys}")
    if status_key is not None and status_column is None and status_key not in keys:
        raise ValueError(f"status_key: '{status_key}' is not one of the columns {keys}")
    kept = keys + ([status_key] if status_key is not None and status_key not in keys else [])
    block = {"type": "table", "id": ident, "caption": caption, "columns": list(columns),
             "rows": [{k: clean_json(r.get(k)) for k in kept} for r in rows], "status_key": status_key}
    if status_column is not None:
        block["status_column"] = status_column
    return block


def figure(ident, caption, kind, data, interactive=True):
    """A figure block of ``kind`` (``timeseries``, ``fan``, ``bars``, ``layout``) with its data."""
    return {"type": "figure", "id": ident, "caption": caption, "kind": kind, "interactive": bool(interactive),
            "data": clean_json(data)}


def text(paragraph):
    """A paragraph of plain text."""
    return {"type": "text", "text": paragraph}


def code(ident, language, body):
    """A preformatted block (the scenario TOML)."""
    return {"type": "code", "id": ident, "language": language, "text": body}


def section(ident, title, intro, blocks=(), missing=None):
    """A dossier section; ``missing`` (why it is not computed and how to compute it) makes it not computed."""
    return {"id": ident, "title": title, "computed": missing is None, "missing": missing, "intro": intro,
            "blocks": list(blocks) if missing is None else []}


def decimate(x, ys, max_points=MAX_POINTS):
    """Indices of at most ``max_points`` samples that keep the shape and every extremum of the series.

    The samples are cut into equal buckets; each keeps its first sample and the samples of the
    least and the largest value of every series in it, and the last sample is kept. The global
    extrema are thus always kept (a limit broken by a peak stays visible).

    Parameters
    ----------
    x : numpy.ndarray
        Abscissa, shape (n,).
    ys : sequence of numpy.ndarray
        Series, each shape (n,).
    max_points : int
        Largest number of indices [-].

    Returns
    -------
    numpy.ndarray
        Sorted unique indices into ``x``.
    """
    n = len(x)
    if n <= max_points:
        return np.arange(n)
    per_bucket = 1 + 2 * len(ys)
    buckets = max(1, (max_points - 1) // per_bucket)
    edges = np.linspace(0, n, buckets + 1).astype(int)
    keep = [n - 1]
    for a, b in zip(edges[:-1], edges[1:]):
        if b <= a:
            continue
        keep.append(a)
        for y in ys:
            part = np.asarray(y[a:b], dtype=float)
            if np.isfinite(part).any():
                keep.append(a + int(np.nanargmin(part)))
                keep.append(a + int(np.nanargmax(part)))
    return np.unique(np.asarray(keep))


def put_number(numbers, key, value):
    """Add ``value`` to the flat ``numbers`` dict under ``key`` if it is a finite number (bools are not)."""
    if isinstance(value, bool) or value is None:
        return
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, int | float) and math.isfinite(value):
        numbers[key] = value


def shown_command(command):
    """The command line as a dossier shows it: ``--out`` names the file alone.

    The folder the maker wrote into (``--out /home/them/plans/lift.html``) is theirs, not part of
    what reproduces the numbers, and a reader's copy of the page lives elsewhere. None stays None.
    """
    if not command:
        return command
    try:
        words = shlex.split(command)
    except ValueError:  # unbalanced quotes: shown as recorded
        return command
    out = []
    for i, word in enumerate(words):
        if i > 0 and words[i - 1] == "--out":
            word = PurePath(word).name or word
        elif word.startswith("--out="):
            word = "--out=" + (PurePath(word[len("--out="):]).name or word[len("--out="):])
        out.append(word)
    return shlex.join(out)
