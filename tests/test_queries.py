from __future__ import annotations

import dataclasses

import numpy as np

from ppp_jax.queries import PushQuery, contact_cells
from ppp_jax.world import Shape


def test_push_query_keeps_a_private_read_only_grid_and_plain_int_cells():
    grid = np.zeros((4, 5), dtype=np.uint8)
    q = PushQuery(grid, Shape(((0, 0),)), np.array([1, 2]), (np.int64(2), 3), [0, 0])
    grid[0, 0] = 1  # the caller's array changes; the query's does not
    assert q.obstacles.dtype == bool and not q.obstacles.flags.writeable and not q.obstacles.any()
    assert (q.start, q.goal, q.robot_start, q.robot_goal) == ((1, 2), (2, 3), (0, 0), None)
    assert all(type(v) is int for cell in (q.start, q.goal, q.robot_start) for v in cell)
    moved = dataclasses.replace(q, robot_goal=(3, 4))
    assert moved.obstacles is q.obstacles and moved.robot_goal == (3, 4)  # immutable: shared, not copied
    view = np.zeros((4, 5), dtype=bool)[:, :]
    view.setflags(write=False)
    assert PushQuery(view, q.shape, (1, 1), (1, 1)).obstacles is not view  # a view's base may change: copied


def test_contact_cells_follow_the_pusher_offsets_each_once():
    square = Shape(((0, 0), (0, 1), (1, 0), (1, 1)))
    expected = list(dict.fromkeys((5 + dr, 7 + dc) for _, (dr, dc) in square.pusher_offsets))
    assert list(contact_cells(square, (5, 7))) == expected and len(expected) == 8
