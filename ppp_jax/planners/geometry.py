"""Grid facts the planners read without a backend: distances from the robot, its free space, contacts.

These are cheap NumPy/SciPy computations on one composite configuration; every one-movable search
question goes to the backend instead.
"""

from __future__ import annotations

from collections import deque
from functools import lru_cache

import numpy as np
from scipy import ndimage

from ..queries import contact_cells
from ..vocab import DIRECTIONS, INF
from ..world import Cell, Config, Problem, Shape, freeze


def others(problem: Problem, index: int) -> list[int]:
    """The indices of every movable but ``index``."""
    return [j for j in range(len(problem.movables)) if j != index]


def robot_distance(problem: Problem, config: Config, index: int) -> int:
    """Manhattan distance from the robot's cell to the nearest footprint cell of movable ``index``
    (plain Python: a footprint has a few cells, and NumPy's per-call cost dominated)."""
    (ar, ac), (rr, rc) = config.anchors[index], config.robot
    return int(min(abs(ar + dr - rr) + abs(ac + dc - rc) for dr, dc in problem.movables[index].shape.cells))


def by_distance(problem: Problem, config: Config, indices) -> list[int]:
    """``indices`` sorted by :func:`robot_distance`, closest first, ties by problem order."""
    return sorted(indices, key=lambda i: (robot_distance(problem, config, i), i))


def free_contacts(obstacles: np.ndarray, shape: Shape, anchor: Cell) -> tuple[Cell, ...]:
    """The contact cells of ``shape`` at ``anchor`` that lie in the grid on cells free of ``obstacles``."""
    h, w = obstacles.shape
    return tuple(
        (r, c) for r, c in contact_cells(shape, anchor) if 0 <= r < h and 0 <= c < w and not obstacles[r, c]
    )


def reachable_movables(problem: Problem, config: Config) -> list[int]:
    """PPP's Reachable(): the movables with a contact cell in the robot's free-space component.

    The free space is the grid minus the walls and every movable at ``config`` (4-connected).
    """
    obstacles = freeze(problem, config, range(len(problem.movables)))
    labels, _ = ndimage.label(~obstacles)
    own = labels[config.robot]
    out = []
    for i, m in enumerate(problem.movables):
        if any(labels[cell] == own for cell in free_contacts(obstacles, m.shape, config.anchors[i])):
            out.append(i)
    return out


def walk_tree(obstacles: np.ndarray, start: Cell) -> tuple[np.ndarray, dict[Cell, tuple[Cell, str]]]:
    """Breadth-first transit steps of the robot from ``start`` among ``obstacles``: ``(H, W)`` int64
    step counts (INF where it cannot go) and each reached cell's parent and step letter (directions
    in their canonical order, so the walks are deterministic)."""
    h, w = obstacles.shape
    dist = np.full((h, w), INF, dtype=np.int64)
    dist[start] = 0
    parent: dict[Cell, tuple[Cell, str]] = {}
    queue = deque([start])
    while queue:
        r, c = queue.popleft()
        for letter, (dr, dc) in DIRECTIONS:
            nxt = (r + dr, c + dc)
            if 0 <= nxt[0] < h and 0 <= nxt[1] < w and not obstacles[nxt] and dist[nxt] >= INF:
                dist[nxt] = dist[r, c] + 1
                parent[nxt] = ((r, c), letter)
                queue.append(nxt)
    return dist, parent


def walk(obstacles: np.ndarray, start: Cell, goal: Cell) -> str:
    """A shortest transit walk (lowercase LURD) from ``start`` to ``goal``; ValueError when there is none."""
    _, parent = walk_tree(obstacles, start)
    steps, cell = [], goal
    while cell != start:
        if cell not in parent:
            raise ValueError(f"no walk from {list(start)} to {list(goal)}")
        cell, letter = parent[cell]
        steps.append(letter)
    return "".join(reversed(steps))


def component_ids(obstacles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The 4-connected components of the free cells of ``obstacles`` ``(H, W)``: their ``(H, W)``
    labels (0 on obstacles) and, per label, the flat index of its first cell (row-major); read-only.

    Memoized by the grid's content: Plan() asks for the same few grids again and again (2,115
    distinct among 29,731 calls in a paper_tables slice at n = 10), and labelling was a fifth of
    its time."""
    return _component_ids(np.packbits(obstacles).tobytes(), obstacles.shape)


@lru_cache(maxsize=4096)  # at most about 64 MiB of labels at 64x64
def _component_ids(packed: bytes, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    obstacles = (
        np.unpackbits(np.frombuffer(packed, np.uint8), count=shape[0] * shape[1]).reshape(shape).astype(bool)
    )
    labels, _ = ndimage.label(~obstacles)
    _, first = np.unique(labels.ravel(), return_index=True)
    labels.setflags(write=False)
    first.setflags(write=False)
    return labels, first
