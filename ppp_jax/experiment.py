"""One sweep job, Hydra-free: generate a chunk of problems, plan each in every mode, write records.

``run(cfg)`` takes the resolved config (a plain dict, see ``conf/``) and returns the records
DataFrame of the job; ``experiments/sweep.py`` is the thin Hydra entry point over it. A job writes
its rows atomically to ``<out_dir>/n<N>/chunk<C>.parquet`` after every problem (so a killed job
loses at most the problem in flight, and no other job's rows), skips problems that are already
recorded with the same config (resume), and refuses records made with a different config.
"""

from __future__ import annotations

import json
import time
from dataclasses import fields
from pathlib import Path

import pandas as pd
from tqdm import tqdm

from . import records
from .backends import Backend, MemoBackend, get_backend
from .errors import InputError
from .generate import GenerationError, GeneratorConfig, random_problem
from .planners.precedence import graph_queries
from .queries import Costs
from .simulate import replay
from .world import Problem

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


def generator_config(cfg: dict, n: int) -> GeneratorConfig:
    known = {f.name for f in fields(GeneratorConfig)}
    values = {k: v for k, v in cfg["generator"].items() if k in known}
    unknown = sorted(set(cfg["generator"]) - known - {"name"})
    if unknown:
        raise InputError(f"unknown generator settings {unknown}", "generator")
    values["shapes"] = tuple((k, float(v)) for k, v in dict(values.get("shapes", {})).items()) or \
        GeneratorConfig.shapes
    return GeneratorConfig(**{**values, "movables": n})


def run(cfg: dict) -> pd.DataFrame:
    """Run every ``(n, chunk)`` slice of the job; returns all its records (new and resumed)."""
    out_dir = Path(cfg["out_dir"])
    backend = get_backend(cfg["backend"]["name"])
    frames = []
    for n, chunk in job_slices(cfg):
        frames.append(run_slice(cfg, n, chunk, out_dir / f"n{n}" / f"chunk{chunk}.parquet", backend))
    return pd.concat(frames, ignore_index=True) if frames else records.empty()  # one kind per experiment


def run_slice(cfg: dict, n: int, chunk: int, path: Path, backend: Backend) -> pd.DataFrame:
    """Run the problems of one ``(n, chunk)``, resuming from ``path`` and rewriting it as it goes."""
    kind = cfg["experiment"].get("kind", "ppp")
    columns = records.SCHEMAS[kind]
    body = {k: v for k, v in cfg.items() if k not in SLICE_KEYS}
    digest = records.config_hash(body)
    done = _resume(path, digest, columns)
    modes = list(cfg["experiment"]["modes"])
    rows = done.to_dict("records")
    finished = {(int(r["index"]), r["mode"]) for r in rows}
    todo = [i for i in chunk_indices(cfg, chunk) if any((i, m) not in finished for m in modes)]
    t0 = time.perf_counter()
    label = f"n={n} chunk={chunk}"
    run_index = _ppp_runner(cfg, n, chunk, digest, backend, todo) if kind == "ppp" else \
        _tabletop_runner(cfg, n, chunk, digest)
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


def _ppp_runner(cfg: dict, n: int, chunk: int, digest: str, backend: Backend, todo: list[int]):
    """Rows of PPP problem ``index`` (every mode); the chunk's precedence graphs come in one batch.

    The batch's time is split among the problems by their number of graph queries and added to the
    precedence (and total) time of every run that used the graphs, so Table IV stays comparable.
    """
    memo = MemoBackend(backend)
    problems = {i: make_problem(cfg, n, i, memo) for i in todo}
    share: dict[int, float] = {}
    if cfg["experiment"].get("batch_across_problems", True):
        queries = {i: graph_queries(p, p.start) for i, p in problems.items() if isinstance(p, Problem)}
        t0 = time.perf_counter()
        memo.prefetch([q for qs in queries.values() for q in qs])
        spent = time.perf_counter() - t0
        total = sum(len(qs) for qs in queries.values()) or 1
        share = {i: spent * len(qs) / total for i, qs in queries.items()}

    def rows(index: int) -> list[dict]:
        out = plan_one(cfg, n, chunk, index, digest, memo, problems[index])
        for row in out:
            if row.get("is_pushable_calls", 0) and index in share:
                row["precedence_s"] += share[index]
                row["total_s"] += share[index]
        return out

    return rows


def _tabletop_runner(cfg: dict, n: int, chunk: int, digest: str):
    """Rows of Lee & Kim scene ``index`` with ``n`` objects (one per method), every plan replayed."""
    from .tabletop.generate import object_scene, room_from_config
    from .tabletop.simulate import replay as replay_scene
    from .tabletop.tamp import TABLETOP_COUNTERS, retrieve

    exp = cfg["experiment"]
    room = room_from_config(exp.get("room") or {})

    def rows(index: int) -> list[dict]:
        seed = int(exp["seed"]) + index
        base = _base_row(cfg, n, chunk, index, seed, digest, records.TABLETOP_COLUMNS)
        base["planner"] = exp.get("task_planner", "pyperplan")
        base.update({k: 0 if records.TABLETOP_COLUMNS[k] == "int64" else 0.0 for k in TABLETOP_COUNTERS})
        try:
            scene = object_scene(n, seed, room)
        except Exception as err:  # noqa: BLE001 - a failing scene becomes error rows
            return [{**base, "mode": m, "status": "error", "reason": f"{type(err).__name__}: {err}"}
                    for m in exp["modes"]]
        out = []
        for method in exp["modes"]:
            row = {**base, "mode": method, "problem": scene.name, "problem_hash": scene.digest,
                   "problem_json": json.dumps(scene.to_dict())}
            t0 = time.perf_counter()
            try:
                result = retrieve(scene, method, base["planner"], cfg["backend"]["name"], seed=seed)
            except Exception as err:  # noqa: BLE001
                out.append({**row, "status": "error", "reason": f"{type(err).__name__}: {err}",
                            "total_s": time.perf_counter() - t0})
                continue
            check = replay_scene(scene, result.steps, require_goal=result.status == "solved")
            out.append({**row, **result.counts(), "status": result.status, "reason": result.reason,
                        "total_s": time.perf_counter() - t0, "plan_valid": check.ok})
        return out

    return rows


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


