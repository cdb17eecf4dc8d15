"""The planners' front door (issue 25): every option written once (PlannerOptions), the planner
registry, the CLI flags and the Hydra planner schema read off them, and each world's backends."""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path

import pytest

from ppp_jax import budget, configs, pushing_conf
from ppp_jax.backend_registry import BackendEntry, BackendRegistry
from ppp_jax.backends import BACKENDS, get_backend
from ppp_jax.cli import build_parser
from ppp_jax.errors import InputError
from ppp_jax.io import load_problem
from ppp_jax.planners import PLANNERS, plan_problem
from ppp_jax.planners.assignment import DEFAULT_ASSIGNMENTS
from ppp_jax.planners.elplan import DEFAULT_EPS, DEFAULT_SELECT
from ppp_jax.planners.elplan_k import DEFAULT_BUDGET, DEFAULT_K
from ppp_jax.planners.exact import DEFAULT_STATE_BUDGET
from ppp_jax.planners.lplan import DEFAULT_CONTACTS, DEFAULT_DEAD_ENDS, DEFAULT_LEARN
from ppp_jax.planners.options import PlannerOptions, flagged, key_of, planner_schema
from ppp_jax.planners.registry import REGISTRY
from ppp_jax.planners.run import SINGLE_PUSH_PLANNERS, TIMED_BY_DEFAULT, plan_steps
from ppp_jax.planners.scheduler import drive
from ppp_jax.planners.sequential import DEFAULT_NODE_BUDGET
from ppp_jax.queries import Costs
from ppp_jax.simulate import replay
from ppp_jax.tabletop.motion import BACKENDS as TABLETOP

from .problems import problem

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_the_option_defaults_are_the_planners_constants():
    o = PlannerOptions()
    assert (o.eps, o.select, o.k, o.perturbation_budget) == (
        DEFAULT_EPS,
        DEFAULT_SELECT,
        DEFAULT_K,
        DEFAULT_BUDGET,
    )
    assert (o.contacts, o.dead_ends, o.learn) == (DEFAULT_CONTACTS, DEFAULT_DEAD_ENDS, DEFAULT_LEARN)
    assert (o.state_budget, o.node_budget, o.assignments) == (
        DEFAULT_STATE_BUDGET,
        DEFAULT_NODE_BUDGET,
        DEFAULT_ASSIGNMENTS,
    )
    assert o.costs == Costs() and (o.limit, o.time_budget, o.null_graph, o.anytime) == (
        None,
        None,
        False,
        False,
    )
    assert o.checked() == o  # the defaults pass their own checks


#: One bad value per option and configs' rule for it (its one message).
BAD = {
    "limit": (0, "must be an integer >= 1, got 0"),
    "null_graph": ("yes", "must be true or false, got 'yes'"),
    "eps": (-1.0, "must be a number >= 0, got -1.0"),
    "state_budget": (0, "must be an integer >= 1, got 0"),
    "transit_cost": (0, "must be an integer from 1 to 16, got 0"),
    "push_cost": (17, "must be an integer from 1 to 16, got 17"),
    "contacts": ("some", "must be one of components, all, literal, got 'some'"),
    "dead_ends": (None, "must be true or false, got None"),
    "learn": ("no", "must be true or false, got 'no'"),
    "select": ("first", "must be one of nearest, random, best, got 'first'"),
    "assignments": (0, "must be an integer >= 1, got 0"),
    "anytime": (2, "must be true or false, got 2"),
    "corral": ("yes", "must be true or false, got 'yes'"),
    "k": (0, "must be an integer >= 1, got 0"),
    "perturbation_budget": (1.5, "must be an integer >= 1, got 1.5"),
    "node_budget": (-3, "must be an integer >= 1, got -3"),
    "time_budget": (0, "must be a number >= 0.001, got 0"),
}


def test_bad_input_table_covers_every_option():
    assert set(BAD) == {f.name for f in dataclasses.fields(PlannerOptions)}


@pytest.mark.parametrize("name", sorted(BAD))
def test_one_bad_value_per_option_gives_the_unified_message_naming_the_flag_or_key(name):
    value, message = BAD[name]
    bad = dataclasses.replace(PlannerOptions(), **{name: value})
    for keys, key in (("flag", key_of(name)), ("config", key_of(name, "config"))):
        with pytest.raises(InputError) as err:
            bad.checked(keys)
        assert str(err.value) == f"{key}: {message}"
    sweep = name in {f.name for f in dataclasses.fields(planner_schema())}
    assert key_of(name, "config") == (f"planner.{name}" if sweep else name)
    flag = "--" + name.replace("_", "-")
    assert key_of(name) == (flag if name != "select" else "select")  # select has no CLI flag


