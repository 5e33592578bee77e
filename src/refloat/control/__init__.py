"""Controllers with a sample time (python-control style): SMC, purge PID, fuzzy supervisor."""

from refloat.control.pid import PurgePID
from refloat.control.smc import SlidingModeController, ackermann, sliding_vector

__all__ = ["PurgePID", "SlidingModeController", "ackermann", "sliding_vector"]
