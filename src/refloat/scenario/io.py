"""Reading scenarios: files and the packaged library, validation reports, hashes.

``load_scenario("velayudhan2018-250m")`` reads a packaged scenario by name (the TOML files
of ``refloat/scenario/library``); ``load_scenario("my-lift.toml")`` reads a file. Either
way the result is a validated :class:`refloat.scenario.schema.Scenario`, or a
:class:`refloat.errors.ScenarioError` with one line per problem.
"""

from __future__ import annotations

import difflib
import errno
import hashlib
import json
import logging
import re
import tomllib
from importlib import resources
from pathlib import Path

from refloat.errors import ScenarioError, nul_byte_problem, text_file_problem, utf16_problem
from refloat.physics.shape_table import full_volume
from refloat.scenario.schema import Scenario

__all__ = ["load_scenario", "list_packaged", "list_examples", "packaged_text", "validate_file", "with_mode",
           "scenario_hash"]

_LIBRARY = "library"
#: The example lifts of the checkout's examples/lifts, shipped in the package (a link to that
#: folder in the source tree, so there is one copy of each file; a wheel holds the files).
_EXAMPLES = "examples"

logger = logging.getLogger(__name__)


def _read_toml(path: Path):
    problem = text_file_problem(path)
    if problem:
        raise ScenarioError([problem], str(path))
    try:
        data = path.read_bytes()
        problem = utf16_problem(data)
        if problem:
            raise ScenarioError([problem], str(path))
        # universal newlines, as text mode reads: CRLF (Windows) and a bare CR (classic Mac OS) end a line too
        text = data.decode("utf-8").replace("\r\n", "\n").replace("\r", "\n")
    except FileNotFoundError:
        raise ScenarioError([f"file not found; give a path to a .toml file or a packaged name ({', '.join(list_packaged())})"], str(path)) from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:  # the path's links lead back to themselves: there is no file to read
            raise ScenarioError(["is a symbolic-link loop (its links lead back to themselves); point it at the "
                                 "scenario file or give the file's own path"], str(path)) from None
        raise ScenarioError([f"cannot read the file ({exc.strerror or exc.__class__.__name__}); check the path and "
                             "its permissions"], str(path)) from None
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        column = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise ScenarioError([f"cannot read the file (UnicodeDecodeError): byte 0x{data[exc.start]:02x} at line {line}, "
                             f"column {column} is not UTF-8 (Latin-1 or Windows-1252 text?); save the file as UTF-8"],
                            str(path)) from None
    text = text.removeprefix("\ufeff")  # the byte-order mark Windows editors (Notepad) write; TOML has none
    nul = nul_byte_problem(text)
    if nul:
        raise ScenarioError([nul], str(path))
    if not text.strip():
        raise ScenarioError(["the file is empty; write the scenario in it (see 'refloat scenarios show "
                             "velayudhan2018-250m' for a complete file)"], str(path))
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        # quote the line: "Cannot overwrite a value (at line 17, ...)" alone does not say which key
        at = re.search(r"at line (\d+)", str(exc))
        lines = text.splitlines()
        line = lines[int(at.group(1)) - 1] if at and 0 < int(at.group(1)) <= len(lines) else ""
        quoted = f" in '{line.strip()[:60]}'" if line else ""
        raise ScenarioError([f"malformed TOML: {exc}{quoted}{_invisible_hint(line)}; fix the syntax at that line"],
                            str(path)) from None
    if not data:
        raise ScenarioError(["holds no settings (only comments or blank lines); write the scenario in it (see "
                             "'refloat scenarios show velayudhan2018-250m' for a complete file)"], str(path))
    return data


#: Characters a pasted or word-processed file brings that look like TOML's own but are not.
_LOOKALIKES = {"\u00a0": "a no-break space (U+00A0)", "\u2007": "a figure space (U+2007)",
               "\u202f": "a narrow no-break space (U+202F)", "\u200b": "a zero-width space (U+200B)",
               "\u201c": "a typographic quote (\u201c)", "\u201d": "a typographic quote (\u201d)",
               "\u2018": "a typographic quote (\u2018)", "\u2019": "a typographic quote (\u2019)",
               "\u2212": "a minus sign (U+2212)"}


def _invisible_hint(line):
    """What in the offending line only looks like TOML: a no-break space, curly quotes, a minus sign."""
    for ch, name in _LOOKALIKES.items():
        if ch in line:
            usual = {"\u2212": "-"}.get(ch, '"' if ch in "\u201c\u201d" else "'" if ch in "\u2018\u2019" else "a space")
            return f" (the line holds {name}, which TOML does not read as {usual}; type it as {usual})"
    return ""


def list_packaged():
    """Names of the scenarios shipped with refloat (sorted).

    Returns
    -------
    list of str
    """
    folder = resources.files("refloat.scenario") / _LIBRARY
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def _example_files():
    """``{name: resource}`` of the example lifts: the folder's files and those one folder down (``mud/``)."""
    folder = resources.files("refloat.scenario") / _EXAMPLES
    if not folder.is_dir():
        return {}
    found = {}
    for entry in folder.iterdir():
        for f in (entry.iterdir() if entry.is_dir() else [entry]):
            if f.name.endswith(".toml"):
                found[f.name[:-5]] = f
    return dict(sorted(found.items()))


