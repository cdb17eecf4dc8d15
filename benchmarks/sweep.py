"""Time the sweeps: batched-across-problems vs one problem at a time, and the full reproduction.

    python benchmarks/sweep.py [--n 6 7 8 9 10] [--problems 8] [--repeats 5] [--backend jax] [--jobs]
                               [--chunks] [--ceiling] [--full | --full-only] [--override ...] [--keep DIR]

The chunk sample (the issue's figure): for each n, ``--problems`` problems of the sweep's default
config are generated once, then planned (ELPLAN, both modes) in two ways that take turns: the whole
chunk in ONE schedule (:func:`ppp_jax.pushing_task.plan_chunk`: every search of every problem side
by side, each backend call carrying the queries of all of them; ``batch_across_problems: true``)
and problem by problem (the same code with a chunk of one). The process runs on one core (JAX with
one CPU device); times are CPU seconds, medians of the interleaved runs; the records of both ways
are checked equal (times aside). It also prints how many backend calls and queries each way made
and how the backend time splits per call and per query (a least-squares fit over the methods'
calls) and how much of each way's time is outside the backend (planners, scheduler, replays). ``--chunks``
(JAX) also times the port search per query against the queries a call holds, on the sample's own
IsPushable and contact queries (what :data:`ppp_jax.kernels.batch.SEARCH_CAPACITY` rests on). ``--ceiling``
also gives the bound of batching on this machine (:func:`ceiling`): per query method, the sample's
queries answered as the batched way asked them, as the one-at-a-time way asked them and all in ONE
call, the whole sample (every n) planned in ONE schedule, and the bound of the ratio they give.
``--jobs`` also times whole sweep jobs (generation included) each way. ``--full`` first runs
the paper's setup, ``python experiments/sweep.py experiment=paper_tables`` (1000 problems, both
modes; its jobs on one process per core, ``--override hydra/launcher=basic`` for one process), on
every core (before this process pins itself to one), and reports its wall time, the CPU time of
every process and the peak memory of all of them together; ``--full-only`` skips the sample.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import NamedTuple

import numpy as np
from omegaconf import OmegaConf

ROOT = Path(__file__).resolve().parent.parent
#: Columns that differ between runs (times, and the config that names the batching mode).
UNSTABLE = ("config",)


def config(out_dir: str, n: int, problems: int, batched: bool, backend: str) -> dict:
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose(
            "config",
            overrides=[
                f"out_dir={out_dir}",
                f"n={n}",
                "chunk=0",
                "progress=false",
                f"experiment.problems_per_n={problems}",
                f"backend={backend}",
                f"experiment.batch_across_problems={str(batched).lower()}",
            ],
        )
    plain = OmegaConf.to_container(cfg, resolve=False)
    plain.pop("hydra", None)
    return OmegaConf.to_container(OmegaConf.create(plain), resolve=True)


class Tally:
    """``inner`` with, per query method, its calls, queries and CPU seconds counted."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.name = inner.name
        self.calls: Counter[str] = Counter()
        self.queries: Counter[str] = Counter()
        self.seconds: Counter[str] = Counter()
        self.samples: list[tuple[str, int, float]] = []

    def __getattr__(self, attr: str):
        from ppp_jax.backends import QUERY_METHODS

        method = getattr(self.inner, attr)
        if attr not in QUERY_METHODS:
            return method

        def call(queries, *args, **kwargs):
            t0 = time.process_time()
            out = method(queries, *args, **kwargs)
            spent = time.process_time() - t0
            self.calls[attr] += 1
            self.queries[attr] += len(queries)
            self.seconds[attr] += spent
            self.samples.append((attr, len(queries), spent))
            return out

        return call


def split_time(samples: list[tuple[str, int, float]], method: str) -> tuple[float, float]:
    """Least-squares ``seconds = per_call + per_query * queries`` over the calls of ``method``, in ms."""
    rows = [(q, s) for m, q, s in samples if m == method]
    if len(rows) < 2 or len({q for q, _ in rows}) < 2:
        return float("nan"), float("nan")
    q, s = np.array(rows, dtype=float).T
    per_query, per_call = np.polyfit(q, s, 1)
    return 1e3 * per_call, 1e3 * per_query


class Sample(NamedTuple):
    """The chunk sample: per n its config and its problems (index -> problem, or why none was made)."""

    backend: object
    n_values: list[int]
    cfgs: dict[int, dict]
    made: dict[int, dict]


