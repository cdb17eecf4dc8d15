"""LPLAN's option ``learn`` (beyond the paper): what Plan() learns where a node fails.

:class:`Learner` is what a :class:`~ppp_jax.planners.lplan.LinearSearch` with ``learn`` on asks at
three seams: the order of a node's candidates (:meth:`Learner.order`), the candidates of a failing
node that had no push at all (:meth:`Learner.learn`: nogoods, and the locked-set and cluster proofs
that no linear plan exists) and when to restart from the root (:meth:`Learner.restart_due`,
:meth:`Learner.restarting`). Nogoods are a heuristic, not a proof: once the search with them is
exhausted, the plain search decides. See docs/planners.md, "LPLAN's option `learn`".
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import NamedTuple, TypeVar

from ..queries import PushQuery
from ..world import Config, Problem, freeze, manhattan
from .geometry import component_ids, free_contacts
from .result import Counters
from .scheduler import Steps, ask

#: The first restart after RESTART_FIRST * n Plan() calls, each next one RESTART_GROWTH times later
#: (so the search ends exhaustive: its verdict is Plan()'s); each failure bumps the movables involved
#: by ACTIVITY_GROWTH times more than the one before (recent ones weigh more).
RESTART_FIRST = 2
RESTART_GROWTH = 1.5
ACTIVITY_GROWTH = 1.1
#: The cluster of a stuck movable checked alone (:meth:`Learner.cluster_check`): at most CLUSTER_SIZE
#: movables within CLUSTER_RADIUS cells (Manhattan, starts and goals), searched with at most
#: CLUSTER_CALLS Plan() calls.
CLUSTER_SIZE = 8
CLUSTER_RADIUS = 4
CLUSTER_CALLS = 2000

T = TypeVar("T")

#: An exhaustive Plan() of a problem from its start (the null graph, the default branching) with at
#: most the given calls, counting into the given counters: its outcome's status.
Exhaustive = Callable[[Problem, int, Counters], Steps[str]]


class Nogood(NamedTuple):
    """Learned: movable ``movable`` cannot be pushed to its goal once every one of ``blockers`` is at
    its goal, so it goes before the last of them."""

    movable: int
    blockers: frozenset[int]


class Restart(Exception):
    """Plan() learned new ordering constraints: search again from the root."""


class Locked(Exception):
    """No linear plan exists, since the movables ``args[0]`` (a frozenset of indices) lock each other
    (:meth:`Learner.locked_set`) or, when ``args[1]``, have no linear plan alone
    (:meth:`Learner.cluster_check`)."""

    def reason(self, problem: Problem) -> str:
        """The search's ``unsolvable`` reason."""
        names = ", ".join(repr(problem.names[i]) for i in sorted(self.args[0]))
        why = (
            "have no linear plan even alone (every other movable lifted)"
            if self.args[1]
            else "lock each other (none can be pushed to its goal while the others stand where they are)"
        )
        return f"no linear plan exists: movables {names} {why}"


