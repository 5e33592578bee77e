"""The dossier of a lift plan: a bundle of results turned into sections, a verdict and its numbers.

:func:`build_dossier` reads a :class:`refloat.report.bundle.Bundle` (what ``refloat report``
computed, or one result folder) and returns plain JSON-able data, format
``refloat-dossier/1``::

    {"format", "meta", "verdict": {"status", "sentence", "reasons"},
     "sections": [plan, design, checks, lift, compare, faults, risk, weight, assumptions, manifest],
     "numbers": {"lift.max_ascent_rate_m_s": 0.398, ...}}

which :func:`refloat.report.html.render_html` renders. ``numbers`` is every reproducible number
the dossier shows, flat (no timings, dates, paths or versions): ``refloat report --rerun``
recomputes the bundle and compares them key by key.

The verdict (:func:`dossier_verdict`), one sentence in plain words at the top, and under it the
statistics behind it (``reasons``: P(failure) with its Wilson interval, Spearman ρ, field paths):

* **refused**: the plan check found errors and the run was not forced; the sentence is the
  first error's message;
* **safe**: only if the plan check passed, the nominal lift was computed and
  :func:`refloat.studies.compare.verdict` calls it safe, and the Monte Carlo study was computed with
  the Wilson 95 % upper bound of ``any_failure`` at most the acceptable risk, over runs that
  drew some uncertain input or fault;
* **unsafe** otherwise, with every reason: a limit broken in the nominal lift, P(failure) with
  its interval above the acceptable risk, a part not computed or a study with nothing uncertain
  (its runs repeat the nominal lift; both "not shown safe"), a run forced past the plan check.

The fault battery informs and does not decide: some faults no controller survives (a purge
valve failed closed breaks the ascent limit whatever the controller does).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from refloat.plan.build import build_plan
from refloat.report.blocks import DOSSIER_FORMAT, section, shown_command
from refloat.report.sections_plan import assumptions_section, checks_section, design_section, plan_section
from refloat.report.sections_results import (
    FAILURE_MARGINS,
    compare_section,
    faults_section,
    lift_section,
    manifest_section,
    missing_text,
    risk_section,
    weight_section,
)
from refloat.scenario import scenario_hash
from refloat.scenario.schema import Scenario
from refloat.studies.compare import verdict as run_verdict

__all__ = ["SECTIONS", "Section", "SECTION_IDS", "SECTION_TITLES", "DEFAULT_ACCEPTABLE_RISK", "build_dossier", "dossier_verdict"]

#: Upper bound of the Wilson 95 % interval of P(any failure) a safe plan may have [-].
DEFAULT_ACCEPTABLE_RISK = 0.05


@dataclass(frozen=True)
class Section:
    """One section of the dossier: its id, title and builder.

    Attributes
    ----------
    id, title : str
        As the built section carries them.
    build : callable
        ``build(ctx) -> (section or None, numbers)``; ``ctx`` has ``bundle``, ``scenario``,
        ``report`` (the plan check), ``acceptable_risk``, ``meta``, ``plan`` (the plan built once) and
        ``part(kind)``.
    part : str or None
        The bundle part it is made from (None: from the scenario); a section of a part the
        bundle lacks says why it is missing.
    intro : str
        Its introduction when it is missing.
    """

    id: str
    title: str
    build: object
    part: str | None = None
    intro: str = ""


@dataclass(frozen=True)
class _Context:
    bundle: object
    scenario: object
    report: object
    acceptable_risk: float
    meta: dict
    plan: object

    def part(self, kind):
        return self.bundle.part(kind)


def _unnumbered(pair):
    return pair[0], {}  # its numbers are not the dossier's


#: The sections, in order: a new section is one entry here (with its builder).
SECTIONS = (
    Section("plan", "The plan", lambda c: plan_section(c.scenario, c.plan)),
    Section("design", "The design", lambda c: design_section(c.scenario, c.plan)),
    Section("checks", "The plan checks", lambda c: checks_section(c.scenario, c.report)),
    Section("lift", "The nominal lift", lambda c: lift_section(c.part("lift"), c.scenario), "lift",
            "One run of the plan under its own controller."),
    Section("compare", "The controllers compared", lambda c: compare_section(c.part("compare"), c.scenario),
            "compare", "The plan under the baselines and the [V18] supervisor."),
    Section("faults", "The fault battery", lambda c: faults_section(c.part("faults"), c.scenario), "faults",
            "The standard fault battery: each fault kind at three moments under each controller. It informs "
            "and does not decide the verdict."),
    Section("risk", "The Monte Carlo risk", lambda c: risk_section(c.part("montecarlo"), c.scenario,
                                                                   c.acceptable_risk), "montecarlo",
            "The Monte Carlo risk of the plan over its [uncertainty] table."),
    Section("weight", "Outcome against weight error", lambda c: weight_section(c.part("weight"), c.scenario), "weight",
            "The plan's controller on wrecks 10 % lighter to 10 % heavier than planned. It informs and does not "
            "decide the verdict."),
    Section("assumptions", "The assumptions", lambda c: _unnumbered(assumptions_section(c.scenario, c.plan))),
    Section("manifest", "The manifest", lambda c: _unnumbered(manifest_section(c.bundle, c.meta))),
)
#: The sections' ids, in order.
SECTION_IDS = tuple(s.id for s in SECTIONS)
#: Their titles.
SECTION_TITLES = {s.id: s.title for s in SECTIONS}


def _forced(bundle):
    """True when the results were computed past a plan check that refused them."""
    if bundle.options.get("force"):
        return True
    return any(p.manifest.get("forced") for p in bundle.parts.values())


def _why_missing(bundle, kind, refused):
    said = bundle.manifest.get("not_computed")
    if isinstance(said, dict) and isinstance(said.get(kind), str):  # compute_bundle records why
        return said[kind]
    if refused:
        return "the plan check refused the plan, so nothing was simulated"
    skipped = bundle.options.get("skip") or []
    if kind in skipped:
        return f"skipped (--skip {kind})"
    if not bundle.options and bundle.parts:
        only = next(iter(bundle.parts))
        return f"the folder reported holds one result ({only}) only"
    return "not in the results reported"


def dossier_verdict(bundle, report, acceptable_risk):
    """The verdict of a bundle (module docstring).

    Parameters
    ----------
    bundle : refloat.report.bundle.Bundle
    report : refloat.plan.check.PlanReport
        The plan check of ``bundle.scenario``.
    acceptable_risk : float
        Largest acceptable Wilson 95 % upper bound of P(any failure) [-].

    Returns
    -------
    dict
        ``status`` (``safe``, ``unsafe``, ``refused``), ``sentence`` (one sentence), ``reasons`` (list of str).
    """
    scenario = bundle.scenario
    forced = _forced(bundle)
    if report.errors and not forced:
        reasons = [e.message for e in report.errors]
        more = f" (and {len(reasons) - 1} more)" if len(reasons) > 1 else ""
        return {"status": "refused", "sentence": f"Refused by the plan check: {reasons[0].rstrip('.')}{more}.",
                "reasons": reasons}
    # each reason twice: in plain words for the sentence, and as the numbers behind it for the list
    # under it (an engineer reads the sentence; the statistics are there to check it)
    plain, reasons = [], []
    if report.errors:
        plain.append("it was forced past the plan check, which refused it")
        reasons.append(f"forced past the plan check, which refused it: {report.errors[0].message}")
    lift = bundle.part("lift")
    if lift is None:
        plain.append("the planned lift was not simulated, so it is not shown safe")
        reasons.append("not shown safe: the nominal lift was not computed")
    else:
        said = run_verdict(lift.data["summary"], scenario)
        if said != "safe":
            plain.append(f"the planned lift itself breaks a limit ({said.removeprefix('UNSAFE: ')})")
            reasons.append(f"the nominal lift is unsafe ({said.removeprefix('UNSAFE: ')})")
    mc = bundle.part("montecarlo")
    shown = ""
    if mc is None:
        plain.append("the lift was not simulated with its uncertain inputs, so its risk is not shown")
        reasons.append("not shown safe: the Monte Carlo study was not computed")
    elif _certain(mc):
        study = _study(mc)
        said = (f"not shown safe: nothing in the plan is uncertain, so the Monte Carlo study's "
                f"{mc.data['risk']['n_runs']} runs repeat the nominal lift"
                + (" (differing only in sensor noise and current)" if study.get("mode") == "physical" else "")
                + "; give the plan an [uncertainty] table")
        plain.append(said)
        reasons.append(said)
    else:
        risk = mc.data["risk"]
        f = risk["failures"]["any_failure"]
        lo, hi = f["wilson95"]
        interval = (f"P(failure) = {100 * f['probability']:.1f} % ({f['count']} of {risk['n_runs']} runs, Wilson 95 % "
                    f"{100 * lo:.1f}-{100 * hi:.1f} %)")
        if not (hi <= acceptable_risk):
            said = (f"{interval}, whose upper bound is above the acceptable risk {100 * acceptable_risk:g} %"
                    f"{_dominant(risk)}")
            if f["count"] == 0 and acceptable_risk > 0:
                said += f"; with no failure, {_runs_to_show(acceptable_risk)} runs would show it"
            plain.append(_plain_risk(risk, acceptable_risk))
            reasons.append(said)
        shown = interval
    if reasons:
        return {"status": "unsafe", "sentence": "Unsafe: " + "; ".join(r.rstrip(".") for r in plain) + ".",
                "reasons": reasons}
    f = mc.data["risk"]["failures"]["any_failure"]
    return {"status": "safe",
            "sentence": (f"Safe: the plan passed its checks, the planned lift kept every limit, and "
                         f"{_failed(f['count'], mc.data['risk']['n_runs'])} with the plan's uncertain inputs, "
                         f"a risk within the acceptable {100 * acceptable_risk:g} %."),
            "reasons": [f"{shown}, within the acceptable risk {100 * acceptable_risk:g} %"]}


#: Each failure of the risk table in a few plain words ("... mostly by <words>").
FAILURE_WORDS = {
    "ascent_above_limit": "rising faster than the ascent-rate limit",
    "pitch_above_limit": "pitching past the pitch limit",
    "overshoot_over_limit": "rising more than 0.5 m above the target",
    "broached": "reaching the surface",
    "resank": "sinking back to the seabed",
    "impact_above_limit": "landing back too hard",
    "no_breakout": "never breaking out of the seabed",
    "re_landing": "landing back on the seabed",
    "supply_exhausted": "running out of gas",
    "diverged": "a numerical failure of the simulation",
    "target_not_held": "not holding the target depth",
}
#: Plain words of the inputs a plan's [uncertainty] table usually draws; others read their schema description.
INPUT_WORDS = {
    "vessel.mass_kg": "the wreck's weight",
    "seabed.breakout_factor": "the seabed's suction",
    "seabed.breakout_time_s": "when the seabed lets go",
    "bags.lift_x_m": "where along the hull the bags lift",
    "bags.lift_z_m": "how high on the hull the bags lift",
    "hydrodynamics.z_w": "the heave damping",
    "hydrodynamics.m_q": "the pitch damping",
    "physical.current.speed_m_s": "the current",
    "physical.hull.drag_heave": "the hull's drag",
    "physical.hull.drag_bag": "the bags' drag",
    "physical.valves.discharge_coefficient": "how freely the purge valves vent",
    "actuators.max_purge_rate_m3_s": "how fast the bags can vent",
    "actuators.max_fill_rate_m3_s": "how fast the bags can fill",
    "physical.supply.max_inflow_kg_s": "how fast the gas supply delivers",
    "site.water_temperature_k": "the water temperature",
    "physical.sensors.pressure_noise_pa": "the depth sensor's noise",
}


def _failed(count, n):
    """``"none of the 200 simulated lifts failed"`` / ``"72 of the 200 simulated lifts failed"``."""
    return f"{'none' if count == 0 else count} of the {n} simulated lifts failed"


def _input_words(path):
    """A plan field in words: :data:`INPUT_WORDS`, else the first clause of its schema description."""
    if path in INPUT_WORDS:
        return INPUT_WORDS[path]
    model, field = Scenario, None
    for part in path.split("."):
        fields = getattr(model, "model_fields", {})
        if part not in fields:
            return path
        field = fields[part]
        model = field.annotation
    text = (field.description or "").split(" [")[0].split(";")[0].strip().rstrip(".")
    return text[:1].lower() + text[1:] if text else path


def _plain_risk(risk, acceptable_risk):
    """The Monte Carlo risk in words, for the verdict's sentence (the statistics go in its reasons)."""
    f = risk["failures"]["any_failure"]
    n = risk["n_runs"]
    if f["count"] == 0:
        return (f"none of the {n} simulated lifts with the plan's uncertain inputs failed, but {n} runs are too few "
                f"to show a risk within the acceptable {100 * acceptable_risk:g} % "
                f"({_runs_to_show(acceptable_risk)} would)")
    text = f"{_failed(f['count'], n)} with the plan's uncertain inputs"
    name, margin, top, _ = _most_failing(risk)
    if name is not None:
        text += f", mostly by {FAILURE_WORDS.get(name, name.replace('_', ' '))}"
        if top is not None:
            text += f", and {_input_words(top)} ({top}) decides it most"
    return text + f": more risk than the acceptable {100 * acceptable_risk:g} %"


