"""Sound pruning in the exact planner: against the unpruned exact planner on tiny random problems of
every shape, contact rule and push rule, the same verdict and optimal cost, and no pruned state from
which the unpruned search finds a plan."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ppp_jax.backends import get_backend
from ppp_jax.planners.exact import plan_exact, shortest_plan
from ppp_jax.planners.pruning import Pruner, live_anchors
from ppp_jax.planners.sequential import frozen
from ppp_jax.queries import Costs
from ppp_jax.simulate import replay
from ppp_jax.world import Config, Movable, Problem, Shape, problem_errors

from .test_chain import tiny_shapes
from .test_planners import tiny_random

REF = get_backend("reference")


def variants(seed: int) -> list[Problem]:
    """The seed's 1x1 problem and its shapes problem under both push rules, the latter also with
    Sokoban's contact rule (valid ones only)."""
    shapes = tiny_shapes(seed)
    anyface = replace(
        shapes, movables=tuple(replace(m, shape=replace(m.shape, contact="any")) for m in shapes.movables)
    )
    out = [
        tiny_random(seed),
        shapes,
        replace(shapes, pushes="single"),
        anyface,
        replace(anyface, pushes="single"),
    ]
    return [p for p in out if not problem_errors(p)]


def check_sound(p: Problem) -> tuple[int, int]:
    """Pruned and plain exact agree (status, optimal cost) and each kept pruned state is unsolvable;
    returns the states settled by each."""
    plain = plan_exact(p, REF)
    pruned = plan_exact(p, REF, prune=True)
    assert pruned.status == plain.status
    if plain.status == "solved":
        assert len(pruned.moves) == len(plain.moves)  # unit costs: both optimal
        assert replay(p, pruned.moves).ok
    assert pruned.counters["states"] <= plain.counters["states"]
    pruner = Pruner(p)
    for config in _pruned_configs(p, pruner):
        assert plan_exact(p.with_start(config), REF).status == "unsolvable", config
    return plain.counters["states"], pruned.counters["states"]


def _pruned_configs(p: Problem, pruner: Pruner) -> list[Config]:
    """Some states the pruned search refused (the first kept ones), found by running it again."""
    shortest_plan(p, Costs(), pruner=pruner)
    return pruner.kept[:4]


@pytest.mark.parametrize("seed", range(4))
def test_pruning_never_removes_a_state_from_which_exact_finds_a_plan(seed):
    counts = [check_sound(p) for p in variants(seed)]
    assert sum(plain - pruned for plain, pruned in counts) > 0  # it pruned something


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(4, 60))
def test_pruning_is_sound_on_more_random_problems(seed):
    for p in variants(seed):
        check_sound(p)


def test_a_corner_is_dead_a_goal_free_movable_never_is_and_a_frozen_pair_is_dead_under_single_pushes_only():
    walls = np.zeros((5, 6), bool)
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    one = Shape(((0, 0),))
    p = Problem(
        "corner", walls, (2, 2), None, (Movable("A", one, (2, 3), (3, 4)), Movable("o", one, (3, 2), None))
    )
    live = live_anchors(p, 0)
    assert not live[1, 1] and not live[1, 4] and live[2, 2] and live[3, 4] and live[3, 3]
    assert live_anchors(p, 1) is None
    assert Pruner(p).dead(Config((2, 2), ((1, 1), (3, 2))))  # A in a corner off its goal
    assert not Pruner(p).dead(p.start)
    pair = Config((1, 1), ((3, 3), (3, 2)))  # side by side on the bottom edge: each blocks the other's pushes
    assert Pruner(p).dead(pair) and plan_exact(p.with_start(pair), REF).status == "unsolvable"
    assert not Pruner(replace(p, pushes="chain")).dead(pair)  # pushed left, A pushes o along


def test_dead_anchors_only_add_to_a_frozen_set_and_sometimes_do():
    """frozen() with the live tables holds every movable it holds without them, and more on some
    states (pushes into dead anchors ruled out); the soundness tests above cover the verdicts."""
    grew = 0
    for seed in range(30):
        p = tiny_random(seed)
        if problem_errors(p):
            continue
        live = Pruner(p).live
        free = [(int(r), int(c)) for r, c in np.argwhere(~p.walls)]
        rng = np.random.default_rng(seed)
        for _ in range(20):
            k = rng.permutation(len(free))[:2]
            anchors = (free[k[0]], free[k[1]])
            plain, strict = set(frozen(p, anchors)), set(frozen(p, anchors, live))
            assert plain <= strict
            grew += strict > plain
    assert grew > 0
