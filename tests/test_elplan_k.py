"""ELPLAN-k (LP_eps^k): solves what ELPLAN cannot (a goal-goal cycle, two perturbations of one movable),
is ELPLAN itself with k = 1 and no backtracking, and stops at its node budget."""

from __future__ import annotations

import pytest

from ppp_jax.backends import get_backend
from ppp_jax.io import parse_text
from ppp_jax.planners import plan_problem
from ppp_jax.planners.elplan_k import Bounds, plan_elplan_k
from ppp_jax.planners.timing import TimedBackend
from ppp_jax.simulate import replay

from .problems import TEXTS, problem

# Found by a random search of the tiny generator (seed 108): A's goal closes B's passage and B's goal
# closes A's, so the goal precedence graph has the cycle A -> B -> A and beta = 0 for both.
GOAL_GOAL = parse_text(
    """
; name: goal_goal
[start]
############
##   #######
##      @ ##
##   ##   ##
## #### A ##
## #### ####
# B ##   ###
#        ###
#   ##   ###
############

[goal]
############
##   #######
##        ##
##   ##   ##
##@####   ##
##A####B####
#   ##   ###
#        ###
#   ##   ###
############
""",
    "goal_goal.txt",
)

# Seed 297: the graph is acyclic but no push order works from the start, and no single perturbation
# helps (k = 1 fails); A must be moved aside twice.
TWICE = parse_text(
    """
; name: twice
[start]
############
##   #######
##   ##   ##
##@A ##   ##
### ###   ##
### #### ###
##   ###B###
##        ##
##   ##   ##
#######   ##
############

[goal]
############
##   #######
##   ##   ##
##   ##   ##
### ###   ##
### ####A###
##   ### ###
##        ##
##B  ##   ##
#######   ##
############
""",
    "twice.txt",
)


def perturbed(result) -> list[str]:
    return [s.movable for s in result.segments if s.kind == "perturb"]


def test_elplan_k_breaks_a_goal_goal_cycle_that_stops_elplan():
    elplan = plan_problem(GOAL_GOAL, "elplan", "reference")
    assert (elplan.status, elplan.failure) == ("unsolvable", "goal-goal cycle")
    result = plan_problem(GOAL_GOAL, "elplan-k", "reference")
    assert result.status == "solved" and result.problem_class == "eps-linear"
    assert replay(GOAL_GOAL, result.moves).ok
    assert perturbed(result) == ["A", "A"]  # moved aside twice
    assert result.counters["perturbation_depth"] == 2 and result.counters["perturbation_nodes"] >= 3


def test_elplan_k_perturbs_one_movable_twice_where_one_perturbation_is_not_enough():
    assert plan_problem(TWICE, "elplan", "reference").failure == "acyclic but LPLAN failed"
    strict = Bounds(1, relax=False)
    assert (
        plan_elplan_k(TWICE, TimedBackend(get_backend("reference")), bounds=strict).failure
        == "acyclic but LPLAN failed"
    )
    result = plan_problem(TWICE, "elplan-k", "reference", k=2)
    assert result.status == "solved" and replay(TWICE, result.moves).ok
    assert perturbed(result) == ["A", "A"] and result.counters["relaxed_nodes"] == 0  # the first pass did it
    far = plan_problem(TWICE, "elplan-k", "reference", k=1)  # or one relaxed perturbation, beyond eps
    assert far.status == "solved" and replay(TWICE, far.moves).ok
    assert perturbed(far) == ["A"] and far.counters["relaxed_nodes"] >= 2


@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=pytest.mark.slow) if n == "eight" else n for n in sorted(TEXTS)]
)
def test_k_1_without_backtracking_is_elplan(name):
    p = problem(name)
    elplan = plan_problem(p, "elplan", "reference")
    same = plan_elplan_k(p, TimedBackend(get_backend("reference")), bounds=Bounds(1, 10**6, backtrack=False))
    assert (same.status, same.problem_class, same.failure, same.moves) == (
        elplan.status,
        elplan.problem_class,
        elplan.failure,
        elplan.moves,
    )
    assert {k: same.counters[k] for k in elplan.counters} == elplan.counters


def test_the_node_budget_ends_the_search_with_limit():
    result = plan_problem(GOAL_GOAL, "elplan-k", "reference", perturbation_budget=1)
    assert (result.status, result.failure) == ("limit", "perturbation budget")
    assert (
        result.counters["perturbation_nodes"] == 2 and result.counters["relaxed_nodes"] == 1
    )  # one per pass


# Tiny generator seed 163 (two boxes): ELPLAN finds no admissible perturbation, and the strict search
# (every eps-perturbation, k = 2) is exhausted; the relaxed pass pushes a box beyond eps.
BEYOND_EPS = parse_text(
    """
; name: beyond_eps
[start]
############
##   ##   ##
##   A    ##
##   ##   ##
#######@####
####### ####
##   ## ####
## B     ###
##   #   ###
######   ###
############
############

[goal]
############
##   ##   ##
##    B   ##
##   ##   ##
####### ####
####### ####
##  A## ####
##       ###
## @ #   ###
######   ###
############
############
""",
    "beyond_eps.txt",
)


def test_the_relaxed_pass_solves_what_the_strict_search_cannot():
    backend = TimedBackend(get_backend("reference"))
    assert plan_problem(BEYOND_EPS, "elplan", "reference").failure == "no admissible perturbation within eps"
    strict = plan_elplan_k(BEYOND_EPS, backend, bounds=Bounds(relax=False))
    assert (strict.status, strict.counters["relaxed_nodes"]) == ("unsolvable", 0)
    result = plan_elplan_k(BEYOND_EPS, backend)
    assert result.status == "solved" and replay(BEYOND_EPS, result.moves).ok
    assert (
        result.counters["relaxed_nodes"] >= 1
        and result.counters["perturbation_nodes"] > strict.counters["perturbation_nodes"]
    )
