"""Sokoban XSB levels (``.xsb``), many to a file; box names and the goal assignment are in
docs/formats.md."""

from __future__ import annotations

import string
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..errors import InputError
from ..files import split_lines
from ..reference import anchor_distances
from ..vocab import INF
from ..world import Cell, Movable, Problem, Shape
from .common import comment_name, grid_rows, name_errors, refuse, validated, wall_chars, write_errors

_BOX_NAMES = string.ascii_uppercase + string.ascii_lowercase + string.digits
#: The group of an XSB level's boxes: in Sokoban any box may end on any goal.
XSB_GROUP = "boxes"
_XSB_CHARS = "#@+$*. -_"


def parse_xsb(text: str, source: str = "<input>") -> list[Problem]:
    """Every level of the Sokoban XSB ``text`` (box names and goals: docs/formats.md)."""
    lines = split_lines(text)
    is_row = [bool(line.strip()) and not line.startswith(";") for line in lines]
    levels: list[tuple[int, int]] = []
    for i, row in enumerate(is_row):
        if row and (i == 0 or not is_row[i - 1]):
            levels.append((i, i))
        elif row:
            levels[-1] = (levels[-1][0], i)
    if not levels:
        raise InputError("no Sokoban level found", source)
    stem = Path(source).stem
    problems = []
    for k, (first, last) in enumerate(levels, 1):
        name = _level_name(lines, first, last, source) or f"{stem}-{k}"
        problems.append(_xsb_level(lines, first, last, name, source))
    return problems


def format_xsb(problems: Sequence[Problem], source: str = "<output>") -> str:
    """The problems as XSB levels, each followed by ``; NAME``, separated by blank lines."""
    if not problems:
        raise InputError("an XSB file needs at least one level", source)
    for k, problem in enumerate(problems, 1):
        where = f"XSB (level {k})" if len(problems) > 1 else "XSB"
        refuse(write_errors(problem) + name_errors(problem) + _xsb_errors(problem), where, source)
    return "\n".join(_xsb_level_text(p) for p in problems)


def _xsb_errors(problem: Problem) -> list[str]:
    """Why ``problem`` is not a Sokoban level."""
    errors = []
    if problem.robot_goal is not None:
        errors.append("the robot has a goal, which XSB has no mark for")
    if problem.pushes != "single":
        errors.append(f"its pushes are {problem.pushes!r}, which Sokoban's rules do not allow")
    if len(problem.movables) > len(_BOX_NAMES):
        errors.append(
            f"{len(problem.movables)} movables, more than the {len(_BOX_NAMES)} boxes XSB levels may hold"
        )
    for m in problem.movables:
        if m.goal is None:
            errors.append(f"movable {m.name!r} has no goal, which XSB cannot say")
        if m.shape.cells != ((0, 0),):
            errors.append(f"movable {m.name!r} is not a single cell at offset [0, 0]")
        if m.shape.cof is not None:
            errors.append(f"movable {m.name!r} has a COF {list(m.shape.cof)}; XSB boxes use the default")
    return errors


def _xsb_level_text(problem: Problem) -> str:
    chars = wall_chars(problem)
    goals = {g for g in problem.goal_anchors if g is not None}
    for r, c in goals:
        chars[r][c] = "."
    for m in problem.movables:
        chars[m.start[0]][m.start[1]] = "*" if m.start in goals else "$"
    r, c = problem.robot_start
    chars[r][c] = "+" if (r, c) in goals else "@"
    rows = grid_rows(chars)
    if problem.name:
        rows.append(f"; {problem.name}")
    return "\n".join(rows) + "\n"


def _level_name(lines: list[str], first: int, last: int, source: str) -> str | None:
    """Text of the ``;`` line directly after the level's rows, else directly before them."""
    for i in (last + 1, first - 1):
        if 0 <= i < len(lines) and lines[i].startswith(";") and lines[i][1:].strip():
            return comment_name(lines[i][1:].strip(), lines[i], source, i + 1)
    return None


def _xsb_level(lines: list[str], first: int, last: int, name: str, source: str) -> Problem:
    """The problem of the level on ``lines[first:last + 1]`` (0-based indices)."""
    rows = lines[first : last + 1]
    width = max(len(row) for row in rows)
    walls = np.zeros((len(rows), width), dtype=bool)
    robots: list[Cell] = []
    boxes: list[Cell] = []
    goals: list[Cell] = []
    for r, row in enumerate(rows):
        for c, ch in enumerate(row):
            if ch not in _XSB_CHARS:
                raise InputError(
                    f"unexpected character {ch!r} in a Sokoban level: expected one of '#@+$*. -_' "
                    "(comment lines start with ';')",
                    source,
                    first + r + 1,
                    c + 1,
                )
            walls[r, c] = ch == "#"
            if ch in "@+":
                robots.append((r, c))
            if ch in "$*":
                boxes.append((r, c))
            if ch in ".*+":
                goals.append((r, c))
    line = first + 1
    if len(robots) != 1:
        where = (first + robots[1][0] + 1, robots[1][1] + 1) if robots else (line, None)
        raise InputError(
            f"level {name!r} needs exactly one robot '@' or '+', found {len(robots)}", source, *where
        )
    if len(boxes) != len(goals):
        raise InputError(
            f"level {name!r} has {_count(len(boxes), 'box')} but {_count(len(goals), 'goal')}", source, line
        )
    if len(boxes) > len(_BOX_NAMES):
        raise InputError(f"level {name!r} has {len(boxes)} boxes, more than {len(_BOX_NAMES)}", source, line)
    targets = _assign_goals(walls, boxes, goals)
    single = Shape(((0, 0),))
    movables = tuple(  # every box may end on any goal: one group (the assignment is the planners' fast path)
        Movable(_BOX_NAMES[i], single, b, g, XSB_GROUP)
        for i, (b, g) in enumerate(zip(boxes, targets, strict=True))
    )
    problem = Problem(name, walls, robots[0], None, movables)
    return validated(problem, source, lambda index, what: {"line": line})


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}{'es' if noun.endswith('x') else 's'}"


def _assign_goals(walls: np.ndarray, boxes: list[Cell], goals: list[Cell]) -> list[Cell]:
    """Each box's goal: its own square when drawn on a goal, else by least total push distance."""
    targets = {b: b for b in boxes if b in goals}
    rest = [b for b in boxes if b not in targets]
    open_goals = [g for g in goals if g not in targets]
    if rest:
        single = Shape(((0, 0),))
        rows, cols = np.array(open_goals).T
        cost = np.array([anchor_distances(walls, single, b)[rows, cols] for b in rest], dtype=np.int64)
        possible = cost < INF
        big = 1 + len(rest) * int(cost[possible].max(initial=0))
        _, columns = linear_sum_assignment(np.where(possible, cost, big))
        targets.update((b, open_goals[j]) for b, j in zip(rest, columns, strict=True))
    return [targets[b] for b in boxes]
