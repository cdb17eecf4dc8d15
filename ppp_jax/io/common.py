"""What the problem formats share: the checks before a read is accepted or a write is begun, the
rule and name reads of header and comment lines, and drawing a grid as text rows."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from ..errors import InputError
from ..world import Problem, problem_errors

#: Where a problem error points: ``(movable index or None for the robot, "start" | "goal" | "name")``.
Subject = tuple[int | None, str]
Locate = Callable[[int | None, str], dict]


def validated(problem: Problem, source: str, locate: Locate) -> Problem:
    """``problem`` if :func:`problem_errors` finds nothing, else InputError at its first error."""
    errors = problem_errors(problem)
    if not errors:
        return problem
    subject = error_subject(problem, errors[0])
    where = locate(*subject) if subject else {}
    raise InputError(errors[0], source, **where)


def error_subject(problem: Problem, error: str) -> Subject | None:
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


def write_errors(problem: Problem) -> list[str]:
    """Why ``problem`` cannot be written in any format (empty when it can)."""
    errors = list(problem_errors(problem))
    for m in problem.movables:
        if not isinstance(m.name, str) or not m.name:
            errors.append(f"movable name {m.name!r} is not a non-empty string")
        if m.shape.cof is not None and not all(math.isfinite(v) for v in m.shape.cof):
            errors.append(f"movable {m.name!r} has a non-finite COF {list(m.shape.cof)}")
    return errors


def name_errors(problem: Problem) -> list[str]:
    """Why the problem's name cannot stand on a ``;`` comment line."""
    if "\n" in problem.name or "\r" in problem.name or problem.name != problem.name.strip():
        return [f"problem name {problem.name!r} has a line break or surrounding whitespace"]
    return []


def refuse(errors: list[str], what: str, source: str) -> None:
    """InputError when ``errors`` holds one: ``what`` (a format) cannot write the problem."""
    if errors:
        raise InputError(f"{what} cannot represent this problem: {errors[0]}", source)


def rule(value: Any, rules: tuple[str, ...], source: str, where: dict) -> Any:
    """``value`` if it is one of ``rules``, else InputError at ``where``."""
    if value not in rules:
        raise InputError(f"got {value!r}, expected one of {', '.join(rules)}", source, **where)
    return value


def comment_name(name: str, line: str, source: str, number: int) -> str:
    """``name``, read from comment ``line`` (line ``number``), unless a lone carriage return in it
    would make it a name no comment line can write back (InputError)."""
    if "\r" in name:
        raise InputError("the problem name holds a carriage return", source, number, line.index("\r") + 1)
    return name


def wall_chars(problem: Problem) -> list[list[str]]:
    """The grid as rows of characters: ``#`` walls, spaces elsewhere (the text formats draw on it)."""
    return [["#" if w else " " for w in row] for row in problem.walls]


def grid_rows(chars: list[list[str]]) -> list[str]:
    """Grid rows without trailing spaces; ``-`` keeps empty rows and the full width."""
    width = len(chars[0])
    rows = ["".join(row).rstrip(" ") or "-" for row in chars]
    if max(len(row) for row in rows) < width:
        rows[0] = rows[0].ljust(width, "-")
    return rows
