"""Fixtures of the browser tests: one report, made once, opened in Debian's headless Chromium.

The report under test is written once per session by the installed ``refloat report`` command on a
small lift (``REPORT_SCENARIO``); ``REFLOAT_REPORT_HTML=path`` tests an existing report instead (a
docs/examples page, a report someone sent).

Without Chromium or Playwright the browser tests skip, saying what to install; with
``REFLOAT_BROWSER_REQUIRED=1`` (set by ``.ci/run``) they fail instead, so that CI cannot pass
without having looked at the page. Screenshots and PDFs go to ``$REFLOAT_ARTIFACTS`` (default
``build/test-artifacts/`` of the checkout, which git ignores).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from browser.report_pages import CHROMIUM_ARGS, chromium_path, open_report, refloat_report

ROOT = Path(__file__).resolve().parents[2]

# a 2-bag box in 40 m: every part of the dossier (lift, compare, faults, a 20-run study) in seconds
REPORT_SCENARIO = ROOT / "examples" / "lifts" / "box-2t5-40m-sand.toml"
REPORT_ARGS = ("--runs", "20", "--seed", "0")


def _unavailable(reason):
    """Skip, or fail when CI requires the browser tests to run."""
    if os.environ.get("REFLOAT_BROWSER_REQUIRED") == "1":
        pytest.fail(f"{reason} (REFLOAT_BROWSER_REQUIRED=1: the browser tests must run)", pytrace=False)
    pytest.skip(reason)


@pytest.fixture(scope="session")
def artifacts_dir():
    """Where screenshots and printed PDFs are kept for a person to look at [path]."""
    path = Path(os.environ.get("REFLOAT_ARTIFACTS") or ROOT / "build" / "test-artifacts")
    path.mkdir(parents=True, exist_ok=True)
    return path


@pytest.fixture(scope="session")
def report_file(tmp_path_factory):
    """The HTML report under test [path]: ``refloat report`` of the small lift, run once."""
    given = os.environ.get("REFLOAT_REPORT_HTML")
    if given:
        path = Path(given)
        assert path.is_file(), f"REFLOAT_REPORT_HTML={given}: no such file"
        return path.resolve()
    out = tmp_path_factory.mktemp("report") / f"{REPORT_SCENARIO.stem}.html"
    return refloat_report(REPORT_SCENARIO, *REPORT_ARGS, out=out)


@pytest.fixture(scope="session")
def browser():
    """A headless system Chromium driven by Playwright, for the whole session."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _unavailable("Playwright is not installed (pip install '.[test]')")
    exe = chromium_path()
    if exe is None:
        _unavailable("no Chromium (apt-get install chromium; or set REFLOAT_CHROMIUM to its path)")
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS)
        yield browser
        browser.close()


@pytest.fixture(scope="module")
def report_page(browser, report_file):
    """The report under test, opened once per test module (tests that change the page open their own)."""
    opened = open_report(browser, report_file)
    yield opened
    opened.page.close()
