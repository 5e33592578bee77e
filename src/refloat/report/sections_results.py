"""The dossier's sections about what was computed: the nominal lift, the comparison, the fault
battery, the Monte Carlo risk, and the manifest.

Each builder takes the bundle's :class:`refloat.report.bundle.Part` (its parsed files) and the
scenario, and returns ``(section, numbers)``; a part that is missing gives a section that is
not computed, with the reason and the command that computes it (:func:`missing_text`).
"""

from __future__ import annotations

import numpy as np

from refloat.studies.compare import verdict
from refloat.report.blocks import code, column, decimate, figure, put_number, section, table, text
from refloat.studies.battery import FAULT_CLASSES
from refloat.studies.risk import FAILURES, OVERSHOOT_LIMIT_M
from refloat.studies.weight import band_text

__all__ = ["lift_section", "compare_section", "faults_section", "risk_section", "manifest_section",
           "missing_text", "held_every_limit", "SERIES_PANELS", "FAILURE_MARGINS", "weight_section"]

#: The panels of a time-series figure: (series column, label, unit, inverted y axis).
SERIES_PANELS = (("depth_m", "depth", "m", True), ("ascent_rate_m_s", "ascent rate", "m/s", False),
                 ("pitch_deg", "pitch", "deg", False), ("gas_volume_m3", "gas volume", "m³", False))
#: The margin of :func:`refloat.studies.risk.failure_margins` that measures each failure.
FAILURE_MARGINS = {"ascent_above_limit": "ascent_margin_m_s", "pitch_above_limit": "pitch_margin_deg",
                   "overshoot_over_limit": "overshoot_margin_m", "broached": "not_broached",
                   "resank": "not_resank", "impact_above_limit": "impact_margin_m_s",
                   "no_breakout": "breakout_margin_s", "re_landing": "no_re_landing",
                   "supply_exhausted": "supply_left", "target_not_held": "target_held"}
#: The single command that computes each part on its own.
_COMMANDS = {"lift": "refloat run", "compare": "refloat compare", "faults": "refloat faults",
             "montecarlo": "refloat montecarlo", "weight": "refloat design"}
#: Summary rows of a lift: (key, label, unit, limit attribute of [simulation] or a number, None).
_SUMMARY_ROWS = (
    ("termination_reason", "why the run ended", "", None),
    ("breakout_time_s", "breakout", "s", None),
    ("max_ascent_rate_m_s", "largest ascent rate", "m/s", "ascent_rate_limit_m_s"),
    ("max_abs_pitch_deg", "largest |pitch|", "deg", "pitch_limit_deg"),
    ("max_abs_pitch_rate_deg_s", "largest |pitch rate|", "deg/s", None),
    ("overshoot_m", "overshoot above the target", "m", OVERSHOOT_LIMIT_M),
    ("time_to_target_s", "settled at the target", "s", None),
    ("final_depth_m", "final depth", "m", None),
    ("steady_state_error_m", "steady-state error", "m", None),
    ("broached", "broached", "", None),
    ("resank", "resank", "", None),
    ("impact_speed_m_s", "landing speed", "m/s", "impact_speed_limit_m_s"),
    ("time_at_surface_s", "time at the surface", "s", None),
    ("gas_injected_kg", "gas injected", "kg", None),
    ("gas_vented_kg", "gas vented", "kg", None),
    ("horizontal_drift_m", "horizontal drift", "m", None),
)


def missing_text(kind, why, refused=False):
    """The ``missing`` line of a section whose part was not computed.

    Parameters
    ----------
    kind : str
        Part kind (``lift``, ``compare``, ``faults``, ``montecarlo``).
    why : str
        Why it is missing (skipped, refused, a single result folder).
    refused : bool
        The plan check refused the plan: the part is computed only past it.

    Returns
    -------
    str
    """
    if refused:
        return (f"not computed: {why}; change the plan as the plan checks say, or compute it anyway with "
                "`refloat report SCENARIO --force`")
    return (f"not computed: {why}; compute it with `refloat report SCENARIO` "
            f"(or this part alone with `{_COMMANDS[kind]} SCENARIO`)")


