"""Imports run down the layers: the core (common, gr2po) imports no integration; docs/architecture.md shows the real graph."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: layer of each part: the core below, the integrations above it, their command lines on top
LAYERS = {"common": 0, "gr2po": 1, "sb3_gr2po": 2, "export": 2, "distributed": 2, "benchmark": 2, "zoo_plugins": 2}


def part_of(module: str) -> str | None:
    """``sb3_gr2po.common.buffers`` -> ``common``; the package root (the public facade) -> ``sb3_gr2po``."""
    pieces = module.split(".")
    if pieces[0] == "zoo_plugins":
        return "zoo_plugins"
    if pieces[0] != "sb3_gr2po":
        return None
    if len(pieces) == 1 or pieces[1] in ("__main__", "__init__"):
        return "sb3_gr2po"
    return pieces[1] if pieces[1] in LAYERS else "sb3_gr2po"


def imports(path: Path) -> set[str]:
    """Every module imported anywhere in the file (inside functions too); relative imports are refused."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        assert not (isinstance(node, ast.ImportFrom) and node.level > 0), f"{path}: a relative import (write it absolute)"
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
    return found


def source_modules() -> dict[str, Path]:
    modules = {}
    for path in sorted([*ROOT.glob("sb3_gr2po/**/*.py"), *ROOT.glob("zoo_plugins/**/*.py")]):
        name = ".".join(path.relative_to(ROOT).with_suffix("").parts)
        modules[name.removesuffix(".__init__")] = path
    return modules


def edges() -> dict[tuple[str, str], list[str]]:
    """(importing part, imported part) -> the importing modules."""
    graph: dict[tuple[str, str], list[str]] = {}
    for name, path in source_modules().items():
        source = part_of(name)
        for imported in imports(path):
            target = part_of(imported)
            if source and target and target != source:
                graph.setdefault((source, target), []).append(name)
    return graph


def test_the_core_imports_no_integration_and_nothing_imports_upward():
    upward = {edge: who for edge, who in edges().items() if LAYERS[edge[1]] > LAYERS[edge[0]]}
    assert not upward, f"imports against the layers: {upward}"
    core = {edge: who for edge, who in edges().items() if LAYERS[edge[0]] < 2 and LAYERS[edge[1]] >= 2}
    assert not core


def test_no_module_imports_a_command_line():
    offenders = [
        (name, imported)
        for name, path in source_modules().items()
        for imported in imports(path)
        if imported.endswith(".__main__") or imported in ("zoo_plugins.cli", "zoo_plugins.train")
    ]
    assert not offenders


def test_the_documented_graph_is_the_real_one():
    page = (ROOT / "docs" / "architecture.md").read_text()
    documented = {}
    for source, targets in re.findall(r"^\| `(\w+)` \|([^|]*)\|", page, re.M):
        documented[source] = set(re.findall(r"`(\w+)`", targets))
    actual: dict[str, set[str]] = {part: set() for part in LAYERS}
    for source, target in edges():
        actual[source].add(target)
    assert documented == actual
