"""Pair tests settled without a search (issue 26): witnesses, the stuck and group shortcuts, the host
neighbourhood; every answer, graph and plan equal to the full one."""

from __future__ import annotations

import importlib.util
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from ppp_jax.backends import get_backend
from ppp_jax.errors import InputError
from ppp_jax.generate import GeneratorConfig, random_problem
from ppp_jax.generate_big import BigConfig, big_problem, dense
from ppp_jax.planners import lplan, neighbourhood, pairs, plan_problem, witness
from ppp_jax.planners.geometry import others
from ppp_jax.planners.pairs import PairOracle
from ppp_jax.planners.precedence import build, pair_tests
from ppp_jax.planners.scheduler import drive
from ppp_jax.queries import Costs, PushQuery
from ppp_jax.reference import neighbourhood as reference_neighbourhood
from ppp_jax.simulate import replay
from ppp_jax.world import Config, Movable, Problem, freeze

ROOT = Path(__file__).resolve().parents[1]
SPEC = importlib.util.spec_from_file_location("scale_benchmark", ROOT / "benchmarks" / "scale.py")
scale = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(scale)


def numba():
    pytest.importorskip("numba")
    return get_backend("numba")


def problems(be):
    """Random problems of every kind the shortcuts meet: near and far goals, dense rooms, movables
    that cannot reach their goals alone (no alone filter), 1x3 and 3x1 shapes."""
    out = [random_problem(scale.scaled("rooms64", 32, 12), seed, backend=be) for seed in range(2)]
    out += [
        big_problem(BigConfig(size=32, movables=14, goals=goals), 3, be)
        for goals in ("near", "mid", "anywhere")
    ]
    out.append(big_problem(dense(BigConfig(size=32, goals="near")), 1, be))
    shapes = (("1x1", 0.3), ("2x2", 0.2), ("1x3", 0.25), ("3x1", 0.25))
    out.append(
        random_problem(
            GeneratorConfig(
                height=24,
                width=24,
                movables=10,
                shapes=shapes,
                require_pushable_alone=False,
                nontrivial=False,
            ),
            0,
            backend=be,
        )
    )
    return out


def full_answers(problem, be, config=None):
    """Every IsPushable test of the graphs at ``config``, asked one by one: pair tests, then alone checks."""
    config = problem.start if config is None else config
    tests = pair_tests(problem, config)
    queries = [t.query for t in tests] + [
        PushQuery(problem.walls, problem.movables[i].shape, config.anchors[i], problem.movables[i].goal)
        for i in problem.placed
    ]
    return tests, [bool(a) for a in be.is_pushable(queries)]


def test_witnesses_replay_and_sweep_every_cell_they_cover():
    be = numba()
    found = near = far = 0
    for p in problems(be):
        pen = np.zeros(p.shape, bool)
        for m in p.movables:
            for a in (m.start, m.goal):
                pen[tuple(np.array(m.shape.cells_at(a)).T)] = True
        walking = witness.Distances(p.walls)
        for m in p.movables:
            gap = abs(m.start[0] - m.goal[0]) + abs(m.start[1] - m.goal[1])
            wit = witness.find_witness(p.walls, m.shape, m.start, m.goal, pen)
            if gap > witness.REACH:
                assert wit is None  # no search for a far goal without a distance heuristic
                wit = witness.find_witness(p.walls, m.shape, m.start, m.goal, distances=walking.to(m.goal))
                far += wit is not None
            near += gap <= 4
            if wit is None:
                continue
            found += gap <= 4
            one = Problem("w", p.walls, wit.robot_start, None, (Movable("M", m.shape, m.start, m.goal),))
            run = replay(one, wit.moves)
            assert run.ok, run.reason
            covered = {
                r * p.shape[1] + c
                for cfg in run.configs
                for r, c in [cfg.robot, *m.shape.cells_at(cfg.anchors[0])]
            }
            assert covered <= wit.cells
            blocked = np.array(p.walls, copy=True)  # any obstacle off the swept cells leaves it valid
            blocked.reshape(-1)[np.setdiff1d(np.flatnonzero(~p.walls), wit.swept)[::3]] = True
            assert wit.avoids(blocked)
            assert replay(replace(one, walls=blocked), wit.moves).ok
    assert found >= 0.9 * near  # a goal within 4 cells almost always has a witness
    assert far > 10  # and so do far goals, with the walking distances


