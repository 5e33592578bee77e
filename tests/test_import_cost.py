"""What ``import refloat`` and the command line's start load, each in a fresh interpreter.

``import refloat`` and ``refloat --help`` must start without numba, numpy, the physics and
``importlib.metadata`` (the version is a constant of ``refloat._version``). The scenario schema
must validate a scenario without numba (its tables are plain Python). Modules are checked,
never times: a timing threshold would fail on a loaded machine.
"""

from __future__ import annotations

import json
import subprocess
import sys

#: Modules, or top-level packages, that a light start must not have loaded.
HEAVY = ("numba", "numpy", "scipy", "pydantic", "refloat.physics", "refloat.models", "importlib.metadata")


def _loaded_after(source):
    """Names in sys.modules after running ``source`` in a fresh interpreter."""
    probe = f"{source}\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


def _heavy(loaded, names=HEAVY):
    return sorted(m for m in loaded if any(m == n or m.startswith(n + ".") for n in names))


def test_import_refloat_loads_no_numerics():
    loaded = _loaded_after("import refloat\nassert refloat.__version__")
    assert not _heavy(loaded), f"import refloat loaded {_heavy(loaded)}"


def test_cli_help_loads_no_numerics():
    source = ("import sys\nsys.argv = ['refloat', '--help']\nfrom refloat.apps.cli import main\n"
              "try:\n    main()\nexcept SystemExit:\n    pass\n")
    loaded = _loaded_after(source)
    assert "refloat.apps.cli" in loaded
    assert not _heavy(loaded), f"refloat --help loaded {_heavy(loaded)}"



def test_scenario_loads_without_numba():
    loaded = _loaded_after("from refloat.scenario import load_scenario\nload_scenario('velayudhan2018-250m')")
    compiled = _heavy(loaded, ("numba", "llvmlite"))
    assert not compiled, f"loading a scenario loaded {compiled}"
