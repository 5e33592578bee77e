"""Without the report's extra, `refloat report` says what to install before it computes anything."""

import sys

import pytest
from click.testing import CliRunner

from refloat.apps.cli import main
from refloat.errors import RefloatError
from refloat.report.html import REPORT_HINT, require_libraries


def _block(monkeypatch, package):
    """Make ``import package`` (and of any of its modules already imported) raise ImportError."""
    for name in [n for n in sys.modules if n == package or n.startswith(package + ".")] + [package]:
        monkeypatch.setitem(sys.modules, name, None)


@pytest.mark.parametrize("missing, tables", [("plotly", False), ("jinja2", False), ("pandas", True), ("pyarrow", True)])
def test_a_missing_library_is_named_with_the_install_hint(monkeypatch, missing, tables):
    _block(monkeypatch, missing)
    with pytest.raises(RefloatError) as exc:
        require_libraries(tables=tables)
    assert f"({missing} is missing)" in str(exc.value) and REPORT_HINT in str(exc.value)


def test_the_tables_are_not_needed_without_the_monte_carlo_part(monkeypatch):
    _block(monkeypatch, "pandas")
    require_libraries(tables=False)


def test_the_command_stops_before_simulating(monkeypatch, tmp_path):
    _block(monkeypatch, "pandas")
    monkeypatch.chdir(tmp_path)
    calls = []
    monkeypatch.setattr("refloat.report.compute.compute_bundle", lambda *a, **k: calls.append(a))
    out = CliRunner().invoke(main, ["report", "velayudhan2018-250m", "--out", "r.html"])
    assert out.exit_code == 2, out.output
    assert "pandas is missing" in out.output and REPORT_HINT in out.output
    assert calls == [] and list(tmp_path.iterdir()) == []
    # with the Monte Carlo part skipped, pandas is not asked for
    monkeypatch.setattr("refloat.report.compute.compute_bundle",
                        lambda *a, **k: (_ for _ in ()).throw(RefloatError("stop: reached the computation")))
    out = CliRunner().invoke(main, ["report", "velayudhan2018-250m", "--out", "r.html", "--skip", "montecarlo"])
    assert out.exit_code == 2 and "stop: reached the computation" in out.output, out.output
