"""Regenerate the battery tables of docs/faults.md from `refloat faults`, or check them.

    python scripts/faults_doc.py           # run both batteries, rewrite the marked tables
    python scripts/faults_doc.py --check   # run them, exit 1 if a marked table differs

Each table sits between ``<!-- begin:NAME -->`` and ``<!-- end:NAME -->`` markers; NAME says
which battery (``250`` the packaged pontoon, ``closed`` the closed-bag example lift) and which
section of its battery.md (``overview`` or ``table``). The reading around the tables is prose
and is checked by eye against the new tables.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "faults.md"
BATTERIES = {
    "250": "velayudhan2018-250m",
    "closed": str(ROOT / "examples" / "lifts" / "closed-bags-10t-60m-sand.toml"),
}
SECTIONS = {"overview": "## Overview", "table": "## Table"}


def section_table(markdown, heading):
    """The first markdown table after ``heading`` in a battery.md."""
    after = markdown.split(heading + "\n", 1)[1]
    rows = []
    for line in after.splitlines():
        if line.startswith("|"):
            rows.append(line)
        elif rows:
            break
    return "\n".join(rows)


def run_battery(scenario, out):
    subprocess.run(["refloat", "faults", scenario, "--out", str(out), "--no-figures"], check=True,
                   stdout=subprocess.DEVNULL)
    return (out / "battery.md").read_text()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="compare, do not write; exit 1 on a difference")
    args = ap.parse_args(argv)
    doc = DOC.read_text()
    new = doc
    with tempfile.TemporaryDirectory() as tmp:
        for name, scenario in BATTERIES.items():
            md = run_battery(scenario, Path(tmp) / name)
            for key, heading in SECTIONS.items():
                marker = f"{name}-{key}"
                pattern = re.compile(rf"(<!-- begin:{marker} -->\n)(.*?)(\n<!-- end:{marker} -->)", re.S)
                if pattern.search(new):
                    table = section_table(md, heading)
                    new = pattern.sub(lambda m: m.group(1) + table + m.group(3), new)
    if args.check:
        if new != doc:
            print("docs/faults.md: the battery tables differ from `refloat faults`; run scripts/faults_doc.py")
            return 1
        print("docs/faults.md tables match `refloat faults`")
        return 0
    DOC.write_text(new)
    print("docs/faults.md tables rewritten" if new != doc else "docs/faults.md tables already current")
    return 0


if __name__ == "__main__":
    sys.exit(main())
