"""What a planner returns, and its plan-JSON form (the file contract in the README)."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..world import Problem

STATUSES = ("solved", "unsolvable", "limit", "error")
PLAN_FORMAT = "ppp-jax-plan/1"


@dataclass(frozen=True)
class Segment:
    """Moves ``[begin, end)`` of the plan that push ``movable`` (``kind``: push or perturb)."""

    movable: str
    begin: int
    end: int
    kind: str = "push"


@dataclass
class PlanResult:
    """Outcome of planning one problem. ``moves`` is the whole LURD plan when solved."""

    status: str
    planner: str
    backend: str
    moves: str = ""
    segments: list[Segment] = field(default_factory=list)
    problem_class: str | None = None
    reason: str | None = None
    counters: dict[str, int] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"status {self.status!r} is not one of {STATUSES}")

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
        if self.problem_class:
            lines.append(f"class: {self.problem_class}")
        if self.moves:
            pushes = sum(ch.isupper() for ch in self.moves)
            lines.append(f"moves: {len(self.moves)} ({pushes} pushes, {len(self.moves) - pushes} transits)")
        if self.counters:
            lines.append("counters: " + ", ".join(f"{k}={v}" for k, v in self.counters.items()))
        if self.timings:
            lines.append("time: " + ", ".join(f"{k}={v:.3f}s" for k, v in self.timings.items()))
        if self.moves:
            lines.append(f"plan: {self.moves}")
        return "\n".join(lines)
