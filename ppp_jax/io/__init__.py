"""Problem and plan files: canonical JSON, a text format for people, Sokoban XSB, plan JSON.

A problem file's format comes from its extension (``.json``, ``.txt``/``.ppp``, ``.xsb``); every
malformed input raises :class:`~ppp_jax.errors.InputError` naming the file and the line and column
(text formats) or the field (JSON), and a file is written atomically, only after the problem was
checked to fit the format. One module per format (:mod:`.problem_json`, :mod:`.text`, :mod:`.xsb`,
:mod:`.plans`), the by-extension front door in :mod:`.problems` and their shared checks in
:mod:`.common`; the formats themselves are the contracts in docs/formats.md.
"""

from __future__ import annotations

# The names the single-module ``ppp_jax.io`` offered, the imported vocabulary included, so that
# ``from ppp_jax.io import X`` keeps working for every X it had.
from .. import jsonfields as jf
from ..errors import InputError
from ..files import PathLike, read_text, split_lines, write_text_atomic
from ..reference import anchor_distances
from ..vocab import CONTACT_RULES, INF, MOVE_LETTERS, PUSH_RULES, STATUSES, ContactRule, PushRule
from ..world import Cell, Movable, Problem, Shape, cof_error, problem_errors
from .common import Locate, Subject
from .plans import PLAN_STATUSES, load_plan, parse_plan, save_plan
from .problem_json import format_json, parse_json
from .problems import load_problem, load_problems, save_problem, save_problems
from .text import Section, format_text, parse_text
from .xsb import XSB_GROUP, format_xsb, parse_xsb

__all__ = [
    "CONTACT_RULES",
    "INF",
    "MOVE_LETTERS",
    "PLAN_STATUSES",
    "PUSH_RULES",
    "STATUSES",
    "XSB_GROUP",
    "Cell",
    "ContactRule",
    "InputError",
    "Locate",
    "Movable",
    "PathLike",
    "Problem",
    "PushRule",
    "Section",
    "Shape",
    "Subject",
    "anchor_distances",
    "cof_error",
    "format_json",
    "format_text",
    "format_xsb",
    "jf",
    "load_plan",
    "load_problem",
    "load_problems",
    "parse_json",
    "parse_plan",
    "parse_text",
    "parse_xsb",
    "problem_errors",
    "read_text",
    "save_plan",
    "save_problem",
    "save_problems",
    "split_lines",
    "write_text_atomic",
]
