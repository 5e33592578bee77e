"""Regenerate the lift-survey numbers of docs/design.md from the survey's recorded output.

The survey paragraph of docs/design.md sits between ``<!-- design-numbers: survey -->`` and
``<!-- /design-numbers -->``. Its numbers come from one run of the printed survey command,
recorded by the survey's ``--json`` in ``docs/data/lift-survey.json`` (every row: the lift, its
mode, its outcome and the numbers it was judged on). The survey costs 80 simulated lifts
(13-22 s measured once the closed loop is compiled, 99 s with the first compile of both modes),
so it is run only by ``--write`` and ``--rerun``; ``--check`` simulates nothing: it rebuilds
the paragraph from the record and compares (tests/integration/test_design_numbers.py runs it).

    python scripts/design_numbers.py            # print the block, from the record
    python scripts/design_numbers.py --write    # rerun the survey, rewrite the record and docs/design.md
    python scripts/design_numbers.py --check    # exit 1 (with a diff) if docs/design.md differs from the record
    python scripts/design_numbers.py --rerun    # rerun the survey: exit 1 if a lift's outcome left the record
"""

from __future__ import annotations

import argparse
import difflib
import json
import re
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DESIGN = ROOT / "docs" / "design.md"
RECORD = ROOT / "docs" / "data" / "lift-survey.json"
SURVEY = "python scripts/lift_survey.py --lifts 40 --seed 1 --mode both"
MODES = ("paper", "physical")

_BLOCK = re.compile(r"(<!-- design-numbers: (?P<name>[a-z-]+) -->\n)(?P<body>.*?)(<!-- /design-numbers -->)", re.S)


def run_survey(out):
    """Run :data:`SURVEY` as printed, recording it in ``out`` [the survey's exit status]."""
    args = [sys.executable, *SURVEY.split()[1:], "--json", str(out)]
    # the table is not needed here and the progress lines are the survey's own
    proc = subprocess.run(args, cwd=ROOT, stdout=subprocess.DEVNULL)
    if not Path(out).is_file():
        raise SystemExit(f"design_numbers: '{SURVEY}' wrote no record (exit {proc.returncode})")
    return proc.returncode


def load_record(path=RECORD):
    """The recorded survey [dict], or exit saying how to make it."""
    if not path.is_file():
        raise SystemExit(f"design_numbers: no {path.relative_to(ROOT)}; run python scripts/design_numbers.py --write")
    record = json.loads(path.read_text(encoding="utf-8"))
    if record.get("command") != SURVEY:
        raise SystemExit(f"design_numbers: {path.relative_to(ROOT)} records '{record.get('command')}', not "
                         f"'{SURVEY}'; run python scripts/design_numbers.py --write")
    return record


def _hull(row):
    return (f"{row['mass_kg'] / 1000:.3g} t {row['shape']} {row['length_m']:g} × {row['breadth_m']:g} m, "
            f"{row['water_depth_m']:.0f} m, {row['soil'].replace('_', ' ')}, {row['bags']} bags")


def _why(row):
    """What broke, without the numbers of one lift: 'never held the target band', 'bags.count: ...pitch...'."""
    if row["outcome"] == "refused":
        field, _, message = row["why"].partition(":")
        # the plan check's message names the limit first; its numbers are the lift's own
        said = re.sub(r"\s*\([^)]*\d[^)]*\)", "", message.split(" at ")[0].split(":")[0]).strip()
        return f"refused on `{field.strip()}` ({said})"
    return re.sub(r"\s*-?\d[\d.]*.*$", "", row["verdict"].split(":", 1)[1]).strip()


