"""``refloat fis``: fuzzy inference systems, MATLAB .fis and fuzzylite .fll files."""

from __future__ import annotations

from pathlib import Path

import click

from refloat.apps.common import Group, OutPath, handle_errors
from refloat.errors import RefloatError

__all__ = ["fis"]


@click.group(cls=Group)
def fis():
    """Fuzzy inference systems: MATLAB .fis and fuzzylite .fll files."""


_LENIENT = click.option("--lenient", is_flag=True,
                        help="Accept a .fis whose NumRules disagrees with its rule lines beyond a hand edit (warns).")


@fis.command("show")
@click.argument("file")
@_LENIENT
@handle_errors
def fis_show(file, lenient):
    """Describe a .fis/.fll file (or 'velayudhan2018' for the packaged supervisor)."""
    from refloat import fuzzy

    click.echo(fuzzy.describe(_read_fis(file, lenient)))


def _read_fis(file, lenient=False):
    from refloat import fuzzy

    if file in ("velayudhan2018", "velayudhan2018-prod-probor"):
        return fuzzy.paper_supervisor("prod-probor")
    if file == "velayudhan2018-min-max":
        return fuzzy.paper_supervisor("min-max")
    if str(file).lower().endswith(".fis"):
        return fuzzy.require_rules(fuzzy.read_fis(file, lenient=lenient), file)
    return fuzzy.read_any(file)


@fis.command("eval", context_settings={"ignore_unknown_options": True})
@click.argument("file")
@click.argument("inputs", nargs=-1, required=True, type=float)
@_LENIENT
@handle_errors
def fis_eval(file, inputs, lenient):
    """Evaluate FILE at one input vector (one number per input).

    Negative inputs are written as they are, e.g. 'refloat fis eval my_controller.fis
    0.2 -0.1' (or after '--': 'refloat fis eval my_controller.fis -- -0.5 0.3').
    """
    import numpy as np

    system = _read_fis(file, lenient)
    if len(inputs) != system.n_inputs:
        raise RefloatError(f"inputs: {file} has {system.n_inputs} input(s), got {len(inputs)} value(s)")
    if not all(np.isfinite(inputs)):
        raise RefloatError(f"inputs: {' '.join(map(str, inputs))}: every input must be a finite number")
    y = system.evaluate(np.asarray(inputs, dtype=float)[None, :])[0]
    click.echo(" ".join(f"{v:.10g}" for v in y))


@fis.command("surface")
@click.argument("file")
@click.option("--out", "out_path", type=OutPath(dir_okay=False, path_type=Path, example="surface.png"), required=True)
@click.option("--inputs", "input_indices", nargs=2, type=int, default=(0, 1), show_default=True, help="Two input indices.")
@click.option("--output", "output_index", type=int, default=0, show_default=True)
@_LENIENT
@handle_errors
def fis_surface(file, out_path, input_indices, output_index, lenient):
    """Plot the control surface of FILE to a PNG."""
    from refloat._io import save_figure
    from refloat.plotting.fuzzy import plot_surface

    fig = plot_surface(_read_fis(file, lenient), input_indices=tuple(input_indices), output_index=output_index)
    save_figure(fig, out_path)
    click.echo(f"wrote {out_path}")


@fis.command("convert")
@click.argument("src")
@click.argument("dest", type=click.Path(dir_okay=False, path_type=Path))
@_LENIENT
@handle_errors
def fis_convert(src, dest, lenient):
    """Convert between .fis and .fll (by the files' extensions)."""
    from refloat import fuzzy

    fuzzy.write_any(_read_fis(src, lenient), dest)
    click.echo(f"wrote {dest}")
