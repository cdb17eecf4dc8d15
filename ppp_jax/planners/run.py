"""The one front door: ``plan_problem(problem, planner=..., backend=...) -> PlanResult``."""

from __future__ import annotations

import math

from ..backends import Backend, get_backend
from ..errors import InputError
from ..queries import Costs
from ..vocab import CONTACTS_MODES, SELECT_MODES, ContactsMode, SelectMode
from ..world import Problem, problem_errors
from . import basic, exact
from .assignment import DEFAULT_ASSIGNMENTS, assignment_steps, one_assignment
from .auto import plan_auto
from .basic import plan_basic
from .elplan import DEFAULT_EPS, DEFAULT_SELECT, elplan_steps, plan_elplan
from .elplan_k import DEFAULT_BUDGET, DEFAULT_K, Bounds, plan_elplan_k
from .exact import DEFAULT_STATE_BUDGET, plan_exact
from .flat import plan_flat
from .lplan import DEFAULT_CONTACTS, DEFAULT_DEAD_ENDS, DEFAULT_LEARN, SearchOptions, lplan_steps, plan_lplan
from .result import PlanResult
from .scheduler import Steps, Sync, drive
from .sequential import DEFAULT_NODE_BUDGET, DEFAULT_TIME_BUDGET, Budget, plan_sequential
from .timing import TimedBackend

PLANNERS = ("elplan", "elplan-k", "lplan", "flat", "exact", "basic", "sequential", "auto")
#: The planners that refuse a problem with chain pushes: their precedence graphs are SP^1's (the flat
#: planner's SP^1 pushes are legal under both rules, and the basic planner's one movable has no chain).
SINGLE_PUSH_PLANNERS = ("elplan", "elplan-k", "lplan")


def plan_problem(
    problem: Problem,
    planner: str = "elplan",
    backend: str | Backend = "reference",
    costs: Costs = Costs(),
    limit: int | None = None,
    null_graph: bool = False,
    eps: float = DEFAULT_EPS,
    state_budget: int = DEFAULT_STATE_BUDGET,
    contacts: ContactsMode = DEFAULT_CONTACTS,
    dead_ends: bool = DEFAULT_DEAD_ENDS,
    k: int = DEFAULT_K,
    perturbation_budget: int = DEFAULT_BUDGET,
    node_budget: int = DEFAULT_NODE_BUDGET,
    time_budget: float | None = None,
    learn: bool = DEFAULT_LEARN,
    assignments: int = DEFAULT_ASSIGNMENTS,
    anytime: bool = False,
    select: SelectMode = DEFAULT_SELECT,
) -> PlanResult:
    """Plan ``problem`` with ``planner`` (one of :data:`PLANNERS`) on ``backend``.

    ``limit`` caps Plan() calls (default n**3), ``null_graph`` searches without precedence, ``eps``
    is ELPLAN's neighbourhood and ``state_budget`` the exact planner's; ``k`` (perturbations per
    movable) and ``perturbation_budget`` (nodes) bound ELPLAN-k's search; ``contacts`` and ``dead_ends``
    say how Plan() branches (LPLAN, ELPLAN, and the exact planner's linear check; see
    :mod:`~ppp_jax.planners.lplan`) and ``learn`` whether it learns ordering constraints from its
    failures (LPLAN, ELPLAN, ELPLAN-k; auto always does); ``node_budget`` (states expanded) bounds the
    sequential planner, and ``time_budget`` (wall seconds, :func:`time_limit`) every planner: None
    is the planner's default, :data:`DEFAULT_TIME_BUDGET` for the sequential planner and the whole of
    ``auto`` (see :mod:`.auto` for the split), none for the others (they stop at the Plan() call
    limit, or their own budgets); past it the result is ``limit``. ``assignments`` caps the goal
    assignments of interchangeable movables that LPLAN and ELPLAN try (:mod:`.assignment`); ``anytime``
    lets the sequential search (also auto's stage) go on after a plan for cheaper ones within its budgets. ``select`` breaks the ties of
    ELPLAN's Select() (:data:`~ppp_jax.vocab.SELECT_MODES`). The result's timings add ``kernel_s``, the time spent in backend queries. Bad input (a malformed
    problem, no movables, a bad argument, an exact instance above its budget) raises InputError;
    any other exception inside a planner becomes status ``error`` with the message in ``reason``.
    """
    check_arguments(
        problem,
        planner,
        limit,
        eps,
        contacts,
        k,
        perturbation_budget,
        node_budget,
        time_budget,
        state_budget,
        assignments,
        select,
    )
    be = TimedBackend(get_backend(backend) if isinstance(backend, str) else backend)
    result = drive(
        plan_steps(
            problem,
            planner,
            be.name,
            costs,
            limit,
            null_graph,
            eps,
            state_budget,
            contacts,
            dead_ends,
            k,
            perturbation_budget,
            node_budget,
            time_budget,
            learn,
            assignments,
            anytime,
            select,
        ),
        be,
    )
    result.timings["kernel_s"] = be.seconds
    return result