def _timeseries(series_by_name, scenario):
    """Figure data of the depth / ascent rate / pitch / gas panels, one trace per run, limits drawn."""
    sim, site = scenario.simulation, scenario.site
    limits = {"depth_m": [{"name": f"target {site.target_depth_m:g} m", "value": site.target_depth_m},
                          {"name": f"seabed {site.water_depth_m:g} m", "value": site.water_depth_m}],
              "ascent_rate_m_s": [{"name": f"ascent limit {sim.ascent_rate_limit_m_s:g} m/s",
                                   "value": sim.ascent_rate_limit_m_s}],
              "pitch_deg": [{"name": f"+{sim.pitch_limit_deg:g}° limit", "value": sim.pitch_limit_deg},
                            {"name": f"-{sim.pitch_limit_deg:g}° limit", "value": -sim.pitch_limit_deg}],
              "gas_volume_m3": []}
    panels = []
    for key, label, unit, invert in SERIES_PANELS:
        traces = []
        for name, series in series_by_name.items():
            if key not in series or "time_s" not in series:
                continue
            t, y = np.asarray(series["time_s"], float), np.asarray(series[key], float)
            keep = decimate(t, [y])
            traces.append({"name": name, "x": t[keep], "y": y[keep]})
        panels.append({"label": label, "unit": unit, "invert_y": invert, "traces": traces, "limits": limits[key]})
    return {"x_label": "time", "x_unit": "s", "panels": panels}


def _limit_value(limit, sim):
    if limit is None:
        return None
    return getattr(sim, limit) if isinstance(limit, str) else float(limit)


def lift_section(part, scenario):
    """The nominal lift under the scenario's controller: its summary against the limits and its time series.

    Parameters
    ----------
    part : refloat.report.bundle.Part or None
        The ``lift`` part.
    scenario : refloat.scenario.schema.Scenario

    Returns
    -------
    tuple of (dict, dict)
        The section and its numbers (``lift.<summary key>``).
    """
    if part is None:
        return None, {}
    summary = part.data["summary"]
    sim = scenario.simulation
    numbers = {}
    rows = []
    for key, label, unit, limit in _SUMMARY_ROWS:
        if key not in summary:
            continue
        value = summary[key]
        lim = _limit_value(limit, sim)
        status = None
        if lim is not None:
            status = "ok" if value is None or value <= lim else "error"
        elif key in ("broached", "resank"):
            status = "error" if value else "ok"
        elif key == "breakout_time_s":  # a hull that never leaves the seabed is not lifted
            status = "error" if value is None else "ok"
        elif key == "time_to_target_s":  # every limit may hold while the hull never settles: target_not_held
            status = "error" if value is None else "ok"
        rows.append({"quantity": label, "key": key, "value": value, "unit": unit, "limit": lim, "status": status})
    for key, value in summary.items():
        put_number(numbers, f"lift.{key}", value)
    said = verdict(summary, scenario)
    cols = [column("quantity", "quantity"), column("value", "value"), column("unit", "unit"),
            column("limit", "limit"), column("status", "status"), column("key", "summary key")]
    controller = summary.get("controller", scenario.controller.type)
    blocks = [
        table("lift-summary", f"The lift under {controller} against the limits (L1-L3, W3)", cols, rows, "status"),
        text(f"Verdict of the run against the limits: {said}."),
        figure("lift-timeseries", f"Depth, ascent rate, pitch and gas volume under {controller}, limits drawn",
               "timeseries", _timeseries({controller: part.data["series"]}, scenario)),
    ]
    intro = (f"One run of the plan under its own controller ({controller}, {scenario.mode} mode, seed "
             f"{part.manifest.get('seed', sim.seed)}), as 'refloat run' computes it. Peaks are taken at every "
             "integration step; the figure shows the written series.")
    return section("lift", "The nominal lift", intro, blocks), numbers


