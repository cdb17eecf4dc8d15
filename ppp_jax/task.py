"""The seam between the sweep machinery and a world: a *task*.

A task knows one world: how a sweep job makes and plans problem ``index`` of size ``n`` in each of
its modes, its config schema (Hydra groups as typed dataclasses), its checks, the record columns it
writes (built on :data:`ppp_jax.records.BASE_COLUMNS`), the tables (and figures) it builds from its
records, and its backends. :mod:`ppp_jax.configs`, :mod:`ppp_jax.experiment`, :mod:`ppp_jax.records`,
:mod:`ppp_jax.tables` and :mod:`ppp_jax.sweep` go through this protocol and import no world
(``tests/test_layers.py`` enforces it), so a new world is modules of its own: a light *schema
module* (``KIND`` and ``SCHEMA``, group -> dataclass; imported before Hydra composes) and a task
module that calls :func:`register`.

The built-in worlds are the pushing world (``experiment.kind: ppp``: :mod:`ppp_jax.pushing_conf`,
:mod:`ppp_jax.pushing_task`) and the tabletop world of Lee & Kim (``kind: tabletop``:
:mod:`ppp_jax.tabletop.conf`, :mod:`ppp_jax.tabletop.task`); more come from the modules that
``PPP_JAX_TASKS`` lists (comma-separated; each one both a schema module and a task module: the tests'
corridor world runs through the Hydra app so). Modes name how a problem is run (a records column);
they are unique across tasks, so records say which task made them.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from types import ModuleType
from typing import Any, Protocol

import pandas as pd

#: The rows of one problem of a job, one per mode: ``rows(index) -> [record dict, ...]``.
Rows = Callable[[int], list[dict]]
#: The built-in worlds: (schema module, task module), in registration order.
BUILTIN = (
    ("ppp_jax.pushing_conf", "ppp_jax.pushing_task"),
    ("ppp_jax.tabletop.conf", "ppp_jax.tabletop.task"),
)
#: The environment variable listing more world modules (comma-separated import paths).
EXTRA = "PPP_JAX_TASKS"
#: The world of a config that names none (configs and records from before worlds had kinds).
DEFAULT_KIND = "ppp"


class Task(Protocol):
    """What a world provides to the sweeps, the records and the tables."""

    #: The value of the config's ``experiment.kind`` that selects this task.
    kind: str
    #: How each problem is run, in order (the records' ``mode`` column); unique across tasks.
    modes: tuple[str, ...]
    #: The record schema: column name -> pandas dtype, in file order (a contract).
    columns: Mapping[str, str]
    #: The backends its runner supports, fastest on a CPU first; another backend is refused before
    #: any job runs.
    backends: tuple[str, ...]
    #: The config groups that change its records (of :data:`ppp_jax.experiment.RECORD_GROUPS`),
    #: hashed into their ``config_hash``.
    record_groups: tuple[str, ...]
    #: Keys of its record groups added after records were first written, at their do-nothing values
    #: (group -> key -> value): left out of the records' ``config_hash`` at those values, so older
    #: records keep their hash.
    late_defaults: Mapping[str, Mapping[str, object]]
    #: Keys whose default became None after records were written with a number: hashed as that number.
    null_defaults: Mapping[str, Mapping[str, object]]
    #: Keys its records' hash held when the worlds shared one schema, at the only value they had
    #: then (group -> key -> value): hashed so, so older records keep their hash.
    hashed_as: Mapping[str, Mapping[str, object]]
    #: The columns :meth:`tables` needs (checked before building, with an error naming them).
    required: tuple[str, ...]
    #: The heading of the task's Markdown report.
    title: str
    #: The task's table specifications by key (:class:`ppp_jax.tables.Spec`), for rendering.
    specs: Mapping[str, Any]

    def runner(self, cfg: dict, n: int, chunk: int, digest: str, backend: Any, todo: Sequence[int]) -> Rows:
        """The rows of each problem of one ``(n, chunk)`` slice; ``todo`` lists the indices it will
        be asked for (so a task may prepare them in one batch). Failures become ``error`` rows."""
        ...

    def validate(self, cfg: dict) -> None:
        """Check what only this world knows in a normalized sweep config (its planners, its
        generator); InputError naming the first bad key."""
        ...

    def resolve_backend(self, name: str, key: str) -> str:
        """The installed backend ``name`` stands for (``auto``: the world's pick); InputError naming
        ``key`` when it is not installed."""
        ...

    def open_backend(self, name: str) -> Any:
        """What the runner is given for backend ``name`` (once per job, before any problem)."""
        ...

    # Optional: ``prepare(cfg, report)`` runs once before a job's first problem (the pushing world
    # compiles its kernels there; ``report`` takes progress lines, None when progress is off), and
    # ``readings(records, bootstrap, seed) -> str`` is the Markdown table of a records root holding
    # several readings of the world's options (``tables.sensitivity``, ``ppp-jax tables --sensitivity``).

    def tables(
        self, records: pd.DataFrame, bootstrap: int, seed: int, n_values: Iterable[int] | None = None
    ) -> dict[str, pd.DataFrame]:
        """Its tables from its records (see :func:`ppp_jax.tables.build_table`)."""
        ...

    def figures(self, tables: Mapping[str, pd.DataFrame]) -> dict[str, Any]:
        """Its figures (matplotlib Figures by name) from its tables; may be empty."""
        ...


_TASKS: dict[str, Task] = {}
_loaded = False


def register(task: Task) -> Task:
    """Add ``task`` to the registry (again under the same kind replaces it); returns it."""
    taken = {m: t.kind for t in _TASKS.values() if t.kind != task.kind for m in t.modes}
    clash = sorted(set(task.modes) & set(taken))
    if clash:
        raise ValueError(f"task {task.kind!r}: mode {clash[0]!r} already belongs to task {taken[clash[0]]!r}")
    _TASKS[task.kind] = task
    return task


def unregister(kind: str) -> None:
    """Remove the task of ``kind`` (a no-op when there is none)."""
    _TASKS.pop(kind, None)


def _extra() -> list[str]:
    return [m.strip() for m in os.environ.get(EXTRA, "").split(",") if m.strip()]


def _import(module: str) -> ModuleType:
    """A world module; one that ``PPP_JAX_TASKS`` names and that cannot be imported is an InputError."""
    try:
        return importlib.import_module(module)
    except ImportError as err:
        if module not in _extra():
            raise
        from .errors import InputError

        raise InputError(f"cannot import the world module {module!r}: {err}", EXTRA) from None


def tasks() -> dict[str, Task]:
    """Every registered task by kind, the built-in ones first."""
    global _loaded
    if not _loaded:
        _loaded = True
        for _, module in BUILTIN:
            _import(module)
    for module in _extra():  # imported once (Python caches modules), registered on import
        _import(module)
    return dict(_TASKS)


def schemas() -> dict[str, Mapping[str, type]]:
    """Every world's config schema by kind (group -> dataclass), from the schema modules alone (no
    task module is imported: Hydra needs them before it composes, the planners are heavy)."""
    out: dict[str, Mapping[str, type]] = {}
    for name in [schema for schema, _ in BUILTIN] + _extra():
        module = _import(name)
        out[module.KIND] = module.SCHEMA
    return out


def get(kind: str, source: str = "experiment.kind") -> Task:
    """The task of ``kind``; InputError naming ``source`` when there is none."""
    from .errors import InputError

    known = tasks()
    if kind not in known:
        raise InputError(f"unknown task kind {kind!r}: expected one of {', '.join(known)}", source)
    return known[kind]


def of_modes(modes: Iterable[str], source: str = "records") -> Task:
    """The one task whose modes include every mode in ``modes``; InputError when none or several do."""
    from .errors import InputError

    wanted = set(modes)
    owners = [t for t in tasks().values() if wanted <= set(t.modes)]
    if len(owners) != 1 or not wanted:
        known = ", ".join(m for t in tasks().values() for m in t.modes)
        raise InputError(
            f"the records' modes {', '.join(sorted(map(repr, wanted))) or '(none)'} do not belong "
            f"to one task (known modes: {known}): give one task's records at a time",
            source,
        )
    return owners[0]


def all_modes() -> tuple[str, ...]:
    """Every task's modes, in registration order (the built-in ones first, so their order is stable)."""
    return tuple(m for t in tasks().values() for m in t.modes)


def all_columns() -> dict[str, str]:
    """The union of every task's record schema (column -> dtype)."""
    out: dict[str, str] = {}
    for t in tasks().values():
        for name, dtype in t.columns.items():
            out.setdefault(name, dtype)
    return out


def spec(key: str) -> Any:
    """The table specification ``key`` of whichever task has it (KeyError if none)."""
    for t in tasks().values():
        if key in t.specs:
            return t.specs[key]
    raise KeyError(key)
