"""Random rooms-and-corridors workspaces, the maze-like maps of the paper's experiments."""

from __future__ import annotations

import numpy as np


def rooms_and_corridors(
    rng: np.random.Generator,
    height: int = 32,
    width: int = 32,
    rooms: tuple[int, int] = (3, 3),
    room_size: tuple[int, int] = (4, 8),
    corridor_width: int = 2,
    extra_doors: float = 0.25,
) -> np.ndarray:
    """``(height, width)`` bool walls: a lattice of rectangular rooms joined by straight corridors.

    Rooms sit one per lattice cell at a random size in ``room_size`` (clamped to fit); a random
    spanning tree of lattice neighbours is joined by L-shaped corridors ``corridor_width`` wide,
    plus each remaining neighbour pair with probability ``extra_doors`` (loops). Border is wall.
    """
    walls = np.ones((height, width), dtype=bool)
    ry, rx = rooms
    ch, cw = (height - 2) // ry, (width - 2) // rx
    boxes = {}
    for i in range(ry):
        for j in range(rx):
            hmax, wmax = max(2, min(room_size[1], ch - 2)), max(2, min(room_size[1], cw - 2))
            rh = int(rng.integers(min(room_size[0], hmax), hmax + 1))
            rw = int(rng.integers(min(room_size[0], wmax), wmax + 1))
            top = 1 + i * ch + int(rng.integers(0, max(1, ch - rh)))
            left = 1 + j * cw + int(rng.integers(0, max(1, cw - rw)))
            walls[top : top + rh, left : left + rw] = False
            boxes[(i, j)] = (top, left, rh, rw)
    for a, b in _doors(rng, ry, rx, extra_doors):
        _corridor(walls, _centre(boxes[a]), _centre(boxes[b]), corridor_width)
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    return walls


def _centre(box: tuple[int, int, int, int]) -> tuple[int, int]:
    top, left, rh, rw = box
    return top + rh // 2, left + rw // 2


def _doors(rng: np.random.Generator, ry: int, rx: int, extra: float) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """A random spanning tree of the room lattice (randomized DFS) plus extra edges."""
    pairs = [((i, j), (i + di, j + dj)) for i in range(ry) for j in range(rx)
             for di, dj in ((0, 1), (1, 0)) if i + di < ry and j + dj < rx]
    seen = {(0, 0)}
    stack = [(0, 0)]
    tree = []
    while stack:
        cur = stack[-1]
        options = [p for p in pairs if cur in p and (p[0] if p[1] == cur else p[1]) not in seen]
        if not options:
            stack.pop()
            continue
        pick = options[int(rng.integers(len(options)))]
        nxt = pick[0] if pick[1] == cur else pick[1]
        seen.add(nxt)
        stack.append(nxt)
        tree.append(pick)
    rest = [p for p in pairs if p not in tree and rng.random() < extra]
    return tree + rest


def _corridor(walls: np.ndarray, a: tuple[int, int], b: tuple[int, int], width: int) -> None:
    """Carve an L-shaped corridor ``width`` wide from ``a`` to ``b`` (horizontal leg first)."""
    (r0, c0), (r1, c1) = a, b
    lo, hi = min(c0, c1), max(c0, c1)
    walls[r0 : r0 + width, lo : hi + width] = False
    lo, hi = min(r0, r1), max(r0, r1)
    walls[lo : hi + width, c1 : c1 + width] = False
