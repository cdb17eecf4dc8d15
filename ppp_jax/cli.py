"""The ``ppp-jax`` command. Exit codes (a contract): 0 solved / valid, 1 no plan / invalid, 2 bad input."""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

from . import kernels
from .errors import EXIT_BAD_INPUT, EXIT_ERROR_ROWS, EXIT_NO, EXIT_OK, InputError

__all__ = ["EXIT_BAD_INPUT", "EXIT_ERROR_ROWS", "EXIT_NO", "EXIT_OK", "main"]


def _load(args: argparse.Namespace):
    from . import io

    return io.load_problem(args.problem, level=args.level)


def _backend(
    args: argparse.Namespace, problem, planner: str = "cost-map", seconds: float | None = None, costs=None
):
    """The backend ``--backend`` names (``auto``: the fastest installed one that fits, see
    :func:`ppp_jax.budget.preference`) once its memory estimate is known to fit ``--memory-budget``,
    and that estimate; a one-line note on stderr says which backend runs and why."""
    from . import budget
    from .backends import BACKENDS, get_backend

    limit = (
        budget.parse_size(args.memory_budget) if args.memory_budget is not None else budget.default_budget()
    )
    queues = 2 if costs is not None and costs.transit != costs.push else 1
    est = budget.choose(problem, args.backend, limit, args.problem, planner, BACKENDS, seconds, queues)
    why = ""
    if args.backend == "auto":
        why = " (auto"
        if est.backend == "jax" and not budget.on_accelerator() and not budget.installed("numba"):
            why += "; pip install '.[numba]' for the faster CPU backend"
        why += ")"
    h, w = problem.shape
    print(
        f"ppp-jax: {problem.name}: {h}x{w}, {len(problem.movables)} movables; backend {est.backend}{why}, "
        f"about {budget.gib(est.bytes)} of the {budget.gib(limit)} memory budget"
        + (f"; {_time_note(args, problem)}" if planner != "cost-map" else ""),
        file=sys.stderr,
        flush=True,
    )
    try:
        return get_backend(est.backend)
    except ImportError as err:
        raise InputError(f"the {est.backend} backend is not available: {err}", "--backend") from None


def _time_note(args: argparse.Namespace, problem) -> str:
    """What bounds the plan's time, in words (the header of ``plan``)."""
    from .planners.lplan import call_limit
    from .planners.registry import REGISTRY
    from .planners.run import time_limit

    seconds = time_limit(args.planner, args.time_budget)
    text = f"planner {args.planner}, " + (
        f"time budget {seconds:g} s" if seconds is not None else "no time budget"
    )
    if REGISTRY[args.planner].call_limited and seconds is None:
        text += f" (Plan() call limit {call_limit(problem, args.limit):,})"
    return text


def cmd_show(args: argparse.Namespace) -> int:
    from . import configs

    configs.output_file(args.png, "--png")
    configs.output_file(args.cost_map, "--cost-map")
    problem = _load(args)
    rule = f", {problem.pushes} pushes" if problem.pushes != "single" else ""
    print(
        f"{problem.name}: {problem.shape[0]}x{problem.shape[1]}, {len(problem.movables)} movables{rule}",
        flush=True,
    )
    from . import render  # matplotlib: after the first line

    print(render.ascii_art(problem))
    if args.png:
        render.problem_png(problem, args.png, title=problem.name)
        print(f"wrote {args.png}")
    if args.cost_map:
        from .queries import PushQuery

        movable = _single(problem, args.movable)
        if movable.goal is None:
            raise InputError(f"movable {movable.name!r} has no goal, so it has no cost map", "--movable")
        others = [i for i, m in enumerate(problem.movables) if m is not movable]
        from .world import freeze

        query = PushQuery(freeze(problem, problem.start, others), movable.shape, movable.start, movable.goal)
        cmap = _backend(args, problem).cost_maps([query])[0]
        render.cost_map_png(
            query.obstacles, cmap, args.cost_map, title=f"{problem.name}: cost map of {movable.name}"
        )
        print(f"wrote {args.cost_map}")
    return EXIT_OK


def _single(problem, name: str | None):
    if name is not None:
        if name not in problem.names:
            raise InputError(f"no movable named {name!r} (movables: {', '.join(problem.names)})", "--movable")
        return problem.movables[problem.index(name)]
    if len(problem.movables) != 1:
        raise InputError(
            f"the problem has {len(problem.movables)} movables: choose one with --movable", "--movable"
        )
    return problem.movables[0]


