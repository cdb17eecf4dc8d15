"""The pushing world's config schema: its Hydra groups as typed dataclasses, and how its records hash.

``experiment.kind: ppp``. The groups ``generator`` (:class:`GeneratorConf`), ``planner``
(:class:`PlannerConf`) and ``experiment`` (:class:`PushingExperimentConf`, the shared keys of
:class:`ppp_jax.configs.ExperimentConf` and this world's) are stored in Hydra's ConfigStore as
``schema/<group>/ppp``, which this world's YAML files in ``conf/`` name. Every default of the
world's sweep is written once, here or in the constant it reads (the YAML files hold only what a
choice changes). A light module: Hydra reads it before it composes; the task is
:mod:`ppp_jax.pushing_task`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

from .configs import ExperimentConf
from .generate import LATE_DEFAULTS, GeneratorConfig
from .planners.elplan import DEFAULT_SELECT
from .planners.exact import DEFAULT_STATE_BUDGET
from .planners.lplan import DEFAULT_LEARN
from .planners.options import planner_schema
from .planners.sequential import DEFAULT_TIME_BUDGET
from .vocab import PAPER_NS

KIND = "ppp"
MODES = ("graph", "null")


def _generator_default(name: str) -> Any:
    return next(f.default for f in fields(GeneratorConfig) if f.name == name)


@dataclass
class GeneratorConf:
    """A random problem's settings (:class:`ppp_jax.generate.GeneratorConfig` without ``movables``,
    which is the sweep's ``n``); the defaults are GeneratorConfig's."""

    name: str = "maze24"
    height: int = _generator_default("height")
    width: int = _generator_default("width")
    rooms: list[int] = field(default_factory=lambda: list(_generator_default("rooms")))
    room_size: list[int] = field(default_factory=lambda: list(_generator_default("room_size")))
    corridor_width: int = _generator_default("corridor_width")
    extra_doors: float = _generator_default("extra_doors")
    #: shape -> probability of a movable having it
    shapes: dict[str, float] = field(default_factory=lambda: dict(_generator_default("shapes")))
    narrow_bias: float = _generator_default("narrow_bias")
    robot_goal_probability: float = _generator_default("robot_goal_probability")
    require_pushable_alone: bool = _generator_default("require_pushable_alone")
    nontrivial: bool = _generator_default("nontrivial")
    max_attempts: int = _generator_default("max_attempts")
    #: many movables on big maps (conf/generator/rooms64.yaml): goals near starts, repaired draws
    goal_radius: int | None = _generator_default("goal_radius")
    repair_rounds: int = _generator_default("repair_rounds")
    corridor_margin: int = _generator_default("corridor_margin")
    wall_margin: int = _generator_default("wall_margin")
    #: beyond the paper's text: no draw whose start is a dead start (generate.dead_start); off in paper mode
    reject_dead_starts: bool = _generator_default("reject_dead_starts")


#: ``planner``: its name and the sweep options of :class:`~ppp_jax.planners.options.PlannerOptions`
#: (each option's default, check and help are written there once).
PlannerConf = planner_schema()
PlannerConf.__module__ = __name__  # found here by name: the joblib launcher pickles the config


@dataclass
class PushingExperimentConf(ExperimentConf):
    kind: str = KIND
    n_values: list[int] = field(default_factory=lambda: list(PAPER_NS))
    modes: list[str] = field(default_factory=lambda: list(MODES))
    exact_labels: bool = False
    exact_budget: int = DEFAULT_STATE_BUDGET
    fail_index: int | None = None  # tests: make this problem index fail
    batch_across_problems: bool = True  # all the searches of a job side by side (planners.scheduler)


SCHEMA: dict[str, type] = {
    "generator": GeneratorConf,
    "planner": PlannerConf,
    "experiment": PushingExperimentConf,
}

#: Settings added after sweeps first wrote records, at their do-nothing values: older records keep
#: their hash (the generator's are :data:`ppp_jax.generate.LATE_DEFAULTS`).
LATE: dict[str, dict[str, object]] = {
    "generator": dict(LATE_DEFAULTS),
    "planner": {"learn": DEFAULT_LEARN, "select": DEFAULT_SELECT},
}
#: ``planner.time_budget``'s default became None ("the planner's default") after records were
#: written with a number: before issue 23 the sequential and auto planners read 60 s and the others
#: ignored it; now None means the same, hashed as that number.
NULL: dict[str, dict[str, object]] = {"planner": {"time_budget": DEFAULT_TIME_BUDGET}}
#: The tabletop world's keys that the one shared experiment schema gave this world's records too.
HASHED_AS: dict[str, dict[str, object]] = {"experiment": {"task_planner": "pyperplan", "room": {}}}
