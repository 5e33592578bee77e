"""Meta-tests of the public API, after python-control's ``docstrings_test`` and ``kwargs_test``.

The public API is what ``refloat.__all__`` exports (the subpackage ``refloat.fuzzy`` with
its own ``__all__``), and the public methods and properties that refloat's classes among
them define. Every one has a docstring; a callable's numpydoc ``Parameters`` section
names exactly its parameters (a class documents its constructor's); none takes
``**kwargs``, so an unknown or misspelled keyword argument is refused with a TypeError
rather than swallowed.
"""

from __future__ import annotations

import inspect
import re
import types

import pytest

import refloat

#: Section headers of numpydoc docstrings (the line after one is a row of dashes).
_SECTION = re.compile(r"^\s*([A-Z][A-Za-z ]+)\n\s*-{3,}\s*$", re.M)
#: One parameter entry: "name : type", "a, b : type", "*args", "name".
_ENTRY = re.compile(r"^(\*{0,2}[A-Za-z_]\w*(?:\s*,\s*\*{0,2}[A-Za-z_]\w*)*)\s*(?::.*)?$")


def _public_members(cls):
    """Public methods and properties a refloat class defines itself (inherited ones are not its API)."""
    for name, value in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(value, (staticmethod, classmethod)):
            value = value.__func__
        if isinstance(value, (types.FunctionType, property)):
            yield name, value


def _exports():
    """name -> object of refloat.__all__; a name that does not resolve maps to its AttributeError."""
    out = {}
    for name in refloat.__all__:
        try:
            out[name] = getattr(refloat, name)
        except AttributeError as exc:
            out[name] = exc
    return out


EXPORTS = _exports()


def test_every_export_resolves():
    missing = {name: str(value) for name, value in EXPORTS.items() if isinstance(value, AttributeError)}
    assert not missing, f"refloat.__all__ names that do not resolve: {missing}"
    assert isinstance(refloat.__version__, str) and refloat.__version__[0].isdigit()


def public_api():
    """(qualified name, object) of every public function, class, method and property."""
    out = []
    for name, obj in EXPORTS.items():
        if name == "__version__" or isinstance(obj, AttributeError):
            continue
        if isinstance(obj, types.ModuleType):
            out += [(f"refloat.{name}.{sub}", getattr(obj, sub)) for sub in obj.__all__]
        else:
            out.append((f"refloat.{name}", obj))
    for qualname, obj in list(out):
        if inspect.isclass(obj) and obj.__module__.startswith("refloat"):
            out += [(f"{qualname}.{member}", value) for member, value in _public_members(obj)]
    return [(q, o) for q, o in out if callable(o) or isinstance(o, property)]


API = public_api()
CALLABLES = [(q, o) for q, o in API if not isinstance(o, property)]


def _is_pydantic_model(obj):
    return inspect.isclass(obj) and hasattr(obj, "model_fields")


def documented_parameters(doc):
    """Names listed in the numpydoc ``Parameters`` section of ``doc`` (None: no such section)."""
    doc = inspect.cleandoc(doc or "")
    headers = list(_SECTION.finditer(doc))
    for i, header in enumerate(headers):
        if header.group(1).strip() != "Parameters":
            continue
        end = headers[i + 1].start() if i + 1 < len(headers) else len(doc)
        body = doc[header.end():end].splitlines()
        indent = min((len(line) - len(line.lstrip()) for line in body if line.strip()), default=0)
        names = []
        for line in body:
            if line.strip() and len(line) - len(line.lstrip()) == indent:
                match = _ENTRY.match(line.strip())
                if match:
                    names += [n.strip().lstrip("*") for n in match.group(1).split(",")]
        return names
    return None


def signature_parameters(obj):
    """Parameter names of a callable (a class: its constructor), without self/cls."""
    target = obj.__init__ if inspect.isclass(obj) else obj
    params = inspect.signature(target).parameters.values()
    return [p.name for p in params if p.name not in ("self", "cls")]


def test_the_docstring_parser_reads_numpydoc():
    doc = """Do a thing.

    Parameters
    ----------
    a : int
        First, with a line
        that wraps : not an entry.
    b, c : float, optional
        Two at once.
    *names : str
        Variadic.

    Returns
    -------
    x : float
        Not a parameter.
    """
    assert documented_parameters(doc) == ["a", "b", "c", "names"]
    assert documented_parameters("No sections.") is None


