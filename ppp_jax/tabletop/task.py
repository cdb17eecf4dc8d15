"""The tabletop world as a sweep task: Lee & Kim's retrieval runs and their Table 1.

``experiment.kind: tabletop``. Problem ``index`` of size ``n`` is a generated scene of ``n`` objects
(:func:`~ppp_jax.tabletop.generate.object_scene`, seed = experiment seed + index; with
``experiment.scene_seed`` every index is the one scene of that seed, the index seeding only the
run's random choices: one fixed scene per size, N randomized runs), run once per
method (the modes :data:`MODES`: ``srivastava``, the baseline as Lee & Kim describe it, ``clearance``,
ours, and ``srivastava_sampled``, the baseline with blind sampled grasps) by Algorithm 1; every executed plan is replayed
in the tabletop simulator. Records have the columns :data:`COLUMNS` (a contract, docs/sweeps.md);
the table is Lee & Kim's Table 1 beside the paper's values, with bootstrap intervals.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from .. import records as rec
from .. import task as tasks
from ..errors import InputError
from ..experiment import base_row
from ..tables import BOOTSTRAP, CALLS, KEY, Row, Spec, build_table, check_records, count, flag, percent
from ..task import Rows
from . import conf
from .conf import MODES, TABLE1_SIZES
from .motion import BACKENDS

#: The grasping side's records (Table 1 of Lee & Kim): one row per (scene, method); ``n`` is the
#: number of objects, ``mode`` the method, ``problem``/``problem_hash``/``problem_json`` the scene.
COLUMNS: dict[str, str] = rec.schema(
    *("experiment", "config_hash", "n", "chunk", "index", "seed", "problem", "problem_hash", "mode"),
    *("planner", "backend", "status", "reason"),
    {
        "clearances": "int64",  # put-downs of obstacles
        "duplicated": "int64",  # put-downs of an object already put down once
        "rounds": "int64",  # task-planning rounds (re-plans + 1)
        "steps": "int64",  # executed actions
    },
    *("total_s", "plan_valid", "problem_json", "config", "versions", "git_revision"),
    {
        "distinct_moved": "int64",  # distinct objects put down (clearances - duplicated)
        "new_obstacles": "int64",  # put-downs in the negative goal region of an object grasped later
        "planner_calls": "int64",  # task-planner calls
        "motion_checks": "int64",  # actions whose poses and motions were instantiated
        "planner_s": "float64",  # time in the task planner
        "motion_s": "float64",  # time in the motion level (instantiating and executing actions)
        # added by issue 24
        "scene_seed": "Int64",  # the scene's seed: seed (a scene per run) or experiment.scene_seed (one per size)
    },
)
REQUIRED = ("n", "index", "mode", "status", "clearances", "duplicated")


def runner(cfg: dict, n: int, chunk: int, digest: str) -> Rows:
    """Rows of Lee & Kim scene ``index`` with ``n`` objects (one per method), every plan replayed."""
    from .generate import object_scene, room_from_config
    from .simulate import replay as replay_scene
    from .tamp import retrieve

    exp = cfg["experiment"]
    room = room_from_config(exp["room"])

    fixed = exp.get("scene_seed")

    def rows(index: int) -> list[dict]:
        seed = int(exp["seed"]) + index
        base = base_row(cfg, COLUMNS, n, chunk, index, seed, digest)
        base["planner"] = exp["task_planner"]
        base["scene_seed"] = scene_seed = seed if fixed is None else int(fixed)
        try:
            scene = object_scene(n, scene_seed, room)
        except Exception as err:  # noqa: BLE001 - a failing scene becomes error rows
            return [
                {**base, "mode": m, "status": "error", "reason": f"{type(err).__name__}: {err}"}
                for m in exp["modes"]
            ]
        out = []
        for method in exp["modes"]:
            row = {
                **base,
                "mode": method,
                "problem": scene.name,
                "problem_hash": scene.digest,
                "problem_json": json.dumps(scene.to_dict()),
            }
            t0 = time.perf_counter()
            try:
                result = retrieve(scene, method, base["planner"], cfg["backend"]["name"], seed=seed)
            except Exception as err:  # noqa: BLE001
                out.append(
                    {
                        **row,
                        "status": "error",
                        "reason": f"{type(err).__name__}: {err}",
                        "total_s": time.perf_counter() - t0,
                    }
                )
                continue
            check = replay_scene(scene, result.steps, require_goal=result.status == "solved")
            out.append(
                {
                    **row,
                    **result.counts(),
                    "status": result.status,
                    "reason": result.reason,
                    "total_s": time.perf_counter() - t0,
                    "plan_valid": check.ok,
                }
            )
        return out

    return rows


#: Lee & Kim's Table 1 as far as the OCR can be read, per method, for 15, 20, ..., 40 objects.
PAPER: dict[str, dict[str, tuple[float, ...]]] = {
    "table1_srivastava": {
        "Average clearances": (3.4, 6.6, 7.5, 8.2, 10.7, 11.2),
        "Average duplicated clearances": (0.3, 0.7, 1.2, 1.6, 2.3, 3.0),
    },
    "table1_clearance": {
        "Average clearances": (3, 5, 5, 6, 6, 6),
        "Average duplicated clearances": (0, 0, 0, 0, 0, 0),
    },
}
#: The sampled-grasps variant of the baseline stands beside the paper's baseline values.
PAPER["table1_srivastava_sampled"] = PAPER["table1_srivastava"]
#: Not printed in the paper but implied by its two rows: distinct objects = clearances - duplicates.
for _rows in (PAPER["table1_srivastava"], PAPER["table1_clearance"]):  # the sampled one shares the first
    _rows["Average distinct objects moved"] = tuple(
        round(c - d, 1)
        for c, d in zip(_rows["Average clearances"], _rows["Average duplicated clearances"], strict=True)
    )


def tabletop_features(group: pd.DataFrame, n: int) -> dict[str, np.ndarray]:
    """Per-scene series of one method's records: clearances and duplicates count over solved runs."""
    solved = flag(group["status"] == "solved")
    out = {"one": np.ones(len(group)), "solved": solved}
    for column in (
        "clearances",
        "duplicated",
        "distinct_moved",
        "new_obstacles",
    ):  # NaN: records before a column
        values = group[column].to_numpy(float) if column in group.columns else np.full(len(group), np.nan)
        out[column] = np.where(solved, values, 0.0)
    return out


