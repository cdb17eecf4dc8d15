"""The scale table (issues 15, 26): many movables on big rooms-and-corridors maps, end to end.

    python benchmarks/scale.py [--n 10 16 32 64] [--sizes 32 48 64] [--seeds 0 1 2] [--timeout 60]
                               [--backend numba] [--planner elplan] [--generator rooms64 ...] [--no-learn]
                               [--shortcuts auto]

Problems come from ``conf/generator/<generator>.yaml`` (default ``rooms64``: movables in the rooms
away from the corridors, goals near their starts, failing movables redrawn; see the file), resized
to ``size x size`` with ``size // 16`` rooms a side, so every map has rooms of the same sizes; or,
for a generator ``big:<goals>`` (``big:near``, ``big:mid``, ``big:anywhere``, ``big:dense``), from
:mod:`ppp_jax.generate_big` (the same maps and placements, drawn in linear time; ``dense`` covers a
third of the free cells with near goals, whatever ``--n`` says). Several generators make one table.
Every (n, size, seed) runs in a fresh process (its own peak memory; numba loads its on-disk cache)
under a limit of ``--timeout`` CPU seconds for the whole process, imports included (``RLIMIT_CPU``;
status ``timeout``; ``--wall-factor`` times that in wall seconds, status ``wall limit``), in which
it loads the backend (``load_s``, one tiny query), generates the problem (``gen_s``), builds its
precedence graph once (``graph_s``: the n alone checks and 2n(n-1) pair checks, one batch),
plans it (``plan_s``: the planner, which builds the graph again; LPLAN and ELPLAN with Plan()'s
option ``learn`` unless ``--no-learn``, see :mod:`ppp_jax.planners.learn`) and replays the plan in the
simulator (a plan that fails to replay stops the table). ``total_s = gen_s + plan_s + replay``; all
times are CPU seconds (``time.process_time``), so they hold under load. ``peak`` is the process's
peak RSS. ``status``: the planner's (solved, unsolvable, limit, error), ``no problem`` (the
generator's attempts ran out), ``timeout`` or ``wall limit``; a run cut off keeps the fields it
measured before (generation and graph times). The graph's columns: ``queries``, the IsPushable tests
it stands for (n alone, 2n(n-1) pairs); ``no-kernel``, the share of its pair tests settled without a
backend query (a witness, or a movable stuck alone: :mod:`ppp_jax.planners.pairs`, from 16
movables on); ``kernel q``, the IsPushable queries it sent. ``--shortcuts off`` (``on``, ``auto``:
the default) sets ``PPP_PAIR_SHORTCUTS`` for the runs: every pair test to the backend, as before
issue 26 (the same graphs and plans, slower).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from ppp_jax.generate import GenerationError, GeneratorConfig, random_problem
from ppp_jax.planners.pairs import SWITCH
from ppp_jax.pushing_task import generator_config

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"
#: The table's columns, in order: (key, header, format).
COLUMNS = (
    ("generator", "generator", "s"),
    ("n", "n", "d"),
    ("size", "grid", "d"),
    ("seed", "seed", "d"),
    ("status", "status", "s"),
    ("planner", "planner", "s"),
    ("gen_s", "generate s", ".2f"),
    ("graph_s", "graph s", ".2f"),
    ("plan_s", "plan s", ".2f"),
    ("total_s", "total s", ".2f"),
    ("peak_mib", "peak MiB", ".0f"),
    ("queries", "graph queries", "d"),
    ("settled", "no-kernel", ".3f"),
    ("kernel_queries", "kernel q", "d"),
    ("failure", "failure", "s"),
)


def scaled(name: str, size: int, n: int) -> GeneratorConfig:
    """Generator ``name``'s config (as the sweep composes it) on a ``size x size`` map with ``size // 16``
    rooms a side and ``n`` movables."""
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        settings = OmegaConf.to_container(compose("config", overrides=[f"generator={name}"]), resolve=True)
    side = max(1, size // 16)
    return replace(generator_config(settings, n), height=size, width=size, rooms=(side, side))


def generated(generator: str, size: int, n: int, seed: int, backend):
    """Problem ``seed`` of ``generator`` (a conf/generator/ name, resized, or ``big:<goals>``)."""
    if generator.startswith("big:"):
        from ppp_jax.generate_big import BigConfig, big_problem, dense

        goals = generator.split(":", 1)[1]
        cfg = BigConfig(size=size, movables=n, goals="near" if goals == "dense" else goals)
        return big_problem(dense(cfg) if goals == "dense" else cfg, seed, backend=backend)
    return random_problem(scaled(generator, size, n), seed, backend=backend)


def planned(problem, planner: str, backend, learn: bool):
    """``planner``'s result on ``problem``: LPLAN and ELPLAN with option ``learn`` when ``learn``."""
    from ppp_jax.planners import plan_problem

    return plan_problem(
        problem, planner=planner, backend=backend, learn=learn and planner in ("elplan", "lplan")
    )


