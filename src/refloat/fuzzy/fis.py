"""Read and write MATLAB Fuzzy Logic Toolbox ``.fis`` files.

The reader accepts what MATLAB's ``readfis`` and real files in the wild contain:
CRLF or LF line endings, UTF-8 or Latin-1 text, ``%`` comment lines, a missing
``Version=`` line, spaces around ``=``, mismatched quotes (``OrMethod="max'``),
stray text before ``[System]``, lower-case section headers, blank lines anywhere,
rule indices written with decimals (``1.00``), and a ``NumRules`` that disagrees
a little with the rule lines (the rule lines win, as in ``readfis``; a warning is
logged; a larger disagreement is an error unless ``lenient=True``, see
:func:`rule_count_tolerance`).

Anything it cannot turn into a system with MATLAB semantics raises one
:class:`~refloat.fuzzy.errors.FisFormatError` naming the line: truncated files,
counts that disagree with the sections (``NumInputs``, ``NumOutputs``,
``NumMFs``, ``NumRules`` beyond the tolerance), unknown or custom
membership-function types, non-numeric parameters, rules indexing missing sets,
type-2 systems.
"""

from __future__ import annotations

import logging
import math
import re
from pathlib import Path

from refloat._io import atomic_write as atomic_write_with
from refloat.errors import nul_byte_problem, text_file_problem, utf16_problem

from .errors import FisFormatError
from .mf import MF_FUNCTIONS, MF_N_PARAMS, SUGENO_TYPES, check_params
from .system import (AGG_METHODS, AND_METHODS, IMP_METHODS, MAMDANI_DEFUZZ, OR_METHODS,
                     SUGENO_DEFUZZ, FuzzySystem, MembershipFunction, Rule, Variable)

__all__ = ["read_fis", "parse_fis", "format_fis", "write_fis", "decode_text", "plain_text", "atomic_write"]

logger = logging.getLogger(__name__)

_HEADER = re.compile(r"\[\s*(system|input\s*(\d+)|output\s*(\d+)|rules)\s*\]\s*$", re.IGNORECASE)
_KEYVAL = re.compile(r"^([A-Za-z][A-Za-z0-9_]*)\s*=\s*(.*?)\s*$")
_MF = re.compile(
    r"""^MF\s*(\d+)\s*=\s*(['"])(.*?)\2\s*:\s*['"]?([^'",\s]+)['"]?\s*,\s*\[([^\]]*)\]\s*(.*)$""",
    re.IGNORECASE)
_RULE = re.compile(r"^([^,]*),([^(]*)\(([^)]*)\)\s*:\s*(\S+)\s*$")
_DEFAULTS = {
    "mamdani": dict(AndMethod="min", OrMethod="max", ImpMethod="min", AggMethod="max",
                    DefuzzMethod="centroid"),
    "sugeno": dict(AndMethod="prod", OrMethod="probor", ImpMethod="prod", AggMethod="sum",
                   DefuzzMethod="wtaver"),
}
_SUPPORTED_MF = ", ".join(MF_FUNCTIONS)


def decode_text(data: bytes) -> str:
    """Decode file bytes as UTF-8, falling back to Latin-1 (older MATLAB on Windows)."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def plain_text(text: str, source: str) -> str:
    """``text`` without a leading byte-order mark (Windows editors write one); a NUL byte is refused, naming where it is.

    Parameters
    ----------
    text : str
        A fuzzy file's text.
    source : str
        Where it came from, for the message.

    Returns
    -------
    str

    Raises
    ------
    FisFormatError
        ``"<source>: contains a NUL byte at line L, column C: not a text file; ..."``.
    """
    text = text.removeprefix("\ufeff")
    nul = nul_byte_problem(text)
    if nul:
        raise FisFormatError(source, None, nul)
    return text


def atomic_write(path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (temporary file in the same folder, then rename)."""

    def write(tmp):
        with open(tmp, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)

    atomic_write_with(path, write)


def read_fis(path, lenient=False) -> FuzzySystem:
    """Read a MATLAB ``.fis`` file.

    Parameters
    ----------
    path : str or os.PathLike
        File to read.
    lenient : bool
        Accept a ``NumRules`` far from the number of rule lines (see
        :func:`rule_count_tolerance`) with a logged warning instead of an error.

    Returns
    -------
    FuzzySystem

    Raises
    ------
    FisFormatError
        If the file is malformed or uses a feature refloat does not support; the
        message names the file, the line and the fix.
    """
    path = Path(path)
    problem = text_file_problem(path, "fuzzy")
    if problem:
        raise FisFormatError(path.name, None, problem)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise FisFormatError(path.name, None, f"cannot read file ({exc.strerror})") from None
    problem = utf16_problem(data)
    if problem:
        raise FisFormatError(path.name, None, problem)
    return parse_fis(decode_text(data), source=path.name, lenient=lenient)


