"""The README is a doorway: its set-up commands, its links into docs/ and the pages they name."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_relative_link_in_the_readme_and_docs_names_an_existing_file():
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    broken = []
    for page in pages:
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text()):
            if "://" not in target and not (page.parent / target).exists():
                broken.append(f"{page.relative_to(ROOT)} -> {target}")
    assert not broken, broken


def test_readme_keeps_the_two_setup_commands_and_links_every_docs_page():
    text = (ROOT / "README.md").read_text()
    assert "python -m pip install . && python experiments/sweep.py" in text
    assert re.search(r"<!-- test-command -->\n```\n.*pytest.*\n```\n<!-- /test-command -->", text)
    for page in sorted((ROOT / "docs").glob("*.md")):
        assert f"docs/{page.name}" in text, page.name
