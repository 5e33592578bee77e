"""Read and write fuzzylite's ``.fll`` format (fuzzylite 6 / pyfuzzylite 8).

Mapping to MATLAB semantics
---------------------------
* Terms: ``trimf``=Triangle, ``trapmf``=Trapezoid, ``gaussmf [s c]``=Gaussian c s,
  ``gauss2mf [s1 c1 s2 c2]``=GaussianProduct c1 s1 c2 s2, ``gbellmf [a b c]``=Bell c a b,
  ``sigmf [a c]``=Sigmoid c a, ``dsigmf``/``psigmf [a1 c1 a2 c2]``=SigmoidDifference /
  SigmoidProduct c1 a1 a2 c2, ``smf``/``zmf``=SShape/ZShape, ``pimf``=PiShape,
  ``linsmf [a b]``=Ramp a b, ``linzmf [a b]``=Ramp b a, ``constant``=Constant,
  ``linear``=Linear.
* Operators: min=Minimum, prod=AlgebraicProduct, max=Maximum, probor=AlgebraicSum,
  sum=UnboundedSum.  Sugeno systems use implication/aggregation ``none`` (fuzzylite
  then sums repeated activations of a term, which equals MATLAB's per-rule sum).
* Rules: 0 antecedent indices are omitted (an all-"don't care" AND premise is
  written with fuzzylite's ``any`` hedge), negative ones become ``is not``, weights
  ``with w``.  A 0 consequent is omitted.
* ``default:`` is the midpoint of the output range (MATLAB's no-rule-fired value).
* fuzzylite integrates with the midpoint rule; files written by refloat carry a
  ``# refloat: integration=... n_points=...`` comment so a refloat round trip is
  exact, and files without it are read with ``integration="midpoint"`` and
  ``n_points`` = the defuzzifier's resolution (fuzzylite's own semantics).

Not representable, and refused with :class:`FisFormatError`: negated consequents
(fuzzylite's ``is not`` in a conclusion negates the activation degree, MATLAB
complements the set), mixed ``and``/``or`` or parenthesised premises, hedges other
than ``not``/``any``, per-output operators that differ, and fuzzylite-only terms.
"""

from __future__ import annotations

import logging
import math
import re
from pathlib import Path

from refloat.errors import text_file_problem, utf16_problem

from .errors import FisFormatError
from .fis import atomic_write, decode_text, plain_text
from .system import FuzzySystem, MembershipFunction, Rule, Variable

__all__ = ["read_fll", "parse_fll", "format_fll", "write_fll"]

logger = logging.getLogger(__name__)

_NORMS_T = {"min": "Minimum", "prod": "AlgebraicProduct"}
_NORMS_S = {"max": "Maximum", "probor": "AlgebraicSum", "sum": "UnboundedSum"}
_DEFUZZ = {"centroid": "Centroid", "bisector": "Bisector", "mom": "MeanOfMaximum",
           "som": "SmallestOfMaximum", "lom": "LargestOfMaximum",
           "wtaver": "WeightedAverage", "wtsum": "WeightedSum"}
_RESERVED = {"if", "is", "then", "and", "or", "with", "not", "any", "very", "somewhat",
             "seldom", "extremely", "none", "nan", "inf"}


def _num(v: float) -> str:
    v = float(v)
    if v == int(v) and abs(v) < 1e15:
        return str(int(v))
    return repr(v)


