"""The layers of the package, read from the source (every import, at the top or inside a function):
the sweep core imports no world, and no import points back up."""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

PKG = Path(__file__).resolve().parent.parent / "ppp_jax"
#: The shared sweep core (issue 25): it reaches the worlds through ppp_jax.task only.
CORE = ("task", "experiment", "records", "tables", "configs", "sweep")
#: What the core may import: itself and the world-free helpers.
WORLD_FREE = {*CORE, "errors", "files", "vocab"}


def modules() -> dict[str, Path]:
    """Dotted name (without ``ppp_jax.``) -> file; a package by its own name."""
    out = {}
    for path in PKG.rglob("*.py"):
        parts = path.relative_to(PKG).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The package's modules that module ``name`` imports, anywhere in it."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".") if package else []
                base = base[: len(base) - node.level + 1]
                target = ".".join([*base, *([node.module] if node.module else [])])
            elif node.module and node.module.startswith("ppp_jax"):
                target = node.module.removeprefix("ppp_jax").lstrip(".")
            else:
                continue
            subs = {f"{target}.{a.name}".lstrip(".") for a in node.names}
            found |= (subs & known) | ({target} if subs - known else set())
        elif isinstance(node, ast.Import):
            found |= {
                a.name.removeprefix("ppp_jax").lstrip(".") for a in node.names if a.name.startswith("ppp_jax")
            }
    resolved = set()
    for target in found:
        while target and target not in known:
            target = target.rpartition(".")[0]
        if target and target != name:
            resolved.add(target)
    return resolved


def graph() -> nx.DiGraph:
    mods = modules()
    g = nx.DiGraph()
    g.add_nodes_from(m for m in mods if m)  # "" is the package's facade (ppp_jax/__init__.py)
    for name, path in mods.items():
        if name:
            g.add_edges_from((name, t) for t in imports(name, path, set(mods)) if t)
    return g


def test_the_sweep_core_imports_no_world():
    g = graph()
    reach = set().union(*(nx.descendants(g, m) | {m} for m in CORE))
    assert reach <= WORLD_FREE, f"the core reaches {sorted(reach - WORLD_FREE)}"
    worlds = {m for m in g if m.startswith(("tabletop", "planners", "kernels", "numba_kernels"))}
    assert worlds and not reach & worlds


def test_no_import_points_back_up():
    g = graph()
    cycles = list(nx.simple_cycles(g))
    assert not cycles, f"import cycles: {[' -> '.join(c) for c in cycles[:5]]}"


def test_the_lower_floors_do_not_import_the_upper_ones():
    g = graph()
    floors = {  # a package and what it must never reach
        "kernels": ("tabletop", "planners", "pushing_task", "experiment", "cli"),
        "numba_kernels": ("tabletop", "planners", "pushing_task", "experiment", "cli"),
        "planners": ("tabletop", "pushing_task", "experiment", "sweep", "cli"),
        "tabletop": ("pushing_task", "paper_tables", "pushing_conf"),
    }
    for floor, above in floors.items():
        for m in [m for m in g if m == floor or m.startswith(floor + ".")]:
            bad = sorted(t for t in nx.descendants(g, m) if t.split(".")[0] in above)
            assert not bad, f"{m} reaches {bad}"