def test_a_witness_is_found_only_where_the_movable_is_pushable():
    be = numba()
    p = random_problem(
        GeneratorConfig(
            height=24, width=24, movables=10, require_pushable_alone=False, nontrivial=False, goal_radius=6
        ),
        2,
        backend=be,
    )
    for m in p.movables:
        for grid in (p.walls, freeze(p, p.start, [i for i, o in enumerate(p.movables) if o is not m])):
            wit = witness.find_witness(grid, m.shape, m.start, m.goal)
            if wit is not None:
                assert be.is_pushable([PushQuery(grid, m.shape, m.start, m.goal)])[0]


@pytest.mark.parametrize("variant", ["default", "no witness", "no groups", "small chunks"])
def test_pair_answers_equal_the_full_answer(variant, monkeypatch):
    """Every pair and alone test of the graphs, on random problems, the shortcuts' answer against the
    backend's one by one; each variant forces other shortcuts to answer."""
    be = numba()
    if variant == "no witness":
        monkeypatch.setattr(pairs, "find_witness", lambda *a, **k: None)
    if variant == "no groups":
        monkeypatch.setattr(pairs, "GROUP_FROM", 10**9)
    if variant == "small chunks":
        monkeypatch.setattr(pairs, "CHUNK", 3)
        monkeypatch.setattr(pairs, "VECTOR_FROM", 1)
    seen = pairs.PairStats()
    answers = set()
    for p in problems(be):
        tests, want = full_answers(p, be)
        oracle = PairOracle(p)
        got = drive(
            oracle.answers_steps(
                [t.test for t in tests] + [(i, p.start.anchors[i], -1, None) for i in p.placed]
            ),
            be,
        )
        assert got == want, p.name
        answers.update(want)
        for key, value in vars(oracle.stats).items():
            setattr(seen, key, getattr(seen, key) + value)
        assert oracle.stats.pairs == len(tests)
        st = oracle.stats
        assert st.witness + st.detour + st.stuck + st.grouped + st.single == len(tests)
    assert answers == {True, False}
    assert seen.stuck > 0 and seen.single > 0
    if variant == "default":
        assert seen.witness > 0.5 * seen.pairs and seen.grouped > 0 and seen.detour > 0
    if variant == "no witness":
        assert seen.witness == seen.detour == 0 and seen.grouped > 0
    if variant == "no groups":
        assert seen.grouped == 0


def test_perturbation_tests_equal_the_full_answer():
    """Perturb()'s tests at moved anchors (the conditions and the moved movable's new edges) through the
    graphs' oracle, against the backend one by one."""
    be = numba()
    for p in problems(be)[:4]:
        oracle = PairOracle(p)
        for index in range(0, len(p.movables), 3):
            a = p.start.anchors[index]
            for c in ((a[0] + 1, a[1]), (a[0], a[1] - 1)):
                anchors = list(p.start.anchors)
                anchors[index] = c
                cfg = Config(p.robot_start, tuple(anchors))
                tests = [(j, cfg.anchors[j], index, c) for j in others(p, index)]
                tests += [
                    (index, c, j, at) for j in others(p, index) for at in (cfg.anchors[j], p.movables[j].goal)
                ]
                tests.append((index, c, -1, None))
                want = [bool(x) for x in be.is_pushable([oracle.query(t) for t in tests])]
                assert drive(oracle.answers_steps(tests), be) == want


def test_graphs_equal_with_and_without_the_shortcuts():
    be = numba()
    for p in problems(be):
        on, n_on = build(p, p.start, be, shortcuts=True)
        off, n_off = build(p, p.start, be, shortcuts=False)
        assert n_on == n_off == len(p.placed) + len(pair_tests(p, p.start))
        assert list(on.ipg.edges) == list(off.ipg.edges) and list(on.gpg.edges) == list(off.gpg.edges)
        assert on.stuck == off.stuck and on.fixed == off.fixed
        assert on.oracle is not None and off.oracle is None


def test_the_shortcuts_run_from_shortcuts_from_movables():
    p = random_problem(scale.scaled("rooms64", 32, 12), 0, backend=numba())
    assert not pairs.enabled(p, None) and pairs.enabled(p, True) and not pairs.enabled(p, False)
    assert pairs.SHORTCUTS_FROM > 10  # the paper tables' problems (n <= 10) are planned as before


