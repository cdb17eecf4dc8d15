"""Typed reads of JSON fields: each returns the value or raises an InputError that names the field.

Shared by every world's file formats (problems, plans, tabletop scenes). ``source`` is the file
name; ``field`` the dotted path of the value (``movables[2].start``), so a mistake is reported as
``FILE: field movables[2].start: expected a [row, col] pair of integers``.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from .errors import InputError
from .vocab import Cell

#: Integers in files are 31-bit signed at most (the kernels' int32 arithmetic).
INT_LIMIT = 2**31

__all__ = [
    "INT_LIMIT",
    "cell",
    "decode",
    "integer",
    "json_object",
    "member",
    "number",
    "pair",
    "plain",
    "string",
]


def decode(text: str, source: str, expected: str) -> dict:
    """The JSON object in ``text``."""
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as err:
        raise InputError(f"invalid JSON: {err.msg}", source, err.lineno, err.colno) from None
    except (ValueError, RecursionError) as err:
        raise InputError(f"invalid JSON: {err}", source) from None
    if not isinstance(obj, dict):
        raise InputError(f"expected {expected}", source)
    return obj


def member(obj: dict, key: str, prefix: str, source: str) -> Any:
    if key not in obj:
        raise InputError("missing", source, field=prefix + key)
    return obj[key]


def json_object(value: Any, field: str, source: str) -> dict:
    if not isinstance(value, dict):
        raise InputError("expected a JSON object", source, field=field)
    return value


def string(value: Any, field: str, source: str, nonempty: bool = False) -> str:
    if not isinstance(value, str) or (nonempty and not value):
        raise InputError(f"expected a {'non-empty ' if nonempty else ''}string", source, field=field)
    return value


def integer(value: Any, field: str, source: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not -INT_LIMIT <= value < INT_LIMIT:
        raise InputError("expected an integer (31 bits at most)", source, field=field)
    return value


def pair(value: Any, field: str, source: str, what: str) -> list:
    if not isinstance(value, list) or len(value) != 2:
        raise InputError(f"expected {what}", source, field=field)
    return value


def cell(value: Any, field: str, source: str) -> Cell:
    row, col = pair(value, field, source, "a [row, col] pair of integers")
    return (integer(row, f"{field}[0]", source), integer(col, f"{field}[1]", source))


def number(value: Any, field: str, source: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError("expected a finite number", source, field=field)
    return float(value)


def plain(value: Any) -> Any:
    """JSON form of NumPy scalars and arrays (``json.dumps`` default hook)."""
    if isinstance(value, np.generic | np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serializable")
