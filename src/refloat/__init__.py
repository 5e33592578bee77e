"""refloat — simulate and control the raising of a sunken vessel with gas lift bags.

Implements Velayudhan (2018), *Ocean Engineering*, doi:10.1016/j.oceaneng.2018.10.049,
in "paper" mode, and a physically complete "physical" mode (see ``docs/PHYSICS.md``).

The library is layered as in PyBaMM: a *model* (``refloat.models``) holds equations,
*parameters* (``refloat.scenario.schema``) hold numbers, a *solver* (``refloat.solvers.numpy_loop``)
integrates, and a *run* (``refloat.simulation``) wires them together and writes results.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
