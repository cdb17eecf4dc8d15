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
import sys
import time
from pathlib import Path

import pandas as pd
from tqdm import tqdm

from . import records
from . import task as tasks
from .configs import kind_of, normalize, register, validate, writable_dir
from .errors import InputError

#: Config keys that say which slice of the sweep a job runs; left out of the ``config`` column.
SLICE_KEYS = ("n", "chunk")
#: The config groups that may change a record (each world names its own, :attr:`~ppp_jax.task.Task.record_groups`):
#: hashed (``config_hash``) to decide what a rerun resumes.
RECORD_GROUPS = ("generator", "planner", "experiment")
#: Experiment keys that only say how much of the sweep to run (or, ``allow_errors``, how it exits):
#: changing them extends (or shrinks) a sweep, and a rerun resumes the records it shares with the
#: earlier one.
BOOKKEEPING_KEYS = ("n_values", "problems_per_n", "chunks", "modes", "allow_errors")
register()  # the schema, for any compose of conf/ after this import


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


def record_config(cfg: dict) -> dict:
    """What of ``cfg`` changes a record: the generator, the planner and its options (costs, limit),
    and the experiment less its bookkeeping; defaults filled in and typed as the world's schema says,
    so an omitted default, ``eps=4`` and ``eps=4.0`` hash alike. Not ``out_dir``, ``progress``, the
    tables' settings, the slice, nor the backend (every backend gives identical records). The
    world's :attr:`~ppp_jax.task.Task.late_defaults`, ``null_defaults`` and ``hashed_as`` keep the
    hash of records written before its keys changed."""
    task = tasks.get(kind_of(cfg))
    body = normalize({"experiment": {}, **{g: cfg.get(g) or {} for g in task.record_groups}}, strict=False)
    body["experiment"] = {k: v for k, v in body["experiment"].items() if k not in BOOKKEEPING_KEYS}
    for group, late in task.late_defaults.items():
        body[group] = {k: v for k, v in body[group].items() if not (k in late and v == late[k])}
    for group, nulls in task.null_defaults.items():
        body[group].update({k: v for k, v in nulls.items() if body[group].get(k, v) is None})
    for group, then in task.hashed_as.items():
        body[group] = {**then, **body[group]}
    return body


def config_digest(cfg: dict) -> str:
    """The ``config_hash`` of the records ``cfg`` makes (see :func:`record_config`)."""
    return records.config_hash(record_config(cfg))


def run(cfg: dict) -> pd.DataFrame:
    """Run every ``(n, chunk)`` slice of the job; returns all its records (new and resumed).

    The config is checked first (:func:`ppp_jax.configs.validate`) and every record file of the
    job read (a corrupt one or one of another config is refused) before any problem is planned.
    """
    cfg = validate(cfg)
    out_dir = Path(cfg["out_dir"])
    task = tasks.get(kind_of(cfg))
    digest = config_digest(cfg)
    slices = [(n, chunk, out_dir / f"n{n}" / f"chunk{chunk}.parquet") for n, chunk in job_slices(cfg)]
    done = {path: _resume(path, cfg, digest, task.columns) for _, _, path in slices}
    for _, _, path in slices:
        writable_dir(path.parent, "out_dir")
    backend = task.open_backend(cfg["backend"]["name"])
    prepare = getattr(task, "prepare", None)  # e.g. compile the kernels before the first problem
    if prepare is not None and any(len(done[path]) < _expected_rows(cfg, chunk) for _, chunk, path in slices):
        prepare(cfg, _stderr if cfg.get("progress", True) else None)
    frames = [run_slice(cfg, n, chunk, path, backend, done[path]) for n, chunk, path in slices]
    df = pd.concat(frames, ignore_index=True) if frames else records.empty(columns_of(cfg))
    line = error_summary(df)
    if line:
        print(f"ppp-jax sweep: {line}", file=sys.stderr, flush=True)
    return df


def error_summary(df: pd.DataFrame) -> str | None:
    """``3 of 16 rows are errors; first: n=3 index 1 graph: RuntimeError: ...``, or None without errors."""
    bad = df[df["status"] == "error"] if len(df) else df
    if not len(bad):
        return None
    first = bad.sort_values(["n", "index"], kind="stable").iloc[0]
    noun = "row is an error" if len(bad) == 1 else "rows are errors"
    return (
        f"{len(bad)} of {len(df)} {noun}; first: n={first['n']} index {first['index']} {first['mode']}: "
        f"{first['reason']}"
    )


def check_existing(cfg: dict) -> None:
    """Read every record file of the experiment's slices under ``out_dir`` (every ``(n, chunk)``, not
    only this job's) as a rerun would, so a sweep refuses records of another config, or a corrupt
    file, before its first job runs (``ppp_jax.sweep.check_command_line``). ``cfg`` is validated."""
    digest = config_digest(cfg)
    columns = columns_of(cfg)
    for n, chunk in job_slices({**cfg, "n": None, "chunk": None}):
        _resume(Path(cfg["out_dir"]) / f"n{n}" / f"chunk{chunk}.parquet", cfg, digest, columns, quiet=True)


def _expected_rows(cfg: dict, chunk: int) -> int:
    """The rows a finished ``chunk`` holds: one per problem and mode."""
    return len(chunk_indices(cfg, chunk)) * len(cfg["experiment"]["modes"])


