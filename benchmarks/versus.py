"""Benchmark: the current checkout against a named git revision of refloat, in one run.

Usage (repository root; any Python 3.11+, the checkout's ``.venv`` is used for the checkout)::

    python benchmarks/versus.py                    # against 08ca3f4, full sizes, best of 3
    python benchmarks/versus.py --quick            # tiny sizes: checks the wiring, not a result
    python benchmarks/versus.py --ci-time          # the test suite of each version instead
    python benchmarks/versus.py --rev main --only paper_single,fuzzy --repeat 5 --json out.json

The old version is exported (``git archive``; not a ``git worktree``, which would register a
tree in the repository every helper shares and could be committed to) to
``benchmarks/.cache/<sha>/src`` and installed
there as CI installs it (``pip install '.[test]'``, plus numba) in ``benchmarks/.cache/<sha>/venv``;
both are made once and reused (delete the directory to redo them). Each workload runs in a
subprocess of each version's Python, ``benchmarks/versus_workloads.py`` (the same file for
both; it finds each version's API and pins what is computed, see its docstring), the versions
alternating (old, new, then new, old, ...) for ``--repeat`` rounds; a round's process warms
up once and times ``inner`` calls. The table gives the best time over all rounds and calls.

Workloads (full size; ``--quick`` in brackets):

* ``paper_single``    one 2000 s paper-mode run of ``velayudhan2018-250m`` (supervisor
                      prod-probor, exact inference, dt 0.1 s), inner 5 [1]
* ``paper_batch``     1000 [10] such runs in one batch
* ``physical_exact``  200 [10] physical-mode runs, seeds 0..199 (sensor noise), exact supervisor
* ``physical_lookup`` the same with the supervisor's 257 x 257 lookup table
                      (``controller.supervisor.lookup_table_points = 257``, as at 08ca3f4)
* ``fuzzy``           ``paper_supervisor("prod-probor").evaluate`` on 10^5 [10^3] inputs
                      uniform in [-1, 1]^2 (seed 0), inner 5 [1]
* ``cold``            a fresh process with an empty ``NUMBA_CACHE_DIR``: import, first paper
                      run, first physical run, first ``evaluate`` (compilation included),
                      ``--cold-repeat`` times [1]

Every other process of a version shares one numba cache, ``benchmarks/.cache/numba/<label>``,
so the versions never read each other's kernels and the checkout's ``src/`` gets no cache
files. ``PYTHONPATH`` and ``REFLOAT_NUMBA`` are removed from the environment of both.

``--ci-time`` runs ``python -m pytest -q`` in each version's source tree (old first), each with
an empty numba cache as on a fresh CI machine (``.ci/run`` makes a new venv), and prints the
wall time and pytest's last line. It takes as long as the two suites (~9 min each on an idle
machine).

Timings on a shared machine are not results: the load average is printed at the start and
the end; run it when the machine is idle.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CACHE = ROOT / "benchmarks" / ".cache"
WORKER = ROOT / "benchmarks" / "versus_workloads.py"
DEFAULT_REV = "08ca3f4"

#: name -> (label in the table, full-size runs or inputs, quick size, inner calls full, inner quick)
WORKLOADS = {
    "paper_single": ("one paper run, 2000 s", 1, 1, 5, 1),
    "paper_batch": ("paper batch, {n} runs x 2000 s", 1000, 10, 1, 1),
    "physical_exact": ("physical batch, {n} runs, exact supervisor", 200, 10, 1, 1),
    "physical_lookup": ("physical batch, {n} runs, 257x257 lookup table", 200, 10, 1, 1),
    "fuzzy": ("FuzzySystem.evaluate, {n} inputs", 100_000, 1000, 5, 1),
}
COLD_KEYS = (("paper_first_run_s", "cold: first paper run (compile + run)"),
             ("physical_first_run_s", "cold: first physical run (compile + run)"),
             ("fuzzy_first_evaluate_s", "cold: first FuzzySystem.evaluate"),
             ("import_s", "cold: import + load scenarios"))


@dataclass
class Version:
    label: str  # "old" or "new"
    name: str  # the revision or "checkout"
    root: Path  # source tree (pytest runs here)
    python: Path
    imports_from: Path  # refloat must be imported from under this directory


def _git(*args):
    return subprocess.run(["git", "-C", str(ROOT), *args], check=True, capture_output=True, text=True).stdout.strip()


def _say(msg):
    print(msg, file=sys.stderr, flush=True)


def old_version(rev):
    """Export ``rev`` and install it in its own venv, once; reuse both afterwards."""
    sha = _git("rev-parse", "--verify", f"{rev}^{{commit}}")
    home = CACHE / sha[:12]
    src, venv, stamp = home / "src", home / "venv", home / "installed.txt"
    python = venv / "bin" / "python"
    if not stamp.exists():
        _say(f"versus: exporting {rev} ({sha[:12]}) to {src} and installing it (once; takes minutes)")
        shutil.rmtree(home, ignore_errors=True)  # a half-made copy from an interrupted run
        src.mkdir(parents=True)
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", sha], check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(src)], input=archive, check=True)
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        subprocess.run([str(python), "-m", "pip", "install", "--quiet", f"{src}[test]", "numba"], check=True,
                       cwd=str(home))
        freeze = subprocess.run([str(python), "-m", "pip", "freeze"], check=True, capture_output=True, text=True)
        stamp.write_text(f"{sha}\n{freeze.stdout}", encoding="utf-8")
    name = sha[:7] if sha.startswith(rev) else f"{rev} ({sha[:7]})"
    return Version("old", name, src, python, venv)


def new_version(python):
    if python is None:
        venv = ROOT / ".venv" / "bin" / "python"
        python = venv if venv.exists() else Path(sys.executable)
    head = _git("rev-parse", "--short", "HEAD")
    dirty = " + uncommitted changes" if _git("status", "--porcelain", "--untracked-files=no") else ""
    return Version("new", f"checkout ({head}{dirty})", ROOT, Path(python), ROOT / "src")


def _env(version, numba_cache, threads):
    """The environment of a version's process: its venv first on PATH, as ``activate`` does."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "REFLOAT_NUMBA", "NUMBA_CACHE_DIR", "VIRTUAL_ENV")}
    # the tests look the command up with shutil.which("refloat"): it must be this version's
    env["PATH"] = os.pathsep.join([str(version.python.parent), env.get("PATH", "")])
    env["VIRTUAL_ENV"] = str(version.python.parent.parent)
    env["NUMBA_CACHE_DIR"] = str(numba_cache)
    if threads:
        env["NUMBA_NUM_THREADS"] = str(threads)
    return env


