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


# ------------------------------------------------------------------ the documented commands run

import pytest  # noqa: E402

from ppp_jax import budget  # noqa: E402
from ppp_jax.backends import BACKENDS  # noqa: E402

from .doc_commands import FIXTURE, blocks, check_block, per_backend, synopses, table, workdir  # noqa: E402

#: The backends installed here: every documented command runs on each.
HERE = [b for b in BACKENDS if budget.installed(b)]
BLOCKS = blocks()
SMALL = [
    "generator=tiny",
    "experiment.problems_per_n=1",
    "experiment.n_values=[2]",
    "tables.bootstrap=0",
    "progress=false",
]


def block_id(block) -> str:
    return f"{block[0].page}:{block[0].line}"


RUNS = [
    pytest.param(block, backend, id=f"{block_id(block)}-{backend or 'auto'}")
    for block in BLOCKS
    for backend in (HERE if per_backend(block, table()) else [None])
]


@pytest.mark.parametrize(("block", "backend"), RUNS)
def test_every_documented_command_runs_small_and_does_what_its_doc_says(block, backend, tmp_path):
    failures = check_block(block, table(), workdir(tmp_path), backend)
    assert not failures, "\n".join(failures)


@pytest.mark.slow
@pytest.mark.parametrize("block", BLOCKS, ids=block_id)
def test_the_documented_commands_that_cannot_run_small(block, tmp_path):
    failures = check_block(block, table(), workdir(tmp_path), None, slow=True)
    assert not failures, "\n".join(failures)


def test_the_fixture_names_every_documented_command_and_no_other():
    documented = {c.text for block in BLOCKS for c in block}
    entries = set(table())
    assert not documented - entries, f"add to {FIXTURE.name}: {sorted(documented - entries)}"
    assert not entries - documented, (
        f"no doc has (remove from {FIXTURE.name}): {sorted(entries - documented)}"
    )


def test_the_checker_fails_a_broken_command_an_unknown_one_error_rows_and_a_wrong_claim(tmp_path):
    """The checker on a broken copy of a doc: each kind of failure is reported, with its page and line."""
    page = tmp_path / "docs" / "broken.md"
    page.parent.mkdir()
    good = (ROOT / "README.md").read_text()
    broken = good.replace("ppp-jax show examples/two_by_two.txt ", "ppp-jax show examples/two_by_tw0.txt ")
    assert broken != good
    page.write_text(
        broken.split("## Results")[0] + "\n```\npython experiments/sweep.py experiment.fail_index=0\n"
        "ppp-jax plan examples/corridor.txt\nppp-jax convert examples/corridor.txt c.json\n```\n"
    )
    found = blocks([page], tmp_path)
    tour = next(b for b in found if b[0].text.startswith("ppp-jax show"))
    mine = found[-1]
    entries = {
        **table(),
        "ppp-jax show examples/two_by_tw0.txt": {},
        "python experiments/sweep.py experiment.fail_index=0": {"add": SMALL},
        "ppp-jax plan examples/corridor.txt": {"prints": ["corridor: unsolvable"]},
    }
    failures = check_block([tour[0], *mine], entries, workdir(tmp_path / "work"), "reference")
    text = "\n".join(failures)
    assert f"docs/broken.md:{tour[0].line}: ppp-jax show examples/two_by_tw0.txt" in text
    assert "two_by_tw0.txt" in text and "exit code 2, expected 0" in text
    assert (
        "experiment.fail_index=0" in text
        and "exit code 3, expected 0" in text
        and "wrote 2 error rows" in text
    )
    assert "does not print 'corridor: unsolvable'" in text
    assert "ppp-jax convert examples/corridor.txt c.json: not in" in text
    assert len(failures) == 5, text


def test_the_cli_synopsis_in_the_docs_matches_the_parser():
    """docs/cli.md's synopsis names every option of every command and each option's choices, as --help does."""
    import argparse

    from ppp_jax.cli import build_parser

    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    shown = synopses()
    assert set(shown) == set(commands), sorted(set(commands) ^ set(shown))
    for name, sub in commands.items():
        text = shown[name]
        for action in sub._actions:
            for flag in (f for f in action.option_strings if f.startswith("--") and f != "--help"):
                assert re.search(rf"{re.escape(flag)}\b", text), f"docs/cli.md: ppp-jax {name} lacks {flag}"
                if action.choices:
                    listed = re.search(rf"{re.escape(flag)}[ =]([\w|-]+)", text)
                    assert listed and set(listed.group(1).split("|")) == set(action.choices), (
                        f"docs/cli.md: ppp-jax {name} {flag}: {listed and listed.group(1)} vs {action.choices}"
                    )
        flags = set(re.findall(r"--[a-z][\w-]*", text)) - {"--no-dead-ends", "--no-learn"}
        known = {f for a in sub._actions for f in a.option_strings}
        assert flags <= known, f"docs/cli.md: ppp-jax {name} documents {sorted(flags - known)}"


def test_docs_sweeps_lists_every_column_of_each_worlds_records_with_its_type():
    """docs/sweeps.md's Records tables, column by column in file order, are the tasks' COLUMNS."""
    from ppp_jax import task as tasks

    text = (ROOT / "docs" / "sweeps.md").read_text()
    section = text[text.index("## Records (contract)") : text.index("## Tables")]
    listed = [
        re.findall(r"^\| `(\w+)` \| (\w+) \| (.+) \|$", table, re.M)
        for table in re.split(r"\n\n(?=\| column \| type \| meaning \|)", section)[1:]
    ]
    worlds = [tasks.get("ppp"), tasks.get("tabletop")]
    assert len(listed) == len(worlds)
    for rows, world in zip(listed, worlds, strict=True):
        assert [(name, dtype) for name, dtype, _ in rows] == list(world.columns.items()), world.kind
        assert all(len(meaning.strip()) > 5 for _, _, meaning in rows)
