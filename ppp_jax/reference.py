"""The reference backend: PPP's basic planner (Section IV) on an explicit graph, NumPy + SciPy.

For one movable, the composite space ``CS_R x CS_M`` is built as an explicit sparse graph with
vectorized NumPy (one node per valid ``(anchor, robot cell)``) and searched with
``scipy.sparse.csgraph``. It is the ground truth that the JAX kernels must match exactly.

Cost maps are dense int32 arrays of shape ``(H, W, H, W)`` indexed
``[anchor_row, anchor_col, robot_row, robot_col]``, with :data:`~ppp_jax.queries.INF` where a state
is invalid or cannot reach (backward) / be reached (forward).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from .queries import INF, Costs, CPath, PushQuery, Step, contact_cells
from .simulate import InvalidMove, apply_move
from .world import DIR_LETTERS, DIRECTIONS, Cell, Config, Movable, Problem, Shape


def valid_anchors(obstacles: np.ndarray, shape: Shape) -> np.ndarray:
    """``(H, W)`` bool: anchors (inside the grid) where the footprint lies on free in-grid cells."""
    h, w = obstacles.shape
    free = ~np.asarray(obstacles, dtype=bool)
    ok = np.ones((h, w), dtype=bool)
    for dr, dc in shape.cells:
        shifted = np.zeros((h, w), dtype=bool)
        r0, r1 = max(0, -dr), min(h, h - dr)
        c0, c1 = max(0, -dc), min(w, w - dc)
        if r0 < r1 and c0 < c1:
            shifted[r0:r1, c0:c1] = free[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
        ok &= shifted
    return ok


@dataclass(frozen=True, eq=False)
class CompositeGraph:
    """The explicit composite graph of one movable amid fixed obstacles.

    ``sid[k, r, c]`` is the node of the movable at ``anchors[k]`` with the robot at ``(r, c)``, or -1.
    """

    obstacles: np.ndarray
    shape: Shape
    costs: Costs
    within: tuple[Cell, float] | None = None  # keep only anchors within this (centre, radius)

    @cached_property
    def anchors(self) -> np.ndarray:
        """``(Na, 2)`` valid anchors in row-major order."""
        ok = valid_anchors(self.obstacles, self.shape)
        if self.within is not None:
            ok &= within_radius(ok.shape, *self.within)
        return np.argwhere(ok)

    @cached_property
    def anchor_index(self) -> np.ndarray:
        """``(H, W)`` int: index into :attr:`anchors`, or -1."""
        index = np.full(self.obstacles.shape, -1, dtype=np.int64)
        index[self.anchors[:, 0], self.anchors[:, 1]] = np.arange(len(self.anchors))
        return index

    @cached_property
    def sid(self) -> np.ndarray:
        h, w = self.obstacles.shape
        na = len(self.anchors)
        ok = np.broadcast_to(~self.obstacles, (na, h, w)).copy()
        cells = self.anchors[:, None, :] + self.shape.offsets[None, :, :]  # (Na, k, 2)
        ok[np.repeat(np.arange(na), len(self.shape.cells)), cells[..., 0].ravel(), cells[..., 1].ravel()] = (
            False
        )
        sid = np.full((na, h, w), -1, dtype=np.int64)
        sid[ok] = np.arange(int(ok.sum()))
        return sid

    @property
    def n_states(self) -> int:
        return int(self.sid.max()) + 1 if self.sid.size else 0

    @cached_property
    def matrix(self) -> sparse.csr_matrix:
        """Forward adjacency with edge weights (transit and push costs)."""
        sid = self.sid
        h, w = self.obstacles.shape
        src: list[np.ndarray] = []
        dst: list[np.ndarray] = []
        for _, (dr, dc) in DIRECTIONS:  # transit: robot moves, anchor stays
            (rs, rd), (cs, cd) = _shift(h, dr), _shift(w, dc)
            a, b = sid[:, rs, cs], sid[:, rd, cd]
            both = (a >= 0) & (b >= 0)
            src.append(a[both])
            dst.append(b[both])
        n_transit = sum(len(s) for s in src)
        anchors = self.anchors
        for letter, (pr, pc) in self.shape.pusher_offsets:  # push: both move by d
            dr, dc = dict(DIRECTIONS)[letter]
            robot = anchors + (pr, pc)
            target = anchors + (dr, dc)
            inside = (robot[:, 0] >= 0) & (robot[:, 0] < h) & (robot[:, 1] >= 0) & (robot[:, 1] < w)
            inside &= (target[:, 0] >= 0) & (target[:, 0] < h) & (target[:, 1] >= 0) & (target[:, 1] < w)
            k = np.nonzero(inside)[0]
            s = sid[k, robot[k, 0], robot[k, 1]]
            t_anchor = self.anchor_index[target[k, 0], target[k, 1]]
            ok = (s >= 0) & (t_anchor >= 0)
            k, s, t_anchor = k[ok], s[ok], t_anchor[ok]
            t = sid[t_anchor, robot[k, 0] + dr, robot[k, 1] + dc]
            src.append(s)
            dst.append(t)
        src_all = np.concatenate(src) if src else np.zeros(0, np.int64)
        dst_all = np.concatenate(dst) if dst else np.zeros(0, np.int64)
        wgt = np.full(len(src_all), self.costs.push, dtype=np.float64)
        wgt[:n_transit] = self.costs.transit
        n = self.n_states
        return sparse.csr_matrix((wgt, (src_all, dst_all)), shape=(n, n))

    def states_at(self, anchor: Cell, robot: Cell | None = None) -> np.ndarray:
        """Node ids with the movable at ``anchor`` (and the robot at ``robot`` if given)."""
        r, c = anchor
        h, w = self.obstacles.shape
        if not (0 <= r < h and 0 <= c < w) or self.anchor_index[r, c] < 0:
            return np.zeros(0, dtype=np.int64)
        plane = self.sid[self.anchor_index[r, c]]
        if robot is None:
            ids = plane[plane >= 0]
        else:
            rr, rc = robot
            ids = plane[rr, rc : rc + 1] if (0 <= rr < h and 0 <= rc < w) else np.zeros(0, np.int64)
            ids = ids[ids >= 0]
        return ids.astype(np.int64)

    def to_dense(self, dist: np.ndarray) -> np.ndarray:
        """Node distances (float, inf) to an ``(H, W, H, W)`` int32 cost map."""
        h, w = self.obstacles.shape
        out = np.full((h, w, h, w), INF, dtype=np.int32)
        finite = np.where(np.isfinite(dist), dist, INF).astype(np.int64)
        plane = np.where(self.sid >= 0, finite[np.maximum(self.sid, 0)], INF)
        out[self.anchors[:, 0], self.anchors[:, 1]] = plane
        return out

    def search(self, sources: np.ndarray, backward: bool) -> np.ndarray:
        """Multi-source Dijkstra distances (float64, inf) over the nodes."""
        if len(sources) == 0 or self.n_states == 0:
            return np.full(self.n_states, np.inf)
        graph = self.matrix.T.tocsr() if backward else self.matrix
        if self.costs.transit == self.costs.push:  # one edge cost: breadth-first is exact and faster
            hops = csgraph.dijkstra(graph, directed=True, indices=sources, min_only=True, unweighted=True)
            return hops * self.costs.transit
        return csgraph.dijkstra(graph, directed=True, indices=sources, min_only=True)


def within_radius(shape: tuple[int, int], centre: Cell, radius: float) -> np.ndarray:
    """``(H, W)`` bool: cells within Euclidean ``radius`` of ``centre`` (the epsilon-neighbourhood)."""
    rows, cols = np.indices(shape)
    return (rows - centre[0]) ** 2 + (cols - centre[1]) ** 2 <= radius * radius + 1e-9


def _shift(n: int, d: int) -> tuple[slice, slice]:
    """Source and destination slices of a length-``n`` axis shifted by ``d``."""
    return slice(max(0, -d), n - max(0, d)), slice(max(0, d), n + min(0, d))


def _graph(query: PushQuery, costs: Costs) -> CompositeGraph:
    return CompositeGraph(query.obstacles, query.shape, costs)


def cost_map(query: PushQuery, costs: Costs = Costs()) -> np.ndarray:
    """Backward cost map: the least cost from every state to the goal ``(robot_goal, goal)``.

    With ``robot_goal`` None every state with the movable at ``goal`` is a goal. ``(H, W, H, W)``.
    """
    graph = _graph(query, costs)
    return graph.to_dense(graph.search(graph.states_at(query.goal, query.robot_goal), backward=True))


def forward_map(query: PushQuery, costs: Costs = Costs()) -> np.ndarray:
    """Forward cost map: the least cost from the start (robot anywhere if ``robot_start`` is None)."""
    graph = _graph(query, costs)
    return graph.to_dense(graph.search(graph.states_at(query.start, query.robot_start), backward=False))


def is_pushable(query: PushQuery) -> bool:
    """IsPushable: some pushing plan brings the movable from ``start`` to ``goal``.

    The robot may start and end anywhere (Definition 8): ``robot_start``/``robot_goal`` are ignored.
    """
    if query.start == query.goal:
        return bool(valid_anchors(query.obstacles, query.shape)[query.start])
    graph = _graph(query, Costs())
    dist = graph.search(graph.states_at(query.start), backward=False)
    goal = graph.states_at(query.goal)
    return bool(len(goal) and np.isfinite(dist[goal]).any())


def anchor_distances(obstacles: np.ndarray, shape: Shape, start: Cell, costs: Costs = Costs()) -> np.ndarray:
    """``(H, W)`` int32: least cost of bringing the movable from ``start`` to each anchor, the robot
    starting anywhere; :data:`INF` where impossible."""
    query = PushQuery(obstacles, shape, start, start)
    return forward_map(query, costs).min(axis=(2, 3))


def reachable_contacts(query: PushQuery) -> tuple[Cell, ...]:
    """Forward query: the contact cells at ``goal`` the robot can end in after pushing the movable
    there from ``(robot_start, start)`` (robot anywhere if ``robot_start`` is None).

    In the order of :func:`contact_cells`; with a ``robot_goal``, only that cell (PPP's last level).
    """
    return tuple(contacts_from_forward(query, forward_map(query, Costs())))


def contacts_from_forward(query: PushQuery, dist: np.ndarray) -> dict[Cell, int]:
    """The reachable goal contacts read off a forward cost map (shared by every backend)."""
    cells = (query.robot_goal,) if query.robot_goal is not None else contact_cells(query.shape, query.goal)
    h, w = query.obstacles.shape
    out = {}
    for r, c in cells:
        if 0 <= r < h and 0 <= c < w and 0 <= query.goal[0] < h and 0 <= query.goal[1] < w:
            cost = int(dist[query.goal[0], query.goal[1], r, c])
            if cost < INF:
                out[(r, c)] = cost
    return out


def neighbourhood(query: PushQuery, eps: float, costs: Costs = Costs()) -> dict[Cell, int]:
    """Perturb()'s candidates: the anchors within Euclidean distance ``eps`` of ``start`` that
    pushing reaches without the movable ever leaving that ball (the paper's forward wave stops
    beyond eps), with the least cost of reaching each (the robot ending anywhere); sorted by
    cost, then row-major."""
    graph = CompositeGraph(query.obstacles, query.shape, costs, within=(query.start, eps))
    dist = graph.to_dense(graph.search(graph.states_at(query.start, query.robot_start), backward=False))
    return neighbourhood_from_forward(query, dist, eps)


def neighbourhood_from_forward(query: PushQuery, dist: np.ndarray, eps: float) -> dict[Cell, int]:
    """The epsilon-neighbourhood read off a forward cost map (shared by every backend)."""
    best = dist.min(axis=(2, 3))
    near = within_radius(best.shape, query.start, eps) & (best < INF)
    items = sorted((int(best[r, c]), int(r), int(c)) for r, c in np.argwhere(near))
    return {(r, c): cost for cost, r, c in items}


def push_c_path(query: PushQuery, costs: Costs = Costs()) -> CPath | None:
    """PushCPath: an optimal pushing C-path from ``(robot_start, start)`` to the goal, or None.

    Computed as the paper does: backward cost map, then restoration by steepest descent.
    """
    if query.robot_start is None:
        raise ValueError("push_c_path needs the robot's start cell")
    return restore(query, cost_map(query, costs), costs)


def restore(query: PushQuery, cmap: np.ndarray, costs: Costs) -> CPath | None:
    """Steepest descent on a backward cost map from ``(robot_start, start)`` to a zero-cost state.

    At each state the first move in the order u, d, l, r whose successor costs exactly the current
    cost minus the move's cost is taken (so the path is optimal). None if the start is unreachable.
    """
    assert query.robot_start is not None
    anchor, robot = query.start, query.robot_start
    h, w = query.obstacles.shape
    if not (0 <= anchor[0] < h and 0 <= anchor[1] < w and 0 <= robot[0] < h and 0 <= robot[1] < w):
        return None
    total = int(cmap[anchor[0], anchor[1], robot[0], robot[1]])
    if total >= INF:
        return None
    world = Problem("query", query.obstacles, robot, None, (Movable("M", query.shape, anchor, query.goal),))
    steps: list[Step] = []
    cost = total
    while cost > 0:
        for letter in DIR_LETTERS:
            nxt = successor(world, Config(robot, (anchor,)), letter)
            if nxt is None:
                continue
            config, pushed = nxt
            a, r = config.anchors[0], config.robot
            step_cost = costs.push if pushed else costs.transit
            if int(cmap[a[0], a[1], r[0], r[1]]) == cost - step_cost:
                steps.append(Step(letter.upper() if pushed else letter, a, r))
                anchor, robot, cost = a, r, cost - step_cost
                break
        else:  # pragma: no cover - a consistent cost map always has a descending move
            raise RuntimeError("cost map is inconsistent: no descending move")
    return CPath(query.start, query.robot_start, tuple(steps), total)


def successor(world: Problem, config: Config, letter: str) -> tuple[Config, bool] | None:
    """The configuration after stepping in direction ``letter`` (a transit or a push), or None."""
    for move in (letter, letter.upper()):
        try:
            return apply_move(world, config, move), move.isupper()
        except InvalidMove:
            continue
    return None