def compare_section(part, scenario):
    """The controllers side by side on the plan: one row per controller with its verdict, one trace each.

    Returns
    -------
    tuple of (dict, dict)
        The section and its numbers (``compare.<controller>.<summary key>``).
    """
    if part is None:
        return None, {}
    table_data = part.data["table"]
    numbers, rows = {}, []
    for name, row in table_data.items():
        said = row.get("verdict") or verdict(row, scenario)
        rows.append({"controller": name, "termination_reason": row.get("termination_reason"),
                     "breakout_time_s": row.get("breakout_time_s"), "max_ascent_rate_m_s": row.get("max_ascent_rate_m_s"),
                     "max_abs_pitch_deg": row.get("max_abs_pitch_deg"), "overshoot_m": row.get("overshoot_m"),
                     "time_to_target_s": row.get("time_to_target_s"), "verdict": said,
                     "status": "safe" if said == "safe" else "unsafe"})
        for key, value in row.items():
            put_number(numbers, f"compare.{name}.{key}", value)
    cols = [column("controller", "controller"), column("termination_reason", "ended"),
            column("breakout_time_s", "breakout", "s"), column("max_ascent_rate_m_s", "ascent", "m/s"),
            column("max_abs_pitch_deg", "|pitch|", "deg"), column("overshoot_m", "overshoot", "m"),
            column("time_to_target_s", "on target", "s"), column("status", "status"), column("verdict", "verdict")]
    blocks = [table("compare-table", "Each controller on the plan, with its verdict against the limits", cols, rows,
                    "status"),
              figure("compare-timeseries", "Depth, ascent rate, pitch and gas volume, one trace per controller",
                     "timeseries", _timeseries(part.data["series"], scenario))]
    intro = ("The same plan under the baselines (uncontrolled, SMC alone, purge PID alone) and the [V18] supervisor, "
             "as 'refloat compare' runs them: what the controller buys.")
    return section("compare", "The controllers compared", intro, blocks), numbers


def held_every_limit(row):
    """True when a battery row broke no limit and held the target band to the end (its outcome is ``ok``;
    ``T``, the target not held, is a failure as ``target_not_held`` is in the risk table)."""
    return row.get("outcome") == "ok"


def faults_section(part, scenario):
    """The fault battery: per fault class and controller, how many cases held every limit; the full table.

    Returns
    -------
    tuple of (dict, dict)
        The section and its numbers (``faults.<case label>.<controller>.<key>``).
    """
    if part is None:
        return None, {}
    b = part.data["battery"]
    rows, controllers = b["rows"], list(b["controllers"])
    numbers = {}
    reference = {"class": "—", "title": "none (the fault-free reference)"}
    for k in controllers:
        runs = [r for r in rows if r["fault"] == "none" and r["controller"] == k]
        reference[k] = f"{sum(held_every_limit(r) for r in runs)} / {len(runs)}"
    overview = [reference]
    for cls, (title, kinds) in FAULT_CLASSES.items():
        mine = [r for r in rows if r["fault"] in kinds]
        if not mine:
            continue
        entry = {"class": cls, "title": title}
        for k in controllers:
            runs = [r for r in mine if r["controller"] == k]
            held = sum(held_every_limit(r) for r in runs)
            entry[k] = f"{held} / {len(runs)}"
            put_number(numbers, f"faults.{cls}.{k}.held", held)
            put_number(numbers, f"faults.{cls}.{k}.cases", len(runs))
        overview.append(entry)
    keys = ("max_ascent_rate_m_s", "max_abs_pitch_deg", "overshoot_m", "impact_speed_m_s", "time_at_surface_s",
            "gas_lost_faults_kg", "started_s", "depth_lost_m", "time_to_target_s", "breakout_time_s",
            "end_time_s", "final_depth_m", "gas_vented_surface_kg", "sensor_dropouts")
    full = []
    for r in rows:
        label = "none" if r["fault"] == "none" else f"{r['fault']}@{r['moment']}"
        full.append({**{k: r.get(k) for k in ("fault", "fault_class", "moment", "controller", "termination_reason",
                                               "broached", "resank", "outcome") + keys},
                     "status": "ok" if held_every_limit(r) else "error"})
        for key in keys:
            put_number(numbers, f"faults.{label}.{r['controller']}.{key}", r.get(key))
    over_cols = [column("class", "class"), column("title", "fault")] + [column(k, k) for k in controllers]
    # broached / resank and how the run ended are in the outcome's letters (B, R, S, D); the fault class
    # is the overview's. The table must fit an A4 page and a laptop screen: three figures say what a
    # battery row has to say, and the outcome cell carries the status colour instead of a column of its own
    full_cols = [column("fault", "fault"), column("moment", "moment"), column("controller", "controller"),
                 *(column(key, label, unit, significant=3) for key, label, unit in (
                     ("max_ascent_rate_m_s", "ascent", "m/s"), ("max_abs_pitch_deg", "|pitch|", "deg"),
                     ("overshoot_m", "above target", "m"), ("impact_speed_m_s", "landing", "m/s"),
                     ("gas_lost_faults_kg", "gas lost", "kg"), ("started_s", "fault at", "s"),
                     ("depth_lost_m", "sank", "m"), ("time_to_target_s", "on target", "s"))),
                 column("outcome", "outcome")]
    outcomes = "; ".join(f"{k}: {v}" for k, v in b.get("outcomes", {}).items())
    converted = (" The plan is a paper-mode plan; faults exist in physical mode only, so the battery ran it in "
                 "physical mode." if b.get("converted_from_paper") else "")
    intro = ("Each fault of docs/PHYSICS.md section 18, at breakout, mid-ascent and near the target, under each "
             "controller that lifts, as 'refloat faults' runs it. The battery informs; it does not decide the verdict: "
             "some faults no controller survives (a purge that fails closed always breaks a limit), so a plan is "
             f"judged on its nominal lift and its Monte Carlo risk.{converted}")
    blocks = [table("faults-overview", "Runs that held every limit and the target band (outcome ok), per fault class and controller",
                    over_cols, overview),
              table("faults-table", f"The full battery ({len(rows)} runs; the outcome is green where every "
                    "limit held)", full_cols, full, "status", status_column="outcome"),
              text(f"Outcome codes: {outcomes}.")]
    if b.get("skipped"):
        blocks.append(text("Not run: " + "; ".join(b["skipped"]) + "."))
    return section("faults", "The fault battery", intro, blocks), numbers


