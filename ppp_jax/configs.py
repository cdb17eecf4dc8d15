"""Typed configs and the one validation layer for every value a user sets.

The sweep's config (``conf/``) is checked twice: its shape by the dataclass schemas below, stored in
Hydra's ConfigStore as ``base_config`` and named first in ``conf/config.yaml``'s defaults (a
misspelt key such as ``planner.epss=4`` or a wrong type is a composition error naming the key), and
its ranges by :func:`validate` before any job runs (``planner.eps=-1``, ``experiment.chunks=0``).
The CLI checks its flags with the same functions (:func:`int_in`, :func:`float_in`, :func:`costs`),
so a flag and its config key share one rule and one message: ``KEY: must be ..., got VALUE``.
Every default of the sweep is written once, here (the YAML files hold only what a choice changes).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import MISSING, dataclass, field, fields
from pathlib import Path
from typing import Any

from .errors import InputError
from .files import write_error
from .generate import GeneratorConfig
from .planners.elplan import DEFAULT_EPS, DEFAULT_SELECT
from .planners.elplan_k import DEFAULT_BUDGET, DEFAULT_K
from .planners.exact import DEFAULT_STATE_BUDGET
from .planners.lplan import DEFAULT_CONTACTS, DEFAULT_DEAD_ENDS, DEFAULT_LEARN
from .planners.sequential import DEFAULT_NODE_BUDGET
from .queries import MAX_COST, Costs
from .vocab import RESUME_MODES

# ------------------------------------------------------------------------------------ checks


def _fail(key: str, rule: str, value: object) -> InputError:
    return InputError(f"must be {rule}, got {value!r}", key)


def int_in(value: object, key: str, lo: int, hi: int | None = None) -> int:
    """``value`` as an int in ``lo..hi`` (``hi`` None: no upper bound), else InputError naming ``key``."""
    rule = f"an integer from {lo} to {hi}" if hi is not None else f"an integer >= {lo}"
    if isinstance(value, bool) or not isinstance(value, int):
        if not (isinstance(value, float) and value.is_integer()):
            raise _fail(key, rule, value)
        value = int(value)
    if value < lo or (hi is not None and value > hi):
        raise _fail(key, rule, value)
    return value


def float_in(value: object, key: str, lo: float, hi: float | None = None) -> float:
    """``value`` as a finite float in ``[lo, hi]``, else InputError naming ``key``."""
    rule = f"a number from {lo:g} to {hi:g}" if hi is not None else f"a number >= {lo:g}"
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _fail(key, rule, value)
    number = float(value)
    if not math.isfinite(number) or number < lo or (hi is not None and number > hi):
        raise _fail(key, rule, value)
    return number


def one_of(value: object, key: str, choices: Iterable[str]) -> str:
    choices = tuple(choices)
    if value not in choices:
        raise _fail(key, "one of " + ", ".join(choices), value)
    return str(value)


def costs(transit: object, push: object, keys: tuple[str, str] = ("--transit-cost", "--push-cost")) -> Costs:
    """The step costs, each in ``1..MAX_COST`` (see :data:`ppp_jax.queries.MAX_COST` for why)."""
    return Costs(int_in(transit, keys[0], 1, MAX_COST), int_in(push, keys[1], 1, MAX_COST))


def limit(value: object, key: str = "--limit") -> int | None:
    return None if value is None else int_in(value, key, 1)


def writable_dir(path: str | os.PathLike, key: str) -> Path:
    """``path`` as an existing folder this process can write in (created if need be)."""
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(f"cannot create the folder {str(out)!r}: {err.strerror or err}", key) from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise InputError(f"cannot write in the folder {str(out)!r}: permission denied", key)
    return out


def output_file(path: str | os.PathLike | None, key: str) -> None:
    """Check, before any work, that ``path``'s folder exists and ``path`` is not a folder."""
    if path is None:
        return
    target = Path(path)
    if target.is_dir():
        raise InputError(f"{str(target)!r} is a folder, not a file", key)
    parent = target.parent
    if not parent.is_dir():
        raise (
            write_error(FileNotFoundError(2, "No such file or directory"), path)
            if not parent.exists()
            else write_error(NotADirectoryError(20, "Not a directory"), path)
        )


def backend(name: object, supported: Sequence[str], key: str = "backend.name") -> str:
    """The backend ``name`` stands for among a world's ``supported`` ones (its
    :class:`~ppp_jax.backend_registry.BackendRegistry`, or their names; ``auto``: the fastest
    installed here, :func:`ppp_jax.budget.default_backend`), installed; else InputError naming ``key``."""
    from .backend_registry import needs
    from .budget import default_backend, installed

    if name == "auto":
        return default_backend(supported)
    name = one_of(name, key, supported)
    if not installed(name):
        extra = needs(name)[1] or name
        raise InputError(f"the {name} backend is not installed here (pip install '.[{extra}]')", key)
    return name


