"""Corral deadlocks for SP^1 problems of one-cell movables (Sokoban's boxes): the sequential
planner's third dead test, beside dead anchors and :func:`~ppp_jax.planners.sequential.frozen`.

A *corral* is a 4-connected region of free cells the robot cannot reach (its empty cells and the
movables standing in it or on its edge). The test looks at a corral with an empty cell, a movable
off its goals, and no push the robot can make from its reach that moves one of its movables into
that reach (closed: Sokoban's I-corral; the others are left alone, only to save time). It takes the
corral's movables alone (walls only, every other movable removed) and searches their pushes from
the robot's cell, up to :data:`CORRAL_STATES` states: when that search is exhausted without a
state where each of them stands on one of its goals, the state is dead.

Sound: under single pushes, removing movables never removes a plan (a push of a removed movable
becomes a robot step into a cell that is now free; every other move stays legal), and every plan
ends with each movable on a goal of its own. So any plan from the state, with only the corral's
movables kept, is a path of the small search to its goal; pushes onto dead anchors (``live``) are
left out, as no plan makes them. A search cut at :data:`CORRAL_STATES`, or one that pushes a movable
out of the corral (taken as a way out, to keep the searches short), proves nothing (not dead). See
docs/planners.md, "Sequential".
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from ..vocab import DIR_VECTORS
from ..world import Cell, Problem, Shape

#: The most states one corral search pops before it gives up (proving nothing). Measured on the
#: hard 10x10 and 12x12 levels (benchmarks/hard.py) and tests/fixtures/hard: the dead corrals took
#: 1-22 states, the searches that found a way out 5-92, and those cut at a cap of 2,000 cost about
#: 0.3 s each, most of the test's time; 128 keeps every dead one found there.
CORRAL_STATES = 128

#: 4-connectivity, built once (``ndimage.label`` would build it at every call).
_CROSS = ndimage.generate_binary_structure(2, 1)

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
        reach = labels == labels[robot]
        regions, count = ndimage.label(~self.problem.walls & ~reach, structure=_CROSS)
        for k in range(1, count + 1):
            inside = regions == k
            members = [i for i, a in enumerate(anchors) if inside[a]]
            cells = tuple(anchors[i] for i in members)
            if (
                int(inside.sum()) > len(members)  # an empty cell: a corral, not a row of boxes
                and not self.placed(members, cells)
                and self.closed(members, cells, reach)
                and self.stuck(members, cells, robot, inside)
            ):
                return members
        return []

    def closed(self, members: Sequence[int], cells: Sequence[Cell], reach: np.ndarray) -> bool:
        """Whether no push the robot can make from ``reach`` moves one of ``members`` (at ``cells``)
        into ``reach`` (Sokoban's I-corral: the robot can only push them into the corral; only
        then is the search worth its cost, the test is sound either way)."""
        return not any(
            reach[pusher] and reach[to]
            for i, cell in zip(members, cells, strict=True)
            for pusher, to in pushes(self.problem.movables[i].shape, cell, reach.shape)
        )

    def placed(self, members: Sequence[int], cells: Sequence[Cell]) -> bool:
        """Whether each of ``members`` stands (at ``cells``) on one of its goals (goal-free: anywhere)."""
        return all(not self.goals[i] or cell in self.goals[i] for i, cell in zip(members, cells, strict=True))

    def stuck(self, members: list[int], cells: tuple[Cell, ...], robot: Cell, inside: np.ndarray) -> bool:
        """Whether the pushes of ``members`` alone from ``cells`` (robot at ``robot``) put them all
        on goals in no way and never push one out of the corral ``inside`` (a box that leaves it is
        taken as a way out: proving nothing is always sound): the search exhausted below
        :attr:`limit` states."""
        key = (tuple(members), cells, smallest(self.labels(cells), robot))
        verdict = self.memo.get(key)
        if verdict is None:
            self.searches += 1
            verdict = self.memo[key] = self.exhausted(members, cells, robot, inside)
        return verdict

    def labels(self, cells: tuple[Cell, ...]) -> np.ndarray:
        """The free components among the walls and movables at ``cells``."""
        grid = self.problem.walls.copy()
        for r, c in cells:
            grid[r, c] = True
        return ndimage.label(~grid, structure=_CROSS)[0]

    def exhausted(self, members: list[int], start: tuple[Cell, ...], robot: Cell, inside: np.ndarray) -> bool:
        """The depth-first search behind :meth:`stuck`: True when it ran out of states to visit
        within :attr:`limit` pops."""
        shapes = [self.problem.movables[i].shape for i in members]
        stack: list[tuple[tuple[Cell, ...], Cell]] = [(start, robot)]
        seen: set[tuple[tuple[Cell, ...], Cell]] = set()
        for _ in range(self.limit):
            if not stack:
                return True
            cells, at = stack.pop()
            labels = self.labels(cells)
            own = labels[at]
            key = (cells, smallest(labels, at))
            if key in seen:
                continue
            seen.add(key)
            if self.placed(members, cells) or not all(inside[a] for a in cells):
                return False
            for j, cell in enumerate(cells):
                table = self.live[members[j]]
                for pusher, to in pushes(shapes[j], cell, labels.shape):
                    if labels[pusher] == own and labels[to] and (table is None or table[to]):
                        stack.append(((*cells[:j], to, *cells[j + 1 :]), cell))
        return not stack  # states left: cut at the limit, proving nothing


def smallest(labels: np.ndarray, cell: Cell) -> Cell:
    """The smallest (row-major) cell of the component of ``labels`` holding ``cell``."""
    first = int(np.argmax(labels.ravel() == labels[cell]))
    return divmod(first, labels.shape[1])


def pushes(shape: Shape, cell: Cell, size: tuple[int, int]) -> Iterator[tuple[Cell, Cell]]:
    """``(pusher cell, cell pushed to)`` of each push of the one-cell ``shape`` at ``cell``, both in a grid of ``size``."""
    h, w = size
    r, c = cell
    for letter, (pr, pc) in shape.pusher_offsets:
        dr, dc = DIR_VECTORS[letter]
        pusher, to = (r + pr, c + pc), (r + dr, c + dc)
        if 0 <= pusher[0] < h and 0 <= pusher[1] < w and 0 <= to[0] < h and 0 <= to[1] < w:
            yield pusher, to
