"""Witnesses of IsPushable (issue 26): a concrete one-movable pushing plan found on the host, in Python.

A :class:`Witness` of ``(shape, start, goal)`` is a LURD plan of one movable, from the robot at its
first cell (IsPushable lets the robot start anywhere) to the movable at ``goal``, with every cell
that the movable or the robot covers along it (``swept``). It proves IsPushable "yes" in every grid
whose obstacles avoid ``swept``: the same moves are valid there. Nothing here proves "no": a search
that finds no witness says nothing, and the backend is asked.

The search (:func:`find_witness`) is a weighted A* over composite states ``(anchor, robot cell)``
with the robot kept within :data:`BAND` cells of the movable's bounding box (a transit that needs a
longer detour is not found): it is incomplete on purpose, bounded (:data:`MAX_EXPANSIONS`) and only
tried for goals within :data:`REACH` cells of the start. A step costs 1 plus :data:`PENALTY` per
mark of ``penalty`` on a cell it enters (the cells of the other movables' starts and goals), so a
witness goes around the other movables where it can and settles the pair tests against them.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from ..vocab import DIRECTIONS, Cell
from ..world import Shape

#: How far (Chebyshev, cells) from the movable's bounding box the robot may walk in a witness.
BAND = 2
#: The most states one witness search expands before it gives up (no witness: the backend decides).
MAX_EXPANSIONS = 4000
#: No search for a goal farther than this (Manhattan, anchor to anchor, in cells): its heuristic knows
#: no walls, so a goal in another room costs the whole expansion budget for few witnesses (at 9-40
#: cells on 128x128 maps: 27 ms a search, one in four failing), where one IsPushable query costs 1-3 ms.
REACH = 12
#: With a distance heuristic (:class:`Distances`), a far goal's search expands at most this many
#: states per cell of its Manhattan distance (and at least :data:`MAX_EXPANSIONS`).
FAR_EXPANSIONS = 200
#: The A* weight on the heuristic (pushes left, Manhattan): above 1 the search goes straight for the
#: goal (any witness will do; it need not be the shortest).
WEIGHT = 1.5
#: What a step pays per cell it enters that the caller's ``penalty`` marks (another movable's cells).
PENALTY = 8
#: The padding around the grid (walls), so a neighbour index never leaves the flat arrays.
PAD = 2


@dataclass(frozen=True, eq=False)
class Witness:
    """A pushing plan of one movable: ``moves`` (LURD) from the robot at ``robot_start`` and the
    movable at its start to the movable at its goal; ``swept``: the flat indices (``row * W + col``,
    sorted, int64) of every cell the movable or the robot covers on the way, start and end included."""

    robot_start: Cell
    moves: str
    swept: np.ndarray

    @cached_property
    def cells(self) -> frozenset[int]:
        """:attr:`swept` as a set."""
        return frozenset(self.swept.tolist())

    def avoids(self, obstacles: np.ndarray) -> bool:
        """Whether the plan is valid amid ``obstacles`` ``(H, W)``: none of them on a swept cell."""
        return not obstacles.reshape(-1)[self.swept].any()


@dataclass(frozen=True)
class _Tables:
    """One shape's flat offsets in a padded grid of width ``wp``."""

    foot: tuple[int, ...]  # footprint cells
    foot_set: frozenset[int]
    pushes: dict[int, tuple[tuple[int, str], ...]]  # robot offset -> (step, letter) of each push there
    ports: tuple[int, ...]  # robot offsets of the pushing contacts, each once
    box: tuple[int, int, int, int]  # bounding box (min_row, min_col, max_row, max_col)


@lru_cache(maxsize=512)
def _tables(shape: Shape, wp: int) -> _Tables:
    foot = tuple(dr * wp + dc for dr, dc in shape.cells)
    steps = {letter: dr * wp + dc for letter, (dr, dc) in DIRECTIONS}
    pushes: dict[int, list[tuple[int, str]]] = {}
    for letter, (dr, dc) in shape.pusher_offsets:
        pushes.setdefault(dr * wp + dc, []).append((steps[letter], letter.upper()))
    return _Tables(
        foot,
        frozenset(foot),
        {k: tuple(v) for k, v in pushes.items()},
        tuple(dict.fromkeys(dr * wp + dc for _, (dr, dc) in shape.pusher_offsets)),
        shape.bbox,
    )


