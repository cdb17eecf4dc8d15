"""The exact planner: optimal Dijkstra over the full composite space, the ground truth for tiny problems.

A state is the robot's cell and every anchor; a move is one LURD step with the simulator's
semantics (:func:`~ppp_jax.simulate.apply_move`: SP^1, or chain pushes when the problem says so).
It labels the true class: solvable or not, and linear or not (an exhaustive LPLAN with the null
graph and no call limit); under chain pushes, the class of its plan (linear plans are SP^1's).
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Iterator

from ..backends import Backend
from ..errors import InputError
from ..queries import Costs
from ..simulate import InvalidMove, apply_move, replay
from ..world import DIR_LETTERS, Config, Problem, Shape, at_goal, fits, occupancy
from .lplan import DEFAULT_SEARCH, LimitReached, LinearSearch, SearchOptions
from .precedence import empty_graph
from .pruning import Pruner
from .result import Counters, PlanResult, Segment, timed
from .scheduler import NO_DEADLINE, Deadline
from .sequential import plan_class

#: The largest state-count estimate the exact planner accepts by default.
DEFAULT_STATE_BUDGET = 2_000_000


def anchor_count(walls, shape: Shape) -> int:
    """How many anchors put ``shape`` on free in-grid cells of ``walls``."""
    h, w = walls.shape
    return sum(fits(walls, shape, (r, c)) for r in range(h) for c in range(w))


def state_estimate(problem: Problem) -> int:
    """An upper bound on the composite states: robot free cells times the valid anchors of each movable."""
    return int((~problem.walls).sum()) * math.prod(
        anchor_count(problem.walls, m.shape) for m in problem.movables
    )


def successors(problem: Problem, config: Config) -> Iterator[tuple[str, Config]]:
    """Every legal move from ``config`` (a transit or a push per direction) and the state it leads to."""
    occ = occupancy(problem, config)
    for letter in DIR_LETTERS:
        for move in (letter, letter.upper()):
            try:
                yield move, apply_move(problem, config, move, occ)
                break
            except InvalidMove:
                continue


#: States settled between two looks at the clock.
CLOCK_EVERY = 4096


def shortest_plan(
    problem: Problem, costs: Costs, deadline: Deadline = NO_DEADLINE, pruner: Pruner | None = None
) -> tuple[str | None, int]:
    """An optimal plan from the start to the goal (None if there is none) and the number of states
    settled; LimitReached once ``deadline`` has passed (looked at every :data:`CLOCK_EVERY` states).
    With ``pruner``, a push into a state it calls dead is not taken (sound: no plan leaves a dead
    state, so the cost of the optimum is unchanged)."""
    start = problem.start
    dist = {start: 0}
    parent: dict[Config, tuple[Config, str]] = {}
    tie = itertools.count()
    heap = [(0, next(tie), start)]
    settled = 0
    while heap:
        cost, _, config = heapq.heappop(heap)
        if cost > dist[config]:
            continue
        settled += 1
        if settled % CLOCK_EVERY == 0 and deadline.passed():
            raise LimitReached(deadline.reason)
        if at_goal(problem, config):
            moves = []
            while config != start:
                config, move = parent[config]
                moves.append(move)
            return "".join(reversed(moves)), settled
        for move, nxt in successors(problem, config):
            if pruner is not None and move.isupper() and pruner.dead(nxt):
                continue
            new = cost + (costs.push if move.isupper() else costs.transit)
            if new < dist.get(nxt, math.inf):
                dist[nxt] = new
                parent[nxt] = (config, move)
                heapq.heappush(heap, (new, next(tie), nxt))
    return None, settled


def segments_of(problem: Problem, moves: str) -> list[Segment]:
    """Segments of a plan: maximal runs pushing one movable (the one the robot steps into: a chain
    push moves others along), each with the transits before it; trailing transits join the last segment."""
    configs = replay(problem, moves, require_goal=False).configs
    segments: list[Segment] = []
    begin = 0
    for k, move in enumerate(moves):
        if not move.isupper():
            continue
        before, robot = configs[k].anchors, configs[k + 1].robot
        name = next(
            m.name for m, a in zip(problem.movables, before, strict=True) if robot in m.shape.cells_at(a)
        )
        if segments and segments[-1].movable == name:
            segments[-1] = Segment(name, segments[-1].begin, k + 1)
        else:
            segments.append(Segment(name, begin, k + 1))
        begin = k + 1
    if segments and begin < len(moves):
        segments[-1] = Segment(segments[-1].movable, segments[-1].begin, len(moves))
    return segments


def check(problem: Problem, budget: int = DEFAULT_STATE_BUDGET) -> int:
    """The :func:`state_estimate` of ``problem``; InputError when it is above ``budget``."""
    estimate = state_estimate(problem)
    if estimate > budget:
        raise InputError(
            f"the exact planner would search up to {estimate:,} states, above its budget of "
            f"{budget:,}: use a smaller problem or another planner",
            problem.name,
        )
    return estimate


def plan_exact(
    problem: Problem,
    backend: Backend,
    costs: Costs = Costs(),
    budget: int = DEFAULT_STATE_BUDGET,
    options: SearchOptions = DEFAULT_SEARCH,
    seconds: float | None = None,
    prune: bool = False,
) -> PlanResult:
    """An optimal plan under the problem's push rule and its class (``linear`` or ``sequential``),
    or ``unsolvable``.

    Raises InputError when :func:`state_estimate` exceeds ``budget``. The counters are those of
    the exhaustive linear check (Plan() with the null graph, no call limit, branching as ``options``
    say: every mode is complete), plus ``states`` settled and ``state_estimate``. Linear follows the
    paper's definition: some permutation of non-preemptive manipulations solves it, a manipulation
    may pass through its goal (a movable at its goal may loop away and back). ``limit`` once
    ``seconds`` have passed (None: no time budget), in the search or in the linear check. ``prune``
    skips dead states (:mod:`.pruning`; counter ``pruned``, the pushes not taken): the same verdict
    and optimal cost with fewer states; off by default, so the ground truth stays the plain search.
    """
    estimate = check(problem, budget)
    deadline = Deadline.start(seconds)
    counters, timings = Counters(), {}
    with timed(timings, "search_s"):
        try:
            pruner = Pruner(problem) if prune else None
            moves, settled = shortest_plan(problem, costs, deadline, pruner)
        except LimitReached as stop:
            return PlanResult.unsolved(
                "limit",
                "exact",
                backend.name,
                reason=stop.args[0],
                counters=counters.as_dict(),
                timings=timings,
            )
    extra = {"states": settled, "state_estimate": estimate} | ({"pruned": pruner.pruned} if pruner else {})
    rule = "SP^1" if problem.pushes == "single" else f"{problem.pushes}-push"
    if moves is None:
        return PlanResult.unsolved(
            "unsolvable",
            "exact",
            backend.name,
            reason=f"no {rule} plan exists (exhaustive search of {settled:,} states)",
            counters={**counters.as_dict(), **extra},
            timings=timings,
        )
    segments = segments_of(problem, moves)
    if problem.pushes != "single":  # linear plans are SP^1's: the class is the plan's own
        cls = plan_class(segments)
    else:
        with timed(timings, "linear_check_s"):
            linear = LinearSearch(
                problem, backend, empty_graph(problem.names), math.inf, counters, options, deadline
            ).run(problem.start)
        if linear.status == "limit":
            return PlanResult.unsolved(
                "limit",
                "exact",
                backend.name,
                reason=f"{linear.reason} in the linear check (a plan of {len(moves)} moves was found)",
                counters={**counters.as_dict(), **extra},
                timings=timings,
            )
        cls = "linear" if linear.status == "solved" else "sequential"
    return PlanResult(
        "solved",
        "exact",
        backend.name,
        moves,
        segments,
        cls,
        counters={**counters.as_dict(), **extra},
        timings=timings,
    )