def rule_count_tolerance(num_rules: int) -> int:
    """Largest accepted difference between ``NumRules`` and the rule lines of a file [rules].

    Files in the wild are edited by hand without the count being updated: the corpus has
    45 rule lines under NumRules=44 and 42 under NumRules=54 (rules deleted), so the
    tolerance is one rule or a quarter of the stated count, whichever is larger. A file
    holding 5 of 49 stated rules is cut short, not edited, and is refused.
    ``NumRules=0`` means the count was never filled in and is not checked (a file without
    rule lines reads as ``readfis`` reads it; :func:`refloat.fuzzy.read_any` and the commands refuse it).
    """
    return max(1, num_rules // 4)


def _unquote(value: str) -> str:
    value = value.strip()
    if value[:1] in "'\"":
        value = value[1:]
    if value[-1:] in "'\"":
        value = value[:-1]
    return value


def _numbers(text: str, source: str, line: int, what: str) -> list[float]:
    tokens = [t for t in re.split(r"[\s,;]+", text.strip()) if t]
    try:
        return [float(t) for t in tokens]
    except ValueError:
        bad = next(t for t in tokens if not _is_float(t))
        raise FisFormatError(source, line, f"{what}: '{bad}' is not a number "
                                           "(write plain decimal numbers separated by spaces)") from None


def _is_float(t):
    try:
        float(t)
        return True
    except ValueError:
        return False


def _int(value: str, source: str, line: int, key: str) -> int:
    try:
        f = float(_unquote(value))
    except ValueError:
        raise FisFormatError(source, line, f"{key} must be a whole number, got '{value}'") from None
    if not math.isfinite(f) or f != int(f) or f < 0:
        raise FisFormatError(source, line, f"{key} must be a whole number >= 0, got '{value}'")
    return int(f)


def parse_fis(text: str, source: str = "<fis>", lenient: bool = False) -> FuzzySystem:
    """Parse the text of a ``.fis`` file (see :func:`read_fis`).

    Parameters
    ----------
    text : str
        The file's text.
    source : str
        Where the text came from, for the messages.
    lenient : bool
        Accept a ``NumRules`` that disagrees with the rule lines beyond a hand edit (warns).

    Returns
    -------
    FuzzySystem
    """
    text = plain_text(text, source)
    sections: list[dict] = []  # {"kind", "index", "line", "entries": [(line, text)]}
    options: dict = {}  # refloat's own settings, from a '% refloat:' comment
    current = None
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("%"):
            m = re.match(r"%\s*refloat:\s*integration=(\w+)\s+n_points=(\d+)", line)
            if m:
                options = {"integration": m.group(1), "n_points": int(m.group(2))}
            continue
        header = _HEADER.search(line)
        if header and (header.start() == 0 or current is None):
            if header.start() != 0:
                logger.warning("%s line %d: ignoring text before the section header", source, lineno)
            name = header.group(1).lower().replace(" ", "")
            kind = "input" if name.startswith("input") else "output" if name.startswith("output") else name
            index = int(header.group(2) or header.group(3) or 0)
            current = {"kind": kind, "index": index, "line": lineno, "entries": []}
            sections.append(current)
            continue
        if current is None:
            raise FisFormatError(source, lineno, f"expected '[System]' before '{line[:40]}' "
                                                 "(is this a MATLAB .fis file?)")
        current["entries"].append((lineno, line))
    last_line = max(1, len(text.splitlines()))
    if not sections or sections[0]["kind"] != "system":
        raise FisFormatError(source, 1 if not sections else sections[0]["line"],
                             "missing '[System]' section at the top of the file")
    system = sections[0]
    sys_keys = _keyvals(system, source)
    for s in sections[1:]:
        if s["kind"] == "system":
            raise FisFormatError(source, s["line"], "a second '[System]' section (one system per file)")

    def get(key, default=None):
        hit = sys_keys.get(key.lower())
        return (hit[0], _unquote(hit[1])) if hit else (None, default)

    ln, version = get("Version")
    if version and version.strip().startswith("3"):
        raise FisFormatError(source, ln, f"Version={version} is a type-2 fuzzy system, which refloat "
                                         "does not support (convert it to type-1 in MATLAB with convertToType1)")
    if "typereductionmethod" in sys_keys:
        raise FisFormatError(source, sys_keys["typereductionmethod"][0],
                             "TypeReductionMethod marks a type-2 fuzzy system, which refloat does not support")
    ln_type, fis_type = get("Type", None)
    if fis_type is None:
        raise FisFormatError(source, system["line"], "[System] has no Type= line (add Type='mamdani' or 'sugeno')")
    fis_type = fis_type.strip().lower()
    if fis_type not in ("mamdani", "sugeno"):
        raise FisFormatError(source, ln_type, f"unknown system Type '{fis_type}' (supported: mamdani, sugeno)")
    name = get("Name", Path(source).stem)[1]
    counts = {}
    for key in ("NumInputs", "NumOutputs"):
        lnk, val = get(key)
        if val is None:
            raise FisFormatError(source, system["line"], f"[System] has no {key}= line")
        counts[key] = (lnk, _int(val, source, lnk, key))
    methods = {}
    allowed = dict(AndMethod=AND_METHODS, OrMethod=OR_METHODS, ImpMethod=IMP_METHODS,
                   AggMethod=AGG_METHODS,
                   DefuzzMethod=MAMDANI_DEFUZZ if fis_type == "mamdani" else SUGENO_DEFUZZ)
    for key, default in _DEFAULTS[fis_type].items():
        lnk, val = get(key, default)
        val = val.strip()
        if val not in allowed[key]:
            raise FisFormatError(source, lnk or system["line"],
                                 f"unsupported {key} '{val}' for a {fis_type} system "
                                 f"(supported: {', '.join(allowed[key])}; custom MATLAB functions cannot be run)")
        methods[key] = val

    inputs = _variables(sections, "input", counts["NumInputs"], source, fis_type, last_line,
                        counts["NumInputs"][1])
    outputs = _variables(sections, "output", counts["NumOutputs"], source, fis_type, last_line,
                         counts["NumInputs"][1])
    rule_sections = [s for s in sections if s["kind"] == "rules"]
    if not rule_sections:
        raise FisFormatError(source, last_line, "file ends without a '[Rules]' section (truncated?)")
    rules = _rules(rule_sections[0], inputs, outputs, source, fis_type)
    ln_nr, num_rules = get("NumRules")
    stated = None if num_rules is None else _int(num_rules, source, ln_nr, "NumRules")
    if stated is not None and stated != len(rules):
        if stated and abs(stated - len(rules)) > rule_count_tolerance(stated) and not lenient:
            raise FisFormatError(source, ln_nr, f"NumRules={stated} but [Rules] holds {len(rules)} rule lines "
                                 "(truncated or damaged?); fix the file, or pass --lenient to use the rule lines")
        logger.warning("%s line %d: NumRules=%s but [Rules] holds %d rule lines; using the rule lines",
                       source, ln_nr, num_rules, len(rules))
    try:
        return FuzzySystem(name=name, kind=fis_type, inputs=inputs, outputs=outputs, rules=rules,
                           and_method=methods["AndMethod"], or_method=methods["OrMethod"],
                           imp_method=methods["ImpMethod"], agg_method=methods["AggMethod"],
                           defuzz_method=methods["DefuzzMethod"], **options)
    except FisFormatError as exc:  # semantic checks without a line: point at [System]
        raise FisFormatError(source, exc.line or system["line"], exc.problem) from None


def _keyvals(section, source):
    out = {}
    for lineno, line in section["entries"]:
        m = _KEYVAL.match(line)
        if not m:
            raise FisFormatError(source, lineno, f"expected 'Key=value' in [{section['kind'].title()}], "
                                                 f"got '{line[:60]}'")
        out.setdefault(m.group(1).lower(), (lineno, m.group(2)))
    return out


def _variables(sections, kind, count, source, fis_type, last_line, n_inputs):
    ln_count, n = count
    found = [s for s in sections if s["kind"] == kind]
    label = kind.title()
    for i, s in enumerate(found, 1):
        if s["index"] != i:  # readfis reads sections in order and ignores the number
            logger.warning("%s line %d: section [%s%d] is the %d. %s section; reading it as [%s%d]",
                           source, s["line"], label, s["index"], i, kind, label, i)
            s["index"] = i
    if len(found) != n:
        raise FisFormatError(source, ln_count, f"Num{label}s={n} but the file has {len(found)} [{label}N] "
                                            "sections (fix the count, or the file is truncated)")
    variables = []
    for s in found:
        keys, mf_lines = {}, []
        for lineno, line in s["entries"]:
            if re.match(r"^MF\s*\d+\s*=", line, re.IGNORECASE):
                mf_lines.append((lineno, line))
                continue
            m = _KEYVAL.match(line)
            if not m:
                raise FisFormatError(source, lineno, f"expected 'Key=value' or an MF line in "
                                                     f"[{label}{s['index']}], got '{line[:60]}'")
            keys.setdefault(m.group(1).lower(), (lineno, m.group(2)))
        where = f"[{label}{s['index']}]"
        if "range" not in keys:
            raise FisFormatError(source, s["line"], f"{where} has no Range=[low high] line")
        ln_r, rng = keys["range"]
        rvals = _numbers(rng.strip().strip("[]"), source, ln_r, "Range")
        # a Sugeno output's range is only used for the no-rule-fired midpoint: low == high is fine
        sugeno_out = fis_type == "sugeno" and kind == "output"
        if len(rvals) != 2 or not (rvals[0] < rvals[1] or (sugeno_out and rvals[0] == rvals[1])):
            raise FisFormatError(source, ln_r, f"Range must be [low high] with low < high, got '{rng}'")
        if "nummfs" not in keys:
            raise FisFormatError(source, s["line"], f"{where} has no NumMFs= line")
        ln_n, nm = keys["nummfs"]
        n_mfs = _int(nm, source, ln_n, "NumMFs")
        mfs = {}
        for lineno, line in mf_lines:
            m = _MF.match(line)
            if not m:
                raise FisFormatError(source, lineno, "cannot read MF line; expected MFk='name':'type',[p1 p2 ...]")
            k, mf_name, mf_type, params, rest = int(m.group(1)), m.group(3), m.group(4), m.group(5), m.group(6)
            if rest.strip():
                raise FisFormatError(source, lineno, f"extra parameter groups after the MF parameters ('{rest[:30]}'): "
                                                     "type-2 or non-MATLAB MF lines are not supported")
            mf_type_l = mf_type.lower()
            is_sugeno_out = fis_type == "sugeno" and kind == "output"
            if is_sugeno_out and mf_type_l not in SUGENO_TYPES:
                raise FisFormatError(source, lineno, f"Sugeno output MF type must be constant or linear, got '{mf_type}'")
            if not is_sugeno_out and mf_type_l not in MF_FUNCTIONS:
                hint = " (constant/linear are Sugeno output types)" if mf_type_l in SUGENO_TYPES else ""
                raise FisFormatError(source, lineno, f"unknown membership function type '{mf_type}'{hint} "
                                                     f"(supported: {_SUPPORTED_MF}; custom MATLAB MF functions cannot be run)")
            vals = _numbers(params, source, lineno, f"MF{k} parameters")
            need = n_inputs + 1 if mf_type_l == "linear" else MF_N_PARAMS[mf_type_l]
            if len(vals) > need:
                # MATLAB's MF functions read params(1:need) and ignore the rest (old
                # toolbox files pad every MF to 4 parameters)
                logger.warning("%s line %d: '%s' uses %d parameters; ignoring the extra %s",
                               source, lineno, mf_type_l, need, vals[need:])
                vals = vals[:need]
            problem = check_params(mf_type_l, vals, n_inputs)
            if problem:
                raise FisFormatError(source, lineno, problem)
            if k in mfs:
                raise FisFormatError(source, lineno, f"MF{k} is defined twice in {where}")
            mfs[k] = MembershipFunction(mf_name, mf_type_l, vals)
        if sorted(mfs) != list(range(1, len(mfs) + 1)) or len(mfs) != n_mfs:
            raise FisFormatError(source, ln_n, f"NumMFs={n_mfs} but {where} defines MF numbers "
                                               f"{sorted(mfs) or 'none'} (expected MF1..MF{n_mfs})")
        ln_name, vname = keys.get("name", (None, f"{kind}{s['index']}"))
        variables.append(Variable(_unquote(vname), tuple(rvals), tuple(mfs[i] for i in sorted(mfs))))
    return tuple(variables)


def _rules(section, inputs, outputs, source, fis_type):
    n_in, n_out = len(inputs), len(outputs)
    rules = []
    for lineno, line in section["entries"]:
        m = _RULE.match(line)
        if m:
            ante = _numbers(m.group(1), source, lineno, "rule antecedent")
            cons = _numbers(m.group(2), source, lineno, "rule consequent")
            weight = _numbers(m.group(3), source, lineno, "rule weight")
            conn = _numbers(m.group(4), source, lineno, "rule connective")
        else:
            raise FisFormatError(source, lineno, "cannot read rule; expected 'i1 i2 ..., o1 ... (weight) : 1|2'")
        if len(ante) != n_in or len(cons) != n_out:
            raise FisFormatError(source, lineno, f"rule has {len(ante)} antecedent and {len(cons)} consequent "
                                                 f"indices; the system has {n_in} inputs and {n_out} outputs")
        if len(weight) != 1 or not (0 <= weight[0] < float("inf")):
            raise FisFormatError(source, lineno, "rule weight must be one number >= 0 in parentheses")
        if len(conn) != 1 or conn[0] not in (1, 2):
            raise FisFormatError(source, lineno, "rule connective must be 1 (AND) or 2 (OR)")
        for role, idx, variables in (("input", ante, inputs), ("output", cons, outputs)):
            for j, (i, var) in enumerate(zip(idx, variables), 1):
                if not math.isfinite(i) or i != int(i):
                    raise FisFormatError(source, lineno, f"rule index {i:g} for {role} {j} is not a whole number")
                if abs(int(i)) > len(var.mfs):
                    raise FisFormatError(source, lineno, f"rule uses MF {abs(int(i))} of {role} {j} '{var.name}', "
                                                         f"which has only {len(var.mfs)} MFs")
                if role == "output" and i < 0 and fis_type == "sugeno":
                    raise FisFormatError(source, lineno, "negated consequent in a Sugeno system is undefined in "
                                                         "MATLAB's evalfis (not supported); use a positive output index")
        rules.append(Rule(tuple(int(i) for i in ante), tuple(int(i) for i in cons), weight[0], int(conn[0])))
    return tuple(rules)


def _fmt(v: float) -> str:
    return repr(float(v)) if v != int(v) or abs(v) >= 1e15 else str(int(v))


def format_fis(system: FuzzySystem) -> str:
    """Return the ``.fis`` text of ``system`` (MATLAB ``writefis`` layout, Version 2.0).

    Parameters are written with full double precision (``repr``) so that a
    write/read round trip reproduces the system exactly.

    Parameters
    ----------
    system : FuzzySystem
        The fuzzy system.

    Returns
    -------
    str
    """
    head = []
    if system.integration != "discrete" or int(system.n_points) != 101:
        # MATLAB ignores % lines; refloat reads its settings back from this one
        head.append(f"% refloat: integration={system.integration} n_points={int(system.n_points)}")
    lines = head + ["[System]", f"Name='{system.name}'", f"Type='{system.kind}'", "Version=2.0",
             f"NumInputs={system.n_inputs}", f"NumOutputs={system.n_outputs}",
             f"NumRules={len(system.rules)}", f"AndMethod='{system.and_method}'",
             f"OrMethod='{system.or_method}'", f"ImpMethod='{system.imp_method}'",
             f"AggMethod='{system.agg_method}'", f"DefuzzMethod='{system.defuzz_method}'", ""]
    for label, variables in (("Input", system.inputs), ("Output", system.outputs)):
        for j, var in enumerate(variables, 1):
            lines += [f"[{label}{j}]", f"Name='{var.name}'",
                      f"Range=[{_fmt(var.range[0])} {_fmt(var.range[1])}]", f"NumMFs={len(var.mfs)}"]
            for k, mf in enumerate(var.mfs, 1):
                params = " ".join(_fmt(p) for p in mf.params)
                lines.append(f"MF{k}='{mf.name}':'{mf.kind}',[{params}]")
            lines.append("")
    lines.append("[Rules]")
    for r in system.rules:
        ante = " ".join(str(i) for i in r.antecedent)
        cons = " ".join(str(i) for i in r.consequent)
        lines.append(f"{ante}, {cons} ({_fmt(r.weight)}) : {r.connective}")
    return "\n".join(lines) + "\n"


def write_fis(system: FuzzySystem, path) -> None:
    """Write ``system`` to ``path`` as a MATLAB ``.fis`` file (atomically, UTF-8).

    Parameters
    ----------
    system : FuzzySystem
        The fuzzy system.
    path : str or pathlib.Path
        The file to write.
    """
    for var in system.inputs + system.outputs:
        for text in [var.name] + [m.name for m in var.mfs]:
            if "'" in text:
                raise FisFormatError(Path(path).name, None, f"name {text!r} contains a single quote, "
                                                            "which the .fis format cannot store; rename it")
    atomic_write(path, format_fis(system))