def cmd_convert(args: argparse.Namespace) -> int:
    from . import configs, io

    source, target = Path(args.input), Path(args.output)
    if target.resolve() == source.resolve() or (
        target.exists() and source.exists() and target.samefile(source)
    ):
        raise InputError(
            "is the input file: write the conversion to another file (a rewrite would lose what "
            "the output format cannot hold, such as comments)",
            args.output,
        )
    configs.output_file(args.output, "OUT")
    problems = io.load_problems(args.input)
    if args.level is not None:
        if not 1 <= args.level <= len(problems):
            raise InputError(
                f"--level {args.level} is out of range: the file has {len(problems)} levels", args.input
            )
        problems = [problems[args.level - 1]]
    if Path(args.output).suffix.lower() == ".xsb":
        io.save_problems(problems, args.output)
    else:
        if len(problems) != 1:
            raise InputError(f"the file has {len(problems)} levels: choose one with --level", args.input)
        io.save_problem(problems[0], args.output)
    print(f"wrote {args.output}")
    return EXIT_OK


def cmd_plan(args: argparse.Namespace) -> int:
    from contextlib import nullcontext

    from . import configs, io
    from .planners import plan_problem
    from .planners.options import PlannerOptions
    from .progress import PIECE, CountingBackend, Progress

    configs.output_file(args.out, "--out")
    configs.output_file(args.gif, "--gif")
    options = PlannerOptions.from_args(args).checked()
    problem = _load(args)
    from .planners.run import checked_options, time_limit

    try:  # every refusal before the header line, so an error stays one line
        options = checked_options(problem, args.planner, options)
    except InputError as err:
        raise InputError(
            err.message,
            args.problem if err.source == problem.name else err.source,
            err.line,
            err.col,
            err.field,
        ) from None
    show = args.progress or sys.stderr.isatty()
    backend = CountingBackend(
        _backend(args, problem, args.planner, time_limit(args.planner, options.time_budget), options.costs),
        piece=PIECE if show else None,
    )
    t0 = time.perf_counter()
    try:
        with Progress(backend) if show else nullcontext():
            result = plan_problem(problem, args.planner, backend, options)
    except InputError as err:  # the planners name the problem; the user knows the file
        if err.source != problem.name:
            raise
        raise InputError(err.message, args.problem, err.line, err.col, err.field) from None
    result.timings["total_s"] = time.perf_counter() - t0
    plan = result.to_plan(problem)
    print(result.summary(problem))
    if args.out:
        io.save_plan(plan, args.out)
        print(f"wrote {args.out}")
    if args.gif and result.status == "solved":
        from . import render

        render.plan_gif(problem, result.moves, args.gif)
        print(f"wrote {args.gif}")
    return EXIT_OK if result.status == "solved" else EXIT_NO


def cmd_validate(args: argparse.Namespace) -> int:
    from . import io
    from .simulate import replay

    problem = _load(args)
    plan = io.load_plan(args.plan)
    if plan.get("problem_hash") not in (None, problem.digest):
        print(
            f"warning: the plan was made for another problem (hash {plan['problem_hash'][:12]}...)",
            file=sys.stderr,
        )
    if plan["status"] != "solved":
        print(f"invalid: the plan's status is {plan['status']!r}, not 'solved'")
        return EXIT_NO
    result = replay(problem, plan["moves"])
    if result.ok:
        print(
            f"valid: {len(plan['moves'])} moves ({result.pushes} pushes, {result.transits} transits) reach the goal"
        )
        return EXIT_OK
    k = result.error_index
    what = f"move {k + 1} ({plan['moves'][k]!r})" if k < len(plan["moves"]) else "the end of the plan"
    print(f"invalid at {what}: {result.reason}")
    return EXIT_NO


def cmd_warmup(args: argparse.Namespace) -> int:
    from . import warmup
    from .generate import SHAPES
    from .world import Shape

    grids = [_grid(text) for text in args.grid]
    unknown = [name for name in args.shapes if name not in SHAPES]
    if unknown:
        raise InputError(f"unknown shape {unknown[0]!r}: expected some of {', '.join(SHAPES)}", "--shapes")
    costs = _costs(args)
    names = ("jax", "numba") if args.backend == "all" else (args.backend,)
    for name in names:
        try:
            done = warmup.warm(
                grids, [Shape(SHAPES[k]) for k in args.shapes], costs, name, warmup.stderr_line
            )
        except ImportError as err:
            raise InputError(f"the {name} backend is not available: {err}", "--backend") from None
        print(done.describe())
    return EXIT_OK


def _grid(text: str) -> tuple[int, int]:
    """``HxW`` (e.g. ``32x32``) as two positive integers; InputError naming ``--grid`` otherwise."""
    parts = text.lower().split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() and int(p) > 0 for p in parts):
        raise InputError(f"expected HEIGHTxWIDTH, e.g. 32x32, got {text!r}", "--grid")
    return int(parts[0]), int(parts[1])


