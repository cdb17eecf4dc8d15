"""ELPLAN-k against ELPLAN on random maze32 problems (issue 11), and ELPLAN-k's k = 1 equivalence.

    python benchmarks/elplan_k.py [--n 5 6 7 8] [--seeds 15] [--backend jax]

For each n, problems of the maze32 generator with seeds 1000.. are planned by ELPLAN, by ELPLAN-k
(defaults: k = 2, 64 perturbation nodes) and by ELPLAN-k with k = 1 and no backtracking, which must
give ELPLAN's plan, status and counters exactly (checked). Every plan is replayed. Prints the
problems ELPLAN-k solves and ELPLAN does not, and a summary line.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from ppp_jax.backends import get_backend
from ppp_jax.generate import GeneratorConfig, random_problem
from ppp_jax.planners import plan_problem
from ppp_jax.planners.elplan_k import Bounds, plan_elplan_k
from ppp_jax.planners.timing import TimedBackend
from ppp_jax.simulate import replay

MAZE32 = GeneratorConfig(height=32, width=32, room_size=(5, 8), corridor_width=3, narrow_bias=1.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[5, 6, 7, 8])
    parser.add_argument("--seeds", type=int, default=15)
    parser.add_argument("--backend", default="jax")
    args = parser.parse_args()
    backend = get_backend(args.backend)
    solved = {"elplan": 0, "elplan-k": 0}
    total, t0 = 0, time.process_time()
    for n in args.n:
        for seed in range(1000, 1000 + args.seeds):
            p = random_problem(dataclasses.replace(MAZE32, movables=n), seed, backend=backend)
            a = plan_problem(p, "elplan", backend)
            same = plan_elplan_k(p, TimedBackend(backend), bounds=Bounds(1, 10**6, backtrack=False))
            assert (same.moves, same.status, same.failure) == (a.moves, a.status, a.failure), p.name
            assert {k: same.counters[k] for k in a.counters} == a.counters, p.name
            k = plan_problem(p, "elplan-k", backend)
            for r in (a, k):
                assert r.status != "solved" or replay(p, r.moves).ok, p.name
            solved["elplan"] += a.status == "solved"
            solved["elplan-k"] += k.status == "solved"
            total += 1
            if k.status == "solved" and a.status != "solved":
                print(
                    f"n={n} seed={seed}: ELPLAN {a.failure}; ELPLAN-k solved after "
                    f"{k.counters['perturbation_nodes']} nodes",
                    flush=True,
                )
    print(
        f"{total} problems: ELPLAN solved {solved['elplan']}, ELPLAN-k {solved['elplan-k']}; k = 1 without "
        f"backtracking equals ELPLAN on all; {time.process_time() - t0:.0f} s CPU"
    )


if __name__ == "__main__":
    main()
