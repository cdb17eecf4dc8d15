"""Time the planners on random rooms-and-corridors problems (n = 3..10) and on one 32-movable problem.

    python benchmarks/planners.py [--backend reference] [--size 24] [--per-n 3] [--n 3 10]
                                  [--planner elplan] [--nontrivial] [--no-big] [--seed 0]

Each random problem comes from the sweeps' generator (``ppp_jax.generate.random_problem`` with
``GeneratorConfig(height=size, width=size, movables=n)``): a rooms-and-corridors map, movables of a
few shapes at random starts and goals, each pushable to its goal alone. ``--nontrivial`` keeps only
problems that the flat planner fails (as the paper did). Per n the table shows the outcome classes (lin counts flat
and linear, uns every unsolved problem, lim those of them that hit the Plan() limit), the mean time
per problem and its split (Table IV), and the mean counters (Table III). The big problem is a
14x26 open room with 32 1x1 movables on a lattice, each one cell from its goal: a linear problem.
"""

from __future__ import annotations

import argparse
import shlex
import statistics
import sys
import time

import numpy as np

from ppp_jax.backends import get_backend
from ppp_jax.generate import GeneratorConfig, random_problem
from ppp_jax.planners import plan_problem
from ppp_jax.simulate import replay
from ppp_jax.world import DIR_VECTORS, Movable, Problem, Shape

ONE = Shape(((0, 0),))
SPLIT = ("precedence_s", "perturb_s", "search_s", "paths_s")
COUNTERS = {
    "plan_calls": "plan",
    "backtracks": "backtr",
    "push_c_path_calls": "pushcp",
    "is_pushable_calls": "ispush",
    "perturbed_movables": "perturb",
}


def big_problem(rng: np.random.Generator) -> Problem:
    """32 1x1 movables on a 3-spaced lattice of a 14x26 open room, each one random step from its goal."""
    walls = np.zeros((14, 26), dtype=bool)
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    movables = []
    for r in (2, 5, 8, 11):
        for c in range(2, 24, 3):
            dr, dc = list(DIR_VECTORS.values())[int(rng.integers(4))]
            movables.append(Movable(f"M{len(movables)}", ONE, (r, c), (r + dr, c + dc)))
    return Problem("open32", walls, (1, 1), None, tuple(movables))


def run(problem: Problem, planner: str, backend) -> tuple[object, float]:
    t0 = time.perf_counter()
    result = plan_problem(problem, planner, backend)
    elapsed = time.perf_counter() - t0
    if result.status == "solved" and not replay(problem, result.moves).ok:
        raise AssertionError(f"{problem.name}: the plan does not replay")
    return result, elapsed


def mean(values) -> float:
    values = list(values)
    return statistics.fmean(values) if values else 0.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--backend", choices=("reference", "jax"), default="reference")
    ap.add_argument("--planner", choices=("elplan", "lplan", "flat"), default="elplan")
    ap.add_argument("--size", type=int, default=24, help="side of the square random maps (default 24)")
    ap.add_argument("--per-n", type=int, default=3, help="problems per n (default 3)")
    ap.add_argument(
        "--n", type=int, nargs=2, default=(3, 10), metavar=("LO", "HI"), help="range of n (default 3 10)"
    )
    ap.add_argument("--nontrivial", action="store_true", help="keep only problems the flat planner fails")
    ap.add_argument("--no-big", action="store_true", help="skip the 32-movable problem")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--verbose", action="store_true", help="print why each unsolved problem failed")
    args = ap.parse_args()
    backend = get_backend(args.backend)
    rng = np.random.default_rng(args.seed)
    print("$ python " + " ".join(shlex.quote(a) for a in sys.argv))
    print(
        f"{args.planner} on the {backend.name} backend, {args.size}x{args.size} rooms-and-corridors maps, "
        f"{args.per_n} problems per n{' (non-trivial only)' if args.nontrivial else ''}"
    )
    head = (
        f"{'n':>3} {'lin':>4} {'eps':>4} {'uns':>4} {'lim':>4} {'total s':>8} "
        + " ".join(f"{k[:-2]:>10}" for k in SPLIT)
        + " "
        + " ".join(f"{v:>7}" for v in COUNTERS.values())
    )
    print(head)
    for n in range(args.n[0], args.n[1] + 1):
        cfg = GeneratorConfig(height=args.size, width=args.size, movables=n, nontrivial=args.nontrivial)
        results = [
            run(random_problem(cfg, args.seed + k, backend, name=f"n{n}-{k}"), args.planner, backend)
            for k in range(args.per_n)
        ]
        classes = [r.problem_class for r, _ in results]
        total = mean(t for _, t in results)
        split = [mean(r.timings.get(k, 0.0) for r, _ in results) for k in SPLIT]
        share = [f"{s:6.2f} {100 * s / total if total else 0:2.0f}%" for s in split]
        counts = [mean(r.counters.get(k, 0) for r, _ in results) for k in COUNTERS]
        print(
            f"{n:3d} {classes.count('linear') + classes.count('flat'):4d} {classes.count('eps-linear'):4d} "
            f"{classes.count('unsolved'):4d} {sum(r.status == 'limit' for r, _ in results):4d} {total:8.2f} "
            + " ".join(f"{s:>10}" for s in share)
            + " "
            + " ".join(f"{c:7.1f}" for c in counts)
        )
        if args.verbose:
            for r, _ in results:
                if r.status != "solved":
                    print(f"      {r.status}: {r.reason}")
    if not args.no_big:
        problem = big_problem(rng)
        result, elapsed = run(problem, args.planner, backend)
        split = ", ".join(f"{k}={result.timings.get(k, 0.0):.2f}" for k in SPLIT)
        counts = ", ".join(f"{k}={result.counters.get(k, 0)}" for k in COUNTERS)
        print(
            f"{problem.name}: {len(problem.movables)} movables, {result.status} ({result.problem_class}), "
            f"{len(result.moves)} moves in {elapsed:.2f}s [{split}] [{counts}]"
        )
    print(time.strftime("%Y-%m-%d %H:%M"))


if __name__ == "__main__":
    main()
