"""The typed configs: every experiment x generator x planner x backend composes and validates; a
misspelt key or a bad value is one error naming the key; resume hashes only what changes a record."""

from __future__ import annotations

import copy
import functools
import itertools
from pathlib import Path

import pandas as pd
import pytest
from hydra import compose, initialize_config_dir
from hydra.errors import ConfigCompositionException
from omegaconf import OmegaConf

from ppp_jax import configs, experiment, pushing_conf, records
from ppp_jax import task as tasks
from ppp_jax.errors import InputError
from ppp_jax.sweep import check_command_line

CONF = Path(__file__).resolve().parent.parent / "conf"


def options(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF / group).glob("*.yaml"))


def composed(*overrides: str) -> dict:
    """The resolved config of ``conf/`` with ``overrides`` (a fresh copy; compositions are cached)."""
    return copy.deepcopy(_composed(overrides))


@functools.cache
def _composed(overrides: tuple[str, ...]) -> dict:
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("config", overrides=list(overrides))
    plain = OmegaConf.to_container(cfg, resolve=False)
    plain.pop("hydra", None)
    return OmegaConf.to_container(OmegaConf.create(plain), resolve=True)


def edited(cfg: dict, **changes: object) -> dict:
    """``cfg`` with ``group__key=value`` (or top-level ``key=value``) set, as an override would."""
    out = copy.deepcopy(cfg)
    for name, value in changes.items():
        group, _, key = name.rpartition("__")
        (out[group] if group else out)[key] = value
    return out


def compose_and_validate(combos: list[tuple[str, str, str, str]], tmp_path: Path) -> None:
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        for exp, gen, planner, backend in combos:
            cfg = compose(
                "config",
                overrides=[
                    f"experiment={exp}",
                    f"generator={gen}",
                    f"planner={planner}",
                    f"backend={backend}",
                    f"out_dir={tmp_path / 'rec'}",
                ],
            )
            assert (cfg.experiment.name, cfg.planner.name, cfg.backend.name) == (exp, planner, backend)
            assert cfg.generator.name == gen and OmegaConf.is_missing(cfg, "n") is False
            plain = OmegaConf.to_container(cfg, resolve=True)
            plain.pop("hydra", None)
            supported = tasks.get(plain["experiment"]["kind"]).backends
            if backend != "auto" and backend not in supported:  # e.g. the tabletop world on numba
                with pytest.raises(
                    InputError, match=r"^backend\.name: must be one of " + ", ".join(supported)
                ):
                    configs.validate(plain)
                continue
            checked = configs.validate(plain)
            assert checked["backend"]["name"] in supported
            paper_mode = exp in ("paper_tables", "paper_tables_calibrated", "paper_sensitivity")
            expected = "literal" if paper_mode else "components"  # the paper mode's Plan()
            assert checked["planner"]["contacts"] == expected and checked["planner"]["k"] == 2


def test_every_option_of_every_group_composes_and_validates(tmp_path):
    """Each experiment, generator, planner and backend file at least once (the product is slow)."""
    groups = [options(g) for g in ("experiment", "generator", "planner", "backend")]
    width = max(map(len, groups))
    compose_and_validate([tuple(g[k % len(g)] for g in groups) for k in range(width)], tmp_path)


@pytest.mark.slow
def test_every_experiment_generator_planner_and_backend_composes_and_validates(tmp_path):
    combos = list(itertools.product(*(options(g) for g in ("experiment", "generator", "planner", "backend"))))
    assert len(combos) >= 4 * 3 * 2 * 2
    compose_and_validate(combos, tmp_path)


def test_each_default_is_written_once_in_the_schema():
    cfg = composed()
    assert cfg["planner"]["eps"] == pushing_conf.PlannerConf.eps and cfg["experiment"]["chunks"] == 1
    assert cfg["out_dir"] == "results/default" and cfg["tables"]["bootstrap"] == 1000
    schema = ["/schema/planner/ppp@_here_", "_self_"]
    assert OmegaConf.load(CONF / "planner" / "elplan.yaml") == {"defaults": schema, "name": "elplan"}
    schema[0] = "/schema/generator/ppp@_here_"
    assert OmegaConf.load(CONF / "generator" / "maze24.yaml") == {"defaults": schema, "name": "maze24"}


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("planner.epss=4", "planner.epss"),
        ("experimen.seed=1", "experimen"),
        ("generator.heigth=9", "generator.heigth"),
    ],
)
def test_a_misspelt_key_is_an_error_naming_it(override, key):
    with pytest.raises(ConfigCompositionException, match=key.split(".")[-1]):
        composed(override)
    line = check_command_line([override], CONF)
    assert line is not None and line.startswith(f"{key}: ") and "\n" not in line
    assert check_command_line(["-m", "n=3,4", "chunk=0", "planner.eps=4"], CONF) is None
    assert "planner.limit" in check_command_line(["planner.limit=abc"], CONF)


