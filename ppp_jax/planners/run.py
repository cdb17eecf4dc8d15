"""The one front door: ``plan_problem(problem, planner=..., backend=...) -> PlanResult``."""

from __future__ import annotations

from ..backends import Backend, get_backend
from ..errors import InputError
from ..queries import Costs
from ..world import Problem, problem_errors
from .auto import plan_auto
from .basic import plan_basic
from .elplan import DEFAULT_EPS, plan_elplan
from .exact import DEFAULT_STATE_BUDGET, plan_exact
from .flat import plan_flat
from .lplan import plan_lplan
from .result import PlanResult
from .sequential import DEFAULT_NODE_BUDGET, DEFAULT_TIME_BUDGET, Budget, plan_sequential

PLANNERS = ("elplan", "lplan", "flat", "exact", "basic", "sequential", "auto")


def plan_problem(problem: Problem, planner: str = "elplan", backend: str | Backend = "reference",
                 costs: Costs = Costs(), limit: int | None = None, null_graph: bool = False,
                 eps: float = DEFAULT_EPS, state_budget: int = DEFAULT_STATE_BUDGET,
                 node_budget: int = DEFAULT_NODE_BUDGET, time_budget: float = DEFAULT_TIME_BUDGET) -> PlanResult:
    """Plan ``problem`` with ``planner`` (one of :data:`PLANNERS`) on ``backend``.

    ``limit`` caps Plan() calls (default n**3), ``null_graph`` searches without precedence, ``eps``
    is ELPLAN's neighbourhood and ``state_budget`` the exact planner's; ``node_budget`` (states
    expanded) and ``time_budget`` (wall seconds) bound the sequential planner, and the whole of
    ``auto`` (see :mod:`.auto` for the split). Bad input (a malformed
    problem, no movables, a bad argument, an exact instance above its budget) raises InputError;
    any other exception inside a planner becomes status ``error`` with the message in ``reason``.
    """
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
    if node_budget < 1:
        raise InputError(f"the node budget must be at least 1, got {node_budget}", "--node-budget")
    if not time_budget > 0:
        raise InputError(f"the time budget must be a positive number of seconds, got {time_budget}", "--time-budget")
    budget = Budget(int(node_budget), float(time_budget))
    be = get_backend(backend) if isinstance(backend, str) else backend
    try:
        if planner == "elplan":
            return plan_elplan(problem, be, costs, limit, null_graph, eps)
        if planner == "lplan":
            return plan_lplan(problem, be, costs, limit, null_graph)
        if planner == "flat":
            return plan_flat(problem, be, costs)
        if planner == "sequential":
            return plan_sequential(problem, be, costs, budget)
        if planner == "auto":
            return plan_auto(problem, be, costs, limit, eps, budget)
        if planner == "exact":
            return plan_exact(problem, be, costs, state_budget)
        return plan_basic(problem, be, costs)
    except InputError:
        raise
    except Exception as err:
        return PlanResult("error", planner, be.name, problem_class="unsolved", reason=f"{type(err).__name__}: {err}")
