"""Scenarios: the validated parameter layer (schema, physical sections, uncertainty schema, files).

>>> from refloat.scenario import load_scenario
>>> sc = load_scenario("velayudhan2018-250m").with_values({"seabed.breakout_factor": 0.35})
>>> sc.seabed.breakout_factor
0.35
"""

from refloat.scenario.io import list_examples, list_packaged, load_scenario, packaged_text, scenario_hash, validate_file, with_mode
from refloat.scenario.paths import leaf_paths
from refloat.scenario.schema import Scenario, validation_problems
from refloat.scenario.uncertainty import Distribution, check_uncertainty, numeric_paths

__all__ = [
    "Scenario",
    "load_scenario",
    "list_packaged",
    "list_examples",
    "packaged_text",
    "validate_file",
    "with_mode",
    "scenario_hash",
    "validation_problems",
    "leaf_paths",
    "numeric_paths",
    "check_uncertainty",
    "Distribution",
]
