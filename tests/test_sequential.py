"""The sequential and auto planners, and the random Sokoban levels: every plan replayed."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from ppp_jax.backends import get_backend
from ppp_jax.cli import main
from ppp_jax.errors import InputError
from ppp_jax.io import format_xsb, load_problem, parse_xsb
from ppp_jax.planners import plan_problem
from ppp_jax.planners.options import MIN_TIME_BUDGET
from ppp_jax.planners.sequential import SearchStats, components, estimates, plan_sequential, push_distances
from ppp_jax.queries import Costs
from ppp_jax.simulate import replay
from ppp_jax.sokoban import SokobanConfig, hard_config, random_level
from ppp_jax.vocab import AUTO_STAGES, INF
from ppp_jax.world import Movable, Problem, Shape, problem_errors

from .problems import problem
from .test_planners import tiny_random

PAPER = Path(__file__).resolve().parent.parent / "examples" / "paper"
#: tiny_random seeds: 33 and 37 unsolvable, 98 solvable but not by ELPLAN, 9 solvable (more are slow).
SEEDS = (9, 33, 37, 98)


def solved(result, p):
    """Assert that ``result`` solved ``p`` with a plan the simulator replays to the goal."""
    assert result.status == "solved", result.reason
    run = replay(p, result.moves)
    assert run.ok, run.reason
    assert sum(s.end - s.begin for s in result.segments) == len(result.moves)
    return result


@pytest.mark.parametrize("seed", SEEDS)
def test_sequential_agrees_with_the_exact_planner(seed):
    p = tiny_random(seed)
    assert not problem_errors(p)
    exact, seq = plan_problem(p, "exact"), plan_problem(p, "sequential")
    assert seq.status == exact.status, seq.reason
    if seq.status == "solved":
        solved(seq, p)
    else:
        assert ("search space is exhausted" in seq.reason or "corral" in seq.reason) and seq.moves == ""


def test_sequential_solves_what_elplan_cannot():
    p = tiny_random(96)
    assert plan_problem(p, "elplan").status == "unsolvable"
    result = solved(plan_problem(p, "sequential"), p)
    c = result.counters
    assert (
        c["expanded"] >= 1 and c["generated"] >= c["duplicates"] and c["forward_map_queries"] >= c["expanded"]
    )
    assert c["cost_map_queries"] == len(p.movables) and c["push_c_path_calls"] == len(result.segments) >= 2


@pytest.mark.parametrize("name", ["one_aside", "shapes"])
def test_sequential_plans_hand_made_problems(name):
    p = problem(name)
    result = solved(plan_problem(p, "sequential"), p)
    again = plan_problem(p, "sequential")
    assert (again.moves, again.counters) == (result.moves, result.counters)  # deterministic


def test_sequential_proves_the_corner_trap_unsolvable():
    result = plan_problem(problem("corner_trap"), "sequential")
    assert result.status == "unsolvable" and "even alone" in result.reason


def test_budgets_end_the_search_with_limit():
    p = tiny_random(96)
    result = plan_problem(p, "sequential", node_budget=1)
    assert (
        result.status == "limit" and "node budget of 1" in result.reason and result.counters["expanded"] == 1
    )
    result = plan_problem(p, "sequential", time_budget=MIN_TIME_BUDGET)  # the least one accepted
    assert result.status == "limit" and "time budget" in result.reason
    with pytest.raises(InputError, match="--node-budget: must be an integer >= 1"):
        plan_problem(p, "sequential", node_budget=0)
    with pytest.raises(InputError, match="--time-budget: must be a number >= 0.001"):
        plan_problem(p, "auto", time_budget=0)


#: The planners whose stages look at the clock (the flat and basic planners ask n C-paths and stop).
TIMED = ("elplan", "lplan", "elplan-k", "exact", "sequential", "auto")


@pytest.mark.parametrize("planner", TIMED)
def test_every_planner_looks_at_the_clock_and_stops_with_limit(planner, monkeypatch):
    """With a deadline that has passed at its first look, each planner ends with ``limit`` and says
    why, whatever stage looks first (a Plan() call, the heuristic, an expansion, the exact search)."""
    from ppp_jax.planners import scheduler

    looks = []

    def passed(self):
        looks.append(self.seconds)
        return self.seconds is not None

    monkeypatch.setattr(scheduler.Deadline, "passed", passed)
    linear = problem("flat")
    assert plan_problem(linear, planner, time_budget=None).status != "limit" or planner in (
        "sequential",
        "auto",
    )
    looks.clear()
    result = plan_problem(linear, planner, time_budget=7.5)
    assert result.status == "limit" and "time budget of 7.5 s reached" in result.reason, result.reason
    assert looks and max(looks) <= 7.5  # the budget, or what auto left a stage of it


def test_the_time_budget_defaults_to_60_s_for_sequential_and_auto_only(capsys):
    from ppp_jax.planners.run import time_limit
    from ppp_jax.planners.sequential import DEFAULT_TIME_BUDGET

    assert [time_limit(p, None) for p in ("sequential", "auto", "elplan", "lplan")] == [
        DEFAULT_TIME_BUDGET
    ] * 2 + [None] * 2
    assert time_limit("elplan", 5) == 5.0
    assert main(["plan", str(PAPER / "dead_end.txt"), "--planner", "auto", "--backend", "reference"]) == 0
    header = capsys.readouterr().err.splitlines()[0]
    assert (
        header.startswith("ppp-jax: dead_end: ")
        and f"planner auto, time budget {DEFAULT_TIME_BUDGET:g} s" in header
    )
    assert main(["plan", str(PAPER / "dead_end.txt"), "--backend", "reference"]) == 0
    assert "planner elplan, no time budget (Plan() call limit " in capsys.readouterr().err


@pytest.mark.slow
def test_a_time_budget_holds_within_ten_percent_on_a_big_map():
    """The issue's case: the sequential planner on a 64x64 map with 40 movables stopped after 33-39 s
    of a 5 s budget (the heuristic's 40 cost maps and each expansion's 40 forward maps ignored the clock)."""
    import sys

    sys.path.insert(0, str(PAPER.parents[1] / "benchmarks"))
    from scale import scaled

    from ppp_jax.budget import installed
    from ppp_jax.generate import random_problem

    backend = "numba" if installed("numba") else "jax"
    big = random_problem(scaled("rooms64", 64, 40), 0, backend=backend)
    for planner, seconds in (("sequential", 5.0), ("sequential", 10.0), ("auto", 5.0)):
        result = plan_problem(big, planner, backend=backend, time_budget=seconds)
        spent = sum(v for k, v in result.timings.items() if k != "kernel_s")
        assert result.status in ("limit", "solved") and spent <= 1.1 * seconds, (
            planner,
            seconds,
            result.timings,
        )


def test_auto_reports_its_stage():
    linear = problem("flat")
    first = solved(plan_problem(linear, "auto"), linear)
    assert first.planner == "auto" and first.counters["stage"] == AUTO_STAGES.index("elplan") + 1
    assert first.facts["elplan_solved"] and "sequential_solved" not in first.facts
    hard = tiny_random(96)
    middle = solved(
        plan_problem(hard, "auto"), hard
    )  # ELPLAN fails, ELPLAN-k's perturbation search solves it
    assert middle.counters["stage"] == AUTO_STAGES.index("elplan-k") + 1
    assert middle.facts == {**middle.facts, "elplan_solved": False, "elplan-k_solved": True}
    last = solved(plan_problem(hard, "auto", perturbation_budget=1), hard)  # ELPLAN-k stopped at once
    assert last.counters["stage"] == AUTO_STAGES.index("sequential") + 1
    assert last.facts == {
        **last.facts,
        "elplan_solved": False,
        "elplan-k_solved": False,
        "sequential_solved": True,
    }
    assert last.counters["plan_calls"] >= 0 and last.counters["expanded"] >= 1  # both stages' counters
    trap = plan_problem(problem("corner_trap"), "auto")
    assert trap.status == "unsolvable" and "elplan:" in trap.reason and "sequential:" in trap.reason


def test_cli_plans_with_sequential_and_auto(capsys):
    assert main(["plan", str(PAPER / "dead_end.txt"), "--planner", "sequential"]) == 0
    assert "expanded=" in capsys.readouterr().out
    assert main(["plan", str(PAPER / "corner_trap.txt"), "--planner", "auto"]) == 1
    assert "stage=3" in capsys.readouterr().out


def test_components_are_whole_planes_components_with_their_smallest_cell():
    rng = np.random.default_rng(0)
    reached = rng.random((5, 6, 7)) < 0.5
    planes, cells = components(reached)
    from scipy import ndimage

    expected = []
    for k, plane in enumerate(reached):
        labels, count = ndimage.label(plane)
        for label in range(1, count + 1):
            r, c = np.argwhere(labels == label)[0]
            expected.append((k, int(r), int(c)))
    assert sorted(expected) == [(int(k), int(r), int(c)) for k, (r, c) in zip(planes, cells, strict=True)]


def test_push_distances_are_manhattan_in_the_open_and_inf_from_a_corner():
    walls = np.zeros((9, 9), dtype=bool)
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    dist = push_distances(walls, Shape(((0, 0),)), (4, 4))
    assert dist[4, 6] == 2 and dist[3, 3] == 2 and dist[4, 4] == 0 and dist[2, 6] == 4
    assert dist[1, 1] >= INF and dist[1, 4] >= INF  # a box in a corner or against a wall cannot get back


def test_sokoban_levels_are_deterministic_xsb_assigned_and_solved():
    p = random_level(3)
    assert random_level(3).digest == p.digest and random_level(4).digest != p.digest
    assert p.shape == (10, 10) and len(p.movables) == 4 and p.robot_goal is None
    assert all(m.shape.cells == ((0, 0),) and m.start != m.goal for m in p.movables)
    again = parse_xsb(format_xsb([p]))[0]  # the goals are the XSB min-cost assignment
    assert [m.goal for m in again.movables] == [m.goal for m in p.movables]
    assert plan_problem(p, "flat").status == "unsolvable"
    solved(plan_problem(p, "sequential"), p)


@pytest.mark.slow
def test_sokoban_config_changes_the_level():
    small = random_level(0, SokobanConfig(size=8, boxes=2, min_free=20))
    assert small.shape == (8, 8) and len(small.movables) == 2


@pytest.mark.slow
def test_both_backends_plan_the_same_sequential_search():
    pytest.importorskip("ppp_jax.kernels")
    p = problem("tiny_nonlinear")
    ref, jax = plan_problem(p, "sequential", "reference"), plan_problem(p, "sequential", get_backend("jax"))
    assert (ref.moves, ref.counters) == (jax.moves, jax.counters)
    solved(jax, p)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [8, 10, 96, *range(100, 140)])
def test_sequential_agrees_with_exact_on_more_random_tiny_problems(seed):
    p = tiny_random(seed)
    if problem_errors(p):
        pytest.skip("the random goals overlap the robot's goal")
    exact, seq = plan_problem(p, "exact"), plan_problem(p, "sequential")
    assert seq.status == exact.status
    if seq.status == "solved":
        solved(seq, p)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(6))
def test_auto_solves_random_sokoban_levels(seed):
    p = random_level(seed)
    solved(plan_problem(p, "auto"), p)


# Found by a random search of the tiny generator (seed 8): ELPLAN-k finds no admissible perturbation,
# the sequential planner pushes A and B past each other.
BEYOND_ELPLAN_K = """
; name: beyond_elplan_k
[start]
############
#######   ##
#   ### A ##
#   ###   ##
#   #### ###
## ##### ###
# B #### ###
#         ##
#   ###@  ##
#######   ##
############

