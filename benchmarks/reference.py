"""Time the reference backend (NumPy/SciPy): IsPushable and cost maps per query.

    python benchmarks/reference.py [--size 32] [--queries 20] [--repeats 5]

Prints, per movable shape, the median per-query time of IsPushable and of a backward cost map
(graph build + Dijkstra), the share spent building the graph, and the peak memory of one query
(tracemalloc) and of the process (max RSS). These are the kernels issue's baseline.
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

from common import SHAPES, maze, pair_queries, peak_rss_mib, timed

from ppp_jax import reference
from ppp_jax.queries import Costs


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=32)
    ap.add_argument("--queries", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    walls = maze(args.size)
    print(
        f"reference backend, {args.size}x{args.size} rooms-and-corridors maze, "
        f"{args.queries} queries, median of {args.repeats} runs"
    )
    print(
        f"{'shape':6} {'states':>8} {'is_pushable ms':>15} {'cost_map ms':>12} {'build ms':>9} "
        f"{'peak MiB/query':>15}"
    )
    for name, shape in SHAPES.items():
        qs = pair_queries(walls, shape, args.queries, seed=1)
        ip, _ = timed(lambda qs=qs: [reference.is_pushable(q) for q in qs], args.repeats)
        cm, _ = timed(lambda qs=qs: [reference.cost_map(q) for q in qs], args.repeats)

        def build(qs=qs):
            for q in qs:
                _ = reference.CompositeGraph(q.obstacles, q.shape, Costs()).matrix

        bd, _ = timed(build, args.repeats)
        states = reference.CompositeGraph(qs[0].obstacles, shape, Costs()).n_states
        tracemalloc.start()
        reference.cost_map(qs[0])
        peak = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
        n = len(qs)
        print(
            f"{name:6} {states:8d} {1e3 * ip / n:15.2f} {1e3 * cm / n:12.2f} {1e3 * bd / n:9.2f} {peak:15.1f}"
        )
    print(f"process peak RSS {peak_rss_mib():.0f} MiB; {time.strftime('%Y-%m-%d %H:%M')}")


if __name__ == "__main__":
    main()
