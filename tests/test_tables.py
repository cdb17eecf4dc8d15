"""Tables II-IV, the beyond table, their files, plots, the ``tables`` command and the notebook."""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ppp_jax import cli, paper_tables, records, tables, tables_command
from ppp_jax.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
FIXTURE = ROOT / "tests" / "fixtures" / "records_small.parquet"
NOTEBOOK = ROOT / "notebooks" / "analysis.ipynb"
NS = [3, 4]


def rec(n: int, index: int, mode: str = "graph", **values) -> dict:
    """One record with neutral defaults; ``values`` override columns."""
    row = {k: None for k in records.COLUMNS}
    row.update(
        experiment="t",
        config_hash="h",
        n=n,
        chunk=0,
        index=index,
        seed=index,
        attempt=0,
        problem=f"n{n}-{index}",
        problem_hash=f"{n}-{index}",
        mode=mode,
        planner="elplan",
        backend="reference",
        status="unsolvable",
        problem_class="unsolved",
        graph_acyclic=True,
        plan_calls=0,
        backtracks=0,
        push_c_path_calls=0,
        contact_queries=0,
        is_pushable_calls=0,
        perturbed_movables=0,
        perturbation_pushes=0,
        limit=n**3,
        precedence_s=0.0,
        perturb_s=0.0,
        search_s=0.0,
        paths_s=0.0,
        total_s=0.0,
        moves="",
        problem_json="{}",
        config="{}",
        versions="{}",
        git_revision="x",
    )
    row.update(values)
    return row


def solved(cls: str = "linear") -> dict:
    return {"status": "solved", "problem_class": cls}


def times(prec: float, pert: float, search: float, paths: float, total: float) -> dict:
    return {"precedence_s": prec, "perturb_s": pert, "search_s": search, "paths_s": paths, "total_s": total}


@pytest.fixture(scope="module")
def hand() -> pd.DataFrame:
    """n=3: linear / eps-linear / misclassified / at the limit; n=4: two linear; null mode at n=3 only."""
    return records.frame(
        [
            rec(
                3,
                0,
                **solved(),
                plan_calls=3,
                push_c_path_calls=3,
                is_pushable_calls=12,
                **times(1, 0, 0.5, 0.5, 2),
                exact_solvable=True,
                exact_linear=True,
            ),
            rec(
                3,
                1,
                **solved("eps-linear"),
                graph_acyclic=False,
                plan_calls=5,
                push_c_path_calls=6,
                is_pushable_calls=20,
                **times(1, 2, 1, 0, 4),
                exact_solvable=True,
                exact_linear=False,
            ),
            rec(
                3,
                2,
                plan_calls=8,
                push_c_path_calls=10,
                is_pushable_calls=12,
                **times(2, 0, 2, 0, 4),
                exact_solvable=True,
                exact_linear=False,
                failure="acyclic but LPLAN failed",
            ),
            rec(
                3,
                3,
                status="limit",
                graph_acyclic=False,
                plan_calls=27,
                push_c_path_calls=40,
                is_pushable_calls=30,
                **times(2, 2, 4, 0, 8),
                failure="limit",
            ),
            rec(
                4,
                0,
                **solved(),
                plan_calls=4,
                push_c_path_calls=4,
                is_pushable_calls=24,
                **times(0.5, 0, 0.5, 0, 1),
            ),
            rec(
                4,
                1,
                **solved(),
                plan_calls=6,
                push_c_path_calls=8,
                is_pushable_calls=24,
                **times(1, 0, 2, 0, 3),
            ),
            rec(3, 0, "null", **solved(), plan_calls=3),
            rec(3, 1, "null", **solved("eps-linear"), graph_acyclic=False, plan_calls=12),
            rec(3, 2, "null", status="limit", plan_calls=27),
            rec(3, 3, "null", graph_acyclic=False, plan_calls=2),
        ]
    )


@pytest.fixture(scope="module")
def built(hand: pd.DataFrame) -> dict[str, pd.DataFrame]:
    return tables.build_tables(hand, n_values=NS, bootstrap=500, seed=1)


def ours(table: pd.DataFrame, row: str) -> list[float]:
    return table.loc[(row, "ours")].tolist()


