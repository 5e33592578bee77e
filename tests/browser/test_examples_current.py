"""The example dossiers of docs/examples/ are there, current, and clean in a browser.

scripts/report_examples.py writes them; a page embeds its format and the refloat version that wrote
it, so a page older than the installed refloat (or of another dossier format) is caught here and
regenerated with the script. ``scripts/report_examples.py --check`` goes further and reruns every
number (minutes; not a test).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
from browser.report_pages import SECTION_IDS, open_report

from refloat import __version__
from refloat.report.blocks import DOSSIER_FORMAT
from refloat.report.rerun import read_report

ROOT = Path(__file__).resolve().parents[2]


def _script():
    spec = importlib.util.spec_from_file_location("report_examples", ROOT / "scripts" / "report_examples.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


SCRIPT = _script()
NAMES = list(SCRIPT.EXAMPLES)


def test_the_packaged_case_and_an_own_lift_are_examples():
    assert "velayudhan2018-250m" in NAMES
    assert any(SCRIPT.EXAMPLES[name].startswith("refloat report examples/lifts/") for name in NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_the_example_page_is_current(name):
    path = SCRIPT.example_path(name)
    assert path.is_file(), f"{path.relative_to(ROOT)} is missing: python scripts/report_examples.py {name}"
    dossier = read_report(path)  # refuses a page of another dossier format
    assert dossier["format"] == DOSSIER_FORMAT
    assert dossier["meta"]["refloat_version"] == __version__, (
        f"{name} was written by refloat {dossier['meta']['refloat_version']}, this is {__version__}: "
        f"python scripts/report_examples.py {name}")
    # written by the script's own command, so that the page says how to make it again
    assert dossier["meta"]["command"].startswith(SCRIPT.EXAMPLES[name]), dossier["meta"]["command"]
    assert dossier["meta"]["scenario_name"] == name
    assert dossier["numbers"]
    for shot in SCRIPT.screenshot_paths(name):
        assert shot.is_file() and shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f"{shot.relative_to(ROOT)} missing"


@pytest.mark.parametrize("name", NAMES)
def test_the_example_page_is_clean_in_the_browser(browser, name):
    path = SCRIPT.example_path(name)
    if not path.is_file():
        pytest.fail(f"{path.relative_to(ROOT)} is missing: python scripts/report_examples.py {name}")
    opened = open_report(browser, path)
    try:
        assert opened.problems() == []
        assert opened.foreign_requests() == []
        ids = opened.page.evaluate("() => Array.from(document.querySelectorAll('section.dossier-section')).map(s => s.id)")
        assert ids == list(SECTION_IDS)
    finally:
        opened.page.close()
