"""The sequential planner: a complete best-first (weighted A*) search of SP^1 over macro pushes, any shapes.

A state is every movable's anchor and the robot's free-space component (its canonical cell); a
*macro push* walks the robot to a contact of one movable and pushes it one or more cells, and a
state's successors come from ONE batched ``backend.forward_maps`` query. The heuristic is
admissible (walls-only push distances, the assignment bound for groups, the largest one-movable
cost), dead states are pruned (walls-only and :func:`frozen`), and chain pushes add every push that
moves several movables. ``unsolvable`` only when the space is exhausted, ``limit`` at the node or
time budget. See docs/planners.md, "Sequential" and "Chain pushes".
"""

from __future__ import annotations

import functools
import heapq
import itertools
import weakref
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np
from scipy import ndimage
from scipy.optimize import linear_sum_assignment

from ..backends import Backend
from ..queries import INF, Costs, PushQuery
from ..reference import valid_anchors
from ..simulate import InvalidMove, chained
from ..vocab import DIR_VECTORS, ProblemClass
from ..world import DIRECTIONS, Cell, Config, Problem, Shape, freeze, misplaced, occupancy, shifted
from .assemble import Leg, Push, join, realize
from .corral import Corrals, applies
from .geometry import free_contacts, others, walk, walk_tree
from .result import PlanResult, Segment, timed, zero_timings
from .scheduler import NO_DEADLINE, Deadline

#: States expanded before the search gives up with ``limit``.
DEFAULT_NODE_BUDGET = 20_000
#: Wall-clock seconds before the search gives up with ``limit``.
DEFAULT_TIME_BUDGET = 60.0
#: f = g + WEIGHT * h. The heuristic counts pushes but not walks, so A* (weight 1) expands every
#: walk of equal f: on random Sokoban levels (seeds 0-5, 20 s each) weights 1, 3 and 5 ran out of
#: budget on two to three of six, weight 10 solved all six in 4-27 expansions.
DEFAULT_WEIGHT = 10.0

#: The most forward-map bytes asked for in one batch (:func:`chunked_forward_maps`): 4 maps at
#: 64x64, 10 at 48x48, 64 at 32x32 (one state's batch there is rarely larger).
FORWARD_MAP_BYTES = 256 * 2**20

#: 4-connectivity inside each plane of an ``(anchors, H, W)`` stack, none across planes.
_PLANE_CROSS = np.zeros((3, 3, 3), dtype=bool)
_PLANE_CROSS[1] = ndimage.generate_binary_structure(2, 1)


class OutOfTime(Exception):
    """The time budget ran out inside a stage (the argument says where)."""


class State(NamedTuple):
    """A search node: every anchor, and the canonical cell of the robot's free-space component."""

    anchors: tuple[Cell, ...]
    robot: Cell


#: ``State(anchors, robot)`` without the NamedTuple's Python-level ``__new__`` (the hot loop makes
#: hundreds of successors per expansion)
_new_state = tuple.__new__


class ChainPush(NamedTuple):
    """A successor that is one chain push (``pushes: chain``): the robot walks to ``cell`` and steps
    ``letter``, moving the movable there and every movable it runs into."""

    cell: Cell
    letter: str


#: One step of a plan: the state before, the movable pushed (the one the robot touches), the state
#: after, and the chain push when it is one (None: a macro push).
Macro = tuple[State, int, State, ChainPush | None]


@dataclass(frozen=True)
class Budget:
    """When the search stops with ``limit``: after ``nodes`` expansions or ``seconds`` of wall time.
    ``anytime``: a plan found does not end the search; it goes on for cheaper ones until the budget
    or the bound ends it, and returns the cheapest (:meth:`Search.run`)."""

    nodes: int = DEFAULT_NODE_BUDGET
    seconds: float = DEFAULT_TIME_BUDGET
    anytime: bool = False


DEFAULT_BUDGET = Budget()


