"""Regenerate the pyfuzzylite golden outputs used by ``tests/unit/fuzzy``.

pyfuzzylite (GPL, pins numpy < 2) is an *oracle only*: it is never imported by
refloat or its tests.  The script therefore runs in two steps, in two venvs:

1. ``export`` (refloat's venv): every corpus file that refloat supports and that
   fuzzylite can express is exported to ``tests/unit/fuzzy/golden/fll/<name>.fll``
   with fuzzylite's midpoint integration at ``RESOLUTION`` cells; the paper
   supervisor is exported at 101 cells.  Input grids are written alongside::

       /work/venv/bin/python scripts/make_fuzzy_golden.py export

2. ``evaluate`` (a separate venv with ``pip install pyfuzzylite``; it imports
   only ``fuzzylite``, ``numpy`` and the standard library, never refloat)::

       python3 -m venv /work/venv-fl && /work/venv-fl/bin/pip install pyfuzzylite
       /work/venv-fl/bin/python scripts/make_fuzzy_golden.py evaluate

   It loads each ``.fll`` with fuzzylite's ``FllImporter``, evaluates the stored
   inputs in one vectorised ``engine.process()`` and writes
   ``tests/unit/fuzzy/golden/fuzzylite.json`` (inputs, outputs, fuzzylite version).

A third mode, ``bench`` (also in the fuzzylite venv), times fuzzylite on the
paper supervisor for ``benchmarks/bench_fuzzy.py``:
``python scripts/make_fuzzy_golden.py bench FLL INPUTS.npy OUTPUTS.npy``; it
prints one JSON line with the timing.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "fuzzy" / "golden"
CORPUS = Path("/work/shared/fis-corpus")
RESOLUTION = 1000  # fuzzylite's default resolution
N_RANDOM = 120  # random points for systems with 3 or more inputs
GRID = 9  # points per axis for 1- and 2-input systems


def _inputs(system, seed):
    import numpy as np

    rng = np.random.default_rng(seed)
    lo = np.array([v.range[0] for v in system.inputs])
    hi = np.array([v.range[1] for v in system.inputs])
    if system.n_inputs <= 2:
        axes = [np.linspace(a, b, GRID) for a, b in zip(lo, hi)]
        mesh = np.meshgrid(*axes, indexing="ij")
        grid = np.column_stack([m.ravel() for m in mesh])
        # plus off-grid points, where exact ties between sets are unlikely
        extra = lo + (hi - lo) * rng.random((40, system.n_inputs))
        return np.vstack([grid, extra])
    return lo + (hi - lo) * rng.random((N_RANDOM, system.n_inputs))


def export() -> None:
    """Step 1, refloat's venv: write .fll files and input grids."""
    import numpy as np

    from refloat.fuzzy import FisFormatError, format_fll, paper_supervisor, read_fis

    (GOLDEN / "fll").mkdir(parents=True, exist_ok=True)
    manifest = {}
    cases = [(p.stem, p) for p in sorted(CORPUS.glob("*.fis"))]
    for seed, (name, path) in enumerate(cases):
        try:
            system = read_fis(path)
            text = format_fll(system.replace(integration="midpoint", n_points=RESOLUTION))
        except FisFormatError as exc:
            manifest[name] = {"skipped": str(exc)}
            continue
        (GOLDEN / "fll" / f"{name}.fll").write_text(text, encoding="utf-8")
        manifest[name] = {"fis": path.name, "inputs": _inputs(system, seed).tolist(),
                          "resolution": RESOLUTION}
    for variant in ("prod-probor", "min-max"):
        system = paper_supervisor(variant, integration="midpoint", n_points=101)
        name = f"paper-{variant}"
        (GOLDEN / "fll" / f"{name}.fll").write_text(format_fll(system), encoding="utf-8")
        x = np.random.default_rng(7).uniform(-1.2, 1.2, size=(400, 2))
        manifest[name] = {"fis": None, "inputs": x.tolist(), "resolution": 101}
    (GOLDEN / "inputs.json").write_text(json.dumps(manifest, indent=0), encoding="utf-8")


def _engine(path):
    import fuzzylite as fl

    return fl.FllImporter().from_string(Path(path).read_text(encoding="utf-8"))


def evaluate() -> None:
    """Step 2, fuzzylite's venv: evaluate every exported engine."""
    import fuzzylite as fl
    import numpy as np

    manifest = json.loads((GOLDEN / "inputs.json").read_text(encoding="utf-8"))
    out = {"fuzzylite": fl.__version__, "numpy": np.__version__, "cases": {}}
    for name, case in manifest.items():
        if "skipped" in case:
            out["cases"][name] = {"skipped": case["skipped"]}
            continue
        try:
            engine = _engine(GOLDEN / "fll" / f"{name}.fll")
            x = np.array(case["inputs"], dtype=float)
            engine.input_values = x
            engine.process()
            y = np.atleast_2d(engine.output_values)
            if y.shape[0] != x.shape[0]:
                y = y.T
            out["cases"][name] = {"inputs": case["inputs"], "outputs": y.tolist(),
                                  "resolution": case["resolution"]}
            if sum(len(b.rules) for b in engine.rule_blocks) <= 100:
                # the engine as fuzzylite itself writes it, to test refloat's .fll reader
                fl.settings.decimals = 17
                out["cases"][name]["fll_by_fuzzylite"] = fl.FllExporter().to_string(engine)
                fl.settings.decimals = 3
        except Exception as exc:  # record fuzzylite's refusal, the test skips the case
            out["cases"][name] = {"skipped": f"fuzzylite failed: {type(exc).__name__}: {exc}"}
    (GOLDEN / "fuzzylite.json").write_text(json.dumps(out), encoding="utf-8")


def bench(fll_path: str, inputs_npy: str, outputs_npy: str) -> None:
    """Time fuzzylite's vectorised engine (best of 3) on the inputs in ``inputs_npy``.

    Writes the outputs to ``outputs_npy`` and prints one JSON line with the timing.
    """
    import time

    import fuzzylite as fl
    import numpy as np

    engine = _engine(fll_path)
    x = np.load(inputs_npy)
    best = float("inf")
    for _ in range(3):
        engine.input_values = x
        t0 = time.perf_counter()
        engine.process()
        best = min(best, time.perf_counter() - t0)
    y = np.asarray(engine.output_values).reshape(len(x), -1)
    np.save(outputs_npy, y)
    print(json.dumps({"fuzzylite": fl.__version__, "numpy": np.__version__, "n": len(x),
                      "seconds": best}))


if __name__ == "__main__":
    mode = sys.argv[1] if len(sys.argv) > 1 else ""
    if mode == "export":
        export()
    elif mode == "evaluate":
        evaluate()
    elif mode == "bench":
        bench(sys.argv[2], sys.argv[3], sys.argv[4])
    else:
        sys.exit(__doc__)
