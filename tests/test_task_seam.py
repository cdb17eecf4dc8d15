"""The task seam: a third world runs through experiment.run, the records and the tables without
touching a shared module (a one-movable corridor world, defined here)."""

from __future__ import annotations

import time

import numpy as np
import pandas as pd
import pytest

from ppp_jax import records, tables
from ppp_jax import task as tasks
from ppp_jax.errors import InputError
from ppp_jax.experiment import base_row, run
from ppp_jax.planners import plan_problem
from ppp_jax.simulate import replay
from ppp_jax.world import Movable, Problem, Shape

COLUMNS = {
    "experiment": "string",
    "config_hash": "string",
    "n": "int64",
    "chunk": "int64",
    "index": "int64",
    "seed": "int64",
    "mode": "string",
    "planner": "string",
    "backend": "string",
    "status": "string",
    "reason": "string",
    "pushes": "int64",
    "total_s": "float64",
    "plan_valid": "boolean",
    "config": "string",
    "versions": "string",
    "git_revision": "string",
}


def corridor(n: int, index: int) -> Problem:
    """A one-row corridor: the box starts at column 1 + index % 2 and must reach column n + 2."""
    walls = np.zeros((3, n + 5), dtype=bool)
    walls[0, :] = walls[2, :] = True
    start = (1, 1 + index % 2)
    return Problem(
        f"corridor{n}-{index}", walls, (1, 0), None, (Movable("A", Shape(((0, 0),)), start, (1, n + 2)),)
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
    paper_ns=(),
    axis="Corridor length",
    paper={},
)


class CorridorTask:
    kind = "corridor"
    modes = ("walk",)
    columns = COLUMNS
    required = ("n", "index", "mode", "status", "pushes")
    title = "# Corridor world"
    specs = {"corridor": SPEC}

    def runner(self, cfg, n, chunk, digest, backend, todo):
        def rows(index):
            t0 = time.perf_counter()
            problem = corridor(n, index)
            result = plan_problem(problem, planner="basic", backend=backend)
            row = base_row(cfg, COLUMNS, n, chunk, index, index, digest)
            return [
                {
                    **row,
                    "mode": "walk",
                    "status": result.status,
                    "pushes": sum(c.isupper() for c in result.moves),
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


@pytest.fixture
def corridor_task():
    tasks.register(CorridorTask())
    yield
    tasks.unregister("corridor")


def test_a_third_world_runs_through_the_sweep_the_records_and_a_table(tmp_path, corridor_task):
    cfg = {
        "experiment": {
            "name": "corridor",
            "kind": "corridor",
            "n_values": [2, 4],
            "problems_per_n": 3,
            "chunks": 1,
            "modes": ["walk"],
            "seed": 0,
        },
        "planner": {"name": "basic"},
        "backend": {"name": "reference"},
        "generator": {},
        "out_dir": str(tmp_path),
        "n": None,
        "chunk": None,
        "progress": False,
    }
    df = run(cfg)
    assert list(df.columns) == list(COLUMNS)
    assert len(df) == 6 and set(df["status"]) == {"solved"} and df["plan_valid"].all()
    back = records.read([tmp_path])
    # pushes: the box starts at column 1 or 2 and ends at column n + 2
    expected = {(n, i): n + 1 - i % 2 for n in (2, 4) for i in range(3)}
    assert {(int(r.n), int(r.index)): int(r.pushes) for r in back.itertuples()} == expected
    built = tables.build_tables(back, bootstrap=20)
    table = built["corridor"]
    assert table.loc[("Average pushes", "ours"), 2] == pytest.approx((3 + 2 + 3) / 3)
    assert table.loc[("Average pushes", "ours"), 4] == pytest.approx((5 + 4 + 5) / 3)
    report = tables.markdown_report(built)
    assert report.startswith("# Corridor world") and "Corridor: pushes per problem" in report
    assert run(cfg)["pushes"].tolist() == df["pushes"].tolist()  # resumed, not re-planned


def test_records_of_two_worlds_or_of_no_known_world_are_refused(corridor_task):
    mixed = pd.DataFrame({"mode": ["walk", "graph"]})
    with pytest.raises(InputError, match="do not belong to one task"):
        tasks.of_modes(mixed["mode"])
    with pytest.raises(InputError, match="unknown task kind 'sokoban'"):
        tasks.get("sokoban")
    with pytest.raises(ValueError, match="already belongs to task 'ppp'"):
        tasks.register(type("Clash", (CorridorTask,), {"kind": "clash", "modes": ("graph",)})())