def survey_block(record):
    """The survey paragraph of docs/design.md from a recorded survey [markdown text]."""
    rows = record["rows"]
    total = Counter(r["outcome"] for r in rows)
    by_mode = {m: Counter(r["outcome"] for r in rows if r["mode"] == m) for m in MODES}
    n = len(rows)

    def counts(c):
        return ", ".join(f"{c[k]} {k.lower()}" for k in ("safe", "refused", "UNSAFE") if c[k])

    lines = [f"**Lift survey** (`{SURVEY}`: random lifts of 2–200 t, 30–600 m, 2–24 bags, no gains, no "
             f"positions; every row in `{RECORD.relative_to(ROOT)}`, written by "
             "`python scripts/design_numbers.py --write`): "
             f"{total['safe']} of {n} runs are safe, {total['refused']} refused by the plan check and "
             f"{total['UNSAFE']} unsafe{', so the survey exits 1' if total['UNSAFE'] else ''}. "
             + "; ".join(f"{m} mode: {counts(by_mode[m])}" for m in MODES).capitalize() + ".", ""]
    groups = {}
    for r in rows:
        if r["outcome"] != "safe":
            groups.setdefault((r["outcome"], _why(r)), {}).setdefault(r["lift"], []).append(r)
    for (outcome, why), lifts in sorted(groups.items(), key=lambda kv: (kv[0][0] != "UNSAFE", kv[0][1])):
        runs = sum(len(v) for v in lifts.values())
        entries = []
        for lift, mine in lifts.items():
            modes = " and ".join(r["mode"] for r in mine)
            final = [r["summary"].get("final_depth_m") for r in mine if r.get("summary")]
            settled = "".join(f", settled at {d:.1f} m for a target at {mine[0]['target_depth_m']:g} m" for d in final
                              if d is not None and outcome == "UNSAFE")
            entries.append(f"{lift} ({_hull(mine[0])}; {modes}{settled})")
        lines.append(f"- {runs} {'UNSAFE' if outcome == 'UNSAFE' else 'refused'} "
                     f"{'run' if runs == 1 else 'runs'}, {why}: " + "; ".join(entries) + ".")
    return "\n".join(lines) + "\n"


def doc_blocks(text=None):
    """``{name: body}`` of the generated blocks of docs/design.md."""
    text = DESIGN.read_text(encoding="utf-8") if text is None else text
    return {m.group("name"): m.group("body") for m in _BLOCK.finditer(text)}


def rewrite(text, new):
    """docs/design.md text with the named blocks replaced."""
    missing = set(new) - set(doc_blocks(text))
    if missing:
        raise SystemExit(f"design_numbers: docs/design.md has no block {sorted(missing)}")
    return _BLOCK.sub(lambda m: m.group(1) + new.get(m.group("name"), m.group("body")) + m.group(4), text)


def outcome_changes(old, new):
    """Lifts whose outcome differs between two records [list of str]."""
    before = {(r["lift"], r["mode"]): r["verdict"] for r in old["rows"]}
    after = {(r["lift"], r["mode"]): r["verdict"] for r in new["rows"]}
    return [f"{lift} {mode}: {before.get((lift, mode))} -> {after.get((lift, mode))}"
            for lift, mode in sorted(set(before) | set(after))
            if before.get((lift, mode), "").split(":")[0] != after.get((lift, mode), "").split(":")[0]]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--write", action="store_true", help="rerun the survey, rewrite the record and docs/design.md")
    group.add_argument("--check", action="store_true", help="exit 1 with a diff if docs/design.md differs from the record")
    group.add_argument("--rerun", action="store_true", help="rerun the survey: exit 1 if an outcome left the record")
    args = parser.parse_args(argv)
    text = DESIGN.read_text(encoding="utf-8")
    if args.write:
        RECORD.parent.mkdir(parents=True, exist_ok=True)
        run_survey(RECORD)
        DESIGN.write_text(rewrite(text, {"survey": survey_block(load_record())}), encoding="utf-8")
        print(f"rewrote {RECORD.relative_to(ROOT)} and the survey block of {DESIGN.relative_to(ROOT)}")
        return 0
    if args.rerun:
        with tempfile.TemporaryDirectory() as tmp:
            run_survey(Path(tmp) / "survey.json")
            changes = outcome_changes(load_record(), json.loads((Path(tmp) / "survey.json").read_text(encoding="utf-8")))
        if changes:
            print("the survey no longer gives its record (python scripts/design_numbers.py --write):\n  "
                  + "\n  ".join(changes))
            return 1
        print(f"{SURVEY} still gives {RECORD.relative_to(ROOT)}")
        return 0
    new = {"survey": survey_block(load_record())}
    if args.check:
        updated = rewrite(text, new)
        if updated != text:
            sys.stdout.writelines(difflib.unified_diff(text.splitlines(True), updated.splitlines(True),
                                                       "docs/design.md", "from the record"))
            return 1
        print("docs/design.md's survey numbers match docs/data/lift-survey.json")
        return 0
    print(new["survey"], end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