def cell(
    n: int,
    size: int,
    seed: int,
    backend_name: str,
    planner: str,
    generator: str,
    learn: bool = True,
    emit: Callable[[dict], None] = lambda fields: None,
) -> dict:
    """One run, in this (fresh) process: load, generate, graph, plan, replay (see the module docstring);
    ``emit`` gets the fields measured so far after each step (what a run cut off leaves)."""
    from ppp_jax.backends import get_backend
    from ppp_jax.planners.precedence import build
    from ppp_jax.queries import PushQuery
    from ppp_jax.simulate import replay
    from ppp_jax.world import Shape

    out: dict = {"generator": generator, "n": n, "size": size, "seed": seed, "planner": planner}
    t0 = time.process_time()
    backend = get_backend(backend_name)
    walls = np.ones((5, 5), bool)
    walls[1:4, 1:4] = False
    backend.is_pushable([PushQuery(walls, Shape(((0, 0),)), (2, 2), (2, 3))])  # compiled kernels loaded
    out["load_s"] = time.process_time() - t0
    t0 = time.process_time()
    try:
        problem = generated(generator, size, n, seed, backend)
    except GenerationError:
        return {**out, "status": "no problem", "gen_s": time.process_time() - t0, "peak_mib": peak_mib()}
    out["gen_s"] = time.process_time() - t0
    out["attempt"] = problem.meta["attempt"]
    out["n"] = len(problem.movables)
    emit(out)
    t0 = time.process_time()
    prec, out["queries"] = build(problem, problem.start, backend)
    out["graph_s"] = time.process_time() - t0
    if prec.oracle is not None:
        stats = prec.oracle.stats
        out.update(
            pairs=stats.pairs,
            settled=stats.settled_share,
            kernel_queries=stats.queries,
            grouped=stats.grouped,
            witness=stats.witness,
        )
    else:
        out.update(pairs=out["queries"] - len(problem.placed), settled=0.0, kernel_queries=out["queries"])
    emit(out)
    t0 = time.process_time()
    result = planned(problem, planner, backend, learn)
    out["plan_s"] = time.process_time() - t0
    t0 = time.process_time()
    if result.status == "solved" and not replay(problem, result.moves).ok:
        raise SystemExit(f"n={n} size={size} seed={seed}: a plan failed to replay")
    out["total_s"] = out["gen_s"] + out["plan_s"] + time.process_time() - t0
    out.update(
        status=result.status,
        failure=result.failure or "",
        problem_class=result.problem_class,
        moves=len(result.moves),
        peak_mib=peak_mib(),
        reason=result.reason or "",
    )
    return out


def peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def run_cell(generator: str, n: int, size: int, seed: int, args) -> dict:
    """:func:`cell` in a fresh process under the CPU-time limit; ``timeout`` or ``crashed`` if it dies."""
    limit = max(1, int(args.timeout))

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_CPU, (limit, limit + 5))

    cmd = [
        sys.executable,
        __file__,
        "--cell",
        str(n),
        str(size),
        str(seed),
        "--backend",
        args.backend,
        "--planner",
        args.planner,
        "--generator",
        generator,
    ] + ([] if args.learn else ["--no-learn"])
    base = {"generator": generator, "n": n, "size": size, "seed": seed, "planner": args.planner}
    # this checkout's package first (not whichever one is installed), and the shortcuts' switch
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]),
        SWITCH: getattr(args, "shortcuts", "auto"),
    }
    try:
        done = subprocess.run(
            cmd, capture_output=True, text=True, timeout=args.wall_factor * limit, preexec_fn=cap, env=env
        )
    except subprocess.TimeoutExpired as err:  # a machine too loaded to tell
        return {**base, **last_json(err.stdout), "status": "wall limit"}
    if done.returncode < 0:  # SIGXCPU: the CPU limit
        return {**base, **last_json(done.stdout), "status": "timeout"}
    if done.returncode != 0:
        raise SystemExit(
            f"n={n} size={size} seed={seed} crashed: {(done.stderr.strip().splitlines() or ['?'])[-1]}"
        )
    return last_json(done.stdout)