def plan_steps(
    problem: Problem,
    planner: str = "elplan",
    backend_name: str = "reference",
    costs: Costs = Costs(),
    limit: int | None = None,
    null_graph: bool = False,
    eps: float = DEFAULT_EPS,
    state_budget: int = DEFAULT_STATE_BUDGET,
    contacts: ContactsMode = DEFAULT_CONTACTS,
    dead_ends: bool = DEFAULT_DEAD_ENDS,
    k: int = DEFAULT_K,
    perturbation_budget: int = DEFAULT_BUDGET,
    node_budget: int = DEFAULT_NODE_BUDGET,
    time_budget: float | None = None,
    learn: bool = DEFAULT_LEARN,
    assignments: int = DEFAULT_ASSIGNMENTS,
    anytime: bool = False,
    select: SelectMode = DEFAULT_SELECT,
) -> Steps[PlanResult]:
    """:func:`plan_problem` as a resumable search for :func:`~.scheduler.schedule` (its result without
    ``kernel_s``, which the scheduler measures): LPLAN and ELPLAN are resumed query by query, the
    other planners run as one :class:`~.scheduler.Sync` effect. Bad input raises InputError when
    the search starts; any other exception becomes status ``error``."""
    check_arguments(
        problem,
        planner,
        limit,
        eps,
        contacts,
        k,
        perturbation_budget,
        node_budget,
        time_budget,
        state_budget,
        assignments,
        select,
    )
    options = SearchOptions(contacts, bool(dead_ends), bool(learn))
    seconds = time_limit(planner, time_budget)
    try:
        if planner == "lplan":
            return (
                yield from assignment_steps(
                    problem,
                    lambda p, left: lplan_steps(p, backend_name, costs, limit, null_graph, options, left),
                    assignments,
                    seconds,
                )
            )
        if planner == "elplan":
            return (
                yield from assignment_steps(
                    problem,
                    lambda p, left: elplan_steps(
                        p, backend_name, costs, limit, null_graph, eps, options, left, select
                    ),
                    assignments,
                    seconds,
                )
            )
        return (
            yield Sync(
                lambda be: _dispatch(
                    problem,
                    planner,
                    be,
                    costs,
                    limit,
                    null_graph,
                    eps,
                    state_budget,
                    options,
                    Bounds(k, perturbation_budget, seconds=seconds),
                    Budget(node_budget, seconds if seconds is not None else math.inf, bool(anytime)),
                    select,
                )
            )
        )
    except InputError:
        raise
    except Exception as err:  # noqa: BLE001 - a failing planner is a result, not a crash
        return PlanResult(
            "error", planner, backend_name, problem_class="unsolved", reason=f"{type(err).__name__}: {err}"
        )


#: The planners with a time budget by default (:data:`DEFAULT_TIME_BUDGET` seconds); the others have
#: none unless one is given, so their plans do not depend on the machine's speed.
TIMED_BY_DEFAULT = ("sequential", "auto")


def time_limit(planner: str, time_budget: float | None) -> float | None:
    """The wall seconds ``planner`` may take: ``time_budget``, else its default (None: no limit)."""
    if time_budget is not None:
        return float(time_budget)
    return DEFAULT_TIME_BUDGET if planner in TIMED_BY_DEFAULT else None


