"""ELPLAN-k (LP_eps^k): Perturb-Configuration as a bounded search instead of one greedy pass.

ELPLAN perturbs the reachable unhandled movable of largest beta to the first admissible anchor of
its epsilon-neighbourhood, again until the maximal precedence graph is acyclic, then runs LPLAN; it
never backtracks. ELPLAN-k searches the same moves depth first:

- at a node whose graph has a cycle, the candidates are the reachable movables perturbed fewer than
  ``k`` times, those of beta > 0 first in ELPLAN's Select() order (largest beta, then the robot's
  distance, then problem order), then those of beta = 0 that lie on a cycle of the graph (a movable
  at its goal, or one whose goal edges close a goal-goal cycle, can be moved aside), by distance;
  each candidate's admissible anchors (Perturb()'s conditions, in cost order) are its children;
- at a node whose graph is acyclic LPLAN runs; if it fails there, every reachable movable perturbed
  fewer than ``k`` times is a candidate (the graph is only a necessary test of linearity);
- a configuration (anchors and robot cell) is visited once; the search stops at ``budget``
  perturbation nodes (status ``limit``, failure ``perturbation budget``).

With ``k = 1`` and ``backtrack=False`` only the first candidate of beta > 0 and its first admissible
anchor are tried: exactly ELPLAN (same plans, same counters; a test checks it). Deterministic.
Counters beyond ELPLAN's: ``perturbation_nodes`` (nodes visited), ``perturbation_depth`` (the
perturbations of the plan found) and ``perturbation_backtracks``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import networkx as nx

from ..backends import Backend
from ..queries import Costs
from ..vocab import Failure
from ..world import Problem
from .assemble import join, realize
from .elplan import DEFAULT_EPS, Perturbation, admissible_anchors, perturbations
from .geometry import by_distance, reachable_movables
from .lplan import (
    DEFAULT_SEARCH,
    LinearSearch,
    Outcome,
    SearchOptions,
    call_limit,
    not_linear,
    pushes,
    search_failure,
)
from .precedence import build, empty_graph, find_cycle, obstruction
from .result import Counters, PlanResult, timed, zero_timings

#: Default perturbations of one movable, and perturbation nodes per problem.
DEFAULT_K = 2
DEFAULT_BUDGET = 64


@dataclass(frozen=True)
class Bounds:
    """How far ELPLAN-k searches: ``k`` perturbations per movable, ``budget`` nodes, ``backtrack``."""

    k: int = DEFAULT_K
    budget: int = DEFAULT_BUDGET
    backtrack: bool = True

    def __post_init__(self) -> None:
        if self.k < 1 or self.budget < 1:
            raise ValueError(f"k and budget must be at least 1, got {self.k} and {self.budget}")


#: The default bounds: k = 2, 64 nodes, backtracking.
DEFAULT_BOUNDS = Bounds()


class BudgetReached(Exception):
    """The search was about to visit more than ``budget`` perturbation nodes."""


@dataclass(frozen=True)
class Found:
    """A solved node: its perturbation state and LPLAN's outcome from it."""

    state: Perturbation
    outcome: Outcome


class PerturbSearch:
    """The depth-first search over perturbations; LPLAN's counters accumulate into ``counters``."""

    def __init__(self, problem: Problem, backend: Backend, costs: Costs, eps: float, bounds: Bounds,
                 graph_search: Callable[[Perturbation], Outcome], counters: Counters) -> None:
        self.problem, self.backend, self.costs, self.eps = problem, backend, costs, eps
        self.bounds, self.linear, self.counters = bounds, graph_search, counters
        self.nodes = self.backtracks = 0
        self.seen: set[tuple] = set()
        #: The first failure met, and the last LPLAN outcome that did not solve (for the reason).
        self.failure: Failure | None = None
        self.lplan: Outcome | None = None
        #: The last node visited (where a search without backtracking stopped).
        self.last: Perturbation | None = None

    def run(self, state: Perturbation) -> Found | None:
        """The first solved node below ``state`` (depth first), or None; BudgetReached past the budget."""
        key = (state.config.anchors, state.config.robot)
        if key in self.seen:
            return None
        self.seen.add(key)
        if self.nodes >= self.bounds.budget:
            raise BudgetReached
        self.nodes += 1
        self.last = state
        cyclic = obstruction(state.prec) is not None
        if not cyclic:
            outcome = self.linear(state)
            if outcome.status == "solved":
                return Found(state, outcome)
            self.lplan = outcome
            self.note(search_failure(outcome))
            if not self.bounds.backtrack:
                return None
        candidates = self.candidates(state, cyclic)
        if not candidates:
            self.note(self.stop_reason(state))
            return None
        for index in candidates:
            anchors = admissible_anchors(self.problem, self.backend, self.costs, state, index, self.eps,
                                         self.counters)
            if isinstance(anchors, str):
                self.note(anchors)
                if not self.bounds.backtrack:
                    return None
                continue
            for child in perturbations(self.problem, self.backend, self.costs, state, index, anchors, self.counters):
                found = self.run(child)
                if found is not None or not self.bounds.backtrack:
                    return found
                self.backtracks += 1
            if not self.bounds.backtrack:
                self.note("no admissible perturbation within eps")
                return None
        return None

    def candidates(self, state: Perturbation, cyclic: bool) -> list[int]:
        """The movables to perturb at ``state``, in order (see the module docstring)."""
        p, prec = self.problem, state.prec
        names = p.names
        pool = [i for i in reachable_movables(p, state.config) if state.handled.count(names[i]) < self.bounds.k]
        blocking = sorted(by_distance(p, state.config, [i for i in pool if prec.beta(names[i]) > 0]),
                          key=lambda i: -prec.beta(names[i]))  # stable: distance, then order, within a beta
        if not self.bounds.backtrack:
            return blocking[:1]
        if cyclic:
            on_cycle = {n for scc in nx.strongly_connected_components(prec.mpg) if len(scc) > 1 for n in scc}
            rest = [i for i in pool if prec.beta(names[i]) == 0 and names[i] in on_cycle]
        else:
            rest = [i for i in pool if prec.beta(names[i]) == 0]
        return blocking + by_distance(p, state.config, rest)

    def stop_reason(self, state: Perturbation) -> Failure:
        """Why a node has no candidate: a goal-goal cycle, or no reachable movable that could help."""
        if obstruction(state.prec) is None:
            return "acyclic but LPLAN failed"
        return "goal-goal cycle" if find_cycle(state.prec.gpg) is not None else "no reachable blocker"

    def note(self, failure: Failure) -> None:
        if self.failure is None:
            self.failure = failure


