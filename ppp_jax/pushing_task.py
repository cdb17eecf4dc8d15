"""The pushing world as a sweep task: random rearrangement problems planned by PPP in two modes.

``experiment.kind: ppp``. A job generates the problems of its ``(n, chunk)`` slice, plans each
with the maximal precedence graph (mode ``graph``) and with the null graph (mode ``null``), all
these searches side by side so each backend call carries the queries of every one of them
(:func:`plan_chunk`), replays every plan in the simulator, and writes
one record per (problem, mode) with the columns :data:`COLUMNS` (a contract, docs/sweeps.md). Its
tables are the paper's Tables II-IV (:mod:`ppp_jax.paper_tables`), its figures :mod:`ppp_jax.plots`;
its config schema is :mod:`ppp_jax.pushing_conf`.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import fields
from typing import NamedTuple

import numpy as np
import pandas as pd

from . import pushing_conf
from . import records as rec
from . import task as tasks
from .backends import BACKENDS, Backend, MemoBackend
from .errors import InputError
from .experiment import base_row
from .generate import (
    MAX_MOVABLES,
    SHAPES,
    GenerationError,
    GeneratorConfig,
    dead_start,
    random_problem,
    rooms_and_corridors,
)
from .planners.exact import DEFAULT_STATE_BUDGET
from .planners.options import PlannerOptions
from .planners.result import PlanResult
from .planners.run import plan_steps
from .planners.scheduler import Finished, Steps, schedule
from .simulate import replay
from .task import Rows
from .vocab import PAPER_NS
from .world import Problem, Shape

MODES = pushing_conf.MODES  # graph (maximal precedence graph) | null (null graph)

#: The records' columns: column name -> pandas dtype, the shared ones (records.BASE_COLUMNS) by name.
#: Counters are the paper's (Section VIII); times are seconds.
COLUMNS: dict[str, str] = rec.schema(
    "experiment",
    "config_hash",
    "n",  # number of movables
    "chunk",
    "index",
    "seed",
    {"attempt": "int64"},  # generator attempt that passed the filters
    "problem",
    "problem_hash",  # Problem.digest
    "mode",
    "planner",
    "backend",
    "status",
    {"problem_class": "string"},  # linear | eps-linear | unsolved | ... (planners.result.CLASSES)
    "reason",
    {
        "graph_acyclic": "boolean",  # the maximal precedence graph of the start is cycle-free
        "plan_calls": "int64",
        "backtracks": "int64",
        "push_c_path_calls": "int64",
        "contact_queries": "int64",
        "is_pushable_calls": "int64",
        "perturbed_movables": "int64",
        "perturbation_pushes": "int64",
        "limit": "int64",  # the Plan() call limit in force
        "precedence_s": "float64",
        "perturb_s": "float64",
        "search_s": "float64",
        "paths_s": "float64",
    },
    "total_s",
    {
        "exact_solvable": "boolean",  # the exact planner's label (NA unless the experiment asks for it)
        "exact_linear": "boolean",  # some permutation of non-preemptive pushes solves it (exact label)
        "moves": "string",  # the LURD plan ("" unless solved)
    },
    "plan_valid",
    "problem_json",
    "config",
    "versions",
    "git_revision",
    {
        # added by issue 10 (older records lack them; readers treat them as missing)
        "contacts": "string",  # Plan()'s contact mode: components | all | literal (vocab.CONTACTS_MODES)
        "dead_ends": "boolean",  # Plan() memoized failed subtrees (beyond the paper)
        "failure": "string",  # why LPLAN/ELPLAN found no plan (vocab.FAILURES), NA when solved
        "branches": "Int64",  # recursions Plan() made (push_c_path_calls counts every contact examined)
        "dead_end_skips": "Int64",  # recursions the dead-end memo saved
        "kernel_s": "float64",  # time in backend queries (a part of the four times above)
        # added by issue 15
        "learn": "boolean",  # Plan() learned ordering constraints from its failures (beyond the paper)
        # added by issue 24
        "dead_start": "boolean",  # the start is proven unsolvable: movables that can never move, off goal
        "select": "string",  # how Select() broke beta ties: nearest | random | best (vocab.SELECT_MODES)
    },
)


def generator_config(cfg: dict, n: int) -> GeneratorConfig:
    """The generator's settings of ``cfg`` for ``n`` movables, every one checked (its range, its type,
    and that the map it draws can hold the movables); InputError naming the key (``generator.rooms``)."""
    from .configs import float_in, int_in

    gen = dict(cfg["generator"])
    known = {f.name for f in fields(GeneratorConfig)}
    unknown = sorted(set(gen) - known - {"name"})
    if unknown:
        raise InputError(
            f"unknown generator setting (known: {', '.join(sorted(known - {'movables'}))})",
            f"generator.{unknown[0]}",
        )
    defaults = GeneratorConfig()
    value = {k: gen.get(k, getattr(defaults, k)) for k in known - {"movables"}}

    def pair(key: str, lo: int) -> tuple[int, int]:
        got = value[key]
        if not isinstance(got, list | tuple) or len(got) != 2:
            raise InputError(f"must be a pair of integers [a, b], got {got!r}", f"generator.{key}")
        return (int_in(got[0], f"generator.{key}", lo), int_in(got[1], f"generator.{key}", lo))

    rooms, room_size = pair("rooms", 1), pair("room_size", 1)
    if room_size[0] > room_size[1]:
        raise InputError(f"must be [smallest, largest], got {list(room_size)}", "generator.room_size")
    for key, count in (("height", rooms[0]), ("width", rooms[1])):
        least = 2 + 3 * count  # the border, and three cells a room at least
        if int_in(value[key], f"generator.{key}", 1) < least:
            raise InputError(
                f"must be at least {least} for {count} rooms across it (3 cells a room and the "
                f"border), got {value[key]!r}",
                f"generator.{key}",
            )
    shapes = value["shapes"]
    shapes = dict(shapes) if isinstance(shapes, dict) else dict(shapes or ())
    if not shapes:
        raise InputError(
            f"must give at least one shape a weight (shapes: {', '.join(SHAPES)})", "generator.shapes"
        )
    for name, weight in shapes.items():
        if name not in SHAPES:
            raise InputError(f"unknown shape (known: {', '.join(SHAPES)})", f"generator.shapes.{name}")
        float_in(weight, f"generator.shapes.{name}", 0)
    if not sum(float(w) for w in shapes.values()) > 0:
        raise InputError("the weights must not all be 0", "generator.shapes")
    int_in(value["corridor_width"], "generator.corridor_width", 1)
    float_in(value["extra_doors"], "generator.extra_doors", 0, 1)
    float_in(value["narrow_bias"], "generator.narrow_bias", -1)
    float_in(value["robot_goal_probability"], "generator.robot_goal_probability", 0, 1)
    int_in(value["max_attempts"], "generator.max_attempts", 1)
    if value["goal_radius"] is not None:
        int_in(value["goal_radius"], "generator.goal_radius", 0)
    for key in ("repair_rounds", "corridor_margin", "wall_margin"):
        int_in(value[key], f"generator.{key}", 0)
    int_in(n, "experiment.n_values", 1, MAX_MOVABLES)
    config = GeneratorConfig(
        **{**value, "shapes": tuple((k, float(v)) for k, v in shapes.items()), "movables": n}
    )
    walls = rooms_and_corridors(
        np.random.default_rng([int(cfg["experiment"].get("seed", 0)), 0]),
        config.height,
        config.width,
        config.rooms,
        config.room_size,
        config.corridor_width,
        config.extra_doors,
    )
    need = n * min(len(SHAPES[k]) for k, w in shapes.items() if float(w) > 0) + 1  # n of the smallest shape
    if int((~walls).sum()) < need:
        raise InputError(
            f"its {config.height}x{config.width} map of {rooms[0]}x{rooms[1]} rooms has "
            f"{int((~walls).sum())} free cells, too few for {n} movables and the robot: make it "
            f"bigger or n smaller",
            "generator",
        )
    return config


def runner(cfg: dict, n: int, chunk: int, digest: str, backend: Backend, todo: Sequence[int]) -> Rows:
    """Rows of PPP problem ``index`` (every mode).

    With ``experiment.batch_across_problems`` (the default) the searches of every problem of the
    chunk, both modes, run side by side (:func:`plan_chunk`, all of them at the first call), so each
    backend call carries the queries of every active search; without it, problem by problem, the
    same code with a chunk of one. IsPushable answers are shared by the chunk (generation included).
    """
    memo = MemoBackend(backend)
    problems = {i: make_problem(cfg, n, i, memo) for i in todo}
    batched = bool(cfg["experiment"].get("batch_across_problems", True))
    ready: dict[int, list[dict]] = {}

    def rows(index: int) -> list[dict]:
        if index not in ready:
            chunk_problems = problems if batched else {index: problems[index]}
            ready.update(plan_chunk(cfg, n, chunk, digest, memo, chunk_problems))
        return ready.pop(index)

    return rows


def make_problem(cfg: dict, n: int, index: int, backend: Backend) -> Problem | str:
    """Problem ``index`` of ``n`` movables, or why it could not be made (an error row's reason)."""
    exp = cfg["experiment"]
    try:
        if exp.get("fail_index") is not None and int(exp["fail_index"]) == index:
            raise RuntimeError(f"injected failure at problem {index}")
        return random_problem(
            generator_config(cfg, n), int(exp["seed"]) + index, backend=backend, name=f"n{n}-{index:04d}"
        )
    except (GenerationError, InputError, RuntimeError, ValueError) as err:
        return f"{type(err).__name__}: {err}"


def plan_one(
    cfg: dict, n: int, chunk: int, index: int, digest: str, backend: Backend, problem: Problem | str
) -> list[dict]:
    """The records of one problem, one per mode; failures become rows, never exceptions."""
    return plan_chunk(cfg, n, chunk, digest, backend, {index: problem})[index]


def plan_chunk(
    cfg: dict, n: int, chunk: int, digest: str, backend: Backend, problems: Mapping[int, Problem | str]
) -> dict[int, list[dict]]:
    """The records of ``problems`` (index -> problem, or why it could not be made), one per mode, from
    ONE :func:`~ppp_jax.planners.scheduler.schedule` of all their searches; failures become rows.

    The records do not depend on which problems share the chunk, except for their times.
    """
    return plan_chunks([Chunk(cfg, n, chunk, digest, problems)], backend)[0]


class Chunk(NamedTuple):
    """The problems of one chunk of a job (:func:`plan_chunk`'s arguments but the backend)."""

    cfg: dict
    n: int
    chunk: int
    digest: str
    problems: Mapping[int, Problem | str]


def plan_chunks(chunks: Sequence[Chunk], backend: Backend) -> list[dict[int, list[dict]]]:
    """:func:`plan_chunk` of each of ``chunks``, every search of all of them in ONE schedule (each
    backend call carries the queries of every chunk's active searches); the records do not depend
    on how the problems are grouped, except for their times."""
    outs: list[dict[int, list[dict]]] = []
    heads, searches = [], []
    for cfg, n, chunk, digest, problems in chunks:
        exp = cfg["experiment"]
        out: dict[int, list[dict]] = {}
        outs.append(out)
        for index, problem in problems.items():
            base = {**base_row(cfg, COLUMNS, n, chunk, index, int(exp["seed"]) + index, digest), "moves": ""}
            if cfg["planner"].get("name") in ("lplan", "elplan"):
                base.update(_search_options(cfg["planner"]))
            if isinstance(problem, str):
                out[index] = [
                    {**base, "mode": mode, "status": "error", "reason": problem} for mode in exp["modes"]
                ]
                continue
            labels = _exact_labels(problem, backend, cfg) if exp.get("exact_labels") else {}
            out[index] = []
            for mode in exp["modes"]:
                heads.append((out, problem, index, {**base, **labels, **_row_head(problem, mode, cfg)}))
                searches.append(_plan_search(problem, mode, cfg, backend.name))
    for (out, problem, index, head), done in zip(heads, schedule(searches, backend), strict=True):
        out[index].append({**head, **_result_row(problem, done)})
    return outs


def _row_head(problem: Problem, mode: str, cfg: dict) -> dict:
    """The columns of a record known before planning."""
    return {
        "mode": mode,
        "problem": problem.name,
        "problem_hash": problem.digest,
        "limit": _limit(problem, cfg),
        "attempt": int(problem.meta.get("attempt", 0)),
        "problem_json": json.dumps(problem.to_dict()),
        "dead_start": bool(dead_start(problem)),
    }


def _limit(problem: Problem, cfg: dict) -> int:
    return cfg["planner"].get("limit") or len(problem.movables) ** 3


def _plan_search(problem: Problem, mode: str, cfg: dict, backend_name: str) -> Steps[PlanResult]:
    """The resumable search planning ``problem`` in ``mode`` with the config's planner and options."""
    options = PlannerOptions.from_config(cfg["planner"])
    limit = _limit(problem, cfg)
    return plan_steps(
        problem, cfg["planner"]["name"], backend_name, options, limit=limit, null_graph=mode == "null"
    )


def _result_row(problem: Problem, done: Finished[PlanResult]) -> dict:
    """The columns a finished search gives a record;
    ``total_s`` and ``kernel_s`` are the search's own time and its share of the backend calls."""
    if done.error is not None:  # bad input to the planner: an error row
        err = done.error
        return {
            "status": "error",
            "reason": f"{type(err).__name__}: {err}",
            "total_s": done.seconds,
            "problem_class": "unsolved",
        }
    result = done.value
    assert result is not None
    result.timings["kernel_s"] = done.kernel_s
    row = dict(
        status=result.status,
        problem_class=result.problem_class,
        reason=result.reason,
        failure=result.failure,
        moves=result.moves if result.status == "solved" else "",
        total_s=done.seconds,
        graph_acyclic=result.facts.get("graph_acyclic"),
    )
    row.update({k: int(v) for k, v in result.counters.items() if k in COLUMNS})
    row.update({k: float(v) for k, v in result.timings.items() if k in COLUMNS and k != "total_s"})
    if result.status == "solved":
        row["plan_valid"] = replay(problem, result.moves).ok
    return row


def _search_options(planner: dict) -> dict:
    """The planner config's Plan() options (``contacts``, ``dead_ends``, ``learn``) and ELPLAN's
    Select() tie-break (``select``), defaults filled in (record columns of the same names)."""
    options = PlannerOptions.from_config(planner)
    return {k: getattr(options, k) for k in ("contacts", "dead_ends", "learn", "select")}


def _exact_labels(problem: Problem, backend: Backend, cfg: dict) -> dict:
    """The exact planner's true class of a tiny problem (NA when it is too big to label)."""
    from .planners import plan_problem

    try:
        result = plan_problem(
            problem,
            planner="exact",
            backend=backend,
            state_budget=int(cfg["experiment"].get("exact_budget", DEFAULT_STATE_BUDGET)),
        )
    except InputError:
        return {}
    solvable = result.status == "solved"
    return {"exact_solvable": solvable, "exact_linear": result.problem_class in ("linear", "flat")}


class PushingTask:
    """The pushing world's :class:`~ppp_jax.task.Task`."""

    kind = pushing_conf.KIND
    modes = MODES
    columns = COLUMNS
    backends = BACKENDS
    title = "# PPP experiments: Tables II-IV"
    record_groups = ("generator", "planner", "experiment")
    late_defaults = pushing_conf.LATE
    null_defaults = pushing_conf.NULL
    hashed_as = pushing_conf.HASHED_AS

    @property
    def required(self) -> tuple[str, ...]:
        from .paper_tables import REQUIRED

        return REQUIRED

    @property
    def specs(self) -> Mapping:
        from .paper_tables import SPECS

        return SPECS

    def resolve_backend(self, name: str, key: str) -> str:
        from .budget import resolve_backend

        return resolve_backend(name, self.backends, key)

    def open_backend(self, name: str) -> Backend:
        from . import kernels
        from .backends import get_backend

        kernels.configure()  # JAX's process settings, applied if a JAX kernel runs
        return get_backend(name)

    def runner(
        self, cfg: dict, n: int, chunk: int, digest: str, backend: Backend, todo: Sequence[int]
    ) -> Rows:
        return runner(cfg, n, chunk, digest, backend, todo)

    def validate(self, cfg: dict) -> None:
        """What only this world checks in a sweep config: its planner and options, its generator."""
        from .configs import int_in, one_of
        from .experiment import job_slices
        from .planners import PLANNERS

        planner = cfg["planner"]
        int_in(cfg["experiment"]["exact_budget"], "experiment.exact_budget", 1)
        PlannerOptions.from_config(planner).checked("config")
        one_of(planner["name"], "planner.name", PLANNERS)
        for n in sorted({n for n, _ in job_slices(cfg)}):
            generator_config(cfg, n)

    def prepare(self, cfg: dict, report: Callable[[str], None] | None) -> None:
        """Compile the kernels the job's problems will need before the first one (once per process;
        :mod:`ppp_jax.warmup`): each n's grid bucket, the generator's shapes, the planner's costs."""
        from .experiment import job_slices
        from .warmup import warm

        backend = cfg["backend"]["name"]
        if backend not in ("jax", "numba"):
            return
        gens = [generator_config(cfg, n) for n in sorted({n for n, _ in job_slices(cfg)})]
        shapes = [Shape(SHAPES[name]) for name in dict.fromkeys(k for g in gens for k, _ in g.shapes)]
        planner = cfg["planner"]
        done = warm(
            {(g.height, g.width) for g in gens},
            shapes,
            PlannerOptions.from_config(planner).costs,
            backend,
            report,
        )
        if report is not None and done.asked:
            report(done.describe())

    def tables(
        self, records: pd.DataFrame, bootstrap: int, seed: int, n_values: Iterable[int] | None = None
    ) -> dict[str, pd.DataFrame]:
        from .paper_tables import build_paper_tables

        return build_paper_tables(records, PAPER_NS if n_values is None else n_values, bootstrap, seed)

    def figures(self, tables: Mapping[str, pd.DataFrame]) -> dict:
        from .plots import figures

        return figures(tables)

    def readings(self, records: pd.DataFrame, bootstrap: int, seed: int) -> str:
        """Table II's success per reading of eps and Select() (experiment=paper_sensitivity)."""
        from .sensitivity import sensitivity_markdown, sensitivity_table

        return sensitivity_markdown(sensitivity_table(records[records["status"] != "error"], bootstrap, seed))


TASK = tasks.register(PushingTask())
