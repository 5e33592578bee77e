"""What the commands share: the error handler and the failure exit, the scenario loader,
progress on stderr, the plan gate, the output-folder check, the command group's class.

Every command is a module-level click command of its own module (:mod:`refloat.apps.cli_run`,
:mod:`~refloat.apps.cli_mc`, :mod:`~refloat.apps.cli_tune`, ...), built from these; only
:mod:`refloat.apps.cli` registers them, so no command module imports it.
"""

from __future__ import annotations

import functools
import hashlib
import logging
import signal
import sys
import threading
import time
import tomllib
from pathlib import Path

import click

from refloat.errors import RefloatError, ScenarioError

__all__ = ["fail", "handle_errors", "load", "parse_sets", "blame_override", "Progress", "plan_gate", "check_out",
           "command_line", "honour_ctrl_c", "Group", "FORCE", "MODE", "OutPath", "scenario_stem", "default_out",
           "short_hash"]

#: --mode of the commands.
MODE = click.Choice(["paper", "physical"])
#: --force of the commands that simulate a plan.
FORCE = click.option("--force", is_flag=True, help="Run even when the plan check refuses the lift (recorded in the manifest).")


class OutPath(click.Path):
    """click's Path for an output (--out, --keep) that refuses an empty path: ``--out ''`` reached the
    commands as ``.``, so a run wrote into (or was refused by) the current folder."""

    def __init__(self, *args, example="results/lift", **kwargs):
        super().__init__(*args, **kwargs)
        self.example = example

    def convert(self, value, param, ctx):
        if isinstance(value, str) and value == "":
            what = "file" if self.example.rpartition("/")[2].count(".") else "folder"
            self.fail(f"an empty path names no {what}; give one, e.g. {param.opts[0] if param else '--out'} {self.example}",
                      param, ctx)
        return super().convert(value, param, ctx)


def fail(message, code=2):
    """Say ``error: <message>`` on stderr and exit with ``code`` (2: bad input; 130: interrupted)."""
    click.echo(f"error: {message}", err=True)
    sys.exit(code)


def np_linalg_error():
    """numpy's LinAlgError (imported late: the CLI starts without numpy)."""
    from numpy.linalg import LinAlgError

    return LinAlgError


def handle_errors(func):
    """Turn refloat's user errors into one line on stderr and exit code 2 (a Ctrl-C: 130)."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except KeyboardInterrupt:
            fail("interrupted", 130)
        except Exception as exc:
            # a Ctrl-C raised inside a library callback comes back wrapped (pydantic turns it into
            # a PydanticSerializationError with the KeyboardInterrupt as its cause): still an interrupt
            if _interrupted(exc):
                fail("interrupted", 130)
            if isinstance(exc, RefloatError):
                fail(str(exc))
            if isinstance(exc, np_linalg_error()):  # a degenerate plan reaches numpy's solvers
                fail(f"the plan's equations of motion cannot be solved ({exc}); check vessel.mass_kg, "
                      "vessel.pitch_inertia_kg_m2, vessel.cg_x_m, bags.lift_x_m and [hydrodynamics] for a singular "
                      "or degenerate combination")
            if isinstance(exc, ValueError):  # e.g. refloat.fuzzy.FisFormatError, bad numbers
                fail(str(exc).splitlines()[0] if str(exc) else exc.__class__.__name__)
            if isinstance(exc, OSError):
                fail(f"{exc.filename or ''}: {exc.strerror or exc}; check the path and permissions")
            raise

    return wrapper


def _interrupted(exc):
    """Whether a KeyboardInterrupt is among the causes of ``exc``."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def parse_sets(pairs, option="--set"):
    """``["seabed.breakout_factor=0.35", ...]`` -> ``{dotted path: value}`` for ``Scenario.with_values``.

    Values are parsed as TOML (``0.35``, ``true``, ``{mass_kg = 5.0}``); bare words are
    strings. The last --set of a path wins, and a --set of a section replaces the earlier
    --set of fields inside it. ``option`` names the option in the messages (``--actual``
    parses the same way).
    """
    values = {}
    for pair in pairs:
        path, sep, raw = pair.partition("=")
        if not sep or not path.strip():
            raise RefloatError(f"{option} {pair}: expected FIELD=VALUE, e.g. {option} seabed.breakout_factor=0.35")
        try:
            value = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw  # bare words are strings: --set controller.type=pid
        keys = [k.strip() for k in path.strip().split(".")]
        if not all(keys):
            raise RefloatError(f"{option} {pair}: empty name in the dotted path; write e.g. {option} vessel.mass_kg=9320")
        path = ".".join(keys)
        for depth in range(1, len(keys)):
            earlier = ".".join(keys[:depth])
            if earlier in values and not isinstance(values[earlier], dict):
                raise RefloatError(f"{option} {pair}: an earlier {option} gave {keys[depth - 1]} a value, so it has no fields")
        for inside in [p for p in values if p == path or p.startswith(path + ".")]:
            del values[inside]
        values[path] = value
    return values


