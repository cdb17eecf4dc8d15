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

from . import configs
from .errors import InputError
from .vocab import BOOTSTRAP

configs.register()  # the schema (base_config) that conf/config.yaml names


def job(cfg: DictConfig) -> None:
    """Run one sweep job; a user mistake is one line on stderr and exit code 2."""
    plain = OmegaConf.to_container(cfg, resolve=True)
    if plain.get("progress", True):  # the first output, before the heavy imports (jax: 2 s)
        print(start_line(plain), file=sys.stderr, flush=True)
    from . import experiment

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
    return (
        f"ppp-jax sweep: experiment {exp.get('name')!r}, n = {span}, {exp.get('problems_per_n')} problems "
        f"per n, modes {', '.join(exp.get('modes', []))}; planner {cfg.get('planner', {}).get('name')}, "
        f"backend {cfg.get('backend', {}).get('name')}; records in {cfg.get('out_dir')}"
    )


def check_command_line(
    argv: Sequence[str], config_dir: str | Path, config_name: str = "config"
) -> str | None:
    """Check the command line before Hydra runs any job: every override parses, composes with
    ``conf/`` and passes :func:`ppp_jax.configs.validate`, each value of each sweep (the command
    line's and the config's own ``hydra.sweeper.params``) in turn with the others at their first
    values. Returns one line naming the key (``KEY: what``, or ``override 'n=3,,4': what``), not
    Hydra's usage text or multi-line report; None when it all checks. Overrides of ``hydra`` itself
    are Hydra's."""
    from hydra import compose, initialize_config_dir
    from hydra._internal.utils import get_args_parser
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import OverrideParseException

    from . import experiment

    try:
        with contextlib.redirect_stderr(io.StringIO()):  # Hydra prints its own usage message
            args = get_args_parser().parse_args(list(argv))
    except SystemExit:
        return None  # --help, --cfg and the like: Hydra's own
    parser = OverridesParser.create()
    try:
        parsed = parser.parse_overrides(args.overrides)
    except OverrideParseException as err:
        lines = [
            line for line in str(err.message).splitlines() if not line.startswith(("Error parsing", "See "))
        ]
        return f"override {err.override!r}: {(lines or ['cannot be parsed'])[0].split(' expecting ')[0]}"
    mine = [o for o in parsed if o.key_or_group.split(".")[0].split("/")[0] != "hydra"]
    empty = [o for o in mine if not o.is_sweep_override() and o.value() == {}]
    if empty:
        return str(configs.empty_dict(empty[0].key_or_group))
    fixed = [o.input_line for o in parsed if o not in mine or not o.is_sweep_override()]  # hydra's too
    sweeps = {
        o.key_or_group: (o, [f"{'+' * o.is_add()}{o.key_or_group}={v}" for v in o.sweep_string_iterator()])
        for o in mine
        if o.is_sweep_override()
    }
    try:
        with initialize_config_dir(config_dir=str(Path(config_dir).resolve()), version_base="1.3"):
            digests: set[tuple[str, str]] = set()

            def checked(overrides: list[str]) -> None:
                cfg = compose(args.config_name or config_name, overrides=overrides, return_hydra_config=True)
                plain = OmegaConf.to_container(cfg, resolve=False)
                hydra_cfg = plain.pop("hydra", {})
                valid = configs.validate(OmegaConf.to_container(OmegaConf.create(plain), resolve=True))
                key = (str(Path(valid["out_dir"]).resolve()), experiment.config_digest(valid))
                if key not in digests:  # the records there, once per (out_dir, record config)
                    digests.add(key)
                    experiment.check_existing(valid)
                if not args.multirun and not str(hydra_cfg.get("mode")).endswith("MULTIRUN"):
                    return
                for key, text in (hydra_cfg.get("sweeper", {}).get("params") or {}).items():
                    if key not in sweeps:  # the config's own sweep (paper_tables: n, chunk)
                        swept = parser.parse_overrides([f"{key}={text}"])[0]
                        sweeps[key] = (
                            swept,
                            [f"{key}={v}" for v in swept.sweep_string_iterator()]
                            if swept.is_sweep_override()
                            else [swept.input_line],
                        )

            firsts = [values[0] for _, values in sweeps.values() if values]
            checked(fixed + firsts)
            for key, (_, values) in list(sweeps.items()):
                for value in values[1:]:
                    checked(fixed + [value] + [v[0] for k, (_, v) in sweeps.items() if k != key and v])
    except InputError as err:
        return str(err)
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


