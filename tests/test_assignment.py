"""Interchangeable movables in LPLAN and ELPLAN: goal assignments tried in order of the bound, verdicts
worded by what they cover, every plan replayed on the grouped problem."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from ppp_jax.errors import InputError
from ppp_jax.io import load_problem, parse_xsb
from ppp_jax.planners import plan_problem
from ppp_jax.planners.assignment import assignments, ranked
from ppp_jax.simulate import replay

#: Random Sokoban levels (sokoban.random_level, 8x8 with 3 boxes and 7x7 with 2, seeds 19 and 20):
#: the first is linear only under its second assignment by the bound, the second under none of its two.
SECOND = """\
########
#    ###
# #.  ##
#    $@#
#. $ ###
#  .$  #
#      #
########
"""
NONE = """\
#######
#  #  #
#@$   #
## $. #
#.  # #
#  #  #
#######
"""


@pytest.mark.parametrize("planner", ["lplan", "elplan"])
def test_a_level_linear_only_under_a_second_assignment_is_solved_and_the_first_verdict_says_so(planner):
    p = parse_xsb(SECOND, "second.xsb")[0]
    own = plan_problem(p, planner, assignments=1)
    assert own.status == "unsolvable" and own.reason.endswith("under this assignment of the groups' goals")
    result = plan_problem(p, planner)
    assert result.status == "solved" and result.facts["assignments"] == 2, result.reason
    run = replay(p, result.moves)  # judged by the grouped goal test: any box on any goal
    assert run.ok, run.reason
    assert [tuple(a) for a in run.final.anchors] != [m.goal for m in p.movables]  # not the XSB assignment


def test_a_verdict_under_every_assignment_says_so():
    p = parse_xsb(NONE, "none.xsb")[0]
    result = plan_problem(p, "lplan")
    assert result.status == "unsolvable" and result.facts["assignments"] == 2
    assert result.reason.endswith("under every assignment of the groups' goals (2)")
    assert plan_problem(p, "exact").status == "solved"  # solvable, by no linear plan


def test_assignments_come_cheapest_first_each_once_and_skip_unreachable_pairs():
    rng = np.random.default_rng(0)
    for _ in range(30):
        n = int(rng.integers(1, 6))
        cost = rng.integers(0, 10, (n, n)).astype(float)
        cost[rng.random((n, n)) < 0.2] = np.inf
        got = list(ranked(cost))
        every = sorted(
            t
            for t in (sum(cost[r, q[r]] for r in range(n)) for q in itertools.permutations(range(n)))
            if np.isfinite(t)
        )
        assert [t for t, _ in got] == every and len({cols for _, cols in got}) == len(got)
    p = parse_xsb(SECOND, "second.xsb")[0]
    goals = list(assignments(p))
    assert len(goals) == len(set(goals)) and all(sorted(g) == sorted(p.goal_anchors) for g in goals)


def test_the_assignment_cap_is_checked():
    p = parse_xsb(NONE, "none.xsb")[0]
    with pytest.raises(InputError, match=r"^--assignments: must be an integer >= 1, got 0$"):
        plan_problem(p, "lplan", assignments=0)


def test_verdicts_say_when_no_assignment_is_reachable_and_elplan_k_covers_its_own_only():
    p = load_problem(Path(__file__).parent / "fixtures" / "groups" / "one_goal_for_two.txt")
    assert plan_problem(p, "elplan").reason.endswith("(in none can each movable reach its goal alone)")
    assert plan_problem(p, "elplan-k").reason.endswith("under this assignment of the groups' goals")
