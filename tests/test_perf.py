"""Performance shortcuts keep every answer: the generator's cheap tests, one backend per process."""

from __future__ import annotations

from unittest import mock

import numpy as np
import pytest

from ppp_jax import generate
from ppp_jax.backends import get_backend
from ppp_jax.generate import GeneratorConfig, random_problem
from ppp_jax.planners import plan_problem

CFG = dict(height=24, width=24, room_size=(4, 7), corridor_width=2)


def backend():
    pytest.importorskip("numba")
    return get_backend("numba")


def test_cheap_draw_tests_agree_with_the_filters_they_shortcut_on_every_draw():
    """On raw draws, rejected ones included: the NumPy connectivity tests never reject a draw the
    backend's filters keep, and the contacts-based flat verdict, when it decides, is the flat
    planner's."""
    be = backend()
    decided = flat_runs = 0
    for n in (2, 4, 6):
        cfg = GeneratorConfig(movables=n, **CFG)
        for attempt in range(12):
            problem = generate._draw(cfg, np.random.default_rng([7, attempt]), "p")
            if problem is None:
                continue
            alone = generate._pushable_alone(problem, be)
            assert generate._connected_alone(problem) or not alone
            solves = plan_problem(problem, planner="flat", backend=be).status == "solved"
            flat_runs += 1
            assert generate._flat_may_solve(problem) or not solves
            verdict = generate.flat_verdict(problem, be)
            if verdict is not None:
                decided += 1
                assert verdict == solves
    assert decided >= flat_runs // 2 > 0


def test_the_generator_draws_the_same_problems_with_and_without_the_cheap_tests():
    be = backend()
    cases = [(GeneratorConfig(movables=n, **CFG), seed) for n in (3, 5) for seed in range(3)]
    fast = [random_problem(cfg, seed, backend=be) for cfg, seed in cases]
    with (
        mock.patch.object(generate, "_connected_alone", lambda p: True),
        mock.patch.object(generate, "_flat_may_solve", lambda p: True),
        mock.patch.object(generate, "flat_verdict", lambda p, b: None),
    ):
        slow = [random_problem(cfg, seed, backend=be) for cfg, seed in cases]
    assert [(p.digest, p.meta) for p in fast] == [(p.digest, p.meta) for p in slow]
    assert any(p.meta["attempt"] > 0 for p in fast)  # some draws were rejected


def test_get_backend_returns_one_shared_instance_per_name():
    assert get_backend("reference") is get_backend("reference")
    with pytest.raises(ValueError, match="unknown backend"):
        get_backend("gpu")