def padded_free(walls: np.ndarray) -> bytes:
    """The free cells of ``walls`` ``(H, W)`` as one byte a cell (1 free), :data:`PAD` wall cells around
    it, row-major (width ``W + 2 * PAD``): what :func:`find_witness` reads."""
    h, w = walls.shape
    free = np.zeros((h + 2 * PAD, w + 2 * PAD), np.uint8)
    free[PAD:-PAD, PAD:-PAD] = ~np.asarray(walls, bool)
    return free.tobytes()


def padded_penalty(mask: np.ndarray) -> bytes:
    """A bool ``(H, W)`` mask of the cells a witness should avoid, padded as :func:`padded_free`."""
    h, w = mask.shape
    pen = np.zeros((h + 2 * PAD, w + 2 * PAD), np.uint8)
    pen[PAD:-PAD, PAD:-PAD] = np.asarray(mask, bool)
    return pen.tobytes()


class Distances:
    """Walking distances on the free cells of one grid (4-connected, walls only), to any goal cell:
    a lower bound on the pushes that bring an anchor there (a push moves the anchor one cell, onto a
    free cell), the heuristic of a witness for a far goal (:func:`find_witness`)."""

    def __init__(self, walls: np.ndarray) -> None:
        from scipy import sparse

        h, w = walls.shape
        self.shape = (h, w)
        free = ~np.asarray(walls, bool)
        index = np.full((h, w), -1, np.int64)
        index[free] = np.arange(int(free.sum()))
        src, dst = [], []
        for a, b in ((index[:, :-1], index[:, 1:]), (index[:-1, :], index[1:, :])):
            both = (a >= 0) & (b >= 0)
            src += [a[both], b[both]]
            dst += [b[both], a[both]]
        src_all, dst_all = np.concatenate(src), np.concatenate(dst)
        n = int(free.sum())
        self.index = index
        self.graph = sparse.csr_matrix((np.ones(len(src_all)), (src_all, dst_all)), shape=(n, n))

    def to(self, goal: Cell) -> list[float] | None:
        """Per cell of the padded grid (:func:`padded_free`'s layout): its walking distance to
        ``goal`` (``inf`` where none, and on walls); None when ``goal`` is not a free cell."""
        from scipy.sparse import csgraph

        h, w = self.shape
        if not (0 <= goal[0] < h and 0 <= goal[1] < w) or self.index[goal] < 0:
            return None
        dist = csgraph.shortest_path(self.graph, indices=int(self.index[goal]), unweighted=True)
        out = np.full((h + 2 * PAD, w + 2 * PAD), np.inf)
        inner = out[PAD:-PAD, PAD:-PAD]
        inner[self.index >= 0] = dist
        return out.ravel().tolist()