def load(scenario, mode=None, sets=(), blame_mode=True):
    """The scenario of a command: SCENARIO (a packaged name or a .toml file) with --set and --mode applied.

    A problem of the file itself is blamed on the file; one that only the overrides cause
    is put on the --set (or --mode) that caused it (:func:`blame_override`), unless
    ``blame_mode`` is False (``refloat tune``: a --mode problem is put on the scenario).

    Parameters
    ----------
    scenario : str
        The command's SCENARIO argument.
    mode : str, optional
        --mode.
    sets : sequence of str
        --set FIELD=VALUE pairs (:func:`parse_sets`).
    blame_mode : bool
        Put a problem --mode alone causes on --mode.

    Returns
    -------
    refloat.scenario.schema.Scenario
    """
    from refloat.scenario import load_scenario  # the CLI starts without numpy; a command loads it

    values = parse_sets(sets)
    if mode:
        values.pop("mode", None)
        values["mode"] = mode
    if not blame_mode and not sets:
        return load_scenario(scenario, values or None)
    sc = load_scenario(scenario)  # a problem of the file itself is blamed on the file
    if not values:
        return sc
    try:
        return sc.with_values(values)
    except ScenarioError as exc:
        raise ScenarioError([blame_override(p, sets, mode) for p in exc.problems], "") from None


def blame_override(problem, sets, mode):
    """Put a problem that only the command-line overrides cause on the --set (or --mode) that caused it."""
    path, _, rest = problem.partition(": ")
    for pair in reversed(sets):  # the last --set of a path wins
        set_path = pair.partition("=")[0].strip()
        if path == set_path or path.startswith(set_path + ".") or set_path.startswith(path + "."):
            return f"--set {pair}: {rest if path == set_path else problem}"
    named = [f"--set {pair}" for pair in sets] + ([f"--mode {mode}"] if mode else [])
    return f"{', '.join(named)}: {problem}"


class _EchoWarnings(logging.Handler):
    """The library's warnings on loading a scenario as the command's own ``warning: ...`` lines, each once."""

    def __init__(self):
        super().__init__(logging.WARNING)
        self.seen = set()

    def emit(self, record):
        message = record.getMessage()
        if message not in self.seen:  # a command may read its file more than once (validate, then load)
            self.seen.add(message)
            click.echo(f"warning: {message}", err=True)


def echo_scenario_warnings():
    """Show what ``refloat.scenario`` warns of (a bag size left to the default) on stderr, once a command.

    The records still propagate (``-v`` logs them too); with no other handler this one keeps
    Python's last-resort handler from printing them a second time.
    """
    logger = logging.getLogger("refloat.scenario")
    for handler in logger.handlers:
        if isinstance(handler, _EchoWarnings):
            handler.seen.clear()  # a new command (CliRunner calls main again in one process)
            return
    logger.addHandler(_EchoWarnings())


def honour_ctrl_c():
    """Make SIGINT raise KeyboardInterrupt even when the shell started us with it ignored.

    A non-interactive shell starts background jobs (``refloat run ... &``) with SIGINT
    ignored, so ``kill -INT`` did nothing and the run went on to exit 0.
    """
    if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