def _term(mf: MembershipFunction) -> str:
    p = mf.params
    k = mf.kind
    if k == "trimf":
        name, vals = "Triangle", p
    elif k == "trapmf":
        name, vals = "Trapezoid", p
    elif k == "gaussmf":
        name, vals = "Gaussian", (p[1], p[0])
    elif k == "gauss2mf":
        name, vals = "GaussianProduct", (p[1], p[0], p[3], p[2])
    elif k == "gbellmf":
        name, vals = "Bell", (p[2], p[0], p[1])
    elif k == "sigmf":
        name, vals = "Sigmoid", (p[1], p[0])
    elif k in ("dsigmf", "psigmf"):
        name = "SigmoidDifference" if k == "dsigmf" else "SigmoidProduct"
        vals = (p[1], p[0], p[2], p[3])
    elif k == "smf":
        name, vals = "SShape", p
    elif k == "zmf":
        name, vals = "ZShape", p
    elif k == "pimf":
        name, vals = "PiShape", p
    elif k == "linsmf":
        name, vals = "Ramp", p
    elif k == "linzmf":
        name, vals = "Ramp", (p[1], p[0])
    elif k == "constant":
        name, vals = "Constant", p
    elif k == "linear":
        name, vals = "Linear", p
    else:  # pragma: no cover - FuzzySystem validates kinds
        raise ValueError(k)
    return name + " " + " ".join(_num(v) for v in vals)


def _identifier(name: str, taken: set) -> str:
    ident = "".join(ch for ch in name if (ch.isascii() and ch.isalnum()) or ch == "_") or "_"
    if ident[0].isdigit() or ident.lower() in _RESERVED:
        ident = "_" + ident
    base, i = ident, 2
    while ident in taken:
        ident = f"{base}_{i}"
        i += 1
    taken.add(ident)
    return ident


def format_fll(system: FuzzySystem) -> str:
    """Return the ``.fll`` text of ``system`` (see the module docstring for the mapping).

    Names are turned into fuzzylite identifiers (ASCII letters, digits, ``_``; made
    unique); the original names are kept in ``# name:`` comments.

    Parameters
    ----------
    system : FuzzySystem
        The fuzzy system.

    Returns
    -------
    str

    Raises
    ------
    FisFormatError
        If the system uses a feature fuzzylite cannot express with the same meaning.
    """
    src = system.name or "fuzzy system"
    if any(i < 0 for r in system.rules for i in r.consequent):
        raise FisFormatError(src, None, "negated consequents cannot be written to .fll: fuzzylite's "
                                        "'is not' in a conclusion negates the activation, MATLAB complements the set")
    sugeno = system.kind == "sugeno"
    var_names: set = set()
    lines = [f"# refloat: integration={system.integration} n_points={int(system.n_points)}",
             f"Engine: {_identifier(system.name or 'engine', set())}"]
    idents = []
    for role, variables in (("InputVariable", system.inputs), ("OutputVariable", system.outputs)):
        for var in variables:
            vid = _identifier(var.name, var_names)
            term_names: set = set()
            tids = [_identifier(mf.name, term_names) for mf in var.mfs]
            idents.append((vid, tids))
            lines.append(f"{role}: {vid}")
            lines.append(f"  # name: {var.name}")
            lines += ["  enabled: true", f"  range: {_num(var.range[0])} {_num(var.range[1])}",
                      "  lock-range: false"]
            if role == "OutputVariable":
                agg = "none" if sugeno else _NORMS_S[system.agg_method]
                defuzz = _DEFUZZ[system.defuzz_method]
                defuzz += " TakagiSugeno" if sugeno else f" {int(system.n_points)}"
                lines += [f"  aggregation: {agg}", f"  defuzzifier: {defuzz}",
                          f"  default: {_num((var.range[0] + var.range[1]) / 2)}",
                          "  lock-previous: false"]
            for tid, mf in zip(tids, var.mfs):
                lines.append(f"  term: {tid} {_term(mf)}")
                if tid != mf.name:
                    lines.append(f"  # name: {tid} = {mf.name}")
    in_ids, out_ids = idents[:system.n_inputs], idents[system.n_inputs:]
    lines += ["RuleBlock: rules", "  enabled: true",
              f"  conjunction: {_NORMS_T[system.and_method]}",
              f"  disjunction: {_NORMS_S[system.or_method]}",
              f"  implication: {'none' if sugeno else _NORMS_T[system.imp_method]}",
              "  activation: General"]
    for r in system.rules:
        props = []
        for (vid, tids), i in zip(in_ids, r.antecedent):
            if i > 0:
                props.append(f"{vid} is {tids[i - 1]}")
            elif i < 0:
                props.append(f"{vid} is not {tids[-i - 1]}")
        if not props:
            if r.connective == 2:  # OR over nothing never fires: contributes nothing
                lines.append("  # rule with no antecedent and OR connective omitted (never fires)")
                continue
            with_terms = [(vid, tids) for vid, tids in in_ids if tids]
            if not with_terms:
                raise FisFormatError(src, None, "a rule with no antecedent needs an input with at least "
                                                "one term to be written to .fll")
            props.append(f"{with_terms[0][0]} is any {with_terms[0][1][0]}")
        concl = [f"{vid} is {tids[i - 1]}" for (vid, tids), i in zip(out_ids, r.consequent) if i > 0]
        if not concl:
            lines.append("  # rule with no consequent omitted")
            continue
        joiner = " and " if r.connective == 1 else " or "
        text = f"  rule: if {joiner.join(props)} then {' and '.join(concl)}"
        if r.weight != 1.0:
            text += f" with {_num(r.weight)}"
        lines.append(text)
    return "\n".join(lines) + "\n"


