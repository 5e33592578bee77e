"""Rerun: reading a report's embedded dossier, and comparing numbers."""

from __future__ import annotations

import json

import pytest

from refloat.errors import RefloatError
from refloat.report.rerun import ABS_TOL, REL_TOL, RerunResult, compare_numbers, read_report, report_options

OPTIONS = {"runs": 8, "seed": 0, "skip": ["faults"], "force": False, "acceptable_risk": 0.05}


def _doc(**meta):
    return {"format": "refloat-dossier/1", "meta": {"scenario_toml": 'name = "x"\n', "options": OPTIONS, **meta},
            "verdict": {"status": "safe", "sentence": "ok", "reasons": []}, "numbers": {"lift.max_ascent_rate_m_s": 0.4}}


def _html(doc, tmp_path, name="r.html"):
    # as the renderer writes it: <, > and & escaped inside the script
    text = json.dumps(doc).replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
    path = tmp_path / name
    path.write_text(f'<!doctype html><html lang="en"><head><meta charset="utf-8"><title>x</title></head><body>'
                    f'<script type="application/json" id="refloat-dossier">{text}</script></body></html>', encoding="utf-8")
    return path


def test_read_report_returns_the_embedded_dossier(tmp_path):
    doc = _doc(scenario_toml='name = "a</script>&b"\n')
    assert read_report(_html(doc, tmp_path)) == doc


@pytest.mark.parametrize("text, message", [
    ("<html><body><p>hello</p></body></html>", "not a refloat report"),
    ('<script type="application/json" id="refloat-dossier">{not json</script>', "not valid JSON"),
    ('<script type="application/json" id="refloat-dossier">{"format": "other/2"}</script>', "format 'other/2'"),
    ('<script type="application/json" id="refloat-dossier">{"format": "refloat-dossier/1", "meta": {}}</script>',
     "lacks meta.scenario_toml"),
    ('<script type="application/json" id="refloat-dossier">{}</script>' * 2, "holds 2 dossiers"),
    ('<script id="refloat-dossier">{"format": "refloat-dossier/1"}</script>', "not a refloat report"),  # not JSON-typed
])
def test_read_report_refuses_what_is_not_one_report(tmp_path, text, message):
    path = tmp_path / "r.html"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(RefloatError, match=message) as exc:
        read_report(path)
    assert "\n" not in str(exc.value) and str(exc.value).startswith(f"--rerun {path}")


def test_read_report_refuses_a_folder_a_missing_file_and_binary(tmp_path):
    with pytest.raises(RefloatError, match="is a folder"):
        read_report(tmp_path)
    with pytest.raises(RefloatError, match="no such file"):
        read_report(tmp_path / "nope.html")
    (tmp_path / "b.html").write_bytes(b"\xff\xfe\x00binary")
    with pytest.raises(RefloatError, match="not a refloat report"):
        read_report(tmp_path / "b.html")


def test_report_options_of_a_computed_report_and_refusal_of_a_folder_report(tmp_path):
    assert report_options(_doc(), "r.html") == OPTIONS
    with pytest.raises(RefloatError, match="made from a result folder.*refloat run x.toml"):
        report_options(_doc(options={}, command="refloat run x.toml"), "r.html")


def test_compare_numbers_tolerances_and_missing_keys():
    base = 0.398
    assert compare_numbers({"a": base}, {"a": base * (1 + 0.5 * REL_TOL)}) == []
    assert compare_numbers({"a": base}, {"a": base * (1 + 10 * REL_TOL)}) == [("a", base, base * (1 + 10 * REL_TOL))]
    assert compare_numbers({"z": 0.0}, {"z": 0.5 * ABS_TOL}) == []
    assert compare_numbers({"z": 0.0}, {"z": 10 * ABS_TOL}) != []
    assert compare_numbers({"a": 1, "b": 2.0}, {"a": 1.0, "c": 3.0}) == [("b", 2.0, None), ("c", None, 3.0)]
    assert compare_numbers({"n": None}, {"n": None}) == []
    assert compare_numbers({"n": None}, {"n": 0.0}) == [("n", None, 0.0)]
    assert compare_numbers({"f": True}, {"f": 1}) == [("f", True, 1)]  # a flag is not a number
    assert compare_numbers({"s": "safe"}, {"s": "unsafe"}) == [("s", "safe", "unsafe")]


def test_rerun_result_text():
    ok = RerunResult("r.html", 3, [])
    assert ok.ok and ok.text() == "rerun of r.html: all 3 numbers match"
    bad = RerunResult("r.html", 3, [("lift.max_ascent_rate_m_s", 0.5, 0.398)])
    assert not bad.ok
    assert bad.text().splitlines() == ["rerun of r.html: 1 of 3 numbers differ",
                                       "  lift.max_ascent_rate_m_s: report 0.5, rerun 0.398"]
