"""A third world for the tests, defined outside ``ppp_jax``: one box pushed along a corridor.

It brings all its furniture, touching no shared module: its schema (``experiment.corridor_width``,
a setting no other world has; Hydra group ``schema/experiment/corridor``), its record columns (on
``records.BASE_COLUMNS``), its checks, its table and its backend list (the reference backend only,
so ``backend=auto`` resolves to it wherever numba is installed). Its YAML is
``tests/fixtures/corridor_conf/experiment/corridor.yaml``; the Hydra app finds both with
``PPP_JAX_TASKS=tests.corridor_world`` and ``hydra.searchpath=[file://tests/fixtures/corridor_conf]``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ppp_jax import records, tables
from ppp_jax import task as tasks
from ppp_jax.configs import ExperimentConf, int_in, one_of
from ppp_jax.experiment import base_row
from ppp_jax.planners import plan_problem
from ppp_jax.simulate import replay
from ppp_jax.world import Movable, Problem, Shape

KIND = "corridor"
BACKENDS = ("reference",)


@dataclass
class CorridorExperimentConf(ExperimentConf):
    kind: str = KIND
    n_values: list[int] = field(default_factory=lambda: [2, 4])
    modes: list[str] = field(default_factory=lambda: ["walk"])
    #: rows of free floor across the corridor (the box runs along the middle one)
    corridor_width: int = 1


SCHEMA = {"experiment": CorridorExperimentConf}

COLUMNS = records.schema(
    *("experiment", "config_hash", "n", "chunk", "index", "seed", "mode", "planner", "backend"),
    *("status", "reason"),
    {"pushes": "int64", "width": "int64"},
    *("total_s", "plan_valid", "config", "versions", "git_revision"),
)


def corridor(n: int, index: int, width: int = 1) -> Problem:
    """A corridor ``width`` rows wide: the box starts at column 1 + index % 2 of the middle row and
    must reach column n + 2."""
    walls = np.zeros((width + 2, n + 5), dtype=bool)
    walls[0, :] = walls[-1, :] = True
    row = 1 + width // 2
    start = (row, 1 + index % 2)
    return Problem(
        f"corridor{n}-{index}", walls, (row, 0), None, (Movable("A", Shape(((0, 0),)), start, (row, n + 2)),)
    )


def features(group: pd.DataFrame, n: int) -> dict[str, np.ndarray]:
    solved = tables.flag(group["status"] == "solved")
    return {"one": np.ones(len(group)), "solved": solved, "pushes": group["pushes"].to_numpy(float)}


SPEC = tables.Spec(
    "walk",
    "Corridor: pushes per problem",
    "One box pushed along a corridor.",
    (
        tables.count("Problems", "one"),
        tables.percent("Solved", "solved"),
        tables.mean("Average pushes", "pushes", tables.CALLS),
    ),
    features=features,
    paper_ns=(2, 4),
    axis="Corridor length",
    paper={"Average pushes": (2.5, 4.5)},  # a "paper" of its own: the mean over start columns 1 and 2
)


class CorridorTask:
    kind = KIND
    modes = ("walk",)
    columns = COLUMNS
    backends = BACKENDS
    required = ("n", "index", "mode", "status", "pushes")
    title = "# Corridor world"
    specs = {"corridor": SPEC}
    record_groups = ("experiment",)
    late_defaults: dict = {}
    null_defaults: dict = {}
    hashed_as: dict = {}

    def validate(self, cfg):
        int_in(cfg["experiment"]["corridor_width"], "experiment.corridor_width", 1, 9)

    def resolve_backend(self, name, key):
        return BACKENDS[0] if name == "auto" else one_of(name, key, BACKENDS)

    def open_backend(self, name):
        return name

    def runner(self, cfg, n, chunk, digest, backend, todo):
        width = int(cfg["experiment"]["corridor_width"])

        def rows(index):
            t0 = time.perf_counter()
            problem = corridor(n, index, width)
            result = plan_problem(problem, planner="basic", backend=backend)
            row = base_row(cfg, COLUMNS, n, chunk, index, index, digest)
            return [
                {
                    **row,
                    "mode": "walk",
                    "status": result.status,
                    "pushes": sum(c.isupper() for c in result.moves),
                    "width": problem.walls.shape[0] - 2,
                    "plan_valid": replay(problem, result.moves).ok,
                    "total_s": time.perf_counter() - t0,
                }
            ]

        return rows

    def tables(self, records, bootstrap, seed, n_values=None):
        ns = sorted(set(records["n"].astype(int)))
        return {"corridor": tables.build_table(SPEC, "corridor", records, ns, bootstrap, seed)}

    def figures(self, tables):
        return {}


TASK = tasks.register(CorridorTask())
