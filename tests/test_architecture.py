"""The layers of docs/architecture.md's table: every import in src/maple_rl runs downward, none in a cycle.

Only the source is parsed (ast), nothing imported, so this runs in a fraction of a second.
"""

from __future__ import annotations

import ast
import graphlib
import itertools
import re
from pathlib import Path
from typing import NamedTuple

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
ARCHITECTURE = ROOT / "docs" / "architecture.md"


class Row(NamedTuple):
    """One floor of the table: the `maple_rl` packages it may import, the names it never imports."""

    allowed: frozenset[str]
    never: frozenset[str]


def module_name(path: Path) -> str:
    """The dotted name of a source file: src/maple_rl/sim/__init__.py -> maple_rl.sim."""
    parts = path.relative_to(SRC).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(path): path for path in sorted((SRC / "maple_rl").rglob("*.py"))}


def package_of(module: str) -> str:
    """The table row a module belongs to: maple_rl.sim.tasks.lift -> maple_rl.sim, maple_rl -> maple_rl."""
    return ".".join(module.split(".")[:2])


def imports_in(source: str, module: str, is_package: bool) -> list[tuple[str, int]]:
    """(dotted name, line) of every import in `source`, at any depth, relative ones resolved.

    `from a import b` names a.b where that is a module of the package, else a.
    """
    found: list[tuple[str, int]] = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = module if is_package else module.rpartition(".")[0]
                for _ in range(node.level - 1):
                    parent = parent.rpartition(".")[0]
                base = f"{parent}.{base}" if base else parent
            names = [f"{base}.{alias.name}" for alias in node.names]
            submodules = [name for name in names if name in MODULES]
            found += [(name, node.lineno) for name in submodules]
            if len(submodules) < len(names):
                found.append((base, node.lineno))
    return found


def module_imports(module: str) -> list[tuple[str, int]]:
    """Every import of one module of src/maple_rl."""
    path = MODULES[module]
    return imports_in(path.read_text(), module, path.name == "__init__.py")


IMPORTS = {module: module_imports(module) for module in MODULES}


def layer_table() -> dict[str, Row]:
    """package -> Row, read from the 'package' and 'may import' columns of the architecture table."""
    lines = ARCHITECTURE.read_text().splitlines()

    def cells(line: str) -> list[str]:
        return [cell.strip() for cell in line.strip().strip("|").split("|")]

    start = next(i for i, line in enumerate(lines) if line.startswith("| package |"))
    header = cells(lines[start])
    package_column, import_column = header.index("package"), header.index("may import")
    table = {}
    for line in itertools.takewhile(lambda line: line.startswith("|"), lines[start + 2 :]):
        row = cells(line)
        package = re.search(r"`([\w.]+)`", row[package_column]).group(1)
        never = frozenset(re.findall(r"never `([\w.]+)`", row[import_column]))
        named = re.findall(r"`([\w.]+)`", row[import_column])
        allowed = frozenset(name for name in named if name.split(".")[0] == "maple_rl") - never
        table[package] = Row(allowed, never)
    return table


TABLE = layer_table()


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of `graph` (module -> the modules it imports) as [a, b, ..., a], each importing the next."""
    try:
        tuple(graphlib.TopologicalSorter(graph).static_order())
    except graphlib.CycleError as error:
        return error.args[1][::-1]  # graphlib lists each node before the ones that depend on it
    return None


def test_the_parser_sees_function_local_relative_and_type_checking_imports():
    source = (
        "from . import toy\n"
        "from .tasks import base, TASK\n"
        "if TYPE_CHECKING:\n"
        "    from maple_rl.learner.sac import HybridSAC\n"
        "def f():\n"
        "    from ..training import setup\n"
        "    import torch.nn\n"
    )
    found = imports_in(source, "maple_rl.sim.registry", is_package=False)
    assert set(found) == {
        ("maple_rl.sim.toy", 1),
        ("maple_rl.sim.tasks.base", 2),
        ("maple_rl.sim.tasks", 2),
        ("maple_rl.learner.sac", 4),
        ("maple_rl.training.setup", 6),
        ("torch.nn", 7),
    }
    assert imports_in("from . import tasks", "maple_rl.sim", is_package=True) == [("maple_rl.sim.tasks", 1)]
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    cycle = find_cycle(graph)
    assert cycle[0] == cycle[-1] and sorted(cycle[1:]) == ["a", "b", "c"]
    assert all(second in graph[first] for first, second in itertools.pairwise(cycle))
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_the_table_is_floors_with_a_row_for_every_package_and_the_third_party_rules():
    assert {package_of(module) for module in MODULES} <= set(TABLE), "a package of src/maple_rl has no row"
    below: set[str] = set()
    for package, row in TABLE.items():
        assert row.allowed <= below, f"{package} may import {sorted(row.allowed - below)}: not rows above it"
        below.add(package)
    assert "torch" in TABLE["maple_rl.sim"].never
    assert {"robosuite", "maple_rl.sim"} <= TABLE["maple_rl.learner"].never


def test_no_import_cycle_between_files():
    graph = {
        module: {name for name, _ in found if name in MODULES and name != module}
        for module, found in IMPORTS.items()
    }
    cycle = find_cycle(graph)
    assert cycle is None, f"import cycle: {' -> '.join(cycle)}"


def test_every_import_goes_to_its_own_package_or_one_its_row_allows():
    wrong = []
    for module, found in IMPORTS.items():
        package, row = package_of(module), TABLE[package_of(module)]
        for name, line in found:
            where = f"{MODULES[module].relative_to(ROOT)}:{line} imports {name}"
            if name.split(".")[0] == "maple_rl" and name not in MODULES:
                wrong.append(f"{where}, which is no module of src/maple_rl")
            elif name in MODULES and package_of(name) not in (package, *row.allowed):
                wrong.append(f"{where}: {package} may not import {package_of(name)}")
            elif any(name == never or name.startswith(f"{never}.") for never in row.never):
                wrong.append(f"{where}: {package} never imports it")
    assert not wrong, "imports against docs/architecture.md's table:\n" + "\n".join(wrong)
