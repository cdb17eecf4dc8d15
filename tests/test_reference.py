from __future__ import annotations

import numpy as np
import pytest

from ppp_jax import reference as ref
from ppp_jax.queries import INF, Costs, PushQuery, contact_cells
from ppp_jax.simulate import replay
from ppp_jax.world import Movable, Problem

from .brute import SHAPES, brute_cost_map, random_walls
from .conftest import grid


def random_query(seed: int, shape_name: str) -> PushQuery:
    rng = np.random.default_rng(seed)
    h, w = int(rng.integers(5, 8)), int(rng.integers(5, 9))
    walls = random_walls(rng, h, w, 0.15)
    shape = SHAPES[shape_name]
    ok = np.argwhere(ref.valid_anchors(walls, shape))
    if len(ok) < 2:
        walls[1:-1, 1:-1] = False
        ok = np.argwhere(ref.valid_anchors(walls, shape))
    start, goal = (tuple(int(v) for v in ok[i]) for i in rng.choice(len(ok), 2, replace=False))
    cover = {(start[0] + dr, start[1] + dc) for dr, dc in shape.cells}
    free = [tuple(int(v) for v in c) for c in np.argwhere(~walls) if tuple(c) not in cover]
    robot = free[int(rng.integers(len(free)))]
    robot_goal = free[int(rng.integers(len(free)))] if rng.random() < 0.5 else None
    return PushQuery(walls, shape, start, goal, robot, robot_goal)


CASES = [(seed, name) for seed in range(4) for name in SHAPES]


@pytest.mark.parametrize(("seed", "shape_name"), CASES)
def test_cost_maps_equal_brute_force_dijkstra(seed, shape_name):
    q = random_query(seed, shape_name)
    costs = Costs(transit=1, push=1 + seed % 3)
    assert np.array_equal(ref.cost_map(q, costs), brute_cost_map(q, costs, backward=True))
    assert np.array_equal(ref.forward_map(q, costs), brute_cost_map(q, costs, backward=False))


@pytest.mark.parametrize(("seed", "shape_name"), CASES)
def test_push_c_path_is_optimal_and_replays_to_the_goal(seed, shape_name):
    q = random_query(seed, shape_name)
    costs = Costs(transit=1, push=2)
    cmap = brute_cost_map(q, costs)
    path = ref.push_c_path(q, costs)
    best = cmap[q.start[0], q.start[1], q.robot_start[0], q.robot_start[1]]
    if best >= INF:
        assert path is None
        return
    assert path is not None and path.cost == best
    world = Problem("q", q.obstacles, q.robot_start, q.robot_goal, (Movable("M", q.shape, q.start, q.goal),))
    result = replay(world, path.moves)
    assert result.ok, result.reason
    assert sum(costs.push if m.isupper() else costs.transit for m in path.moves) == best


@pytest.mark.parametrize(("seed", "shape_name"), CASES)
def test_is_pushable_agrees_with_brute_force_from_any_robot_start(seed, shape_name):
    q = random_query(seed, shape_name)
    fwd = brute_cost_map(PushQuery(q.obstacles, q.shape, q.start, q.goal), Costs(), backward=False)
    expected = q.start == q.goal or bool((fwd[q.goal[0], q.goal[1]] < INF).any())
    assert ref.is_pushable(q) == expected


def test_corner_trap_is_not_pushable_and_open_floor_is():
    walls = grid("#######\n#     #\n#     #\n#     #\n#######")
    one = SHAPES["1x1"]
    assert not ref.is_pushable(PushQuery(walls, one, (1, 1), (2, 3)))
    assert ref.is_pushable(PushQuery(walls, one, (2, 2), (1, 1)))


def test_reachable_contacts_and_neighbourhood_read_the_forward_map():
    walls = grid("########\n#      #\n#      #\n#      #\n#      #\n########")
    q = PushQuery(walls, SHAPES["2x2"], (2, 2), (2, 4), robot_start=(1, 1))
    contacts = ref.reachable_contacts(q)
    fwd = brute_cost_map(q, Costs(), backward=False)
    assert contacts == tuple(c for c in contact_cells(q.shape, q.goal) if fwd[2, 4, c[0], c[1]] < INF)
    assert (2, 3) in contacts and fwd[2, 4, 2, 3] == 3  # d, R, R
    near = ref.neighbourhood(q, 2.0)
    assert all((a[0] - 2) ** 2 + (a[1] - 2) ** 2 <= 4 for a in near)
    assert list(near.values()) == sorted(near.values())
    assert near[(2, 2)] == 0


def test_anchor_distances_is_the_least_forward_cost_per_anchor():
    walls = grid("#######\n#     #\n#     #\n#######")
    d = ref.anchor_distances(walls, SHAPES["1x1"], (1, 2))
    assert d[1, 2] == 0 and d[1, 4] == 2 and d[2, 2] >= INF  # can never be pushed down off row 1


@pytest.mark.parametrize(("seed", "shape_name"), CASES[:12])
def test_neighbourhood_keeps_the_movable_inside_the_epsilon_ball(seed, shape_name):
    from .brute import dijkstra, edges

    q = random_query(seed, shape_name)
    eps = 2.0
    near = lambda a: (a[0] - q.start[0]) ** 2 + (a[1] - q.start[1]) ** 2 <= eps * eps  # noqa: E731
    adj: dict = {}
    for s, t, w in edges(q.obstacles, q.shape, Costs()):
        if near(s[0]) and near(t[0]):
            adj.setdefault(s, []).append((t, w))
    dist = dijkstra(adj, [(q.start, q.robot_start)])
    best: dict = {}
    for (a, _), d in dist.items():
        best[a] = min(best.get(a, INF), d)
    expected = dict(sorted(((a, d) for a, d in best.items()), key=lambda kv: (kv[1], kv[0])))
    assert ref.neighbourhood(q, eps) == expected
