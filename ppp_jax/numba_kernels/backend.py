"""The ``numba`` backend: the Backend protocol answered one query at a time by compiled kernels."""

from __future__ import annotations

import functools
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from functools import lru_cache
from typing import NamedTuple, TypeVar

import numpy as np

from .. import reference
from ..backend_base import BackendBase
from ..port_tables import c_path_of_moves, contacts_of_ports, shape_tables, supports_ports
from ..queries import INF, Costs, CPath, PushQuery
from ..world import DIR_LETTERS, Cell, Shape
from . import ports, states

_NOWHERE = np.array([-1, -1], np.int64)
F = TypeVar("F", bound=Callable)

#: A first call still running after this many seconds is compiling its numba kernels: say so once.
NOTICE_AFTER_S = 1.0
NOTICE = "ppp-jax: compiling the numba kernels (first run on this machine only, about 30 s)..."
_noticed = threading.Event()


def announced(fn: F) -> F:
    """``fn`` whose first call, when it runs longer than :data:`NOTICE_AFTER_S` (numba compiling:
    its cache was cold), prints :data:`NOTICE` on stderr, once a process; later calls cost nothing."""
    first = threading.Event()

    @functools.wraps(fn)
    def call(*args, **kwargs):
        if first.is_set() or _noticed.is_set():
            return fn(*args, **kwargs)
        first.set()
        timer = threading.Timer(NOTICE_AFTER_S, _notice)
        timer.daemon = True
        timer.start()
        try:
            return fn(*args, **kwargs)
        finally:
            timer.cancel()

    return call  # type: ignore[return-value]


def _notice() -> None:
    if not _noticed.is_set():
        _noticed.set()
        print(NOTICE, file=sys.stderr, flush=True)


class ShapeArrays(NamedTuple):
    """One shape's kernel inputs (``P`` ports in :attr:`Shape.pusher_offsets` order)."""

    foot: np.ndarray  # (K, 2) int64 footprint offsets
    lut: np.ndarray  # (bh, bw) bool: the footprint over its bounding box
    lo: tuple[int, int]  # the bounding box's top-left offset
    port_off: np.ndarray  # (P, 2) int64 robot offsets of the ports
    port_dir: np.ndarray  # (P,) int64 push directions, 0..3 = u d l r
    walk: np.ndarray | None  # (M, 2) int64 boundary walk; None for footprints that are not disks
    port_walk: np.ndarray | None  # (P,) int64 first walk position of each port cell


@lru_cache(maxsize=256)
def shape_arrays(shape: Shape) -> ShapeArrays:
    foot = np.ascontiguousarray(shape.offsets, dtype=np.int64)
    lo_r, lo_c, hi_r, hi_c = shape.bbox
    lut = np.zeros((hi_r - lo_r + 1, hi_c - lo_c + 1), np.bool_)
    lut[foot[:, 0] - lo_r, foot[:, 1] - lo_c] = True
    port_off = np.array([o for _, o in shape.pusher_offsets], np.int64).reshape(-1, 2)
    port_dir = np.array([DIR_LETTERS.index(d) for d, _ in shape.pusher_offsets], np.int64)
    walk = port_walk = None
    if supports_ports(shape) and len(port_dir) <= ports.MAX_PORTS:  # port sets are uint64 masks
        t = shape_tables(shape)
        walk = np.ascontiguousarray(t.walk[: t.walk_len], dtype=np.int64)
        port_walk = np.ascontiguousarray(t.port_walk[: len(port_dir)], dtype=np.int64)
    return ShapeArrays(foot, lut, (lo_r, lo_c), port_off, port_dir, walk, port_walk)


def _inside(query: PushQuery, cell: Cell | None) -> bool:
    h, w = query.obstacles.shape
    return cell is None or (0 <= cell[0] < h and 0 <= cell[1] < w)


def _cell(cell: Cell | None) -> np.ndarray:
    return _NOWHERE if cell is None else np.array(cell, np.int64)


def _bits(mask: int, n: int) -> list[bool]:
    return [bool((int(mask) >> p) & 1) for p in range(n)]


