"""The corral test (planners/corral.py) is sound: on tiny random rooms with three one-cell boxes
(interchangeable or labelled, some goal-free), every configuration it calls dead is unsolvable by
the exact planner (the plain search), and the sequential planner with it agrees with exact."""

from __future__ import annotations

import numpy as np
import pytest

from ppp_jax.backends import get_backend
from ppp_jax.planners.corral import Corrals, applies
from ppp_jax.planners.exact import plan_exact
from ppp_jax.planners.pruning import Pruner, live_anchors
from ppp_jax.planners.sequential import goal_set, plan_sequential
from ppp_jax.world import Config, Movable, Problem, Shape, problem_errors

REF = get_backend("reference")
ONE = Shape(((0, 0),))


def tiny_room(seed: int) -> Problem:
    """Two or three one-cell boxes in a 6x7 room with a few random walls, the boxes off the cells
    next to the border (most of those are dead): one group of interchangeable boxes (even seeds), or
    labelled boxes of which the third is goal-free."""
    rng = np.random.default_rng(seed)
    walls = rng.random((6, 7)) < 0.08
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    free = [(int(r), int(c)) for r, c in np.argwhere(~walls)]
    inner = [(r, c) for r, c in free if 1 < r < 4 and 1 < c < 5]
    goals = [free[i] for i in rng.permutation(len(free))]
    k = rng.permutation(len(inner))
    group = "g" if seed % 2 == 0 else None
    count = 2 + seed % 3 // 2
    movables = tuple(
        Movable(name, ONE, inner[k[i]], None if (group is None and i == 2) else goals[i], group)
        for i, name in enumerate("ABC"[:count])
    )
    robot = next(c for c in goals[count:] if c not in {m.start for m in movables})
    return Problem(f"room{seed}", walls, robot, None, movables)


def corrals(p: Problem) -> Corrals:
    n = len(p.movables)
    return Corrals(p, tuple(live_anchors(p, i) for i in range(n)), tuple(goal_set(p, i) for i in range(n)))


def dead_configs(p: Problem, draws: int, rng: np.random.Generator) -> list[Config]:
    """The configurations, of ``draws`` random ones of ``p``, that the corral test calls dead while
    the exact planner's pruning (dead anchors, frozen sets) does not."""
    free = [(int(r), int(c)) for r, c in np.argwhere(~p.walls)]
    test, pruner, out = corrals(p), Pruner(p, corral=False), []
    n = len(p.movables)
    for _ in range(draws):
        k = rng.permutation(len(free))
        config = Config(free[k[n]], tuple(free[i] for i in k[:n]))
        if test.dead(config.anchors, config.robot) and not pruner.dead(config):
            out.append(config)
    return out


def check_dead_configs_unsolvable(seed: int, draws: int, most: int) -> int:
    """Up to ``most`` of the seed's dead configurations checked with exact; returns how many."""
    p = tiny_room(seed)
    if problem_errors(p):
        return 0
    assert applies(p)
    configs = dead_configs(p, draws, np.random.default_rng(seed))[:most]
    for config in configs:
        assert plan_exact(p.with_start(config), REF).status == "unsolvable", (seed, config)
    return len(configs)


def test_corral_test_never_calls_a_solvable_configuration_dead():
    assert sum(check_dead_configs_unsolvable(seed, 200, 4) for seed in range(12)) >= 12


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(12, 80))
def test_corral_test_is_sound_on_more_random_rooms(seed):
    check_dead_configs_unsolvable(seed, 200, 20)


@pytest.mark.parametrize("seed", range(12))
def test_sequential_with_corrals_agrees_with_exact_on_random_rooms(seed):
    p = tiny_room(seed)
    if problem_errors(p):
        pytest.skip("the random draw is not a valid problem")
    seq, exact = plan_sequential(p, REF), plan_exact(p, REF)
    assert seq.status == exact.status, seq.reason
    assert seq.status == plan_sequential(p, REF, corral=False).status


def test_corral_test_applies_to_single_pushes_of_one_cell_movables_only():
    p = tiny_room(0)
    assert applies(p)
    assert not applies(p.__class__(**{**p.__dict__, "pushes": "chain"}))
    bar = Movable("A", Shape(((0, 0), (0, 1))), (1, 1), (1, 1))
    assert not applies(Problem("bar", p.walls, p.robot_start, None, (bar,)))
