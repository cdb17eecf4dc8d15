"""Problem and plan files: canonical JSON, a text format for people, Sokoban XSB, plan JSON.

The format of a problem file comes from its extension: ``.json`` canonical JSON, ``.txt`` or
``.ppp`` the text format, ``.xsb`` Sokoban. Every malformed input raises
:class:`~ppp_jax.errors.InputError` naming the file and the line and column (text formats) or the
field (JSON). Files are written atomically, and only after the problem was checked to fit the format.

**Canonical JSON** is :meth:`Problem.to_dict`: ``name``, ``grid`` (equal-length rows, ``#`` wall,
any other character free), ``robot`` ``{start, goal}`` (goal may be null or left out) and
``movables``, each ``{name, cells, start, goal, cof}`` (cof ``[y, x]`` in local continuous
coordinates, or null/left out for the mean of the cell centres). Unknown keys are ignored. Beyond
the paper: a movable's ``goal`` may be null (it may be pushed anywhere and end anywhere), a movable
may name a ``group`` (movables of one group and shape are interchangeable: any member on any of the
group's goals), ``"contact": "any"`` at the top level gives every movable Sokoban's contact rule
(any face cell may be pushed) instead of the COF rule, and ``"pushes": "chain"`` at the top level
lets a pushed movable push the movables it runs into (``"single"``, the default, is SP^1).

**Text format.** Lines starting with ``;`` are comments; ``; name: NAME`` names the problem (else
the file's stem). Sections ``[start]``, ``[goal]`` and the optional ``[cof]`` come in any order,
each once. A grid has ``#`` walls, space or ``-`` free cells, ``@`` the robot (optional in
``[goal]``: the robot's goal) and letters or digits: the cells of the movable of that name, drawn
with the same shape in both grids. Short rows are padded with free cells on the right. A blank
line ends a grid, so draw an all-free row with ``-``. A movable's anchor is its first cell in
row-major order, and movables are listed in the order of their anchors in ``[start]``. ``[cof]``
holds lines ``NAME y x``. A movable drawn in ``[start]`` but not in ``[goal]`` has no goal; the
optional ``[groups]`` section holds lines ``GROUP NAME NAME ...`` (interchangeable movables); a
``; contact: any`` line selects Sokoban's contact rule and a ``; pushes: chain`` line chain pushes.

**Sokoban XSB.** ``#`` wall, ``@`` robot, ``+`` robot on a goal, ``$`` box, ``*`` box on a goal,
``.`` goal, space, ``-`` or ``_`` floor; levels are separated by blank or ``;`` lines. A level is
named by the text of a ``;`` line directly after its rows, else directly before them, else
``<stem>-<k>``. Boxes are named in row-major order ``A``-``Z``, ``a``-``z``, ``0``-``9`` (at most
62). Goal assignment: a box drawn on a goal (``*``) keeps that goal; the other boxes get the other
goals by a minimum-cost assignment (``scipy.optimize.linear_sum_assignment``, whose tie-break is
deterministic) where the cost of box *i* to goal *j* is the least number of pushes
(:func:`ppp_jax.reference.anchor_distances` on the walls, robot anywhere) that bring *i* onto
*j*; an impossible pair costs more than all possible pairs together. The boxes form one group
(``boxes``): a level is solved with any box on any goal, as in Sokoban; the assignment is the goal
the planners that need one (LPLAN, ELPLAN) aim at. The robot has no goal.
Writing XSB keeps the squares but not the box names nor their pairing with goals.

**Plans** are JSON objects with ``status`` (one of :data:`PLAN_STATUSES`) and ``moves`` (only
``udlrUDLR``); any other field is kept as given.
"""

from __future__ import annotations

import json
import math
import os
import re
import string
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from . import jsonfields as jf
from .errors import InputError
from .files import read_text, split_lines, write_text_atomic
from .reference import anchor_distances
from .vocab import CONTACT_RULES, INF, MOVE_LETTERS, PUSH_RULES, STATUSES, ContactRule, PushRule
from .world import Cell, Movable, Problem, Shape, cof_error, problem_errors

