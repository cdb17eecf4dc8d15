"""Every planner option, written once: :class:`PlannerOptions` (its default, its check, its CLI flag
and help, whether it is a sweep key).

The planners' front door (:func:`~ppp_jax.planners.run.plan_problem`), the ``ppp-jax plan`` flags
(:func:`add_arguments`, :meth:`PlannerOptions.from_args`) and the Hydra planner schema
(:func:`planner_schema`: the planner's name and the sweep options) are all read off the fields
below. :meth:`PlannerOptions.checked` is the one check, with the rules and messages of
:mod:`ppp_jax.configs` (``--eps: must be a number >= 0, got -1.0``), naming the flag or, for a
sweep, the config key (``planner.eps``).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields
from typing import Any, Literal, get_args, get_origin, get_type_hints

import numpy as np

from .. import configs
from ..errors import InputError
from ..queries import MAX_COST, Costs
from ..vocab import CONTACTS_MODES, SELECT_MODES, ContactsMode, SelectMode
from .assignment import DEFAULT_ASSIGNMENTS
from .elplan import DEFAULT_EPS, DEFAULT_SELECT
from .elplan_k import DEFAULT_BUDGET, DEFAULT_K, Bounds
from .exact import DEFAULT_STATE_BUDGET
from .lplan import DEFAULT_CONTACTS, DEFAULT_DEAD_ENDS, DEFAULT_LEARN, SearchOptions
from .sequential import DEFAULT_NODE_BUDGET, DEFAULT_TIME_BUDGET, Budget

#: The planner a call, a ``ppp-jax plan`` and a sweep use when none is named.
DEFAULT_PLANNER = "elplan"
#: The least time budget accepted (seconds): the CLI's and the sweep's rule, the library's too
#: since issue 25 (before, any positive number).
MIN_TIME_BUDGET = 1e-3
#: How :meth:`PlannerOptions.checked` names a bad value: by its CLI flag (``--eps``; an option
#: without one by its name) or by its sweep config key (``planner.eps``).
Keys = Literal["flag", "config"]


@dataclass(frozen=True)
class Integer:
    """An int in ``lo..hi`` (:func:`ppp_jax.configs.int_in`)."""

    lo: int
    hi: int | None = None

    def check(self, value: object, key: str) -> int:
        return configs.int_in(value, key, self.lo, self.hi)

    def argparse(self) -> dict[str, Any]:
        return {"type": int}


@dataclass(frozen=True)
class CallLimit:
    """Plan()'s call limit: None (n**3) or an int >= 1 (:func:`ppp_jax.configs.limit`)."""

    def check(self, value: object, key: str) -> int | None:
        return configs.limit(value, key)

    def argparse(self) -> dict[str, Any]:
        return {"type": int}


@dataclass(frozen=True)
class Number:
    """A finite float >= ``lo`` (:func:`ppp_jax.configs.float_in`); None too when ``optional``."""

    lo: float
    optional: bool = False

    def check(self, value: object, key: str) -> float | None:
        if value is None and self.optional:
            return None
        return configs.float_in(value, key, self.lo)

    def argparse(self) -> dict[str, Any]:
        return {"type": float}


@dataclass(frozen=True)
class Choice:
    """One of ``choices`` (:func:`ppp_jax.configs.one_of`)."""

    choices: tuple[str, ...]

    def check(self, value: object, key: str) -> str:
        return configs.one_of(value, key, self.choices)

    def argparse(self) -> dict[str, Any]:
        return {"choices": self.choices}


@dataclass(frozen=True)
class Switch:
    """True or False; on the CLI a flag that turns it on, or on and off (``--x/--no-x``) when
    ``negatable``."""

    negatable: bool = False

    def check(self, value: object, key: str) -> bool:
        if isinstance(value, bool | np.bool_):
            return bool(value)
        raise InputError(f"must be true or false, got {value!r}", key)

    def argparse(self) -> dict[str, Any]:
        return {"action": argparse.BooleanOptionalAction if self.negatable else "store_true"}


Rule = Integer | CallLimit | Number | Choice | Switch


@dataclass(frozen=True)
class Option:
    """What a field of :class:`PlannerOptions` is besides its default."""

    rule: Rule
    help: str | None  # None: no CLI flag
    sweep: bool  # a key of the Hydra planner config (conf/planner/*.yaml, ``planner.NAME=...``)
    metavar: str | None = None