def test_table2_cells(built):
    t = built["table2"]
    assert list(t.columns) == [3, 4, "Avg."]
    assert ours(t, "Problems") == [4, 2, 3]
    assert ours(t, "Percent of linear problems") == [25, 100, 62.5]
    assert ours(t, "Percent of sequential problems") == [75, 0, 37.5]
    assert ours(t, "Planning success rate - total") == [50, 100, 75]
    assert ours(t, "Linearly treated sequential problems") == [25, 0, 12.5]
    # solved among the problems with a cyclic graph: 1 of 2 at n=3, undefined at n=4 (Avg. over n=3)
    assert ours(t, "Planning success rate - sequential problems")[0] == 50
    assert np.isnan(ours(t, "Planning success rate - sequential problems")[1])
    assert ours(t, "Planning success rate - sequential problems")[2] == 50
    assert ours(t, "Planning success rate - normalized total") == [62.5, 100, 81.25]  # 25 + 75 x 0.5; 100
    assert ours(t, "Failed: acyclic but LPLAN failed") == [25, 0, 12.5]
    assert ours(t, "Failed: limit") == [25, 0, 12.5]
    assert ours(t, "Failed: goal-goal cycle") == [0, 0, 0]
    assert t.loc[("Percent of linear problems", "paper")].tolist() == [
        80,
        76,
        78,
    ]  # mean of the shown columns


def test_error_rows_are_left_out_of_every_statistic_and_counted_in_their_own_row(hand):
    """An n whose rows are all errors reads n/a, never "Solved 0%"; the others keep their values."""
    broken = [rec(4, i, status="error", reason="RuntimeError: boom", graph_acyclic=None) for i in (2, 3)]
    broken += [rec(5, i, status="error", reason="GenerationError: none") for i in (0, 1)]
    with_errors = tables.build_tables(
        pd.concat([hand, records.frame(broken)], ignore_index=True), n_values=[3, 4, 5], bootstrap=50, seed=1
    )
    t = with_errors["table2"]
    assert ours(t, "Planning success rate - total")[:2] == [50, 100]  # as without the error rows
    assert np.isnan(ours(t, "Planning success rate - total")[2])  # n=5: errors only
    assert ours(t, "Problems")[:2] == [4, 2] and ours(t, tables.ERROR_ROWS) == [0, 2, 2, 4 / 3]
    assert tables.ERROR_ROWS not in t.index.get_level_values("row").drop_duplicates().tolist()[:-1]
    text = tables.markdown_report(with_errors)
    assert "Some records are errors" in text and "| n/a" in text
    assert tables.ERROR_ROWS not in tables.markdown_report(
        tables.build_tables(hand, n_values=NS, bootstrap=50)
    )


def test_table3_cells(built):
    g, null = built["table3_graph"], built["table3_null"]
    # backtracks = plan_calls - n: n=3 -> 0, 2, 5, 24 (bins 0 | 1..3 | 4..9 | >9); n=4 -> 0, 2
    assert ours(g, "Zero Plan() backtracks") == [25, 50, 37.5]
    assert ours(g, "1-n Plan() backtracks") == [25, 50, 37.5]
    assert ours(g, "n-n^2 Plan() backtracks") == [25, 0, 12.5]
    assert ours(g, "More than n^2 Plan() backtracks") == [25, 0, 12.5]
    assert ours(g, "Average number of Plan() calls") == [10.75, 5, 7.875]
    assert ours(g, "Average number of PushCPath() calls") == [14.75, 6, 10.375]
    # the paper's normalization: raw + n(n-1); our full count adds every IsPushable call
    assert ours(g, "Normalized number of PushCPath() calls") == [14.75 + 6, 6 + 12, (20.75 + 18) / 2]
    assert ours(g, "PushCPath() plus every IsPushable call") == [33.25, 30, 31.625]
    assert ours(g, "Problems that reached resource limit") == [25, 0, 12.5]
    # null mode, n=3 only: calls 3, 12, 27, 2 -> backtracks 0, 9, 24, 0
    assert ours(null, "Zero Plan() backtracks")[0] == 50
    assert ours(null, "n-n^2 Plan() backtracks")[0] == 25
    assert ours(null, "More than n^2 Plan() backtracks")[0] == 25
    assert ours(null, "Problems that reached resource limit")[0] == 25
    assert np.isnan(ours(null, "Average number of Plan() calls")[1])
    assert ours(null, "Average number of Plan() calls")[2] == 11  # Avg. over the defined n only
    assert "Normalized number of PushCPath() calls" not in null.index.get_level_values("row")


