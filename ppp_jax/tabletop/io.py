"""Scene and plan files of the tabletop world, with the conventions of :mod:`ppp_jax.io`.

The format comes from the extension: ``.json`` (by convention ``.scene.json``) the scene JSON,
``.txt`` (``.scene.txt``) the text format. Every malformed input raises
:class:`~ppp_jax.errors.InputError` naming the file and the line and column (text) or the field
(JSON); files are written atomically, and only once the scene was checked to fit the format.

**Scene JSON** extends the canonical problem JSON: ``name``, ``grid`` (equal-length rows, ``#``
wall, ``T`` table, any other character floor), ``robot`` ``{start}`` (a ``goal`` is ignored), plus
``objects`` (a list of ``{name, cell}``, the cell ``[row, col]`` on a table), ``target`` (an object's
name) and the optional ``reach`` (a positive integer, default 4). An object may name its location
slot instead of its cell: ``{name, slot}`` with ``slot`` like ``"table6_loc36"``
(:func:`~ppp_jax.tabletop.world.slot_names`; added in this version, so older files, which give
cells, read as before). Written scenes give cells and carry ``"movables": []``, so every scene file
also reads as a (movable-free) problem. Unknown keys are ignored.

**Text format.** Lines starting with ``;`` are comments; ``; name: NAME``, ``; target: X`` (required)
and ``; reach: N`` set the fields. One ``[scene]`` grid follows: ``#`` wall, ``T`` table, space,
``-`` or ``.`` floor, ``@`` the robot on a floor cell, and any other letter an object of that name
lying on a table cell. The cell under a letter is a table cell, so every four-connected group of
letters must touch a ``T`` (a letter drawn on the floor is an error at its line and column; a table
wholly covered by objects cannot be written in this format). Short rows are padded with floor; a
blank line ends the grid.

**Plans** are JSON objects (``format`` :data:`PLAN_FORMAT`) with ``status`` (one of
:data:`ppp_jax.vocab.STATUSES`; files written before that list was shared say ``failed`` where
they mean ``unsolvable``: :func:`load_plan` reads ``failed`` as ``unsolvable``), ``steps`` (each
``{action, args, kind}`` plus ``path`` for a move, ``object``, ``reach`` and ``slot`` for a pick or
a place), ``rounds`` (each round's task plan, how much of it ran and the error that ended it),
``bound``, ``slots`` (the location slot of each bound location reference), ``counts`` (the
counters of :meth:`~ppp_jax.tabletop.tamp.Retrieval.counts` and ``moves``) and ``timings``;
:func:`plan_steps` reads the steps back for the simulator.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import jsonfields as jf
from ..errors import InputError
from ..files import read_text, split_lines, write_text_atomic
from ..vocab import STATUSES

if TYPE_CHECKING:  # the task level (unified-planning) is imported where a plan is read or written
    from .tamp import Retrieval, Step
from .world import (
    DEFAULT_REACH,
    FLOOR,
    LETTERS,
    TABLE,
    VECTORS,
    WALL,
    Cell,
    Issue,
    Reach,
    Scene,
    TableObject,
    inside,
    kinds_from_rows,
    scene_issues,
    slot_names,
)

PathLike = str | Path
PLAN_FORMAT = "ppp-jax-tabletop-plan/1"
_FORMATS = {".json": "json", ".txt": "text"}
_GRID_CHARS = {"#": WALL, "T": TABLE, " ": FLOOR, "-": FLOOR, ".": FLOOR}
_FIELD = re.compile(r";\s*(name|target|reach):(.*)")
_KINDS = ("move", "pick", "place")
#: Statuses written by earlier versions, read as today's (``failed`` became ``unsolvable``).
LEGACY_STATUSES = {"failed": "unsolvable"}
#: A JSON list without nested lists or objects, which ``save_plan`` writes on one line.
_FLAT_LIST = re.compile(r"\[[^\[\]{}]*\]")


# ----------------------------------------------------------------------------- files


def load_scene(path: PathLike) -> Scene:
    """The scene in ``path`` (format from the extension)."""
    text, source = read_text(path), str(path)
    return parse_scene_json(text, source) if _kind(path) == "json" else parse_scene_text(text, source)


def save_scene(scene: Scene, path: PathLike) -> None:
    """Write ``scene`` to ``path`` atomically, in the format of its extension."""
    source = str(path)
    text = format_scene_json(scene, source) if _kind(path) == "json" else format_scene_text(scene, source)
    write_text_atomic(path, text)


def _kind(path: PathLike) -> str:
    suffix = Path(path).suffix.lower()
    if suffix not in _FORMATS:
        raise InputError(f"unknown scene extension {suffix!r}: expected .scene.json or .scene.txt", str(path))
    return _FORMATS[suffix]


def _validated(scene: Scene, source: str, locate: Callable[[Issue], dict]) -> Scene:
    """``scene`` if it is well formed, else InputError at its first issue (``locate(issue)`` says where)."""
    issues = scene_issues(scene)
    if issues:
        raise InputError(issues[0].message, source, **locate(issues[0]))
    return scene


def _refuse(scene: Scene, what: str, source: str, extra: list[str]) -> None:
    errors = [issue.message for issue in scene_issues(scene)] + extra
    if errors:
        raise InputError(f"{what} cannot represent this scene: {errors[0]}", source)


# ----------------------------------------------------------------------------- JSON


def parse_scene_json(text: str, source: str = "<input>") -> Scene:
    """The scene in scene-JSON ``text``."""
    obj = jf.decode(text, source, "a JSON object with name, grid, robot, objects and target")
    name = jf.string(jf.member(obj, "name", "", source), "name", source)
    kinds = _grid(jf.member(obj, "grid", "", source), source)
    robot = jf.json_object(jf.member(obj, "robot", "", source), "robot", source)
    start = jf.cell(jf.member(robot, "start", "robot.", source), "robot.start", source)
    items = jf.member(obj, "objects", "", source)
    if not isinstance(items, list):
        raise InputError("expected a list of {name, cell} objects", source, field="objects")
    slots = {name: cell for cell, name in slot_names(kinds).items()}
    objects = tuple(_table_object(item, f"objects[{i}]", source, slots) for i, item in enumerate(items))
    target = jf.string(jf.member(obj, "target", "", source), "target", source)
    reach = jf.integer(obj["reach"], "reach", source) if obj.get("reach") is not None else DEFAULT_REACH
    fields = {"robot": "robot.start", "target": "target", "reach": "reach"}

    def locate(issue: Issue) -> dict:
        if issue.index is not None:
            return {"field": f"objects[{issue.index}].{issue.about}"}
        return {"field": fields[issue.about]}

    return _validated(Scene(name, kinds, start, objects, target, reach), source, locate)


def format_scene_json(scene: Scene, source: str = "<output>") -> str:
    """Scene JSON of ``scene``: indented, one grid row and one object per line."""
    _refuse(scene, "scene JSON", source, [])
    body = scene.to_dict()
    lines = ["{", f'  "name": {json.dumps(body["name"])},', '  "grid": [']
    lines += [f"    {json.dumps(row)}," for row in body["grid"]]
    lines[-1] = lines[-1].rstrip(",")
    lines += ["  ],", f'  "robot": {json.dumps(body["robot"])},', '  "movables": [],', '  "objects": [']
    lines += [f"    {json.dumps(o)}," for o in body["objects"]]
    if body["objects"]:
        lines[-1] = lines[-1].rstrip(",")
    lines += ["  ],", f'  "target": {json.dumps(body["target"])},', f'  "reach": {body["reach"]}', "}"]
    return "\n".join(lines) + "\n"


def _grid(value: Any, source: str) -> np.ndarray:
    if not isinstance(value, list) or not value:
        raise InputError("expected a non-empty list of row strings", source, field="grid")
    rows = [jf.string(row, f"grid[{r}]", source) for r, row in enumerate(value)]
    if not rows[0]:
        raise InputError("expected a non-empty row string", source, field="grid[0]")
    for r, row in enumerate(rows):
        if len(row) != len(rows[0]):
            raise InputError(
                f"row has length {len(row)}, expected {len(rows[0])} like row 0", source, field=f"grid[{r}]"
            )
    return kinds_from_rows(rows)


def _table_object(value: Any, field: str, source: str, slots: dict[str, Cell]) -> TableObject:
    """An object entry, ``{name, cell}`` or ``{name, slot}`` (``slots``: slot name -> cell)."""
    obj = jf.json_object(value, field, source)
    name = jf.string(jf.member(obj, "name", f"{field}.", source), f"{field}.name", source, nonempty=True)
    if "cell" not in obj and "slot" in obj:
        slot = jf.string(obj["slot"], f"{field}.slot", source)
        if slot not in slots:
            raise InputError(
                f"no location slot {slot!r} on this grid (slots are table<k>_loc<j>, {len(slots)} in all)",
                source,
                field=f"{field}.slot",
            )
        return TableObject(name, slots[slot])
    return TableObject(name, jf.cell(jf.member(obj, "cell", f"{field}.", source), f"{field}.cell", source))


# ----------------------------------------------------------------------------- text


def parse_scene_text(text: str, source: str = "<input>") -> Scene:
    """The scene in text-format ``text`` (see the module docstring)."""
    fields: dict[str, tuple[str, int, int]] = {}
    header = None
    rows: list[tuple[int, str]] = []
    for number, line in enumerate(split_lines(text), 1):
        if line.startswith(";"):
            found = _FIELD.fullmatch(line)
            if found and found[1] not in fields:
                col = found.start(2) + len(found[2]) - len(found[2].lstrip()) + 1
                fields[found[1]] = (found[2].strip(), number, col)
            continue
        if header is None:
            if line.strip() == "[scene]":
                header = number
            elif line.strip():
                raise InputError(
                    "expected the [scene] header (comments start with ';')",
                    source,
                    number,
                    len(line) - len(line.lstrip()) + 1,
                )
        elif not line.strip():
            if rows:
                break
        else:
            rows.append((number, line))
    if header is None:
        raise InputError("missing the [scene] section", source)
    if not rows:
        raise InputError("the [scene] grid is empty", source, header)
    kinds, robots, objects = _text_grid(rows, source)
    if not robots:
        raise InputError("no robot '@' in the [scene] grid", source, header)
    if "target" not in fields or not fields["target"][0]:
        raise InputError("missing the '; target: NAME' line", source)
    reach = DEFAULT_REACH
    if "reach" in fields:
        value, line, col = fields["reach"]
        if not re.fullmatch(r"\d{1,9}", value):
            raise InputError(f"expected a positive integer reach, got {value!r}", source, line, col)
        reach = int(value)
    name = (
        fields["name"][0]
        if "name" in fields and fields["name"][0]
        else Path(source).stem.removesuffix(".scene")
    )
    positions = {o.name: pos for o, pos in objects}
    scene = Scene(name, kinds, robots[0][0], tuple(o for o, _ in objects), fields["target"][0], reach)

    def locate(issue: Issue) -> dict:
        if issue.about in fields:
            _, line, col = fields[issue.about]
        else:
            line, col = robots[0][1] if issue.index is None else positions[scene.objects[issue.index].name]
        return {"line": line, "col": col}

    return _validated(scene, source, locate)


def _text_grid(rows: list[tuple[int, str]], source: str):
    """Kinds, ``[(robot cell, (line, col))]`` and ``[(object, (line, col))]`` of a [scene] grid."""
    width = max(len(text) for _, text in rows)
    kinds = np.full((len(rows), width), FLOOR, dtype=np.int8)
    robots: list = []
    objects: list = []
    seen: dict[str, tuple[int, int]] = {}
    for r, (number, text) in enumerate(rows):
        for c, ch in enumerate(text):
            where = (number, c + 1)
            if ch in _GRID_CHARS:
                kinds[r, c] = _GRID_CHARS[ch]
            elif ch == "@":
                if robots:
                    raise InputError("a second robot '@' in the [scene] grid", source, *where)
                robots.append(((r, c), where))
            elif ch.isascii() and ch.isalpha():
                if ch in seen:
                    raise InputError(
                        f"object {ch!r} is drawn twice (first at line {seen[ch][0]}, col {seen[ch][1]})",
                        source,
                        *where,
                    )
                seen[ch] = where
                kinds[r, c] = TABLE
                objects.append((TableObject(ch, (r, c)), where))
            else:
                raise InputError(
                    f"unexpected character {ch!r} in the [scene] grid: expected '#', 'T', ' ', "
                    "'-', '.', '@' or an object letter",
                    source,
                    *where,
                )
    drawn = np.zeros(kinds.shape, dtype=bool)
    for o, _ in objects:
        drawn[o.cell] = True
    for o, where in objects:
        if not _touches_table(kinds, drawn, o.cell):
            raise InputError(
                f"object {o.name!r} is drawn on the floor: an object letter stands on a table "
                "cell, so its group of letters must touch a 'T'",
                source,
                *where,
            )
    return kinds, robots, objects


def _touches_table(kinds: np.ndarray, drawn: np.ndarray, start: Cell) -> bool:
    """Whether the four-connected group of object letters around ``start`` has a drawn ``T`` beside it."""
    seen, stack = {start}, [start]
    while stack:
        r, c = stack.pop()
        for dr, dc in VECTORS:
            nxt = (r + dr, c + dc)
            if not inside(kinds.shape, nxt) or nxt in seen:
                continue
            if drawn[nxt]:
                seen.add(nxt)
                stack.append(nxt)
            elif kinds[nxt] == TABLE:
                return True
    return False


def format_scene_text(scene: Scene, source: str = "<output>") -> str:
    """``scene`` in the text format; :func:`parse_scene_text` reads it back equal."""
    extra = [
        f"object name {o.name!r} is not one letter other than 'T'"
        for o in scene.objects
        if len(o.name) != 1 or o.name == "T"
    ]
    covered = _covered_tables(scene)
    if covered:
        extra.append(
            f"table {covered[0]} is wholly covered by objects (the text format draws no 'T' beside them)"
        )
    if "\n" in scene.name or "\r" in scene.name or scene.name != scene.name.strip():
        extra.append(f"scene name {scene.name!r} has a line break or surrounding whitespace")
    _refuse(scene, "the text format", source, extra)
    chars = [["#" if k == WALL else "T" if k == TABLE else " " for k in row] for row in scene.kinds]
    for o in scene.objects:
        chars[o.cell[0]][o.cell[1]] = o.name
    chars[scene.robot[0]][scene.robot[1]] = "@"
    rows = ["".join(row).rstrip(" ") or "-" for row in chars]
    if max(len(row) for row in rows) < scene.shape[1]:
        rows[0] = rows[0].ljust(scene.shape[1], "-")
    head = [f"; name: {scene.name}"] if scene.name else []
    head += [f"; target: {scene.target}", f"; reach: {scene.reach}", "[scene]"]
    return "\n".join(head + rows) + "\n"


def _covered_tables(scene: Scene) -> list[str]:
    """The tables (``table<k>``) every cell of which holds an object."""
    held = {o.cell for o in scene.objects}
    tables: dict[str, bool] = {}
    for cell, slot in scene.slots.items():
        table = slot.split("_")[0]
        tables[table] = tables.get(table, True) and cell in held
    return [t for t, full in tables.items() if full]


# ----------------------------------------------------------------------------- plans


def plan_dict(result: Retrieval, timings: dict[str, float] | None = None) -> dict:
    """The plan JSON object of a run of Algorithm 1."""
    return {
        "format": PLAN_FORMAT,
        "scene": result.scene.name,
        "scene_hash": result.scene.digest,
        "method": result.method,
        "planner": result.planner,
        "backend": result.backend,
        "seed": result.seed,
        "status": result.status,
        "reason": result.reason,
        "steps": [_step_dict(s, result.scene) for s in result.steps],
        "rounds": [
            {
                "plan": [str(a) for a in r.plan],
                "executed": r.executed,
                "error": None
                if r.error is None
                else {
                    "action": str(r.error.action),
                    "reason": r.error.reason,
                    "facts": [list(f) for f in r.error.facts],
                },
                "planner_s": round(r.planner_s, 6),
            }
            for r in result.rounds
        ],
        "bound": {ref: _value(v) for ref, v in result.bound.items()},
        "slots": {ref: result.scene.slots[v] for ref, v in result.bound.items() if v in result.scene.slots},
        "counts": {
            **{k: v for k, v in result.counts().items() if not k.endswith("_s")},
            "moves": result.moves,
        },
        "timings": {
            "planner_s": round(result.planner_s, 6),
            "motion_s": round(result.motion_s, 6),
            **(timings or {}),
        },
    }


def save_plan(plan: dict, path: PathLike) -> None:
    """Check ``plan`` and write it to ``path`` atomically as indented JSON."""
    plan_steps(plan, str(path))
    text = json.dumps(plan, indent=2, default=jf.plain)
    write_text_atomic(path, _FLAT_LIST.sub(_one_line, text) + "\n")


def _one_line(match: re.Match) -> str:
    """A flat JSON list that ``json.dumps(indent=2)`` spread over lines, on one line."""
    if "\n" not in match[0]:
        return match[0]
    return "[" + ", ".join(item.strip() for item in match[0][1:-1].split(",\n")) + "]"


def load_plan(path: PathLike) -> dict:
    """The plan object in the JSON file ``path``, checked; a legacy ``failed`` status reads as ``unsolvable``."""
    source = str(path)
    plan = jf.decode(read_text(path), source, "a JSON plan object with status and steps")
    plan_steps(plan, source)
    return {**plan, "status": LEGACY_STATUSES.get(plan["status"], plan["status"])}


def plan_steps(plan: dict, source: str = "<input>") -> list[Step]:
    """The executed steps of a plan object, for :func:`~ppp_jax.tabletop.simulate.replay`."""
    if plan.get("status") not in STATUSES and plan.get("status") not in LEGACY_STATUSES:
        raise InputError(
            f"got {plan.get('status')!r}, expected one of {', '.join(STATUSES)}", source, field="status"
        )
    items = plan.get("steps")
    if not isinstance(items, list):
        raise InputError("expected a list of steps", source, field="steps")
    return [_step(item, f"steps[{k}]", source) for k, item in enumerate(items)]


def _step_dict(step: Step, scene: Scene) -> dict:
    out: dict = {"action": step.action.name, "args": list(step.action.args), "kind": step.kind}
    if step.kind == "move":
        out["path"] = [list(c) for c in step.path]
    else:
        out["object"] = step.obj
        out["reach"] = step.reach.to_dict()  # type: ignore[union-attr]
        out["slot"] = scene.slots[step.reach.cell]  # type: ignore[union-attr]
    return out


def _value(value: object) -> object:
    if isinstance(value, Reach):
        return value.to_dict()
    if isinstance(value, tuple) and value and isinstance(value[0], tuple):
        return [list(c) for c in value]
    return list(value)  # type: ignore[call-overload]


def _step(value: Any, field: str, source: str) -> Step:
    obj = jf.json_object(value, field, source)
    name = jf.string(jf.member(obj, "action", f"{field}.", source), f"{field}.action", source)
    args = jf.member(obj, "args", f"{field}.", source)
    if not isinstance(args, list) or not all(isinstance(a, str) for a in args):
        raise InputError("expected a list of reference names", source, field=f"{field}.args")
    kind = jf.member(obj, "kind", f"{field}.", source)
    if kind not in _KINDS:
        raise InputError(f"got {kind!r}, expected one of {', '.join(_KINDS)}", source, field=f"{field}.kind")
    from .pddl import TaskAction  # unified-planning: only when a plan file is read
    from .tamp import Step

    action = TaskAction(name, tuple(args))
    if kind == "move":
        path = jf.member(obj, "path", f"{field}.", source)
        if not isinstance(path, list) or not path:
            raise InputError("expected a non-empty list of [row, col] cells", source, field=f"{field}.path")
        return Step(
            action, kind, path=tuple(jf.cell(c, f"{field}.path[{i}]", source) for i, c in enumerate(path))
        )
    name_ = jf.string(jf.member(obj, "object", f"{field}.", source), f"{field}.object", source, nonempty=True)
    reach = jf.json_object(jf.member(obj, "reach", f"{field}.", source), f"{field}.reach", source)
    letter = jf.member(reach, "direction", f"{field}.reach.", source)
    if letter not in LETTERS:
        raise InputError(
            f"got {letter!r}, expected one of {', '.join(LETTERS)}", source, field=f"{field}.reach.direction"
        )
    base = jf.cell(jf.member(reach, "base", f"{field}.reach.", source), f"{field}.reach.base", source)
    length = jf.integer(
        jf.member(reach, "length", f"{field}.reach.", source), f"{field}.reach.length", source
    )
    return Step(action, kind, obj=name_, reach=Reach(base, LETTERS.index(letter), length))
