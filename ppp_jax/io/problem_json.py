"""Canonical problem JSON (:meth:`~ppp_jax.world.Problem.to_dict`); the format is in docs/formats.md."""

from __future__ import annotations

import json
import re
from typing import Any

import numpy as np

from .. import jsonfields as jf
from ..errors import InputError
from ..vocab import CONTACT_RULES, PUSH_RULES, ContactRule
from ..world import Movable, Problem, Shape, cof_error
from .common import refuse, rule, validated, write_errors

#: A two-number list, and a list of such lists, that ``json.dumps(indent=2)`` spread over lines
#: (a JSON string holds no raw newline, so these only match structure).
_PAIR = re.compile(r"\[\n\s*(-?[\d.eE+-]+),\n\s*(-?[\d.eE+-]+)\n\s*\]")
_PAIRS = re.compile(r"\[\n\s*(\[[^\[\]\n]*\](?:,\n\s*\[[^\[\]\n]*\])*)\n\s*\]")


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
    pushes = rule(obj.get("pushes", "single"), PUSH_RULES, source, {"field": "pushes"})
    problem = Problem(name, walls, robot_start, robot_goal, movables, pushes=pushes)

    def locate(index: int | None, what: str) -> dict:
        return {"field": f"robot.{what}" if index is None else f"movables[{index}].{what}"}

    return validated(problem, source, locate)


def format_json(problem: Problem, source: str = "<output>") -> str:
    """Canonical JSON of ``problem``: indented, one grid row per line, compact cell pairs."""
    refuse(write_errors(problem), "JSON", source)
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
    return rule(value, CONTACT_RULES, source, where)