def run_worker(version, workload, args, numba_cache=None):
    """One subprocess of ``version`` doing ``workload``; returns its JSON document (or an error)."""
    size = WORKLOADS[workload][2 if args.quick else 1] if workload in WORKLOADS else 0
    inner = WORKLOADS[workload][4 if args.quick else 3] if workload in WORKLOADS else 1
    if args.inner and workload in WORKLOADS:
        inner = args.inner
    cmd = [str(version.python), str(WORKER), workload, "--inner", str(inner)]
    if workload == "fuzzy":
        cmd += ["--inputs", str(size)]
    elif workload == "cold":
        cmd += ["--inputs", str(WORKLOADS["fuzzy"][2 if args.quick else 1])]
    else:
        cmd += ["--runs", str(size)]
    cache = numba_cache or CACHE / "numba" / version.label
    cache.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as cwd:  # nothing of either tree on sys.path but the worker's folder
        proc = subprocess.run(cmd, cwd=cwd, env=_env(version, cache, args.threads), capture_output=True, text=True)
    if proc.returncode != 0:
        tail = "\n".join(proc.stderr.strip().splitlines()[-6:])
        return {"error": f"{version.label} {workload}: exit {proc.returncode}\n{tail}"}
    doc = json.loads(proc.stdout.strip().splitlines()[-1])
    origin = Path(doc["refloat_file"]).resolve()
    if not origin.is_relative_to(version.imports_from.resolve()):
        return {"error": f"{version.label} {workload}: imported refloat from {origin}, "
                         f"expected under {version.imports_from}"}
    doc["stderr_tail"] = proc.stderr.strip().splitlines()[-3:]
    return doc