def test_table4_and_beyond_cells(built):
    t4, beyond = built["table4"], built["beyond"]
    assert ours(t4, "Total planning time (seconds)")[:2] == [4.5, 2]
    split = [
        ours(t4, row)[0]
        for row in (
            "For the precedence graph calculation",
            "For the PerturbConfiguration() routine",
            "For the Plan() search routine",
        )
    ]
    assert split == pytest.approx([100 * 6 / 18, 100 * 4 / 18, 100 * 8 / 18])  # search holds paths_s
    # per problem at n=3: precedence 1/2, 1/4, 2/4, 2/8 -> mean 3/8; perturbation 0, 2/4, 0, 2/8 -> 3/16
    mean_share = [
        ours(t4, f"{row} (mean of per-problem shares)")[0]
        for row in (
            "For the precedence graph calculation",
            "For the PerturbConfiguration() routine",
            "For the Plan() search routine",
        )
    ]
    assert mean_share == pytest.approx([100 * 3 / 8, 100 * 3 / 16, 100 * 7 / 16])
    assert np.isnan(ours(t4, "In backend (kernel) queries")[0])  # these records have no kernel_s
    assert ours(beyond, "Problems with exact labels")[0] == 3
    counts = [
        ours(beyond, f"MPG {g}, {t}")[0]
        for g in ("cycle-free", "cyclic")
        for t in ("truly linear", "truly non-linear")
    ]
    assert counts == [1, 1, 0, 1]
    assert ours(beyond, "MPG cycle-free, truly non-linear (share)")[0] == pytest.approx(100 / 3)
    assert ours(beyond, "Cycle-free MPG agrees with true linearity")[0] == pytest.approx(200 / 3)
    assert ours(beyond, "Truly solvable non-linear problems")[0] == 2
    assert ours(beyond, "ELPLAN solves truly solvable non-linear problems")[0] == 50
    assert np.isnan(ours(beyond, "Problems with exact labels")[1])  # no labels at n=4
    unlabelled = tables.build_tables(records.frame([rec(3, 0)]), bootstrap=0)
    assert list(unlabelled) == ["table2", "table3_graph", "table3_null", "table4"]


def test_bootstrap_intervals(hand, built):
    again = tables.build_tables(hand, n_values=NS, bootstrap=500, seed=1)
    for key, table in built.items():
        pd.testing.assert_frame_equal(table, again[key])
        low, est, high = (table.xs(q, level="quantity") for q in ("ci_low", "ours", "ci_high"))
        both = low.notna() & high.notna()
        assert both.to_numpy().sum() > 0
        assert ((low <= est + 1e-9) & (est <= high + 1e-9))[both].fillna(True).all().all(), key
    other = tables.build_tables(hand, n_values=NS, bootstrap=500, seed=2)["table3_graph"]
    assert not other.equals(built["table3_graph"])
    assert (
        tables.build_tables(hand, n_values=NS, bootstrap=0)["table2"]
        .xs("ci_low", level="quantity")
        .isna()
        .all()
        .all()
    )
    counts = built["table2"].loc["Problems"]
    assert counts.loc[["ci_low", "ci_high"]].isna().all().all()


def test_distance_to_the_paper(built):
    total, rows = tables.distance(built["table2"], paper_tables.SPECS["table2"])
    # linear: |25 - 80| and |100 - 76|
    assert rows["Percent of linear problems"] == pytest.approx((55 + 24) / 2)
    assert "Problems" not in rows and "Failed: limit" not in rows  # no paper value
    cells = [
        abs(o - p)
        for label in rows
        for o, p in zip(
            ours(built["table2"], label)[:2], built["table2"].loc[(label, "paper")].tolist()[:2], strict=True
        )
        if np.isfinite(o)
    ]
    assert total == pytest.approx(np.mean(cells))
    assert (
        "Total planning time (seconds)"
        not in tables.distance(built["table4"], paper_tables.SPECS["table4"])[1]
    )
    assert "Distance to the paper: " in tables.table_markdown("table2", built["table2"])


