"""ELPLAN (Section VII): Perturb-Configuration, then LPLAN from the perturbed configuration.

While the maximal precedence graph has a cycle, the reachable unhandled movable that blocks most
others (largest beta, the IPG out-degree) is pushed to a nearby anchor that unblocks everything
(Perturb()). Conventions where the paper is silent: Select() breaks beta ties by the Manhattan
distance from the robot to the movable's nearest cell, then by problem order (option ``select``:
``nearest``; ``random`` and ``best`` are the other readings of the paper's "arbitrarily selects",
:data:`~ppp_jax.vocab.SELECT_MODES`); the epsilon-neighbourhood is Euclidean on anchors (eps in
cells; the robot's diameter is one cell).
"""

from __future__ import annotations

from collections.abc import Generator, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..backends import Backend
from ..queries import Costs, PushQuery
from ..vocab import SELECT_MODES, Failure, SelectMode
from ..world import Cell, Config, Problem, freeze
from .assemble import Leg, Push, checked, join
from .geometry import by_distance, others, reachable_movables
from .lplan import (
    DEFAULT_SEARCH,
    LinearSearch,
    SearchOptions,
    call_limit,
    not_linear,
    pushes,
    realize_steps,
    search_failure,
)
from .neighbourhood import local_neighbourhood, use_local
from .pairs import PairOracle
from .precedence import (
    Precedence,
    alone_query,
    answers_steps,
    blocking_tests,
    build_steps,
    describe_cycle,
    describe_obstruction,
    empty_graph,
    find_cycle,
    moving_tests,
    obstruction,
    two_cycle_with,
)
from .result import Counters, PlanResult, zero_timings
from .scheduler import (
    NO_DEADLINE,
    Deadline,
    Effect,
    Request,
    Steps,
    Sync,
    ask,
    drive,
    drive_iter,
    resume,
    timed,
)

#: The experiments' epsilon: three robot diameters, in cells (the paper states it for its figure
#: problems, Section VIII-B, and gives none for the random ones).
DEFAULT_EPS = 3.0
#: Select()'s tie-break by default (paper mode's): the movable nearest the robot.
DEFAULT_SELECT: SelectMode = "nearest"
#: ``select="best"``: the most ends of Perturb-Configuration (over the Select() ties) whose LPLAN is run.
BEST_LEAVES = 32


@dataclass(frozen=True)
class Perturbation:
    """The state of Perturb-Configuration: the configuration, its graphs, the movables handled so far
    and the legs (kind ``perturb``) that moved them there from the problem's start."""

    config: Config
    prec: Precedence
    handled: tuple[str, ...] = ()
    legs: tuple[Leg, ...] = ()


def moved(config: Config, index: int, anchor: Cell) -> Config:
    """``config`` with movable ``index`` at ``anchor``."""
    anchors = list(config.anchors)
    anchors[index] = anchor
    return Config(config.robot, tuple(anchors))


def tied(problem: Problem, state: Perturbation) -> list[int]:
    """The reachable unhandled movables of largest beta, nearest the robot first (then problem order);
    empty when none blocks another (D = 0 in the paper)."""
    names = problem.names
    pool = [i for i in reachable_movables(problem, state.config) if names[i] not in state.handled]
    best = max((state.prec.beta(names[i]) for i in pool), default=0)
    if best == 0:
        return []
    return by_distance(problem, state.config, [i for i in pool if state.prec.beta(names[i]) == best])


def select(problem: Problem, state: Perturbation, policy: SelectMode = DEFAULT_SELECT) -> int | None:
    """Select(): one of the :func:`tied` movables: the nearest (``nearest``, and ``best``, whose other
    ties :func:`elplan_steps` tries after it), or one drawn by a generator seeded by the problem and
    the number of movables handled (``random``). None when no reachable unhandled movable blocks
    another (D = 0 in the paper)."""
    pool = tied(problem, state)
    if not pool:
        return None
    if policy == "random" and len(pool) > 1:
        rng = np.random.default_rng([int(problem.digest[:15], 16), len(state.handled)])
        return pool[int(rng.integers(len(pool)))]
    return pool[0]


