"""The public .fis corpus: load, refuse, round-trip, and agree with pyfuzzylite.

The golden outputs come from pyfuzzylite 8 run in its own venv by
``scripts/make_fuzzy_golden.py`` (refloat never imports it).
"""

import json
import logging
from pathlib import Path

import numpy as np
import pytest

from refloat.fuzzy import (FisFormatError, format_fis, format_fll, paper_supervisor, parse_fis,
                           parse_fll, read_fis)

CORPUS = Path("/work/shared/fis-corpus")
GOLDEN = Path(__file__).parent / "golden" / "fuzzylite.json"
FILES = sorted(p.name for p in CORPUS.glob("*.fis")) if CORPUS.is_dir() else []
needs_corpus = pytest.mark.skipif(not FILES, reason="fis corpus not available")

# file -> (line, words the message must contain)
REFUSED = {
    "AbhishekSharma94-ANFIS__Fuzzy.fis": (89, "negated consequent in a Sugeno system"),
    "BrandonJR29-BallBeam__angulov6unicamf.fis": (18, "unknown membership function type 'unicamf'"),
    "fethicandan-BBBC__fis2.fis": (4, "type-2"),
    "fuzzylite-original__AllTerms.fis": (19, "unknown membership function type 'rampmf'"),
    "headmeister-MPC-ACS__FIS.fis": (18, "unknown membership function type 'funkce'"),
}
SUPPORTED = [f for f in FILES if f not in REFUSED]


@pytest.fixture(autouse=True)
def _quiet(caplog):
    caplog.set_level(logging.ERROR, logger="refloat.fuzzy")


def _span(system):
    span = np.array([o.range[1] - o.range[0] for o in system.outputs])
    return np.where(span > 0, span, 1.0)


def _grid(system, n=60, seed=0):
    lo = np.array([v.range[0] for v in system.inputs])
    hi = np.array([v.range[1] for v in system.inputs])
    return lo + (hi - lo) * np.random.default_rng(seed).random((n, system.n_inputs))


@needs_corpus
def test_corpus_is_the_documented_one():
    assert len(FILES) == 40
    assert len(SUPPORTED) == 35


@needs_corpus
@pytest.mark.parametrize("name", sorted(REFUSED))
def test_unsupported_files_are_refused_with_line(name):
    line, words = REFUSED[name]
    with pytest.raises(FisFormatError) as info:
        read_fis(CORPUS / name)
    msg = str(info.value)
    assert msg.startswith(f"{name} line {line}: ")
    assert words in msg
    assert "\n" not in msg


@needs_corpus
@pytest.mark.parametrize("name", SUPPORTED)
def test_supported_files_load_and_round_trip(name):
    system = read_fis(CORPUS / name)
    x = _grid(system)
    y = system.evaluate(x)
    assert y.shape == (len(x), system.n_outputs) and np.all(np.isfinite(y))
    # .fis write -> read reproduces the system exactly (parameters are written with repr)
    again = parse_fis(format_fis(system), name)
    assert again == system
    np.testing.assert_array_equal(again.evaluate(x), y)
    # .fll write -> read keeps the meaning (names may be turned into identifiers)
    try:
        text = format_fll(system)
    except FisFormatError as exc:
        assert "negated consequents" in str(exc)
        return
    via_fll = parse_fll(text, name)
    # identical arithmetic; a single-proposition rule may come back AND instead of OR
    np.testing.assert_allclose(via_fll.evaluate(x), y, rtol=0, atol=1e-12)


def _golden(skipped):
    if not GOLDEN.exists():
        return []
    cases = json.loads(GOLDEN.read_text())["cases"]
    return sorted(k for k, v in cases.items() if ("skipped" in v) == skipped)


def test_golden_skips_only_unsupported_features():
    cases = json.loads(GOLDEN.read_text())["cases"]
    skipped = {k: cases[k]["skipped"] for k in _golden(True)}
    # refused by refloat, plus one file whose negated consequent fuzzylite cannot express
    assert set(skipped) == {n[:-4] for n in REFUSED} | {"kzafeiroudi-Neurofuzzy__my_fuzzy_system"}
    assert "negated consequents" in skipped["kzafeiroudi-Neurofuzzy__my_fuzzy_system"]
    assert len(_golden(False)) == 36  # 34 corpus files + 2 supervisor variants


@pytest.mark.parametrize("case", _golden(False))
def test_matches_pyfuzzylite(case):
    data = json.loads(GOLDEN.read_text())["cases"][case]
    if case.startswith("paper-"):
        system = paper_supervisor(case[len("paper-"):], integration="midpoint", n_points=101)
    else:
        if not FILES:
            pytest.skip("fis corpus not available")
        system = read_fis(CORPUS / f"{case}.fis").replace(integration="midpoint",
                                                            n_points=data["resolution"])
    x = np.array(data["inputs"])
    want = np.array(data["outputs"], dtype=float)
    got = system.evaluate(x)
    # acceptance criterion: within 1e-9 of the output range (observed: < 2e-13)
    err = np.abs(got - want) / _span(system)
    assert np.nanmax(err) <= 1e-9
    assert not np.isnan(want).any()


def _fll_cases():
    if not GOLDEN.exists():
        return []
    cases = json.loads(GOLDEN.read_text())["cases"]
    return sorted(k for k, v in cases.items() if "fll_by_fuzzylite" in v)


@pytest.mark.parametrize("case", _fll_cases())
def test_reads_fll_written_by_fuzzylite(case):
    """fuzzylite's own FllExporter output (no refloat comments) reads back with fuzzylite semantics."""
    data = json.loads(GOLDEN.read_text())["cases"][case]
    system = parse_fll(data["fll_by_fuzzylite"], f"{case}.fll")
    assert system.integration == "midpoint"
    assert system.kind == "sugeno" or system.n_points == data["resolution"]
    x = np.array(data["inputs"])
    want = np.array(data["outputs"], dtype=float)
    # exported with 17 decimals: same numbers, so agreement to ~1e-13 (1e-9 of range required)
    assert np.max(np.abs(system.evaluate(x) - want) / _span(system)) <= 1e-9