@pytest.mark.parametrize(
    ("change", "key", "rule"),
    [
        ({"planner__eps": -1.0}, "planner.eps", ">= 0"),
        ({"experiment__chunks": 0, "chunk": 0}, "experiment.chunks", ">= 1"),
        ({"planner__transit_cost": 0}, "planner.transit_cost", "from 1 to 16"),
        ({"planner__push_cost": 100000}, "planner.push_cost", "from 1 to 16"),
        ({"planner__limit": 0}, "planner.limit", ">= 1"),
        ({"chunk": 3}, "chunk", "from 0 to 0"),
        ({"experiment__n_values": []}, "experiment.n_values", "at least one"),
        ({"experiment__modes": ["graph", "nul"]}, "experiment.modes", "one of graph, null"),
        ({"backend__name": "gpu"}, "backend.name", "one of numba, jax, reference"),
        ({"experiment__problems_per_n": 0}, "experiment.problems_per_n", ">= 1"),
        ({"generator__shapes": {"3x3": 1.0}}, "generator.shapes.3x3", "unknown shape"),
        ({"generator__shapes": {}}, "generator.shapes", "an empty {} leaves the defaults in place"),
        (
            {"generator__shapes": dict.fromkeys(("1x1", "2x2", "1x2", "2x1"), 0.0)},
            "generator.shapes",
            "must not all be 0",
        ),
        ({"generator__rooms": [0, 0]}, "generator.rooms", ">= 1"),
        ({"generator__rooms": [2]}, "generator.rooms", "a pair of integers"),
        ({"generator__room_size": [6, 3]}, "generator.room_size", "[smallest, largest]"),
        ({"generator__height": -5}, "generator.height", ">= 1"),
        ({"generator__height": 9}, "generator.height", "at least 11 for 3 rooms"),
        ({"generator__corridor_width": 0}, "generator.corridor_width", ">= 1"),
        ({"generator__max_attempts": 0}, "generator.max_attempts", ">= 1"),
        ({"generator__extra_doors": 1.5}, "generator.extra_doors", "from 0 to 1"),
        ({"generator__robot_goal_probability": -0.1}, "generator.robot_goal_probability", "from 0 to 1"),
        ({"generator__narrow_bias": -2.0}, "generator.narrow_bias", ">= -1"),
        ({"generator__goal_radius": -1}, "generator.goal_radius", ">= 0"),
        ({"generator__wall_margin": -1}, "generator.wall_margin", ">= 0"),
        ({"experiment__n_values": [990]}, "generator", "too few for 990 movables"),
        ({"experiment__n_values": [1000]}, "experiment.n_values", "from 1 to 999"),
        ({"planner__time_budget": 0.0}, "planner.time_budget", ">= 0.001"),
        ({"resume": "always"}, "resume", "one of check, redo-corrupt, redo-errors"),
        ({"planner__epss": 4}, "planner.epss", "unknown key"),
    ],
)
def test_a_bad_value_is_refused_before_any_job_with_the_key_and_the_range(tmp_path, change, key, rule):
    cfg = edited(composed(), out_dir=str(tmp_path / "rec"), **change)
    with pytest.raises(InputError) as err:
        experiment.run(cfg)
    assert str(err.value).startswith(f"{key}: ") and rule in str(err.value)
    assert not (tmp_path / "rec" / "n3").exists()


def test_the_command_line_is_checked_value_by_value_before_any_job(tmp_path):
    """Every value of every sweep (the command line's and an experiment's own), parse errors and an empty
    dict: one line naming the key, or the override."""
    out = f"out_dir={tmp_path / 'rec'}"
    assert check_command_line(["-m", "n=3,x", out], CONF).startswith("n: ")
    assert check_command_line(["-m", "planner.eps=1,-1", out], CONF).startswith(
        "planner.eps: must be a number >= 0"
    )
    assert check_command_line(["-m", "chunk=0,1", "experiment.chunks=1", out], CONF).startswith("chunk: ")
    assert check_command_line(["-m", "n=3,,4", out], CONF) == "override 'n=3,,4': extraneous input ','"
    assert check_command_line(["n=[3", out], CONF).startswith("override 'n=[3': ")
    assert check_command_line(["generator.shapes={}", out], CONF).startswith("generator.shapes: an empty {}")
    assert check_command_line(["experiment=paper_tables", "experiment.chunks=3", out], CONF).startswith(
        "chunk: "
    )
    assert check_command_line(["-m", "n=3,4", "chunk=0", out], CONF) is None


