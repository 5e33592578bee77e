"""Shared fixtures: packaged scenarios shortened for fast tests."""

import matplotlib
import pytest

matplotlib.use("Agg")

from refloat.scenario import load_scenario  # noqa: E402


@pytest.fixture
def short_scenario():
    """The 250 m case cut to 160 s: breakout and the post-breakout transient only."""
    return load_scenario("velayudhan2018-250m", {"simulation": {"duration_s": 160.0}})
