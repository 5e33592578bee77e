"""Which scenario fields each mode reads: the one table behind every "ignored in this mode".

A scenario holds the settings of both modes; a run in one mode never reads some of them
(paper mode has no valves, no supply and no noise; physical mode purges through its
valves, not at ``actuators.max_purge_rate_m3_s``). Sweeping, sampling or setting such a
field changes nothing, so ``refloat sweep`` and ``refloat montecarlo`` refuse it, the
uncertainty table drops it, and ``refloat run`` warns about it.

The table was read off the code that consumes the scenario (``refloat.models.paper.
params_from_scenario``, ``refloat.models.physical.params_from_scenario`` and
``controller_scenario``, ``refloat.models.layout.bag_layout`` and ``lift_point``,
``refloat.control.supervisor.build_controller``, ``refloat.result.metrics.summarize``) and is
checked by ``tests/unit/models/test_modes.py``, which perturbs the fields and compares the runs:
a field listed as ignored never changes a run's states, signals or summary; a field not
listed does.

Two kinds of entries:

* :data:`NEVER_READ`: fields (or whole sections, ending in ``.``) a mode does not read;
* :data:`CONDITIONAL`: fields read only under a condition on the scenario (an override
  that replaces them, a switch that enables them, the controller that uses them).
"""

from __future__ import annotations

from pydantic import BaseModel

from refloat.control.kinds import PID, SMC, SUPERVISOR, readers, readers_line
from refloat.models.layout import bag_layout
from refloat.scenario import Scenario, leaf_paths, list_packaged, load_scenario

__all__ = ["MODES", "NEVER_READ", "READ_AT_LOAD", "PLAN_CHECK_ONLY", "CONDITIONAL", "never_read_reason", "ignored_fields", "ignored_reason",
           "used_in", "ignored_settings", "ignored_settings_line"]

MODES = ("paper", "physical")

_PHYSICAL_MODE = "used by the physical-mode plant only"

#: Fields a mode never reads: ``{mode: {path or "section.": why}}``.
NEVER_READ = {
    "paper": {
        "physical.": _PHYSICAL_MODE,
        "vessel.breadth_m": "used by the physical mode's added mass and drag only",
        "bags.kind": "paper mode lumps the bags into one volume that cannot spill; open/closed bags are physical mode",
        "simulation.seed": "paper mode has no random streams: no sensor noise, no currents",
        "simulation.impact_speed_limit_m_s": "paper mode ends at the surface and measures no landing speed; the surface phase is physical mode",
        # a pocket is refused in paper mode (refloat.scenario.schema.trapped_air_problem); a sampled one is dropped
        "vessel.trapped_air_m3": "paper mode has no trapped air ([V18]'s model); the pocket is physical mode (B4)",
        "vessel.trapped_air_vent_depth_m": "paper mode has no trapped air ([V18]'s model); the pocket is physical mode (B4)",
    },
    "physical": {
        "actuators.max_purge_rate_m3_s": "paper mode's purge limit; physical mode purges through physical.valves",
        "seabed.breakout_time_origin": "paper mode's breakout clock; physical mode's breakout progress starts with the uplift (S5)",
    },
}
# seabed.soil is read when the scenario is loaded (it fills an omitted seabed.breakout_factor):
# after that no mode reads it, so a sweep or sample of it acts on nothing
for _mode in MODES:
    NEVER_READ[_mode]["seabed.soil"] = "read only when the scenario is loaded, to fill an omitted seabed.breakout_factor; vary that instead"
# the contingencies are the plan check's load cases (refloat.plan.check): no run reads them
_CHECK_ONLY = "read by the plan check's load cases only (docs/plan-check.md); the run simulates the plan's own mass and k_p"
#: Fields the plan check reads and no run does: never "ignored" settings of a run (the check has used them).
PLAN_CHECK_ONLY = frozenset({"vessel.weight_contingency", "seabed.breakout_contingency"})
for _mode in MODES:
    for _path in PLAN_CHECK_ONLY:
        NEVER_READ[_mode][_path] = _CHECK_ONLY
#: Fields that act when the scenario is loaded, by filling another field: never "ignored" by a run.
READ_AT_LOAD = frozenset({"seabed.soil"})


def _controller_kind(scenario, controller):
    return controller or scenario.controller.type


def _uses_section(section):
    # the kinds that read a [controller] section, from the controller registry
    kinds = set(readers(section))
    return lambda s, c: _controller_kind(s, c) in kinds


def _override_unset(name):
    return lambda s, c: getattr(s.physical.controller, name) is None


def _explicit_bags_unset(s, c):
    return not s.physical.bags


def _any_closed_bag(s, c):
    return any(b.kind == "closed" for b in bag_layout(s))


def _surge_free(s, c):
    return bool(s.physical.hull.surge)


def _current_random(s, c):
    cur = s.physical.current
    return cur.speed_sigma_m_s > 0 or cur.direction_sigma_deg > 0


def _default_lift_depth(s, c):
    return s.bags.lift_z_m is None


def _trapped_air(s, c):
    return s.vessel.trapped_air_m3 > 0 or "vessel.trapped_air_m3" in s.uncertainty


