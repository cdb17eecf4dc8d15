"""The grasping side: Lee & Kim's task and motion planning for grasping an obstructed object.

A tabletop world on the PPP grid (:mod:`.world`), scene and plan files (:mod:`.io`), motion-level
queries in NumPy and JAX (:mod:`.motion`), the paper's PDDL domain solved by pyperplan or Fast
Downward (:mod:`.pddl`), Algorithm 1 (:mod:`.tamp`) with the clearance and Srivastava methods
(:mod:`.methods`), the simulator (:mod:`.simulate`) and generated scenes (:mod:`.generate`).
Table 1 is built from the sweep's records by the shared tables code
(:func:`ppp_jax.tables.build_tables` through :mod:`.task`, ``experiment=lee_kim_table1``). Names load on first use (PEP 562), so ``ppp-jax`` starts without
importing unified-planning.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "Reach": "world",
    "Scene": "world",
    "State": "world",
    "TableObject": "world",
    "slot_names": "world",
    "load_plan": "io",
    "load_scene": "io",
    "plan_dict": "io",
    "plan_steps": "io",
    "save_plan": "io",
    "save_scene": "io",
    "TabletopReplay": "simulate",
    "replay": "simulate",
    "Retrieval": "tamp",
    "Round": "tamp",
    "Step": "tamp",
    "retrieve": "tamp",
    "Room": "generate",
    "object_scene": "generate",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