def _table1_spec(method: str, label: str) -> Spec:
    return Spec(
        method,
        f"Table 1 (Lee & Kim): {label}",
        "Means over the solved runs of each scene size (scenes Object-15 ... Object-40); a "
        "duplicated clearance is a put-down of an object already moved once; distinct objects are "
        "clearances minus duplicates (the paper's value derived so); a new obstacle is a put-down "
        "in the negative goal region of an object the run grasps later (not in the paper).",
        (
            count("Scenes", "one"),
            percent("Solved", "solved"),
            Row("Average clearances", CALLS, lambda t: t["clearances"] / t["solved"]),
            Row("Average duplicated clearances", CALLS, lambda t: t["duplicated"] / t["solved"]),
            Row("Average distinct objects moved", CALLS, lambda t: t["distinct_moved"] / t["solved"]),
            Row("Average new obstacles created", CALLS, lambda t: t["new_obstacles"] / t["solved"]),
        ),
        features=tabletop_features,
        paper_ns=TABLE1_SIZES,
        axis="Objects on the tables",
        paper=PAPER[f"table1_{method}"],
    )


TABLE1_SPECS: dict[str, Spec] = {
    "table1_srivastava": _table1_spec("srivastava", "Srivastava et al. baseline (random put-downs)"),
    "table1_clearance": _table1_spec("clearance", "clearance locations (ours)"),
    "table1_srivastava_sampled": _table1_spec(
        "srivastava_sampled",
        "Srivastava et al. baseline with sampled grasps (random put-downs, blind grasps)",
    ),
}


def build_table1(records: pd.DataFrame, bootstrap: int = BOOTSTRAP, seed: int = 0) -> dict[str, pd.DataFrame]:
    """Lee & Kim's Table 1 from grasping-side records: per method, clearances and duplicated
    clearances per scene size, beside the paper's values, with bootstrap intervals."""
    check_records(records, required=REQUIRED)
    records = records.sort_values(KEY, kind="stable").reset_index(drop=True)
    ns = sorted(set(records["n"].astype(int)))
    return {
        key: build_table(spec, key, records, ns, bootstrap, seed)
        for key, spec in TABLE1_SPECS.items()
        if (records["mode"] == spec.mode).any()
    }


class TabletopTask:
    """The tabletop world's :class:`~ppp_jax.task.Task`."""

    kind = conf.KIND
    modes = MODES
    columns = COLUMNS
    required = REQUIRED
    backends = BACKENDS
    title = "# Lee & Kim: Table 1"
    specs = TABLE1_SPECS
    #: the generator and planner groups are the pushing world's: they change no tabletop record
    record_groups = ("experiment",)
    late_defaults = conf.LATE
    null_defaults = conf.NULL
    hashed_as = conf.HASHED_AS

    def resolve_backend(self, name: str, key: str) -> str:
        from ..budget import resolve_backend

        return resolve_backend(name, self.backends, key)

    def open_backend(self, name: str) -> str:
        from .. import kernels

        kernels.configure()  # JAX's process settings, applied if the JAX motion kernel runs
        return name

    def validate(self, cfg: dict) -> None:
        """What only this world checks in a sweep config: its task planner, its room, and that each
        job's scene sizes can be drawn in that room (one scene each, a few milliseconds)."""
        from ..configs import int_in, one_of
        from ..experiment import job_slices
        from ..vocab import TASK_PLANNERS as PLANNERS
        from .generate import object_scene, room_from_config

        exp = cfg["experiment"]
        one_of(exp["task_planner"], "experiment.task_planner", PLANNERS)
        if exp["scene_seed"] is not None:
            int_in(exp["scene_seed"], "experiment.scene_seed", 0)
        room = room_from_config(exp["room"])
        for n in sorted({n for n, _ in job_slices(cfg)}):
            try:
                object_scene(n, int(exp["seed"]), room)
            except ValueError as err:
                raise InputError(f"no scene of {n} objects: {err}", "experiment.n_values") from None

    def runner(
        self, cfg: dict, n: int, chunk: int, digest: str, backend: object, todo: Sequence[int]
    ) -> Rows:
        return runner(cfg, n, chunk, digest)

    def tables(
        self, records: pd.DataFrame, bootstrap: int, seed: int, n_values: Iterable[int] | None = None
    ) -> dict[str, pd.DataFrame]:
        return build_table1(records, bootstrap, seed)

    def figures(self, tables: Mapping[str, pd.DataFrame]) -> dict:
        return {}


TASK = tasks.register(TabletopTask())