def _study(mc):
    """The description of the Monte Carlo study (``risk.json``'s, else ``study.json``'s)."""
    return mc.data["risk"].get("study") or mc.data.get("study") or {}


def _certain(mc):
    """True when the study drew nothing (no uncertain input, no uncertain fault): no evidence of safety."""
    study = _study(mc)
    if "uncertain" not in study:
        return False  # a study written before the list was recorded: judged on its numbers as before
    return not study["uncertain"] and not study.get("uncertain_faults")


def _runs_to_show(acceptable_risk, z=1.959963984540054):
    """Runs without a failure whose Wilson 95 % upper bound z^2 / (n + z^2) is at most ``acceptable_risk`` [-]."""
    return math.ceil(z * z * (1.0 - acceptable_risk) / acceptable_risk - 1e-9)


def _most_failing(risk):
    """The failure most runs had, its margin, and the uncertain input with the largest Spearman rho with
    that margin, and the rho: ``(name, margin, input, rho)``, None where there is none."""
    failures = {k: v for k, v in risk["failures"].items() if k != "any_failure" and v["count"] > 0}
    if not failures:
        return None, None, None, None
    name = max(failures, key=lambda k: failures[k]["count"])
    margin = FAILURE_MARGINS.get(name)
    sens = {inp: by.get(margin) for inp, by in (risk.get("sensitivity") or {}).items()}
    sens = {inp: rho for inp, rho in sens.items() if rho is not None}
    if not sens:
        return name, margin, None, None
    top = max(sens, key=lambda k: abs(sens[k]))
    return name, margin, top, sens[top]