@announced
def state_map(
    query: PushQuery,
    costs: Costs,
    backward: bool,
    eps: float | None = None,
    stop: tuple[Cell, Cell | None] | None = None,
) -> np.ndarray:
    """``(H, W, H, W) int32`` cost map of ``query`` (see :mod:`ppp_jax.reference`): backward to
    ``(goal, robot_goal)`` or forward from ``(start, robot_start)``; ``eps`` keeps the movable within
    that distance of its start; the search may end once the state ``stop`` is settled (robot None:
    any robot cell)."""
    h, w = query.obstacles.shape
    anchor, robot = (query.goal, query.robot_goal) if backward else (query.start, query.robot_start)
    if not (_inside(query, anchor) and _inside(query, robot)):
        return np.full((h, w, h, w), INF, np.int32)
    arr = shape_arrays(query.shape)
    anchor_ok = ports.valid_anchors(query.obstacles, arr.foot)
    if eps is not None:
        anchor_ok &= reference.within_radius((h, w), query.start, eps)
    stop_anchor, stop_robot = -1, -1
    if stop is not None and _inside(query, stop[0]) and _inside(query, stop[1]):
        stop_anchor = stop[0][0] * w + stop[0][1]
        stop_robot = -1 if stop[1] is None else stop[1][0] * w + stop[1][1]
    cost = states.state_costs(
        query.obstacles,
        arr.lut,
        arr.lo[0],
        arr.lo[1],
        arr.port_off,
        arr.port_dir,
        anchor_ok,
        _cell(anchor),
        _cell(robot),
        backward,
        costs.transit,
        costs.push,
        stop_anchor,
        stop_robot,
    )
    return cost.reshape(h, w, h, w)


#: :func:`c_path`'s bounded searches before the unbounded one: the least cost plus a slack of
#: :data:`FIRST_SLACK` moves, the slack doubled at each next one.
BOUNDED_TRIES = 8
FIRST_SLACK = 8


def c_path_bounds(query: PushQuery, costs: Costs, walk: np.ndarray) -> tuple[int, list[int]]:
    """The least cost of the robot's walk to a cell beside the movable (``walk``:
    :func:`~.states.walk_distances` from its start; INF when none), and the cost bounds
    :func:`c_path` searches within, in turn, ending with -1 (none). A C-path costs at least that walk
    and then the pushes its anchor needs, and the robot's walk to its goal; the search of a bound
    enters only the states that can lie on a path that cheap (the backward search of the whole map
    enters every state cheaper than the path: gigabytes when the robot walks far)."""
    h, w = query.obstacles.shape
    (ar, ac), (gr, gc) = query.start, query.goal
    step = min(costs.transit, costs.push)
    cells = set(query.shape.cells_at(query.start))
    beside = {(r + dr, c + dc) for r, c in cells for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1))} - cells
    near = step * min(
        min((int(walk[r * w + c]) for r, c in beside if 0 <= r < h and 0 <= c < w), default=INF), INF
    )
    least = 0 if query.start == query.goal else near + costs.push * (abs(ar - gr) + abs(ac - gc))
    if query.robot_goal is not None:
        least = max(least, step * int(walk[query.robot_goal[0] * w + query.robot_goal[1]]))
    bounds = []
    if least < INF and near < INF:
        slack = FIRST_SLACK * max(costs.transit, costs.push)
        for _ in range(BOUNDED_TRIES):
            bounds.append(least + slack)
            slack *= 2
    return min(near, INF), [*bounds, -1]


