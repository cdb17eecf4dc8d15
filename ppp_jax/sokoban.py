"""Random Sokoban levels: 10x10 rooms with four boxes, solvable by construction, a function of a seed.

A level is drawn by *reverse play* (as Sokoban generators such as Boxoban's do): random interior
walls (the largest free component kept), the boxes on random goal squares, then a random walk of
the robot that pulls a box whenever it steps away from one (with probability ``pull``). Undoing
the walk is a plan, so the level is solvable. It is written as XSB and read back with
:func:`ppp_jax.io.parse_xsb`, so the boxes get their goals by the XSB min-cost assignment; a level
is kept only when that assignment pairs every box with the goal it was pulled from (so the
assigned problem is solvable too; ``paired``), every box left its goal, and the flat planner fails
(no level is trivial); :func:`hard_config`'s levels drop the pairing and keep only levels that
ELPLAN cannot solve. Attempts are seeded ``(seed, attempt)``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy import ndimage

from .generate import GenerationError
from .io import parse_xsb
from .vocab import DIR_VECTORS, Cell
from .world import Problem


@dataclass(frozen=True)
class SokobanConfig:
    """Everything a level depends on besides its seed."""

    size: int = 10
    boxes: int = 4
    wall_density: float = 0.15
    min_free: int = 36
    steps: int = 300
    pull: float = 0.7
    nontrivial: bool = True
    max_attempts: int = 200
    #: keep a level only when the XSB assignment pairs each box with the goal it was pulled from
    paired: bool = True
    #: keep a level only when ELPLAN (with option learn, as auto's first stage runs it) finds no plan
    beyond_elplan: bool = False


def room(rng: np.random.Generator, cfg: SokobanConfig) -> np.ndarray | None:
    """``(size, size)`` bool walls: a border, random interior walls, only the largest free component."""
    walls = rng.random((cfg.size, cfg.size)) < cfg.wall_density
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    labels, count = ndimage.label(~walls)
    if count == 0:
        return None
    sizes = np.bincount(labels.ravel())[1:]
    keep = labels == 1 + int(np.argmax(sizes))
    return None if keep.sum() < cfg.min_free else ~keep


def reverse_play(
    rng: np.random.Generator, walls: np.ndarray, cfg: SokobanConfig
) -> tuple[Cell, list[Cell], list[Cell]] | None:
    """``(robot, box starts, their goals)`` after a random pulling walk from boxes on their goals."""
    free = [tuple(int(v) for v in c) for c in np.argwhere(~walls)]
    picks = rng.choice(len(free), cfg.boxes + 1, replace=False)
    goals = [free[i] for i in picks[:-1]]
    boxes, robot = list(goals), free[picks[-1]]
    letters = list(DIR_VECTORS)
    for _ in range(cfg.steps):
        dr, dc = DIR_VECTORS[letters[int(rng.integers(4))]]
        nxt = (robot[0] + dr, robot[1] + dc)
        if walls[nxt] or nxt in boxes:
            continue
        behind = (robot[0] - dr, robot[1] - dc)
        if behind in boxes and rng.random() < cfg.pull:
            boxes[boxes.index(behind)] = robot
        robot = nxt
    if any(b == g for b, g in zip(boxes, goals, strict=True)):
        return None
    return robot, boxes, goals


def xsb(walls: np.ndarray, robot: Cell, boxes: list[Cell], goals: list[Cell], name: str) -> str:
    """The level as XSB text, named ``name``."""
    chars = [["#" if w else " " for w in row] for row in walls]
    for r, c in goals:
        chars[r][c] = "."
    for r, c in boxes:
        chars[r][c] = "*" if (r, c) in goals else "$"
    chars[robot[0]][robot[1]] = "+" if robot in goals else "@"
    return "\n".join("".join(row) for row in chars) + f"\n; {name}\n"


def random_level(seed: int, cfg: SokobanConfig = SokobanConfig(), backend="reference") -> Problem:
    """A random level (see the module docstring), a function of ``(cfg, seed)`` only; raises
    GenerationError after ``max_attempts``."""
    from .planners import plan_problem

    name = f"sokoban-s{seed}"
    for attempt in range(cfg.max_attempts):
        rng = np.random.default_rng([seed, attempt])
        walls = room(rng, cfg)
        drawn = reverse_play(rng, walls, cfg) if walls is not None else None
        if drawn is None:
            continue
        robot, boxes, goals = drawn
        problem = parse_xsb(xsb(walls, robot, boxes, goals, name), f"{name}.xsb")[0]
        pulled = dict(zip(boxes, goals, strict=True))
        if cfg.paired and any(pulled[m.start] != m.goal for m in problem.movables):
            continue
        if cfg.nontrivial and plan_problem(problem, "flat", backend).status == "solved":
            continue
        if (
            cfg.beyond_elplan
            and plan_problem(problem, "elplan", backend, learn=True, assignments=1).status == "solved"
        ):
            continue
        return replace(problem, meta={"seed": seed, "attempt": attempt})
    raise GenerationError(f"no Sokoban level passed the filters in {cfg.max_attempts} attempts (seed {seed})")


def hard_config(size: int, boxes: int) -> SokobanConfig:
    """Harder levels for ``benchmarks/hard.py`` (issue 22): a ``size`` x ``size`` room, ``boxes`` boxes,
    a reverse-play walk of ``100 * boxes + 5 * size**2`` steps (longer walks, longer solutions), a
    third of the room free at least, any pairing of boxes and goals (the level is solvable as a
    grouped one), and only levels that auto's ELPLAN stage cannot solve (so its complete stage must)."""
    return SokobanConfig(
        size=size,
        boxes=boxes,
        min_free=size * size // 3,
        steps=100 * boxes + 5 * size * size,
        paired=False,
        beyond_elplan=True,
    )


def levels(
    count: int, first_seed: int = 0, cfg: SokobanConfig = SokobanConfig(), backend="reference"
) -> list[Problem]:
    """``count`` levels of consecutive seeds from ``first_seed``."""
    return [random_level(first_seed + k, cfg, backend) for k in range(count)]