def _costs(args: argparse.Namespace):
    """The step costs of ``--transit-cost`` and ``--push-cost``, checked."""
    from .planners.options import PlannerOptions

    return PlannerOptions.from_args(args).checked().costs


class OneLineParser(argparse.ArgumentParser):
    """A parser whose usage errors are one line (``PROG: error: ...``, exit 2), like every other error."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="ppp-jax",
        description="PPP, the Practical Pushing Planner: plan, check, convert and draw "
        "pushing rearrangements; build the paper's tables from sweep records.",
        epilog="exit codes: 0 solved / valid, 1 no plan / invalid, 2 bad input",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def add(name: str, func: Callable[[argparse.Namespace], int], help_: str) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_, description=help_)
        p.set_defaults(func=func)
        return p

    def problem_arg(p: argparse.ArgumentParser) -> None:
        p.add_argument("problem", help="problem file: .json, .txt/.ppp (text) or .xsb (Sokoban)")
        p.add_argument("--level", type=int, default=None, help="level of a multi-level .xsb file (1-based)")

    def backend_arg(p: argparse.ArgumentParser) -> None:
        from .backends import BACKENDS

        p.add_argument(
            "--backend",
            choices=("auto", *BACKENDS),
            default="auto",
            help="kernel backend; auto (default): numba when installed (the fastest on a CPU), "
            "JAX when JAX_PLATFORMS names an accelerator, else jax for problems large enough "
            "to repay its start-up and reference for the others; the first of these whose "
            "memory estimate fits --memory-budget",
        )
        p.add_argument(
            "--memory-budget",
            default=None,
            metavar="SIZE",
            help="refuse problems that need more memory on every backend (e.g. 4G, 512M; "
            "default: half of this machine's memory)",
        )

    p = add("show", cmd_show, "print a problem as ASCII; optionally draw it or a cost map as PNG")
    problem_arg(p)
    p.add_argument("--png", help="write a picture of the problem")
    p.add_argument("--cost-map", help="write a PNG of one movable's backward cost map (others frozen)")
    p.add_argument("--movable", help="the movable for --cost-map (default: the only one)")
    backend_arg(p)

    p = add("convert", cmd_convert, "convert between problem formats (chosen by the file extensions)")
    p.add_argument("input")
    p.add_argument("output")
    p.add_argument("--level", type=int, default=None, help="level of a multi-level .xsb input (1-based)")

    p = add("plan", cmd_plan, "plan a problem, print the outcome and write the plan")
    problem_arg(p)
    p.add_argument("--out", help="write the plan JSON here")
    p.add_argument("--gif", help="write an animation of the plan")
    from .planners import PLANNERS
    from .planners.options import DEFAULT_PLANNER, add_arguments
    from .planners.registry import described

    p.add_argument("--planner", choices=PLANNERS, default=DEFAULT_PLANNER, help=described(DEFAULT_PLANNER))
    backend_arg(p)
    add_arguments(p)
    p.add_argument(
        "--progress",
        action="store_true",
        help="print a progress line on stderr every 2 s (default: only when stderr is a terminal)",
    )

    p = add("validate", cmd_validate, "replay a plan in the simulator; exit 0 if it reaches the goal")
    problem_arg(p)
    p.add_argument("plan", help="plan JSON")

    p = add(
        "warmup",
        cmd_warmup,
        "compile the kernels for the given grid sizes now (JAX: into its persistent "
        "cache, so that later runs and other processes sharing the cache start at once)",
    )
    p.add_argument(
        "--grid",
        nargs="+",
        default=["32x32"],
        metavar="HxW",
        help="grid sizes to compile for (each rounds up to its 16-cell bucket; default 32x32, the "
        "default sweep's maps)",
    )
    p.add_argument(
        "--shapes",
        nargs="+",
        default=["1x1", "2x2", "1x2", "2x1"],
        metavar="NAME",
        help="movable shapes (default: the generator's 1x1 2x2 1x2 2x1)",
    )
    p.add_argument(
        "--backend", choices=("jax", "numba", "all"), default="jax", help="which kernels (default jax)"
    )
    add_arguments(p, ("transit_cost", "push_cost"))

    from .tables_command import add_tables_parser

    add_tables_parser(sub)

    from .tabletop.cli import add_retrieve_parser

    add_retrieve_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    kernels.configure()  # JAX's process settings, applied if a JAX kernel runs
    try:
        return args.func(args)
    except InputError as err:
        print(f"ppp-jax: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("ppp-jax: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. ``ppp-jax tables ... | head``: the reader left, nothing is wrong
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the flush at exit
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
