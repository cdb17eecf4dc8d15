"""Scenes Object-15 ... Object-40: ``n`` objects on six tables, the target reachable by two grasps.

The room (:class:`Room`, :data:`ROOM`) is a 14x20 grid with six tables of configurable sizes and
places (:data:`TABLES`): a 7x7 counter in the top-left corner, against the walls, so the base
reaches it from below and from the right, and five side tables of 2x3 in the open. Every table cell
is a named location slot (``table1_loc1`` ..., :func:`ppp_jax.tabletop.world.slot_names`; the
paper's Fig. 13 names ``TABLE6 LOC36``). :func:`object_scene` draws a scene from a seed (same seed,
size and room, same scene):

1. the target on a random table cell among those that more than one grasp reaches and whose
   nearest grasp is deepest: in the default room the counter's corner, with a grasp from below and
   one from the right, six cells in front of it on each (the arm reaches seven cells);
2. one object on a random swept cell of each of its grasps that is still free (the target is
   obstructed from every side: the paper's problem);
3. the other objects on free cells of any table, drawn with weights ``exp(-manhattan distance to
   the target / spread)``: clutter gathers around the target (a ``spread`` of 0 draws uniformly);
4. the robot on a random floor cell.

The target is ``object1``; the others are ``object2`` ... in row-major order of their cells.

What drives Table 1 (the knobs, and why they are set so): the depth of the target's grasps (six
swept cells each) bounds the clearance method's count, which saturates at 6 as the paper's does;
``spread`` (1.5) sets how fast those cells fill as objects are added, so it drives the clearance
method's row 3 -> 6 (3.0 left 15 objects at 2.7 clearances and 0 at 1.2, on six scenes a size);
the free table area left over (79 slots in all, the five side tables small) sets how often the
baseline's random put-downs land in a grasp still needed, so it drives the baseline's duplicated
clearances and new obstacles (side tables of 3x4 gave it 0.3 duplicates at 40 objects).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ..errors import InputError
from .motion import reference_tables
from .world import FLOOR, TABLE, WALL, Scene, TableObject

SIZES = (15, 20, 25, 30, 35, 40)
#: The default tables, ``(top, left, rows, cols)`` on the default grid.
TABLES = ((1, 1, 7, 7), (1, 10, 2, 3), (1, 15, 2, 3), (5, 10, 2, 3), (5, 15, 2, 3), (10, 3, 2, 3))


@dataclass(frozen=True)
class Room:
    """Where a generated scene's tables stand and how far the arm reaches (see the module docstring).

    ``shape`` is the grid's ``(H, W)`` with its wall border; ``tables`` the tables' ``(top, left, rows,
    cols)`` (inside the border, apart from each other); every other inner cell is floor.
    """

    shape: tuple[int, int] = (14, 20)
    tables: tuple[tuple[int, int, int, int], ...] = TABLES
    reach: int = 7
    spread: float = 1.5

    def kinds(self) -> np.ndarray:
        """``(H, W)`` int8 FLOOR/TABLE/WALL of the room."""
        h, w = self.shape
        if h < 3 or w < 3 or not self.tables or self.reach < 1:
            raise ValueError(f"a room needs a grid of at least 3x3, tables and reach >= 1, got {self}")
        kinds = np.full((h, w), WALL, dtype=np.int8)
        kinds[1:-1, 1:-1] = FLOOR
        for top, left, rows, cols in self.tables:
            if rows < 1 or cols < 1 or top < 1 or left < 1 or top + rows > h - 1 or left + cols > w - 1:
                raise ValueError(f"table {(top, left, rows, cols)} does not fit inside the {h}x{w} room")
            if (kinds[top : top + rows, left : left + cols] != FLOOR).any():
                raise ValueError(f"table {(top, left, rows, cols)} overlaps another table")
            kinds[top : top + rows, left : left + cols] = TABLE
        return kinds


ROOM = Room()


def object_scene(n: int, seed: int = 0, room: Room = ROOM) -> Scene:
    """Scene ``Object-<n>``, drawn from ``seed`` (see the module docstring)."""
    kinds = room.kinds()
    rng = np.random.default_rng([seed, n])
    floor = [tuple(map(int, c)) for c in np.argwhere(kinds == FLOOR)]
    robot = floor[int(rng.integers(len(floor)))]
    tables = reference_tables(kinds, -np.ones(kinds.shape, dtype=np.int32), robot, room.reach, 0)
    cells = [tuple(map(int, c)) for c in np.argwhere(kinds == TABLE)]
    if n > len(cells):
        raise ValueError(f"{n} objects do not fit on {len(cells)} table cells")
    grasps = {c: tables.reaches_to(c) for c in cells}
    depth = {c: min(r.length for r in g) for c, g in grasps.items() if len(g) > 1}
    if not depth:
        raise ValueError("no table cell has two grasps: widen the aisles or lengthen the reach")
    deepest = max(depth.values())
    deep = [c for c in depth if depth[c] == deepest]
    target = deep[int(rng.integers(len(deep)))]
    taken = {target}
    for grasp in grasps[target]:
        if len(taken) < n and grasp.swept and not taken.intersection(grasp.swept):
            taken.add(grasp.swept[int(rng.integers(len(grasp.swept)))])
    free = [c for c in cells if c not in taken]
    distance = np.array([abs(c[0] - target[0]) + abs(c[1] - target[1]) for c in free], dtype=float)
    weight = np.exp(-distance / room.spread) if room.spread > 0 else np.ones(len(free))
    for k in rng.choice(len(free), size=n - len(taken), replace=False, p=weight / weight.sum()):
        taken.add(free[int(k)])
    others = sorted(taken - {target})
    objects = (
        TableObject("object1", target),
        *(TableObject(f"object{i + 2}", cell) for i, cell in enumerate(others)),
    )
    return Scene(f"Object-{n}", kinds, robot, objects, "object1", room.reach)


def room_from_config(config: Mapping[str, Any]) -> Room:
    """The :class:`Room` of a config mapping (its fields, lists for tuples; missing ones default).

    Raises :class:`~ppp_jax.errors.InputError` naming a misspelt key or a room that does not fit.
    """
    known = {f.name for f in fields(Room)}
    unknown = sorted(set(config) - known)
    if unknown:
        raise InputError(
            f"unknown room settings {unknown}: expected some of {sorted(known)}", "experiment.room"
        )
    values = dict(config)
    if "shape" in values:
        values["shape"] = tuple(values["shape"])
    if "tables" in values:
        values["tables"] = tuple(tuple(t) for t in values["tables"])
    try:
        room = Room(**values)
        room.kinds()
    except (TypeError, ValueError) as err:
        raise InputError(str(err), "experiment.room") from None
    return room