[goal]
############
#######   ##
#   ###   ##
#   ###   ##
# @A####B###
## ##### ###
#   #### ###
#         ##
#   ###   ##
#######   ##
############
"""


def test_sequential_solves_a_problem_that_elplan_k_cannot():
    from ppp_jax.io import parse_text

    p = parse_text(BEYOND_ELPLAN_K, "beyond.txt")
    assert plan_problem(p, "elplan-k", "reference").status == "unsolvable"
    result = plan_problem(p, "sequential", "reference")
    assert result.status == "solved" and replay(p, result.moves).ok
    auto = plan_problem(p, "auto", "reference")
    assert auto.status == "solved" and auto.counters["stage"] == AUTO_STAGES.index("sequential") + 1


# Like n10-0013 of the paper_tables problems: A and B side by side on a ledge, each standing where
# the other's only pusher would stand, so neither can ever move (the walls-only test cannot see it).
FROZEN_PAIR = """
; name: frozen_pair
[start]
##########
#@       #
#   AB   #
##########

[goal]
##########
#@       #
#  A   B #
##########
"""


def test_sequential_proves_a_frozen_pair_unsolvable_at_once():
    from ppp_jax.io import parse_text
    from ppp_jax.planners.sequential import frozen, frozen_off_goal

    p = parse_text(FROZEN_PAIR, "frozen.txt")
    assert frozen(p, p.start.anchors) == [0, 1] == frozen_off_goal(p, p.start.anchors)
    assert frozen(p, tuple(m.goal for m in p.movables)) == []  # apart, each can be pushed
    result = plan_problem(p, "sequential", "reference")
    assert result.status == "unsolvable" and "block each other's every push" in result.reason
    assert result.counters["expanded"] == 0 and plan_problem(p, "exact", "reference").status == "unsolvable"
    auto = plan_problem(p, "auto", "reference")  # ELPLAN, then straight to the sequential stage's proof
    assert auto.status == "unsolvable" and auto.counters["stage"] == AUTO_STAGES.index("sequential") + 1
    assert "elplan-k_solved" not in auto.facts and not auto.facts["elplan_solved"]


def test_the_assignment_bound_proves_at_once_that_two_boxes_cannot_share_one_reachable_goal():
    p = load_problem(Path(__file__).parent / "fixtures" / "groups" / "one_goal_for_two.txt")
    with_bound = plan_problem(p, "sequential")
    assert with_bound.status == "unsolvable" and with_bound.counters["expanded"] == 0
    assert "no assignment of the goals of group 'boxes'" in with_bound.reason
    auto = plan_problem(p, "auto")  # the ELPLAN stages' verdicts cover the problem's own assignment only
    assert (
        auto.status == "unsolvable"
        and "alone under this assignment of the groups' goals; elplan-k" in auto.reason
    )
    without = plan_sequential(p, get_backend("reference"), bound=False)
    assert without.status == "unsolvable" and without.counters["expanded"] > 100
    assert plan_problem(p, "exact").status == "unsolvable"


@pytest.mark.parametrize("seed", [9, 98, 101, 104])
def test_the_assignment_bound_is_a_lower_bound_above_the_least_distances(seed):
    """On tiny problems whose two boxes are one group: h at the start (bound on) is at least h with
    each box's least distance (bound off) and at most the optimal plan's cost (exact, unit costs)."""
    base = tiny_random(seed)
    p = dataclasses.replace(
        base, movables=tuple(dataclasses.replace(m, group="boxes") for m in base.movables)
    )
    ref = get_backend("reference")
    on, off = (estimates(p, ref, Costs(), SearchStats(), bound=b).h(p.start.anchors) for b in (True, False))
    exact = plan_problem(p, "exact")
    assert exact.status == "solved" and off <= on <= len(exact.moves)


def test_hard_levels_are_deterministic_beyond_elplan_and_solved_by_auto():
    cfg = hard_config(10, 4)
    p = random_level(0, cfg)
    assert random_level(0, cfg).digest == p.digest and len(p.movables) == 4
    assert plan_problem(p, "elplan", learn=True, assignments=1).status != "solved"
    solved(plan_problem(p, "auto"), p)


def test_anytime_search_returns_its_cheapest_plan_and_a_bound_that_meets_it_at_the_end():
    p = problem("one_aside")
    first = solved(plan_problem(p, "sequential"), p)
    best = solved(plan_problem(p, "sequential", anytime=True), p)
    assert first.counters["plans_found"] == 1 and best.counters["plans_found"] >= 2
    assert len(best.moves) < len(first.moves) and best.counters["plan_g"] < first.counters["plan_g"]
    assert first.counters["lower_bound"] <= first.counters["plan_g"]
    assert best.counters["lower_bound"] == best.counters["plan_g"]  # the open list ran out: the bound met it
    # a node budget that ends the search after its first plan: the best so far, not limit
    cut = solved(plan_problem(p, "sequential", anytime=True, node_budget=first.counters["expanded"] + 5), p)
    assert cut.counters["lower_bound"] <= cut.counters["plan_g"] <= first.counters["plan_g"]
    assert "search: " in cut.summary(p) and "lower bound" in cut.summary(p)


def tiny_group(seed: int) -> Problem:
    """Three interchangeable 1x1 boxes (one group) in a 7x7 room with a few random walls."""
    rng = np.random.default_rng(seed)
    walls = rng.random((7, 7)) < 0.08
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    free = [(int(r), int(c)) for r, c in np.argwhere(~walls)]
    while True:
        k = rng.permutation(len(free))[:7]
        boxes = tuple(
            Movable(n, Shape(((0, 0),)), free[k[1 + i]], free[k[4 + i]], "boxes") for i, n in enumerate("ABC")
        )
        p = Problem(f"group{seed}", walls, free[k[0]], None, boxes)
        if not problem_errors(p):
            return p


def agrees_on_groups(seed: int, pushes: str) -> None:
    """The sequential planner (assignment bound and its dead test; chain pushes without the bound)
    gives the exact planner's verdict on a grouped problem; plans replayed."""
    p = dataclasses.replace(tiny_group(seed), pushes=pushes)
    exact, seq = plan_problem(p, "exact"), plan_problem(p, "sequential")
    assert seq.status == exact.status, seq.reason
    if seq.status == "solved":
        solved(seq, p)


@pytest.mark.parametrize("pushes", ["single", "chain"])
@pytest.mark.parametrize("seed", [0, 1, 4])
def test_sequential_agrees_with_exact_on_grouped_boxes(seed, pushes):
    agrees_on_groups(seed, pushes)


@pytest.mark.slow
@pytest.mark.parametrize("pushes", ["single", "chain"])
@pytest.mark.parametrize("seed", range(5, 80))
def test_sequential_agrees_with_exact_on_more_grouped_boxes(seed, pushes):
    agrees_on_groups(seed, pushes)
