"""The table engine: tables of experiment records beside a paper's numbers, for any world.

A world describes each of its tables with a :class:`Spec` (the mode its records come from, its rows,
the per-problem series the rows sum, the paper's values); ``build_table`` gives one DataFrame per
table (rows by quantity: ours, the paper's, the bootstrap interval; columns n and ``"Avg."``);
``render``, ``write_tables`` and ``markdown_report`` turn them into text, Markdown, CSV and LaTeX.
``build_tables(records)`` asks the task whose modes the records have (:mod:`ppp_jax.task`): Tables
II-IV are :mod:`ppp_jax.paper_tables`, Lee & Kim's Table 1 :mod:`ppp_jax.tabletop.task`; the
``ppp-jax tables`` command is :mod:`ppp_jax.tables_command`. No Hydra, no world: records in, tables
out. The conventions where a paper is silent (which records a cell reads, the bootstrap, error rows,
the distance to the paper) are in docs/sweeps.md, "Conventions where the paper is silent".
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from . import records as rec
from . import task as tasks
from .errors import InputError
from .files import make_dir
from .files import write_text_atomic as write_text
from .vocab import BOOTSTRAP, STATUSES

#: The name of the average column.
AVG = "Avg."
QUANTITIES = ("ours", "paper", "ci_low", "ci_high")
FORMATS = ("md", "csv", "tex")
PERCENT, CALLS, SECONDS, COUNT = "%", "calls", "s", "count"
KEY = ["experiment", "n", "index", "mode"]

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
    title, a note and its rows; ``features`` gives the per-problem series its rows sum, ``paper`` the
    paper's values by row label for the columns ``paper_ns`` (a 9th value beyond them: the paper's
    printed average) and ``axis`` the name of the columns. The engine reads paper numbers from here
    only."""

    mode: str
    title: str
    note: str
    rows: tuple[Row, ...]
    features: Callable[[pd.DataFrame, int], dict[str, np.ndarray]]
    labelled: bool = False
    paper_ns: tuple[int, ...] = ()
    axis: str = "Number of movables"
    paper: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    #: rows of ours shown beside another row's paper values (row label -> the paper's label); their
    #: distance to the paper counts per row only
    paper_aliases: Mapping[str, str] = field(default_factory=dict)
    #: rows left out of the distance to the paper (seconds on other hardware)
    no_distance: tuple[str, ...] = ()
    #: a Markdown paragraph under the table (one table, or several record sets' with their labels);
    #: "" for none
    after: Callable[[Sequence[pd.DataFrame], Sequence[str] | None], str] | None = None


def percent(label: str, num: str, den: str = "one") -> Row:
    """The share of the ``den`` problems that are ``num`` problems, in percent."""
    return Row(label, PERCENT, lambda t: 100 * t[num] / t[den])


def mean(label: str, num: str, unit: str) -> Row:
    """The mean of ``num`` over the problems."""
    return Row(label, unit, lambda t: t[num] / t["one"])


def count(label: str, num: str) -> Row:
    """How many problems are ``num`` problems (no interval)."""
    return Row(label, COUNT, lambda t: t[num])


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


def optional(group: pd.DataFrame, column: str, missing: float) -> np.ndarray:
    """A numeric column added after the first records (issue 10) as floats; ``missing`` where absent or NA."""
    if column not in group.columns:
        return np.full(len(group), missing)
    return pd.to_numeric(group[column], errors="coerce").astype(float).fillna(missing).to_numpy()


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
    featurize: Callable[[pd.DataFrame, int], dict[str, np.ndarray]],
) -> Sums:
    """Feature sums of ``group`` (its series by ``featurize``), with ``bootstrap`` multinomial
    resamplings of its problems."""
    f = featurize(group, n)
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


