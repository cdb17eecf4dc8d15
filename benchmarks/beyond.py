"""Beyond epsilon-linear (issue 11): the sequential and auto planners against ELPLAN and the exact planner.

    python benchmarks/beyond.py [--parts tiny maze sokoban] [--backend jax] [--tiny 40 20]
                                [--maze-per-n 5] [--n 3 10] [--sokoban 25] [--seconds 60]

(a) ``tiny``: the exact planner's tiny problems (generator ``tiny``, the ``beyond_paper``
    experiment's problems for n = 2 and 3; ``--tiny`` problems per n, exact budget 4,000,000
    states): the share of the truly solvable ones that auto solves, and any disagreement.
(b) ``maze``: the ``paper_tables`` problems (generator ``maze32``, seed 0) whose maximal precedence
    graph has a cycle, the first ``--maze-per-n`` of each n: the success rate of ELPLAN, ELPLAN-k
    (default bounds, ``--seconds`` of wall time) and auto, with the mean and median time per
    problem; a problem auto proves unsolvable is counted apart (the paper's rate is of solvable
    problems).
(c) ``sokoban``: ``--sokoban`` random 10x10 four-box levels (:mod:`ppp_jax.sokoban`, seeds 0..):
    the share that sequential and auto solve within ``--seconds`` each, and the median time.

Every plan is replayed by the simulator (a plan that does not replay aborts the run). Times are
wall seconds (the planners' budgets are wall time) and CPU seconds (``time.process_time``, which
the machine's load inflates less); medians over problems.
"""

from __future__ import annotations

import argparse
import dataclasses
import shlex
import statistics
import sys
import time
from pathlib import Path

from omegaconf import OmegaConf

from ppp_jax import pushing_task
from ppp_jax.backends import Backend, get_backend
from ppp_jax.errors import InputError
from ppp_jax.planners import plan_problem
from ppp_jax.planners.elplan_k import DEFAULT_BOUNDS, plan_elplan_k
from ppp_jax.planners.precedence import build, find_cycle
from ppp_jax.simulate import replay
from ppp_jax.sokoban import random_level
from ppp_jax.vocab import AUTO_STAGES
from ppp_jax.world import Problem

ROOT = Path(__file__).resolve().parent.parent


def config(experiment_name: str) -> dict:
    """The resolved sweep config of ``experiment_name`` (as ``experiments/sweep.py`` composes it)."""
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=[f"experiment={experiment_name}", "out_dir=unused"])
    plain = OmegaConf.to_container(cfg, resolve=False)
    plain.pop("hydra", None)
    return OmegaConf.to_container(OmegaConf.create(plain), resolve=True)


def run(problem: Problem, planner: str, backend: Backend, **kw):
    """``(result, wall s, cpu s)``; a solved plan must replay. ``elplan-k`` takes ``seconds``."""
    t0, c0 = time.perf_counter(), time.process_time()
    if planner == "elplan-k":
        result = plan_elplan_k(
            problem, backend, bounds=dataclasses.replace(DEFAULT_BOUNDS, seconds=kw["seconds"])
        )
    else:
        result = plan_problem(problem, planner, backend, **kw)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    if result.status == "solved" and not replay(problem, result.moves).ok:
        raise AssertionError(f"{problem.name}: the {planner} plan does not replay")
    return result, wall, cpu


def median(values) -> float:
    values = list(values)
    return statistics.median(values) if values else float("nan")


def part_tiny(args, backend: Backend) -> None:
    cfg = config("beyond_paper")
    print("## (a) tiny problems (generator tiny): auto against the exact planner's labels")
    print(
        f"{'n':>2} {'labelled':>8} {'solvable':>8} {'auto':>5} {'share':>6} {'elplan':>6} "
        f"{'auto med s':>10} {'exact med s':>11} {'wrong':>5}"
    )
    total_solvable = total_auto = 0
    for n, count in zip((2, 3), args.tiny, strict=False):
        labelled = solvable = by_auto = by_elplan = wrong = 0
        auto_t, exact_t = [], []
        for index in range(count):
            p = pushing_task.make_problem(cfg, n, index, backend)
            if isinstance(p, str):
                continue
            try:
                exact, _, exact_cpu = run(p, "exact", backend, state_budget=4_000_000)
            except InputError:
                continue
            labelled += 1
            exact_t.append(exact_cpu)
            auto, _, auto_cpu = run(p, "auto", backend, time_budget=args.seconds)
            auto_t.append(auto_cpu)
            if exact.status == "solved":
                solvable += 1
                by_auto += auto.status == "solved"
                by_elplan += auto.status == "solved" and auto.counters.get("stage") == 1
            wrong += (exact.status == "unsolvable") != (auto.status == "unsolvable")
            if auto.status not in ("solved", "unsolvable") or (
                (exact.status == "solved") != (auto.status == "solved")
            ):
                print(f"   {p.name}: exact {exact.status}, auto {auto.status} ({auto.reason})", flush=True)
        total_solvable += solvable
        total_auto += by_auto
        share = 100 * by_auto / solvable if solvable else float("nan")
        print(
            f"{n:2d} {labelled:8d} {solvable:8d} {by_auto:5d} {share:5.1f}% {by_elplan:6d} "
            f"{median(auto_t):10.3f} {median(exact_t):11.3f} {wrong:5d}",
            flush=True,
        )
    if total_solvable:
        print(
            f"all: auto solves {total_auto}/{total_solvable} = {100 * total_auto / total_solvable:.1f}% "
            f"of the truly solvable tiny problems (cpu s)\n"
        )


