"""Big random problems (issue 26): hundreds of movables on big rooms-and-corridors maps, in linear time.

The map is :func:`ppp_jax.generate.rooms_and_corridors`'s (``size // 16`` rooms a side of 8-13 cells,
3-wide corridors, as ``conf/generator/rooms64.yaml`` resized); the movables are drawn as rooms64 draws
them (the default shape mix, footprints kept off the corridors and walls by ``narrow_bias -1``), but
each placement is a draw from a fixed candidate list checked against an occupancy grid (rejection
sampling: O(1) a movable, no map redrawn per movable, no pass over the movables per movable), so a
draw of n movables costs O(n + H W). Beyond rooms64:

- **goal profiles** (:data:`GOAL_PROFILES`): ``near`` (each goal within 4 cells of its start,
  rooms64's), ``mid`` (16 cells) and ``anywhere`` (any free anchor of the map);
- **density**: ``cover`` draws as many movables as cover that share of the free cells (the
  ``dense`` setting: a third), instead of a count;
- **filters**, as the paper's generator: every movable pushable to its goal alone (a host-side
  witness, :mod:`ppp_jax.planners.witness`, else one IsPushable batch; the movables that fail get a
  new start and goal, up to ``repair_rounds`` times) and the flat planner failing (proven without
  the flat planner where a cheaper test can: :func:`_flat_fails`).

A problem is a function of ``(cfg, seed)`` only (attempts are seeded ``(seed, attempt)``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy import ndimage

from .generate import SHAPES, GenerationError, flat_verdict, movable_name, narrow_cells, rooms_and_corridors
from .queries import PushQuery
from .reference import valid_anchors
from .world import Cell, Config, Movable, Problem, Shape, freeze

#: Goal distance profiles: the most Manhattan distance (anchor to anchor) of a goal from its start,
#: None for anywhere on the map.
GOAL_PROFILES: dict[str, int | None] = {"near": 4, "mid": 16, "anywhere": None}
#: The share of the free cells the ``dense`` setting covers (starts, and again goals).
DENSE_COVER = 1 / 3


@dataclass(frozen=True)
class BigConfig:
    """Everything a big problem depends on besides its seed (see the module docstring)."""

    size: int = 128
    movables: int = 256
    #: a key of :data:`GOAL_PROFILES`
    goals: str = "near"
    #: when set, draw as many movables as cover this share of the free cells (``movables`` ignored)
    cover: float | None = None
    shapes: tuple[tuple[str, float], ...] = (("1x1", 0.5), ("2x2", 0.3), ("1x2", 0.1), ("2x1", 0.1))
    room_size: tuple[int, int] = (8, 13)
    corridor_width: int = 3
    extra_doors: float = 0.25
    narrow_bias: float = -1.0
    corridor_margin: int = 2
    wall_margin: int = 1
    robot_goal_probability: float = 0.5
    repair_rounds: int = 20
    max_attempts: int = 20
    nontrivial: bool = True

    def __post_init__(self) -> None:
        if self.goals not in GOAL_PROFILES:
            raise ValueError(f"goals must be one of {', '.join(GOAL_PROFILES)}, got {self.goals!r}")
        if self.size < 16:
            raise ValueError(f"size must be at least 16, got {self.size}")
        if self.cover is not None and not 0 < self.cover < 1:
            raise ValueError(f"cover must lie in (0, 1), got {self.cover}")
        if self.cover is None and self.movables < 1:
            raise ValueError(f"movables must be at least 1, got {self.movables}")
        if not self.narrow_bias >= -1:
            raise ValueError(f"narrow_bias must be at least -1, got {self.narrow_bias}")
        unknown = [k for k, _ in self.shapes if k not in SHAPES]
        if unknown:
            raise ValueError(f"unknown shapes {unknown}: expected some of {', '.join(SHAPES)}")

    @property
    def goal_radius(self) -> int | None:
        return GOAL_PROFILES[self.goals]


def dense(cfg: BigConfig) -> BigConfig:
    """``cfg``'s dense setting: a third of the free cells covered, movables against walls allowed."""
    return replace(cfg, cover=DENSE_COVER, wall_margin=0)


