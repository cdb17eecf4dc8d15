"""The judge of every plan: replays a LURD move string on a problem, move by move.

``u d l r`` are transit steps of the robot, ``U D L R`` steps that push one movable (SP^1), or, in a
problem whose ``pushes`` is ``chain``, the movable the robot steps into and every movable it runs
into along the step, recursively (:func:`chained`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .world import DIR_VECTORS, Config, Problem, at_goal, misplaced, occupancy


@dataclass(frozen=True)
class Replay:
    """Outcome of a replay.

    ``configs[k]`` is the composite configuration after ``k`` valid moves (``configs[0]`` the start).
    ``error_index`` is the index of the first invalid move (``len(moves)`` when every move was valid
    but the goal is not reached), or None when the plan is valid and reaches the goal.
    """

    configs: tuple[Config, ...]
    error_index: int | None
    reason: str | None
    pushes: int
    transits: int

    @property
    def ok(self) -> bool:
        return self.error_index is None

    @property
    def final(self) -> Config:
        return self.configs[-1]


class InvalidMove(Exception):
    """A move the world does not allow; ``str()`` says why."""


def apply_move(problem: Problem, config: Config, move: str, occ: np.ndarray | None = None) -> Config:
    """The configuration after one LURD move, or raise InvalidMove with the reason."""
    letter = move.lower()
    if letter not in DIR_VECTORS or len(move) != 1:
        raise InvalidMove(f"unknown move {move!r}: expected one of u d l r U D L R")
    dr, dc = DIR_VECTORS[letter]
    occ = occupancy(problem, config) if occ is None else occ
    h, w = problem.shape
    r, c = config.robot
    tr, tc = r + dr, c + dc
    if not (0 <= tr < h and 0 <= tc < w):
        raise InvalidMove(f"step {move!r} leaves the grid")
    target = occ[tr, tc]
    if target == -1:
        raise InvalidMove(f"step {move!r} runs into the wall at {[tr, tc]}")
    if target == -2:
        if move.isupper():
            br, bc = r - dr, c - dc
            if 0 <= br < h and 0 <= bc < w and occ[br, bc] >= 0:
                name = problem.movables[occ[br, bc]].name
                raise InvalidMove(f"push {move!r} would pull movable {name!r}: movables can only be pushed")
            raise InvalidMove(f"push {move!r} touches no movable: a transit step is lowercase")
        return Config((tr, tc), config.anchors)
    index = int(target)
    movable = problem.movables[index]
    if move.islower():
        raise InvalidMove(f"transit {move!r} runs into movable {movable.name!r}: a push is uppercase")
    anchor = config.anchors[index]
    local = (tr - anchor[0], tc - anchor[1])
    if local not in movable.shape.contacts[letter]:
        raise InvalidMove(
            f"push {move!r} of movable {movable.name!r} from {[r, c]} is not an admissible contact "
            f"(the pushing line misses its centre of friction)"
        )
    if problem.pushes == "chain":
        moved = chained(problem, config, occ, index, (dr, dc), move)
    else:
        moved = (index,)
        _single(problem, occ, index, anchor, (dr, dc), move)
    anchors = list(config.anchors)
    for i in moved:
        anchors[i] = (anchors[i][0] + dr, anchors[i][1] + dc)
    return Config((tr, tc), tuple(anchors))


def _single(problem: Problem, occ: np.ndarray, index: int, anchor, d, move: str) -> None:
    """InvalidMove unless movable ``index`` at ``anchor`` moved by ``d`` lands in the grid on cells
    free or its own (SP^1: a push into another movable is not allowed)."""
    movable = problem.movables[index]
    h, w = problem.shape
    cells = movable.shape.cells_at((anchor[0] + d[0], anchor[1] + d[1]))
    if not all(0 <= r < h and 0 <= c < w for r, c in cells):
        raise InvalidMove(f"push {move!r} moves movable {movable.name!r} out of the grid")
    hit = [int(occ[r, c]) for r, c in cells]
    if -1 in hit:
        raise InvalidMove(f"push {move!r} moves movable {movable.name!r} into a wall")
    others = sorted({v for v in hit if v >= 0 and v != index})
    if others:
        names = ", ".join(repr(problem.movables[o].name) for o in others)
        raise InvalidMove(
            f"push {move!r} of {movable.name!r} would push {names} as well: one movable at a time"
        )


def chained(
    problem: Problem, config: Config, occ: np.ndarray, index: int, d, move: str = "push"
) -> tuple[int, ...]:
    """The movables a chain push of movable ``index`` by ``d`` moves: ``index``, then every movable a
    moved one runs into (any face: a movable pushes what it touches), in the order they are reached.
    InvalidMove when any of them would leave the grid or enter a wall (the wall blocks the whole chain)."""
    h, w = occ.shape
    order, seen = [index], {index}
    for i in order:  # grows while it is read: a breadth-first walk along the chain
        m = problem.movables[i]
        r0, c0 = config.anchors[i]
        for r, c in m.shape.cells_at((r0 + d[0], c0 + d[1])):
            if not (0 <= r < h and 0 <= c < w):
                raise InvalidMove(f"push {move!r} moves movable {m.name!r} out of the grid")
            v = int(occ[r, c])
            if v == -1:
                raise InvalidMove(
                    f"push {move!r} moves movable {m.name!r} into a wall"
                    + ("" if i == index else f" (pushed along by {problem.movables[index].name!r})")
                )
            if v >= 0 and v not in seen:
                seen.add(v)
                order.append(v)
    return tuple(order)


def replay(problem: Problem, moves: str, start: Config | None = None, require_goal: bool = True) -> Replay:
    """Replay ``moves`` from ``start`` (default: the problem's start) and judge the result.

    Linear in ``len(moves)``: the occupancy grid is built once and a push updates only the cells of
    the movable it moves (a move costs the same on any map size). A move is first tried by
    :func:`_valid_step`, which only accepts, with the configuration :func:`apply_move` gives, what
    :func:`apply_move` accepts; anything else (and every invalid move) goes to :func:`apply_move`.
    """
    config = problem.start if start is None else start
    configs = [config]
    pushes = transits = 0
    cells = occupancy(problem, config).ravel().tolist()  # row-major; Python ints read faster than NumPy's
    for k, move in enumerate(moves):
        after = _valid_step(problem, config, move, cells)
        if after is None:
            occ = np.array(cells, dtype=np.int64).reshape(problem.shape)
            try:
                after = apply_move(problem, config, move, occ)
            except InvalidMove as err:
                return Replay(tuple(configs), k, str(err), pushes, transits)
            if move.isupper():  # every movable whose anchor changed (one, or a chain)
                _move_cells(problem, occ, config, after)
                cells = occ.ravel().tolist()
        if move.isupper():
            pushes += 1
        else:
            transits += 1
        config = after
        configs.append(config)
    if require_goal and not at_goal(problem, config):
        return Replay(tuple(configs), len(moves), _goal_miss(problem, config), pushes, transits)
    return Replay(tuple(configs), None, None, pushes, transits)


#: Move letter -> (row step, column step, whether it pushes).
_STEPS = {letter: (dr, dc, False) for letter, (dr, dc) in DIR_VECTORS.items()} | {
    letter.upper(): (dr, dc, True) for letter, (dr, dc) in DIR_VECTORS.items()
}


def _valid_step(problem: Problem, config: Config, move: str, cells: list[int]) -> Config | None:
    """The plain cases of :func:`apply_move`, without building its reasons: a transit onto a free
    cell, or an admissible push of one movable whose footprint lies inside the grid before and after
    and lands on cells free or its own. Returns the configuration after the move (``cells``, the
    occupancy grid row-major, updated for a push), else None with ``cells`` untouched."""
    step = _STEPS.get(move)
    if step is None:
        return None
    dr, dc, push = step
    h, w = problem.walls.shape
    r, c = config.robot
    tr, tc = r + dr, c + dc
    if not (0 <= tr < h and 0 <= tc < w):
        return None
    target = cells[tr * w + tc]
    if not push:
        return Config((tr, tc), config.anchors) if target == -2 else None
    if target < 0:
        return None
    anchor = config.anchors[target]
    if (tr - anchor[0], tc - anchor[1]) not in problem.movables[target].shape.contacts[move.lower()]:
        return None
    offsets, r_lo, c_lo, r_hi, c_hi = problem.footprint_table[target]
    (ar, ac), (nr, nc) = anchor, (anchor[0] + dr, anchor[1] + dc)
    if min(ar, nr) + r_lo < 0 or max(ar, nr) + r_hi >= h or min(ac, nc) + c_lo < 0 or max(ac, nc) + c_hi >= w:
        return None
    old, new = ar * w + ac, nr * w + nc
    for k in offsets:
        v = cells[new + k]
        if v != -2 and v != target:
            return None
    for k in offsets:
        cells[old + k] = -2
    for k in offsets:
        cells[new + k] = target
    anchors = list(config.anchors)
    anchors[target] = (nr, nc)
    return Config((tr, tc), tuple(anchors))


def _move_cells(problem: Problem, occ: np.ndarray, before: Config, after: Config) -> None:
    """Update ``occ`` in place for the movables whose anchors differ between ``before`` and ``after``
    (every old cell cleared before any new one is set: a chain's members move into each other's cells)."""
    h, w = problem.shape
    moved = [i for i, (a, b) in enumerate(zip(before.anchors, after.anchors, strict=True)) if a != b]
    for i in moved:
        for r, c in problem.movables[i].shape.cells_at(before.anchors[i]):
            if 0 <= r < h and 0 <= c < w:
                occ[r, c] = -2
    for i in moved:
        for r, c in problem.movables[i].shape.cells_at(
            after.anchors[i]
        ):  # inside the grid: apply_move checked it
            occ[r, c] = i


def _goal_miss(problem: Problem, config: Config) -> str:
    away = [problem.movables[i].name for i in misplaced(problem, config)]
    parts = []
    if away:
        parts.append("movables not at their goals: " + ", ".join(repr(n) for n in away))
    if problem.robot_goal is not None and tuple(config.robot) != tuple(problem.robot_goal):
        parts.append(f"robot at {list(config.robot)} instead of its goal {list(problem.robot_goal)}")
    return "goal not reached: " + "; ".join(parts)