def list_examples():
    """Names of the example lifts shipped with refloat (sorted): ``examples/lifts`` of the source.

    Each loads by its name like a packaged scenario (``load_scenario("box-2t5-40m-sand")``);
    ``refloat scenarios --examples`` lists them. The ones of ``mud/`` are plans the plan
    check refuses, with their fixed versions.

    Returns
    -------
    list of str
    """
    return list(_example_files())


def packaged_text(name):
    """TOML text of a packaged scenario.

    Parameters
    ----------
    name : str
        One of :func:`list_packaged`.

    Returns
    -------
    str

    Raises
    ------
    refloat.errors.ScenarioError
        For an unknown name, suggesting the closest packaged one.
    """
    names = list_packaged()
    if name in names:
        return (resources.files("refloat.scenario") / _LIBRARY / f"{name}.toml").read_text(encoding="utf-8")
    examples = _example_files()
    if name in examples:
        return examples[name].read_text(encoding="utf-8")
    close = difflib.get_close_matches(name, names + list(examples), n=1)
    hint = f"did you mean '{close[0]}'?" if close else f"choose one of {', '.join(names)} (or 'refloat scenarios --examples')"
    raise ScenarioError([f"no packaged scenario named '{name}'; {hint}"], name)


def load_scenario(name_or_path, overrides=None):
    """Load a scenario from a packaged name or a TOML path.

    Parameters
    ----------
    name_or_path : str or pathlib.Path
        Packaged name (see :func:`list_packaged`, and the example lifts of
        :func:`list_examples`) or path to a ``.toml`` file. A file of that name in the
        working directory wins over a packaged scenario.
    overrides : dict, optional
        Values set on the loaded scenario by :meth:`~refloat.scenario.schema.Scenario.with_values`
        (dotted paths, or sections as nested dicts: ``{"mode": "physical"}``,
        ``{"simulation": {"duration_s": 300.0}}``).

    Returns
    -------
    refloat.scenario.schema.Scenario
        The validated scenario.

    Raises
    ------
    refloat.errors.ScenarioError
        With one line per problem, each naming the field and the fix.

    Examples
    --------
    >>> sc = load_scenario("velayudhan2018-250m")
    >>> sc.site.water_depth_m, sc.mode
    (250.0, 'paper')
    """
    text_name = str(name_or_path)
    path = Path(text_name)
    if text_name == "-" and not path.exists():
        raise ScenarioError(["a scenario cannot be read from standard input; save it to a .toml file and give its "
                             "path"], "-")
    if (text_name in list_packaged() or text_name in list_examples()) and not path.exists():
        data, source = tomllib.loads(packaged_text(text_name)), text_name
    elif path.suffix == ".toml" or path.exists() or path.is_symlink():  # a dangling link or a loop: say what it is
        data, source = _read_toml(path), str(path)
    else:
        packaged_text(text_name)  # raises with a suggestion
    scenario = Scenario.from_dict(data, source)
    _warn_default_bag_size(data, scenario, source)
    if not overrides:
        return scenario
    try:
        return scenario.with_values(overrides)
    except ScenarioError as exc:
        raise ScenarioError(exc.problems, source) from None


def _warn_default_bag_size(data, scenario, source):
    """Warn when the file leaves the bag size to the default (the [V18] pontoon's bag), naming what it takes.

    A missing size is not refused (a plan written for the pontoon's bags stays valid), but
    a salvor's "5 t bags" left out would otherwise become 1.8 m^3 bags without a word.
    """
    bags = data.get("bags") if isinstance(data.get("bags"), dict) else {}
    if "rated_lift_t" in bags:
        return
    missing = [k for k in ("diameter_m", "length_m") if k not in bags]
    if not missing:
        return
    b = scenario.bags
    if len(missing) == 2:
        logger.warning("%s: bags: no bag size given; taking the default %g m x %g m bag of the [V18] pontoon "
                       "(%.3g m^3 each); give bags.rated_lift_t (the bags' rated lift in t), or bags.diameter_m and "
                       "bags.length_m", source, b.diameter_m, b.length_m, full_volume(b.shape, b.diameter_m, b.length_m))
    else:
        logger.warning("%s: bags.%s not given; taking the default %g m of the [V18] pontoon's bag (%.3g m^3 each); "
                       "give it, or bags.rated_lift_t instead of the size", source, missing[0],
                       getattr(b, missing[0]), full_volume(b.shape, b.diameter_m, b.length_m))


def validate_file(name_or_path):
    """All problems of a scenario, as a list of one-line messages (empty when valid).

    Parameters
    ----------
    name_or_path : str or pathlib.Path

    Returns
    -------
    list of str
    """
    try:
        load_scenario(name_or_path)
    except ScenarioError as exc:
        return exc.problems
    return []


def with_mode(scenario, mode):
    """``scenario`` in ``mode``, re-validated (a problem only that mode has is reported, naming ``--mode``).

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
    mode : str or None
        ``"paper"`` or ``"physical"``; None keeps the scenario's own.

    Returns
    -------
    refloat.scenario.schema.Scenario

    Raises
    ------
    refloat.errors.ScenarioError
        One line per problem, each marked ``(with --mode MODE)``.
    """
    if mode is None or mode == scenario.mode:
        return scenario
    try:
        return scenario.with_values({"mode": mode})
    except ScenarioError as exc:
        raise ScenarioError([f"{p} (with --mode {mode})" for p in exc.problems], scenario.name) from None


def scenario_hash(scenario):
    """SHA-256 of the scenario's canonical JSON (for manifests).

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario

    Returns
    -------
    str
        64 hexadecimal digits.
    """
    canonical = json.dumps(scenario.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()