def _pid_derivative(s, c):
    return s.controller.pid.kd_s_m3 != 0


#: Fields read only when ``condition(scenario, controller)`` holds:
#: ``(modes, path or "section.", condition, why not when it does not hold)``.
CONDITIONAL = [
    (MODES, "controller.smc.", _uses_section(SMC), readers_line(SMC)),
    (MODES, "controller.pid.", _uses_section(PID), readers_line(PID)),
    (MODES, "controller.supervisor.", _uses_section(SUPERVISOR), readers_line(SUPERVISOR)),
    (MODES, "controller.pid.derivative_filter_s", _pid_derivative, "filters the PID's derivative, and controller.pid.kd_s_m3 = 0"),
    (("physical",), "physical.controller.smc_heave_pole", _uses_section(SMC), readers_line(SMC)),
    (("physical",), "physical.controller.smc_eta_m_s", _uses_section(SMC), readers_line(SMC)),
    (("physical",), "physical.controller.smc_boundary_layer_m", _uses_section(SMC), readers_line(SMC)),
    (("physical",), "physical.controller.pid_kp_1_m3", _uses_section(PID), readers_line(PID)),
    (("physical",), "physical.controller.pid_ki_1_m3_s", _uses_section(PID), readers_line(PID)),
    (("physical",), "physical.controller.supervisor_depth_error_scale_m", _uses_section(SUPERVISOR), readers_line(SUPERVISOR)),
    (("physical",), "physical.controller.supervisor_rate_scale_m_s", _uses_section(SUPERVISOR), readers_line(SUPERVISOR)),
    # [physical.controller] replaces these in physical mode when it sets them
    (("physical",), "controller.smc.heave_pole", _override_unset("smc_heave_pole"), "physical mode uses physical.controller.smc_heave_pole"),
    (("physical",), "controller.smc.eta_m_s", _override_unset("smc_eta_m_s"), "physical mode uses physical.controller.smc_eta_m_s"),
    (("physical",), "controller.smc.boundary_layer_m", _override_unset("smc_boundary_layer_m"), "physical mode uses physical.controller.smc_boundary_layer_m"),
    (("physical",), "controller.pid.kp_1_m3", _override_unset("pid_kp_1_m3"), "physical mode uses physical.controller.pid_kp_1_m3"),
    (("physical",), "controller.pid.ki_1_m3_s", _override_unset("pid_ki_1_m3_s"), "physical mode uses physical.controller.pid_ki_1_m3_s"),
    (("physical",), "controller.supervisor.depth_error_scale_m", _override_unset("supervisor_depth_error_scale_m"),
     "physical mode uses physical.controller.supervisor_depth_error_scale_m"),
    (("physical",), "controller.supervisor.rate_scale_m_s", _override_unset("supervisor_rate_scale_m_s"),
     "physical mode uses physical.controller.supervisor_rate_scale_m_s"),
    # an explicit [[physical.bags]] list replaces the [bags] spread in the physical plant
    (("physical",), "bags.count", _explicit_bags_unset, "physical mode uses the [[physical.bags]] list"),
    (("physical",), "bags.diameter_m", _explicit_bags_unset, "physical mode uses the [[physical.bags]] list"),
    (("physical",), "bags.length_m", _explicit_bags_unset, "physical mode uses the [[physical.bags]] list"),
    (("physical",), "bags.rated_lift_t", _explicit_bags_unset, "physical mode uses the [[physical.bags]] list"),
    (("physical",), "bags.kind", _explicit_bags_unset, "physical mode uses the [[physical.bags]] list"),
    (("physical",), "physical.bag_centre_x_m", _explicit_bags_unset, "physical mode uses the [[physical.bags]] list"),
    # switches
    (("physical",), "physical.valves.relief_set_pa", _any_closed_bag, "relief valves act on closed bags only (bags.kind = 'closed')"),
    (("physical",), "physical.valves.relief_band_pa", _any_closed_bag, "relief valves act on closed bags only (bags.kind = 'closed')"),
    (("physical",), "physical.valves.relief_diameter_m", _any_closed_bag, "relief valves act on closed bags only (bags.kind = 'closed')"),
    (("physical",), "physical.hull.surge_added_mass_fraction", _surge_free, "surge is fixed (physical.hull.surge = false)"),
    (("physical",), "physical.hull.drag_surge", _surge_free, "surge is fixed (physical.hull.surge = false)"),
    # the hull height places the default lift point (bags.lift_z_m omitted: the deck); physical
    # mode reads it always (the surge added mass, the hull's submerged fraction at the surface, W1)
    (("paper",), "vessel.height_m", _default_lift_depth, "read only for the default lift depth, and bags.lift_z_m is set"),
    (("physical",), "vessel.trapped_air_vent_depth_m", _trapped_air, "no air is trapped in the hull (vessel.trapped_air_m3 = 0)"),
    (("physical",), "physical.current.mu_1_s", _current_random, "the current is steady (physical.current.speed_sigma_m_s = direction_sigma_deg = 0)"),
    (("physical",), "physical.current.update_interval_s", _current_random,
     "the current is steady (physical.current.speed_sigma_m_s = direction_sigma_deg = 0)"),
]


