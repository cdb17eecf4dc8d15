"""Figures of the tables (:mod:`ppp_jax.tables`): success rate, Plan()/PushCPath() calls, time split.

Each figure is a function of the tables; ours are lines with 95% bootstrap error bars, the paper's
are open markers. ``write_plots`` writes them as PNG files, atomically and without a timestamp.
"""

from __future__ import annotations

import io
import os
import sys
from collections.abc import Callable, Mapping
from pathlib import Path

import matplotlib

if "matplotlib.pyplot" not in sys.modules:  # headless by default, without hijacking a live session
    matplotlib.use("Agg")

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .files import atomic_write_bytes, make_dir

Tables = Mapping[str, pd.DataFrame]
SPLIT = (
    ("For the precedence graph calculation", "precedence graph"),
    ("For the PerturbConfiguration() routine", "PerturbConfiguration()"),
    ("For the Plan() search routine", "Plan() search"),
)
MODES = (("table3_graph", "with graphs", "C0"), ("table3_null", "without graphs", "C3"))


def series(table: pd.DataFrame, row: str) -> pd.DataFrame:
    """One row of a table by n (the n columns only): columns ours, paper, ci_low, ci_high."""
    values = table.loc[row]
    return values[[c for c in values.columns if not isinstance(c, str)]].T


def plot_row(ax: Axes, table: pd.DataFrame, row: str, label: str, colour: str) -> None:
    """Ours with error bars and the paper's as open markers, by n."""
    s = series(table, row)
    ns = np.asarray(s.index, dtype=float)
    yerr = np.clip([s["ours"] - s["ci_low"], s["ci_high"] - s["ours"]], 0, None)
    ax.errorbar(ns, s["ours"], yerr=yerr, fmt="-o", color=colour, capsize=3, label=f"{label} (ours)")
    ax.plot(ns, s["paper"], "s", mfc="none", color=colour, label=f"{label} (paper)")
    ax.set_xticks(ns)
    ax.set_xlabel("number of movables n")


def success_figure(tables: Tables) -> Figure:
    """Planning success rate vs n (Table II)."""
    fig = Figure(figsize=(6, 4))
    ax = fig.subplots()
    plot_row(ax, tables["table2"], "Planning success rate - total", "success", "C0")
    plot_row(ax, tables["table2"], "Percent of linear problems", "linear", "C2")
    ax.set_ylim(0, 105)
    ax.set_ylabel("% of problems")
    ax.set_title("Planning success rate and linear problems (Table II)")
    ax.legend(fontsize="small")
    return fig


def calls_figure(tables: Tables) -> Figure:
    """Average Plan() and PushCPath() calls with and without graphs vs n, log scale (Table III)."""
    fig = Figure(figsize=(10, 4))
    axes = fig.subplots(1, 2)
    for ax, row in zip(
        axes, ("Average number of Plan() calls", "Average number of PushCPath() calls"), strict=True
    ):
        for key, label, colour in MODES:
            plot_row(ax, tables[key], row, label, colour)
        ax.set_yscale("log", nonpositive="mask")
        ax.set_title(row.replace("Average number of ", "average ") + " (Table III)")
        ax.legend(fontsize="small")
    return fig


def time_figure(tables: Tables) -> Figure:
    """The split of planning time per n as stacked bars, ours beside the paper's (Table IV)."""
    fig = Figure(figsize=(8, 4))
    ax = fig.subplots()
    table = tables["table4"]
    width = 0.38
    for offset, quantity, hatch in ((-width / 2, "ours", None), (width / 2, "paper", "//")):
        bottom = None
        for (row, label), colour in zip(SPLIT, ("C0", "C1", "C2"), strict=True):
            s = series(table, row)[quantity].fillna(0)
            ns = np.asarray(s.index, dtype=float)
            ax.bar(
                ns + offset,
                s,
                width,
                bottom=bottom,
                color=colour,
                hatch=hatch,
                edgecolor="white",
                label=f"{label} ({quantity})",
            )
            bottom = s if bottom is None else bottom + s
    ax.set_xticks(np.asarray(series(table, SPLIT[0][0]).index, dtype=float))
    ax.set_xlabel("number of movables n (left bar ours, right bar the paper's)")
    ax.set_ylabel("% of planning time")
    ax.set_title("Planning time split (Table IV)")
    ax.legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1))
    return fig


FIGURES: dict[str, Callable[[Tables], Figure]] = {
    "success": success_figure,
    "calls": calls_figure,
    "time_split": time_figure,
}


def figures(tables: Tables) -> dict[str, Figure]:
    """Every figure by name."""
    return {name: make(tables) for name, make in FIGURES.items()}


def png_bytes(fig: Figure) -> bytes:
    """The figure as PNG bytes (no timestamp or software tag: the same figure gives the same bytes)."""
    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight", metadata={"Software": None})
    return buf.getvalue()


def write_figures(figs: Mapping[str, Figure], out_dir: str | os.PathLike) -> list[Path]:
    """Write ``NAME.png`` per figure into ``out_dir``, atomically."""
    out = make_dir(out_dir)
    return [atomic_write_bytes(out / f"{name}.png", png_bytes(fig)) for name, fig in figs.items()]


def write_plots(tables: Tables, out_dir: str | os.PathLike) -> list[Path]:
    """Write the figures of Tables II-IV (``tables`` from :func:`ppp_jax.tables.build_tables`) into ``out_dir``."""
    return write_figures(figures(tables), out_dir)