def _dominant(risk):
    """``", mostly <failure> (p %), most sensitive to <input> (Spearman rho with <margin>)"`` or ``""``."""
    name, margin, top, rho = _most_failing(risk)
    if name is None:
        return ""
    # the risk table's name read as words ("pitch above limit"): the verdict is read before the table
    out = f", mostly {name.replace('_', ' ')} ({100 * risk['failures'][name]['probability']:.1f} %)"
    if top is not None:
        out += f", most sensitive to {top} (Spearman ρ = {rho:+.2f} with {margin})"
    return out


def _meta(bundle, acceptable_risk):
    s = bundle.scenario
    m = bundle.manifest
    options = dict(bundle.options)
    options["acceptable_risk"] = acceptable_risk
    if "command" in m:
        m = {**m, "command": shown_command(m["command"])}
    return {"title": f"Lift-plan dossier: {s.name}", "scenario_name": s.name, "mode": s.mode,
            "controller": s.controller.type, "refloat_version": m.get("refloat_version"),
            "created_utc": m.get("created_utc"), "command": shown_command(bundle.command),
            "scenario_toml": bundle.scenario_toml,
            "scenario_hash": m.get("scenario_hash_sha256") or scenario_hash(s),
            "seed": m.get("seed", s.simulation.seed), "options": options, "bundle_manifest": m}