def option(default: Any, rule: Rule, help: str | None, *, sweep: bool = True, metavar: str | None = None):
    """A :class:`PlannerOptions` field: its default and its :class:`Option` (``{default}`` in
    ``help`` reads the default)."""
    text = None if help is None else help.format(default=default)
    return field(default=default, metadata={"option": Option(rule, text, sweep, metavar)})


@dataclass(frozen=True)
class PlannerOptions:
    """Every option of every planner (each planner reads the ones it has). The field order is the
    sweep schema's (:func:`planner_schema`)."""

    limit: int | None = option(None, CallLimit(), "Plan() call limit (default n**3)")
    null_graph: bool = option(
        False,
        Switch(),
        "search without the precedence graph (every movable allowed at every level)",
        sweep=False,  # a sweep's mode (graph / null), not a planner setting
    )
    eps: float = option(
        DEFAULT_EPS,
        Number(0),
        "ELPLAN's perturbation radius in cells, Euclidean on anchors (default {default:g})",
    )
    state_budget: int = option(
        DEFAULT_STATE_BUDGET,
        Integer(1),
        "the exact planner refuses problems with more estimated states (default {default})",
        sweep=False,  # a sweep's exact labels have their own: experiment.exact_budget
    )
    transit_cost: int = option(
        Costs().transit, Integer(1, MAX_COST), f"cost of a transit step, 1..{MAX_COST} (default {{default}})"
    )
    push_cost: int = option(
        Costs().push, Integer(1, MAX_COST), f"cost of a pushing step, 1..{MAX_COST} (default {{default}})"
    )
    contacts: ContactsMode = option(
        DEFAULT_CONTACTS,
        Choice(CONTACTS_MODES),
        "Plan()'s contacts (default {default}): components: one recursion per "
        "free-space component; all: every reachable contact; literal: the paper's pseudo-code",
    )
    dead_ends: bool = option(
        DEFAULT_DEAD_ENDS,
        Switch(negatable=True),
        "memoize Plan() nodes whose subtree failed (beyond the paper)",
    )
    learn: bool = option(
        DEFAULT_LEARN,
        Switch(negatable=True),
        "lplan/elplan/elplan-k: learn ordering constraints from Plan()'s failures, with restarts "
        "and proofs that no linear plan exists (beyond the paper; auto always learns)",
    )
    #: no CLI flag (a study's setting: experiment=paper_sensitivity)
    select: SelectMode = option(DEFAULT_SELECT, Choice(SELECT_MODES), None)
    assignments: int = option(
        DEFAULT_ASSIGNMENTS,
        Integer(1),
        "lplan/elplan on interchangeable movables: goal assignments tried, in order of the "
        "assignment bound (default {default})",
        sweep=False,
    )
    anytime: bool = option(
        False,
        Switch(),
        "sequential/auto: after a plan, search on for cheaper ones within the budgets and return "
        "the cheapest (with a lower bound on the cost)",
        sweep=False,
    )
    corral: bool = option(
        True,
        Switch(negatable=True),
        "sequential/auto: prune states with a dead corral, a region the robot cannot reach whose "
        "boxes cannot all reach goals (single pushes, one-cell movables; sound)",
        sweep=False,
    )
    k: int = option(
        DEFAULT_K, Integer(1), "elplan-k: how many times one movable may be perturbed (default {default})"
    )
    perturbation_budget: int = option(
        DEFAULT_BUDGET,
        Integer(1),
        "elplan-k: perturbation nodes searched before giving up (default {default})",
    )
    node_budget: int = option(
        DEFAULT_NODE_BUDGET,
        Integer(1),
        "sequential/auto: composite states expanded before giving up (default {default})",
    )
    #: None: the planner's default (:func:`~ppp_jax.planners.run.time_limit`)
    time_budget: float | None = option(
        None,
        Number(MIN_TIME_BUDGET, optional=True),
        f"wall seconds before any planner gives up with status limit (default: {DEFAULT_TIME_BUDGET:g} "
        "for sequential and auto, none for the others)",
        metavar="SECONDS",
    )

    @property
    def costs(self) -> Costs:
        return Costs(self.transit_cost, self.push_cost)

    @property
    def search(self) -> SearchOptions:
        """How Plan() branches (LPLAN, ELPLAN and the searches built on them)."""
        return SearchOptions(self.contacts, bool(self.dead_ends), bool(self.learn))

    def bounds(self, seconds: float | None) -> Bounds:
        """ELPLAN-k's bounds, within ``seconds`` of wall time (None: no limit)."""
        return Bounds(self.k, self.perturbation_budget, seconds=seconds)

    def budget(self, seconds: float | None) -> Budget:
        """The sequential search's budget, within ``seconds`` of wall time (None: no limit)."""
        return Budget(self.node_budget, seconds if seconds is not None else math.inf, bool(self.anytime))

    def replaced(self, **overrides: Any) -> PlannerOptions:
        """These options with ``overrides`` (option names; ``costs=Costs(...)`` sets both costs)."""
        given = overrides.pop("costs", None)
        if given is not None:
            overrides.update(transit_cost=given.transit, push_cost=given.push)
        return dataclasses.replace(self, **overrides) if overrides else self

    def checked(self, keys: Keys = "flag") -> PlannerOptions:
        """These options with every value checked and normalized (``eps=4`` becomes ``4.0``), else
        InputError naming the first bad one by its flag or its config key (``keys``)."""
        values = {
            f.name: _option(f).rule.check(getattr(self, f.name), key_of(f.name, keys)) for f in fields(self)
        }
        return PlannerOptions(**values)

    @classmethod
    def from_config(cls, planner: Mapping[str, Any]) -> PlannerOptions:
        """The options of a sweep's ``planner`` config (its ``name`` and unknown keys left out; a
        missing or None value is the default, as in the records of an older schema)."""
        keys = {f.name for f in fields(cls) if _option(f).sweep}
        return cls(**{k: v for k, v in planner.items() if k in keys and not (v is None and k in _NOT_NONE)})

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> PlannerOptions:
        """The options of parsed :func:`add_arguments` flags (those the parser has)."""
        return cls(**{f.name: getattr(args, f.name) for f in flagged() if hasattr(args, f.name)})