def _rel(a, b):
    if a is None or b is None:
        return None
    return abs(a - b) / max(abs(a), abs(b), 1e-300) if a != b else 0.0


def compare_answers(old, new):
    """The relative difference of each answer between the versions: ``({field: diff}, notes)``."""
    diffs, notes = {}, []
    if "sum" in old:  # fuzzy: the sum and two outputs
        return {key: _rel(old[key], new[key]) for key in ("sum", "first", "last")}, notes
    for part in ("run0", "mean"):
        for key in sorted(set(old[part]) | set(new[part])):
            d = _rel(old[part].get(key), new[part].get(key))
            if d is None:
                notes.append(f"{key} only in one version")
            else:
                diffs[key] = max(diffs.get(key, 0.0), d)
    if old["reasons"] != new["reasons"]:
        notes.append(f"ends {old['reasons']} vs {new['reasons']}")
    return diffs, notes


def describe_agreement(diffs, notes):
    """'identical', or the largest relative difference with its field and the bound on the others."""
    if not diffs or max(diffs.values()) == 0:
        text = "identical" if diffs else "not compared"
    else:
        ranked = sorted(diffs.items(), key=lambda kv: -kv[1])
        text = f"{ranked[0][0]} {ranked[0][1]:.1e}"
        if len(ranked) > 1:
            text += f", others <= {ranked[1][1]:.1e}"
    return "; ".join([text, *notes])


def measure(versions, args):
    """Every selected workload, versions alternating; returns {workload: {label: [docs]}}."""
    out = {}
    for workload in args.only:
        out[workload] = {v.label: [] for v in versions}
        rounds = args.cold_repeat if workload == "cold" else args.repeat
        for k in range(rounds):
            for v in (versions if k % 2 == 0 else versions[::-1]):
                t0 = time.perf_counter()
                if workload == "cold":
                    fresh = Path(tempfile.mkdtemp(prefix=f"cold-{v.label}-", dir=CACHE))
                    try:
                        doc = run_worker(v, workload, args, numba_cache=fresh)
                    finally:
                        shutil.rmtree(fresh, ignore_errors=True)
                else:
                    doc = run_worker(v, workload, args)
                _say(f"versus: {workload} round {k + 1}/{rounds} {v.label}: "
                     + (doc["error"].splitlines()[0] if "error" in doc else f"{time.perf_counter() - t0:.1f} s"))
                out[workload][v.label].append(doc)
    return out


def _fmt(s):
    return "-" if s is None else (f"{s:.4f}" if s < 1 else f"{s:.2f}" if s < 100 else f"{s:.0f}")


