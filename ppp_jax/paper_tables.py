"""Tables II-IV of Ben-Shahar & Rivlin (and one beyond the paper): the pushing world's tables.

The paper's numbers (:data:`PAPER`, read off the OCR text), the rows of each table (:data:`SPECS`,
specifications for the engine of :mod:`ppp_jax.tables`, each carrying its paper values), the
per-problem series they sum (:func:`features`), :func:`build_paper_tables`, and the slope of Table
II's linear share beside the paper's (:func:`slope_line`, shown under Table II). The conventions
where the paper is silent are in docs/sweeps.md, "Conventions where the paper is silent".
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from .tables import (
    AVG,
    BOOTSTRAP,
    CALLS,
    KEY,
    PERCENT,
    SECONDS,
    Row,
    Spec,
    Totals,
    build_table,
    check_records,
    count,
    flag,
    mean,
    optional,
    percent,
)
from .vocab import FAILURES, PAPER_NS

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

LINEAR_ROW = "Percent of linear problems"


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
    kernel = optional(group, "kernel_s", np.nan)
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
        "branches": optional(group, "branches", np.nan),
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


#: Rows left out of the distance to the paper: seconds on other hardware.
NO_DISTANCE = ("Total planning time (seconds)",)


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


def _spec(mode: str, title: str, note: str, rows: tuple[Row, ...], labelled: bool = False) -> Spec:
    """A table of this world: its rows over :func:`features`, the paper's columns and row aliases."""
    return Spec(
        mode,
        title,
        note,
        rows,
        features,
        labelled,
        PAPER_NS,
        paper_aliases=PAPER_ALIASES,
        no_distance=NO_DISTANCE,
    )


def _slope_after(tables: Sequence[pd.DataFrame], labels: Sequence[str] | None) -> str:
    """Under Table II: the linear share's slope beside the paper's (when every table has the row)."""
    return slope_line(tables, labels) if all((LINEAR_ROW, "ours") in t.index for t in tables) else ""


SPECS: dict[str, Spec] = {
    "table2": _spec(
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
    "table3_graph": _spec(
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
    "table3_null": _spec(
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
    "table4": _spec(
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
    "beyond": _spec(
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
SPECS = {
    key: replace(spec, paper=PAPER.get(key, {}), after=_slope_after if key == "table2" else None)
    for key, spec in SPECS.items()
}


def build_paper_tables(
    records: pd.DataFrame, n_values: Iterable[int] = PAPER_NS, bootstrap: int = BOOTSTRAP, seed: int = 0
) -> dict[str, pd.DataFrame]:
    """Tables II (``table2``), III (``table3_graph``, ``table3_null``) and IV (``table4``), and ``beyond``
    when some graph-mode records have exact labels."""
    check_records(records, required=REQUIRED)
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
