"""Random rooms-and-corridors workspaces, the maze-like maps of the paper's experiments."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .queries import PushQuery
from .world import Config, Movable, Problem, Shape, freeze, paint


def rooms_and_corridors(
    rng: np.random.Generator,
    height: int = 32,
    width: int = 32,
    rooms: tuple[int, int] = (3, 3),
    room_size: tuple[int, int] = (4, 8),
    corridor_width: int = 2,
    extra_doors: float = 0.25,
) -> np.ndarray:
    """``(height, width)`` bool walls: a lattice of rectangular rooms joined by straight corridors.

    Rooms sit one per lattice cell at a random size in ``room_size`` (clamped to fit); a random
    spanning tree of lattice neighbours is joined by L-shaped corridors ``corridor_width`` wide,
    plus each remaining neighbour pair with probability ``extra_doors`` (loops). Border is wall.
    """
    walls = np.ones((height, width), dtype=bool)
    ry, rx = rooms
    ch, cw = (height - 2) // ry, (width - 2) // rx
    boxes = {}
    for i in range(ry):
        for j in range(rx):
            hmax, wmax = max(2, min(room_size[1], ch - 2)), max(2, min(room_size[1], cw - 2))
            rh = int(rng.integers(min(room_size[0], hmax), hmax + 1))
            rw = int(rng.integers(min(room_size[0], wmax), wmax + 1))
            top = 1 + i * ch + int(rng.integers(0, max(1, ch - rh)))
            left = 1 + j * cw + int(rng.integers(0, max(1, cw - rw)))
            walls[top : top + rh, left : left + rw] = False
            boxes[(i, j)] = (top, left, rh, rw)
    for a, b in _doors(rng, ry, rx, extra_doors):
        _corridor(walls, _centre(boxes[a]), _centre(boxes[b]), corridor_width)
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    return walls


def _centre(box: tuple[int, int, int, int]) -> tuple[int, int]:
    top, left, rh, rw = box
    return top + rh // 2, left + rw // 2


def _doors(
    rng: np.random.Generator, ry: int, rx: int, extra: float
) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """A random spanning tree of the room lattice (randomized DFS) plus extra edges."""
    pairs = [
        ((i, j), (i + di, j + dj))
        for i in range(ry)
        for j in range(rx)
        for di, dj in ((0, 1), (1, 0))
        if i + di < ry and j + dj < rx
    ]
    seen = {(0, 0)}
    stack = [(0, 0)]
    tree = []
    while stack:
        cur = stack[-1]
        options = [p for p in pairs if cur in p and (p[0] if p[1] == cur else p[1]) not in seen]
        if not options:
            stack.pop()
            continue
        pick = options[int(rng.integers(len(options)))]
        nxt = pick[0] if pick[1] == cur else pick[1]
        seen.add(nxt)
        stack.append(nxt)
        tree.append(pick)
    rest = [p for p in pairs if p not in tree and rng.random() < extra]
    return tree + rest


def _corridor(walls: np.ndarray, a: tuple[int, int], b: tuple[int, int], width: int) -> None:
    """Carve an L-shaped corridor ``width`` wide from ``a`` to ``b`` (horizontal leg first)."""
    (r0, c0), (r1, c1) = a, b
    lo, hi = min(c0, c1), max(c0, c1)
    walls[r0 : r0 + width, lo : hi + width] = False
    lo, hi = min(r0, r1), max(r0, r1)
    walls[lo : hi + width, c1 : c1 + width] = False


#: Footprints the generator draws from, in the text format's cell order.
SHAPES: dict[str, tuple[tuple[int, int], ...]] = {
    "1x1": ((0, 0),),
    "2x2": ((0, 0), (0, 1), (1, 0), (1, 1)),
    "1x2": ((0, 0), (0, 1)),
    "2x1": ((0, 0), (1, 0)),
    "1x3": ((0, 0), (0, 1), (0, 2)),
    "3x1": ((0, 0), (1, 0), (2, 0)),
}
NAMES = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789"
#: The most movables a problem may have (names beyond :data:`NAMES` are ``m62``, ``m63``, ...).
MAX_MOVABLES = 999


def movable_name(k: int) -> str:
    """The name of the ``k``-th movable in row-major start order: one letter or digit for the first
    62 (writable as text), then ``m<k>`` (JSON only: the text format holds one-character names)."""
    return NAMES[k] if k < len(NAMES) else f"m{k}"


#: The settings added after sweeps first wrote records, at their do-nothing values: a record's
#: config omits them there, so older records keep their ``config_hash`` (``experiment.record_config``).
LATE_DEFAULTS: dict[str, object] = {
    "goal_radius": None,
    "repair_rounds": 0,
    "corridor_margin": 0,
    "wall_margin": 0,
    "reject_dead_starts": False,
}


class GenerationError(Exception):
    """No problem satisfying the filters was found within the attempt budget."""


@dataclass(frozen=True)
class GeneratorConfig:
    """Everything a random problem depends on besides its seed (see :func:`random_problem`)."""

    height: int = 24
    width: int = 24
    rooms: tuple[int, int] = (3, 3)
    room_size: tuple[int, int] = (4, 7)
    corridor_width: int = 2
    extra_doors: float = 0.25
    movables: int = 3
    shapes: tuple[tuple[str, float], ...] = (("1x1", 0.5), ("2x2", 0.3), ("1x2", 0.1), ("2x1", 0.1))
    narrow_bias: float = 4.0
    robot_goal_probability: float = 0.5
    require_pushable_alone: bool = True
    nontrivial: bool = True
    max_attempts: int = 200
    #: Beyond the paper, for many movables on big maps (the defaults draw as above): each goal at
    #: most this Manhattan distance (in cells, between anchors) from its movable's start, None = anywhere
    goal_radius: int | None = None
    #: rounds of repair: the movables of a draw that cannot be pushed to their goals alone get a new
    #: start and goal (the others keep theirs) instead of the whole draw being rejected; 0 = never
    repair_rounds: int = 0
    #: the narrow cells grown by this many cells (Chebyshev) before ``narrow_bias`` weighs anchors: with
    #: ``narrow_bias: -1`` no footprint lies wholly within it of a corridor or door (doors stay open)
    corridor_margin: int = 0
    #: the cells within this many cells (Chebyshev) of a wall are weighed as narrow ones too: with
    #: ``narrow_bias: -1`` no footprint lies wholly against a wall (pushable every way)
    wall_margin: int = 0
    #: Beyond the paper's text (issue 24): reject a draw whose start is a *dead start* (see
    #: :func:`dead_start`: movables that block each other's every push, so no planner can solve it).
    #: The paper filters only with the flat planner and says nothing of solvability, so paper mode
    #: keeps them (False, the default)
    reject_dead_starts: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "rooms", tuple(self.rooms))
        object.__setattr__(self, "room_size", tuple(self.room_size))
        object.__setattr__(self, "shapes", tuple((str(k), float(v)) for k, v in self.shapes))
        unknown = [k for k, _ in self.shapes if k not in SHAPES]
        if unknown:
            raise ValueError(f"unknown shapes {unknown}: expected some of {', '.join(SHAPES)}")
        if not 1 <= self.movables <= MAX_MOVABLES:
            raise ValueError(f"movables must be 1..{MAX_MOVABLES}, got {self.movables}")
        if not self.narrow_bias >= -1:  # -1: no anchor covering only narrow cells
            raise ValueError(f"narrow_bias must be at least -1, got {self.narrow_bias}")
        if self.goal_radius is not None and self.goal_radius < 0:
            raise ValueError(f"goal_radius must be None or at least 0, got {self.goal_radius}")
        if self.wall_margin < 0:
            raise ValueError(f"wall_margin must be at least 0, got {self.wall_margin}")
        if self.corridor_margin < 0:
            raise ValueError(f"corridor_margin must be at least 0, got {self.corridor_margin}")
        if self.repair_rounds < 0:
            raise ValueError(f"repair_rounds must be at least 0, got {self.repair_rounds}")


def narrow_cells(walls: np.ndarray, width: int) -> np.ndarray:
    """``(H, W)`` bool: free cells whose free run across a row or a column is at most ``width``
    (corridors and doors: the paper's problematic areas)."""
    free = ~walls

    def runs(grid: np.ndarray) -> np.ndarray:
        out = np.zeros(grid.shape, dtype=np.int64)
        for i, row in enumerate(grid):
            j = 0
            while j < len(row):
                if not row[j]:
                    j += 1
                    continue
                k = j
                while k < len(row) and row[k]:
                    k += 1
                out[i, j:k] = k - j
                j = k
        return out

    return free & ((runs(free) <= width) | (width >= runs(free.T).T))


def random_problem(cfg: GeneratorConfig, seed: int, backend="reference", name: str | None = None) -> Problem:
    """A random rearrangement problem, a function of ``(cfg, seed)`` only.

    Draws a rooms-and-corridors map, then the movables' shapes, disjoint random starts and disjoint
    random goals (anchors covering narrow cells are ``narrow_bias`` times likelier), the robot's
    start and, with ``robot_goal_probability``, its goal. Attempts are seeded ``(seed, attempt)``; an
    attempt is kept when every movable can be pushed to its goal alone (``require_pushable_alone``)
    and the flat planner fails (``nontrivial``), and, with ``reject_dead_starts``, when its start is
    not a dead start (:func:`dead_start`). Raises GenerationError after ``max_attempts``.

    For many movables (beyond the paper): ``goal_radius`` draws each goal near its start,
    ``corridor_margin`` widens the cells ``narrow_bias`` weighs, and ``repair_rounds`` redraws only
    the movables that fail the alone test (see :func:`_repair`), where one failing movable in 64
    would otherwise reject the whole draw.
    """
    from .backends import get_backend

    be = get_backend(backend) if isinstance(backend, str) else backend
    for attempt in range(cfg.max_attempts):
        rng = np.random.default_rng([seed, attempt])
        problem = _draw(cfg, rng, name or f"n{cfg.movables}-s{seed}", be)
        if problem is None:
            continue
        # the cheap necessary tests first: the same verdicts, without the backend on most draws
        if cfg.require_pushable_alone and not (_connected_alone(problem) and _pushable_alone(problem, be)):
            continue
        if cfg.nontrivial and _flat_may_solve(problem) and _flat_solves(problem, be):
            continue
        if cfg.reject_dead_starts and dead_start(problem):
            continue
        return replace(problem, meta={"seed": seed, "attempt": attempt})
    raise GenerationError(
        f"no problem with {cfg.movables} movables passed the filters in "
        f"{cfg.max_attempts} attempts (seed {seed})"
    )


def _draw(cfg: GeneratorConfig, rng: np.random.Generator, name: str, backend=None) -> Problem | None:
    walls = rooms_and_corridors(
        rng, cfg.height, cfg.width, cfg.rooms, cfg.room_size, cfg.corridor_width, cfg.extra_doors
    )
    names, weights = zip(*cfg.shapes, strict=True)
    p = np.asarray(weights, dtype=float) / sum(weights)
    shapes = [Shape(SHAPES[names[int(rng.choice(len(names), p=p))]]) for _ in range(cfg.movables)]
    narrow = narrow_cells(walls, cfg.corridor_width)
    if cfg.corridor_margin:
        from scipy import ndimage

        narrow = (
            ndimage.binary_dilation(narrow, np.ones((3, 3), bool), iterations=cfg.corridor_margin) & ~walls
        )
    if cfg.wall_margin:
        from scipy import ndimage

        narrow = narrow | (
            ndimage.binary_dilation(walls, np.ones((3, 3), bool), iterations=cfg.wall_margin) & ~walls
        )
    starts = _place(rng, walls, shapes, narrow, cfg.narrow_bias)
    goals = _place(rng, walls, shapes, narrow, cfg.narrow_bias, starts, cfg.goal_radius)
    if starts is None or goals is None:
        return None
    if cfg.repair_rounds:
        _repair(cfg, rng, walls, shapes, narrow, starts, goals, backend)
    start_cover = _cover(walls.shape, shapes, starts)
    goal_cover = _cover(walls.shape, shapes, goals)
    robot = _pick_cell(rng, ~walls & ~start_cover)
    robot_goal = _pick_cell(rng, ~walls & ~goal_cover) if rng.random() < cfg.robot_goal_probability else None
    if robot is None:
        return None
    order = sorted(range(cfg.movables), key=lambda i: starts[i])  # text-format order: row-major anchors
    movables = tuple(Movable(movable_name(k), shapes[i], starts[i], goals[i]) for k, i in enumerate(order))
    return Problem(name, walls, robot, robot_goal, movables)


def _place(rng, walls, shapes, narrow, bias, near=None, radius=None) -> list[tuple[int, int]] | None:
    """Disjoint anchors for ``shapes`` in turn (see :func:`_pick_anchor`), None when one has no room."""
    taken = np.array(walls, copy=True)
    out = []
    for i, shape in enumerate(shapes):
        anchor = _pick_anchor(rng, taken, shape, narrow, bias, None if radius is None else (near[i], radius))
        if anchor is None:
            return None
        out.append(anchor)
        taken = paint(taken, shape, anchor)
    return out


def _pick_anchor(
    rng,
    taken: np.ndarray,
    shape: Shape,
    narrow: np.ndarray,
    bias: float,
    near: tuple[tuple[int, int], int] | None = None,
) -> tuple[int, int] | None:
    """A random valid anchor of ``shape`` among the free cells of ``taken`` ``(H, W)``, ``1 + bias * (its
    share of narrow cells)`` times as likely as others; with ``near = (cell, radius)`` only anchors at
    most ``radius`` from ``cell`` (Manhattan). None when there is none (or all weigh 0)."""
    from .reference import valid_anchors

    anchors = np.argwhere(valid_anchors(taken, shape))
    if near is not None:
        anchors = anchors[np.abs(anchors - np.asarray(near[0])).sum(axis=1) <= near[1]]
    if len(anchors) == 0:
        return None
    cells = anchors[:, None, :] + shape.offsets[None]
    weight = 1.0 + bias * narrow[cells[..., 0], cells[..., 1]].mean(axis=1)
    if not weight.sum() > 0:
        return None
    pick = anchors[int(rng.choice(len(anchors), p=weight / weight.sum()))]
    return int(pick[0]), int(pick[1])


def dead_start(problem: Problem) -> tuple[str, ...]:
    """The movables of ``problem``'s start that can never move and stand off their goals (names, in
    problem order): a *dead start*, which no planner can solve, when not empty.

    The sequential planner's frozen-set test (:func:`ppp_jax.planners.sequential.frozen`): the
    largest set of movables none of which has a push free of the walls and of the set's other
    members, the robot's reach relaxed, so it is sound (a movable it names truly cannot move) but
    not complete. ``require_pushable_alone`` cannot see it: it tests each movable alone (two 1x1
    movables each standing on the other's only pusher cells pass it).
    """
    from .planners.sequential import frozen_off_goal

    return tuple(problem.movables[i].name for i in frozen_off_goal(problem, problem.start.anchors))


def _repair(cfg: GeneratorConfig, rng, walls, shapes, narrow, starts: list, goals: list, backend) -> None:
    """Up to ``cfg.repair_rounds`` times, give the movables that cannot be pushed to their goals alone
    (one backend batch) a new start and goal, the other movables where they are; in place. A movable
    with no room left keeps its draw (the filter then rejects the whole draw)."""
    from .backends import get_backend

    be = get_backend("reference") if backend is None else backend
    n = len(shapes)
    for _ in range(cfg.repair_rounds):
        ok = be.is_pushable(
            [PushQuery(walls, s, a, g) for s, a, g in zip(shapes, starts, goals, strict=True)]
        )
        bad = [i for i in range(n) if not ok[i]]
        if not bad:
            return
        for i in bad:
            rest = [j for j in range(n) if j != i]
            start = _pick_anchor(
                rng,
                _cover(walls.shape, [shapes[j] for j in rest], [starts[j] for j in rest]) | walls,
                shapes[i],
                narrow,
                cfg.narrow_bias,
            )
            if start is None:
                continue
            goal = _pick_anchor(
                rng,
                _cover(walls.shape, [shapes[j] for j in rest], [goals[j] for j in rest]) | walls,
                shapes[i],
                narrow,
                cfg.narrow_bias,
                None if cfg.goal_radius is None else (start, cfg.goal_radius),
            )
            if goal is not None:
                starts[i], goals[i] = start, goal


def _cover(shape_hw, shapes, anchors) -> np.ndarray:
    grid = np.zeros(shape_hw, dtype=bool)
    for s, a in zip(shapes, anchors, strict=True):
        grid = paint(grid, s, a)
    return grid


def _pick_cell(rng, mask: np.ndarray) -> tuple[int, int] | None:
    cells = np.argwhere(mask)
    if len(cells) == 0:
        return None
    r, c = cells[int(rng.integers(len(cells)))]
    return (int(r), int(c))


def _same_component(obstacles: np.ndarray, shape: Shape, start, goal) -> bool:
    """Whether anchors ``start`` and ``goal`` lie in one 4-connected component of the valid anchors
    (necessary for IsPushable: a push moves the anchor one cell through valid anchors)."""
    from scipy import ndimage

    from .reference import valid_anchors

    labels, _ = ndimage.label(valid_anchors(obstacles, shape))
    return bool(labels[start] and labels[start] == labels[goal])


def _connected_alone(problem: Problem) -> bool:
    """A necessary test of :func:`_pushable_alone`, in NumPy."""
    return all(
        m.start == m.goal or _same_component(problem.walls, m.shape, m.start, m.goal)
        for m in problem.movables
    )


def _flat_may_solve(problem: Problem) -> bool:
    """A necessary test of :func:`_flat_solves`: in problem order, each movable's start and goal
    are connected anchors with the earlier movables at their goals and the later ones at their
    starts (the grids of the flat planner's pushes)."""
    anchors = [m.start for m in problem.movables]
    for i, m in enumerate(problem.movables):
        grid = freeze(
            problem, Config(problem.robot_start, tuple(anchors)), [j for j in range(len(anchors)) if j != i]
        )
        if m.start != m.goal and not _same_component(grid, m.shape, m.start, m.goal):
            return False
        anchors[i] = m.goal
    return True


def _pushable_alone(problem: Problem, backend) -> bool:
    queries = [PushQuery(problem.walls, m.shape, m.start, m.goal) for m in problem.movables]
    return bool(backend.is_pushable(queries).all())


def _flat_solves(problem: Problem, backend) -> bool:
    verdict = flat_verdict(problem, backend)
    if verdict is not None:
        return verdict
    from .planners.flat import plan_flat  # the flat planner alone, not the front door (which reads configs)

    return plan_flat(problem, backend).status == "solved"


def flat_verdict(problem: Problem, backend) -> bool | None:
    """Whether the flat planner solves ``problem``, from reachable contacts instead of its optimal
    paths (one cheap query per push instead of a cost map); None when that cannot tell.

    Push i exists iff the goal's contacts are reachable from the robot's cell; it then ends on one
    of them. When all those contacts lie in one component of the robot's next free space, which
    one the optimal path picks cannot change whether the next pushes exist (undecided otherwise,
    and when a movable starts at its goal, where the robot does not move).
    """
    from scipy import ndimage

    anchors, robot, n = [m.start for m in problem.movables], problem.robot_start, len(problem.movables)
    for i, m in enumerate(problem.movables):
        if m.start == m.goal:
            return None
        grid = freeze(problem, Config(robot, tuple(anchors)), [j for j in range(n) if j != i])
        query = PushQuery(grid, m.shape, m.start, m.goal, robot, problem.robot_goal if i == n - 1 else None)
        contacts = backend.reachable_contacts([query])[0]
        if not contacts:
            return False
        if i == n - 1:
            return True
        anchors[i] = m.goal
        labels, _ = ndimage.label(~freeze(problem, Config(robot, tuple(anchors)), range(n)))
        if len({int(labels[c]) for c in contacts}) != 1:
            return None
        robot = contacts[0]
    return True
