"""The Hydra side of the sweeps: the job function and the callback that prints Tables II-IV.

``experiments/sweep.py`` is the entry point (it points Hydra at ``conf/``); everything it does is
here, so the package can be driven without it through :func:`ppp_jax.experiment.run`.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from .errors import InputError


def job(cfg: DictConfig) -> None:
    """Run one sweep job; a user mistake is one line on stderr and exit code 2."""
    from . import experiment, kernels

    kernels.configure()  # JAX's process settings, applied if a JAX kernel runs
    plain = OmegaConf.to_container(cfg, resolve=True)
    try:
        experiment.run(plain)
    except InputError as err:
        print(f"ppp-jax sweep: error: {err}", file=sys.stderr)
        sys.exit(2)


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
        text = report(config.out_dir, write=bool(opts.get("write", True)), bootstrap=int(opts.get("bootstrap", 1000)))
        if text and opts.get("print", True):
            print(text, flush=True)

    def on_run_end(self, config: DictConfig, **kwargs: Any) -> None:
        self._done(config)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        self._done(config)