@announced
def c_path(query: PushQuery, costs: Costs) -> CPath | None:
    """PushCPath of one query (``robot_start`` set), equal to :func:`ppp_jax.reference.push_c_path`,
    the search stopped at the start and the descent compiled: no dense map is built."""
    if not all(_inside(query, c) for c in (query.goal, query.robot_goal, query.start, query.robot_start)):
        return None
    h, w = query.obstacles.shape
    arr = shape_arrays(query.shape)
    anchor_ok = ports.valid_anchors(query.obstacles, arr.foot)
    walk = states.walk_distances(query.obstacles, *query.robot_start)
    near, bounds = c_path_bounds(query, costs, walk)
    for bound in bounds:
        total, moves = states.c_path_moves(
            query.obstacles,
            arr.lut,
            arr.lo[0],
            arr.lo[1],
            arr.port_off,
            arr.port_dir,
            anchor_ok,
            _cell(query.goal),
            _cell(query.robot_goal),
            _cell(query.start),
            _cell(query.robot_start),
            costs.transit,
            costs.push,
            np.zeros((h * w, h * w), np.int32),
            bound,
            walk,
            near,
        )
        if total < INF:
            break
    if total >= INF:
        return None
    if moves is None:  # pragma: no cover - a consistent cost map always has a descending move
        raise RuntimeError("cost map is inconsistent: no descending move")
    return c_path_of_moves(query, moves, total)


@announced
def is_pushable(query: PushQuery) -> bool:
    """IsPushable of one query (the robot starts and ends anywhere)."""
    if not (_inside(query, query.start) and _inside(query, query.goal)):
        return False
    arr = shape_arrays(query.shape)
    if query.start == query.goal:
        return bool(ports.valid_anchors(query.obstacles, arr.foot)[query.start])
    if arr.walk is None:  # not a disk: the state-space search, ended at the goal's anchor
        fwd = state_map(
            PushQuery(query.obstacles, query.shape, query.start, query.goal),
            Costs(),
            False,
            stop=(query.goal, None),
        )
        return bool((fwd[query.goal] < INF).any())
    every = np.uint64((1 << len(arr.port_dir)) - 1)
    return bool(
        ports.search(
            query.obstacles,
            arr.foot,
            arr.walk,
            arr.port_off,
            arr.port_dir,
            arr.port_walk,
            _cell(query.start),
            _cell(query.goal),
            every,
            True,
        )
    )


@announced
def reachable_contacts(query: PushQuery) -> tuple[Cell, ...]:
    """PPP's reachable contacts of one query (see :meth:`Backend.reachable_contacts`)."""
    arr = shape_arrays(query.shape)
    if arr.walk is None:
        return tuple(reference.contacts_from_forward(query, state_map(query, Costs(), False)))
    if not (_inside(query, query.start) and _inside(query, query.goal)):
        return ()
    at_goal, robot_ok = ports.goal_contacts(
        query.obstacles,
        arr.foot,
        arr.walk,
        arr.port_off,
        arr.port_dir,
        arr.port_walk,
        _cell(query.start),
        _cell(query.goal),
        _cell(query.robot_start),
        _cell(query.robot_goal),
    )
    return contacts_of_ports(query, _bits(at_goal, len(arr.port_dir)), bool(robot_ok))


class NumbaBackend(BackendBase):
    """Compiled kernels on one core, one query at a time; returns NumPy."""

    name = "numba"

    def is_pushable(self, queries: Sequence[PushQuery]) -> np.ndarray:
        return np.array([is_pushable(q) for q in queries], dtype=bool)

    def reachable_contacts(self, queries: Sequence[PushQuery]) -> list[tuple[Cell, ...]]:
        return [reachable_contacts(q) for q in queries]

    def iter_cost_maps(self, queries: Sequence[PushQuery], costs: Costs = Costs()) -> Iterator[np.ndarray]:
        return (state_map(q, costs, backward=True) for q in queries)

    def forward_maps(self, queries: Sequence[PushQuery], costs: Costs = Costs()) -> list[np.ndarray]:
        return [state_map(q, costs, backward=False) for q in queries]

    def neighbourhoods(
        self, queries: Sequence[PushQuery], eps: float, costs: Costs = Costs()
    ) -> list[dict[Cell, int]]:
        return [
            reference.neighbourhood_from_forward(q, state_map(q, costs, False, eps=eps), eps) for q in queries
        ]

    def _c_paths(self, queries: Sequence[PushQuery], costs: Costs) -> list[CPath | None]:
        return [c_path(q, costs) for q in queries]
