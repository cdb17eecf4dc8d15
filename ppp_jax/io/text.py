"""The text format for people (``.txt``, ``.ppp``): ``[start]``, ``[goal]``, ``[cof]`` and
``[groups]`` sections and ``;`` comment lines; the format is in docs/formats.md."""

from __future__ import annotations

import math
import re
import string
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..files import split_lines
from ..vocab import CONTACT_RULES, PUSH_RULES, ContactRule, PushRule
from ..world import Cell, Movable, Problem, Shape, cof_error
from .common import comment_name, grid_rows, name_errors, refuse, rule, validated, wall_chars, write_errors

#: A text-format section: ``(header line, [(line number, text), ...])``.
Section = tuple[int, list[tuple[int, str]]]

_NAME_CHARS = string.ascii_letters + string.digits
_HEADER = re.compile(r"\[(\w*)\]")
_NAME_COMMENT = re.compile(r";\s*name:(.*)")
_CONTACT_COMMENT = re.compile(r";\s*contact:(.*)")
_PUSHES_COMMENT = re.compile(r";\s*pushes:(.*)")
_WORD = re.compile(r"[^\s;]+")


def parse_text(text: str, source: str = "<input>") -> Problem:
    """The problem in text-format ``text`` (the format: docs/formats.md)."""
    lines = split_lines(text)
    sections, name = _sections(lines, source)
    for key in ("start", "goal"):
        if key not in sections:
            raise InputError(f"missing the [{key}] section", source)
    start = _TextGrid(sections["start"], "start", source)
    goal = _TextGrid(sections["goal"], "goal", source)
    _compare_walls(start, goal, source)
    if not start.robots:
        raise InputError("no robot '@' in the [start] grid", source, start.header)
    for grid in (start, goal):
        if len(grid.robots) > 1:
            raise InputError(
                f"a second robot '@' in the [{grid.label}] grid", source, *grid.position(grid.robots[1])
            )
    shapes = _shapes(start, goal, source)
    cofs = _cofs(sections.get("cof", (0, [])), shapes, source)
    groups = _groups(sections.get("groups", (0, [])), shapes, source)
    contact = _text_contact(lines, source)
    pushes = _text_pushes(lines, source)
    movables = tuple(
        Movable(
            n,
            Shape(shapes[n], cofs.get(n), contact),
            start.cells[n][0],
            goal.cells[n][0] if n in goal.cells else None,
            groups.get(n),
        )
        for n in shapes
    )
    robot_goal = goal.robots[0] if goal.robots else None
    problem = Problem(
        name or Path(source).stem, start.walls, start.robots[0], robot_goal, movables, pushes=pushes
    )
    names = list(shapes)

    def locate(index: int | None, what: str) -> dict:
        grid = goal if what == "goal" else start
        if index is not None and names[index] not in grid.cells:
            grid = start
        line, col = grid.position(grid.robots[0] if index is None else grid.cells[names[index]][0])
        return {"line": line, "col": col}

    return validated(problem, source, locate)


def format_text(problem: Problem, source: str = "<output>") -> str:
    """``problem`` in the text format; :func:`parse_text` reads it back equal."""
    refuse(write_errors(problem) + name_errors(problem) + _text_errors(problem), "the text format", source)
    out = [f"; name: {problem.name}"] if problem.name else []
    if problem.contact != "cof":
        out.append(f"; contact: {problem.contact}")
    if problem.pushes != "single":
        out.append(f"; pushes: {problem.pushes}")
    for label, robot, anchors in (
        ("start", problem.robot_start, [m.start for m in problem.movables]),
        ("goal", problem.robot_goal, problem.goal_anchors),
    ):
        chars = wall_chars(problem)
        if robot is not None:
            chars[robot[0]][robot[1]] = "@"
        for m, anchor in zip(problem.movables, anchors, strict=True):
            if anchor is None:  # no goal: the movable is left out of [goal]
                continue
            for r, c in m.shape.footprint(anchor):
                chars[r][c] = m.name
        out += [f"[{label}]", *grid_rows(chars), ""]
    cofs = [(m.name, m.shape.cof) for m in problem.movables if m.shape.cof is not None]
    if cofs:
        out += ["[cof]", *(f"{n} {float(y)!r} {float(x)!r}" for n, (y, x) in cofs), ""]
    if problem.groups:
        out += [
            "[groups]",
            *(f"{g} {' '.join(problem.names[i] for i in ix)}" for g, ix in problem.groups.items()),
        ]
    return "\n".join(out).rstrip("\n") + "\n"


