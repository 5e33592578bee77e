"""The [uncertainty] table: validation of paths and distributions (refloat.scenario.uncertainty),
sampling and applying (refloat.studies.sampling)."""

import tomllib

import numpy as np
import pytest
import tomli_w
from scipy import stats

from refloat.errors import ScenarioError
from refloat.scenario import Scenario, list_packaged, load_scenario, packaged_text
from refloat.scenario.uncertainty import (
    Choice,
    LogNormal,
    Normal,
    Triangular,
    TruncNormal,
    Uniform,
    check_uncertainty,
)
from refloat.studies.sampling import active_table, run_plant, sample_values, sweep_design, uniform_deviates

UNI = {"dist": "uniform", "low": 0.25, "high": 0.45}


def _load(table):
    """The 250 m scenario with ``table`` instead of its default uncertainty table."""
    data = tomllib.loads(packaged_text("velayudhan2018-250m"))
    data["uncertainty"] = table
    return Scenario.from_dict(data, "velayudhan2018-250m")


def test_unknown_path_names_the_closest_valid_one():
    with pytest.raises(ScenarioError) as err:
        _load({"seabed.breakout_factr": UNI})
    assert "seabed.breakout_factr: unknown path; did you mean 'seabed.breakout_factor'?" in str(err.value)


@pytest.mark.parametrize(
    ("path", "dist", "message"),
    [
        ("seabed.soil", UNI, "uncertainty.seabed.soil: not a numeric field"),
        ("seabed", UNI, "uncertainty.seabed: 'seabed' is a section, not a numeric field; name a field such as 'seabed."),
        ("simulation.duration_s", {"dist": "uniform", "low": 100, "high": 200}, "uncertainty.simulation.duration_s: cannot be uncertain"),
        ("controller.smc.eta_m_s", {"dist": "uniform", "low": 0.3, "high": 0.5}, "controller is designed on the nominal scenario"),
        ("physical.controller.smc_eta_m_s", {"dist": "uniform", "low": 0.3, "high": 0.5}, "controller is designed on the nominal scenario"),
        ("physical.time_step_s", {"dist": "uniform", "low": 0.01, "high": 0.05}, "shares the integration and sampling grids"),
        ("physical.valves.discharge_coefficient", {"dist": "uniform", "low": 0.5, "high": 1.2}, "must be <= 1 but dist = 'uniform' can go above"),
        ("seabed.breakout_factor", {"dist": "normal", "mean": 0.3, "sd": 0.1}, "must be >= 0 but dist = 'normal' can go below; use dist = 'truncnormal'"),
        ("vessel.mass_kg", {"dist": "uniform", "low": 0.0, "high": 10.0}, "must be > 0 but dist = 'uniform' can go below"),
        ("seabed.breakout_factor", {"dist": "uniform", "low": 0.1, "high": 3.0}, "must be <= 2 but dist = 'uniform' can go above"),
        ("bags.count", {"dist": "uniform", "low": 5, "high": 7}, "uncertainty.bags.count: integer field; use dist = 'choice'"),
        ("bags.count", {"dist": "choice", "values": [5, 6.5]}, "integer field"),
        ("seabed.breakout_factor", {"dist": "normal", "mean": 0.3, "sd": 0.0}, "uncertainty.seabed.breakout_factor.normal.sd: input should be greater than 0"),
        ("seabed.breakout_factor", {"dist": "uniform", "low": 0.4, "high": 0.3}, "low (0.4) must be < high (0.3)"),
        ("seabed.breakout_factor", {"dist": "uniform", "low": 0.2, "hgh": 0.3}, "unknown key 'hgh' for dist = 'uniform'; did you mean 'high'?"),
        ("seabed.breakout_factor", {"dist": "triangular", "low": 0.2, "mode": 0.5, "high": 0.4}, "need low <= mode <= high"),
        ("seabed.breakout_factor", {"dist": "choice", "values": [0.2, 0.3], "weights": [1]}, "weights has 1 entries but values has 2"),
        ("seabed.breakout_factor", {"dist": "truncnormal", "mean": 0.3, "sd": 0.1}, "give low and/or high"),
        ("hydrodynamics.z_w", {"dist": "gauss", "mean": -0.04, "sd": 0.01}, "does not match any of the expected tags"),
    ],
)
def test_invalid_tables_are_reported(path, dist, message):
    with pytest.raises(ScenarioError) as err:
        _load({path: dist})
    assert message in str(err.value)


def test_valid_supports_accepted():
    sc = _load({
        "seabed.breakout_factor": {"dist": "truncnormal", "mean": 0.3, "sd": 0.2, "low": 0.0, "high": 2.0},
        "vessel.mass_kg": {"dist": "lognormal", "median": 9320.0, "sigma": 0.02},
        "bags.count": {"dist": "choice", "values": [5, 6, 7], "weights": [1, 2, 1]},
        "bags.lift_x_m": {"dist": "normal", "mean": 0.1, "sd": 0.05},
        "seabed.breakout_time_s": {"dist": "triangular", "low": 80, "mode": 100, "high": 120},
    })
    assert isinstance(sc.uncertainty["vessel.mass_kg"], LogNormal)
    assert check_uncertainty(sc.uncertainty, Scenario) == []


