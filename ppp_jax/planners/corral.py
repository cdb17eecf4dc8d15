"""Corral deadlocks for SP^1 problems of one-cell movables (Sokoban's boxes): the sequential
planner's third dead test, beside dead anchors and :func:`~ppp_jax.planners.sequential.frozen`.

A *corral* is a 4-connected region of free cells the robot cannot reach (its empty cells and the
movables standing in it or on its edge). The test takes the region's movables alone (walls only,
every other movable removed) and searches their pushes from the robot's cell, up to
:data:`CORRAL_STATES` states: when that search is exhausted without a state where each of them
stands on one of its goals, the state is dead.

Sound: under single pushes, removing movables never removes a plan (a push of a removed movable
becomes a robot step into a cell that is now free; every other move stays legal), and every plan
ends with each movable on a goal of its own. So any plan from the state, with only the region's
movables kept, is a plan of the small search that reaches its goal; pushes onto dead anchors
(``live``) are left out, as no plan makes them. A search cut at :data:`CORRAL_STATES` proves
nothing (not dead). See docs/planners.md, "Sequential".
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from ..vocab import DIR_VECTORS
from ..world import Cell, Problem

#: The most states one corral search visits before it gives up (proving nothing). 2,000 states of
#: two to four boxes take about 0.1 s on this machine.
CORRAL_STATES = 2_000

#: A memo key: the kept movables, their anchors and the robot's free component (its smallest cell).
Key = tuple[tuple[int, ...], tuple[Cell, ...], Cell]


def applies(problem: Problem) -> bool:
    """Whether the corral test holds for ``problem``: single pushes and only one-cell movables."""
    return problem.pushes == "single" and all(m.shape.cells == ((0, 0),) for m in problem.movables)


@dataclass
class Corrals:
    """The corral test of one problem's states (:func:`applies` must hold), memoized per corral
    (its movables' anchors and the robot's free component among them); counts the searches run."""

    problem: Problem
    #: per movable, the anchors it is not dead on (None: a movable without a goal)
    live: Sequence[np.ndarray | None]
    #: per movable, the anchors it may end on (its goal or its group's goals; empty: anywhere)
    goals: Sequence[tuple[Cell, ...]]
    limit: int = CORRAL_STATES
    searches: int = 0
    memo: dict[Key, bool] = field(default_factory=dict)

    def dead(self, anchors: tuple[Cell, ...], robot: Cell) -> list[int]:
        """The movables of a corral of ``anchors`` (robot at ``robot``) that cannot all reach goals
        (the module docstring); empty when there is none."""
        labels = self.labels(anchors)
        regions, count = ndimage.label(~self.problem.walls & (labels != labels[robot]))
        for k in range(1, count + 1):
            members = [i for i, a in enumerate(anchors) if regions[a] == k]
            empty = int((regions == k).sum()) > len(members)
            if empty and not self.placed(members, [anchors[i] for i in members]) and self.stuck(
                members, anchors, robot
            ):
                return members
        return []

    def placed(self, members: Sequence[int], cells: Sequence[Cell]) -> bool:
        """Whether each of ``members`` stands (at ``cells``) on one of its goals (goal-free: anywhere)."""
        return all(not self.goals[i] or cell in self.goals[i] for i, cell in zip(members, cells, strict=True))

    def stuck(self, members: list[int], anchors: tuple[Cell, ...], robot: Cell) -> bool:
        """Whether the pushes of ``members`` alone from ``anchors`` (robot at ``robot``) put them all
        on goals in no way: the search exhausted below :attr:`limit` states."""
        start = tuple(anchors[i] for i in members)
        key = (tuple(members), start, smallest(self.labels(start), robot))
        verdict = self.memo.get(key)
        if verdict is None:
            self.searches += 1
            verdict = self.memo[key] = self.exhausted(members, start, robot)
        return verdict

    def labels(self, cells: tuple[Cell, ...]) -> np.ndarray:
        """The free components among the walls and movables at ``cells``."""
        grid = self.problem.walls.copy()
        for r, c in cells:
            grid[r, c] = True
        return ndimage.label(~grid)[0]

    def exhausted(self, members: list[int], start: tuple[Cell, ...], robot: Cell) -> bool:
        """The depth-first search behind :meth:`stuck`: True when it ran out of states to visit."""
        h, w = self.problem.walls.shape
        shapes = [self.problem.movables[i].shape for i in members]
        stack: list[tuple[tuple[Cell, ...], Cell]] = [(start, robot)]
        seen: set[tuple[tuple[Cell, ...], Cell]] = set()
        while stack:
            cells, at = stack.pop()
            labels = self.labels(cells)
            own = labels[at]
            key = (cells, smallest(labels, at))
            if key in seen:
                continue
            seen.add(key)
            if len(seen) > self.limit or self.placed(members, cells):
                return False
            for j, (r, c) in enumerate(cells):
                table = self.live[members[j]]
                for letter, (pr, pc) in shapes[j].pusher_offsets:
                    dr, dc = DIR_VECTORS[letter]
                    pusher, to = (r + pr, c + pc), (r + dr, c + dc)
                    if not (0 <= pusher[0] < h and 0 <= pusher[1] < w and 0 <= to[0] < h and 0 <= to[1] < w):
                        continue
                    if labels[pusher] != own or labels[to] == 0 or (table is not None and not table[to]):
                        continue
                    stack.append(((*cells[:j], to, *cells[j + 1 :]), (r, c)))
        return True


def smallest(labels: np.ndarray, cell: Cell) -> Cell:
    """The smallest (row-major) cell of the component of ``labels`` holding ``cell``."""
    first = int(np.argmax(labels.ravel() == labels[cell]))
    return divmod(first, labels.shape[1])
