"""LPLAN (Section VI-C): depth-first search of the permutation net, guided by a precedence graph.

Each level pushes one movable non-preemptively to its goal. The candidates of a level are the
movables with zero in-degree among those left, closest to the robot first (Manhattan distance from
the robot's cell to the nearest footprint cell, ties by problem order); for each, the contacts the
robot may end in are examined in :func:`~ppp_jax.queries.contact_cells` order, and the option
``contacts`` (:data:`~ppp_jax.vocab.CONTACTS_MODES`) says which of them Plan() recurses into:

- ``all``: every reachable contact;
- ``components``: one per connected component (4-connected) of the robot's free space in the next
  level's environment (walls, the pushed movable at its goal, the others where they are), its first
  reachable contact standing for it: the robot walks between the others, so their subtrees are the
  same; the plan's leg ends at that representative;
- ``literal``: the paper's pseudo-code as written: once a contact has been recursed into, ``I_tmp``
  is FREEZE(I, M_c, goal) (the other movables no longer frozen, M_c's own goal frozen) and the
  remaining contacts are asked in that environment.

A movable already at its goal is a candidate like any other: first the "stay" option (the empty leg,
the robot stays; one PushCPath() call), then its reachable goal contacts outside the robot's
component: a loop push takes it away from its goal and back while nothing else moves, one
non-preemptive manipulation. On the last level the robot must end at its goal (anywhere if it has
none). A cyclic graph is reported as not linear without a search.

Beyond the paper, ``dead_ends`` memoizes failed subtrees: a Plan() node is determined by the movables
left (the others sit at their goals, those left where the search found them) and the robot's free-
space component (the robot walks anywhere in it), so a node whose whole subtree failed fails again.

Also beyond the paper, option ``learn`` (off by default and in the paper tables' modes) acts where a
Plan() node fails, on each candidate that had no push at all ("stuck"); with many movables the
pairwise graphs miss interactions of three or more, and chronological backtracking then tries the
orders of movables far from the few that interact:

- a minimal set of the movables already placed whose goal footprints keep it from its goal (all
  lifted, then put back one by one) becomes a :class:`Nogood` (it goes before the last of them);
- two sound proofs that no linear plan exists from the search's root end the search with
  ``unsolvable`` (:class:`Locked`): when it is stuck even with those all lifted, a locked set of the
  movables left (:meth:`LinearSearch.locked_set`); in any case, its cluster of nearby movables
  without a linear plan even alone (:meth:`LinearSearch.cluster_check`, once per cluster);
- the movables involved are bumped, candidates go by activity first, and the search restarts from
  the root at growing intervals (the contact memo makes the replayed prefix cheap; failed nodes stay
  failed, since nogoods only remove options).

Nogoods are a heuristic, not a proof: when the search with them is exhausted, the plain search runs
from the root (with the Plan() calls left), so its ``unsolvable`` keeps the meaning it has without
learning. Plans are built from the same queries either way.
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Any, NamedTuple

import networkx as nx
import numpy as np
from scipy import ndimage

from ..backends import Backend
from ..queries import Costs, PushQuery
from ..vocab import CONTACTS_MODES, ContactsMode, Failure
from ..world import Cell, Config, Problem, freeze, manhattan
from .assemble import Leg, Push, join, realize, stays
from .geometry import by_distance, free_contacts, others
from .precedence import (
    build_steps,
    describe_cycle,
    describe_obstruction,
    empty_graph,
    find_cycle,
    obstruction,
)
from .result import Counters, PlanResult, zero_timings
from .scheduler import NO_DEADLINE, Deadline, Effect, Recorded, Steps, ask, drive, resume, timed

#: The default of option ``contacts``, and of the dead-end memo (both beyond the paper's counts).
DEFAULT_CONTACTS: ContactsMode = "components"
DEFAULT_DEAD_ENDS = True
#: Option ``learn`` (beyond the paper; off in both of the paper tables' modes).
DEFAULT_LEARN = False


@dataclass(frozen=True)
class SearchOptions:
    """How Plan() branches: ``contacts`` (one of :data:`~ppp_jax.vocab.CONTACTS_MODES`), whether
    failed subtrees are memoized (``dead_ends``) and whether ordering constraints are learned from
    failures (``learn``, off in both of the paper tables' modes; see the module docstring)."""

    contacts: ContactsMode = DEFAULT_CONTACTS
    dead_ends: bool = DEFAULT_DEAD_ENDS
    learn: bool = DEFAULT_LEARN

    def __post_init__(self) -> None:
        if self.contacts not in CONTACTS_MODES:
            raise ValueError(f"contacts {self.contacts!r} is not one of {', '.join(CONTACTS_MODES)}")


#: Option ``learn``: the first restart after RESTART_FIRST * n Plan() calls, each next one
#: RESTART_GROWTH times later (so the search ends exhaustive: its verdict is Plan()'s); each failure
#: bumps the movables involved by ACTIVITY_GROWTH times more than the one before (recent ones weigh more).
#: Option ``learn``: the cluster of a stuck movable checked alone (:meth:`LinearSearch.cluster_check`):
#: at most CLUSTER_SIZE movables within CLUSTER_RADIUS cells (Manhattan, starts and goals), searched
#: with at most CLUSTER_CALLS Plan() calls.
CLUSTER_SIZE = 8
CLUSTER_RADIUS = 4
CLUSTER_CALLS = 2000
RESTART_FIRST = 2
RESTART_GROWTH = 1.5
ACTIVITY_GROWTH = 1.1

#: Asking ahead (:meth:`LinearSearch.speculate`): once the search has backtracked SPECULATE_AFTER
#: times, every Plan() node asks the first contact queries of its candidates and of the nodes below it
#: down to SPECULATE_DEPTH levels (0: only the prefetch of a node's other candidates). Off: on the
#: chunk sample (benchmarks/sweep.py) three levels halve the contact calls both ways (657 -> 291
#: batched, 1553 -> 853 one at a time) for 23% more queries, which makes the one-at-a-time way 10%
#: faster on JAX, the batched way no faster, and both 6% slower on numba.
SPECULATE_DEPTH = 0
SPECULATE_AFTER = 1
#: Asking ahead at a node whose first candidate failed (:meth:`LinearSearch.prefetch`): with at most
#: PREFETCH_ALL candidates (the paper tables' problems) the first contact queries of all the others
#: in one request, as before; with more, of the next 1, 2, 4, ... candidates, each batch once the
#: ones before failed. At n = 256 asking all of them cost 28,000 queries (68 of 102 s) where the
#: search read 499.
PREFETCH_ALL = 17

#: The default search: one recursion per component, failed subtrees memoized.
DEFAULT_SEARCH = SearchOptions()
#: The paper's search (every contact, no memo of failed subtrees).
PAPER_SEARCH = SearchOptions("all", False)


@dataclass(frozen=True)
class Choice:
    """One level of a linear plan: ``query``'s C-path pushes movable ``movable`` to its goal and leaves
    the robot at ``contact`` (on the last level without a robot goal: at any contact, optimally)."""

    movable: int
    contact: Cell
    query: PushQuery


@dataclass(frozen=True)
class Outcome:
    """What Plan() returned: ``solved`` with its choices, else ``unsolvable`` or ``limit`` and why."""

    status: str
    choices: tuple[Choice, ...] = ()
    reason: str | None = None


class LimitReached(Exception):
    """Plan() was about to exceed its call limit (no argument) or its time budget (the reason)."""


class Nogood(NamedTuple):
    """Learned (option ``learn``): movable ``movable`` cannot be pushed to its goal once every one of
    ``blockers`` is at its goal, so it goes before the last of them."""

    movable: int
    blockers: frozenset[int]


class Restart(Exception):
    """Plan() learned new ordering constraints (option ``learn``): search again from the root."""


class Locked(Exception):
    """Option ``learn``: no linear plan exists, since the movables ``args[0]`` (a frozenset of
    indices) lock each other (:meth:`LinearSearch.locked_set`) or, when ``args[1]``, have no linear
    plan alone (:meth:`LinearSearch.cluster_check`)."""


#: A Plan() node up to the robot's place in its component: the movables left and the component's
#: first cell (row-major).
Node = tuple[tuple[int, ...], Cell]


class Branch(NamedTuple):
    """A push Plan() may recurse into and the node it leads to (what :meth:`LinearSearch.choices` yields)."""

    choice: Choice
    node: Node


def component_ids(obstacles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The 4-connected components of the free cells of ``obstacles`` ``(H, W)``: their ``(H, W)``
    labels (0 on obstacles) and, per label, the flat index of its first cell (row-major); read-only.

    Memoized by the grid's content: Plan() asks for the same few grids again and again (2,115
    distinct among 29,731 calls in a paper_tables slice at n = 10), and labelling was a fifth of
    its time."""
    return _component_ids(np.packbits(obstacles).tobytes(), obstacles.shape)


@lru_cache(maxsize=4096)  # at most about 64 MiB of labels at 64x64
def _component_ids(packed: bytes, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    obstacles = (
        np.unpackbits(np.frombuffer(packed, np.uint8), count=shape[0] * shape[1]).reshape(shape).astype(bool)
    )
    labels, _ = ndimage.label(~obstacles)
    _, first = np.unique(labels.ravel(), return_index=True)
    labels.setflags(write=False)
    first.setflags(write=False)
    return labels, first


class LinearSearch:
    """PPP's Plan() over ``graph`` with at most ``max_calls`` Plan() calls, counting into ``counters``.

    :meth:`run` asks ``backend``; :meth:`steps` is the same search resumable (``backend`` may be None).

    Reachable contacts are memoized by (movable, configuration, robot cell, environment), since
    backtracking asks the same questions again; the memo does not change the paper's counts. When a
    node's first candidate fails, the first contact query of each other candidate is asked ahead in
    ONE request (:meth:`prefetch`; a failing node asks them all anyway): one backend call instead of
    one per candidate. With :data:`SPECULATE_DEPTH` > 0 (off by default), once the search has
    backtracked (:data:`SPECULATE_AFTER`), a node whose
    candidates are not known yet asks theirs and those of the nodes below it, one request per level
    (:meth:`speculate`, :data:`SPECULATE_DEPTH` levels): a failing subtree then takes a round per level
    instead of two per node, so a batch carries more of the long searches' queries. Answers asked
    ahead are counted when the search reads them, so the counters and the plan are those of the
    search without it.
    """

    def __init__(
        self,
        problem: Problem,
        backend: Backend | None,
        graph: nx.DiGraph,
        max_calls: float,
        counters: Counters,
        options: SearchOptions = DEFAULT_SEARCH,
        deadline: Deadline = NO_DEADLINE,
    ) -> None:
        self.problem = problem
        self.deadline = deadline  # checked at every Plan() call, as the call limit
        self.backend = backend
        self.graph = graph
        self.max_calls = max_calls
        self.counters = counters
        self.options = options
        self.memo: dict[tuple, tuple[Cell, ...]] = {}
        self.dead: set[Node] = set()
        self.nogoods: list[Nogood] = []  # option ``learn``: what was learned, in order
        self.lock_checked: set[tuple[int, tuple[int, ...]]] = set()
        self.clusters: set[frozenset[int]] = set()
        self.root = problem.start
        self.activity = [0.0] * len(problem.movables)  # option ``learn``: bumped by failures
        self.bump, self.bumped = 1.0, False
        self.since, self.interval = 0, float(RESTART_FIRST * len(problem.movables))
        self.restarts = 0
        self.ahead: dict[tuple, tuple[Cell, ...]] = {}  # contact answers asked ahead, not yet read

    def run(self, config: Config) -> Outcome:
        """Plan every movable from ``config``; ``solved`` with the choices, or why not."""
        return drive(self.steps(config), self.backend)

    def steps(self, config: Config) -> Steps[Outcome]:
        """:meth:`run` as a resumable search (its contact queries are requests)."""
        remaining = self.problem.placed  # movables without a goal stay where they are
        self.root = config
        try:
            choices = yield from (
                self.learning(config, remaining) if self.options.learn else self.plan(config, remaining)
            )
        except LimitReached as stop:
            return Outcome(
                "limit",
                reason=stop.args[0] if stop.args else f"Plan() call limit of {self.max_calls} reached",
            )
        except Locked as proof:
            names = ", ".join(repr(self.problem.names[i]) for i in sorted(proof.args[0]))
            why = (
                "have no linear plan even alone (every other movable lifted)"
                if proof.args[1]
                else "lock each other (none can be pushed to its goal while the others stand where they are)"
            )
            return Outcome("unsolvable", reason=f"no linear plan exists: movables {names} {why}")
        if choices is None:
            return Outcome("unsolvable", reason="LPLAN found no linear plan")
        return Outcome("solved", tuple(choices))

    def learning(self, config: Config, remaining: tuple[int, ...]) -> Steps[list[Choice] | None]:
        """Option ``learn``: Plan() restarted from the root after each failure that taught an ordering
        constraint; once exhausted with them, the plain Plan() on the original graph (its verdict)."""
        while True:
            self.since = self.counters.plan_calls
            try:
                choices = yield from self.plan(config, remaining)
                break
            except Restart:
                self.restarts += 1
                self.interval *= RESTART_GROWTH
        if choices is not None or not self.nogoods:
            return choices
        self.dead = set()  # the nogoods are no proof: search again without them
        self.options = replace(self.options, learn=False)
        return (yield from self.plan(config, remaining))

    def plan(self, config: Config, remaining: tuple[int, ...]) -> Steps[list[Choice] | None]:
        """One Plan() call: push one of ``remaining`` to its goal and recurse; None on FAILURE."""
        if self.counters.plan_calls >= self.max_calls:
            raise LimitReached
        if self.deadline.passed():
            raise LimitReached(self.deadline.reason)
        if self.options.learn and self.bumped and self.counters.plan_calls - self.since >= self.interval:
            self.bumped = False
            raise Restart
        self.counters.plan_calls += 1
        order = self.candidates(config, remaining)
        if (
            SPECULATE_DEPTH
            and order
            and self.counters.backtracks >= SPECULATE_AFTER
            and self.known(config, order[0], tuple(i for i in remaining if i != order[0])) is None
        ):
            yield from self.speculate(config, remaining, SPECULATE_DEPTH)
        stuck: list[int] = []  # option ``learn``: the candidates without any push
        asked, width = 1, len(order) - 1 if len(order) <= PREFETCH_ALL else 1
        for k, index in enumerate(order):
            if k == asked:  # the candidates so far failed: ask the next ones' first queries ahead, at once
                yield from self.prefetch(config, order[k : k + width], remaining)
                asked, width = k + width, 2 * width
            rest = tuple(i for i in remaining if i != index)
            branches = self.choices(config, index, rest)
            item, pushed = resume(branches), False
            while item is not None:
                if not isinstance(item, Branch):  # a contact query: pass it up, hand its answer back
                    item = resume(branches, (yield item))
                    continue
                choice, node = item
                pushed = True
                if not rest:
                    return [choice]
                if node in self.dead:
                    self.counters.dead_end_skips += 1
                else:
                    self.counters.branches += 1
                    anchors = list(config.anchors)
                    anchors[index] = self.problem.movables[index].goal
                    tail = yield from self.plan(Config(choice.contact, tuple(anchors)), rest)
                    if tail is not None:
                        return [choice, *tail]
                    if self.options.dead_ends:
                        self.dead.add(node)
                item = resume(branches)
            if self.options.learn and not pushed:
                stuck.append(index)
        self.counters.backtracks += 1
        if stuck and (yield from self.learn(config, remaining, stuck)):
            raise Restart
        return None

    def candidates(self, config: Config, remaining: tuple[int, ...]) -> list[int]:
        """The candidates of the Plan() node (``config``, ``remaining``) in the order Plan() tries them."""
        names = self.problem.names
        left = {names[i] for i in remaining}
        current = [i for i in remaining if not any(p in left for p in self.graph.predecessors(names[i]))]
        order = by_distance(self.problem, config, current)
        if self.options.learn:  # the most active first (stable: by distance among equals)
            order = sorted((i for i in order if self.allowed(i, remaining)), key=lambda i: -self.activity[i])
        return order

    def learn(self, config: Config, remaining: tuple[int, ...], stuck: list[int]) -> Steps[bool]:
        """Option ``learn``: for each of ``stuck`` (movables of ``remaining`` without any push from
        ``config``), a minimal set of the movables already at their goals that blocks it
        (:meth:`culprits`), learned as a :class:`Nogood`; when there is none (it is stuck even with
        them lifted), whether a :meth:`locked_set` of the movables left holds it (raises
        :class:`Locked`: no linear plan exists). True if a new nogood was learned."""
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
        """Option ``learn``: the movables near ``x`` (``involved`` first, then by distance from ``x``'s
        start and goal, at most :data:`CLUSTER_SIZE`) if they alone, from the search's root
        (the robot where it stood, every other movable lifted), have no linear plan by an exhaustive
        Plan() of at most :data:`CLUSTER_CALLS` calls; else None. Sound: a linear plan of the whole
        problem, restricted to them, is one of theirs (fewer obstacles, the same robot walks)."""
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
        search = LinearSearch(sub, None, empty_graph(sub.names), CLUSTER_CALLS, Counters(), DEFAULT_SEARCH)
        outcome = yield from search.steps(sub.start)
        self.counters.contact_queries += search.counters.contact_queries
        return cluster if outcome.status == "unsolvable" else None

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

    def allowed(self, index: int, remaining: tuple[int, ...]) -> bool:
        """Option ``learn``: pushing ``index`` now completes no learned nogood (a movable left whose
        whole blocker set would then be at its goals)."""
        return not any(
            index in ng.blockers
            and ng.movable in remaining
            and ng.movable != index
            and all(j == index or j not in remaining for j in ng.blockers)
            for ng in self.nogoods
        )

    def choices(
        self, config: Config, index: int, rest: tuple[int, ...]
    ) -> Generator[Effect | Branch, Any, None]:
        """The pushes of movable ``index`` that Plan() recurses into, in order, each a :class:`Branch`
        with the node it leads to, among the contact queries they need; every contact examined
        counts as one PushCPath() call."""
        p, m = self.problem, self.problem.movables[index]
        anchor, counters = config.anchors[index], self.counters
        grid = freeze(p, config, others(p, index))  # I_tmp: every other movable where it stands
        if not rest and p.robot_goal is not None:  # the last leg ends at the robot's goal
            query = self.first_query(config, index, rest, grid)
            counters.push_c_path_calls += 1
            if (yield from self.reachable(config, index, rest, query, False)):
                yield Branch(Choice(index, p.robot_goal, query), ((), p.robot_goal))
            return
        after = list(config.anchors)
        after[index] = m.goal
        labels, first = component_ids(freeze(p, Config(config.robot, tuple(after)), range(len(p.movables))))

        def node(cell: Cell) -> Node:
            return rest, divmod(int(first[labels[cell]]), labels.shape[1])

        own = labels[config.robot] if anchor == m.goal else -1
        if anchor == m.goal:  # stay: the robot may walk anywhere in its component at the next level
            counters.push_c_path_calls += 1
            yield Branch(
                Choice(
                    index, config.robot, PushQuery(grid, m.shape, anchor, anchor, config.robot, config.robot)
                ),
                node(config.robot),
            )
        query = self.first_query(config, index, rest, grid)
        literal, seen = False, {own}
        for contact in free_contacts(grid, m.shape, m.goal):
            counters.push_c_path_calls += 1
            if contact not in (yield from self.reachable(config, index, rest, query, literal)):
                continue
            if labels[contact] == own or (self.options.contacts == "components" and labels[contact] in seen):
                continue
            seen.add(labels[contact])
            yield Branch(
                Choice(index, contact, replace(query, robot_goal=contact) if rest else query), node(contact)
            )
            if self.options.contacts == "literal" and not literal:
                literal = True
                done = [j for j in p.placed if j != index and j not in rest]
                lit = freeze(p, Config(config.robot, tuple(after)), [*done, index])
                query = PushQuery(lit, m.shape, anchor, m.goal, config.robot)

    def first_query(self, config: Config, index: int, rest: tuple[int, ...], grid=None) -> PushQuery:
        """The first contact query :meth:`choices` asks for movable ``index`` (``grid``: I_tmp, every
        other movable frozen where it stands, when the caller has it)."""
        p, m = self.problem, self.problem.movables[index]
        if grid is None:
            grid = freeze(p, config, others(p, index))
        return PushQuery(grid, m.shape, config.anchors[index], m.goal, config.robot, self.robot_goal(rest))

    def robot_goal(self, rest: tuple[int, ...]) -> Cell | None:
        """Where the robot must end the leg of a candidate after which ``rest`` are left."""
        return self.problem.robot_goal if not rest else None

    def first_key(self, config: Config, index: int, rest: tuple[int, ...]) -> tuple | None:
        """The memo key of :meth:`first_query` (without freezing its grid); None when the query
        :func:`~.assemble.stays` (nothing to ask)."""
        goal = self.robot_goal(rest)
        if config.anchors[index] == self.problem.movables[index].goal and goal == config.robot:
            return None
        return self.key(config, index, rest, goal, False)

    def prefetch(self, config: Config, indices: list[int], remaining: tuple[int, ...]) -> Steps[None]:
        """Ask the first contact queries of candidates ``indices`` at ``config`` that are not known yet,
        in one request (:meth:`ask_ahead`)."""
        yield from self.ask_ahead(
            [(config, index, tuple(i for i in remaining if i != index)) for index in indices]
        )

    def ask_ahead(self, items: list[tuple[Config, int, tuple[int, ...]]]) -> Steps[None]:
        """Ask the first contact queries of ``items`` (configuration, candidate, the movables left after
        it) that are not known yet, in one request; :meth:`reachable` reads (and counts) them when the
        search gets there. A failing call is ignored here: the search meets the error where it would
        have without asking ahead."""
        keys, queries = [], []
        for config, index, rest in items:
            key = self.first_key(config, index, rest)
            if key is not None and key not in self.memo and key not in self.ahead and key not in keys:
                keys.append(key)
                queries.append(self.first_query(config, index, rest))
        try:
            answers = yield from ask("reachable_contacts", queries)
        except Exception:  # noqa: BLE001 - asked again, and raised, when the search needs it
            return
        for key, contacts in zip(keys, answers, strict=True):
            self.ahead[key] = tuple(contacts)

    def known(self, config: Config, index: int, rest: tuple[int, ...]) -> tuple[Cell, ...] | None:
        """The answer of candidate ``index``'s first contact query at ``config`` if it is known (read
        or asked ahead), without counting it; None if not."""
        key = self.first_key(config, index, rest)
        if key is None:
            return (config.robot,)
        return self.memo.get(key, self.ahead.get(key))

    def children(
        self, config: Config, index: int, rest: tuple[int, ...], reach: tuple[Cell, ...]
    ) -> list[tuple[Node, Config]]:
        """The nodes (and their configurations) :meth:`choices` would recurse into for candidate
        ``index`` at ``config``, its first contact query answered ``reach``; in literal mode only the
        first (the others need the refrozen environment's queries); none on the last level."""
        p, m = self.problem, self.problem.movables[index]
        if not rest:
            return []
        anchor = config.anchors[index]
        after = list(config.anchors)
        after[index] = m.goal
        labels, first = component_ids(freeze(p, Config(config.robot, tuple(after)), range(len(p.movables))))
        own = labels[config.robot] if anchor == m.goal else -1
        cells = [config.robot] if anchor == m.goal else []
        seen = {own}
        for contact in free_contacts(freeze(p, config, others(p, index)), m.shape, m.goal):
            if (
                contact not in reach
                or labels[contact] == own
                or (self.options.contacts == "components" and labels[contact] in seen)
            ):
                continue
            seen.add(labels[contact])
            cells.append(contact)
        if self.options.contacts == "literal":
            cells = cells[: 1 + (anchor == m.goal)]
        return [
            ((rest, divmod(int(first[labels[c]]), labels.shape[1])), Config(c, tuple(after))) for c in cells
        ]

    def speculate(self, config: Config, remaining: tuple[int, ...], depth: int) -> Steps[None]:
        """Ask ahead, level by level (one request per level, ``depth`` levels), the first contact
        queries of every candidate of the node (``config``, ``remaining``) and of the nodes below it
        that the search may visit (known answers only, dead ends skipped): a failing subtree asks them
        all, but one level of its nodes per round instead of one node."""
        frontier, visited = [(config, remaining)], set()
        for level in range(depth):
            items = [
                (c, i, tuple(j for j in rem if j != i))
                for c, rem in frontier
                for i in self.candidates(c, rem)
            ]
            yield from self.ask_ahead(items)
            if level + 1 == depth:
                return
            frontier = []
            for c, i, rest in items:
                reach = self.known(c, i, rest)
                for node, child in self.children(c, i, rest, reach) if reach is not None else ():
                    if node not in self.dead and node not in visited:
                        visited.add(node)
                        frontier.append((child, rest))

    @staticmethod
    def key(
        config: Config, index: int, rest: tuple[int, ...], robot_goal: Cell | None, literal: bool
    ) -> tuple:
        """The memo key of a contact query ending at ``robot_goal`` (``literal``: asked in the literal
        mode's refrozen environment)."""
        return (index, rest if literal else (), config.anchors, config.robot, robot_goal, literal)

    def reachable(
        self, config: Config, index: int, rest: tuple[int, ...], query: PushQuery, literal: bool
    ) -> Steps[tuple[Cell, ...]]:
        """``backend.reachable_contacts`` of ``query``, memoized (the robot's own cell when nothing moves);
        ``literal``: ``query`` is asked in the refrozen environment of the literal mode."""
        if stays(query):
            return (config.robot,)
        key = self.key(config, index, rest, query.robot_goal, literal)
        if key not in self.memo:
            self.counters.contact_queries += 1
            ahead = self.ahead.pop(key, None)
            self.memo[key] = (
                ahead if ahead is not None else tuple((yield from ask("reachable_contacts", [query]))[0])
            )
        return self.memo[key]


def call_limit(problem: Problem, limit: int | None) -> int:
    """The Plan() call limit: ``limit``, or n**3 by default (our reading of the paper)."""
    return len(problem.movables) ** 3 if limit is None else limit


def plan_lplan(
    problem: Problem,
    backend: Backend,
    costs: Costs = Costs(),
    limit: int | None = None,
    null_graph: bool = False,
    options: SearchOptions = DEFAULT_SEARCH,
    seconds: float | None = None,
) -> PlanResult:
    """LPLAN: the maximal precedence graph (or the null graph), then Plan(), then the paths in one batch.

    No plan: ``unsolvable`` when a movable cannot reach its goal even alone (failure ``stuck
    alone``), when the graph has a cycle (``cyclic graph``) or when the search fails (``acyclic but
    LPLAN failed``); ``limit`` when the Plan() call limit is reached or, checked at every Plan() call,
    ``seconds`` have passed (None: no time budget).
    """
    return drive(lplan_steps(problem, backend.name, costs, limit, null_graph, options, seconds), backend)


def lplan_steps(
    problem: Problem,
    backend_name: str,
    costs: Costs = Costs(),
    limit: int | None = None,
    null_graph: bool = False,
    options: SearchOptions = DEFAULT_SEARCH,
    seconds: float | None = None,
) -> Steps[PlanResult]:
    """:func:`plan_lplan` as a resumable search, its result naming backend ``backend_name``."""
    deadline = Deadline.start(seconds)
    counters, timings, facts = Counters(), zero_timings(), {}
    graph = empty_graph(problem.names)

    def unsolved(status: str, reason: str | None, failure: Failure) -> PlanResult:
        return PlanResult(
            status,
            "lplan",
            backend_name,
            problem_class="unsolved",
            reason=reason,
            failure=failure,
            counters=counters.as_dict(),
            timings=timings,
            facts=facts,
        )

    if not null_graph:
        with timed(timings, "precedence_s"):
            prec, calls = yield from build_steps(problem, problem.start)
        counters.is_pushable_calls += calls
        facts["graph_acyclic"] = find_cycle(prec.mpg) is None
        why = not_linear(prec.stuck, obstruction(prec))
        if why:
            return unsolved("unsolvable", why, "stuck alone" if prec.stuck else "cyclic graph")
        graph = prec.mpg
    search = LinearSearch(problem, None, graph, call_limit(problem, limit), counters, options, deadline)
    with timed(timings, "search_s"):
        outcome = yield from search.steps(problem.start)
    if outcome.status != "solved":
        return unsolved(outcome.status, outcome.reason, search_failure(outcome))
    with timed(timings, "paths_s"):
        legs = yield from realize_steps(pushes(problem, outcome.choices), costs)
    moves, segments = join(legs)
    return PlanResult(
        "solved",
        "lplan",
        backend_name,
        moves,
        segments,
        "linear",
        counters=counters.as_dict(),
        timings=timings,
        facts=facts,
    )


def realize_steps(pushes: list[Push], costs: Costs) -> Steps[list[Leg]]:
    """:func:`~.assemble.realize` as a resumable search (its one ``push_c_paths`` request)."""
    paths = yield from ask("push_c_paths", [p.query for p in pushes if not stays(p.query)], costs)
    return realize(pushes, Recorded({"push_c_paths": paths}), costs)


def search_failure(outcome: Outcome) -> Failure:
    """The failure of a Plan() search that did not solve: ``limit`` or ``acyclic but LPLAN failed``."""
    return "limit" if outcome.status == "limit" else "acyclic but LPLAN failed"


def pushes(problem: Problem, choices: tuple[Choice, ...]) -> list[Push]:
    """The legs that realize ``choices``."""
    return [Push(problem.movables[c.movable].name, c.query) for c in choices]


def not_linear(stuck: tuple[str, ...], cycle: list[str] | None) -> str | None:
    """Why a problem is not linear, from its stuck movables and an :func:`~.precedence.obstruction` of
    its graphs (a cycle of the MPG, or a blocking movable without a goal); None if neither."""
    if stuck:
        return f"movable {stuck[0]!r} cannot be pushed to its goal even alone"
    if cycle and len(cycle) == 1:
        return f"not linear: {describe_obstruction(cycle)}"
    if cycle:
        return f"not linear: the maximal precedence graph has the cycle {describe_cycle(cycle)}"
    return None
