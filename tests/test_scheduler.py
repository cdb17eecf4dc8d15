"""Resumable planners and the scheduler: every search returns what it returns alone, whatever it shares
a batch with; the records of a chunk do not depend on the chunk's size."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from ppp_jax import pushing_task
from ppp_jax.backends import get_backend
from ppp_jax.errors import InputError
from ppp_jax.io import parse_json
from ppp_jax.planners import plan_problem
from ppp_jax.planners.precedence import graph_queries
from ppp_jax.planners.run import plan_steps
from ppp_jax.planners.scheduler import Request, ask, drive, schedule
from ppp_jax.simulate import replay
from ppp_jax.world import Problem

ROOT = Path(__file__).resolve().parent.parent
FIXTURE = ROOT / "tests" / "fixtures" / "records_small.parquet"
#: LPLAN/ELPLAN results on those problems from the planners before they were resumable
#: (tests/fixtures/make_golden_plans.py).
GOLDEN = ROOT / "tests" / "fixtures" / "golden_plans.json"
JOB_KEYS = ("planner", "null_graph", "limit")
#: What must not depend on the batch: everything but the times.
SAME = (
    "status",
    "planner",
    "backend",
    "moves",
    "segments",
    "problem_class",
    "reason",
    "failure",
    "counters",
    "facts",
)


class CallCounter:
    """The reference backend with a count of its query-method calls (not queries)."""

    def __init__(self) -> None:
        self.inner = get_backend("reference")
        self.name = self.inner.name
        self.calls = 0

    def __getattr__(self, attr: str):
        method = getattr(self.inner, attr)

        def call(*args, **kwargs):
            self.calls += 1
            return method(*args, **kwargs)

        return call


@pytest.fixture(scope="module")
def golden() -> list[tuple[Problem, dict, dict]]:
    """(problem, planner arguments, the recorded result) for n = 3, 4: solved, unsolvable, limit, some
    perturbed by ELPLAN."""
    df = pd.read_parquet(FIXTURE)
    df = df[(df["experiment"] == "fixture-small") & df["n"].isin([3, 4])]  # as make_golden_plans.py
    problems = {p.name: p for p in (parse_json(text, "fixture") for text in df["problem_json"])}
    out = [
        (problems[g["problem"]], {k: g[k] for k in JOB_KEYS if k in g}, g)
        for g in json.loads(GOLDEN.read_text())
    ]
    assert {g["status"] for _, _, g in out} == {"solved", "unsolvable", "limit"}
    assert any(g["counters"]["perturbed_movables"] for _, _, g in out)
    return out


def recorded(result) -> dict:
    return {
        k: getattr(result, k)
        for k in ("status", "moves", "reason", "failure", "problem_class", "counters", "facts")
    }


def same(result) -> dict:
    return {k: getattr(result, k) for k in SAME}


def check_driven(cases) -> None:
    for problem, job, want in cases:
        result = plan_problem(problem, backend="reference", **job)
        assert recorded(result) == {k: want[k] for k in recorded(result)}, (problem.name, job)
        if result.status == "solved":
            assert replay(problem, result.moves).ok


def check_scheduled(cases) -> None:
    searches = [(p, job) for p, job, _ in cases] + [(p, {"planner": "flat"}) for p, _, _ in cases[::5]]
    alone_be, together_be = CallCounter(), CallCounter()
    alone = [plan_problem(p, backend=alone_be, **job) for p, job in searches]
    together = schedule([plan_steps(p, backend_name="reference", **job) for p, job in searches], together_be)
    for (p, job), one, done in zip(searches, alone, together, strict=True):
        assert done.error is None and same(done.value) == same(one), (p.name, job)
        assert done.kernel_s > 0 and done.seconds >= done.kernel_s
        if one.status == "solved":
            assert replay(p, one.moves).ok
    assert {r.status for r in alone} == {"solved", "unsolvable", "limit"}
    assert {r.planner for r in alone} == {"elplan", "lplan", "flat"}  # flat: one synchronous effect
    assert together_be.calls < alone_be.calls / 3  # the requests really were merged


def sample(golden: list, step: int) -> list:
    """Every ``step``-th case, and the first case of each outcome the sample lacks."""
    out = golden[::step]
    for status in ("solved", "unsolvable", "limit"):
        if status not in {g["status"] for _, _, g in out}:
            out.append(next(c for c in golden if c[2]["status"] == status))
    return out


def test_driven_planners_reproduce_the_plans_and_counters_of_the_planners_before(golden):
    check_driven(sample(golden, 7))


def test_one_schedule_of_a_sample_gives_what_each_search_gives_alone(golden):
    check_scheduled(sample(golden, 5))


@pytest.mark.slow
def test_every_golden_result_driven_and_scheduled(golden):
    check_driven(golden)
    check_scheduled(golden)


def test_bad_input_and_a_failing_backend_end_only_their_own_search(golden):
    p = golden[0][0]

    class Failing(CallCounter):
        def __getattr__(self, attr):  # reachable contacts break: only searches that ask for them fail
            if attr == "reachable_contacts":
                raise AttributeError("no contacts today")
            return super().__getattr__(attr)

    done = schedule(
        [
            plan_steps(p, "elplan", "reference", limit=0),
            plan_steps(p, "elplan", "reference"),
            plan_steps(p, "flat", "reference"),
        ],
        Failing(),
    )
    assert isinstance(done[0].error, InputError)
    assert done[1].value.status == "error" and "no contacts today" in done[1].value.reason
    assert done[2].value.status == plan_problem(p, planner="flat").status != "error"


def test_drive_answers_one_request_with_one_call_and_asks_nothing_for_no_query(golden):
    backend = CallCounter()
    queries = graph_queries(golden[0][0], golden[0][0].start)

    def steps():
        empty = yield from ask("is_pushable", [])
        answers = yield Request("is_pushable", tuple(queries))
        return empty, list(answers)

    assert drive(steps(), backend) == ([], list(get_backend("reference").is_pushable(queries)))
    assert backend.calls == 1


def without_times(row: dict) -> dict:
    return {k: v for k, v in row.items() if not k.endswith("_s") and k != "config"}


def tiny_config() -> dict:
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        composed = compose(
            "config",
            overrides=[
                "generator=tiny",
                "experiment.problems_per_n=2",
                "backend=reference",
                "n=3",
                "chunk=0",
                "progress=false",
            ],
        )
    plain = OmegaConf.to_container(composed, resolve=False)
    plain.pop("hydra", None)
    return OmegaConf.to_container(OmegaConf.create(plain), resolve=True)


def test_a_chunk_gives_the_same_records_as_its_problems_one_by_one(golden):
    cfg = tiny_config()
    assert list(cfg["experiment"]["modes"]) == ["graph", "null"] and cfg["planner"]["name"] == "elplan"
    backend = get_backend("reference")
    # the golden problems of n = 3 (solved, unsolvable, perturbed) and one that could not be made
    problems: dict = dict(enumerate(dict.fromkeys(p for p, _, _ in golden if len(p.movables) == 3)))
    problems[len(problems)] = "GenerationError: none today"
    chunk = pushing_task.plan_chunk(cfg, 3, 0, "digest", backend, problems)
    statuses = set()
    for index, problem in problems.items():
        one = pushing_task.plan_one(cfg, 3, 0, index, "digest", backend, problem)
        assert [without_times(r) for r in chunk[index]] == [without_times(r) for r in one]
        for row in one:
            statuses.add(row["status"])
            assert row["plan_valid"] is (True if row["status"] == "solved" else None)
    assert statuses == {"solved", "unsolvable", "error"}
    # the sweep's runner, batched or not: the same records
    rows = {}
    for batched in (True, False):
        cfg["experiment"]["batch_across_problems"] = batched
        run = pushing_task.runner(cfg, 3, 0, "digest", backend, range(2))
        rows[batched] = [without_times(r) for i in range(2) for r in run(i)]
    assert len(rows[True]) == 4 and rows[True] == rows[False]


def test_several_chunks_in_one_schedule_give_each_chunks_records(golden):
    """pushing_task.plan_chunks: the searches of chunks of two n in ONE schedule, fewer backend calls
    than a schedule per chunk, the same records."""
    cfg = tiny_config()
    by_n = {
        n: dict(enumerate(dict.fromkeys(p for p, _, _ in golden if len(p.movables) == n))) for n in (3, 4)
    }
    chunks = [pushing_task.Chunk(cfg, n, n, "digest", problems) for n, problems in by_n.items()]
    apart, together = CallCounter(), CallCounter()
    each = [
        pushing_task.plan_chunk(cfg, n, chunk, digest, apart, problems)
        for cfg, n, chunk, digest, problems in chunks
    ]
    both = pushing_task.plan_chunks(chunks, together)
    assert [{i: [without_times(r) for r in rows] for i, rows in out.items()} for out in both] == [
        {i: [without_times(r) for r in rows] for i, rows in out.items()} for out in each
    ]
    assert {r["n"] for out in both for rows in out.values() for r in rows} == {3, 4}
    assert together.calls < apart.calls


@pytest.mark.parametrize("depth, after", [(0, 0), (2, 1), (4, 0)])
def test_contacts_asked_ahead_change_no_result_and_save_backend_calls(golden, monkeypatch, depth, after):
    """LPLAN asks the other candidates' first contact queries in one request once a node's first
    candidate fails, and (SPECULATE_DEPTH levels, once it has backtracked SPECULATE_AFTER times) those
    of the nodes below: on searches that backtrack, fewer backend calls, the same plans and counters,
    also when every request asked ahead fails."""
    from ppp_jax.planners import lplan

    monkeypatch.setattr(lplan, "SPECULATE_DEPTH", depth)
    monkeypatch.setattr(lplan, "SPECULATE_AFTER", after)
    cases = [(p, job, want) for p, job, want in golden if want["counters"]["backtracks"] > 0][:6]
    assert cases
    ahead, plain = CallCounter(), CallCounter()
    with_ahead = [plan_problem(p, backend=ahead, **job) for p, job, _ in cases]

    def nothing_ahead(self, items):
        return (yield from ())

    class NoneAhead(CallCounter):  # fails every contact request of more than one query: those asked ahead
        def __getattr__(self, attr):
            method = super().__getattr__(attr)
            if attr != "reachable_contacts":
                return method
            return lambda queries: method(queries) if len(queries) == 1 else 1 / 0

    failing_ahead = [plan_problem(p, backend=NoneAhead(), **job) for p, job, _ in cases]
    monkeypatch.setattr(lplan.LinearSearch, "ask_ahead", nothing_ahead)
    without = [plan_problem(p, backend=plain, **job) for p, job, _ in cases]
    assert [same(r) for r in with_ahead] == [same(r) for r in without] == [same(r) for r in failing_ahead]
    for (p, _, want), r in zip(cases, with_ahead, strict=True):
        assert recorded(r) == {k: want[k] for k in recorded(r)}
        assert r.status != "solved" or replay(p, r.moves).ok
    assert ahead.calls < plain.calls


def test_deeper_speculation_asks_fewer_rounds_on_a_search_that_backtracks(golden, monkeypatch):
    """Asking the nodes below ahead (SPECULATE_DEPTH) takes fewer backend calls than asking one node
    at a time on the golden search that backtracks most, with the recorded result either way."""
    from ppp_jax.planners import lplan

    p, job, want = max(golden, key=lambda c: c[2]["counters"]["backtracks"])
    assert want["counters"]["backtracks"] >= 5
    calls = {}
    monkeypatch.setattr(lplan, "SPECULATE_AFTER", 0)
    for depth in (0, 3):
        monkeypatch.setattr(lplan, "SPECULATE_DEPTH", depth)
        backend = CallCounter()
        result = plan_problem(p, backend=backend, **job)
        assert recorded(result) == {k: want[k] for k in recorded(result)}
        calls[depth] = backend.calls
    assert calls[3] < calls[0]
