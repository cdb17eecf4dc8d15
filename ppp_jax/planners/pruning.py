"""Sound pruning for the exact planner: dead anchors per movable, frozen sets off their goals, corrals.

A state is dead (no plan from it exists) when a movable stands on an anchor from which it can reach
none of its goals even alone with walls only (:func:`live_anchors`: a backward pull search from the
goals, the robot's reach relaxed to "any contact cell off the walls"; a goal-free movable is never
dead), or when a set of movables can never move again and one of them is off its goals
(:func:`~ppp_jax.planners.sequential.frozen_off_goal`, a push onto a dead anchor counting as none). Both hold for any shape, both contact rules
and both push rules: under chain pushes a movable pushed along by another may be pushed on any face,
so the tables take every shape with the ``any`` contact rule, and ``frozen`` takes the chain rule.
Under single pushes with one-cell movables only, a state is also dead by the corral test
(:mod:`.corral`, the sequential planner's too).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..vocab import INF
from ..world import Cell, Config, Problem
from .corral import Corrals, applies
from .sequential import frozen_off_goal, goal_set, push_distances, pushed_shape

#: How many pruned configurations a :class:`Pruner` keeps (for the soundness tests).
KEPT = 32


def live_anchors(problem: Problem, index: int) -> np.ndarray | None:
    """``(H, W)`` bool: the anchors from which movable ``index`` can reach one of its goals with only
    the walls (:func:`~ppp_jax.planners.sequential.push_distances` from each goal); None for a movable
    without a goal (it may end anywhere, so no anchor is dead)."""
    goals = goal_set(problem, index)
    if not goals:
        return None
    shape = pushed_shape(problem, index)
    return np.any([push_distances(problem.walls, shape, g) < INF for g in goals], axis=0)


def cornered_start(problem: Problem) -> list[int]:
    """The movables of a dead corral at ``problem``'s start (:mod:`.corral`, with the
    :func:`live_anchors` tables), empty when there is none or the test does not apply."""
    corrals = corral_test(problem)
    return corrals.dead(problem.start.anchors, problem.robot_start) if corrals else []


def corral_test(problem: Problem, live: tuple[np.ndarray | None, ...] = ()) -> Corrals | None:
    """``problem``'s corral test with the ``live`` tables (empty: :func:`live_anchors`, one table
    per shape and goal set, which a group's members share); None where it does not apply."""
    if not applies(problem):
        return None
    n = len(problem.movables)
    goals = tuple(goal_set(problem, i) for i in range(n))
    if not live:
        tables: dict[tuple, np.ndarray | None] = {}
        for i in range(n):
            key = (problem.movables[i].shape, goals[i])
            if key not in tables:
                tables[key] = live_anchors(problem, i)
        live = tuple(tables[(problem.movables[i].shape, goals[i])] for i in range(n))
    return Corrals(problem, live, goals)


@dataclass
class Pruner:
    """The dead test of a problem's states, memoized on the anchors (dead anchors, frozen sets) and
    then, where it applies, the corral test (:mod:`.corral`, which looks at the robot's cell too);
    counts the states it pruned and keeps the first :data:`KEPT` of them."""

    problem: Problem
    live: tuple[np.ndarray | None, ...] = ()
    memo: dict[tuple[Cell, ...], bool] = field(default_factory=dict)
    pruned: int = 0
    kept: list[Config] = field(default_factory=list)
    #: whether to use the corral test where it applies (SP^1, one-cell movables)
    corral: bool = True

    def __post_init__(self) -> None:
        if not self.live:
            self.live = tuple(live_anchors(self.problem, i) for i in range(len(self.problem.movables)))
        self.corrals = corral_test(self.problem, self.live) if self.corral else None

    def dead(self, config: Config) -> bool:
        """Whether no plan exists from ``config`` by the tests above (counted and kept when so)."""
        anchors = config.anchors
        verdict = self.memo.get(anchors)
        if verdict is None:
            verdict = any(
                t is not None and not t[a] for t, a in zip(self.live, anchors, strict=True)
            ) or bool(frozen_off_goal(self.problem, anchors, self.live))
            self.memo[anchors] = verdict
        if not verdict and self.corrals is not None:
            verdict = bool(self.corrals.dead(anchors, config.robot))
        if verdict:
            self.pruned += 1
            if len(self.kept) < KEPT:
                self.kept.append(config)
        return verdict