def make_sample(backend_name: str, n_values: list[int], problems: int) -> Sample:
    from ppp_jax import pushing_task
    from ppp_jax.backends import get_backend

    backend = get_backend(backend_name)
    cfgs = {n: config(tempfile.gettempdir(), n, problems, True, backend_name) for n in n_values}
    made = {
        n: {i: pushing_task.make_problem(cfgs[n], n, i, backend) for i in range(problems)} for n in n_values
    }
    return Sample(backend, n_values, cfgs, made)


def plan_sample(sample: Sample, way: str, backend=None) -> list[dict]:
    """The sample's records planned ``way``: ``batched`` (each n's problems in ONE schedule, as a sweep
    job), ``one`` (problem by problem, the same code with a chunk of one) or ``all`` (every problem of
    every n in ONE schedule); with ``backend`` (default: the sample's) under a
    :class:`~ppp_jax.backends.MemoBackend` per schedule's job, as a sweep job: IsPushable answers shared."""
    from ppp_jax import pushing_task
    from ppp_jax.backends import MemoBackend

    inner = backend or sample.backend
    if way == "all":
        chunks = [pushing_task.Chunk(sample.cfgs[n], n, 0, "sample", sample.made[n]) for n in sample.n_values]
        outs = pushing_task.plan_chunks(chunks, MemoBackend(inner))
        return [r for c, out in zip(chunks, outs, strict=True) for i in c.problems for r in out[i]]
    rows = []
    for n in sample.n_values:
        memo = MemoBackend(inner)
        made = sample.made[n]
        for group in [made] if way == "batched" else [{i: p} for i, p in made.items()]:
            out = pushing_task.plan_chunk(sample.cfgs[n], n, 0, "sample", memo, group)
            rows += [r for i in group for r in out[i]]
    return rows


def stable(rows: list[dict]) -> list[dict]:
    """``rows`` without the columns that differ between runs (times, the config)."""
    return [{k: v for k, v in r.items() if not k.endswith("_s") and k not in UNSTABLE} for r in rows]


def chunk_sample(backend_name: str, n_values: list[int], problems: int, repeats: int) -> float:
    """The chunk sample (see the module docstring); returns one-at-a-time CPU time over batched."""
    sample = make_sample(backend_name, n_values, problems)
    backend = sample.backend

    def plan(batched: bool, tally: Tally | None = None) -> list[dict]:
        return plan_sample(sample, "batched" if batched else "one", tally)

    first = {b: plan(b) for b in (True, False)}  # warm: JAX compiles here (every chunk size)
    if stable(first[True]) != stable(first[False]):
        raise SystemExit("batched and one-at-a-time records differ")
    if not all(r["plan_valid"] for r in first[True] if r["status"] == "solved"):
        raise SystemExit("a plan failed to replay")
    times: dict[bool, list[float]] = {True: [], False: []}
    for r in range(repeats):
        for batched in (True, False) if r % 2 == 0 else (False, True):
            t0 = time.process_time()
            plan(batched)
            times[batched].append(time.process_time() - t0)
    b, o = statistics.median(times[True]), statistics.median(times[False])
    tallies = {b: Tally(backend) for b in (True, False)}
    tally_s = {}
    for batched, tally in tallies.items():
        t0 = time.process_time()
        plan(batched, tally)
        tally_s[batched] = time.process_time() - t0
    statuses = Counter(r["status"] for r in first[True])
    print(
        f"# chunk sample: {problems} problems per n at n = {', '.join(map(str, n_values))} "
        f"({problems * len(n_values)} problems, ELPLAN, both modes; {dict(statuses)}), backend {backend_name}, "
        f"one core, CPU s, median of {repeats} interleaved runs"
    )
    print(f"batched {b:.2f} s   one problem at a time {o:.2f} s   one-at-a-time / batched {o / b:.2f}")
    print(
        f"{'method':19} | {'calls b':>8} {'calls 1':>8} | {'queries':>8} | {'backend s b':>11} {'backend s 1':>11} | "
        f"{'ms/call 1':>9} {'ms/query 1':>10}"
    )
    for method in sorted(tallies[False].calls):
        tb, t1 = tallies[True], tallies[False]
        per_call, per_query = split_time(t1.samples, method)
        print(
            f"{method:19} | {tb.calls[method]:8d} {t1.calls[method]:8d} | {t1.queries[method]:8d} | "
            f"{tb.seconds[method]:11.2f} {t1.seconds[method]:11.2f} | {per_call:9.3f} {per_query:10.3f}"
        )
    print(
        "(one more run each, CPU s inside the backend; ms/call and ms/query: least-squares fit over the one-at-a-time "
        "calls of each method)"
    )
    outside = {way: tally_s[way] - sum(t.seconds.values()) for way, t in tallies.items()}
    print(
        f"in that run, outside the backend (planners, scheduler, records, replays): batched {outside[True]:.2f} s "
        f"of {tally_s[True]:.2f}, one at a time {outside[False]:.2f} s of {tally_s[False]:.2f}",
        flush=True,
    )
    return o / b


