"""The ``refloat`` command line: a thin shell over the library.

Every user error (bad scenario, corrupt fuzzy file, impossible plan) prints one line
``error: ...`` naming the field and the fix, exits with code 2, and writes nothing.
Each command is a click command of its own module, built from :mod:`refloat.apps.common`;
this module makes the group, adds them, and takes SIGTERM as a Ctrl-C.
"""

from __future__ import annotations

import logging
import signal
import threading

import click

from refloat import __version__
from refloat.apps.cli_design import design
from refloat.apps.cli_faults import faults
from refloat.apps.cli_fis import fis
from refloat.apps.cli_mc import montecarlo, sweep
from refloat.apps.cli_report import report
from refloat.apps.cli_run import compare, reproduce, run, scenarios, validate
from refloat.apps.cli_tune import tune
from refloat.apps.common import Group, echo_scenario_warnings, honour_ctrl_c

__all__ = ["main"]


def terminate_as_interrupt():
    """Take SIGTERM (``kill``, ``timeout``, a batch system ending a job) as Ctrl-C.

    The default SIGTERM ends the process at once, and one arriving while a result was being
    written left the hidden staging folder of :func:`refloat._io.staged_output` behind. Raised
    as KeyboardInterrupt, it unwinds as a Ctrl-C does: the staging folder is removed, nothing
    is written and the command says ``interrupted`` (exit 130).
    """
    if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _raise_interrupt)


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt

logger = logging.getLogger("refloat")


@click.group(cls=Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="refloat")
@click.option("-v", "--verbose", count=True, help="Log more (-v info, -vv debug).")
def main(verbose):
    """Simulate and control raising a sunken vessel with lift bags (Velayudhan 2018 and beyond)."""
    honour_ctrl_c()
    terminate_as_interrupt()
    echo_scenario_warnings()
    if verbose:
        logging.basicConfig(level=logging.DEBUG if verbose > 1 else logging.INFO, format="%(levelname)s %(name)s: %(message)s")


#: Every command by its name (each defined in its own module; click lists them sorted by name).
COMMANDS = {"run": run, "scenarios": scenarios, "validate": validate, "reproduce": reproduce, "compare": compare,
            "fis": fis, "montecarlo": montecarlo, "sweep": sweep, "tune": tune, "design": design, "faults": faults,
            "report": report}
for _name, _command in COMMANDS.items():
    main.add_command(_command, _name)

if __name__ == "__main__":  # pragma: no cover
    main()