class Learner:
    """What one search with option ``learn`` has learned about ``problem``, its IsPushable queries
    and the contact queries of its cluster checks counted into ``counters``; ``exhaustive`` runs the
    cluster checks' searches."""

    def __init__(self, problem: Problem, counters: Counters, exhaustive: Exhaustive) -> None:
        self.problem = problem
        self.counters = counters
        self.exhaustive = exhaustive
        self.nogoods: list[Nogood] = []  # what was learned, in order
        self.lock_checked: set[tuple[int, tuple[int, ...]]] = set()
        self.clusters: set[frozenset[int]] = set()
        self.root = problem.start  # the search's root: where the cluster checks start
        self.activity = [0.0] * len(problem.movables)  # bumped by failures
        self.bump, self.bumped = 1.0, False
        self.since, self.interval = 0, float(RESTART_FIRST * len(problem.movables))
        self.restarts = 0

    def restarting(self, root: Config, plan: Callable[[], Steps[T]]) -> Steps[T]:
        """``plan()`` (Plan() from ``root``) again after each :class:`Restart` it raises, until it
        returns."""
        self.root = root
        while True:
            self.since = self.counters.plan_calls
            try:
                return (yield from plan())
            except Restart:
                self.restarts += 1
                self.interval *= RESTART_GROWTH

    def restart_due(self) -> bool:
        """Whether the Plan() call about to be made restarts the search: a failure has bumped some
        movable since the last restart and the interval has passed (the next one comes then)."""
        if self.bumped and self.counters.plan_calls - self.since >= self.interval:
            self.bumped = False
            return True
        return False

    def order(self, candidates: list[int], remaining: tuple[int, ...]) -> list[int]:
        """``candidates`` (by distance) that complete no nogood, the most active first (stable)."""
        return sorted((i for i in candidates if self.allowed(i, remaining)), key=lambda i: -self.activity[i])

    def allowed(self, index: int, remaining: tuple[int, ...]) -> bool:
        """Pushing ``index`` now completes no learned nogood (a movable left whose whole blocker set
        would then be at its goals)."""
        return not any(
            index in ng.blockers
            and ng.movable in remaining
            and ng.movable != index
            and all(j == index or j not in remaining for j in ng.blockers)
            for ng in self.nogoods
        )

    def learn(self, config: Config, remaining: tuple[int, ...], stuck: list[int]) -> Steps[bool]:
        """For each of ``stuck`` (movables of ``remaining`` without any push from ``config``), a
        minimal set of the movables already at their goals that blocks it (:meth:`culprits`), learned
        as a :class:`Nogood`; when there is none (it is stuck even with them lifted), whether a
        :meth:`locked_set` of the movables left holds it (raises :class:`Locked`: no linear plan
        exists). True if a new nogood was learned."""
        added = False
        for x in stuck:
            blockers = yield from self.culprits(config, remaining, x)
            involved = {x, *(blockers or ())}
            if blockers is None:
                key = (x, remaining)
                if key not in self.lock_checked:
                    self.lock_checked.add(key)
                    held, lock = yield from self.locked_set(config, remaining, x)
                    if lock:
                        raise Locked(lock, False)
                    involved.update(held)
            elif blockers and Nogood(x, blockers) not in self.nogoods:
                self.nogoods.append(Nogood(x, blockers))
                added = True
            proof = yield from self.cluster_check(x, involved)
            if proof:
                raise Locked(proof, True)
            for j in involved:
                self.activity[j] += self.bump
            self.bumped = True
        self.bump *= ACTIVITY_GROWTH
        if self.bump > 1e100:  # rescale, keeping the order
            self.activity = [a / self.bump for a in self.activity]
            self.bump = 1.0
        return added

    def cluster_check(self, x: int, involved: set[int]) -> Steps[frozenset[int] | None]:
        """The movables near ``x`` (``involved`` first, then by distance from ``x``'s start and goal,
        at most :data:`CLUSTER_SIZE`) if they alone, from the search's root (the robot where it
        stood, every other movable lifted), have no linear plan by an exhaustive Plan() of at most
        :data:`CLUSTER_CALLS` calls; else None. Sound: a linear plan of the whole problem,
        restricted to them, is one of theirs (fewer obstacles, the same robot walks)."""
        p, root = self.problem, self.root
        here, goal = root.anchors[x], p.movables[x].goal

        def near(j: int) -> int:
            a, g = root.anchors[j], p.movables[j].goal or root.anchors[j]
            return min(manhattan(a, here), manhattan(a, goal), manhattan(g, here), manhattan(g, goal))

        pool = sorted(
            (j for j in range(len(p.movables)) if j != x), key=lambda j: (j not in involved, near(j), j)
        )
        cluster = frozenset(
            [x, *[j for j in pool if j in involved or near(j) <= CLUSTER_RADIUS][: CLUSTER_SIZE - 1]]
        )
        if len(cluster) < 2 or cluster in self.clusters:
            return None
        self.clusters.add(cluster)
        members = sorted(cluster)
        sub = Problem(
            f"{p.name}-cluster",
            p.walls,
            root.robot,
            None,
            tuple(replace(p.movables[j], start=root.anchors[j], group=None) for j in members),
        )
        counters = Counters()
        status = yield from self.exhaustive(sub, CLUSTER_CALLS, counters)
        self.counters.contact_queries += counters.contact_queries
        return cluster if status == "unsolvable" else None

    def stuck_anywhere(self, config: Config, index: int, present: list[int]) -> Steps[bool]:
        """Whether movable ``index`` cannot be pushed to its goal with the walls and ``present`` (at
        their anchors in ``config``) as the only obstacles, wherever the robot stands: one IsPushable
        query per free-space component that touches a free contact of it (none when none does)."""
        p = self.problem
        m = p.movables[index]
        grid = freeze(p, config, present)
        labels, _ = component_ids(freeze(p, config, [*present, index]))
        starts = {}
        for contact in free_contacts(grid, m.shape, config.anchors[index]):
            starts.setdefault(labels[contact], contact)
        queries = [PushQuery(grid, m.shape, config.anchors[index], m.goal, cell) for cell in starts.values()]
        if not queries:
            return True
        self.counters.is_pushable_calls += len(queries)
        return not any((yield from ask("is_pushable", queries)))

    def locked_set(
        self, config: Config, remaining: tuple[int, ...], x: int
    ) -> Steps[tuple[list[int], frozenset[int] | None]]:
        """A minimal set of the movables of ``remaining`` that keep ``x`` from its goal with the robot
        anywhere (empty when the robot's place is what matters), and a set K of them holding ``x``
        such that none of K can be pushed to
        its goal with the rest of K where it stands, every other movable lifted and the robot
        anywhere (:meth:`stuck_anywhere`); None if this finds none. Sound: the movables left have not
        moved since the search's root, and a linear plan moves each once, so the first of K to move
        would do so with the rest of K in place, in an environment with at least these obstacles.
        K is ``x`` and a minimal set of its blockers (lifted one by one, farthest first), checked."""
        p = self.problem
        rest = [j for j in remaining if j != x]
        if not (yield from self.stuck_anywhere(config, x, rest)):
            return [], None
        blockers = list(rest)
        for j in sorted(rest, key=lambda j: -manhattan(config.anchors[j], config.anchors[x])):
            fewer = [k for k in blockers if k != j]
            if (yield from self.stuck_anywhere(config, x, fewer)):
                blockers = fewer
        lock = [x, *blockers]
        for y in blockers:
            if p.movables[y].goal == config.anchors[y] or not (
                yield from self.stuck_anywhere(config, y, [k for k in lock if k != y])
            ):
                return blockers, None
        return blockers, frozenset(lock)

    def culprits(self, config: Config, remaining: tuple[int, ...], x: int) -> Steps[frozenset[int] | None]:
        """The movables placed by the search whose goal footprints, all together, keep movable ``x``
        from its goal in ``config`` (the others where they stand): None when ``x`` is stuck even
        without them; else minimal (each one matters once the rest of the set is lifted), found by
        putting the placed movables back one by one, farthest from ``x`` first (one IsPushable
        query each)."""
        p = self.problem
        m = p.movables[x]
        placed = [j for j in p.placed if j not in remaining]
        goal = p.robot_goal if len(remaining) == 1 else None
        keep = [j for j in range(len(p.movables)) if j != x and j not in placed]

        def pushable(present: list[int]) -> Steps[bool]:
            grid = freeze(p, config, [*keep, *present])
            self.counters.is_pushable_calls += 1
            return bool(
                (
                    yield from ask(
                        "is_pushable",
                        [PushQuery(grid, m.shape, config.anchors[x], m.goal, config.robot, goal)],
                    )
                )[0]
            )

        if not (yield from pushable([])):
            return None
        far = sorted(placed, key=lambda j: -manhattan(config.anchors[j], config.anchors[x]))
        present: list[int] = []
        blockers = []
        for j in far:
            if (yield from pushable([*present, j])):
                present.append(j)
            else:
                blockers.append(j)
        return frozenset(blockers)