def paper_row(values: tuple[float, ...] | None, ns: Sequence[int], paper_ns: Sequence[int]) -> list[float]:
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
    required: Sequence[str] = (),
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
    labelled = records["exact_solvable"].notna() & records["exact_linear"].notna() if spec.labelled else True
    mode = records[(records["mode"] == spec.mode) & labelled]
    failed = (mode["status"] == "error").to_numpy(dtype=bool)
    groups = {
        n: sums(g, n, spec.mode, bootstrap, seed, spec.features)
        for n, g in mode[~failed].groupby("n", sort=True)
        if n in ns
    }
    data: dict[tuple[str, str], list[float]] = {}
    for row in spec.rows:
        values = table_row(row, groups, ns)
        values["paper"] = paper_row(
            spec.paper.get(spec.paper_aliases.get(row.label, row.label)), ns, spec.paper_ns
        )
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
    records: pd.DataFrame, n_values: Iterable[int] | None = None, bootstrap: int = BOOTSTRAP, seed: int = 0
) -> dict[str, pd.DataFrame]:
    """The tables of the task whose modes the records have (:mod:`ppp_jax.task`): for the pushing
    world Tables II-IV (:func:`ppp_jax.paper_tables.build_paper_tables`), for the tabletop world Lee
    & Kim's Table 1. The records' row order does not matter."""
    task = tasks.of_modes(records["mode"].dropna()) if len(records) else tasks.get(tasks.DEFAULT_KIND)
    return task.tables(records, bootstrap, seed, n_values)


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


def table_markdown(key: str, table: pd.DataFrame) -> str:
    """One table as a Markdown section: title, note, table, the spec's paragraph (Table II: the linear
    share's slope), and its distance to the paper."""
    spec = tasks.spec(key)
    text = f"## {spec.title}\n\n{spec.note}\n\n{render(table, spec.axis).to_markdown()}\n"
    after = spec.after([table], None) if spec.after is not None else ""
    if after:
        text += "\n" + after
    total, rows = distance(table, spec)
    if rows:
        per_row = "; ".join(f"{label} {value:.1f}" for label, value in rows.items())
        text += f"\nDistance to the paper: {total:.1f} (mean |ours - paper| over its cells); per row: {per_row}.\n"
    return text


def distance(table: pd.DataFrame, spec: Spec | None = None) -> tuple[float, dict[str, float]]:
    """The mean absolute difference between ours and the paper's over the table's n columns (not Avg.)
    where both are defined, and the same per row (rows without a paper value and the spec's
    ``no_distance`` left out; a row shown beside another row's paper values, the spec's
    ``paper_aliases``, only per row)."""
    skip, aliases = (spec.no_distance, spec.paper_aliases) if spec is not None else ((), {})
    columns = [c for c in table.columns if c != AVG]
    cells: list[float] = []
    rows: dict[str, float] = {}
    for label in dict.fromkeys(table.index.get_level_values("row")):
        if label in skip:
            continue
        ours_, paper = (table.loc[(label, q)][columns].to_numpy(float) for q in ("ours", "paper"))
        diffs = np.abs(ours_ - paper)[np.isfinite(ours_) & np.isfinite(paper)]
        if diffs.size:
            rows[label] = float(diffs.mean())
            if label not in aliases:  # another row's paper values: counted there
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
    dists = [distance(t, spec) for t in tables]
    rows = [r for r in names if any(r in d[1] for d in dists)]
    dist = pd.DataFrame(
        [[_plain(d[0], "") for d in dists]]
        + [[_plain(d[1].get(r, np.nan), "") for d in dists] for r in rows],
        index=pd.Index(["All cells", *rows], name="Distance to the paper"),
        columns=list(labels),
    )
    after = spec.after(tables, labels) if spec.after is not None else ""
    return (
        f"## {spec.title}\n\n{spec.note}\n\n{grid.to_markdown()}\n{chr(10) + after if after else ''}\n"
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
        f"{_title(sets[0])}, {' / '.join(labels)}\n",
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


def _title(tables: Mapping[str, pd.DataFrame]) -> str:
    """The report heading of the task whose specs the tables are."""
    owners = [t for t in tasks.tasks().values() if set(tables) <= set(t.specs)]
    return owners[0].title if owners else "# Tables"


def markdown_report(tables: Mapping[str, pd.DataFrame]) -> str:
    """Every table in one Markdown string."""
    errors = []
    if any(ERROR_ROWS in t.index.get_level_values("row") for t in tables.values()):
        errors.append(
            f"**Some records are errors**: each table leaves them out and counts them in its last "
            f"row ({ERROR_ROWS!r}); the records' `reason` column says why.\n"
        )
    return "\n".join(
        [
            f"{_title(tables)}\n",
            f"{LEGEND}\n",
            *errors,
            *(table_markdown(key, table) for key, table in tables.items()),
        ]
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


def readings(task: tasks.Task, records: pd.DataFrame, bootstrap: int, seed: int, source: str) -> str:
    """The task's Markdown table of the readings in ``records``; InputError naming ``source`` when its
    world has none."""
    table = getattr(task, "readings", None)
    if table is None:
        raise InputError(f"the {task.kind} world has no table of readings", source)
    return table(records, bootstrap, seed)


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
