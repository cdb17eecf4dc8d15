"""The sequential planner's speed-ups change no decision (issue 22): on the hard cases and a few
``sokoban.hard_config`` levels at a fixed node budget, the status, the plan's moves and every search
counter (expansions, successors, duplicates, pruned, the last f, ...) equal the values recorded from
the planner before the speed-ups (commit f7b83cc), and every plan still replays to the goal."""

from __future__ import annotations

import hashlib
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
import yaml

from ppp_jax.backends import get_backend
from ppp_jax.io import load_problems
from ppp_jax.planners.sequential import (
    Budget,
    SearchStats,
    compiled_components,
    components,
    labelled_components,
    plan_sequential,
)
from ppp_jax.simulate import replay
from ppp_jax.sokoban import hard_config, random_level
from ppp_jax.world import Problem

HARD = Path(__file__).resolve().parent / "fixtures" / "hard"
REF = get_backend("reference")
#: the hard cases' node budget; the time budget never ends a search here (the answer is per node)
CASE_NODES = 300
#: ``(size, boxes, seed, node budget)`` of the ``hard_config`` levels: two solved, two cut at the budget
LEVELS = [(10, 4, 1, 300), (10, 4, 2, 300), (12, 6, 0, 40), (14, 8, 1, 30)]

#: every counter of :class:`~ppp_jax.planners.sequential.SearchStats`, in its order
COUNTERS = tuple(f.name for f in fields(SearchStats))


def fingerprint(problem: Problem, nodes: int) -> tuple[str, str, tuple[int, ...]]:
    """``(status, sha256 of the moves (first 16 hex digits), the :data:`COUNTERS`)`` of the sequential planner
    at ``nodes`` expansions; a plan must replay to the goal."""
    result = plan_sequential(problem, REF, budget=Budget(nodes, 600.0))
    if result.status == "solved":
        run = replay(problem, result.moves)
        assert run.ok, run.reason
    digest = hashlib.sha256(result.moves.encode()).hexdigest()[:16]
    return result.status, digest, tuple(result.counters[k] for k in COUNTERS)


def case_problems() -> list[tuple[str, Problem]]:
    """The hard cases of tests/fixtures/hard, by name."""
    out = []
    for case in yaml.safe_load((HARD / "cases.yaml").read_text()):
        out.append(
            (case["name"], next(p for p in load_problems(HARD / case["file"]) if p.name == case["name"]))
        )
    return out


def recorded() -> dict[str, tuple[str, str, tuple[int, ...]]]:
    """Every fingerprint of this file (how :data:`EXPECTED` was made, before the speed-ups)."""
    out = {name: fingerprint(p, CASE_NODES) for name, p in case_problems()}
    for size, boxes, seed, nodes in LEVELS:
        out[f"{size}:{boxes}:{seed}"] = fingerprint(random_level(seed, hard_config(size, boxes), REF), nodes)
    return out


