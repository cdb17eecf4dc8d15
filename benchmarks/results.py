"""docs/results.md's tables regenerated from today's code, and a check of the committed ones (issue 24).

    python benchmarks/results.py [--run] [--records results] [--doc docs/results.md] [--bootstrap 1000]
    python benchmarks/results.py --check [--records DIR] [--blocks NAME,...]
    python benchmarks/results.py --check --blocks tables-2-3,rows,problems   # only the sweeps these read

Every table of docs/results.md that records make stands between ``<!-- results.py: NAME -->`` and
``<!-- /results.py: NAME -->`` (:data:`BLOCKS`). Without ``--check`` the script builds each block
from the records under ``--records`` (one folder per run of :data:`RUNS`, as the sweeps write them)
and writes it into the doc; ``--run`` first runs those sweeps (``python experiments/sweep.py ...``;
each resumes what is already there, so a second ``--run`` only rebuilds). ``--check`` runs the
deterministic sweeps afresh into a temporary folder (or reads ``--records``), builds the checked
blocks (all but Table IV's, whose times are the machine's) and lists every cell that differs from
the committed doc, and every Table II/III row outside the tolerance of :func:`rows_block` with no
cause written (:data:`CAUSES`); exit code 1 if there is any. A fresh check runs about 1,000
problems in each of paper mode, improved mode and calibrated mode, 9 readings of the sensitivity
experiment and both Lee & Kim protocols: over an hour on a loaded 2-core machine (docs/results.md);
``--blocks`` runs only the sweeps the named blocks read (:func:`runs_of`).
"""

from __future__ import annotations

import argparse
import re
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
SWEEP = ROOT / "experiments" / "sweep.py"

#: The record sets docs/results.md is made of: folder name -> the sweep's arguments (the records
#: folder is added as out_dir). Table IV's JAX runs make the same records as the numba ones but
#: their times, so the check leaves them out (``timing``).
RUNS: dict[str, dict] = {
    "paper_tables": {"args": ["experiment=paper_tables"]},
    "paper_tables_improved": {"args": ["experiment=paper_tables_improved"]},
    "paper_tables_calibrated": {"args": ["experiment=paper_tables_calibrated"]},
    "paper_sensitivity": {"args": ["experiment=paper_sensitivity"], "sensitivity": True},
    "lee_kim_table1": {"args": ["experiment=lee_kim_table1"]},
    "lee_kim_table1_scene": {"args": ["experiment=lee_kim_table1_scene"]},
    # the upper bracket: blind sampled grasps (slow: a median of about 40 s a run), 3 runs a size
    "lee_kim_table1_scene_sampled": {
        "args": [
            "experiment=lee_kim_table1_scene",
            "experiment.modes=[srivastava_sampled]",
            "experiment.problems_per_n=3",
        ]
    },
    "paper_tables_jax": {"args": ["experiment=paper_tables", "backend=jax"], "timing": True},
    "paper_tables_improved_jax": {
        "args": ["experiment=paper_tables_improved", "backend=jax"],
        "timing": True,
    },
}

LABELS = ("paper-mode", "improved", "calibrated")
PAPER_SETS = ("paper_tables", "paper_tables_improved", "paper_tables_calibrated")
#: Tolerances of the row check (Must-show of issue 24): a share within this many points of the
#: paper's average, a count within this factor of it.
POINTS, FACTOR = 5.0, 1.5

#: Why a Table II or III row stays outside the tolerance in both paper mode and calibrated mode:
#: (table key, row) -> the cause, measured where the text says (docs/results.md explains each).
CAUSES: dict[tuple[str, str], str] = {
    (
        "table2",
        "Planning success rate - sequential problems",
    ): "dead starts, eps and Select()'s tie-break (the sensitivity table): eps 6 with the best of ties reaches "
    "68.6% of all sequential problems and 75.1% of those not proven unsolvable (paper mode's problems); "
    "calibrated mode 76.1% of those not proven unsolvable",
    (
        "table3_null",
        "More than n^2 Plan() backtracks",
    ): "the paper's null-graph search ran on to its n^3 limit where ours is exhausted below it (next row): "
    "those problems land in the 1-n and n-n^2 rows here (13.0% and 11.5% against 7.2% and 5.2%)",
    (
        "table3_null",
        "Problems that reached resource limit",
    ): "our null-graph search is exhausted below the limit on 7-21% of the problems per n (paper mode); the "
    "paper's reached the limit already at n = 3 (4% at 27 Plan() calls), so its Plan() branched more per "
    "node than the literal contact loop",
}


