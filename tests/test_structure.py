"""The package's structure: no import circle among its modules, and no private name of Hydra,
OmegaConf or mcap anywhere in it (read from the source tree's syntax, not by running it)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("wmr_exp", "hydra_plugins")
LIBRARIES = ("hydra", "omegaconf", "mcap")


def modules() -> dict[str, Path]:
    out = {}
    for base in PACKAGES:
        for path in (ROOT / base).rglob("*.py"):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


def imported(mod: str, path: Path, node, mods) -> list[str]:
    """The modules an import statement of ``mod`` imports: ``from P import m`` names the
    module P.m where that is one (a sibling, not its package's ``__init__``), else P."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    if node.level:
        pkg = mod.split(".") if path.name == "__init__.py" else mod.split(".")[:-1]
        base = ".".join(pkg[:len(pkg) - node.level + 1] + ([node.module] if node.module else []))
    else:
        base = node.module or ""
    return [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base for a in node.names]


def import_graph(mods: dict[str, Path]) -> dict[str, set[str]]:
    """module -> the package modules it imports, at module level or inside a function."""
    graph = {}
    for mod, path in mods.items():
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                for name in imported(mod, path, node, mods):
                    while name and name not in mods:
                        name = name.rpartition(".")[0]
                    if name and name != mod:
                        deps.add(name)
        graph[mod] = deps
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, found, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_circle_among_the_packages_modules():
    graph = import_graph(modules())
    assert len(graph) > 50 and graph["wmr_exp.cli"]  # the walk found the package and its imports
    assert cycles(graph) == []


def test_the_cycle_finder_finds_a_circle_through_lazy_imports():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(graph) == [["a", "b", "c"]]


def private_uses(path: Path) -> list[str]:
    """Imports of a private module or name of Hydra, OmegaConf or mcap, and underscored (not
    dunder) attributes read from anything but ``self``/``cls`` of this package's classes, a
    namedtuple's ``_fields``/``_asdict``/``_replace``, ``os._exit`` and Hydra's ``_target_`` key."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or "", *(f"{node.module}.{a.name}" for a in node.names)]
            bad = [n for n in names if n.split(".")[0] in LIBRARIES and any(p.startswith("_") for p in n.split(".")[1:])]
            if bad:
                found.append(f"{path.name}:{node.lineno}: import {bad[0]}")
        elif isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.endswith("__"):
            if node.attr in ("_fields", "_asdict", "_replace", "_exit", "_target_"):
                continue
            if isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"):
                continue
            found.append(f"{path.name}:{node.lineno}: .{node.attr} of {ast.unparse(node.value)}")
    return found


def test_no_private_name_of_hydra_omegaconf_or_mcap():
    uses = [u for p in modules().values() for u in private_uses(p)]
    assert uses == []


def test_the_private_name_check_sees_what_it_must(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("from hydra._internal.utils import x\nimport omegaconf._utils\nfrom mcap import _chunk_builder\n"
                   "w._Writer__chunk_builder\ncfg._get_node('a')\nself._mine\nrow._asdict()\n")
    assert len(private_uses(bad)) == 5
