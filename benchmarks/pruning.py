"""The exact planner with and without its sound pruning (issue 22): states settled and CPU seconds.

    python benchmarks/pruning.py [--seeds 20] [--movables 3]

Random rooms (7x9, a few random walls) with ``--movables`` movables (a 1x1 box with a goal, a bar
with an off-centre COF, a goal-free 1x1, ...), every seed under single and chain pushes. Each
problem is planned by the exact planner without and with ``prune`` (dead anchors from a backward
pull search, frozen sets off their goals); the verdicts and the optimal plan lengths must be equal
(checked), every plan is replayed. Prints per rule the medians of states settled and CPU seconds
of both, the total ratio, the same medians over the solvable problems, and the peak RSS.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from common import peak_rss_mib

from ppp_jax.backends import get_backend
from ppp_jax.planners.exact import plan_exact
from ppp_jax.simulate import replay
from ppp_jax.world import Movable, Problem, Shape, problem_errors

SHAPES = (Shape(((0, 0),)), Shape(((0, 0), (0, 1)), cof=(0.5, 0.3)), Shape(((0, 0),)))


def problem(seed: int, movables: int, pushes: str) -> Problem:
    """A valid random problem of ``seed`` (redrawn until valid): movable k has shape SHAPES[k % 3], the
    third of each three without a goal."""
    rng = np.random.default_rng(seed)
    walls = rng.random((7, 9)) < 0.05
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    free = [(int(r), int(c)) for r, c in np.argwhere(~walls)]
    while True:
        picks = [free[k] for k in rng.permutation(len(free))[: 2 * movables + 1]]
        ms = tuple(
            Movable(f"m{k}", SHAPES[k % 3], picks[1 + 2 * k], None if k % 3 == 2 else picks[2 + 2 * k])
            for k in range(movables)
        )
        p = Problem(f"prune{seed}", walls, picks[0], None, ms, pushes=pushes)
        if not problem_errors(p):
            return p


def run(p: Problem, prune: bool) -> tuple[object, float]:
    t0 = time.process_time()
    result = plan_exact(p, get_backend("reference"), prune=prune, budget=10**8)
    return result, time.process_time() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--movables", type=int, default=3)
    args = parser.parse_args()
    for pushes in ("single", "chain"):
        rows = []
        for seed in range(args.seeds):
            p = problem(seed, args.movables, pushes)
            (plain, t_plain), (pruned, t_pruned) = run(p, False), run(p, True)
            assert plain.status == pruned.status, (seed, plain.status, pruned.status)
            if plain.status == "solved":
                assert len(plain.moves) == len(pruned.moves) and replay(p, pruned.moves).ok
            rows.append(
                (
                    plain.counters["states"],
                    pruned.counters["states"],
                    t_plain,
                    t_pruned,
                    plain.status == "solved",
                )
            )
        states = [r[0] for r in rows], [r[1] for r in rows]
        cpu = [r[2] for r in rows], [r[3] for r in rows]
        print(
            f"{pushes:6s} {args.seeds} problems ({sum(r[4] for r in rows)} solvable): states median "
            f"{statistics.median(states[0]):,.0f} -> {statistics.median(states[1]):,.0f} "
            f"(total {sum(states[0]):,} -> {sum(states[1]):,}, x{sum(states[0]) / max(1, sum(states[1])):.2f}); "
            f"CPU median {statistics.median(cpu[0]):.3f} -> {statistics.median(cpu[1]):.3f} s "
            f"(total {sum(cpu[0]):.1f} -> {sum(cpu[1]):.1f} s, x{sum(cpu[0]) / max(1e-9, sum(cpu[1])):.2f})"
        )
        solvable = [r for r in rows if r[4]]
        if solvable:
            print(
                f"       solvable only: states median {statistics.median(r[0] for r in solvable):,.0f} -> "
                f"{statistics.median(r[1] for r in solvable):,.0f}; CPU median "
                f"{statistics.median(r[2] for r in solvable):.3f} -> {statistics.median(r[3] for r in solvable):.3f} s"
            )
    print(f"peak RSS {peak_rss_mib():.0f} MiB")


if __name__ == "__main__":
    main()