def _text_errors(problem: Problem) -> list[str]:
    """Why ``problem`` does not fit the text format (names, anchors, order)."""
    errors = []
    for m in problem.movables:
        if len(m.name) != 1 or m.name not in _NAME_CHARS:
            errors.append(f"movable name {m.name!r} is not one letter or digit")
        if m.shape.cells[0] != (0, 0) or list(m.shape.cells) != sorted(m.shape.cells):
            errors.append(
                f"movable {m.name!r}: cells {[list(c) for c in m.shape.cells]} do not start at [0, 0] "
                "and go in row-major order (the anchor must be the first cell)"
            )
    starts = [m.start for m in problem.movables]
    if starts != sorted(starts):
        errors.append("movables are not listed in row-major order of their start anchors")
    if len({m.shape.contact for m in problem.movables}) > 1:
        errors.append("its movables use different contact rules; the text format has one per problem")
    errors += [f"group name {g!r} is not one word" for g in problem.groups if not _WORD.fullmatch(g)]
    return errors


def _sections(lines: list[str], source: str) -> tuple[dict[str, Section], str | None]:
    """``{key: (header line, [(line number, text), ...])}`` and the name from ``; name:``."""
    sections: dict[str, Section] = {}
    name = None
    current = None
    for number, line in enumerate(lines, 1):
        if line.startswith(";"):
            found = _NAME_COMMENT.fullmatch(line)
            if found and name is None and found[1].strip():
                name = comment_name(found[1].strip(), line, source, number)
            continue
        stripped = line.strip()
        header = _HEADER.fullmatch(stripped)
        col = len(line) - len(line.lstrip()) + 1
        if header:
            current = header[1]
            if current not in ("start", "goal", "cof", "groups"):
                raise InputError(
                    f"unknown section [{current}]: expected [start], [goal], [cof] or [groups]",
                    source,
                    number,
                    col,
                )
            if current in sections:
                first = sections[current][0]
                raise InputError(
                    f"a second [{current}] section (the first is at line {first})", source, number, col
                )
            sections[current] = (number, [])
        elif not stripped:
            if current not in ("cof", "groups"):
                current = None
        elif current is None:
            raise InputError(
                "expected a section header [start], [goal], [cof] or [groups] (a blank line ends a grid)",
                source,
                number,
                col,
            )
        else:
            sections[current][1].append((number, line))
    return sections, name


class _TextGrid:
    """One parsed grid section: walls, robot cells and the cells of each movable, row-major."""

    def __init__(self, section: Section, label: str, source: str) -> None:
        self.header, self.rows = section
        self.label = label
        if not self.rows:
            raise InputError(f"the [{label}] grid is empty", source, self.header)
        width = max(len(text) for _, text in self.rows)
        self.walls = np.zeros((len(self.rows), width), dtype=bool)
        self.robots: list[Cell] = []
        self.cells: dict[str, list[Cell]] = {}
        for r, (number, text) in enumerate(self.rows):
            for c, ch in enumerate(text):
                if ch == "#":
                    self.walls[r, c] = True
                elif ch == "@":
                    self.robots.append((r, c))
                elif ch in _NAME_CHARS:
                    self.cells.setdefault(ch, []).append((r, c))
                elif ch not in " -":
                    raise InputError(
                        f"unexpected character {ch!r} in the [{label}] grid: expected '#', ' ', '-', '@', "
                        "a letter or a digit",
                        source,
                        number,
                        c + 1,
                    )

    def position(self, cell: Cell) -> tuple[int, int]:
        """``(line, col)`` of a grid cell, 1-based."""
        return (self.rows[cell[0]][0], cell[1] + 1)


def _compare_walls(start: _TextGrid, goal: _TextGrid, source: str) -> None:
    if start.walls.shape != goal.walls.shape:
        (h, w), (gh, gw) = start.walls.shape, goal.walls.shape
        raise InputError(f"the [goal] grid is {gh}x{gw} but the [start] grid is {h}x{w}", source, goal.header)
    diff = np.argwhere(start.walls != goal.walls)
    if len(diff):
        r, c = (int(v) for v in diff[0])
        here, there = ("a wall", "free") if goal.walls[r, c] else ("free", "a wall")
        raise InputError(
            f"this [goal] cell is {here} but the same [start] cell is {there}: the walls must match",
            source,
            *goal.position((r, c)),
        )


