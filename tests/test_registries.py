"""Each kind name is typed once, in its registry: an ``ast`` scan of ``src/refloat``.

The registered names (controller kinds of :mod:`refloat.control.kinds`, bag shapes of
:mod:`refloat.physics.shape_table`, fault kinds of :mod:`refloat.physics.fault_table`) may appear as a
string literal only in the module that registers them; everywhere else in the package they
are read from the registry. Docstrings are prose and are not scanned; longer strings that
merely contain a name (a message, a dotted path) are not the name.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from refloat.control import kinds
from refloat.physics.fault_table import FAULT_KINDS
from refloat.physics.shape_table import SHAPES

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "refloat"

#: registry -> (the names it registers, the one module that may type them)
REGISTRIES = {
    "controller kinds": (kinds.names(), "control/kinds.py"),
    "bag shapes": (tuple(SHAPES), "physics/shape_table.py"),
    "fault kinds": (FAULT_KINDS, "physics/fault_table.py"),
}


def _docstrings(tree):
    """The ids of the docstring nodes of a module, its classes and functions."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value, str):
                out.add(id(first.value))
    return out


def _exported(tree):
    """The ids of the strings of a module's ``__all__``: names of its functions, not registered names."""
    out = set()
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets):
            out.update(id(c) for c in ast.walk(node.value) if isinstance(c, ast.Constant))
    return out


def literals(source, names):
    """``(line, name)`` of every string literal of ``source`` that is one of ``names`` (docstrings and
    ``__all__``, where the equation ``current_gust`` of the fault ``current_gust`` is listed, left out)."""
    tree = ast.parse(source)
    skip = _docstrings(tree) | _exported(tree)
    wanted = set(names)
    return [(node.lineno, node.value) for node in ast.walk(tree)
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in wanted
            and id(node) not in skip]


def retyped(names, home, root=PACKAGE):
    """``"path:line 'name'"`` for every literal of ``names`` outside ``home`` in the package."""
    found = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        if rel == home:
            continue
        found += [f"{rel}:{line} {name!r}" for line, name in literals(path.read_text(encoding="utf-8"), names)]
    return found


def test_the_scan_finds_a_retyped_name_and_skips_docstrings():
    source = ('"""Names fault_aware in prose."""\n'
              'def f():\n    """fault_aware"""\n    return click.Choice(["supervisor", "fault_aware"])\n'
              'MESSAGE = "controller.type = \'fault_aware\' runs the supervisor"\n')
    assert sorted(literals(source, kinds.names())) == [(4, "fault_aware"), (4, "supervisor")]
    assert literals('__all__ = ["fault_aware"]\n', kinds.names()) == []


def test_the_scan_finds_a_name_retyped_in_the_command_line(tmp_path):
    (tmp_path / "apps").mkdir()
    cli = (PACKAGE / "apps" / "cli.py").read_text(encoding="utf-8")
    (tmp_path / "apps" / "cli.py").write_text(cli + '\nCHOICES = ["fault_aware"]\n', encoding="utf-8")
    found = retyped(kinds.names(), "control/kinds.py", tmp_path)
    assert len(found) == 1 and found[0].startswith("apps/cli.py:") and found[0].endswith("'fault_aware'")


def test_the_scan_sees_the_registry_itself():
    # the registries do type their names: the scan would find them there
    for names, home in REGISTRIES.values():
        assert literals((PACKAGE / home).read_text(encoding="utf-8"), names)


@pytest.mark.parametrize("registry", sorted(REGISTRIES))
def test_no_registered_name_is_typed_outside_its_registry(registry):
    names, home = REGISTRIES[registry]
    found = retyped(names, home)
    assert not found, f"{registry} typed outside {home} (read them from the registry):\n" + "\n".join(found)


def test_the_controller_registry_is_a_leaf():
    # the scenario schema reads the kind names from it, so it must stand below the scenario layer:
    # no import of refloat when it is loaded (the builders are imported when a kind is built)
    tree = ast.parse((PACKAGE / "control" / "kinds.py").read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            assert not (node.module or "").startswith("refloat"), node.module
        elif isinstance(node, ast.Import):
            assert not any(a.name.startswith("refloat") for a in node.names)


def test_registered_controllers_follow_from_the_registry():
    from refloat.control import supervisor
    from refloat.scenario.schema import Controller

    assert set(Controller.model_fields["type"].annotation.__args__) == set(kinds.names())
    assert Controller().type == kinds.DEFAULT_KIND
    assert supervisor.CONTROLLER_TYPES == kinds.LIFT_TYPES == kinds.names()[:4]
    assert kinds.readers(kinds.SMC)[0] == kinds.SMC and kinds.readers(kinds.SUPERVISOR)[0] == kinds.SUPERVISOR
    assert kinds.readers_line(kinds.SMC) == "used by the smc, supervisor and fault_aware controllers only"
    assert kinds.compared() == ("uncontrolled", "smc", "pid", "supervisor")
    assert "uncontrolled" not in kinds.lifting()


def test_a_registered_kind_is_built_through_its_entry_point(monkeypatch):
    made = []
    monkeypatch.setitem(kinds._REGISTRY, "probe", kinds.ControllerKind("probe", "builtins:dict"))
    monkeypatch.setattr(kinds.ControllerKind, "builder", lambda self: lambda *args: made.append(args) or "built")
    assert kinds.build_controller(None, "plant", "probe") == "built"
    assert made == [(None, "plant", "probe")]
    with pytest.raises(ValueError, match="unknown controller 'nope'; choose one of supervisor, smc"):
        kinds.build_controller(None, None, "nope")
    with pytest.raises(ValueError, match="registered already"):
        kinds.register("smc", "x:y")
