"""The package's layers import only downward (docs/architecture.md, "Layers").

Every import in every module, lazy ones inside functions included, is read with ``ast``;
an import from one unit (a subpackage or a top-level module) into another must point to
a lower layer. So there is no import cycle between units and no upward import. The
page's table of what each unit imports is compared with the imports found, both ways.
"""

from __future__ import annotations

import ast
import re
from collections import defaultdict
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "iarc_gym"
ARCHITECTURE = PKG.parent / "docs" / "architecture.md"

LAYERS = [
    {"_jit", "rules", "layout", "checks"},
    {"seeds"},
    {"sim", "vehicle"},
    {"guidance"},
    {"planning"},
    {"perception", "render"},
    {"envs"},
    {"multiagent"},
    {"agents"},
    {"mavlink"},
    {"versus", "demo"},
    {"evaluation"},
    {"training"},
    {"cli"},
]
RANK = {unit: i for i, units in enumerate(LAYERS) for unit in units}


def unit_of(parts: tuple[str, ...]) -> str:
    """The unit of module ``iarc_gym.<parts>``."""
    return parts[0] if parts else "__init__"


def imports(path: Path) -> list[tuple[str, int]]:
    """(target unit, line) of each import of ``iarc_gym`` modules in ``path``."""
    rel = path.relative_to(PKG).with_suffix("").parts
    package = rel[:-1] if rel[-1] != "__init__" else rel[:-1]
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                mod = base + tuple(node.module.split(".")) if node.module else base
                if not node.module:  # from . import x: x are modules of base
                    out += [(unit_of(base + (a.name,)), node.lineno) for a in node.names]
                    continue
            elif node.module and node.module.split(".")[0] == "iarc_gym":
                mod = tuple(node.module.split(".")[1:])
            else:
                continue
            out.append((unit_of(mod), node.lineno))
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "iarc_gym":
                    out.append((unit_of(tuple(a.name.split(".")[1:])), node.lineno))
    return out


def test_every_unit_has_a_layer():
    units = {
        p.name if p.is_dir() else p.stem
        for p in PKG.iterdir()
        if (p.is_dir() and (p / "__init__.py").exists()) or p.suffix == ".py"
    }
    assert units - {"__init__"} <= set(RANK), units - set(RANK)


@pytest.mark.parametrize("path", sorted(PKG.rglob("*.py")), ids=lambda p: str(p.relative_to(PKG)))
def test_imports_point_down(path):
    me = unit_of(path.relative_to(PKG).with_suffix("").parts)
    if me == "__init__":
        return  # the package itself registers the env ids by name only
    bad = [
        (u, line)
        for u, line in imports(path)
        if u != me and u != "__init__" and RANK[u] >= RANK[me]
    ]
    assert not bad, f"{path.relative_to(PKG)} ({me}) imports upward or sideways: {bad}"


def documented_imports() -> dict[str, set[str]]:
    """The table "| unit | imports |" of docs/architecture.md: unit -> the units it lists
    (the names in backticks of each column; ``iarc_gym`` is the package's ``__init__``)."""
    text = ARCHITECTURE.read_text()
    start = text.index("| unit | imports |")
    table = {}
    for row in text[start:].splitlines()[2:]:
        if not row.startswith("|"):
            break
        _, units, deps, _ = row.split("|")
        names = [re.findall(r"`([^`]+)`", col) for col in (units, deps)]
        units, deps = ([("__init__" if n == "iarc_gym" else n) for n in c] for c in names)
        for u in units:
            table[u] = set(deps) - {u} if len(units) > 1 else set(deps)
    return table


def actual_imports() -> dict[str, set[str]]:
    """unit -> the other units its modules import."""
    out = defaultdict(set)
    for path in PKG.rglob("*.py"):
        me = unit_of(path.relative_to(PKG).with_suffix("").parts)
        out[me] |= {u for u, _ in imports(path) if u != me}
    return out


def test_documented_imports_are_the_imports():
    documented, actual = documented_imports(), actual_imports()
    assert set(documented) == set(RANK) | {"__init__"}, "every unit has a row"
    for unit in documented:
        missing = actual[unit] - documented[unit]
        stale = documented[unit] - actual[unit]
        assert not missing, f"docs/architecture.md: {unit} also imports {sorted(missing)}"
        assert not stale, f"docs/architecture.md: {unit} no longer imports {sorted(stale)}"


def test_documented_imports_point_down():
    for unit, deps in documented_imports().items():
        if unit != "__init__":
            up = {d for d in deps if d == "__init__" or RANK[d] >= RANK[unit]}
            up.discard("__init__")  # the package, imported only to register the env ids
            assert not up, f"docs/architecture.md: {unit} is documented to import {sorted(up)}"