def _matches(entry, path):
    return path == entry or (entry.endswith(".") and path.startswith(entry))


def _leaf_paths():
    return sorted(leaf_paths(Scenario) - {"name", "description", "mode", "uncertainty", "uncertain_faults"})


def never_read_reason(path, mode):
    """Why ``mode`` never reads ``path`` (whatever the scenario), or None.

    Parameters
    ----------
    path : str
        Dotted field path.
    mode : str
        ``paper`` or ``physical``.

    Returns
    -------
    str or None
        The :data:`NEVER_READ` reason; the :data:`CONDITIONAL` entries need a scenario
        (:func:`ignored_reason`).
    """
    for entry, why in NEVER_READ.get(mode, {}).items():
        if _matches(entry, path):
            return why
    return None


def ignored_reason(path, scenario, mode=None, controller=None):
    """Why ``mode`` ignores ``path`` for this scenario, or None when the run reads it.

    Parameters
    ----------
    path : str
        Dotted field path, e.g. ``physical.valves.diameter_m``.
    scenario : refloat.scenario.schema.Scenario
        The scenario (its overrides and switches decide the conditional entries).
    mode : str, optional
        ``paper`` or ``physical`` (default ``scenario.mode``).
    controller : str, optional
        Controller kind overriding ``scenario.controller.type``.

    Returns
    -------
    str or None
    """
    mode = mode or scenario.mode
    never = never_read_reason(path, mode)
    if never is not None:
        return never
    for modes, entry, condition, why in CONDITIONAL:
        if mode in modes and _matches(entry, path) and not condition(scenario, controller):
            return why
    return None


def ignored_fields(scenario, mode=None, controller=None, paths=None):
    """Fields of ``scenario`` a run in ``mode`` does not read, with the reason.

    Parameters
    ----------
    scenario : refloat.scenario.schema.Scenario
        The scenario.
    mode : str, optional
        Default ``scenario.mode``.
    controller : str, optional
        Controller override.
    paths : iterable of str, optional
        The fields to check (default: every field of the scenario).

    Returns
    -------
    dict
        ``{path: reason}``, sorted by path.
    """
    paths = _leaf_paths() if paths is None else paths
    out = {}
    for path in sorted(paths):
        why = ignored_reason(path, scenario, mode, controller)
        if why is not None:
            out[path] = why
    return out


def used_in(path, scenario, controller=None):
    """The modes that read ``path`` for this scenario (e.g. ``["physical"]``)."""
    return [m for m in MODES if ignored_reason(path, scenario, m, controller) is None]


def _flatten(data, prefix=""):
    out = {}
    for key, value in data.items():
        if isinstance(value, dict) and key != "uncertainty":
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _usual_values():
    """``{path: [values]}`` a setting takes without the user asking: the model's defaults and
    the packaged scenarios' values (whose [physical] tables serve physical mode)."""
    global _USUAL
    if _USUAL is None:
        usual = {}
        for top, field in Scenario.model_fields.items():
            cls = field.annotation
            if isinstance(cls, type) and issubclass(cls, BaseModel):
                try:
                    dumped = cls().model_dump()
                except ValueError:  # a section with required fields has no default
                    continue
                for path, value in _flatten(dumped, f"{top}.").items():
                    usual.setdefault(path, []).append(value)
        for name in list_packaged():
            for path, value in _flatten(load_scenario(name).model_dump()).items():
                usual.setdefault(path, []).append(value)
        _USUAL = usual
    return _USUAL


_USUAL = None


def ignored_settings(scenario, controller=None):
    """Settings the user chose that the scenario's mode will not read.

    A setting counts when its value differs from the model's default and from the
    packaged scenarios' values (so the physical-mode tables every packaged scenario
    carries do not count in paper mode, but ``bags.kind = "closed"`` or a relief-valve
    setting does).

    Returns
    -------
    dict
        ``{path: (value, reason)}``, sorted by path.
    """
    usual = _usual_values()
    values = _flatten(scenario.model_dump())
    out = {}
    for path, why in ignored_fields(scenario, None, controller, paths=values).items():
        if path in READ_AT_LOAD or path in PLAN_CHECK_ONLY:
            continue  # it has already acted, through the field it filled or in the plan check
        if values[path] not in usual.get(path, []):
            out[path] = (values[path], why)
    return out


def ignored_settings_line(scenario, controller=None):
    """The one warning line of ``refloat run`` about :func:`ignored_settings` (or None)."""
    found = ignored_settings(scenario, controller)
    if not found:
        return None
    shown = ", ".join(f"{p} = {v!r}" for p, (v, _) in found.items())
    others = sorted({m for p in found for m in used_in(p, scenario, controller) if m != scenario.mode})
    hint = f"; they act with --mode {others[0]}" if others else ""
    first_reason = next(iter(found.values()))[1]
    kind = controller or scenario.controller.type
    return (f"this {scenario.mode}-mode run ({kind} controller) does not read {shown} "
            f"({first_reason}{', ...' if len(found) > 1 else ''}){hint}")
