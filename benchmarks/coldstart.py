"""Cold start: the README's main job in a fresh process, first with empty caches, then warm.

    python benchmarks/coldstart.py [--backends jax numba] [--repeats 3] [--override KEY=VALUE ...]

For each backend: ``python experiments/sweep.py backend=<b>`` (the README's main job: 8 problems
per n = 3..10, both modes, tables printed) in a fresh process with an empty cache directory
(``PPP_JAX_CACHE`` for JAX, ``NUMBA_CACHE_DIR`` for numba), then ``--repeats`` more times with
that cache warm (new output folders: nothing is resumed). Reports each run's wall seconds, CPU
seconds, seconds to the first output and peak resident memory (the child's own, from ``wait4``);
for JAX also the programs it compiled and loaded and the seconds XLA compiled, from the process's
compile report (``PPP_JAX_COMPILE_REPORT``: JAX's monitoring events, see
``ppp_jax.kernels.compiles``). Warm figures are medians. The last line:

    coldstart jax cold_s=<a> warm_s=<b> programs=<c> compile_s=<d> numba cold_s=<e> warm_s=<f>
"""

from __future__ import annotations

import argparse
import json
import os
import select
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

ROOT = Path(__file__).resolve().parent.parent


class Run(NamedTuple):
    wall_s: float
    cpu_s: float
    first_output_s: float
    peak_mib: float
    report: dict | None


def run_job(backend: str, cache: Path, out: Path, overrides: list[str]) -> Run:
    """One fresh process of the main job; its times, memory and (JAX) compile report."""
    report = out.with_suffix(".json")
    env = {**os.environ, "JAX_PLATFORMS": os.environ.get("JAX_PLATFORMS", "cpu")}
    env["PPP_JAX_CACHE" if backend == "jax" else "NUMBA_CACHE_DIR"] = str(cache)
    env["PPP_JAX_COMPILE_REPORT"] = str(report)
    cmd = [
        sys.executable,
        str(ROOT / "experiments" / "sweep.py"),
        f"backend={backend}",
        f"out_dir={out}",
        *overrides,
    ]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    first = None
    tail = b""
    assert proc.stdout is not None
    while True:
        ready, _, _ = select.select([proc.stdout], [], [], 1.0)
        if ready:
            chunk = os.read(proc.stdout.fileno(), 65536)
            if not chunk:
                break
            if first is None and chunk.strip():
                first = time.perf_counter() - t0
            tail = (tail + chunk)[-4000:]
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{tail.decode(errors='replace')}")
    data = json.loads(report.read_text()) if report.exists() else None
    return Run(
        wall,
        usage.ru_utime + usage.ru_stime,
        first if first is not None else wall,
        usage.ru_maxrss / 1024,
        data,
    )


def describe(label: str, run: Run) -> str:
    text = (
        f"{label:12} wall {run.wall_s:6.1f} s  cpu {run.cpu_s:6.1f} s  first output {run.first_output_s:4.1f} s  "
        f"peak {run.peak_mib:6.0f} MiB"
    )
    if run.report is not None:
        r = run.report
        text += (
            f"  programs compiled {sum(r['compiled'].values())} ({r['compile_s']:.1f} s), "
            f"loaded {sum(r['loaded'].values())}"
        )
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--backends", nargs="+", default=["jax", "numba"], choices=["jax", "numba"])
    parser.add_argument("--repeats", type=int, default=3, help="warm runs per backend (median reported)")
    parser.add_argument("--override", nargs="*", default=["tables.print=true"], help="extra Hydra overrides")
    args = parser.parse_args()
    summary: dict[str, dict[str, float]] = {}
    print(
        f"# coldstart: python experiments/sweep.py backend=<b> {' '.join(args.override)}; "
        f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}",
        flush=True,
    )
    with tempfile.TemporaryDirectory(prefix="ppp-coldstart-") as tmp:
        for backend in args.backends:
            cache = Path(tmp) / f"cache-{backend}"
            cold = run_job(backend, cache, Path(tmp) / f"{backend}-cold", args.override)
            print(describe(f"{backend} cold", cold), flush=True)
            warm = []
            for k in range(args.repeats):
                warm.append(run_job(backend, cache, Path(tmp) / f"{backend}-warm{k}", args.override))
                print(describe(f"{backend} warm", warm[-1]), flush=True)
            summary[backend] = {"cold_s": cold.wall_s, "warm_s": statistics.median(r.wall_s for r in warm)}
            if cold.report is not None and backend == "jax":
                summary[backend]["programs"] = sum(cold.report["compiled"].values())
                summary[backend]["compile_s"] = cold.report["compile_s"]
    parts = []
    for backend, figures in summary.items():
        parts.append(backend)
        parts += [f"{k}={v:.1f}" if isinstance(v, float) else f"{k}={v}" for k, v in figures.items()]
    print("coldstart " + " ".join(parts))


if __name__ == "__main__":
    main()