class Recorder:
    """``inner`` with the calls of its query methods recorded: ``calls`` holds (method, queries, args)."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.name = inner.name
        self.calls: list[tuple[str, list, tuple]] = []

    def __getattr__(self, attr: str):
        from ppp_jax.backends import QUERY_METHODS

        method = getattr(self.inner, attr)
        if attr not in QUERY_METHODS:
            return method

        def call(queries, *args):
            self.calls.append((attr, list(queries), args))
            return method(queries, *args)

        return call


def clear_caches(backend_name: str) -> None:
    """Forget the backend's per-grid results (JAX's port graphs and obstacle labels; numba keeps none)."""
    if backend_name == "jax":
        from ppp_jax.kernels import batch

        batch.clear_grid_caches()


def ceiling(backend_name: str, n_values: list[int], problems: int, repeats: int) -> None:
    """The bound of batching on this machine: per query method, the CPU time of the chunk sample's
    queries answered as the batched way asked them, as the one-at-a-time way asked them, and all of
    them in ONE call (per set of extra arguments; cost-map methods in pieces of
    :data:`~ppp_jax.planners.scheduler.MAP_PIECE`, as the scheduler asks them), the backend's caches
    cleared before each, medians of ``repeats`` interleaved runs; then the whole sample planned with
    every problem of every n in ONE schedule, against one schedule per n and problem by problem; last,
    the bound of the ratio: the problem-by-problem time over that time less what one call per method
    saves (per-query work and everything outside the backend stay)."""
    from ppp_jax.backends import QUERY_METHODS
    from ppp_jax.planners.scheduler import MAP_METHODS, MAP_PIECE

    sample = make_sample(backend_name, n_values, problems)
    backend = sample.backend
    calls = {}
    for way in ("batched", "one"):
        recorder = Recorder(backend)
        plan_sample(sample, way, recorder)
        calls[way] = recorder.calls
    print(
        f"# ceiling: the chunk sample's queries ({problems * len(n_values)} problems), backend {backend_name}, one core, "
        f"CPU s, caches cleared before each, median of {repeats} interleaved runs"
    )
    print(
        f"{'method':19} | {'queries b':>9} {'queries 1':>9} | {'calls b':>7} {'calls 1':>7} {'calls all':>9} | "
        f"{'batched':>8} {'one':>8} {'one call':>8} | {'one/call':>8} {'b/call':>6}"
    )
    saved = 0.0  # what answering every query in one call saves against the one-at-a-time way
    for method in QUERY_METHODS:
        asked = {way: [(qs, args) for m, qs, args in calls[way] if m == method] for way in calls}
        if not asked["one"]:
            continue
        fn = getattr(backend, method)
        merged: dict[tuple, list] = {}  # extra arguments -> every query the one-at-a-time way asked with them
        for qs, args in asked["one"]:
            merged.setdefault(args, []).extend(qs)
        piece = MAP_PIECE if method in MAP_METHODS else max(len(qs) for qs in merged.values())
        whole = [
            (qs[lo : lo + piece], args) for args, qs in merged.items() for lo in range(0, len(qs), piece)
        ]

        runs = {"batched": asked["batched"], "one": asked["one"], "call": whole}
        _replay(fn, whole, backend_name)  # warm: compile every chunk size once
        times: dict[str, list[float]] = {k: [] for k in runs}
        for r in range(repeats):
            for k in list(runs) if r % 2 == 0 else list(runs)[::-1]:
                times[k].append(_replay(fn, runs[k], backend_name))
        t = {k: statistics.median(v) for k, v in times.items()}
        saved += max(t["one"] - t["call"], 0.0)
        print(
            f"{method:19} | {sum(len(q) for q, _ in asked['batched']):9d} {sum(len(q) for q, _ in asked['one']):9d} | "
            f"{len(asked['batched']):7d} {len(asked['one']):7d} {len(whole):9d} | "
            f"{t['batched']:8.3f} {t['one']:8.3f} {t['call']:8.3f} | {t['one'] / t['call']:8.2f} "
            f"{t['batched'] / t['call']:6.2f}",
            flush=True,
        )
    ways = ("all", "batched", "one")
    if stable(plan_sample(sample, "all")) != stable(plan_sample(sample, "batched")):
        raise SystemExit("one schedule of the whole sample and one per n give different records")
    times = {way: [] for way in ways}
    for r in range(repeats):
        for way in ways if r % 2 == 0 else ways[::-1]:
            t0 = time.process_time()
            plan_sample(sample, way)
            times[way].append(time.process_time() - t0)
    t = {way: statistics.median(v) for way, v in times.items()}
    tally = Tally(backend)
    plan_sample(sample, "all", tally)
    print(
        f"whole sample in ONE schedule: {t['all']:.2f} s (contacts {tally.calls['reachable_contacts']} calls), one "
        f"schedule per n {t['batched']:.2f} s, problem by problem {t['one']:.2f} s; one-at-a-time / one schedule "
        f"{t['one'] / t['all']:.2f}",
        flush=True,
    )
    print(
        f"bound of batching: every method's queries in one call would save {saved:.2f} s of the {t['one']:.2f} s "
        f"problem by problem; one-at-a-time / batched at most {t['one'] / max(t['one'] - saved, 1e-9):.2f}",
        flush=True,
    )


def _replay(fn, batches: list[tuple[list, tuple]], backend_name: str) -> float:
    """CPU seconds of ``fn(queries, *args)`` for each of ``batches``, the backend's caches cleared first."""
    clear_caches(backend_name)
    t0 = time.process_time()
    for queries, args in batches:
        fn(queries, *args)
    return time.process_time() - t0


