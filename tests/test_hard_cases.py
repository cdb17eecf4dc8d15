"""The hand-made hard cases of tests/fixtures/hard (issue 22): freeze deadlocks, dead squares,
corrals, tunnels, goal corridors, labelled swaps, chain pushes. Each gets its verdict from the
sequential and auto planners under a small budget (every plan replayed), the exact planner agrees
on the tiny ones, and the corral test changes no verdict and no plan, only the expansions."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from ppp_jax.backends import get_backend
from ppp_jax.io import load_problems
from ppp_jax.planners.auto import plan_auto
from ppp_jax.planners.exact import plan_exact
from ppp_jax.planners.sequential import Budget, plan_sequential
from ppp_jax.simulate import replay
from ppp_jax.world import Problem

HARD = Path(__file__).resolve().parent / "fixtures" / "hard"
CASES = yaml.safe_load((HARD / "cases.yaml").read_text())
REF = get_backend("reference")
#: A small budget: every case is settled in a few hundred expansions at most.
SMALL = Budget(nodes=2_000, seconds=20.0)


def case_problem(case: dict) -> Problem:
    """The case's problem: its file, or the level of that name in an XSB file."""
    return next(p for p in load_problems(HARD / case["file"]) if p.name == case["name"])


def replayed(problem: Problem, result) -> None:
    """The result is a plan the simulator replays to the goal."""
    assert result.status == "solved", result.reason
    run = replay(problem, result.moves)
    assert run.ok, run.reason


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_hard_case_gets_its_verdict_from_sequential_auto_and_exact(case):
    p = case_problem(case)
    for result in (plan_sequential(p, REF, budget=SMALL), plan_auto(p, REF, budget=SMALL)):
        assert result.status == case["expect"], result.reason
        if result.status == "solved":
            replayed(p, result)
    if case["exact"]:
        assert plan_exact(p, REF).status == case["expect"]


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_corral_test_keeps_verdict_and_plan_with_no_more_expansions(case):
    """The same verdict and plan with and without the corral test; the corral levels are unsolvable
    at the start by it (no expansion), while without it the search must expand states to prove it."""
    p = case_problem(case)
    on, off = plan_sequential(p, REF, budget=SMALL), plan_sequential(p, REF, budget=SMALL, corral=False)
    assert (on.status, on.moves) == (off.status, off.moves)
    assert on.counters["expanded"] <= off.counters["expanded"]
    if case["name"].startswith("corral_"):
        assert on.counters["expanded"] == 0 and "corral" in on.reason
        assert off.counters["expanded"] > 0 and "exhausted" in off.reason


def test_cases_cover_every_kind_and_both_verdicts():
    """The fixture set keeps a few of each kind the issue names, solvable and not."""
    names = [c["name"] for c in CASES]
    for kind in ("freeze", "dead", "corral", "tunnel", "goal", "chain", "swap"):
        assert sum(kind in n for n in names) >= 2, kind
    assert {c["expect"] for c in CASES} == {"solved", "unsolvable"}
    assert len(CASES) >= 30 and len(set(names)) == len(names)


def test_the_corral_option_reaches_the_planners_through_the_front_door():
    """``plan_problem(..., corral=False)`` (``ppp-jax plan --no-corral``) turns the corral test off
    in the sequential planner and in auto's sequential stage."""
    from ppp_jax.planners import plan_problem

    p = case_problem(next(c for c in CASES if c["name"] == "corral_three_boxes"))
    for planner in ("sequential", "auto"):
        on = plan_problem(p, planner, REF, node_budget=2_000, time_budget=20.0)
        off = plan_problem(p, planner, REF, node_budget=2_000, time_budget=20.0, corral=False)
        assert on.status == off.status == "unsolvable"
        assert "corral" in on.reason and "corral" not in off.reason
