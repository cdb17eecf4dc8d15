"""Issue 24's reproduction pieces: dead starts, Select()'s tie-breaks, the sensitivity table, the
linear share's slope, the Lee & Kim fixed-scene protocol, record hashes kept, and the results
script's check."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ppp_jax import experiment, paper_tables, records, tables
from ppp_jax.budget import default_backend
from ppp_jax.errors import InputError
from ppp_jax.generate import GeneratorConfig, dead_start, random_problem
from ppp_jax.io import load_problem, parse_text
from ppp_jax.planners import plan_problem
from ppp_jax.sensitivity import sensitivity_markdown, sensitivity_table
from ppp_jax.simulate import replay
from ppp_jax.world import Config
from tests.test_sequential import FROZEN_PAIR

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = Path(__file__).resolve().parent / "fixtures"


def fastest() -> str:
    """The fastest backend installed here for the pushing world (numba, else JAX)."""
    return default_backend(("numba", "jax", "reference"))


def test_dead_start_names_movables_that_block_each_others_every_push():
    p = parse_text(FROZEN_PAIR, "frozen.txt")
    assert dead_start(p) == ("A", "B")
    apart = p.with_start(Config(p.robot_start, tuple(m.goal for m in p.movables)))
    assert dead_start(apart) == ()  # apart, each can be pushed
    two_by_two = load_problem(ROOT / "examples" / "two_by_two.txt")
    assert dead_start(two_by_two) == ()


def test_reject_dead_starts_draws_again_where_paper_mode_keeps_the_dead_start():
    # maze32, n = 4, seed 44: paper_tables' n4-0044, a dead start (two movables on each other's pushers)
    maze32 = GeneratorConfig(
        height=32, width=32, room_size=(5, 8), corridor_width=3, narrow_bias=1.0, movables=4
    )
    backend = fastest()
    kept = random_problem(maze32, 44, backend)
    assert dead_start(kept)
    redrawn = random_problem(GeneratorConfig(**{**maze32.__dict__, "reject_dead_starts": True}), 44, backend)
    assert not dead_start(redrawn) and redrawn.meta["attempt"] > kept.meta["attempt"]


def test_select_ties_nearest_random_best():
    """n3-0035 of paper_tables: Select() ties between movables of equal beta; the nearest one (paper
    mode's) and the seeded random one lead nowhere, trying every tie finds the plan."""
    p = load_problem(FIXTURES / "select_ties.json")
    backend = fastest()
    nearest = plan_problem(p, "elplan", backend, contacts="literal")
    assert nearest.status == "unsolvable"
    again = plan_problem(p, "elplan", backend, contacts="literal", select="nearest")
    assert (again.status, again.counters) == (nearest.status, nearest.counters)  # the default
    first, second = (
        plan_problem(p, "elplan", backend, contacts="literal", select="random") for _ in range(2)
    )
    assert (first.status, first.moves, first.counters) == (second.status, second.moves, second.counters)
    best = plan_problem(p, "elplan", backend, contacts="literal", select="best")
    assert best.status == "solved" and replay(p, best.moves).ok and best.problem_class == "eps-linear"
    with pytest.raises(InputError, match=r"^select: must be one of nearest, random, best, got 'first'$"):
        plan_problem(p, "elplan", backend, select="first")


def test_best_of_ties_keeps_every_plan_nearest_finds():
    p = load_problem(ROOT / "examples" / "paper" / "eight.txt")
    nearest = plan_problem(p, "elplan", fastest())
    best = plan_problem(p, "elplan", fastest(), select="best")
    assert nearest.status == best.status == "solved"
    assert (best.moves, best.counters) == (nearest.moves, nearest.counters)  # its first end is nearest's


#: The record hashes of the experiments that existed before issue 24 (records made then resume).
HASHES = {
    "default": "67ca3486f774",
    "paper_tables": "033c9c909dde",
    "paper_tables_improved": "e92e9f1f7d80",
    # issue 25: the tabletop world's records hash its own groups only (experiment), no longer the
    # pushing world's generator and planner (ca82593b7380 before); older records are re-hashed from
    # their config column when a sweep resumes them (experiment._resume)
    "lee_kim_table1": "6d4ba07a6c14",
    "beyond_paper": "1b914da4946e",
}


def composed(name: str, *overrides: str) -> dict:
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=[f"experiment={name}", "out_dir=unused", *overrides])
    plain = OmegaConf.to_container(cfg, resolve=False)
    plain.pop("hydra", None)
    return OmegaConf.to_container(OmegaConf.create(plain), resolve=True)


def test_the_new_options_keep_the_record_hashes_of_existing_experiments():
    for name, digest in HASHES.items():
        assert experiment.config_digest(composed(name))[:12] == digest, name
    assert (
        experiment.config_digest(composed("lee_kim_table1", "planner=auto", "generator=tiny"))[:12]
        == (HASHES["lee_kim_table1"])
    )
    # their do-nothing values are left out; any other value changes the hash
    assert (
        experiment.config_digest(composed("paper_tables", "planner.select=random"))[:12]
        != HASHES["paper_tables"]
    )
    assert (
        experiment.config_digest(composed("paper_tables", "generator.reject_dead_starts=true"))[:12]
        != HASHES["paper_tables"]
    )
    assert (
        experiment.config_digest(composed("lee_kim_table1", "experiment.scene_seed=0"))[:12]
        != HASHES["lee_kim_table1"]
    )


