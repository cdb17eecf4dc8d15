"""PPP's precedence graphs (Section VI-B): initial (IPG), goal (GPG) and maximal (MPG = IPG u GPG).

Nodes are movable names. IPG: M_j -> M_i when M_i cannot be pushed from its current anchor to its
goal with only M_j frozen at its current anchor. GPG: M_i -> M_j when M_i cannot be pushed to its
goal with only M_j frozen at its goal. "Current" is any composite configuration, so ELPLAN can
rebuild edges from a perturbed start.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import networkx as nx

from ..backends import Backend
from ..errors import InputError
from ..queries import PushQuery
from ..vocab import Cell
from ..world import Config, Problem, paint
from .geometry import others
from .pairs import PairOracle, Test, enabled
from .scheduler import Steps, ask, drive

IPG, GPG = "ipg", "gpg"


@dataclass(frozen=True, eq=False)
class EdgeTest:
    """An IsPushable test whose negative answer puts ``edge`` into graph ``graph`` (IPG or GPG): movable
    ``moving`` from anchor ``start`` to its goal with only movable ``frozen`` frozen at anchor ``at``
    (its :attr:`query` is built when asked for)."""

    graph: str
    edge: tuple[str, str]
    problem: Problem = field(repr=False)
    moving: int
    start: Cell
    frozen: int
    at: Cell

    @cached_property
    def query(self) -> PushQuery:
        """The backend query of the test (FREEZE of the walls with ``frozen`` at ``at``)."""
        fm, mm = self.problem.movables[self.frozen], self.problem.movables[self.moving]
        return PushQuery(paint(self.problem.walls, fm.shape, self.at), mm.shape, self.start, mm.goal)

    @property
    def test(self) -> Test:
        """The test as :mod:`.pairs` reads it."""
        return (self.moving, self.start, self.frozen, self.at)


@dataclass(frozen=True)
class Precedence:
    """The IPG and GPG of one configuration, and the movables that cannot reach their goals even alone.

    The graphs are never mutated after construction; :meth:`with_moved` returns a new value.
    """

    ipg: nx.DiGraph
    gpg: nx.DiGraph
    stuck: tuple[str, ...] = ()
    #: The movables without a goal: LPLAN never moves them, so one that blocks another (an IPG
    #: out-edge) must be perturbed as a cycle would be (:func:`obstruction`).
    fixed: tuple[str, ...] = ()
    #: The shortcuts that answered the graphs' tests (None: every test asked), for the tests of the
    #: edges recomputed later (:func:`answers_steps`).
    oracle: PairOracle | None = field(default=None, compare=False)

    @property
    def mpg(self) -> nx.DiGraph:
        """The maximal precedence graph, the union of the IPG and the GPG."""
        return nx.compose(self.ipg, self.gpg)

    def beta(self, name: str) -> int:
        """beta(M): the out-degree of M in the IPG, the number of movables M blocks at its anchor."""
        return int(self.ipg.out_degree(name))

    def with_moved(self, name: str, tests: Sequence[EdgeTest], answers: Sequence[bool]) -> Precedence:
        """The graphs after movable ``name`` moved: its anchor-dependent edges replaced by ``tests``' results.

        Those edges are every IPG edge touching ``name`` and its GPG out-edges; the GPG in-edges
        (another movable moving while ``name`` sits at its goal) do not depend on its anchor.
        """
        ipg, gpg = self.ipg.copy(), self.gpg.copy()
        ipg.remove_edges_from(list(ipg.in_edges(name)) + list(ipg.out_edges(name)))
        gpg.remove_edges_from(list(gpg.out_edges(name)))
        graphs = {IPG: ipg, GPG: gpg}
        for test, ok in zip(tests, answers, strict=True):
            if not ok:
                graphs[test.graph].add_edge(*test.edge)
        return Precedence(ipg, gpg, self.stuck, self.fixed, self.oracle)


def answers_steps(
    problem: Problem,
    tests: Sequence[EdgeTest],
    oracle: PairOracle | None,
    alone: Sequence[tuple[int, Cell]] = (),
) -> Steps[list[bool]]:
    """The IsPushable answers of ``tests`` and then of the ``alone`` checks ((movable, anchor): to its
    goal, no other movable present): every query in one request without ``oracle``, else settled by
    its shortcuts (:mod:`.pairs`; the same answers)."""
    if oracle is None:
        queries = [t.query for t in tests] + [alone_at(problem, i, s) for i, s in alone]
        return [bool(a) for a in (yield from ask("is_pushable", queries))]
    return (yield from oracle.answers_steps([t.test for t in tests] + [(i, s, -1, None) for i, s in alone]))


def alone_query(problem: Problem, config: Config, index: int) -> PushQuery:
    """IsPushable of movable ``index`` from its anchor in ``config`` to its goal, no other movable present."""
    return alone_at(problem, index, config.anchors[index])


def alone_at(problem: Problem, index: int, anchor: Cell) -> PushQuery:
    """IsPushable of movable ``index`` from ``anchor`` to its goal, no other movable present."""
    m = problem.movables[index]
    return PushQuery(problem.walls, m.shape, anchor, m.goal)


def ipg_test(problem: Problem, config: Config, moving: int, frozen: int) -> EdgeTest:
    """``moving`` to its goal with only ``frozen`` frozen at its anchor in ``config``; fails: frozen -> moving."""
    fm, mm = problem.movables[frozen], problem.movables[moving]
    return EdgeTest(
        IPG, (fm.name, mm.name), problem, moving, config.anchors[moving], frozen, config.anchors[frozen]
    )


def gpg_test(problem: Problem, config: Config, moving: int, frozen: int) -> EdgeTest:
    """``moving`` to its goal with only ``frozen`` frozen at its goal; fails: moving -> frozen."""
    fm, mm = problem.movables[frozen], problem.movables[moving]
    return EdgeTest(GPG, (mm.name, fm.name), problem, moving, config.anchors[moving], frozen, fm.goal)


def moving_tests(problem: Problem, config: Config, index: int) -> list[EdgeTest]:
    """The tests with movable ``index`` moving from its anchor in ``config``: IPG in-edges, GPG out-edges
    (none for a movable without a goal: it never moves to one; a GPG test only against movables with
    a goal, since one without a goal has none to be frozen at)."""
    if problem.movables[index].goal is None:
        return []
    return [
        t
        for j in others(problem, index)
        for t in (
            ipg_test(problem, config, index, j),
            *((gpg_test(problem, config, index, j),) if problem.movables[j].goal is not None else ()),
        )
    ]


def blocking_tests(problem: Problem, config: Config, index: int) -> list[EdgeTest]:
    """The tests with movable ``index`` frozen at its anchor in ``config``: its IPG out-edges (its beta)."""
    return [
        ipg_test(problem, config, j, index)
        for j in others(problem, index)
        if problem.movables[j].goal is not None
    ]


def pair_tests(problem: Problem, config: Config) -> list[EdgeTest]:
    """The 2·n·(n-1) IPG and GPG tests at ``config`` (fewer with movables without a goal)."""
    return [t for i in range(len(problem.movables)) for t in moving_tests(problem, config, i)]


def graph_queries(
    problem: Problem, config: Config, tests: Sequence[EdgeTest] | None = None
) -> list[PushQuery]:
    """Every IsPushable query of the graphs at ``config``: the alone checks (one per movable with a
    goal), then the pair tests (``tests`` when the caller has built them already)."""
    alone = [alone_query(problem, config, i) for i in problem.placed]
    return alone + [t.query for t in (pair_tests(problem, config) if tests is None else tests)]


def build(
    problem: Problem, config: Config, backend: Backend, shortcuts: bool | None = None
) -> tuple[Precedence, int]:
    """The IPG and GPG at ``config``; also returns the number of IsPushable checks they stand for.

    The checks are the n "alone" checks and the 2·n·(n-1) pair checks (Section VI-B): all in ONE
    batched IsPushable call without the shortcuts of :mod:`.pairs`, else most of them settled on the
    host and the rest asked in a few rounds (``shortcuts`` None: from
    :data:`~.pairs.SHORTCUTS_FROM` movables on). The graphs are the same either way.
    """
    return drive(build_steps(problem, config, shortcuts), backend)


def build_steps(
    problem: Problem, config: Config, shortcuts: bool | None = None
) -> Steps[tuple[Precedence, int]]:
    """:func:`build` as a resumable search (one IsPushable request without the shortcuts); InputError
    under chain pushes (the graphs' pair tests are SP^1's: a blocker there may be pushed along instead)."""
    if problem.pushes != "single":
        raise InputError(
            f"the precedence graphs are SP^1-only (one movable per push) and this problem has "
            f"{problem.pushes} pushes",
            problem.name,
        )
    placed = problem.placed
    n = len(placed)
    fixed = tuple(m.name for m in problem.movables if m.goal is None)
    ipg, gpg = empty_graph(problem.names), empty_graph(problem.names)
    if not enabled(problem, shortcuts):
        tests = pair_tests(problem, config)
        queries = graph_queries(problem, config, tests)
        answers = [bool(a) for a in (yield from ask("is_pushable", queries))]
        edges = [(t.graph, t.edge) for t in tests]
        oracle = None
    else:  # the same tests in the same order (pair_tests'), as tuples: no query built unless asked
        oracle = PairOracle(problem, config)
        names, anchors, goals = problem.names, config.anchors, problem.goal_anchors
        tuples: list[Test] = []
        edges = []
        for i in placed:
            for j in others(problem, i):
                tuples.append((i, anchors[i], j, anchors[j]))
                edges.append((IPG, (names[j], names[i])))
                if goals[j] is not None:
                    tuples.append((i, anchors[i], j, goals[j]))
                    edges.append((GPG, (names[i], names[j])))
        got = yield from oracle.answers_steps([*tuples, *((i, anchors[i], -1, None) for i in placed)])
        answers = got[len(tuples) :] + got[: len(tuples)]
    stuck = tuple(problem.movables[i].name for i, ok in zip(placed, answers[:n], strict=True) if not ok)
    graphs = {IPG: ipg, GPG: gpg}
    for (graph, edge), ok in zip(edges, answers[n:], strict=True):
        if not ok:
            graphs[graph].add_edge(*edge)
    return Precedence(ipg, gpg, stuck, fixed, oracle), n + len(edges)


def empty_graph(names: Iterable[str]) -> nx.DiGraph:
    """A precedence graph with the nodes ``names`` and no edge (the null graph)."""
    graph = nx.DiGraph()
    graph.add_nodes_from(names)
    return graph


def find_cycle(graph: nx.DiGraph) -> list[str] | None:
    """The nodes of one directed cycle of ``graph`` in order, or None when it is acyclic."""
    try:
        edges = nx.find_cycle(graph)
    except nx.NetworkXNoCycle:
        return None
    return [u for u, _ in edges]


def obstruction(prec: Precedence) -> list[str] | None:
    """What the graphs say rules out a linear plan: a cycle of the MPG (its nodes in order), or a movable
    without a goal that blocks another (a one-node list: LPLAN never moves it); None when neither."""
    cycle = find_cycle(prec.mpg)
    if cycle is not None:
        return cycle
    return next(([f] for f in prec.fixed if prec.ipg.out_degree(f) > 0), None)


def describe_obstruction(obstacle: Sequence[str]) -> str:
    """An :func:`obstruction` in words."""
    if len(obstacle) == 1:
        return f"the movable {obstacle[0]!r}, which has no goal, blocks another"
    return f"the cycle {describe_cycle(obstacle)}"


def two_cycle_with(graph: nx.DiGraph, name: str, among: Iterable[str]) -> str | None:
    """The first node of ``among`` that forms a 2-cycle with ``name`` in ``graph``, or None."""
    return next((h for h in among if graph.has_edge(name, h) and graph.has_edge(h, name)), None)


def describe_cycle(cycle: Sequence[str]) -> str:
    """A cycle as ``A -> B -> A``."""
    return " -> ".join([*cycle, cycle[0]])
