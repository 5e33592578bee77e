"""Writing refloat's files: atomically, into a staged output folder, with one manifest.

One implementation for every writer in refloat (results, fuzzy files, figures, Monte
Carlo chunks and tables, every command's output folder), so that a crash or Ctrl-C never
leaves a half-written file or folder:

* :func:`atomic_write` / :func:`atomic_write_text` / :func:`save_figure`: one file, written
  to a temporary file in its folder, then renamed. The figure functions of
  :mod:`refloat.plotting` return figures; their callers save them with :func:`save_figure`.
* :func:`staged_output`: an output folder, first assembled in a hidden temporary sibling
  folder, then renamed into place (a new folder) or moved into place file by file with
  ``os.replace`` (an existing one, ``--overwrite``), the manifest last, with Ctrl-C held
  back during the move. A failure at any point leaves either the previous complete output
  or nothing. :func:`check_output_dir` / :func:`check_output_file` refuse an unusable or
  occupied location before any work.
* :func:`manifest` / :func:`write_manifest`: the one manifest schema (:data:`MANIFEST_KEYS`,
  with the SHA-256 of every file written) of every command's ``manifest.json``.
* :func:`markdown_table`: the one writer of the markdown tables of the reports.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import platform
import shutil
import signal
import sys
import tempfile
import threading
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from refloat._version import __version__
from refloat.errors import RefloatError
from refloat.scenario import scenario_hash

__all__ = ["atomic_write", "atomic_write_text", "save_figure", "check_output_dir", "check_output_file",
           "staged_output", "file_sha256", "manifest", "write_manifest", "MANIFEST_KEYS", "markdown_table"]


def _file_mode():
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


#: mkstemp creates files 0600; results get the usual permissions under the umask.
_FILE_MODE = _file_mode()


def atomic_write(path, writer):
    """Create ``path`` atomically: ``writer(tmp_path)`` fills a temporary file, then it is renamed.

    Parameters
    ----------
    path : str or pathlib.Path
        Destination file; its folder must exist.
    writer : callable
        ``writer(tmp)`` writes the complete content to the path ``tmp`` (a str).
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix or ".tmp", dir=path.parent if str(path.parent) else ".")
    os.close(fd)
    try:
        writer(tmp)
        os.chmod(tmp, _FILE_MODE)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def atomic_write_text(path, text):
    """Write UTF-8 text to ``path`` atomically (creating its folder).

    Parameters
    ----------
    path : str or pathlib.Path
        Destination.
    text : str
        Content.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)

    def write(tmp):
        with open(tmp, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)

    atomic_write(path, write)


def save_figure(figure, path, dpi=None):
    """Save a matplotlib figure to ``path`` atomically, in the format of its extension.

    Parameters
    ----------
    figure : matplotlib.figure.Figure
        The figure (any object with matplotlib's ``savefig``).
    path : str or pathlib.Path
        Destination file, e.g. ``fig.png``; its folder must exist.
    dpi : float, optional
        Resolution [dots per inch] (default: the figure's).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    path = Path(path)
    fmt = path.suffix[1:].lower() or "png"
    atomic_write(path, lambda tmp: figure.savefig(tmp, dpi=dpi if dpi is not None else "figure", format=fmt))
    return path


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


def check_output_dir(out_dir, overwrite=False, option="--out", overwrite_option="--overwrite"):
    """Refuse an output folder that cannot be written or would overwrite a result, before any work.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        The folder the user asked for (created later, on success only).
    overwrite : bool
        Accept an existing non-empty folder (its files with the same names are replaced).
    option : str
        Name of the option the folder came from, for the message.
    overwrite_option : str
        How the caller asks to replace a result, for the message (``--overwrite``, or
        ``overwrite=True`` from Python).

    Raises
    ------
    refloat.errors.RefloatError
        One line naming the user's path and the fix: the path is a file, a parent is a
        file, the nearest existing folder is not writable, or the folder holds files and
        ``overwrite`` is False.
    """
    _check_path_text(out_dir, option)
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise RefloatError(f"{option} {out_dir}: is a file, not a folder; give a folder path")
    if out_dir.is_dir():
        if not overwrite and any(out_dir.iterdir()):
            raise RefloatError(_occupied(out_dir, option, overwrite_option))
        # results are staged next to the folder and moved into it: both must take files
        _check_writable(out_dir, f"{option} {out_dir}", f"choose a writable {option} folder")
        parent = out_dir.parent
    else:
        parent = _nearest_existing(out_dir.parent)
        if not parent.is_dir():
            raise RefloatError(f"{option} {out_dir}: {parent} is a file, so the folder cannot be created; "
                               "give a path under a folder")
    _check_writable(parent, f"{option} {out_dir}", f"choose a writable {option} folder")


def _occupied(out_dir, option, overwrite_option):
    return (f"{option} {out_dir}: folder exists and is not empty; choose another {option} "
            f"or add {overwrite_option} to replace its results")


def _check_path_text(path, option):
    """Refuse a path with a control character (a line break pasted with it): legal, but never meant."""
    bad = next((ch for ch in str(path) if ord(ch) < 32 or ord(ch) == 127), None)
    if bad is not None:
        raise RefloatError(f"{option} {str(path)!r}: the path holds the control character {bad!r}; give it without "
                           "line breaks or tabs")


def _check_writable(folder, what, fix):
    """Refuse a folder nothing can be created in, naming ``what`` the user gave and the ``fix``."""
    # a real probe: access() says yes to root on read-only mounts and pseudo file systems
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".refloat-probe-", dir=folder))
    except OSError as exc:
        raise RefloatError(f"{what}: cannot write in {folder} ({exc.strerror or exc}); {fix}") from None


