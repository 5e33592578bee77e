"""Shared fixtures: packaged scenarios shortened for fast tests."""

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