# ---------------------------------------------------------------------------------- the doc

BEGIN, END = "<!-- results.py: {} -->", "<!-- /results.py: {} -->"
_BLOCK = re.compile(
    r"<!-- results\.py: (?P<name>[\w-]+) -->\n(?P<body>.*?)<!-- /results\.py: (?P=name) -->", re.DOTALL
)


def blocks(doc: str) -> dict[str, str]:
    """The generated blocks of ``doc``: name -> its text (between the markers)."""
    return {m["name"]: m["body"] for m in _BLOCK.finditer(doc)}


def replace_blocks(doc: str, new: Mapping[str, str]) -> str:
    """``doc`` with each block named in ``new`` replaced (the others kept)."""
    return _BLOCK.sub(
        lambda m: (
            (BEGIN.format(m["name"]) + "\n" + new[m["name"]] + END.format(m["name"]))
            if m["name"] in new
            else m[0]
        ),
        doc,
    )


def markdown_cells(text: str) -> dict[tuple[str, str], str]:
    """Every cell of every Markdown table in ``text``: (row, column header) -> cell. A row is named
    by its first cell, or by as many leading cells as make it unique in its table (joined by " / ":
    a table whose first column repeats, one row per size and method); a later table's rows are
    suffixed by the table's number."""
    cells: dict[tuple[str, str], str] = {}
    for count, (header, rows) in enumerate(_tables(text), start=1):
        width = next(
            (k for k in range(1, len(header) + 1) if len({tuple(r[:k]) for r in rows}) == len(rows)),
            len(header),
        )
        for parts in rows:
            name = " / ".join(parts[:width])
            row = name if count == 1 else f"{name} #{count}"
            for head, value in zip(header[width:], parts[width:], strict=False):
                cells[(row, head)] = value
    return cells


def _tables(text: str) -> list[tuple[list[str], list[list[str]]]]:
    """The Markdown tables of ``text``: (header cells, body rows' cells) each."""
    tables: list[tuple[list[str], list[list[str]]]] = []
    inside = False
    for line in text.splitlines():
        if not line.startswith("|"):
            inside = False
            continue
        parts = [c.strip() for c in line.strip().strip("|").split("|")]
        if not inside:
            tables.append((parts, []))
            inside = True
        elif not set("".join(parts)) <= set(":- "):
            tables[-1][1].append(parts)
    return tables


def differing_cells(
    committed: Mapping[str, str], fresh: Mapping[str, str]
) -> list[tuple[str, str, str, str, str]]:
    """``(block, row, column, committed, fresh)`` for every cell of ``committed``'s blocks that
    ``fresh`` gives otherwise (or lacks); a block missing from ``fresh`` is one entry."""
    out = []
    for name, text in committed.items():
        if name not in fresh:
            out.append((name, "", "", "(block)", "(missing)"))
            continue
        old, new = markdown_cells(text), markdown_cells(fresh[name])
        for key in old:
            if old[key] != new.get(key):
                out.append((name, key[0], key[1], old[key], new.get(key, "(missing)")))
        for key in new.keys() - old.keys():
            out.append((name, key[0], key[1], "(missing)", new[key]))
    return out


# ------------------------------------------------------------------------------- the blocks


def _read(root: Path, name: str) -> pd.DataFrame | None:
    from ppp_jax import records

    path = root / name
    if not path.exists():
        return None
    df = records.read([path])
    return df if len(df) else None


def _pushing(root: Path, name: str, bootstrap: int) -> dict[str, pd.DataFrame] | None:
    from ppp_jax.tables import build_tables

    df = _read(root, name)
    return build_tables(df, bootstrap=bootstrap) if df is not None else None


def _backend(root: Path, name: str) -> str:
    df = _read(root, name)
    return ", ".join(sorted(set(df["backend"].dropna()))) if df is not None else "?"


