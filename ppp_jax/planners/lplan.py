"""LPLAN (Section VI-C): depth-first search of the permutation net, guided by a precedence graph.

Each level pushes one movable non-preemptively to its goal. The candidates of a level are the
movables with zero in-degree among those left, closest to the robot first (Manhattan distance from
the robot's cell to the nearest footprint cell, ties by problem order); for each, every contact the
robot may end in is tried in :func:`~ppp_jax.queries.contact_cells` order. Conventions where the
paper is silent: a movable already at its goal is "pushed" by the empty path (the robot stays; on
the last level it goes to its goal), and a cyclic graph is reported as not linear without a search.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import networkx as nx

from ..backends import Backend
from ..queries import Costs, PushQuery
from ..world import Cell, Config, Problem, freeze
from .assemble import Push, join, realize, stays
from .geometry import by_distance, free_contacts, others
from .precedence import build, describe_cycle, empty_graph, find_cycle
from .result import Counters, PlanResult, timed, zero_timings


@dataclass(frozen=True)
class Choice:
    """One level of a linear plan: ``query``'s C-path pushes movable ``movable`` to its goal and leaves
    the robot at ``contact`` (on the last level without a robot goal: at any contact, optimally)."""

    movable: int
    contact: Cell
    query: PushQuery


@dataclass(frozen=True)
class Outcome:
    """What Plan() returned: ``solved`` with its choices, else ``unsolvable`` or ``limit`` and why."""

    status: str
    choices: tuple[Choice, ...] = ()
    reason: str | None = None


class LimitReached(Exception):
    """Plan() was about to exceed its call limit."""


class LinearSearch:
    """PPP's Plan() over ``graph`` with at most ``max_calls`` Plan() calls, counting into ``counters``.

    Reachable contacts are memoized by (movable, configuration, robot cell), since backtracking
    asks the same questions again; the memo does not change the paper's counts.
    """

    def __init__(self, problem: Problem, backend: Backend, graph: nx.DiGraph, max_calls: float,
                 counters: Counters) -> None:
        self.problem = problem
        self.backend = backend
        self.graph = graph
        self.max_calls = max_calls
        self.counters = counters
        self.memo: dict[tuple, tuple[Cell, ...]] = {}

    def run(self, config: Config) -> Outcome:
        """Plan every movable from ``config``; ``solved`` with the choices, or why not."""
        remaining = tuple(range(len(self.problem.movables)))
        try:
            choices = self.plan(config, remaining)
        except LimitReached:
            return Outcome("limit", reason=f"Plan() call limit of {self.max_calls} reached")
        if choices is None:
            return Outcome("unsolvable", reason="LPLAN found no linear plan")
        return Outcome("solved", tuple(choices))

    def plan(self, config: Config, remaining: tuple[int, ...]) -> list[Choice] | None:
        """One Plan() call: push one of ``remaining`` to its goal and recurse; None on FAILURE."""
        if self.counters.plan_calls >= self.max_calls:
            raise LimitReached
        self.counters.plan_calls += 1
        names = self.problem.names
        left = {names[i] for i in remaining}
        current = [i for i in remaining if not any(p in left for p in self.graph.predecessors(names[i]))]
        for index in by_distance(self.problem, config, current):
            rest = tuple(i for i in remaining if i != index)
            targets, query = self.targets(config, index, last=not rest)
            reachable = self.reachable(config, index, query) if targets else ()
            for contact in targets:
                self.counters.push_c_path_calls += 1
                if contact not in reachable:
                    continue
                if not rest:  # the last leg: the robot ends at its goal, or anywhere if it has none
                    return [Choice(index, contact, query)]
                choice = Choice(index, contact, replace(query, robot_goal=contact))
                anchors = list(config.anchors)
                anchors[index] = self.problem.movables[index].goal
                tail = self.plan(Config(contact, tuple(anchors)), rest)
                if tail is not None:
                    return [choice, *tail]
        self.counters.backtracks += 1
        return None

    def targets(self, config: Config, index: int, last: bool) -> tuple[tuple[Cell, ...], PushQuery]:
        """CONTACTS of movable ``index`` at this level, and the query whose reachable contacts answer them.

        The free goal contacts; on the last level the robot's goal (all contacts if it has none);
        the robot's own cell if the movable is already at its goal.
        """
        m = self.problem.movables[index]
        grid = freeze(self.problem, config, others(self.problem, index))
        anchor = config.anchors[index]
        if last and self.problem.robot_goal is not None:
            cells: tuple[Cell, ...] = (self.problem.robot_goal,)
        elif anchor == m.goal:
            cells = (config.robot,)
        else:
            return free_contacts(grid, m.shape, m.goal), PushQuery(grid, m.shape, anchor, m.goal, config.robot)
        return cells, PushQuery(grid, m.shape, anchor, m.goal, config.robot, cells[0])

    def reachable(self, config: Config, index: int, query: PushQuery) -> tuple[Cell, ...]:
        """``backend.reachable_contacts`` of ``query``, memoized (the robot's own cell when nothing moves)."""
        if stays(query):
            return (config.robot,)
        key = (index, config.anchors, config.robot, query.robot_goal)
        if key not in self.memo:
            self.counters.contact_queries += 1
            self.memo[key] = tuple(self.backend.reachable_contacts([query])[0])
        return self.memo[key]


def call_limit(problem: Problem, limit: int | None) -> int:
    """The Plan() call limit: ``limit``, or n**3 by default (our reading of the paper)."""
    return len(problem.movables) ** 3 if limit is None else limit


def plan_lplan(problem: Problem, backend: Backend, costs: Costs = Costs(), limit: int | None = None,
               null_graph: bool = False) -> PlanResult:
    """LPLAN: the maximal precedence graph (or the null graph), then Plan(), then the paths in one batch.

    No plan: ``unsolvable`` when a movable cannot reach its goal even alone, when the graph has a
    cycle (not linear) or when the search fails; ``limit`` when the Plan() call limit is reached.
    """
    counters, timings, facts = Counters(), zero_timings(), {}
    graph = empty_graph(problem.names)

    def unsolved(status: str, reason: str | None) -> PlanResult:
        return PlanResult(status, "lplan", backend.name, problem_class="unsolved", reason=reason,
                          counters=counters.as_dict(), timings=timings, facts=facts)

    if not null_graph:
        with timed(timings, "precedence_s"):
            prec, calls = build(problem, problem.start, backend)
        counters.is_pushable_calls += calls
        cycle = find_cycle(prec.mpg)
        facts["graph_acyclic"] = cycle is None
        why = not_linear(prec.stuck, cycle)
        if why:
            return unsolved("unsolvable", why)
        graph = prec.mpg
    search = LinearSearch(problem, backend, graph, call_limit(problem, limit), counters)
    with timed(timings, "search_s"):
        outcome = search.run(problem.start)
    if outcome.status != "solved":
        return unsolved(outcome.status, outcome.reason)
    with timed(timings, "paths_s"):
        legs = realize(pushes(problem, outcome.choices), backend, costs)
    moves, segments = join(legs)
    return PlanResult("solved", "lplan", backend.name, moves, segments, "linear", counters=counters.as_dict(),
                      timings=timings, facts=facts)


def pushes(problem: Problem, choices: tuple[Choice, ...]) -> list[Push]:
    """The legs that realize ``choices``."""
    return [Push(problem.movables[c.movable].name, c.query) for c in choices]


def not_linear(stuck: tuple[str, ...], cycle: list[str] | None) -> str | None:
    """Why a problem is not linear, from its stuck movables and a cycle of its MPG; None if neither."""
    if stuck:
        return f"movable {stuck[0]!r} cannot be pushed to its goal even alone"
    if cycle:
        return f"not linear: the maximal precedence graph has the cycle {describe_cycle(cycle)}"
    return None