def _stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def run_slice(
    cfg: dict, n: int, chunk: int, path: Path, backend: object, done: pd.DataFrame | None = None
) -> pd.DataFrame:
    """Run the problems of one ``(n, chunk)``, resuming from ``path`` (or the rows ``done`` read
    from it) and rewriting it as it goes."""
    task = tasks.get(kind_of(cfg))
    columns = dict(task.columns)
    digest = config_digest(cfg)
    if done is None:
        done = _resume(path, cfg, digest, columns)
    indices = chunk_indices(cfg, chunk)
    done = done[done["index"].isin(list(indices))]  # rows of another chunking are re-run where they belong
    modes = list(cfg["experiment"]["modes"])
    rows = done.to_dict("records")
    finished = {(int(r["index"]), r["mode"]) for r in rows}
    todo = [i for i in indices if any((i, m) not in finished for m in modes)]
    t0 = time.perf_counter()
    label = f"n={n} chunk={chunk}"
    run_index = task.runner(cfg, n, chunk, digest, backend, todo)
    for index in tqdm(todo, desc=label, unit="problem", leave=False, disable=not cfg.get("progress", True)):
        rows += [row for row in run_index(index) if (index, row["mode"]) not in finished]
        records.write(records.frame(rows, columns), path)
    df = records.frame(rows, columns) if rows else records.empty(columns)
    if not path.exists() or not todo:
        records.write(df, path)
    solved = int((df["status"] == "solved").sum()) if len(df) else 0
    errors = int((df["status"] == "error").sum()) if len(df) else 0
    print(
        f"[job] {label}: {len(df)} rows ({len(todo)} problems planned, {len(done)} rows resumed), "
        f"{solved} solved, {errors} errors, {time.perf_counter() - t0:.1f}s -> {path}",
        flush=True,
    )
    return df


def _resume(path: Path, cfg: dict, digest: str, columns: dict[str, str], quiet: bool = False) -> pd.DataFrame:
    """The records already in ``path`` (none if absent), all of the current config.

    Rows hashed the old way (the whole config) are migrated: their ``config`` column is hashed
    again as :func:`config_digest` does and, when it matches, their ``config_hash`` rewritten. An
    unreadable file is refused by name, or with ``resume=redo-corrupt`` dropped and re-run. With
    ``resume=redo-errors`` the error rows are dropped (and re-run), and so are the rows of another
    config when they are all errors (a failed run); otherwise such rows are refused with that advice.
    """
    if not path.exists():
        return records.empty(columns)
    try:
        df = records.read([path])
    except Exception as err:  # noqa: BLE001 - pyarrow/pandas raise many types for a bad file
        if cfg.get("resume", "check") == "redo-corrupt":
            if not quiet:
                print(f"[job] {path}: unreadable records ({_first_line(err)}): re-running them", flush=True)
            return records.empty(columns)
        raise InputError(
            f"the records cannot be read ({_first_line(err)}): remove the file, or run "
            "again with resume=redo-corrupt to re-run its problems",
            str(path),
        ) from None
    redo = cfg.get("resume", "check") == "redo-errors"
    stale = sorted(set(df["config_hash"]) - {digest})
    for old in stale:
        rows = df["config_hash"] == old
        then = _stored_config(df.loc[rows, "config"].iloc[0])
        if then is not None and config_digest(then) == digest:
            df.loc[rows, "config_hash"] = digest  # a record of the old hashing, same meaning
            continue
        errors_only = bool((df.loc[rows, "status"] == "error").all())
        if redo and errors_only:
            df = df[~rows]  # a failed run of another config: its problems are run again
            continue
        changed = _changes(record_config(then), record_config(cfg)) if then is not None else []
        what = f" ({'; '.join(changed[:3])})" if changed else ""
        advice = (
            (
                "they are all error rows: run again with resume=redo-errors to replace them, or pick "
                "another out_dir"
            )
            if errors_only
            else "remove them or pick another out_dir"
        )
        raise ConfigMismatch(
            f"records there were made with another configuration{what} (hash {old[:12]}, now "
            f"{digest[:12]}): {advice}",
            str(path),
        )
    if redo:
        df = df[df["status"] != "error"]
    for column in columns:  # records made before a column was added: missing there (NA), not an error
        if column not in df.columns:
            df[column] = None
    return df.reset_index(drop=True)


def _first_line(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return f"{type(err).__name__}: {text[0] if text else ''}".rstrip(": ")


def _stored_config(text: object) -> dict | None:
    try:
        config = json.loads(str(text))
    except ValueError:
        return None
    return config if isinstance(config, dict) and all(g in config for g in RECORD_GROUPS) else None


def _changes(then: dict, now: dict, prefix: str = "") -> list[str]:
    """``key: old -> new`` for every leaf that differs between two record configs."""
    out = []
    for key in sorted(set(then) | set(now)):
        a, b = then.get(key), now.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            out += _changes(a, b, f"{prefix}{key}.")
        elif a != b:
            out.append(f"{prefix}{key}: {a!r} -> {b!r}")
    return out


def columns_of(cfg: dict) -> dict[str, str]:
    """The record schema of the config's task."""
    return dict(tasks.get(kind_of(cfg)).columns)


def base_row(
    cfg: dict, columns: dict[str, str], n: int, chunk: int, index: int, seed: int, digest: str
) -> dict:
    """A record of problem ``index`` before it is run: the slice, the provenance, every counter at
    zero (int64 columns 0, float64 columns 0.0), everything else None; only ``columns`` are kept."""
    row: dict = {
        k: 0 if t.lower() == "int64" else 0.0 if t == "float64" else None for k, t in columns.items()
    }
    row.update(
        experiment=cfg["experiment"]["name"],
        config_hash=digest,
        n=n,
        chunk=chunk,
        index=index,
        seed=seed,
        planner=(cfg.get("planner") or {}).get(
            "name"
        ),  # a world may name its own (tabletop: the task planner)
        backend=cfg["backend"]["name"],
        config=json.dumps({k: v for k, v in cfg.items() if k not in SLICE_KEYS}, sort_keys=True, default=str),
        versions=records.versions(),
        git_revision=records.git_revision(),
    )
    return {k: v for k, v in row.items() if k in columns}
