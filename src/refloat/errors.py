"""Exception classes for refloat.

Every error a user can cause subclasses :class:`RefloatError` (a ``ValueError``) and
carries a one-line message that names the offending field and says how to fix it; the
CLI prints ``str(exc)`` and exits with code 2.
"""

from __future__ import annotations

import importlib
import os
import stat

__all__ = ["RefloatError", "ScenarioError", "SimulationError", "lazy_import", "nul_byte_problem", "text_file_problem",
           "utf16_problem", "TEXT_FILE_LIMIT"]


class RefloatError(ValueError):
    """Base class of user-facing refloat errors (bad input, impossible plans)."""


class ScenarioError(RefloatError):
    """A scenario file or name is invalid.

    Parameters
    ----------
    problems : list of str
        One line per problem, each naming the field (dotted path) and the fix.
    source : str
        Where the scenario came from (file path or packaged name); empty when each
        problem already names where it came from.
    """

    def __init__(self, problems, source="scenario"):
        self.problems = list(problems)
        self.source = source
        first = self.problems[0] if self.problems else "invalid scenario"
        more = f" (and {len(self.problems) - 1} more problem(s); run 'refloat validate' to list all)" if len(self.problems) > 1 else ""
        # an empty source: the problems name their own origin (e.g. a --set option)
        super().__init__(f"{source}: {first}{more}" if source else f"{first}{more}")


class SimulationError(RefloatError):
    """A simulation could not continue (non-finite state, diverging solution)."""


def nul_byte_problem(text):
    """Where the first NUL character of ``text`` is, as a one-line problem; None when it has none.

    A NUL byte marks a binary file (or a text file saved as UTF-16) given where a text file
    belongs; a parser would report it as an invisible syntax error at that place.

    Parameters
    ----------
    text : str
        The decoded file.

    Returns
    -------
    str or None
        ``"contains a NUL byte at line L, column C: not a text file; ..."``.
    """
    at = text.find("\0")
    if at < 0:
        return None
    line = text.count("\n", 0, at) + 1
    column = at - (text.rfind("\n", 0, at) + 1) + 1
    return (f"contains a NUL byte at line {line}, column {column}: not a text file; save it as plain text "
            "(UTF-8) or give the right file")


#: The largest scenario or fuzzy file refloat reads [bytes]. Such files are a few kB (the packaged
#: scenario: 7 kB, the 49-rule supervisor: 3 kB); a file of many MB is some other file given by mistake,
#: and reading it whole would only fail later, or exhaust the memory.
TEXT_FILE_LIMIT = 10 * 2**20


def text_file_problem(path, what="scenario"):
    """Why ``path`` is not a text file refloat can read, before it is opened; None when it may be.

    A named pipe or a device (``/dev/zero``) would block or never end, a folder has no text,
    and a file beyond :data:`TEXT_FILE_LIMIT` is not a ``what`` file. A path that does not
    exist or cannot be read is left to the read, which says why.

    Parameters
    ----------
    path : str or os.PathLike
        The file the user gave.
    what : str
        What the file should be, for the message (``"scenario"``, ``"fuzzy"``).

    Returns
    -------
    str or None
        One line: ``"is a named pipe, not a regular file; ..."``, ``"is 48 MiB, ..."``.
    """
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    if stat.S_ISDIR(st.st_mode):
        return f"is a folder, not a {what} file; give the path of the file"
    if not stat.S_ISREG(st.st_mode):
        kind = ("a named pipe" if stat.S_ISFIFO(st.st_mode) else "a socket" if stat.S_ISSOCK(st.st_mode)
                else "a device")
        return f"is {kind}, not a regular file; save the {what} text to a file and give its path"
    if st.st_size > TEXT_FILE_LIMIT:
        return (f"is {st.st_size / 2**20:.0f} MiB, far more than any {what} file (at most "
                f"{TEXT_FILE_LIMIT // 2**20} MiB); check that it is the right file")
    return None


def utf16_problem(data):
    """A one-line problem when the bytes ``data`` are UTF-16 text (they start with its byte-order mark); else None.

    Windows editors save "Unicode" text as UTF-16, which refloat's text files are not: read
    as UTF-8 it is an invisible decoding error or a NUL byte after every character.
    """
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        return "is UTF-16 text (Windows 'Unicode'); save it as UTF-8 (e.g. Notepad: Save as, Encoding UTF-8)"
    return None


def lazy_import(name, needed_for=None, hint=None):
    """Import a module that a library function loads only when it runs.

    The one sanctioned lazy import (PyBaMM's ``import_optional_dependency``): an optional
    dependency of an extra (pandas, pyarrow, dask, plotly, jinja2), or a heavy core one that
    loading a scenario or ``import refloat`` must not pay for (scipy.special, matplotlib).
    Every other import stands at the top of its module, where ruff's ``PLC0415`` and
    tests/test_architecture.py see the layering.

    Parameters
    ----------
    name : str
        Dotted module name, e.g. ``"pyarrow.parquet"``.
    needed_for : str, optional
        What needs it, for the message: ``"the HTML report"``.
    hint : str, optional
        The install command of the extra that brings it: ``"pip install 'refloat[report]'"``;
        None for a core dependency, whose ImportError is raised as it is.

    Returns
    -------
    module

    Raises
    ------
    RefloatError
        ``<needed_for> needs <package> (<missing> is missing); <hint>``, when ``hint`` is given.
    """
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        if hint is None:
            raise
        missing = (exc.name or name).split(".")[0]
        raise RefloatError(f"{needed_for or name} needs {name.split('.')[0]} ({missing} is missing); {hint}") from None
