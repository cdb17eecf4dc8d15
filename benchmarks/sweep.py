"""Time the sweeps: batched-across-problems vs one problem at a time, and the full reproduction.

    python benchmarks/sweep.py [--n 6 10] [--problems 10] [--repeats 3] [--full]

The sample runs one job's problems (both modes) twice per repeat in this process: once asking for
every problem's precedence graph in ONE kernel batch (``batch_across_problems: true``, the
default), once problem by problem; it prints the median times and their ratio. ``--full`` then runs
the paper's setup, ``python experiments/sweep.py experiment=paper_tables`` (1000 problems, both
modes), and reports its wall time and the peak resident memory of its process.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from omegaconf import OmegaConf

from ppp_jax import experiment

ROOT = Path(__file__).resolve().parent.parent


def config(out_dir: str, n: int, problems: int, batched: bool, backend: str) -> dict:
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=[f"out_dir={out_dir}", f"n={n}", "chunk=0", "progress=false",
                                           f"experiment.problems_per_n={problems}", f"backend={backend}",
                                           f"experiment.batch_across_problems={str(batched).lower()}"])
    plain = OmegaConf.to_container(cfg, resolve=False)
    plain.pop("hydra", None)
    return OmegaConf.to_container(OmegaConf.create(plain), resolve=True)


def sample(args) -> None:
    print(f"# sample: {args.problems} problems per n, both modes, backend {args.backend}, "
          f"median of {args.repeats}")
    print(f"{'n':>3} {'batched s':>10} {'one-by-one s':>13} {'ratio':>6}")
    for n in args.n:
        times: dict[bool, list[float]] = {True: [], False: []}
        for _ in range(args.repeats):
            for batched in (True, False):
                with tempfile.TemporaryDirectory() as tmp:
                    cfg = config(tmp, n, args.problems, batched, args.backend)
                    t0 = time.perf_counter()
                    experiment.run(cfg)
                    times[batched].append(time.perf_counter() - t0)
        b, o = statistics.median(times[True]), statistics.median(times[False])
        print(f"{n:3d} {b:10.2f} {o:13.2f} {o / b:6.2f}", flush=True)


def full() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, str(ROOT / "experiments" / "sweep.py"), "experiment=paper_tables",
               f"out_dir={tmp}/records", f"hydra.sweep.dir={tmp}/multirun", "progress=false"]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
        tail = proc.stdout[proc.stdout.find("# PPP experiments"):]
        print(tail)
        print(f"full paper_tables reproduction: exit {proc.returncode}, {wall / 60:.1f} min wall, "
              f"peak RSS {peak:.0f} MiB")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, nargs="+", default=[6, 10])
    ap.add_argument("--problems", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--backend", default="jax")
    ap.add_argument("--full", action="store_true")
    args = ap.parse_args()
    sample(args)
    if args.full:
        full()


if __name__ == "__main__":
    main()