def _shapes(start: _TextGrid, goal: _TextGrid, source: str) -> dict[str, tuple[Cell, ...]]:
    """Each movable's offsets from its anchor, in the order of the anchors in ``[start]``."""
    shapes = {}
    for name, cells in start.cells.items():
        shapes[name] = _offsets(cells)
        if name in goal.cells and _offsets(goal.cells[name]) != shapes[name]:
            raise InputError(
                f"movable {name!r} has a different shape in the [goal] grid than in [start]",
                source,
                *goal.position(goal.cells[name][0]),
            )
    for name, cells in goal.cells.items():
        if name not in start.cells:
            raise InputError(
                f"movable {name!r} is missing from the [start] grid", source, *goal.position(cells[0])
            )
    return shapes


def _offsets(cells: list[Cell]) -> tuple[Cell, ...]:
    r0, c0 = cells[0]
    return tuple((r - r0, c - c0) for r, c in cells)


def _cofs(section: Section, shapes: dict, source: str) -> dict[str, tuple[float, float]]:
    """``{name: (y, x)}`` from the ``[cof]`` lines ``NAME y x``."""
    cofs: dict[str, tuple[float, float]] = {}
    for number, line in section[1]:
        tokens = [(m.start() + 1, m.group()) for m in re.finditer(r"\S+", line)]
        if len(tokens) != 3:
            col = tokens[3][0] if len(tokens) > 3 else len(line) + 1
            raise InputError("expected a [cof] line 'NAME y x'", source, number, col)
        (col, name), *coords = tokens
        if name not in shapes:
            known = ", ".join(shapes) or "none"
            raise InputError(f"unknown movable {name!r} in [cof] (movables: {known})", source, number, col)
        if name in cofs:
            raise InputError(f"a second COF for movable {name!r}", source, number, col)
        values = []
        for col, token in coords:
            try:
                value = float(token)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise InputError(f"expected a finite number, got {token!r}", source, number, col)
            values.append(value)
        why = cof_error(tuple(shapes[name]), (values[0], values[1]))
        if why is not None:
            raise InputError(why, source, number, coords[0][0])
        cofs[name] = (values[0], values[1])
    return cofs


def _groups(section: Section, shapes: dict, source: str) -> dict[str, str]:
    """``{movable name: group}`` from the ``[groups]`` lines ``GROUP NAME NAME ...``."""
    out: dict[str, str] = {}
    for number, line in section[1]:
        tokens = [(m.start() + 1, m.group()) for m in re.finditer(r"\S+", line)]
        if len(tokens) < 2:
            raise InputError("expected a [groups] line 'GROUP NAME NAME ...'", source, number, len(line) + 1)
        (_, group), *members = tokens
        for col, name in members:
            if name not in shapes:
                known = ", ".join(shapes) or "none"
                raise InputError(
                    f"unknown movable {name!r} in [groups] (movables: {known})", source, number, col
                )
            if name in out:
                raise InputError(f"movable {name!r} is in two groups", source, number, col)
            out[name] = group
    return out


def _text_contact(lines: list[str], source: str) -> ContactRule:
    """The contact rule of a ``; contact: RULE`` line (``cof`` when there is none)."""
    return _text_rule(lines, _CONTACT_COMMENT, CONTACT_RULES, source)


def _text_pushes(lines: list[str], source: str) -> PushRule:
    """The push rule of a ``; pushes: RULE`` line (``single`` when there is none)."""
    return _text_rule(lines, _PUSHES_COMMENT, PUSH_RULES, source)


def _text_rule(lines: list[str], comment: re.Pattern, rules: tuple[str, ...], source: str) -> Any:
    """The value of the first line matching ``comment``, one of ``rules`` (the first rule, the
    default, when no line matches); InputError at its line and column otherwise."""
    for number, line in enumerate(lines, 1):
        found = comment.fullmatch(line)
        if found:
            return rule(found[1].strip(), rules, source, {"line": number, "col": line.index(":") + 2})
    return rules[0]
