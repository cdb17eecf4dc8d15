"""PPP's basic planner (Section IV) as a front-end planner: one optimal PushCPath() for one movable."""

from __future__ import annotations

from ..backends import Backend
from ..errors import InputError
from ..queries import Costs, PushQuery
from ..world import Problem
from .result import PlanResult, Segment, timed


def check(problem: Problem) -> None:
    """InputError unless the basic planner can take ``problem``: one movable, with a goal."""
    if len(problem.movables) != 1:
        raise InputError(
            f"the basic planner handles one movable; this problem has {len(problem.movables)}", problem.name
        )
    if problem.movables[0].goal is None:
        raise InputError(
            f"movable {problem.movables[0].name!r} has no goal: nothing for the basic planner to do",
            problem.name,
        )


def plan_basic(problem: Problem, backend: Backend, costs: Costs = Costs()) -> PlanResult:
    """An optimal plan of a problem with exactly one movable (InputError otherwise); ``unsolvable``
    when no pushing C-path exists."""
    check(problem)
    m = problem.movables[0]
    query = PushQuery(problem.walls, m.shape, m.start, m.goal, problem.robot_start, problem.robot_goal)
    timings: dict[str, float] = {}
    with timed(timings, "push_c_path_s"):
        path = backend.push_c_paths([query], costs)[0]
    if path is None:
        return PlanResult.unsolved(
            "unsolvable",
            "basic",
            backend.name,
            reason="no pushing C-path",
            counters={"push_c_path_calls": 1},
            timings=timings,
        )
    return PlanResult(
        "solved",
        "basic",
        backend.name,
        moves=path.moves,
        segments=[Segment(m.name, 0, len(path.moves))] if path.moves else [],
        problem_class="flat",
        counters={"push_c_path_calls": 1, "cost": path.cost},
        timings=timings,
    )