def find_witness(
    walls: np.ndarray,
    shape: Shape,
    start: Cell,
    goal: Cell,
    penalty: np.ndarray | None = None,
    free: bytes | None = None,
    pen: bytes | None = None,
    distances: list[float] | None = None,
) -> Witness | None:
    """A :class:`Witness` that ``shape`` can be pushed from anchor ``start`` to ``goal`` amid ``walls``
    ``(H, W)`` (the robot anywhere), going around the cells of ``penalty`` ``(H, W)`` bool where it
    can; None when the bounded search finds none (which proves nothing). ``free`` and ``pen``: the
    same grids already padded (:func:`padded_free`, :func:`padded_penalty`), to share them.
    ``distances`` (:meth:`Distances.to` the goal): the heuristic, which lets it search for a goal
    farther than :data:`REACH` (with :data:`FAR_EXPANSIONS` states a cell of distance); without it,
    the Manhattan distance, and no search for such a goal."""
    h, w = walls.shape
    wp = w + 2 * PAD
    if free is None:
        free = padded_free(walls)
    if pen is None and penalty is not None:
        pen = padded_penalty(penalty)
    gap = abs(start[0] - goal[0]) + abs(start[1] - goal[1])
    if gap > REACH and distances is None:
        return None
    budget = max(MAX_EXPANSIONS, FAR_EXPANSIONS * gap) if distances is not None else MAX_EXPANSIONS
    t = _tables(shape, wp)
    foot, foot_set = t.foot, t.foot_set
    lo_r, lo_c, hi_r, hi_c = t.box

    def at(cell: Cell) -> int:
        return (cell[0] + PAD) * wp + cell[1] + PAD

    def valid(a: int) -> bool:
        return all(free[a + o] for o in foot)

    def real(flat: int) -> int:
        r, c = divmod(flat, wp)
        return (r - PAD) * w + c - PAD

    if not (0 <= start[0] < h and 0 <= start[1] < w and 0 <= goal[0] < h and 0 <= goal[1] < w):
        return None
    a0, g = at(start), at(goal)
    if not valid(a0):
        return None
    if a0 == g:
        return Witness(start, "", np.array(sorted(real(a0 + o) for o in foot), np.int64))
    if not valid(g):
        return None
    gr, gc = divmod(g, wp)
    n = len(free)
    steps = [(s, letter) for letter, s in ((ltr, dr * wp + dc) for ltr, (dr, dc) in DIRECTIONS)]
    cost_of = (lambda cells: 0) if pen is None else (lambda cells: PENALTY * sum(pen[c] for c in cells))

    def h_cost(a: int) -> float:
        if distances is not None:
            return WEIGHT * distances[a]
        r, c = divmod(a, wp)
        return WEIGHT * (abs(r - gr) + abs(c - gc))

    best: dict[int, int] = {}
    parent: dict[int, tuple[int, str] | None] = {}
    heap: list[tuple[float, int, int]] = []
    hs = h_cost(a0)
    for off in t.ports:
        r = a0 + off
        if free[r]:
            key = a0 * n + r
            g0 = cost_of((r,))
            if key not in best or g0 < best[key]:
                best[key], parent[key] = g0, None
                heapq.heappush(heap, (g0 + hs, g0, key))
    expanded = 0
    band_cache: dict[int, tuple[int, int, int, int]] = {}
    while heap:
        f, gk, key = heapq.heappop(heap)
        if gk > best[key]:
            continue
        a, r = divmod(key, n)
        if a == g:
            return _witness(key, parent, n, foot, real, wp, w)
        expanded += 1
        if expanded > budget:
            return None
        box = band_cache.get(a)
        if box is None:
            ar, ac = divmod(a, wp)
            box = band_cache[a] = (ar + lo_r - BAND, ar + hi_r + BAND, ac + lo_c - BAND, ac + hi_c + BAND)
        for s, letter in steps:  # transit: the robot steps, within the band
            r2 = r + s
            if not free[r2] or (r2 - a) in foot_set:
                continue
            rr, rc = divmod(r2, wp)
            if not (box[0] <= rr <= box[1] and box[2] <= rc <= box[3]):
                continue
            k2 = a * n + r2
            g2 = gk + 1 + (PENALTY * pen[r2] if pen is not None else 0)
            if g2 < best.get(k2, 1 << 60):
                best[k2], parent[k2] = g2, (key, letter)
                heapq.heappush(heap, (g2 + f - gk, g2, k2))
        for s, letter in t.pushes.get(r - a, ()):  # push: both step
            a2 = a + s
            if not valid(a2):
                continue
            k2 = a2 * n + r + s
            g2 = gk + 1 + cost_of([a2 + o for o in foot])
            if g2 < best.get(k2, 1 << 60):
                best[k2], parent[k2] = g2, (key, letter)
                heapq.heappush(heap, (g2 + h_cost(a2), g2, k2))
    return None


def _witness(key: int, parent: dict, n: int, foot: tuple[int, ...], real, wp: int, w: int) -> Witness:
    """The :class:`Witness` ending at state ``key``, read back through ``parent``."""
    letters, cells = [], set()
    while True:
        a, r = divmod(key, n)
        cells.add(real(r))
        cells.update(real(a + o) for o in foot)
        step = parent[key]
        if step is None:
            break
        key, letter = step
        letters.append(letter)
    rr, rc = divmod(r, wp)
    return Witness((rr - PAD, rc - PAD), "".join(reversed(letters)), np.array(sorted(cells), np.int64))
