"""IsPushable tests settled without a search where that is provably the full answer (issue 26).

A *test* asks whether movable ``i`` can be pushed from anchor ``s`` to its goal, the robot anywhere,
with the walls and some frozen footprints as obstacles: none (the "alone" check) or one other movable
``j`` at an anchor ``a`` (a precedence graph's pair test; Perturb()'s conditions). Three sound
shortcuts answer most of them before the backend is asked, and the rest are asked in few queries:

- **witness** ("yes", no backend): a concrete plan of ``i`` alone (:mod:`.witness`, found on the
  host) whose swept cells avoid ``j``'s footprint at ``a`` is a plan with ``j`` frozen there;
- **stuck** ("no", no backend): adding an obstacle never makes a movable pushable, so when ``i``
  cannot reach its goal alone from ``s``, no pair test of it can;
- **groups** ("yes" for many, one query): for the same reason, when ``i`` is pushable with a whole
  set of partners frozen at once, it is pushable with each of them alone; a set that fails is split
  in halves (nearest partners first) until a failing set is a single pair, whose answer is then the
  backend's own. Sets are asked round by round, every set of a round in one request.

Every answer equals the full answer (the backend's IsPushable of that test), so graphs, plans and
counters do not change (``is_pushable_calls`` still counts the tests, not the queries sent);
:class:`PairStats` says how each test was settled. The shortcuts run from :data:`SHORTCUTS_FROM`
movables on; below that, and where they are off, every test goes to the backend as before.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from ..errors import InputError
from ..queries import PushQuery
from ..vocab import Cell
from ..world import Config, Problem
from .scheduler import Steps, ask
from .witness import PAD, REACH, Distances, Witness, find_witness, padded_free

#: The shortcuts run for problems of at least this many movables (``shortcuts=None``, the default of
#: :func:`~.precedence.build`): below, the graphs' 2n(n-1) queries are cheap, and the paper tables'
#: problems (n <= 10) are planned exactly as before, timings included.
SHORTCUTS_FROM = 16
#: A partner set of at most this many pairs is asked pair by pair instead of as a group first.
GROUP_FROM = 3
#: From this many pair tests of one movable on, :meth:`PairOracle.touched` checks them in NumPy.
VECTOR_FROM = 32
#: The most IsPushable queries of one request: the grids of a long batch are built as they are asked.
CHUNK = 1024

#: A test: (moving movable, its anchor, frozen movable or -1 for none, the frozen one's anchor).
Test = tuple[int, Cell, int, Cell | None]


#: The switch for every planner and tool: ``on`` (any n), ``off`` (every test to the backend, as
#: before issue 26) or ``auto`` (the default: from :data:`SHORTCUTS_FROM` movables on). The answers,
#: graphs and plans are the same either way; only the time differs.
SWITCH = "PPP_PAIR_SHORTCUTS"


def switch() -> bool | None:
    """:data:`SWITCH` from the environment: True (``on``), False (``off``) or None (``auto``, unset)."""
    raw = os.environ.get(SWITCH, "auto")
    text = raw.strip().lower()
    if text not in ("on", "off", "auto"):  # a user's mistake: one line, exit code 2 from the CLI
        raise InputError(f"expected on, off or auto, not {raw!r}", f"environment variable {SWITCH}")
    return None if text == "auto" else text == "on"


def enabled(problem: Problem, shortcuts: bool | None) -> bool:
    """Whether the shortcuts answer ``problem``'s tests: ``shortcuts``, or when None the environment's
    :data:`SWITCH`, and when that says ``auto`` whether it has at least :data:`SHORTCUTS_FROM` movables."""
    if shortcuts is None:
        shortcuts = switch()
    return len(problem.movables) >= SHORTCUTS_FROM if shortcuts is None else bool(shortcuts)


@dataclass
class PairStats:
    """How an oracle's tests were settled (counts of tests, not of backend queries, but ``queries``).

    ``pairs``: pair tests answered; ``witness``, ``detour``, ``stuck``: those settled with no backend
    query (``detour``: by a second witness that avoids all the partners the first one touched);
    ``grouped``: answered "yes" by a query that covered more than one pair; ``single``: asked alone
    (the backend's answer of that very test). ``alone``: alone tests answered, ``alone_witness`` of
    them by a witness. ``queries``: IsPushable queries sent to the backend in all.
    """

    pairs: int = 0
    witness: int = 0
    detour: int = 0
    stuck: int = 0
    grouped: int = 0
    single: int = 0
    alone: int = 0
    alone_witness: int = 0
    queries: int = 0

    @property
    def settled_share(self) -> float:
        """The share of pair tests settled without a backend query (a witness, a detour, or stuck)."""
        return (self.witness + self.detour + self.stuck) / self.pairs if self.pairs else 0.0

    def as_dict(self) -> dict[str, float]:
        return {**asdict(self), "settled_share": self.settled_share}


class PairOracle:
    """The shortcuts for the tests of one problem, with its witnesses and alone answers memoized by
    (movable, anchor). ``config``: the configuration whose movables (at their anchors and goals) the
    witnesses go around where they can (any configuration is sound; this one only steers them)."""

    def __init__(self, problem: Problem, config: Config | None = None) -> None:
        self.problem = problem
        h, w = problem.shape
        self.size = h * w
        self.free = padded_free(problem.walls)
        k = max(len(m.shape.cells) for m in problem.movables)
        self.offsets = np.zeros((len(problem.movables), k, 2), np.int64)  # footprint cells from the anchor
        self.filled = np.zeros((len(problem.movables), k), bool)
        for i, m in enumerate(problem.movables):
            self.offsets[i, : len(m.shape.cells)] = m.shape.cells
            self.filled[i, : len(m.shape.cells)] = True
        self.witnesses: dict[tuple[int, Cell], Witness | None] = {}
        self.fields: Distances | None = None
        self.to_goal: dict[Cell, list[float] | None] = {}
        self.alone: dict[tuple[int, Cell], bool] = {}
        self.stats = PairStats()
        self.steer(problem.start if config is None else config)

    def steer(self, config: Config) -> None:
        """Let the witnesses found from now on go around the movables of ``config`` (anchors and goals)."""
        h, w = self.problem.shape
        counts = np.zeros((h + 2 * PAD, w + 2 * PAD), np.uint8)
        inner = counts[PAD:-PAD, PAD:-PAD]
        for i, m in enumerate(self.problem.movables):
            for anchor in {config.anchors[i], m.goal} - {None}:
                for r, c in m.shape.cells_at(anchor):
                    if 0 <= r < h and 0 <= c < w:
                        inner[r, c] += 1
        self.counts = counts

    def touched(self, witness: Witness, tests: Sequence[Test]) -> list[bool]:
        """Per pair test of ``tests`` (all of the movable and anchor of ``witness``): whether the frozen
        footprint covers a swept cell of the witness (or leaves the grid): only then may the answer
        differ from the alone one. NumPy for many tests (the graphs' 2(n-1) of one movable), sets for few."""
        h, w = self.problem.shape
        if len(tests) < VECTOR_FROM:
            swept, cells = witness.cells, self.problem.movables
            out = []
            for _, _, j, (ar, ac) in tests:
                hit = False
                for dr, dc in cells[j].shape.cells:
                    r, c = ar + dr, ac + dc
                    if not (0 <= r < h and 0 <= c < w) or r * w + c in swept:
                        hit = True
                        break
                out.append(hit)
            return out
        swept = np.zeros(self.size, bool)
        swept[witness.swept] = True
        movables = np.fromiter((t[2] for t in tests), np.int64, len(tests))
        anchors = np.array([t[3] for t in tests], np.int64).reshape(-1, 2)
        rows = anchors[:, None, 0] + self.offsets[movables, :, 0]
        cols = anchors[:, None, 1] + self.offsets[movables, :, 1]
        filled = self.filled[movables]
        inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
        hit = swept[np.where(inside, rows * w + cols, 0)] & inside & filled
        return (hit | (filled & ~inside)).any(axis=1).tolist()

    def witness(self, index: int, anchor: Cell) -> Witness | None:
        """A witness that movable ``index`` reaches its goal alone from ``anchor`` (memoized; None when
        the search finds none)."""
        key = (index, anchor)
        if key not in self.witnesses:
            m = self.problem.movables[index]
            pen = bytearray(self.counts.tobytes())
            h, w = self.problem.shape
            wp = w + 2 * PAD
            for a in {anchor, m.goal, self.problem.movables[index].start}:  # its own cells cost nothing
                for r, c in m.shape.cells_at(a):
                    if 0 <= r < h and 0 <= c < w:
                        pen[(r + PAD) * wp + c + PAD] = 0
            far = abs(anchor[0] - m.goal[0]) + abs(anchor[1] - m.goal[1]) > REACH and (0, 0) in m.shape.cells
            # a far goal's witness is not steered: the detours its heuristic cannot see cost too much
            found = find_witness(
                self.problem.walls,
                m.shape,
                anchor,
                m.goal,
                free=self.free,
                pen=None if far else bytes(pen),
                distances=self.distances(m.goal) if far else None,
            )
            self.witnesses[key] = found
            if found is not None:
                self.alone[key] = True
        return self.witnesses[key]

    def distances(self, goal: Cell) -> list[float] | None:
        """:meth:`~.witness.Distances.to` ``goal`` on this problem's walls (memoized)."""
        if self.fields is None:
            self.fields = Distances(self.problem.walls)
        if goal not in self.to_goal:
            self.to_goal[goal] = self.fields.to(goal)
        return self.to_goal[goal]

    def detour(self, index: int, start: Cell, frozen: Sequence[tuple[int, Cell]]) -> bool:
        """Whether a witness of movable ``index`` from ``start`` avoids every ``(movable, anchor)`` of
        ``frozen`` at once (a plan with all of them frozen: with any one of them too). Only for goals
        within :data:`~.witness.REACH`: a far goal's search that fails costs more than the queries."""
        m = self.problem.movables[index]
        grid = self.group_query(index, start, frozen).obstacles
        return find_witness(grid, m.shape, start, m.goal) is not None

    def query(self, test: Test) -> PushQuery:
        """The backend query of ``test``."""
        return self.group_query(test[0], test[1], [(test[2], test[3])] if test[2] >= 0 else [])

    def group_query(self, index: int, start: Cell, frozen: Sequence[tuple[int, Cell]]) -> PushQuery:
        """Movable ``index`` from ``start`` to its goal with every ``(movable, anchor)`` of ``frozen`` frozen."""
        p = self.problem
        grid = p.walls.copy()
        h, w = grid.shape
        for j, a in frozen:
            for r, c in p.movables[j].shape.cells_at(a):
                if 0 <= r < h and 0 <= c < w:
                    grid[r, c] = True
        grid.setflags(write=False)
        m = p.movables[index]
        return PushQuery(grid, m.shape, start, m.goal)

    def answers_steps(self, tests: Sequence[Test]) -> Steps[list[bool]]:
        """The IsPushable answer of each of ``tests`` (see the module docstring), equal to the backend's."""
        out: list[bool | None] = [None] * len(tests)
        yield from self.alone_steps({(i, s) for i, s, _, _ in tests})
        groups: dict[tuple[int, Cell], list[int]] = {}
        for k, (i, s, j, _) in enumerate(tests):
            if j < 0:
                out[k] = self.alone[(i, s)]
                continue
            self.stats.pairs += 1
            if not self.alone[(i, s)]:
                self.stats.stuck += 1
                out[k] = False
                continue
            groups.setdefault((i, s), []).append(k)
        pending: list[tuple[int, Cell, list[int]]] = []
        goals = self.problem.goal_anchors
        for (i, s), ks in groups.items():
            wit = self.witness(i, s)
            if wit is not None:
                touched = self.touched(wit, [tests[k] for k in ks])
                self.stats.witness += len(ks) - sum(touched)
                for k, hit in zip(ks, touched, strict=True):
                    if not hit:
                        out[k] = True
                ks = [k for k, hit in zip(ks, touched, strict=True) if hit]
            if not ks:
                continue
            far = goals[i]
            for at_goal in (False, True):  # partners at their goals apart: each set a valid configuration
                part = [k for k in ks if (tests[k][3] == goals[tests[k][2]]) == at_goal]
                if part and wit is not None and self.detour(i, s, [(tests[k][2], tests[k][3]) for k in part]):
                    for k in part:
                        out[k] = True
                    self.stats.detour += len(part)
                    continue
                part.sort(
                    key=lambda k: (min(_gap(tests[k][3], s), _gap(tests[k][3], far)), k)
                )  # nearest first
                pending += [(i, s, part)] if len(part) >= GROUP_FROM else [(i, s, [k]) for k in part]
        while pending:
            queries = [
                self.group_query(i, s, [(tests[k][2], tests[k][3]) for k in ks]) for i, s, ks in pending
            ]
            answers = yield from self.ask_steps(queries)
            split: list[tuple[int, Cell, list[int]]] = []
            for (i, s, ks), ok in zip(pending, answers, strict=True):
                if ok or len(ks) == 1:
                    for k in ks:
                        out[k] = bool(ok)
                    if len(ks) == 1:
                        self.stats.single += 1
                    else:
                        self.stats.grouped += len(ks)
                    continue
                half = (len(ks) + 1) // 2
                split += [(i, s, ks[:half]), (i, s, ks[half:])]
            pending = split
        return [bool(v) for v in out]

    def alone_steps(self, keys: set[tuple[int, Cell]]) -> Steps[None]:
        """Answer the alone tests ``keys`` ((movable, anchor)) not known yet: a witness, else the backend."""
        new = sorted(key for key in keys if key not in self.alone)
        todo = [key for key in new if self.witness(*key) is None]
        self.stats.alone += len(new)
        self.stats.alone_witness += len(new) - len(todo)
        answers = yield from self.ask_steps([self.query((i, s, -1, None)) for i, s in todo])
        for key, ok in zip(todo, answers, strict=True):
            self.alone[key] = bool(ok)

    def ask_steps(self, queries: list[PushQuery]) -> Steps[list[bool]]:
        """The backend's IsPushable of ``queries``, at most :data:`CHUNK` a request."""
        out: list[bool] = []
        for at in range(0, len(queries), CHUNK):
            chunk = queries[at : at + CHUNK]
            self.stats.queries += len(chunk)
            out += [bool(a) for a in (yield from ask("is_pushable", chunk))]
        return out


def _gap(a: Cell | None, b: Cell) -> int:
    return 0 if a is None else abs(a[0] - b[0]) + abs(a[1] - b[1])
