"""Malformed files give one FisFormatError naming the line; nothing else escapes."""

import logging
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from refloat.fuzzy import FisFormatError, format_fis, paper_supervisor, parse_fis, parse_fll, read_fis
from refloat.fuzzy import format_fll

TIPPER = """[System]
Name='tipper'
Type='mamdani'
Version=2.0
NumInputs=2
NumOutputs=1
NumRules=3
AndMethod='min'
OrMethod='max'
ImpMethod='min'
AggMethod='max'
DefuzzMethod='centroid'

[Input1]
Name='service'
Range=[0 10]
NumMFs=3
MF1='poor':'gaussmf',[1.5 0]
MF2='good':'gaussmf',[1.5 5]
MF3='excellent':'gaussmf',[1.5 10]

[Input2]
Name='food'
Range=[0 10]
NumMFs=2
MF1='rancid':'trapmf',[0 0 1 3]
MF2='delicious':'trapmf',[7 9 10 10]

[Output1]
Name='tip'
Range=[0 30]
NumMFs=3
MF1='cheap':'trimf',[0 5 10]
MF2='average':'trimf',[10 15 20]
MF3='generous':'trimf',[20 25 30]

[Rules]
1 1, 1 (1) : 2
2 0, 2 (1) : 1
3 2, 3 (1) : 2
"""


@pytest.fixture(autouse=True)
def _quiet(caplog):
    caplog.set_level(logging.ERROR, logger="refloat.fuzzy")


def test_tipper_parses():
    sys = parse_fis(TIPPER, "tipper.fis")
    # hand check at service = 5, food = 5: only rule 2 fires (good = 1) -> symmetric 'average' -> 15
    assert sys.evaluate([[5.0, 5.0]])[0, 0] == pytest.approx(15.0, abs=1e-12)


@pytest.mark.parametrize("edit, line, words", [
    (lambda t: t[: t.index("[Output1]")], 6, "NumOutputs=1 but the file has 0 [OutputN] sections"),
    (lambda t: t[: t.index("[Rules]")], 36, "file ends without a '[Rules]' section"),
    (lambda t: t.replace("NumInputs=2", "NumInputs=3"), 5, "NumInputs=3 but the file has 2"),
    (lambda t: t.replace("NumMFs=2", "NumMFs=4"), 25, "NumMFs=4"),
    (lambda t: t.replace("'trapmf',[0 0 1 3]", "'foomf',[0 0 1 3]"), 26,
     "unknown membership function type 'foomf' (supported: trimf, trapmf"),
    (lambda t: t.replace("[1.5 5]", "[1.5 five]"), 19, "'five' is not a number"),
    (lambda t: t.replace("3 2, 3 (1) : 2", "4 2, 3 (1) : 2"), 40, "uses MF 4 of input 1 'service'"),
    (lambda t: t.replace("2 0, 2 (1) : 1", "2 0 1, 2 (1) : 1"), 39, "3 antecedent"),
    (lambda t: t.replace("(1) : 1", "(1) : 3"), 39, "connective must be 1 (AND) or 2 (OR)"),
    (lambda t: t.replace("[0 5 10]", "[0 5]"), 33, "'trimf' needs 3 parameters, got 2"),
    (lambda t: t.replace("[10 15 20]", "[15 10 20]"), 34, "a <= b <= c"),
    (lambda t: t.replace("AggMethod='max'", "AggMethod='mymax'"), 11, "unsupported AggMethod 'mymax'"),
    (lambda t: t.replace("Range=[0 30]", "Range=[30 0]"), 31, "low < high"),
    (lambda t: "junk\n" + t, 1, "expected '[System]'"),
    (lambda t: t.replace("Type='mamdani'", "Type='tsk2'"), 3, "unknown system Type 'tsk2'"),
])
def test_malformed_gives_one_line_error(edit, line, words):
    with pytest.raises(FisFormatError) as info:
        parse_fis(edit(TIPPER), "tipper.fis")
    msg = str(info.value)
    assert msg.startswith(f"tipper.fis line {line}: "), msg
    assert words in msg
    assert "\n" not in msg
    assert isinstance(info.value, ValueError)


def test_missing_file_is_a_format_error(tmp_path):
    with pytest.raises(FisFormatError, match="cannot read file"):
        read_fis(tmp_path / "nope.fis")


_SEEDS = [TIPPER, format_fis(paper_supervisor("min-max"))]
for _name in ("kalmik-openfz__FuzzyP1.fis", "Max11mus-LAB5__Sugeno.fis", "ITTcs-fuzzylab__tipper.fis",
              "kzafeiroudi-Neurofuzzy__my_fuzzy_system.fis", "dioxfile-FARS-FRIS__sirf.fis"):
    _p = Path("/work/shared/fis-corpus") / _name
    if _p.exists():
        _SEEDS.append(_p.read_bytes().decode("utf-8", "replace"))

_CHARS = st.sampled_from(list("0123456789-.e []=:,()'\"%\n") + ["MF", "NaN", "inf", "trimf", "[Rules]",
                                                                   "[Input3]", "1e308", "-1"])


