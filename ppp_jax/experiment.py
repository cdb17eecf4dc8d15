"""One sweep job, Hydra-free: generate a chunk of problems, plan each in every mode, write records.

The world comes from the config's ``experiment.kind`` through the task seam (:mod:`ppp_jax.task`):
this module knows how a job is sliced, resumed and written, not what a problem is.

``run(cfg)`` takes the resolved config (a plain dict, see ``conf/``) and returns the records
DataFrame of the job; ``experiments/sweep.py`` is the thin Hydra entry point over it. A job writes
its rows atomically to ``<out_dir>/n<N>/chunk<C>.parquet`` after every problem (so a killed job
loses at most the problem in flight, and no other job's rows), skips problems that are already
recorded with the same config (resume), and refuses records made with a different config.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import pandas as pd
from tqdm import tqdm

from . import records
from . import task as tasks
from .backends import Backend, get_backend
from .errors import InputError

#: Config keys that say which slice of the sweep a job runs; they do not change the records'
#: meaning, so they are left out of the config hash.
SLICE_KEYS = ("n", "chunk")


class ConfigMismatch(InputError):
    """Existing records were made with another configuration."""


def job_slices(cfg: dict) -> list[tuple[int, int]]:
    """The ``(n, chunk)`` pairs this job runs: one when both are set, else all of the experiment."""
    exp = cfg["experiment"]
    ns = [cfg["n"]] if cfg.get("n") is not None else list(exp["n_values"])
    chunks = [cfg["chunk"]] if cfg.get("chunk") is not None else list(range(exp["chunks"]))
    return [(int(n), int(c)) for n in ns for c in chunks]


def chunk_indices(cfg: dict, chunk: int) -> range:
    """Problem indices (within one n) of ``chunk``: the problems are cut into equal chunks."""
    exp = cfg["experiment"]
    per = -(-int(exp["problems_per_n"]) // int(exp["chunks"]))
    return range(chunk * per, min(int(exp["problems_per_n"]), (chunk + 1) * per))



def run(cfg: dict) -> pd.DataFrame:
    """Run every ``(n, chunk)`` slice of the job; returns all its records (new and resumed)."""
    out_dir = Path(cfg["out_dir"])
    backend = get_backend(cfg["backend"]["name"])
    frames = []
    for n, chunk in job_slices(cfg):
        frames.append(run_slice(cfg, n, chunk, out_dir / f"n{n}" / f"chunk{chunk}.parquet", backend))
    return pd.concat(frames, ignore_index=True) if frames else records.empty(columns_of(cfg))


def run_slice(cfg: dict, n: int, chunk: int, path: Path, backend: Backend) -> pd.DataFrame:
    """Run the problems of one ``(n, chunk)``, resuming from ``path`` and rewriting it as it goes."""
    task = tasks.get(cfg["experiment"].get("kind", "ppp"))
    columns = dict(task.columns)
    body = {k: v for k, v in cfg.items() if k not in SLICE_KEYS}
    digest = records.config_hash(body)
    done = _resume(path, digest, columns)
    modes = list(cfg["experiment"]["modes"])
    rows = done.to_dict("records")
    finished = {(int(r["index"]), r["mode"]) for r in rows}
    todo = [i for i in chunk_indices(cfg, chunk) if any((i, m) not in finished for m in modes)]
    t0 = time.perf_counter()
    label = f"n={n} chunk={chunk}"
    run_index = task.runner(cfg, n, chunk, digest, backend, todo)
    for index in tqdm(todo, desc=label, unit="problem", leave=False, disable=not cfg.get("progress", True)):
        rows += [row for row in run_index(index) if (index, row["mode"]) not in finished]
        records.write(records.frame(rows, columns), path)
    df = records.frame(rows, columns) if rows else records.empty(columns)
    if not path.exists():
        records.write(df, path)
    solved = int((df["status"] == "solved").sum()) if len(df) else 0
    errors = int((df["status"] == "error").sum()) if len(df) else 0
    print(f"[job] {label}: {len(df)} rows ({len(todo)} problems planned, {len(done)} rows resumed), "
          f"{solved} solved, {errors} errors, {time.perf_counter() - t0:.1f}s -> {path}", flush=True)
    return df




def _resume(path: Path, digest: str, columns: dict[str, str]) -> pd.DataFrame:
    if not path.exists():
        return records.empty(columns)
    df = records.read([path])
    stale = set(df["config_hash"]) - {digest}
    if stale:
        raise ConfigMismatch(
            f"records there were made with another configuration (hash {sorted(stale)[0][:12]}, now "
            f"{digest[:12]}): remove them or pick another out_dir", str(path))
    return df


def columns_of(cfg: dict) -> dict[str, str]:
    """The record schema of the config's task."""
    return dict(tasks.get(cfg["experiment"].get("kind", "ppp")).columns)


def base_row(cfg: dict, columns: dict[str, str], n: int, chunk: int, index: int, seed: int, digest: str) -> dict:
    """A record of problem ``index`` before it is run: the slice, the provenance, every counter at
    zero (int64 columns 0, float64 columns 0.0), everything else None; only ``columns`` are kept."""
    row: dict = {k: 0 if t.lower() == "int64" else 0.0 if t == "float64" else None for k, t in columns.items()}
    row.update(
        experiment=cfg["experiment"]["name"], config_hash=digest, n=n, chunk=chunk, index=index, seed=seed,
        planner=cfg["planner"]["name"], backend=cfg["backend"]["name"], moves="",
        config=json.dumps({k: v for k, v in cfg.items() if k not in SLICE_KEYS}, sort_keys=True, default=str),
        versions=records.versions(), git_revision=records.git_revision(),
    )
    return {k: v for k, v in row.items() if k in columns}

