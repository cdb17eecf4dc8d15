"""``auto``: PPP's speed where PPP suffices, completeness where it does not.

The stages of :data:`~ppp_jax.vocab.AUTO_STAGES` run in order until one solves the problem:
ELPLAN (bounded by its Plan() call limit, n**3 by default), ELPLAN-k (bounded by its perturbation
budget), then the sequential planner; the Plan() of both ELPLANs with option ``learn`` (see
:mod:`~ppp_jax.planners.learn`: with many movables a chronological Plan() fails on interactions of
three or more movables that the pairwise graphs miss). The budget split: the whole run has
``budget.seconds`` of wall time (:data:`~ppp_jax.planners.sequential.DEFAULT_TIME_BUDGET` by default);
ELPLAN may spend all of it (it stops at its Plan() call limit, or with ``limit`` when the time is up,
checked before each perturbation and at every Plan() call); ELPLAN-k stops (``limit``) at its node
budget or when it has spent :data:`ELPLAN_K_SHARE` of the seconds left (checked at each perturbation
node and Plan() call), and the sequential stage gets the seconds left (and the full node budget); a
stage is skipped when no time is left.
Under chain pushes (``pushes: chain``) only the sequential stage runs: the precedence-graph planners
are SP^1-only. ELPLAN-k is also skipped when the start is dead by the sequential planner's pairwise test
(:func:`~ppp_jax.planners.sequential.frozen_off_goal`: movables that block each other's every push,
one off its goal) or, with ``corral``, by its corral test (:func:`~ppp_jax.planners.pruning.cornered_start`),
which the sequential stage then reports at once as ``unsolvable``.
:func:`stages` is the one place that lists them. The result is the
solving stage's, with planner ``auto``, the counters and timings of every stage tried summed, the
counter ``stage`` (the 1-based index in AUTO_STAGES of the stage whose result it is) and the facts
``<stage>_solved`` of each stage tried.

No plan: the last stage's status (``unsolvable`` from the complete sequential stage means the
search space was exhausted; ``limit`` when the budget ran out), with every stage's reason.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

from ..backends import Backend
from ..queries import Costs
from ..vocab import AUTO_STAGES, AutoStage
from ..world import Problem
from .assignment import one_assignment
from .elplan import DEFAULT_EPS, plan_elplan
from .elplan_k import DEFAULT_BOUNDS, Bounds, plan_elplan_k
from .lplan import DEFAULT_SEARCH, SearchOptions
from .pruning import cornered_start
from .result import PlanResult
from .sequential import DEFAULT_BUDGET, Budget, frozen_off_goal, plan_sequential

#: The share of the seconds left that ELPLAN-k may spend (checked at each perturbation node), so
#: the complete sequential stage keeps the rest.
ELPLAN_K_SHARE = 0.5

#: One stage: ``(problem, backend, costs, budget left) -> result``.
Runner = Callable[[Problem, Backend, Costs, Budget], PlanResult]


@dataclass(frozen=True)
class Stage:
    name: AutoStage
    run: Runner


def stages(
    limit: int | None = None,
    eps: float = DEFAULT_EPS,
    options: SearchOptions = DEFAULT_SEARCH,
    bounds: Bounds = DEFAULT_BOUNDS,
    bound: bool = True,
    corral: bool = True,
) -> tuple[Stage, ...]:
    """The stages in AUTO_STAGES order; ``bound`` and ``corral``: the sequential stage's assignment
    bound and corral test."""

    learning = replace(options, learn=True)

    def elplan(problem: Problem, backend: Backend, costs: Costs, budget: Budget) -> PlanResult:
        return one_assignment(
            problem, plan_elplan(problem, backend, costs, limit, False, eps, learning, budget.seconds)
        )

    def elplan_k(problem: Problem, backend: Backend, costs: Costs, budget: Budget) -> PlanResult:
        share = budget.seconds * ELPLAN_K_SHARE
        capped = replace(bounds, seconds=share if bounds.seconds is None else min(bounds.seconds, share))
        return one_assignment(
            problem, plan_elplan_k(problem, backend, costs, limit, False, eps, learning, capped)
        )

    def sequential(problem: Problem, backend: Backend, costs: Costs, budget: Budget) -> PlanResult:
        return plan_sequential(problem, backend, costs, budget, bound=bound, corral=corral)

    return (Stage("elplan", elplan), Stage("elplan-k", elplan_k), Stage("sequential", sequential))


def summed(results: list[PlanResult], attr: str) -> dict:
    """The ``counters`` or ``timings`` of ``results`` added key by key."""
    out: dict = {}
    for r in results:
        for k, v in getattr(r, attr).items():
            out[k] = out.get(k, 0) + v
    return out


def plan_auto(
    problem: Problem,
    backend: Backend,
    costs: Costs = Costs(),
    limit: int | None = None,
    eps: float = DEFAULT_EPS,
    budget: Budget = DEFAULT_BUDGET,
    options: SearchOptions = DEFAULT_SEARCH,
    bounds: Bounds = DEFAULT_BOUNDS,
    bound: bool = True,
    corral: bool = True,
) -> PlanResult:
    """The first stage's plan that solves ``problem``, or why none did (see the module docstring);
    ``bound`` and ``corral`` as in :func:`~ppp_jax.planners.sequential.plan_sequential`."""
    deadline = time.perf_counter() + budget.seconds
    results: list[PlanResult] = []
    names: list[AutoStage] = []
    chain = problem.pushes == "chain"
    dead = bool(frozen_off_goal(problem, problem.start.anchors)) or (corral and bool(cornered_start(problem)))
    for stage in stages(limit, eps, options, bounds, bound, corral):
        if chain and stage.name != "sequential":
            continue  # the precedence-graph planners are SP^1-only
        if dead and stage.name == "elplan-k":
            continue  # no perturbation can help: the sequential stage proves it unsolvable
        left = deadline - time.perf_counter()
        if results and left <= 0:
            break
        names.append(stage.name)
        results.append(stage.run(problem, backend, costs, replace(budget, seconds=max(left, 1e-3))))
        if results[-1].status == "solved":
            break
    last = results[-1]
    facts = {k: v for r in results for k, v in r.facts.items()}
    facts.update({f"{n}_solved": r.status == "solved" for n, r in zip(names, results, strict=True)})
    counters = {**summed(results, "counters"), "stage": AUTO_STAGES.index(names[-1]) + 1}
    reason = None
    if last.status != "solved":
        reason = "; ".join(f"{n}: {r.reason}" for n, r in zip(names, results, strict=True))
        if names[-1] != AUTO_STAGES[-1]:
            reason += (
                f"; time budget of {budget.seconds:g} s spent before the "
                f"{AUTO_STAGES[AUTO_STAGES.index(names[-1]) + 1]} stage"
            )
    status = last.status if last.status == "solved" or names[-1] == AUTO_STAGES[-1] else "limit"
    return replace(
        last,
        status=status,
        planner="auto",
        reason=reason,
        counters=counters,
        timings=summed(results, "timings"),
        facts=facts,
    )