def table(versions, results, args):
    """The markdown table and the warnings (workloads that differ, fall-backs, failures)."""
    lines = ["| workload | old [s] | new [s] | new/old | answers old vs new (max relative difference) |",
             "|---|---:|---:|---:|---|"]
    warnings = []
    for workload, by in results.items():
        for label, docs in by.items():
            for d in docs:
                if "error" in d:
                    warnings.append(d["error"])
                for msg in d.get("log", []):
                    if "numpy engine" in msg or "fall" in msg.lower():
                        warnings.append(f"{label} {workload}: {msg}")
        good = {label: [d for d in docs if "error" not in d] for label, docs in by.items()}
        if not all(good.values()):
            lines.append(f"| {workload} | failed | | | |")
            continue
        if workload == "cold":
            for key, name in COLD_KEYS:
                o = min(d["cold"][key] for d in good["old"])
                n = min(d["cold"][key] for d in good["new"])
                lines.append(f"| {name} | {_fmt(o)} | {_fmt(n)} | {n / o:.2f} | - |")
            continue
        size = WORKLOADS[workload][2 if args.quick else 1]
        name = WORKLOADS[workload][0].format(n=f"{size:,}".replace(",", " "))
        best = {label: min(t for d in docs for t in d["times_s"]) for label, docs in good.items()}
        # the engine's name is allowed to differ (08ca3f4 selects "numba", the refactor has one engine)
        fp_old, fp_new = ({k: v for k, v in good[label][0]["fingerprint"].items() if k != "engine"}
                          for label in ("old", "new"))
        if fp_old != fp_new:
            diff = {k: (fp_old.get(k), fp_new.get(k)) for k in set(fp_old) | set(fp_new)
                    if fp_old.get(k) != fp_new.get(k)}
            warnings.append(f"{workload}: the versions computed different workloads, no ratio: {diff}")
            ratio = "differs"
        else:
            ratio = f"{best['new'] / best['old']:.2f}"
        agree = describe_agreement(*compare_answers(good["old"][0]["answers"], good["new"][0]["answers"]))
        lines.append(f"| {name} | {_fmt(best['old'])} | {_fmt(best['new'])} | {ratio} | {agree} |")
    return lines, warnings


def header(versions, results, args, started):
    first = {v.label: next((d for docs in results.values() for d in docs[v.label] if "error" not in d), {})
             for v in versions}
    lines = [f"versus: {started} -> {time.strftime('%H:%M UTC', time.gmtime())}, {os.cpu_count()} CPUs, "
             f"load average {args.load_start:.2f} at the start, {os.getloadavg()[0]:.2f} at the end"
             + (" (loaded: not a result)" if max(args.load_start, os.getloadavg()[0]) > 1.5 else ""),
             f"best of {args.repeat} alternating rounds x "
             + (f"{args.inner} timed calls each" if args.inner else
                f"timed calls per process: paper_single, fuzzy {WORKLOADS['fuzzy'][4 if args.quick else 3]}; "
                "batches 1")
             + f"; cold: best of {args.cold_repeat}"
             + ("; QUICK sizes" if args.quick else "")]
    for v in versions:
        d = first[v.label]
        engine = next((d["fingerprint"]["engine"] for docs in results.values() for d in docs[v.label]
                       if "engine" in d.get("fingerprint", {})), "?")
        lines.append(f"{v.label}: {v.name}, API {d.get('api', '?')}, engine {engine}, numpy {d.get('numpy', '?')}, "
                     f"numba {d.get('numba', '?')} "
                     f"on {d.get('threads', '?')} threads, {v.python}")
    return lines