def test_an_error_only_run_is_redone_with_resume_redo_errors(tmp_path):
    tiny = [
        "generator=tiny",
        "backend=reference",
        "progress=false",
        "experiment.problems_per_n=1",
        "experiment.n_values=[2]",
        f"out_dir={tmp_path / 'rec'}",
    ]
    failed = experiment.run(composed(*tiny, "experiment.fail_index=0"))
    assert (failed["status"] == "error").all()
    with pytest.raises(experiment.ConfigMismatch, match="all error rows: run again with resume=redo-errors"):
        experiment.run(composed(*tiny))
    assert check_command_line(tiny, CONF).endswith("or pick another out_dir")  # refused before any job
    redone = experiment.run(composed(*tiny, "resume=redo-errors"))
    assert len(redone) == len(failed) and not (redone["status"] == "error").any()
    again = experiment.run(composed(*tiny))  # now resumed, nothing planned
    assert again.drop(columns=["total_s"]).equals(redone.drop(columns=["total_s"]))
    assert experiment.config_digest(
        composed(*tiny, "experiment.allow_errors=true")
    ) == experiment.config_digest(composed(*tiny))


def test_an_unwritable_out_dir_is_one_error(tmp_path):
    (tmp_path / "afile").write_text("x")
    with pytest.raises(InputError, match="out_dir: cannot create the folder"):
        configs.validate(composed(f"out_dir={tmp_path / 'afile' / 'rec'}"))


def test_the_record_hash_ignores_bookkeeping_and_follows_what_changes_a_record():
    cfg = composed()
    base = experiment.config_digest(cfg)
    for same in (
        {"out_dir": "./elsewhere"},
        {"progress": False},
        {"tables__bootstrap": 5, "tables__print": False},
        {"experiment__n_values": [3, 4], "experiment__chunks": 5, "experiment__problems_per_n": 125},
        {"backend__name": "reference"},
        {"n": 3, "chunk": 0},
        {"planner__eps": 3},
        {"experiment__modes": ["graph"]},
        {"resume": "redo-corrupt"},
        {"planner__learn": False},
    ):
        assert experiment.config_digest(edited(cfg, **same)) == base, same
    for other in (
        {"planner__eps": 4},
        {"planner__push_cost": 2},
        {"planner__limit": 50},
        {"generator__height": 40},
        {"experiment__seed": 1},
        {"planner__name": "lplan"},
        {"planner__learn": True},
    ):
        assert experiment.config_digest(edited(cfg, **other)) != base, other
    assert experiment.config_digest(composed("generator=maze24")) != base


def test_resume_migrates_old_hashes_extends_refuses_a_change_and_redoes_a_corrupt_file(tmp_path):
    tiny = [
        "generator=tiny",
        "backend=reference",
        "progress=false",
        "experiment.problems_per_n=1",
        "experiment.n_values=[2]",
        "planner=lplan",
        f"out_dir={tmp_path / 'rec'}",
    ]
    first = experiment.run(composed(*tiny))
    assert (first["learn"] == False).all()  # noqa: E712 - a nullable boolean column
    path = tmp_path / "rec" / "n2" / "chunk0.parquet"
    df = records.read([path])
    old = records.config_hash({k: v for k, v in composed(*tiny).items() if k not in ("n", "chunk")})
    records.write(df.assign(config_hash=old), path)  # as the old hashing (whole config) wrote them
    again = experiment.run(composed(*tiny))
    assert len(again) == len(first) and set(records.read([path])["config_hash"]) == set(first["config_hash"])
    with pytest.raises(experiment.ConfigMismatch, match=r"planner\.eps: 3\.0 -> 4\.0"):
        experiment.run(composed(*tiny, "planner.eps=4"))
    extended = experiment.run(composed(*tiny, "experiment.problems_per_n=2", "experiment.modes=[graph]"))
    assert sorted(set(extended["index"])) == [0, 1] and len(extended) == len(first) + 1
    path.write_bytes(path.read_bytes()[:100])  # truncated, as by a full disk
    with pytest.raises(InputError, match="resume=redo-corrupt") as err:
        experiment.run(composed(*tiny))
    assert str(err.value).startswith(str(path))
    redone = experiment.run(composed(*tiny, "resume=redo-corrupt"))
    assert len(redone) == len(first) and isinstance(records.read([path]), pd.DataFrame)
    solved = redone[redone["status"] == "solved"]
    assert solved["plan_valid"].all()
