"""Table 1 of Lee & Kim: average clearances and duplicated clearances per scene size and method.

:func:`table1` runs Algorithm 1 with each method on ``scenes_per_size`` generated scenes of every
size, replays every executed plan in the simulator (a plan that does not end with the target in the
gripper is a bug and raises), and reports the means with percentile-bootstrap 95% confidence
intervals beside the paper's values. :func:`table1_markdown` renders it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from .generate import SIZES, object_scene
from .simulate import replay
from .tamp import retrieve

METRICS = ("clearances", "duplicated")
#: The paper's Table 1, as far as the OCR can be read: ``{method: {metric: values per size}}``.
PAPER = {
    "srivastava": {"clearances": (3.4, 6.6, 7.5, 8.2, 10.7, 11.2), "duplicated": (0.3, 0.7, 1.2, 1.6, 2.3, 3.0)},
    "clearance": {"clearances": (3, 5, 5, 6, 6, 6), "duplicated": (0, 0, 0, 0, 0, 0)},
}
BOOTSTRAP = 2000
#: How the methods are named in the rendered table (the paper's "Ours" is the clearance method).
LABELS = {"srivastava": "Srivastava", "clearance": "Lee & Kim"}


def run_records(sizes: Sequence[int] = SIZES, scenes_per_size: int = 20, seed: int = 0,
                methods: Sequence[str] = ("srivastava", "clearance"), planner: str = "pyperplan",
                backend: str = "reference") -> pd.DataFrame:
    """One row per (size, scene, method): status, clearances, duplicated, rounds, steps."""
    rows = []
    for n in sizes:
        for k in range(scenes_per_size):
            scene = object_scene(n, seed + k)
            for method in methods:
                result = retrieve(scene, method, planner, backend, seed=seed + k)
                check = replay(scene, result.steps, require_goal=result.status == "solved")
                if not check.ok:
                    raise AssertionError(f"{scene.name} seed {seed + k} {method}: step {check.error_index}: "
                                         f"{check.reason}")
                rows.append({"objects": n, "scene": seed + k, "method": method, "status": result.status,
                             "clearances": result.clearances, "duplicated": result.duplicated,
                             "rounds": len(result.rounds), "steps": len(result.steps)})
    return pd.DataFrame(rows)


def table1(sizes: Sequence[int] = SIZES, scenes_per_size: int = 20, seed: int = 0,
           methods: Sequence[str] = ("srivastava", "clearance"), planner: str = "pyperplan",
           backend: str = "reference") -> pd.DataFrame:
    """Table 1: per size and method the paper's value, our mean and its bootstrap 95% interval."""
    return summarize(run_records(sizes, scenes_per_size, seed, methods, planner, backend), seed)


def summarize(records: pd.DataFrame, seed: int = 0) -> pd.DataFrame:
    """Table 1 from :func:`run_records` rows (solved runs only; ``solved`` counts them)."""
    rng = np.random.default_rng(seed)
    rows = []
    for n, group in records.groupby("objects", sort=True):
        row: dict = {"problem": f"Object-{n}", "objects": int(n)}
        for method, runs in group.groupby("method", sort=False):
            solved = runs[runs["status"] == "solved"]
            row[f"{method} solved"] = f"{len(solved)}/{len(runs)}"
            for metric in METRICS:
                values = solved[metric].to_numpy(dtype=float)
                lo, hi = bootstrap_ci(values, rng)
                paper = PAPER.get(method, {}).get(metric)
                row[f"{metric} {method} paper"] = paper[SIZES.index(n)] if paper and n in SIZES else np.nan
                row[f"{metric} {method} mean"] = values.mean() if len(values) else np.nan
                row[f"{metric} {method} lo"] = lo
                row[f"{metric} {method} hi"] = hi
        rows.append(row)
    return pd.DataFrame(rows).set_index("problem")


def bootstrap_ci(values: np.ndarray, rng: np.random.Generator, level: float = 0.95) -> tuple[float, float]:
    """Percentile-bootstrap interval of the mean of ``values`` (NaN for no values)."""
    if len(values) == 0:
        return (np.nan, np.nan)
    means = rng.choice(values, size=(BOOTSTRAP, len(values)), replace=True).mean(axis=1)
    tail = (1 - level) / 2
    return (float(np.quantile(means, tail)), float(np.quantile(means, 1 - tail)))


def table1_markdown(table: pd.DataFrame) -> str:
    """The table as Markdown: per metric and method the paper's value, then ours as ``mean [95% CI]``."""
    methods = [c.split(" ")[0] for c in table.columns if c.endswith(" solved")]
    out = pd.DataFrame(index=table.index)
    for metric in METRICS:
        for method in methods:
            label = f"{metric} {LABELS.get(method, method)}"
            out[f"{label} (paper)"] = table[f"{metric} {method} paper"].map(lambda v: _number(v, "g"))
            out[f"{label} (reproduced)"] = [
                f"{_number(m)} [{_number(lo)}, {_number(hi)}]"
                for m, lo, hi in zip(table[f"{metric} {method} mean"], table[f"{metric} {method} lo"],
                                     table[f"{metric} {method} hi"], strict=True)]
    for method in methods:
        out[f"solved {LABELS.get(method, method)}"] = table[f"{method} solved"]
    return out.to_markdown()


def _number(value: float, spec: str = ".2f") -> str:
    return "-" if pd.isna(value) else format(value, spec)
