"""Regenerate the numbers of README.md from the commands printed beside them.

Every number of the README's results section sits in a block between
``<!-- readme-numbers: NAME -->`` and ``<!-- /readme-numbers -->``; the block prints the
command that gives its numbers, and this script runs that command and rewrites the
block from the command's own output files (``reproduction.json``, ``compare.json``,
``risk.json``).

    python scripts/readme_numbers.py            # print the blocks
    python scripts/readme_numbers.py --write    # rewrite README.md
    python scripts/readme_numbers.py --check    # exit 1 (with a diff) if README.md differs

The printed commands are run as printed (with ``--out`` pointed at a temporary folder,
which changes no number) through the installed ``refloat``. ``--fast`` is the test's
shortcut: the same runs through the library in this process (the same engine, so the same
numbers; tests/integration/test_readme_numbers.py checks the two agree). The Monte Carlo command runs as
printed either way.
"""

from __future__ import annotations

import argparse
import difflib
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"

REPRODUCE = "refloat reproduce velayudhan2018 --mode both"
COMPARE_PAPER = "refloat compare velayudhan2018-250m"
COMPARE_PHYSICAL = "refloat compare velayudhan2018-250m --mode physical"
MONTECARLO = "refloat montecarlo velayudhan2018-250m --mode physical --runs 200"

_BLOCK = re.compile(r"(<!-- readme-numbers: (?P<name>[a-z-]+) -->\n)(?P<body>.*?)(<!-- /readme-numbers -->)", re.S)


# --- running the commands -------------------------------------------------------------------------


def _refloat(command, out):
    """Run a printed ``refloat ...`` command with ``--out out``; stdout is discarded."""
    exe = shutil.which("refloat")
    if exe is None:
        raise SystemExit("readme_numbers: the refloat command is not installed (pip install -e .)")
    args = [exe, *command.split()[1:], "--out", str(out)]
    proc = subprocess.run(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"readme_numbers: '{' '.join(args)}' failed ({proc.returncode}): {proc.stderr.strip()[-500:]}")


def reproduction_summaries(fast=False):
    """``{mode: {scenario: summary}}`` of ``refloat reproduce velayudhan2018 --mode both``."""
    if fast:
        from refloat.apps.reproduce import PAPERS
        from refloat.simulation import run_scenario
        from refloat.scenario import load_scenario

        return {mode: {name: run_scenario(load_scenario(name, {"mode": mode})).summary
                       for name in PAPERS["velayudhan2018"]} for mode in ("paper", "physical")}
    with tempfile.TemporaryDirectory() as tmp:
        _refloat(REPRODUCE, Path(tmp) / "out")
        return json.loads((Path(tmp) / "out" / "reproduction.json").read_text(encoding="utf-8"))["results"]


def uncontrolled_summaries(fast=False):
    """``{mode: summary}`` of the uncontrolled row of ``refloat compare`` in each mode."""
    out = {}
    for mode, command in (("paper", COMPARE_PAPER), ("physical", COMPARE_PHYSICAL)):
        if fast:  # compare runs each controller on its own: the uncontrolled run alone is the same run
            from refloat.simulation import run_scenario
            from refloat.scenario import load_scenario

            sc = load_scenario("velayudhan2018-250m", {"mode": mode})
            out[mode] = run_scenario(sc, "uncontrolled").summary
            continue
        with tempfile.TemporaryDirectory() as tmp:
            _refloat(command, Path(tmp) / "out")
            out[mode] = json.loads((Path(tmp) / "out" / "compare.json").read_text(encoding="utf-8"))["uncontrolled"]
    return out


def montecarlo_risk():
    """``risk.json`` of the printed Monte Carlo command."""
    with tempfile.TemporaryDirectory() as tmp:
        _refloat(MONTECARLO + " --no-figures", Path(tmp) / "out")
        return json.loads((Path(tmp) / "out" / "risk.json").read_text(encoding="utf-8"))


# --- the blocks ------------------------------------------------------------------------------------


def _n(value):
    """103341.7 -> '103 341.70' (the README's thousands separator)."""
    return f"{value:,.2f}".replace(",", " ")


def _row(case, s):
    def num(key, fmt, unit, zero=None):
        v = s.get(key)
        if v is None:
            return "not reached" if key == "time_to_target_s" else "—"
        if zero is not None and v == 0:
            return zero
        return f"{format(v, fmt)}{unit}"

    return (f"| {case} | {num('time_to_target_s', '.0f', ' s')} | {num('overshoot_m', '.2f', ' m', zero='0 m')} | "
            f"{num('max_ascent_rate_m_s', '.2f', ' m/s')} | {num('max_abs_pitch_deg', '.1f', '°')} | "
            f"{_n(s['required_lift_force_n'])} N | {num('breakout_time_s', '.0f', ' s')} |")


