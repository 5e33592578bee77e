"""Atomic file writing: write to a temporary file in the destination folder, then rename.

One implementation for every writer in refloat (results, fuzzy files and plots, Monte
Carlo chunks and tables), so that a crash or Ctrl-C never leaves a half-written file.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["atomic_write", "atomic_write_text"]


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
