"""The documented commands as tests: every command of a fenced block in README.md and docs/*.md,
run small as ``tests/fixtures/doc_commands.yaml`` says (see its header), and the checks that fail
it. ``ppp-jax`` and ``python experiments/sweep.py`` run in this process (a subprocess would pay the
imports and JAX's compiles again, seconds a command); anything else in a subprocess.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import runpy
import shlex
import subprocess
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
FIXTURE = ROOT / "tests" / "fixtures" / "doc_commands.yaml"
PAGES = (ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")))
#: What a documented command starts with (a line of a fenced block starting otherwise is not one).
PROGRAMS = ("ppp-jax ", "python ")
#: The folders of the repository a documented command names by a relative path.
LINKED = ("examples", "conf", "experiments", "benchmarks")
FENCE = re.compile(r"^( *)```[^\n]*\n(.*?)^\1```", re.S | re.M)
#: A synopsis line: ``[`` options or an upper-case placeholder (``ppp-jax validate PROBLEM PLAN``).
SYNOPSIS = re.compile(r"\[--?[A-Za-z]|\s[A-Z][A-Z]+\b")


@dataclass(frozen=True)
class Command:
    """One documented command: where it is and its text (comment left out, continuations joined)."""

    page: str
    line: int
    text: str

    def __str__(self) -> str:
        return f"{self.page}:{self.line}: {self.text}"


def blocks(pages: Iterable[Path] = PAGES, root: Path = ROOT) -> list[list[Command]]:
    """The fenced blocks of ``pages`` that hold commands, each as its commands in order. A synopsis
    (:data:`SYNOPSIS`, docs/cli.md) is not a command: :func:`synopses` reads it."""
    out = []
    for page in pages:
        text = page.read_text()
        name = page.relative_to(root).as_posix() if page.is_relative_to(root) else page.name
        for match in FENCE.finditer(text):
            first = text[: match.start(2)].count("\n") + 1
            commands, pending, start = [], "", 0
            for k, raw in enumerate(match.group(2).splitlines()):
                line = raw.strip()
                if not pending:
                    start = first + k
                pending += line
                if pending.endswith("\\"):
                    pending = pending[:-1].rstrip() + " "
                    continue
                code = re.split(r"\s+#\s", pending, maxsplit=1)[0].strip()
                pending = ""
                if code.startswith(PROGRAMS) and not SYNOPSIS.search(code):
                    commands.append(Command(name, start, code))
            if commands:
                out.append(commands)
    return out


def synopses(pages: Iterable[Path] = PAGES) -> dict[str, str]:
    """``ppp-jax`` sub-command -> its synopsis (:data:`SYNOPSIS` lines and their continuations)."""
    out: dict[str, str] = {}
    for page in pages:
        for match in FENCE.finditer(page.read_text()):
            current = None
            for line in match.group(2).splitlines():
                words = line.split()
                if line.startswith("ppp-jax ") and SYNOPSIS.search(line):
                    current = words[1]
                    out[current] = re.split(r"\s+#\s", line, maxsplit=1)[0]
                elif current and line.startswith(" ") and line.strip().startswith("["):
                    out[current] += " " + line.strip()
                else:
                    current = None
    return out


def table(path: Path = FIXTURE) -> dict[str, dict]:
    """The fixture's entries by documented command."""
    return {str(k): dict(v or {}) for k, v in yaml.safe_load(path.read_text())["commands"].items()}


@dataclass(frozen=True)
class Outcome:
    code: int
    out: str


def workdir(tmp: Path) -> Path:
    """``tmp`` (created) with links to the repository's folders that documented commands name."""
    tmp.mkdir(parents=True, exist_ok=True)
    for name in LINKED:
        if not (tmp / name).exists():
            (tmp / name).symlink_to(ROOT / name)
    return tmp


def named_backend(text: str) -> str | None:
    """The backend a command names (``--backend B`` or ``backend=B``), if any."""
    found = re.search(r"(?:--backend[ =]|\bbackend=)(\w+)", text)
    return found.group(1) if found else None


def per_backend(block: Sequence[Command], entries: dict[str, dict]) -> bool:
    """Whether some command of ``block`` runs on each backend (``per_backend`` in the fixture)."""
    return any(entries.get(c.text, {}).get("per_backend") for c in block)


