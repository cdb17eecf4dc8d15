"""Shared fixtures: small hand-drawn worlds as ASCII (pgx style)."""

from __future__ import annotations

import os

import numpy as np

os.environ.setdefault("JAX_PLATFORMS", "cpu")


def grid(rows: str) -> np.ndarray:
    """Walls from an ASCII drawing: '#' wall, anything else free (one row per line)."""
    lines = [line for line in rows.strip("\n").splitlines()]
    width = max(len(line) for line in lines)
    return np.array([[ch == "#" for ch in line.ljust(width)] for line in lines], dtype=bool)
