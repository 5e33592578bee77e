"""Solvers: the one closed loop (``closed_loop``), its RK4 step (``rk4``) and its output (``trajectory``)."""