def write_fll(system: FuzzySystem, path) -> None:
    """Write ``system`` to ``path`` in fuzzylite's ``.fll`` format (atomically).

    Parameters
    ----------
    system : FuzzySystem
        The fuzzy system.
    path : str or pathlib.Path
        The file to write.
    """
    try:
        text = format_fll(system)
    except FisFormatError as exc:
        raise FisFormatError(Path(path).name, None, exc.problem) from None
    atomic_write(path, text)


def read_fll(path) -> FuzzySystem:
    """Read a fuzzylite ``.fll`` file.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.

    Returns
    -------
    FuzzySystem

    Raises
    ------
    FisFormatError
        If the file is malformed or uses fuzzylite features without a MATLAB
        equivalent; the message names the file and the line.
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
    return parse_fll(decode_text(data), source=path.name)


_T_INV = {v: k for k, v in _NORMS_T.items()}
_S_INV = {v: k for k, v in _NORMS_S.items()}
_D_INV = {v: k for k, v in _DEFUZZ.items()}
_TERM_ARGS = {"Triangle": 3, "Trapezoid": 4, "Gaussian": 2, "GaussianProduct": 4, "Bell": 3,
              "Sigmoid": 2, "SigmoidDifference": 4, "SigmoidProduct": 4, "SShape": 2, "ZShape": 2,
              "PiShape": 4, "Ramp": 2, "Constant": 1}


def _mf_from_term(kind, vals, src, ln):
    v = vals
    if kind == "Triangle":
        return "trimf", v
    if kind == "Trapezoid":
        return "trapmf", v
    if kind == "Gaussian":
        return "gaussmf", [v[1], v[0]]
    if kind == "GaussianProduct":
        return "gauss2mf", [v[1], v[0], v[3], v[2]]
    if kind == "Bell":
        return "gbellmf", [v[1], v[2], v[0]]
    if kind == "Sigmoid":
        return "sigmf", [v[1], v[0]]
    if kind in ("SigmoidDifference", "SigmoidProduct"):
        return ("dsigmf" if kind == "SigmoidDifference" else "psigmf"), [v[1], v[0], v[2], v[3]]
    if kind == "SShape":
        return "smf", v
    if kind == "ZShape":
        return "zmf", v
    if kind == "PiShape":
        return "pimf", v
    if kind == "Ramp":
        if v[0] < v[1]:
            return "linsmf", v
        if v[0] > v[1]:
            return "linzmf", [v[1], v[0]]
        raise FisFormatError(src, ln, "Ramp with start == end is undefined")
    if kind == "Constant":
        return "constant", v
    if kind == "Linear":
        return "linear", v
    raise FisFormatError(src, ln, f"fuzzylite term '{kind}' has no MATLAB equivalent (supported: "
                                  f"{', '.join(list(_TERM_ARGS) + ['Linear'])})")


def parse_fll(text: str, source: str = "<fll>") -> FuzzySystem:
    """Parse the text of a ``.fll`` file (see :func:`read_fll`).

    Parameters
    ----------
    text : str
        The file's text.
    source : str
        Where the text came from (its stem names the engine), for the messages.

    Returns
    -------
    FuzzySystem
    """
    text = plain_text(text, source)
    engine_name = Path(source).stem
    integration, n_points = None, None
    variables: list[dict] = []
    block = None
    blocks = 0
    current = None
    for ln, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            m = re.match(r"#\s*refloat:\s*integration=(\w+)\s+n_points=(\d+)", line)
            if m:
                integration, n_points = m.group(1), int(m.group(2))
            m = re.match(r"#\s*name:\s*(.*)$", line)
            if m and current is not None:
                body = m.group(1)
                if " = " in body and current["terms"]:
                    tid, orig = body.split(" = ", 1)
                    for t in current["terms"]:
                        if t["id"] == tid.strip():
                            t["name"] = orig
                elif not current["terms"]:
                    current["name"] = body
            continue
        line = line.split("#", 1)[0].strip()
        key, sep, value = line.partition(":")
        if not sep:
            raise FisFormatError(source, ln, f"expected 'key: value', got '{line[:60]}'")
        key, value = key.strip(), value.strip()
        if key == "Engine":
            engine_name = value or engine_name
            current = None
        elif key in ("InputVariable", "OutputVariable"):
            if not value:
                raise FisFormatError(source, ln, f"{key} needs a name")
            current = {"role": key, "id": value, "name": value, "terms": [], "line": ln, "props": {}}
            variables.append(current)
        elif key == "RuleBlock":
            blocks += 1
            if blocks > 1:
                raise FisFormatError(source, ln, "more than one RuleBlock (refloat systems have one rule base)")
            block = {"props": {}, "rules": [], "line": ln}
            current = None
        elif key == "term":
            if current is None:
                raise FisFormatError(source, ln, "term outside an InputVariable/OutputVariable")
            parts = value.split()
            if len(parts) < 2:
                raise FisFormatError(source, ln, "term needs a name and a type")
            tid, kind, args = parts[0], parts[1], parts[2:]
            if kind == "Linear":
                nums = args
            else:
                if kind not in _TERM_ARGS:
                    _mf_from_term(kind, [], source, ln)
                need = _TERM_ARGS[kind]
                if len(args) not in (need, need + 1):  # fuzzylite allows a trailing height
                    raise FisFormatError(source, ln, f"term type {kind} needs {need} parameters, got {len(args)}")
                if len(args) == need + 1 and float(args[-1]) != 1.0:
                    raise FisFormatError(source, ln, "term heights other than 1 have no MATLAB equivalent")
                nums = args[:need]
            try:
                vals = [float(a) for a in nums]
            except ValueError:
                raise FisFormatError(source, ln, f"term parameters must be numbers, got '{' '.join(nums)}'") from None
            mf_kind, params = _mf_from_term(kind, vals, source, ln)
            current["terms"].append({"id": tid, "name": tid, "kind": mf_kind, "params": params, "line": ln})
        elif key == "rule":
            if block is None:
                raise FisFormatError(source, ln, "rule outside a RuleBlock")
            block["rules"].append((ln, value))
        elif block is not None and current is None:
            block["props"][key] = (ln, value)
        elif current is not None:
            current["props"][key] = (ln, value)
        else:
            raise FisFormatError(source, ln, f"'{key}:' outside any Engine section")
    ins = [v for v in variables if v["role"] == "InputVariable"]
    outs = [v for v in variables if v["role"] == "OutputVariable"]
    if not ins or not outs:
        raise FisFormatError(source, None, "needs at least one InputVariable and one OutputVariable")
    if block is None:
        raise FisFormatError(source, None, "no RuleBlock (truncated file?)")
    sugeno = any(t["kind"] in ("constant", "linear") for v in outs for t in v["terms"])
    kind = "sugeno" if sugeno else "mamdani"

    def prop(d, key, default=None):
        return d["props"].get(key, (d.get("line"), default))

    aggs, defuzzs, resolutions = set(), set(), set()
    for v in outs:
        ln, agg = prop(v, "aggregation", "none")
        if sugeno:
            if agg not in ("none", "UnboundedSum", ""):
                raise FisFormatError(source, ln, f"Sugeno aggregation '{agg}' has no MATLAB equivalent (use none)")
        elif agg not in _S_INV:
            raise FisFormatError(source, ln, f"aggregation '{agg}' has no MATLAB equivalent "
                                             f"(supported: {', '.join(_S_INV)})")
        else:
            aggs.add(_S_INV[agg])
        ln, d = prop(v, "defuzzifier", "none")
        parts = d.split()
        if not parts or parts[0] not in _D_INV:
            raise FisFormatError(source, ln, f"defuzzifier '{d}' has no MATLAB equivalent "
                                             f"(supported: {', '.join(_D_INV)})")
        defuzzs.add(_D_INV[parts[0]])
        if len(parts) > 1 and parts[1].isdigit():
            resolutions.add(int(parts[1]))
        elif not sugeno:
            resolutions.add(1000)  # fuzzylite's default resolution
        ln, lock = prop(v, "lock-previous", "false")
        if lock == "true":
            raise FisFormatError(source, ln, "lock-previous: true has no MATLAB equivalent")
        ln, default = prop(v, "default", "nan")
        lo, hi = _range(v, source)
        if not _same(default, (lo + hi) / 2):
            logger.warning("%s line %s: default %s differs from the range midpoint, which refloat "
                           "(like MATLAB) returns when no rule fires", source, ln, default)
    for label, found in (("aggregation", aggs), ("defuzzifier", defuzzs), ("resolution", resolutions)):
        if len(found) > 1:
            raise FisFormatError(source, None, f"outputs use different {label}s {sorted(found)}; "
                                               "a refloat system has one")
    ln, conj = prop(block, "conjunction", "Minimum")
    ln2, disj = prop(block, "disjunction", "Maximum")
    ln3, imp = prop(block, "implication", "Minimum" if not sugeno else "none")
    ln4, act = prop(block, "activation", "General")
    for ln_, value, table, label in ((ln, conj, _T_INV, "conjunction"), (ln2, disj, _S_INV, "disjunction")):
        if value not in ("none", "") and (value not in table or (label == "disjunction" and value == "UnboundedSum")):
            raise FisFormatError(source, ln_, f"{label} '{value}' has no MATLAB equivalent")
    if not sugeno and imp not in _T_INV:
        raise FisFormatError(source, ln3, f"implication '{imp}' has no MATLAB equivalent (Minimum, AlgebraicProduct)")
    if act not in ("General", "none", ""):
        raise FisFormatError(source, ln4, f"activation '{act}' has no MATLAB equivalent (use General)")
    inputs = tuple(_variable(v, source) for v in ins)
    outputs = tuple(_variable(v, source) for v in outs)
    rules = tuple(_rule(ln, text, ins, outs, source) for ln, text in block["rules"])
    resolution = resolutions.pop() if resolutions else 101
    try:
        return FuzzySystem(
            name=engine_name, kind=kind, inputs=inputs, outputs=outputs, rules=rules,
            and_method=_T_INV.get(conj, "prod" if sugeno else "min"),
            or_method=_S_INV.get(disj, "probor" if sugeno else "max"),
            imp_method=_T_INV.get(imp, "prod" if sugeno else "min"),
            agg_method=aggs.pop() if aggs else "sum",
            defuzz_method=defuzzs.pop(),
            n_points=n_points or resolution,
            integration=integration or "midpoint")
    except FisFormatError as exc:
        raise FisFormatError(source, exc.line, exc.problem) from None


def _same(text, value):
    try:
        return math.isclose(float(text), value, rel_tol=1e-12, abs_tol=1e-12)
    except ValueError:
        return False


def _range(v, source):
    ln, rng = v["props"].get("range", (v["line"], None))
    if rng is None:
        raise FisFormatError(source, v["line"], f"variable '{v['id']}' has no range")
    try:
        lo, hi = (float(t) for t in rng.split())
    except ValueError:
        raise FisFormatError(source, ln, f"range must be two numbers, got '{rng}'") from None
    return lo, hi


def _variable(v, source) -> Variable:
    lo, hi = _range(v, source)
    mfs = tuple(MembershipFunction(t["name"], t["kind"], t["params"]) for t in v["terms"])
    return Variable(v["name"], (lo, hi), mfs)


def _rule(ln, text, ins, outs, source) -> Rule:
    m = re.match(r"^if\s+(.*?)\s+then\s+(.*?)(?:\s+with\s+(\S+))?$", text)
    if not m:
        raise FisFormatError(source, ln, "rule must read 'if <premise> then <conclusion> [with w]'")
    premise, conclusion, weight = m.group(1), m.group(2), m.group(3)
    if "(" in premise or ")" in premise:
        raise FisFormatError(source, ln, "parenthesised premises have no MATLAB equivalent")
    tokens = premise.split()
    has_and, has_or = "and" in tokens, "or" in tokens
    if has_and and has_or:
        raise FisFormatError(source, ln, "a premise mixing 'and' and 'or' has no MATLAB equivalent")
    connective = 2 if has_or else 1
    ante = [0] * len(ins)
    for part in re.split(r"\s+(?:and|or)\s+", premise):
        var, idx = _proposition(part, ins, source, ln, allow_any=True)
        if ante[var] != 0:
            raise FisFormatError(source, ln, f"input '{ins[var]['id']}' appears twice in one premise")
        ante[var] = idx
    cons = [0] * len(outs)
    for part in re.split(r"\s+and\s+", conclusion):
        var, idx = _proposition(part, outs, source, ln, allow_any=False)
        if idx < 0:
            raise FisFormatError(source, ln, "negated conclusions mean something else in fuzzylite "
                                             "(negated activation) than in MATLAB; not supported")
        cons[var] = idx
    try:
        w = float(weight) if weight is not None else 1.0
    except ValueError:
        raise FisFormatError(source, ln, f"rule weight '{weight}' is not a number") from None
    return Rule(tuple(ante), tuple(cons), w, connective)


def _proposition(text, variables, source, ln, allow_any):
    words = text.split()
    if len(words) < 3 or words[1] != "is":
        raise FisFormatError(source, ln, f"cannot read proposition '{text}' (expected '<variable> is <term>')")
    ids = [v["id"] for v in variables]
    if words[0] not in ids:
        raise FisFormatError(source, ln, f"unknown variable '{words[0]}' (known: {', '.join(ids)})")
    var = ids.index(words[0])
    hedges, term = words[2:-1], words[-1]
    tids = [t["id"] for t in variables[var]["terms"]]
    if term not in tids:
        raise FisFormatError(source, ln, f"variable '{words[0]}' has no term '{term}' (terms: {', '.join(tids)})")
    idx = tids.index(term) + 1
    if hedges == ["not"]:
        return var, -idx
    if hedges == ["any"] and allow_any:
        return var, 0
    if hedges:
        raise FisFormatError(source, ln, f"hedge(s) {' '.join(hedges)} have no MATLAB equivalent (only 'not')")
    return var, idx