def make_problem(cfg: dict, n: int, index: int, backend: Backend) -> Problem | str:
    """Problem ``index`` of ``n`` movables, or why it could not be made (an error row's reason)."""
    exp = cfg["experiment"]
    try:
        if exp.get("fail_index") is not None and int(exp["fail_index"]) == index:
            raise RuntimeError(f"injected failure at problem {index}")
        return random_problem(generator_config(cfg, n), int(exp["seed"]) + index, backend=backend,
                              name=f"n{n}-{index:04d}")
    except (GenerationError, InputError, RuntimeError, ValueError) as err:
        return f"{type(err).__name__}: {err}"


def plan_one(cfg: dict, n: int, chunk: int, index: int, digest: str, backend: Backend,
             problem: Problem | str) -> list[dict]:
    """The records of one problem, one per mode; failures become rows, never exceptions."""
    exp = cfg["experiment"]
    base = _base_row(cfg, n, chunk, index, int(exp["seed"]) + index, digest)
    if isinstance(problem, str):
        return [{**base, "mode": mode, "status": "error", "reason": problem} for mode in exp["modes"]]
    labels = _exact_labels(problem, backend, cfg) if exp.get("exact_labels") else {}
    return [{**base, **labels, **_plan_row(problem, mode, cfg, backend)} for mode in exp["modes"]]


def _base_row(cfg: dict, n: int, chunk: int, index: int, seed: int, digest: str,
              columns: dict[str, str] = records.COLUMNS) -> dict:
    row: dict = {k: None for k in columns}
    row.update(
        experiment=cfg["experiment"]["name"], config_hash=digest, n=n, chunk=chunk, index=index, seed=seed,
        planner=cfg["planner"]["name"], backend=cfg["backend"]["name"], moves="",
        config=json.dumps({k: v for k, v in cfg.items() if k not in SLICE_KEYS}, sort_keys=True, default=str),
        versions=records.versions(), git_revision=records.git_revision(),
    )
    zeros = ("plan_calls", "backtracks", "push_c_path_calls", "contact_queries", "is_pushable_calls",
             "perturbed_movables", "perturbation_pushes", "limit", "attempt", "clearances", "duplicated",
             "rounds", "steps")
    row.update({k: 0 for k in zeros if k in columns})
    row.update({k: 0.0 for k in ("precedence_s", "perturb_s", "search_s", "paths_s", "total_s") if k in columns})
    return {k: v for k, v in row.items() if k in columns}


def _plan_row(problem: Problem, mode: str, cfg: dict, backend: Backend) -> dict:
    from .planners import plan_problem

    planner = cfg["planner"]
    n = len(problem.movables)
    limit = planner.get("limit") or n**3
    costs = Costs(int(planner.get("transit_cost", 1)), int(planner.get("push_cost", 1)))
    row = {"mode": mode, "problem": problem.name, "problem_hash": problem.digest, "limit": limit,
           "attempt": int(problem.meta.get("attempt", 0)), "problem_json": json.dumps(problem.to_dict())}
    t0 = time.perf_counter()
    try:
        result = plan_problem(problem, planner=planner["name"], backend=backend, costs=costs, limit=limit,
                              null_graph=(mode == "null"), eps=float(planner.get("eps", 3.0)))
    except Exception as err:  # noqa: BLE001 - a failing problem becomes an error row
        return {**row, "status": "error", "reason": f"{type(err).__name__}: {err}",
                "total_s": time.perf_counter() - t0, "problem_class": "unsolved"}
    total = time.perf_counter() - t0
    row.update(status=result.status, problem_class=result.problem_class, reason=result.reason,
               moves=result.moves if result.status == "solved" else "", total_s=total,
               graph_acyclic=result.facts.get("graph_acyclic"))
    row.update({k: int(v) for k, v in result.counters.items() if k in records.COLUMNS})
    row.update({k: float(v) for k, v in result.timings.items() if k in records.COLUMNS and k != "total_s"})
    if result.status == "solved":
        row["plan_valid"] = replay(problem, result.moves).ok
    return row


def _exact_labels(problem: Problem, backend: Backend, cfg: dict) -> dict:
    """The exact planner's true class of a tiny problem (NA when it is too big to label)."""
    from .planners import plan_problem

    try:
        result = plan_problem(problem, planner="exact", backend=backend,
                              state_budget=int(cfg["experiment"].get("exact_budget", 2_000_000)))
    except InputError:
        return {}
    solvable = result.status == "solved"
    return {"exact_solvable": solvable, "exact_linear": result.problem_class in ("linear", "flat")}