def report(out_dir: str | Path, write: bool = True, bootstrap: int = BOOTSTRAP) -> str | None:
    """The tables of the records under ``out_dir`` (their task's: Tables II-IV for the pushing world)
    as Markdown, written to ``out_dir/tables``."""
    return _report(_records(out_dir), out_dir, write, bootstrap)


def _records(out_dir: str | Path):
    from . import records

    return records.read([out_dir]) if Path(out_dir).exists() else records.empty()


def _report(df, out_dir: str | Path, write: bool, bootstrap: int) -> str | None:
    from . import tables

    if not len(df):
        return None
    built = tables.build_tables(df, bootstrap=bootstrap)
    if write:
        tables.write_tables(built, Path(out_dir) / "tables")
    return tables.markdown_report(built)


def _sensitivity(root: str | Path, show: bool, write: bool, bootstrap: int):
    """The records under ``root``; their task's table of readings printed and written to
    ``root/tables/sensitivity.md``."""
    from . import task as tasks
    from .files import make_dir, write_text_atomic
    from .tables import readings

    df = _records(root)
    if len(df) and (show or write):
        text = readings(tasks.of_modes(df["mode"].dropna()), df, bootstrap, 0, "tables.sensitivity")
        if write:
            write_text_atomic(make_dir(Path(root) / "tables") / "sensitivity.md", text)
        if show:
            print(text, flush=True)
    return df


try:
    from hydra.experimental.callback import Callback
except ImportError:  # pragma: no cover - hydra-core is a dependency
    Callback = object  # type: ignore[misc,assignment]


class TablesCallback(Callback):
    """Prints (and writes) the tables when a run or a multirun ends; then, when the records hold error
    rows, says how many and exits with :data:`~ppp_jax.cli.EXIT_ERROR_ROWS` (3) unless
    ``experiment.allow_errors``."""

    def _done(self, config: DictConfig) -> None:
        from . import experiment
        from .errors import EXIT_BAD_INPUT, EXIT_ERROR_ROWS

        opts = config.get("tables", {})
        try:
            if opts.get("sensitivity"):  # several readings' records under one root (paper_sensitivity)
                df = _sensitivity(
                    opts["sensitivity"],
                    bool(opts.get("print", True)),
                    bool(opts.get("write", True)),
                    int(opts.get("bootstrap", BOOTSTRAP)),
                )
            else:
                df = _records(config.out_dir)
            if not opts.get("sensitivity") and (opts.get("print", True) or opts.get("write", True)):
                text = _report(
                    df, config.out_dir, bool(opts.get("write", True)), int(opts.get("bootstrap", BOOTSTRAP))
                )
                if text and opts.get("print", True):
                    print(text, flush=True)
        except InputError as err:  # e.g. the tables' folder cannot be written: one line, exit 2
            print(f"ppp-jax sweep: error: {err}", file=sys.stderr)
            sys.exit(EXIT_BAD_INPUT)
        line = experiment.error_summary(df)
        if line and not config.get("experiment", {}).get("allow_errors", False):
            print(
                f"ppp-jax sweep: {line} (in {config.out_dir}; exit code {EXIT_ERROR_ROWS}, or 0 with "
                "experiment.allow_errors=true; resume=redo-errors re-runs them)",
                file=sys.stderr,
                flush=True,
            )
            sys.exit(EXIT_ERROR_ROWS)

    def on_run_end(self, config: DictConfig, **kwargs: Any) -> None:
        self._done(config)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        self._done(config)
