"""Problem files by extension: ``.json``, ``.txt``/``.ppp`` or ``.xsb``, read and written whole."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ..errors import InputError
from ..files import PathLike, read_text, write_text_atomic
from ..world import Problem
from .problem_json import format_json, parse_json
from .text import format_text, parse_text
from .xsb import format_xsb, parse_xsb

_FORMATS = {".json": "json", ".txt": "text", ".ppp": "text", ".xsb": "xsb"}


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


def _kind(path: PathLike) -> str:
    suffix = Path(path).suffix.lower()
    if suffix not in _FORMATS:
        raise InputError(f"unknown file extension {suffix!r}: expected .json, .txt, .ppp or .xsb", str(path))
    return _FORMATS[suffix]
