"""LPLAN's option ``learn`` (issue 15): the locked-set proof, nogoods with restarts, the paper modes untouched."""

from __future__ import annotations

import math

import pytest

from ppp_jax.backends import get_backend
from ppp_jax.generate import random_problem
from ppp_jax.io import parse_text
from ppp_jax.planners import plan_problem
from ppp_jax.planners.elplan import elplan_steps, plan_elplan
from ppp_jax.planners.lplan import PAPER_SEARCH, LinearSearch, SearchOptions, lplan_steps, plan_lplan
from ppp_jax.planners.precedence import build, empty_graph, find_cycle
from ppp_jax.planners.result import Counters
from ppp_jax.planners.scheduler import schedule
from ppp_jax.simulate import replay

from .test_scale import scale

#: S and V stand in a column with T beside them, T's goal where they stand: S and V cannot move
#: while T is there (every push of theirs needs a cell of the other or of T), T's goal is theirs:
#: none of the three can go first, so no linear plan exists, although every pair alone is fine
#: (the graphs are acyclic). A plan that moves T aside and back exists.
LOCK = """
; name: lock
[start]
##########
#        #
#   ST   #
#   VT   #
#        #
#        #
#        #
#@       #
##########

[goal]
##########
#        #
#   T    #
#   T    #
#   S    #
#        #
#   V    #
#@       #
##########
"""


def backend():
    pytest.importorskip("numba")
    return get_backend("numba")


def test_a_locked_set_is_proven_without_a_linear_plan_and_auto_plans_it():
    be, p = backend(), parse_text(LOCK)
    prec, _ = build(p, p.start, be)
    assert find_cycle(prec.mpg) is None  # no pairwise edge sees it
    learned = plan_lplan(p, be, options=SearchOptions(learn=True))
    assert learned.status == "unsolvable" and "'S', 'T', 'V' lock each other" in learned.reason
    # the verdict agrees with the exhaustive linear search: the null graph, every contact, no limit
    plain = LinearSearch(p, be, empty_graph(p.names), math.inf, Counters(), PAPER_SEARCH).run(p.start)
    assert plain.status == "unsolvable"
    auto = plan_problem(p, "auto", be)
    assert auto.status == "solved" and replay(p, auto.moves).ok and auto.problem_class != "linear"
    assert auto.facts["elplan_solved"] is False  # auto's ELPLAN stage learns, proves, and hands on


def test_learning_leaves_the_default_modes_alone():
    assert not SearchOptions().learn and not PAPER_SEARCH.learn


def test_learning_solves_what_chronological_plan_cannot_within_its_limit():
    """24 movables on a 32x32 rooms64 map (seed 0): chronological Plan() spends its 150 calls on the
    orders of movables far from the few that interact; learning restarts with those first."""
    be = backend()
    p = random_problem(scale.scaled("rooms64", 32, 24), 0, backend=be)
    assert plan_elplan(p, be, limit=150).status == "limit"
    learned = plan_elplan(p, be, limit=150, options=SearchOptions(learn=True))
    assert learned.status == "solved" and replay(p, learned.moves).ok
    assert learned.counters["plan_calls"] < 150
    # resumable as ever: scheduled beside another search, the same result
    lock = parse_text(LOCK)
    both = schedule(
        [
            elplan_steps(p, be.name, limit=150, options=SearchOptions(learn=True)),
            lplan_steps(lock, be.name, options=SearchOptions(learn=True)),
        ],
        be,
    )
    assert both[0].value.moves == learned.moves and "lock each other" in both[1].value.reason


@pytest.mark.slow
@pytest.mark.parametrize("n", [10, 16])
def test_learned_verdicts_equal_the_exhaustive_linear_search(n):
    """On rooms64 problems at 32x32 (null graph, so learning meets every failure), learning's
    verdict equals the exhaustive Plan()'s, and its proofs are among them (sound)."""
    be = backend()
    proofs = 0
    for seed in range(12):
        p = random_problem(scale.scaled("rooms64", 32, n), seed, backend=be)
        plain = LinearSearch(p, be, empty_graph(p.names), 20_000, Counters(), SearchOptions()).run(p.start)
        learned = plan_lplan(p, be, null_graph=True, limit=20_000, options=SearchOptions(learn=True))
        assert plain.status in ("solved", "unsolvable") and learned.status == plain.status, seed
        if learned.status == "solved":
            assert replay(p, learned.moves).ok
        proofs += "no linear plan exists" in (learned.reason or "")
    assert proofs > 0
