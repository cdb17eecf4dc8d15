"""The one front door: ``plan_problem(problem, planner=..., backend=...) -> PlanResult``."""

from __future__ import annotations

import time

from ..backends import Backend, get_backend
from ..errors import InputError
from ..queries import Costs, PushQuery
from ..world import Problem
from .result import PlanResult, Segment

PLANNERS = ("basic",)


def plan_basic(problem: Problem, backend: Backend, costs: Costs) -> PlanResult:
    """PPP's basic planner (Section IV) on a problem with exactly one movable."""
    if len(problem.movables) != 1:
        raise InputError(f"the basic planner handles one movable; this problem has {len(problem.movables)}",
                         problem.name)
    m = problem.movables[0]
    query = PushQuery(problem.walls, m.shape, m.start, m.goal, problem.robot_start, problem.robot_goal)
    t0 = time.perf_counter()
    path = backend.push_c_paths([query], costs)[0]
    timings = {"push_c_path_s": time.perf_counter() - t0}
    if path is None:
        return PlanResult("unsolvable", "basic", backend.name, problem_class="unsolvable",
                          reason="no pushing C-path", counters={"push_c_path_calls": 1}, timings=timings)
    return PlanResult("solved", "basic", backend.name, moves=path.moves,
                      segments=[Segment(m.name, 0, len(path.moves))], problem_class="flat",
                      counters={"push_c_path_calls": 1, "cost": path.cost}, timings=timings)


def plan_problem(problem: Problem, planner: str = "basic", backend: str | Backend = "reference",
                 costs: Costs = Costs()) -> PlanResult:
    """Plan ``problem`` with ``planner`` on ``backend``; see :data:`PLANNERS`."""
    be = get_backend(backend) if isinstance(backend, str) else backend
    if planner == "basic":
        return plan_basic(problem, be, costs)
    raise ValueError(f"unknown planner {planner!r}: expected one of {', '.join(PLANNERS)}")
