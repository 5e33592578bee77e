"""Format-agnostic helpers used by the CLI (``refloat fis ...``)."""

from __future__ import annotations

from pathlib import Path

from .errors import FisFormatError
from .fis import read_fis, write_fis
from .fll import read_fll, write_fll
from .system import FuzzySystem

__all__ = ["read_any", "write_any", "describe", "require_rules"]

_READERS = {".fis": read_fis, ".fll": read_fll}
_WRITERS = {".fis": write_fis, ".fll": write_fll}


def _suffix(path, table):
    suffix = Path(path).suffix.lower()
    if suffix not in table:
        raise FisFormatError(Path(path).name, None, f"unknown file extension '{suffix}' "
                                                    "(use .fis for MATLAB or .fll for fuzzylite)")
    return table[suffix]


def require_rules(system: FuzzySystem, source) -> FuzzySystem:
    """``system``, refused when it has no rules: whatever the inputs, its output is then a constant.

    The parsers read such a file as MATLAB's ``readfis`` does (a ``NumRules=0`` file with an
    empty ``[Rules]`` section is a valid FIS object there); a system refloat is to run or to
    convert must have rules.

    Parameters
    ----------
    system : FuzzySystem
        The system read.
    source : str or pathlib.Path
        Its file, for the message.

    Returns
    -------
    FuzzySystem

    Raises
    ------
    FisFormatError
        ``"<file>: the system has no rules ..."``.
    """
    if not system.rules:
        raise FisFormatError(Path(source).name, None, "the system has no rules (NumRules=0 and an empty [Rules] section), "
                                                      "so its output is the same whatever the inputs; add the rule lines")
    return system


def read_any(path) -> FuzzySystem:
    """Read a ``.fis`` (MATLAB) or ``.fll`` (fuzzylite) file, chosen by extension; a system without rules is refused.

    Parameters
    ----------
    path : str or pathlib.Path
        The file (``.fis`` or ``.fll``).

    Returns
    -------
    FuzzySystem

    Raises
    ------
    FisFormatError
        A malformed file, or one without rules (:func:`require_rules`).
    """
    return require_rules(_suffix(path, _READERS)(path), path)


def write_any(system: FuzzySystem, path) -> None:
    """Write ``system`` as ``.fis`` or ``.fll``, chosen by the extension of ``path``.

    Parameters
    ----------
    system : FuzzySystem
        The fuzzy system.
    path : str or pathlib.Path
        The file to write (``.fis`` or ``.fll``).
    """
    _suffix(path, _WRITERS)(system, path)


def _index_text(i: int, var) -> str:
    if i == 0:
        return None
    name = var.mfs[abs(i) - 1].name
    return f"{var.name} is not {name}" if i < 0 else f"{var.name} is {name}"


def describe(system: FuzzySystem) -> str:
    """Human-readable summary of a system: settings, variables, terms and rules.

    Parameters
    ----------
    system : FuzzySystem
        The fuzzy system.

    Returns
    -------
    str
        Multi-line text (for ``refloat fis show``).
    """
    s = system
    out = [f"{s.name}: {s.kind} fuzzy system, {s.n_inputs} input(s), {s.n_outputs} output(s), "
           f"{len(s.rules)} rule(s)",
           f"  AND={s.and_method} OR={s.or_method}" + (
               f" implication={s.imp_method} aggregation={s.agg_method}" if s.kind == "mamdani" else "")
           + f" defuzzification={s.defuzz_method}",
           ]
    if s.kind == "mamdani":
        out.append(f"  output grid: {s.n_points} points, integration={s.integration}")
    for role, variables in (("input", s.inputs), ("output", s.outputs)):
        for j, var in enumerate(variables, 1):
            out.append(f"  {role} {j} '{var.name}' range [{var.range[0]:g}, {var.range[1]:g}]")
            for k, mf in enumerate(var.mfs, 1):
                params = " ".join(f"{p:g}" for p in mf.params)
                out.append(f"    {k}. {mf.name}: {mf.kind} [{params}]")
    out.append("  rules:")
    for r, rule in enumerate(s.rules, 1):
        joiner = " and " if rule.connective == 1 else " or "
        ante = [t for t in (_index_text(i, v) for i, v in zip(rule.antecedent, s.inputs)) if t]
        cons = [t for t in (_index_text(i, v) for i, v in zip(rule.consequent, s.outputs)) if t]
        text = f"    {r}. if {joiner.join(ante) or '(always)'} then {', '.join(cons) or '(nothing)'}"
        if rule.weight != 1.0:
            text += f" (weight {rule.weight:g})"
        out.append(text)
    return "\n".join(out)