def chunk_table(n_values: list[int], problems: int, repeats: int, sizes=(1, 4, 8, 16, 32, 64)) -> None:
    """JAX's port search per query against the capacity of a search call
    (:data:`ppp_jax.kernels.batch.SEARCH_CAPACITY`, one program per capacity), on the IsPushable and
    contact queries of one batched run of the chunk sample (at most 1000 of each, a fixed shuffle),
    each capacity timed as one long batch; then one backend call per query at the default capacity."""
    import random

    from ppp_jax.kernels import batch

    sample = make_sample("jax", n_values, problems)
    backend = sample.backend
    recorder = Recorder(backend)
    plan_sample(sample, "batched", recorder)
    asked = {
        m: [q for method, qs, _ in recorder.calls if method == m for q in qs]
        for m in ("is_pushable", "reachable_contacts")
    }
    saved = batch.SEARCH_CAPACITY
    print(
        f"# port search, JAX, one core: CPU ms per query against the queries a call holds (min of {repeats}); "
        f"'a call each': one backend call per query"
    )
    print(f"{'method':19} {'queries':>7} | " + " ".join(f"{s:>7d}" for s in sizes) + " | a call each")
    try:
        for method, queries in asked.items():
            queries = queries[:]
            random.Random(0).shuffle(queries)
            queries = queries[:1000]
            fn = getattr(backend, method)
            fn(queries)  # the port graphs cached for every capacity alike
            row = []
            for size in sizes:
                batch.SEARCH_CAPACITY = size
                fn(queries[: 2 * size])  # compile
                row.append(min(_cpu(fn, queries) for _ in range(repeats)) / len(queries))
            batch.SEARCH_CAPACITY = saved
            each = min(_cpu(_one_by_one, fn, queries[:300]) for _ in range(repeats)) / 300
            print(
                f"{method:19} {len(queries):7d} | "
                + " ".join(f"{1e3 * t:7.3f}" for t in row)
                + f" | {1e3 * each:7.3f}",
                flush=True,
            )
    finally:
        batch.SEARCH_CAPACITY = saved


def _cpu(fn, *args) -> float:
    """CPU seconds of ``fn(*args)``."""
    t0 = time.process_time()
    fn(*args)
    return time.process_time() - t0


def _one_by_one(fn, queries: list) -> None:
    for q in queries:
        fn([q])


def sample(args) -> None:
    from ppp_jax import experiment

    print(
        f"# jobs: {args.problems} problems per n, both modes, backend {args.backend}, "
        f"median of {args.repeats}"
    )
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