def compare_block(root: Path, keys: Sequence[str], sets: Sequence[str], labels: Sequence[str]) -> str:
    """Tables ``keys`` of the record sets ``sets`` side by side (the first set's problems compared
    with the second's, problem by problem, when ``keys`` hold Table II)."""
    from ppp_jax.tables import compare_markdown

    built = [_pushing(root, s, 0) for s in sets]
    present = [(b, label) for b, label in zip(built, labels, strict=True) if b is not None]
    if not present:
        return "(no records)\n"
    parts = [
        compare_markdown(k, [b[k] for b, _ in present], [label for _, label in present])
        for k in keys
        if all(k in b for b, _ in present)
    ]
    return "\n".join(p.replace("## ", "### ", 1) for p in parts)


def problems_block(root: Path) -> str:
    from ppp_jax.tables import compare_problems

    first, second = _read(root, "paper_tables"), _read(root, "paper_tables_improved")
    if first is None or second is None:
        return "(no records)\n"
    table = compare_problems(first, second).rename(
        columns={"first only": "paper-mode only", "second only": "improved only"}
    )
    return table.to_markdown() + "\n"


def table4_block(root: Path) -> str:
    """Table IV per backend: paper mode / improved mode on the numba records, then on the JAX ones."""
    out = []
    for sets in (
        ("paper_tables", "paper_tables_improved"),
        ("paper_tables_jax", "paper_tables_improved_jax"),
    ):
        if _read(root, sets[0]) is None:
            continue
        text = compare_block(root, ["table4"], sets, LABELS[:2])
        out.append(
            text.replace(
                "### Table IV: time performance",
                f"### Table IV: time performance, {_backend(root, sets[0])} backend",
                1,
            )
        )
    return "\n".join(out) if out else "(no records)\n"


def rows_block(root: Path) -> str:
    """Per Table II and III row with a paper value: paper mode's and calibrated mode's Avg. beside
    the paper's, and whether either is within :data:`POINTS` points (shares) or a factor
    :data:`FACTOR` (counts) of it; else the cause written in :data:`CAUSES`."""
    rows = rows_check(root)
    if rows is None:
        return "(no records)\n"
    return rows.to_markdown(index=False) + "\n"


def rows_check(root: Path) -> pd.DataFrame | None:
    from ppp_jax.paper_tables import SPECS
    from ppp_jax.tables import AVG, PERCENT, unit

    paper, calibrated = _pushing(root, "paper_tables", 0), _pushing(root, "paper_tables_calibrated", 0)
    if paper is None:
        return None
    out = []
    for key in ("table2", "table3_graph", "table3_null"):
        for row in SPECS[key].rows:
            target = float(paper[key].loc[(row.label, "paper")][AVG])
            if not np.isfinite(target):
                continue
            values = {"paper mode": float(paper[key].loc[(row.label, "ours")][AVG])}
            if calibrated is not None:
                values["calibrated"] = float(calibrated[key].loc[(row.label, "ours")][AVG])
            share = unit(row.label) == PERCENT
            ok = {
                name: (abs(v - target) <= POINTS) if share else (target / FACTOR <= v <= target * FACTOR)
                for name, v in values.items()
                if np.isfinite(v)
            }
            within = [name for name, good in ok.items() if good]
            verdict = (
                ("within: " + ", ".join(within))
                if within
                else f"outside: {CAUSES.get((key, row.label), 'NO CAUSE WRITTEN')}"
            )
            fmt = (lambda v: f"{v:.1f}%") if share else (lambda v: f"{v:.1f}")
            out.append(
                {
                    "table": {"table2": "II", "table3_graph": "III, graphs", "table3_null": "III, null"}[key],
                    "row": row.label,
                    "paper": fmt(target),
                    **{name: fmt(v) for name, v in values.items()},
                    "tolerance": f"+-{POINTS:g} points" if share else f"x{FACTOR:g}",
                    "verdict": verdict,
                }
            )
    return pd.DataFrame(out)


def sensitivity_block(root: Path, bootstrap: int) -> str:
    from ppp_jax.sensitivity import sensitivity_markdown, sensitivity_table

    df = _read(root, "paper_sensitivity")
    if df is None:
        return "(no records)\n"
    text = sensitivity_markdown(sensitivity_table(df[df["status"] != "error"], bootstrap))
    return text.split("\n", 2)[2]  # the doc has its own heading


