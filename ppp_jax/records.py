"""Experiment records: one row per (problem, mode), in Parquet, written atomically per job.

The columns are a contract read by :mod:`ppp_jax.tables`, the notebooks and other tools
(docs/sweeps.md, "Records"). Outcomes form a closed list: ``solved``, ``unsolvable``, ``limit``, ``error``.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.metadata
import json
import os
import platform
import subprocess
from collections.abc import Iterable, Mapping, Sequence
from functools import lru_cache
from pathlib import Path

import pandas as pd

from . import task as tasks
from .files import atomic_write
from .vocab import STATUSES

#: The columns every world's records may share, with their pandas dtype; a world's schema
#: (:attr:`ppp_jax.task.Task.columns`) picks those it writes, in its own order (:func:`schema`).
BASE_COLUMNS: dict[str, str] = {
    "experiment": "string",  # experiment name
    "config_hash": "string",  # sha256 of experiment.record_config(cfg): what changes a record
    "n": "int64",  # the problem's size (movables, objects)
    "chunk": "int64",  # which chunk of the problems of this n
    "index": "int64",  # problem index within its n (seed = base seed + index)
    "seed": "int64",
    "problem": "string",  # problem name
    "problem_hash": "string",  # the problem's digest
    "mode": "string",  # how the problem was run (one of the task's modes)
    "planner": "string",
    "backend": "string",
    "status": "string",  # one of OUTCOMES
    "reason": "string",  # why not solved (or the error message)
    "total_s": "float64",
    "plan_valid": "boolean",  # the simulator replayed the plan (to the goal when solved)
    "problem_json": "string",  # the problem's canonical JSON (records are self-contained)
    "config": "string",  # the job's resolved config as JSON
    "versions": "string",  # JSON: python, ppp_jax, jax, numpy, ...
    "git_revision": "string",
}


def schema(*parts: str | Mapping[str, str]) -> dict[str, str]:
    """A world's record schema in file order: each part a name of :data:`BASE_COLUMNS` (its dtype
    from there) or a mapping of the world's own columns; ValueError for a world column that
    redefines a shared one or a name given twice."""
    out: dict[str, str] = {}
    for part in parts:
        items = [(part, BASE_COLUMNS[part])] if isinstance(part, str) else list(part.items())
        for name, dtype in items:
            if name in out or (not isinstance(part, str) and name in BASE_COLUMNS):
                raise ValueError(f"column {name!r} given twice or shadowing a shared column")
            out[name] = dtype
    return out


#: The closed list of outcomes, :data:`ppp_jax.vocab.STATUSES` (kept under its old name for readers).
OUTCOMES = STATUSES
#: Each task's schema and modes live with the task (:mod:`ppp_jax.task`); these names are kept for
#: readers of earlier versions: ``COLUMNS`` (the pushing world's), ``TABLETOP_COLUMNS``, ``SCHEMAS``
#: (by kind), ``PPP_MODES``, ``TABLETOP_MODES`` and ``MODES`` (every task's).
_ALIASES = {
    "COLUMNS": lambda: dict(tasks.get(tasks.DEFAULT_KIND).columns),
    "TABLETOP_COLUMNS": lambda: dict(tasks.get("tabletop").columns),
    "SCHEMAS": lambda: {kind: dict(t.columns) for kind, t in tasks.tasks().items()},
    "PPP_MODES": lambda: tasks.get(tasks.DEFAULT_KIND).modes,
    "TABLETOP_MODES": lambda: tasks.get("tabletop").modes,
    "MODES": lambda: tasks.all_modes(),
}


def __getattr__(name: str):
    if name in _ALIASES:
        return _ALIASES[name]()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def empty(columns: Mapping[str, str] | None = None) -> pd.DataFrame:
    """No records, with the columns ``columns`` (default: every task's columns)."""
    columns = tasks.all_columns() if columns is None else columns
    return pd.DataFrame({k: pd.Series(dtype=v) for k, v in columns.items()})


def frame(rows: Sequence[dict], columns: Mapping[str, str] | None = None) -> pd.DataFrame:
    """Rows (dicts with every column) as a typed DataFrame in column order (``columns``: the schema of
    the rows' task; default the pushing world's, as in earlier versions)."""
    columns = dict(tasks.get(tasks.DEFAULT_KIND).columns) if columns is None else columns
    missing = {k for row in rows for k in columns if k not in row}
    if missing:
        raise ValueError(f"record rows lack columns {sorted(missing)}")
    df = pd.DataFrame([{k: row[k] for k in columns} for row in rows], columns=list(columns))
    return df.astype(columns) if len(df) else empty(columns)


def write(df: pd.DataFrame, path: str | os.PathLike) -> Path:
    """Write ``df`` to ``path`` atomically: readers never see half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(path, lambda tmp: df.to_parquet(tmp, index=False))


def read(paths: Iterable[str | os.PathLike]) -> pd.DataFrame:
    """All records under ``paths`` (Parquet files or directories searched recursively), in a
    deterministic order (by experiment, n, index, mode)."""
    files: list[Path] = []
    for p in map(Path, paths):
        files += sorted(p.rglob("*.parquet")) if p.is_dir() else [p]
    files = [f for f in files if not f.name.startswith(".")]
    if not files:
        return empty()
    df = pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)
    types = tasks.all_columns()
    # records of two worlds read together: a counter one world lacks is NA in the other's rows
    df = df.astype(
        {
            k: "Int64" if v == "int64" and df[k].isna().any() else v
            for k, v in types.items()
            if k in df.columns
        }
    )
    return df.sort_values(["experiment", "n", "index", "mode"], kind="stable").reset_index(drop=True)


def config_hash(config: dict) -> str:
    return hashlib.sha256(json.dumps(config, sort_keys=True, default=str).encode()).hexdigest()


@lru_cache(maxsize=1)
def versions() -> str:
    import numpy

    from . import __version__

    out = {
        "python": platform.python_version(),
        "ppp_jax": __version__,
        "numpy": numpy.__version__,
        "pandas": pd.__version__,
    }
    # the installed version, without importing jax (1.4 s and 115 MiB in a numba worker)
    with contextlib.suppress(importlib.metadata.PackageNotFoundError):
        out["jax"] = importlib.metadata.version("jax")
    return json.dumps(out, sort_keys=True)


@lru_cache(maxsize=1)
def git_revision() -> str:
    """The git revision of the source tree (the package's, else the working directory's), with
    ``+dirty`` for uncommitted changes; "unknown" outside a checkout."""
    for here in (Path(__file__).resolve().parent, Path.cwd()):
        try:
            rev = subprocess.run(
                ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5, check=True
            ).stdout.strip()
            dirty = subprocess.run(
                ["git", "status", "--porcelain", "--untracked-files=no"],
                cwd=here,
                capture_output=True,
                text=True,
                timeout=5,
            ).stdout.strip()
            return rev + ("+dirty" if dirty else "")
        except (OSError, subprocess.SubprocessError):
            continue
    return "unknown"
