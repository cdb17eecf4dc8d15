"""Host-side tables that turn a shape and a grid into fixed-size kernel inputs (NumPy only).

The port-graph kernel rests on one planar fact, checked exhaustively against SciPy's labelling in
the tests: for a movable whose footprint is a closed topological disk, two free cells that share an
edge with the footprint at anchor ``a`` are connected in the free space minus the footprint iff no
two obstacle cells that touch the footprint, and belong to one 8-connected obstacle component
(computed once per grid, with the outside of the grid as one obstacle), lie on both sides of them in
the cyclic order of the cells around the footprint's boundary. So the robot's connectivity between
the pushing contacts of every anchor costs a few bit operations per anchor instead of a flood fill.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, NamedTuple

import numpy as np
from scipy import ndimage

from .queries import CPath, PushQuery, Step, contact_cells
from .world import DIR_LETTERS, DIRECTIONS, Cell, Shape

#: Grid sizes are padded up to a multiple of this, so a sweep compiles each kernel once per size.
GRID_QUANTUM = 16
#: Table sizes (footprint cells, boundary walk, ports) are padded up to a power of two, at least this.
MIN_TABLE_SIZE = 4

_CLOCKWISE = {(0, 1): (1, 0), (1, 0): (0, -1), (0, -1): (-1, 0), (-1, 0): (0, 1)}


def boundary_walk(cells: tuple[Cell, ...]) -> tuple[Cell, ...] | None:
    """The cells outside the footprint that touch its boundary, in clockwise order (offsets).

    Walks the boundary edges of the union of the cells' squares; at every convex corner the
    diagonal cell is included. Consecutive repeats are merged; a cell may still appear twice (it
    touches the footprint at two places). None when the boundary is not one simple closed curve
    (disconnected footprint, a hole, or two cells touching only at a corner).
    """
    inside = set(cells)
    edges: dict[Cell, list[tuple[Cell, Cell, Cell]]] = {}
    for r, c in cells:  # directed boundary edges, clockwise on screen (rows grow downwards)
        if (r - 1, c) not in inside:
            edges.setdefault((r, c), []).append(((r, c + 1), (0, 1), (r - 1, c)))
        if (r, c + 1) not in inside:
            edges.setdefault((r, c + 1), []).append(((r + 1, c + 1), (1, 0), (r, c + 1)))
        if (r + 1, c) not in inside:
            edges.setdefault((r + 1, c + 1), []).append(((r + 1, c), (0, -1), (r + 1, c)))
        if (r, c - 1) not in inside:
            edges.setdefault((r + 1, c), []).append(((r, c), (-1, 0), (r, c - 1)))
    if any(len(v) != 1 for v in edges.values()):
        return None
    start = min(edges)
    order: list[tuple[Cell, Cell]] = []
    vertex = start
    for _ in range(len(edges)):
        end, direction, outside = edges[vertex][0]
        order.append((direction, outside))
        vertex = end
        if vertex == start:
            break
    if vertex != start or len(order) != len(edges):
        return None
    walk: list[Cell] = []
    for k, (direction, outside) in enumerate(order):
        walk.append(outside)
        if _CLOCKWISE[direction] == order[(k + 1) % len(order)][0]:  # convex corner
            walk.append((outside[0] + direction[0], outside[1] + direction[1]))
    merged: list[Cell] = []
    for cell in walk:
        if not merged or merged[-1] != cell:
            merged.append(cell)
    while len(merged) > 1 and merged[0] == merged[-1]:
        merged.pop()
    return tuple(merged)


def padded(n: int) -> int:
    """The smallest table size that holds ``n`` entries: a power of two, at least
    :data:`MIN_TABLE_SIZE` (no upper limit: a movable of any number of cells has tables)."""
    return max(MIN_TABLE_SIZE, 1 << (max(n, 1) - 1).bit_length())


def grid_bucket(h: int, w: int) -> tuple[int, int]:
    """The padded grid size of an ``h x w`` grid."""
    q = GRID_QUANTUM
    return (-(-h // q) * q, -(-w // q) * q)


@dataclass(frozen=True, eq=False)
class ShapeTables:
    """Fixed-size arrays describing one shape for the kernels (padding rows are masked off).

    foot ``(K, 2)``, foot_mask ``(K,)``: footprint offsets.
    walk ``(M, 2)``: the boundary walk (its first ``walk_len`` rows).
    port_off ``(P, 2)``, port_dir ``(P,)`` in 0..3 (u d l r), port_mask ``(P,)``: pushing contacts.
    port_walk ``(P,)``: each port cell's first position on the walk.
    port_rank ``(P,)``: each port's rank in walk order (padding ports last); rank_walk ``(P,)``: the
    walk position of each rank (``walk_len`` for padding ports), so ranks cut the walk into pieces.
    slot_port ``(P,)``: the port in each *slot* of the JAX kernels, which hold the ports grouped by
    direction, ``P // 4`` slots per direction (padding ports in the spare slots), so that a push
    run fills each direction's slots alone; port_slot ``(P,)``: its inverse.
    margin: the largest offset magnitude of the walk, ports and footprint, plus one.
    """

    foot: np.ndarray
    foot_mask: np.ndarray
    walk: np.ndarray
    walk_len: int
    port_off: np.ndarray
    port_dir: np.ndarray
    port_mask: np.ndarray
    port_walk: np.ndarray
    port_rank: np.ndarray
    rank_walk: np.ndarray
    slot_port: np.ndarray
    port_slot: np.ndarray
    margin: int

    @property
    def sizes(self) -> tuple[int, int, int]:
        return (len(self.foot), len(self.walk), len(self.port_off))


class PortTables(NamedTuple):
    """One query's inputs of the port-graph kernels (NumPy when packed, JAX arrays inside a kernel;
    a leading batch axis when stacked): the grid and the :class:`ShapeTables` of its movable."""

    obst: Any  # (H, W) bool: walls and frozen movables
    labels: Any  # (H + 2R, W + 2R) int32 obstacle labels, see obstacle_labels (R: the margin)
    foot: Any  # (K, 2) int32 footprint offsets
    foot_mask: Any  # (K,) bool
    walk: Any  # (M, 2) int32 boundary walk
    walk_len: Any  # () int32
    port_off: Any  # (P, 2) int32
    port_mask: Any  # (P,) bool
    port_rank: Any  # (P,) int32 rank of each port in walk order
    rank_walk: Any  # (P,) int32 walk position of each rank
    port_slot: Any  # (P,) int32 slot of each port; port_off, port_mask and port_rank are by slot


@lru_cache(maxsize=256)
def supports_ports(shape: Shape) -> bool:
    """Whether the port-graph kernels apply (the footprint's boundary is one simple curve)."""
    return boundary_walk(shape.cells) is not None


@lru_cache(maxsize=256)
def shape_tables(shape: Shape, sizes: tuple[int, int, int] | None = None) -> ShapeTables:
    """Kernel tables of ``shape``, padded to ``sizes = (K, M, P)`` (default: the smallest fit)."""
    walk = boundary_walk(shape.cells)
    if walk is None:
        raise ValueError("the port-graph kernels need a footprint whose boundary is one simple curve")
    ports = shape.pusher_offsets
    per_dir = max([sum(d == letter for d, _ in ports) for letter in DIR_LETTERS])
    k, m, p = sizes or (padded(len(shape.cells)), padded(len(walk)), padded(max(len(ports), 4 * per_dir)))
    if len(shape.cells) > k or len(walk) > m or len(ports) > p or 4 * per_dir > p:
        raise ValueError("shape does not fit the requested table sizes")
    foot = np.zeros((k, 2), np.int32)
    foot[: len(shape.cells)] = shape.cells
    foot_mask = np.arange(k) < len(shape.cells)
    walk_arr = np.zeros((m, 2), np.int32)
    walk_arr[: len(walk)] = walk
    first = {cell: i for i, cell in reversed(list(enumerate(walk)))}
    port_off = np.zeros((p, 2), np.int32)
    port_dir = np.zeros(p, np.int32)
    port_walk = np.zeros(p, np.int64)
    for i, (letter, off) in enumerate(ports):
        port_off[i] = off
        port_dir[i] = DIR_LETTERS.index(letter)
        port_walk[i] = first[off]
    port_mask = np.arange(p) < len(ports)
    n = len(walk)
    key = np.where(port_mask, port_walk, n)
    order = np.argsort(key, kind="stable")  # ties (one cell, two directions) by port index
    port_rank = np.empty(p, np.int32)
    port_rank[order] = np.arange(p)
    rank_walk = key[order].astype(np.int32)
    spare = iter(range(len(ports), p))
    slot_port = np.empty(p, np.int32)
    for d in range(4):
        mine = [i for i in range(len(ports)) if port_dir[i] == d]
        slot_port[d * (p // 4) : (d + 1) * (p // 4)] = mine + [next(spare) for _ in range(p // 4 - len(mine))]
    port_slot = np.argsort(slot_port).astype(np.int32)
    margin = 1 + int(
        np.abs(np.concatenate([np.asarray(walk), port_off[: len(ports)], foot[: len(shape.cells)]])).max()
    )
    return ShapeTables(
        foot,
        foot_mask,
        walk_arr,
        n,
        port_off,
        port_dir,
        port_mask,
        port_walk,
        port_rank,
        rank_walk,
        slot_port,
        port_slot,
        margin,
    )


#: Structure of :func:`obstacle_labels`: 8-connected within each grid, nothing across the stack.
_PLANAR = np.zeros((3, 3, 3), bool)
_PLANAR[1] = True


def padded_grids(
    grids: Sequence[np.ndarray], height: int, width: int, margin: int = 0, size: int | None = None
) -> np.ndarray:
    """``(S, height + 2 margin, width + 2 margin) bool``: each ``(h, w)`` grid (``h <= height, w <=
    width``) at ``(margin, margin)`` amid walls; ``S = size`` (default ``len(grids)``), the rows past
    ``len(grids)`` all walls."""
    size = len(grids) if size is None else size
    out = np.ones((size, height + 2 * margin, width + 2 * margin), bool)
    for k, grid in enumerate(grids):
        out[k, margin : margin + grid.shape[0], margin : margin + grid.shape[1]] = grid
    return out


def obstacle_labels(
    grids: Sequence[np.ndarray], height: int, width: int, margin: int, size: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The padded grids and obstacle labels of a stack of grids, in one SciPy labelling call.

    Returns ``obst (S, height, width) bool`` (each grid, ``(h, w)`` with ``h <= height, w <=
    width``, padded with walls) and ``labels (S, height + 2 margin, width + 2 margin) int32``: the
    8-connected obstacle components of each padded grid, with everything outside it one obstacle
    component; ``-1`` on free cells. Only equality of labels within one grid counts. ``S = size``
    (default ``len(grids)``); rows past ``len(grids)`` are all walls (padding lanes, never read).
    Host-side: one call labels a whole chunk (tens of microseconds); a JAX labelling loop cost a
    millisecond a grid.
    """
    ring = padded_grids(grids, height, width, margin, size)
    labels = np.ones(ring.shape, np.int32)  # padding rows: one obstacle component (0 below)
    ndimage.label(ring[: len(grids)], structure=_PLANAR, output=labels[: len(grids)])
    labels -= 1
    return ring[:, margin : margin + height, margin : margin + width], labels


#: The fields of :class:`ShapeTables` a kernel reads (those of :class:`PortTables` past the grid),
#: and those stored by slot rather than by port.
KERNEL_FIELDS = (
    "foot",
    "foot_mask",
    "walk",
    "walk_len",
    "port_off",
    "port_mask",
    "port_rank",
    "rank_walk",
    "port_slot",
)
_BY_SLOT = ("port_off", "port_mask", "port_rank")


class TableStack:
    """The kernel tables (:data:`KERNEL_FIELDS`) of every shape met so far at one padded size,
    stacked, so that a chunk's tables cost one fancy index a field instead of a stack of per-shape
    arrays (the table of a new shape is added once)."""

    def __init__(self, sizes: tuple[int, int, int]) -> None:
        self.sizes = sizes
        self._row: dict[Shape, int] = {}
        self._rows: list[dict[str, np.ndarray]] = []
        self._fields: dict[str, np.ndarray] = {}

    def rows(self, shapes: Sequence[Shape]) -> dict[str, np.ndarray]:
        """``{field: (len(shapes), ...) array}``: the shapes' tables, ports by slot."""
        idx = np.array([self._index(s) for s in shapes], np.intp)
        return {name: arr[idx] for name, arr in self._fields.items()}

    def _index(self, shape: Shape) -> int:
        row = self._row.get(shape)
        if row is None:
            t = shape_tables(shape, self.sizes)
            fields = {name: np.asarray(getattr(t, name)) for name in KERNEL_FIELDS}
            fields["walk_len"] = np.int32(t.walk_len)
            for name in _BY_SLOT:
                fields[name] = fields[name][t.slot_port]
            row = self._row[shape] = len(self._rows)
            self._rows.append(fields)
            self._fields = {name: np.stack([r[name] for r in self._rows]) for name in KERNEL_FIELDS}
        return row


@lru_cache(maxsize=64)
def table_stack(sizes: tuple[int, int, int]) -> TableStack:
    """The one :class:`TableStack` of ``sizes``."""
    return TableStack(sizes)


def contacts_of_ports(query: PushQuery, at_goal, robot_ok: bool) -> tuple[Cell, ...]:
    """The reachable contacts of ``query`` from the ports reached at its goal (``at_goal[p]`` truthy
    for port p, in :attr:`Shape.pusher_offsets` order), in the reference's order; with a
    ``robot_goal``, that cell alone when ``robot_ok``."""
    if query.robot_goal is not None:
        return (query.robot_goal,) if robot_ok else ()
    reached = {
        (query.goal[0] + o[0], query.goal[1] + o[1])
        for (_, o), hit in zip(query.shape.pusher_offsets, at_goal, strict=False)
        if hit
    }
    return tuple(c for c in contact_cells(query.shape, query.goal) if c in reached)


def c_path_of_moves(query: PushQuery, moves, total: int) -> CPath:
    """The C-path from ``(robot_start, start)`` of ``moves`` (codes: direction 0..3 = u d l r, plus
    4 for a push), as :func:`ppp_jax.reference.restore` writes it; shared by the compiled backends.
    The states are running sums of the steps (NumPy), only the :class:`Step` records are Python."""
    codes = np.asarray(moves, np.int64).reshape(-1)
    step = np.array([off for _, off in DIRECTIONS], np.int64)[codes & 3]  # (n, 2)
    robot = (np.asarray(query.robot_start, np.int64) + np.cumsum(step, axis=0)).tolist()
    anchor = (np.asarray(query.start, np.int64) + np.cumsum(step * (codes[:, None] >= 4), axis=0)).tolist()
    letters = [letter for letter, _ in DIRECTIONS] + [letter.upper() for letter, _ in DIRECTIONS]
    steps = tuple(
        Step(letters[code], (a[0], a[1]), (r[0], r[1]))
        for code, a, r in zip(codes.tolist(), anchor, robot, strict=True)
    )
    return CPath(query.start, query.robot_start, steps, int(total))