def reproduction_block(results):
    from refloat.apps.reproduce import _ROWS

    paper = {key: text for key, _, text in _ROWS}  # what [V18] reports, as refloat's reproduction table prints it
    lines = [f"`{REPRODUCE}` on this repository (see `docs/paper-mode.md` and",
             "`docs/physical-mode.md` for every modelling choice the paper leaves open):", "",
             "| case | time to target (±1 m) | overshoot | max ascent rate | max pitch | lift force | breakout |",
             "|---|---|---|---|---|---|---|",
             f"| paper [V18] | {paper['time_to_target_s']} s | {paper['overshoot_m']} | {paper['max_ascent_rate_m_s']} m/s | "
             f"{paper['max_abs_pitch_deg']}° | {paper['required_lift_force_n']} N | {paper['breakout_time_s']} s |"]
    for mode in ("paper", "physical"):
        for name, s in results[mode].items():
            depth = re.sub(r"^(\d+)m$", r"\1 m", name.rsplit("-", 1)[-1])  # velayudhan2018-250m -> 250 m
            lines.append(_row(f"{depth}, {mode} mode", s))
    return "\n".join(lines) + "\n"


def _ending(s):
    when = f"{s['end_time_s']:.0f} s"
    reason = s["termination_reason"]
    if reason == "surfaced":  # paper mode ends at the surface
        return f"it surfaces at {when}"
    if not s.get("broached"):
        return f"the run ends ({reason}) at {when}"
    # physical mode goes on through the surface phase
    text = f"it broaches at {s['surfaced_time_s']:.0f} s"
    if s.get("gas_vented_surface_kg"):
        text += ", its open bags capsize and vent"
    if reason == "resank":
        return text + f", and it sinks back onto the seabed at {s['impact_speed_m_s']:.1f} m/s, ending {reason} at {when}"
    return text + f"; the run ends ({reason}) at {when}"


def uncontrolled_block(summaries):
    p, q = summaries["paper"], summaries["physical"]
    return (f"Without control the same pontoon rises at up to {p['max_ascent_rate_m_s']:.1f} m/s in paper mode "
            f"(`{COMPARE_PAPER}`; {_ending(p)}), with only the linear damping of eq. (8) to brake it, and at "
            f"{q['max_ascent_rate_m_s']:.2f} m/s in physical mode, where quadratic drag limits the ascent "
            f"(`{COMPARE_PHYSICAL}`; {_ending(q)}).\n")


def montecarlo_block(risk):
    def pct(name):
        f = risk["failures"][name]
        lo, hi = f["wilson95"]
        return f"{100 * f['probability']:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}] %"

    study = risk["study"]
    return (f"`{MONTECARLO}` samples the {len(study['uncertain'])} uncertain inputs of the packaged table that act in "
            f"physical mode and finds that {pct('overshoot_over_limit')} of the lifts rise more than "
            f"{risk['limits']['overshoot_limit_m']:g} m above the target (`overshoot_over_limit`, Wilson 95 % interval), "
            f"{pct('broached')} reach the surface and {pct('any_failure')} fail in some way "
            "(`docs/montecarlo.md` defines each failure).\n")


def blocks(fast=False, only=None):
    """``{name: text}`` of every README block (or of ``only``)."""
    makers = {
        "reproduction": lambda: reproduction_block(reproduction_summaries(fast)),
        "uncontrolled": lambda: uncontrolled_block(uncontrolled_summaries(fast)),
        "montecarlo": lambda: montecarlo_block(montecarlo_risk()),
    }
    return {name: make() for name, make in makers.items() if only is None or name in only}


def readme_blocks(text=None):
    """``{name: text}`` of the blocks as they stand in README.md."""
    text = README.read_text(encoding="utf-8") if text is None else text
    return {m.group("name"): m.group("body") for m in _BLOCK.finditer(text)}


def rewrite(text, new):
    """README text with the named blocks replaced."""
    missing = set(new) - set(readme_blocks(text))
    if missing:
        raise SystemExit(f"readme_numbers: README.md has no block {sorted(missing)}")
    return _BLOCK.sub(lambda m: m.group(1) + new.get(m.group("name"), m.group("body")) + m.group(4), text)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="rewrite README.md")
    parser.add_argument("--check", action="store_true", help="exit 1 with a diff if README.md differs")
    parser.add_argument("--fast", action="store_true", help="the runs through the library in this process (the test's shortcut)")
    parser.add_argument("--only", nargs="*", help="blocks to regenerate (default: all)")
    args = parser.parse_args(argv)
    text = README.read_text(encoding="utf-8")
    new = blocks(args.fast, args.only)
    updated = rewrite(text, new)
    if args.write:
        README.write_text(updated, encoding="utf-8")
        print(f"rewrote {', '.join(new)} in {README}")
        return 0
    if args.check:
        if updated != text:
            sys.stdout.writelines(difflib.unified_diff(text.splitlines(True), updated.splitlines(True), "README.md", "regenerated"))
            return 1
        print("README.md numbers match their commands")
        return 0
    for name, body in new.items():
        print(f"<!-- {name} -->\n{body}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
