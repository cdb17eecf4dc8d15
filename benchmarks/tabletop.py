"""Time Table 1 of Lee & Kim and print it, through the sweep's own code.

    python benchmarks/tabletop.py [--scenes 20] [--planner pyperplan] [--backend jax]
    python benchmarks/tabletop.py --search-only [--objects 35] [--seed 0]
    python benchmarks/tabletop.py --trace [--sizes 35 40] [--seeds 3]

Runs the ``lee_kim_table1`` experiment (``ppp_jax.experiment.run``: both methods on ``--scenes``
generated scenes per size, Object-15 ... Object-40, every executed plan replayed in the simulator)
into a temporary folder, then prints the wall and CPU time, the task planner's and the motion
level's time per run (medians from the records), the motion tables' time per call for both backends
on an Object-40 scene, and Table 1 as built by ``ppp_jax.tables.build_tables`` (the tabletop task's Table 1) (the same code and
paper numbers as ``ppp-jax tables`` and the sweep).

``--search-only`` instead times the task planner's two pyperplan routes, in CPU time, on every
round's task of one baseline run (Object-``--objects``, ``--seed``): the search on the ground task
with helpful actions first (``pddl.solve``, the default) against the plain route through
unified-planning (``pddl.strips`` then pyperplan's default weighted A* with h^add), and whether
the two plans have the same length and put-downs.

``--trace`` runs the baseline and ours on ``--seeds`` scenes of each of ``--sizes`` and says where
the baseline's clearances come from: whether both methods moved the same objects, how many moved
objects were first met as an obstruction of the target's grasp (else of an obstacle's), the
duplicates, the new obstacles and the ``obstructs`` facts learnt about grasps of obstacles.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

os.environ.setdefault("JAX_PLATFORMS", "cpu")

from omegaconf import OmegaConf  # noqa: E402

from ppp_jax import experiment, tables  # noqa: E402
from ppp_jax.tabletop import pddl  # noqa: E402
from ppp_jax.tabletop.generate import object_scene  # noqa: E402
from ppp_jax.tabletop.motion import motion_tables  # noqa: E402
from ppp_jax.tabletop.tamp import retrieve  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def config(out_dir: str, scenes: int, planner: str, backend: str) -> dict:
    """The resolved ``experiment=lee_kim_table1`` config, as ``experiments/sweep.py`` would run it."""
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose(
            "config",
            overrides=[
                "experiment=lee_kim_table1",
                f"out_dir={out_dir}",
                "progress=false",
                f"experiment.problems_per_n={scenes}",
                f"backend={backend}",
                f"experiment.task_planner={planner}",
            ],
        )
    plain = OmegaConf.to_container(cfg, resolve=False)
    plain.pop("hydra", None)
    return OmegaConf.to_container(OmegaConf.create(plain), resolve=True)


def motion_call_ms(backend: str, repeats: int = 200) -> float:
    """Median time of one motion-tables call on an Object-40 scene, after a warm-up call."""
    scene = object_scene(40)
    motion_tables(scene, scene.start, backend)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        motion_tables(scene, scene.start, backend)
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def compare_search(objects: int, seed: int) -> None:
    """Print both pyperplan routes' CPU time on each round's task of one baseline run (see the docstring)."""
    run = retrieve(object_scene(objects, seed), "srivastava", seed=seed)
    total = [0.0, 0.0]
    for k, rnd in enumerate(run.rounds):
        c0 = time.process_time()
        fast = pddl.solve(rnd.task)
        c1 = time.process_time()
        grounded, steps = pddl.strips(pddl.lifted(rnd.task))
        result = pddl._run(grounded, "pyperplan")
        c2 = time.process_time()
        plain = None if result is None else [steps[a.action.name] for a in result.actions]
        total[0] += c1 - c0
        total[1] += c2 - c1

        def puts(plan: list | None) -> int:
            return sum(a.name.startswith("PutDown") for a in plan or [])

        print(
            f"round {k}: helpful actions {c1 - c0:.2f} s, unified-planning {c2 - c1:.2f} s CPU; plan length "
            f"{len(fast or [])} vs {len(plain or [])}, put-downs {puts(fast)} vs {puts(plain)}"
        )
    print(
        f"Object-{objects} seed {seed}, {len(run.rounds)} rounds: {total[0]:.2f} s against {total[1]:.2f} s CPU "
        f"({total[1] / max(total[0], 1e-9):.1f}x)"
    )


def trace(sizes: list[int], seeds: int) -> None:
    """Print where each run's clearances come from (see the module docstring)."""
    for n in sizes:
        for seed in range(seeds):
            scene = object_scene(n, seed)
            runs = {m: retrieve(scene, m, seed=seed) for m in ("srivastava", "clearance")}
            parts = []
            for method, run in runs.items():
                facts = [f for r in run.rounds if r.error for f in r.error.facts if f[0] == "obstructs"]
                first: dict[str, str] = {}
                for f in facts:
                    first.setdefault(f[1], f[3])
                of_target = sum(first.get(o) == scene.target for o in run.moves)
                parts.append(
                    f"{method}: {run.clearances} clearances = {of_target} of the target's grasp + "
                    f"{len(run.moves) - of_target} of obstacles' + {run.duplicated} duplicated, "
                    f"{run.new_obstacles} new obstacles, "
                    f"{sum(f[3] != scene.target for f in facts)} facts on obstacles' grasps"
                )
            same = set(runs["srivastava"].moves) == set(runs["clearance"].moves)
            print(f"Object-{n} seed {seed}: same objects moved: {same}; " + "; ".join(parts))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenes", type=int, default=20, help="scenes per size (default 20)")
    ap.add_argument("--planner", default="pyperplan")
    ap.add_argument("--backend", default="jax")
    ap.add_argument("--search-only", action="store_true", help="only compare the task planner's two routes")
    ap.add_argument("--objects", type=int, default=35, help="--search-only: the scene's objects (default 35)")
    ap.add_argument("--seed", type=int, default=0, help="--search-only: the scene's seed (default 0)")
    ap.add_argument("--trace", action="store_true", help="only trace where the clearances come from")
    ap.add_argument(
        "--sizes", type=int, nargs="+", default=[35, 40], help="--trace: scene sizes (default 35 40)"
    )
    ap.add_argument("--seeds", type=int, default=3, help="--trace: scenes per size (default 3)")
    args = ap.parse_args()
    if args.trace:
        trace(args.sizes, args.seeds)
        return
    if args.search_only:
        compare_search(args.objects, args.seed)
        return
    with tempfile.TemporaryDirectory() as tmp:
        cfg = config(tmp, args.scenes, args.planner, args.backend)
        t0, c0 = time.perf_counter(), time.process_time()
        records = experiment.run(cfg)
        elapsed, cpu = time.perf_counter() - t0, time.process_time() - c0
    runs = len(records)
    print(
        f"Table 1: {args.scenes} scenes per size x {records['n'].nunique()} sizes x 2 methods = {runs} runs, "
        f"planner {args.planner}, backend {args.backend}: {elapsed:.1f} s wall, {cpu:.1f} s CPU "
        f"({elapsed / runs:.2f} s per run); {int(records['plan_valid'].sum())}/{runs} plans replayed valid"
    )
    print(
        f"per run (median): task planner {records['planner_s'].median():.3f} s over "
        f"{records['planner_calls'].median():.0f} calls, motion level {records['motion_s'].median():.3f} s over "
        f"{records['motion_checks'].median():.0f} checks"
    )
    print(
        f"motion tables per call on Object-40: reference {motion_call_ms('reference'):.2f} ms, "
        f"jax {motion_call_ms('jax'):.2f} ms"
    )
    print()
    print(tables.markdown_report(tables.build_tables(records)))
    print(f"\n{time.strftime('%Y-%m-%d %H:%M')}")


if __name__ == "__main__":
    main()
