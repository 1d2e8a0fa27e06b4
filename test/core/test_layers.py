"""The package's layers, read from the import statements of every module (no module is run).

The chain sits in `toc_ros/core/` as sub-packages: `model/` and `planner/` side by side (the
planner takes the model duck-typed), `control/` and `plant/` side by side and joined only in
`sim/`, `studies/` on top; the nodes, the CLI, the experiments and the plots above the core.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2] / "toc_ros"

# who may not import whom: a module of the key's group never imports one of the listed groups
FORBIDDEN = {
    "core": {"nodes", "cli", "experiments", "plots"},
    "core.base": {"core.model", "core.planner", "core.control", "core.plant", "core.sim", "core.studies"},
    "core.model": {"core.planner", "core.control", "core.plant", "core.sim", "core.studies"},
    "core.planner": {"core.model", "core.control", "core.plant", "core.sim", "core.studies"},
    "core.control": {"core.planner", "core.plant", "core.sim", "core.studies"},
    "core.plant": {"core.planner", "core.control", "core.sim", "core.studies"},
    "core.sim": {"core.studies"},
    "plots": {"nodes", "cli", "experiments"},
    "nodes": {"cli", "experiments", "plots"},
    "experiments": {"cli"},
}


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def imports(path: Path) -> list[tuple[str, list[str], int]]:
    """(imported module, imported names, line) of every import in `path`, resolved to absolute."""
    tree = ast.parse(path.read_text(), str(path))
    package = module_name(path) if path.name == "__init__.py" else module_name(path).rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, [], node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                pkg = package.split(".")
                pkg = pkg[: len(pkg) - node.level + 1]
                base = ".".join(pkg + ([base] if base else []))
            out.append((base, [a.name for a in node.names], node.lineno))
    return out


def group(module: str) -> set[str]:
    """The layer groups a toc_ros module belongs to ('core' and its sub-package, or a top folder)."""
    parts = module.split(".")[1:]
    if not parts:
        return set()
    if parts[0] != "core":
        return {parts[0]}
    if len(parts) == 1 or parts[1] in ("errors", "config", "trajectory", "columns"):
        return {"core", "core.base"}
    return {"core", f"core.{parts[1]}"}


MODULES = sorted(ROOT.rglob("*.py"))
EDGES = {module_name(p): [(m, names, line) for m, names, line in imports(p) if m.startswith("toc_ros")]
         for p in MODULES}


def test_the_tree_has_the_chain_as_sub_packages():
    packages = {module_name(p) for p in ROOT.glob("core/*/__init__.py")}
    chain = ("model", "planner", "control", "plant", "sim", "studies")
    assert packages == {f"toc_ros.core.{n}" for n in chain}


@pytest.mark.parametrize("module", sorted(EDGES))
def test_no_import_across_a_forbidden_layer(module):
    bad = []
    for target, names, line in EDGES[module]:
        targets = [target] + [f"{target}.{n}" for n in names]  # `from ..core.sim import metrics`
        for g in group(module):
            for t in targets:
                hit = FORBIDDEN.get(g, set()) & group(t)
                if hit and (t == target or (ROOT.parent / Path(*t.split("."))).with_suffix(".py").exists()):
                    bad.append(f"line {line}: {t} ({g} may not import {', '.join(sorted(hit))})")
    assert not bad, f"{module}: " + "; ".join(bad)


def test_no_private_name_imported_from_another_module():
    bad = [f"{m} line {line}: {name} from {target}" for m, edges in EDGES.items()
           for target, names, line in edges for name in names
           if name.startswith("_") and not name.startswith("__")]
    assert not bad, "\n".join(bad)


def dependencies(module: str) -> set[str]:
    """The toc_ros modules `module` imports (a name imported from a package counts as its
    sub-module when there is one, else as the package)."""
    deps = set()
    for target, names, _ in EDGES[module]:
        subs = {f"{target}.{n}" for n in names} & EDGES.keys()
        deps |= subs or ({target} & EDGES.keys())
    return deps - {module}


def find_cycle(graph: dict[str, set[str]]) -> list[str]:
    """One cycle of `graph` as a list of nodes (first = last), or [] when there is none."""
    done, path = set(), []

    def visit(m):
        path.append(m)
        for d in sorted(graph[m]):
            if d in path:
                return path[path.index(d):] + [d]
            if d not in done and (found := visit(d)):
                return found
        path.pop()
        done.add(m)
        return []

    for m in sorted(graph):
        if m not in done and (found := visit(m)):
            return found
    return []


def test_no_import_cycle():
    cycle = find_cycle({m: dependencies(m) for m in EDGES})
    assert not cycle, " -> ".join(cycle)


def test_the_cycle_finder_finds_a_planted_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) == []


def test_the_forbidden_table_catches_a_planted_upward_import():
    # the check itself: a plant module importing the controller is refused
    assert FORBIDDEN["core.plant"] & group("toc_ros.core.control.controller")
    assert not FORBIDDEN["core.sim"] & group("toc_ros.core.plant.plant")
