"""Shared fixtures: packaged scenarios shortened for fast tests; the parallel run's set-up."""

import os
import subprocess
import sys

import matplotlib
import pytest

matplotlib.use("Agg")

from refloat.scenario import load_scenario  # noqa: E402


@pytest.fixture
def short_scenario():
    """The 250 m case cut to 160 s: breakout and the post-breakout transient only."""
    return load_scenario("velayudhan2018-250m", {"simulation": {"duration_s": 160.0}})


# --- gas mass balance, asserted at the end of every physical-mode run of the suite ----------
#
# Every physical run goes through refloat.simulation.run_batch, which calls
# refloat.models.physical.summary.physical_metrics once per batch; the autouse fixture wraps it so that each run's
# balance (injected - in bags - purged - spilled - relieved - lost) is checked there,
# whichever test started the run. Tests that drive refloat.solvers.closed_loop themselves
# call assert_gas_balance on their result.
# (Runs in worker processes of a Monte Carlo pool are checked by the worker-side tests
# in-process only; a pool's children do not inherit the fixture.)

GAS_BALANCE_RTOL = 1e-9
GAS_BALANCE_CHECKS = {"runs": 0}


def assert_gas_balance(result, n_bags, rtol=GAS_BALANCE_RTOL):
    """Assert that no gas was created or destroyed in any run of a physical-mode result."""
    import numpy as np

    from refloat.models.physical.summary import gas_balance

    error, scale = gas_balance(result.states[:, 0, :], result.states[:, -1, :], n_bags, result.state_names)
    bad = np.abs(error) > rtol * np.maximum(scale, 1e-300)
    assert not bad.any(), (f"gas mass balance broken: error {error[bad]} kg of {scale[bad]} kg "
                           f"(relative {np.abs(error[bad]) / np.maximum(scale[bad], 1e-300)})")
    GAS_BALANCE_CHECKS["runs"] += result.n_runs


@pytest.fixture(autouse=True)
def _gas_balance_hook(monkeypatch):
    from refloat.models.physical import summary

    original = summary.physical_metrics

    def checked(result, P, n_bags, *args, **kwargs):
        assert_gas_balance(result, n_bags)
        out = original(result, P, n_bags, *args, **kwargs)
        for line in out:
            assert "gas_balance_error_kg" in line
        return out

    monkeypatch.setattr(summary, "physical_metrics", checked)
    yield


# --- the suite in parallel (pytest -n auto) ----------------------------------------------------
#
# Every worker reads one numba cache (refloat._jit.cache_root(), or NUMBA_CACHE_DIR).
# Left alone, each worker would compile the same closed loops side by side on a cold cache, a
# minute of CPU each; so before the workers start, the controller process compiles the kernels
# that nearly every test needs, one child process per kernel, all at once, and the workers load
# them from disk. The browser tests share one report and one Chromium: they go to one worker.

def _warm_up_source(mode):
    return (
        "from refloat.scenario import load_scenario\n"
        "from refloat.simulation import Simulation\n"
        f"Simulation(load_scenario('velayudhan2018-250m', {{'simulation': {{'duration_s': 1.0}}}}), mode={mode!r}).run()\n"
    )


def pytest_configure(config):
    workers = getattr(config.option, "numprocesses", None)
    if not workers or hasattr(config, "workerinput") or os.environ.get("REFLOAT_TEST_NO_WARM_UP") == "1":
        return
    children = [subprocess.Popen([sys.executable, "-c", _warm_up_source(mode)], stdout=subprocess.DEVNULL,
                                 stderr=subprocess.PIPE, text=True) for mode in ("paper", "physical")]
    for child in children:
        _, err = child.communicate()
        if child.returncode != 0:  # the tests themselves will say what is wrong
            sys.stderr.write(f"numba warm-up failed (exit {child.returncode}): {err.strip().splitlines()[-1:]}\n")


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_make_scheduler(config, log):
    from xdist.scheduler import LoadGroupScheduling

    return LoadGroupScheduling(config, log)


def pytest_collection_modifyitems(config, items):
    if not config.pluginmanager.hasplugin("xdist"):
        return
    for item in items:
        if "tests/browser/" in item.nodeid.replace("\\", "/") or item.nodeid.startswith("browser/"):
            item.add_marker(pytest.mark.xdist_group("browser"))
