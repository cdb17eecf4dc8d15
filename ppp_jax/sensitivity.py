"""Table II's success rates under each reading of the paper's open parameters (issue 24).

The paper leaves two of ELPLAN's parameters open for its random problems: the perturbation radius
eps (it states eps = 3 robot diameters for its figure problems only, Section VIII-B) and how
Select() breaks ties among the movables of largest beta (it "arbitrarily selects", adding that a
more deterministic choice may replace it). ``experiment=paper_sensitivity`` plans paper mode's
problems (maze32, graph mode) once per reading, each in its own records folder under one root;
:func:`sensitivity_table` gives, per reading, the averages over n = 3..10 of Table II's success on
sequential problems (all of them, and those not proven unsolvable at the start) and its total
success, with 95% bootstrap intervals, beside the paper's. ``best`` (every tie tried) is an upper
bound over the arbitrary choices, not a policy, and is labelled so.

``ppp-jax tables --sensitivity ROOT`` prints it; the sweep prints it when it ends
(``tables.sensitivity: ROOT``).
"""

from __future__ import annotations

import json
from collections.abc import Iterable

import numpy as np
import pandas as pd

from .paper_tables import DEAD_ROW, LIVE_ROW, PAPER, PAPER_NS, SPECS
from .planners.elplan import DEFAULT_EPS, DEFAULT_SELECT
from .tables import AVG, BOOTSTRAP, build_table
from .vocab import SELECT_MODES

SEQUENTIAL_ROW = "Planning success rate - sequential problems"
TOTAL_ROW = "Planning success rate - total"
#: The rows of the sensitivity table: (column title, Table II row).
COLUMNS = (
    ("sequential success", SEQUENTIAL_ROW),
    ("sequential, not proven unsolvable", LIVE_ROW),
    ("total success", TOTAL_ROW),
    ("dead starts", DEAD_ROW),
)
#: How each Select() tie-break reads in the table.
SELECT_LABELS = {
    "nearest": "nearest (paper mode)",
    "random": "seeded random",
    "best": "best of ties (upper bound, not a policy)",
}


def reading(config_json: str) -> tuple[str, float, str]:
    """``(generator, eps, select)`` of a record's ``config`` column (defaults where absent)."""
    cfg = json.loads(config_json)
    planner, generator = (
        cfg.get(k) if isinstance(cfg.get(k), dict) else {} for k in ("planner", "generator")
    )
    return (
        str(generator.get("name", "")),
        float(planner.get("eps", DEFAULT_EPS)),
        str(planner.get("select") or DEFAULT_SELECT),
    )


def sensitivity_table(
    records: pd.DataFrame, bootstrap: int = BOOTSTRAP, seed: int = 0, ns: Iterable[int] = PAPER_NS
) -> pd.DataFrame:
    """One row per reading (generator, eps, Select() tie-break) of the graph-mode ``records``: the
    Avg. over ``ns`` of each :data:`COLUMNS` row of Table II with its 95% bootstrap interval, and the
    paper's; sorted by tie-break (:data:`~ppp_jax.vocab.SELECT_MODES` order), then eps."""
    graph = records[records["mode"] == "graph"]
    keys = pd.Series([reading(c) for c in graph["config"]], index=graph.index)
    ns = sorted(set(ns))
    rows = []
    for key in sorted(
        set(keys), key=lambda k: (SELECT_MODES.index(k[2]) if k[2] in SELECT_MODES else 99, k[1], k[0])
    ):
        table = build_table(SPECS["table2"], "table2", graph[keys == key], ns, bootstrap, seed)
        row = {
            "generator": key[0],
            "eps": key[1],
            "select": key[2],
            "problems": float(table.loc[("Problems", "ours")][[c for c in table.columns if c != AVG]].sum()),
        }
        for title, label in COLUMNS:
            for q in ("ours", "ci_low", "ci_high", "paper"):
                row[f"{title}|{q}"] = float(table.loc[(label, q)][AVG])
        rows.append(row)
    return pd.DataFrame(rows)


def _percent(x: float) -> str:
    return f"{x:.1f}%" if np.isfinite(x) else "n/a"


def sensitivity_markdown(table: pd.DataFrame) -> str:
    """The sensitivity table as a Markdown section: per reading, each column ``ours [low, high]``, the
    paper's values in the header, and the sequential success's distance to the paper's."""
    paper = PAPER["table2"]
    head = {
        "sequential success": paper[SEQUENTIAL_ROW][-1],
        "sequential, not proven unsolvable": paper[SEQUENTIAL_ROW][-1],
        "total success": paper[TOTAL_ROW][-1],
    }
    out = []
    for _, r in table.iterrows():
        line = {
            "eps": f"{r['eps']:g}",
            "Select() ties": SELECT_LABELS.get(r["select"], r["select"]),
            "generator": r["generator"],
            "problems": f"{r['problems']:.0f}",
        }
        for title, _ in COLUMNS:
            name = f"{title} (paper {head[title]:.0f}%)" if title in head else title
            ours, lo, hi = (r[f"{title}|{q}"] for q in ("ours", "ci_low", "ci_high"))
            line[name] = _percent(ours) + (f" [{lo:.1f}, {hi:.1f}]" if np.isfinite(lo) else "")
        live = r["sequential, not proven unsolvable|ours"]
        line["not proven unsolvable - paper"] = (
            f"{live - head['sequential success']:+.1f}" if np.isfinite(live) else "n/a"
        )
        out.append(line)
    grid = pd.DataFrame(out)
    return (
        "## Sensitivity: Table II's success per reading of eps and Select()\n\n"
        "Averages over n = 3..10 of Table II's rows (graph mode), 95% bootstrap intervals; sequential: "
        "problems whose maximal precedence graph has a cycle; dead starts: problems proven unsolvable at the "
        "start. The paper states eps = 3 robot diameters for its figure problems only, and Select() "
        '"arbitrarily selects"; `best of ties` tries every tie (an upper bound over the arbitrary '
        "choices, not a policy).\n\n" + grid.to_markdown(index=False) + "\n"
    )
