"""JAX kernels vs the reference backend, side by side in one process.

    python benchmarks/kernels.py [--sizes 32 48] [--batches 1 180 1000] [--repeats 3]

For a rooms-and-corridors maze of each size and 1x1 / 2x2 movables (one other 2x2 movable frozen,
as in a precedence graph's queries), times IsPushable and backward cost maps on both backends at
each batch size: per-query time (median of ``--repeats`` runs), queries per second, compile time
(first call minus a warm call), and the peak resident memory of the run (VmHWM after resetting it).
The reference answers one query at a time, so its per-query time is measured on at most
``--ref-sample`` queries of the batch. Both backends stream their cost maps (``iter_cost_maps``)
and drop each one: 1000 dense 48x48 maps would need 21 GB whichever backend made them (``--hold``
keeps each batch's maps in a list instead, paying for fresh pages of memory). The JAX
backend runs on every local device (on a CPU one device per core; ``PPP_JAX_DEVICES=1`` for one).
The last line is the kernels issue's headline:
``is_pushable speedup_vs_reference=<x> cost_map speedup_vs_reference=<y>`` (32x32, 2x2, batch 180).
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import os
import platform
import statistics
import time
from pathlib import Path

import jax
from common import SHAPES, maze, pair_queries

from ppp_jax import reference
from ppp_jax.backends import ReferenceBackend
from ppp_jax.kernels import JaxBackend


def reset_peak() -> None:
    with contextlib.suppress(OSError):
        Path("/proc/self/clear_refs").write_text("5")


def peak_mib() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def run_timed(fn, repeats: int) -> tuple[float, float, float]:
    """(first call seconds, median warm seconds, peak MiB)."""
    reset_peak()
    t0 = time.perf_counter()
    fn()
    first = time.perf_counter() - t0
    warm = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        warm.append(time.perf_counter() - t0)
    return first, statistics.median(warm), peak_mib()


def drain(maps) -> None:
    """Consume a stream of maps, keeping none."""
    collections.deque(maps, maxlen=0)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[32, 48])
    ap.add_argument("--batches", type=int, nargs="+", default=[1, 180, 1000])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--ref-sample", type=int, default=40)
    ap.add_argument("--kernels", nargs="+", default=["is_pushable", "cost_map"])
    ap.add_argument(
        "--hold",
        action="store_true",
        help="keep a batch's cost maps in a list (cost_maps) instead of streaming them",
    )
    args = ap.parse_args()
    print(
        f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, JAX on "
        f"{len(jax.local_devices())} {jax.default_backend()} device(s); median of {args.repeats} warm runs; "
        f"{time.strftime('%Y-%m-%d %H:%M')}"
    )
    print(
        f"{'kernel':12} {'grid':6} {'shape':5} {'batch':>5} | {'jax ms/q':>9} {'jax q/s':>9} "
        f"{'compile s':>9} {'peak MiB':>9} | {'ref ms/q':>9} {'ref q/s':>8} {'ref MiB':>8} | {'speedup':>7}"
    )
    headline = {}
    for size in args.sizes:
        walls = maze(size)
        for name, shape in SHAPES.items():
            pool = pair_queries(walls, shape, max(args.batches), seed=1)
            for kernel in args.kernels:
                be = JaxBackend()
                for batch in args.batches:
                    qs = pool[:batch]
                    sample = qs[: args.ref_sample]
                    if kernel == "is_pushable":
                        jax_fn = lambda qs=qs, be=be: be.is_pushable(qs)  # noqa: E731
                        ref_fn = lambda s=sample: [reference.is_pushable(q) for q in s]  # noqa: E731
                    else:
                        ref_be = ReferenceBackend()
                        method = "cost_maps" if args.hold else "iter_cost_maps"
                        jax_fn = lambda qs=qs, be=be, m=method: drain(getattr(be, m)(qs))  # noqa: E731
                        ref_fn = lambda s=sample, be=ref_be, m=method: drain(getattr(be, m)(s))  # noqa: E731
                    first, warm, peak = run_timed(jax_fn, args.repeats)
                    _, ref_warm, ref_peak = run_timed(ref_fn, args.repeats)
                    jq = warm / batch
                    rq = ref_warm / len(sample)
                    speedup = rq / jq
                    print(
                        f"{kernel:12} {size}x{size:<3} {name:5} {batch:5d} | {1e3 * jq:9.3f} {1 / jq:9.0f} "
                        f"{max(0.0, first - warm):9.2f} {peak:9.0f} | {1e3 * rq:9.2f} {1 / rq:8.1f} "
                        f"{ref_peak:8.0f} | {speedup:7.1f}",
                        flush=True,
                    )
                    if size == 32 and name == "2x2" and batch == 180:
                        headline[kernel] = speedup
    x = headline.get("is_pushable", float("nan"))
    y = headline.get("cost_map", float("nan"))
    print(f"is_pushable speedup_vs_reference={x:.1f} cost_map speedup_vs_reference={y:.1f}")


if __name__ == "__main__":
    main()
