"""The tabletop world: walls, floor where the one-cell base moves, tables where objects rest.

Coordinates are ``(row, col)``, row 0 at the top, as in :mod:`ppp_jax.world`. The base moves in four
directions on floor cells. The arm, from a base cell, reaches a table cell along a straight line
going away from the base: a **reach** ``(base, direction, length)`` ends at
``base + length * direction``; every cell ``base + j * direction`` for ``j = 1 .. length`` is a table
cell, and the cells before the end (the **swept** cells) must be free of objects. One gripper holds
at most one object; objects are one cell each and only ever rest on table cells.
"""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from ..world import DIRECTIONS, Cell

FLOOR, TABLE, WALL = 0, 1, 2
#: How far the arm reaches, in cells, unless a scene says otherwise.
DEFAULT_REACH = 4
#: Direction letters and vectors, in the package's canonical order (the tie-break everywhere).
LETTERS = tuple(letter for letter, _ in DIRECTIONS)
VECTORS: tuple[Cell, ...] = tuple(vector for _, vector in DIRECTIONS)
#: Object names: they name PDDL objects, so a letter then letters or digits, unique ignoring case.
NAME_PATTERN = re.compile(r"[A-Za-z][A-Za-z0-9]*")
#: Names taken by the PDDL domain (types, the gripper, keywords).
RESERVED_NAMES = frozenset(
    (
        "object",
        "obj",
        "gripper",
        "lgripper",
        "pose",
        "basepose",
        "armpose",
        "traj",
        "basetraj",
        "armtraj",
        "loc",
        "and",
        "or",
        "not",
        "forall",
        "exists",
        "when",
        "either",
        "imply",
        "number",
        "define",
        "domain",
        "problem",
    )
)


@dataclass(frozen=True)
class TableObject:
    """A one-cell object resting on a table cell."""

    name: str
    cell: Cell