def test_the_environment_switches_the_shortcuts_on_and_off(monkeypatch):
    be = numba()
    small = random_problem(scale.scaled("rooms64", 32, 12), 0, backend=be)
    many = random_problem(scale.scaled("rooms64", 32, 16), 0, backend=be)
    for value, want in (
        ("off", (False, False)),
        ("on", (True, True)),
        ("auto", (False, True)),
        (" AUTO ", (False, True)),
    ):
        monkeypatch.setenv(pairs.SWITCH, value)
        assert (pairs.enabled(small, None), pairs.enabled(many, None)) == want
        assert (build(small, small.start, be)[0].oracle is not None) == want[0]
    monkeypatch.setenv(pairs.SWITCH, "off")
    assert pairs.enabled(many, True)  # an explicit argument wins
    monkeypatch.setenv(pairs.SWITCH, "sometimes")
    with pytest.raises(
        InputError, match="environment variable PPP_PAIR_SHORTCUTS: expected on, off or auto, not 'sometimes'"
    ):
        pairs.enabled(many, None)


def test_a_bad_switch_value_is_a_one_line_error_of_the_cli(monkeypatch, capsys):
    from ppp_jax.cli import main

    monkeypatch.setenv(pairs.SWITCH, "maybe")
    code = main(["plan", str(ROOT / "examples" / "one_box.txt"), "--backend", "numba"])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert err.strip().splitlines()[-1] == (
        "ppp-jax: error: environment variable PPP_PAIR_SHORTCUTS: expected on, off or auto, not 'maybe'"
    )


def check_same_plans(cases, be, **knobs):
    """Each (problem, planner arguments) planned twice, the shortcuts off and on: identical results."""
    for p, job in cases:
        with pytest.MonkeyPatch.context() as mp:
            mp.setenv(pairs.SWITCH, "off")
            before = plan_problem(p, backend=be, **job)
        with pytest.MonkeyPatch.context() as mp:
            mp.setenv(pairs.SWITCH, "on")
            for module, name, value in knobs.get("patch", ()):
                mp.setattr(module, name, value)
            after = plan_problem(p, backend=be, **job)
        for key in ("status", "moves", "segments", "problem_class", "reason", "failure", "counters", "facts"):
            assert getattr(after, key) == getattr(before, key), (p.name, job, key)
        if after.status == "solved":
            assert replay(p, after.moves).ok


def test_plans_identical_with_and_without_the_shortcuts():
    """LPLAN, ELPLAN (with and without learning) and ELPLAN-k, on random problems whose graphs have
    cycles (perturbations, 2-cycles with handled movables) and on some without."""
    be = numba()
    cases = []
    for seed in range(3):  # seed 1: no admissible perturbation; seed 2: perturbed, then solved
        p = random_problem(scale.scaled("rooms64", 32, 16), seed, backend=be)
        cases += [
            (p, {"planner": "elplan", "learn": True}),
            (p, {"planner": "lplan"}),
            (p, {"planner": "elplan"}),
        ]
    maze32 = GeneratorConfig(
        height=32, width=32, room_size=(5, 8), corridor_width=3, narrow_bias=1.0, movables=8
    )
    cases.append((random_problem(maze32, 1010, backend=be), {"planner": "elplan-k"}))  # its relaxed pass
    check_same_plans(cases, be)
    results = [plan_problem(p, backend=be, **job) for p, job in cases]
    assert any("perturb" in {s.kind for s in r.segments} for r in results if r.status == "solved")
    assert {r.status for r in results} >= {"solved", "unsolvable"}


def test_the_golden_plans_are_identical_with_every_shortcut_forced_on(monkeypatch):
    """tests/fixtures/golden_plans.json (LPLAN/ELPLAN at n = 3, 4, perturbations included) with the pair
    shortcuts, the host neighbourhood and asking ahead one candidate at a time: same plans and counters."""
    from . import test_scheduler as ts

    built = []
    monkeypatch.setenv(pairs.SWITCH, "on")
    monkeypatch.setattr(neighbourhood, "LOCAL_FROM_CELLS", 0)
    monkeypatch.setattr(lplan, "PREFETCH_ALL", 0)
    init = PairOracle.__init__

    def counted(self, *args, **kwargs):
        built.append(1)
        init(self, *args, **kwargs)

    monkeypatch.setattr(PairOracle, "__init__", counted)
    import json

    import pandas as pd

    from ppp_jax.io import parse_json

    df = pd.read_parquet(ts.FIXTURE)
    df = df[(df["experiment"] == "fixture-small") & df["n"].isin([3, 4])]
    by_name = {p.name: p for p in (parse_json(text, "fixture") for text in df["problem_json"])}
    cases = [
        (by_name[g["problem"]], {k: g[k] for k in ts.JOB_KEYS if k in g}, g)
        for g in json.loads(ts.GOLDEN.read_text())
    ]
    ts.check_driven(cases)
    assert len(built) >= len([c for c in cases if not c[1].get("null_graph") or c[1]["planner"] == "elplan"])