@dataclass
class SearchStats:
    """The search's counters: states expanded, generated (successors produced), duplicates (a
    successor already known at no greater cost), pruned (dead successors), the f of the last state
    expanded, the backend queries sent, the plans found (more than one only when anytime),
    ``plan_g``: the search's cost of the plan returned (macro pushes whose legs end on canonical
    cells: the plan's moves drop the last walk, so they may cost less), and ``lower_bound``: the least
    g + h over the states left open and the plan returned, a lower bound on that cost of every plan
    (h is admissible; 0 under chain pushes, where it is not)."""

    expanded: int = 0
    generated: int = 0
    duplicates: int = 0
    pruned: int = 0
    best_f: int = 0
    forward_map_queries: int = 0
    cost_map_queries: int = 0
    push_c_path_calls: int = 0
    plans_found: int = 0
    plan_g: int = 0
    lower_bound: int = 0
    corral_searches: int = 0

    def as_dict(self) -> dict[str, int]:
        return {k: int(v) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class Estimates:
    """Per movable, ``(H, W)`` int64 tables over anchors: ``pushes`` the relaxed push distance to the
    goal, ``alone`` the one-movable cost to the goal (walls only, robot anywhere); INF where none.

    ``groups``: per group of two or more interchangeable movables, its members and ``(G, H, W)``
    tables of the relaxed push distance to each of its goals. Their push sum is then the assignment
    bound (a minimum-cost matching of members to goals, ``linear_sum_assignment``, memoized on the
    members' anchors) instead of each member's least distance: every goal ends with one member, so
    it is a lower bound too, and at least INF when no matching of finite cost exists (a dead state)."""

    pushes: tuple[np.ndarray, ...]
    alone: tuple[np.ndarray, ...]
    push_cost: int
    groups: tuple[tuple[tuple[int, ...], np.ndarray], ...] = ()
    memo: dict = field(default_factory=dict, compare=False)
    #: :meth:`spare`'s memo: per group and the cells of all its members but one, per goal
    spares: dict = field(default_factory=dict, compare=False)
    #: per movable, the anchors it is not dead on (``alone`` below INF), None for one without a goal
    live: tuple[np.ndarray | None, ...] = ()

    def h(self, anchors: tuple[Cell, ...]) -> int:
        """The admissible estimate of the cost still needed from ``anchors``."""
        return int(self.moved(anchors, 0, np.asarray([anchors[0]]))[0])

    def moved(self, anchors: tuple[Cell, ...], index: int, to: np.ndarray) -> np.ndarray:
        """``(K,)`` int64: the estimate from ``anchors`` with movable ``index`` moved to each of ``to`` ``(K, 2)``."""
        matched = {j for members, _ in self.groups for j in members}
        pushes = sum(
            int(p[a])
            for j, (p, a) in enumerate(zip(self.pushes, anchors, strict=True))
            if j != index and j not in matched
        )
        alone = max(
            (int(c[a]) for j, (c, a) in enumerate(zip(self.alone, anchors, strict=True)) if j != index),
            default=0,
        )
        own = (
            np.zeros(len(to), dtype=np.int64) if index in matched else self.pushes[index][to[:, 0], to[:, 1]]
        )
        for members, tables in self.groups:
            if index in members:
                own = own + self.matchings(members, tables, anchors, index, to)
            else:
                pushes += self.matching(members, tables, anchors)
        total = (pushes + own) * self.push_cost
        return np.maximum(total, np.maximum(alone, self.alone[index][to[:, 0], to[:, 1]]))

    def matching(
        self,
        members: tuple[int, ...],
        tables: np.ndarray,
        anchors: tuple[Cell, ...],
        index: int = -1,
        at: Cell = (0, 0),
    ) -> int:
        """The least total relaxed push distance of ``members`` (``index`` moved to ``at``) to their goals."""
        cells = tuple(at if j == index else anchors[j] for j in members)
        value = self.memo.get((members, cells))
        if value is None:
            cost = tables[:, [r for r, _ in cells], [c for _, c in cells]].T  # (members, goals)
            rows, cols = linear_sum_assignment(cost)
            value = self.memo[(members, cells)] = int(cost[rows, cols].sum())
        return value

    def matchings(
        self,
        members: tuple[int, ...],
        tables: np.ndarray,
        anchors: tuple[Cell, ...],
        index: int,
        to: np.ndarray,
    ) -> np.ndarray:
        """``(K,)`` int64: :meth:`matching` with ``index`` moved to each of ``to`` ``(K, 2)`` (the
        sequential search's hot spot). Only ``index``'s row changes, and a least matching gives it
        some goal g and the rest their least matching to the other goals, so the value is
        ``min_g rows[k, g] + spare[g]`` (:meth:`spare`): one assignment per goal instead of one per
        successor, the same integers (the least sum is unique even where the matching is not)."""
        rest = tuple(anchors[j] for j in members if j != index)
        rows = tables[:, to[:, 0], to[:, 1]].T  # (K, goals)
        return (rows + self.spare(members, tables, rest)).min(axis=1)

    def spare(self, members: tuple[int, ...], tables: np.ndarray, cells: tuple[Cell, ...]) -> np.ndarray:
        """``(goals,)`` int64: per goal g, the least total relaxed push distance of movables at
        ``cells`` (all of ``members`` but one) to the group's goals other than g, memoized."""
        key = (members, cells)
        value = self.spares.get(key)
        if value is None:
            cost = tables[:, [r for r, _ in cells], [c for _, c in cells]].T  # (members - 1, goals)
            goals = cost.shape[1]
            value = np.empty(goals, dtype=np.int64)
            subs = cost[:, _others(goals)].transpose(1, 0, 2)  # per goal g: cost without column g
            for g, sub in enumerate(subs):
                rows, cols = linear_sum_assignment(sub)
                value[g] = sub[rows, cols].sum()
            self.spares[key] = value
        return value

    def dead(self, index: int, anchor: Cell) -> bool:
        """Whether movable ``index`` at ``anchor`` can no longer reach its goal, even alone."""
        return int(self.alone[index][anchor]) >= INF


@functools.cache
def _others(count: int) -> np.ndarray:
    """``(count, count - 1)``: row g lists ``range(count)`` without g."""
    return np.asarray([[k for k in range(count) if k != g] for g in range(count)], dtype=np.int64).reshape(
        count, count - 1
    )


def push_distances(walls: np.ndarray, shape: Shape, goal: Cell) -> np.ndarray:
    """``(H, W)`` int64: fewest pushes from each anchor to ``goal`` with only ``walls``, a push in
    direction d allowed wherever one of its contact cells is free (the robot's reach relaxed); INF
    where none. A lower bound on the pushes of any real plan of that movable."""
    free = ~np.asarray(walls, dtype=bool)
    valid = valid_anchors(walls, shape)
    can: list[tuple[Cell, np.ndarray]] = []  # (d, anchors a from which a push in d to a + d is possible)
    for letter, d in DIRECTIONS:
        port_free = np.zeros_like(valid)
        for pushed, (pr, pc) in shape.pusher_offsets:
            if pushed == letter:
                port_free |= shifted(free, (pr, pc))
        can.append((d, valid & shifted(valid, d) & port_free))
    dist = np.full(walls.shape, INF, dtype=np.int64)
    if not valid[goal]:
        return dist
    frontier = np.zeros_like(valid)
    frontier[goal] = True
    layer = 0
    while frontier.any():
        dist[frontier] = layer
        nxt = np.zeros_like(valid)
        for d, ok in can:
            nxt |= ok & shifted(frontier, d)
        frontier = nxt & (dist >= INF)
        layer += 1
    return dist


def frozen(problem: Problem, anchors: tuple[Cell, ...], live: Sequence[np.ndarray | None] = ()) -> list[int]:
    """The movables (indices) that can never move again from ``anchors``: the largest set whose every
    member has no push that is free of the walls and of the set's other members (its footprint's new
    cells and one pusher cell in the grid, on no wall and no other member), the robot's reach relaxed.

    Sound: a member's first move would need such a push while every other member still stands where
    it is. The fixpoint starts from every movable and drops those with a possible push.

    Under chain pushes a member may instead be pushed along, on any face, by a movable outside the
    set, and may push other members along: it can move in direction d when the chain of members it
    would push is free of walls and one cell behind any of its faces is free of walls and members.
    Sound likewise: the first member to move is pushed by the robot or a non-member, and every
    member in its chain moves with it.

    ``live`` (per movable an ``(H, W)`` bool table of the anchors from which it can still reach a
    goal, or None for one that may end anywhere; empty: no tables) also rules out a push that puts
    a member (or, chained, any member it pushes) on a dead anchor: that move leaves no plan either,
    so the first member to move in any plan still needs a push of the other kind (Sokoban's freeze
    test with dead squares: a box between two dead squares is stuck along that axis).
    """
    # plain Python over a few cells per movable: NumPy's per-call cost dominated (issue 22)
    h, w = problem.shape
    n = len(problem.movables)
    wall, offsets, extents = freeze_tables(problem)
    occupant: dict[Cell, int] = {}  # padded cell -> the movable on it
    for i, m in enumerate(problem.movables):
        r, c = anchors[i]
        for dr, dc in m.shape.cells:
            occupant[(r + dr + 1, c + dc + 1)] = i

    def clip(r: int, c: int) -> Cell:
        return (min(max(r, 0), h + 1), min(max(c, 0), w + 1))

    def cells(i: int) -> list[tuple[tuple[Cell, ...], tuple[Cell, ...]]]:
        """Per direction: the padded cells ahead of movable ``i`` and its pusher cells (clipped to
        the padded grid; only where one lies off it, as none does for an anchor in the grid)."""
        r, c = anchors[i][0] + 1, anchors[i][1] + 1
        lo_r, lo_c, hi_r, hi_c = extents[i]
        inside = r + lo_r >= 0 and c + lo_c >= 0 and r + hi_r <= h + 1 and c + hi_c <= w + 1
        at = (lambda a, b: (a, b)) if inside else clip
        return [
            (tuple(at(r + dr, c + dc) for dr, dc in ahead), tuple(at(r + pr, c + pc) for pr, pc in pushers))
            for ahead, pushers in offsets[i]
        ]

    chain = problem.pushes == "chain"
    pushes = [cells(i) for i in range(n)]
    member = [True] * n + [False]  # occupant -1 indexes this "nobody" slot

    def free(cell: Cell, index: int) -> bool:
        """Whether ``cell`` (padded) holds no wall and no member but ``index``."""
        who = occupant.get(cell, -1)
        return not wall[cell[0]][cell[1]] and (who == index or not member[who])

    def lands_live(index: int, d: int) -> bool:
        """Whether movable ``index`` pushed in direction ``d`` stands on an anchor it can still leave alive."""
        table = live[index] if live else None
        if table is None:
            return True
        r, c = anchors[index][0] + DIRECTIONS[d][1][0], anchors[index][1] + DIRECTIONS[d][1][1]
        return 0 <= r < h and 0 <= c < w and bool(table[r, c])

    def can_move(index: int) -> bool:
        if chain:
            return any(
                pushers and any(free(x, index) for x in pushers) and chain_free(index, d)
                for d, (_, pushers) in enumerate(pushes[index])
            )
        return any(
            pushers
            and all(free(x, index) for x in ahead)
            and any(free(x, index) for x in pushers)
            and lands_live(index, d)
            for d, (ahead, pushers) in enumerate(pushes[index])
        )

    def chain_free(index: int, d: int) -> bool:
        """Whether ``index`` and the members it would push along in direction ``d`` meet no wall."""
        line, seen = [index], {index}
        for j in line:  # grows while it is read
            ahead = pushes[j][d][0]
            if any(wall[r][c] for r, c in ahead) or not lands_live(j, d):
                return False
            for cell in ahead:
                k = occupant.get(cell, -1)
                if k >= 0 and member[k] and k not in seen:
                    seen.add(k)
                    line.append(k)
        return True

    changed = True
    while changed:
        changed = False
        for i in [k for k in range(n) if member[k]]:
            if can_move(i):
                member[i] = False
                changed = True
    return [i for i in range(n) if member[i]]


#: :func:`freeze_tables` per problem (dropped with it)
_FREEZE_TABLES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

#: Per movable and direction (in :data:`DIRECTIONS` order): its footprint's offsets one step that
#: way and its pusher offsets for that push.
PushOffsets = tuple[tuple[tuple[tuple[Cell, ...], tuple[Cell, ...]], ...], ...]


def freeze_tables(
    problem: Problem,
) -> tuple[tuple[tuple[bool, ...], ...], PushOffsets, tuple[tuple[int, int, int, int], ...]]:
    """What :func:`frozen` reads of ``problem`` whatever the anchors, built once per problem: the
    walls padded by one wall cell all round (rows of bools), the :data:`PushOffsets`, and per
    movable the least and largest row and column among them."""
    tables = _FREEZE_TABLES.get(problem)
    if tables is None:
        padded = np.ones((problem.shape[0] + 2, problem.shape[1] + 2), dtype=bool)
        padded[1:-1, 1:-1] = problem.walls
        offsets = tuple(
            tuple(
                (
                    tuple((r + dr, c + dc) for r, c in m.shape.cells),
                    tuple(port for d, port in pushed_shape(problem, i).pusher_offsets if d == letter),
                )
                for letter, (dr, dc) in DIRECTIONS
            )
            for i, m in enumerate(problem.movables)
        )
        extents = tuple(
            (min(rows), min(cols), max(rows), max(cols))
            for per in offsets
            for rows, cols in [
                tuple(zip(*(x for ahead, pushers in per for x in (*ahead, *pushers)), strict=True))
            ]
        )
        tables = _FREEZE_TABLES[problem] = (tuple(map(tuple, padded.tolist())), offsets, extents)
    return tables


def frozen_off_goal(
    problem: Problem, anchors: tuple[Cell, ...], live: Sequence[np.ndarray | None] = ()
) -> list[int]:
    """The movables of :func:`frozen` that stand on none of their goals (so the state is dead)."""
    return [
        i
        for i in frozen(problem, anchors, live)
        if goal_set(problem, i) and tuple(anchors[i]) not in map(tuple, goal_set(problem, i))
    ]


def pushed_shape(problem: Problem, index: int) -> Shape:
    """Movable ``index``'s shape as a push sees it: under chain pushes on any face (a movable pushed
    along by another may be pushed there), else its own contact rule."""
    shape = problem.movables[index].shape
    return replace(shape, contact="any") if problem.pushes == "chain" else shape


def goal_set(problem: Problem, index: int) -> tuple[Cell, ...]:
    """Where movable ``index`` may end: its goal, its group's goals, or nowhere in particular (empty)."""
    m = problem.movables[index]
    if m.goal is None:
        return ()
    if m.group is None:
        return (m.goal,)
    return tuple(problem.movables[j].goal for j in problem.groups[m.group])


def estimates(
    problem: Problem,
    backend: Backend,
    costs: Costs,
    stats: SearchStats,
    deadline: Deadline = NO_DEADLINE,
    bound: bool = True,
) -> Estimates:
    """The heuristic's tables; the one-movable costs from ONE ``cost_maps`` batch (walls only, streamed).

    A movable of a group takes the least over its group's goals (admissible for the set), and with
    ``bound`` (single pushes only: under chain pushes one push moves several movables, so no sum is a
    bound) a group's pushes are the assignment bound (:class:`Estimates`); one without a goal costs
    nothing and is never dead. Under chain pushes every shape is taken with the ``any``
    contact rule: a movable pushed along by another may be pushed on any face, so the COF's contacts
    alone would call live anchors dead. OutOfTime once ``deadline`` has passed (looked at after
    each map: 40 maps at 64x64 take about 7 s)."""
    relaxed = Costs(min(costs.transit, costs.push), costs.push)
    chain = problem.pushes == "chain"
    shapes = [pushed_shape(problem, i) for i in range(len(problem.movables))]
    keys = list(dict.fromkeys((shapes[i], g) for i in range(len(shapes)) for g in goal_set(problem, i)))
    queries = [PushQuery(problem.walls, shape, goal, goal) for shape, goal in keys]
    stats.cost_map_queries += len(queries)
    maps = {}
    for key, cmap in zip(keys, backend.iter_cost_maps(queries, relaxed) if queries else (), strict=True):
        maps[key] = np.asarray(cmap).min(axis=(2, 3)).astype(np.int64)
        if deadline.passed() and len(maps) < len(keys):
            raise OutOfTime(f"while building the heuristic ({len(maps)} of {len(keys)} cost maps)")
    zero = np.zeros(problem.shape, dtype=np.int64)

    def least(index: int, table) -> np.ndarray:
        return (
            np.min([table(shapes[index], g) for g in goal_set(problem, index)], axis=0)
            if goal_set(problem, index)
            else zero
        )

    @functools.cache
    def distances(shape: Shape, goal: Cell) -> np.ndarray:
        """:func:`push_distances` once per shape and goal (the pushes and the groups ask the same)."""
        return push_distances(problem.walls, shape, goal)

    n = len(problem.movables)
    alone = tuple(least(i, lambda shape, goal: maps[(shape, goal)]) for i in range(n))
    pushes = tuple(least(i, distances) for i in range(n))
    groups = tuple(
        (
            members,
            np.stack([distances(shapes[members[0]], problem.movables[j].goal) for j in members]),
        )
        for members in problem.groups.values()
        if len(members) > 1 and bound and not chain
    )
    live = tuple(a < INF if goal_set(problem, i) else None for i, a in enumerate(alone))
    return Estimates(pushes, alone, costs.push, groups, live=live)


def chunked_forward_maps(backend: Backend, queries: list[PushQuery], costs: Costs) -> Iterator[np.ndarray]:
    """``backend.forward_maps`` of ``queries``, in order, asked in batches of at most
    :data:`FORWARD_MAP_BYTES` of maps, so that a state's successors never hold more at once (a dense
    ``(H, W, H, W)`` int32 map is 64 MiB at 64x64: 64 movables took 4.5 GiB in one batch)."""
    h, w = queries[0].obstacles.shape if queries else (1, 1)
    per = max(1, FORWARD_MAP_BYTES // (4 * (h * w) ** 2))
    for k in range(0, len(queries), per):
        yield from backend.forward_maps(queries[k : k + per], costs)


def canonical(obstacles: np.ndarray, cell: Cell) -> Cell:
    """The smallest (row-major) cell of the free 4-connected component holding ``cell``."""
    labels, _ = ndimage.label(~obstacles)
    first = np.flatnonzero(labels.ravel() == labels[cell])[0]
    return (int(first // obstacles.shape[1]), int(first % obstacles.shape[1]))


def components(reached: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The components of the robot cells reached in each plane of ``reached`` ``(K, H, W)``:
    their plane indices and canonical cells ``(C, 2)``, in plane then row-major order (compiled
    where numba is installed: :func:`compiled_components`, the same answer; else
    :func:`labelled_components`).

    The reached cells of one anchor are closed under transit steps, so each 4-connected set of
    them is a whole free-space component of that configuration.
    """
    compiled = compiled_components()
    if compiled is None:
        return labelled_components(reached)
    planes, rows, cols = compiled(np.ascontiguousarray(reached))
    return planes, np.stack((rows, cols), axis=1)


def labelled_components(reached: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`components` by ``ndimage.label`` (NumPy/SciPy only)."""
    labels, _ = ndimage.label(reached, structure=_PLANE_CROSS)
    # labels are numbered in scan order, so a component's first cell is where the running max grows
    first = np.flatnonzero(np.diff(np.maximum.accumulate(labels.ravel()), prepend=0) > 0)
    k, rest = np.divmod(first, reached.shape[1] * reached.shape[2])
    return k, np.stack(np.divmod(rest, reached.shape[2]), axis=1)


@functools.cache
def compiled_components():
    """numba's :func:`~ppp_jax.numba_kernels.components.plane_components`, or None without numba
    (the optional extra): imported on first use, so a planner that never labels never loads numba."""
    try:
        from ..numba_kernels.components import plane_components
    except ImportError:
        return None
    return plane_components


@dataclass
class Search:
    """A* over macro-push states of ``problem``, asking ``backend`` in batches, counting into ``stats``."""

    problem: Problem
    backend: Backend
    costs: Costs
    budget: Budget
    stats: SearchStats = field(default_factory=SearchStats)
    weight: float = DEFAULT_WEIGHT
    #: When the search gives up (looked at before each expansion and each movable's successors).
    deadline: Deadline = NO_DEADLINE
    #: the corral test (:mod:`.corral`) where it applies: SP^1 and one-cell movables only
    corral: bool = True

    def __post_init__(self) -> None:
        p = self.problem
        self.start = State(
            p.start.anchors, canonical(freeze(p, p.start, range(len(p.movables))), p.robot_start)
        )
        self.parent: dict[State, tuple[State, int, ChainPush | None]] = {}
        #: chain pushes (``pushes: chain``): one-step chain successors beside the macro pushes
        self.chain = p.pushes == "chain"

    def cell(self, state: State) -> Cell:
        """The robot's actual cell in ``state``: its start cell in the start state, else the canonical one."""
        return self.problem.robot_start if state == self.start else state.robot

    def grid(self, state: State, index: int | None = None) -> np.ndarray:
        """Walls plus every movable of ``state`` (but ``index``) as obstacles."""
        config = Config(state.robot, state.anchors)
        keep = range(len(self.problem.movables)) if index is None else others(self.problem, index)
        return freeze(self.problem, config, keep)

    def is_goal(self, state: State) -> bool:
        """Every movable with a goal at one (a group's members on its goals, any order), and the
        robot's goal (if any) in the robot's component."""
        if misplaced(self.problem, Config(state.robot, state.anchors)):
            return False
        goal = self.problem.robot_goal
        if goal is None:
            return True
        grid = self.grid(state)
        return not grid[goal] and canonical(grid, goal) == state.robot

    def touchable(self, state: State) -> list[int]:
        """The movables with a free contact cell in the robot's component (the others cannot move)."""
        grid = self.grid(state)
        labels, _ = ndimage.label(~grid)
        own = labels[self.cell(state)]
        return [
            i
            for i, m in enumerate(self.problem.movables)
            if any(labels[c] == own for c in free_contacts(grid, m.shape, state.anchors[i]))
        ]

    def successors(self, state: State, est: Estimates) -> list[tuple[int, State, int, int, ChainPush | None]]:
        """``(movable, next state, step cost, h, chain push or None)`` of every macro push from
        ``state`` (and, under chain pushes, of every chain push: :meth:`chain_pushes`); successors
        that put the movable on a dead anchor are pruned (counted once per anchor). The movable that
        the last macro pushed is skipped: its forward map from the state before already reached every
        state that pushing it again reaches, at no greater cost."""
        came = self.parent.get(state)
        last = came[1] if came is not None and came[2] is None else None
        movables = [i for i in self.touchable(state) if i != last]
        queries = [
            PushQuery(
                self.grid(state, i),
                self.problem.movables[i].shape,
                state.anchors[i],
                state.anchors[i],
                self.cell(state),
            )
            for i in movables
        ]
        out = self.chain_pushes(state, est) if self.chain else []
        if not queries:
            return out
        self.stats.forward_map_queries += len(queries)
        for i, fmap in zip(movables, chunked_forward_maps(self.backend, queries, self.costs), strict=True):
            if self.deadline.passed():  # one map and its successors take up to a second on big maps
                raise OutOfTime(f"while expanding state {self.stats.expanded + 1:,}")
            fmap = np.asarray(fmap)
            h, w = fmap.shape[:2]
            # the anchors reached and, below, the reached cells of the live ones only
            anchors = np.argwhere(fmap.reshape(h, w, -1).min(axis=2) < INF)
            alive = est.alone[i][anchors[:, 0], anchors[:, 1]] < INF
            self.stats.pruned += int((~alive).sum())
            anchors = anchors[alive]
            planes, cells = components(fmap[anchors[:, 0], anchors[:, 1]] < INF)
            to = anchors[planes]
            steps = fmap[to[:, 0], to[:, 1], cells[:, 0], cells[:, 1]]
            hs = est.moved(state.anchors, i, to)
            matched = hs < INF  # no finite matching of a group's members to its goals: dead
            self.stats.pruned += int((~matched).sum())
            to, cells, steps, hs = to[matched], cells[matched], steps[matched], hs[matched]
            moved = (to != state.anchors[i]).any(axis=1) | (cells != state.robot).any(axis=1)  # not state
            to, cells, steps, hs = to[moved], cells[moved], steps[moved], hs[moved]
            head, tail = state.anchors[:i], state.anchors[i + 1 :]
            out.extend(
                (i, _new_state(State, ((*head, (ar, ac), *tail), (r, c))), step, h, None)
                for (ar, ac), (r, c), step, h in zip(
                    to.tolist(), cells.tolist(), steps.tolist(), hs.tolist(), strict=True
                )
            )
        return out

    def chain_pushes(
        self, state: State, est: Estimates
    ) -> list[tuple[int, State, int, int, ChainPush | None]]:
        """The successors of one push that moves more than one movable (a one-movable push is a
        macro push's first step): from every contact the robot can reach, the walk to it, the push,
        and the walk to the next state's canonical cell. Pruned when a moved movable lands dead."""
        p, costs = self.problem, self.costs
        n = len(p.movables)
        config = Config(self.cell(state), state.anchors)
        grid = self.grid(state)
        dist, _ = walk_tree(grid, config.robot)
        occ = occupancy(p, config)
        h, w = grid.shape
        best: dict[State, tuple[int, int, int, ChainPush]] = {}
        for i, m in enumerate(p.movables):
            ar, ac = state.anchors[i]
            for letter, (pr, pc) in m.shape.pusher_offsets:
                cell = (ar + pr, ac + pc)
                if not (0 <= cell[0] < h and 0 <= cell[1] < w) or dist[cell] >= INF:
                    continue
                dr, dc = DIR_VECTORS[letter]
                try:
                    moved = chained(p, config, occ, i, (dr, dc))
                except InvalidMove:
                    continue
                if len(moved) == 1:
                    continue
                anchors = list(state.anchors)
                for j in moved:
                    anchors[j] = (anchors[j][0] + dr, anchors[j][1] + dc)
                if any(est.dead(j, anchors[j]) for j in moved):
                    self.stats.pruned += 1
                    continue
                robot = (cell[0] + dr, cell[1] + dc)
                after = freeze(p, Config(robot, tuple(anchors)), range(n))
                home = canonical(after, robot)
                step = int(dist[cell] + walk_tree(after, robot)[0][home]) * costs.transit + costs.push
                nxt = State(tuple(anchors), home)
                if nxt not in best or step < best[nxt][1]:
                    best[nxt] = (i, step, est.h(nxt.anchors), ChainPush(cell, letter))
        return [(i, nxt, step, hn, via) for nxt, (i, step, hn, via) in best.items()]

    def run(self, est: Estimates) -> tuple[str, list[Macro], str | None]:
        """``(status, macro pushes (before, movable, after, chain push), reason)``; the pushes when ``solved``."""
        corrals = self.corrals(est)
        try:
            return self.explore(est, corrals)
        finally:
            self.stats.corral_searches = corrals.searches if corrals else 0

    def explore(self, est: Estimates, corrals: Corrals | None) -> tuple[str, list[Macro], str | None]:
        """:meth:`run` with the corral test ``corrals`` (None: off)."""
        dead = [self.problem.movables[i].name for i, a in enumerate(self.start.anchors) if est.dead(i, a)]
        if dead:
            how = " (pushed on any face, as a chain may push it)" if self.chain else ""
            return "unsolvable", [], f"movable {dead[0]!r} cannot be pushed to its goal even alone{how}"
        stuck = [
            self.problem.movables[i].name for i in frozen_off_goal(self.problem, self.start.anchors, est.live)
        ]
        if stuck:
            return (
                "unsolvable",
                [],
                (
                    f"movables {', '.join(map(repr, self.frozen_names(est)))} block each other's "
                    f"every push (a push onto a dead position aside), so {stuck[0]!r} can never reach its goal"
                ),
            )
        cornered = corrals.dead(self.start.anchors, self.cell(self.start)) if corrals else []
        if cornered:
            names = ", ".join(repr(self.problem.movables[i].name) for i in cornered)
            return (
                "unsolvable",
                [],
                (
                    f"the corral of {names} (a region the robot cannot reach): even with every other "
                    "movable removed, no pushes put them all on goals"
                ),
            )
        best = {self.start: 0}
        tie = itertools.count()
        h0 = est.h(self.start.anchors)
        if h0 >= INF:
            group = next(
                self.problem.movables[members[0]].group
                for members, tables in est.groups
                if est.matching(members, tables, self.start.anchors) >= INF
            )
            return (
                "unsolvable",
                [],
                (
                    f"no assignment of the goals of group {group!r} to its movables lets each "
                    f"reach its goal, even alone"
                ),
            )
        heap = [(h0, h0, next(tie), 0, self.start)]
        found: tuple[int, list[Macro]] | None = None  # the cheapest plan so far (anytime) and its g
        while heap:
            f, h, _, g, state = heapq.heappop(heap)
            if g > best[state]:
                continue
            if found is not None and g + (0 if self.chain else h) >= found[0]:
                continue  # no cheaper plan below it
            if state != self.start and (
                frozen_off_goal(self.problem, state.anchors, est.live)
                or (corrals is not None and corrals.dead(state.anchors, state.robot))
            ):
                self.stats.pruned += 1  # dead: a movable off its goal can never move again, or a corral
                continue
            self.stats.best_f = f
            if self.is_goal(state):
                self.stats.plans_found += 1
                found = (g, self.path(state))
                if not self.budget.anytime:
                    return self.done(heap, found)
                continue
            stop = None
            if self.stats.expanded >= self.budget.nodes:
                stop = f"node budget of {self.budget.nodes:,} expanded states reached (f >= {f:g})"
            elif self.deadline.passed():
                stop = f"{self.deadline.reason} (f >= {f:g})"
            if stop is not None:
                heapq.heappush(heap, (f, h, next(tie), g, state))
                return self.done(heap, found) if found else ("limit", [], stop)
            try:
                successors = self.successors(state, est)
            except OutOfTime as out:
                heapq.heappush(heap, (f, h, next(tie), g, state))
                return (
                    self.done(heap, found)
                    if found
                    else ("limit", [], f"{self.deadline.reason} {out.args[0]} (f >= {f:g})")
                )
            self.stats.expanded += 1
            self.stats.generated += len(successors)
            duplicates, parent, weight, push = 0, self.parent, self.weight, heapq.heappush  # hot loop
            for i, nxt, step, hn, via in successors:
                new = g + step
                if new >= best.get(nxt, INF):
                    duplicates += 1
                    continue
                best[nxt] = new
                parent[nxt] = (state, i, via)
                push(heap, (new + weight * hn, hn, next(tie), new, nxt))
            self.stats.duplicates += duplicates
        if found is not None:
            return self.done(heap, found)
        rule = "chain-push" if self.chain else "SP^1"
        return (
            "unsolvable",
            [],
            (
                f"no {rule} plan exists: the search space is exhausted "
                f"({self.stats.expanded:,} states expanded)"
            ),
        )

    def corrals(self, est: Estimates) -> Corrals | None:
        """The corral test of this search (None where it is off or does not apply), counting into the stats."""
        if not (self.corral and applies(self.problem)):
            return None
        goals = tuple(goal_set(self.problem, i) for i in range(len(self.problem.movables)))
        return Corrals(self.problem, est.live, goals)

    def done(self, heap: list, found: tuple[int, list[Macro]]) -> tuple[str, list[Macro], None]:
        """``found`` as the search's answer, with :class:`SearchStats`'s ``plan_g`` and ``lower_bound`` set."""
        self.stats.plan_g = found[0]
        if not self.chain:
            self.stats.lower_bound = min([found[0], *(g + h for _, h, _, g, _ in heap)])
        return "solved", found[1], None

    def frozen_names(self, est: Estimates) -> list[str]:
        """The names of the start's :func:`frozen` movables."""
        return [self.problem.movables[i].name for i in frozen(self.problem, self.start.anchors, est.live)]

    def path(self, state: State) -> list[Macro]:
        """The macro pushes from the start to ``state``."""
        out = []
        while state != self.start:
            before, i, via = self.parent[state]
            out.append((before, i, state, via))
            state = before
        return out[::-1]

    def legs(self, macros: list[Macro]) -> list[Push | Leg]:
        """One query per macro push, from the robot's cell to the next canonical cell; the last one
        ends at the robot's goal, or anywhere optimal when it has none. A robot goal reached
        without any push is one walk beside the first movable. A chain push is its moves: the walk
        to its contact and the push; the next leg starts where the push left the robot (the same
        component: the walk back to the canonical cell that the search priced is left out), the last
        one walks on to the robot's goal if it has one."""
        p = self.problem
        out: list[Push | Leg] = []
        robot = self.cell(self.start)
        for k, (before, i, after, via) in enumerate(macros):
            last = k == len(macros) - 1
            m = p.movables[i]
            goal = p.robot_goal if last else after.robot
            if via is not None:
                moves = walk(self.grid(before), robot, via.cell) + via.letter.upper()
                dr, dc = DIR_VECTORS[via.letter]
                robot = (via.cell[0] + dr, via.cell[1] + dc)
                if last and goal is not None:
                    moves += walk(self.grid(after), robot, goal)
                out.append(Leg(m.name, moves))
                continue
            out.append(
                Push(
                    m.name,
                    PushQuery(
                        self.grid(before, i), m.shape, before.anchors[i], after.anchors[i], robot, goal
                    ),
                )
            )
            robot = after.robot
        if not macros and p.robot_goal is not None:
            m = p.movables[0]
            out.append(
                Push(
                    m.name,
                    PushQuery(
                        self.grid(self.start, 0), m.shape, m.start, m.start, p.robot_start, p.robot_goal
                    ),
                )
            )
        return out


def plan_class(segments: list[Segment]) -> ProblemClass:
    """``linear`` when the plan pushes each movable in one run (a linear plan), else ``sequential``
    (this plan is not linear; only the exact planner proves that no linear plan exists)."""
    names = [s.movable for s in segments]
    runs = [n for k, n in enumerate(names) if k == 0 or names[k - 1] != n]
    return "linear" if len(runs) == len(set(runs)) else "sequential"


def merged(segments: list[Segment]) -> list[Segment]:
    """Adjacent segments pushing the same movable joined into one."""
    out: list[Segment] = []
    for s in segments:
        if out and out[-1].movable == s.movable and out[-1].end == s.begin and out[-1].kind == s.kind:
            out[-1] = Segment(s.movable, out[-1].begin, s.end, s.kind)
        else:
            out.append(s)
    return out


def plan_sequential(
    problem: Problem,
    backend: Backend,
    costs: Costs = Costs(),
    budget: Budget = DEFAULT_BUDGET,
    weight: float = DEFAULT_WEIGHT,
    bound: bool = True,
    corral: bool = True,
) -> PlanResult:
    """A plan from the A* search of macro pushes (docs/planners.md, "Sequential"), or why none was found.
    ``bound``: the assignment bound for groups of interchangeable movables (:class:`Estimates`);
    ``corral``: the corral test (:mod:`.corral`; SP^1 and one-cell movables only), which prunes
    dead states only, so the plan is the same with fewer expansions.

    Counters: the :class:`SearchStats`. Timings: ``heuristic_s`` (the goal tables), ``search_s``,
    ``paths_s``, and the unused Table IV keys at zero. The class is ``linear`` when the plan pushes
    each movable in one run, else ``sequential``.
    """
    deadline = Deadline.start(budget.seconds)
    stats, timings = SearchStats(), zero_timings()
    search = Search(problem, backend, costs, budget, stats, weight, deadline, corral)
    try:
        with timed(timings, "heuristic_s"):
            est = estimates(problem, backend, costs, stats, deadline, bound)
    except OutOfTime as stop:
        return PlanResult.unsolved(
            "limit",
            "sequential",
            backend.name,
            reason=f"{deadline.reason} {stop.args[0]}",
            counters=stats.as_dict(),
            timings=timings,
        )
    with timed(timings, "search_s"):
        status, macros, reason = search.run(est)
    if status != "solved":
        return PlanResult.unsolved(
            status,
            "sequential",
            backend.name,
            reason=reason,
            counters=stats.as_dict(),
            timings=timings,
        )
    with timed(timings, "paths_s"):
        pushes = search.legs(macros)
        stats.push_c_path_calls += sum(isinstance(leg, Push) for leg in pushes)
        moves, segments = join(realize(pushes, backend, costs))
    segments = merged(segments)
    return PlanResult(
        "solved",
        "sequential",
        backend.name,
        moves,
        segments,
        plan_class(segments),
        counters=stats.as_dict(),
        timings=timings,
    )
