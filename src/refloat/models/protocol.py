"""What a model hands the closed loop: its jitable functions (see :mod:`refloat.solvers.closed_loop`)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Plant"]


@dataclass(frozen=True)
class Plant:
    """A model's jitable functions, in the protocol of :mod:`refloat.solvers.closed_loop`.

    Attributes
    ----------
    rhs : callable
        ``rhs(t, x, u, p, b, ws, dx)``: dx/dt into ``dx``.
    update : callable
        ``update(t, x, p, b, ws, key, ev) -> int``: discrete events after a step.
    measure : callable
        ``measure(t, x, p, b, ws, key, y)``: the controller's measurement into ``y``.
    signals : callable
        ``signals(t, x, u, p, b, ws, sig)``: logged signals at an output time.
    watch : callable
        ``watch(t, x, p, b, ws, e)``: quantities whose running maxima are kept.
    name : str
        Name for messages.
    """

    rhs: object
    update: object
    measure: object
    signals: object
    watch: object
    name: str = "model"
