"""Build a scikit-fuzzy ControlSystem equivalent to a refloat FuzzySystem (tests, benchmark).

Only what scikit-fuzzy can express: Mamdani, AND=min, OR=max, implication min,
aggregation max, no negated consequents, no all-"don't care" premises.
"""

from __future__ import annotations

import numpy as np


def supported(system) -> bool:
    """Whether scikit-fuzzy can express ``system`` with the same meaning."""
    return (system.kind == "mamdani" and system.and_method == "min" and system.or_method == "max"
            and system.imp_method == "min" and system.agg_method == "max"
            and all(i >= 0 for r in system.rules for i in r.consequent)
            and len(system.rules) > 0
            and all(any(i != 0 for i in r.antecedent) for r in system.rules))


def universes(system, n_points=101):
    """Input and output universes: ``n_points`` evenly spaced points including both ends."""
    ins = [np.linspace(v.range[0], v.range[1], n_points) for v in system.inputs]
    outs = [np.linspace(v.range[0], v.range[1], n_points) for v in system.outputs]
    return ins, outs


def build(system, n_points=101, defuzz="centroid"):
    """Return ``(ControlSystem, input labels, output labels)``."""
    from skfuzzy import control as ctrl

    from refloat.fuzzy.mf import evaluate_mf

    ins, outs = universes(system, n_points)
    ants, cons = [], []
    for j, (var, u) in enumerate(zip(system.inputs, ins)):
        a = ctrl.Antecedent(u, f"in{j}")
        for k, mf in enumerate(var.mfs):
            a[f"t{k}"] = evaluate_mf(mf.kind, mf.params, u)
        ants.append(a)
    for j, (var, u) in enumerate(zip(system.outputs, outs)):
        c = ctrl.Consequent(u, f"out{j}", defuzzify_method=defuzz)
        for k, mf in enumerate(var.mfs):
            c[f"t{k}"] = evaluate_mf(mf.kind, mf.params, u)
        cons.append(c)
    rules = []
    for r in system.rules:
        terms = []
        for a, i in zip(ants, r.antecedent):
            if i > 0:
                terms.append(a[f"t{i - 1}"])
            elif i < 0:
                terms.append(~a[f"t{-i - 1}"])
        expr = terms[0]
        for t in terms[1:]:
            expr = (expr & t) if r.connective == 1 else (expr | t)
        outs_r = [c[f"t{i - 1}"] % r.weight if r.weight != 1 else c[f"t{i - 1}"]
                  for c, i in zip(cons, r.consequent) if i > 0]
        if outs_r:
            rules.append(ctrl.Rule(expr, outs_r if len(outs_r) > 1 else outs_r[0]))
    return ctrl.ControlSystem(rules), [a.label for a in ants], [c.label for c in cons]


def evaluate(system, x, n_points=101, defuzz="centroid"):
    """Evaluate with scikit-fuzzy, one input row at a time (cache disabled); NaN if no output."""
    from skfuzzy import control as ctrl

    cs, in_labels, out_labels = build(system, n_points, defuzz)
    sim = ctrl.ControlSystemSimulation(cs, cache=False)
    used = {a.label for a in cs.antecedents}  # inputs no rule mentions are not accepted
    y = np.full((len(x), len(out_labels)), np.nan)
    for i, row in enumerate(np.asarray(x, dtype=float)):
        for label, v in zip(in_labels, row):
            if label in used:
                sim.input[label] = v
        sim.compute()
        for k, label in enumerate(out_labels):
            if label in sim.output:
                y[i, k] = sim.output[label]
    return y
