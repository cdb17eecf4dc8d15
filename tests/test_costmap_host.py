"""The cost-map kernels' host side: the bit-parallel push BFS that picks the anchors equals a plain
BFS over the push graph (randomized, every shape, both directions, with and without a radius)."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from ppp_jax import reference as ref
from ppp_jax.queries import PushQuery
from ppp_jax.world import DIRECTIONS, Cell

from .brute import random_walls
from .test_kernels import ALL_SHAPES

costmap = pytest.importorskip("ppp_jax.kernels.costmap")


def pushable_bfs(obstacles: np.ndarray, shape, valid: np.ndarray, source: Cell, backward: bool) -> np.ndarray:
    """The anchors of ``valid`` joined to ``source`` by pushes, one edge at a time: a push of
    direction ``d`` from ``a`` needs its contact cell free and inside the grid, and ``a + d`` valid."""
    h, w = valid.shape
    step = dict(DIRECTIONS)
    edges: dict[Cell, set[Cell]] = {}
    for a in map(tuple, np.argwhere(valid)):
        for letter, (dr, dc) in shape.pusher_offsets:
            robot, target = (a[0] + dr, a[1] + dc), (a[0] + step[letter][0], a[1] + step[letter][1])
            if (
                0 <= robot[0] < h
                and 0 <= robot[1] < w
                and not obstacles[robot]
                and 0 <= target[0] < h
                and 0 <= target[1] < w
                and valid[target]
            ):
                edges.setdefault(target if backward else a, set()).add(a if backward else target)
    seen, todo = {source}, deque([source])
    while todo:
        for b in edges.get(todo.popleft(), ()):
            if b not in seen:
                seen.add(b)
                todo.append(b)
    out = np.zeros_like(valid)
    out[tuple(np.array(sorted(seen)).T)] = True
    return out


@pytest.mark.parametrize("name", sorted(ALL_SHAPES))
def test_bit_parallel_push_bfs_equals_a_plain_bfs(name):
    shape = ALL_SHAPES[name]
    rng = np.random.default_rng(sorted(ALL_SHAPES).index(name))
    checked = 0
    for _ in range(12):
        h, w = int(rng.integers(3, 40)), int(rng.integers(3, 70))  # rows of up to 70 cells: multi-word ints
        density = float(rng.uniform(0.0, 0.4))
        # half without a border: pushes along the grid's edges, where a row's bits meet the next row's
        walls = random_walls(rng, h, w, density) if rng.random() < 0.5 else rng.random((h, w)) < density
        valid = ref.valid_anchors(walls, shape)
        if rng.random() < 0.3:
            valid &= ref.within_radius(valid.shape, (h // 2, w // 2), float(rng.uniform(1, 8)))
        anchors = np.argwhere(valid)
        if not len(anchors):
            continue
        for source in map(tuple, anchors[rng.choice(len(anchors), min(3, len(anchors)), replace=False)]):
            for backward in (True, False):
                got = costmap._pushable_to(PushQuery(walls, shape, source, source), valid, source, backward)
                assert np.array_equal(got, pushable_bfs(walls, shape, valid, source, backward))
                checked += 1
    assert checked > 12


def test_bits_round_trip_and_fill_follows_chains_only():
    rng = np.random.default_rng(7)
    mask = rng.random((9, 33)) < 0.5
    assert np.array_equal(costmap._unbits(costmap._bits(mask), 9, 33), mask)
    row = np.zeros((1, 10), bool)
    row[0, 2:8] = True  # a chain 2..7; the fill from 7 leftwards (bit i joins when i + 1 has) stops at 2
    got = costmap._unbits(costmap._fill(1 << 7, costmap._bits(row), 1, 10), 1, 10)
    assert np.flatnonzero(got[0]).tolist() == [2, 3, 4, 5, 6, 7]