class Group(click.Group):
    """A command group whose listing shows each command's whole first sentence, never cut to '...'."""

    group_class = type  # sub-groups (fis, scenarios) list their commands the same way

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        """Run the CLI; a usage error is one line ``error: ...`` (exit 2) like every other bad input."""
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        try:
            rv = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except getattr(click.exceptions, "NoArgsIsHelpError", ()) as exc:
            exc.show()
            sys.exit(exc.exit_code)
        except click.ClickException as exc:
            hint = ""
            if isinstance(exc, click.UsageError) and exc.ctx is not None:
                hint = f" (see '{exc.ctx.command_path} --help')"
            click.echo(f"error: {exc.format_message()}{hint}", err=True)
            sys.exit(exc.exit_code)
        except click.exceptions.Abort as exc:  # click's form of a Ctrl-C outside the commands' own handling
            interrupted = isinstance(exc.__cause__, KeyboardInterrupt)
            click.echo("error: interrupted" if interrupted else "error: aborted", err=True)
            sys.exit(130 if interrupted else 1)
        # --help and --version end with an exit code instead of a command's return value
        sys.exit(rv if isinstance(rv, int) else 0)

    def format_commands(self, ctx, formatter):
        rows = []
        for name in self.list_commands(ctx):
            cmd = self.get_command(ctx, name)
            if cmd is not None and not cmd.hidden:
                rows.append((name, cmd.get_short_help_str(limit=10_000)))
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)


class Progress:
    """Progress of long work on stderr (never stdout): done, rate and time left.

    On a terminal a tqdm bar that redraws in place; otherwise (a log file, a pipe, CI)
    one plain line every ``interval`` seconds and one at the end, so that a log gets
    readable lines and no carriage-return spam. Call the object with the amount done
    (runs, or simulated seconds) and optionally the total and a new label.

    Parameters
    ----------
    label : str
        What is running (e.g. the scenario and mode).
    total : float
        Amount of work (runs, or simulated seconds).
    unit : str
        Unit of ``total`` (``run``, ``sim-s``).
    tty : bool, optional
        Force the bar (True) or the plain lines (False); default: whether stderr is a terminal.
    interval : float, optional
        Seconds between the plain lines [s] (default :attr:`INTERVAL_S`).
    """

    #: Seconds between two plain progress lines when stderr is not a terminal.
    INTERVAL_S = 10.0
    _FORMAT = "{desc}: {percentage:3.0f}% {n_fmt}/{total_fmt} {unit} [{elapsed}<{remaining}, {rate_fmt}]"

    def __init__(self, label, total, unit="run", tty=None, interval=None):
        self.label = label
        self.total = float(total)
        self.unit = unit
        self.file = sys.stderr  # looked up now: click's test runner swaps sys.stderr
        self.tty = self.file.isatty() if tty is None else bool(tty)
        self.interval = self.INTERVAL_S if interval is None else float(interval)
        self.bar = None
        self.done = 0.0
        self.t0 = None
        self.last_line = None
        self.lines = 0

    def __enter__(self):
        from tqdm import tqdm

        self.t0 = time.monotonic()
        self.last_line = self.t0
        if self.tty:
            self.bar = tqdm(total=self._round(self.total), desc=self.label, unit=self.unit, file=self.file,
                            bar_format=self._FORMAT.replace("% ", "%|{bar}| ", 1), dynamic_ncols=True, leave=True)
        return self

    def _round(self, value):
        # whole runs and simulated seconds; a fraction of a run shows as one decimal
        value = min(max(float(value), 0.0), self.total)
        return int(value) if float(value).is_integer() or self.unit != "run" else round(value, 1)

    def __call__(self, done, total=None, label=None):
        if total is not None and float(total) != self.total:
            self.total = float(total)
            if self.bar is not None:
                self.bar.total = self._round(self.total)
        if label is not None and label != self.label:
            self.label = label
            if self.bar is not None:
                self.bar.set_description_str(label, refresh=False)
        self.done = max(self.done, min(float(done), self.total))
        if self.bar is not None:
            self.bar.n = self._round(self.done)
            self.bar.refresh()
            return
        now = time.monotonic()
        if now - self.last_line >= self.interval and self.done < self.total:
            self._line(now)

    def _line(self, now):
        from tqdm import tqdm

        self.last_line = now
        self.lines += 1
        text = tqdm.format_meter(self._round(self.done), self._round(self.total), now - self.t0, prefix=self.label,
                                 unit=self.unit, bar_format=self._FORMAT)
        print(text, file=self.file, flush=True)

    def end(self, done, note=None):
        """The work ended at ``done``, short of the total (a run that stopped before its duration): the bar
        and the final line end there (``done`` becomes the total, so no time is left to wait for), and
        ``note`` is added to the label to say so."""
        done = min(max(float(done), 0.0), self.total)
        label = f"{self.label}, {note}" if note else None
        self.done = 0.0
        self(done, total=done, label=label)

    def fraction(self, fraction):
        """Progress as a fraction of the total (the solver's ``progress(fraction)``)."""
        self(fraction * self.total)

    def __exit__(self, exc_type, *exc):
        if self.bar is not None:
            self.bar.close()
        elif exc_type is None:
            self._line(time.monotonic())  # the final line: total done, rate, elapsed