class _Placer:
    """Random disjoint placements of footprints on one map, O(1) expected a placement: candidate
    anchors per shape (valid on the walls, weighed by ``1 + bias * (share of narrow cells)``) drawn in
    batches and kept when their cells are free in :attr:`taken`."""

    def __init__(self, rng: np.random.Generator, walls: np.ndarray, narrow: np.ndarray, bias: float) -> None:
        self.rng, self.walls, self.narrow, self.bias = rng, walls, narrow, bias
        self.taken = np.array(walls, copy=True)
        self.candidates: dict[Shape, tuple[np.ndarray, np.ndarray]] = {}
        self.batches: dict[Shape, list[int]] = {}

    def weights(self, shape: Shape, anchors: np.ndarray) -> np.ndarray:
        cells = anchors[:, None, :] + shape.offsets[None]
        return np.clip(1.0 + self.bias * self.narrow[cells[..., 0], cells[..., 1]].mean(axis=1), 0, None)

    def table(self, shape: Shape) -> tuple[np.ndarray, np.ndarray]:
        if shape not in self.candidates:
            anchors = np.argwhere(valid_anchors(self.walls, shape))
            weight = self.weights(shape, anchors)
            keep = weight > 0
            anchors, weight = anchors[keep], weight[keep]
            self.candidates[shape] = (anchors, np.cumsum(weight) / weight.sum() if len(weight) else weight)
        return self.candidates[shape]

    def free(self, shape: Shape, anchor) -> bool:
        return not any(self.taken[r, c] for r, c in shape.cells_at((int(anchor[0]), int(anchor[1]))))

    def anywhere(self, shape: Shape, tries: int = 2000) -> Cell | None:
        """A random free anchor of ``shape`` (None after ``tries`` draws found none free)."""
        anchors, cum = self.table(shape)
        if not len(anchors):
            return None
        for _ in range(tries):
            batch = self.batches.get(shape)
            if not batch:
                batch = self.batches[shape] = list(np.searchsorted(cum, self.rng.random(256), side="right"))
            k = min(int(batch.pop()), len(anchors) - 1)
            if self.free(shape, anchors[k]):
                return int(anchors[k][0]), int(anchors[k][1])
        return None

    def near(self, shape: Shape, centre: Cell, radius: int) -> Cell | None:
        """A random free anchor of ``shape`` within ``radius`` (Manhattan) of ``centre``."""
        h, w = self.walls.shape
        r0, c0 = centre
        rows, cols = np.mgrid[-radius : radius + 1, -radius : radius + 1]
        keep = np.abs(rows) + np.abs(cols) <= radius
        anchors = np.stack([rows[keep] + r0, cols[keep] + c0], axis=1)
        lo_r, lo_c, hi_r, hi_c = shape.bbox
        inside = (
            (anchors[:, 0] + lo_r >= 0)
            & (anchors[:, 0] + hi_r < h)
            & (anchors[:, 1] + lo_c >= 0)
            & (anchors[:, 1] + hi_c < w)
        )
        anchors = anchors[inside]
        cells = anchors[:, None, :] + shape.offsets[None]
        ok = ~self.taken[cells[..., 0], cells[..., 1]].any(axis=1)
        anchors = anchors[ok]
        if not len(anchors):
            return None
        weight = self.weights(shape, anchors)
        if not weight.sum() > 0:
            return None
        pick = anchors[int(self.rng.choice(len(anchors), p=weight / weight.sum()))]
        return int(pick[0]), int(pick[1])

    def put(self, shape: Shape, anchor: Cell, value: bool = True) -> None:
        for r, c in shape.cells_at(anchor):
            self.taken[r, c] = value


def big_problem(cfg: BigConfig, seed: int, backend="numba", name: str | None = None) -> Problem:
    """A random big problem of ``cfg`` (see the module docstring), a function of ``(cfg, seed)``.

    Raises GenerationError when no draw passes the filters in ``cfg.max_attempts`` attempts.
    """
    from .backends import get_backend

    be = get_backend(backend) if isinstance(backend, str) else backend
    for attempt in range(cfg.max_attempts):
        rng = np.random.default_rng([seed, attempt])
        problem = _draw(cfg, rng, name or f"big{cfg.size}-{cfg.goals}-s{seed}", be)
        if problem is None:
            continue
        if cfg.nontrivial and not _flat_fails(problem, be):
            continue
        return replace(problem, meta={"seed": seed, "attempt": attempt})
    raise GenerationError(
        f"no big problem of {cfg} passed the filters in {cfg.max_attempts} attempts (seed {seed})"
    )


