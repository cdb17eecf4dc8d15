"""``ppp-jax retrieve``: grasp an obstructed object with Algorithm 1 and print how it went.

Exit codes as for every ``ppp-jax`` command: 0 when the target ends in the gripper (and the plan
replays in the simulator), 1 otherwise, 2 on bad input (raised as InputError, reported by ``main``).
"""

from __future__ import annotations

import argparse
import time

from ..errors import InputError
from ..vocab import DEFAULT_TASK_PLANNER
from ..vocab import TASK_PLANNERS as PLANNERS
from .methods import METHODS
from .motion import BACKENDS

EXIT_OK, EXIT_NO = 0, 1


def add_retrieve_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``retrieve`` sub-command on an ``add_subparsers()`` object."""
    help_ = "grasp the target of a tabletop scene (Lee & Kim's TAMP); print the rounds, poses and counts"
    p = subparsers.add_parser("retrieve", help=help_, description=help_)
    p.set_defaults(func=cmd_retrieve)
    p.add_argument("scene", help="scene file: .scene.json (JSON) or .scene.txt (text)")
    p.add_argument(
        "--method",
        choices=tuple(METHODS),
        default="clearance",
        help="clearance: put obstacles outside the negative goal region (the paper); "
        "srivastava: put them at any valid place (baseline); srivastava_sampled: any valid "
        "place and blind sampled grasps. Default: clearance",
    )
    p.add_argument(
        "--planner",
        choices=PLANNERS,
        default=DEFAULT_TASK_PLANNER,
        help="PDDL task planner: pyperplan on the ground task, or Fast Downward through unified-planning "
        "(default: pyperplan)",
    )
    p.add_argument(
        "--backend",
        choices=("auto", *BACKENDS),
        default="auto",
        help="motion-level queries: NumPy reference or JAX kernels; auto (default): the fastest "
        "here (the reference on a CPU, JAX when JAX_PLATFORMS names an accelerator)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the baseline's placements (default 0)")
    p.add_argument("--max-rounds", type=int, default=200, help="re-planning rounds at most (default 200)")
    p.add_argument("--out", help="write the plan JSON here")
    p.add_argument("--gif", help="write an animation of the executed plan")
    return p


def cmd_retrieve(args: argparse.Namespace) -> int:
    from ..budget import resolve_backend
    from ..configs import output_file
    from .io import load_scene, plan_dict, save_plan

    if args.max_rounds < 1:
        raise InputError(f"expected a positive number of rounds, got {args.max_rounds}", "--max-rounds")
    output_file(args.out, "--out")  # before the work: a bad path is known now (writers check again)
    output_file(args.gif, "--gif")
    backend = resolve_backend(args.backend, BACKENDS, "--backend")
    scene = load_scene(args.scene)
    h, w = scene.shape
    print(
        f"{scene.name}: {h}x{w}, {len(scene.objects)} objects, target {scene.target}, reach {scene.reach}; "
        f"method {args.method}, planner {args.planner}, backend {backend}",
        flush=True,
    )
    from .render import plan_gif, scene_ascii  # matplotlib and the task planners: after the first line
    from .simulate import replay
    from .tamp import retrieve

    print(scene_ascii(scene))
    t0 = time.perf_counter()
    result = retrieve(scene, args.method, args.planner, backend, args.seed, args.max_rounds)
    elapsed = time.perf_counter() - t0
    for k, rnd in enumerate(result.rounds, 1):
        print(
            f"round {k}: task plan of {len(rnd.plan)} actions ({rnd.planner_s:.3f} s), {rnd.executed} executed"
        )
        for i, action in enumerate(rnd.plan):
            mark = "  <- " + rnd.error.reason if rnd.error is not None and i == rnd.executed else ""
            print(f"  {i + 1:2d} {action}{mark}")
        if rnd.error is not None and rnd.error.facts:
            print("  learned: " + ", ".join(f"{f[0]}({', '.join(f[1:])})" for f in rnd.error.facts))
    print("bound poses:")
    for ref, value in result.bound.items():
        if not ref.startswith(("robot_mp_", "larm_mp_")):
            slot = f" ({scene.slots[value]})" if value in scene.slots else ""  # type: ignore[index]
            print(f"  {ref} = {_pose(value)}{slot}")
    check = replay(scene, result.steps)
    counts = result.counts()
    print(
        f"status: {result.status}"
        + (f" ({result.reason})" if result.reason else "")
        + f"; clearances {result.clearances}, duplicated {result.duplicated}, distinct moved "
        f"{counts['distinct_moved']}, new obstacles {counts['new_obstacles']}, rounds {len(result.rounds)}, "
        f"steps {len(result.steps)}, task-planner calls {counts['planner_calls']}, motion checks "
        f"{counts['motion_checks']}; {elapsed:.2f} s"
    )
    print(
        "replay: "
        + (
            "the target ends in the gripper"
            if check.ok
            else f"invalid at step {check.error_index + 1}: {check.reason}"
        )
    )
    if args.out:
        save_plan(plan_dict(result, {"total_s": round(elapsed, 6)}), args.out)
        print(f"wrote {args.out}")
    if args.gif:
        plan_gif(scene, result.steps, args.gif)
        print(f"wrote {args.gif}")
    return EXIT_OK if result.status == "solved" and check.ok else EXIT_NO


def _pose(value: object) -> str:
    from .world import Reach

    if isinstance(value, Reach):
        return f"reach from {list(value.base)} {value.letter} x{value.length} to {list(value.cell)}"
    return str(list(value))  # type: ignore[call-overload]