PathLike = str | os.PathLike
#: Where a problem error points: ``(movable index or None for the robot, "start" | "goal" | "name")``.
Subject = tuple[int | None, str]
Locate = Callable[[int | None, str], dict]
#: A text-format section: ``(header line, [(line number, text), ...])``.
Section = tuple[int, list[tuple[int, str]]]

#: The plan file's statuses, :data:`ppp_jax.vocab.STATUSES` (kept under its old name for readers).
PLAN_STATUSES = STATUSES

_FORMATS = {".json": "json", ".txt": "text", ".ppp": "text", ".xsb": "xsb"}
_NAME_CHARS = string.ascii_letters + string.digits
_BOX_NAMES = string.ascii_uppercase + string.ascii_lowercase + string.digits
#: The group of an XSB level's boxes: in Sokoban any box may end on any goal.
XSB_GROUP = "boxes"
_XSB_CHARS = "#@+$*. -_"
_HEADER = re.compile(r"\[(\w*)\]")
_NAME_COMMENT = re.compile(r";\s*name:(.*)")
_CONTACT_COMMENT = re.compile(r";\s*contact:(.*)")
_PUSHES_COMMENT = re.compile(r";\s*pushes:(.*)")
_WORD = re.compile(r"[^\s;]+")
#: A two-number list, and a list of such lists, that ``json.dumps(indent=2)`` spread over lines
#: (a JSON string holds no raw newline, so these only match structure).
_PAIR = re.compile(r"\[\n\s*(-?[\d.eE+-]+),\n\s*(-?[\d.eE+-]+)\n\s*\]")
_PAIRS = re.compile(r"\[\n\s*(\[[^\[\]\n]*\](?:,\n\s*\[[^\[\]\n]*\])*)\n\s*\]")


# ----------------------------------------------------------------------------- files


def load_problems(path: PathLike) -> list[Problem]:
    """Every problem in ``path``: all levels of an XSB file, else a one-element list."""
    kind, source = _kind(path), str(path)
    text = read_text(path)
    if kind == "xsb":
        return parse_xsb(text, source)
    return [parse_json(text, source) if kind == "json" else parse_text(text, source)]


def load_problem(path: PathLike, level: int | None = None) -> Problem:
    """The problem in ``path``; ``level`` (1-based) picks one level of a file that holds several."""
    problems = load_problems(path)
    count = len(problems)
    if level is None:
        if count > 1:
            raise InputError(f"the file holds {count} levels: pick one with --level 1..{count}", str(path))
        return problems[0]
    if not 1 <= level <= count:
        raise InputError(f"there is no level {level}: the file holds {count} (1..{count})", str(path))
    return problems[level - 1]


def save_problem(problem: Problem, path: PathLike) -> None:
    """Write ``problem`` to ``path`` atomically, in the format of its extension."""
    save_problems([problem], path)


def save_problems(problems: Sequence[Problem], path: PathLike) -> None:
    """Write ``problems`` to ``path`` atomically; only XSB holds more than one."""
    kind, source = _kind(path), str(path)
    if kind == "xsb":
        text = format_xsb(problems, source)
    elif len(problems) != 1:
        raise InputError(
            f"a {Path(path).suffix} file holds one problem, not {len(problems)}: use .xsb", source
        )
    elif kind == "json":
        text = format_json(problems[0], source)
    else:
        text = format_text(problems[0], source)
    write_text_atomic(path, text)


def load_plan(path: PathLike) -> dict:
    """The plan object in the JSON file ``path``."""
    return parse_plan(read_text(path), str(path))


def save_plan(plan: dict, path: PathLike) -> None:
    """Check ``plan`` and write it to ``path`` atomically as indented JSON."""
    source = str(path)
    _check_plan(plan, source)
    try:
        text = json.dumps(plan, indent=2, default=jf.plain) + "\n"
    except (TypeError, ValueError) as err:
        raise InputError(f"the plan cannot be written as JSON: {err}", source) from None
    write_text_atomic(path, text)


