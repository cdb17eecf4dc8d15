"""Experiment records: one row per (problem, mode), in Parquet, written atomically per job.

The columns are a contract read by :mod:`ppp_jax.tables`, the notebooks and other tools
(README, "Records"). Outcomes form a closed list: ``solved``, ``unsolvable``, ``limit``, ``error``.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import subprocess
from collections.abc import Iterable, Sequence
from functools import lru_cache
from pathlib import Path

import pandas as pd

from .files import atomic_write
from .vocab import STATUSES

#: The closed list of outcomes, :data:`ppp_jax.vocab.STATUSES` (kept under its old name for readers).
OUTCOMES = STATUSES
#: PPP's modes (maximal / null precedence graph), then the grasping side's methods (Lee & Kim).
PPP_MODES = ("graph", "null")
TABLETOP_MODES = ("srivastava", "clearance")
MODES = PPP_MODES + TABLETOP_MODES

#: Column name -> pandas dtype. Counters are the paper's (Section VIII); times are seconds.
COLUMNS: dict[str, str] = {
    "experiment": "string",        # experiment name
    "config_hash": "string",       # sha256 of the job's resolved config (without chunk/n)
    "n": "int64",                  # number of movables
    "chunk": "int64",              # which chunk of the problems of this n
    "index": "int64",              # problem index within its n (seed = base seed + index)
    "seed": "int64",
    "attempt": "int64",            # generator attempt that passed the filters
    "problem": "string",           # problem name
    "problem_hash": "string",      # Problem.digest
    "mode": "string",              # graph (maximal precedence graph) | null (null graph)
    "planner": "string",
    "backend": "string",
    "status": "string",            # one of OUTCOMES
    "problem_class": "string",     # linear | eps-linear | unsolved | ... (planners.result.CLASSES)
    "reason": "string",            # why not solved (or the error message)
    "graph_acyclic": "boolean",    # the maximal precedence graph of the start is cycle-free
    "plan_calls": "int64",
    "backtracks": "int64",
    "push_c_path_calls": "int64",
    "contact_queries": "int64",
    "is_pushable_calls": "int64",
    "perturbed_movables": "int64",
    "perturbation_pushes": "int64",
    "limit": "int64",              # the Plan() call limit in force
    "precedence_s": "float64",
    "perturb_s": "float64",
    "search_s": "float64",
    "paths_s": "float64",
    "total_s": "float64",
    "exact_solvable": "boolean",   # the exact planner's label (NA unless the experiment asks for it)
    "exact_linear": "boolean",     # some permutation of non-preemptive pushes solves it (exact label)
    "moves": "string",             # the LURD plan ("" unless solved)
    "plan_valid": "boolean",       # the simulator replayed the plan to the goal
    "problem_json": "string",      # the problem's canonical JSON (records are self-contained)
    "config": "string",            # the job's resolved config as JSON
    "versions": "string",          # JSON: python, ppp_jax, jax, numpy, ...
    "git_revision": "string",
}


#: The grasping side's records (Table 1 of Lee & Kim): one row per (scene, method); ``n`` is the
#: number of objects, ``mode`` the method, ``problem``/``problem_hash``/``problem_json`` the scene.
TABLETOP_COLUMNS: dict[str, str] = {
    **{k: COLUMNS[k] for k in ("experiment", "config_hash", "n", "chunk", "index", "seed", "problem",
                               "problem_hash", "mode", "planner", "backend", "status", "reason")},
    "clearances": "int64",         # put-downs of obstacles
    "duplicated": "int64",         # put-downs of an object already put down once
    "rounds": "int64",             # task-planning rounds (re-plans + 1)
    "steps": "int64",              # executed actions
    **{k: COLUMNS[k] for k in ("total_s", "plan_valid", "problem_json", "config", "versions", "git_revision")},
    "distinct_moved": "int64",     # distinct objects put down (clearances - duplicated)
    "new_obstacles": "int64",      # put-downs in the negative goal region of an object grasped later
    "planner_calls": "int64",      # task-planner calls
    "motion_checks": "int64",      # actions whose poses and motions were instantiated
    "planner_s": "float64",        # time in the task planner
    "motion_s": "float64",         # time in the motion level (instantiating and executing actions)
}
SCHEMAS = {"ppp": COLUMNS, "tabletop": TABLETOP_COLUMNS}


def empty(columns: dict[str, str] = COLUMNS) -> pd.DataFrame:
    return pd.DataFrame({k: pd.Series(dtype=v) for k, v in columns.items()})


def frame(rows: Sequence[dict], columns: dict[str, str] = COLUMNS) -> pd.DataFrame:
    """Rows (dicts with every column) as a typed DataFrame in column order."""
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
    types = {**TABLETOP_COLUMNS, **COLUMNS}
    df = df.astype({k: v for k, v in types.items() if k in df.columns})
    return df.sort_values(["experiment", "n", "index", "mode"], kind="stable").reset_index(drop=True)


def config_hash(config: dict) -> str:
    return hashlib.sha256(json.dumps(config, sort_keys=True, default=str).encode()).hexdigest()


@lru_cache(maxsize=1)
def versions() -> str:
    import numpy

    from . import __version__

    out = {"python": platform.python_version(), "ppp_jax": __version__, "numpy": numpy.__version__,
           "pandas": pd.__version__}
    try:
        import jax

        out["jax"] = jax.__version__
    except ImportError:  # pragma: no cover - jax is a dependency
        pass
    return json.dumps(out, sort_keys=True)


@lru_cache(maxsize=1)
def git_revision() -> str:
    """The git revision of the source tree (the package's, else the working directory's), with
    ``+dirty`` for uncommitted changes; "unknown" outside a checkout."""
    for here in (Path(__file__).resolve().parent, Path.cwd()):
        try:
            rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True,
                                 timeout=5, check=True).stdout.strip()
            dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                                   capture_output=True, text=True, timeout=5).stdout.strip()
            return rev + ("+dirty" if dirty else "")
        except (OSError, subprocess.SubprocessError):
            continue
    return "unknown"
