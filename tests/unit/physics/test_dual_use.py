"""The physics functions the plant calls are dual-use: on numpy arrays from Python and compiled on numbers.

Each is compiled inside a small numba function on one element's numbers and compared with the
same function called from Python on the whole array: the engine's and the analysis' answers
come from the same source. 1e-13 relative covers last-bit differences between numpy's and
LLVM's transcendental functions; compiled on numbers, every result is a float, not a 0-d array."""

import numba
import numpy as np
import pytest

from refloat.physics import bags, drag, gas, seabed, sensors, supply, valves
from refloat.physics.numeric import anywhere, uniform, where

RNG = np.random.default_rng(5)
N = 48
MASS = RNG.uniform(0.0, 60.0, N)
DEPTH = RNG.uniform(0.0, 400.0, N)
P_UP = RNG.uniform(1e5, 5e6, N)
RATIO = RNG.uniform(0.3, 1.2, N)
OPENING = RNG.uniform(-0.2, 1.2, N)
W = RNG.uniform(-1.0, 1.0, N)
Q = RNG.uniform(-0.1, 0.1, N)
T = RNG.uniform(0.0, 40.0, N)
SHAPE = RNG.integers(0, 3, N)
CLOSED = SHAPE == 1  # horizontal cylinders are closed bags, parachutes open

CASES = {
    "bag_gas_state": (bags.bag_gas_state, (MASS, DEPTH, SHAPE, 1.2, 1.9, 283.0, 0.028965, CLOSED)),
    "orifice_mass_flow": (valves.orifice_mass_flow, (P_UP, RATIO * P_UP, 0.03, 0.65, 283.0, 0.028965, 1.4)),
    "valve_opening_rate": (valves.valve_opening_rate, (RATIO - 0.3, OPENING, 0.2, 2.0)),
    "crossflow_drag": (drag.crossflow_drag, (W, Q, 3.0, 6.0, 1.2, 1025.0)),
    "open_bag_spill_rate": (bags.open_bag_spill_rate, (MASS, 0.5, DEPTH, W, 1.0, 1.8, 283.0, 0.028965, 1.0, 1e-9,
                                                       1025.0, 9.81, 101325.0, 1.8)),
    "relief_valve_mass_flow": (bags.relief_valve_mass_flow, (P_UP, P_UP - 2e4 * RATIO, 0.002, 283.0, 0.028965, 1.4,
                                                             0.65, 1e4, 2e3)),
    "injector_mass_flow": (supply.injector_mass_flow, (2e7, P_UP, OPENING, 1e-4, 0.8, 283.0, 0.028965, 1.4,
                                                       MASS - 5.0)),
    "generator_mass_released": (supply.generator_mass_released, (T, 5.0, 15.0, 300.0)),
    "residual_suction": (seabed.residual_suction, (T, 10.0, 5e4, 2.0)),
    "breakout_progress_rate": (seabed.breakout_progress_rate, (MASS * 1e3, 2.4e4, 100.0, 1e3, 2.0)),
    "pressure_depth": (sensors.pressure_depth, (DEPTH, W, 300.0, 10.0, 0.0, 1025.0, 9.81, 101325.0)),
    "polytropic_temperature": (gas.polytropic_temperature, (P_UP, 2.6e6, 283.0, 1.2)),
}


def _element(args, i):
    return tuple(a[i].item() if isinstance(a, np.ndarray) else a for a in args)


@pytest.mark.parametrize("name", list(CASES))
def test_compiled_on_numbers_equals_python_on_arrays(name):
    func, args = CASES[name]
    on_arrays = func(*args)
    on_arrays = on_arrays if isinstance(on_arrays, tuple) else (on_arrays,)
    compiled = numba.njit(lambda values: func(*values))
    for i in range(N):
        got = compiled(_element(args, i))
        got = got if isinstance(got, tuple) else (got,)
        for g, e in zip(got, on_arrays):
            assert isinstance(g, float), (name, type(g))
            assert g == pytest.approx(float(np.broadcast_to(e, (N,))[i]), rel=1e-13, abs=1e-300), (name, i)


def test_where_and_uniform_give_numbers_for_numbers_and_arrays_for_arrays():
    @numba.njit
    def pick(c, x, y):
        return where(c, x, y), uniform(c), anywhere(c)

    assert pick(True, 1.0, 2.0) == (1.0, True, True)
    value, every, some = pick(np.array([True, False]), np.array([1.0, 1.0]), np.array([2.0, 2.0]))
    np.testing.assert_array_equal(value, [1.0, 2.0])
    assert not every and some
    np.testing.assert_array_equal(where(np.array([True, False]), 1.0, 2.0), [1.0, 2.0])
    assert uniform(np.array([1, 1]) == 1) and not anywhere(np.zeros(3) > 0)
