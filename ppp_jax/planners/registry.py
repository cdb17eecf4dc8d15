"""The planners by name: one :class:`PlannerEntry` each (its search, the push rules it plans for, its
refusals, a line for ``--help``), in the order ``ppp-jax plan --help`` lists them."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..backend_base import Backend
from ..vocab import PUSH_RULES, PushRule
from ..world import Problem
from . import basic, exact
from .assignment import assignment_steps, one_assignment
from .auto import plan_auto
from .basic import plan_basic
from .elplan import elplan_steps
from .elplan_k import plan_elplan_k
from .exact import plan_exact
from .flat import plan_flat
from .lplan import lplan_steps
from .options import PlannerOptions
from .result import PlanResult
from .scheduler import Steps, Sync
from .sequential import plan_sequential

#: A planner's resumable search: ``(problem, backend name, checked options, wall seconds or None)``.
Search = Callable[[Problem, str, PlannerOptions, float | None], Steps[PlanResult]]
#: A planner run in one piece on a backend (it becomes one :class:`~.scheduler.Sync` effect).
Whole = Callable[[Problem, Backend, PlannerOptions, float | None], PlanResult]


@dataclass(frozen=True)
class PlannerEntry:
    name: str
    search: Search
    description: str
    #: the problems' ``pushes`` it plans for (SP^1-only: its precedence graphs assume one movable a push)
    pushes: tuple[PushRule, ...] = PUSH_RULES
    #: whether it has a time budget when none is given (:data:`~.sequential.DEFAULT_TIME_BUDGET`)
    timed: bool = False
    #: whether it stops at the Plan() call limit (``limit``, :func:`~.lplan.call_limit`)
    call_limited: bool = False
    #: its own refusals of a problem (InputError), before any search
    check: Callable[[Problem, PlannerOptions], None] | None = None


def whole(run: Whole) -> Search:
    """``run`` as a search: one effect that runs it on the scheduler's backend."""

    def search(
        problem: Problem, backend_name: str, o: PlannerOptions, seconds: float | None
    ) -> Steps[PlanResult]:
        result: Any = yield Sync(lambda be: run(problem, be, o, seconds))
        return result

    return search


def _lplan(
    problem: Problem, backend_name: str, o: PlannerOptions, seconds: float | None
) -> Steps[PlanResult]:
    return assignment_steps(
        problem,
        lambda p, left: lplan_steps(p, backend_name, o.costs, o.limit, o.null_graph, o.search, left),
        o.assignments,
        seconds,
    )


def _elplan(
    problem: Problem, backend_name: str, o: PlannerOptions, seconds: float | None
) -> Steps[PlanResult]:
    return assignment_steps(
        problem,
        lambda p, left: elplan_steps(
            p, backend_name, o.costs, o.limit, o.null_graph, o.eps, o.search, left, o.select
        ),
        o.assignments,
        seconds,
    )


def _elplan_k(problem: Problem, be: Backend, o: PlannerOptions, seconds: float | None) -> PlanResult:
    # the problem's own goal assignment only, and its verdict says so
    return one_assignment(
        problem,
        plan_elplan_k(problem, be, o.costs, o.limit, o.null_graph, o.eps, o.search, o.bounds(seconds)),
    )


def _auto(problem: Problem, be: Backend, o: PlannerOptions, seconds: float | None) -> PlanResult:
    return plan_auto(
        problem, be, o.costs, o.limit, o.eps, o.budget(seconds), o.search, o.bounds(seconds), corral=o.corral
    )


SINGLE: tuple[PushRule, ...] = ("single",)
_ENTRIES = (
    PlannerEntry(
        "elplan",
        _elplan,
        "perturb if the precedence graph has a cycle, then LPLAN",
        pushes=SINGLE,
        call_limited=True,
    ),
    PlannerEntry(
        "elplan-k",
        whole(_elplan_k),
        "a bounded search over perturbations (LP_eps^k), then LPLAN",
        pushes=SINGLE,
        call_limited=True,
    ),
    PlannerEntry(
        "lplan", _lplan, "precedence-guided search of push orders", pushes=SINGLE, call_limited=True
    ),
    # SP^1 pushes are legal under both rules
    PlannerEntry("flat", whole(lambda p, be, o, s: plan_flat(p, be, o.costs)), "one fixed order"),
    PlannerEntry(
        "exact",
        # its linear check is complete in its default mode
        whole(lambda p, be, o, s: plan_exact(p, be, o.costs, o.state_budget, seconds=s)),
        "optimal search of the full composite space (tiny problems)",
        check=lambda p, o: exact.check(p, o.state_budget),
    ),
    PlannerEntry(
        "basic",
        # its one movable has no chain
        whole(lambda p, be, o, s: plan_basic(p, be, o.costs)),
        "PPP's one-movable planner",
        check=lambda p, o: basic.check(p),
    ),
    PlannerEntry(
        "sequential",
        whole(lambda p, be, o, s: plan_sequential(p, be, o.costs, o.budget(s), corral=o.corral)),
        "complete search of macro pushes",
        timed=True,
    ),
    PlannerEntry(
        "auto",
        whole(_auto),
        "elplan, then elplan-k, then sequential (within --time-budget and --node-budget)",
        timed=True,
    ),
)
#: Every planner by name.
REGISTRY: dict[str, PlannerEntry] = {e.name: e for e in _ENTRIES}


def entry(name: str) -> PlannerEntry:
    """The planner called ``name``; ValueError naming every planner otherwise."""
    if name not in REGISTRY:
        raise ValueError(f"unknown planner {name!r}: expected one of {', '.join(REGISTRY)}")
    return REGISTRY[name]


def described(default: str) -> str:
    """The planners for ``--help``: ``elplan (default): ...; elplan-k: ...``."""
    return "; ".join(
        f"{e.name}{' (default)' if e.name == default else ''}: {e.description}" for e in REGISTRY.values()
    )
