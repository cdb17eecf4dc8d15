"""``ppp-jax tables``: the tables of experiment records, beside the paper's numbers.

Reads records (Parquet files or folders), asks the task whose modes they have for its tables
(:mod:`ppp_jax.task`) and prints them as Markdown; ``--out`` writes them (Markdown, CSV, LaTeX) and
``--plots`` the task's figures, ``--compare`` shows a second record set beside the first, and
``--sensitivity`` prints the task's table of several readings (:meth:`ppp_jax.task.Task.readings`).
"""

from __future__ import annotations

import argparse
import sys

from . import task as tasks
from .errors import InputError
from .files import make_dir
from .files import write_text_atomic as write_text
from .tables import (
    BOOTSTRAP,
    FORMATS,
    KEY,
    compare_problems,
    compare_report,
    load_records,
    markdown_report,
    readings,
    write_tables,
)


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
    task = tasks.of_modes(records["mode"].dropna())
    if args.sensitivity:  # several readings' records (experiment=paper_sensitivity)
        text = readings(task, records, args.bootstrap, args.seed, "--sensitivity")
        print(text, end="")
        if out:
            write_text(out / "sensitivity.md", text)
            print(f"wrote {out / 'sensitivity.md'}", file=sys.stderr)
        return 0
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
        "--bootstrap",
        type=int,
        default=BOOTSTRAP,
        help=f"bootstrap replicates per cell (default {BOOTSTRAP}; 0: none)",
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