def check_arguments(
    problem: Problem,
    planner: str,
    limit: int | None,
    eps: float,
    contacts: ContactsMode,
    k: int,
    perturbation_budget: int,
    node_budget: int,
    time_budget: float | None,
    state_budget: int = DEFAULT_STATE_BUDGET,
    assignments: int = DEFAULT_ASSIGNMENTS,
    select: SelectMode = DEFAULT_SELECT,
) -> None:
    """Raise InputError (ValueError for an unknown planner) on bad input to :func:`plan_problem`,
    the planner's own refusals included (the basic planner's one movable, the exact planner's state
    budget), so a caller can check everything before it starts."""
    if planner not in PLANNERS:
        raise ValueError(f"unknown planner {planner!r}: expected one of {', '.join(PLANNERS)}")
    errors = problem_errors(problem)
    if errors:
        raise InputError(errors[0], problem.name)
    if not problem.movables:
        raise InputError("nothing to rearrange: the problem has no movables", problem.name)
    if limit is not None and limit < 1:
        raise InputError(f"the Plan() call limit must be at least 1, got {limit}", "--limit")
    if not eps >= 0:
        raise InputError(f"eps must be a non-negative number, got {eps}", "--eps")
    if contacts not in CONTACTS_MODES:
        raise InputError(
            f"contacts must be one of {', '.join(CONTACTS_MODES)}, got {contacts!r}", "--contacts"
        )
    if select not in SELECT_MODES:
        raise InputError(f"select must be one of {', '.join(SELECT_MODES)}, got {select!r}", "select")
    for name, value in (("--k", k), ("--perturbation-budget", perturbation_budget)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise InputError(f"must be a positive integer, got {value!r}", name)
    if isinstance(node_budget, bool) or not isinstance(node_budget, int) or node_budget < 1:
        raise InputError(f"the node budget must be at least 1, got {node_budget}", "--node-budget")
    if isinstance(assignments, bool) or not isinstance(assignments, int) or assignments < 1:
        raise InputError(f"must be a positive integer, got {assignments!r}", "--assignments")
    if time_budget is not None and not time_budget > 0:
        raise InputError(
            f"the time budget must be a positive number of seconds, got {time_budget}", "--time-budget"
        )
    if problem.pushes != "single" and planner in SINGLE_PUSH_PLANNERS:
        raise InputError(
            f"the {planner} planner is SP^1-only (its precedence graphs assume one movable per "
            f"push) and this problem has {problem.pushes} pushes: use --planner auto, sequential or "
            f"exact",
            problem.name,
        )
    if planner == "basic":
        basic.check(problem)
    if planner == "exact":
        exact.check(problem, state_budget)


def _dispatch(
    problem: Problem,
    planner: str,
    be: Backend,
    costs: Costs,
    limit: int | None,
    null_graph: bool,
    eps: float,
    state_budget: int,
    options: SearchOptions,
    bounds: Bounds,
    budget: Budget,
    select: SelectMode = DEFAULT_SELECT,
) -> PlanResult:
    if planner == "elplan":
        return plan_elplan(problem, be, costs, limit, null_graph, eps, options, bounds.seconds, select)
    if planner == "elplan-k":  # the problem's own goal assignment only, and its verdict says so
        return one_assignment(
            problem, plan_elplan_k(problem, be, costs, limit, null_graph, eps, options, bounds)
        )
    if planner == "lplan":
        return plan_lplan(problem, be, costs, limit, null_graph, options, bounds.seconds)
    if planner == "flat":
        return plan_flat(problem, be, costs)
    if planner == "sequential":
        return plan_sequential(problem, be, costs, budget)
    if planner == "auto":
        return plan_auto(problem, be, costs, limit, eps, budget, options, bounds)
    if planner == "exact":  # its linear check is complete in its default mode
        return plan_exact(problem, be, costs, state_budget, seconds=bounds.seconds)
    return plan_basic(problem, be, costs)