def test_paper_numbers():
    p = paper_tables.PAPER
    assert p["table2"]["Percent of linear problems"][-1] == 71
    assert [v[-1] for v in p["table2"].values()] == [71, 29, 85, 9, 75, 92]
    for row in p["table2"].values():  # the printed Total Avg. is the rounded mean of the columns
        assert abs(np.mean(row[:8]) - row[8]) <= 0.5
    lin, seq, succ, norm = (
        p["table2"][k]
        for k in (
            "Percent of linear problems",
            "Percent of sequential problems",
            "Planning success rate - sequential problems",
            "Planning success rate - normalized total",
        )
    )
    for i in range(8):
        assert lin[i] + seq[i] == 100
        assert abs(lin[i] + seq[i] * succ[i] / 100 - norm[i]) <= 0.6
    g, null, t4 = p["table3_graph"], p["table3_null"], p["table4"]
    assert (
        g["Average number of Plan() calls"][-1] == 172.8
        and g["Average number of PushCPath() calls"][-1] == 823
    )
    assert g["Problems that reached resource limit"][-1] == 14
    assert null["Average number of Plan() calls"][-1] == 373.8
    assert null["Average number of PushCPath() calls"][-1] == 3234.5
    assert null["Problems that reached resource limit"][-1] == 32
    for i, n in enumerate(paper_tables.PAPER_NS):
        assert sum(v[i] for k, v in g.items() if "backtracks" in k) == 100
        # the paper's normalization added n(n-1) calls
        assert g["Normalized number of PushCPath() calls"][i] - g["Average number of PushCPath() calls"][
            i
        ] == pytest.approx(n * (n - 1))
    assert [sum(v[i] for k, v in null.items() if "backtracks" in k) for i in range(8)] == [100] * 6 + [
        104,
        98,
    ]
    assert [sum(v[i] for k, v in t4.items() if k.startswith("For")) for i in range(8)] == [100] * 5 + [
        70,
        100,
        100,
    ]
    assert t4["Total planning time (seconds)"][0] == 20.2 and t4["Total planning time (seconds)"][-1] == 289


def test_render_cells(built):
    assert (
        tables.cell({"ours": 71.2, "paper": 71, "ci_low": 64.4, "ci_high": 78.0}, "%")
        == "71% (paper 71%) [64, 78]"
    )
    assert (
        tables.cell({"ours": 172.84, "paper": 172.8, "ci_low": np.nan, "ci_high": np.nan}, "calls")
        == "172.8 (paper 172.8)"
    )
    assert (
        tables.cell({"ours": np.nan, "paper": 20.2, "ci_low": np.nan, "ci_high": np.nan}, "s")
        == "n/a (paper 20.2 s)"
    )
    text = tables.render(built["table2"])
    assert text.loc["Percent of linear problems", 3].startswith("25% (paper 80%) [")
    assert text.loc["Problems", "Avg."] == "3"
    report = tables.markdown_report(built)
    assert report.index("## Table II") < report.index("## Table III") < report.index("## Table IV")
    assert "| Planning success rate - normalized total" in report and "SuperSPARC" in report


def test_outputs_are_byte_identical(hand, tmp_path):
    shuffled = hand.sample(frac=1, random_state=3)
    first = tables.write_tables(tables.build_tables(hand, bootstrap=200), tmp_path / "a")
    second = tables.write_tables(tables.build_tables(shuffled, bootstrap=200), tmp_path / "b")
    assert len(first) == 5 * 3
    for a, b in zip(first, second, strict=True):
        assert a.name == b.name and a.read_bytes() == b.read_bytes()
    csv = pd.read_csv(tmp_path / "a" / "table2.csv", index_col=[0, 1])
    assert csv.loc[("Percent of linear problems", "ours"), "3"] == 25
    assert "\\toprule" in (tmp_path / "a" / "table4.tex").read_text()
    assert not [p for p in (tmp_path / "a").iterdir() if p.name.startswith(".")]


def test_bad_records(hand):
    with pytest.raises(InputError, match="lack the columns plan_calls"):
        tables.build_tables(hand.drop(columns="plan_calls"))
    with pytest.raises(InputError, match="share"):
        tables.build_tables(pd.concat([hand, hand.iloc[:1]]))
    bad = hand.copy()
    bad.loc[0, "status"] = "maybe"
    with pytest.raises(InputError, match="unknown status 'maybe'"):
        tables.build_tables(bad)