def perturb(
    problem: Problem,
    backend: Backend,
    costs: Costs,
    state: Perturbation,
    index: int,
    eps: float,
    counters: Counters,
) -> Perturbation | Failure:
    """Perturb(): push movable ``index`` to the first admissible anchor of its epsilon-neighbourhood.

    Candidates come in cost order from the forward wave (so each is realizable); conditions (1)+(2)
    and (4) are checked for all of them in ONE IsPushable batch, then the edges of ``index`` are
    updated for each survivor in turn until one makes no 2-cycle with a handled movable. The failure
    when none is admissible: ``selected movable immovable`` when no push moves it at all (no other
    anchor within eps >= 1), else ``no admissible perturbation within eps``.
    """
    return drive(perturb_steps(problem, costs, state, index, eps, counters), backend)


def perturb_steps(
    problem: Problem, costs: Costs, state: Perturbation, index: int, eps: float, counters: Counters
) -> Steps[Perturbation | Failure]:
    """:func:`perturb` as a resumable search."""
    anchors = yield from admissible_anchors_steps(problem, costs, state, index, eps, counters)
    if isinstance(anchors, str):
        return anchors
    children = perturbation_steps(problem, costs, state, index, anchors, counters)
    item = resume(children)
    while isinstance(item, Request | Sync):
        item = resume(children, (yield item))
    return "no admissible perturbation within eps" if item is None else item


def admissible_anchors(
    problem: Problem,
    backend: Backend,
    costs: Costs,
    state: Perturbation,
    index: int,
    eps: float,
    counters: Counters,
) -> list[Cell] | Failure:
    """The anchors of movable ``index``'s epsilon-neighbourhood, in cost order, that meet Perturb()'s
    conditions (1)+(2) and (4) (ONE IsPushable batch), or why there is none (see :func:`perturb`)."""
    return drive(admissible_anchors_steps(problem, costs, state, index, eps, counters), backend)


def admissible_anchors_steps(
    problem: Problem, costs: Costs, state: Perturbation, index: int, eps: float, counters: Counters
) -> Steps[list[Cell] | Failure]:
    """:func:`admissible_anchors` as a resumable search (a neighbourhood request, an IsPushable request)."""
    m, config = problem.movables[index], state.config
    anchor = config.anchors[index]
    grid = freeze(problem, config, others(problem, index))
    query = PushQuery(grid, m.shape, anchor, anchor, config.robot)
    hood = (
        local_neighbourhood(query, eps, costs)
        if use_local(query, eps)
        else (yield from ask("neighbourhoods", [query], eps, costs))[0]
    )
    candidates = [c for c in hood if c != anchor]
    if not candidates and eps >= 1:  # a single push moves the anchor by 1
        return "selected movable immovable"
    admissible = yield from conditions_met_steps(
        problem, config, index, candidates, counters, state.prec.oracle
    )
    return admissible or "no admissible perturbation within eps"


def conditions_met(
    problem: Problem,
    backend: Backend,
    config: Config,
    index: int,
    anchors: list[Cell],
    counters: Counters,
    oracle: PairOracle | None = None,
) -> list[Cell]:
    """The ``anchors`` of movable ``index`` that meet Perturb()'s conditions (1)+(2) and (4), in order
    (ONE IsPushable batch; with ``oracle``, its shortcuts first: the same answers)."""
    return drive(conditions_met_steps(problem, config, index, anchors, counters, oracle), backend)


