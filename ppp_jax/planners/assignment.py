"""Interchangeable movables in the precedence planners: goal assignments in order of their bound.

LPLAN and ELPLAN plan one goal per movable. A group's goals are a set (docs/world.md), so a verdict
of theirs holds only for the assignment planned. :func:`assignment_steps` runs the planner on the
problem's own assignment and, while it finds no plan, on the next assignments of the groups' goals
in order of the assignment bound (the sum of each movable's push distance to its goal, walls only,
robot anywhere: :func:`~ppp_jax.reference.anchor_distances`), enumerated by Murty's k-best method over
``scipy.optimize.linear_sum_assignment``; pairs a movable cannot reach even alone are never used
(no planner could place it there). The verdict says what it covers: "under this assignment" when
one was planned, "under each of the N assignments tried" or "under every assignment" otherwise.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable, Iterator
from dataclasses import replace

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..reference import anchor_distances
from ..vocab import INF
from ..world import Cell, Problem
from .result import PlanResult
from .scheduler import Deadline, Steps

#: The goal assignments LPLAN and ELPLAN try by default (the problem's own first).
DEFAULT_ASSIGNMENTS = 8

#: The cost of a pair that may not be used (a movable of another group, or one it cannot reach).
_BANNED = float("inf")


def grouped(problem: Problem) -> list[int]:
    """The movables (indices) of groups of two or more members: the ones an assignment permutes."""
    return [i for members in problem.groups.values() if len(members) > 1 for i in members]


def cost_matrix(problem: Problem, movers: list[int]) -> np.ndarray:
    """``(k, k)`` float: the push distance from mover ``a``'s start to mover ``b``'s goal when both are
    of one group and it is possible, else inf."""
    cost = np.full((len(movers), len(movers)), _BANNED)
    for a, i in enumerate(movers):
        m = problem.movables[i]
        dist = anchor_distances(problem.walls, m.shape, m.start)
        for b, j in enumerate(movers):
            other = problem.movables[j]
            if other.group == m.group and dist[other.goal] < INF:
                cost[a, b] = float(dist[other.goal])
    return cost


def _best(
    cost: np.ndarray, forced: tuple[tuple[int, int], ...], banned: frozenset
) -> tuple[float, tuple] | None:
    """The cheapest assignment (row -> column tuple) with the ``forced`` pairs and none of ``banned``."""
    c = cost.copy()
    for r, col in banned:
        c[r, col] = _BANNED
    for r, col in forced:
        keep = c[r, col]
        c[r, :] = _BANNED
        c[:, col] = _BANNED
        c[r, col] = keep
    finite = np.isfinite(c)
    big = 1.0 + len(c) * float(c[finite].max(initial=0.0))
    rows, cols = linear_sum_assignment(np.where(finite, c, big))
    if not finite[rows, cols].all():
        return None
    return float(c[rows, cols].sum()), tuple(int(v) for v in cols)


def ranked(cost: np.ndarray) -> Iterator[tuple[float, tuple[int, ...]]]:
    """Every feasible assignment of ``cost`` (finite entries only), cheapest first (Murty 1968:
    each answer's subspace split on its pairs; ties in generation order)."""
    tie = itertools.count()
    first = _best(cost, (), frozenset())
    heap = [] if first is None else [(first[0], next(tie), first[1], (), frozenset())]
    while heap:
        total, _, cols, forced, banned = heapq.heappop(heap)
        yield total, cols
        fixed = dict(forced)
        free_rows = [r for r in range(len(cols)) if r not in fixed]
        for k, r in enumerate(free_rows):
            sub_forced = forced + tuple((q, cols[q]) for q in free_rows[:k])
            sub_banned = banned | {(r, cols[r])}
            found = _best(cost, sub_forced, sub_banned)
            if found is not None:
                heapq.heappush(heap, (found[0], next(tie), found[1], sub_forced, sub_banned))


def assignments(problem: Problem) -> Iterator[tuple[Cell | None, ...]]:
    """Each movable's goal under every feasible assignment of the groups' goals, cheapest first by the
    assignment bound (the problem's own assignment wherever it ranks)."""
    movers = grouped(problem)
    goals = problem.goal_anchors
    for _, cols in ranked(cost_matrix(problem, movers)):
        out = list(goals)
        for a, b in enumerate(cols):
            out[movers[a]] = goals[movers[b]]
        yield tuple(out)


def assigned(problem: Problem, goals: tuple[Cell | None, ...]) -> Problem:
    """``problem`` with each movable's goal set to ``goals`` (its groups kept: the goal set is the same)."""
    return replace(
        problem, movables=tuple(replace(m, goal=g) for m, g in zip(problem.movables, goals, strict=True))
    )


def one_assignment(problem: Problem, result: PlanResult) -> PlanResult:
    """``result`` of a planner run on ``problem``'s own assignment only, its verdict worded so."""
    if not grouped(problem) or result.status == "solved" or result.reason is None:
        return result
    return replace(result, reason=f"{result.reason} under this assignment of the groups' goals")


def assignment_steps(
    problem: Problem,
    run: Callable[[Problem, float | None], Steps[PlanResult]],
    limit: int = DEFAULT_ASSIGNMENTS,
    seconds: float | None = None,
) -> Steps[PlanResult]:
    """``run(problem, seconds left)`` on the problem's own assignment, then, while no plan is found,
    on the next ones by the bound (at most ``limit`` runs in all, all within ``seconds``: None, no
    limit); the first plan found, or the first run's result with its reason worded by what the runs
    cover. The counters and timings are summed over the runs; fact ``assignments`` is the number of
    runs (only on a problem with groups)."""
    deadline = Deadline.start(seconds)
    first = yield from run(problem, seconds)
    if not grouped(problem) or first.status == "solved":
        return first
    results, more, own = [first], False, False
    for goals in assignments(problem):
        if goals == problem.goal_anchors:
            own = True  # the problem's own assignment is one each movable can reach alone
            continue
        if len(results) >= limit or deadline.passed():
            more = True
            break
        left = None if seconds is None else max(deadline.left(), 1e-3)
        results.append((yield from run(assigned(problem, goals), left)))
        if results[-1].status == "solved":
            break
    last = results[-1]
    counters = {k: sum(r.counters.get(k, 0) for r in results) for k in first.counters}
    timings = {k: sum(r.timings.get(k, 0.0) for r in results) for k in first.timings}
    facts = {**first.facts, "assignments": len(results)}
    if last.status == "solved":
        return replace(last, counters=counters, timings=timings, facts=facts)
    n = len(results)
    if n == 1 and not more:
        scope = "under every assignment of the groups' goals (" + (
            "the only one in which each movable can reach its goal alone)"
            if own
            else "in none can each movable reach its goal alone)"
        )
    elif n == 1:
        scope = "under this assignment of the groups' goals"
    elif more:
        scope = f"under each of the {n} assignments of the groups' goals tried (the cheapest by the bound; more exist)"
    else:
        scope = f"under every assignment of the groups' goals ({n})"
    status = "limit" if any(r.status == "limit" for r in results) else first.status
    return replace(
        first,
        status=status,
        reason=f"{first.reason} {scope}",
        counters=counters,
        timings=timings,
        facts=facts,
    )
