"""Plan files: a JSON object with ``status`` and LURD ``moves``, other fields kept as given."""

from __future__ import annotations

import json
from typing import Any

from .. import jsonfields as jf
from ..errors import InputError
from ..files import PathLike, read_text, write_text_atomic
from ..vocab import MOVE_LETTERS, STATUSES

#: The plan file's statuses, :data:`ppp_jax.vocab.STATUSES` (kept under its old name for readers).
PLAN_STATUSES = STATUSES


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
