"""refloat — simulate and control the raising of a sunken vessel with gas lift bags.

Implements Velayudhan (2018), *Ocean Engineering*, doi:10.1016/j.oceaneng.2018.10.049,
in "paper" mode, and a physically complete "physical" mode (see ``docs/PHYSICS.md``).

The public API (``docs/api.md``; the README's "Python API" section runs as written):

:func:`load_scenario`   a packaged scenario by name, or a ``.toml`` file, validated
:class:`Scenario`       the validated scenario (``with_values`` sets fields by dotted path)
:class:`Simulation`     ``Simulation(scenario, controller, mode).run(n_runs, seeds) -> Result``
:class:`Result`         time, named series with units, ``summary``, ``termination_reason``,
                        ``to_pandas()``, ``plot()``, ``save()``
:func:`load_result`     read back a folder ``Result.save`` / ``refloat run`` wrote -> ``SavedResult``
:func:`design`          every value refloat derives for a plan, with its rule (``refloat design``)
:func:`check_plan`      the plan check before anything is simulated -> ``PlanReport``
:func:`compare`         several controllers on one plan, written to a folder (``refloat compare``)
:func:`run_study`       a Monte Carlo study over the scenario's uncertain inputs -> ``StudyResult``
:mod:`fuzzy`            Mamdani inference with MATLAB semantics, ``.fis``/``.fll`` files

The names are imported on first use (PEP 562), so that ``import refloat`` and the
command line start without loading numpy, numba and the models.
"""

from refloat._version import __version__

__all__ = ["__version__", "load_scenario", "Scenario", "Simulation", "Result", "load_result", "design", "check_plan",
           "compare", "run_study", "StudyResult", "fuzzy"]


def __getattr__(name):
    # each import written out (not looked up in a table), so that the import graph of
    # tests/test_architecture.py sees what the package re-exports
    if name == "load_scenario":
        from refloat.scenario.io import load_scenario as value
    elif name == "Scenario":
        from refloat.scenario.schema import Scenario as value
    elif name == "Simulation":
        from refloat.simulation import Simulation as value
    elif name == "Result":
        from refloat.result import Result as value
    elif name == "load_result":
        from refloat.result.saved import load_result as value
    elif name == "design":
        from refloat.plan.design import design_items as value
    elif name == "check_plan":
        from refloat.plan.check import check_plan as value
    elif name == "compare":
        from refloat.studies.compare import compare as value
    elif name == "run_study":
        from refloat.studies.runner import run_study as value
    elif name == "StudyResult":
        from refloat.studies.result import StudyResult as value
    elif name == "fuzzy":
        import refloat.fuzzy as value
    else:
        raise AttributeError(f"module 'refloat' has no attribute {name!r}")
    globals()[name] = value  # found by normal lookup from now on
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