def test_the_public_api_is_what_the_package_promises():
    names = {q for q, _ in API}
    for expected in ("refloat.load_scenario", "refloat.Scenario", "refloat.Simulation", "refloat.Simulation.run",
                     "refloat.Result", "refloat.Result.to_pandas", "refloat.Result.plot", "refloat.Result.save",
                     "refloat.Result.summary", "refloat.Result.termination_reason", "refloat.run_study",
                     "refloat.StudyResult", "refloat.fuzzy.FuzzySystem"):
        assert expected in names, expected


@pytest.mark.parametrize("qualname, obj", API, ids=[q for q, _ in API])
def test_every_public_object_has_a_docstring(qualname, obj):
    doc = obj.__doc__ if not isinstance(obj, property) else (obj.fget.__doc__ if obj.fget else None)
    assert doc and doc.strip(), f"{qualname} has no docstring"


@pytest.mark.parametrize("qualname, obj", CALLABLES, ids=[q for q, _ in CALLABLES])
def test_docstring_parameters_match_the_signature(qualname, obj):
    if _is_pydantic_model(obj):
        pytest.skip("a pydantic model's constructor takes its fields, documented by their Field descriptions")
    expected = signature_parameters(obj)
    documented = documented_parameters(obj.__doc__)
    if not expected:
        assert not documented, f"{qualname} takes no parameters but documents {documented}"
        return
    assert documented is not None, f"{qualname}{inspect.signature(obj)}: no Parameters section"
    missing = [p for p in expected if p not in documented]
    extra = [p for p in documented if p not in expected]
    assert not missing and not extra, f"{qualname}: undocumented {missing}, documented but not taken {extra}"
    assert documented == expected, f"{qualname}: Parameters in the order {documented}, the signature has {expected}"


#: Callables whose **kwargs are passed on whole to a constructor that refuses unknown names
#: (python-control's kwarg table): each with a call that must raise TypeError naming the keyword.
FORWARDED_KWARGS = {
    "refloat.fuzzy.paper_supervisor": lambda: refloat.fuzzy.paper_supervisor(bogus_keyword=1),
    "refloat.fuzzy.FuzzySystem.replace": lambda: refloat.fuzzy.paper_supervisor().replace(bogus_keyword=1),
}


@pytest.mark.parametrize("qualname, obj", CALLABLES, ids=[q for q, _ in CALLABLES])
def test_no_public_callable_swallows_keyword_arguments(qualname, obj):
    target = obj.__init__ if inspect.isclass(obj) and not _is_pydantic_model(obj) else obj
    kinds = [p.kind for p in inspect.signature(target).parameters.values()]
    if qualname in FORWARDED_KWARGS:
        assert inspect.Parameter.VAR_KEYWORD in kinds, f"{qualname} no longer takes **kwargs: drop it from the table"
        with pytest.raises(TypeError, match="bogus_keyword"):
            FORWARDED_KWARGS[qualname]()
        return
    assert inspect.Parameter.VAR_KEYWORD not in kinds, f"{qualname}{inspect.signature(target)} takes **kwargs"


# --- the entry points refuse an unknown keyword, named in the message --------------------


@pytest.fixture(scope="module")
def scenario():
    # 20 s of the paper's pontoon on the seabed: seconds to run, every series present
    return refloat.load_scenario("velayudhan2018-250m", {"simulation": {"duration_s": 20.0}})


@pytest.fixture(scope="module")
def result(scenario):
    return refloat.Simulation(scenario).run()


def _refuses(call):
    with pytest.raises(TypeError, match="bogus_keyword"):
        call()


def test_entry_points_refuse_unknown_keywords(scenario, result, tmp_path):
    _refuses(lambda: refloat.load_scenario("velayudhan2018-250m", bogus_keyword=1))
    _refuses(lambda: refloat.Simulation(scenario, bogus_keyword=1))
    _refuses(lambda: refloat.Simulation(scenario).run(bogus_keyword=1))
    _refuses(lambda: result.series("depth_m", bogus_keyword=1))
    _refuses(lambda: result.to_pandas(bogus_keyword=1))
    _refuses(lambda: result.plot("depth_m", bogus_keyword=1))
    _refuses(lambda: result.save(tmp_path / "out", bogus_keyword=1))
    assert not (tmp_path / "out").exists()


def test_a_misspelled_keyword_is_refused_not_ignored(scenario):
    # 'n_run' for 'n_runs': a swallowing API would silently run once
    with pytest.raises(TypeError, match="n_run"):
        refloat.Simulation(scenario).run(n_run=3)