def last_json(stdout: str | bytes | None) -> dict:
    """The last JSON line a run printed ({} when none)."""
    text = stdout.decode() if isinstance(stdout, bytes) else stdout or ""
    lines = [line for line in text.splitlines() if line.startswith("{")]
    return json.loads(lines[-1]) if lines else {}


def row(cell_: dict) -> str:
    return "| " + " | ".join(format(cell_[k], f) if k in cell_ else "-" for k, _, f in COLUMNS) + " |"


def summary(cells: list[dict]) -> str:
    """Per (generator, n, size): the statuses over the seeds and the median total time of the runs that ended."""
    out = []
    for key in dict.fromkeys((c["generator"], c["n"], c["size"]) for c in cells):
        runs = [c for c in cells if (c["generator"], c["n"], c["size"]) == key]
        counts = {s: sum(c["status"] == s for c in runs) for s in dict.fromkeys(c["status"] for c in runs)}
        ended = [c["total_s"] for c in runs if "total_s" in c]
        graphs = [c["graph_s"] for c in runs if "graph_s" in c]
        med = lambda xs: f"{statistics.median(xs):.2f}" if xs else "-"  # noqa: E731
        out.append(
            f"| {key[0]} | {key[1]} | {key[2]}x{key[2]} | "
            + ", ".join(f"{s} {k}" for s, k in counts.items())
            + f" | {med(graphs)} | {med(ended)} | {max(c.get('peak_mib', 0) for c in runs):.0f} |"
        )
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, nargs="+", default=[10, 16, 32, 64])
    ap.add_argument("--sizes", type=int, nargs="+", default=[32, 48, 64])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--timeout", type=float, default=60.0, help="CPU seconds per run")
    ap.add_argument(
        "--wall-factor",
        type=float,
        default=20.0,
        help="wall seconds per run, in multiples of --timeout (status 'wall limit')",
    )
    ap.add_argument("--backend", default="numba")
    ap.add_argument("--planner", default="elplan")
    ap.add_argument(
        "--generator",
        nargs="+",
        default=["rooms64"],
        help="conf/generator/ files (resized) or big:near, big:mid, big:anywhere, big:dense",
    )
    ap.add_argument(
        "--learn",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="LPLAN/ELPLAN with Plan()'s option learn (--no-learn: chronological Plan())",
    )
    ap.add_argument(
        "--shortcuts",
        choices=("auto", "on", "off"),
        default="auto",
        help=f"the pair shortcuts ({SWITCH}): auto (from 16 movables on), on, off",
    )
    ap.add_argument("--json", type=Path, help="also write every run's fields to this JSON file")
    ap.add_argument("--cell", nargs=3, type=int, metavar=("N", "SIZE", "SEED"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.cell:

        def emit(fields: dict) -> None:
            print(json.dumps(fields), flush=True)

        emit(cell(*args.cell, args.backend, args.planner, args.generator[0], args.learn, emit))
        return
    print(
        f"# scale: {args.planner}{' (learn)' if args.learn else ''} on {args.backend}, generators {' '.join(args.generator)}, "
        f"{args.timeout:g} CPU s per run, pair shortcuts {args.shortcuts}; {time.strftime('%Y-%m-%d %H:%M')}"
    )
    print("| " + " | ".join(h for _, h, _ in COLUMNS) + " |\n|" + "---|" * len(COLUMNS))
    cells = []
    for generator in args.generator:
        for size in args.sizes:
            for n in args.n:
                for seed in args.seeds:
                    cells.append(run_cell(generator, n, size, seed, args))
                    print(row(cells[-1]), flush=True)
    print(
        "\n| generator | n | grid | statuses | median graph s | median total s | max peak MiB |\n"
        "|---|---|---|---|---|---|---|"
    )
    print(summary(cells))
    if args.json:
        args.json.write_text(json.dumps(cells, indent=1))


if __name__ == "__main__":
    main()
