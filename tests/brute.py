"""Brute-force searches over the world's own step semantics, independent of any graph builder."""

from __future__ import annotations

import heapq

import numpy as np

from ppp_jax.queries import INF, Costs, PushQuery
from ppp_jax.reference import successor, valid_anchors
from ppp_jax.world import DIR_LETTERS, Config, Movable, Problem, Shape

SHAPES = {
    "1x1": Shape(((0, 0),)),
    "2x2": Shape(((0, 0), (0, 1), (1, 0), (1, 1))),
    "1x3": Shape(((0, 0), (0, 1), (0, 2))),
    "3x1": Shape(((0, 0), (1, 0), (2, 0))),
    "L": Shape(((0, 0), (1, 0), (1, 1))),
    "L-cof": Shape(((0, 0), (1, 0), (1, 1)), cof=(1.0, 1.0)),
    "bar-offcentre": Shape(((0, 0), (0, 1)), cof=(0.5, 0.3)),
}


def random_walls(rng: np.random.Generator, h: int, w: int, density: float) -> np.ndarray:
    walls = rng.random((h, w)) < density
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    return walls


def all_states(obstacles: np.ndarray, shape: Shape):
    h, w = obstacles.shape
    ok = valid_anchors(obstacles, shape)
    for ar, ac in zip(*np.nonzero(ok), strict=False):
        cover = {(ar + dr, ac + dc) for dr, dc in shape.cells}
        for rr in range(h):
            for rc in range(w):
                if not obstacles[rr, rc] and (rr, rc) not in cover:
                    yield (int(ar), int(ac)), (rr, rc)


def edges(obstacles: np.ndarray, shape: Shape, costs: Costs):
    world = Problem("b", obstacles, (0, 0), None, (Movable("M", shape, (0, 0), (0, 0)),))
    for anchor, robot in all_states(obstacles, shape):
        for letter in DIR_LETTERS:
            nxt = successor(world, Config(robot, (anchor,)), letter)
            if nxt is not None:
                config, pushed = nxt
                yield (
                    (anchor, robot),
                    (config.anchors[0], config.robot),
                    costs.push if pushed else costs.transit,
                )


def dijkstra(adj: dict, sources: list) -> dict:
    dist = {s: 0 for s in sources}
    heap = [(0, s) for s in sources]
    while heap:
        d, s = heapq.heappop(heap)
        if d > dist[s]:
            continue
        for t, w in adj.get(s, ()):
            if d + w < dist.get(t, INF):
                dist[t] = d + w
                heapq.heappush(heap, (d + w, t))
    return dist


def dense(dist: dict, shape_hw: tuple[int, int]) -> np.ndarray:
    h, w = shape_hw
    out = np.full((h, w, h, w), INF, dtype=np.int32)
    for (a, r), d in dist.items():
        out[a[0], a[1], r[0], r[1]] = d
    return out


def brute_cost_map(q: PushQuery, costs: Costs, backward: bool = True) -> np.ndarray:
    adj: dict = {}
    for s, t, w in edges(q.obstacles, q.shape, costs):
        a, b = (t, s) if backward else (s, t)
        adj.setdefault(a, []).append((b, w))
    states = list(all_states(q.obstacles, q.shape))
    if backward:
        sources = [(a, r) for a, r in states if a == q.goal and (q.robot_goal is None or r == q.robot_goal)]
    else:
        sources = [
            (a, r) for a, r in states if a == q.start and (q.robot_start is None or r == q.robot_start)
        ]
    return dense(dijkstra(adj, sources), q.obstacles.shape)
