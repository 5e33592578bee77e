"""The examples of the documentation run as written (PyBaMM's test_scripts, for the README).

Every ```python block of README.md and docs/api.md is run in a fresh namespace, in a
temporary working folder (the examples write results/ and figures). A block that raises
fails its test; the README's API example is also checked against what its comments say.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
#: Documents whose python blocks are examples.
DOCUMENTS = ("README.md", "docs/api.md")
_BLOCK = re.compile(r"^```python\n(.*?)^```", re.M | re.S)


def python_blocks(document):
    """(first line number, code) of every ```python block of a Markdown file."""
    text = (ROOT / document).read_text(encoding="utf-8")
    return [(text.count("\n", 0, m.start()) + 2, m.group(1)) for m in _BLOCK.finditer(text)]


BLOCKS = [(doc, line, code) for doc in DOCUMENTS for line, code in python_blocks(doc)]
#: The README runs full-length lifts as a user would start them; docs/api.md's examples are short.
CASES = [pytest.param(doc, line, code, id=f"{doc}:{line}", marks=[pytest.mark.slow] if doc == "README.md" else [])
         for doc, line, code in BLOCKS]


def test_the_documents_have_examples():
    assert {doc for doc, _, _ in BLOCKS} == set(DOCUMENTS)
    assert python_blocks("README.md"), "the README's Python API section has no python block"


def run_block(document, line, code, folder, monkeypatch):
    monkeypatch.chdir(folder)
    namespace = {"__name__": "__example__"}
    exec(compile(code, f"{document}:{line}", "exec"), namespace)  # noqa: S102  (the examples are ours)
    return namespace


@pytest.mark.parametrize("document, line, code", CASES)
def test_example_runs_as_written(document, line, code, tmp_path, monkeypatch):
    run_block(document, line, code, tmp_path, monkeypatch)


@pytest.mark.slow
def test_the_readme_api_example_does_what_its_comments_say(tmp_path, monkeypatch):
    import json

    import numpy as np

    line, code = next((n, c) for n, c in python_blocks("README.md") if "refloat.Simulation(" in c)
    ns = run_block("README.md", line, code, tmp_path, monkeypatch)
    result = ns["result"]
    assert ns["scenario"].seabed.breakout_factor == 0.35 and ns["scenario"].bags.count == 7
    assert result.termination_reason == "end_time"
    target = ns["scenario"].site.target_depth_m
    assert abs(result.depth_m[-1] - target) <= ns["scenario"].simulation.target_band_m  # held at the target
    # the summary's peak is taken at every step, the series every output interval (1 s): at most a
    # few percent apart on this smooth ascent, never with the series above
    peak = result.summary[0]["max_ascent_rate_m_s"]
    assert 0.95 * peak <= np.max(result.ascent_rate_m_s) <= peak + 1e-12
    assert len(ns["table"]) == len(result.time) and {"run", "time_s", "depth_m"} <= set(ns["table"].columns)
    assert (tmp_path / "depth.png").stat().st_size > 0
    out = tmp_path / "results" / "api-example"
    manifest = json.loads((out / "manifest.json").read_text())
    assert set(manifest["files"]) >= {"timeseries.csv", "summary.json", "scenario.toml", "figures/fig09_height.png"}


def test_the_controller_example_of_docs_api_fills_as_its_comment_says(tmp_path, monkeypatch):
    line, code = next((n, c) for n, c in python_blocks("docs/api.md") if "class Fill" in c)
    ns = run_block("docs/api.md", line, code, tmp_path, monkeypatch)
    result = ns["result"]
    assert result.controller == "Fill" and result.termination_reason == "end_time"
    # on the seabed the whole time, so the volume is the integral of the constant inflow: 0.05 m^3/s x t
    assert result.attached.min() == 1.0
    assert result.gas_volume_m3 == pytest.approx(0.05 * result.time, rel=1e-12, abs=1e-12)
