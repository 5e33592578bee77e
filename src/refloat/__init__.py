"""refloat — simulate and control the raising of a sunken vessel with gas lift bags.

Implements Velayudhan (2018), *Ocean Engineering*, doi:10.1016/j.oceaneng.2018.10.049,
in "paper" mode, and a physically complete "physical" mode (see ``docs/PHYSICS.md``).

The public API (``docs/api.md``; the README's "Python API" section runs as written):

:func:`load_scenario`   a packaged scenario by name, or a ``.toml`` file, validated
:class:`Scenario`       the validated scenario (``with_values`` sets fields by dotted path)
:class:`Simulation`     ``Simulation(scenario, controller, mode).run(n_runs, seeds) -> Result``
:class:`Result`         time, named series with units, ``summary``, ``termination_reason``,
                        ``to_pandas()``, ``plot()``, ``save()``
:func:`run_study`       a Monte Carlo study over the scenario's uncertain inputs -> ``StudyResult``
:mod:`fuzzy`            Mamdani inference with MATLAB semantics, ``.fis``/``.fll`` files

The names are imported on first use (PEP 562), so that ``import refloat`` and the
command line start without loading numpy, numba and the models.
"""

from importlib import import_module
from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("refloat")
except PackageNotFoundError:  # a source tree on sys.path without an install
    __version__ = "0+unknown"

#: Public name -> module that defines it.
_EXPORTS = {
    "load_scenario": "refloat.scenario.schema",
    "Scenario": "refloat.scenario.schema",
    "Simulation": "refloat.simulation",
    "Result": "refloat.result",
    "run_study": "refloat.studies.montecarlo",
    "StudyResult": "refloat.studies.montecarlo",
    "fuzzy": "refloat.fuzzy",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'refloat' has no attribute {name!r}")
    value = import_module(module) if name == "fuzzy" else getattr(import_module(module), name)
    globals()[name] = value  # looked up once
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