def full(overrides: list[str], keep: str | None = None) -> None:
    """The paper's setup as docs/sweeps.md runs it (``overrides`` appended, e.g. ``hydra/launcher=basic``):
    wall time, the CPU time of every process, and the peak memory of all of them together. ``keep``:
    a new folder for its records and output, kept (default: a temporary one)."""
    if keep is not None:
        Path(keep).mkdir(parents=True)
    with tempfile.TemporaryDirectory() if keep is None else contextlib.nullcontext(keep) as tmp:
        cmd = [
            sys.executable,
            str(ROOT / "experiments" / "sweep.py"),
            "experiment=paper_tables",
            f"out_dir={tmp}/records",
            f"hydra.sweep.dir={tmp}/multirun",
            "progress=false",
            *overrides,
        ]
        with open(f"{tmp}/out.txt", "w") as out:
            t0 = time.perf_counter()
            proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, text=True)
            peak, cpu = watch(proc)
            wall = time.perf_counter() - t0
        usage = resource.getrusage(resource.RUSAGE_CHILDREN)
        text = Path(f"{tmp}/out.txt").read_text()
        print(text[text.find("# PPP experiments") :] if proc.returncode == 0 else text[-3000:])
        jobs = text.count("[job]")
        print(
            f"full paper_tables reproduction ({' '.join(overrides) or 'as configured'}): exit {proc.returncode}, "
            f"{jobs} jobs, {wall:.0f} s wall ({wall / 60:.1f} min), CPU {usage.ru_utime + usage.ru_stime:.0f} s in all "
            f"(per process: {', '.join(f'{c:.0f}' for c in sorted(cpu.values(), reverse=True) if c >= 1)} s), "
            f"peak memory of all processes together {peak / 2**20:.0f} MiB, load {os.getloadavg()[0]:.1f}"
        )


def watch(proc: subprocess.Popen, every: float = 0.1) -> tuple[int, dict[int, float]]:
    """Until ``proc`` ends: the peak of its process tree's summed resident memory (bytes) and each
    process's CPU seconds (last seen; Linux ``/proc``)."""
    page, tick = os.sysconf("SC_PAGE_SIZE"), os.sysconf("SC_CLK_TCK")
    peak, cpu = 0, {}
    while proc.poll() is None:
        rss = 0
        for pid in _tree(proc.pid):
            try:
                stat = Path(f"/proc/{pid}/stat").read_text()
                rss += int(Path(f"/proc/{pid}/statm").read_text().split()[1]) * page
            except (OSError, IndexError, ValueError):
                continue  # it just ended
            fields = stat[stat.rfind(")") + 2 :].split()
            cpu[pid] = (int(fields[11]) + int(fields[12])) / tick
        peak = max(peak, rss)
        time.sleep(every)
    return peak, cpu


def _tree(root: int) -> list[int]:
    """``root`` and its descendants (from ``/proc/*/stat``'s parent ids)."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            children.setdefault(int(stat[stat.rfind(")") + 2 :].split()[1]), []).append(int(entry.name))
    out, todo = [], [root]
    while todo:
        pid = todo.pop()
        out.append(pid)
        todo += children.get(pid, [])
    return out


def one_core() -> None:
    """Pin the process to one core and give JAX one CPU device (before any kernel runs)."""
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    from ppp_jax import kernels

    kernels.configure(devices=1)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, nargs="+", default=[6, 7, 8, 9, 10])
    ap.add_argument("--problems", type=int, default=8, help="problems per n")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--backend", default="jax")
    ap.add_argument("--jobs", action="store_true", help="also time whole sweep jobs each way")
    ap.add_argument(
        "--chunks",
        action="store_true",
        help="also time the port search against the queries a call holds (JAX)",
    )
    ap.add_argument(
        "--ceiling",
        action="store_true",
        help="also time the sample's queries as each way asked them and all in one call, and the whole "
        "sample in one schedule",
    )
    ap.add_argument("--full", action="store_true")
    ap.add_argument("--full-only", action="store_true", help="--full without the sample")
    ap.add_argument("--override", nargs="*", default=[], help="--full: overrides of its command")
    ap.add_argument("--keep", help="--full: a new folder for its records (default: a temporary one)")
    args = ap.parse_args()
    if args.full or args.full_only:
        full(args.override, args.keep)  # before pinning: the sweep uses every core
    if not args.full_only:
        one_core()
        chunk_sample(args.backend, args.n, args.problems, args.repeats)
        if args.ceiling:
            ceiling(args.backend, args.n, args.problems, args.repeats)
        if args.chunks:
            chunk_table(args.n, args.problems, args.repeats)
        if args.jobs:
            sample(args)


if __name__ == "__main__":
    main()
