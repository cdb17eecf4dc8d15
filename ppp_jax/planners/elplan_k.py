"""ELPLAN-k (LP_eps^k): Perturb-Configuration as a bounded search instead of one greedy pass.

Where ELPLAN perturbs one movable at a time greedily and never backtracks, ELPLAN-k searches the
same moves depth first (each movable perturbed at most ``k`` times, LPLAN at every acyclic node, a
configuration visited once, at most ``budget`` nodes), then, if that finds nothing, a second pass
that also tries *relaxed* perturbations (any reachable anchor that makes progress on a cycle or
opens a region). With ``k = 1`` and ``backtrack=False`` it is exactly ELPLAN. See docs/planners.md,
"ELPLAN-k".
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import networkx as nx
import numpy as np
from scipy import ndimage

from ..backends import Backend
from ..queries import Costs, PushQuery
from ..vocab import Failure
from ..world import Cell, Config, Problem, freeze
from .assemble import join, realize
from .elplan import DEFAULT_EPS, Perturbation, admissible_anchors, conditions_met, moved, perturbations
from .geometry import by_distance, others, reachable_movables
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
from .pairs import PairOracle
from .precedence import answers_steps, build, empty_graph, find_cycle, gpg_test, ipg_test, obstruction
from .result import Counters, PlanResult, timed, zero_timings
from .scheduler import NO_DEADLINE, Deadline, drive

#: Default perturbations of one movable, and perturbation nodes per problem (per pass).
DEFAULT_K = 2
DEFAULT_BUDGET = 64
#: Relaxed perturbations tried per movable at a node of the second pass, and how many of its
#: anchors (in cost order) are tested for progress in one IsPushable batch.
RELAXED_PER_MOVABLE = 3
RELAXED_CHUNK = 64


@dataclass(frozen=True)
class Bounds:
    """How far ELPLAN-k searches: ``k`` perturbations per movable, ``budget`` nodes per pass,
    ``backtrack``, ``relax`` (the second pass with relaxed perturbations; only when backtracking) and
    ``seconds`` (wall time for both passes, half of it for the first when a second follows, checked at
    each node; None: no limit, deterministic)."""

    k: int = DEFAULT_K
    budget: int = DEFAULT_BUDGET
    backtrack: bool = True
    relax: bool = True
    seconds: float | None = None

    def __post_init__(self) -> None:
        if self.k < 1 or self.budget < 1:
            raise ValueError(f"k and budget must be at least 1, got {self.k} and {self.budget}")


#: The default bounds: k = 2, 64 nodes per pass, backtracking, the relaxed pass.
DEFAULT_BOUNDS = Bounds()


class BudgetReached(Exception):
    """The search was about to visit more than ``budget`` perturbation nodes, or its time was up."""


@dataclass(frozen=True)
class Found:
    """A solved node: its perturbation state and LPLAN's outcome from it."""

    state: Perturbation
    outcome: Outcome