def test_the_front_door_checks_its_overrides_with_the_same_messages():
    with pytest.raises(InputError, match=r"^--k: must be an integer >= 1, got 0$"):
        plan_problem(problem("flat"), "elplan-k", k=0)
    with pytest.raises(TypeError):  # an unknown option is a caller's bug, as for any function
        plan_problem(problem("flat"), "flat", epsilon=1.0)


def test_overrides_and_options_give_the_same_plan_and_costs_set_both_step_costs():
    p = load_problem(EXAMPLES / "two_by_two.txt")  # one movable: the basic planner reports its cost
    by_keywords = plan_problem(p, "basic", "reference", costs=Costs(2, 3))
    options = PlannerOptions(transit_cost=2, push_cost=3)
    assert PlannerOptions().replaced(costs=Costs(2, 3)) == options
    by_options = plan_problem(p, "basic", "reference", options)
    assert by_keywords.status == by_options.status == "solved" and by_keywords.moves == by_options.moves
    walked = replay(p, by_options.moves)
    assert walked.ok and by_options.counters["cost"] == 2 * walked.transits + 3 * walked.pushes
    assert plan_problem(p, "basic").counters["cost"] < by_options.counters["cost"]
    stepped = drive(plan_steps(p, "basic", "reference", costs=Costs(2, 3)), get_backend("reference"))
    assert stepped.moves == by_options.moves


def test_the_registry_lists_every_planner_with_its_push_rules():
    assert (
        PLANNERS
        == tuple(REGISTRY)
        == (
            "elplan",
            "elplan-k",
            "lplan",
            "flat",
            "exact",
            "basic",
            "sequential",
            "auto",
        )
    )
    assert SINGLE_PUSH_PLANNERS == ("elplan", "elplan-k", "lplan") and TIMED_BY_DEFAULT == (
        "sequential",
        "auto",
    )
    assert all(e.name == name and e.description for name, e in REGISTRY.items())
    assert {name for name, e in REGISTRY.items() if e.check is not None} == {"exact", "basic"}
    assert tuple(name for name, e in REGISTRY.items() if e.call_limited) == SINGLE_PUSH_PLANNERS
    with pytest.raises(ValueError, match="unknown planner 'best': expected one of elplan, elplan-k"):
        plan_problem(problem("flat"), "best")


def test_the_plan_flags_are_read_off_the_options_and_the_registry():
    plan = build_parser()._subparsers._group_actions[0].choices["plan"]  # noqa: SLF001
    actions = {a.dest: a for a in plan._actions}  # noqa: SLF001
    assert actions["planner"].choices == PLANNERS and actions["planner"].default == "elplan"
    for f in flagged():
        assert actions[f.name].default == f.default and actions[f.name].option_strings[0] == key_of(f.name)
    assert actions["contacts"].choices == ("components", "all", "literal")
    assert "select" not in actions  # a sweep key without a flag
    args = plan.parse_args(["p.txt", "--eps", "4", "--no-dead-ends", "--k", "3", "--anytime"])
    assert PlannerOptions.from_args(args) == PlannerOptions(eps=4.0, dead_ends=False, k=3, anytime=True)


#: The sweep's planner config before issue 25 (configs.PlannerConf): its field order, defaults and
#: types are a contract (the records' config_hash reads them).
BEFORE = [
    ("name", "elplan", str),
    ("limit", None, int | None),
    ("eps", 3.0, float),
    ("transit_cost", 1, int),
    ("push_cost", 1, int),
    ("contacts", "components", str),
    ("dead_ends", True, bool),
    ("learn", False, bool),
    ("select", "nearest", str),
    ("k", 2, int),
    ("perturbation_budget", 64, int),
    ("node_budget", 20000, int),
    ("time_budget", None, float | None),
]


def test_the_hydra_planner_schema_is_the_name_and_the_sweep_options_as_before():
    generated = planner_schema()
    hints = typing.get_type_hints(generated)
    assert [(f.name, f.default, hints[f.name]) for f in dataclasses.fields(generated)] == BEFORE
    assert pushing_conf.PlannerConf.__module__ == "ppp_jax.pushing_conf"
    assert [f.name for f in dataclasses.fields(pushing_conf.PlannerConf)] == [name for name, _, _ in BEFORE]
    cfg = {name: default for name, default, _ in BEFORE} | {"eps": 4}
    assert PlannerOptions.from_config(cfg).checked("config").eps == 4.0