def conditions_met_steps(
    problem: Problem,
    config: Config,
    index: int,
    anchors: list[Cell],
    counters: Counters,
    oracle: PairOracle | None = None,
) -> Steps[list[Cell]]:
    """:func:`conditions_met` as a resumable search (one IsPushable request without ``oracle``)."""
    if oracle is None:
        checks = [condition_queries(problem, moved(config, index, c), index) for c in anchors]
        flat = [q for qs in checks for q in qs]
        counters.is_pushable_calls += len(flat)
        answers = [bool(a) for a in (yield from ask("is_pushable", flat))]
        sizes = [len(qs) for qs in checks]
    else:  # the same tests, as the oracle reads them
        movers = [j for j in others(problem, index) if problem.movables[j].goal is not None]
        goal = problem.movables[index].goal
        tests = [
            [
                *((j, config.anchors[j], index, c) for j in movers),
                *(((index, c, -1, None),) if goal not in (None, c) else ()),
            ]
            for c in anchors
        ]
        flat_tests = [t for ts in tests for t in ts]
        counters.is_pushable_calls += len(flat_tests)
        answers = yield from oracle.answers_steps(flat_tests)
        sizes = [len(ts) for ts in tests]
    out, k = [], 0
    for c, size in zip(anchors, sizes, strict=True):
        if all(answers[k : k + size]):
            out.append(c)
        k += size
    return out


def perturbations(
    problem: Problem,
    backend: Backend,
    costs: Costs,
    state: Perturbation,
    index: int,
    anchors: list[Cell],
    counters: Counters,
) -> Iterator[Perturbation]:
    """The states after pushing movable ``index`` to each of ``anchors`` in turn whose updated edges
    make no 2-cycle with a handled movable (the push's C-path computed when the state is asked for)."""
    return drive_iter(perturbation_steps(problem, costs, state, index, anchors, counters), backend)


def perturbation_steps(
    problem: Problem, costs: Costs, state: Perturbation, index: int, anchors: list[Cell], counters: Counters
) -> Generator[Effect | Perturbation, Any, None]:
    """:func:`perturbations` as a resumable search: the states, in order, among the requests they need."""
    m, config = problem.movables[index], state.config
    grid = freeze(problem, config, others(problem, index))
    for c in anchors:
        tests = moving_tests(problem, moved(config, index, c), index)
        counters.is_pushable_calls += len(tests)
        answers = yield from answers_steps(problem, tests, state.prec.oracle)
        prec = state.prec.with_moved(m.name, tests, answers)
        if two_cycle_with(prec.mpg, m.name, state.handled) is not None:
            continue
        push = Push(m.name, PushQuery(grid, m.shape, config.anchors[index], c, config.robot), "perturb")
        path = checked((yield from ask("push_c_paths", [push.query], costs))[0], push)
        after = Config(path.end[1], moved(config, index, c).anchors)
        yield Perturbation(
            after, prec, (*state.handled, m.name), (*state.legs, Leg(m.name, path.moves, "perturb"))
        )


def condition_queries(problem: Problem, config: Config, index: int) -> list[PushQuery]:
    """Perturb()'s conditions for movable ``index`` at its anchor in ``config``, all must be pushable.

    (1)+(2): every other movable reaches its goal with ``index`` frozen there (beta becomes 0);
    (4): ``index`` reaches its goal alone from there (not a trap point), unless it is its goal.
    """
    queries = [t.query for t in blocking_tests(problem, config, index)]
    if problem.movables[index].goal not in (None, config.anchors[index]):  # (4): none without a goal
        queries.append(alone_query(problem, config, index))
    return queries


def perturb_configuration(
    problem: Problem, backend: Backend, costs: Costs, prec: Precedence, eps: float, counters: Counters
) -> tuple[Perturbation, str | None, Failure | None]:
    """Perturb-Configuration: perturb until the union graph is acyclic; the final state and None twice, or
    the state reached, why it failed and its :data:`~ppp_jax.vocab.FAILURES` value (ELPLAN never
    backtracks). At D = 0 the failure is ``goal-goal cycle`` when the goal precedence graph alone has
    a cycle, else ``no reachable blocker``."""
    return drive(perturb_configuration_steps(problem, costs, prec, eps, counters), backend)


