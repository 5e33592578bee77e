"""README.md's numbers are the output of the commands printed beside them.

scripts/readme_numbers.py regenerates every numbers block of the README from its
command; this test regenerates them (with the script's --fast shortcut for the
reproduction and compare blocks: the same runs through the library in this process;
the Monte Carlo command runs as printed) and compares with the README.
After a change that moves the numbers: python scripts/readme_numbers.py --write.
"""

from __future__ import annotations

import importlib.util
import re
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

def _script():
    spec = importlib.util.spec_from_file_location("readme_numbers", ROOT / "scripts" / "readme_numbers.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


rn = _script()


def test_every_block_prints_its_command():
    blocks = rn.readme_blocks()
    assert set(blocks) == {"reproduction", "uncontrolled", "montecarlo"}
    assert f"`{rn.REPRODUCE}`" in blocks["reproduction"]
    assert f"`{rn.COMPARE_PAPER}`" in blocks["uncontrolled"] and f"`{rn.COMPARE_PHYSICAL}`" in blocks["uncontrolled"]
    assert f"`{rn.MONTECARLO}`" in blocks["montecarlo"]


def test_no_number_of_the_results_section_sits_outside_a_block():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("### Results of the reproduction", 1)[1].split("Faster runs:", 1)[0]
    outside = rn._BLOCK.sub("", section)
    assert not re.findall(r"\d+(?:\.\d+)? ?(?:%|m/s|s\b|°|N\b)", outside), outside


def test_the_fast_shortcut_gives_the_printed_commands_numbers():
    # the uncontrolled runs end within minutes of simulated time, so the numpy engine (what
    # the printed command runs) is cheap here: the shortcut must print the same block
    from refloat.simulation import run_scenario
    from refloat.scenario import load_scenario

    numpy = {mode: run_scenario(load_scenario("velayudhan2018-250m", {"mode": mode}), "uncontrolled").summary
             for mode in ("paper", "physical")}
    assert rn.uncontrolled_block(numpy) == rn.uncontrolled_block(rn.uncontrolled_summaries(fast=True))


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("refloat") is None, reason="needs the installed refloat command")
def test_readme_numbers_match_their_commands():
    new = rn.blocks(fast=True)
    old = rn.readme_blocks()
    for name in new:
        assert old[name] == new[name], f"README block '{name}' is stale: run python scripts/readme_numbers.py --write"


def test_rewrite_replaces_only_the_blocks():
    text = "a\n<!-- readme-numbers: x -->\nold 1\n<!-- /readme-numbers -->\nb 2\n"
    assert rn.rewrite(text, {"x": "new 3\n"}) == "a\n<!-- readme-numbers: x -->\nnew 3\n<!-- /readme-numbers -->\nb 2\n"
    with pytest.raises(SystemExit):
        rn.rewrite(text, {"y": "z\n"})