def test_each_world_resolves_auto_among_its_own_backends(monkeypatch):
    assert tuple(BACKENDS) == ("numba", "jax", "reference") and tuple(TABLETOP) == ("reference", "jax")
    monkeypatch.setattr(budget, "available", lambda module: True)  # numba and jax installed
    assert budget.resolve_backend("auto", BACKENDS) == "numba"
    assert (
        budget.resolve_backend("auto", TABLETOP)
        == "reference"
        != budget.resolve_backend("auto", tuple(BACKENDS))
    )
    monkeypatch.setenv("JAX_PLATFORMS", "cuda,cpu")  # an accelerator: jax first, in both worlds
    assert budget.resolve_backend("auto", TABLETOP) == budget.resolve_backend("auto", BACKENDS) == "jax"
    with pytest.raises(InputError, match=r"^--backend: must be one of reference, jax, got 'numba'$"):
        budget.resolve_backend("numba", TABLETOP, "--backend")


def test_tabletop_auto_never_resolves_to_a_backend_tabletop_lacks(monkeypatch):
    for installed in ({"numba"}, {"numba", "jax"}, set()):
        for accelerator in ("", "cuda"):
            monkeypatch.setattr(budget, "available", lambda module, have=installed: module in have)
            monkeypatch.setenv("JAX_PLATFORMS", accelerator)
            assert budget.resolve_backend("auto", TABLETOP) in TABLETOP


def test_a_missing_extra_is_named_by_the_registry(monkeypatch):
    monkeypatch.setattr(budget, "available", lambda module: module != "numba")
    with pytest.raises(
        InputError, match=r"the numba backend is not installed here \(pip install '\.\[numba\]'\)"
    ):
        budget.resolve_backend("numba", BACKENDS)


def test_a_backend_name_means_one_backend_kind_in_every_world():
    with pytest.raises(ValueError, match="backend 'jax' of the toy world needs"):
        BackendRegistry("toy", (BackendEntry("jax", object, module="jaxlib"),))
    toy = BackendRegistry("toy", (BackendEntry("reference", object),))
    assert toy.get("reference") is toy.get("reference")  # built once a process
    with pytest.raises(ValueError, match="unknown backend 'jax': expected one of reference"):
        toy.get("jax")


def test_the_backends_import_their_protocol_not_the_switch_that_builds_them():
    """No import cycle in the backend wing: ``backends`` builds the jax and numba backends, so their
    packages import :mod:`ppp_jax.backend_base`, never :mod:`ppp_jax.backends` (local imports too)."""
    import ast

    root = Path(__file__).resolve().parent.parent / "ppp_jax"
    for package in ("kernels", "numba_kernels"):
        for path in sorted((root / package).glob("*.py")):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.ImportFrom):
                    target = node.module if node.level != 2 else f"ppp_jax.{node.module}"
                    names = {f"{target}.{a.name}" for a in node.names} | {target}
                    assert "ppp_jax.backends" not in names, f"{path.name}: imports ppp_jax.backends"


#: The sweep's planner keys (the schema less ``name``).
SWEEP_KEYS = [f.name for f in dataclasses.fields(planner_schema())][1:]


@pytest.mark.parametrize(
    "name", ["limit", "eps", "transit_cost", "push_cost", "contacts", "select", "k", "node_budget"]
)
def test_a_sweep_and_the_options_refuse_a_bad_planner_value_with_one_message(name, tmp_path):
    from .test_configs import composed, edited

    value = BAD[name][0]  # of the type the schema takes (others are refused by the schema first)
    cfg = edited(composed(), out_dir=str(tmp_path / "rec"), **{f"planner__{name}": value})
    with pytest.raises(InputError) as sweep:
        configs.validate(cfg)
    with pytest.raises(InputError) as ours:
        PlannerOptions.from_config(configs.normalize({"planner": cfg["planner"]})["planner"]).checked(
            "config"
        )
    assert str(sweep.value) == str(ours.value) and str(ours.value).startswith(f"planner.{name}: ")


@pytest.mark.parametrize("experiment", ["default", "paper_tables", "paper_sensitivity"])
def test_every_planner_config_gives_checked_options(experiment):
    from .test_configs import composed, options

    for planner in options("planner"):
        cfg = composed(f"experiment={experiment}", f"planner={planner}")["planner"]
        checked = PlannerOptions.from_config(cfg).checked("config")
        assert {k: getattr(checked, k) for k in SWEEP_KEYS} == {k: cfg[k] for k in SWEEP_KEYS}
