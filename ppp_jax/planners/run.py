"""The one front door: ``plan_problem(problem, planner, backend, options) -> PlanResult``."""

from __future__ import annotations

from typing import Any

from ..backends import Backend, get_backend
from ..errors import InputError
from ..world import Problem, problem_errors
from .options import DEFAULT_PLANNER, PlannerOptions
from .registry import REGISTRY, entry
from .result import PlanResult
from .scheduler import Steps, drive
from .sequential import DEFAULT_TIME_BUDGET
from .timing import TimedBackend

#: Every planner's name (:data:`~.registry.REGISTRY`'s order).
PLANNERS = tuple(REGISTRY)
#: The planners that refuse a problem with chain pushes: their precedence graphs are SP^1's (the flat
#: planner's SP^1 pushes are legal under both rules, and the basic planner's one movable has no chain).
SINGLE_PUSH_PLANNERS = tuple(name for name, e in REGISTRY.items() if "chain" not in e.pushes)
#: The planners with a time budget by default (:data:`DEFAULT_TIME_BUDGET` seconds); the others have
#: none unless one is given, so their plans do not depend on the machine's speed.
TIMED_BY_DEFAULT = tuple(name for name, e in REGISTRY.items() if e.timed)


def plan_problem(
    problem: Problem,
    planner: str = DEFAULT_PLANNER,
    backend: str | Backend = "reference",
    options: PlannerOptions = PlannerOptions(),
    **overrides: Any,
) -> PlanResult:
    """Plan ``problem`` with ``planner`` (one of :data:`PLANNERS`) on ``backend`` with ``options``
    (:class:`~.options.PlannerOptions`; ``overrides`` replace some of them by name, e.g.
    ``eps=4.0``, and ``costs=Costs(...)`` sets both step costs).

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
    lets the sequential search (also auto's stage) go on after a plan for cheaper ones within its
    budgets. ``select`` breaks the ties of ELPLAN's Select() (:data:`~ppp_jax.vocab.SELECT_MODES`).
    The result's timings add ``kernel_s``, the time spent in backend queries. Bad input (a malformed
    problem, no movables, a bad option, an exact instance above its budget) raises InputError (an
    unknown planner ValueError); any other exception inside a planner becomes status ``error`` with
    the message in ``reason``.
    """
    options = checked_options(problem, planner, options.replaced(**overrides))
    be = TimedBackend(get_backend(backend) if isinstance(backend, str) else backend)
    result = drive(_search(problem, planner, be.name, options), be)
    result.timings["kernel_s"] = be.seconds
    return result


def plan_steps(
    problem: Problem,
    planner: str = DEFAULT_PLANNER,
    backend_name: str = "reference",
    options: PlannerOptions = PlannerOptions(),
    **overrides: Any,
) -> Steps[PlanResult]:
    """:func:`plan_problem` as a resumable search for :func:`~.scheduler.schedule` (its result without
    ``kernel_s``, which the scheduler measures): LPLAN and ELPLAN are resumed query by query, the
    other planners run as one :class:`~.scheduler.Sync` effect. Bad input raises InputError when
    the search starts; any other exception becomes status ``error``."""
    checked = checked_options(problem, planner, options.replaced(**overrides))
    return (yield from _search(problem, planner, backend_name, checked))


def _search(problem: Problem, planner: str, backend_name: str, options: PlannerOptions) -> Steps[PlanResult]:
    """The planner's search on checked options; a failing planner is a result, not a crash."""
    seconds = time_limit(planner, options.time_budget)
    try:
        return (yield from REGISTRY[planner].search(problem, backend_name, options, seconds))
    except InputError:
        raise
    except Exception as err:  # noqa: BLE001 - a failing planner is a result, not a crash
        return PlanResult.unsolved("error", planner, backend_name, reason=f"{type(err).__name__}: {err}")


def time_limit(planner: str, time_budget: float | None) -> float | None:
    """The wall seconds ``planner`` may take: ``time_budget``, else its default (None: no limit)."""
    if time_budget is not None:
        return float(time_budget)
    return DEFAULT_TIME_BUDGET if planner in TIMED_BY_DEFAULT else None


def checked_options(problem: Problem, planner: str, options: PlannerOptions) -> PlannerOptions:
    """``options`` checked (:meth:`~.options.PlannerOptions.checked`, errors naming the flags) for
    ``planner`` on ``problem``: InputError (ValueError for an unknown planner) on bad input to
    :func:`plan_problem`, the planner's own refusals included (the basic planner's one movable, the
    exact planner's state budget), so a caller can check everything before it starts."""
    plan = entry(planner)
    errors = problem_errors(problem)
    if errors:
        raise InputError(errors[0], problem.name)
    if not problem.movables:
        raise InputError("nothing to rearrange: the problem has no movables", problem.name)
    options = options.checked()
    if problem.pushes not in plan.pushes:
        raise InputError(
            f"the {planner} planner is SP^1-only (its precedence graphs assume one movable per "
            f"push) and this problem has {problem.pushes} pushes: use --planner auto, sequential or "
            f"exact",
            problem.name,
        )
    if plan.check is not None:
        plan.check(problem, options)
    return options
