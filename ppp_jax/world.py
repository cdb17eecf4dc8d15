"""World model: grid, movables, contact modes from the centre of friction, composite configurations.

Coordinates are ``(row, col)`` with row 0 at the top. A movable is a rigid set of cells that only
translates; its configuration is its *anchor*, the cell where its local offset ``(0, 0)`` lands.
The robot is one cell. Everything here is plain NumPy and shared by every backend.

Beyond the paper (docs/world.md): a movable may have no goal (an obstacle that may be pushed
anywhere and end anywhere; the goal test ignores it), movables of one shape may form a *group* whose
goals are a set (any member on any of the group's goals), and a shape may use the ``any`` contact
rule of Sokoban-like puzzles instead of the paper's COF rule.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import NamedTuple

import numpy as np

from .vocab import (
    CONTACT_RULES,
    DIR_LETTERS,
    DIR_VECTORS,
    DIRECTIONS,
    PUSH_RULES,
    Cell,
    ContactRule,
    PushRule,
)

__all__ = ["DIRECTIONS", "DIR_LETTERS", "DIR_VECTORS", "Cell", "Config", "Movable", "Problem", "Shape"]

#: Tolerance of the closed-interval test that decides contact modes from the COF.
COF_TOLERANCE = 1e-9


def add(a: Cell, b: Cell) -> Cell:
    return (a[0] + b[0], a[1] + b[1])


def sub(a: Cell, b: Cell) -> Cell:
    return (a[0] - b[0], a[1] - b[1])


@dataclass(frozen=True)
class Shape:
    """A rigid footprint with its centre of friction, in the movable's local coordinates.

    ``cells`` are offsets from the anchor; local cell ``(r, c)`` spans ``[r, r+1] x [c, c+1]``.
    ``cof`` is ``(y, x)`` in those continuous coordinates, or None for the mean of the cell centres.
    ``contact`` is the rule of :data:`~ppp_jax.vocab.CONTACT_RULES`: ``cof`` (the paper's: the pushing
    line must meet the COF) or ``any`` (Sokoban's: any face cell may be pushed; the COF is ignored).
    """

    cells: tuple[Cell, ...]
    cof: tuple[float, float] | None = None
    contact: ContactRule = "cof"

    def __post_init__(self) -> None:
        if not self.cells:
            raise ValueError("a shape needs at least one cell")
        if len(set(self.cells)) != len(self.cells):
            raise ValueError("a shape lists a cell twice")
        if self.contact not in CONTACT_RULES:
            raise ValueError(f"contact rule {self.contact!r} is not one of {', '.join(CONTACT_RULES)}")

    def __hash__(self) -> int:
        # computed once: shapes key the kernels' caches and tables on every query (the generated
        # hash rebuilt the tuple of cells each time: 0.3 s of a paper_tables job)
        value = self.__dict__.get("_hash")
        if value is None:
            value = self.__dict__["_hash"] = hash((self.cells, self.cof, self.contact))
        return value

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state.pop("_hash", None)  # str hashes differ between processes: never carry one over
        return state

    @cached_property
    def offsets(self) -> np.ndarray:
        """``(k, 2)`` int64 array of the footprint offsets."""
        return np.asarray(self.cells, dtype=np.int64).reshape(-1, 2)

    @cached_property
    def effective_cof(self) -> tuple[float, float]:
        if self.cof is not None:
            return (float(self.cof[0]), float(self.cof[1]))
        centre = self.offsets.mean(axis=0) + 0.5
        return (float(centre[0]), float(centre[1]))

    @cached_property
    def contacts(self) -> dict[str, tuple[Cell, ...]]:
        """For each direction letter, the footprint cells ``f`` the robot may step into to push.

        ``f`` qualifies for direction ``d`` when ``f - d`` lies outside the footprint (the robot
        comes from outside) and the line through the COF parallel to ``d`` meets the face between
        ``f - d`` and ``f`` (closed interval). The robot then stands at ``anchor + f - d``.
        """
        cells = set(self.cells)
        cy, cx = self.effective_cof
        out: dict[str, tuple[Cell, ...]] = {}
        for letter, (dr, dc) in DIRECTIONS:
            chosen = []
            for f in sorted(self.cells):
                if (f[0] - dr, f[1] - dc) in cells:
                    continue
                lo = f[1] if dr else f[0]
                coord = cx if dr else cy
                if self.contact == "any" or lo - COF_TOLERANCE <= coord <= lo + 1 + COF_TOLERANCE:
                    chosen.append(f)
            out[letter] = tuple(chosen)
        return out

    @cached_property
    def pusher_offsets(self) -> tuple[tuple[str, Cell], ...]:
        """``(direction letter, robot offset from anchor)`` of every pushing contact (the ports)."""
        ports = []
        for letter, (dr, dc) in DIRECTIONS:
            for f in self.contacts[letter]:
                ports.append((letter, (f[0] - dr, f[1] - dc)))
        return tuple(ports)

    @cached_property
    def contact_offsets(self) -> tuple[Cell, ...]:
        """The robot's offsets from the anchor in pushing contact, each once, in the order of
        :attr:`pusher_offsets` (what :func:`ppp_jax.queries.contact_cells` adds to an anchor)."""
        return tuple(dict.fromkeys(offset for _, offset in self.pusher_offsets))

    @cached_property
    def bbox(self) -> tuple[int, int, int, int]:
        """``(min_row, min_col, max_row, max_col)`` of the offsets."""
        lo = self.offsets.min(axis=0)
        hi = self.offsets.max(axis=0)
        return (int(lo[0]), int(lo[1]), int(hi[0]), int(hi[1]))

    def footprint(self, anchor: Cell) -> np.ndarray:
        """``(k, 2)`` cells covered at ``anchor``."""
        return self.offsets + np.asarray(anchor, dtype=np.int64)

    def cells_at(self, anchor: Cell) -> list[Cell]:
        """The cells of :meth:`footprint` as Python tuples: cheaper than an array for the few cells
        of a footprint on the hot paths (FREEZE, occupancy, the simulator)."""
        r0, c0 = anchor
        return [(r0 + dr, c0 + dc) for dr, dc in self.cells]


@dataclass(frozen=True)
class Movable:
    """A named movable with its start and goal anchors.

    ``goal`` None: the movable may end anywhere (an obstacle that may be pushed). ``group``: movables
    of one group (same shape) are interchangeable, their goals a set.
    """

    name: str
    shape: Shape
    start: Cell
    goal: Cell | None
    group: str | None = None


@dataclass(frozen=True, eq=False)
class Problem:
    """A rearrangement problem ``(I, Q_0, Q_G)``: walls, robot and movables with start and goal.

    ``walls`` is an ``(H, W)`` bool array, True where a wall stands; it is made read-only.
    ``pushes`` is the rule of :data:`~ppp_jax.vocab.PUSH_RULES`: ``single`` (the paper's SP^1) or
    ``chain`` (a pushed movable pushes every movable it runs into, docs/world.md).
    """

    name: str
    walls: np.ndarray
    robot_start: Cell
    robot_goal: Cell | None
    movables: tuple[Movable, ...]
    meta: dict = field(default_factory=dict, compare=False)
    pushes: PushRule = "single"

    def __post_init__(self) -> None:
        walls = np.array(self.walls, dtype=bool)
        walls.setflags(write=False)
        object.__setattr__(self, "walls", walls)
        object.__setattr__(self, "movables", tuple(self.movables))

    @property
    def shape(self) -> tuple[int, int]:
        return self.walls.shape  # type: ignore[return-value]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(m.name for m in self.movables)

    def index(self, name: str) -> int:
        return self.names.index(name)

    @property
    def start(self) -> Config:
        return Config(self.robot_start, tuple(m.start for m in self.movables))

    @property
    def goal_anchors(self) -> tuple[Cell | None, ...]:
        """Each movable's goal anchor (None for a movable without a goal)."""
        return tuple(m.goal for m in self.movables)

    @property
    def placed(self) -> tuple[int, ...]:
        """The indices of the movables that have a goal (the ones a plan must place)."""
        return tuple(i for i, m in enumerate(self.movables) if m.goal is not None)

    @property
    def groups(self) -> dict[str, tuple[int, ...]]:
        """Interchangeable movables: group name -> member indices (in problem order)."""
        out: dict[str, list[int]] = {}
        for i, m in enumerate(self.movables):
            if m.group is not None:
                out.setdefault(m.group, []).append(i)
        return {g: tuple(ix) for g, ix in out.items()}

    def with_start(self, config: Config) -> Problem:
        """The same problem from another composite start configuration."""
        movables = tuple(replace(m, start=a) for m, a in zip(self.movables, config.anchors, strict=False))
        return replace(self, robot_start=config.robot, movables=movables)

    @property
    def contact(self) -> ContactRule:
        """The problem's contact rule: ``any`` when every movable uses it, else ``cof``."""
        rules = {m.shape.contact for m in self.movables}
        return "any" if rules == {"any"} else "cof"

    def to_dict(self) -> dict:
        """The canonical JSON object (see docs/formats.md, "Problem JSON"). The keys beyond the paper
        (``contact``, ``pushes``, a movable's ``group``) appear only when set, so older problems keep
        their digest."""
        out = {
            "name": self.name,
            "grid": ["".join("#" if w else " " for w in row) for row in self.walls],
            "robot": {
                "start": list(self.robot_start),
                "goal": None if self.robot_goal is None else list(self.robot_goal),
            },
            "movables": [_movable_dict(m) for m in self.movables],
        }
        if self.contact != "cof":
            out["contact"] = self.contact
        if self.pushes != "single":
            out["pushes"] = self.pushes
        return out

    @cached_property
    def wall_occupancy(self) -> np.ndarray:
        """``(H, W)`` int64: -1 on walls, -2 elsewhere (:func:`occupancy` with no movable); read-only."""
        occ = np.where(self.walls, -1, -2).astype(np.int64)
        occ.setflags(write=False)
        return occ

    @cached_property
    def footprint_table(self) -> tuple[tuple[tuple[int, ...], int, int, int, int], ...]:
        """Per movable: the flat offsets ``dr * W + dc`` of its footprint cells (in :attr:`Shape.cells`
        order) and its bounding box ``(min_row, min_col, max_row, max_col)`` (what :func:`freeze` reads)."""
        w = self.walls.shape[1]
        return tuple((tuple(dr * w + dc for dr, dc in m.shape.cells), *m.shape.bbox) for m in self.movables)

    @cached_property
    def digest(self) -> str:
        """sha256 of the canonical JSON, without the name: the identity of a problem's content."""
        body = self.to_dict()
        body.pop("name")
        text = json.dumps(body, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def _movable_dict(m: Movable) -> dict:
    out = {
        "name": m.name,
        "cells": [list(c) for c in m.shape.cells],
        "start": list(m.start),
        "goal": None if m.goal is None else list(m.goal),
        "cof": None if m.shape.cof is None else [float(v) for v in m.shape.cof],
    }
    if m.group is not None:
        out["group"] = m.group
    return out


class Config(NamedTuple):
    """Composite configuration ``Q = (q_R, q_M1, ..., q_Mn)``: robot cell and movable anchors."""

    robot: Cell
    anchors: tuple[Cell, ...]


def in_bounds(shape: tuple[int, int], cells: np.ndarray) -> np.ndarray:
    """Bool mask of the rows of a ``(k, 2)`` cell array that lie inside an ``(H, W)`` grid."""
    h, w = shape
    return (cells[:, 0] >= 0) & (cells[:, 0] < h) & (cells[:, 1] >= 0) & (cells[:, 1] < w)


def fits(obstacles: np.ndarray, shape: Shape, anchor: Cell) -> bool:
    """Whether ``shape`` at ``anchor`` lies inside the grid on cells free of ``obstacles``."""
    h, w = obstacles.shape
    cells = shape.cells_at(anchor)
    return all(0 <= r < h and 0 <= c < w for r, c in cells) and not any(obstacles[r, c] for r, c in cells)


def paint(grid: np.ndarray, shape: Shape, anchor: Cell, value: bool = True) -> np.ndarray:
    """A read-only copy of ``grid`` with the footprint of ``shape`` at ``anchor`` set to ``value``
    (FREEZE); read-only like :func:`freeze`'s grids."""
    out = np.array(grid, dtype=bool, copy=True)
    h, w = out.shape
    for r, c in shape.cells_at(anchor):
        if 0 <= r < h and 0 <= c < w:
            out[r, c] = value
    out.setflags(write=False)
    return out


def freeze(problem: Problem, config: Config, indices) -> np.ndarray:
    """FREEZE: walls plus the movables ``indices`` as obstacles at their anchors in ``config``.

    One copy of the walls, then the footprint cells set one by one through the flat view: a
    footprint has a few cells, and scalar stores beat building index arrays (this is on the planners'
    hot path: Plan() freezes twice per contact loop). A footprint inside the grid (checked on its
    bounding box) is stored without a check per cell. The grid is read-only, like the walls: a
    :class:`~ppp_jax.queries.PushQuery` made from it shares it instead of copying it."""
    grid = problem.walls.copy()
    flat = grid.reshape(-1)  # a view of the fresh C-contiguous copy
    h, w = grid.shape
    table = problem.footprint_table
    anchors = config.anchors
    for i in indices:
        r0, c0 = anchors[i]
        offsets, r_lo, c_lo, r_hi, c_hi = table[i]
        if r0 + r_lo >= 0 and c0 + c_lo >= 0 and r0 + r_hi < h and c0 + c_hi < w:
            base = r0 * w + c0
            for k in offsets:
                flat[base + k] = True
        else:
            for r, c in problem.movables[i].shape.cells_at(anchors[i]):
                if 0 <= r < h and 0 <= c < w:
                    grid[r, c] = True
    grid.setflags(write=False)
    return grid


def occupancy(problem: Problem, config: Config) -> np.ndarray:
    """``(H, W)`` int array: -1 wall, -2 free, else the index of the movable covering the cell."""
    occ = problem.wall_occupancy.copy()
    h, w = occ.shape
    for i, (m, a) in enumerate(zip(problem.movables, config.anchors, strict=False)):
        for r, c in m.shape.cells_at(a):
            if 0 <= r < h and 0 <= c < w:
                occ[r, c] = i
    return occ


def config_errors(problem: Problem, config: Config, what: str = "start") -> list[str]:
    """Why ``config`` is not a valid composite configuration (empty when it is)."""
    errors = []
    h, w = problem.shape
    walls = problem.walls
    seen: dict[tuple[int, int], int] = {}  # cell -> the movable covering it (plain Python: checked per plan)
    for i, (m, a) in enumerate(zip(problem.movables, config.anchors, strict=False)):
        cells = [(int(r), int(c)) for r, c in m.shape.cells_at(a)]
        inside = [(r, c) for r, c in cells if 0 <= r < h and 0 <= c < w]
        if len(inside) < len(cells):
            errors.append(f"movable {m.name!r} at its {what} {list(a)} leaves the {h}x{w} grid")
        for cell in inside:  # a covered cell reads as its (last) movable's, even on a wall
            if cell in seen:
                other = problem.movables[seen[cell]].name
                errors.append(f"movables {other!r} and {m.name!r} overlap at {list(cell)} in the {what}")
            elif walls[cell]:
                errors.append(f"movable {m.name!r} at its {what} covers wall cell {list(cell)}")
            seen[cell] = i
    r, c = config.robot
    if not (0 <= r < h and 0 <= c < w):
        errors.append(f"robot {what} {[r, c]} is outside the {h}x{w} grid")
    elif (int(r), int(c)) in seen:
        errors.append(
            f"robot {what} {[r, c]} is inside movable {problem.movables[seen[int(r), int(c)]].name!r}"
        )
    elif walls[r, c]:
        errors.append(f"robot {what} {[r, c]} is on a wall")
    return errors


def cof_range(cells: tuple[Cell, ...]) -> tuple[tuple[float, float], tuple[float, float]]:
    """``((y_lo, y_hi), (x_lo, x_hi))``: where a centre of friction of footprint ``cells`` may lie.

    A COF lies in the convex hull of the footprint; its bounding box (closed) is the range checked.
    Outside it the movable would have no contact in some direction, and the problem would be reported
    unsolvable for a typo."""
    rows = [r for r, _ in cells]
    cols = [c for _, c in cells]
    return (float(min(rows)), float(max(rows) + 1)), (float(min(cols)), float(max(cols) + 1))


def cof_error(cells: tuple[Cell, ...], cof: tuple[float, float] | None) -> str | None:
    """Why ``cof`` cannot be the centre of friction of ``cells`` (None when it can)."""
    if cof is None:
        return None
    (ylo, yhi), (xlo, xhi) = cof_range(cells)
    y, x = cof
    if not (math.isfinite(y) and math.isfinite(x)):
        return f"the COF {[y, x]} is not finite"
    if not (ylo <= y <= yhi and xlo <= x <= xhi):
        return (
            f"the COF [{y:g}, {x:g}] lies outside the footprint: expected y in [{ylo:g}, {yhi:g}] "
            f"and x in [{xlo:g}, {xhi:g}] (local coordinates)"
        )
    return None


def problem_errors(problem: Problem) -> list[str]:
    """Every reason why ``problem`` is not a well-formed rearrangement problem."""
    errors = []
    if problem.pushes not in PUSH_RULES:
        errors.append(f"push rule {problem.pushes!r} is not one of {', '.join(PUSH_RULES)}")
    if len(set(problem.names)) != len(problem.names):
        errors.append("two movables share a name")
    for m in problem.movables:
        why = cof_error(m.shape.cells, m.shape.cof)
        if why is not None:
            errors.append(f"movable {m.name!r}: {why}")
    errors += config_errors(problem, problem.start, "start")
    goal_robot = problem.robot_goal
    placed = problem.placed
    goal_world = replace(
        problem, movables=tuple(problem.movables[i] for i in placed)
    )  # goal-free ones end anywhere
    goal = Config(
        goal_robot if goal_robot is not None else (-1, -1), tuple(problem.movables[i].goal for i in placed)
    )
    goal_errors = config_errors(goal_world, goal, "goal")
    if goal_robot is None:
        goal_errors = [e for e in goal_errors if not e.startswith("robot goal")]
    return errors + goal_errors + group_errors(problem)


def group_errors(problem: Problem) -> list[str]:
    """Why the problem's groups of interchangeable movables are not well formed (empty when they are)."""
    errors = []
    for name, members in problem.groups.items():
        first = problem.movables[members[0]]
        for i in members:
            m = problem.movables[i]
            if m.goal is None:
                errors.append(f"movable {m.name!r} of group {name!r} has no goal: a group's goals are a set")
            if (m.shape.cells, m.shape.cof) != (first.shape.cells, first.shape.cof):
                errors.append(f"movables {first.name!r} and {m.name!r} of group {name!r} differ in shape")
    return errors


def at_goal(problem: Problem, config: Config) -> bool:
    """Whether ``config`` is the goal: every movable with a goal at it (a group's members on the group's
    goals, in any order), and the robot at its goal (if it has one). Goal-free movables are ignored."""
    return not misplaced(problem, config) and (
        problem.robot_goal is None or tuple(config.robot) == tuple(problem.robot_goal)
    )


def misplaced(problem: Problem, config: Config) -> list[int]:
    """The movables (indices) not at a goal in ``config``: ungrouped ones off their own goal, and a
    group's members on none of its free goals (as many as the group has goals left uncovered)."""
    out = []
    for i, m in enumerate(problem.movables):
        if m.goal is not None and m.group is None and tuple(config.anchors[i]) != tuple(m.goal):
            out.append(i)
    for members in problem.groups.values():
        open_goals = [tuple(problem.movables[i].goal) for i in members]
        off = []
        for i in members:
            a = tuple(config.anchors[i])
            if a in open_goals:
                open_goals.remove(a)
            else:
                off.append(i)
        out += off
    return sorted(out)


def manhattan(a: Cell, b: Cell) -> int:
    return abs(a[0] - b[0]) + abs(a[1] - b[1])


def shifted(grid: np.ndarray, d: Cell) -> np.ndarray:
    """``out[a] = grid[a + d]`` over an ``(H, W)`` grid, False where ``a + d`` leaves it."""
    h, w = grid.shape
    dr, dc = d
    out = np.zeros_like(grid)
    r0, r1, c0, c1 = max(0, -dr), min(h, h - dr), max(0, -dc), min(w, w - dc)
    if r0 < r1 and c0 < c1:  # an offset as large as the grid leaves nothing
        out[r0:r1, c0:c1] = grid[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
    return out