@pytest.fixture
def main(monkeypatch):
    """``cli.main`` with the ``tables`` command (registered here until cli.py registers it itself)."""
    build = cli.build_parser

    def parser() -> argparse.ArgumentParser:
        p = build()
        sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
        if "tables" not in sub.choices:
            tables_command.add_tables_parser(sub)
        return p

    monkeypatch.setattr(cli, "build_parser", parser)
    return cli.main


def test_cli_report_and_files(main, capsys, tmp_path):
    assert main(["tables", str(FIXTURE), "--out", str(tmp_path), "--bootstrap", "100", "--plots"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("# PPP experiments") and "## Table II" in out and "## Beyond the paper" in out
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == sorted(
        [
            f"{k}.{f}"
            for k in ("table2", "table3_graph", "table3_null", "table4", "beyond")
            for f in ("md", "csv", "tex")
        ]
        + ["calls.png", "success.png", "time_split.png"]
    )
    assert (tmp_path / "success.png").read_bytes().startswith(b"\x89PNG")
    assert (
        main(
            [
                "tables",
                str(FIXTURE.parent),
                "--out",
                str(tmp_path / "md"),
                "--format",
                "md",
                "--bootstrap",
                "0",
            ]
        )
        == 0
    )
    assert sorted(p.suffix for p in (tmp_path / "md").iterdir()) == [".md"] * 5
    assert not re.search(r"\[\d+, ", capsys.readouterr().out)  # --bootstrap 0: no intervals


def test_cli_compares_two_record_sets(main, capsys, tmp_path, hand):
    a, b = tmp_path / "a.parquet", tmp_path / "b.parquet"
    records.write(hand, a)
    worse = hand.assign(plan_calls=hand["plan_calls"] + 1)
    worse.loc[(worse["n"] == 4) & (worse["index"] == 1), "status"] = "limit"
    records.write(worse, b)
    assert (
        main(
            [
                "tables",
                str(a),
                "--compare",
                str(b),
                "--labels",
                "paper-mode,improved",
                "--bootstrap",
                "0",
                "--out",
                str(tmp_path / "out"),
                "--format",
                "md",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "| paper-mode / improved" in out and "10.8 / 11.8 (paper 2.9)" in out  # n=3 Plan() calls
    assert "| All cells" in out
    per = tables.compare_problems(hand, worse)
    assert per.loc[("graph", 4)].to_dict() == {
        "problems": 2,
        "both solved": 1,
        "first only": 1,
        "second only": 0,
        "neither": 0,
    }
    assert per.loc[("graph", 3), "both solved"] == 2 and per["second only"].sum() == 0
    assert "paper-mode only" in out
    assert (tmp_path / "out" / "compare.md").read_text() == out
    assert (tmp_path / "out" / "improved" / "table2.md").exists()
    assert main(["tables", str(a), "--compare", str(b), "--labels", "same,same"]) == 2


@pytest.mark.parametrize("case", ["missing", "garbage", "columns", "empty", "format", "plots", "out", "seed"])
def test_cli_bad_input(main, capsys, tmp_path, case):
    (tmp_path / "empty").mkdir()
    (tmp_path / "garbage.parquet").write_text("not parquet")
    pd.DataFrame({"n": [3]}).to_parquet(tmp_path / "columns.parquet")
    argv = {
        "missing": [str(tmp_path / "nope.parquet")],
        "garbage": [str(tmp_path / "garbage.parquet")],
        "columns": [str(tmp_path / "columns.parquet")],
        "empty": [str(tmp_path / "empty")],
        "format": [str(FIXTURE), "--format", "md,pdf"],
        "plots": [str(FIXTURE), "--plots"],
        "out": [str(FIXTURE), "--out", str(tmp_path / "garbage.parquet" / "sub")],
        "seed": [str(FIXTURE), "--seed", "-1"],
    }[case]
    assert main(["tables", *argv]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("ppp-jax: error: ") and captured.err.count("\n") == 1


@pytest.mark.slow
def test_notebook_runs():
    """A nested pytest and a Jupyter kernel (18 s): in the slow run, to keep the default suite's budget."""
    env = {k: v for k, v in os.environ.items() if k != "PPP_RECORDS"}
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "--nbmake", str(NOTEBOOK), "-q", "-p", "no:cacheprovider"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
