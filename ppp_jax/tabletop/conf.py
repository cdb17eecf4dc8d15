"""The tabletop world's config schema: its ``experiment`` keys, and how its records hash.

``experiment.kind: tabletop``. :class:`TabletopExperimentConf` (the shared keys of
:class:`ppp_jax.configs.ExperimentConf` and this world's) is stored in Hydra's ConfigStore as
``schema/experiment/tabletop``, which ``conf/experiment/lee_kim_table1.yaml`` names. A light
module: Hydra reads it before it composes; the task is :mod:`ppp_jax.tabletop.task`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from ..configs import ExperimentConf
from ..vocab import DEFAULT_TASK_PLANNER
from .generate import Room

KIND = "tabletop"
#: The methods a scene is run with (the records' ``mode``): ``srivastava``, the baseline as Lee &
#: Kim describe it, ``clearance``, ours, and ``srivastava_sampled``, the baseline with blind grasps.
MODES = ("srivastava", "clearance", "srivastava_sampled")
#: Lee & Kim's scene sizes (Object-15 ... Object-40).
TABLE1_SIZES = (15, 20, 25, 30, 35, 40)


def _room() -> dict[str, Any]:
    """:class:`~ppp_jax.tabletop.generate.Room`'s defaults as config values (lists for tuples)."""
    return {
        k: [list(t) for t in v] if k == "tables" else list(v) if isinstance(v, tuple) else v
        for k, v in asdict(Room()).items()
    }


@dataclass
class TabletopExperimentConf(ExperimentConf):
    kind: str = KIND
    n_values: list[int] = field(default_factory=lambda: list(TABLE1_SIZES))
    modes: list[str] = field(default_factory=lambda: list(MODES[:2]))
    #: the PDDL task planner (vocab.TASK_PLANNERS)
    task_planner: str = DEFAULT_TASK_PLANNER
    #: the scenes' room (tabletop.generate.Room): the grid's shape with its wall border, the tables as
    #: [top, left, rows, cols], the arm's reach and how tightly clutter gathers around the target
    #: (0: uniformly); a dict setting, so ``experiment.room.reach=5`` changes one entry
    room: dict[str, Any] = field(default_factory=_room)
    #: None, each problem index its own scene (seed = seed + index); a number, every index runs on
    #: the one scene of each size drawn from it, the index seeding only the run (the baseline's
    #: random choices): one fixed scene per size, N randomized runs (issue 24)
    scene_seed: int | None = None


SCHEMA: dict[str, type] = {"experiment": TabletopExperimentConf}
#: ``experiment.scene_seed`` came with issue 24; at None older records keep their hash.
LATE: dict[str, dict[str, object]] = {"experiment": {"scene_seed": None}}
NULL: dict[str, dict[str, object]] = {}
HASHED_AS: dict[str, dict[str, object]] = {}
