"""Regenerate the example dossiers of docs/examples/ and their screenshots, or check that they still reproduce.

Each example is one ``refloat report`` command, run as printed from the root of the checkout through
the installed ``refloat`` (so the command embedded in the page is the one printed here, and it can be
run again from a checkout). Beside each page go two screenshots taken in headless Chromium: the first
screen (``NAME-first-screen.png``) and the Monte Carlo risk section (``NAME-risk.png``).

    python scripts/report_examples.py                 # regenerate every example and its screenshots
    python scripts/report_examples.py fishing-40t-120m-clay   # one of them
    python scripts/report_examples.py --list          # print the commands
    python scripts/report_examples.py --screenshots-only   # retake the screenshots of the pages as they are
    python scripts/report_examples.py --check         # rerun each page: exit 1 if a number changed

``--check`` runs ``refloat report --rerun`` on each page, which recomputes the dossier from the
scenario and options the page embeds and compares every embedded number; it also refuses a page
whose embedded format or refloat version is not the installed one. The screenshots need Chromium
(``apt-get install chromium``) and Playwright (the test extra).
"""

from __future__ import annotations

import argparse
import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES_DIR = ROOT / "docs" / "examples"

# name -> the command that writes docs/examples/<name>.html (run from the root of the checkout)
EXAMPLES = {
    # the paper's pontoon, 250 m, as packaged (paper mode: lumped bags, the supervisor)
    "velayudhan2018-250m": "refloat report velayudhan2018-250m",
    # one of our own lifts (examples/lifts/, docs/design.md): a 40 t fishing boat from 120 m of clay, run with the
    # hardware of physical mode (per-bag gas, spill, orifice valves, a finite supply) and its uncertainty table
    "fishing-40t-120m-clay": "refloat report examples/lifts/fishing-40t-120m-clay.toml --mode physical",
}



def example_path(name):
    """The page of one example [path]."""
    return EXAMPLES_DIR / f"{name}.html"


def screenshot_paths(name):
    """(first screen, risk section) screenshots of one example [paths]."""
    return EXAMPLES_DIR / f"{name}-first-screen.png", EXAMPLES_DIR / f"{name}-risk.png"


def _refloat():
    exe = shutil.which("refloat", path=str(Path(sys.executable).parent)) or shutil.which("refloat")
    if exe is None:
        raise SystemExit("report_examples: the refloat command is not installed (pip install -e '.[report]')")
    return exe


def _report_pages():
    """tests/browser/report_pages.py: the one place that knows how to open a report in Chromium."""
    spec = importlib.util.spec_from_file_location("report_pages", ROOT / "tests" / "browser" / "report_pages.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def generate(name):
    """Run an example's command into docs/examples/<name>.html; print the verdict line."""
    out = example_path(name).relative_to(ROOT)
    args = [_refloat(), *EXAMPLES[name].split()[1:], "--out", str(out), "--overwrite"]
    print(f"$ {' '.join(['refloat', *args[1:]])}", flush=True)
    proc = subprocess.run(args, cwd=ROOT, stdout=subprocess.PIPE, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"report_examples: {name}: refloat report failed ({proc.returncode})")
    print(proc.stdout.strip())


def screenshots(names):
    """The first screen and the risk section of each example, as a person opening the file sees them."""
    pages = _report_pages()
    exe = pages.chromium_path()
    if exe is None:
        raise SystemExit("report_examples: no Chromium for the screenshots (apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=exe, args=pages.CHROMIUM_ARGS)
        try:
            for name in names:
                opened = pages.open_report(browser, example_path(name))
                problems = opened.problems() + [f"request {url}" for url in opened.foreign_requests()]
                if problems:
                    raise SystemExit(f"report_examples: {name}: the page is not clean in Chromium: {problems}")
                first, risk = screenshot_paths(name)
                pages.screenshot_first_screen(opened.page, first)
                pages.screenshot_section(opened.page, "risk", risk)
                opened.page.close()
                print(f"wrote {first.relative_to(ROOT)}, {risk.relative_to(ROOT)}")
        finally:
            browser.close()


def check(names):
    """Rerun each example page; the number of pages that no longer reproduce [int]."""
    from refloat import __version__
    from refloat.errors import RefloatError
    from refloat.report.rerun import read_report

    bad = 0
    for name in names:
        path = example_path(name)
        if not path.is_file():
            print(f"{name}: {path.relative_to(ROOT)} is missing (python scripts/report_examples.py {name})")
            bad += 1
            continue
        try:
            version = read_report(path, option="--check")["meta"]["refloat_version"]
        except RefloatError as exc:  # not a dossier, or one of another format
            print(f"{exc}; regenerate it (python scripts/report_examples.py {name})")
            bad += 1
            continue
        if version != __version__:
            print(f"{name}: the page was written by refloat {version}, this is {__version__}: "
                  f"regenerate it (python scripts/report_examples.py {name})")
            bad += 1
            continue
        proc = subprocess.run([_refloat(), "report", "--rerun", str(path.relative_to(ROOT))], cwd=ROOT,
                              stdout=subprocess.PIPE, text=True)
        print(proc.stdout.strip())
        bad += proc.returncode != 0
    return bad


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", metavar="NAME", help=f"examples to do (default all: {', '.join(EXAMPLES)})")
    parser.add_argument("--check", action="store_true", help="rerun each page and compare its numbers; exit 1 on a change")
    parser.add_argument("--list", action="store_true", help="print the commands and exit")
    parser.add_argument("--no-screenshots", action="store_true", help="write the pages only")
    parser.add_argument("--screenshots-only", action="store_true", help="retake the screenshots of the pages as they are")
    args = parser.parse_args(argv)
    unknown = [name for name in args.names if name not in EXAMPLES]
    if unknown:
        parser.error(f"unknown example {unknown[0]!r}; choose from {', '.join(EXAMPLES)}")
    names = args.names or list(EXAMPLES)
    if args.list:
        for name in names:
            print(f"{EXAMPLES[name]} --out {example_path(name).relative_to(ROOT)}")
        return 0
    if args.check:
        bad = check(names)
        print(f"{len(names) - bad} of {len(names)} example pages reproduce")
        return 1 if bad else 0
    EXAMPLES_DIR.mkdir(parents=True, exist_ok=True)
    for name in [] if args.screenshots_only else names:
        generate(name)
    if not args.no_screenshots:
        screenshots(names)
    return 0


if __name__ == "__main__":
    sys.exit(main())