#: Options whose None means "missing" in a config (the others' None is a value: limit, time_budget).
_NOT_NONE = frozenset(f.name for f in fields(PlannerOptions) if f.default is not None)


def _option(f: dataclasses.Field) -> Option:
    return f.metadata["option"]


def key_of(name: str, keys: Keys = "flag") -> str:
    """How an error names option ``name``: ``--null-graph`` (an option without a flag: its name) or
    ``planner.eps`` (an option that is no sweep key: its name)."""
    opt = _option(next(f for f in fields(PlannerOptions) if f.name == name))
    if keys == "config":
        return f"planner.{name}" if opt.sweep else name
    return flag_of(name) if opt.help is not None else name


def flag_of(name: str) -> str:
    return "--" + name.replace("_", "-")


def flagged() -> tuple[dataclasses.Field, ...]:
    """The fields that are ``ppp-jax plan`` flags, in field order."""
    return tuple(f for f in fields(PlannerOptions) if _option(f).help is not None)


def add_arguments(parser: argparse.ArgumentParser, names: Iterable[str] | None = None) -> None:
    """Add the flags of the options ``names`` (default: every flagged option) to ``parser``."""
    wanted = None if names is None else set(names)
    for f in flagged():
        if wanted is not None and f.name not in wanted:
            continue
        opt = _option(f)
        extra = {"metavar": opt.metavar} if opt.metavar else {}
        parser.add_argument(flag_of(f.name), default=f.default, help=opt.help, **opt.rule.argparse(), **extra)


def planner_schema() -> type:
    """The Hydra planner config's dataclass: ``name`` and the sweep options, in field order, with
    their types (a ``Literal`` as ``str``: OmegaConf has no Literal) and defaults."""
    hints = get_type_hints(PlannerOptions)
    sweep = [
        (f.name, _schema_type(hints[f.name]), field(default=f.default))
        for f in fields(PlannerOptions)
        if _option(f).sweep
    ]
    return dataclasses.make_dataclass("PlannerConf", [("name", str, field(default=DEFAULT_PLANNER)), *sweep])


def _schema_type(hint: Any) -> Any:
    if get_origin(hint) is Literal:
        return type(get_args(hint)[0])
    return hint
