"""Tables II-IV of the paper (and one beyond it) from experiment records, beside the paper's numbers.

``build_tables(records)`` gives one DataFrame per table (rows by quantity: ours, the paper's, the
bootstrap interval; columns n and ``"Avg."``); ``render``, ``write_tables`` and ``markdown_report``
turn them into text, Markdown, CSV and LaTeX; ``cmd_tables`` is ``ppp-jax tables``. No Hydra:
records in, tables out. The conventions where the paper is silent (which records a cell reads, the
bootstrap, what each row counts, error rows, the distance to the paper) are in docs/sweeps.md,
"Conventions where the paper is silent".
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from . import records as rec
from . import task as tasks
from .errors import InputError
from .files import make_dir
from .files import write_text_atomic as write_text
from .vocab import FAILURES, STATUSES

#: The paper's columns (numbers of movables) and the name of the average column.
PAPER_NS = tuple(range(3, 11))
AVG = "Avg."
QUANTITIES = ("ours", "paper", "ci_low", "ci_high")
FORMATS = ("md", "csv", "tex")
PERCENT, CALLS, SECONDS, COUNT = "%", "calls", "s", "count"
#: The records' columns the tables read.
REQUIRED = (
    "experiment",
    "n",
    "index",
    "mode",
    "status",
    "problem_class",
    "graph_acyclic",
    "plan_calls",
    "push_c_path_calls",
    "is_pushable_calls",
    "precedence_s",
    "perturb_s",
    "search_s",
    "paths_s",
    "total_s",
    "exact_solvable",
    "exact_linear",
)
KEY = ["experiment", "n", "index", "mode"]

#: The paper's numbers for n = 3..10, read off the OCR text; a 9th value is the printed "Total Avg."
#: (Table II only). OCR repairs: Table II's average "1%" is 71% (its row's mean is 70.75); Table III
#: with graphs, zero backtracks at n=10 "7%" is 77% (the four bins then sum to 100%), Plan() calls at
#: n=3 "29" is 2.9; without graphs, Plan() calls at n=5 "207" is 20.7 and PushCPath() calls at n=4
#: "21" is 21.0. Kept as printed though inconsistent: without graphs the bins sum to 104% (n=9) and
#: 98% (n=10); Table IV's shares at n=8 sum to 70%.
PAPER: dict[str, dict[str, tuple[float, ...]]] = {
    "table2": {
        "Percent of linear problems": (80, 76, 66, 82, 56, 62, 74, 70, 71),
        "Percent of sequential problems": (20, 24, 34, 18, 44, 38, 26, 30, 29),
        "Planning success rate - total": (94, 88, 84, 92, 72, 80, 90, 82, 85),
        "Linearly treated sequential problems": (4, 6, 6, 6, 22, 14, 6, 8, 9),
        "Planning success rate - sequential problems": (88, 77, 71, 80, 73, 75, 80, 54, 75),
        "Planning success rate - normalized total": (98, 94, 90, 96, 88, 91, 95, 86, 92),
    },
    "table3_graph": {
        "Zero Plan() backtracks": (97, 93, 93, 91, 89, 81, 85, 77),
        "1-n Plan() backtracks": (2, 4, 4, 4, 7, 7, 5, 4),
        "n-n^2 Plan() backtracks": (1, 0, 0, 4, 0, 5, 3, 4),
        "More than n^2 Plan() backtracks": (0, 3, 3, 1, 4, 7, 7, 15),
        "Average number of Plan() calls": (2.9, 5.5, 7.3, 10.8, 7.1, 47.0, 72.9, 172.8),
        "Average number of PushCPath() calls": (3.0, 7.3, 9.9, 20.2, 9.6, 142.7, 361.0, 823.0),
        "Normalized number of PushCPath() calls": (9.0, 19.3, 29.9, 50.2, 51.6, 198.7, 433.0, 913.0),
        "Problems that reached resource limit": (0, 2, 2, 2, 0, 6, 6, 14),
    },
    "table3_null": {
        "Zero Plan() backtracks": (92, 80, 76, 70, 46, 46, 50, 50),
        "1-n Plan() backtracks": (0, 10, 6, 8, 12, 8, 8, 6),
        "n-n^2 Plan() backtracks": (4, 0, 4, 4, 16, 6, 6, 2),
        "More than n^2 Plan() backtracks": (4, 10, 14, 18, 26, 40, 40, 40),
        "Average number of Plan() calls": (3.8, 7.2, 20.7, 46.1, 97.2, 184.3, 168.6, 373.8),
        "Average number of PushCPath() calls": (9.0, 21.0, 76.5, 244.7, 532.1, 1318.7, 1684.4, 3234.5),
        "Problems that reached resource limit": (4, 2, 10, 16, 22, 28, 20, 32),
    },
    "table4": {
        "Total planning time (seconds)": (20.2, 35.2, 61.2, 74.8, 112, 204, 178, 289),
        "For the precedence graph calculation": (53, 55, 60, 72, 70, 47, 67, 55),
        "For the PerturbConfiguration() routine": (24, 22, 17, 14, 17, 12, 12, 25),
        "For the Plan() search routine": (23, 23, 23, 14, 13, 11, 21, 20),
    },
}

Totals = Mapping[str, np.ndarray]


@dataclass(frozen=True)
class Row:
    """One table row: its label (the paper's wording), unit, and statistic of per-problem sums."""

    label: str
    unit: str
    stat: Callable[[Totals], np.ndarray]


@dataclass(frozen=True)
class Spec:
    """One table: the mode its records come from (only those with exact labels if ``labelled``), its
    title, a note and its rows; ``features`` gives the per-problem series its rows sum, ``paper_ns``
    the columns of the paper's values and ``axis`` the name of the columns."""

    mode: str
    title: str
    note: str
    rows: tuple[Row, ...]
    labelled: bool = False
    features: Callable[[pd.DataFrame, int], dict[str, np.ndarray]] | None = None
    paper_ns: tuple[int, ...] = tuple(range(3, 11))
    axis: str = "Number of movables"
    #: The paper's values by row label (None: :data:`PAPER` under the table's key).
    paper: Mapping[str, tuple[float, ...]] | None = None


def percent(label: str, num: str, den: str = "one") -> Row:
    """The share of the ``den`` problems that are ``num`` problems, in percent."""
    return Row(label, PERCENT, lambda t: 100 * t[num] / t[den])


def mean(label: str, num: str, unit: str) -> Row:
    """The mean of ``num`` over the problems."""
    return Row(label, unit, lambda t: t[num] / t["one"])


def count(label: str, num: str) -> Row:
    """How many problems are ``num`` problems (no interval)."""
    return Row(label, COUNT, lambda t: t[num])


def normalized_success(t: Totals) -> np.ndarray:
    """%linear + %sequential x success on sequential (the problems with a cyclic graph)."""
    linear, sequential = t["linear"] / t["one"], t["nonlinear"] / t["one"]
    return 100 * np.where(t["nonlinear"] == 0, linear, linear + sequential * t["cyclic_solved"] / t["cyclic"])


PROBLEMS = count("Problems", "one")
BACKTRACKS = (
    percent("Zero Plan() backtracks", "bt_zero"),
    percent("1-n Plan() backtracks", "bt_n"),
    percent("n-n^2 Plan() backtracks", "bt_n2"),
    percent("More than n^2 Plan() backtracks", "bt_more"),
)
PLAN_CALLS = mean("Average number of Plan() calls", "plan_calls", CALLS)
PUSH_CALLS = mean("Average number of PushCPath() calls", "push_c_path_calls", CALLS)
AT_LIMIT = percent("Problems that reached resource limit", "limit")
CELLS = (("cycle-free", "acyclic"), ("cyclic", "cyclic"))
SPLIT = (
    ("For the precedence graph calculation", "precedence_s"),
    ("For the PerturbConfiguration() routine", "perturb_s"),
    ("For the Plan() search routine", "search_paths_s"),
)
TRUTH = (("truly linear", "linear"), ("truly non-linear", "nonlinear"))

#: Table II's rows beyond the paper (issue 24): the share of problems whose start is proven
#: unsolvable (movables that block each other's every push: ``dead_start``, the sequential planner's
#: frozen-set test), and the success on sequential problems over those not proven so (n/a on records
#: made before the column).
DEAD_ROW = "Proven unsolvable at the start (dead starts)"
LIVE_ROW = "Planning success rate - sequential problems not proven unsolvable"
#: Rows of ours shown beside another row's paper values: the success on sequential problems not
#: proven unsolvable beside the paper's success on sequential problems (the paper's problems were
#: all solvable as far as it says, so this is the like-for-like comparison if it made no dead starts).
PAPER_ALIASES = {LIVE_ROW: "Planning success rate - sequential problems"}

SPECS: dict[str, Spec] = {
    "table2": Spec(
        "graph",
        "Table II: execution characteristics (ELPLAN, maximal precedence graph)",
        "Linear: cycle-free maximal precedence graph and LPLAN solved; sequential: all others. "
        "Success on sequential problems: solved among those whose graph has a cycle.",
        (
            PROBLEMS,
            percent("Percent of linear problems", "linear"),
            percent("Percent of sequential problems", "nonlinear"),
            percent("Planning success rate - total", "solved"),
            percent("Linearly treated sequential problems", "misclassified"),
            percent("Planning success rate - sequential problems", "cyclic_solved", "cyclic"),
            percent(DEAD_ROW, "dead"),
            percent(LIVE_ROW, "cyclic_solved", "cyclic_live"),
            Row("Planning success rate - normalized total", PERCENT, normalized_success),
            *(
                percent(f"Failed: {reason}", f"fail_{reason}")
                for reason in FAILURES
                if reason != "cyclic graph"
            ),
        ),
    ),
    "table3_graph": Spec(
        "graph",
        "Table III: performance with precedence graphs",
        "Backtracks: Plan() calls minus n, at least 0. Normalized PushCPath() calls add "
        "n(n-1), as the paper's do; the full count adds every IsPushable call. Recursions: "
        "the Plan() calls below the root that were made (one per contact class tried).",
        (
            PROBLEMS,
            *BACKTRACKS,
            PLAN_CALLS,
            PUSH_CALLS,
            mean("Normalized number of PushCPath() calls", "normalized_calls", CALLS),
            AT_LIMIT,
            mean("PushCPath() plus every IsPushable call", "full_calls", CALLS),
            mean("Average number of Plan() recursions", "branches", CALLS),
        ),
    ),
    "table3_null": Spec(
        "null",
        "Table III: performance without precedence graphs (null graph)",
        "Backtracks: Plan() calls minus n, at least 0.",
        (
            PROBLEMS,
            *BACKTRACKS,
            PLAN_CALLS,
            PUSH_CALLS,
            AT_LIMIT,
            mean("Average number of Plan() recursions", "branches", CALLS),
        ),
    ),
    "table4": Spec(
        "graph",
        "Table IV: time performance",
        "The paper's seconds are on a 50 MHz SuperSPARC; the shares split precedence + "
        "perturbation + search (with path realization) time, pooled over the problems (a ratio "
        "of sums) and as the mean of per-problem shares; kernel: the time in backend queries.",
        (
            PROBLEMS,
            mean("Total planning time (seconds)", "total_s", SECONDS),
            *(percent(label, key, "split_s") for label, key in SPLIT),
            percent("In backend (kernel) queries", "kernel_s", "split_s"),
            *(
                percent(f"{label} (mean of per-problem shares)", f"share_{key}", "timed")
                for label, key in SPLIT
            ),
            percent("In backend (kernel) queries (mean of per-problem shares)", "share_kernel_s", "timed"),
        ),
    ),
    "beyond": Spec(
        "graph",
        "Beyond the paper: the cycle-free precedence graph against exact labels",
        "Problems with exact labels (exact planner): how often a cycle-free maximal precedence "
        "graph means a truly linear problem, and how often ELPLAN solves truly solvable "
        "non-linear problems.",
        (
            count("Problems with exact labels", "labelled"),
            *(count(f"MPG {g}, {tl}", f"{gk}_{tk}") for g, gk in CELLS for tl, tk in TRUTH),
            *(
                percent(f"MPG {g}, {tl} (share)", f"{gk}_{tk}", "labelled")
                for g, gk in CELLS
                for tl, tk in TRUTH
            ),
            Row(
                "Cycle-free MPG agrees with true linearity",
                PERCENT,
                lambda t: 100 * (t["acyclic_linear"] + t["cyclic_nonlinear"]) / t["labelled"],
            ),
            count("Truly solvable non-linear problems", "solvable_nonlinear"),
            percent(
                "ELPLAN solves truly solvable non-linear problems",
                "solvable_nonlinear_solved",
                "solvable_nonlinear",
            ),
        ),
        labelled=True,
    ),
}
LEGEND = (
    "Cells: ours (paper) [95% bootstrap interval over the problems of that n]; Avg.: the average "
    "over the n columns."
)
#: The row that counts a table's error rows (problems that could not be made or planned), present
#: only when there are some: they are left out of every other row, so an n whose rows are all errors
#: reads n/a, never 0% solved.
ERROR_ROWS = "Error rows (left out of every statistic)"


# ------------------------------------------------------------------------------------- building


def flag(series: pd.Series) -> np.ndarray:
    """A boolean series as a NumPy bool array, NA as False."""
    return series.astype("boolean").fillna(False).to_numpy(dtype=bool)


def _optional(group: pd.DataFrame, column: str, missing: float) -> np.ndarray:
    """A numeric column added after the first records (issue 10) as floats; ``missing`` where absent or NA."""
    if column not in group.columns:
        return np.full(len(group), missing)
    return pd.to_numeric(group[column], errors="coerce").astype(float).fillna(missing).to_numpy()


def _nullable_flag(group: pd.DataFrame, column: str) -> np.ndarray:
    """A boolean column added later as floats 0/1; NaN everywhere when it is absent or has an NA (a
    statistic over it is then n/a rather than wrong)."""
    if column not in group.columns or group[column].isna().any():
        return np.full(len(group), np.nan)
    return group[column].astype(bool).to_numpy(dtype=float)


def labelled(records: pd.DataFrame) -> pd.Series:
    """Which records carry both exact labels."""
    return records["exact_solvable"].notna() & records["exact_linear"].notna()


def features(group: pd.DataFrame, n: int) -> dict[str, np.ndarray]:
    """The per-problem series of one mode's records of one n that every statistic sums."""
    status = group["status"]
    solved, at_limit = flag(status == "solved"), flag(status == "limit")
    linear, acyclic = flag(group["problem_class"] == "linear"), flag(group["graph_acyclic"])
    calls = group["plan_calls"].to_numpy(float)
    back = np.clip(calls - n, 0, None)
    known = labelled(group).to_numpy(dtype=bool)
    true_linear = known & flag(group["exact_linear"])
    true_nonlinear = known & ~true_linear
    solvable_nonlinear = true_nonlinear & flag(group["exact_solvable"])
    precedence, perturb = group["precedence_s"].to_numpy(float), group["perturb_s"].to_numpy(float)
    search = group["search_s"].to_numpy(float) + group["paths_s"].to_numpy(float)
    pushes = group["push_c_path_calls"].to_numpy(float)
    split = precedence + perturb + search
    timed = split > 0
    kernel = _optional(group, "kernel_s", np.nan)
    dead = _nullable_flag(group, "dead_start")
    failure = (
        group["failure"] if "failure" in group.columns else pd.Series([pd.NA] * len(group), dtype="string")
    )
    shares = {
        f"share_{k}": np.divide(v, split, out=np.zeros(len(group)), where=timed)
        for k, v in (
            ("precedence_s", precedence),
            ("perturb_s", perturb),
            ("search_paths_s", search),
            ("kernel_s", kernel),
        )
    }
    return {
        "one": np.ones(len(group)),
        "solved": solved,
        "linear": linear,
        "nonlinear": ~linear,
        "misclassified": acyclic & ~solved,
        "cyclic": ~acyclic,
        "cyclic_solved": ~acyclic & solved,
        "dead": dead,
        "cyclic_live": np.where(acyclic, 0.0, 1.0 - dead),
        "bt_zero": back == 0,
        "bt_n": (back >= 1) & (back <= n),
        "bt_n2": (back > n) & (back <= n * n),
        "bt_more": back > n * n,
        "limit": at_limit,
        "plan_calls": calls,
        "push_c_path_calls": pushes,
        "normalized_calls": pushes + n * (n - 1),
        "full_calls": pushes + group["is_pushable_calls"].to_numpy(float),
        "branches": _optional(group, "branches", np.nan),
        "total_s": group["total_s"].to_numpy(float),
        "precedence_s": precedence,
        "perturb_s": perturb,
        "search_paths_s": search,
        "split_s": split,
        "kernel_s": kernel,
        "timed": timed,
        **shares,
        **{f"fail_{r}": flag(failure == r) for r in FAILURES},
        "labelled": known,
        "acyclic_linear": acyclic & true_linear,
        "acyclic_nonlinear": acyclic & true_nonlinear,
        "cyclic_linear": ~acyclic & true_linear,
        "cyclic_nonlinear": ~acyclic & true_nonlinear,
        "solvable_nonlinear": solvable_nonlinear,
        "solvable_nonlinear_solved": solvable_nonlinear & solved,
    }


@dataclass(frozen=True)
class Sums:
    """The feature sums of one group: over all its problems, and per bootstrap replicate."""

    full: dict[str, np.ndarray]
    replicates: dict[str, np.ndarray]


def sums(
    group: pd.DataFrame,
    n: int,
    mode: str,
    bootstrap: int,
    seed: int,
    featurize: Callable[[pd.DataFrame, int], dict[str, np.ndarray]] | None = None,
) -> Sums:
    """Feature sums of ``group``, with ``bootstrap`` multinomial resamplings of its problems."""
    f = (featurize or features)(group, n)
    x = np.column_stack([v.astype(float) for v in f.values()])
    m = len(group)
    weights = np.random.default_rng([seed, tasks.all_modes().index(mode), n]).multinomial(
        m, np.full(m, 1 / m), bootstrap
    )
    return Sums(dict(zip(f, x.sum(axis=0), strict=True)), dict(zip(f, (weights @ x).T, strict=True)))


def _mean_defined(values: Sequence[float]) -> float:
    finite = [v for v in values if np.isfinite(v)]
    return float(np.mean(finite)) if finite else np.nan


def _interval(replicates: np.ndarray | None) -> tuple[float, float]:
    """The 95% percentile interval of the replicates where the statistic is defined."""
    finite = replicates[np.isfinite(replicates)] if replicates is not None else np.empty(0)
    if not finite.size:
        return np.nan, np.nan
    low, high = np.percentile(finite, [2.5, 97.5])
    return float(low), float(high)


def paper_row(
    values: tuple[float, ...] | None, ns: Sequence[int], paper_ns: Sequence[int] = PAPER_NS
) -> list[float]:
    """The paper's values for the columns ``ns`` and its average (NaN where it has none)."""
    by_n = dict(zip(paper_ns, values or (), strict=False))
    cells = [float(by_n.get(n, np.nan)) for n in ns]
    printed = values is not None and len(values) > len(paper_ns) and set(ns) == set(paper_ns)
    return [*cells, float(values[-1]) if printed else _mean_defined(cells)]


def table_row(row: Row, groups: Mapping[int, Sums], ns: Sequence[int]) -> dict[str, list[float]]:
    """Our estimate and interval of ``row`` per n and on average: quantity -> values by column."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ours = {n: float(row.stat(groups[n].full)) for n in groups}
        reps = (
            {n: np.asarray(row.stat(groups[n].replicates), float) for n in groups}
            if row.unit != COUNT
            else {}
        )
    defined = [n for n in ns if np.isfinite(ours.get(n, np.nan))]
    avg_reps = np.mean([reps[n] for n in defined], axis=0) if defined and reps else None
    intervals = [_interval(reps.get(n)) for n in ns] + [_interval(avg_reps)]
    return {
        "ours": [ours.get(n, np.nan) for n in ns] + [_mean_defined([ours[n] for n in defined])],
        "ci_low": [lo for lo, _ in intervals],
        "ci_high": [hi for _, hi in intervals],
    }


def check_records(
    records: pd.DataFrame,
    source: str = "records",
    required: Sequence[str] = REQUIRED,
    key: Sequence[str] = KEY,
) -> None:
    """Raise InputError unless ``records`` has the ``required`` columns, known modes and outcomes, and
    unique ``key``s."""
    missing = [c for c in required if c not in records.columns]
    if missing:
        raise InputError(f"the records lack the columns {', '.join(missing)}", source)
    for column, allowed in (("mode", tasks.all_modes()), ("status", STATUSES)):
        unknown = sorted(set(records[column].dropna()) - set(allowed))
        if unknown:
            raise InputError(
                f"unknown {column} {', '.join(map(repr, unknown))} (expected one of {', '.join(allowed)})",
                source,
            )
    dup = records[records.duplicated(list(key), keep=False)]
    if len(dup):
        first = dup.iloc[0]
        raise InputError(
            f"{len(dup)} records share (experiment, n, index, mode), e.g. ({first['experiment']}, "
            f"{first['n']}, {first['index']}, {first['mode']}): give each run's records once",
            source,
        )


def build_table(
    spec: Spec, key: str, records: pd.DataFrame, ns: Sequence[int], bootstrap: int, seed: int
) -> pd.DataFrame:
    """One table: index (row, quantity), columns ``ns`` and ``Avg.``."""
    mode = records[(records["mode"] == spec.mode) & (labelled(records) if spec.labelled else True)]
    failed = (mode["status"] == "error").to_numpy(dtype=bool)
    groups = {
        n: sums(g, n, spec.mode, bootstrap, seed, spec.features)
        for n, g in mode[~failed].groupby("n", sort=True)
        if n in ns
    }
    data: dict[tuple[str, str], list[float]] = {}
    for row in spec.rows:
        values = table_row(row, groups, ns)
        paper = spec.paper if spec.paper is not None else PAPER.get(key, {})
        values["paper"] = paper_row(paper.get(PAPER_ALIASES.get(row.label, row.label)), ns, spec.paper_ns)
        data.update({(row.label, q): values[q] for q in QUANTITIES})
    if failed.any():  # left out of every statistic above, and counted here
        per_n, present = mode[failed].groupby("n").size(), set(mode["n"])
        cells = [float(per_n.get(n, 0)) if n in present else np.nan for n in ns]
        nan = [np.nan] * (len(ns) + 1)
        data.update(
            {
                (ERROR_ROWS, "ours"): [*cells, _mean_defined(cells)],
                (ERROR_ROWS, "paper"): nan,
                (ERROR_ROWS, "ci_low"): nan,
                (ERROR_ROWS, "ci_high"): nan,
            }
        )
    index = pd.MultiIndex.from_tuples(list(data), names=["row", "quantity"])
    return pd.DataFrame(
        list(data.values()), index=index, columns=pd.Index([*ns, AVG], dtype=object, name="n")
    )


def build_tables(
    records: pd.DataFrame, n_values: Iterable[int] | None = None, bootstrap: int = 1000, seed: int = 0
) -> dict[str, pd.DataFrame]:
    """The tables of the task whose modes the records have (:mod:`ppp_jax.task`): for the pushing
    world Tables II-IV (:func:`build_paper_tables`), for the tabletop world Lee & Kim's Table 1.
    The records' row order does not matter."""
    task = tasks.of_modes(records["mode"].dropna()) if len(records) else tasks.get("ppp")
    return task.tables(records, bootstrap, seed, n_values)


def build_paper_tables(
    records: pd.DataFrame, n_values: Iterable[int] = range(3, 11), bootstrap: int = 1000, seed: int = 0
) -> dict[str, pd.DataFrame]:
    """Tables II (``table2``), III (``table3_graph``, ``table3_null``) and IV (``table4``), and ``beyond``
    when some graph-mode records have exact labels."""
    check_records(records)
    if bootstrap < 0 or seed < 0:
        raise ValueError(f"bootstrap and seed must be >= 0, got {bootstrap} and {seed}")
    ns = sorted(set(n_values))
    records = records.sort_values(KEY, kind="stable").reset_index(drop=True)
    has_labels = (labelled(records) & (records["mode"] == "graph") & records["n"].isin(ns)).any()
    return {
        key: build_table(spec, key, records, ns, bootstrap, seed)
        for key, spec in SPECS.items()
        if not spec.labelled or has_labels
    }


# ------------------------------------------------------------------------------------- rendering


def unit(label: str) -> str:
    """The unit of the row ``label`` in whichever task's tables have it ("" if none)."""
    for task in tasks.tasks().values():
        for spec in task.specs.values():
            for row in spec.rows:
                if row.label == label:
                    return row.unit
    return ""


def _number(x: float, unit: str) -> str:
    if unit == PERCENT:
        return f"{x:.0f}"
    if unit == CALLS:
        return f"{x:.1f}"
    if unit == SECONDS:
        return f"{x:.3g}"
    return f"{x:.0f}" if x == round(x) else f"{x:.1f}"


def cell(values: Mapping[str, float], unit: str) -> str:
    """``71% (paper 71%) [64, 78]``, leaving out what is NaN (``n/a`` when ours is)."""
    suffix = {PERCENT: "%", SECONDS: " s"}.get(unit, "")
    text = f"{_number(values['ours'], unit)}{suffix}" if np.isfinite(values["ours"]) else "n/a"
    if np.isfinite(values["paper"]):
        text += f" (paper {_number(values['paper'], unit)}{suffix})"
    if np.isfinite(values["ci_low"]) and np.isfinite(values["ci_high"]):
        text += f" [{_number(values['ci_low'], unit)}, {_number(values['ci_high'], unit)}]"
    return text


def render(table: pd.DataFrame, axis: str = "Number of movables") -> pd.DataFrame:
    """The table as text cells, one row per table row; ``axis`` names the columns."""
    labels = list(dict.fromkeys(table.index.get_level_values("row")))
    values = {(label, q): row for (label, q), row in zip(table.index, table.to_numpy(float), strict=True)}
    cells = []
    for label in labels:
        unit_ = unit(label)
        cells.append(
            [cell({q: values[(label, q)][j] for q in QUANTITIES}, unit_) for j in range(len(table.columns))]
        )
    return pd.DataFrame(cells, index=pd.Index(labels, name=axis), columns=table.columns)


LINEAR_ROW = "Percent of linear problems"


@dataclass(frozen=True)
class Slope:
    """The least-squares slope of a share (percentage points per movable) over the n columns, its
    standard error and 95% interval; ``how`` says where the error comes from."""

    slope: float
    se: float
    low: float
    high: float
    how: str


def fit_slope(ns: Sequence[int], shares: Sequence[float], counts: Sequence[float] | None = None) -> Slope:
    """The slope of ``shares`` (percent) against ``ns``: with ``counts`` (problems per n) its error
    is the sampling error of the shares (binomial, each n's problems independent; interval +-1.96
    SE); without, the residual error of the least-squares fit (interval from Student's t, n - 2
    degrees of freedom), the only one the paper's eight printed values allow."""
    from scipy import stats

    x, y = np.asarray(ns, float), np.asarray(shares, float)
    ok = np.isfinite(y)
    x, y = x[ok], y[ok]
    if len(x) < 3:
        return Slope(np.nan, np.nan, np.nan, np.nan, "too few columns")
    w = (x - x.mean()) / ((x - x.mean()) ** 2).sum()
    slope = float(w @ y)
    if counts is not None:
        m = np.asarray(counts, float)[ok]
        p = y / 100
        se = float(100 * np.sqrt((w**2 * p * (1 - p) / m).sum()))
        return Slope(slope, se, slope - 1.96 * se, slope + 1.96 * se, "sampling error of the shares")
    fit = stats.linregress(x, y)
    half = float(stats.t.ppf(0.975, len(x) - 2) * fit.stderr)
    return Slope(slope, float(fit.stderr), slope - half, slope + half, "residuals of the fit")


#: The paper's linear share per movable (Table II, n = 3..10): -1.40 points per movable, standard
#: error 1.39 (its residuals), 95% interval [-4.80, 1.99]: flat within its noise.
PAPER_SLOPE = fit_slope(PAPER_NS, PAPER["table2"][LINEAR_ROW][: len(PAPER_NS)])


def linear_slope(table: pd.DataFrame) -> Slope:
    """The slope of a Table II's linear share over its n columns (sampling error from its Problems row)."""
    columns = [c for c in table.columns if c != AVG]
    shares = table.loc[(LINEAR_ROW, "ours")][columns].to_numpy(float)
    counts = table.loc[(PROBLEMS.label, "ours")][columns].to_numpy(float)
    return fit_slope([int(c) for c in columns], shares, counts)


def slope_line(tables: Sequence[pd.DataFrame], labels: Sequence[str] | None = None) -> str:
    """The linear share's slope of each Table II beside the paper's, as one Markdown paragraph."""
    p = PAPER_SLOPE
    parts = []
    for i, table in enumerate(tables):
        s = linear_slope(table)
        name = f"{labels[i]}: " if labels else ""
        inside = "inside" if p.slope - p.se <= s.slope <= p.slope + p.se else "outside"
        parts.append(f"{name}{s.slope:+.2f} [{s.low:+.2f}, {s.high:+.2f}] ({inside} the paper's +-1 SE)")
    return (
        f"Slope of the linear share per movable (least squares over n, percentage points; ours with the "
        f"95% interval of its sampling error): {'; '.join(parts)}; the paper's {p.slope:+.2f}, standard "
        f"error {p.se:.2f} from its residuals (+-1 SE [{p.slope - p.se:+.2f}, {p.slope + p.se:+.2f}], 95% "
        f"[{p.low:+.2f}, {p.high:+.2f}]).\n"
    )


def table_markdown(key: str, table: pd.DataFrame) -> str:
    """One table as a Markdown section: title, note, table, (Table II) the linear share's slope, and
    its distance to the paper."""
    spec = tasks.spec(key)
    text = f"## {spec.title}\n\n{spec.note}\n\n{render(table, spec.axis).to_markdown()}\n"
    if key == "table2" and (LINEAR_ROW, "ours") in table.index:
        text += "\n" + slope_line([table])
    total, rows = distance(table)
    if rows:
        per_row = "; ".join(f"{label} {value:.1f}" for label, value in rows.items())
        text += f"\nDistance to the paper: {total:.1f} (mean |ours - paper| over its cells); per row: {per_row}.\n"
    return text


#: Rows left out of the distance to the paper: seconds on other hardware.
NO_DISTANCE = ("Total planning time (seconds)",)


def distance(table: pd.DataFrame) -> tuple[float, dict[str, float]]:
    """The mean absolute difference between ours and the paper's over the table's n columns (not Avg.)
    where both are defined, and the same per row (rows without a paper value left out; a row shown
    beside another row's paper values, :data:`PAPER_ALIASES`, only per row)."""
    columns = [c for c in table.columns if c != AVG]
    cells: list[float] = []
    rows: dict[str, float] = {}
    for label in dict.fromkeys(table.index.get_level_values("row")):
        if label in NO_DISTANCE:
            continue
        ours_, paper = (table.loc[(label, q)][columns].to_numpy(float) for q in ("ours", "paper"))
        diffs = np.abs(ours_ - paper)[np.isfinite(ours_) & np.isfinite(paper)]
        if diffs.size:
            rows[label] = float(diffs.mean())
            if label not in PAPER_ALIASES:  # another row's paper values: counted there
                cells += diffs.tolist()
    return (float(np.mean(cells)) if cells else np.nan), rows


def _plain(x: float, unit: str) -> str:
    suffix = {PERCENT: "%", SECONDS: " s"}.get(unit, "")
    return f"{_number(x, unit)}{suffix}" if np.isfinite(x) else "n/a"


def compare_markdown(key: str, tables: Sequence[pd.DataFrame], labels: Sequence[str]) -> str:
    """One table of several record sets side by side (cells ``a / b (paper p)``), then the distance of
    each set to the paper, in all and per row."""
    spec, first = tasks.spec(key), tables[0]
    names = list(dict.fromkeys(first.index.get_level_values("row")))
    cells = []
    for label in names:
        unit_ = unit(label)
        line = []
        for column in first.columns:
            values = [
                t.loc[(label, "ours")][column] if (label, "ours") in t.index else np.nan for t in tables
            ]
            text = " / ".join(_plain(v, unit_) for v in values)
            paper = first.loc[(label, "paper")][column]
            line.append(text + (f" (paper {_plain(paper, unit_)})" if np.isfinite(paper) else ""))
        cells.append(line)
    grid = pd.DataFrame(cells, index=pd.Index(names, name=f"{' / '.join(labels)}"), columns=first.columns)
    dists = [distance(t) for t in tables]
    rows = [r for r in names if any(r in d[1] for d in dists)]
    dist = pd.DataFrame(
        [[_plain(d[0], "") for d in dists]]
        + [[_plain(d[1].get(r, np.nan), "") for d in dists] for r in rows],
        index=pd.Index(["All cells", *rows], name="Distance to the paper"),
        columns=list(labels),
    )
    slope = (
        ("\n" + slope_line(tables, labels))
        if key == "table2" and all((LINEAR_ROW, "ours") in t.index for t in tables)
        else ""
    )
    return (
        f"## {spec.title}\n\n{spec.note}\n\n{grid.to_markdown()}\n{slope}\n"
        f"Distance to the paper (mean |ours - paper| over the cells with a paper value):\n\n"
        f"{dist.to_markdown()}\n"
    )


def compare_problems(first: pd.DataFrame, second: pd.DataFrame) -> pd.DataFrame:
    """Problem by problem, the records of two sets on the same problems (same n, index, mode and
    problem hash): per mode and n, how many both solved, only the first, only the second, neither."""
    key = ["n", "index", "mode"]
    cols = [*key, "problem_hash", "status"]
    both = first[cols].merge(second[cols], on=key, suffixes=("_a", "_b"))
    both = both[both["problem_hash_a"] == both["problem_hash_b"]]
    a, b = both["status_a"] == "solved", both["status_b"] == "solved"
    out = pd.DataFrame(
        {
            "mode": both["mode"],
            "n": both["n"],
            "problems": 1,
            "both solved": a & b,
            "first only": a & ~b,
            "second only": ~a & b,
            "neither": ~a & ~b,
        }
    )
    return out.groupby(["mode", "n"], sort=True).sum().astype(int)


def compare_report(
    sets: Sequence[Mapping[str, pd.DataFrame]], labels: Sequence[str], problems: pd.DataFrame | None = None
) -> str:
    """Every table of the first record set, with the other sets beside it, in one Markdown string;
    ``problems`` (:func:`compare_problems`) adds the per-problem comparison of two sets."""
    keys = [k for k in sets[0] if all(k in s for s in sets)]
    parts = [
        f"# PPP experiments: Tables II-IV, {' / '.join(labels)}\n",
        "Cells: " + " / ".join(labels) + " (paper); Avg.: the average over the n columns.\n",
        *(compare_markdown(k, [s[k] for s in sets], labels) for k in keys),
    ]
    if problems is not None:
        renamed = problems.rename(
            columns={"first only": f"{labels[0]} only", "second only": f"{labels[1]} only"}
        )
        parts.append(f"## Problem by problem: which set solved what\n\n{renamed.to_markdown()}\n")
    return "\n".join(parts)


def table_latex(key: str, table: pd.DataFrame) -> str:
    """One table as a LaTeX tabular with caption."""
    spec = tasks.spec(key)
    styler = render(table, spec.axis).rename_axis(index=None, columns=spec.axis).style
    styler = styler.format(escape="latex").format_index(escape="latex", axis=0)
    styler = styler.format_index(escape="latex", axis=1)
    return styler.to_latex(
        caption=spec.title, label=f"tab:{key}", hrules=True, column_format="l" + "r" * len(table.columns)
    )


def markdown_report(tables: Mapping[str, pd.DataFrame]) -> str:
    """Every table in one Markdown string."""
    owners = [t for t in tasks.tasks().values() if set(tables) <= set(t.specs)]
    title = owners[0].title if owners else "# Tables"
    errors = []
    if any(ERROR_ROWS in t.index.get_level_values("row") for t in tables.values()):
        errors.append(
            f"**Some records are errors**: each table leaves them out and counts them in its last "
            f"row ({ERROR_ROWS!r}); the records' `reason` column says why.\n"
        )
    return "\n".join(
        [f"{title}\n", f"{LEGEND}\n", *errors, *(table_markdown(key, table) for key, table in tables.items())]
    )


def write_tables(
    tables: Mapping[str, pd.DataFrame], out_dir: str | os.PathLike, formats: Sequence[str] = FORMATS
) -> list[Path]:
    """Write ``KEY.md`` / ``KEY.csv`` (raw numbers) / ``KEY.tex`` per table into ``out_dir``."""
    writers: dict[str, Callable[[str, pd.DataFrame], str]] = {
        "md": table_markdown,
        "csv": lambda _key, table: table.to_csv(lineterminator="\n"),
        "tex": table_latex,
    }
    out = make_dir(out_dir)
    written = []
    for key, table in tables.items():
        for fmt in formats:
            write_text(out / f"{key}.{fmt}", writers[fmt](key, table))
            written.append(out / f"{key}.{fmt}")
    return written


# ------------------------------------------------------------------------------------- command


def load_records(paths: Sequence[str], key: Sequence[str] = KEY) -> pd.DataFrame:
    """The records under ``paths`` (Parquet files or directories), each checked (``key`` unique); InputError
    if bad or none."""
    import pyarrow

    frames = []
    for path in paths:
        if not Path(path).exists():
            raise InputError("no such file or directory", path)
        try:
            frame = rec.read([path])
        except KeyError as err:  # records.read sorts by the key columns
            raise InputError(f"the records lack the column {err.args[0]}", path) from None
        except (OSError, ValueError, TypeError, pyarrow.ArrowException) as err:
            raise InputError(f"cannot read the records: {err}", path) from None
        check_records(
            frame, path, tasks.of_modes(frame["mode"].dropna(), path).required if len(frame) else (), key
        )
        frames.append(frame)
    records = pd.concat(frames, ignore_index=True) if frames else rec.empty(tasks.all_columns())
    if records.empty:
        raise InputError("no records found", ", ".join(paths) or "RECORDS")
    return records


def _formats(text: str) -> list[str]:
    formats = [f.strip() for f in text.split(",") if f.strip()]
    bad = [f for f in formats if f not in FORMATS]
    if bad or not formats:
        raise InputError(
            f"unknown format {', '.join(bad) or repr(text)} (expected a comma list of {', '.join(FORMATS)})",
            "--format",
        )
    return list(dict.fromkeys(formats))


def cmd_tables(args: argparse.Namespace) -> int:
    """``ppp-jax tables``: print the Markdown report; with ``--out`` write the tables (and plots)."""
    formats = _formats(args.format)
    for name, value in (("--bootstrap", args.bootstrap), ("--seed", args.seed)):
        if value < 0:
            raise InputError(f"must be >= 0, got {value}", name)
    if args.plots and not args.out:
        raise InputError("needs --out DIR", "--plots")
    if args.sensitivity and (args.compare or args.plots):
        raise InputError(
            "prints one table of every reading under RECORDS: no --compare or --plots", "--sensitivity"
        )
    records = load_records(args.records, [*KEY, "config_hash"] if args.sensitivity else KEY)
    other = load_records(args.compare) if args.compare else None
    labels = _labels(args.labels, 2 if other is not None else 1)
    out = make_dir(args.out) if args.out else None
    count = len(records) + (len(other) if other is not None else 0)  # every refusal above: now the work
    print(
        f"ppp-jax: {count:,} records; building the tables ({args.bootstrap} bootstrap replicates a cell)...",
        file=sys.stderr,
        flush=True,
    )
    if args.sensitivity:  # several readings' records (experiment=paper_sensitivity)
        from .sensitivity import sensitivity_markdown, sensitivity_table

        text = sensitivity_markdown(
            sensitivity_table(records[records["status"] != "error"], args.bootstrap, args.seed)
        )
        print(text, end="")
        if out:
            write_text(out / "sensitivity.md", text)
            print(f"wrote {out / 'sensitivity.md'}", file=sys.stderr)
        return 0
    task = tasks.of_modes(records["mode"].dropna())
    tables = task.tables(records, args.bootstrap, args.seed)
    if other is not None:
        second = tasks.of_modes(other["mode"].dropna()).tables(other, args.bootstrap, args.seed)
        report = compare_report([tables, second], labels, compare_problems(records, other))
        print(report, end="")
    else:
        print(markdown_report(tables), end="")
    if out:
        written = write_tables(tables, out, formats)
        if other is not None:
            written += write_tables(second, out / labels[1], formats)
            write_text(out / "compare.md", report)
            written.append(out / "compare.md")
        if args.plots:
            from .plots import write_figures

            written += write_figures(task.figures(tables), out)
        for path in written:
            print(f"wrote {path}", file=sys.stderr)
    return 0


def add_tables_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``tables`` on the ``ppp-jax`` sub-command parsers."""
    help_ = "Tables II-IV of the paper from experiment records, beside the paper's numbers"
    p = subparsers.add_parser("tables", help=help_, description=help_)
    p.set_defaults(func=cmd_tables)
    p.add_argument("records", nargs="+", metavar="RECORDS", help="records: Parquet files or directories")
    p.add_argument("--out", help="write the tables into this directory")
    p.add_argument(
        "--format", default=",".join(FORMATS), help="formats written with --out (default md,csv,tex)"
    )
    p.add_argument("--plots", action="store_true", help="also write the plots (PNG) into --out")
    p.add_argument(
        "--bootstrap", type=int, default=1000, help="bootstrap replicates per cell (default 1000; 0: none)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the bootstrap (default 0)")
    p.add_argument(
        "--compare",
        nargs="+",
        metavar="RECORDS",
        help="a second record set, shown beside the first (cells: first / second (paper))",
    )
    p.add_argument(
        "--sensitivity",
        action="store_true",
        help="RECORDS hold several readings of eps and Select() (experiment=paper_sensitivity): "
        "print Table II's success per reading (writes sensitivity.md with --out)",
    )
    p.add_argument(
        "--labels", default=None, help="names of the record sets, comma-separated (default: first,second)"
    )
    return p


def _labels(text: str | None, count: int) -> list[str]:
    """The record sets' names from ``--labels`` (``first,second`` by default)."""
    labels = [x.strip() for x in (text or "first,second").split(",")][:count] if count > 1 else ["first"]
    if len(labels) != count or not all(labels) or len(set(labels)) != count or any("/" in x for x in labels):
        raise InputError(
            f"expected {count} distinct names without '/', comma-separated, got {text!r}", "--labels"
        )
    return labels