def lee_kim_block(root: Path, names: Sequence[str], bootstrap: int) -> str:
    """Table 1 from the records of ``names``: one row per size and method (the baseline, ours, the
    upper bracket when present) with its runs, and its clearances, duplicates, distinct objects and
    new obstacles, ``mean [95% bootstrap interval]``, each beside the paper's value where it gives one
    (not for the upper bracket, which is no method of the paper)."""
    from ppp_jax.tabletop.task import build_table1

    frames = [df for df in (_read(root, name) for name in names) if df is not None]
    if not frames:
        return "(no records)\n"
    df = pd.concat(frames, ignore_index=True)
    built = build_table1(df[df["status"] != "error"], bootstrap)
    methods = [
        (k, m)
        for k, m in (
            ("table1_srivastava", "Srivastava (baseline)"),
            ("table1_clearance", "ours"),
            ("table1_srivastava_sampled", "sampled (upper bracket)"),
        )
        if k in built
    ]
    rows = []
    for n in [c for c in built[methods[0][0]].columns if c != "Avg."]:
        for key, method in methods:
            t = built[key]
            line: dict[str, str] = {
                "Objects": str(n),
                "method": method,
                "runs": f"{t.loc[('Scenes', 'ours')][n]:.0f}",
            }
            for label, short in (
                ("Average clearances", "clearances"),
                ("Average duplicated clearances", "duplicated"),
                ("Average distinct objects moved", "distinct"),
                ("Average new obstacles created", "new obstacles"),
            ):
                ours, lo, hi, pap = (
                    float(t.loc[(label, q)][n]) for q in ("ours", "ci_low", "ci_high", "paper")
                )
                line[short] = f"{ours:.1f} [{lo:.1f}, {hi:.1f}]" if np.isfinite(lo) else f"{ours:.1f}"
                if short != "new obstacles":  # the paper has no such row
                    shown = np.isfinite(pap) and key != "table1_srivastava_sampled"
                    line[f"{short}: paper"] = f"{pap:g}" if shown else ""
            rows.append(line)
    return pd.DataFrame(rows).to_markdown(index=False) + "\n"


#: The generated blocks of docs/results.md: name -> (builder of (records root, bootstrap), checked,
#: the runs of :data:`RUNS` it reads: a check of some blocks runs only theirs).
BLOCKS: dict[str, tuple[Callable[[Path, int], str], bool, tuple[str, ...]]] = {
    "tables-2-3": (
        lambda root, b: compare_block(root, ["table2", "table3_graph", "table3_null"], PAPER_SETS, LABELS),
        True,
        PAPER_SETS,
    ),
    "rows": (lambda root, b: rows_block(root), True, ("paper_tables", "paper_tables_calibrated")),
    "problems": (lambda root, b: problems_block(root), True, ("paper_tables", "paper_tables_improved")),
    "table4": (
        lambda root, b: table4_block(root),
        False,
        ("paper_tables", "paper_tables_improved", "paper_tables_jax", "paper_tables_improved_jax"),
    ),
    "sensitivity": (sensitivity_block, True, ("paper_sensitivity",)),
    "lee-kim-random": (lambda root, b: lee_kim_block(root, ["lee_kim_table1"], b), True, ("lee_kim_table1",)),
    "lee-kim-scene": (
        lambda root, b: lee_kim_block(root, ["lee_kim_table1_scene", "lee_kim_table1_scene_sampled"], b),
        True,
        ("lee_kim_table1_scene", "lee_kim_table1_scene_sampled"),
    ),
}


def runs_of(names: Sequence[str]) -> list[str]:
    """The runs of :data:`RUNS` that the blocks ``names`` read, in RUNS' order."""
    wanted = {run for name in names for run in BLOCKS[name][2]}
    return [run for run in RUNS if run in wanted]


# --------------------------------------------------------------------------------- the runs


