"""One-movable sub-problems, the currency between planners and backends.

A :class:`PushQuery` is PPP's ``(R, I, M, q_0, q_G)``: the obstacle grid ``I`` (walls plus frozen
movables), one movable's shape, its start and goal anchors, and optionally where the robot starts
and must end. Costs are integers so that every backend computes exactly the same numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .vocab import INF
from .world import Cell, Shape

__all__ = ["INF", "MAX_COST", "CPath", "Costs", "PushQuery", "Step", "contact_cells"]

#: The largest cost of one step. The JAX cost-map kernel (:mod:`ppp_jax.kernels.costmap`) runs one
#: Dial layer per unit of cost, carries a ring of ``max(transit, push)`` planes and writes costs as
#: 16 bit planes (it stops at cost 65520): at most 16 a step keeps its ring and its run time small
#: (``--push-cost 100000`` ran for minutes) and a shortest path of up to 4095 steps in range; the
#: reference's int32 maps (INF = 2**30) cannot overflow either. Checked where costs enter.
MAX_COST = 16


@dataclass(frozen=True)
class Costs:
    """Integer edge costs of the composite graph: a transit step and a pushing step, each in
    ``1..MAX_COST``."""

    transit: int = 1
    push: int = 1

    def __post_init__(self) -> None:
        for name in ("transit", "push"):
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, int | np.integer)
                or not 1 <= value <= MAX_COST
            ):
                raise ValueError(f"the {name} cost must be an integer from 1 to {MAX_COST}, got {value!r}")


@dataclass(frozen=True, eq=False)
class PushQuery:
    """Push ``shape`` from anchor ``start`` to anchor ``goal`` amid ``obstacles``.

    ``obstacles``: ``(H, W)`` bool, True where a wall or a frozen movable stands.
    ``robot_start``: the robot's cell, or None for "anywhere" (IsPushable's reading).
    ``robot_goal``: where the robot must end, or None for anywhere.
    """

    obstacles: np.ndarray
    shape: Shape
    start: Cell
    goal: Cell
    robot_start: Cell | None = None
    robot_goal: Cell | None = None

    def __init__(
        self,
        obstacles: np.ndarray,
        shape: Shape,
        start: Cell,
        goal: Cell,
        robot_start: Cell | None = None,
        robot_goal: Cell | None = None,
    ) -> None:
        # Written out (the dataclass's own __init__ plus a __post_init__ cost twice as much): queries
        # are made tens of thousands of times a run. A grid that is already a private read-only bool
        # array (FREEZE's and paint's, another query's as ``dataclasses.replace`` passes it) is
        # shared, not copied.
        if not _frozen_grid(obstacles):
            obstacles = np.array(obstacles, dtype=bool)
            obstacles.setflags(write=False)
        self.__dict__.update(
            obstacles=obstacles,
            shape=shape,
            start=_int_cell(start),
            goal=_int_cell(goal),
            robot_start=None if robot_start is None else _int_cell(robot_start),
            robot_goal=None if robot_goal is None else _int_cell(robot_goal),
        )


def _frozen_grid(grid: object) -> bool:
    """Whether ``grid`` is a bool ndarray that owns its read-only data (nobody can change it)."""
    return (
        type(grid) is np.ndarray and grid.dtype == np.bool_ and grid.base is None and not grid.flags.writeable
    )


def _int_cell(cell) -> Cell:
    """``cell`` as a pair of Python ints (most cells come as one already)."""
    if type(cell) is tuple and len(cell) == 2 and type(cell[0]) is int and type(cell[1]) is int:
        return cell
    return (int(cell[0]), int(cell[1]))


def contact_cells(shape: Shape, anchor: Cell) -> tuple[Cell, ...]:
    """The robot cells in pushing contact with ``shape`` at ``anchor`` (PPP's All-Contacts).

    In the order of :attr:`Shape.pusher_offsets` (direction u, d, l, r, then row-major), each cell
    once. These are the configurations the robot can be in right after a push ends at ``anchor``.
    """
    ar, ac = anchor
    return tuple((ar + dr, ac + dc) for dr, dc in shape.contact_offsets)


@dataclass(frozen=True)
class Step:
    """One move of a C-path: the LURD letter and the composite state it leads to."""

    letter: str
    anchor: Cell
    robot: Cell


@dataclass(frozen=True)
class CPath:
    """A pushing C-path of one movable: the moves from ``(robot_start, start)`` and their cost."""

    start: Cell
    robot_start: Cell
    steps: tuple[Step, ...]
    cost: int

    @property
    def moves(self) -> str:
        return "".join(s.letter for s in self.steps)

    @property
    def end(self) -> tuple[Cell, Cell]:
        """``(anchor, robot)`` after the last move."""
        if not self.steps:
            return self.start, self.robot_start
        return self.steps[-1].anchor, self.steps[-1].robot
