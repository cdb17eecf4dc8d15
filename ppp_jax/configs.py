"""Typed configs and the one validation layer for every value a user sets.

The sweep's config (``conf/``) is checked twice: its shape by the dataclass schemas, stored in
Hydra's ConfigStore (the shared :class:`SweepConf` as ``base_config``, named first in
``conf/config.yaml``'s defaults; each world's groups under ``schema/<group>/<kind>``, named by that
world's YAML files), so a misspelt key such as ``planner.epss=4`` or a wrong type is a composition
error naming the key; and its ranges by :func:`validate` before any job runs (``planner.eps=-1``,
``experiment.chunks=0``), the shared keys here and each world's by its task's ``validate``. This
module knows no world: a world brings its schema (:attr:`ppp_jax.task.Task.schema`). The CLI checks
its flags with the same functions (:func:`int_in`, :func:`float_in`, :func:`one_of`), so a flag and
its config key share one rule and one message: ``KEY: must be ..., got VALUE``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import MISSING, dataclass, field, fields
from pathlib import Path
from typing import Any

from . import task as tasks
from .errors import InputError
from .files import write_error
from .vocab import BOOTSTRAP, RESUME_MODES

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


def empty_dict(key: str) -> InputError:
    """The error of an empty ``{}`` given to a dict setting with defaults (it would merge into them)."""
    return InputError(
        "an empty {} leaves the defaults in place (a dict setting merges into them): give each "
        "entry its value, 0 to leave a shape out",
        key,
    )


# ----------------------------------------------------------------------------------- schemas


@dataclass
class BackendConf:
    #: a backend of the world (its task's ``backends``) or ``auto`` (the fastest installed there)
    name: str = "auto"


@dataclass
class ExperimentConf:
    """The experiment keys every world has; a world's schema for ``experiment`` subclasses it
    (:attr:`ppp_jax.task.Task.schema`), adding its own keys and its defaults of these."""

    name: str = "default"
    #: which world runs (:func:`ppp_jax.task.tasks`); set by the world's experiment schema
    kind: str = tasks.DEFAULT_KIND
    n_values: list[int] = field(default_factory=list)
    problems_per_n: int = 8
    chunks: int = 1
    modes: list[str] = field(default_factory=list)
    seed: int = 0
    allow_errors: bool = False  # a sweep with error rows exits 0, not 3 (exploratory runs)


@dataclass
class TablesConf:
    print: bool = True
    write: bool = True
    bootstrap: int = BOOTSTRAP
    #: a records root of several readings (experiment=paper_sensitivity): when the run ends, print
    #: the task's table of every reading under it (:meth:`ppp_jax.task.Task.readings`) instead of
    #: its tables
    sensitivity: str | None = None


@dataclass
class SweepConf:
    """The whole sweep config (``conf/config.yaml`` on top of this); ``generator`` and ``planner`` are
    the worlds' groups, typed by the schema their YAML files name."""

    generator: Any = None
    planner: Any = None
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


#: The schema of each shared config group; a world's :attr:`~ppp_jax.task.Task.schema` adds its
#: groups and replaces ``experiment`` by its subclass of :class:`ExperimentConf`.
GROUPS: dict[str, type] = {"backend": BackendConf, "experiment": ExperimentConf, "tables": TablesConf}


_storing = False


def register() -> None:
    """Store the schemas in Hydra's ConfigStore (idempotent): the shared one as ``base_config`` and
    each world's group ``G`` as ``schema/G/<kind>`` (:func:`ppp_jax.task.schemas`: light modules, no
    planner is imported). Done when ``ppp_jax.experiment`` or ``ppp_jax.sweep`` is imported, so any
    compose of ``conf/`` after ``import ppp_jax.experiment`` finds them; not by this module itself,
    which the CLI imports for its checks without paying Hydra's import."""
    global _storing
    if _storing:  # a world module being imported by the call below imports ppp_jax.experiment
        return
    from hydra.core.config_store import ConfigStore

    _storing = True
    try:
        store = ConfigStore.instance()
        store.store(name="base_config", node=SweepConf)
        for kind, schema in tasks.schemas().items():
            for group, node in schema.items():
                store.store(group=f"schema/{group}", name=kind, node=node)
    finally:
        _storing = False


def kind_of(cfg: Mapping) -> str:
    """The config's world (``experiment.kind``, :data:`~ppp_jax.task.DEFAULT_KIND` when absent)."""
    return str((cfg.get("experiment") or {}).get("kind") or tasks.DEFAULT_KIND)


def groups_of(kind: str) -> dict[str, type]:
    """The schema of each config group of world ``kind``: the shared groups and the world's."""
    return {**GROUPS, **tasks.schemas().get(kind, {})}


def normalize(cfg: Mapping, strict: bool = True) -> dict:
    """``cfg``'s groups (those of its world, :func:`groups_of`) with the schema's defaults filled in
    and its types applied (``eps: 4`` becomes ``4.0``); other keys are kept as they are. An unknown
    key is an InputError naming it (``strict``) or dropped (records of an older schema)."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    groups = groups_of(kind_of(cfg))
    out = {}
    for group, value in cfg.items():
        schema = groups.get(group)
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
    first bad key. Returns it with the schema's defaults filled in and ``backend.name`` resolved
    (``auto``: the world's pick). The shared keys are checked here, the world's by its task's
    ``validate``. Runs before any job, so a mistake costs no planning; ``out_dir`` is created if need be.
    """
    known = {f.name for f in fields(SweepConf)} | {"hydra"}
    unknown = sorted(set(cfg) - known)
    if unknown:
        raise InputError(f"unknown key (known: {', '.join(sorted(known - {'hydra'}))})", unknown[0])
    known_tasks = tasks.tasks()
    task = known_tasks[one_of(kind_of(cfg), "experiment.kind", known_tasks)]
    groups = groups_of(task.kind)
    for group, schema in groups.items():  # before the schema's defaults are merged in
        for f in fields(schema):
            given = (cfg.get(group) or {}).get(f.name)
            if given == {} and f.default_factory is not MISSING and f.default_factory():
                raise empty_dict(f"{group}.{f.name}")
    cfg = {**cfg, **normalize({g: cfg.get(g, {}) for g in groups})}
    exp = cfg["experiment"]
    for mode in exp["modes"]:
        one_of(mode, "experiment.modes", task.modes)
    if not list(exp["modes"]):
        raise InputError(f"must list at least one mode (one of {', '.join(task.modes)})", "experiment.modes")
    if not list(exp["n_values"]):
        raise InputError("must list at least one number of movables", "experiment.n_values")
    for n in exp["n_values"]:
        int_in(n, "experiment.n_values", 1)
    int_in(exp["problems_per_n"], "experiment.problems_per_n", 1)
    chunks = int_in(exp["chunks"], "experiment.chunks", 1)
    int_in(exp["seed"], "experiment.seed", 0)
    if cfg.get("n") is not None:
        int_in(cfg["n"], "n", 1)
    if cfg.get("chunk") is not None:
        int_in(cfg["chunk"], "chunk", 0, chunks - 1)
    cfg["backend"] = {**cfg["backend"], "name": task.resolve_backend(cfg["backend"]["name"], "backend.name")}
    one_of(cfg.get("resume", "check"), "resume", RESUME_MODES)
    int_in(cfg["tables"]["bootstrap"], "tables.bootstrap", 0)
    task.validate(cfg)  # what only the world knows (its planners, its generator)
    if "out_dir" not in cfg:
        raise InputError("missing: the folder of the records", "out_dir")
    writable_dir(cfg["out_dir"], "out_dir")
    return cfg
