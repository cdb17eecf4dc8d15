"""The flat-problem planner of the experiments (Section VIII): one permutation, no backtracking.

Movables are pushed in problem order, each planned alone by an optimal PushCPath() with the others
as obstacles where they stand; the robot starts each push where the previous one ended and the
last push ends at the robot's goal (anywhere if it has none). Used to discard trivial problems.
"""

from __future__ import annotations

from ..backends import Backend
from ..queries import Costs, PushQuery
from ..world import Config, Problem, freeze
from .assemble import Leg, join
from .geometry import others
from .result import Counters, PlanResult, timed, zero_timings


def plan_flat(problem: Problem, backend: Backend, costs: Costs = Costs()) -> PlanResult:
    """Push every movable with a goal to it in problem order; class ``flat`` when that works.

    No plan: ``unsolvable`` naming the first movable whose push fails (the problem may still be
    solvable in another order).
    """
    counters, timings = Counters(), zero_timings()
    config, legs = problem.start, []
    placed = problem.placed  # movables without a goal stay where they are
    n = len(placed)
    with timed(timings, "search_s"):
        for k, i in enumerate(placed):
            m = problem.movables[i]
            grid = freeze(problem, config, others(problem, i))
            robot_goal = problem.robot_goal if k == n - 1 else None
            query = PushQuery(grid, m.shape, config.anchors[i], m.goal, config.robot, robot_goal)
            counters.push_c_path_calls += 1
            path = backend.push_c_paths([query], costs)[0]
            if path is None:
                return PlanResult.unsolved(
                    "unsolvable",
                    "flat",
                    backend.name,
                    reason=f"the flat order fails at movable {m.name!r} (push {k + 1} of {n})",
                    counters=counters.as_dict(),
                    timings=timings,
                )
            anchors = list(config.anchors)
            anchors[i] = m.goal
            config = Config(path.end[1], tuple(anchors))
            legs.append(Leg(m.name, path.moves))
    moves, segments = join(legs)
    return PlanResult(
        "solved", "flat", backend.name, moves, segments, "flat", counters=counters.as_dict(), timings=timings
    )