def plan_gate(sc, force=False, prefix="", report=None, shown=()):
    """Run the plan check before anything is simulated: warnings one line each on stderr;
    errors one line each and exit 2 unless ``force`` (then they are shown as overridden).

    Parameters
    ----------
    sc : refloat.scenario.schema.Scenario
        The lift plan.
    force : bool
        Go on despite errors (each shown as a warning).
    prefix : str
        Put before every line (e.g. the sweep point).
    report : refloat.plan.check.PlanReport, optional
        The plan check of ``sc`` already made (default: made here).
    shown : collection of str
        Warning messages already shown (a sweep's warnings common to every point, shown once).

    Returns
    -------
    refloat.plan.check.PlanReport
    """
    from refloat.plan.check import check_plan  # the CLI starts without numpy; a command loads it

    report = check_plan(sc) if report is None else report
    for w in report.warnings:
        if w.message not in shown:
            click.echo(f"warning: {prefix}{w.message}", err=True)
    if report.errors and not force:
        for e in report.errors:
            click.echo(f"error: {prefix}{e.message}", err=True)
        click.echo("error: the plan check refused the lift (fix the fields above, or pass --force to run anyway)", err=True)
        sys.exit(2)
    for e in report.errors:
        click.echo(f"warning: {prefix}plan check overridden by --force: {e.message}", err=True)
    return report


def check_out(out_dir, overwrite):
    """Refuse an unusable or occupied --out folder before any work (:func:`refloat._io.check_output_dir`)."""
    from refloat._io import check_output_dir  # the CLI starts without numpy; a command loads it

    check_output_dir(out_dir, overwrite)


def scenario_stem(scenario):
    """What a command's default output is named after: the stem of a scenario file (``my.toml`` -> ``my``),
    a packaged scenario's name as it is.

    Not the file's ``name`` field: a plan begun from ``refloat scenarios show velayudhan2018-300m``
    keeps that name, so every such plan wrote into the packaged scenario's folder. The file is
    told from a packaged name as :func:`refloat.scenario.load_scenario` tells them (a file of
    that name in the working directory wins).
    """
    from refloat.scenario import list_examples, list_packaged

    text = str(scenario)
    path = Path(text)
    if (text in list_packaged() or text in list_examples()) and not path.exists():
        return text
    return path.stem or path.name


def short_hash(items):
    """Eight hex digits naming a list of command-line values in a default folder name (``--set``, ``--actual``)."""
    return hashlib.sha256("\n".join(items).encode()).hexdigest()[:8]


def default_out(scenario, *parts, kind=None, suffix=""):
    """``results/[KIND-]STEM[-PART...][SUFFIX]``: the default output of every command that runs a scenario.

    Parameters
    ----------
    scenario : str
        The command's SCENARIO argument (:func:`scenario_stem` names it).
    *parts : str
        What tells this command's results apart (the mode, the controller, a :func:`short_hash`); empty ones are left out.
    kind : str, optional
        The command's prefix (``montecarlo``, ``sweep``, ``compare``, ``faults``, ``report``).
    suffix : str
        Added to the name (``.html`` for a report).

    Returns
    -------
    pathlib.Path
    """
    name = "-".join(p for p in (kind, scenario_stem(scenario), *parts) if p)
    return Path("results") / (name + suffix)


def command_line():
    """The command line as the manifests record it (``refloat run ...``)."""
    return " ".join(["refloat", *sys.argv[1:]])
