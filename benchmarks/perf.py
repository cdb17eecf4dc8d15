"""The performance study (issue 15): JAX, numba and the reference on ONE core, side by side.

    python benchmarks/perf.py [--sizes 32 48 64] [--repeats 3] [--problems 40] [--scale | --scale-only]

The process pins itself to one core and gives JAX one CPU device before any kernel runs, so every
backend gets the same core; times are CPU seconds (``time.process_time``), medians of runs in
which the backends take turns (interleaved), so a load change hits all of them alike.

1. Per-query times on real precedence batches: for each grid size, 1x1 and 2x2 movables, the
   graph queries (n alone checks and 2n(n-1) pair checks) of random rooms-and-corridors problems
   with ``--movables`` movables; IsPushable and backward cost maps. Every answer of JAX and numba
   is checked equal on every query, and against the reference on the reference's sample
   (``--ref-sample`` queries: it is 100x slower). The JAX backend keeps per-grid work (obstacle
   labels, port graphs) in caches, so its timed IsPushable runs reuse what the first, untimed call
   built (column ``jax``, as a planner that meets the same grids again); column ``jax cold`` clears
   those caches before every run (every grid new, as numba, which caches nothing).
2. Batched vs one problem at a time: ``--problems`` problems at n = 6..10 (a fifth at each n) of
   the sweep's default config planned by ELPLAN in both modes, each n's problems in ONE schedule
   (every search side by side, each backend call carrying the queries of all of them: what a sweep
   job does with ``batch_across_problems``) or problem by problem (benchmarks/sweep.py's chunk
   sample; records checked equal), on JAX and numba.
3. The generator with and without its cheap tests of rejected draws (same problems checked).
4. With ``--scale``: the scale table of ``benchmarks/scale.py`` (seed 0; that script runs more),
   ELPLAN on ``--scale-backend`` for n = 10, 16, 32, 64 on 32x32, 48x48 and 64x64 ``rooms64`` maps,
   each run in a fresh process under ``--scale-timeout`` CPU seconds: generation, graph, planning and
   total CPU time, peak memory and status (a plan is replayed by the simulator).

The last line is ``jax_time_over_numba is_pushable=<a> cost_map=<b> batched_speedup=<c>``: a and
b the largest JAX/numba time ratio over 32x32 and 48x48 (both shapes; for IsPushable the cold
one), c the one-at-a-time time over the batched time of section 2 (JAX).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

CORE = min(os.sched_getaffinity(0))
os.sched_setaffinity(0, {CORE})  # before JAX starts its thread pools: one core for everybody

from ppp_jax import kernels  # noqa: E402

kernels.configure(devices=1)

from ppp_jax.backends import Backend, get_backend  # noqa: E402
from ppp_jax.generate import GeneratorConfig, random_problem  # noqa: E402
from ppp_jax.kernels.batch import clear_grid_caches  # noqa: E402
from ppp_jax.planners.precedence import graph_queries  # noqa: E402
from ppp_jax.queries import PushQuery  # noqa: E402

NAMES = ("jax", "numba", "reference")


def generator(size: int, movables: int, shapes=None, filtered: bool = False) -> GeneratorConfig:
    """A rooms-and-corridors generator for ``size x size`` maps (3x3 rooms up to 32, 4x4 above)."""
    rooms = (3, 3) if size <= 32 else (4, 4)
    extra = {"shapes": shapes} if shapes else {}
    return GeneratorConfig(
        height=size,
        width=size,
        rooms=rooms,
        room_size=(5, 8),
        corridor_width=3,
        movables=movables,
        narrow_bias=1.0,
        require_pushable_alone=filtered,
        nontrivial=False,
        max_attempts=400,
        **extra,
    )


def precedence_batch(size: int, shape: str, movables: int, problems: int) -> list[PushQuery]:
    """The graph queries of ``problems`` random problems whose movables all have ``shape``."""
    cfg = generator(size, movables, ((shape, 1.0),))
    out: list[PushQuery] = []
    for seed in range(problems):
        p = random_problem(cfg, seed, backend="reference")
        out += graph_queries(p, p.start)
    return out


def interleaved(fns: dict[str, Callable[[], object]], repeats: int) -> dict[str, float]:
    """Median CPU seconds of each function, the functions taking turns (rotated each round)."""
    times: dict[str, list[float]] = {k: [] for k in fns}
    keys = list(fns)
    for r in range(repeats):
        for k in keys[r % len(keys) :] + keys[: r % len(keys)]:
            t0 = time.process_time()
            fns[k]()
            times[k].append(time.process_time() - t0)
    return {k: statistics.median(v) for k, v in times.items()}


def check_equal(what: str, answers: dict[str, Sequence], sample: int) -> None:
    """JAX and numba agree on every query, and the reference on its sample; else stop loudly."""
    jax_a, numba_a, ref_a = answers["jax"], answers["numba"], answers["reference"]
    same = lambda x, y: all(np.array_equal(a, b) for a, b in zip(x, y, strict=True))  # noqa: E731
    if len(jax_a) != len(numba_a) or not same(jax_a, numba_a) or not same(jax_a[:sample], ref_a):
        raise SystemExit(f"{what}: the backends' answers differ")


def query_times(backends: dict[str, Backend], sizes: Sequence[int], args) -> dict[tuple, dict[str, float]]:
    """Section 1: per-query CPU ms, by (kernel, size, shape)."""
    print(f"\n## Per query, one core (CPU ms, median of {args.repeats} interleaved runs)")
    print(
        f"{'kernel':11} {'grid':6} {'shape':5} {'queries':>7} | {'jax':>8} {'jax cold':>8} {'numba':>8} "
        f"{'ref':>8} | {'jax/numba':>9} {'cold/numba':>10} {'ref/numba':>9} {'jax compile s':>13}"
    )
    out = {}
    for size in sizes:
        for shape in ("1x1", "2x2"):
            pool = precedence_batch(size, shape, args.movables, args.batch_problems)
            maps = pool[: args.map_queries]
            for kernel, qs in (("is_pushable", pool), ("cost_map", maps)):
                sample = qs[: args.ref_sample if kernel == "is_pushable" else args.ref_map_sample]
                call = (
                    (lambda be, q: be.is_pushable(q))
                    if kernel == "is_pushable"
                    else (lambda be, q: list(be.cost_maps(q)))
                )
                t0 = time.process_time()
                answers = {k: call(be, sample if k == "reference" else qs) for k, be in backends.items()}
                compile_s = time.process_time() - t0  # first calls: JAX compiles, numba loads its cache
                check_equal(f"{kernel} {size}x{size} {shape}", answers, len(sample))
                del answers
                fns = {
                    k: (lambda be=be, q=(sample if k == "reference" else qs), call=call: call(be, q))
                    for k, be in backends.items()
                }
                if kernel == "is_pushable":
                    fns["jax_cold"] = lambda q=qs, call=call: (clear_grid_caches(), call(backends["jax"], q))
                med = interleaved(fns, args.repeats)
                ms = {k: 1e3 * med[k] / len(sample if k == "reference" else qs) for k in med}
                out[(kernel, size, shape)] = ms
                cold, cold_ratio = (
                    (f"{ms['jax_cold']:8.3f}", f"{ms['jax_cold'] / ms['numba']:10.1f}")
                    if "jax_cold" in ms
                    else (f"{'-':>8}", f"{'-':>10}")
                )
                print(
                    f"{kernel:11} {size}x{size:<3} {shape:5} {len(qs):7d} | {ms['jax']:8.3f} {cold} "
                    f"{ms['numba']:8.3f} {ms['reference']:8.2f} | {ms['jax'] / ms['numba']:9.1f} {cold_ratio} "
                    f"{ms['reference'] / ms['numba']:9.0f} {compile_s:13.1f}",
                    flush=True,
                )
    return out


def batched_vs_single(args) -> float:
    """Section 2: benchmarks/sweep.py's chunk sample on JAX and numba; returns JAX's ratio."""
    from sweep import chunk_sample

    print(f"\n## Batched across problems: {args.problems} problems, n = 6..10")
    ratio = chunk_sample("jax", list(range(6, 11)), max(args.problems // 5, 1), args.repeats)
    chunk_sample("numba", list(range(6, 11)), max(args.problems // 5, 1), args.repeats)
    return ratio


def generator_shortcuts(backend: str, repeats: int) -> None:
    """Problem generation with and without the cheap tests of rejected draws (same problems)."""
    from unittest import mock

    from ppp_jax import generate

    cases = [
        (replace(generator(32, n, filtered=True), nontrivial=True), seed)
        for n in (3, 6, 10)
        for seed in range(6)
    ]

    def draw(cheap: bool) -> list:
        off = (
            []
            if cheap
            else [
                mock.patch.object(generate, "_connected_alone", lambda p: True),
                mock.patch.object(generate, "_flat_may_solve", lambda p: True),
                mock.patch.object(generate, "flat_verdict", lambda p, b: None),
            ]
        )
        for patch in off:
            patch.start()
        try:
            return [(p.digest, p.meta) for p in (random_problem(c, s, backend=backend) for c, s in cases)]
        finally:
            for patch in off:
                patch.stop()

    if draw(True) != draw(False):
        raise SystemExit("the cheap tests changed a problem")
    med = interleaved({"plain": lambda: draw(False), "cheap": lambda: draw(True)}, repeats)
    print(
        f"\n## Generator, {len(cases)} problems (32x32, n = 3, 6, 10, filters on), {backend}: plain "
        f"{med['plain']:.2f} s, cheap tests first {med['cheap']:.2f} s CPU (same problems), "
        f"{med['plain'] / med['cheap']:.1f}x",
        flush=True,
    )


def scale_table(args) -> None:
    """Section 4: the scale table of ``benchmarks/scale.py`` (a fresh process per run, a CPU limit each)."""
    print(flush=True)
    subprocess.run(
        [
            sys.executable,
            str(Path(__file__).with_name("scale.py")),
            "--n",
            *map(str, args.scale_n),
            "--sizes",
            *map(str, args.scale_sizes),
            "--backend",
            args.scale_backend,
            "--timeout",
            str(args.scale_timeout),
            "--seeds",
            "0",
        ],
        check=True,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[32, 48, 64])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--movables", type=int, default=6, help="movables of the problems behind section 1")
    ap.add_argument("--batch-problems", type=int, default=1, help="problems per section 1 batch")
    ap.add_argument("--map-queries", type=int, default=8, help="cost-map queries per section 1 row")
    ap.add_argument("--ref-sample", type=int, default=6)
    ap.add_argument("--ref-map-sample", type=int, default=2)
    ap.add_argument("--problems", type=int, default=40, help="problems of section 2")
    ap.add_argument("--scale", action="store_true", help="also print the scale table (section 4)")
    ap.add_argument("--scale-only", action="store_true", help="print the scale table alone")
    ap.add_argument("--scale-n", type=int, nargs="+", default=[10, 16, 32, 64])
    ap.add_argument("--scale-sizes", type=int, nargs="+", default=[32, 48, 64])
    ap.add_argument("--scale-backend", default="numba")
    ap.add_argument("--scale-timeout", type=float, default=60.0, help="CPU seconds per scale run")
    args = ap.parse_args()
    import jax

    print(
        f"# {platform.processor() or platform.machine()}, pinned to core {CORE}, JAX {jax.__version__} on "
        f"{len(jax.local_devices())} {jax.default_backend()} device(s); {time.strftime('%Y-%m-%d %H:%M')}"
    )
    if args.scale_only:
        scale_table(args)
        return
    backends = {k: get_backend(k) for k in NAMES}
    ms = query_times(backends, args.sizes, args)
    c = batched_vs_single(args)
    generator_shortcuts("numba", args.repeats)
    if args.scale:
        scale_table(args)
    ratio = {
        k: max(
            (
                v.get("jax_cold", v["jax"]) / v["numba"]
                for (kk, s, _), v in ms.items()
                if kk == k and s in (32, 48)
            ),
            default=float("nan"),
        )
        for k in ("is_pushable", "cost_map")
    }
    print(
        f"jax_time_over_numba is_pushable={ratio['is_pushable']:.1f} cost_map={ratio['cost_map']:.1f} "
        f"batched_speedup={c:.2f}"
    )


if __name__ == "__main__":
    main()