def plan_elplan_k(problem: Problem, backend: Backend, costs: Costs = Costs(), limit: int | None = None,
                  null_graph: bool = False, eps: float = DEFAULT_EPS, options: SearchOptions = DEFAULT_SEARCH,
                  bounds: Bounds = DEFAULT_BOUNDS) -> PlanResult:
    """ELPLAN-k: the graphs, the perturbation search (LPLAN at every acyclic node), the plan.

    No plan: ``unsolvable`` when a movable is stuck even alone or the search is exhausted (the
    ``failure`` is the first one met), ``limit`` at the perturbation budget. ``limit`` caps each
    LPLAN run's Plan() calls (default n**3).
    """
    counters, timings = Counters(), zero_timings()
    with timed(timings, "precedence_s"):
        prec, calls = build(problem, problem.start, backend)
    counters.is_pushable_calls += calls
    facts = {"graph_acyclic": find_cycle(prec.mpg) is None}
    max_calls = call_limit(problem, limit)

    def linear(state: Perturbation) -> Outcome:
        graph = empty_graph(problem.names) if null_graph else state.prec.mpg
        with timed(timings, "search_s"):
            return LinearSearch(problem, backend, graph, max_calls, counters, options).run(state.config)

    search = PerturbSearch(problem, backend, costs, eps, bounds, linear, counters)

    def extra() -> dict[str, int]:
        return {**counters.as_dict(), "perturbation_nodes": search.nodes,
                "perturbation_backtracks": search.backtracks}

    def count(state: Perturbation) -> None:
        counters.perturbed_movables = len(set(state.handled))
        counters.perturbation_pushes = sum(ch.isupper() for leg in state.legs for ch in leg.moves)

    def unsolved(status: str, reason: str, failure: Failure) -> PlanResult:
        return PlanResult(status, "elplan-k", backend.name, problem_class="unsolved", reason=reason,
                          failure=failure, counters=extra(), timings=timings, facts=facts)

    if prec.stuck:
        return unsolved("unsolvable", not_linear(prec.stuck, None), "stuck alone")
    started = timings["search_s"]
    try:
        with timed(timings, "perturb_s"):
            found = search.run(Perturbation(problem.start, prec))
    except BudgetReached:
        timings["perturb_s"] -= timings["search_s"] - started
        return unsolved("limit", f"perturbation budget of {bounds.budget} nodes reached", "perturbation budget")
    timings["perturb_s"] -= timings["search_s"] - started  # the LPLAN runs inside are search time
    if found is None:
        failure = search.failure or "acyclic but LPLAN failed"
        count(search.last or Perturbation(problem.start, prec))
        return unsolved("limit" if failure == "limit" else "unsolvable", f"no perturbation sequence within k={bounds.k}, eps={eps:g} "
                        f"({search.nodes} nodes) made the problem linear", failure)
    state = found.state
    count(state)
    with timed(timings, "paths_s"):
        legs = realize(pushes(problem, found.outcome.choices), backend, costs)
    moves, segments = join([*state.legs, *legs])
    return PlanResult("solved", "elplan-k", backend.name, moves, segments, "eps-linear" if state.handled else "linear",
                      counters={**extra(), "perturbation_depth": len(state.handled)}, timings=timings, facts=facts)
