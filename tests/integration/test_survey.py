"""Random lifts nobody tuned for (scripts/lift_survey.py): in paper mode every one is either refused
by the plan check with its fix, or reaches and holds its target inside the limits."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("numba")

_SPEC = importlib.util.spec_from_file_location("lift_survey", Path(__file__).resolve().parents[2] / "scripts" / "lift_survey.py")
survey = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(survey)


@pytest.mark.parametrize("seed", [1, 2])
def test_random_lifts_are_refused_or_safe_in_paper_mode(seed):
    rng = np.random.default_rng(seed)
    verdicts = []
    for i in range(40):
        doc = survey.size_lift(survey.random_lift(rng, i))
        verdict, why, _ = survey.run_one(doc, "paper")
        verdicts.append(verdict)
        assert verdict in ("safe", "refused"), (doc["name"], verdict, doc["vessel"], doc["site"], doc["bags"])
        if verdict == "refused":
            assert why and ":" in why  # one line naming the field
    assert verdicts.count("safe") >= 30  # the check refuses the unsafe few, not everything