def _draw(cfg: BigConfig, rng: np.random.Generator, name: str, backend) -> Problem | None:
    side = max(1, cfg.size // 16)
    walls = rooms_and_corridors(
        rng, cfg.size, cfg.size, (side, side), cfg.room_size, cfg.corridor_width, cfg.extra_doors
    )
    narrow = narrow_cells(walls, cfg.corridor_width)
    if cfg.corridor_margin:
        narrow = (
            ndimage.binary_dilation(narrow, np.ones((3, 3), bool), iterations=cfg.corridor_margin) & ~walls
        )
    if cfg.wall_margin:
        narrow |= ndimage.binary_dilation(walls, np.ones((3, 3), bool), iterations=cfg.wall_margin) & ~walls
    names, weights = zip(*cfg.shapes, strict=True)
    p = np.asarray(weights, float) / sum(weights)
    kinds = [Shape(SHAPES[k]) for k in names]
    if cfg.cover is None:
        n = cfg.movables
    else:  # as many as cover that share of the free cells, at the mix's mean footprint
        mean = sum(len(SHAPES[k]) * q for k, q in zip(names, p, strict=True))
        n = max(1, int(round(cfg.cover * int((~walls).sum()) / mean)))
    shapes = [kinds[int(k)] for k in rng.choice(len(kinds), size=n, p=p)]
    at_start = _Placer(rng, walls, narrow, cfg.narrow_bias)
    at_goal = _Placer(rng, walls, narrow, cfg.narrow_bias)
    at_goal.candidates, at_goal.batches = at_start.candidates, {}
    starts: list[Cell | None] = [None] * n
    goals: list[Cell | None] = [None] * n

    def place(i: int) -> bool:
        start = at_start.anywhere(shapes[i])
        if start is None:
            return False
        radius = cfg.goal_radius
        goal = at_goal.anywhere(shapes[i]) if radius is None else at_goal.near(shapes[i], start, radius)
        if goal is None:
            return False
        starts[i], goals[i] = start, goal
        at_start.put(shapes[i], start)
        at_goal.put(shapes[i], goal)
        return True

    for i in range(n):
        if not place(i):
            return None
    bad = _not_pushable_alone(walls, shapes, starts, goals, backend)
    for _ in range(cfg.repair_rounds):
        if not bad:
            break
        for i in bad:  # a new start and goal; the others keep theirs
            at_start.put(shapes[i], starts[i], False)
            at_goal.put(shapes[i], goals[i], False)
            old = starts[i], goals[i]
            if not place(i):
                starts[i], goals[i] = old
                at_start.put(shapes[i], old[0])
                at_goal.put(shapes[i], old[1])
        bad = _not_pushable_alone(walls, shapes, starts, goals, backend, bad)
    if bad:
        return None
    free_start = np.argwhere(~at_start.taken)
    free_goal = np.argwhere(~at_goal.taken)
    if not len(free_start) or not len(free_goal):
        return None
    robot = tuple(int(v) for v in free_start[int(rng.integers(len(free_start)))])
    robot_goal = (
        tuple(int(v) for v in free_goal[int(rng.integers(len(free_goal)))])
        if rng.random() < cfg.robot_goal_probability
        else None
    )
    order = sorted(range(n), key=lambda i: starts[i])  # row-major anchors, as the text format orders them
    movables = tuple(Movable(movable_name(k), shapes[i], starts[i], goals[i]) for k, i in enumerate(order))
    return Problem(name, walls, robot, robot_goal, movables)


def _not_pushable_alone(walls, shapes, starts, goals, backend, among=None) -> list[int]:
    """The movables (of ``among``, default all) that cannot be pushed to their goals alone: a witness
    settles most, one IsPushable batch the rest."""
    from .planners.witness import find_witness, padded_free

    free = padded_free(walls)
    todo = [
        i
        for i in (range(len(shapes)) if among is None else among)
        if find_witness(walls, shapes[i], starts[i], goals[i], free=free) is None
    ]
    ok = backend.is_pushable([PushQuery(walls, shapes[i], starts[i], goals[i]) for i in todo]) if todo else []
    return [i for i, good in zip(todo, ok, strict=True) if not good]


def _flat_fails(problem: Problem, backend) -> bool:
    """Whether the flat planner fails on ``problem`` (its pushes in problem order, each with the later
    movables at their starts and the earlier ones at their goals), by the cheapest test that decides:

    1. some movable's goal covers a later movable's start: that push is blocked (proof, no backend);
    2. some movable's start and goal are not connected through the valid anchors of that grid: no
       push reaches it (proof, no backend);
    3. the reachable goal contacts of each push in turn (one cheap query each, not a C-path;
       :func:`~ppp_jax.generate.flat_verdict`, the paper generator's): the flat planner fails at
       the first push without any; when a push's contacts lie in more than one
       component of the robot's next free space (which one the optimal path ends in matters), or a
       movable starts at its goal, this cannot tell and
    4. the flat planner itself decides (n optimal C-paths).
    """
    h, w = problem.shape
    owner = np.full((h, w), -1, np.int64)
    for j, m in enumerate(problem.movables):
        for r, c in m.shape.cells_at(m.start):
            owner[r, c] = j
    n = len(problem.movables)
    for i, m in enumerate(problem.movables):
        if m.start != m.goal and any(owner[r, c] > i for r, c in m.shape.cells_at(m.goal)):
            return True
    anchors = [m.start for m in problem.movables]
    for i, m in enumerate(problem.movables):
        grid = freeze(problem, Config(problem.robot_start, tuple(anchors)), [j for j in range(n) if j != i])
        if m.start != m.goal:
            labels, _ = ndimage.label(valid_anchors(grid, m.shape))
            if not labels[m.start] or labels[m.start] != labels[m.goal]:
                return True
        anchors[i] = m.goal
    verdict = flat_verdict(problem, backend)
    if verdict is not None:
        return not verdict
    from .planners.flat import plan_flat  # the flat planner alone, not the front door (which reads configs)

    return plan_flat(problem, backend).status != "solved"