class PerturbSearch:
    """The depth-first search over perturbations; LPLAN's counters accumulate into ``counters``."""

    def __init__(
        self,
        problem: Problem,
        backend: Backend,
        costs: Costs,
        eps: float,
        bounds: Bounds,
        graph_search: Callable[[Perturbation], Outcome],
        counters: Counters,
    ) -> None:
        self.problem, self.backend, self.costs, self.eps = problem, backend, costs, eps
        self.bounds, self.linear, self.counters = bounds, graph_search, counters
        self.nodes = self.backtracks = 0
        self.seen: set[tuple] = set()
        #: The second pass: relaxed perturbations first at every node; its nodes count from ``floor``.
        self.relaxed = False
        self.floor = 0
        #: When the pass stops (``time.perf_counter()``); set per pass by :func:`plan_elplan_k`.
        self.deadline = math.inf
        #: When the whole search stops (both passes and the LPLAN runs inside).
        self.overall = NO_DEADLINE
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
        if (
            self.nodes - self.floor >= self.bounds.budget
            or time.perf_counter() > self.deadline
            or self.overall.passed()
        ):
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
        strict: dict[int, list[Cell] | Failure] = {}

        def anchors_of(index: int) -> list[Cell] | Failure:
            if index not in strict:
                strict[index] = admissible_anchors(
                    self.problem, self.backend, self.costs, state, index, self.eps, self.counters
                )
            return strict[index]

        # the second pass tries the relaxed moves first where the strict step is stuck (Select()'s movable
        # has no admissible anchor), else after the strict ones
        stuck = not candidates or isinstance(anchors_of(candidates[0]), str)
        if self.relaxed and stuck and (found := self.relaxed_search(state)) is not None:
            return found
        if not candidates:
            self.note(self.stop_reason(state))
            return None
        for index in candidates:
            anchors = anchors_of(index)
            if isinstance(anchors, str):
                self.note(anchors)
                if not self.bounds.backtrack:
                    return None
                continue
            for child in perturbations(
                self.problem, self.backend, self.costs, state, index, anchors, self.counters
            ):
                found = self.run(child)
                if found is not None or not self.bounds.backtrack:
                    return found
                self.backtracks += 1
            if not self.bounds.backtrack:
                self.note("no admissible perturbation within eps")
                return None
        if self.relaxed and not stuck:
            return self.relaxed_search(state)
        return None

    def relaxed_search(self, state: Perturbation) -> Found | None:
        """The first solved node below the relaxed children of ``state``, or None."""
        for child in self.relaxed_children(state):
            found = self.run(child)
            if found is not None:
                return found
            self.backtracks += 1
        return None

    def candidates(self, state: Perturbation, cyclic: bool) -> list[int]:
        """The movables to perturb at ``state``, in order (docs/planners.md, "ELPLAN-k")."""
        p, prec = self.problem, state.prec
        names = p.names
        pool = [
            i for i in reachable_movables(p, state.config) if state.handled.count(names[i]) < self.bounds.k
        ]
        blocking = sorted(
            by_distance(p, state.config, [i for i in pool if prec.beta(names[i]) > 0]),
            key=lambda i: -prec.beta(names[i]),
        )  # stable: distance, then order, within a beta
        if not self.bounds.backtrack:
            return blocking[:1]
        if cyclic:
            on_cycle = {n for scc in cycle_components(prec.mpg) for n in scc}
            rest = [i for i in pool if prec.beta(names[i]) == 0 and names[i] in on_cycle]
        else:
            rest = [i for i in pool if prec.beta(names[i]) == 0]
        return blocking + by_distance(p, state.config, rest)

    def relaxed_children(self, state: Perturbation) -> Iterator[Perturbation]:
        """The relaxed perturbations of ``state`` (docs/planners.md, "ELPLAN-k"): per reachable movable
        perturbed fewer than ``k`` times (those on a cycle first, then by distance), its cheapest
        anchors that make progress and meet conditions (1)+(2) and (4)."""
        p, config, names = self.problem, state.config, self.problem.names
        components = cycle_components(state.prec.mpg)
        on_cycle = {n for scc in components for n in scc}
        pool = [i for i in reachable_movables(p, config) if state.handled.count(names[i]) < self.bounds.k]
        pool = sorted(by_distance(p, config, pool), key=lambda i: names[i] not in on_cycle)
        reach = robot_region(p, config)
        wide = float(sum(p.shape))  # beyond every anchor of the grid
        for i in pool:
            m, anchor = p.movables[i], config.anchors[i]
            grid = freeze(p, config, others(p, i))
            hood = self.backend.neighbourhoods(
                [PushQuery(grid, m.shape, anchor, anchor, config.robot)], wide, self.costs
            )[0]
            cycle = next((scc for scc in components if names[i] in scc), None)
            found = 0
            anchors = [c for c in hood if c != anchor]
            for at in range(0, len(anchors), RELAXED_CHUNK):
                chunk = anchors[at : at + RELAXED_CHUNK]
                leaves = self.leaves_cycle(state, i, cycle, chunk) if cycle else [False] * len(chunk)
                progress = [
                    c for c, out in zip(chunk, leaves, strict=True) if out or opens(p, config, reach, i, c)
                ]
                for c in self.admissible(config, i, progress, state.prec.oracle):
                    child = next(
                        perturbations(p, self.backend, self.costs, state, i, [c], self.counters), None
                    )
                    if child is not None:
                        yield child
                        found += 1
                        if found == RELAXED_PER_MOVABLE:
                            break
                if found == RELAXED_PER_MOVABLE:
                    break

    def leaves_cycle(
        self, state: Perturbation, index: int, cycle: set[str], anchors: list[Cell]
    ) -> list[bool]:
        """Per anchor: whether movable ``index`` moved there is on no cycle with the movables of
        ``cycle`` (its IPG in-edges and GPG out-edges among them recomputed in ONE IsPushable batch;
        its IPG out-edges dropped, as conditions (1)+(2) will ensure)."""
        p, name = self.problem, self.problem.names[index]
        peers = [j for j in others(p, index) if p.names[j] in cycle]
        tests = [
            [
                t
                for j in peers
                for t in (
                    ipg_test(p, moved(state.config, index, c), index, j),
                    *(
                        (gpg_test(p, moved(state.config, index, c), index, j),)
                        if p.movables[j].goal is not None
                        else ()
                    ),
                )
            ]
            for c in anchors
        ]
        flat = [t for ts in tests for t in ts]
        self.counters.is_pushable_calls += len(flat)
        answers = drive(answers_steps(p, flat, state.prec.oracle), self.backend)
        base = state.prec.mpg.subgraph(cycle).copy()
        base.remove_edges_from([e for e in list(base.edges) if name in e])
        base.add_edges_from(
            (a, b) for a, b in state.prec.gpg.subgraph(cycle).edges if b == name
        )  # GPG in-edges stay
        out, k = [], 0
        for ts in tests:
            graph = base.copy()
            graph.add_edges_from(t.edge for t, ok in zip(ts, answers[k : k + len(ts)], strict=True) if not ok)
            k += len(ts)
            out.append(not any(name in scc for scc in cycle_components(graph)))
        return out

    def admissible(
        self, config: Config, index: int, anchors: list[Cell], oracle: PairOracle | None = None
    ) -> list[Cell]:
        """The ``anchors`` of movable ``index`` that meet Perturb()'s conditions (1)+(2) and (4), in order
        (ONE IsPushable batch; ``oracle``: the graphs' shortcuts, the same answers)."""
        return conditions_met(self.problem, self.backend, config, index, anchors, self.counters, oracle)

    def stop_reason(self, state: Perturbation) -> Failure:
        """Why a node has no candidate: a goal-goal cycle, or no reachable movable that could help."""
        if obstruction(state.prec) is None:
            return "acyclic but LPLAN failed"
        return "goal-goal cycle" if find_cycle(state.prec.gpg) is not None else "no reachable blocker"

    def note(self, failure: Failure) -> None:
        if self.failure is None:
            self.failure = failure


