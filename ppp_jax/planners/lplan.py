"""LPLAN (Section VI-C): depth-first search of the permutation net, guided by a precedence graph.

Each level of Plan() (:class:`LinearSearch`) pushes one movable non-preemptively to its goal: the
zero in-degree movables left, closest to the robot first, each from the contacts the option
``contacts`` (:data:`~ppp_jax.vocab.CONTACTS_MODES`) lets it recurse into; a movable at its goal may
stay or make a loop push; ``dead_ends`` memoizes failed subtrees and option ``learn`` hands failing
nodes to :mod:`.learn` (both beyond the paper). A cyclic graph is reported as not linear without a
search. See docs/planners.md, "LPLAN" and "LPLAN's option `learn`".
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

import networkx as nx

from ..backends import Backend
from ..queries import Costs, PushQuery
from ..vocab import CONTACTS_MODES, ContactsMode, Failure
from ..world import Cell, Config, Problem, freeze
from .assemble import Leg, Push, join, realize, stays
from .geometry import by_distance, component_ids, free_contacts, others
from .learn import Learner, Locked, Restart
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
    failures (``learn``, off in both of the paper tables' modes; see :mod:`.learn`)."""

    contacts: ContactsMode = DEFAULT_CONTACTS
    dead_ends: bool = DEFAULT_DEAD_ENDS
    learn: bool = DEFAULT_LEARN

    def __post_init__(self) -> None:
        if self.contacts not in CONTACTS_MODES:
            raise ValueError(f"contacts {self.contacts!r} is not one of {', '.join(CONTACTS_MODES)}")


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


#: A Plan() node up to the robot's place in its component: the movables left and the component's
#: first cell (row-major).
Node = tuple[tuple[int, ...], Cell]


class Branch(NamedTuple):
    """A push Plan() may recurse into and the node it leads to (what :meth:`LinearSearch.choices` yields)."""

    choice: Choice
    node: Node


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
        self.learner: Learner | None = Learner(problem, counters, exhaustive_steps) if options.learn else None
        self.ahead: dict[tuple, tuple[Cell, ...]] = {}  # contact answers asked ahead, not yet read

    def run(self, config: Config) -> Outcome:
        """Plan every movable from ``config``; ``solved`` with the choices, or why not."""
        return drive(self.steps(config), self.backend)

    def steps(self, config: Config) -> Steps[Outcome]:
        """:meth:`run` as a resumable search (its contact queries are requests)."""
        remaining = self.problem.placed  # movables without a goal stay where they are
        try:
            choices = yield from (
                self.learning(config, remaining) if self.learner else self.plan(config, remaining)
            )
        except LimitReached as stop:
            return Outcome(
                "limit",
                reason=stop.args[0] if stop.args else f"Plan() call limit of {self.max_calls} reached",
            )
        except Locked as proof:
            return Outcome("unsolvable", reason=proof.reason(self.problem))
        if choices is None:
            return Outcome("unsolvable", reason="LPLAN found no linear plan")
        return Outcome("solved", tuple(choices))

    def learning(self, config: Config, remaining: tuple[int, ...]) -> Steps[list[Choice] | None]:
        """Option ``learn``: Plan() restarted from the root after each failure that taught an ordering
        constraint; once exhausted with them, the plain Plan() on the original graph (its verdict)."""
        choices = yield from self.learner.restarting(config, lambda: self.plan(config, remaining))
        if choices is not None or not self.learner.nogoods:
            return choices
        self.dead, self.learner = set(), None  # the nogoods are no proof: search again without them
        self.options = replace(self.options, learn=False)
        return (yield from self.plan(config, remaining))

    def plan(self, config: Config, remaining: tuple[int, ...]) -> Steps[list[Choice] | None]:
        """One Plan() call: push one of ``remaining`` to its goal and recurse; None on FAILURE."""
        if self.counters.plan_calls >= self.max_calls:
            raise LimitReached
        if self.deadline.passed():
            raise LimitReached(self.deadline.reason)
        if self.learner and self.learner.restart_due():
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
            if self.learner and not pushed:
                stuck.append(index)
        self.counters.backtracks += 1
        if stuck and (yield from self.learner.learn(config, remaining, stuck)):
            raise Restart
        return None

    def candidates(self, config: Config, remaining: tuple[int, ...]) -> list[int]:
        """The candidates of the Plan() node (``config``, ``remaining``) in the order Plan() tries them."""
        names = self.problem.names
        left = {names[i] for i in remaining}
        current = [i for i in remaining if not any(p in left for p in self.graph.predecessors(names[i]))]
        order = by_distance(self.problem, config, current)
        if self.learner:  # the most active first (stable: by distance among equals)
            order = self.learner.order(order, remaining)
        return order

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


def exhaustive_steps(problem: Problem, max_calls: int, counters: Counters) -> Steps[str]:
    """The status of Plan() of ``problem`` from its start on the null graph, with the default search
    (what option ``learn``'s cluster checks ask, :data:`~.learn.Exhaustive`)."""
    outcome = yield from LinearSearch(problem, None, empty_graph(problem.names), max_calls, counters).steps(
        problem.start
    )
    return outcome.status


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
        return PlanResult.unsolved(
            status,
            "lplan",
            backend_name,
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