def run_sweeps(root: Path, names: Sequence[str], extra: Sequence[str] = ()) -> None:
    """Run the sweeps of :data:`RUNS` ``names`` into ``root/<name>`` (each resumes what is there)."""
    for name in names:
        run = RUNS[name]
        out = root / name
        where = (
            [f"out_dir={out}/${{planner.select}}-eps${{planner.eps}}", f"tables.sensitivity={out}"]
            if run.get("sensitivity")
            else [f"out_dir={out}"]
        )
        command = [
            sys.executable,
            str(SWEEP),
            *run["args"],
            *where,
            "progress=false",
            "tables.print=false",
            *extra,
        ]
        t0, cpu0 = time.perf_counter(), _children_cpu()
        print(f"results.py: {' '.join(command[1:])}", file=sys.stderr, flush=True)
        done = subprocess.run(command, cwd=ROOT)
        if done.returncode:
            raise SystemExit(f"results.py: the sweep {name} exited {done.returncode}")
        # the sweep's CPU time includes its joblib workers' (reaped before it exits); peak RSS is the
        # largest of any process this script has waited for so far
        peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
        print(
            f"results.py: {name} done in {time.perf_counter() - t0:.0f} s wall, "
            f"{_children_cpu() - cpu0:.0f} s CPU, peak RSS so far {peak:.0f} MiB",
            file=sys.stderr,
            flush=True,
        )


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def build(root: Path, bootstrap: int, names: Sequence[str]) -> dict[str, str]:
    return {name: BLOCKS[name][0](root, bootstrap) for name in names}


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--records",
        type=Path,
        default=None,
        help="the records root (default results/; --check: a fresh temporary folder)",
    )
    p.add_argument("--doc", type=Path, default=ROOT / "docs" / "results.md")
    p.add_argument("--bootstrap", type=int, default=1000)
    p.add_argument("--run", action="store_true", help="run the sweeps first (they resume)")
    p.add_argument("--check", action="store_true", help="compare the committed blocks with a fresh run's")
    p.add_argument(
        "--blocks",
        default=None,
        help="only these blocks, comma-separated (default: all); "
        "--run and --check then run only the sweeps they read",
    )
    p.add_argument(
        "--override", action="append", default=[], help="extra sweep overrides (tests: small runs)"
    )
    args = p.parse_args(argv)
    doc = args.doc.read_text()
    committed = blocks(doc)
    names = [b for b in (args.blocks.split(",") if args.blocks else BLOCKS) if b]
    unknown = [b for b in names if b not in BLOCKS]
    if unknown:
        p.error(f"unknown blocks {unknown}: expected some of {', '.join(BLOCKS)}")
    if args.check:
        names = [b for b in names if BLOCKS[b][1]]
        with tempfile.TemporaryDirectory(prefix="results-check-") as tmp:
            root = args.records or Path(tmp)
            if args.records is None:
                run_sweeps(root, [r for r in runs_of(names) if not RUNS[r].get("timing")], args.override)
            fresh = build(root, args.bootstrap, names)
            causeless = rows_check(root) if "rows" in names else None
        diffs = differing_cells({k: v for k, v in committed.items() if k in names}, fresh)
        diffs += [(b, "", "", "(missing)", "(block)") for b in names if b not in committed]
        for block, row, column, old, new in diffs:
            print(f"differs: {block} | {row} | {column}: committed {old!r}, fresh {new!r}")
        missing = (
            []
            if causeless is None
            else causeless[causeless["verdict"].str.contains("NO CAUSE")]["row"].tolist()
        )
        for row in missing:
            print(f"no cause written: {row} is outside the tolerance in paper and calibrated mode")
        cells = sum(len(markdown_cells(committed.get(b, ""))) for b in names)
        print(
            f"results.py --check: {cells} cells in {len(names)} blocks, {len(diffs)} differ, "
            f"{len(missing)} rows outside the tolerance without a cause"
        )
        return 1 if diffs or missing else 0
    root = args.records or ROOT / "results"
    if args.run:
        run_sweeps(root, runs_of(names), args.override)
    new = build(root, args.bootstrap, names)
    absent = [b for b in names if b not in committed]
    if absent:
        raise SystemExit(
            f"results.py: {args.doc} lacks the markers of {', '.join(absent)} "
            f"({BEGIN.format(absent[0])} ... {END.format(absent[0])})"
        )
    args.doc.write_text(replace_blocks(doc, new))
    print(f"results.py: wrote {len(new)} blocks into {args.doc}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