def build_dossier(bundle, *, acceptable_risk=None, plan=None):
    """The dossier of a bundle: meta, verdict, the sections in order, the numbers.

    Parameters
    ----------
    bundle : refloat.report.bundle.Bundle
        From :func:`refloat.report.bundle.load_bundle`.
    acceptable_risk : float, optional
        Largest acceptable Wilson 95 % upper bound of P(any failure) [-]; default the bundle's
        ``options.acceptable_risk``, else :data:`DEFAULT_ACCEPTABLE_RISK`.
    plan : refloat.plan.build.Plan, optional
        The plan of the bundle's scenario, already built (the one its computation used); default
        built here. Its check, design items and resolved scenario feed every plan section.

    Returns
    -------
    dict
        JSON-able (every float finite or None), format :data:`refloat.report.blocks.DOSSIER_FORMAT`.

    Raises
    ------
    ValueError
        When ``acceptable_risk`` is not a number in [0, 1].
    """
    if acceptable_risk is None:
        acceptable_risk = bundle.options.get("acceptable_risk", DEFAULT_ACCEPTABLE_RISK)
    if isinstance(acceptable_risk, bool) or not isinstance(acceptable_risk, int | float) or not (
            math.isfinite(acceptable_risk) and 0.0 <= acceptable_risk <= 1.0):
        raise ValueError(f"acceptable_risk: {acceptable_risk!r} is not a probability; give a number in [0, 1], e.g. 0.05")
    acceptable_risk = float(acceptable_risk)
    scenario = bundle.scenario
    if plan is None or plan.scenario != scenario:
        plan = build_plan(scenario)
    report = plan.report
    status = dossier_verdict(bundle, report, acceptable_risk)
    meta = _meta(bundle, acceptable_risk)
    refused = status["status"] == "refused"
    ctx = _Context(bundle, scenario, report, acceptable_risk, meta, plan)
    numbers = {}
    built = []
    for entry in SECTIONS:
        sec, nums = entry.build(ctx)
        if sec is None:
            sec = section(entry.id, entry.title, entry.intro,
                          missing=missing_text(entry.part, _why_missing(bundle, entry.part, refused), refused))
        built.append(sec)
        numbers.update(nums)
    return {"format": DOSSIER_FORMAT, "meta": meta, "verdict": status, "sections": built,
            "numbers": dict(sorted(numbers.items()))}
