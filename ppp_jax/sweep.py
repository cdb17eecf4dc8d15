"""The Hydra side of the sweeps: the job function and the callback that prints Tables II-IV.

``experiments/sweep.py`` is the entry point (it points Hydra at ``conf/``); everything it does is
here, so the package can be driven without it through :func:`ppp_jax.experiment.run`.
"""

from __future__ import annotations

import contextlib
import io
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from . import configs  # noqa: F401 - stores the schema (base_config) that conf/config.yaml names
from .errors import InputError


def job(cfg: DictConfig) -> None:
    """Run one sweep job; a user mistake is one line on stderr and exit code 2."""
    plain = OmegaConf.to_container(cfg, resolve=True)
    if plain.get("progress", True):  # the first output, before the heavy imports (jax: 2 s)
        print(start_line(plain), file=sys.stderr, flush=True)
    from . import experiment, kernels

    kernels.configure()  # JAX's process settings, applied if a JAX kernel runs
    try:
        experiment.run(plain)
    except InputError as err:
        print(f"ppp-jax sweep: error: {err}", file=sys.stderr)
        sys.exit(2)


def start_line(cfg: dict) -> str:
    """What a job is about to run, in one line."""
    exp = cfg.get("experiment", {})
    ns = [cfg["n"]] if cfg.get("n") is not None else list(exp.get("n_values", []))
    span = f"{min(ns)}..{max(ns)}" if len(ns) > 1 else ", ".join(map(str, ns))
    return (f"ppp-jax sweep: experiment {exp.get('name')!r}, n = {span}, {exp.get('problems_per_n')} problems "
            f"per n, modes {', '.join(exp.get('modes', []))}; planner {cfg.get('planner', {}).get('name')}, "
            f"backend {cfg.get('backend', {}).get('name')}; records in {cfg.get('out_dir')}")


def check_command_line(argv: Sequence[str], config_dir: str | Path, config_name: str = "config") -> str | None:
    """Compose ``conf/`` with the command line's overrides (the first value of each sweep) before
    Hydra does, so a misspelt key or a wrong type is one line naming the key (returned), not
    Hydra's multi-line report; None when it composes. Overrides of ``hydra`` itself are Hydra's."""
    from hydra import compose, initialize_config_dir
    from hydra._internal.utils import get_args_parser
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        with contextlib.redirect_stderr(io.StringIO()):  # Hydra prints its own usage message
            args = get_args_parser().parse_args(list(argv))
        parsed = OverridesParser.create().parse_overrides(args.overrides)
    except (SystemExit, Exception):  # noqa: BLE001 - Hydra reports a malformed command line itself
        return None
    overrides = []
    for o in parsed:
        if o.key_or_group.split(".")[0].split("/")[0] == "hydra":
            continue
        if o.is_sweep_override():
            first = next(iter(o.sweep_string_iterator()), None)
            if first is None:
                continue
            overrides.append(f"{'+' * (o.is_add())}{o.key_or_group}={first}")
        else:
            overrides.append(o.input_line)
    try:
        with initialize_config_dir(config_dir=str(Path(config_dir).resolve()), version_base="1.3"):
            compose(args.config_name or config_name, overrides=overrides)
    except Exception as err:  # noqa: BLE001 - Hydra's and OmegaConf's composition errors
        return _one_line(err)
    return None


def _one_line(err: BaseException) -> str:
    """``KEY: what`` from a composition error and its cause (the first line of each)."""
    parts, key = [], None
    while err is not None:
        key = key or getattr(err, "full_key", None)
        line = str(err).strip().splitlines()[0] if str(err).strip() else ""
        if line and line not in parts:
            parts.append(line.rstrip("."))
        err = err.__cause__
    return f"{key}: " * bool(key) + "; ".join(parts)


def report(out_dir: str | Path, write: bool = True, bootstrap: int = 1000) -> str | None:
    """Tables II-IV of the records under ``out_dir`` as Markdown (written to ``out_dir/tables``)."""
    from . import records, tables

    df = records.read([out_dir]) if Path(out_dir).exists() else records.empty()
    if not len(df):
        return None
    built = tables.build_tables(df, bootstrap=bootstrap)
    if write:
        tables.write_tables(built, Path(out_dir) / "tables")
    return tables.markdown_report(built)


try:
    from hydra.experimental.callback import Callback
except ImportError:  # pragma: no cover - hydra-core is a dependency
    Callback = object  # type: ignore[misc,assignment]


class TablesCallback(Callback):
    """Prints (and writes) the tables when a run or a multirun ends."""

    def _done(self, config: DictConfig) -> None:
        opts = config.get("tables", {})
        if not opts.get("print", True) and not opts.get("write", True):
            return
        try:
            text = report(config.out_dir, write=bool(opts.get("write", True)), bootstrap=int(opts.get("bootstrap", 1000)))
        except InputError as err:  # e.g. the tables' folder cannot be written: one line, exit 2
            print(f"ppp-jax sweep: error: {err}", file=sys.stderr)
            sys.exit(2)
        if text and opts.get("print", True):
            print(text, flush=True)

    def on_run_end(self, config: DictConfig, **kwargs: Any) -> None:
        self._done(config)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        self._done(config)
