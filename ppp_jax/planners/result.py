"""What a planner returns, and its plan-JSON form (the file contract in docs/formats.md)."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from typing import Any

from ..vocab import CLASSES, FAILURES, STATUSES, Failure, ProblemClass, SegmentKind, Status
from ..world import Problem

PLAN_FORMAT = "ppp-jax-plan/1"
#: The time split of Table IV that LPLAN, ELPLAN and the flat planner always report (0 when unused).
TIMINGS = ("precedence_s", "perturb_s", "search_s", "paths_s")


@dataclass
class Counters:
    """The experiments' counters (Section VIII), accumulated while one problem is planned.

    ``push_c_path_calls`` counts the contacts LPLAN examines, in contact order, as the paper counts
    PushCPath() calls (a movable already at its goal: its "stay" option counts one); ``branches``
    the recursions Plan() actually made; ``dead_end_skips`` the recursions the dead-end memo saved;
    ``contact_queries`` the ``reachable_contacts`` queries actually sent after memoization.
    """

    plan_calls: int = 0
    backtracks: int = 0
    push_c_path_calls: int = 0
    branches: int = 0
    dead_end_skips: int = 0
    contact_queries: int = 0
    is_pushable_calls: int = 0
    perturbed_movables: int = 0
    perturbation_pushes: int = 0

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


def zero_timings() -> dict[str, float]:
    """Every :data:`TIMINGS` key at zero."""
    return dict.fromkeys(TIMINGS, 0.0)


@contextmanager
def timed(timings: dict[str, float], key: str) -> Iterator[None]:
    """Add the wall time of the ``with`` body to ``timings[key]``."""
    t0 = time.perf_counter()
    try:
        yield
    finally:
        timings[key] = timings.get(key, 0.0) + time.perf_counter() - t0


@dataclass(frozen=True)
class Segment:
    """Moves ``[begin, end)`` of the plan that push ``movable`` (``kind``: push or perturb)."""

    movable: str
    begin: int
    end: int
    kind: SegmentKind = "push"


@dataclass
class PlanResult:
    """Outcome of planning one problem. ``moves`` is the whole LURD plan when solved."""

    status: Status
    planner: str
    backend: str
    moves: str = ""
    segments: list[Segment] = field(default_factory=list)
    problem_class: ProblemClass | None = None
    reason: str | None = None
    #: Why LPLAN/ELPLAN found no plan, one of :data:`~ppp_jax.vocab.FAILURES` (None when solved,
    #: on an error and for the other planners).
    failure: Failure | None = None
    counters: dict[str, int] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    #: Yes/no findings for the experiments' tables, e.g. ``graph_acyclic``: the start's maximal
    #: precedence graph is cycle-free (set whenever the planner built it).
    facts: dict[str, bool] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"status {self.status!r} is not one of {STATUSES}")
        if self.problem_class not in (None, *CLASSES):
            raise ValueError(f"class {self.problem_class!r} is not one of {CLASSES}")
        if self.failure not in (None, *FAILURES):
            raise ValueError(f"failure {self.failure!r} is not one of {FAILURES}")

    @classmethod
    def unsolved(cls, status: Status, planner: str, backend: str, **fields: Any) -> PlanResult:
        """A result without a plan (class ``unsolved``): ``status`` and the other fields as given."""
        return cls(status, planner, backend, problem_class="unsolved", **fields)

    def to_plan(self, problem: Problem) -> dict:
        """The plan JSON object."""
        return {
            "format": PLAN_FORMAT,
            "problem": problem.name,
            "problem_hash": problem.digest,
            "planner": self.planner,
            "backend": self.backend,
            "status": self.status,
            "class": self.problem_class,
            "reason": self.reason,
            "failure": self.failure,
            "moves": self.moves,
            "segments": [
                {"movable": s.movable, "begin": s.begin, "end": s.end, "kind": s.kind} for s in self.segments
            ],
            "counters": dict(self.counters),
            "timings": {k: round(v, 6) for k, v in self.timings.items()},
        }

    def summary(self, problem: Problem) -> str:
        """A few human lines: status, class, counters and the time split."""
        lines = [f"{problem.name}: {self.status}" + (f" ({self.reason})" if self.reason else "")]
        if self.failure:
            lines.append(f"failure: {self.failure}")
        if self.problem_class:
            lines.append(f"class: {self.problem_class}")
        if self.moves:
            pushes = sum(ch.isupper() for ch in self.moves)
            lines.append(f"moves: {len(self.moves)} ({pushes} pushes, {len(self.moves) - pushes} transits)")
        if self.counters:
            lines.append("counters: " + ", ".join(f"{k}={v}" for k, v in self.counters.items()))
        if self.timings:
            lines.append("time: " + ", ".join(f"{k}={v:.3f}s" for k, v in self.timings.items()))
        if "expanded" in self.counters and self.timings.get("search_s"):
            rate = self.counters["expanded"] / self.timings["search_s"]
            bound = (
                f", search cost {self.counters['plan_g']} >= lower bound {self.counters['lower_bound']}"
                if self.counters.get("lower_bound")
                else ""
            )
            lines.append(f"search: {self.counters['expanded']} expansions, {rate:.0f} per second{bound}")
        if self.moves:
            lines.append(f"plan: {self.moves}")
        return "\n".join(lines)
