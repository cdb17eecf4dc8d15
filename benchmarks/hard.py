"""Harder random Sokoban levels and the chain-push puzzles (issue 22): auto with and without the
corral test and the assignment bound.

    python benchmarks/hard.py [--configs 10:4 12:6 14:8] [--levels 10] [--easy 20] [--seconds 60]
                              [--variants auto main] [--backend numba] [--rate NODES] [--repeats 3]

Levels: ``sokoban.hard_config(size, boxes)`` (reverse play, solvable by construction), the first
``--levels`` seeds from 0 that draw one, of each ``SIZE:BOXES``. Each level is planned by ``auto``
in each of ``--variants`` (:data:`VARIANTS`: ``auto`` as it is now, ``main`` without the corral test,
as before it, ``nobound`` without the assignment bound either), ``--seconds`` each (60 by default, as
issue 22 asks); every plan is replayed. Per configuration and variant: the share solved, the median
and p90 CPU seconds (unsolved levels count as the budget), the sequential stage's expansions per
second (median, over the levels it ran on), the median plan pushes. Then the same for ``--easy``
levels of the default ``SokobanConfig`` (10x10, four boxes: the easy set, where nothing may get
worse), and ``examples/chain/*.txt`` and the chain cases of ``tests/fixtures/hard`` under ``auto``.
CPU seconds by ``time.process_time``.

``--rate NODES`` measures the sequential planner's expansion rate instead (issue 22's speed-up):
``plan_sequential`` alone on the same levels at a node budget of ``NODES`` (no time limit, so the
answer depends on the code only), ``--repeats`` times; per level its status, expansions and
successors (equal before and after a speed-up that changes no decision) and the median CPU
seconds, then the total and expansions per CPU second. Run it under two checkouts to compare.
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import time
from pathlib import Path

import numpy as np
from common import peak_rss_mib

import ppp_jax
from ppp_jax.backends import get_backend
from ppp_jax.generate import GenerationError
from ppp_jax.io import load_problem
from ppp_jax.planners.auto import plan_auto
from ppp_jax.planners.sequential import Budget, plan_sequential
from ppp_jax.simulate import replay
from ppp_jax.sokoban import SokobanConfig, hard_config, random_level

ROOT = Path(__file__).resolve().parent.parent
CHAIN = [
    *sorted((ROOT / "examples" / "chain").glob("*.txt")),
    *sorted((ROOT / "tests" / "fixtures" / "hard").glob("chain_*.txt")),
]

#: ``plan_auto``'s options per variant: now, before the corral test (main), before the bound too.
VARIANTS: dict[str, dict[str, bool]] = {
    "auto": {},
    "main": {"corral": False},
    "nobound": {"bound": False, "corral": False},
}


def solve(
    problem, backend, seconds: float, options: dict[str, bool]
) -> tuple[bool, float, float | None, int, str]:
    """(solved, CPU s (the budget when not solved), expansions per second of the search or None,
    plan pushes, the status)."""
    t0 = time.process_time()
    result = plan_auto(problem, backend, budget=Budget(10**9, seconds), **options)
    cpu = time.process_time() - t0
    solved = result.status == "solved"
    if solved:
        run = replay(problem, result.moves)
        assert run.ok, run.reason
    search = result.timings.get("search_s", 0.0)
    rate = (
        result.counters.get("expanded", 0) / search if search > 0 and "expanded" in result.counters else None
    )
    pushes = sum(m.isupper() for m in result.moves)
    return (
        solved,
        cpu if solved or result.status != "limit" else max(cpu, seconds),
        rate,
        pushes,
        result.status,
    )


def drawn(cfg: SokobanConfig, count: int, backend) -> list:
    """The levels of the first ``count`` seeds from 0 for which ``cfg`` draws one (a seed whose
    attempts all fail the filters is skipped)."""
    out, seed = [], 0
    while len(out) < count:
        with contextlib.suppress(GenerationError):
            out.append(random_level(seed, cfg, backend))
        seed += 1
    return out


def rate(sets: list[tuple[str, list]], backend, nodes: int, repeats: int) -> None:
    """The ``--rate`` report (the module docstring): per level, then per set and in all."""
    print(f"ppp_jax from {Path(ppp_jax.__file__).parent}")
    total_cpu, total_expanded = 0.0, 0
    for label, problems in sets:
        cpu_sum, expanded_sum = 0.0, 0
        for k, p in enumerate(problems):
            runs = []
            for _ in range(repeats):
                t0 = time.process_time()
                result = plan_sequential(p, backend, budget=Budget(nodes, 10**9))
                runs.append(time.process_time() - t0)
            c = result.counters
            cpu = statistics.median(runs)
            print(
                f"{label} level {k}: {result.status}, {c['expanded']} expanded, {c['generated']} generated, "
                f"median {cpu:.2f} s CPU of {repeats}",
                flush=True,
            )
            cpu_sum, expanded_sum = cpu_sum + cpu, expanded_sum + c["expanded"]
        print(
            f"{label}: {expanded_sum} expanded in {cpu_sum:.2f} s CPU, {expanded_sum / cpu_sum:.1f} expansions/s"
        )
        total_cpu, total_expanded = total_cpu + cpu_sum, total_expanded + expanded_sum
    print(
        f"all: {total_expanded} expanded in {total_cpu:.2f} s CPU, {total_expanded / total_cpu:.1f} expansions/s"
    )
    print(f"peak RSS {peak_rss_mib():.0f} MiB")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", nargs="*", default=["10:4", "12:6", "14:8"])
    parser.add_argument("--easy", type=int, default=20)
    parser.add_argument("--levels", type=int, default=10)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--variants", nargs="*", default=["auto", "main"], choices=list(VARIANTS))
    parser.add_argument("--backend", default="numba")
    parser.add_argument("--rate", type=int, default=0, help="node budget of the expansion-rate mode")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    backend = get_backend(args.backend)
    sets = [
        (f"hard {spec}", drawn(hard_config(*map(int, spec.split(":"))), args.levels, backend))
        for spec in args.configs
    ]
    if args.rate:
        rate(sets, backend, args.rate, args.repeats)
        return
    if args.easy:
        sets.append(
            ("easy 10:4", [random_level(seed, SokobanConfig(), backend) for seed in range(args.easy)])
        )
    for label, problems in sets:
        for variant in args.variants:
            rows = [solve(p, backend, args.seconds, VARIANTS[variant]) for p in problems]
            cpu = [r[1] for r in rows]
            rates = [r[2] for r in rows if r[2] is not None]
            pushes = [r[3] for r in rows if r[0]]
            print(
                f"{label}, {variant}: solved "
                f"{sum(r[0] for r in rows)}/{len(rows)} within {args.seconds:g} s; CPU median "
                f"{statistics.median(cpu):.2f} s, p90 {np.percentile(cpu, 90):.2f} s; expansions/s median "
                f"{statistics.median(rates) if rates else 0:.0f}; plan pushes median "
                f"{statistics.median(pushes) if pushes else 0:.0f}",
                flush=True,
            )
    for path in CHAIN:
        p = load_problem(path)
        _, cpu, _, pushes, status = solve(p, backend, args.seconds, VARIANTS["auto"])
        print(f"chain puzzle {p.name}: {status} in {cpu:.3f} s CPU, {pushes} pushes")
    print(f"peak RSS {peak_rss_mib():.0f} MiB")


if __name__ == "__main__":
    main()