def ci_time(versions, args):
    rows = []
    for v in versions:
        with tempfile.TemporaryDirectory(prefix=f"ci-{v.label}-", dir=CACHE) as cache:
            cmd = [str(v.python), "-m", "pytest", "-q", "-p", "no:cacheprovider", *args.pytest_args]
            _say(f"versus: {v.label}: {' '.join(cmd)} in {v.root}")
            t0 = time.perf_counter()
            proc = subprocess.run(cmd, cwd=str(v.root), env=_env(v, cache, args.threads), capture_output=True,
                                  text=True)
            wall = time.perf_counter() - t0
        words = ("passed", "failed", "error", "skipped", "no tests")
        summary = [line for line in proc.stdout.splitlines() if any(w in line for w in words)]
        last = (summary or proc.stderr.strip().splitlines() or [""])[-1].strip()
        rows.append((v, wall, proc.returncode, last))
    load_end = os.getloadavg()[0]
    print(f"test suite, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load average "
          f"{args.load_start:.2f} at the start, {load_end:.2f} at the end"
          + (" (loaded: not a result)" if max(args.load_start, load_end) > 1.5 else "")
          + "; each with an empty numba cache")
    print("| version | wall [s] | exit | pytest |")
    print("|---|---:|---:|---|")
    for v, wall, rc, last in rows:
        print(f"| {v.label}: {v.name} | {wall:.0f} | {rc} | {last} |")
    failed = [v.label for v, _, rc, _ in rows if rc != 0]
    print(f"new/old: {rows[1][1] / rows[0][1]:.2f}" if not failed else
          f"new/old: no ratio, the suite of {' and '.join(failed)} did not pass (exit code above)")
    return {v.label: {"wall_s": wall, "exit": rc, "pytest": last} for v, wall, rc, last in rows}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rev", default=DEFAULT_REV, help=f"the old revision (default {DEFAULT_REV})")
    ap.add_argument("--new-python", default=None, help="python of the checkout (default .venv/bin/python)")
    ap.add_argument("--repeat", type=int, default=None, help="alternating rounds (default 3; --quick 1)")
    ap.add_argument("--cold-repeat", type=int, default=1, help="cold-compile processes per version (default 1)")
    ap.add_argument("--only", default=",".join([*WORKLOADS, "cold"]), help="comma-separated workloads")
    ap.add_argument("--inner", type=int, default=None,
                    help="timed calls per process for every workload (default: 5 for paper_single and fuzzy, 1 else)")
    ap.add_argument("--quick", action="store_true", help="tiny sizes: checks the wiring only")
    ap.add_argument("--threads", type=int, default=None, help="NUMBA_NUM_THREADS for both (default numba's)")
    ap.add_argument("--ci-time", action="store_true", help="time each version's test suite instead")
    ap.add_argument("--pytest-args", nargs=argparse.REMAINDER, default=[],
                    help="with --ci-time: extra pytest arguments (the rest of the line)")
    ap.add_argument("--json", default=None, help="also write every measurement to this file")
    args = ap.parse_args(argv)
    if args.repeat is not None and args.repeat < 1 or args.cold_repeat < 0 or (args.inner or 1) < 1:
        ap.error("--repeat and --inner must be at least 1, --cold-repeat at least 0")
    if args.new_python and not Path(args.new_python).is_file():
        ap.error(f"--new-python: no file {args.new_python}; give the python of the checkout's venv")
    try:
        _git("rev-parse", "--verify", f"{args.rev}^{{commit}}")
    except subprocess.CalledProcessError:
        ap.error(f"--rev: '{args.rev}' is not a commit of {ROOT}; give a commit, tag or branch (git log)")
    args.only = [w.strip() for w in args.only.split(",") if w.strip()]
    unknown = [w for w in args.only if w not in WORKLOADS and w != "cold"]
    if unknown:
        ap.error(f"--only: unknown workload(s) {', '.join(unknown)}; choose from {', '.join([*WORKLOADS, 'cold'])}")
    if args.repeat is None:
        args.repeat = 1 if args.quick else 3
    if args.cold_repeat == 0:
        args.only = [w for w in args.only if w != "cold"]
    args.load_start = os.getloadavg()[0]
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    CACHE.mkdir(parents=True, exist_ok=True)
    versions = [old_version(args.rev), new_version(args.new_python)]
    if args.ci_time:
        doc = {"ci_time": ci_time(versions, args)}
    else:
        results = measure(versions, args)
        lines, warnings = table(versions, results, args)
        print("\n".join(header(versions, results, args, started) + [""] + lines))
        for w in warnings:
            print(f"WARNING: {w}")
        doc = {"results": results, "warnings": warnings}
    doc.update({"rev": args.rev, "versions": {v.label: v.name for v in versions}, "started": started,
                "python": platform.python_version(), "argv": sys.argv[1:]})
    if args.json:
        Path(args.json).write_text(json.dumps(doc, indent=1, default=str), encoding="utf-8")
    failed = doc.get("warnings") and any("exit" in w or "imported refloat" in w for w in doc["warnings"])
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
