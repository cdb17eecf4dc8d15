"""The seam between the sweep machinery and a world: a *task*.

A task knows one world: how a sweep job makes and plans problem ``index`` of size ``n`` in each of
its modes, the record columns it writes, the tables (and figures) it builds from its records, and
the records' columns those tables need. :mod:`ppp_jax.experiment`, :mod:`ppp_jax.records` and
:mod:`ppp_jax.tables` go through this protocol and know no world by name, so a new world is one
module that calls :func:`register` (the tests add a one-movable corridor world this way).

The built-in tasks are the pushing world (``experiment.kind: ppp``, :mod:`ppp_jax.pushing_task`) and
the tabletop world of Lee & Kim (``kind: tabletop``, :mod:`ppp_jax.tabletop.task`); they register
themselves on first use of the registry. Modes name how a problem is run (a records column); they
are unique across tasks, so records say which task made them.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any, Protocol

import pandas as pd

#: The rows of one problem of a job, one per mode: ``rows(index) -> [record dict, ...]``.
Rows = Callable[[int], list[dict]]
#: Modules whose import registers the built-in tasks, in registration order.
BUILTIN = ("ppp_jax.pushing_task", "ppp_jax.tabletop.task")


class Task(Protocol):
    """What a world provides to the sweeps, the records and the tables."""

    #: The value of the config's ``experiment.kind`` that selects this task.
    kind: str
    #: How each problem is run, in order (the records' ``mode`` column); unique across tasks.
    modes: tuple[str, ...]
    #: The record schema: column name -> pandas dtype, in file order (a contract).
    columns: Mapping[str, str]
    #: The backends its runner supports, fastest on a CPU first: ``backend=auto`` takes the first
    #: one installed (JAX first on an accelerator; :func:`ppp_jax.budget.default_backend`), and
    #: another backend is refused before any job runs.
    backends: tuple[str, ...]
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

    # Optional: ``prepare(cfg, report)`` runs once before a job's first problem (the pushing world
    # compiles its kernels there; ``report`` takes progress lines, None when progress is off).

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


def tasks() -> dict[str, Task]:
    """Every registered task by kind, the built-in ones first."""
    global _loaded
    if not _loaded:
        _loaded = True
        for module in BUILTIN:
            importlib.import_module(module)
    return dict(_TASKS)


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