def backend_args(argv: list[str], backend: str | None, allowed: Sequence[str] | None) -> list[str]:
    """``argv`` with ``backend`` added where it takes one and names none (and ``allowed``, when
    given, has it; an empty ``allowed``: none added)."""
    if backend is None or (allowed is not None and backend not in allowed):
        return argv
    if (
        argv[:1] == ["ppp-jax"]
        and argv[1:2] in (["plan"], ["show"], ["retrieve"])
        and "--backend" not in argv
    ):
        return [*argv, "--backend", backend]
    if argv[1:2] == ["experiments/sweep.py"] and not any(
        a.startswith(("backend=", "backend/")) for a in argv
    ):
        return [*argv, f"backend={backend}"]
    return argv


def hydra_app(argv: Sequence[str], cwd: Path) -> tuple[int, str, str]:
    """``python experiments/sweep.py ARGS`` (``argv[0]`` the script) in this process, in ``cwd``:
    the exit code, stdout and stderr (what a subprocess would give, without its seconds of imports)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.chdir(cwd), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = _sweep(list(argv))
    return code, out.getvalue(), err.getvalue()


def run(argv: list[str], cwd: Path) -> Outcome:
    """Run one command line in ``cwd``: exit code and stdout + stderr."""
    buffer = io.StringIO()
    with contextlib.chdir(cwd), contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(buffer):
        if argv[0] == "ppp-jax":
            from ppp_jax.cli import main

            code = main(argv[1:])
        elif argv[:2] == ["python", "experiments/sweep.py"]:
            code = _sweep(argv[1:])
        else:
            done = subprocess.run(
                [sys.executable, *argv[1:]],
                cwd=cwd,
                capture_output=True,
                text=True,
                env={**os.environ, "PYTHONPATH": str(ROOT)},
                timeout=3600,
            )
            code = done.returncode
            print(done.stdout + done.stderr, end="")
    return Outcome(int(code), buffer.getvalue())


def _sweep(argv: list[str]) -> int:
    """``python experiments/sweep.py ARGS`` in this process (its ``__main__`` block, Hydra and all)."""
    saved = sys.argv
    sys.argv = list(argv)
    try:
        runpy.run_path(argv[0], run_name="__main__")
    except SystemExit as stop:
        return stop.code if isinstance(stop.code, int) else (0 if stop.code is None else 1)
    finally:
        sys.argv = saved
    return 0


def check_block(
    block: Sequence[Command], entries: dict[str, dict], cwd: Path, backend: str | None, slow: bool = False
) -> list[str]:
    """Run ``block`` in ``cwd`` (linked by :func:`workdir`) on ``backend``; what failed, one line each
    (empty: every command did what its doc says). Commands marked slow run only when ``slow``."""
    from ppp_jax import records

    failures = []
    for command in block:
        entry = entries.get(command.text)
        if entry is None:
            failures.append(f"{command}: not in {FIXTURE.relative_to(ROOT)} (say how to run it small)")
            continue
        if bool(entry.get("slow")) != slow:
            continue
        named = named_backend(command.text)
        if backend is not None and named is not None and named != backend:
            continue  # it runs in its own backend's turn
        allowed = entry.get("backends") if entry.get("per_backend") else []  # [] : as documented
        printed = ""
        for part in str(entry.get("run", command.text)).split(" && "):
            argv = backend_args([*shlex.split(part), *map(str, entry.get("add", []))], backend, allowed)
            done = run(argv, ROOT if entry.get("root") else cwd)
            printed += done.out
            where = f"{command} (ran: {shlex.join(argv)})"
            if done.code != int(entry.get("exit", 0)):
                tail = " | ".join(done.out.strip().splitlines()[-3:])
                failures.append(f"{where}: exit code {done.code}, expected {entry.get('exit', 0)}: {tail}")
            if "Traceback (most recent call last)" in done.out:
                failures.append(f"{where}: printed a traceback")
        failures += [
            f"{command}: does not print {text!r}" for text in entry.get("prints", []) if text not in printed
        ]
        for name in entry.get("creates", []):
            if not (cwd / name).exists():
                failures.append(f"{command}: did not write {name}")
        results = cwd / "results"
        if "sweep.py" in command.text and results.is_dir() and any(results.rglob("*.parquet")):
            df = records.read([results])
            bad = df[df["status"] == "error"]
            if len(bad):
                failures.append(f"{command}: wrote {len(bad)} error rows, e.g. {bad['reason'].iloc[0]}")
    return failures