@pytest.mark.parametrize("name", ["velayudhan2018-250m", "velayudhan2018-300m", "velayudhan2018-350m"])
def test_packaged_scenarios_carry_a_default_table(name):
    assert name in list_packaged()
    table = load_scenario(name).uncertainty
    # k_p, drag, valve discharge coefficient, current speed, sensor noise (issue 5)
    for path in ("seabed.breakout_factor", "physical.hull.drag_heave", "physical.valves.discharge_coefficient",
                 "physical.current.speed_m_s", "physical.sensors.pressure_noise_pa"):
        assert path in table


def test_physical_entries_are_ignored_in_paper_mode():
    table = load_scenario("velayudhan2018-250m").uncertainty
    active, ignored = active_table(table, "paper")
    assert "physical.hull.drag_heave" in ignored and "physical.hull.drag_heave" not in active
    assert "seabed.breakout_factor" in active
    # physical mode purges through its valves, never at actuators.max_purge_rate_m3_s (refloat.models.modes)
    active, ignored = active_table(table, "physical")
    assert ignored == ["actuators.max_purge_rate_m3_s"]
    assert active == {p: d for p, d in table.items() if p != "actuators.max_purge_rate_m3_s"}


def test_toml_round_trip_keeps_the_table(tmp_path):
    sc = load_scenario("velayudhan2018-250m")
    path = tmp_path / "rt.toml"
    path.write_text(tomli_w.dumps(sc.to_toml_dict()))
    assert tomllib.loads(path.read_text())["uncertainty"]["seabed.breakout_factor"]["dist"] == "uniform"
    assert load_scenario(path) == sc


def test_inverse_cdfs_against_scipy():
    u = np.linspace(0.01, 0.99, 25)
    np.testing.assert_allclose(Normal(dist="normal", mean=1.0, sd=2.0).ppf(u), stats.norm.ppf(u, 1.0, 2.0))
    np.testing.assert_allclose(Uniform(dist="uniform", low=2.0, high=5.0).ppf(u), 2.0 + 3.0 * u)
    np.testing.assert_allclose(LogNormal(dist="lognormal", median=3.0, sigma=0.5).ppf(u), stats.lognorm.ppf(u, 0.5, scale=3.0))
    tri = Triangular(dist="triangular", low=1.0, mode=1.5, high=4.0)
    np.testing.assert_allclose(tri.ppf(u), stats.triang.ppf(u, 0.5 / 3.0, loc=1.0, scale=3.0))
    for low, high in ((-0.5, 2.0), (None, 0.3), (1.5, None), (2.0, 4.0), (-6.0, -3.0)):
        tn = TruncNormal(dist="truncnormal", mean=1.0, sd=2.0, low=None if low is None else 1.0 + 2.0 * low,
                         high=None if high is None else 1.0 + 2.0 * high)
        a = -np.inf if low is None else low
        b = np.inf if high is None else high
        np.testing.assert_allclose(tn.ppf(u), stats.truncnorm.ppf(u, a, b, loc=1.0, scale=2.0), rtol=1e-9)
    ch = Choice(dist="choice", values=[1.0, 2.0, 3.0], weights=[1.0, 0.0, 3.0])
    assert set(ch.ppf(u)) == {1.0, 3.0}
    assert np.mean(ch.ppf(uniform_deviates(range(4000), "x")) == 3.0) == pytest.approx(0.75, abs=0.03)


def test_sample_with_a_generator():
    rng = np.random.default_rng(1)
    x = Uniform(dist="uniform", low=0.0, high=1.0).sample(rng)
    assert 0.0 <= x < 1.0


def test_samples_depend_only_on_seed_and_path():
    one = _load({"seabed.breakout_factor": UNI})
    two = _load({"bags.lift_x_m": {"dist": "normal", "mean": 0.1, "sd": 0.03}, "seabed.breakout_factor": UNI})
    seeds = [11, 12, 2**62 + 3]
    a = sample_values(one.uncertainty, seeds)["seabed.breakout_factor"]
    b = sample_values(two.uncertainty, seeds)["seabed.breakout_factor"]
    np.testing.assert_array_equal(a, b)
    assert len(set(a)) == 3 and np.all((a >= 0.25) & (a < 0.45))
    d = uniform_deviates(range(20000), "p")
    assert 0.0 < d.min() and d.max() < 1.0 and abs(d.mean() - 0.5) < 0.01


def test_run_plant_sets_and_revalidates():
    sc = _load({"seabed.breakout_factor": UNI, "bags.count": {"dist": "choice", "values": [5, 7]}})
    plant = run_plant(sc, {"seabed.breakout_factor": 0.4, "bags.count": 7.0})
    assert plant.seabed.breakout_factor == 0.4 and plant.bags.count == 7 and isinstance(plant.bags.count, int)
    assert plant.uncertainty == {} and sc.seabed.breakout_factor == 0.3


def test_sample_breaking_a_cross_field_rule_is_reported_not_clipped():
    # (the target cannot be uncertain; a sweep point goes through the same Scenario.with_values)
    sc = _load({})
    with pytest.raises(ScenarioError, match=r"site\.target_depth_m: the target .* \(run 3: site\.target_depth_m = 300"):
        run_plant(sc, {"site.target_depth_m": 300.0}, run=3)
    with pytest.raises(ScenarioError, match=r"site\.target_depth_m: the target .* \(sweep point site\.target_depth_m=300"):
        sweep_design(sc, {"site.target_depth_m": 300.0})


def test_water_depth_cannot_be_uncertain_use_a_sweep():
    with pytest.raises(ScenarioError, match="site.water_depth_m.*refloat sweep"):
        load_scenario("velayudhan2018-250m", {"uncertainty": {"site.water_depth_m": {"dist": "uniform", "low": 240.0, "high": 260.0}}})
