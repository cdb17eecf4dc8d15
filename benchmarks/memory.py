"""The size guard's memory estimate against the measured peak, per backend (issue 23).

    python benchmarks/memory.py [--cells 32:8 64:16 64:40 128:16] [--backends numba jax] [--seeds 0]
                                [--planner elplan] [--generator rooms64] [--timeout 600]

Each cell ``SIZE:N`` is a problem of generator ``--generator`` (default ``rooms64``) resized to
``SIZE x SIZE`` with ``N`` movables (``benchmarks/scale.py``'s :func:`scaled`), written to a
temporary JSON file and planned by ``ppp-jax plan FILE --backend B --memory-budget 1T`` in a fresh
process per backend; ``measured`` is that process's peak RSS (``wait4``), imports and all;
``estimate`` is :func:`ppp_jax.budget.estimate` for the same problem, backend and planner (what
the guard compares with ``--memory-budget``). The guard's contract: the estimate is never below the
measured peak and at most twice it (``ratio`` in [1, 2]); a row outside says ``OUTSIDE``. The last
line is ``memory_estimate_over_peak min=<a> max=<b>``.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ppp_jax import budget, io
from ppp_jax.generate import GenerationError

#: Runs ``ppp-jax`` and reports the process's own peak RSS (``VmHWM``: this program image's, not
#: the parent's that ``fork`` copied, which ``wait4``'s ``ru_maxrss`` would include) on stderr.
WRAPPER = """
import atexit, sys
def peak():
    for line in open('/proc/self/status'):
        if line.startswith('VmHWM:'):
            print('PEAK_KIB', line.split()[1], file=sys.stderr, flush=True)
atexit.register(peak)
from ppp_jax.cli import main
sys.exit(main(sys.argv[1:]))
"""


def measure(path: Path, backend: str, planner: str, timeout: float) -> tuple[int, float, str]:
    """``(peak RSS bytes, wall seconds, status)`` of ``ppp-jax plan`` on ``path`` in a fresh process."""
    cmd = [
        sys.executable,
        "-c",
        WRAPPER,
        "plan",
        str(path),
        "--backend",
        backend,
        "--planner",
        planner,
        "--memory-budget",
        "1T",
        "--time-budget",
        str(timeout),
    ]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    peak = [int(line.split()[1]) for line in done.stderr.splitlines() if line.startswith("PEAK_KIB ")]
    ended = [m.group(1) for m in re.finditer(r"^\S+: (solved|unsolvable|limit)\b", done.stdout, re.M)]
    status = (
        ended[0]
        if ended and done.returncode in (0, 1)
        else f"exit {done.returncode}: {(done.stderr.strip().splitlines() or ['?'])[-1]}"
    )
    return (peak[0] << 10) if peak else 0, wall, status


def made(generator: str, size: int, n: int, seed: int, path: Path):
    """The problem of one cell, generated (numba backend) in a child process and saved to ``path``."""
    code = (
        f"from scale import scaled; from ppp_jax import io; from ppp_jax.generate import random_problem; "
        f"io.save_problem(random_problem(scaled({generator!r}, {size}, {n}), {seed}, backend='numba'), {str(path)!r})"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=Path(__file__).resolve().parent
    )
    if done.returncode != 0:
        raise GenerationError((done.stderr.strip().splitlines() or ["?"])[-1])
    return io.load_problem(path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--cells",
        nargs="+",
        default=["32:8", "48:16", "64:16", "64:40", "96:16", "128:16"],
        help="SIZE:N problems (default 32:8 48:16 64:16 64:40 96:16 128:16)",
    )
    ap.add_argument("--backends", nargs="+", default=["numba", "jax"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--planner", default="elplan")
    ap.add_argument("--generator", default="rooms64")
    ap.add_argument(
        "--timeout", type=float, default=600.0, help="the plan's --time-budget (auto, sequential)"
    )
    ap.add_argument("--keep", type=Path, help="keep the generated problems in this folder (and reuse them)")
    ap.add_argument(
        "--max-jax-gib",
        type=float,
        default=8.0,
        help="skip a jax run whose estimate is above this many GiB (this machine's memory)",
    )
    args = ap.parse_args()
    print(
        f"# memory: {args.planner}, generator {args.generator} (resized); {time.strftime('%Y-%m-%d %H:%M')}"
    )
    print(
        "| grid | n | seed | backend | status | wall s | estimate | measured | estimate / measured |\n"
        "|---|---|---|---|---|---|---|---|---|"
    )
    ratios = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.keep or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for text in args.cells:
            size, n = (int(x) for x in text.split(":"))
            for seed in args.seeds:
                path = folder / f"{args.generator}_{size}_{n}_{seed}.json"
                if path.exists():
                    problem = io.load_problem(path)
                else:
                    try:  # in a child: this process stays small, so its children's peaks are their own
                        problem = made(args.generator, size, n, seed, path)
                    except GenerationError as err:
                        print(f"| {size}x{size} | {n} | {seed} | - | no problem: {err} |", flush=True)
                        continue
                for backend in args.backends:
                    est = budget.estimate(problem, backend, args.planner, args.timeout).bytes
                    if backend == "jax" and est > args.max_jax_gib * (1 << 30):
                        print(
                            f"| {size}x{size} | {n} | {seed} | {backend} | skipped (estimate "
                            f"{budget.gib(est)} > --max-jax-gib) | | | | |",
                            flush=True,
                        )
                        continue
                    peak, wall, status = measure(path, backend, args.planner, args.timeout)
                    ratio = est / peak
                    ratios.append(ratio)
                    flag = "" if 1 <= ratio <= 2 else " OUTSIDE"
                    print(
                        f"| {size}x{size} | {n} | {seed} | {backend} | {status} | {wall:.1f} | {budget.gib(est)} | "
                        f"{budget.gib(peak)} | {ratio:.2f}{flag} |",
                        flush=True,
                    )
    if ratios:
        print(f"memory_estimate_over_peak min={min(ratios):.2f} max={max(ratios):.2f}")


if __name__ == "__main__":
    main()