def _kind(path: PathLike) -> str:
    suffix = Path(path).suffix.lower()
    if suffix not in _FORMATS:
        raise InputError(f"unknown file extension {suffix!r}: expected .json, .txt, .ppp or .xsb", str(path))
    return _FORMATS[suffix]


# ----------------------------------------------------------------------------- checks


def _validated(problem: Problem, source: str, locate: Locate) -> Problem:
    """``problem`` if :func:`problem_errors` finds nothing, else InputError at its first error."""
    errors = problem_errors(problem)
    if not errors:
        return problem
    subject = _subject(problem, errors[0])
    where = locate(*subject) if subject else {}
    raise InputError(errors[0], source, **where)


def _subject(problem: Problem, error: str) -> Subject | None:
    """Which entry of ``problem`` the :func:`problem_errors` message ``error`` is about."""
    for what in ("start", "goal"):
        if error.startswith(f"robot {what}"):
            return (None, what)
    names = problem.names
    if error.startswith("two movables share a name"):
        return next((i, "name") for i, n in enumerate(names) if n in names[:i])
    for i in reversed(range(len(names))):
        quoted = repr(names[i])
        for what in ("start", "goal"):
            if error.startswith(f"movable {quoted} at its {what}") or (
                f" and {quoted} overlap" in error and error.endswith(f"in the {what}")
            ):
                return (i, what)
    return None


def _write_errors(problem: Problem) -> list[str]:
    """Why ``problem`` cannot be written in any format (empty when it can)."""
    errors = list(problem_errors(problem))
    for m in problem.movables:
        if not isinstance(m.name, str) or not m.name:
            errors.append(f"movable name {m.name!r} is not a non-empty string")
        if m.shape.cof is not None and not all(math.isfinite(v) for v in m.shape.cof):
            errors.append(f"movable {m.name!r} has a non-finite COF {list(m.shape.cof)}")
    return errors


def _name_errors(problem: Problem) -> list[str]:
    """Why the problem's name cannot stand on a ``;`` comment line."""
    if "\n" in problem.name or "\r" in problem.name or problem.name != problem.name.strip():
        return [f"problem name {problem.name!r} has a line break or surrounding whitespace"]
    return []


def _refuse(errors: list[str], what: str, source: str) -> None:
    if errors:
        raise InputError(f"{what} cannot represent this problem: {errors[0]}", source)


# ----------------------------------------------------------------------------- JSON


def parse_json(text: str, source: str = "<input>") -> Problem:
    """The problem in canonical JSON ``text``."""
    obj = jf.decode(text, source, "a JSON object with name, grid, robot and movables")
    name = jf.string(jf.member(obj, "name", "", source), "name", source)
    walls = _grid(jf.member(obj, "grid", "", source), source)
    robot = jf.json_object(jf.member(obj, "robot", "", source), "robot", source)
    robot_start = jf.cell(jf.member(robot, "start", "robot.", source), "robot.start", source)
    goal = robot.get("goal")
    robot_goal = None if goal is None else jf.cell(goal, "robot.goal", source)
    items = jf.member(obj, "movables", "", source)
    if not isinstance(items, list):
        raise InputError("expected a list of movables", source, field="movables")
    contact = _contact(obj.get("contact", "cof"), source, {"field": "contact"})
    movables = tuple(_movable(item, f"movables[{i}]", source, contact) for i, item in enumerate(items))
    pushes = _rule(obj.get("pushes", "single"), PUSH_RULES, source, {"field": "pushes"})
    problem = Problem(name, walls, robot_start, robot_goal, movables, pushes=pushes)

    def locate(index: int | None, what: str) -> dict:
        return {"field": f"robot.{what}" if index is None else f"movables[{index}].{what}"}

    return _validated(problem, source, locate)


def format_json(problem: Problem, source: str = "<output>") -> str:
    """Canonical JSON of ``problem``: indented, one grid row per line, compact cell pairs."""
    _refuse(_write_errors(problem), "JSON", source)
    text = json.dumps(problem.to_dict(), indent=2)
    text = _PAIR.sub(r"[\1, \2]", text)
    return _PAIRS.sub(lambda m: "[" + re.sub(r",\n\s*", ", ", m[1]) + "]", text) + "\n"


