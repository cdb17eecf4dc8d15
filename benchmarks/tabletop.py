"""Time Table 1 of Lee & Kim (clearances and duplicated clearances) and print it.

    python benchmarks/tabletop.py [--scenes 20] [--seed 0] [--planner pyperplan] [--backend reference]

Runs both methods on ``--scenes`` generated scenes per size (Object-15 ... Object-40), replays every
executed plan in the simulator, and prints the wall time, the task planner's time per round
(median and maximum), the motion tables' time per call for both backends on an Object-40 scene,
and Table 1 as Markdown.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("JAX_PLATFORMS", "cpu")

from ppp_jax.tabletop import table1 as t1  # noqa: E402
from ppp_jax.tabletop.generate import SIZES, object_scene  # noqa: E402
from ppp_jax.tabletop.motion import motion_tables  # noqa: E402
from ppp_jax.tabletop.tamp import retrieve  # noqa: E402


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


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenes", type=int, default=20, help="scenes per size (default 20)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--planner", default="pyperplan")
    ap.add_argument("--backend", default="reference")
    args = ap.parse_args()
    retrieve(object_scene(15), planner=args.planner, backend=args.backend)  # imports and compiles
    t0 = time.perf_counter()
    records = t1.run_records(SIZES, args.scenes, args.seed, planner=args.planner, backend=args.backend)
    elapsed = time.perf_counter() - t0
    table = t1.summarize(records, args.seed)
    runs = len(records)
    print(f"Table 1: {args.scenes} scenes per size x {len(SIZES)} sizes x 2 methods = {runs} runs, "
          f"planner {args.planner}, backend {args.backend}: {elapsed:.1f} s ({elapsed / runs:.2f} s per run), "
          "every executed plan replayed in the simulator")
    planner_s = _planner_times(args)
    print(f"task planner per round on Object-40 (5 scenes, both methods): median {statistics.median(planner_s):.3f} s, "
          f"max {max(planner_s):.3f} s over {len(planner_s)} rounds")
    print(f"motion tables per call on Object-40: reference {motion_call_ms('reference'):.2f} ms, "
          f"jax {motion_call_ms('jax'):.2f} ms")
    print()
    print(t1.table1_markdown(table))
    print(f"\n{time.strftime('%Y-%m-%d %H:%M')}")


def _planner_times(args: argparse.Namespace) -> list[float]:
    out = []
    for k in range(5):
        scene = object_scene(40, args.seed + k)
        for method in ("srivastava", "clearance"):
            result = retrieve(scene, method, args.planner, args.backend, seed=args.seed + k)
            out += [r.planner_s for r in result.rounds]
    return out


if __name__ == "__main__":
    main()