def perturb_configuration_steps(
    problem: Problem,
    costs: Costs,
    prec: Precedence,
    eps: float,
    counters: Counters,
    deadline: Deadline = NO_DEADLINE,
    select_mode: SelectMode = DEFAULT_SELECT,
) -> Steps[tuple[Perturbation, str | None, Failure | None]]:
    """:func:`perturb_configuration` as a resumable search; failure ``limit`` once ``deadline`` has passed
    (checked before each movable is perturbed). ``select_mode`` breaks Select()'s ties (``best``
    reads as ``nearest`` here: :func:`elplan_steps` branches over the ties)."""
    state = Perturbation(problem.start, prec)
    while (cycle := obstruction(state.prec)) is not None:
        if deadline.passed():
            return state, deadline.reason, "limit"
        index = select(problem, state, select_mode)
        if index is None:
            return (state, *_no_blocker(state, cycle))
        after = yield from perturb_steps(problem, costs, state, index, eps, counters)
        if isinstance(after, str):
            return state, _not_perturbed(problem, index, after, eps), after
        state = after
    return state, None, None


def _no_blocker(state: Perturbation, cycle: list[str]) -> tuple[str, Failure]:
    """Why Perturb-Configuration stops at D = 0, and its failure."""
    goal_cycle = find_cycle(state.prec.gpg)
    if goal_cycle is not None:
        return (
            f"the goal precedence graph has the cycle {describe_cycle(goal_cycle)} and no reachable "
            f"unhandled movable blocks another"
        ), "goal-goal cycle"
    return (
        f"the precedence graph keeps {describe_obstruction(cycle)} and no reachable unhandled movable "
        f"blocks another"
    ), "no reachable blocker"


def _not_perturbed(problem: Problem, index: int, failure: Failure, eps: float) -> str:
    """Why Perturb() found no perturbation of movable ``index``."""
    name = problem.names[index]
    return (
        f"{name!r} cannot be pushed at all from where it stands"
        if failure == "selected movable immovable"
        else f"no admissible perturbation of {name!r} within eps={eps:g}"
    )


End = tuple[Perturbation, str | None, Failure | None]


def tie_ends_steps(
    problem: Problem,
    costs: Costs,
    state: Perturbation,
    eps: float,
    counters: Counters,
    deadline: Deadline = NO_DEADLINE,
) -> Generator[Effect | End, Any, None]:
    """Every end of Perturb-Configuration from ``state`` over Select()'s ties, depth first, the
    nearest tie first (so the first end is ``nearest``'s), among the requests they need: the state
    reached and None twice when its graph is cycle-free, else the state, why and its failure."""
    cycle = obstruction(state.prec)
    if cycle is None:
        yield state, None, None
        return
    if deadline.passed():
        yield state, deadline.reason, "limit"
        return
    pool = tied(problem, state)
    if not pool:
        yield (state, *_no_blocker(state, cycle))
        return
    for index in pool:
        after = yield from perturb_steps(problem, costs, state, index, eps, counters)
        if isinstance(after, str):
            yield state, _not_perturbed(problem, index, after, eps), after
            continue
        yield from tie_ends_steps(problem, costs, after, eps, counters, deadline)


def plan_elplan(
    problem: Problem,
    backend: Backend,
    costs: Costs = Costs(),
    limit: int | None = None,
    null_graph: bool = False,
    eps: float = DEFAULT_EPS,
    options: SearchOptions = DEFAULT_SEARCH,
    seconds: float | None = None,
    select_mode: SelectMode = DEFAULT_SELECT,
) -> PlanResult:
    """ELPLAN: the graphs, Perturb-Configuration (only if the MPG has a cycle), then LPLAN on the updated graph.

    ``null_graph`` keeps the perturbation phase but lets the final search ignore the graph; ``options``
    say how Plan() branches. No plan: ``unsolvable`` when a movable is stuck even alone, the
    perturbation fails or LPLAN fails; ``limit`` when the Plan() call limit is reached or ``seconds``
    have passed (checked before each perturbation and at every Plan() call; None: no time budget);
    the result's ``failure`` says which (:data:`~ppp_jax.vocab.FAILURES`). ``select_mode`` breaks
    Select()'s ties (:data:`~ppp_jax.vocab.SELECT_MODES`); ``best`` runs LPLAN from each end of
    Perturb-Configuration over the ties in turn (at most :data:`BEST_LEAVES`, each with its own
    Plan() call limit) until one solves: an upper bound over the arbitrary choices, not a policy.
    """
    return drive(
        elplan_steps(problem, backend.name, costs, limit, null_graph, eps, options, seconds, select_mode),
        backend,
    )