def _grid(value: Any, source: str) -> np.ndarray:
    if not isinstance(value, list) or not value:
        raise InputError("expected a non-empty list of row strings", source, field="grid")
    rows = [jf.string(row, f"grid[{r}]", source) for r, row in enumerate(value)]
    width = len(rows[0])
    if width == 0:
        raise InputError("expected a non-empty row string", source, field="grid[0]")
    for r, row in enumerate(rows):
        if len(row) != width:
            raise InputError(
                f"row has length {len(row)}, expected {width} like row 0", source, field=f"grid[{r}]"
            )
    return np.array([[ch == "#" for ch in row] for row in rows], dtype=bool)


def _movable(value: Any, field: str, source: str, contact: ContactRule = "cof") -> Movable:
    obj = jf.json_object(value, field, source)
    name = jf.string(jf.member(obj, "name", f"{field}.", source), f"{field}.name", source, nonempty=True)
    raw = jf.member(obj, "cells", f"{field}.", source)
    if not isinstance(raw, list) or not raw:
        raise InputError("expected a non-empty list of [dr, dc] offsets", source, field=f"{field}.cells")
    cells = tuple(jf.cell(c, f"{field}.cells[{k}]", source) for k, c in enumerate(raw))
    for k, c in enumerate(cells):
        if c in cells[:k]:
            raise InputError(f"offset {list(c)} is listed twice", source, field=f"{field}.cells[{k}]")
    start = jf.cell(jf.member(obj, "start", f"{field}.", source), f"{field}.start", source)
    raw_goal = jf.member(obj, "goal", f"{field}.", source)
    goal = None if raw_goal is None else jf.cell(raw_goal, f"{field}.goal", source)
    cof = obj.get("cof")
    if cof is not None:
        y, x = jf.pair(cof, f"{field}.cof", source, "a [y, x] pair of numbers or null")
        cof = (jf.number(y, f"{field}.cof[0]", source), jf.number(x, f"{field}.cof[1]", source))
        why = cof_error(cells, cof)
        if why is not None:
            raise InputError(why, source, field=f"{field}.cof")
    group = obj.get("group")
    if group is not None:
        group = jf.string(group, f"{field}.group", source, nonempty=True)
    return Movable(name, Shape(cells, cof, contact), start, goal, group)


def _contact(value: Any, source: str, where: dict) -> ContactRule:
    """A contact rule (:data:`~ppp_jax.vocab.CONTACT_RULES`), or InputError at ``where``."""
    return _rule(value, CONTACT_RULES, source, where)


def _rule(value: Any, rules: tuple[str, ...], source: str, where: dict) -> Any:
    """``value`` if it is one of ``rules``, else InputError at ``where``."""
    if value not in rules:
        raise InputError(f"got {value!r}, expected one of {', '.join(rules)}", source, **where)
    return value


# ----------------------------------------------------------------------------- text format


def parse_text(text: str, source: str = "<input>") -> Problem:
    """The problem in text-format ``text`` (see the module docstring)."""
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

    return _validated(problem, source, locate)


def format_text(problem: Problem, source: str = "<output>") -> str:
    """``problem`` in the text format; :func:`parse_text` reads it back equal."""
    _refuse(_write_errors(problem) + _name_errors(problem) + _text_errors(problem), "the text format", source)
    out = [f"; name: {problem.name}"] if problem.name else []
    if problem.contact != "cof":
        out.append(f"; contact: {problem.contact}")
    if problem.pushes != "single":
        out.append(f"; pushes: {problem.pushes}")
    for label, robot, anchors in (
        ("start", problem.robot_start, [m.start for m in problem.movables]),
        ("goal", problem.robot_goal, problem.goal_anchors),
    ):
        chars = _blank(problem)
        if robot is not None:
            chars[robot[0]][robot[1]] = "@"
        for m, anchor in zip(problem.movables, anchors, strict=True):
            if anchor is None:  # no goal: the movable is left out of [goal]
                continue
            for r, c in m.shape.footprint(anchor):
                chars[r][c] = m.name
        out += [f"[{label}]", *_render(chars), ""]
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
                name = _comment_name(found[1].strip(), line, source, number)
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
            return _rule(found[1].strip(), rules, source, {"line": number, "col": line.index(":") + 2})
    return rules[0]


