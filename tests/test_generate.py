from __future__ import annotations

import numpy as np

from ppp_jax.generate import GeneratorConfig, narrow_cells, random_problem, rooms_and_corridors
from ppp_jax.planners import plan_problem
from ppp_jax.queries import PushQuery
from ppp_jax.reference import is_pushable
from ppp_jax.world import problem_errors

TINY = dict(height=14, width=14, rooms=(2, 2), room_size=(3, 5))


def test_the_same_config_and_seed_give_the_same_problem():
    cfg = GeneratorConfig(movables=4, **TINY)
    a, b = random_problem(cfg, 7), random_problem(cfg, 7)
    assert a.to_dict() == b.to_dict() and a.digest == b.digest
    assert random_problem(cfg, 8).digest != a.digest


def test_generated_problems_are_valid_and_each_movable_is_pushable_alone():
    for n, seed in [(2, 0), (3, 1), (5, 2), (8, 3)]:
        p = random_problem(GeneratorConfig(movables=n), seed)
        assert problem_errors(p) == [] and len(p.movables) == n
        assert p.names == tuple(sorted(p.names))  # row-major start order: writable as text
        for m in p.movables:
            assert is_pushable(PushQuery(p.walls, m.shape, m.start, m.goal))


def test_nontrivial_filter_keeps_only_problems_the_flat_planner_fails():
    cfg = GeneratorConfig(movables=3, **TINY)
    for seed in range(4):
        p = random_problem(cfg, seed)
        assert plan_problem(p, planner="flat").status != "solved"
    trivial = GeneratorConfig(movables=1, nontrivial=False, **TINY)
    flat_ok = [plan_problem(random_problem(trivial, s), planner="flat").status == "solved" for s in range(4)]
    assert any(flat_ok)  # without the filter, easy problems come through


def test_maze_has_rooms_corridors_and_a_wall_border():
    walls = rooms_and_corridors(np.random.default_rng(0), 32, 32)
    assert walls[0].all() and walls[-1].all() and walls[:, 0].all() and walls[:, -1].all()
    free = ~walls
    from scipy import ndimage

    assert ndimage.label(free)[1] == 1  # one connected workspace
    narrow = narrow_cells(walls, 2)
    assert 0 < narrow.sum() < free.sum()
