"""The one closed-loop engine: a sampled controller over a plant, compiled once, parallel over runs.

A run is advanced in fixed steps ``dt`` by classical RK4 (:mod:`refloat.solvers.rk4`). The
controller is sampled every ``ctrl_every`` steps and its command held in between (zero-order
hold: the step divides the sample time, so no RK4 step straddles a controller tick). After each
step the model's discrete update applies its events; a run whose update reports a terminal event,
or whose state stops being finite, ends there and is frozen (its state holds to the end, its
logged signals read zero) while the other runs go on. Running extrema are taken at every step, so
short peaks between output samples are kept; states and signals are stored every ``out_every``
steps into preallocated arrays. One run's loop never reads another run's state, so the runs are
spread over threads (``prange``) and each stops at its own end.

The loop is built by :func:`make_closed_loop` from a model's and a controller's functions, and
compiled with :func:`refloat._jit.compiled` (disk cache, numpy's error model). Those functions are
closure variables of the compiled loop, not arguments, which numba caches across processes as
long as they are plain module-level functions marked :func:`refloat._jit.jitable` (a dispatcher
would be pickled by value and miss the cache in every new process). The first compile of a loop is
announced on stderr (a logging warning) and takes 30-60 s of CPU on one core (several minutes of wall
time on a busy machine); later processes load it from the cache in a second or two, whichever
environment they run in (:mod:`refloat._jit` keeps the cache in the user's cache folder). A change
anywhere in the package source gives new cache entries (the cache folder and the loop carry a hash
of the package's files), so an edited plant is never run from a stale cache.

Protocol
--------
Everything a model or a controller function receives is a number, a numpy array or a numpy
record, never a Python object, so that the same source compiles into this loop (and could later
run in lanes of runs or as a device function). Names below: ``t`` time [s]; ``x`` one run's state
(1-D float64, the model's named indices); ``u`` the command (1-D float64); ``p`` one run's
parameter record (a row of a structured array with named fields, one dtype per model, the same
for any number of bags, so a new lift does not recompile); ``b`` that run's per-bag structured
array (its own fixed dtype; a model without bags gets an array of length 0 and ignores it); ``ws``
that run's float64 workspace (1-D; the model's own memory between calls, e.g. a sensor's held
sample, filled by the caller before the run); ``key`` that run's uint64 random key (counter-based
streams: the same seed gives the same noise whatever the batch).

A **model** is a :class:`refloat.contracts.loop.Plant` of five jitable functions:

``rhs(t, x, u, p, b, ws, dx)``
    Writes dx/dt into ``dx`` (every entry: states without dynamics get 0).
``update(t, x, p, b, ws, key, ev) -> int``
    The discrete update after a step ending at ``t``; changes ``x`` in place. Returns a terminal
    event code (:data:`CONTINUE`, :data:`SURFACED`, :data:`RESETTLED`, :data:`SUPPLY_EXHAUSTED`,
    or another code of :data:`TERMINATION_REASONS`), and writes ``ev[EV_BREAKOUT]`` (1 when the
    hull left the seabed in this step) and ``ev[EV_PART]`` (the code of the part that broke the
    surface, the model's ``surfaced_part_name``, in the step it first did; the loop keeps the
    first). ``ev`` is int64 of length :data:`N_EV`.
``measure(t, x, p, b, ws, key, y)``
    Writes the controller's measurement (the layout of :mod:`refloat.contracts.measurement`) into
    ``y``; sensor sampling and noise live here (their memory in ``ws``). Called at controller
    samples only, once per sample (it may count lost samples into the state). When it reports
    ``y[M_VALID] == 0`` (a sensor dropout) the controller's ``step`` is not called and its last
    command holds, unless its ``ControllerFunctions.handles_dropout`` is True (a Python controller:
    a ``handles_dropout`` attribute; otherwise its command is discarded for those runs).
``signals(t, x, u, p, b, ws, sig)``
    Writes the model's logged signals (e.g. realised flows) at an output time into ``sig``.
``watch(t, x, p, b, ws, e)``
    Writes the quantities whose running maximum is kept at every step into ``e`` (NaN propagates,
    as ``numpy.maximum``): a model reports a minimum as the maximum of its negative.

A **controller** is a :class:`refloat.contracts.loop.ControllerFunctions` pair of jitable
functions: ``step(t, y, cp, cs, cd, cw, u, sig)`` with ``y`` the measurement, ``cp`` its parameter
record for this run, ``cs`` its per-run float64 state (integrators, memories; initialised by the
caller), ``cd`` data shared by every run (a tuple of arrays, e.g. a fuzzy system), ``cw`` its
scratch, ``u`` the command to write, ``sig`` its logged signals to write; and ``workspace(cd)``,
which makes that scratch once per run.

A controller written in Python (an object with ``sample_time``, ``reset(n_runs)`` and
``step(t, measurement) -> command``, see :mod:`refloat.control.protocol`) runs through
:meth:`ClosedLoop.run_python`: the same compiled plant is advanced one control interval at a time
for the whole batch, and the controller is called from Python between intervals, with the
measurements as a dict of named arrays. It is slower by the cost of one Python call per sample.

``n_finite`` leading states must stay finite (a model keeps its flags and times after them); a run
whose state leaves that set is ended as ``diverged``, never carried on as garbage.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from refloat._jit import announce_compile, compiled, jitable, prange, source_stamp
from refloat.errors import SimulationError
from refloat.contracts.loop import Batch, CompiledController, ControllerFunctions, Plant
from refloat.contracts.measurement import M_VALID, N_LIFT_COMMANDS
from refloat.solvers.rk4 import make_rk4
from refloat.solvers.trajectory import TERMINATION_REASONS, SimulationResult

__all__ = [
    "Plant", "Batch", "ClosedLoop", "CompiledController", "ControllerFunctions", "make_closed_loop",
    "CONTINUE", "SURFACED", "RESETTLED", "SUPPLY_EXHAUSTED", "DIVERGED", "RESANK", "SUPPLY_LOST", "EV_BREAKOUT", "EV_PART", "N_EV",
    "TERMINATION_REASONS",
]

#: Terminal event codes, the indices of :data:`TERMINATION_REASONS` (0: the run goes on).
CONTINUE, SURFACED, RESETTLED, SUPPLY_EXHAUSTED, DIVERGED, RESANK, SUPPLY_LOST = range(7)
#: Entries of the ``ev`` array an update writes.
EV_BREAKOUT, EV_PART = 0, 1
N_EV = 2

#: What the first compile of a loop is announced with. The compile runs on one core: measured from an
#: empty cache on a shared 2-core machine (load 3.5-5), 33 s of CPU for paper mode (73 s of wall time)
#: and 52 s for physical mode (78-100 s); a busier machine has taken 6 minutes of wall time.
COMPILE_NOTICE = ("refloat: compiling the closed loop for %s (first use only: 30-60 s of CPU, minutes on a busy "
                  "machine; then cached on disk)")


#: every source of the package: the loop compiles the plants, controllers and fuzzy inference
_STAMP = source_stamp(Path(__file__).resolve().parents[1])


@jitable
def _running_max(a, b):
    """numpy.maximum of two floats (NaN propagates)."""
    if a != a or b != b:
        return math.nan
    return a if a >= b else b


def _make_segment(plant):
    """The steps of one run between two controller samples, shared by both loops."""
    rhs, update, signals, watch = plant.rhs, plant.update, plant.signals, plant.watch
    rk4 = make_rk4(rhs)

    def segment(i, k0, k1, dt, out_every, n_finite, x, u, p, b, ws, key, sig_ctrl, scratch, ev, e, sig_model,
                states, sigs, reason, end_time, breakout_time, extrema, end_step, part):
        """Steps k0 .. k1-1 of run i; returns True when the run ended."""
        n_states = x.shape[0]
        n_sm = sig_model.shape[0]
        n_sc = sig_ctrl.shape[0]
        for k in range(k0, k1):
            t = k * dt
            if k % out_every == 0:
                o = k // out_every
                for c in range(n_states):
                    states[i, o, c] = x[c]
                signals(t, x, u, p, b, ws, sig_model)
                for c in range(n_sm):
                    sigs[i, o, c] = sig_model[c]
                for c in range(n_sc):
                    sigs[i, o, n_sm + c] = sig_ctrl[c]
            rk4(t, x, u, p, b, ws, dt, scratch)
            t_end = t + dt
            ev[EV_BREAKOUT] = 0
            ev[EV_PART] = -1
            code = update(t_end, x, p, b, ws, key, ev)
            watch(t_end, x, p, b, ws, e)
            for c in range(e.shape[0]):
                extrema[i, c] = _running_max(extrema[i, c], e[c])
            if ev[EV_BREAKOUT] != 0 and math.isnan(breakout_time[i]):
                breakout_time[i] = t_end
            if ev[EV_PART] >= 0 and part[i] < 0:  # the first part to break the surface
                part[i] = ev[EV_PART]
            for c in range(n_finite):
                if not math.isfinite(x[c]):
                    code = DIVERGED
            if code != CONTINUE:
                reason[i] = code
                end_time[i] = t_end
                end_step[i] = k
                return True
        return False

    def freeze(i, x, n_steps, n_out, out_every, states, sigs, end_step):
        """After its last step (its end, or the end time) a run holds its final state; its signals read zero."""
        last = end_step[i] if end_step[i] >= 0 else n_steps - 1
        for o in range(last // out_every + 1, n_out):
            for c in range(x.shape[0]):
                states[i, o, c] = x[c]
            for c in range(sigs.shape[2]):
                sigs[i, o, c] = 0.0

    return jitable(segment), jitable(freeze)


def make_closed_loop(plant, controller=None):
    """The compiled closed loop of a model and a controller step (memoised).

    Parameters
    ----------
    plant : Plant
        The model's functions.
    controller : refloat.contracts.loop.ControllerFunctions, optional
        The controller's jitable functions; None builds only the plant kernels used with a
        Python controller.

    Returns
    -------
    ClosedLoop
        Callable kernels for the batch.
    """
    key = (plant, controller)
    if key not in _LOOPS:
        _LOOPS[key] = ClosedLoop(plant, controller)
    return _LOOPS[key]


_LOOPS: dict = {}


def _make_loop(plant, controller, segment, freeze):
    measure = plant.measure
    step = controller.step
    workspace = controller.workspace
    handles_dropout = bool(controller.handles_dropout)
    stamp = _STAMP

    def loop(P, B, WS, keys, CP, CS, cd, X, n_steps, dt, ctrl_every, out_every, n_finite, n_u, n_y, n_sm, n_sc,
             states, sigs, reason, end_time, breakout_time, extrema, end_step, part):
        n_runs, n_states = X.shape
        n_out = states.shape[1]
        for i in prange(n_runs):
            x = X[i]
            p = P[i]
            b = B[i]
            ws = WS[i]
            key = keys[i]
            cp = CP[i]
            cs = CS[i]
            u = np.zeros(n_u)
            y = np.zeros(n_y)
            sig_ctrl = np.zeros(n_sc)
            sig_model = np.zeros(n_sm)
            scratch = np.empty((5, n_states))
            ev = np.zeros(N_EV, dtype=np.int64)
            e = np.empty(extrema.shape[1])
            cw = workspace(cd)
            for k0 in range(0, n_steps, ctrl_every):
                t = k0 * dt
                measure(t, x, p, b, ws, key, y)
                if handles_dropout or y[M_VALID] != 0.0:  # a lost sample: the last command holds
                    step(t, y, cp, cs, cd, cw, u, sig_ctrl)
                k1 = min(k0 + ctrl_every, n_steps)
                if segment(i, k0, k1, dt, out_every, n_finite, x, u, p, b, ws, key, sig_ctrl, scratch, ev, e,
                           sig_model, states, sigs, reason, end_time, breakout_time, extrema, end_step, part):
                    break
            freeze(i, x, n_steps, n_out, out_every, states, sigs, end_step)
        return stamp

    return compiled(loop, parallel=True)


def _make_plant_kernels(plant, segment, freeze):
    measure = plant.measure
    stamp = _STAMP

    def sense(t, P, B, WS, keys, X, end_step, Y):
        """Measurements of every run still going (the Python-controller loop)."""
        for i in prange(X.shape[0]):
            if end_step[i] < 0:
                measure(t, X[i], P[i], B[i], WS[i], keys[i], Y[i])
        return stamp

    def advance(P, B, WS, keys, X, U, SIGC, k0, k1, n_steps, dt, out_every, n_finite, n_sm, states, sigs, reason,
                end_time, breakout_time, extrema, end_step, part):
        """One control interval of every run still going, with its command held (ZOH); the last
        interval (k1 == n_steps) also writes the outputs after each run's end."""
        n_runs, n_states = X.shape
        n_out = states.shape[1]
        for i in prange(n_runs):
            if end_step[i] >= 0:
                continue
            x = X[i]
            scratch = np.empty((5, n_states))
            ev = np.zeros(N_EV, dtype=np.int64)
            e = np.empty(extrema.shape[1])
            sig_model = np.zeros(n_sm)
            ended = segment(i, k0, k1, dt, out_every, n_finite, x, U[i], P[i], B[i], WS[i], keys[i], SIGC[i],
                            scratch, ev, e, sig_model, states, sigs, reason, end_time, breakout_time, extrema,
                            end_step, part)
            if ended or k1 == n_steps:
                freeze(i, x, n_steps, n_out, out_every, states, sigs, end_step)
        return stamp

    return compiled(sense, parallel=True), compiled(advance, parallel=True)


