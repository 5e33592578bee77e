"""docs/equations.md lists every equation tag of docs/PHYSICS.md once, with a function that exists
and cites the tag."""

import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: The equation families the list covers (the E*, L* items of PHYSICS.md are not equations of the code).
FAMILIES = "ABCFGHRSVW"
_ROW = re.compile(r"^\| *([A-Z]\d+[a-z]?) *\|[^|]*\| *`([^`]+)` *\| *`([^`]+)` *\|$")


def _physics_tags():
    """Tags defined in PHYSICS.md: a bold ``**(X1)`` heading, an ``(X1)`` item opening a line (or a
    ``- (X1)`` bullet, the surface phase of section 18), or the first cell of a table row
    (``| F1 | ...``, the fault table of section 18)."""
    text = (ROOT / "docs" / "PHYSICS.md").read_text()
    tags = set()
    for line in text.splitlines():
        row = re.match(r"^\| *([" + FAMILIES + r"]\d+[a-z]?) *\|", line)
        if row:
            tags.add(row.group(1))
        for m in re.finditer(r"\*\*\(([" + FAMILIES + r"]\d+[a-z]?)\)|^\s*[-*]?\s*\(([" + FAMILIES + r"]\d+[a-z]?)\)",
                             line):
            tags.add(m.group(1) or m.group(2))
    return tags


def _rows():
    rows = []
    for line in (ROOT / "docs" / "equations.md").read_text().splitlines():
        m = _ROW.match(line.strip())
        if m:
            rows.append(m.groups())
    return rows


def test_physics_md_defines_the_known_tags():
    tags = _physics_tags()
    # a sample from each family, so that a change in PHYSICS.md's markup cannot empty the check
    assert {"R1", "H3", "B2", "G4c", "V8", "A4", "S6", "C5", "F1", "F8", "W1", "W4"} <= tags
    assert len(tags) >= 40


def test_every_tag_is_listed_once():
    listed = [tag for tag, _, _ in _rows()]
    assert sorted(set(listed)) == sorted(listed), "a tag is listed twice"
    assert set(listed) == _physics_tags()


@pytest.mark.parametrize("tag, path, name", _rows(), ids=[r[0] for r in _rows()])
def test_listed_function_exists_and_cites_its_tag(tag, path, name):
    assert (ROOT / path).is_file(), path
    module = importlib.import_module(path.removeprefix("src/").removesuffix(".py").replace("/", "."))
    func = getattr(module, name)
    assert callable(func)
    cited = (func.__doc__ or "") + "\n" + (module.__doc__ or "")
    assert re.search(r"\b" + tag + r"\b", cited), f"{path}:{name} does not cite {tag}"