def test_records_carry_dead_start_and_select_and_resume_records_made_before_them(tmp_path):
    cfg = composed(
        "default",
        "generator=tiny",
        "experiment.problems_per_n=2",
        "experiment.n_values=[3]",
        "experiment.modes=[graph]",
        "progress=false",
        "backend=reference",
        f"out_dir={tmp_path}",
    )
    first = experiment.run(cfg)
    assert first["dead_start"].notna().all() and set(first["select"]) == {"nearest"}
    path = tmp_path / "n3" / "chunk0.parquet"
    old = records.read([path]).drop(columns=["dead_start", "select"]).iloc[:1]  # as records before issue 24
    records.write(old, path)
    again = experiment.run(cfg)  # resumes the old row, plans the other
    assert len(again) == 2 and again["dead_start"].isna().sum() == 1
    built = tables.build_tables(again, bootstrap=0)["table2"]
    assert np.isnan(built.loc[(paper_tables.DEAD_ROW, "ours")].to_numpy(float)).all()  # n/a, not 0%


def test_table2_has_the_dead_start_rows_and_the_slope_line():
    df = records.read([FIXTURES / "records_small.parquet"])
    df = df.assign(dead_start=[i % 4 == 0 for i in df["index"]])
    t2 = tables.build_tables(df, bootstrap=0)["table2"]
    dead = t2.loc[(paper_tables.DEAD_ROW, "ours")][[3, 4, 5, tables.AVG]]
    assert np.isfinite(dead.to_numpy(float)).all()
    live = t2.loc[(paper_tables.LIVE_ROW, "paper")]
    assert live.equals(t2.loc[("Planning success rate - sequential problems", "paper")])
    text = tables.table_markdown("table2", t2)
    assert "Slope of the linear share per movable" in text and "the paper's -1.40" in text


def test_fit_slope():
    flat = paper_tables.fit_slope(range(3, 11), [70.0] * 8, [125] * 8)
    assert flat.slope == pytest.approx(0) and flat.low < 0 < flat.high
    assert paper_tables.PAPER_SLOPE.slope == pytest.approx(-1.405, abs=1e-3)
    assert paper_tables.PAPER_SLOPE.se == pytest.approx(1.387, abs=1e-3)
    assert (round(paper_tables.PAPER_SLOPE.low, 2), round(paper_tables.PAPER_SLOPE.high, 2)) == (-4.8, 1.99)
    falling = paper_tables.fit_slope(range(3, 11), [83 - 3.6 * k for k in range(8)], [125] * 8)
    assert falling.slope == pytest.approx(-3.6) and falling.high < 0


def test_the_sensitivity_table_has_one_row_per_reading():
    df = records.read([FIXTURES / "records_small.parquet"])
    config = {"generator": {"name": "tiny"}, "planner": {"name": "elplan", "eps": 3.0}}  # select: its default
    other = {**config, "planner": {**config["planner"], "eps": 6.0, "select": "best"}}
    df = df.assign(dead_start=False, config=json.dumps(config))
    both = pd.concat([df, df.assign(config=json.dumps(other), config_hash="other")], ignore_index=True)
    table = sensitivity_table(both, bootstrap=0)
    assert list(zip(table["select"], table["eps"], strict=True)) == [("nearest", 3.0), ("best", 6.0)]
    text = sensitivity_markdown(table)
    assert "best of ties (upper bound, not a policy)" in text and "sequential success (paper 75%)" in text


def test_the_fixed_scene_protocol_runs_one_scene_with_randomized_runs(tmp_path):
    cfg = composed(
        "lee_kim_table1_scene",
        "experiment.n_values=[15]",
        "experiment.problems_per_n=2",
        "progress=false",
        f"out_dir={tmp_path}",
    )
    df = experiment.run(cfg)
    assert (
        set(df["scene_seed"]) == {0}
        and df["problem_hash"].nunique() == 1
        and sorted(set(df["seed"])) == [0, 1]
    )
    ours = df[df["mode"] == "clearance"]
    assert ours["clearances"].nunique() == 1  # deterministic: the same scene, the same plan
    assert df["plan_valid"].all()


def _results_module():
    spec = importlib.util.spec_from_file_location("results_script", ROOT / "benchmarks" / "results.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_results_check_lists_every_cell_that_differs():
    results = _results_module()
    committed = "| row | 3 | 4 |\n|:--|:--|:--|\n| Solved | 90% | 80% |\n| Calls | 2.0 | 3.0 |\n"
    fresh = committed.replace("3.0 |", "3.5 |")
    assert results.differing_cells({"t": committed}, {"t": committed}) == []
    assert results.differing_cells({"t": committed}, {"t": fresh}) == [("t", "Calls", "4", "3.0", "3.5")]
    assert results.differing_cells({"t": committed}, {}) == [("t", "", "", "(block)", "(missing)")]
    # a first column that repeats (one row per size and method): rows named by the leading cells
    per_method = "| n | method | runs |\n|--:|:--|--:|\n| 15 | ours | 10 |\n| 15 | baseline | 10 |\n"
    assert results.differing_cells(
        {"t": per_method}, {"t": per_method.replace("| baseline | 10", "| baseline | 9")}
    ) == [("t", "15 / baseline", "runs", "10", "9")]
    doc = f"a\n<!-- results.py: t -->\n{committed}<!-- /results.py: t -->\nb\n"
    assert results.blocks(doc) == {"t": committed}
    assert results.replace_blocks(doc, {"t": fresh}) == doc.replace(committed, fresh)


def test_the_results_check_of_some_blocks_runs_only_the_sweeps_they_read():
    results = _results_module()
    assert results.runs_of(["rows"]) == ["paper_tables", "paper_tables_calibrated"]
    assert results.runs_of(["lee-kim-scene", "tables-2-3"]) == [
        "paper_tables",
        "paper_tables_improved",
        "paper_tables_calibrated",
        "lee_kim_table1_scene",
        "lee_kim_table1_scene_sampled",
    ]
    every = results.runs_of(list(results.BLOCKS))
    assert every == list(results.RUNS)  # every run feeds some block
