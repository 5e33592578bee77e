"""Atomic file writing: write to a temporary file in the destination folder, then rename.

One implementation for every writer in refloat (results, fuzzy files, figures, Monte
Carlo chunks and tables), so that a crash or Ctrl-C never leaves a half-written file.
The figure functions of :mod:`refloat.plotting` return figures; their callers save them
with :func:`save_figure`.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["atomic_write", "atomic_write_text", "save_figure"]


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