def risk_section(part, scenario, acceptable_risk):
    """The Monte Carlo risk: each failure with its Wilson 95 % interval, fan chart, sensitivity, fault draws.

    Returns
    -------
    tuple of (dict, dict)
        The section and its numbers (``risk.<failure>.count`` / ``probability`` / ``wilson95_lo`` /
        ``wilson95_hi``, ``risk.n_runs``, ``risk.sensitivity.<input>.<margin>``, ``risk.faults.<label>.<key>``).
    """
    if part is None:
        return None, {}
    risk = part.data["risk"]
    n = risk["n_runs"]
    numbers = {"risk.n_runs": n}
    rows = _failure_rows(risk, acceptable_risk, numbers)
    cols = [column("failure", "failure"), column("count", "runs"), column("n", "of"),
            column("probability", "probability"), column("lo", "Wilson 95 % low"), column("hi", "Wilson 95 % high"),
            column("status", "status"), column("definition", "definition")]
    bars = {"orientation": "h", "x_label": "probability", "x_unit": "", "categories": [r["failure"] for r in rows],
            "values": [r["probability"] for r in rows], "lo": [r["lo"] for r in rows], "hi": [r["hi"] for r in rows]}
    blocks = [table("risk-table", f"Failures in {n} runs, with Wilson 95 % intervals (acceptable risk "
                    f"{acceptable_risk:g})", cols, rows, "status"),
              figure("risk-bars", "Probability of each failure with its Wilson 95 % interval", "bars", bars,
                     interactive=True)]
    fan = part.data.get("fan")
    if fan:
        site = scenario.site
        blocks.append(figure("risk-fan", "Depth of the runs: median and 5-95 % band", "fan", {
            "x_label": "time", "x_unit": "s", "y_label": "depth", "y_unit": "m", "invert_y": True,
            "x": fan["time_s"], "lo": fan["depth_p05_m"], "mid": fan["depth_median_m"], "hi": fan["depth_p95_m"],
            "band_name": "5–95 % of runs", "mid_name": "median",
            "limits": [{"name": f"target {site.target_depth_m:g} m", "value": site.target_depth_m}]}))
    sens = risk.get("sensitivity") or {}
    blocks += _sensitivity_blocks(sens, rows, numbers)
    blocks += _fault_blocks(risk.get("faults") or {}, numbers)
    reasons = ", ".join(f"{k} {v}" for k, v in risk.get("termination_reasons", {}).items())
    uncertain = part.data.get("study", {}).get("uncertain") or list(sens)
    drawn = (f"with its uncertain inputs drawn from the scenario's [uncertainty] table ({', '.join(uncertain)})"
             if uncertain else "with no [uncertainty] table: "
             + ("the runs differ only in their seeds (sensor noise, current turbulence), so this study shows the "
                "spread of the nominal plan, not what is unknown of it" if scenario.mode == "physical" else
                "paper mode has no noise, so every run is the nominal lift; give the plan an [uncertainty] table"))
    intro = (f"{n} runs of the plan {drawn}, as 'refloat montecarlo' runs them. A failure's "
             f"probability is judged by the upper end of its Wilson 95 % interval. Runs ended: {reasons}.")
    return section("risk", "The Monte Carlo risk", intro, blocks), numbers