def empty_dict(key: str) -> InputError:
    """The error of an empty ``{}`` given to a dict setting with defaults (it would merge into them)."""
    return InputError(
        "an empty {} leaves the defaults in place (a dict setting merges into them): give each "
        "entry its value, 0 to leave a shape out",
        key,
    )


# ----------------------------------------------------------------------------------- schemas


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


@dataclass
class PlannerConf:
    name: str = "elplan"
    #: Plan() calls per problem; None = n**3 (our reading of the paper)
    limit: int | None = None
    #: ELPLAN's perturbation radius in cells (3 robot diameters), Euclidean on anchors
    eps: float = DEFAULT_EPS
    transit_cost: int = 1
    push_cost: int = 1
    contacts: str = DEFAULT_CONTACTS
    #: memoize Plan() nodes whose whole subtree failed (beyond the paper)
    dead_ends: bool = DEFAULT_DEAD_ENDS
    #: learn ordering constraints from Plan()'s failures, restarts, no-linear-plan proofs (beyond the paper)
    learn: bool = DEFAULT_LEARN
    #: ELPLAN's Select() tie-break: nearest (paper mode's), random (seeded) or best (every tie, an upper bound)
    select: str = DEFAULT_SELECT
    #: ELPLAN-k: perturbations of one movable, and perturbation nodes per problem
    k: int = DEFAULT_K
    perturbation_budget: int = DEFAULT_BUDGET
    #: sequential and auto: states expanded per problem
    node_budget: int = DEFAULT_NODE_BUDGET
    #: wall seconds per problem (on its own clock) before any planner gives up with limit; None: the
    #: planner's default, DEFAULT_TIME_BUDGET for sequential and auto, none for the others (their
    #: records then do not depend on the machine's speed); hashed as DEFAULT_TIME_BUDGET when None
    time_budget: float | None = None


@dataclass
class BackendConf:
    name: str = "jax"


@dataclass
class ExperimentConf:
    name: str = "default"
    kind: str = "ppp"  # ppp (Tables II-IV) | tabletop (Lee & Kim Table 1)
    n_values: list[int] = field(default_factory=lambda: list(range(3, 11)))
    problems_per_n: int = 8
    chunks: int = 1
    modes: list[str] = field(default_factory=lambda: ["graph", "null"])
    seed: int = 0
    exact_labels: bool = False
    exact_budget: int = DEFAULT_STATE_BUDGET
    fail_index: int | None = None  # tests: make this problem index fail
    batch_across_problems: bool = True  # all the searches of a job side by side (planners.scheduler)
    allow_errors: bool = False  # a sweep with error rows exits 0, not 3 (exploratory runs)
    task_planner: str = "pyperplan"  # tabletop: the PDDL planner
    room: dict[str, Any] = field(default_factory=dict)  # tabletop: the scenes' room (tabletop.generate.Room)
    #: tabletop: None, each problem index its own scene (seed = seed + index); a number, every index
    #: runs on the one scene of each size drawn from it, the index seeding only the run (the baseline's
    #: random choices): one fixed scene per size, N randomized runs (issue 24)
    scene_seed: int | None = None


@dataclass
class TablesConf:
    print: bool = True
    write: bool = True
    bootstrap: int = 1000
    #: a records root of several readings (experiment=paper_sensitivity): when the run ends, print
    #: the sensitivity table of everything under it (ppp_jax.sensitivity) instead of Tables II-IV
    sensitivity: str | None = None


@dataclass
class SweepConf:
    """The whole sweep config (``conf/config.yaml`` on top of this)."""

    generator: GeneratorConf = field(default_factory=GeneratorConf)
    planner: PlannerConf = field(default_factory=PlannerConf)
    backend: BackendConf = field(default_factory=BackendConf)
    experiment: ExperimentConf = field(default_factory=ExperimentConf)
    #: which slice of the experiment this job runs; None = all (one job does everything)
    n: int | None = None
    chunk: int | None = None
    #: records go here (relative to where you launch), one Parquet file per slice
    out_dir: str = "results/${experiment.name}"
    progress: bool = True
    resume: str = "check"
    tables: TablesConf = field(default_factory=TablesConf)


#: The schema of each config group.
GROUPS: dict[str, type] = {
    "generator": GeneratorConf,
    "planner": PlannerConf,
    "backend": BackendConf,
    "experiment": ExperimentConf,
    "tables": TablesConf,
}