class ClosedLoop:
    """The compiled kernels of one model (and, for the compiled loop, one controller step).

    Parameters
    ----------
    plant : Plant
        The model's functions.
    controller : refloat.contracts.loop.ControllerFunctions or None
        The controller's jitable functions (None: the plant kernels only).
    """

    def __init__(self, plant, controller):
        self.plant = plant
        self.controller = controller
        segment, freeze = _make_segment(plant)
        self._loop = _make_loop(plant, controller, segment, freeze) if controller is not None else None
        self._sense, self._advance = _make_plant_kernels(plant, segment, freeze)

    @property
    def signatures(self):
        """The argument types the compiled loop has been compiled (or loaded from the cache) for."""
        return list(self._loop.signatures) if self._loop is not None else []

    @staticmethod
    def _outputs(n_runs, n_states, n_steps, dt, out_every, n_sig, n_watch):
        n_out = n_steps // out_every + 1
        return dict(
            time=np.arange(n_out) * out_every * dt,
            states=np.empty((n_runs, n_out, n_states)),
            signals=np.zeros((n_runs, n_out, n_sig)),
            reason=np.zeros(n_runs, dtype=np.int64),
            end_time=np.full(n_runs, n_steps * dt),
            breakout_time=np.full(n_runs, np.nan),
            extrema=np.full((n_runs, n_watch), -np.inf),
            end_step=np.full(n_runs, -1, dtype=np.int64),
            part=np.full(n_runs, -1, dtype=np.int64),
        )

    @staticmethod
    def _steps(duration, dt, sample_time, output_interval):
        """Step counts of the run, of a control interval and of an output interval."""
        ratio = sample_time / dt if dt > 0 else math.nan
        if not (math.isfinite(ratio) and ratio >= 1.0 - 1e-9 and abs(ratio - round(ratio)) < 1e-9):
            raise SimulationError(f"controller sample_time: {sample_time:g} s is not a whole number of integration "
                                  f"steps of {dt:g} s; use a multiple of the step")
        n_steps = int(round(duration / dt))
        ctrl_every = max(1, int(round(sample_time / dt)))
        out_every = max(1, int(round(output_interval / dt)))
        return n_steps, ctrl_every, out_every

    def run(self, batch, controller, duration, dt, output_interval, progress=None):
        """Integrate a batch under the compiled controller.

        Parameters
        ----------
        batch : Batch
            The plant's arrays (parameters, bags, workspace, keys, initial state) and layout.
        controller : refloat.contracts.loop.CompiledController
            The controller's arrays (parameters, state, shared data) and sample time, for the
            functions this loop was built with.
        duration, dt, output_interval : float
            End time, step and output interval [s].
        progress : callable, optional
            ``progress(fraction)``, called at the start and the end.

        Returns
        -------
        refloat.solvers.trajectory.SimulationResult
            The batch's trajectory; ``batch.X`` and ``controller.state`` hold the final values.
        """
        if controller.functions is not self.controller:
            raise ValueError("controller: this loop was compiled for other controller functions")
        n_steps, ctrl_every, out_every = self._steps(duration, dt, controller.sample_time, output_interval)
        n_runs, n_states = batch.X.shape
        out = self._outputs(n_runs, n_states, n_steps, dt, out_every,
                            len(batch.signal_names) + len(controller.signal_names), batch.n_watch)
        if progress is not None:
            progress(0.0)
        with announce_compile([self._loop], COMPILE_NOTICE, self.plant.name):
            self._loop(batch.P, batch.B, batch.WS, batch.keys, controller.params, controller.state, controller.data,
                       batch.X, np.int64(n_steps), float(dt), np.int64(ctrl_every), np.int64(out_every),
                       np.int64(batch.n_finite), np.int64(controller.n_commands), np.int64(batch.n_measurements),
                       np.int64(len(batch.signal_names)), np.int64(len(controller.signal_names)), out["states"],
                       out["signals"], out["reason"], out["end_time"], out["breakout_time"], out["extrema"],
                       out["end_step"], out["part"])
        if progress is not None:
            progress(1.0)
        return self._result(batch, out, tuple(batch.signal_names) + tuple(controller.signal_names))

    def run_python(self, batch, controller, duration, dt, output_interval, progress=None):
        """Integrate a batch under a controller written in Python (the documented slower loop).

        The compiled plant advances every run one control interval at a time; between intervals
        ``controller.step(t, measurement)`` is called with a dict of the measurements
        (``batch.measurement_names``, arrays over every run of the batch) and returns the
        commands, shape (n_runs, n_commands); a run that has ended is frozen, so what it reads
        and what is commanded to it no longer matter. A controller with ``signal_names`` has them logged after the model's signals:
        ``step`` sets ``controller.signals`` (a dict of arrays over the same runs).

        Parameters
        ----------
        batch : Batch
            As :meth:`run`.
        controller : object
            ``sample_time`` [s], ``reset(n_runs)``, ``step(t, measurement) -> command``.
        duration, dt, output_interval : float
            End time, step and output interval [s].
        progress : callable, optional
            ``progress(fraction)``, called after each control interval at most every 1 %.

        Returns
        -------
        refloat.solvers.trajectory.SimulationResult
            As :meth:`run`.
        """
        missing = [name for name in ("sample_time", "reset", "step") if not hasattr(controller, name)]
        if missing:
            raise SimulationError(f"controller: a {type(controller).__name__} has no {', '.join(missing)}; a controller "
                                  "needs sample_time [s], reset(n_runs) and step(t, measurement) -> command")
        n_steps, ctrl_every, out_every = self._steps(duration, dt, float(controller.sample_time), output_interval)
        n_runs, n_states = batch.X.shape
        csig = tuple(getattr(controller, "signal_names", ()))
        handles_dropout = bool(getattr(controller, "handles_dropout", False))
        out = self._outputs(n_runs, n_states, n_steps, dt, out_every, len(batch.signal_names) + len(csig),
                            batch.n_watch)
        Y = np.zeros((n_runs, batch.n_measurements))
        U = np.zeros((n_runs, batch.n_commands))
        SIGC = np.zeros((n_runs, len(csig)))
        controller.reset(n_runs)
        every = max(1, (n_steps // ctrl_every) // 100)
        if progress is not None:
            progress(0.0)
        with announce_compile([self._sense, self._advance], COMPILE_NOTICE, self.plant.name):
            for j, k0 in enumerate(range(0, n_steps, ctrl_every)):
                if not (out["end_step"] < 0).any():
                    break
                t = k0 * dt
                self._sense(t, batch.P, batch.B, batch.WS, batch.keys, batch.X, out["end_step"], Y)
                meas = {name: Y[:, c].copy() for c, name in enumerate(batch.measurement_names)}
                command = np.asarray(controller.step(t, meas), dtype=float)
                width = command.size // n_runs if n_runs else 0
                if command.size != n_runs * width or width not in (N_LIFT_COMMANDS, batch.n_commands):
                    raise SimulationError(f"controller: step returned shape {command.shape}; it must return "
                                          f"({n_runs}, {batch.n_commands}) or ({n_runs}, {N_LIFT_COMMANDS}) "
                                          "(no trim), one command row per run")
                # a run whose sample was lost keeps its last command, unless the controller handles that;
                # a controller without a trim column trims 0
                fresh = np.ones(n_runs, dtype=bool) if handles_dropout else Y[:, M_VALID] != 0.0
                U[fresh, :width] = command.reshape(n_runs, width)[fresh]
                logged = getattr(controller, "signals", None) or {}
                for c, name in enumerate(csig):
                    SIGC[:, c] = logged.get(name, 0.0)
                self._advance(batch.P, batch.B, batch.WS, batch.keys, batch.X, U, SIGC, np.int64(k0),
                              np.int64(min(k0 + ctrl_every, n_steps)), np.int64(n_steps), float(dt),
                              np.int64(out_every),
                              np.int64(batch.n_finite), np.int64(len(batch.signal_names)), out["states"],
                              out["signals"], out["reason"], out["end_time"], out["breakout_time"],
                              out["extrema"], out["end_step"], out["part"])
                if progress is not None and j % every == 0:
                    progress(min(1.0, k0 / max(n_steps, 1)))
        if progress is not None:
            progress(1.0)
        return self._result(batch, out, tuple(batch.signal_names) + csig)

    @staticmethod
    def _result(batch, out, signal_names):
        reasons = np.array([TERMINATION_REASONS[r] for r in out["reason"]], dtype=object)
        parts = np.array([batch.surfaced_part_name(c) for c in out["part"]], dtype=object)
        sig = out["signals"]
        signals = {name: np.ascontiguousarray(sig[:, :, c]) for c, name in enumerate(signal_names)}
        return SimulationResult(out["time"], out["states"], signals, reasons, out["end_time"], out["breakout_time"],
                                batch.extrema(out["extrema"]), tuple(batch.state_names), parts)
