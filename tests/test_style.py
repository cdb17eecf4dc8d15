"""The tree stays ruff clean and ruff formatted (the project's own settings in pyproject.toml)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("args", [["check", "."], ["format", "--check", "."]], ids=["check", "format"])
def test_the_tree_passes_ruff(args):
    out = subprocess.run([sys.executable, "-m", "ruff", *args], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_the_readme_layout_names_every_module_and_package():
    text = (ROOT / "README.md").read_text()
    layout = text[text.index("## Layout") :].split("```")[1]
    pkg = ROOT / "ppp_jax"
    names = [p.name for p in pkg.glob("*.py") if p.name != "__init__.py"]
    names += [f"{p.name}/" for p in pkg.iterdir() if (p / "__init__.py").exists()]
    missing = [n for n in sorted(names) if n not in layout]
    assert not missing, f"README.md's Layout does not name {missing}"