def robot_region(problem: Problem, config: Config) -> np.ndarray:
    """``(H, W)`` bool: the robot's free-space component at ``config`` (every movable an obstacle)."""
    labels, _ = ndimage.label(~freeze(problem, config, range(len(problem.movables))))
    return labels == labels[config.robot]


def opens(problem: Problem, config: Config, reach: np.ndarray, index: int, anchor: Cell) -> bool:
    """Whether moving movable ``index`` to ``anchor`` opens a region: the components of the robot's
    free space after the move that meet its old component ``reach`` also hold a cell that was free
    before and out of reach (the robot ends the push beside the movable, in such a component)."""
    after = moved(config, index, anchor)
    blocked_before = freeze(problem, config, range(len(problem.movables)))
    labels, _ = ndimage.label(~freeze(problem, after, range(len(problem.movables))))
    ids = np.unique(labels[reach & (labels > 0)])
    region = np.isin(labels, ids[ids > 0])
    return bool((region & ~blocked_before & ~reach).any())


def plan_elplan_k(
    problem: Problem,
    backend: Backend,
    costs: Costs = Costs(),
    limit: int | None = None,
    null_graph: bool = False,
    eps: float = DEFAULT_EPS,
    options: SearchOptions = DEFAULT_SEARCH,
    bounds: Bounds = DEFAULT_BOUNDS,
) -> PlanResult:
    """ELPLAN-k: the graphs, the perturbation search (LPLAN at every acyclic node), the plan.

    No plan: ``unsolvable`` when a movable is stuck even alone or the search is exhausted (the
    ``failure`` is the first one met), ``limit`` at the perturbation budget. ``limit`` caps each
    LPLAN run's Plan() calls (default n**3).
    """
    deadline = Deadline.start(bounds.seconds)  # also each LPLAN run's (checked at every Plan() call)
    counters, timings = Counters(), zero_timings()
    with timed(timings, "precedence_s"):
        prec, calls = build(problem, problem.start, backend)
    counters.is_pushable_calls += calls
    facts = {"graph_acyclic": find_cycle(prec.mpg) is None}
    max_calls = call_limit(problem, limit)

    def linear(state: Perturbation) -> Outcome:
        graph = empty_graph(problem.names) if null_graph else state.prec.mpg
        with timed(timings, "search_s"):
            return LinearSearch(problem, backend, graph, max_calls, counters, options, deadline).run(
                state.config
            )

    search = PerturbSearch(problem, backend, costs, eps, bounds, linear, counters)
    search.overall = deadline

    def extra() -> dict[str, int]:
        return {
            **counters.as_dict(),
            "perturbation_nodes": search.nodes,
            "perturbation_backtracks": search.backtracks,
            "relaxed_nodes": search.nodes - search.floor if search.relaxed else 0,
        }

    def count(state: Perturbation) -> None:
        counters.perturbed_movables = len(set(state.handled))
        counters.perturbation_pushes = sum(ch.isupper() for leg in state.legs for ch in leg.moves)

    def unsolved(status: str, reason: str, failure: Failure) -> PlanResult:
        return PlanResult.unsolved(
            status,
            "elplan-k",
            backend.name,
            reason=reason,
            failure=failure,
            counters=extra(),
            timings=timings,
            facts=facts,
        )

    if prec.stuck:
        return unsolved("unsolvable", not_linear(prec.stuck, None), "stuck alone")
    started = timings["search_s"]
    capped = False
    relax = bounds.backtrack and bounds.relax
    end = deadline.at
    if bounds.seconds is not None:  # the first pass gets half the time when a second one follows
        search.deadline = end - bounds.seconds / 2 if relax else end
    with timed(timings, "perturb_s"):
        try:
            found = search.run(Perturbation(problem.start, prec))
        except BudgetReached:
            found, capped = None, True
        if found is None and relax:
            search.relaxed, search.floor, search.seen = True, search.nodes, set()
            if bounds.seconds is not None:
                search.deadline = end
            try:
                found = search.run(Perturbation(problem.start, prec))
            except BudgetReached:
                found, capped = None, True
    timings["perturb_s"] -= timings["search_s"] - started  # the LPLAN runs inside are search time
    if found is None and capped:
        if deadline.passed():
            return unsolved(
                "limit",
                f"{deadline.reason} in the perturbation search ({search.nodes} nodes)",
                "perturbation budget",
            )
        spent = "" if bounds.seconds is None else f" or {bounds.seconds:g} s"
        return unsolved(
            "limit",
            f"perturbation budget of {bounds.budget} nodes (per pass){spent} reached",
            "perturbation budget",
        )
    if found is None:
        failure = search.failure or "acyclic but LPLAN failed"
        count(search.last or Perturbation(problem.start, prec))
        also = ", nor a relaxed one" if search.relaxed else ""
        return unsolved(
            "limit" if failure == "limit" else "unsolvable",
            f"no perturbation sequence within k={bounds.k}, "
            f"eps={eps:g}{also} ({search.nodes} nodes) made the problem linear",
            failure,
        )
    state = found.state
    count(state)
    with timed(timings, "paths_s"):
        legs = realize(pushes(problem, found.outcome.choices), backend, costs)
    moves, segments = join([*state.legs, *legs])
    return PlanResult(
        "solved",
        "elplan-k",
        backend.name,
        moves,
        segments,
        "eps-linear" if state.handled else "linear",
        counters={**extra(), "perturbation_depth": len(state.handled)},
        timings=timings,
        facts=facts,
    )


def cycle_components(graph: nx.DiGraph) -> list[set[str]]:
    """The strongly connected components of ``graph`` that hold a cycle (two nodes or more)."""
    return [scc for scc in nx.strongly_connected_components(graph) if len(scc) > 1]