@st.composite
def _mutated(draw):
    text = draw(st.sampled_from(_SEEDS))
    lines = text.splitlines()
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["delete", "duplicate", "swap", "char", "truncate", "insert"]))
        if not lines:
            break
        i = draw(st.integers(0, len(lines) - 1))
        if op == "delete":
            del lines[i]
        elif op == "duplicate":
            lines.insert(i, lines[i])
        elif op == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "char" and lines[i]:
            k = draw(st.integers(0, len(lines[i]) - 1))
            lines[i] = lines[i][:k] + draw(_CHARS) + lines[i][k + 1:]
        elif op == "truncate":
            lines = lines[:i]
        else:
            lines.insert(i, draw(st.text(alphabet="0123456789 ,.()[]:='abMF-", max_size=20)))
    return "\n".join(lines)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_mutated())
def test_mutated_files_raise_only_format_errors(text):
    try:
        system = parse_fis(text, "mutant.fis")
    except FisFormatError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("mutant.fis")
        return
    # whatever loads must evaluate without any other exception (warnings are errors here)
    lo = np.array([v.range[0] for v in system.inputs])
    hi = np.array([v.range[1] for v in system.inputs])
    x = lo + (hi - lo) * np.linspace(0, 1, 7)[:, None]
    y = system.evaluate(x)
    assert y.shape == (7, system.n_outputs)
    try:
        parse_fll(format_fll(system), "mutant.fll")
    except FisFormatError:
        pass


def _fll_seeds():
    seeds = []
    for text in _SEEDS:
        try:
            seeds.append(format_fll(parse_fis(text, "seed.fis")))
        except FisFormatError:  # negated consequents cannot be written to .fll
            pass
    return seeds


_FLL_SEEDS = _fll_seeds()


@st.composite
def _mutated_fll(draw):
    lines = draw(st.sampled_from(_FLL_SEEDS)).splitlines()
    for _ in range(draw(st.integers(1, 3))):
        if not lines:
            break
        i = draw(st.integers(0, len(lines) - 1))
        op = draw(st.sampled_from(["delete", "duplicate", "char", "truncate", "word"]))
        if op == "delete":
            del lines[i]
        elif op == "duplicate":
            lines.insert(i, lines[i])
        elif op == "char" and lines[i]:
            k = draw(st.integers(0, len(lines[i]) - 1))
            lines[i] = lines[i][:k] + draw(st.sampled_from(list("0.-:# x") + ["nan", "not", "or"])) + lines[i][k + 1:]
        elif op == "truncate":
            lines = lines[:i]
        else:
            lines.insert(i, draw(st.sampled_from(["  term: z Ramp 1 1", "  rule: if a is b then c is d",
                                                  "RuleBlock: two", "  defuzzifier: Foo", "  range: 1",
                                                  "  aggregation: DrasticSum", "  term: z Discrete 0 1 1 0"])))
    return "\n".join(lines)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_mutated_fll())
def test_mutated_fll_raise_only_format_errors(text):
    try:
        system = parse_fll(text, "mutant.fll")
    except FisFormatError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("mutant.fll")
        return
    lo = np.array([v.range[0] for v in system.inputs])
    hi = np.array([v.range[1] for v in system.inputs])
    assert system.evaluate(lo + (hi - lo) * np.linspace(0, 1, 5)[:, None]).shape == (5, system.n_outputs)


# --- what editors put in a file: a byte-order mark (accepted), a NUL byte (named), no rules (refused) ---------


def test_a_byte_order_mark_is_accepted_in_fis_and_fll_files(tmp_path):
    sup = paper_supervisor("prod-probor")
    fis, fll = tmp_path / "sup.fis", tmp_path / "sup.fll"
    fis.write_bytes(b"\xef\xbb\xbf" + format_fis(sup).encode())  # as Windows Notepad saves UTF-8
    fll.write_bytes(b"\xef\xbb\xbf" + format_fll(sup).encode())
    assert read_fis(fis).rules == sup.rules
    from refloat.fuzzy import read_fll

    assert len(read_fll(fll).rules) == len(sup.rules)
    assert parse_fis("\ufeff" + TIPPER).name == "tipper"  # text decoded by the caller keeps its mark


@pytest.mark.parametrize("parse, text", [(parse_fis, TIPPER), (parse_fll, format_fll(parse_fis(TIPPER)))],
                         ids=["fis", "fll"])
def test_a_nul_byte_is_named_with_its_place(parse, text):
    lines = text.splitlines()
    lines[2] = lines[2][:3] + "\0" + lines[2][3:]
    with pytest.raises(FisFormatError, match=r"^x: contains a NUL byte at line 3, column 4: not a text file"):
        parse("\n".join(lines), source="x")


def test_a_system_without_rules_is_read_as_readfis_reads_it_but_refused_to_run(tmp_path):
    from refloat.fuzzy import read_any, require_rules

    head = TIPPER.split("[Rules]")[0].replace("NumRules=3", "NumRules=0")
    assert parse_fis(head + "[Rules]\n").rules == ()  # a valid FIS object for MATLAB (the corpus has one)
    path = tmp_path / "empty.fis"
    path.write_text(head + "[Rules]\n", encoding="utf-8")
    with pytest.raises(FisFormatError, match=r"^empty.fis: the system has no rules \(NumRules=0"):
        read_any(path)
    fll = tmp_path / "empty.fll"
    fll.write_text(format_fll(parse_fis(head + "[Rules]\n")), encoding="utf-8")
    with pytest.raises(FisFormatError, match=r"^empty.fll: the system has no rules"):
        read_any(fll)
    assert require_rules(parse_fis(TIPPER), "tipper.fis").rules
