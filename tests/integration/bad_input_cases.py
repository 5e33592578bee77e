"""The bad-input battery: one list of cases for ``tests/integration/test_bad_input.py`` and ``scripts/bad_input_table.py``.

Each case is a command a user might type with one thing wrong. Every one must end with
exit code 2 (a run stopped by a signal: 130), exactly one line of output that names the
field (or option, or file) at fault, no traceback, and nothing written. Commands run in a
scratch folder that holds the files a case needs (``case.toml``: the 250 m scenario cut to
5 s and edited; ``sup.fis``: the packaged supervisor, edited; ``old/``: an earlier result),
all named relative to it.

Most cases run in the test's own process through click's runner. Those whose fault lies in
the process (``Case.how``) run as their own ``python -m refloat.apps.cli`` process
(:func:`run_apart`): ``"unprivileged"`` without root's right to read and write any file (as a
user, not root, would run it: ``setpriv`` drops CAP_DAC_OVERRIDE when the tests run as root),
``"sigint"`` / ``"sigterm"`` with that signal sent once the run is under way, and
``"concurrent"`` as two processes started together on the same ``--out``, of which one must
write its result and the other refuse (its line is the case's answer). The status lines a
run prints on stderr (its progress, the notice that the loop compiles) are not part of the answer.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import signal
import stat
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

__all__ = ["CASES", "Case", "command_text", "prepare", "snapshot", "run_apart"]


@dataclass(frozen=True)
class Case:
    """One bad input.

    id : short name (test id and table row).
    what : the input, in words, for the table.
    args : the command line after ``refloat`` (files relative to the scratch folder).
    expect : text the one output line must contain (it names the field at fault).
    edits : (old, new) text replacements making ``case.toml`` from the packaged scenario.
    setup : extra files: ``"fis"`` (sup.fis), ``"fis-corrupt"``, ``"fis-truncated"``, ``"fis-no-rules"``, ``"fis-nul"``, ``"toml-nul"``, ``"symlink-loop"`` (``loop.toml``, a link to itself),
        ``"no-uncertainty"`` (``case.toml`` without its ``[uncertainty]`` table), ``"old-result"`` (a non-empty ``old/``), ``"a-file"`` (a plain file ``afile``),
        ``"other-study"`` (``mc/`` holding another Monte Carlo study), ``"latin1"``, ``"not-a-result"``
        (``notres/``, a folder of other files), ``"old-version-result"`` (``run/``, a run result whose
        manifest names refloat 0.0.1), ``"unmanifested-result"`` (``run/`` without a manifest), ``"report-html"`` (an earlier ``r.html``).
        Encodings, sizes and kinds of file (:data:`FILE_SETUPS`): ``"utf16"``, ``"bom"``, ``"crlf"``, ``"cr-only"``,
        ``"tabs"`` (``case.toml`` so encoded or laid out), ``"latin1-comment"``, ``"empty-toml"``, ``"comments-toml"``,
        ``"big-toml"`` (50 MB), ``"spaced-path"`` (``case.toml`` moved to ``my lifts/läft 1.toml``), ``"fifo"``
        (``pipe.toml``, a named pipe), ``"folder-scenario"`` (``lift.toml/``, a folder), ``"unreadable-toml"``,
        ``"fis-bom"``, ``"fis-utf16"``, ``"fis-crlf"``, ``"fis-latin1"``, ``"fis-10k"`` (10 000 rule lines),
        ``"fis-big"`` (20 MB), ``"fis-empty"``, ``"unreadable-fis"``, ``"ro-dir"`` (``ro/``, a folder nobody may
        write in), ``"unicode-old-result"`` (``mes résultats/``, an earlier result).
    subprocess : also run through the installed ``refloat`` executable.
    code : the exit code (2; 130 for a run stopped by a signal).
    how : ``"cli"`` (in this process), or run as a process of its own: ``"unprivileged"``, ``"sigint"``,
        ``"sigterm"``, ``"concurrent"`` (see the module's docstring).
    """

    id: str
    what: str
    args: tuple
    expect: str
    edits: tuple = ()
    setup: tuple = ()
    subprocess: bool = False
    code: int = 2
    how: str = "cli"


RUN = ("run", "case.toml", "--out", "out", "--no-figures")
#: [[faults]] entries go in before [physical.controller] (TOML: arrays of tables at the top level)
FAULTS_AT = "[physical.controller]            # pinned"
TO_PHYSICAL = ('mode = "paper"', 'mode = "physical"')
#: The [vessel] line after which a case puts its trapped-air pocket.
TRAPPED_AT = "compressibility_n_m = 0.0\n"


def _faults(*entries):
    """The edit putting ``[[faults]]`` entries (TOML bodies) into case.toml."""
    return (FAULTS_AT, "".join(f"[[faults]]\n{e}\n\n" for e in entries) + FAULTS_AT)


def _uncertain_faults(*entries):
    """The edit putting ``[[uncertainty.faults]]`` entries (TOML bodies) into case.toml (after its [uncertainty])."""
    return (FAULTS_AT, "".join(f"[[uncertainty.faults]]\n{e}\n\n" for e in entries) + FAULTS_AT)


#: A 1 % per-bag leak, triggered anywhere in the first 1500 s.
LEAK_ENTRY = ('kind = "bag_leak"\nprobability = 0.01\nper = "bag"\narea_m2 = 0.0005\n'
              'at_s = { dist = "uniform", low = 0.0, high = 1500.0 }')
MC = ("montecarlo", "case.toml", "--runs", "4", "--out", "mc")
VALIDATE = ("validate", "case.toml")
PHYS = "[physical]\n"

CASES = [
    # --- non-finite numbers (TOML literals and --set) ------------------------------------
    Case("inf-mass", "vessel.mass_kg = inf in the file", RUN, "vessel.mass_kg: must be a finite number (got inf)",
         edits=(("mass_kg = 9320.0", "mass_kg = inf"),), subprocess=True),
    Case("nan-lift-x", "bags.lift_x_m = nan in the file", RUN, "bags.lift_x_m: must be a finite number (got nan)",
         edits=(("lift_x_m = 0.10 ", "lift_x_m = nan "),)),
    Case("nan-cg-x", "vessel.cg_x_m = nan in the file", RUN, "vessel.cg_x_m: must be a finite number (got nan)",
         edits=(("cg_x_m = 0.0", "cg_x_m = nan"),)),
    Case("minus-inf-valve", "physical.valves.diameter_m = -inf", VALIDATE,
         "physical.valves.diameter_m: must be a finite number (got -inf)",
         edits=(("valves.diameter_m = 0.2 ", "valves.diameter_m = -inf "),)),  # the pinned pontoon valve
    Case("inf-duration", "simulation.duration_s = inf", VALIDATE, "simulation.duration_s: must be a finite number",
         edits=(("duration_s = 5.0", "duration_s = inf"),)),
    Case("nan-uncertainty", "a NaN mean in the [uncertainty] table", VALIDATE,
         "uncertainty.bags.lift_x_m.normal.mean: must be a finite number (got nan)",
         edits=(('mean = 0.10, sd = 0.03', 'mean = nan, sd = 0.03'),)),
    Case("set-nan", "--set vessel.mass_kg=nan", ("run", "case.toml", "--out", "out", "--set", "vessel.mass_kg=nan"),
         "--set vessel.mass_kg=nan: must be a finite number (got nan)"),
    Case("set-inf-validate", "validate with --set site.water_depth_m=inf",
         ("validate", "case.toml", "--set", "site.water_depth_m=inf"), "--set site.water_depth_m=inf: must be a finite number"),
    # --- missing, unknown, mistyped, out of range ----------------------------------------
    Case("missing-field", "vessel.mass_kg left out", RUN, "vessel.mass_kg: required field is missing",
         edits=(("mass_kg = 9320.0\n", ""),)),
    Case("missing-bag-position", "a [[physical.bags]] entry without x_m", VALIDATE,
         "physical.bags.0.x_m: required field is missing",
         edits=(("[physical.controller]", "[[physical.bags]]\ndiameter_m = 1.2\n\n[physical.controller]"),)),
    Case("typo-key", "mas_kg instead of mass_kg", RUN, "vessel.mas_kg: unknown key; did you mean 'mass_kg'?",
         edits=(("mass_kg = 9320.0", "mas_kg = 9320.0"),)),
    Case("typo-section", "[vesel] instead of [vessel]", RUN, "vesel: unknown key; did you mean 'vessel'?",
         edits=(("[vessel]", "[vesel]"),)),
    Case("negative-mass", "vessel.mass_kg = -9320", RUN, "vessel.mass_kg: input should be greater than 0",
         edits=(("mass_kg = 9320.0", "mass_kg = -9320.0"),)),
    Case("absurd-mass", "vessel.mass_kg = 1e308 (finite, but no vessel weighs that)", RUN,
         "vessel.mass_kg: 1e+308 kg is beyond any vessel; give at most 1e+09 kg",
         edits=(("mass_kg = 9320.0", "mass_kg = 1e308"),), subprocess=True),
    Case("set-absurd-length", "--set vessel.length_m=1e300", ("run", "case.toml", "--out", "out", "--set", "vessel.length_m=1e300"),
         "--set vessel.length_m=1e300: 1e+300 m is beyond any vessel; give at most 1000 m"),
    # trapped air (B4): physical mode only, at most the hull's displacement, finite
    Case("trapped-air-paper", "vessel.trapped_air_m3 = 0.01 in a paper-mode file", RUN,
         "vessel.trapped_air_m3: paper mode has no trapped air", edits=((TRAPPED_AT, TRAPPED_AT + "trapped_air_m3 = 0.01\n"),)),
    Case("trapped-air-larger-than-hull", "physical mode, vessel.trapped_air_m3 = 2 (the hull displaces 1.187 m³)", RUN,
         "vessel.trapped_air_m3: the 2 m³ pocket is larger than the hull's displacement",
         edits=(TO_PHYSICAL, (TRAPPED_AT, TRAPPED_AT + "trapped_air_m3 = 2.0\n"))),
    Case("trapped-air-nan", "vessel.trapped_air_m3 = nan", VALIDATE, "vessel.trapped_air_m3: must be a finite number (got nan)",
         edits=((TRAPPED_AT, TRAPPED_AT + "trapped_air_m3 = nan\n"),)),
    Case("zero-bags", "bags.count = 0", VALIDATE, "bags.count: input should be greater than or equal to 1",
         edits=(("count = 6 ", "count = 0 "),)),
    Case("fractional-bags", "bags.count = 6.5", VALIDATE, "bags.count: input should be a valid integer",
         edits=(("count = 6 ", "count = 6.5 "),)),
    Case("text-for-number", 'vessel.mass_kg = "heavy"', VALIDATE, "vessel.mass_kg: input should be a valid number",
         edits=(("mass_kg = 9320.0", 'mass_kg = "heavy"'),)),
    Case("unknown-soil", 'seabed.soil = "gravel"', RUN, "seabed.soil: input should be 'coarse_sand', 'fine_sand', 'clay', 'mud' or 'custom'",
         edits=(('soil = "custom"', 'soil = "gravel"'),)),
    Case("unknown-mode", 'mode = "fast"', VALIDATE, "mode: input should be 'paper' or 'physical'",
         edits=(('mode = "paper"', 'mode = "fast"'),)),
    Case("unknown-controller", 'controller.type = "lqr"', VALIDATE, "controller.type: input should be",
         edits=(('type = "supervisor"', 'type = "lqr"'),)),
    Case("dense-water", "site.water_density_kg_m3 = 1200", VALIDATE, "site.water_density_kg_m3: input should be less than 1100",
         edits=(("water_density_kg_m3 = 1025.0", "water_density_kg_m3 = 1200.0"),)),
    Case("breakout-factor-range", "seabed.breakout_factor = 5", VALIDATE,
         "seabed.breakout_factor: input should be less than or equal to 2",
         edits=(("breakout_factor = 0.3 ", "breakout_factor = 5.0 "),)),
    Case("weight-contingency-range", "vessel.weight_contingency = 1.5 (not a fraction)", RUN,
         "vessel.weight_contingency: 1.5 is not a fraction in [0, 1]",
         edits=(("weight_contingency = 0.0 ", "weight_contingency = 1.5 "),), subprocess=True),
    Case("breakout-contingency-nan", "--set seabed.breakout_contingency=nan",
         ("run", "case.toml", "--out", "out", "--set", "seabed.breakout_contingency=nan"),
         "--set seabed.breakout_contingency=nan: must be a finite number (got nan)"),
    Case("breakout-contingency-negative", "validate with seabed.breakout_contingency = -0.5", VALIDATE,
         "seabed.breakout_contingency: -0.5 is not a fraction in [0, 1]",
         edits=(("breakout_contingency = 0.0 ", "breakout_contingency = -0.5 "),)),
    Case("zero-duration", "simulation.duration_s = 0", VALIDATE, "simulation.duration_s: input should be greater than 0",
         edits=(("duration_s = 5.0", "duration_s = 0.0"),)),
    Case("shallow-seabed", "seabed above the target (water_depth_m = 5)", RUN,
         "site.target_depth_m: the target (10 m) must be shallower than the seabed",
         edits=(("water_depth_m = 250.0", "water_depth_m = 5.0"),)),
    Case("uncertainty-on-design", "an [uncertainty] entry on a controller setting", VALIDATE, "controller.sample_time_s",
         edits=(('"bags.lift_x_m" = {', '"controller.sample_time_s" = { dist = "uniform", low = 0.05, high = 0.1 }\n"bags.lift_x_m" = {'),)),
    # --- time grids ----------------------------------------------------------------------
    Case("step-mismatch", "simulation.time_step_s = 0.07 (does not divide 0.1 s)", RUN,
         "simulation.time_step_s: 0.07 s must divide controller.sample_time_s = 0.1 s",
         edits=(("time_step_s = 0.1", "time_step_s = 0.07"),)),
    Case("physical-step-too-long", "physical mode, physical.time_step_s = 0.2 with controller.sample_time_s = 0.1", VALIDATE,
         "physical.time_step_s: 0.2 s must divide controller.sample_time_s = 0.1 s; choose e.g. 0.1",
         edits=(('mode = "paper"', 'mode = "physical"'), (PHYS, PHYS + "time_step_s = 0.2\n"))),
    Case("sensor-interval", "physical mode, physical.sensors.sample_time_s = 0.15", VALIDATE,
         "physical.sensors.sample_time_s: 0.15 s must be a whole multiple of controller.sample_time_s",
         edits=(('mode = "paper"', 'mode = "physical"'), (PHYS, PHYS + "sensors.sample_time_s = 0.15\n"))),
    Case("mode-physical-sensor", "--mode physical on a file whose sensor interval does not nest in the sample time",
         ("validate", "case.toml", "--mode", "physical"),
         "--mode physical: physical.sensors.sample_time_s: 0.15 s must be a whole multiple",
         edits=((PHYS, PHYS + "sensors.sample_time_s = 0.15\n"),)),
    Case("output-interval", "simulation.output_interval_s below the step", VALIDATE, "simulation.output_interval_s",
         edits=(("output_interval_s = 1.0", "output_interval_s = 0.01"),)),
    Case("valve-lag", "physical.valves.time_constant_s = 0.01 with a 0.1 s step", VALIDATE, "physical.valves.time_constant_s",
         edits=((PHYS, PHYS + "time_step_s = 0.1\nvalves.time_constant_s = 0.01\n"),)),
    Case("capsize-tilt", "physical.surface.capsize_tilt_deg = 120 (a tilt beyond the vertical)", VALIDATE,
         "physical.surface.capsize_tilt_deg", edits=((PHYS, PHYS + "surface.capsize_tilt_deg = 120.0\n"),)),
    # --- the file itself -----------------------------------------------------------------
    Case("malformed-toml", "a section header without its ']'", RUN, "malformed TOML", edits=(("[vessel]", "[vessel"),)),
    Case("duplicate-key", "mass_kg given twice", VALIDATE, "Cannot overwrite a value (at line 17, column 17) in 'mass_kg = 9400.0'",
         edits=(("mass_kg = 9320.0\n", "mass_kg = 9320.0\nmass_kg = 9400.0\n"),)),
    Case("not-utf8", "a Latin-1 byte in the file", VALIDATE,
         "case.toml: cannot read the file (UnicodeDecodeError): byte 0xe1 at line 1, column 26 is not UTF-8", setup=("latin1",)),
    Case("toml-nul", "a NUL byte in the scenario file", VALIDATE,
         "case.toml: contains a NUL byte at line 15, column 5: not a text file", setup=("toml-nul",)),
    Case("missing-file", "a scenario file that does not exist", ("run", "nope.toml", "--out", "out"), "nope.toml: file not found"),
    Case("scenario-symlink-loop", "a scenario path that is a symbolic link to itself", ("run", "loop.toml", "--out", "out"),
         "loop.toml: is a symbolic-link loop", setup=("symlink-loop",)),
    Case("unknown-scenario", "a packaged name with a typo", ("run", "velayudhan2018-25m", "--out", "out"),
         "no packaged scenario named 'velayudhan2018-25m'; did you mean 'velayudhan2018-250m'?", subprocess=True),
    # --- --set ---------------------------------------------------------------------------
    Case("set-typo", "--set vessel.masss_kg=1", ("run", "velayudhan2018-250m", "--out", "out", "--set", "vessel.masss_kg=1"),
         "--set vessel.masss_kg=1: unknown key; did you mean 'mass_kg'?", subprocess=True),
    Case("set-typo-validate", "validate with --set seabed.breakout_factr=0.4",
         ("validate", "case.toml", "--set", "seabed.breakout_factr=0.4"),
         "--set seabed.breakout_factr=0.4: unknown key; did you mean 'breakout_factor'?"),
    Case("set-no-equals", "--set without '='", ("run", "case.toml", "--out", "out", "--set", "vessel.mass_kg"),
         "--set vessel.mass_kg: expected FIELD=VALUE"),
    Case("set-empty-name", "--set with an empty path segment", ("run", "case.toml", "--out", "out", "--set", "vessel..mass_kg=1"),
         "--set vessel..mass_kg=1: empty name in the dotted path"),
    Case("set-text", "--set vessel.mass_kg=abc", ("run", "case.toml", "--out", "out", "--set", "vessel.mass_kg=abc"),
         "--set vessel.mass_kg=abc: input should be a valid number"),
    Case("set-cross-field", "--set site.water_depth_m=5 (above the target)",
         ("run", "case.toml", "--out", "out", "--set", "site.water_depth_m=5"),
         "--set site.water_depth_m=5: site.target_depth_m: the target (10 m) must be shallower"),
    Case("set-mode-step", "--mode physical --set physical.time_step_s=0.2",
         ("run", "case.toml", "--out", "out", "--mode", "physical", "--set", "physical.time_step_s=0.2"),
         "--set physical.time_step_s=0.2: 0.2 s must divide controller.sample_time_s"),
    Case("set-conflict", "--set of a field and then of a field inside it",
         ("run", "case.toml", "--out", "out", "--set", "vessel.mass_kg=1", "--set", "vessel.mass_kg.x=2"),
         "--set vessel.mass_kg.x=2: an earlier --set gave mass_kg a value"),
    # --- --actual: the plant is not the plan ---------------------------------------------
    Case("actual-typo", "--actual vessel.masss_kg=9400",
         ("run", "case.toml", "--out", "out", "--actual", "vessel.masss_kg=9400"),
         "--actual vessel.masss_kg: unknown key; did you mean 'mass_kg'?"),
    Case("actual-ignored", "--actual of a field paper mode does not read",
         ("run", "case.toml", "--out", "out", "--actual", "physical.valves.diameter_m=0.2"),
         "--actual physical.valves.diameter_m: a paper-mode run does not read it"),
    Case("actual-nan", "--actual vessel.mass_kg=nan", ("run", "case.toml", "--out", "out", "--actual", "vessel.mass_kg=nan"),
         "--actual vessel.mass_kg: must be a finite number (got nan)"),
    Case("actual-controller", "--actual of a controller field",
         ("run", "case.toml", "--out", "out", "--actual", "controller.smc.eta_m_s=0.1"),
         "--actual controller.smc.eta_m_s: not a property of the plant"),
    # --- output folders ------------------------------------------------------------------
    Case("existing-out", "--out names a folder holding an earlier result", ("run", "case.toml", "--out", "old"),
         "--out old: folder exists and is not empty; choose another --out or add --overwrite", setup=("old-result",),
         subprocess=True),
    Case("out-is-file", "--out names a file", ("run", "case.toml", "--out", "afile"), "--out afile: is a file, not a folder",
         setup=("a-file",)),
    Case("out-under-file", "--out below a file", ("run", "case.toml", "--out", "afile/sub"),
         "--out afile/sub: afile is a file, so the folder cannot be created", setup=("a-file",)),
    Case("out-unwritable", "--out where nothing can be written (/proc)", ("run", "case.toml", "--out", "/proc/refloat-out"),
         "--out /proc/refloat-out: cannot write in /proc", subprocess=True),
    Case("out-empty", "--out '' (an empty path, which names no folder)", ("run", "case.toml", "--out", ""),
         "Invalid value for '--out': an empty path names no folder; give one, e.g. --out results/lift", subprocess=True),
    Case("report-out-empty", "report --out ''", ("report", "case.toml", "--out", ""),
         "Invalid value for '--out': an empty path names no file; give one, e.g. --out report.html"),
    Case("montecarlo-out-empty", "montecarlo --out ''", ("montecarlo", "case.toml", "--runs", "2", "--out", ""),
         "Invalid value for '--out': an empty path names no folder"),
    Case("compare-existing-out", "compare into an earlier result", ("compare", "case.toml", "--out", "old"),
         "--out old: folder exists and is not empty", setup=("old-result",)),
    Case("reproduce-existing-out", "reproduce into an earlier result", ("reproduce", "velayudhan2018", "--out", "old"),
         "--out old: folder exists and is not empty", setup=("old-result",)),
    Case("reproduce-unknown-paper", "reproduce a paper refloat does not know", ("reproduce", "velayudhan2019", "--out", "out"),
         "PAPER: no paper named 'velayudhan2019'"),
    Case("montecarlo-other-study", "montecarlo into the folder of another study",
         ("montecarlo", "case.toml", "--runs", "3", "--out", "mc"), "--out mc: holds a different study", setup=("other-study",)),
    Case("sweep-existing-out", "sweep into a folder of other files",
         ("sweep", "case.toml", "--set", "bags.count=6,7", "--out", "old"), "--out old: exists and is not empty",
         setup=("old-result",)),
    Case("montecarlo-mode-physical", "montecarlo --mode physical on a file whose sensor interval does not nest",
         ("montecarlo", "case.toml", "--mode", "physical", "--runs", "2", "--out", "mc"),
         "--mode physical: physical.sensors.sample_time_s: 0.15 s must be a whole multiple",
         edits=((PHYS, PHYS + "sensors.sample_time_s = 0.15\n"),)),
    Case("montecarlo-nothing-uncertain", "montecarlo of a plan without an [uncertainty] table (every run the nominal lift)",
         ("montecarlo", "case.toml", "--runs", "4", "--out", "mc"),
         "nothing in the study is uncertain (it has no [uncertainty] table", setup=("no-uncertainty",)),
    Case("montecarlo-zero-runs", "montecarlo --runs 0", ("montecarlo", "case.toml", "--runs", "0", "--out", "mc"),
         "Invalid value for '--runs'"),
    Case("montecarlo-runs-memory", "montecarlo --runs 1000000000000 (results larger than the memory)",
         ("montecarlo", "case.toml", "--runs", "1000000000000", "--out", "mc"),
         "--runs 1000000000000: the results need about", subprocess=True),
    Case("montecarlo-scheduler-unreachable", "montecarlo --scheduler of an address no Dask scheduler listens on",
         ("montecarlo", "case.toml", "--runs", "2", "--out", "mc", "--scheduler", "tcp://127.0.0.1:9"),
         "--scheduler tcp://127.0.0.1:9: cannot connect"),
    # --- the fault battery (refloat faults) ----------------------------------------------
    Case("faults-unknown-kind", "faults --kinds with a misspelt kind",
         ("faults", "case.toml", "--kinds", "bag_leek", "--out", "out"), "--kinds: unknown 'bag_leek'; did you mean 'bag_leak'?",
         subprocess=True),
    Case("faults-unknown-moment", "faults --moments with a moment the battery has not",
         ("faults", "case.toml", "--moments", "surface", "--out", "out"), "--moments: unknown 'surface'"),
    Case("faults-uncontrolled", "faults --controllers uncontrolled (a kind that does not lift)",
         ("faults", "case.toml", "--controllers", "uncontrolled", "--out", "out"), "--controllers: 'uncontrolled' does not lift"),
    Case("faults-no-charges", "faults --kinds charge_misfire on a plan without charges",
         ("faults", "case.toml", "--kinds", "charge_misfire", "--out", "out"), "the plan has no gas-generator charges (physical.supply.charges)"),
    Case("faults-own-faults", "faults on a plan that has [[faults]] of its own",
         ("faults", "case.toml", "--out", "out"), "[[faults]] of its own; the battery adds one fault at a time",
         edits=(('mode = "paper"', 'mode = "physical"'), (PHYS, '[[faults]]\nkind = "compressor_trip"\nat_s = 50.0\n\n' + PHYS))),
    Case("faults-existing-out", "faults into an earlier result", ("faults", "case.toml", "--out", "old"),
         "--out old: folder exists and is not empty", setup=("old-result",)),
    # --- options -------------------------------------------------------------------------
    Case("unknown-option", "a misspelt option", ("run", "case.toml", "--outt", "out"), "No such option '--outt'"),
    Case("bad-mode-option", "--mode fast", ("run", "case.toml", "--mode", "fast", "--out", "out"), "Invalid value for '--mode'"),
    # --- faults ([[faults]], physical mode only) ------------------------------------------
    Case("fault-paper-mode", "a [[faults]] entry in a paper-mode scenario", RUN,
         "faults: faults are modelled in physical mode only (paper mode has lumped bags and ideal actuators); "
         'set mode = "physical" or remove [[faults]]',
         edits=(_faults('kind = "bag_leak"\nbag = 2\nat_s = 600.0\narea_m2 = 0.001'),), subprocess=True),
    Case("fault-bag-missing", "a leak on bag 7 of a 6-bag plan", RUN,
         "faults.0.bag: bag 7 does not exist (the plan has 6 bags, numbered 1-6)",
         edits=(TO_PHYSICAL, _faults('kind = "bag_leak"\nbag = 7\nat_s = 600.0\narea_m2 = 0.001')), subprocess=True),
    Case("fault-charge-missing", "a misfire of a charge the supply does not have", VALIDATE,
         "faults.0.charge: charge 1 does not exist (physical.supply.charges has no charges)",
         edits=(TO_PHYSICAL, _faults('kind = "charge_misfire"\ncharge = 1'))),
    Case("fault-kind-typo", "kind = \"bag_leek\"", VALIDATE, "faults.0.kind: unknown kind 'bag_leek'; did you mean 'bag_leak'?",
         edits=(TO_PHYSICAL, _faults('kind = "bag_leek"\nbag = 2\nat_s = 600.0'))),
    Case("fault-two-triggers", "a fault with at_s and on = \"breakout\"", VALIDATE,
         'faults.0: a bag_tear fault needs exactly one trigger of at_s, at_depth_m, on = "breakout" (got at_s and on)',
         edits=(TO_PHYSICAL, _faults('kind = "bag_tear"\nbag = 1\nat_s = 60.0\non = "breakout"'))),
    Case("fault-no-trigger", "a fault without a trigger", VALIDATE,
         "faults.0: a compressor_trip fault needs exactly one trigger of at_s, at_depth_m, on = \"breakout\" (got none)",
         edits=(TO_PHYSICAL, _faults('kind = "compressor_trip"'))),
    Case("fault-foreign-size", "a size another kind uses (bias_m on a leak)", VALIDATE,
         "faults.0.bias_m: unknown key; valid keys here: kind, bag, at_s, at_depth_m, on, delay_s, duration_s, area_m2",
         edits=(TO_PHYSICAL, _faults('kind = "bag_leak"\nbag = 2\nat_s = 600.0\narea_m2 = 0.001\nbias_m = 1.0'))),
    Case("fault-size-bound", "valve_slow with factor 0.5 (a slow valve is slower: > 1)", VALIDATE,
         "faults.0.factor: input should be greater than 1 (got 0.5)",
         edits=(TO_PHYSICAL, _faults('kind = "valve_slow"\nat_s = 10.0\nfactor = 0.5'))),
    Case("fault-nan-time", "at_s = nan", VALIDATE, "faults.0.at_s: must be a finite number (got nan)",
         edits=(TO_PHYSICAL, _faults('kind = "control_loss"\nat_s = nan'))),
    Case("fault-sling-duration", "a parted sling with a duration (it does not mend)", VALIDATE,
         "faults.0.duration_s: unknown key",
         edits=(TO_PHYSICAL, _faults('kind = "sling_parts"\nbag = 1\non = "breakout"\nduration_s = 30.0'))),
    Case("fault-too-many", "nine faults in one run", VALIDATE,
         "faults: 9 faults; at most 8 can be combined in one run, split them over several runs",
         edits=(TO_PHYSICAL, _faults(*['kind = "control_loss"\nat_s = 10.0'] * 9))),
    # --- faults in a Monte Carlo study ([[uncertainty.faults]], physical mode only) ---------
    Case("mc-fault-paper-mode", "a fault probability in a paper-mode study", MC,
         "uncertainty.faults: paper mode has no faults (its lumped bags have no valves, slings, supply or sensors to "
         "fail); remove [[uncertainty.faults]] or set mode = 'physical'",
         edits=(_uncertain_faults(LEAK_ENTRY),), subprocess=True),
    Case("mc-fault-probability", "probability = 1.5", MC,
         "uncertainty.faults.0.probability: input should be less than or equal to 1 (got 1.5)",
         edits=(TO_PHYSICAL, _uncertain_faults(LEAK_ENTRY.replace("probability = 0.01", "probability = 1.5")))),
    Case("mc-fault-bag-missing", "a leak drawn on bag 7 of a 6-bag plan", MC,
         "uncertainty.faults.0.bag: bag 7 does not exist (the plan has 6 bags); give 1 to 6",
         edits=(TO_PHYSICAL, _uncertain_faults(LEAK_ENTRY.replace('per = "bag"', 'per = "run"\nbag = 7')))),
    Case("mc-fault-support", "a leak area with a normal distribution (it must be > 0)", VALIDATE,
         "uncertainty.faults.0: area_m2 is a field that must be > 0 but dist = 'normal' can go below; use dist = "
         "'truncnormal' with low inside the bound",
         edits=(TO_PHYSICAL, _uncertain_faults(LEAK_ENTRY.replace(
             "area_m2 = 0.0005", 'area_m2 = { dist = "normal", mean = 0.0005, sd = 0.0002 }')))),
    Case("mc-fault-foreign-size", "a size another kind uses (bias_m on a leak)", VALIDATE,
         "uncertainty.faults.0: bias_m is not a field of bag_leak; remove it",
         edits=(TO_PHYSICAL, _uncertain_faults(LEAK_ENTRY + "\nbias_m = 1.0"))),
    Case("mc-fault-too-many", "two per-bag faults on 6 bags (12 > the 8 a run holds)", MC,
         "uncertainty.faults: a run could draw up to 12 faults (6 (bag_leak, per bag) + 6 (valve_stuck, per bag)) "
         "but holds at most 8",
         edits=(TO_PHYSICAL, _uncertain_faults(LEAK_ENTRY, 'kind = "valve_stuck"\nprobability = 0.01\nper = "bag"\n'
                                                           'on = "breakout"'))),
    Case("sweep-fault-field", "a sweep over a misspelt field of a fault entry",
         ("sweep", "case.toml", "--set", "uncertainty.faults.0.probabilty=0,0.1", "--out", "sw"),
         "--set uncertainty.faults.0.probabilty: unknown field of a [[uncertainty.faults]] entry; did you mean "
         "'probability'?"),
    # --- fuzzy files ---------------------------------------------------------------------
    Case("fis-corrupt", "a .fis with an unknown membership function", ("fis", "show", "sup.fis"),
         "unknown membership function type 'foomf'", setup=("fis-corrupt",), subprocess=True),
    Case("fis-truncated", "a .fis holding 5 of its 49 rules", ("fis", "eval", "sup.fis", "0.2", "-0.1"),
         "NumRules=49 but [Rules] holds 5 rule lines", setup=("fis-truncated",)),
    Case("fis-no-rules", "a .fis with NumRules=0 and no rule lines", ("fis", "eval", "sup.fis", "0.2", "-0.1"),
         "sup.fis: the system has no rules (NumRules=0 and an empty [Rules] section)", setup=("fis-no-rules",), subprocess=True),
    Case("fis-nul", "a NUL byte in a .fis file", ("fis", "show", "sup.fis"),
         "sup.fis: contains a NUL byte at line 14, column 5: not a text file", setup=("fis-nul",)),
    Case("fis-input-count", "fis eval with one input for a two-input system", ("fis", "eval", "velayudhan2018", "0.2"),
         "inputs: velayudhan2018 has 2 input(s), got 1 value(s)"),
    Case("fis-input-nan", "fis eval at NaN", ("fis", "eval", "velayudhan2018", "nan", "0"), "inputs: nan 0.0: every input must be a finite number"),
    Case("fis-input-text", "fis eval at a word", ("fis", "eval", "velayudhan2018", "zero", "0"), "Invalid value for 'INPUTS...'"),
    Case("fis-extension", "a fuzzy file with an unknown extension", ("fis", "show", "sup.txt"), "unknown file extension '.txt'",
         setup=("fis-txt",)),
    Case("fis-convert-missing", "convert a file that does not exist", ("fis", "convert", "nope.fis", "out.fll"),
         "nope.fis: cannot read file"),
    # --- the dossier (refloat report) ------------------------------------------------------
    Case("report-not-a-result", "report of a folder that is not a refloat result", ("report", "notres", "--out", "r.html"),
         "notres: not a refloat result", setup=("not-a-result",), subprocess=True),
    Case("report-old-version", "report of a result written by an older refloat", ("report", "run", "--out", "r.html"),
         "run: written by refloat 0.0.1", setup=("old-version-result",), subprocess=True),
    Case("report-no-manifest", "report of a result folder written before manifests", ("report", "run", "--out", "r.html"),
         "run: holds refloat run's files but no manifest.json", setup=("unmanifested-result",)),
    Case("report-out-under-file", "report --out under a plain file", ("report", "case.toml", "--out", "afile/r.html"),
         "--out afile/r.html: afile is a file, not a folder", setup=("a-file",)),
    Case("report-out-no-folder", "report --out in a folder that does not exist", ("report", "case.toml", "--out", "nodir/r.html"),
         "--out nodir/r.html: folder nodir does not exist", subprocess=True),
    Case("report-out-exists", "report --out of an existing file, no --overwrite", ("report", "case.toml", "--out", "r.html"),
         "--out r.html: file exists; choose another --out or add --overwrite", setup=("report-html",)),
    Case("report-out-folder", "report --out naming a folder", ("report", "case.toml", "--out", "old"),
         "--out old: is a folder", setup=("old-result",)),
    Case("report-keep-file", "report --keep naming a plain file", ("report", "case.toml", "--out", "r.html", "--keep", "afile"),
         "--keep afile: is a file", setup=("a-file",)),
    Case("report-runs-zero", "report --runs 0", ("report", "case.toml", "--runs", "0", "--out", "r.html"),
         "--runs: must be a whole number of at least 1 (got 0)"),
    Case("report-skip-unknown", "report --skip with an unknown part", ("report", "case.toml", "--skip", "faults,risk", "--out", "r.html"),
         "--skip: unknown part 'risk'; choose from compare, faults, montecarlo"),
    Case("report-risk-range", "report --acceptable-risk 5 (a percentage)",
         ("report", "case.toml", "--acceptable-risk", "5", "--out", "r.html"), "--acceptable-risk: must be a probability"),
    Case("report-dir-runs", "report of a computed folder with --runs", ("report", "old", "--runs", "10", "--out", "r.html"),
         "--runs: old is a folder of computed results", setup=("old-result",)),
    Case("rerun-not-a-report", "report --rerun of a file that is not a refloat report", ("report", "--rerun", "afile"),
         "--rerun afile: not a refloat report", setup=("a-file",)),
    Case("rerun-with-scenario", "report --rerun with a SCENARIO too", ("report", "case.toml", "--rerun", "r.html"),
         "--rerun: also given case.toml", setup=("report-html",)),
    Case("rerun-with-runs", "report --rerun with --runs", ("report", "--rerun", "r.html", "--runs", "5"),
         "--runs: --rerun takes the report's own options", setup=("report-html",)),
    # === a second look: what a newcomer tries on the second day ===============================
    # --- encodings and line ends -----------------------------------------------------------
    Case("utf16-scenario", "the scenario saved as UTF-16 (Windows Notepad's 'Unicode')", RUN,
         "case.toml: is UTF-16 text (Windows 'Unicode'); save it as UTF-8", setup=("utf16",), subprocess=True),
    Case("bom-scenario", "a UTF-8 byte-order mark (Notepad) and a negative mass: the BOM is read, the mass refused", RUN,
         "case.toml: vessel.mass_kg: input should be greater than 0 (got -9320.0)",
         edits=(("mass_kg = 9320.0", "mass_kg = -9320.0"),), setup=("bom",)),
    Case("crlf-scenario", "Windows CRLF line ends and a key given twice: the line is counted as with LF", VALIDATE,
         "Cannot overwrite a value (at line 17, column 17) in 'mass_kg = 9400.0'",
         edits=(("mass_kg = 9320.0\n", "mass_kg = 9320.0\nmass_kg = 9400.0\n"),), setup=("crlf",)),
    Case("cr-only-scenario", "classic Mac line ends (a bare CR) and a key given twice: the line is counted as with LF",
         VALIDATE, "Cannot overwrite a value (at line 17, column 17) in 'mass_kg = 9400.0'",
         edits=(("mass_kg = 9320.0\n", "mass_kg = 9320.0\nmass_kg = 9400.0\n"),), setup=("cr-only",)),
    Case("tab-indented-scenario", "every line indented by a tab, and a misspelt key", RUN,
         "case.toml: vessel.mas_kg: unknown key; did you mean 'mass_kg'?",
         edits=(("mass_kg = 9320.0", "mas_kg = 9320.0"),), setup=("tabs",)),
    Case("latin1-comment", "a degree sign saved in Latin-1 in a comment", VALIDATE,
         "byte 0xb0 at line 120, column 12 is not UTF-8 (Latin-1 or Windows-1252 text?); save the file as UTF-8",
         setup=("latin1-comment",)),
    Case("no-break-space", "a no-break space between a key and its '=' (pasted from a web page)", VALIDATE,
         "the line holds a no-break space (U+00A0), which TOML does not read as a space",
         edits=(("mass_kg = 9320.0", "mass_kg\u00a0= 9320.0"),)),
    Case("smart-quotes", "typographic quotes around a string (written in a word processor)", RUN,
         "the line holds a typographic quote (\u201c), which TOML does not read as \"",
         edits=(('soil = "custom"', "soil = \u201ccustom\u201d"),)),
    Case("fis-bom", "a .fis with a UTF-8 byte-order mark, evaluated with one input for two", ("fis", "eval", "sup.fis", "0.2"),
         "inputs: sup.fis has 2 input(s), got 1 value(s)", setup=("fis-bom",)),
    Case("fis-utf16", "a .fis saved as UTF-16", ("fis", "show", "sup.fis"), "sup.fis: is UTF-16 text (Windows 'Unicode')",
         setup=("fis-utf16",), subprocess=True),
    Case("fis-crlf-truncated", "a .fis with CRLF line ends holding 5 of its 49 rules", ("fis", "show", "sup.fis"),
         "NumRules=49 but [Rules] holds 5 rule lines", setup=("fis-crlf",)),
    Case("fis-latin1", "a .fis in Latin-1 (older MATLAB on Windows) with an unknown membership function",
         ("fis", "show", "sup.fis"), "unknown membership function type 'foomf'", setup=("fis-latin1",)),
    # --- sizes -----------------------------------------------------------------------------
    Case("empty-scenario", "an empty scenario file", VALIDATE,
         "case.toml: the file is empty; write the scenario in it", setup=("empty-toml",)),
    Case("comments-only-scenario", "a scenario file of comments only", RUN,
         "case.toml: holds no settings (only comments or blank lines)", setup=("comments-toml",)),
    Case("scenario-50mb", "a 50 MB scenario file (a log appended to it)", RUN,
         "case.toml: is 48 MiB, far more than any scenario file (at most 10 MiB)", setup=("big-toml",)),
    Case("scenario-dev-zero", "/dev/zero as the scenario (it never ends)", ("validate", "/dev/zero"),
         "/dev/zero: is a device, not a regular file", subprocess=True),
    Case("scenario-dev-null", "/dev/null as the scenario", ("run", "/dev/null", "--out", "out"),
         "/dev/null: is a device, not a regular file"),
    Case("name-1mb", "a name of 1 MB (the result folders are named after it)", RUN,
         "case.toml: name: 1048576 characters; give a name of at most 120",
         edits=(('name = "velayudhan2018-250m"', 'name = "' + "x" * 2**20 + '"'),)),
    Case("name-with-slash", 'name = "lift/2" (it names the result folder)', VALIDATE,
         "case.toml: name: 'lift/2' cannot name a folder", edits=(('name = "velayudhan2018-250m"', 'name = "lift/2"'),)),
    Case("fis-10k-lines", "a .fis of 10 000 rule lines under NumRules=49", ("fis", "show", "sup.fis"),
         "NumRules=49 but [Rules] holds 10000 rule lines", setup=("fis-10k",)),
    Case("fis-20mb", "a 20 MB .fis", ("fis", "eval", "sup.fis", "0.2", "-0.1"),
         "sup.fis: is 19 MiB, far more than any fuzzy file (at most 10 MiB)", setup=("fis-big",)),
    Case("fis-empty", "an empty .fis", ("fis", "show", "sup.fis"), "sup.fis line 1: missing '[System]' section",
         setup=("fis-empty",)),
    # --- odd values ------------------------------------------------------------------------
    Case("subnormal-mass", "vessel.mass_kg = 1e-320 (a subnormal float)", RUN,
         "vessel.mass_kg: 9.99989e-321 kg is no heavier than the 1217 kg of water the hull displaces",
         edits=(("mass_kg = 9320.0", "mass_kg = 1e-320"),)),
    Case("floating-hull", "vessel.mass_kg = 1000 (lighter than the water it displaces)", RUN,
         "vessel.mass_kg: 1000 kg is no heavier than the 1217 kg of water the hull displaces",
         edits=(("mass_kg = 9320.0", "mass_kg = 1000.0"),), subprocess=True),
    Case("negative-zero-mass", "vessel.mass_kg = -0.0", VALIDATE, "vessel.mass_kg: input should be greater than 0 (got -0.0)",
         edits=(("mass_kg = 9320.0", "mass_kg = -0.0"),)),
    Case("huge-int-count", "bags.count = 99999999999999999999 (beyond 64 bits)", VALIDATE,
         "bags.count: input should be less than or equal to 200", edits=(("count = 6 ", "count = 99999999999999999999 "),)),
    Case("huge-seed", "--set simulation.seed=99999999999999999999 (beyond 64 bits)",
         ("run", "case.toml", "--out", "out", "--set", "simulation.seed=99999999999999999999"),
         "--set simulation.seed=99999999999999999999: input should be less than or equal to 9223372036854775807"),
    Case("negative-seed", "simulation.seed = -1", VALIDATE, "simulation.seed: input should be greater than or equal to 0",
         edits=(("seed = 0\n", "seed = -1\n"),)),
    Case("bool-mass", "vessel.mass_kg = true", RUN,
         "case.toml: vessel.mass_kg: input should be a number, not the boolean true", edits=(("mass_kg = 9320.0", "mass_kg = true"),)),
    Case("bool-count", "bags.count = false", VALIDATE, "bags.count: input should be a number, not the boolean false",
         edits=(("count = 6 ", "count = false "),)),
    Case("set-bool", "--set site.water_depth_m=true", ("run", "case.toml", "--out", "out", "--set", "site.water_depth_m=true"),
         "--set site.water_depth_m=true: input should be a number, not the boolean true"),
    Case("mass-with-unit", 'vessel.mass_kg = "10 t" (a unit in the value)', VALIDATE,
         "vessel.mass_kg: input should be a valid number, unable to parse string as a number (got '10 t')",
         edits=(("mass_kg = 9320.0", 'mass_kg = "10 t"'),)),
    Case("set-unit-suffix", "--set site.water_depth_m=250m", ("run", "case.toml", "--out", "out", "--set", "site.water_depth_m=250m"),
         "--set site.water_depth_m=250m: input should be a valid number"),
    Case("set-decimal-comma", "--set vessel.mass_kg=9320,5 (a decimal comma)",
         ("run", "case.toml", "--out", "out", "--set", "vessel.mass_kg=9320,5"),
         "--set vessel.mass_kg=9320,5: input should be a valid number"),
    Case("set-unicode-minus", "--set seabed.breakout_factor=\u22120.3 (a minus sign pasted from a document)",
         ("validate", "case.toml", "--set", "seabed.breakout_factor=\u22120.3"),
         "--set seabed.breakout_factor=\u22120.3: input should be a valid number"),
    Case("endless-duration", "simulation.duration_s = 1e7 (four months)", VALIDATE,
         "simulation.duration_s: input should be less than or equal to 1000000", edits=(("duration_s = 5.0", "duration_s = 1e7"),)),
    Case("output-interval-off-grid", "simulation.output_interval_s = 0.25 with a 0.1 s step (the solver rounded it to 0.2)",
         RUN, "simulation.output_interval_s: 0.25 s is not a whole number of integration steps (0.1 s)",
         edits=(("output_interval_s = 1.0", "output_interval_s = 0.25"),)),
    # --- files and folders on the disk ------------------------------------------------------
    Case("scenario-fifo", "a named pipe as the scenario (reading it would wait for ever)", ("run", "pipe.toml", "--out", "out"),
         "pipe.toml: is a named pipe, not a regular file", setup=("fifo",)),
    Case("scenario-is-folder", "a folder named like a scenario file", ("validate", "lift.toml"),
         "lift.toml: is a folder, not a scenario file", setup=("folder-scenario",)),
    Case("scenario-spaced-unicode-path", "a scenario in 'my lifts/läft 1.toml' with a NaN mass",
         ("run", "my lifts/l\u00e4ft 1.toml", "--out", "out"), "my lifts/l\u00e4ft 1.toml: vessel.mass_kg: must be a finite number",
         edits=(("mass_kg = 9320.0", "mass_kg = nan"),), setup=("spaced-path",), subprocess=True),
    Case("out-unicode-existing", "--out 'mes résultats' holding an earlier result", ("run", "case.toml", "--out", "mes r\u00e9sultats"),
         "--out mes r\u00e9sultats: folder exists and is not empty", setup=("unicode-old-result",)),
    Case("out-newline", "--out with a line break in it (pasted with the path)", ("run", "case.toml", "--out", "res\nults"),
         "--out 'res\\nults': the path holds the control character '\\n'", subprocess=True),
    Case("report-out-tab", "report --out with a tab in the file name", ("report", "case.toml", "--out", "r\t.html"),
         "--out 'r\\t.html': the path holds the control character '\\t'"),
    Case("out-dev-null", "--out /dev/null", ("run", "case.toml", "--out", "/dev/null"), "--out /dev/null: is a file, not a folder"),
    Case("montecarlo-out-is-file", "montecarlo --out naming a file", ("montecarlo", "case.toml", "--runs", "2", "--out", "afile"),
         "--out afile: is a file, not a folder", setup=("a-file",)),
    Case("compare-out-is-file", "compare --out naming a file", ("compare", "case.toml", "--out", "afile"),
         "--out afile: is a file, not a folder", setup=("a-file",)),
    Case("stdin-scenario", "'-' for the scenario, meaning standard input", ("run", "-", "--out", "out"),
         "-: a scenario cannot be read from standard input; save it to a .toml file"),
    # --- permissions (as a user, not root) --------------------------------------------------
    Case("unreadable-scenario", "a scenario file nobody may read (chmod 000)", RUN,
         "case.toml: cannot read the file (Permission denied)", setup=("unreadable-toml",), how="unprivileged"),
    Case("unreadable-fis", "a .fis nobody may read", ("fis", "show", "sup.fis"), "sup.fis: cannot read file (Permission denied)",
         setup=("unreadable-fis",), how="unprivileged"),
    Case("out-read-only-folder", "--out an empty folder nobody may write in", ("run", "case.toml", "--out", "ro", "--no-figures"),
         "--out ro: cannot write in ro (Permission denied)", setup=("ro-dir",), how="unprivileged"),
    Case("out-under-read-only", "--out a new folder inside a read-only one", ("run", "case.toml", "--out", "ro/sub"),
         "--out ro/sub: cannot write in ro (Permission denied)", setup=("ro-dir",), how="unprivileged"),
    Case("report-out-read-only", "report --out inside a read-only folder", ("report", "case.toml", "--out", "ro/r.html"),
         "--out ro/r.html: cannot write in ro (Permission denied)", setup=("ro-dir",), how="unprivileged"),
    # --- the network: a Dask scheduler ------------------------------------------------------
    Case("scheduler-no-port", "montecarlo --scheduler without a port", MC + ("--scheduler", "not-a-url"),
         "--scheduler not-a-url: not a scheduler address (missing port number", subprocess=True),
    Case("scheduler-http", "montecarlo --scheduler http://... (the dashboard's address)", MC + ("--scheduler", "http://127.0.0.1:8787"),
         "--scheduler http://127.0.0.1:8787: not a scheduler address (unknown address scheme 'http'"),
    Case("scheduler-refused", "montecarlo --scheduler localhost:1 (nothing listens there)", MC + ("--scheduler", "localhost:1"),
         "--scheduler localhost:1: cannot connect"),
    Case("scheduler-unknown-host", "montecarlo --scheduler of a host name that does not resolve",
         MC + ("--scheduler", "tcp://no-such-host.invalid:8786"), "--scheduler tcp://no-such-host.invalid:8786: cannot connect"),
    # --- signals and concurrent runs ------------------------------------------------------
    Case("sigint-run", "Ctrl-C (SIGINT) during a long run", ("run", "case.toml", "--out", "out", "--no-figures"),
         "error: interrupted", edits=(("duration_s = 5.0", "duration_s = 1000000.0"),), code=130, how="sigint"),
    Case("sigterm-run", "SIGTERM (kill, timeout, a batch system) during a long run", ("run", "case.toml", "--out", "out", "--no-figures"),
         "error: interrupted", edits=(("duration_s = 5.0", "duration_s = 1000000.0"),), code=130, how="sigterm"),
    Case("two-runs-one-out", "two runs started together into the same --out (the second to finish refuses)",
         ("run", "case.toml", "--out", "same", "--no-figures"), "--out same: folder exists and is not empty",
         edits=(("duration_s = 5.0", "duration_s = 50000.0"),), how="concurrent"),
]


def _base_text(duration=5.0):
    from refloat.scenario import packaged_text

    text = packaged_text("velayudhan2018-250m")
    assert "duration_s = 2000.0" in text
    return text.replace("duration_s = 2000.0", f"duration_s = {duration}")


def _fis_text():
    from refloat.fuzzy import format_fis, paper_supervisor

    return format_fis(paper_supervisor("prod-probor"))


def prepare(case, folder):
    """Write the files ``case`` needs into ``folder`` (its scratch folder)."""
    folder = Path(folder)
    if "case.toml" in case.args or "spaced-path" in case.setup:
        text = _base_text()
        for old, new in case.edits:
            if text.count(old) != 1:
                raise AssertionError(f"{case.id}: {old!r} occurs {text.count(old)} times in the base scenario")
            text = text.replace(old, new)
        (folder / "case.toml").write_text(text, encoding="utf-8")
    for item in case.setup:
        if item in FILE_SETUPS:
            FILE_SETUPS[item](folder)
        elif item == "no-uncertainty":  # the table runs from its header to the [physical] section's comment
            text = (folder / "case.toml").read_text(encoding="utf-8")
            head, rest = text.split("[uncertainty]\n")
            (folder / "case.toml").write_text(head + rest[rest.index("# Physical mode"):], encoding="utf-8")
        elif item == "latin1":
            (folder / "case.toml").write_bytes(_base_text().replace("Velayudhan", "Velayudh\xe1n").encode("latin-1"))
        elif item == "symlink-loop":
            os.symlink("loop.toml", folder / "loop.toml")
        elif item == "toml-nul":
            (folder / "case.toml").write_bytes(_base_text().replace("[vessel]", "[ves\0sel]").encode())
        elif item in ("fis-corrupt", "fis-truncated", "fis-txt", "fis-no-rules", "fis-nul"):
            text = _fis_text()
            if item == "fis-corrupt":
                text = text.replace("gaussmf", "foomf", 1)
            elif item == "fis-truncated":
                head, rules = text.split("[Rules]\n")
                kept = [line for line in rules.splitlines() if line.strip()][:5]
                assert "NumRules=49" in head
                text = head + "[Rules]\n" + "\n".join(kept) + "\n"
            elif item == "fis-no-rules":
                head = text.split("[Rules]\n")[0]
                text = head.replace("NumRules=49", "NumRules=0") + "[Rules]\n"
            elif item == "fis-nul":
                text = text.replace("[Input1]", "[Inp\0ut1]")
            (folder / ("sup.txt" if item == "fis-txt" else "sup.fis")).write_text(text, encoding="utf-8")
        elif item == "old-result":
            (folder / "old").mkdir()
            (folder / "old" / "summary.json").write_text('{"earlier": true}\n', encoding="utf-8")
        elif item == "not-a-result":
            (folder / "notres").mkdir()
            (folder / "notres" / "notes.txt").write_text("a folder of something else\n", encoding="utf-8")
        elif item in ("old-version-result", "unmanifested-result"):  # a `refloat run` folder of an older refloat
            (folder / "run").mkdir()
            (folder / "run" / "summary.json").write_text('{"earlier": true}\n', encoding="utf-8")
            (folder / "run" / "timeseries.csv").write_text("time_s,depth_m\n0.0,250.0\n", encoding="utf-8")
            if item == "old-version-result":
                (folder / "run" / "manifest.json").write_text(
                    json.dumps({"refloat_version": "0.0.1", "files": {}}) + "\n", encoding="utf-8")
        elif item == "report-html":
            (folder / "r.html").write_text("<!doctype html><title>an earlier report</title>\n", encoding="utf-8")
        elif item == "a-file":
            (folder / "afile").write_text("not a folder\n", encoding="utf-8")
        elif item == "other-study":
            (folder / "mc").mkdir()
            doc = {"kind": "montecarlo", "scenario": "another", "n_runs": 7, "seed": 3, "study_hash": "0" * 64}
            (folder / "mc" / "study.json").write_text(json.dumps(doc) + "\n", encoding="utf-8")
        else:
            raise AssertionError(f"{case.id}: unknown setup {item!r}")


def _recode(**kw):
    """A setup rewriting case.toml's text with ``open(..., **kw)`` (an encoding, a line end)."""
    def setup(folder):
        text = (folder / "case.toml").read_text(encoding="utf-8")
        with open(folder / "case.toml", "w", **kw) as fh:
            fh.write(text)
    return setup


def _edit_toml(change):
    def setup(folder):
        path = folder / "case.toml"
        path.write_text(change(path.read_text(encoding="utf-8")), encoding="utf-8")
    return setup


def _fis(change, **kw):
    """A setup writing sup.fis: the packaged supervisor's text, changed, written with ``open(..., **kw)``."""
    def setup(folder):
        with open(folder / "sup.fis", "w", **{"encoding": "utf-8", **kw}) as fh:
            fh.write(change(_fis_text()))
    return setup


def _fis_rules(count):
    def change(text):
        head, rules = text.split("[Rules]\n")
        lines = [line for line in rules.splitlines() if line.strip()]
        return head + "[Rules]\n" + "\n".join((lines * (count // len(lines) + 1))[:count]) + "\n"
    return change


def _move_case(folder):
    (folder / "my lifts").mkdir()
    (folder / "case.toml").rename(folder / "my lifts" / "l\u00e4ft 1.toml")


def _read_only_folder(folder):
    (folder / "ro").mkdir()
    os.chmod(folder / "ro", 0o555)


def _unreadable(name):
    def setup(folder):
        if not (folder / name).exists():
            (folder / name).write_text(_fis_text(), encoding="utf-8")
        os.chmod(folder / name, 0)
    return setup


def _old_unicode(folder):
    (folder / "mes r\u00e9sultats").mkdir()
    (folder / "mes r\u00e9sultats" / "summary.json").write_text('{"earlier": true}\n', encoding="utf-8")


#: The setups of files as a newcomer's editor, shell or disk leaves them: name -> setup(folder).
FILE_SETUPS = {
    "utf16": _recode(encoding="utf-16"),
    "bom": _recode(encoding="utf-8-sig"),
    "crlf": _recode(encoding="utf-8", newline="\r\n"),
    "cr-only": _recode(encoding="utf-8", newline="\r"),
    "tabs": _edit_toml(lambda text: "".join("\t" + line if line.strip() else line for line in text.splitlines(True))),
    "latin1-comment": lambda folder: (folder / "case.toml").write_bytes(
        _base_text().replace("# Physical mode", "# Physical \xb0mode", 1).encode("latin-1")),
    "empty-toml": lambda folder: (folder / "case.toml").write_bytes(b""),
    "comments-toml": lambda folder: (folder / "case.toml").write_text("# my lift plan, to be written\n\n# TODO: the vessel\n",
                                                                      encoding="utf-8"),
    "big-toml": _edit_toml(lambda text: text + ("# " + "x" * 98 + "\n") * 500_000),
    "spaced-path": _move_case,
    "fifo": lambda folder: os.mkfifo(folder / "pipe.toml"),
    "folder-scenario": lambda folder: (folder / "lift.toml").mkdir(),
    "unreadable-toml": _unreadable("case.toml"),
    "fis-bom": _fis(lambda text: text, encoding="utf-8-sig"),
    "fis-utf16": _fis(lambda text: text, encoding="utf-16"),
    "fis-crlf": _fis(_fis_rules(5), newline="\r\n"),
    "fis-latin1": _fis(lambda text: text.replace("gaussmf", "foomf", 1).replace("Name='", "Name='Velayudh\xe1n-", 1),
                       encoding="latin-1"),
    "fis-10k": _fis(_fis_rules(10_000)),
    "fis-big": _fis(lambda text: text + ("% " + "x" * 98 + "\n") * 200_000),
    "fis-empty": _fis(lambda text: ""),
    "unreadable-fis": _unreadable("sup.fis"),
    "ro-dir": _read_only_folder,
    "unicode-old-result": _old_unicode,
}


#: A status line a run prints on stderr, not part of a case's answer: its progress display (``<name> (<mode> mode):
#: ...``) and, in a checkout whose compiled loop is not cached yet, the notice that it compiles.
PROGRESS = re.compile(r"^(\S.* \((paper|physical) mode\): |refloat: compiling the closed loop )")


def _command(case):
    cmd = [sys.executable, "-m", "refloat.apps.cli", *case.args]
    if case.how == "unprivileged" and os.geteuid() == 0:  # root reads and writes anything: run as a user would
        setpriv = shutil.which("setpriv")
        if setpriv is None:
            raise AssertionError(f"{case.id}: running as root without setpriv, so the case cannot drop root's rights")
        cmd = [setpriv, "--bounding-set=-dac_override,-dac_read_search", *cmd]
    return cmd


def _cpu_s(pid):
    """CPU time a process has used [s] (Linux /proc); 0 where it cannot be read."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return 0.0


def _answer(stderr):
    return "\n".join(line for line in stderr.splitlines() if line.strip() and not PROGRESS.match(line))


def run_apart(case, folder, timeout=300):
    """Run a case whose fault lies in the process, as its own process in ``folder``.

    Returns
    -------
    (int, str, str)
        The exit code, the answer on stderr (its progress lines dropped) and stdout; for
        ``"concurrent"``, those of the process that refused, after checking the other wrote a
        complete result (:func:`refloat.load_result`) and nothing else is left.
    """
    env = {**os.environ, "COLUMNS": "80"}
    if case.how in ("cli", "unprivileged"):
        proc = subprocess.run(_command(case), cwd=folder, capture_output=True, text=True, timeout=timeout, env=env,
                              check=False)
        return proc.returncode, _answer(proc.stderr), proc.stdout
    if case.how in ("sigint", "sigterm"):
        proc = subprocess.Popen(_command(case), cwd=folder, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        # once the interpreter and refloat are loaded (about 2 s of CPU) the command is under way
        start = time.monotonic()
        while proc.poll() is None and _cpu_s(proc.pid) < 3.0 and time.monotonic() - start < 120:
            time.sleep(0.1)
        proc.send_signal(signal.SIGINT if case.how == "sigint" else signal.SIGTERM)
        out, err = proc.communicate(timeout=timeout)
        return proc.returncode, _answer(err), out
    if case.how == "concurrent":
        procs = [subprocess.Popen(_command(case), cwd=folder, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                  env=env) for _ in range(2)]
        done = [(p.wait(timeout=timeout), *p.communicate()) for p in procs]
        winners = [d for d in done if d[0] == 0]
        losers = [d for d in done if d[0] != 0]
        if len(winners) != 1 or len(losers) != 1:
            raise AssertionError(f"{case.id}: exit codes {[d[0] for d in done]}; expected one 0 (the result) and one "
                                 f"refusal: {[_answer(d[2]) for d in done]}")
        import refloat

        out = case.args[case.args.index("--out") + 1]
        refloat.load_result(Path(folder) / out)  # complete, and every file as its manifest says
        left = sorted(p.name for p in Path(folder).iterdir() if p.name.startswith("."))
        if left:
            raise AssertionError(f"{case.id}: left behind {left}")
        code, out_text, err = losers[0]
        return code, _answer(err), out_text
    raise AssertionError(f"{case.id}: unknown how {case.how!r}")


def snapshot(folder):
    """Every file and folder under ``folder`` with a hash of its content (to prove nothing was written)."""
    folder = Path(folder)
    out = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs:
            out[os.path.relpath(os.path.join(root, name), folder) + "/"] = None
        for name in files:
            path = os.path.join(root, name)
            if os.path.islink(path):  # a link (a case's loop) is compared by where it points
                out[os.path.relpath(path, folder)] = "-> " + os.readlink(path)
                continue
            if not stat.S_ISREG(os.stat(path).st_mode):  # a case's named pipe: reading it would wait for ever
                out[os.path.relpath(path, folder)] = "not a regular file"
                continue
            try:
                out[os.path.relpath(path, folder)] = hashlib.sha256(Path(path).read_bytes()).hexdigest()
            except PermissionError:  # a case's unreadable file (when the tests do not run as root)
                out[os.path.relpath(path, folder)] = f"unreadable, {os.stat(path).st_size} bytes"
    return out


def _quote(arg):
    """``arg`` as bash takes it; one with a control character (a line break, a tab) in bash's ``$'...'``, on one line."""
    import shlex

    if not any(ord(ch) < 32 for ch in arg):
        return shlex.quote(arg)
    escaped = arg.replace("\\", "\\\\").replace("'", "\\'").replace("\n", "\\n").replace("\t", "\\t").replace("\r", "\\r")
    return f"$'{escaped}'"


def command_text(case):
    """The command as a user types it (in bash)."""
    return "refloat " + " ".join(_quote(a) for a in case.args)