def part_maze(args, backend: Backend) -> None:
    cfg = config("paper_tables")
    print("## (b) paper_tables problems (maze32) whose maximal precedence graph has a cycle")
    print(
        f"{'n':>2} {'cyclic':>6} {'proven':>6} {'elplan':>6} {'elpk':>5} {'auto':>5} {'by seq':>6} "
        f"{'elplan wall':>11} {'elpk wall':>9} {'auto wall':>9} {'auto med':>8} {'auto cpu':>8}"
    )
    tot = {"cyclic": 0, "unsolvable": 0, "elplan": 0, "elplan-k": 0, "auto": 0}
    for n in range(args.n[0], args.n[1] + 1):
        rows = []
        for index in range(int(cfg["experiment"]["problems_per_n"])):
            if len(rows) == args.maze_per_n:
                break
            p = pushing_task.make_problem(cfg, n, index, backend)
            if isinstance(p, str):
                continue
            prec, _ = build(p, p.start, backend)
            if find_cycle(prec.mpg) is None:
                continue
            el, el_wall, _ = run(p, "elplan", backend)
            ek, ek_wall, _ = run(p, "elplan-k", backend, seconds=args.seconds)
            au, au_wall, au_cpu = run(p, "auto", backend, time_budget=args.seconds)
            by_seq = au.status == "solved" and au.counters.get("stage") == AUTO_STAGES.index("sequential") + 1
            rows.append(
                (
                    au.status == "unsolvable",
                    el.status == "solved",
                    ek.status == "solved",
                    au.status == "solved",
                    by_seq,
                    el_wall,
                    ek_wall,
                    au_wall,
                    au_cpu,
                )
            )
            print(
                f"   {p.name}: elplan {el.status} {el_wall:.2f}s, elplan-k {ek.status} {ek_wall:.2f}s "
                f"({ek.counters.get('perturbation_nodes')} nodes, {ek.counters.get('relaxed_nodes')} relaxed), "
                f"auto {au.status} {au_wall:.2f}s stage {au.counters.get('stage')}"
                + ("" if au.status == "solved" else f" ({au.reason})"),
                flush=True,
            )
        if not rows:
            continue
        uns, els, eks, aus, seqs, elw, ekw, auw, auc = zip(*rows, strict=True)
        for key, col in (
            ("cyclic", [1] * len(rows)),
            ("unsolvable", uns),
            ("elplan", els),
            ("elplan-k", eks),
            ("auto", aus),
        ):
            tot[key] += sum(col)
        print(
            f"{n:2d} {len(rows):6d} {sum(uns):6d} {sum(els):6d} {sum(eks):5d} {sum(aus):5d} {sum(seqs):6d} "
            f"{statistics.fmean(elw):10.2f}s {statistics.fmean(ekw):8.2f}s {statistics.fmean(auw):8.2f}s "
            f"{median(auw):7.2f}s {statistics.fmean(auc):7.2f}s",
            flush=True,
        )
    if tot["cyclic"]:
        c, u = tot["cyclic"], tot["unsolvable"]
        rate = " ".join(f"{k} {tot[k]}/{c} = {100 * tot[k] / c:.0f}%" for k in ("elplan", "elplan-k", "auto"))
        print(
            f"all: {c} cyclic problems: {rate}; {u} proven unsolvable (by auto's sequential stage); of the "
            f"other {c - u}: "
            + " ".join(f"{k} {100 * tot[k] / (c - u):.0f}%" for k in ("elplan", "elplan-k", "auto"))
            + " (times: mean wall s per problem, auto also median wall and mean cpu)\n"
        )


def part_sokoban(args, backend: Backend) -> None:
    print(f"## (c) {args.sokoban} random 10x10 four-box Sokoban levels, {args.seconds:g} s each")
    levels = [random_level(seed) for seed in range(args.sokoban)]
    for planner in ("elplan", "sequential", "auto"):
        kw = {} if planner == "elplan" else {"time_budget": args.seconds}
        res = [run(p, planner, backend, **kw) for p in levels]
        ok = [(r, w, c) for r, w, c in res if r.status == "solved"]
        print(
            f"{planner:>10}: solved {len(ok)}/{len(levels)} = {100 * len(ok) / len(levels):.0f}%, median time of "
            f"the solved {median(w for _, w, _ in ok):.2f} s wall, {median(c for _, _, c in ok):.2f} s cpu; "
            f"median over all {median(w for _, w, _ in res):.2f} s wall",
            flush=True,
        )
    print()


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--parts", nargs="+", default=["tiny", "maze", "sokoban"], choices=["tiny", "maze", "sokoban"]
    )
    ap.add_argument("--backend", default="jax")
    ap.add_argument("--tiny", type=int, nargs="+", default=[40, 20], help="problems for n = 2 and 3")
    ap.add_argument("--maze-per-n", type=int, default=5)
    ap.add_argument("--n", type=int, nargs=2, default=[3, 10])
    ap.add_argument("--sokoban", type=int, default=25)
    ap.add_argument("--seconds", type=float, default=60.0, help="auto's and sequential's time budget")
    args = ap.parse_args(argv)
    print(
        "# "
        + " ".join(
            ["python", "benchmarks/beyond.py", *map(shlex.quote, sys.argv[1:] if argv is None else argv)]
        )
    )
    backend = get_backend(args.backend)
    parts = {"tiny": part_tiny, "maze": part_maze, "sokoban": part_sokoban}
    for name in args.parts:
        parts[name](args, backend)


if __name__ == "__main__":
    main()