#: recorded with :func:`recorded` before the speed-ups
EXPECTED: dict[str, tuple[str, str, tuple[int, ...]]] = {
    "freeze_pair_wall": ("unsolvable", "e3b0c44298fc1c14", (0, 0, 0, 0, 0, 0, 2, 0, 0, 0, 0, 0)),
    "freeze_square": ("unsolvable", "e3b0c44298fc1c14", (0, 0, 0, 0, 0, 0, 4, 0, 0, 0, 0, 0)),
    "freeze_dead_niches": ("unsolvable", "e3b0c44298fc1c14", (0, 0, 0, 0, 0, 0, 2, 0, 0, 0, 0, 0)),
    "dead_corner": ("unsolvable", "e3b0c44298fc1c14", (0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0)),
    "dead_wall_row": ("unsolvable", "e3b0c44298fc1c14", (0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0)),
    "frozen_on_goals": ("solved", "a788170d930527dd", (1, 3, 0, 9, 6, 3, 3, 1, 1, 6, 5, 0)),
    "tunnel_bend": ("unsolvable", "e3b0c44298fc1c14", (0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0)),
    "tunnel_long": ("solved", "7f8ae76b238ea65f", (1, 12, 0, 9, 24, 1, 1, 1, 1, 24, 14, 0)),
    "tunnel_pair_single": ("unsolvable", "e3b0c44298fc1c14", (0, 0, 0, 0, 0, 0, 2, 0, 0, 0, 0, 0)),
    "tunnel_pair_chain": ("solved", "ceaa77e956542e6e", (3, 3, 0, 2, 28, 3, 2, 0, 1, 28, 0, 0)),
    "goal_corridor_three": ("solved", "64c1ab6a8754a6d7", (7, 149, 0, 92, 105, 10, 3, 5, 1, 105, 30, 2)),
    "goal_corridor_two": ("solved", "ecdb81affe7f6bf7", (6, 57, 0, 38, 63, 7, 2, 4, 1, 63, 19, 2)),
    "deep_goal_first": ("solved", "2b1473909578b0b6", (6, 49, 0, 32, 67, 7, 2, 4, 1, 67, 16, 2)),
    "around_the_pillar": ("solved", "94af4c40e5c7d7a7", (2, 15, 0, 14, 18, 3, 2, 2, 1, 18, 9, 0)),
    "two_boxes_two_goals": ("solved", "715e9553a7838b6c", (2, 12, 0, 42, 14, 3, 2, 2, 1, 14, 9, 0)),
    "pillars": ("solved", "1e30f9eced3cf5ce", (2, 18, 0, 60, 25, 3, 2, 2, 1, 25, 14, 0)),
    "four_round_the_robot": ("solved", "87e81c5612215f23", (4, 86, 0, 55, 52, 13, 4, 4, 1, 52, 17, 1)),
    "swap_in_a_row": ("unsolvable", "e3b0c44298fc1c14", (1, 2, 0, 24, 4, 2, 2, 0, 0, 0, 0, 0)),
    "swap_with_room": ("solved", "6bf76ab4cfb916bb", (3, 24, 0, 64, 33, 4, 2, 3, 1, 33, 12, 0)),
    "robot_goal_sealed": ("unsolvable", "e3b0c44298fc1c14", (6, 6, 0, 10, 46, 1, 1, 0, 0, 0, 0, 1)),
    "chain_line": ("solved", "56a94ce5e05f8fd6", (4, 4, 0, 0, 42, 4, 3, 0, 1, 42, 0, 0)),
    "chain_wall": ("unsolvable", "e3b0c44298fc1c14", (3, 2, 0, 1, 36, 3, 2, 0, 0, 0, 0, 0)),
    "chain_tool_box": ("solved", "6816801efebc3391", (1, 1, 0, 0, 10, 1, 1, 0, 1, 10, 0, 0)),
    "tool_box_single": ("unsolvable", "e3b0c44298fc1c14", (0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0)),
    "corral_three_boxes": ("unsolvable", "e3b0c44298fc1c14", (0, 0, 0, 0, 0, 0, 3, 0, 0, 0, 0, 1)),
    "corral_by_the_wall": ("unsolvable", "e3b0c44298fc1c14", (0, 0, 0, 0, 0, 0, 3, 0, 0, 0, 0, 1)),
    "corral_in_the_open": ("unsolvable", "e3b0c44298fc1c14", (0, 0, 0, 0, 0, 0, 3, 0, 0, 0, 0, 1)),
    "corral_two_regions": ("unsolvable", "e3b0c44298fc1c14", (0, 0, 0, 0, 0, 0, 3, 0, 0, 0, 0, 1)),
    "corral_under_a_box": ("unsolvable", "e3b0c44298fc1c14", (0, 0, 0, 0, 0, 0, 3, 0, 0, 0, 0, 1)),
    "no_assignment": ("unsolvable", "e3b0c44298fc1c14", (0, 0, 0, 0, 0, 0, 3, 0, 0, 0, 0, 0)),
    "pruned_by_corrals": ("solved", "573c577f58ef2145", (14, 257, 13, 277, 84, 29, 3, 6, 1, 84, 20, 5)),
    "many_corrals": ("solved", "04d443ef99a7d1c7", (24, 94, 22, 64, 62, 41, 3, 5, 1, 62, 19, 16)),
    "long_three_box": ("solved", "d54d55cfa60fb786", (10, 50, 7, 86, 88, 21, 3, 7, 1, 88, 49, 11)),
    "10:4:1": ("solved", "5ba633eb63e2df64", (22, 224, 14, 275, 96, 56, 4, 7, 1, 96, 35, 6)),
    "10:4:2": ("solved", "ee58a7c0f05ba611", (86, 2558, 662, 1723, 96, 257, 4, 5, 1, 96, 16, 4)),
    "12:6:0": ("limit", "e3b0c44298fc1c14", (40, 3978, 516, 2024, 130, 196, 6, 0, 0, 0, 0, 2)),
    "14:8:1": ("limit", "e3b0c44298fc1c14", (30, 5542, 112, 1632, 148, 204, 8, 0, 0, 0, 0, 2)),
}


@pytest.fixture(scope="module")
def now() -> dict[str, tuple[str, str, tuple[int, ...]]]:
    return recorded()


def test_speedups_keep_status_moves_and_every_counter_of_the_recorded_searches(now):
    assert set(now) == set(EXPECTED)
    for name, expected in EXPECTED.items():
        assert now[name] == expected, name


def test_recorded_searches_include_solved_cut_and_unsolvable_ones():
    """The record is not vacuous: solved plans, searches cut at the budget, proofs of no plan, and
    searches of hundreds of expansions."""
    statuses = [s for s, _, _ in EXPECTED.values()]
    assert {"solved", "limit", "unsolvable"} <= set(statuses)
    assert COUNTERS[0] == "expanded" and sum(c[0] for _, _, c in EXPECTED.values()) > 200


def test_compiled_components_equal_the_labelled_ones_on_random_stacks():
    """The numba labelling (where installed) finds the components that ``ndimage.label`` finds, in
    the same order, on random stacks of every density (empty ones too)."""
    compiled = compiled_components()
    if compiled is None:
        pytest.skip("numba is not installed: components() is labelled_components() itself")
    rng = np.random.default_rng(22)
    for _ in range(500):
        reached = rng.random((rng.integers(0, 5), rng.integers(1, 9), rng.integers(1, 9))) < rng.random()
        planes, rows, cols = compiled(reached)
        want_planes, want_cells = labelled_components(reached)
        assert planes.tolist() == want_planes.tolist()
        assert np.stack((rows, cols), axis=1).tolist() == want_cells.tolist()
        got_planes, got_cells = components(reached)
        assert got_cells.shape == want_cells.shape and got_cells.dtype == want_cells.dtype