def _failure_rows(risk, acceptable_risk, numbers):
    """One row per failure, its status against the acceptable risk (and its numbers)."""
    n = risk["n_runs"]
    rows = []
    for name, f in risk["failures"].items():
        lo, hi = f["wilson95"]
        status = "ok" if hi <= acceptable_risk else "error" if f["count"] else "warning"
        rows.append({"failure": name, "count": f["count"], "n": n, "probability": f["probability"], "lo": lo, "hi": hi,
                     "definition": f.get("definition") or FAILURES.get(name, ""), "status": status})
        put_number(numbers, f"risk.{name}.count", f["count"])
        put_number(numbers, f"risk.{name}.probability", f["probability"])
        put_number(numbers, f"risk.{name}.wilson95_lo", lo)
        put_number(numbers, f"risk.{name}.wilson95_hi", hi)
    return rows


def _sensitivity_blocks(sens, rows, numbers):
    """The sensitivity bars (against the margin of the most frequent failure) and table (and their numbers)."""
    blocks = []
    for inp, by_margin in sens.items():
        for margin, rho in by_margin.items():
            put_number(numbers, f"risk.sensitivity.{inp}.{margin}", rho)
    if sens:
        worst = max((r for r in rows if r["failure"] in FAILURE_MARGINS), key=lambda r: r["count"], default=None)
        margin = FAILURE_MARGINS[worst["failure"]] if worst and worst["count"] else "ascent_margin_m_s"
        cats = [inp for inp in sens if sens[inp].get(margin) is not None]
        blocks.append(figure("risk-sensitivity", f"Spearman rank correlation of each uncertain input with {margin} "
                             "(positive: a larger input leaves more margin)", "bars",
                             {"orientation": "h", "x_label": f"Spearman ρ with {margin}", "x_unit": "",
                              "categories": cats, "values": [sens[c][margin] for c in cats], "lo": None, "hi": None}))
        margins = sorted({m for v in sens.values() for m in v})
        blocks.append(table("risk-sensitivity-table", "Spearman rank correlation of every input with every margin",
                            # headings in words wrap (a field name cannot), and two figures are what a rank
                            # correlation of a few hundred runs resolves: ten margins then fit the page
                            [column("input", "input")] + [column(m, m.replace("_", " "), significant=2)
                                                          for m in margins],
                            [{"input": inp, **by} for inp, by in sens.items()]))
    return blocks


def _fault_blocks(faults, numbers):
    """The table of the faults the study drew (none when it drew none), and its numbers."""
    if not faults:
        return []
    frows = []
    for label, f in faults.items():
        lo, hi = f["wilson95"]
        frows.append({"label": label, "kind": f["kind"], "per": f["per"], "probability": f["probability"],
                      "faults_drawn": f["faults_drawn"], "runs_with": f["runs_with"], "fraction": f["fraction"],
                      "lo": lo, "hi": hi, "expected_fraction": f["expected_fraction"]})
        for key in ("faults_drawn", "runs_with", "fraction", "expected_fraction"):
            put_number(numbers, f"risk.faults.{label}.{key}", f[key])
    return [table("risk-faults", "Faults drawn by the study ([[uncertainty.faults]])", [
        column("label", "fault"), column("kind", "kind"), column("per", "per"), column("probability", "p"),
        column("faults_drawn", "drawn"), column("runs_with", "runs with one"), column("fraction", "fraction"),
        column("lo", "Wilson 95 % low"), column("hi", "Wilson 95 % high"),
        column("expected_fraction", "expected fraction")], frows)]


