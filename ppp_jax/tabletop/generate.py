"""Scenes Object-15 ... Object-40: ``n`` objects crowding a deep counter, the target at its back.

The room (:data:`ROOM`) is a counter seven cells deep along the top wall, reachable only from the
floor below it, with an arm that reaches seven cells (:data:`REACH`): an object at the back of the
counter can only be grasped straight from below, past everything in front of it.
:func:`object_scene` draws a scene from a seed (same seed and size, same scene): the target on a
random back cell, one object on a random swept cell of each of its grasps that is still free (so
every grasp is obstructed), the other objects on free counter cells drawn with weights
``exp(-manhattan distance to the target / SPREAD)`` (clutter gathers around the target), the robot
on a random floor cell. The target is ``object1``; the others are ``object2`` ... in row-major
order of their cells.
"""

from __future__ import annotations

import numpy as np

from .motion import reference_tables
from .world import FLOOR, TABLE, Scene, TableObject, kinds_from_rows

SIZES = (15, 20, 25, 30, 35, 40)

#: The counter (``T``) along the top wall, walled at both ends, and the floor in front of it.
ROOM = ("############",) + ("#TTTTTTTTTT#",) * 7 + ("#          #",) * 2 + ("############",)
REACH = 7
SPREAD = 3.0


def object_scene(n: int, seed: int = 0, rows: tuple[str, ...] = ROOM, reach: int = REACH,
                 spread: float = SPREAD) -> Scene:
    """Scene ``Object-<n>``, drawn from ``seed`` (see the module docstring)."""
    kinds = kinds_from_rows(rows)
    rng = np.random.default_rng([seed, n])
    floor = [tuple(map(int, c)) for c in np.argwhere(kinds == FLOOR)]
    robot = floor[int(rng.integers(len(floor)))]
    tables = reference_tables(kinds, -np.ones(kinds.shape, dtype=np.int32), robot, reach, 0)
    cells = [tuple(map(int, c)) for c in np.argwhere(kinds == TABLE)]
    if n > len(cells):
        raise ValueError(f"{n} objects do not fit on {len(cells)} table cells")
    depth = {c: min((r.length for r in tables.reaches_to(c)), default=0) for c in cells}
    deepest = max(depth.values())
    deep = [c for c in cells if depth[c] == deepest]
    target = deep[int(rng.integers(len(deep)))]
    taken = {target}
    for grasp in tables.reaches_to(target):
        if len(taken) < n and not taken.intersection(grasp.swept):
            taken.add(grasp.swept[int(rng.integers(len(grasp.swept)))])
    free = [c for c in cells if c not in taken]
    weight = np.array([np.exp(-(abs(c[0] - target[0]) + abs(c[1] - target[1])) / spread) for c in free])
    for k in rng.choice(len(free), size=n - len(taken), replace=False, p=weight / weight.sum()):
        taken.add(free[int(k)])
    others = sorted(taken - {target})
    objects = (TableObject("object1", target),
               *(TableObject(f"object{i + 2}", cell) for i, cell in enumerate(others)))
    return Scene(f"Object-{n}", kinds, robot, objects, "object1", reach)
