"""The big-problem generator (issue 26): what it draws, its filters, its speed."""

from __future__ import annotations

import time

import numpy as np
import pytest

from ppp_jax.backends import get_backend
from ppp_jax.generate import GenerationError
from ppp_jax.generate_big import DENSE_COVER, GOAL_PROFILES, BigConfig, big_problem, dense
from ppp_jax.planners import plan_problem
from ppp_jax.queries import PushQuery
from ppp_jax.world import problem_errors


def numba():
    pytest.importorskip("numba")
    return get_backend("numba")


def alone_ok(p, be) -> bool:
    return bool(be.is_pushable([PushQuery(p.walls, m.shape, m.start, m.goal) for m in p.movables]).all())


@pytest.mark.parametrize("goals", list(GOAL_PROFILES))
def test_big_problems_are_well_formed_and_pass_the_filters(goals):
    be = numba()
    for seed in range(2):
        p = big_problem(BigConfig(size=48, movables=24, goals=goals), seed, be)
        assert problem_errors(p) == [] and len(p.movables) == 24
        assert alone_ok(p, be)
        assert plan_problem(p, "flat", be).status != "solved"  # nontrivial
        gaps = [abs(m.start[0] - m.goal[0]) + abs(m.start[1] - m.goal[1]) for m in p.movables]
        radius = GOAL_PROFILES[goals]
        assert max(gaps) <= radius if radius is not None else max(gaps) > 16
        assert [m.start for m in p.movables] == sorted(
            m.start for m in p.movables
        )  # problem order: row-major


def test_a_big_problem_is_a_function_of_its_config_and_seed():
    be = numba()
    cfg = BigConfig(size=32, movables=12, goals="mid")
    assert big_problem(cfg, 4, be).digest == big_problem(cfg, 4, be).digest
    assert big_problem(cfg, 4, be).digest != big_problem(cfg, 5, be).digest
    assert big_problem(cfg, 4, be).digest == big_problem(cfg, 4, get_backend("reference")).digest


def test_the_dense_setting_covers_a_third_of_the_free_cells():
    be = numba()
    p = big_problem(dense(BigConfig(size=48)), 0, be)
    free = int((~p.walls).sum())
    covered = sum(len(m.shape.cells) for m in p.movables)
    assert abs(covered / free - DENSE_COVER) < 0.03
    assert problem_errors(p) == [] and alone_ok(p, be)


def test_bad_big_settings_are_refused_and_impossible_ones_say_so():
    for bad in (
        dict(goals="far"),
        dict(size=8),
        dict(cover=1.5),
        dict(movables=0),
        dict(narrow_bias=-2),
        dict(shapes=(("5x5", 1.0),)),
    ):
        with pytest.raises(ValueError):
            BigConfig(**bad)
    with pytest.raises(GenerationError):
        big_problem(BigConfig(size=16, movables=200, max_attempts=2), 0, numba())


@pytest.mark.slow
@pytest.mark.parametrize(("size", "n"), [(128, 256), (192, 400)])
def test_generation_is_fast_at_hundreds_of_movables(size, n):
    """No quadratic redraw: 256 movables on 128x128 and 400 on 192x192 (near goals) in a few CPU seconds."""
    be = numba()
    be.is_pushable([])
    t0 = time.process_time()
    p = big_problem(BigConfig(size=size, movables=n), 0, be)
    assert time.process_time() - t0 < 5 and len(p.movables) == n
    assert problem_errors(p) == [] and alone_ok(p, be)
    assert np.mean([abs(m.start[0] - m.goal[0]) + abs(m.start[1] - m.goal[1]) for m in p.movables]) <= 4


def test_the_flat_verdict_is_the_flat_planners():
    """_flat_fails's cheap proofs and the contacts verdict decide as the flat planner does, on draws the
    filter keeps and on draws it rejects (near and far goals)."""
    from dataclasses import replace

    from ppp_jax import generate_big

    be = numba()
    kinds = set()
    for goals in ("near", "anywhere"):
        cfg = replace(BigConfig(size=32, movables=6, goals=goals), nontrivial=False)
        for seed in range(12):
            p = big_problem(cfg, seed, be)
            fails = plan_problem(p, "flat", be).status != "solved"
            assert generate_big._flat_fails(p, be) == fails, (goals, seed)
            kinds.add(fails)
    assert kinds == {True, False}