def elplan_steps(
    problem: Problem,
    backend_name: str,
    costs: Costs = Costs(),
    limit: int | None = None,
    null_graph: bool = False,
    eps: float = DEFAULT_EPS,
    options: SearchOptions = DEFAULT_SEARCH,
    seconds: float | None = None,
    select_mode: SelectMode = DEFAULT_SELECT,
) -> Steps[PlanResult]:
    """:func:`plan_elplan` as a resumable search, its result naming backend ``backend_name``."""
    if select_mode not in SELECT_MODES:
        raise ValueError(f"select {select_mode!r} is not one of {', '.join(SELECT_MODES)}")
    deadline = Deadline.start(seconds)
    counters, timings = Counters(), zero_timings()
    with timed(timings, "precedence_s"):
        prec, calls = yield from build_steps(problem, problem.start)
    counters.is_pushable_calls += calls
    facts = {"graph_acyclic": find_cycle(prec.mpg) is None}

    def unsolved(status: str, reason: str | None, failure: Failure) -> PlanResult:
        return PlanResult.unsolved(
            status,
            "elplan",
            backend_name,
            reason=reason,
            failure=failure,
            counters=counters.as_dict(),
            timings=timings,
            facts=facts,
        )

    if prec.stuck:
        return unsolved("unsolvable", not_linear(prec.stuck, None), "stuck alone")
    if select_mode == "best":
        ends = tie_ends_steps(problem, costs, Perturbation(problem.start, prec), eps, counters, deadline)
    else:
        ends = _one_end(problem, costs, prec, eps, counters, deadline, select_mode)
    first: tuple[str, str, Failure] | None = None  # the first end's verdict (nearest's), if none solves
    searched = 0
    while True:
        item = None
        if searched < BEST_LEAVES:
            with timed(timings, "perturb_s"):
                item = resume(ends)
                while isinstance(item, Request | Sync):
                    item = resume(ends, (yield item))
        if item is None:
            assert first is not None
            return unsolved(*first)
        state, why, failure = item
        counters.perturbed_movables = len(state.handled)
        counters.perturbation_pushes = sum(ch.isupper() for leg in state.legs for ch in leg.moves)
        if why and failure:
            first = first or (
                "limit" if failure == "limit" else "unsolvable",
                f"perturbation failed: {why}",
                failure,
            )
            continue
        searched += 1
        graph = empty_graph(problem.names) if null_graph else state.prec.mpg
        search = LinearSearch(
            problem,
            None,
            graph,
            counters.plan_calls + call_limit(problem, limit),
            counters,
            options,
            deadline,
        )
        with timed(timings, "search_s"):
            outcome = yield from search.steps(state.config)
        if outcome.status == "solved":
            break
        after = f" after perturbing {', '.join(state.handled)}" if state.handled else " (cycle-free graph)"
        first = first or (outcome.status, f"{outcome.reason}{after}", search_failure(outcome))
    with timed(timings, "paths_s"):
        legs = yield from realize_steps(pushes(problem, outcome.choices), costs)
    moves, segments = join([*state.legs, *legs])
    return PlanResult(
        "solved",
        "elplan",
        backend_name,
        moves,
        segments,
        "eps-linear" if state.handled else "linear",
        counters=counters.as_dict(),
        timings=timings,
        facts=facts,
    )


def _one_end(
    problem: Problem,
    costs: Costs,
    prec: Precedence,
    eps: float,
    counters: Counters,
    deadline: Deadline,
    select_mode: SelectMode,
) -> Generator[Effect | End, Any, None]:
    """Perturb-Configuration's one end (:func:`perturb_configuration_steps`) among its requests."""
    yield (yield from perturb_configuration_steps(problem, costs, prec, eps, counters, deadline, select_mode))
