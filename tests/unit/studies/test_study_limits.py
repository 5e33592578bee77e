"""What a study refuses before it writes anything: results larger than the memory, an unreachable cluster."""

import pytest

from refloat.errors import RefloatError
from refloat.scenario import load_scenario
from refloat.studies.plan import montecarlo_plan
from refloat.studies.runner import bytes_per_run, check_memory, run_study


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("velayudhan2018-250m", {"simulation.duration_s": 5.0})


def test_a_study_larger_than_the_memory_is_refused_with_the_runs_that_fit(scenario):
    plan = montecarlo_plan(scenario, 1000, 1)
    per_run = bytes_per_run(plan)
    assert 1_000 < per_run < 20_000  # a row of the run table and its depth fan, a few times over
    check_memory(plan, available=1000 * per_run)  # fits exactly
    with pytest.raises(RefloatError, match=r"^--runs 1000: the results need about .* give at most 500 runs"):
        check_memory(plan, available=500 * per_run)


def test_run_study_refuses_it_before_the_folder_is_made(scenario, tmp_path):
    out = tmp_path / "mc"
    with pytest.raises(RefloatError, match=r"--runs 1000000000000: the results need about"):
        run_study(scenario, 10**12, out_dir=out)
    assert list(tmp_path.iterdir()) == []


def test_an_unreachable_scheduler_leaves_no_folder(scenario, tmp_path):
    pytest.importorskip("distributed")
    out = tmp_path / "mc"
    with pytest.raises(RefloatError, match=r"--scheduler tcp://127.0.0.1:9: cannot connect"):
        run_study(scenario, 2, out_dir=out, scheduler="tcp://127.0.0.1:9")
    assert list(tmp_path.iterdir()) == []
