"""The summary's peaks are taken at the integration step; the series can be written there too."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from refloat.apps.cli import main

PEAKS = [  # (summary key, CSV column, |.|)
    ("max_abs_pitch_deg", "pitch_deg", True),
    ("max_abs_pitch_rate_deg_s", "pitch_rate_deg_s", True),
    ("max_ascent_rate_m_s", "ascent_rate_m_s", False),
]


def _run(tmp_path, *args):
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["run", "--no-figures", "--out", str(out), *args])
    return res, out


def _peaks(out):
    summary = json.loads((out / "summary.json").read_text())
    table = np.genfromtxt(out / "timeseries.csv", delimiter=",", names=True)
    csv = {col: float(np.max(np.abs(table[col]) if absolute else table[col])) for _, col, absolute in PEAKS}
    return summary, csv, table


def test_series_at_the_step_peak_where_the_summary_does(tmp_path):
    res, out = _run(tmp_path, "--set", "simulation.duration_s=300", "--output-interval", "step")
    assert res.exit_code == 0, res.output
    summary, csv, table = _peaks(out)
    assert np.diff(table["time_s"][:3]) == pytest.approx([0.1, 0.1])
    for key, col, _ in PEAKS:
        # the CSV holds 6 significant digits
        assert csv[col] == pytest.approx(summary[key], rel=1e-5), key
    assert summary["metrics_sampling"] == {"integration_step_s": 0.1, "output_interval_s": pytest.approx(0.1),
                                           "note": "peaks and series both sampled at the integration step (0.1 s)"}


def test_the_default_series_misses_the_breakout_spike_and_the_summary_says_so(tmp_path):
    res, out = _run(tmp_path, "--set", "simulation.duration_s=300")
    assert res.exit_code == 0, res.output
    summary, csv, _ = _peaks(out)
    # the pitch-rate spike at breakout lasts well under the 1 s output interval
    assert csv["pitch_rate_deg_s"] < 0.5 * summary["max_abs_pitch_rate_deg_s"]
    m = summary["metrics_sampling"]
    assert (m["integration_step_s"], m["output_interval_s"]) == (0.1, 1.0)
    assert "peaks taken at every integration step (0.1 s)" in m["note"] and "every 1 s" in m["note"]


def test_physical_mode_writes_at_its_own_finer_step(tmp_path):
    res, out = _run(tmp_path, "--mode", "physical", "--set", "physical.time_step_s=0.05",
                    "--set", "simulation.duration_s=300", "--output-interval", "step")
    assert res.exit_code == 0, res.output
    summary, csv, table = _peaks(out)
    assert table["time_s"][1] == pytest.approx(0.05)
    assert summary["metrics_sampling"]["integration_step_s"] == 0.05
    for key, col, _ in PEAKS:
        assert csv[col] == pytest.approx(summary[key], rel=1e-5), key


@pytest.mark.parametrize(("value", "message"), [
    ("0.25", "--output-interval: 0.25 s must be a whole number (>= 1) of integration steps (0.1 s); give e.g. 0.2"),
    ("0.05", "--output-interval: 0.05 s must be a whole number (>= 1) of integration steps (0.1 s); give e.g. 0.1"),
    ("-1", "--output-interval: -1 s must be a whole number"),
    ("often", "--output-interval: 'often' is not a number of seconds"),
])
def test_bad_output_interval_is_one_line_and_writes_nothing(tmp_path, value, message):
    res, out = _run(tmp_path, "--output-interval", value)
    assert res.exit_code == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {message}"), res.stderr
    assert not out.exists()
