"""benchmarks/sweep.py --ceiling: the sample's queries replayed as each way asked them and all in one call,
and the whole sample in ONE schedule (its records checked equal to one schedule per n)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SPEC = importlib.util.spec_from_file_location("sweep_benchmark", ROOT / "benchmarks" / "sweep.py")
sweep = importlib.util.module_from_spec(SPEC)
sys.modules["sweep_benchmark"] = sweep
SPEC.loader.exec_module(sweep)


def test_ceiling_prints_each_method_asked_and_the_one_schedule_line(capsys):
    sweep.ceiling("numba", [3, 4], 1, 1)
    out = capsys.readouterr().out.splitlines()
    rows = {line.split()[0]: line.split() for line in out if "|" in line and not line.startswith("method")}
    assert {"is_pushable", "reachable_contacts"} <= set(rows)
    for method, cells in rows.items():
        queries_b, queries_1, calls_b, calls_1, calls_all = map(
            int, (cells[2], cells[3], cells[5], cells[6], cells[7])
        )
        assert queries_b <= queries_1 and calls_all <= calls_b <= calls_1, method  # merged, at most as many
        assert all(float(c) > 0 for c in cells[9:12]), method
    assert out[-2].startswith("whole sample in ONE schedule: ")
    words = out[-1].split()
    saved, whole, bound = (
        float(words[words.index("save") + 1]),
        float(words[words.index("the", 3) + 1]),
        float(words[-1]),
    )
    assert bound >= 1.0
    assert words[:3] == ["bound", "of", "batching:"] and 0 <= saved < whole  # the planners' own time stays