def check_output_file(out, overwrite=False, must_exist_parent=True, option="--out", kind="file"):
    """Refuse an output file that cannot be written or would replace a file, before any work.

    Parameters
    ----------
    out : str or pathlib.Path
        The file to write (atomically, later).
    overwrite : bool
        Accept an existing file (replaced atomically).
    must_exist_parent : bool
        Refuse a missing parent folder (a path the user gave); False lets it be created (a
        default path), checking the nearest folder that exists.
    option : str
        Name of the option, for the messages.
    kind : str
        What the file is, for the messages (``"HTML file"``).

    Raises
    ------
    refloat.errors.RefloatError
        One line naming the path and the fix.
    """
    _check_path_text(out, option)
    out = Path(out)
    if out.is_dir():
        raise RefloatError(f"{option} {out}: is a folder; give the path of the {kind} to write, e.g. {out / 'report.html'}")
    if out.exists() and not overwrite:
        raise RefloatError(f"{option} {out}: file exists; choose another {option} or add --overwrite to replace it")
    parent = out.parent
    probe = parent if must_exist_parent else _nearest_existing(parent)
    if probe.exists() and not probe.is_dir():
        raise RefloatError(f"{option} {out}: {probe} is a file, not a folder; give a path under a folder")
    if not probe.exists():
        raise RefloatError(f"{option} {out}: folder {parent} does not exist; create it first or give another {option}")
    _check_writable(probe, f"{option} {out}", f"choose a writable {option}")


