"""Dotted paths into a scenario model: which field a path names, its kind and its bounds.

A dotted path names a field through its sections, as the TOML file nests them:
``seabed.breakout_factor`` is ``breakout_factor`` in ``[seabed]``. The functions here read
the structure of a pydantic model class, so they know nothing of any particular schema;
:meth:`refloat.scenario.schema.Scenario.with_values` and the ``[uncertainty]`` checks
(:mod:`refloat.scenario.uncertainty`) are built on them.

Three kinds of field can be walked through:

* a section (a pydantic model): the next part of the path names one of its fields;
* a list of sections (``physical.bags``): the next part is the index of an entry
  (``physical.bags.0.x_m``), counted from 0;
* a table keyed by text (``uncertainty``): the rest of the path is the key, dots included
  (``uncertainty.seabed.breakout_factor``).

Every other field is a leaf: a path ends there.
"""

from __future__ import annotations

import difflib
import functools
import types
import typing
from typing import Union

from pydantic import BaseModel

__all__ = [
    "section_class",
    "list_item_class",
    "list_item_union",
    "is_table",
    "walk_fields",
    "leaf_paths",
    "numeric_kind",
    "field_bounds",
    "set_path",
]


def _optional_inner(annotation):
    """``X`` for ``X | None`` (and ``Optional[X]``), else ``annotation`` unchanged."""
    if typing.get_origin(annotation) in (Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return annotation


def section_class(annotation):
    """The pydantic model class a field annotation holds, or None when it is not a section.

    Parameters
    ----------
    annotation : type
        A field's annotation (``FieldInfo.annotation``).

    Returns
    -------
    type or None
    """
    return annotation if isinstance(annotation, type) and issubclass(annotation, BaseModel) else None


def list_item_class(annotation):
    """The model class of the entries of a ``list[Model]`` (or ``list[Model] | None``) field, or None."""
    inner = _optional_inner(annotation)
    if typing.get_origin(inner) is list:
        args = typing.get_args(inner)
        return section_class(args[0]) if args else None
    return None


def list_item_union(annotation):
    """``{tag: model class}`` of a list of a discriminated union (``list[Annotated[A | B, Field(discriminator=...)]]``),
    or None for any other field.

    An entry of such a list is the member its discriminator field names (``[[faults]]``: the
    ``kind``); pydantic reports an entry's errors under that tag (``faults.0.bag_leak.area_m2``).
    """
    inner = _optional_inner(annotation)
    if typing.get_origin(inner) is not list or not typing.get_args(inner):
        return None
    item = typing.get_args(inner)[0]
    if typing.get_origin(item) is not typing.Annotated:
        return None
    union, *meta = typing.get_args(item)
    key = next((m.discriminator for m in meta if isinstance(getattr(m, "discriminator", None), str)), None)
    if key is None:
        return None
    members = {}
    for cls in typing.get_args(union):
        for tag in typing.get_args(cls.model_fields[key].annotation):
            members[tag] = cls
    return members


def is_table(annotation):
    """Whether a field is a table keyed by text (``dict[str, ...]``), such as ``uncertainty``."""
    return typing.get_origin(_optional_inner(annotation)) is dict


def walk_fields(model_cls, prefix=""):
    """Every leaf field of ``model_cls`` with its dotted path, sections walked through.

    Lists and tables are leaves here (their entries have no fixed paths).

    Parameters
    ----------
    model_cls : type
        A pydantic model class.
    prefix : str
        Prepended to every path (e.g. ``"physical."``).

    Yields
    ------
    tuple
        ``(path, pydantic.fields.FieldInfo)`` in declaration order.
    """
    for name, field in model_cls.model_fields.items():
        path = f"{prefix}{name}"
        sub = section_class(field.annotation)
        if sub is not None:
            yield from walk_fields(sub, path + ".")
        else:
            yield path, field


@functools.lru_cache(maxsize=8)
def leaf_paths(model_cls):
    """The dotted paths of every leaf field of ``model_cls`` (see :func:`walk_fields`).

    Returns
    -------
    frozenset of str
    """
    return frozenset(path for path, _ in walk_fields(model_cls))


def numeric_kind(annotation):
    """``"float"``, ``"int"`` or None for a field annotation (``X | None`` allowed; bool and Literal are not numbers)."""
    if annotation is bool:
        return None
    if annotation in (float, int):
        return annotation.__name__
    inner = _optional_inner(annotation)
    return numeric_kind(inner) if inner is not annotation else None


def field_bounds(field):
    """The numeric bounds a field declares (``gt``, ``ge``, ``lt``, ``le``).

    Parameters
    ----------
    field : pydantic.fields.FieldInfo

    Returns
    -------
    tuple
        ``(low, high)``, each None or ``(bound, attained_allowed)``.
    """
    lo = hi = None
    for m in field.metadata:
        if getattr(m, "gt", None) is not None:
            lo = (float(m.gt), False)
        if getattr(m, "ge", None) is not None:
            lo = (float(m.ge), True)
        if getattr(m, "lt", None) is not None:
            hi = (float(m.lt), False)
        if getattr(m, "le", None) is not None:
            hi = (float(m.le), True)
    return lo, hi


def _merged(base, extra):
    """``extra`` laid over ``base``: tables merge key by key, anything else is replaced."""
    if not (isinstance(base, dict) and isinstance(extra, dict)):
        return extra
    out = dict(base)
    for key, value in extra.items():
        out[key] = _merged(out.get(key), value) if key in out else value
    return out


def _unknown(where, key, valid):
    close = difflib.get_close_matches(str(key), valid, n=1)
    hint = f"did you mean '{close[0]}'?" if close else f"valid keys here: {', '.join(valid)}"
    return f"{where}: unknown key; {hint}"


def set_path(model_cls, data, path, value):
    """Set ``value`` at the dotted ``path`` of ``data``, a dict laid out as ``model_cls``; nothing is validated.

    Missing sections are created empty (the model fills their defaults when ``data`` is
    validated). A dict value set on a section or table is merged into it key by key, as
    a TOML table given twice would be; any other value replaces what was there.

    Parameters
    ----------
    model_cls : type
        The pydantic model class ``data`` is validated against.
    data : dict
        Modified in place.
    path : str
        Dotted path, e.g. ``"seabed.breakout_factor"``, ``"physical.bags.0.x_m"``.
    value : object
        The value (validated later, with the whole model).

    Returns
    -------
    str
        ``""`` when set; otherwise one line naming the path and the fix (``data`` is then
        unchanged).
    """
    steps = _steps(model_cls, path)
    if isinstance(steps, str):
        return steps
    # walk a copy of each container on the way down, and hang the copies in only once the
    # whole path resolved, so that a bad path leaves ``data`` as it was
    top = node = dict(data)
    for step in steps:
        kind, name, where = step[:3]
        if kind == "leaf":
            node[name] = _merged(node[name], value) if name in node else value
        elif kind == "table":
            table = dict(node.get(name) or {})
            table[step[3]] = _merged(table[step[3]], value) if step[3] in table else value
            node[name] = table
        elif kind == "section":
            child = node.get(name)
            if child is not None and not isinstance(child, dict):
                return f"{path}: {where} holds a value, not a section; set {where} itself"
            node[name] = node = dict(child or {})
        else:  # an entry of a list, by its index
            index, last = step[3], step[4]
            entries = node.get(name)
            count = len(entries) if isinstance(entries, list) else 0
            if index >= count:
                have = f"entries 0 to {count - 1}" if count else "no entries"
                return f"{where}.{index}: the list has {have}; give the whole list in the scenario file to add entries"
            node[name] = entries = list(entries)
            if last:
                entries[index] = _merged(entries[index], value)
            else:
                entries[index] = node = dict(entries[index])
    data.clear()
    data.update(top)
    return ""


@functools.lru_cache(maxsize=4096)
def _steps(model_cls, path):
    """How ``path`` walks through ``model_cls``: a tuple of steps, or the one-line problem.

    A step is ``("section", name, where)``, ``("list", name, where, index, last)``,
    ``("table", name, where, key)`` or ``("leaf", name, where)``; ``where`` is the dotted
    path up to the step. Cached: a study sets the same few paths on every run.
    """
    parts = path.split(".")
    if not all(p.strip() == p and p for p in parts):
        return f"{path}: empty or padded name in the dotted path; write e.g. 'seabed.breakout_factor'"
    cls, i, steps = model_cls, 0, []
    while True:
        part = parts[i]
        where = ".".join(parts[: i + 1])
        if part not in cls.model_fields:
            return _unknown(where, part, list(cls.model_fields))
        annotation = cls.model_fields[part].annotation
        rest = parts[i + 1:]
        if not rest:
            return (*steps, ("leaf", part, where))
        sub, items = section_class(annotation), list_item_class(annotation)
        members = list_item_union(annotation)
        if sub is not None:
            steps.append(("section", part, where))
            cls, i = sub, i + 1
        elif items is not None:
            if not rest[0].isdigit():
                return f"{where}.{rest[0]}: {where} is a list; name an entry by its index, e.g. {where}.0"
            steps.append(("list", part, where, int(rest[0]), len(rest) == 1))
            if len(rest) == 1:
                return tuple(steps)
            cls, i = items, i + 2
        elif members is not None:
            if not rest[0].isdigit():
                return f"{where}.{rest[0]}: {where} is a list; name an entry by its index, e.g. {where}.0"
            steps.append(("list", part, where, int(rest[0]), len(rest) == 1))
            if len(rest) == 1:
                return tuple(steps)
            # the entry's kind is only known from the data: a key of any member is taken here, and
            # validating the changed scenario rejects one its kind does not have
            field = rest[1]
            valid = sorted({name for cls in members.values() for name in cls.model_fields})
            if field not in valid:
                return _unknown(f"{where}.{rest[0]}.{field}", field, valid)
            if len(rest) > 2:
                return f"{where}.{rest[0]}.{field}.{rest[2]}: {field} holds a value, not a section; set it itself"
            return (*steps[:-1], ("list", part, where, int(rest[0]), False), ("leaf", field, f"{where}.{rest[0]}.{field}"))
        elif is_table(annotation):
            return (*steps, ("table", part, where, ".".join(rest)))
        else:
            return f"{where}.{rest[0]}: {where} holds a value, not a section; set {where} itself"