@pytest.mark.parametrize("size", [16, 24, 40])
def test_the_host_neighbourhood_equals_the_backends(size):
    be = numba()
    ref = get_backend("reference")
    p = big_problem(BigConfig(size=max(size, 16), movables=size // 3, goals="near"), size, be)
    for i in range(0, len(p.movables), 2):
        m = p.movables[i]
        grid = freeze(p, p.start, others(p, i))
        for robot, eps, costs in (
            (p.robot_start, 3.0, Costs()),
            (None, 2.5, Costs(1, 3)),
            (p.robot_start, 5.0, Costs(2, 1)),
        ):
            q = PushQuery(grid, m.shape, m.start, m.start, robot)
            got = neighbourhood.local_neighbourhood(q, eps, costs)
            assert list(got.items()) == list(be.neighbourhoods([q], eps, costs)[0].items())
            if size <= 16:
                assert list(got.items()) == list(reference_neighbourhood(q, eps, costs).items())
                assert list(got.items()) == list(ref.neighbourhoods([q], eps, costs)[0].items())


def test_elplan_plans_identical_with_the_host_neighbourhood():
    be = numba()
    cases = [
        (random_problem(scale.scaled("rooms64", 32, 16), seed, backend=be), {"planner": "elplan"})
        for seed in range(3)
    ]
    check_same_plans(cases, be, patch=[(neighbourhood, "LOCAL_FROM_CELLS", 0), (lplan, "PREFETCH_ALL", 0)])


def test_a_scale_cell_of_the_big_generator_reports_the_shortcuts(monkeypatch):
    """The benchmark's cell with the shortcuts (auto: n = 32) and switched off (``--shortcuts off``
    sets the same variable): the same verdict and plan, every query sent to the backend without them."""
    numba()
    out = scale.cell(32, 64, 0, "numba", "elplan", "big:near")
    assert out["status"] in ("solved", "unsolvable", "limit")
    assert out["pairs"] == 2 * 32 * 31 and 0.5 < out["settled"] <= 1
    assert out["queries"] == 32 + 2 * 32 * 31 and out["kernel_queries"] < out["queries"] / 10
    monkeypatch.setenv(pairs.SWITCH, "off")
    off = scale.cell(32, 64, 0, "numba", "elplan", "big:near")
    assert off["settled"] == 0 and off["kernel_queries"] == off["queries"] == out["queries"]
    assert {k: off[k] for k in ("status", "moves", "failure", "reason")} == {
        k: out[k] for k in ("status", "moves", "failure", "reason")
    }


def test_graphs_after_a_push_equal_the_graphs_built_there():
    """Incremental graphs (issue 26): after movable i is pushed, only its own tests are asked again (its
    IPG in- and out-edges, its GPG out-edges: a pair test freezes one partner, so no other pair's answer
    depends on i's anchor), through the same oracle, whose memoized witnesses settle the partners' tests
    the new footprint does not touch; the graphs equal those built from scratch at the new configuration."""
    from ppp_jax.planners.elplan import moved
    from ppp_jax.planners.precedence import answers_steps, blocking_tests, moving_tests
    from ppp_jax.reference import valid_anchors

    be = numba()
    checked = 0
    for p in problems(be)[1:5]:
        for shortcuts in (True, False):
            prec, _ = build(p, p.start, be, shortcuts=shortcuts)
            for index in range(shortcuts, len(p.movables), 6):
                grid = freeze(p, p.start, others(p, index))
                valid = valid_anchors(grid, p.movables[index].shape)
                a = p.start.anchors[index]
                steps = [(a[0] + dr, a[1] + dc) for dr, dc in ((1, 0), (0, 1), (-1, 0), (0, -1))]
                c = next(
                    (s for s in steps if 0 <= s[0] < p.shape[0] and 0 <= s[1] < p.shape[1] and valid[s]), None
                )
                if c is None:
                    continue
                cfg = moved(p.start, index, c)
                tests = moving_tests(p, cfg, index) + blocking_tests(p, cfg, index)
                before = None if prec.oracle is None else prec.oracle.stats.witness
                answers = drive(answers_steps(p, tests, prec.oracle), be)
                assert answers == [bool(x) for x in be.is_pushable([t.query for t in tests])]
                after = prec.with_moved(p.movables[index].name, tests, answers)
                full, _ = build(p, cfg, be, shortcuts=False)
                assert set(after.ipg.edges) == set(full.ipg.edges) and set(after.gpg.edges) == set(
                    full.gpg.edges
                )
                if prec.oracle is not None:
                    assert prec.oracle.stats.witness > before  # partners' memoized witnesses reused
                checked += 1
    assert checked >= 8