class _DeferInterrupt:
    """Hold back Ctrl-C (and SIGTERM) while files are moved into place, then raise it (the output is complete)."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __enter__(self):
        self.caught = False
        self.previous = {}
        if threading.current_thread() is threading.main_thread():
            self.previous = {s: signal.signal(s, self._note) for s in self.SIGNALS}
        return self

    def _note(self, signum, frame):
        self.caught = True

    def __exit__(self, *exc):
        for s, handler in self.previous.items():
            signal.signal(s, handler)
        if self.caught and exc[0] is None:
            raise KeyboardInterrupt
        return False


@contextlib.contextmanager
def staged_output(out_dir, option="--out", overwrite=True):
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
    option : str
        Name of the option the folder came from, for the messages.
    overwrite : bool
        False: refuse (and write nothing) when ``out_dir`` holds files by the time the results
        are moved, as when another process wrote a result there while this one ran; True
        (the default) replaces its files with the same names.

    Yields
    ------
    pathlib.Path
        The staging folder.
    """
    out_dir = Path(out_dir)
    try:
        out_dir.parent.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.staging-", dir=out_dir.parent))
    except OSError as exc:
        raise RefloatError(f"{option} {out_dir}: cannot create the output folder ({exc.strerror or exc}); "
                           f"choose a writable {option} folder") from None
    try:
        try:
            yield stage
        except OSError as exc:
            raise RefloatError(f"{option} {out_dir}: writing the results failed ({exc.strerror or exc}); "
                               "check free space and permissions") from None
        try:
            with _DeferInterrupt():
                occupied = RefloatError(_occupied(out_dir, option, "overwrite=True" if option == "out_dir" else "--overwrite"))
                if not overwrite and out_dir.is_dir() and any(out_dir.iterdir()):
                    raise occupied  # checked empty before the run: another process has written there since
                if not out_dir.exists() or not overwrite:
                    os.chmod(stage, _DIR_MODE)  # mkdtemp made it private; results get the umask's permissions
                    try:
                        os.rename(stage, out_dir)  # atomic, and refused onto a folder that holds files
                    except OSError as exc:
                        if exc.errno in (errno.ENOTEMPTY, errno.EEXIST):
                            raise occupied from None
                        raise
                    return
                files = sorted(p for p in stage.rglob("*") if p.is_file())
                files.sort(key=lambda p: p.name == "manifest.json")
                for src in files:
                    dest = out_dir / src.relative_to(stage)
                    dest.parent.mkdir(parents=True, exist_ok=True)
                    os.replace(src, dest)
        except OSError as exc:
            raise RefloatError(f"{option} {out_dir}: moving the results into place failed ({exc.strerror or exc}); "
                               "check that it is a writable folder") from None
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def file_sha256(path):
    """SHA-256 of a file's bytes, as a manifest lists it (64 hexadecimal digits)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


#: Keys every ``manifest.json`` has, whatever command wrote it (:func:`manifest`); a value
#: that does not apply is null (``command`` from Python, the scenario fields of a
#: reproduction, which lists its scenarios under ``scenarios``).
MANIFEST_KEYS = ("refloat_version", "created_utc", "python", "numpy", "platform", "kind", "command",
                 "scenario_name", "scenario_hash_sha256", "mode", "seed", "files")


def manifest(scenario, files, stage, kind, command=None, extra=None):
    """Manifest dict: versions, what wrote it, scenario hash, seed, file hashes (:data:`MANIFEST_KEYS`).

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario or None
        The scenario run (None: several, which ``extra`` lists).
    files : sequence of pathlib.Path
        Files in ``stage`` to list with their SHA-256.
    stage : pathlib.Path
        Folder the paths are relative to.
    kind : str
        What wrote the folder (``lift``, ``compare``, ``faults``, ``montecarlo``, ``tune``, ...).
    command : str, optional
        The command line.
    extra : dict, optional
        More entries (controller, ...); they may replace the defaults (a run's own ``seed``).

    Returns
    -------
    dict
        JSON-serialisable manifest.
    """
    data = {
        "refloat_version": __version__,
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "platform": platform.platform(),
        "kind": kind,
        "command": command,
        "scenario_name": None if scenario is None else scenario.name,
        "scenario_hash_sha256": None if scenario is None else scenario_hash(scenario),
        "mode": None if scenario is None else scenario.mode,
        "seed": None if scenario is None else scenario.simulation.seed,
        "files": {str(Path(f).relative_to(stage)): file_sha256(f) for f in files},
    }
    if extra:
        data.update(extra)
    return data


def write_manifest(folder, scenario, kind, command=None, extra=None, files=None, allow_nan=True):
    """Write ``folder/manifest.json`` (atomically) listing the files written with their SHA-256.

    Every command's output folder ends with this call, last (inside :func:`staged_output`,
    the manifest is also moved into place last).

    Parameters
    ----------
    folder : pathlib.Path
        The (staging) folder holding the files.
    scenario, kind, command, extra
        As :func:`manifest`.
    files : sequence of pathlib.Path, optional
        The files to list (default: every file under ``folder`` but the manifest).
    allow_nan : bool
        Let a non-finite number be written as ``NaN`` (False: refuse it, strict JSON).

    Returns
    -------
    dict
        The manifest written.
    """
    folder = Path(folder)
    if files is None:
        files = sorted(p for p in folder.rglob("*") if p.is_file() and p != folder / "manifest.json")
    data = manifest(scenario, files, folder, kind, command, extra)
    atomic_write_text(folder / "manifest.json", json.dumps(data, indent=2, allow_nan=allow_nan) + "\n")
    return data


def markdown_table(header, rows, align=None):
    """Markdown text of a table: a header row, the alignment row, one line per row.

    Parameters
    ----------
    header : sequence of str
        Column titles.
    rows : iterable of sequence
        The cells of each row (already formatted; ``str()`` is applied).
    align : str, optional
        One letter per column: ``l`` (``---``), ``r`` (``---:``), ``c`` (``:-:``); default all ``l``.

    Returns
    -------
    str
        The lines joined by newlines, without a final newline.
    """
    marks = {"l": "---", "r": "---:", "c": ":-:"}
    align = align or "l" * len(header)
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(marks[a] for a in align) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)