def register() -> None:
    """Store the schema in Hydra's ConfigStore as ``base_config`` (idempotent). Done when
    ``ppp_jax.experiment`` or ``ppp_jax.sweep`` is imported, so any compose of ``conf/`` after
    ``import ppp_jax.experiment`` finds it; not by this module itself, which the CLI imports for its
    checks without paying Hydra's import."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name="base_config", node=SweepConf)


def normalize(cfg: Mapping, strict: bool = True) -> dict:
    """``cfg``'s groups (those of :data:`GROUPS`) with the schema's defaults filled in and its types
    applied (``eps: 4`` becomes ``4.0``); other keys are kept as they are. An unknown key is an
    InputError naming it (``strict``) or dropped (records of an older schema)."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    out = {}
    for group, value in cfg.items():
        schema = GROUPS.get(group)
        if schema is None:
            out[group] = value
            continue
        value = dict(value or {})
        known = {f.name for f in fields(schema)}
        unknown = sorted(set(value) - known)
        if unknown and strict:
            raise InputError(f"unknown key (known: {', '.join(sorted(known))})", f"{group}.{unknown[0]}")
        try:
            merged = OmegaConf.merge(
                OmegaConf.structured(schema), {k: v for k, v in value.items() if k in known}
            )
        except OmegaConfBaseException as err:
            key = f"{group}.{err.key}" if getattr(err, "key", None) else group
            raise InputError(str(err).strip().splitlines()[0], key) from None
        out[group] = OmegaConf.to_container(merged, resolve=True)
    return out


# -------------------------------------------------------------------------------- validation


def validate(cfg: Mapping) -> dict:
    """Check a resolved sweep config (a plain dict): its keys, types and ranges; InputError naming the
    first bad key. Returns it with the schema's defaults filled in. Runs before any job, so a
    mistake costs no planning; ``out_dir`` is created if need be.
    """
    from .backends import BACKENDS

    known = {f.name for f in fields(SweepConf)} | {"hydra"}
    unknown = sorted(set(cfg) - known)
    if unknown:
        raise InputError(f"unknown key (known: {', '.join(sorted(known - {'hydra'}))})", unknown[0])
    for group, schema in GROUPS.items():  # before the schema's defaults are merged in
        for f in fields(schema):
            given = (cfg.get(group) or {}).get(f.name)
            if given == {} and f.default_factory is not MISSING and f.default_factory():
                raise empty_dict(f"{group}.{f.name}")
    cfg = {**cfg, **normalize({g: cfg.get(g, {}) for g in GROUPS})}
    exp = cfg["experiment"]
    from . import task as tasks

    known_tasks = tasks.tasks()
    kind = one_of(exp.get("kind", "ppp"), "experiment.kind", known_tasks)
    task = known_tasks[kind]
    for mode in exp["modes"]:
        one_of(mode, "experiment.modes", task.modes)
    if not list(exp["n_values"]):
        raise InputError("must list at least one number of movables", "experiment.n_values")
    for n in exp["n_values"]:
        int_in(n, "experiment.n_values", 1)
    int_in(exp["problems_per_n"], "experiment.problems_per_n", 1)
    chunks = int_in(exp["chunks"], "experiment.chunks", 1)
    int_in(exp.get("seed", 0), "experiment.seed", 0)
    int_in(exp.get("exact_budget", DEFAULT_STATE_BUDGET), "experiment.exact_budget", 1)
    if exp.get("scene_seed") is not None:
        int_in(exp["scene_seed"], "experiment.scene_seed", 0)
    if cfg.get("n") is not None:
        int_in(cfg["n"], "n", 1)
    if cfg.get("chunk") is not None:
        int_in(cfg["chunk"], "chunk", 0, chunks - 1)
    planner = cfg["planner"]
    limit(planner.get("limit"), "planner.limit")
    float_in(planner.get("eps", DEFAULT_EPS), "planner.eps", 0)
    costs(
        planner.get("transit_cost", 1),
        planner.get("push_cost", 1),
        ("planner.transit_cost", "planner.push_cost"),
    )
    cfg["backend"] = {
        **cfg["backend"],
        "name": backend(cfg["backend"]["name"], tuple(getattr(task, "backends", BACKENDS))),
    }
    one_of(cfg.get("resume", "check"), "resume", RESUME_MODES)
    int_in(cfg.get("tables", {}).get("bootstrap", 1000), "tables.bootstrap", 0)
    check = getattr(task, "validate", None)  # what only the task's world knows (its planners, generator)
    if check is not None:
        check(cfg)
    if "out_dir" not in cfg:
        raise InputError("missing: the folder of the records", "out_dir")
    writable_dir(cfg["out_dir"], "out_dir")
    return cfg
