"""The bag shapes' table: each shape's name, code and the rules of a bag of it (G4).

Plain Python, no numpy and no numba, so that the scenario schema validates a bag's shape
without loading the compiled geometry; :mod:`refloat.physics.shapes` (the geometry that
branches on the codes) re-exports it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["VERTICAL_CYLINDER", "HORIZONTAL_CYLINDER", "PARACHUTE", "SHAPES", "SHAPE_TABLE", "DEFAULT_SHAPE", "Shape",
           "shape_problem", "DEFAULT_BAG_DIAMETER_M", "DEFAULT_BAG_LENGTH_M", "full_volume", "size_for_volume"]

# A bag shape is given by a code and two lengths, D (diameter) and L (the second length):
#
# * ``VERTICAL_CYLINDER`` (0): axis vertical, diameter D, height L. h(V) = V / (pi D^2 / 4).
# * ``HORIZONTAL_CYLINDER`` (1): axis horizontal (enclosed "pillow" or cylindrical lifting
#   bags lie like this), diameter D, length L; the gas fills a circular segment from the
#   top, so V(h) = L A_seg(h) and the height of the bag is D.
# * ``PARACHUTE`` (2): open-bottom parachute bag, STATED profile (no manufacturer publishes
#   one): a hemispherical crown of diameter D on an inverted cone narrowing from D to a
#   point at the mouth, total height L >= D/2. V_max = pi D^3/12 + pi D^2 (L - D/2)/12.
#
# Depths below the bag top are positive down [m].

VERTICAL_CYLINDER, HORIZONTAL_CYLINDER, PARACHUTE = 0, 1, 2


@dataclass(frozen=True)
class Shape:
    """One bag shape of the table: its scenario name, code and the rules of a bag of it.

    Attributes
    ----------
    name : str
        The ``shape`` value of a scenario.
    code : int
        The code the geometry functions of this module branch on.
    bag_kind : str or None
        The bag kind (``"open"``, ``"closed"``) the shape must have; None: either.
    wrong_kind : str
        Why another kind is wrong, and what to do (the end of a validation message).
    min_length_fraction : float
        Smallest second length L as a fraction of the diameter D [-] (0: none).
    min_length_why : str
        What that smallest length is (named in the message).
    """

    name: str
    code: int
    bag_kind: str | None = None
    wrong_kind: str = ""
    min_length_fraction: float = 0.0
    min_length_why: str = ""

    def problem(self, kind, diameter, length, where):
        """One line naming what is wrong with a bag of this shape, its kind and size, or ``""``."""
        if self.bag_kind is not None and kind != self.bag_kind:
            return f"{where}: {self.wrong_kind}"
        if length < self.min_length_fraction * diameter:
            need = self.min_length_fraction * diameter
            return (f"{where}: a {self.name} bag of diameter {diameter:g} m needs length_m >= {need:g} m "
                    f"({self.min_length_why}); raise length_m")
        return ""


#: Every bag shape, the default (a scenario's ``bags.shape`` when it names none) first.
SHAPE_TABLE = (
    Shape("vertical_cylinder", VERTICAL_CYLINDER),
    Shape("horizontal_cylinder", HORIZONTAL_CYLINDER, bag_kind="closed",
          wrong_kind='a horizontal cylinder (pillow) is an enclosed bag; set kind = "closed" '
                     'or use shape = "vertical_cylinder"'),
    Shape("parachute", PARACHUTE, bag_kind="open",
          wrong_kind='a parachute bag is open at its mouth; set kind = "open" or choose another shape',
          min_length_fraction=0.5, min_length_why="crown radius"),
)
#: Shape names as they appear in a scenario, by code.
SHAPES = {s.name: s.code for s in SHAPE_TABLE}
#: The shape of a bag whose scenario names none.
DEFAULT_SHAPE = SHAPE_TABLE[0].name


#: The size of a bag whose scenario gives none: the [V18] pontoon's 1.129 m x 1.8 m bags (1.8 m^3) [m].
DEFAULT_BAG_DIAMETER_M = 1.129
DEFAULT_BAG_LENGTH_M = 1.8


def full_volume(shape, diameter, length):
    """Full volume of one bag [m^3], in plain Python (:func:`refloat.physics.shapes.shape_volume` on arrays)."""
    if shape == "parachute":
        r = 0.5 * diameter
        return 2.0 * math.pi * r**3 / 3.0 + math.pi * r * r * max(length - r, 0.0) / 3.0
    return math.pi / 4.0 * diameter * diameter * length


def size_for_volume(shape, volume):
    """Diameter and length [m] of a bag of ``shape`` with full volume ``volume`` [m^3].

    The bag keeps the proportions of the default bag, L = (1.8 / 1.129) D, so a bag given
    by its rated lift is the default bag scaled: V = pi/4 (L/D) D^3 for both cylinders,
    pi (L/D + 1/2) D^3 / 12 for a parachute (the volume of :func:`refloat.physics.shapes.shape_volume`).
    """
    aspect = DEFAULT_BAG_LENGTH_M / DEFAULT_BAG_DIAMETER_M
    per_d3 = math.pi * (aspect + 0.5) / 12.0 if shape == "parachute" else math.pi / 4.0 * aspect
    diameter = (volume / per_d3) ** (1.0 / 3.0)
    return diameter, aspect * diameter


def shape_problem(shape, kind, diameter, length, where):
    """One line naming what is wrong with a bag shape for its kind and size, or ``""``.

    Enclosed bags lie horizontal (a horizontal cylinder is closed); a parachute bag is open
    at its mouth and needs a height of at least its crown radius (hemisphere on a cone):
    the rules of :data:`SHAPE_TABLE`. A shape of None (the default of ``[bags]``) has none.
    """
    for s in SHAPE_TABLE:
        if s.name == shape:
            return s.problem(kind, diameter, length, where)
    return ""