def _blank(problem: Problem) -> list[list[str]]:
    return [["#" if w else " " for w in row] for row in problem.walls]


def _render(chars: list[list[str]]) -> list[str]:
    """Grid rows without trailing spaces; ``-`` keeps empty rows and the full width."""
    width = len(chars[0])
    rows = ["".join(row).rstrip(" ") or "-" for row in chars]
    if max(len(row) for row in rows) < width:
        rows[0] = rows[0].ljust(width, "-")
    return rows


# ----------------------------------------------------------------------------- XSB


def parse_xsb(text: str, source: str = "<input>") -> list[Problem]:
    """Every level of the Sokoban XSB ``text`` (see the module docstring for names and goals)."""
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
        _refuse(_write_errors(problem) + _name_errors(problem) + _xsb_errors(problem), where, source)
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
    chars = _blank(problem)
    goals = {g for g in problem.goal_anchors if g is not None}
    for r, c in goals:
        chars[r][c] = "."
    for m in problem.movables:
        chars[m.start[0]][m.start[1]] = "*" if m.start in goals else "$"
    r, c = problem.robot_start
    chars[r][c] = "+" if (r, c) in goals else "@"
    rows = _render(chars)
    if problem.name:
        rows.append(f"; {problem.name}")
    return "\n".join(rows) + "\n"


def _level_name(lines: list[str], first: int, last: int, source: str) -> str | None:
    """Text of the ``;`` line directly after the level's rows, else directly before them."""
    for i in (last + 1, first - 1):
        if 0 <= i < len(lines) and lines[i].startswith(";") and lines[i][1:].strip():
            return _comment_name(lines[i][1:].strip(), lines[i], source, i + 1)
    return None


def _comment_name(name: str, line: str, source: str, number: int) -> str:
    """``name``, read from comment ``line`` (line ``number``), unless a lone carriage return in it
    would make it a name no comment line can write back (InputError)."""
    if "\r" in name:
        raise InputError("the problem name holds a carriage return", source, number, line.index("\r") + 1)
    return name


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
    return _validated(problem, source, lambda index, what: {"line": line})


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


# ----------------------------------------------------------------------------- plans


def parse_plan(text: str, source: str = "<input>") -> dict:
    """The plan object in JSON ``text``, checked and otherwise kept as given."""
    plan = jf.decode(text, source, "a JSON plan object with status and moves")
    _check_plan(plan, source)
    return plan


def _check_plan(plan: Any, source: str) -> None:
    if not isinstance(plan, dict):
        raise InputError("expected a plan object with status and moves", source)
    statuses = ", ".join(PLAN_STATUSES)
    if "status" not in plan:
        raise InputError(f"missing: expected one of {statuses}", source, field="status")
    if not isinstance(plan["status"], str) or plan["status"] not in PLAN_STATUSES:
        raise InputError(f"got {plan['status']!r}, expected one of {statuses}", source, field="status")
    moves = plan.get("moves")
    if not isinstance(moves, str):
        problem = "missing" if "moves" not in plan else f"got {type(moves).__name__}"
        raise InputError(f"{problem}: expected a string of {MOVE_LETTERS}", source, field="moves")
    if not isinstance(plan.get("problem_hash", ""), str | None):
        raise InputError("expected the problem's digest string or null", source, field="problem_hash")
    bad = next((k for k, ch in enumerate(moves) if ch not in MOVE_LETTERS), None)
    if bad is not None:
        raise InputError(
            f"move {bad + 1} is {moves[bad]!r}: expected only {MOVE_LETTERS}", source, field="moves"
        )