@dataclass(frozen=True, eq=False)
class Scene:
    """A grasping problem: the map, the robot's base, the objects and the one to grasp.

    ``kinds`` is an ``(H, W)`` int8 array of :data:`FLOOR`, :data:`TABLE`, :data:`WALL`; read-only.
    """

    name: str
    kinds: np.ndarray
    robot: Cell
    objects: tuple[TableObject, ...]
    target: str
    reach: int = DEFAULT_REACH

    def __post_init__(self) -> None:
        kinds = np.array(self.kinds, dtype=np.int8)
        kinds.setflags(write=False)
        object.__setattr__(self, "kinds", kinds)
        object.__setattr__(self, "objects", tuple(self.objects))

    @property
    def shape(self) -> tuple[int, int]:
        return self.kinds.shape  # type: ignore[return-value]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(o.name for o in self.objects)

    def index(self, name: str) -> int:
        return self.names.index(name)

    @property
    def target_index(self) -> int:
        return self.index(self.target)

    @property
    def start(self) -> State:
        return State(self.robot, tuple(o.cell for o in self.objects), None)

    def to_dict(self) -> dict:
        """The scene JSON object (see :mod:`ppp_jax.tabletop.io`); ``movables`` is empty."""
        chars = {FLOOR: " ", TABLE: "T", WALL: "#"}
        return {
            "name": self.name,
            "grid": ["".join(chars[int(k)] for k in row) for row in self.kinds],
            "robot": {"start": list(self.robot), "goal": None},
            "movables": [],
            "objects": [{"name": o.name, "cell": list(o.cell)} for o in self.objects],
            "target": self.target,
            "reach": self.reach,
        }

    @cached_property
    def slots(self) -> dict[Cell, str]:
        """The location slot name of every table cell (:func:`slot_names`)."""
        return slot_names(self.kinds)

    @cached_property
    def digest(self) -> str:
        """sha256 of the scene JSON without the name: the identity of a scene's content."""
        body = self.to_dict()
        body.pop("name")
        return hashlib.sha256(json.dumps(body, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


@dataclass(frozen=True)
class State:
    """Where things are: the base cell, each object's cell (None while held), the held object index."""

    base: Cell
    cells: tuple[Cell | None, ...]
    held: int | None

    def occupant(self, shape: tuple[int, int]) -> np.ndarray:
        """``(H, W)`` int32: the index of the object on each cell, -1 where there is none."""
        grid = np.full(shape, -1, dtype=np.int32)
        for i, cell in enumerate(self.cells):
            if cell is not None:
                grid[cell] = i
        return grid

    def moved(self, base: Cell) -> State:
        return replace(self, base=base)

    def picked(self, index: int) -> State:
        cells = list(self.cells)
        cells[index] = None
        return State(self.base, tuple(cells), index)

    def placed(self, cell: Cell) -> State:
        assert self.held is not None
        cells = list(self.cells)
        cells[self.held] = cell
        return State(self.base, tuple(cells), None)


@dataclass(frozen=True, order=True)
class Reach:
    """An arm reach from ``base`` along direction ``VECTORS[direction]``, ``length`` cells long."""

    base: Cell
    direction: int
    length: int

    @property
    def letter(self) -> str:
        return LETTERS[self.direction]

    def cell_at(self, j: int) -> Cell:
        dr, dc = VECTORS[self.direction]
        return (self.base[0] + j * dr, self.base[1] + j * dc)

    @property
    def cell(self) -> Cell:
        """Where the gripper ends: the grasped object's or the placed object's cell."""
        return self.cell_at(self.length)

    @property
    def swept(self) -> tuple[Cell, ...]:
        """The cells the arm passes before its end; they must be free of objects."""
        return tuple(self.cell_at(j) for j in range(1, self.length))

    def to_dict(self) -> dict:
        return {
            "base": list(self.base),
            "direction": self.letter,
            "length": self.length,
            "cell": list(self.cell),
        }


def kinds_from_rows(rows: list[str] | tuple[str, ...]) -> np.ndarray:
    """``(H, W)`` int8 FLOOR/TABLE/WALL of equal-length rows: ``#`` wall, ``T`` table, else floor."""
    return np.array(
        [[WALL if ch == "#" else TABLE if ch == "T" else FLOOR for ch in row] for row in rows], dtype=np.int8
    )


def slot_names(kinds: np.ndarray) -> dict[Cell, str]:
    """``table<k>_loc<j>`` of every table cell of ``(H, W)`` kinds (see the module docstring)."""
    table = kinds == TABLE
    label = np.zeros(kinds.shape, dtype=np.int32)
    tables = 0
    for start in map(tuple, np.argwhere(table)):
        if label[start]:
            continue
        tables += 1
        label[start] = tables
        stack = [start]
        while stack:
            r, c = stack.pop()
            for dr, dc in VECTORS:
                nxt = (r + dr, c + dc)
                if inside(kinds.shape, nxt) and table[nxt] and not label[nxt]:
                    label[nxt] = tables
                    stack.append(nxt)
    names: dict[Cell, str] = {}
    counts = [0] * (tables + 1)
    for r, c in np.argwhere(table):
        k = int(label[r, c])
        counts[k] += 1
        names[(int(r), int(c))] = f"table{k}_loc{counts[k]}"
    return names


def inside(shape: tuple[int, int], cell: Cell) -> bool:
    return 0 <= cell[0] < shape[0] and 0 <= cell[1] < shape[1]


def reach_errors(scene: Scene, state: State, reach: Reach, placing: bool) -> list[str]:
    """Why the arm cannot make ``reach`` in ``state`` (empty when it can); shared by all checks."""
    if reach.base != state.base:
        return [f"the base is at {list(state.base)}, not at the reach's base {list(reach.base)}"]
    if not 1 <= reach.length <= scene.reach:
        return [f"reach length {reach.length} is outside 1..{scene.reach}"]
    line = [reach.cell_at(j) for j in range(1, reach.length + 1)]
    off = next((c for c in line if not inside(scene.shape, c) or scene.kinds[c] != TABLE), None)
    if off is not None:
        return [f"the reach leaves the table at {list(off)}"]
    occupant = state.occupant(scene.shape)
    errors = [
        f"object {scene.objects[occupant[c]].name!r} obstructs the reach at {list(c)}"
        for c in reach.swept
        if occupant[c] >= 0
    ]
    end = occupant[reach.cell]
    if placing and end >= 0:
        errors.append(f"the placement cell {list(reach.cell)} holds object {scene.objects[end].name!r}")
    return errors


@dataclass(frozen=True)
class Issue:
    """Why a scene is malformed, and what it is about: ``robot``, ``name`` or ``cell`` (of the object
    ``index``), ``target`` or ``reach``."""

    message: str
    about: str
    index: int | None = None


def scene_issues(scene: Scene) -> list[Issue]:
    """Every reason why ``scene`` is not a well-formed grasping problem, in the order of the fields."""
    issues = []
    h, w = scene.shape
    if not inside(scene.shape, scene.robot):
        issues.append(Issue(f"robot start {list(scene.robot)} is outside the {h}x{w} grid", "robot"))
    elif scene.kinds[scene.robot] != FLOOR:
        issues.append(Issue(f"robot start {list(scene.robot)} is not a floor cell", "robot"))
    seen: dict[Cell, str] = {}
    lowered: dict[str, str] = {}
    for i, o in enumerate(scene.objects):
        if not NAME_PATTERN.fullmatch(o.name) or o.name.lower() in RESERVED_NAMES:
            issues.append(
                Issue(f"object name {o.name!r} is reserved or not a letter then letters or digits", "name", i)
            )
        elif o.name.lower() in lowered:
            issues.append(
                Issue(
                    f"objects {lowered[o.name.lower()]!r} and {o.name!r} share a name (ignoring case)",
                    "name",
                    i,
                )
            )
        lowered.setdefault(o.name.lower(), o.name)
        if not inside(scene.shape, o.cell):
            issues.append(
                Issue(f"object {o.name!r} at {list(o.cell)} is outside the {h}x{w} grid", "cell", i)
            )
        elif scene.kinds[o.cell] != TABLE:
            issues.append(Issue(f"object {o.name!r} at {list(o.cell)} is not on a table cell", "cell", i))
        elif o.cell in seen:
            issues.append(
                Issue(f"objects {seen[o.cell]!r} and {o.name!r} share the cell {list(o.cell)}", "cell", i)
            )
        seen.setdefault(o.cell, o.name)
    if scene.target not in scene.names:
        issues.append(Issue(f"target {scene.target!r} is not one of the objects", "target"))
    if isinstance(scene.reach, bool) or not isinstance(scene.reach, int) or scene.reach < 1:
        issues.append(Issue(f"reach {scene.reach!r} is not a positive integer", "reach"))
    elif scene.reach > max(h, w):
        issues.append(Issue(f"reach {scene.reach} is longer than the {h}x{w} grid", "reach"))
    return issues