def manifest_section(bundle, meta):
    """What made the dossier: versions, scenario hash, seed, command, the parts and the scenario TOML.

    Returns
    -------
    tuple of (dict, dict)
        The section and no numbers (versions, dates and hashes are not reproduced numbers).
    """
    rows = [{"key": "refloat version", "value": meta["refloat_version"]},
            {"key": "created (UTC)", "value": meta["created_utc"]},
            {"key": "scenario", "value": meta["scenario_name"]},
            {"key": "scenario SHA-256", "value": meta["scenario_hash"]},
            {"key": "mode", "value": meta["mode"]},
            {"key": "seed", "value": meta["seed"]},
            {"key": "command", "value": meta["command"]},
            {"key": "parts", "value": ", ".join(bundle.parts) or "none"},
            {"key": "options", "value": ", ".join(f"{k} = {v}" for k, v in meta["options"].items()) or "none"}]
    parts = [{"part": kind, "folder": p.path.name, "refloat_version": p.manifest.get("refloat_version"),
              "created_utc": p.manifest.get("created_utc"), "seed": p.manifest.get("seed"),
              "files": len(p.manifest.get("files", {})), "forced": bool(p.manifest.get("forced", False))}
             for kind, p in bundle.parts.items()]
    blocks = [table("manifest-table", "How this dossier was made", [column("key", "item"), column("value", "value")],
                    rows)]
    if parts:
        blocks.append(table("manifest-parts", "The results it was made from", [
            column("part", "part"), column("folder", "folder"), column("refloat_version", "refloat"),
            column("created_utc", "created (UTC)"), column("seed", "seed"), column("files", "files"),
            column("forced", "forced past the plan check")], parts))
    else:
        blocks.append(text("No results: nothing was simulated."))
    blocks.append(code("scenario-toml", "toml", meta["scenario_toml"]))
    intro = ("The scenario below and the command reproduce every number of this dossier: "
             "'refloat report --rerun FILE.html' recomputes them and says whether they match.")
    return section("manifest", "The manifest", intro, blocks), {}


def _pct(e):
    return "0 %" if e == 0 else f"{100 * e:+g} %"


def weight_section(part, scenario):
    """Outcome against weight error: the plan's controller on wrecks -10 ... +10 % of the plan's mass.

    Made from the ``weight`` part (:func:`refloat.studies.weight.weight_sweep`, the sweep
    ``refloat design`` prints): one row per mass with its time to target, peak ascent and final
    depth, and the band of weight errors the designed controller holds.

    Returns
    -------
    tuple of (dict, dict)
        The section and its numbers (``weight.band_low`` / ``band_high`` [-], and
        ``weight.<error>pct.<key>`` per row).
    """
    if part is None:
        return None, {}
    w = part.data["weight"]
    numbers = {}
    rows = []
    for r in w["rows"]:
        label = "0pct" if r["weight_error"] == 0 else f"{100 * r['weight_error']:+g}pct"
        rows.append({"error": _pct(r["weight_error"]), "mass_kg": r["mass_kg"], "ended": r["termination_reason"],
                     "time_to_target_s": r["time_to_target_s"], "max_ascent_rate_m_s": r["max_ascent_rate_m_s"],
                     "max_abs_pitch_deg": r["max_abs_pitch_deg"], "final_depth_m": r["final_depth_m"],
                     "status": "ok" if r["held"] else "error"})
        for key in ("mass_kg", "time_to_target_s", "max_ascent_rate_m_s", "max_abs_pitch_deg", "final_depth_m"):
            put_number(numbers, f"weight.{label}.{key}", r[key])
        numbers[f"weight.{label}.held"] = int(bool(r["held"]))
    band = w["band"]
    if band is not None:
        numbers["weight.band_low"], numbers["weight.band_high"] = band
    cols = [column("error", "weight error"), column("mass_kg", "mass", "kg"), column("ended", "ended"),
            column("time_to_target_s", "time to target", "s"), column("max_ascent_rate_m_s", "peak ascent", "m/s"),
            column("max_abs_pitch_deg", "|pitch|", "deg"), column("final_depth_m", "final depth", "m"),
            column("status", "held")]
    said = band_text(tuple(band) if band is not None else None, w["errors"], [r["held"] for r in w["rows"]])
    sim = scenario.simulation
    blocks = [table("weight-table", f"The {w['controller']} controller designed on {w['plan_mass_kg']:g} kg, on wrecks "
                    f"of another mass", cols, rows, "status"),
              text(f"Weight error band held: {said}. A run holds when it reaches the {sim.target_band_m:g} m band "
                   f"around the {scenario.site.target_depth_m:g} m target and stays in it to the end, with the ascent "
                   f"within {sim.ascent_rate_limit_m_s:g} m/s, the pitch within {sim.pitch_limit_deg:g} deg and no "
                   "broach.")]
    intro = ("A wreck is never weighed exactly (±5-10 % at best). The controller and the equipment are designed on "
             "the plan's mass; here they meet wrecks from 10 % lighter to 10 % heavier, in one batch, as "
             "'refloat design' computes the band and 'refloat run --actual vessel.mass_kg=...' runs one. It informs "
             "and does not decide the verdict: the Monte Carlo risk over the [uncertainty] table does.")
    return section("weight", "Outcome against weight error", intro, blocks), numbers
